"""Figures like the seed paper's: contact-force traces and boxplots (matplotlib, optional extra:
``pip install "dpcs[plot]"``). Every function draws on ``ax`` (a new figure if omitted) and
returns the Axes.

The boxplots use the Rust boxplot statistics (type-5 quartiles, as MATLAB): box from q1 to q3,
median line, mean as an asterisk, whiskers to the adjacent values (the most extreme samples
within 1.5 IQR of the box), outliers as points.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Optional, Sequence

import numpy as np
import numpy.typing as npt

from .measured import MeasuredComparison
from .metrics import boxplot_stats
from .simulation import SimulationResult

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = ["contact_force", "boxplot", "measured_comparison"]


def _axes(ax: Optional["Axes"]) -> "Axes":
    if ax is not None:
        return ax
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            'dpcs.plot needs matplotlib: pip install "dpcs[plot]" (or pip install matplotlib)'
        ) from e
    _, new_ax = plt.subplots(figsize=(8, 3.5))
    return new_ax


def contact_force(
    result: SimulationResult,
    *,
    pantographs: Optional[Sequence[int]] = None,
    against: str = "x",
    analysed_only: bool = True,
    labels: Optional[Sequence[str]] = None,
    ax: Optional["Axes"] = None,
    **line_kw: Any,
) -> "Axes":
    """Contact force of each pantograph against its position (``against="x"``, m) or time
    (``"time"``, s); by default only over its passage of the analysed section."""
    ax = _axes(ax)
    chosen = range(result.n_pantographs) if pantographs is None else pantographs
    names = ["leading", "trailing"]
    for i, p in enumerate(chosen):
        w = result.window(p) if analysed_only else slice(None)
        abscissa = result.x[p, w] if against == "x" else result.time[w]
        label = (
            labels[i]
            if labels is not None
            else (f"{names[p]} pantograph" if p < 2 else f"pantograph {p}")
        )
        ax.plot(abscissa, result.contact_force[p, w], label=label, **line_kw)
    ax.set_xlabel("position [m]" if against == "x" else "time [s]")
    ax.set_ylabel("contact force [N]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def measured_comparison(
    comparison: MeasuredComparison,
    *,
    labels: Sequence[str] = ("simulated", "measured"),
    ax: Optional["Axes"] = None,
    **line_kw: Any,
) -> "Axes":
    """The filtered simulated and measured contact forces of :func:`dpcs.compare_measured`
    overlaid against position over the section passage, the σ of each in the legend."""
    ax = _axes(ax)
    t = comparison.table
    for series, label, stat in (
        (comparison.simulated_n, labels[0], t["std"]["simulated"]),
        (comparison.measured_n, labels[1], t["std"]["measured"]),
    ):
        ax.plot(comparison.position_m, series, label=f"{label} (σ {stat:.1f} N)", **line_kw)
    ax.set_xlabel("position [m]")
    ax.set_ylabel("contact force, low-passed [N]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return ax


def boxplot(
    data: Mapping[str, npt.ArrayLike],
    *,
    whisker: float = 1.5,
    ax: Optional["Axes"] = None,
    ylabel: str = "contact force [N]",
) -> "Axes":
    """One box per entry of ``data`` (label → samples), in order."""
    ax = _axes(ax)
    stats = []
    for label, samples in data.items():
        x = np.ascontiguousarray(samples, dtype=np.float64).ravel()
        b = boxplot_stats(x, whisker=whisker)
        fliers = x[(x < b.lower_fence) | (x > b.upper_fence)]
        stats.append(
            {
                "label": label,
                "q1": b.q1,
                "med": b.median,
                "q3": b.q3,
                "whislo": b.lower_adjacent,
                "whishi": b.upper_adjacent,
                "mean": b.mean,
                "fliers": fliers,
            }
        )
    ax.bxp(
        stats,
        showmeans=True,
        meanprops={"marker": "*", "markersize": 9, "markerfacecolor": "k", "markeredgecolor": "k"},
        medianprops={"color": "tab:red", "linewidth": 1.5},
        flierprops={"marker": "+", "markersize": 4, "markeredgecolor": "tab:red"},
    )
    ax.set_ylabel(ylabel)
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def contact_force_boxplot(
    results: Mapping[str, SimulationResult], *, ax: Optional["Axes"] = None
) -> "Axes":
    """Boxplots of each pantograph's contact force over its analysed passage, for each labelled
    run (e.g. ``{"passive": r0, "active": r1}``): boxes "passive LP", "passive TP", …"""
    data = {}
    for name, r in results.items():
        for p in range(r.n_pantographs):
            tag = ["LP", "TP"][p] if r.n_pantographs == 2 else f"P{p}"
            data[f"{name} {tag}"] = r.contact_force[p, r.window(p)]
    return boxplot(data, ax=ax)


__all__.append("contact_force_boxplot")
