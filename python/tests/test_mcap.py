"""`Simulation.run(mcap=...)`: the root package's MCAP run log, finished or left partial.

The content is read back with the independent Python `mcap` reader (test extra) and compared
with the in-memory record of the same run."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

import dpcs
from conftest import short_scenario

MAGIC = b"\x89MCAP0\r\n"


def _is_complete_mcap(path: Path) -> bool:
    data = path.read_bytes()
    return data.startswith(MAGIC) and data.endswith(MAGIC)


def _read(path: Path) -> tuple[dict, dict]:
    """Messages per topic (decoded JSON, in log order) and the metadata records."""
    reader_mod = pytest.importorskip("mcap.reader")
    topics: dict[str, list] = {}
    with open(path, "rb") as f:
        reader = reader_mod.make_reader(f)
        for _, channel, message in reader.iter_messages(log_time_order=True):
            topics.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data))
            )
    with open(path, "rb") as f:
        metadata = {m.name: dict(m.metadata) for m in reader_mod.make_reader(f).iter_metadata()}
    return topics, metadata


def test_finished_run_log_holds_the_record(tmp_path: Path) -> None:
    scenario = short_scenario(recording=dpcs.Recording(decimation=10))
    out = tmp_path / "run.mcap"
    r = dpcs.Simulation(scenario).run(mcap=out)
    assert r.mcap == out and out.exists() and _is_complete_mcap(out)
    assert not (tmp_path / "run.partial.mcap").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["run.mcap"]  # no temporary left
    topics, metadata = _read(out)
    assert metadata["dpcs.status"]["status"] == "finished"
    assert dpcs.Scenario.from_json(metadata["dpcs.scenario"]["json"]) == scenario
    n = r.steps // 10 + 1  # steps 0, 10, 20, … (initial state included)
    for prefix, p in (("/lp", 0), ("/tp", 1)):
        msgs = topics[f"{prefix}/contact_force"]
        assert len(msgs) == n
        force = np.array([m["force_n"] for _, m in msgs])
        np.testing.assert_array_equal(force, r.contact_force[p, ::10])
        t = np.array([lt for lt, _ in msgs]) * 1e-9
        np.testing.assert_allclose(t, r.time[::10], atol=1e-9)
        states = topics[f"{prefix}/state"]
        np.testing.assert_array_equal(
            [s["displacement_m"] for _, s in states], r.displacement[p][:, ::10].T
        )
    assert len(topics["/catenary/uplift"]) == n
    (_, m), = topics["/run/metrics"]
    assert m["steps"] == r.steps
    for entry, ours in zip(m["pantographs"], r.metrics):
        assert entry["metrics"]["std"] == ours.std


def test_scenario_recording_path_is_used(tmp_path: Path) -> None:
    out = tmp_path / "from_scenario.mcap"
    scenario = short_scenario(recording=dpcs.Recording(mcap=str(out), decimation=100))
    sim = dpcs.Simulation(scenario)
    sim.step(sim.n_steps - 300)
    r = sim.run()
    assert r.mcap == out and _is_complete_mcap(out)
    # Without a log, no path.
    assert dpcs.Simulation(short_scenario()).run().mcap is None


@pytest.mark.usefixtures("python_sigint")
def test_interrupted_run_leaves_a_partial_log(tmp_path: Path) -> None:
    """Ctrl-C at a known step (sent by the progress callback after the second chunk, so no
    timer races the run): the log is left partial, holding every step up to there."""
    out = tmp_path / "run.mcap"
    sim = dpcs.Simulation(short_scenario())
    sent_at = []

    def interrupt(done: int, total: int) -> None:
        if done >= 400 and not sent_at:
            sent_at.append(done)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt) as e:
        sim.run(interrupt, mcap=out)
    partial = tmp_path / "run.partial.mcap"
    assert e.value.mcap == partial  # type: ignore[attr-defined]
    assert sim.step_index == sent_at[0] == 400
    assert not out.exists() and _is_complete_mcap(partial)
    topics, metadata = _read(partial)
    assert metadata["dpcs.status"]["status"] == "aborted"
    assert metadata["dpcs.status"]["reason"].startswith("stopped at step 400")
    assert len(topics["/lp/contact_force"]) == sim.step_index + 1
    assert "/run/metrics" not in topics


# A child interpreter that runs the short passage, says when stepping has begun, and (with
# "catch") reports how it stopped; SIGTERM comes from the parent, a real signal to a real process.
# After saying so the child waits on its stdin, which the parent never writes: SIGTERM arrives
# while the run is at a known step (200), whatever the speed of the machine.
_SIGTERM_CHILD = """
import sys
import dpcs
from conftest import short_scenario

