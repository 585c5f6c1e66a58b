"""Simulation from Python: shapes and dtypes, the Rust example's numbers, step-by-step use,
run_many, Ctrl-C, the GIL, errors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import dpcs
from conftest import short_scenario

REPO = Path(__file__).resolve().parents[2]


def test_result_shapes_and_dtypes(short_sim: dpcs.Simulation, short_result: dpcs.SimulationResult) -> None:
    r = short_result
    n = sim_steps = short_sim.n_steps
    assert r.steps == sim_steps and r.time.shape == (n + 1,)
    stages = len(dpcs.Pantograph().params()["stages"])
    for name, shape in [
        ("x", (2, n + 1)),
        ("contact_force", (2, n + 1)),
        ("control_force", (2, n + 1)),
        ("displacement", (2, stages, n + 1)),
        ("velocity", (2, stages, n + 1)),
        ("field_time", (n + 1,)),
        ("support_x", (13,)),
        ("uplift", (13, n + 1)),
        ("dropper_force", (0, n + 1)),
    ]:
        a = getattr(r, name)
        assert a.dtype == np.float64, name
        assert a.shape == shape, (name, a.shape)
        assert a.flags.c_contiguous, name
    # Time on the 1 ms grid; the pantographs move at 100 m/s, 150 m apart.
    np.testing.assert_allclose(np.diff(r.time), 1e-3, rtol=1e-9)
    np.testing.assert_allclose(r.x[0] - r.x[1], 150.0, atol=1e-9)
    np.testing.assert_allclose(np.diff(r.x[0]), 0.1, rtol=1e-9)
    assert np.all(r.control_force == 0.0)
    assert len(r.metrics) == 2 and r.sample_rate_hz == pytest.approx(1000.0)


def test_metrics_agree_with_an_independent_scipy_computation(
    short_result: dpcs.SimulationResult,
) -> None:
    """A second path that shares no code with the Rust metrics: scipy's Butterworth design and
    forward-backward filter (4th order, 20 Hz, odd extension at the ends, each section started
    in its steady state — the conventions of dpcs-core's metrics::lowpass) and numpy statistics
    over the same window (σ with N − 1, loss of contact on the unfiltered force), and numpy's
    maximum of the support uplift in the section. Agreement measured ≤ 5e-11 relative (the two
    pad the ends differently; the trailing pantograph's window starts nearest the record's
    start)."""
    signal = pytest.importorskip("scipy.signal", reason="scipy not installed (requirements-dev.txt)")
    r = short_result
    fs = 1.0 / (r.time[1] - r.time[0])
    sos = signal.butter(4, 20.0, fs=fs, output="sos")
    for p, m in enumerate(r.metrics):
        w = r.window(p)
        raw = r.contact_force[p]
        filtered = signal.sosfiltfilt(sos, raw, padtype="odd", padlen=min(2000, len(raw) - 1))
        x = filtered[w]
        mean, std = x.mean(), x.std(ddof=1)
        ours = {
            "mean": mean,
            "std": std,
            "stat_max": mean + 3 * std,
            "stat_min": mean - 3 * std,
            "max": x.max(),
            "min": x.min(),
            "loss_pct": 100.0 * np.count_nonzero(raw[w] <= 0.0) / len(raw[w]),
        }
        for k, v in ours.items():
            assert getattr(m, k) == pytest.approx(v, rel=1e-9, abs=1e-9), (p, k)
        inside = (r.support_x >= r.section[0] - 1e-9) & (r.support_x <= r.section[1] + 1e-9)
        assert m.uplift_max_mm == pytest.approx(1e3 * r.uplift[inside, w].max(), rel=1e-12)
    # Physically sensible: mean near the static + aerodynamic uplift (SSS400+, 360 km/h).
    assert 100.0 < r.metrics[0].mean < 250.0


def _example_binary() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return target / "release" / "examples" / "double_pantograph"


def test_same_numbers_as_the_rust_example() -> None:
    """The compiled `double_pantograph` example (built by `cargo test --release`, which
    scripts/test.sh runs first) on its default set-up with 16 spans at 360 km/h, against
    Scenario(catenary=Catenary(n_spans=16)) run from Python: every metric to 1e-12 relative."""
    exe = _example_binary()
    if not exe.exists():
        pytest.skip(f"{exe} not built (cargo build --release --example double_pantograph)")
    ours_run = dpcs.Simulation(dpcs.Scenario(catenary=dpcs.Catenary(n_spans=16))).run()
    out = subprocess.run(
        [str(exe), "--json", "--speeds", "360", "--spans", "16"],
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    run = json.loads(out.stdout)["runs"][0]
    assert run["steps"] == ours_run.steps
    for p, key in enumerate(("lp", "tp")):
        ours = ours_run.metrics[p].to_dict()
        for k, v in run[key].items():
            assert ours[k] == pytest.approx(v, rel=1e-12, abs=1e-12), (key, k)


def test_step_by_step_equals_run(short_result: dpcs.SimulationResult) -> None:
    sim = dpcs.Simulation(short_scenario())
    t = 0.0
    for _ in range(7):
        t = sim.step(37)
    assert sim.step_index == 259 and t == pytest.approx(0.259)
    np.testing.assert_array_equal(sim.contact_force, short_result.contact_force[:, 259])
    r = sim.result()
    assert r.metrics == [] and r.time.shape == (260,)
    np.testing.assert_array_equal(r.contact_force, short_result.contact_force[:, :260])
    np.testing.assert_array_equal(r.displacement, short_result.displacement[:, :, :260])
    sim.run()
    np.testing.assert_array_equal(sim.result().contact_force, short_result.contact_force)
    assert sim.result().metrics == short_result.metrics


def test_two_step_threads_give_the_same_run_to_the_bit(short_result: dpcs.SimulationResult) -> None:
    sim = dpcs.Simulation(short_scenario(integrator=dpcs.Integrator(step_threads=2)))
    sim.run()
    r = sim.result()
    np.testing.assert_array_equal(r.contact_force, short_result.contact_force)
    np.testing.assert_array_equal(r.displacement, short_result.displacement)
    assert r.metrics == short_result.metrics
    with pytest.raises(dpcs.OutOfRangeError, match="integrator.step_threads"):
        dpcs.Simulation(short_scenario(integrator=dpcs.Integrator(step_threads=3)))


def test_actuator_forces_step_by_step() -> None:
    sim = dpcs.Simulation(short_scenario())
    sim.step(100, actuator_forces=[20.0, -10.0])
    r = sim.result()
    np.testing.assert_array_equal(r.control_force[:, 1:], [[20.0] * 100, [-10.0] * 100])
    passive = dpcs.Simulation(short_scenario())
    passive.step(100)
    # 20 N more push on the leading pantograph raises its contact force (statics: +20 N).
    assert sim.contact_force[0] > passive.contact_force[0] + 5.0
    with pytest.raises(dpcs.InvalidError, match="2 pantographs"):
        sim.step(1, actuator_forces=[1.0])
    with pytest.raises(dpcs.NonFiniteError, match="not finite"):
        sim.step(1, actuator_forces=[1.0, float("nan")])


def test_progress_callback() -> None:
    seen: list[tuple[int, int]] = []
    sim = dpcs.Simulation(short_scenario())
    sim.step(sim.n_steps - 450)
    sim.run(progress=lambda done, total: seen.append((done, total)))
    total = sim.n_steps
    assert [d for d, _ in seen] == [total - 250, total - 50, total]
    assert all(t == total for _, t in seen)


def test_run_many_equals_single_runs(short_result: dpcs.SimulationResult) -> None:
    scenarios = [short_scenario(), short_scenario(speed_kmh=300.0)]
    results = dpcs.run_many(scenarios, threads=2)
    np.testing.assert_array_equal(results[0].contact_force, short_result.contact_force)
    assert results[0].metrics == short_result.metrics
    assert results[1].metrics == dpcs.Simulation(scenarios[1]).run().metrics
    assert results[1].steps > results[0].steps  # slower train, longer passage


def test_run_many_reports_errors() -> None:
    with pytest.raises(dpcs.OutOfRangeError, match="passage.analysed_spans"):
        dpcs.run_many([short_scenario(), short_scenario(analysed_spans=50)])
    with pytest.raises(dpcs.InvalidError, match="section"):
        dpcs.run_many([short_scenario(analysed_spans=12)])


def _interrupt_at(step: int, sent_at: list) -> object:
    """A progress callback that sends this process SIGINT once the run has reached `step`:
    Ctrl-C at a known point of the run, not after a time a fast machine would outrun."""

    def progress(done: int, total: int) -> None:
        if done >= step and not sent_at:
            sent_at.append(done)
            os.kill(os.getpid(), signal.SIGINT)

    return progress


@pytest.mark.usefixtures("python_sigint")
def test_ctrl_c_interrupts_a_run_which_can_continue(short_result: dpcs.SimulationResult) -> None:
    sim = dpcs.Simulation(short_scenario())
    sent_at: list = []
    with pytest.raises(KeyboardInterrupt):
        sim.run(_interrupt_at(1000, sent_at))
    assert sim.step_index == sent_at[0] == 1000 < sim.n_steps
    sim.run()
    np.testing.assert_array_equal(sim.result().contact_force, short_result.contact_force)


@pytest.mark.usefixtures("python_sigint")
def test_ctrl_c_interrupts_run_many(tmp_path: Path) -> None:
    """Ctrl-C from the batch's first progress report (no run finished yet) cancels the batch:
    no run gets a finished log, the ones under way leave partial logs, the rest never start."""
    logs = [tmp_path / f"run{i}.mcap" for i in range(4)]
    batch = [short_scenario(recording=dpcs.Recording(mcap=str(p), decimation=50)) for p in logs]
    reports: list = []
    sent_at: list = []
    interrupt = _interrupt_at(0, sent_at)

    def progress(done: int, total: int) -> None:
        reports.append((done, total))
        interrupt(done, total)

    with pytest.raises(KeyboardInterrupt):
        dpcs.run_many(batch, threads=2, progress=progress)
    assert reports == [(0, 4)]
    assert not any(p.exists() for p in logs), "a cancelled run finished its log"
    partial = sorted(tmp_path.glob("*.partial.mcap"))
    assert len(partial) <= 2, partial  # at most the two runs under way
    assert not list(tmp_path.glob("*.tmp*"))


def test_run_many_reports_progress_and_refuses_zero_threads() -> None:
    batch = [short_scenario(catenary=dpcs.Catenary(n_spans=10, element_length_m=1.0),
                            analysed_spans=2)] * 3
    reports: list = []
    dpcs.run_many(batch, threads=2, progress=lambda done, total: reports.append((done, total)))
    assert reports[0] == (0, 3) and reports[-1] == (3, 3)
    assert [d for d, _ in reports] == sorted({d for d, _ in reports})  # each count once, rising
    with pytest.raises(dpcs.OutOfRangeError, match="threads") as e:
        dpcs.run_many(batch, threads=0)
    assert e.value.field == "threads"  # type: ignore[attr-defined]


def test_gil_released_during_run() -> None:
    """Another Python thread runs while the Rust chunks step, and only then. With a switch
    interval of 1000 s no thread ever takes the GIL from a holder, so the counting thread can
    tick only while the GIL is released: between two progress reports (one chunk in Rust) its
    count rises, and during Python work inside a report it cannot (the control: it would rise
    there too if the measure could not tell a held GIL from a released one)."""
    sim = dpcs.Simulation(short_scenario())
    ticks = 0
    stop = threading.Event()

    def count() -> None:
        nonlocal ticks
        while not stop.is_set():
            ticks += 1
            stop.wait(1e-4)  # releases the GIL between ticks, so the main thread can take it

    seen: list = []
    held: list = []

    def progress(done: int, total: int) -> None:
        before = ticks
        sum(i * i for i in range(20_000))  # Python work holding the GIL
        held.append(ticks - before)
        seen.append(ticks)

    previous = sys.getswitchinterval()
    th = threading.Thread(target=count)
    sys.setswitchinterval(1000.0)
    try:
        th.start()
        sim.run(progress)
    finally:
        stop.set()
        th.join()
        sys.setswitchinterval(previous)
    assert len(seen) == sim.n_steps // 200 + (sim.n_steps % 200 > 0)
    assert set(held) == {0}, held
    rises = sum(b > a for a, b in zip(seen, seen[1:]))
    assert rises > 0, seen


def test_run_many_is_bit_identical_on_one_and_two_threads() -> None:
    """The same batch on one worker thread and on two: every record and metric equal to the bit
    (each run owns its model, state and loop; nothing is shared between threads)."""
    batch = [
        short_scenario(
            analysed_spans=2,
            catenary=dpcs.Catenary(n_spans=10, element_length_m=1.0),
            speed_kmh=v,
        )
        for v in (300.0, 330.0, 360.0)
    ]
    one = dpcs.run_many(batch, threads=1)
    two = dpcs.run_many(batch, threads=2)
    assert len(one) == len(two) == 3
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a.time, b.time)
        np.testing.assert_array_equal(a.contact_force, b.contact_force)
        np.testing.assert_array_equal(a.displacement, b.displacement)
        assert [m.to_dict() for m in a.metrics] == [m.to_dict() for m in b.metrics]
    # The speeds differ, so the runs do: the comparison is not between copies of one record.
    assert one[0].metrics[0].std != one[2].metrics[0].std
