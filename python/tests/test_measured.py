"""dpcs.compare_measured: a measured trace against a simulated pantograph — the run's own
unfiltered force compares equal, a shifted and a scaled trace give the known differences, a bad
file names the row and the column; the ``dpcs compare`` command gives the same table (a second
entry point); the overlay plot draws both forces. Also the Catenary's ``line`` and
``height_profile`` keys reach the Rust parameters."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dpcs
from dpcs.measured import STATISTICS


def _write_trace(path: Path, x: np.ndarray, f: np.ndarray) -> Path:
    # repr() is the shortest round-trip form: the file holds the record's numbers bit for bit.
    path.write_text("position_m,force_n\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(x, f)))
    return path


def test_own_shifted_and_scaled_traces(
    short_result: dpcs.SimulationResult, tmp_path: Path
) -> None:
    r = short_result
    for p in range(r.n_pantographs):
        x, f = r.x[p], r.contact_force[p]
        own = dpcs.compare_measured(r, p, _write_trace(tmp_path / "own.csv", x, f))
        assert set(own.table) == set(STATISTICS)
        m = r.metrics[p]
        assert own.table["std"]["simulated"] == m.std
        assert own.table["mean"]["simulated"] == m.mean
        for name in STATISTICS:
            assert abs(own.difference(name)) < 1e-9, name
        assert np.max(np.abs(own.simulated_n - own.measured_n)) < 1e-9
        assert own.position_m.shape == own.simulated_n.shape

        shifted = dpcs.compare_measured(r, p, _write_trace(tmp_path / "s.csv", x, f + 10.0))
        for name in ("mean", "max", "min", "stat_max", "stat_min"):
            assert shifted.difference(name) == pytest.approx(10.0, abs=1e-8), name
        assert abs(shifted.difference("std")) < 1e-8
        scaled = dpcs.compare_measured(r, p, _write_trace(tmp_path / "k.csv", x, 1.2 * f))
        for name in ("mean", "std", "max", "min", "stat_max", "stat_min"):
            sim = scaled.table[name]["simulated"]
            assert scaled.difference(name) == pytest.approx(0.2 * sim, rel=1e-9), name


def test_bad_traces_name_row_and_column(
    short_result: dpcs.SimulationResult, tmp_path: Path
) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("position_m,force_n\n0,150\n1,oops\n")
    with pytest.raises(dpcs.InvalidError) as e:
        dpcs.compare_measured(short_result, 0, bad)
    assert e.value.field == "trace"
    assert "row 2 (line 3), column force_n" in str(e.value)
    short = _write_trace(tmp_path / "short.csv", np.array([0.0, 10.0]), np.array([1.0, 1.0]))
    with pytest.raises(dpcs.InvalidError, match="must cover"):
        dpcs.compare_measured(short_result, 0, short)
    with pytest.raises(dpcs.OutOfRangeError):
        dpcs.compare_measured(short_result, 7, short)


def _dpcs_bin() -> Path:
    env = os.environ.get("DPCS_BIN")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", Path(__file__).parents[2] / "target"))
    return target / "release" / "dpcs"


def test_the_command_line_compares_the_same(
    short_sim: dpcs.Simulation, short_result: dpcs.SimulationResult, tmp_path: Path
) -> None:
    exe = _dpcs_bin()
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --bin dpcs, or set DPCS_BIN)")
    scenario = tmp_path / "s.json"
    scenario.write_text(short_sim.scenario.to_json())
    r = short_result
    trace = _write_trace(tmp_path / "t.csv", r.x[1], 0.9 * r.contact_force[1] + 3.0)
    out = subprocess.run(
        [str(exe), "compare", str(scenario), str(trace), "--pantograph", "1", "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    cli = {s["statistic"]: s for s in json.loads(out.stdout)["statistics"]}
    py = dpcs.compare_measured(r, 1, trace)
    for name in STATISTICS:
        assert cli[name]["measured"] == py.table[name]["measured"], name
        assert cli[name]["simulated"] == py.table[name]["simulated"], name
    bad = tmp_path / "bad.csv"
    bad.write_text("position_m\n1\n")
    run = subprocess.run([str(exe), "compare", str(scenario), str(bad)], capture_output=True, text=True)
    assert run.returncode == 2
    assert "missing column 'force_n'" in run.stderr


def test_the_overlay_plot_draws_both(short_result: dpcs.SimulationResult, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import dpcs.plot

    r = short_result
    c = dpcs.compare_measured(r, 0, _write_trace(tmp_path / "o.csv", r.x[0], r.contact_force[0]))
    ax = dpcs.plot.measured_comparison(c)
    lines = ax.get_lines()
    assert len(lines) == 2
    assert np.array_equal(lines[0].get_ydata(), c.simulated_n)
    assert np.array_equal(lines[1].get_ydata(), c.measured_n)


def test_catenary_line_and_profile_reach_the_parameters(tmp_path: Path) -> None:
    line = tmp_path / "line.csv"
    line.write_text(
        "span,span_length_m,dropper_x_m\n"
        + "".join(f"1,50,{x}\n" for x in (4.5, 25.0, 45.5))
        + "".join(f"2,60,{x}\n" for x in (4.5, 20.0, 40.0, 55.5))
    )
    profile = tmp_path / "profile.csv"
    profile.write_text("x_m,z_m\n0,0\n110,0.011\n")
    p = dpcs.Catenary(line=line, height_profile=profile).params()
    assert p["n_spans"] == 2
    assert p["span_lengths"] == [50.0, 60.0]
    assert p["span_droppers"] == [[4.5, 25.0, 45.5], [4.5, 20.0, 40.0, 55.5]]
    # z = x/10⁴ interpolated at the stations (span 2 starts at 50 m).
    want = [[x * 1e-4 for x in (4.5, 25.0, 45.5)], [(50 + x) * 1e-4 for x in (4.5, 20.0, 40.0, 55.5)]]
    np.testing.assert_allclose(np.concatenate(p["height_offsets"]), np.concatenate(want), atol=1e-15)
    line.write_text("span,span_length_m,dropper_x_m\n1,50,4.5\n1,50,60\n")
    with pytest.raises(dpcs.InvalidError) as e:
        dpcs.Catenary(line=line).params()
    assert e.value.field == "catenary.line"
    assert "row 2 (line 3), column dropper_x_m" in str(e.value)
