"""dpcs.study on cluster backends: a local Dask cluster and a local Ray instance give the same
table as local processes, row for row; a failing point is a row with its error; tables
round-trip through Parquet.

The backends are optional packages (requirements-dev.txt installs them, so CI runs these tests);
a test skips, naming the package, only where it is missing. Ray's ``local_mode`` is gone (Ray
2.61 refuses it), so the Ray test starts a one-node local instance with two CPUs instead.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, Dict, List

import pytest

import dpcs
from dpcs.study import StudyTable, evaluate, grid, run_study, with_fields

from conftest import short_scenario

MISSING = "not installed (pip install -r requirements-dev.txt installs it)"


def _base() -> dpcs.Scenario:
    return short_scenario(analysed_spans=2)


def _points() -> List[Dict[str, Any]]:
    """Eight good points and two that fail on the worker: a speed below its bound (bad input,
    refused by the Rust model, in the middle so order is tested too) and, last, a run that
    diverges at its first step (a divergence limit below the first step's displacement), which
    ``retries=1`` runs twice."""
    pts = grid({"speed_kmh": [300.0, 320.0, 340.0, 360.0], "pantographs.1.offset_m": [100.0, 200.0]})
    return pts[:4] + [{"speed_kmh": -1.0}] + pts[4:] + [{"integrator.divergence_limit_m": 0.05}]


def _comparable(table: StudyTable) -> List[Dict[str, Any]]:
    """Rows without the wall time (the one column that differs run to run), NaN as a token so
    that equal rows compare equal."""
    out = []
    for r in table.rows:
        out.append(
            {
                k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
                for k, v in r.items()
                if k != "wall_s"
            }
        )
    return out


@pytest.fixture(scope="module")
def local_table() -> StudyTable:
    with ProcessPoolExecutor(max_workers=2) as pool:
        table = run_study(_base(), _points(), executor=pool, retries=1)
    return table


def test_the_local_table_is_the_direct_runs_and_keeps_the_failure(local_table: StudyTable) -> None:
    rows = local_table.rows
    assert len(rows) == 10
    assert [r.get("speed_kmh") for r in rows] == [p.get("speed_kmh") for p in _points()]
    bad = rows[4]
    assert not bad["ok"] and bad["error_type"] == "OutOfRangeError"
    assert bad["error_field"] == "speed_kmh" and "speed_kmh" in bad["error"]
    assert bad["attempts"] == 1, "bad input is not retried"
    diverged = rows[-1]
    assert not diverged["ok"] and diverged["error_type"] == "DivergedError"
    assert "diverged at step 1" in diverged["error"] and diverged["attempts"] == 2
    assert "p0_std_n" not in diverged
    ok = [r for r in rows if r["ok"]]
    assert len(ok) == 8
    # The table is not one run repeated: σ differs across the 8 points.
    assert len({r["p1_std_n"] for r in ok}) == 8
    # Spot check against a run in this process (bit for bit: same code, same inputs).
    r = rows[-2]
    direct = dpcs.Simulation(with_fields(_base(), _points()[-2])).run()
    assert [r["p0_std_n"], r["p1_std_n"]] == [m.std for m in direct.metrics]


def test_a_local_dask_cluster_gives_the_same_table(local_table: StudyTable) -> None:
    distributed = pytest.importorskip("distributed", reason=f"Dask distributed {MISSING}")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
    ) as cluster, distributed.Client(cluster) as client:
        seen: list = []
        with distributed.get_task_stream(client) as stream:
            table = run_study(
                _base(), _points(), executor=client, retries=1, progress=lambda d, t: seen.append(d)
            )
        # Eleven runs on the cluster's workers: the bad input once (not retried), the diverging
        # point twice (a retry is a new task, not Dask's cached failure of the same call).
        runs = [t for t in stream.data if str(t["key"]).startswith("evaluate")]
        assert len(runs) == 11, runs
        assert {t["worker"] for t in runs} <= set(client.scheduler_info()["workers"])
    assert _comparable(table) == _comparable(local_table)
    assert seen[-1] == 10


def test_a_local_ray_instance_gives_the_same_table(local_table: StudyTable) -> None:
    ray = pytest.importorskip("ray", reason=f"Ray {MISSING}")
    from dpcs.study import RayExecutor

    ray.init(
        num_cpus=2,
        include_dashboard=False,
        log_to_driver=False,
        _node_ip_address="127.0.0.1",
    )
    try:
        pool = RayExecutor(num_cpus=1)
        table = run_study(_base(), _points(), executor=pool, retries=1)
        pool.shutdown()
        with pytest.raises(RuntimeError):
            pool.submit(max, 1, 2)
        # A task's own exception comes back as itself, not wrapped in Ray's RayTaskError.
        bad = with_fields(_base(), {"speed_kmh": -1.0}).to_json()
        err = RayExecutor().submit(evaluate, bad).exception(timeout=120)
        assert type(err) is dpcs.OutOfRangeError and err.field == "speed_kmh", repr(err)
    finally:
        ray.shutdown()
    assert _comparable(table) == _comparable(local_table)


def test_a_study_table_round_trips_through_parquet(local_table: StudyTable, tmp_path: Path) -> None:
    pd = pytest.importorskip("pandas", reason=f"pandas {MISSING}")
    pytest.importorskip("pyarrow", reason=f"pyarrow {MISSING}")
    out = local_table.to_parquet(tmp_path / "study.parquet")
    assert [p.name for p in tmp_path.iterdir()] == ["study.parquet"], "no temporary file left"
    back = pd.read_parquet(out)
    pd.testing.assert_frame_equal(back, local_table.to_pandas())
    assert list(back.columns) == local_table.columns()
    assert back["error_type"].tolist()[4] == "OutOfRangeError"
    assert back["p0_std_n"].tolist()[-2] == local_table.rows[-2]["p0_std_n"]
    assert back["error_type"].tolist()[-1] == "DivergedError"
    assert back["ok"].tolist() == [r["ok"] for r in local_table.rows]