sim = dpcs.Simulation(short_scenario())
told = []
def progress(done, total):
    if not told:
        told.append(done)
        print("stepping", done, flush=True)
        sys.stdin.readline()
if sys.argv[2] == "catch":
    try:
        sim.run(progress, mcap=sys.argv[1])
    except dpcs.Terminated as e:
        print("terminated", sim.step_index, e.mcap, e.code, flush=True)
        raise
else:
    sim.run(progress, mcap=sys.argv[1])
print("finished", flush=True)
"""


@pytest.mark.parametrize("mode", ["catch", "uncaught"])
def test_sigterm_to_a_python_run_leaves_a_partial_log_and_exit_143(
    tmp_path: Path, mode: str
) -> None:
    import subprocess
    import sys

    out = tmp_path / "term.mcap"
    child = subprocess.Popen(
        [sys.executable, "-c", _SIGTERM_CHILD, str(out), mode],
        cwd=Path(__file__).parent,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert child.stdout is not None
    assert child.stdout.readline().split() == ["stepping", "200"]
    child.send_signal(signal.SIGTERM)
    stdout, stderr = child.communicate(timeout=120)
    assert child.returncode == 143, stderr
    assert "finished" not in stdout
    partial = tmp_path / "term.partial.mcap"
    assert not out.exists() and _is_complete_mcap(partial)
    topics, metadata = _read(partial)
    assert metadata["dpcs.status"]["status"] == "aborted"
    assert "terminated by SIGTERM" in metadata["dpcs.status"]["reason"]
    if mode == "catch":
        word, step, path, code = stdout.split()
        assert (word, path, code) == ("terminated", str(partial), "143")
        # Every step up to where it stopped is in the log, and it stopped where it waited.
        assert len(topics["/lp/contact_force"]) == int(step) + 1
        assert int(step) == 200
    assert not list(tmp_path.glob("*.tmp*")), list(tmp_path.iterdir())


def test_failing_run_names_its_partial_log(tmp_path: Path) -> None:
    # A divergence limit below the static sag stops the run at once (error names the limit).
    scenario = short_scenario(integrator=dpcs.Integrator(divergence_limit_m=0.01))
    out = tmp_path / "bad.mcap"
    with pytest.raises(dpcs.DivergedError) as e:
        dpcs.Simulation(scenario).run(mcap=out)
    partial = tmp_path / "bad.partial.mcap"
    assert e.value.mcap == partial  # type: ignore[attr-defined]
    assert f"partial run log: {partial}" in str(e.value)
    assert not out.exists() and _is_complete_mcap(partial)


def test_raising_progress_callback_leaves_a_partial_log(tmp_path: Path) -> None:
    def stop(done: int, total: int) -> None:
        raise RuntimeError(f"stop at {done}")

    out = tmp_path / "cb.mcap"
    with pytest.raises(RuntimeError, match="stop at 200"):
        dpcs.Simulation(short_scenario()).run(stop, mcap=out)
    assert not out.exists() and _is_complete_mcap(tmp_path / "cb.partial.mcap")


def test_unwritable_log_is_a_record_error(tmp_path: Path) -> None:
    with pytest.raises(dpcs.RecordError):
        dpcs.Simulation(short_scenario()).run(mcap=tmp_path / "no" / "such" / "dir.mcap")
