"""Controlled runs from Python: the closed loop of a scenario's `control` section, the control
force it applies, and the same numbers as the root package's `run_scenario` (`dpcs run`)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import dpcs
from conftest import short_scenario

REPO = Path(__file__).resolve().parents[2]


def controlled_short() -> dpcs.Scenario:
    """The short passage with Controller I (a design of about a second) against an undelayed
    actuator, |u| ≤ 100 N, robust estimator, 10 % packet loss (the section's defaults)."""
    return short_scenario(control=dpcs.Control(controller="I", delay={"kind": "none"}))


@pytest.fixture(scope="module")
def controlled_sim() -> dpcs.Simulation:
    sim = dpcs.Simulation(controlled_short())
    sim.run()
    return sim


def test_control_force_shape_dtype_and_bound(
    controlled_sim: dpcs.Simulation, short_result: dpcs.SimulationResult
) -> None:
    r = controlled_sim.result()
    assert controlled_sim.is_controlled and controlled_sim.u_max_n == 100.0
    u = r.control_force
    assert u.dtype == np.float64 and u.flags.c_contiguous
    assert u.shape == r.contact_force.shape == (2, r.steps + 1)
    assert np.all(np.isfinite(u))
    assert np.max(np.abs(u)) <= 100.0
    # It acts: both actuators push, and the report's |u|max is the recorded one.
    for p, entry in enumerate(r.control["pantographs"]):
        assert np.max(np.abs(u[p])) > 1.0
        assert entry["u_max_abs_n"] == pytest.approx(np.max(np.abs(u[p])), rel=1e-12)
        assert entry["commands"] > 0 and len(entry["design"]["gain"]) == 7
    assert short_result.control is None and np.all(short_result.control_force == 0.0)


def test_control_lowers_the_contact_force_sd(
    controlled_sim: dpcs.Simulation, short_result: dpcs.SimulationResult
) -> None:
    """The seed paper's claim at 360 km/h: the active pantographs' σ is below the passive ones'
    (each over its own passage), while the mean force is kept (integral action on F − F_r).
    At the measured size for this set-up (Controller I, no delay, 12 spans): LP 7.6 %, TP
    22.1 %, the means within 1.3 N; ±0.5 points for other machines' round-off."""
    active = controlled_sim.result()
    eta = [dpcs.sd_reduction_pct(short_result.metrics[p].std, active.metrics[p].std) for p in range(2)]
    assert eta == pytest.approx([7.58, 22.07], abs=0.5), eta
    for p in range(2):
        assert active.metrics[p].mean == pytest.approx(short_result.metrics[p].mean, abs=2.0)


def _dpcs_binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "dpcs"


def test_same_numbers_as_rust_run_scenario(
    controlled_sim: dpcs.Simulation, tmp_path: Path
) -> None:
    """`dpcs run FILE.json --json` (the root package's run_scenario) on the JSON the Python
    object writes: every metric and loop figure to 1e-12 relative."""
    exe = _dpcs_binary()
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --bin dpcs)")
    path = tmp_path / "controlled.json"
    path.write_text(controlled_short().to_json())
    out = subprocess.run(
        [str(exe), "run", str(path), "--json"], check=True, capture_output=True, text=True,
        timeout=600,
    )
    rust = json.loads(out.stdout)
    ours = controlled_sim.result()
    assert rust["steps"] == ours.steps
    for p, entry in enumerate(rust["pantographs"]):
        mine = ours.metrics[p].to_dict()
        for k, v in entry["metrics"].items():
            assert mine[k] == pytest.approx(v, rel=1e-12, abs=1e-12), (p, k)
    for theirs, mine in zip(rust["control"]["pantographs"], ours.control["pantographs"]):
        assert mine["design"]["gain"] == theirs["design"]["gain"]
        for k in ("reference_force_n", "u_max_abs_n", "saturated_commands", "commands"):
            assert mine[k] == pytest.approx(theirs[k], rel=1e-12), k
        np.testing.assert_allclose(mine["estimation_rmse"], theirs["estimation_rmse"], rtol=1e-12)


def test_chunked_and_step_by_step_controlled_runs_agree(controlled_sim: dpcs.Simulation) -> None:
    sim = dpcs.Simulation(controlled_short())
    for _ in range(9):
        sim.step(113)
    sim.run()
    np.testing.assert_array_equal(sim.result().control_force, controlled_sim.result().control_force)
    np.testing.assert_array_equal(sim.result().contact_force, controlled_sim.result().contact_force)


def test_controlled_run_log_has_the_loop_topics(tmp_path: Path) -> None:
    reader = pytest.importorskip("mcap.reader")
    out = tmp_path / "ctl.mcap"
    scenario = controlled_short().replace(recording=dpcs.Recording(decimation=50))
    r = dpcs.Simulation(scenario).run(mcap=out)
    with open(out, "rb") as f:
        counts: dict[str, int] = {}
        for _, channel, _ in reader.make_reader(f).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    for prefix in ("/lp", "/tp"):
        for topic in ("control", "estimate", "measurement", "contact_force"):
            assert counts.get(f"{prefix}/{topic}", 0) > 0, (prefix, topic)
    assert counts["/lp/contact_force"] == r.steps // 50 + 1


