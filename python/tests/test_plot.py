"""dpcs.plot writes PNGs; the boxplot draws the Rust (type-5) statistics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import dpcs

mpl = pytest.importorskip("matplotlib")
mpl.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from dpcs import plot  # noqa: E402


def _is_png(path: Path) -> bool:
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_contact_force_trace_png(short_result: dpcs.SimulationResult, tmp_path: Path) -> None:
    ax = plot.contact_force(short_result)
    assert len(ax.lines) == 2
    x, f = ax.lines[0].get_data()
    w = short_result.window(0)
    np.testing.assert_array_equal(f, short_result.contact_force[0, w])
    assert x[0] >= short_result.section[0] - 0.1 and x[-1] <= short_result.section[1] + 0.1
    out = tmp_path / "trace.png"
    ax.figure.savefig(out)
    plt.close(ax.figure)
    assert _is_png(out)


def test_boxplot_draws_type5_stats_png(short_result: dpcs.SimulationResult, tmp_path: Path) -> None:
    data = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 40.0])
    ax = plot.boxplot({"a": data})
    # Type 5: q(p) at position n p + 1/2 → q1 = 3, median = 5.5, q3 = 8; fence 8 + 1.5·5 = 15.5.
    lines = {tuple(np.round(np.asarray(l.get_ydata(), dtype=float), 9)) for l in ax.lines}
    assert (5.5, 5.5) in lines  # median line
    assert (8.0, 9.0) in lines and (3.0, 1.0) in lines  # whiskers to the adjacent values
    assert (40.0,) in lines  # outlier
    assert (np.mean(data),) in lines  # mean asterisk
    out = tmp_path / "box.png"
    ax.figure.savefig(out)
    plt.close(ax.figure)
    assert _is_png(out)
    ax2 = plot.contact_force_boxplot({"passive": short_result})
    assert [t.get_text() for t in ax2.get_xticklabels()] == ["passive LP", "passive TP"]
    ax2.figure.savefig(tmp_path / "box2.png")
    plt.close(ax2.figure)
    assert _is_png(tmp_path / "box2.png")
