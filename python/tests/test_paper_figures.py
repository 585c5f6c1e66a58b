"""examples/python/paper_figures.py --quick: every figure of the fixed-delay case and the delay
sweep is written, and the numbers behind them hang together."""

from __future__ import annotations

import importlib.util
import struct
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "python" / "paper_figures.py"


def _png_size(path: Path) -> tuple:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", head[16:24])


def test_quick_figures_are_written_and_consistent(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib", reason="matplotlib not installed (requirements-dev.txt)")
    spec = importlib.util.spec_from_file_location("paper_figures", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)

    written, summary = module.make_figures(tmp_path, quick=True)
    names = sorted(p.name for p in written)
    assert names == sorted([
        "fixed_delay_traces_360kmh.png",
        "fixed_delay_boxplots.png",
        "fixed_delay_control_force.png",
        "delay_sweep.png",
    ])
    assert sorted(p.name for p in tmp_path.iterdir()) == names, "nothing else left behind"
    for p in written:
        width, height = _png_size(p)
        assert width >= 600 and height >= 300, (p.name, width, height)

    fixed = summary["fixed_30ms"]["360"]
    sweep = summary["delay_sweep_360kmh"]
    ii = sweep["II designed for the delay (I at 0 ms)"]
    i = sweep["I (designed without delay)"]
    # The sweep's 30 ms points are the fixed-delay case's runs; at 0 ms both curves are one run.
    assert ii["30"] == fixed["C2"] and i["30"] == fixed["C1"]
    assert ii["0"] == i["0"]
    # The seed's claim for Controller II under a known 30 ms delay — the SD of both pantographs
    # falls, with |u| within the 100 N bound — at the measured size on this 12-span quick set-up
    # (LP 18.1 %, TP 12.2 %; ±0.5 points for other machines' round-off); without delay
    # Controller I gives 7.6/22.1 % (the same run as test_control's).
    assert fixed["C2"] == pytest.approx([18.15, 12.17], abs=0.5), fixed
    assert ii["0"] == pytest.approx([7.58, 22.07], abs=0.5), ii
    assert all(0.0 < u <= 100.0 for u in summary["u_max_abs_n"]["C2 360"])