def test_bad_control_values_name_the_field() -> None:
    with pytest.raises(dpcs.OutOfRangeError, match="control.u_max_n") as e:
        dpcs.Simulation(short_scenario(control=dpcs.Control(u_max_n=-1.0)))
    assert e.value.field == "control.u_max_n"
    with pytest.raises(dpcs.InvalidError, match="unknown field `gains`"):
        dpcs.Control(gains=[0.0] * 7)


def _messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """Every message of a run log as (log time ns, raw payload bytes), per topic."""
    reader_mod = pytest.importorskip("mcap.reader")
    out: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as f:
        for _, channel, message in reader_mod.make_reader(f).iter_messages(log_time_order=False):
            out.setdefault(channel.topic, []).append((message.log_time, bytes(message.data)))
    return out


def test_cli_and_python_runs_are_bit_identical(tmp_path: Path) -> None:
    """The same controlled scenario (10 % packet loss: the sensor generator is exercised) run by
    `dpcs run --mcap` and by `Simulation.run(mcap=...)`: every logged message is the same bytes
    (serde_json writes the shortest round-tripping decimal, so equal text is equal f64 bits; the
    run's wall time excepted), the
    Python arrays equal the CLI's logged contact force exactly, and the reports agree exactly
    (the design's solve time excepted)."""
    exe = _dpcs_binary()
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --bin dpcs)")
    scenario = controlled_short().replace(recording=dpcs.Recording(decimation=7))
    path = tmp_path / "controlled.json"
    path.write_text(scenario.to_json())
    cli_log, py_log = tmp_path / "cli.mcap", tmp_path / "py.mcap"
    out = subprocess.run(
        [str(exe), "run", str(path), "--json", "--mcap", str(cli_log)],
        check=True, capture_output=True, text=True, timeout=600,
    )
    rust = json.loads(out.stdout)
    ours = dpcs.Simulation(scenario).run(mcap=py_log)

    cli, py = _messages(cli_log), _messages(py_log)
    assert set(cli) == set(py) and "/lp/contact_force" in cli
    for topic in cli:
        assert len(cli[topic]) == len(py[topic]), topic
        for k, (a, b) in enumerate(zip(cli[topic], py[topic])):
            if topic == "/run/metrics":
                # The one non-numerical field: each run's own wall time.
                a, b = ((t, {**json.loads(d), "wall_s": None}) for t, d in (a, b))
            assert a == b, (topic, k)
    for p, prefix in enumerate(("/lp", "/tp")):
        logged = [json.loads(d)["force_n"] for _, d in cli[f"{prefix}/contact_force"]]
        assert logged == ours.contact_force[p, ::7].tolist(), prefix
    assert rust["steps"] == ours.steps
    for p, entry in enumerate(rust["pantographs"]):
        assert entry["metrics"] == ours.metrics[p].to_dict(), p
    for theirs, mine in zip(rust["control"]["pantographs"], ours.control["pantographs"]):
        untimed = [{k: v for k, v in d["design"].items() if k != "solve_s"} for d in (mine, theirs)]
        assert untimed[0] == untimed[1] and "gain" in untimed[0]
        for k in ("reference_force_n", "u_max_abs_n", "saturated_commands", "commands",
                  "estimation_rmse"):
            assert mine[k] == theirs[k], k


def test_a_checkpoint_of_a_controlled_run_resumes_bit_identically() -> None:
    """`Simulation.checkpoint()` mid-run (random time-varying delay, packet loss, learning
    feedforward) and `Simulation.resume` on a freshly built simulation: the same contact and
    control forces, bit for bit, as the run that was not interrupted."""
    scenario = short_scenario(
        control=dpcs.Control(
            controller="I",
            delay={"kind": "time_varying", "min_ms": 0.0, "max_ms": 20.0},
            feedforward={},
        )
    )
    whole = dpcs.Simulation(scenario).run()
    first = dpcs.Simulation(scenario)
    first.step(1500)
    text = first.checkpoint()
    json.loads(text)  # plain JSON, storable as it is
    resumed = dpcs.Simulation.resume(scenario, text)
    assert resumed.step_index == 1500
    r = resumed.run()
    assert np.array_equal(r.contact_force, whole.contact_force)
    assert np.array_equal(r.control_force, whole.control_force)
    assert [m.std for m in r.metrics] == [m.std for m in whole.metrics]
    # A checkpoint of another scenario is refused, naming the field.
    other = short_scenario(catenary=dpcs.Catenary(n_spans=14))
    with pytest.raises(dpcs.InvalidError) as e:
        dpcs.Simulation.resume(other, text)
    assert "checkpoint" in str(e.value)
