"""MCAP run logs of the ``dpcs`` command line read back with the PyPI ``mcap`` reader: the channel
set, message counts, values consistent with the report and with the sensor model, the scenario
metadata, and a diverging run that leaves a readable partial log and exit code 1.

The binary is ``$DPCS_BIN`` if set, else ``target/release/dpcs`` (``scripts/test.sh`` builds it
before pytest); if neither exists the tests skip, naming the command that builds it.
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import tomllib
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader

REPO = Path(__file__).resolve().parents[2]

# Two pantographs 50 m apart on 6 spans with 1 m elements (1.8 s simulated), Controller I (a
# one-second design) against an undelayed actuator, every second step recorded.
CONTROLLED = """\
speed_kmh = 360
[catenary]
n_spans = 6
element_length_m = 1.0
[[pantographs]]
[[pantographs]]
offset_m = 50.0
[passage]
analysed_spans = 2
[recording]
decimation = 2
[control]
controller = "I"
[control.delay]
kind = "none"
[control.sensors]
displacement_noise_m = [5e-4, 5e-4, 5e-4]
velocity_noise_m_s = [0.02, 0.02, 0.02]
force_noise_n = 2.0
arrival_probability = 0.9
"""

SIGNAL_TOPICS = ["contact_force", "state"]
LOOP_TOPICS = ["estimate", "measurement", "control"]


@pytest.fixture(scope="module")
def dpcs_bin() -> Path:
    env = os.environ.get("DPCS_BIN")
    path = Path(env) if env else REPO / "target" / "release" / "dpcs"
    if not path.exists():
        # `scripts/test.sh` builds it in `cargo test --release`; building it here instead would
        # resolve other features and compile every dependency again (15 minutes on 2 cores).
        pytest.skip(f"{path} not built (cargo build --release --bin dpcs, or set DPCS_BIN)")
    return path


def read_log(path: Path) -> tuple[dict[str, list[tuple[int, dict]]], dict[str, dict[str, str]]]:
    """Messages per topic (log time ns, decoded JSON) and metadata records by name."""
    messages: dict[str, list[tuple[int, dict]]] = defaultdict(list)
    metadata: dict[str, dict[str, str]] = {}
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert channel.message_encoding == "json"
            assert schema is not None and schema.encoding == "jsonschema"
            assert json.loads(schema.data)["title"] == schema.name
            messages[channel.topic].append((message.log_time, json.loads(message.data)))
        for record in reader.iter_metadata():
            metadata[record.name] = dict(record.metadata)
    return dict(messages), metadata


def run(dpcs_bin: Path, scenario: Path, mcap: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(dpcs_bin), "run", str(scenario), "--mcap", str(mcap), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
    )


def std(x: list[float]) -> float:
    m = sum(x) / len(x)
    return math.sqrt(sum((v - m) ** 2 for v in x) / (len(x) - 1))


@pytest.fixture(scope="module")
def controlled_run(dpcs_bin: Path, tmp_path_factory: pytest.TempPathFactory):
    d = tmp_path_factory.mktemp("mcap")
    scenario = d / "controlled.toml"
    scenario.write_text(CONTROLLED)
    out = d / "run.mcap"
    p = run(dpcs_bin, scenario, out)
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    messages, metadata = read_log(out)
    return report, messages, metadata


def test_channel_set_and_counts(controlled_run) -> None:
    report, messages, metadata = controlled_run
    expected = {"/catenary/uplift", "/run/metrics"} | {
        f"{p}/{t}" for p in ("/lp", "/tp") for t in SIGNAL_TOPICS + LOOP_TOPICS
    }
    assert set(messages) == expected
    steps, dec = report["steps"], 2
    assert steps == 1800
    for p in ("/lp", "/tp"):
        for t in SIGNAL_TOPICS:
            assert len(messages[f"{p}/{t}"]) == steps // dec + 1, t
        for t in LOOP_TOPICS:
            assert len(messages[f"{p}/{t}"]) == math.ceil(steps / dec), t
    assert len(messages["/catenary/uplift"]) == steps // dec + 1
    assert len(messages["/run/metrics"]) == 1
    # Sample k is step k·dec at dt = 1 ms.
    for k, (t_ns, _) in enumerate(messages["/lp/control"]):
        assert t_ns == round(k * dec * 1e-3 * 1e9)
    assert metadata["dpcs.status"]["status"] == "finished"


def test_scenario_metadata_is_the_file(controlled_run) -> None:
    _, _, metadata = controlled_run
    stored = json.loads(metadata["dpcs.scenario"]["json"])
    given = tomllib.loads(CONTROLLED)
    assert stored["speed_kmh"] == given["speed_kmh"]
    assert stored["catenary"]["n_spans"] == 6
    assert stored["control"]["controller"] == "I"
    assert stored["control"]["delay"]["kind"] == "none"
    assert stored["recording"]["decimation"] == 2


def test_metrics_message_equals_the_report(controlled_run) -> None:
    report, messages, _ = controlled_run
    metrics = messages["/run/metrics"][0][1]
    assert metrics["steps"] == report["steps"]
    for logged, reported in zip(metrics["pantographs"], report["pantographs"], strict=True):
        assert logged["pantograph"] == reported["label"]
        assert logged["metrics"] == reported["metrics"]


def test_loop_values_are_consistent(controlled_run) -> None:
    report, messages, metadata = controlled_run
    # The scenario as run (defaults filled in), from the log itself.
    control = json.loads(metadata["dpcs.scenario"]["json"])["control"]
    sensors = control["sensors"]
    assert sensors == {
        **tomllib.loads(CONTROLLED)["control"]["sensors"],
        "seed": 1,
        "actuator_force_noise_n": None,
    }
    u_max = control["u_max_n"]
    for p, prefix in enumerate(("/lp", "/tp")):
        gain = report["control"]["pantographs"][p]["design"]["gain"]
        assert len(gain) == 7
        states = [m for _, m in messages[f"{prefix}/state"]]
        forces = [m for _, m in messages[f"{prefix}/contact_force"]]
        x0 = states[0]
        noise: list[list[float]] = [[] for _ in range(6)]
        force_noise, arrived, force_arrived = [], 0, 0
        n = len(messages[f"{prefix}/control"])
        for k in range(n):
            ctl = messages[f"{prefix}/control"][k][1]
            est = messages[f"{prefix}/estimate"][k][1]["state"]
            y = messages[f"{prefix}/measurement"][k][1]
            # u = K [x̂; ξ] with the reported gain; saturation to |u| ≤ u_max; no delay.
            u = sum(g * x for g, x in zip(gain, est, strict=True))
            assert abs(u - ctl["command_n"]) <= 1e-9 * (1 + abs(u))
            assert ctl["saturated_n"] == max(-u_max, min(u_max, ctl["command_n"]))
            assert ctl["applied_n"] == ctl["saturated_n"]
            assert ctl["delay_s"] == 0.0
            # The measurement is η·(true deviation from the static start) + noise.
            s = states[k]
            for i in range(3):
                eta = float(y["arrived"][2 * i])
                noise[2 * i].append(
                    y["y"][2 * i] - eta * (s["displacement_m"][i] - x0["displacement_m"][i])
                )
                noise[2 * i + 1].append(
                    y["y"][2 * i + 1] - eta * (s["velocity_m_s"][i] - x0["velocity_m_s"][i])
                )
            # An arrived force reading is F + v (a lost one, F_r + v, is left out).
            if y["force_arrived"]:
                force_noise.append(y["force_n"] - forces[k]["force_n"])
            assert len(set(y["arrived"])) == 1  # one draw per packet
            arrived += y["arrived"][0]
            force_arrived += y["force_arrived"]
        expected = []
        for i in range(3):
            expected += [sensors["displacement_noise_m"][i], sensors["velocity_noise_m_s"][i]]
        # Within 4 standard errors: the relative standard error of a sample std is 1/√(2n)
        # (≈ 2.4 % for the 900 samples here).
        for e, x in zip(expected, noise, strict=True):
            assert abs(std(x) / e - 1) < 4 / math.sqrt(2 * len(x))
        assert abs(std(force_noise) / sensors["force_noise_n"] - 1) < 4 / math.sqrt(
            2 * len(force_noise)
        )
        gb = sensors["arrival_probability"]
        tol = 5 * math.sqrt(gb * (1 - gb) / n)
        assert abs(arrived / n - gb) < tol
        assert abs(force_arrived / n - gb) < tol


def test_diverging_run_leaves_a_readable_partial_log(
    dpcs_bin: Path, tmp_path: Path, controlled_run
) -> None:
    _, messages, _ = controlled_run
    # A divergence limit 2 % above the largest static displacement (a pantograph stage, about
    # 0.1 m, in the logged initial state): the dynamic uplift crosses it part-way through.
    q0 = max(
        abs(q) for p in ("/lp", "/tp") for q in messages[f"{p}/state"][0][1]["displacement_m"]
    )
    scenario = tmp_path / "diverging.toml"
    scenario.write_text(CONTROLLED + f"[integrator]\ndivergence_limit_m = {1.02 * q0!r}\n")
    out = tmp_path / "run.mcap"
    p = run(dpcs_bin, scenario, out)
    assert p.returncode == 1, p.stderr
    found = re.search(r"diverged at step (\d+),", p.stderr)
    assert found, p.stderr
    step = int(found.group(1))
    assert step > 10
    assert not out.exists()
    partial = tmp_path / "run.partial.mcap"
    assert partial.exists()
    messages, metadata = read_log(partial)
    assert metadata["dpcs.status"]["status"] == "aborted"
    assert "diverged" in metadata["dpcs.status"]["reason"]
    assert "/run/metrics" not in messages
    # Steps 0 … step−1 were completed: the observer logged their states and the loop acted on
    # them, every second one.
    for t in ("/lp/contact_force", "/tp/state", "/lp/control", "/tp/measurement"):
        assert len(messages[t]) == math.ceil(step / 2), t
