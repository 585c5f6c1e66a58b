"""dpcs.series: the recorded series as tables — equal to the result arrays, equal bit for bit to
``dpcs run FILE --series DIR`` (the Rust writer, a second entry point), Parquet round trip."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dpcs
from dpcs.series import frames, write_series

from conftest import short_scenario

pd = pytest.importorskip("pandas")


def test_frames_hold_the_result_arrays(short_result: dpcs.SimulationResult) -> None:
    f = frames(short_result)
    assert set(f) == {"pantographs", "supports", "positions"}
    p = f["pantographs"]
    r = short_result
    assert np.array_equal(p["time_s"].to_numpy(), r.time)
    stages = r.displacement.shape[1]
    assert p.shape == (r.time.size, 1 + r.n_pantographs * (3 + 2 * stages))
    for i in range(r.n_pantographs):
        assert np.array_equal(p[f"p{i}_contact_force_n"].to_numpy(), r.contact_force[i])
        assert np.array_equal(p[f"p{i}_x_m"].to_numpy(), r.x[i])
        for k in range(stages):
            assert np.array_equal(p[f"p{i}_stage{k}_velocity_m_s"].to_numpy(), r.velocity[i, k])
    s = f["supports"]
    assert s.shape == (r.field_time.size, 1 + r.uplift.shape[0])
    assert np.array_equal(s["support3_uplift_m"].to_numpy(), r.uplift[3])
    assert list(f["positions"]["x_m"]) == list(r.support_x)


def _read(path: Path) -> tuple:
    """Header and values of a numeric CSV, parsed by Python's (correctly rounded) float()."""
    import csv

    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array([[float(c) for c in r] for r in rows[1:]])


def _dpcs_bin() -> Path:
    env = os.environ.get("DPCS_BIN")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", Path(__file__).parents[2] / "target"))
    return target / "release" / "dpcs"


def test_the_command_line_writes_the_same_numbers(tmp_path: Path) -> None:
    exe = _dpcs_bin()
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --bin dpcs, or set DPCS_BIN)")
    base = short_scenario(analysed_spans=2, output=dpcs.Output(droppers=True))
    (tmp_path / "base.json").write_text(base.to_json())
    out = subprocess.run(
        [str(exe), "run", str(tmp_path / "base.json"), "--series", str(tmp_path / "cli")],
        capture_output=True, text=True, timeout=600,
    )
    assert out.returncode == 0, out.stderr
    result = dpcs.Simulation(base).run()
    written = result.write_series(tmp_path / "py")
    assert sorted(p.name for p in written) == [
        "droppers.csv", "pantographs.csv", "positions.csv", "supports.csv",
    ]
    for name in ["pantographs.csv", "supports.csv", "droppers.csv"]:
        cli_cols, cli = _read(tmp_path / "cli" / name)
        py_cols, py = _read(tmp_path / "py" / name)
        assert cli_cols == py_cols, name
        assert cli.shape == py.shape, name
        # Bit for bit: the same run through the CLI and through Python, both written in
        # round-trip form.
        assert np.array_equal(cli, py), name
    cols, cli_f = _read(tmp_path / "cli" / "pantographs.csv")
    assert np.array_equal(cli_f[:, cols.index("p1_contact_force_n")], result.contact_force[1])
    pos = pd.read_csv(tmp_path / "cli" / "positions.csv")
    supports = pos[pos["kind"] == "support"]
    assert np.array_equal(supports["x_m"].to_numpy(), result.support_x)
    assert (pos["kind"] == "dropper").sum() == result.dropper_force.shape[0]


def test_parquet_round_trip_and_bad_format(
    tmp_path: Path, short_result: dpcs.SimulationResult
) -> None:
    pytest.importorskip("pyarrow")
    files = write_series(short_result, tmp_path, format="parquet")
    f = frames(short_result)
    for path in files:
        back = pd.read_parquet(path)
        assert back.equals(f[path.stem]), path.name
    with pytest.raises(dpcs.InvalidError) as e:
        write_series(short_result, tmp_path, format="xlsx")
    assert e.value.field == "format"
    assert not list(tmp_path.glob(".*.tmp"))
