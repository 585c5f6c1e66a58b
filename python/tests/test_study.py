"""dpcs.study: designs over scenario fields, the table of a study, failures kept as rows."""

from __future__ import annotations

import csv
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

import dpcs
from dpcs.study import grid, random_points, run_study, with_fields

from conftest import short_scenario


def test_grid_crosses_the_axes_last_fastest() -> None:
    pts = grid({"speed_kmh": [300.0, 340.0], "pantographs.1.offset_m": [100.0, 150.0, 200.0]})
    assert len(pts) == 6
    assert pts[0] == {"speed_kmh": 300.0, "pantographs.1.offset_m": 100.0}
    assert pts[1] == {"speed_kmh": 300.0, "pantographs.1.offset_m": 150.0}
    assert pts[5] == {"speed_kmh": 340.0, "pantographs.1.offset_m": 200.0}
    with pytest.raises(dpcs.InvalidError) as e:
        grid({"speed_kmh": []})
    assert e.value.field == "speed_kmh"


def test_random_points_are_seeded_and_inside_their_ranges() -> None:
    spec = {"speed_kmh": (300.0, 380.0), "integrator.scheme": ["hht", "newmark"]}
    a = random_points(spec, 200, seed=3)
    assert a == random_points(spec, 200, seed=3)
    assert a != random_points(spec, 200, seed=4)
    speeds = [p["speed_kmh"] for p in a]
    assert all(300.0 <= v < 380.0 for v in speeds)
    # 200 uniform draws on 80 km/h: the mean within 4 standard errors (80/√12/√200 ≈ 1.6).
    assert abs(sum(speeds) / len(speeds) - 340.0) < 4 * 1.64
    assert {p["integrator.scheme"] for p in a} == {"hht", "newmark"}
    with pytest.raises(dpcs.InvalidError) as e:
        random_points({"speed_kmh": (380.0, 300.0)}, 3)
    assert e.value.field == "speed_kmh"


def test_with_fields_sets_nested_keys_and_names_a_bad_one() -> None:
    base = dpcs.Scenario.default()
    s = with_fields(base, {"speed_kmh": 320.0, "pantographs.1.offset_m": 200.0,
                           "integrator.dt_s": 5e-4})
    d = s.to_dict()
    assert d["speed_kmh"] == 320.0
    assert d["pantographs"][1]["offset_m"] == 200.0
    assert d["integrator"]["dt_s"] == 5e-4
    assert base.speed_kmh == 360.0, "the base is not changed"
    for key, field in [
        ("integrator.no_such_key", "integrator.no_such_key"),
        ("pantographs.5.offset_m", "pantographs.5.offset_m"),
        ("control.delay.max_ms", "control.delay.max_ms"),  # passive base: no control section
    ]:
        with pytest.raises(dpcs.InvalidError) as e:
            with_fields(base, {key: 1.0})
        assert e.value.field == field, (key, e.value)


def test_a_study_gives_one_row_per_point_equal_to_the_direct_runs(tmp_path: Path) -> None:
    base = short_scenario(analysed_spans=2)
    points = [{"speed_kmh": 300.0}, {"speed_kmh": -1.0}, {"speed_kmh": 360.0}]
    seen: list = []
    with ThreadPoolExecutor(max_workers=2) as pool:
        table = run_study(base, points, executor=pool, retries=1,
                          progress=lambda d, t: seen.append((d, t)))
    assert [r["speed_kmh"] for r in table.rows] == [300.0, -1.0, 360.0]
    ok = [r for r in table.rows if r["ok"]]
    assert len(ok) == 2
    # The failed point is kept, with the field named; bad input is not retried.
    (bad,) = table.failures()
    assert bad["speed_kmh"] == -1.0 and bad["error_field"] == "speed_kmh", bad
    assert bad["error_type"] == "OutOfRangeError" and bad["attempts"] == 1
    assert seen[-1] == (3, 3)
    # Each row's statistics are those of the same scenario run directly.
    for row in ok:
        direct = dpcs.Simulation(with_fields(base, {"speed_kmh": row["speed_kmh"]})).run()
        for i, m in enumerate(direct.metrics):
            assert row[f"p{i}_std_n"] == m.std
            assert row[f"p{i}_mean_n"] == m.mean
            assert row[f"p{i}_loss_pct"] == m.loss_pct
        assert row["attempts"] == 1
    # Passive points have no SD reduction column.
    assert "p0_sd_reduction_pct" not in table.columns()
    out = table.to_csv(tmp_path / "study.csv")
    with open(out, newline="") as f:
        back = list(csv.DictReader(f))
    assert len(back) == 3 and float(back[2]["p1_std_n"]) == pytest.approx(ok[1]["p1_std_n"])
    assert [p.name for p in tmp_path.iterdir()] == ["study.csv"], "no temporary file left"


