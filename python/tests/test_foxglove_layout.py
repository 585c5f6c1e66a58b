"""docs/foxglove-layout.json plots what a run log holds: every message path of every panel names
a topic of a closed-loop run's MCAP log and resolves to a number in its messages."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pytest

import dpcs

from conftest import short_scenario

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"
PATH = re.compile(r"^(/[^.]+)\.(.+)$")
FIELD = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?$")


def _resolve(message: Dict[str, Any], field_path: str) -> Any:
    value: Any = message
    for part in field_path.split("."):
        m = FIELD.match(part)
        assert m, f"{part!r} is not a field or field[index]"
        value = value[m.group(1)]
        if m.group(2) is not None:
            value = value[int(m.group(2))]
    return value


def _layout_paths() -> List[str]:
    layout = json.loads(LAYOUT.read_text())
    ids = set(layout["configById"])

    def leaves(node: Any) -> List[str]:
        if isinstance(node, str):
            return [node]
        return leaves(node["first"]) + leaves(node["second"])

    # Every panel in the mosaic is configured and every configured panel is shown.
    assert sorted(leaves(layout["layout"])) == sorted(ids)
    return [p["value"] for cfg in layout["configById"].values() for p in cfg["paths"]]


def test_every_layout_path_is_a_number_in_a_closed_loop_run_log(tmp_path: Path) -> None:
    mcap_reader = pytest.importorskip("mcap.reader", reason="mcap not installed (requirements-dev.txt)")
    scenario = short_scenario(analysed_spans=2).controlled(
        dpcs.Control(controller="I", delay={"kind": "fixed", "ms": 10.0})
    )
    log = dpcs.Simulation(scenario).run(mcap=tmp_path / "run.mcap").mcap
    assert log is not None
    first: Dict[str, Dict[str, Any]] = {}
    last: Dict[str, Dict[str, Any]] = {}
    series: Dict[str, List[Dict[str, Any]]] = {"/lp/estimate": [], "/lp/state": []}
    with open(log, "rb") as f:
        for _, channel, message in mcap_reader.make_reader(f).iter_messages():
            body = json.loads(message.data)
            first.setdefault(channel.topic, body)
            last[channel.topic] = body
            if channel.topic in series:
                series[channel.topic].append(body)
    paths = _layout_paths()
    assert len(paths) >= 10
    for path in paths:
        m = PATH.match(path)
        assert m, path
        topic, field_path = m.groups()
        assert topic in first, f"{path}: no topic {topic} in the log ({sorted(first)})"
        for body in (first[topic], last[topic]):
            value = _resolve(body, field_path)
            assert isinstance(value, (int, float)) and not isinstance(value, bool), (path, value)
    # The estimate-vs-state panels pair like with like: x̂ = [y1, y1', y2, …] about the static
    # start, so state[0] follows the head displacement less its first value and state[1] the
    # head velocity (correlations 0.999 and 0.97 when written; a swapped index gives ≈ 0).
    n = min(len(series["/lp/estimate"]), len(series["/lp/state"]))
    assert n > 1000
    est = np.array([_resolve(m, "state[0]") for m in series["/lp/estimate"][:n]])
    est_v = np.array([_resolve(m, "state[1]") for m in series["/lp/estimate"][:n]])
    disp = np.array([_resolve(m, "displacement_m[0]") for m in series["/lp/state"][:n]])
    vel = np.array([_resolve(m, "velocity_m_s[0]") for m in series["/lp/state"][:n]])
    skip = 100  # the estimator's start-up from x̂ = 0
    assert np.corrcoef(est[skip:], disp[skip:] - disp[0])[0, 1] > 0.99
    assert np.corrcoef(est_v[skip:], vel[skip:])[0, 1] > 0.9
    assert abs(np.corrcoef(est_v[skip:], disp[skip:])[0, 1]) < 0.5