def test_a_controlled_point_gets_its_sd_reduction_against_one_shared_passive_run() -> None:
    control = dpcs.Control(controller="II", gain=[0.0] * 7, delay={"kind": "fixed", "ms": 10.0})
    base = short_scenario(analysed_spans=2, control=control)
    with ThreadPoolExecutor(max_workers=2) as pool:
        table = run_study(base, grid({"control.u_max_n": [50.0, 100.0]}), executor=pool)
    assert all(r["ok"] for r in table.rows), table.failures()
    passive = dpcs.Simulation(base.replace(control=None)).run()
    for row in table.rows:
        for i, m in enumerate(passive.metrics):
            want = 100.0 * (1.0 - row[f"p{i}_std_n"] / m.std)
            assert row[f"p{i}_sd_reduction_pct"] == pytest.approx(want, rel=1e-12)
            assert row[f"p{i}_u_max_abs_n"] == 0.0, "a zero gain commands nothing"
            # A zero gain leaves the passive σ: the reduction is 0 to rounding.
            assert abs(row[f"p{i}_sd_reduction_pct"]) < 1e-9


def test_the_default_executor_runs_points_in_processes() -> None:
    base = short_scenario(analysed_spans=2)
    table = run_study(base, [{"speed_kmh": 330.0}])
    (row,) = table.rows
    assert row["ok"], row
    direct = dpcs.Simulation(with_fields(base, {"speed_kmh": 330.0})).run()
    assert row["p0_std_n"] == direct.metrics[0].std


def test_the_command_line_sweep_gives_the_same_table(tmp_path: Path) -> None:
    """`dpcs sweep FILE --json` (the Rust sweep on threads) and `run_study` (local processes)
    on the same base and grid: the same rows, column for column (`wall_s` aside)."""
    import json
    import os
    import subprocess

    exe = Path(os.environ.get("CARGO_TARGET_DIR", Path(__file__).parents[2] / "target"))
    exe = exe / "release" / "dpcs"
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --bin dpcs)")
    base = short_scenario(analysed_spans=2)
    (tmp_path / "base.json").write_text(base.to_json())
    speeds = [250.0, 300.0, 900.0]  # 900 km/h is beyond the wave speed: a failed row
    (tmp_path / "sweep.toml").write_text(
        'base = "base.json"\nworkers = 2\n[[axis]]\nkey = "speed_kmh"\n'
        f"values = {speeds}\n"
    )
    out = subprocess.run(
        [str(exe), "sweep", str(tmp_path / "sweep.toml"), "--json"],
        capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 1, out.stderr  # one point failed
    cli = json.loads(out.stdout)
    table = run_study(base, grid({"speed_kmh": speeds}))
    assert len(cli) == len(table.rows) == 3
    for c, p in zip(cli, table.rows):
        assert c["speed_kmh"] == p["speed_kmh"]
        assert c["ok"] == p["ok"]
        if not p["ok"]:
            assert c["error_field"] == p["error_field"] == "speed_kmh"
            continue
        stats = [k for k in p if k.startswith("p") and k[1].isdigit()]
        assert len(stats) == 16
        for k in stats:
            assert c[k] == p[k], k
