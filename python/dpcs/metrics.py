"""Contact-quality metrics on numpy arrays: EN 50318 statistics after the 20 Hz zero-phase
low-pass, maximum uplift at the supports, MATLAB-style (type 5) quantiles and boxplot statistics,
and the SD reduction of active control. The numbers come from the Rust crate ``dpcs-core``.

Conventions (as in Rust): σ uses N − 1; the low-pass is a Butterworth filter run forward and
backward (zero phase, gain 0.5 at the cutoff); loss of contact is the share of *unfiltered*
samples with F ≤ 0; inputs are copied to contiguous float64 arrays; results are copies.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Dict, Optional, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from . import _dpcs
from .errors import invalid

__all__ = [
    "ContactForceStats",
    "MaxUplift",
    "En50318Metrics",
    "BoxplotStats",
    "low_pass",
    "low_pass_gain",
    "contact_force_stats",
    "en50318_stats",
    "max_uplift",
    "quantile_type5",
    "boxplot_stats",
    "sd_reduction_pct",
    "sd_reduction_pct_of_series",
    "acceptance_ranges",
    "check_acceptance",
]

ArrayLike = npt.ArrayLike


def _vector(x: ArrayLike, field: str) -> npt.NDArray[np.float64]:
    a = np.ascontiguousarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise invalid(field, f"expected a 1-D array, got shape {a.shape}")
    return a


@dataclass(frozen=True)
class ContactForceStats:
    """Contact-force statistics over a window [N; ``loss_pct`` in %]."""

    mean: float
    std: float
    stat_max: float
    stat_min: float
    max: float
    min: float
    loss_pct: float

    def to_dict(self) -> Dict[str, float]:
        """The statistics under their JSON names."""
        return asdict(self)


@dataclass(frozen=True)
class MaxUplift:
    """Largest uplift over the supports [mm], with the support and sample where it occurs."""

    uplift_max_mm: float
    support: int
    sample: int


@dataclass(frozen=True)
class En50318Metrics:
    """The EN 50318 result for one pantograph, with the JSON names the examples print."""

    mean: float
    std: float
    stat_max: float
    stat_min: float
    max: float
    min: float
    uplift_max_mm: Optional[float]
    loss_pct: float

    @classmethod
    def from_parts(
        cls, stats: ContactForceStats, uplift: Optional[MaxUplift] = None
    ) -> "En50318Metrics":
        """Joins contact-force statistics and (if recorded) the maximum uplift."""
        return cls(
            mean=stats.mean,
            std=stats.std,
            stat_max=stats.stat_max,
            stat_min=stats.stat_min,
            max=stats.max,
            min=stats.min,
            uplift_max_mm=None if uplift is None else uplift.uplift_max_mm,
            loss_pct=stats.loss_pct,
        )

    def to_dict(self) -> Dict[str, Optional[float]]:
        """The metrics under their JSON names."""
        return asdict(self)


@dataclass(frozen=True)
class BoxplotStats:
    """Boxplot statistics (type-5 quartiles; outliers beyond the fences q1 − w·IQR, q3 + w·IQR)."""

    n: int
    mean: float
    q1: float
    median: float
    q3: float
    iqr: float
    whisker: float
    lower_fence: float
    upper_fence: float
    lower_adjacent: float
    upper_adjacent: float
    outliers_below: int
    outliers_above: int


def low_pass(
    x: ArrayLike, sample_rate_hz: float, *, cutoff_hz: float = 20.0, order: int = 4
) -> npt.NDArray[np.float64]:
    """Zero-phase Butterworth low-pass (forward-backward; gain 0.5 at ``cutoff_hz``).

    The ends are padded by odd reflection, so constants and linear trends pass up to the first
    and last sample. Returns a new array of the same length.
    """
    return _dpcs.low_pass(_vector(x, "x"), float(sample_rate_hz), float(cutoff_hz), int(order))


def low_pass_gain(
    freq_hz: float, sample_rate_hz: float, *, cutoff_hz: float = 20.0, order: int = 4
) -> Tuple[float, float]:
    """Gains of the designed filter at ``freq_hz``: ``(single pass |H|, zero phase |H|²)``."""
    return _dpcs.low_pass_gain(
        float(freq_hz), float(sample_rate_hz), float(cutoff_hz), int(order)
    )


def contact_force_stats(
    force: ArrayLike, *, loss_source: Optional[ArrayLike] = None
) -> ContactForceStats:
    """Statistics of ``force`` as given (no filter); loss of contact counted on ``loss_source``
    (same window, typically the unfiltered force) if given, else on ``force``."""
    loss = None if loss_source is None else _vector(loss_source, "loss_source")
    return ContactForceStats(**json.loads(_dpcs.contact_force_stats(_vector(force, "force"), loss)))


def en50318_stats(
    force: ArrayLike,
    sample_rate_hz: float,
    *,
    window: Optional[Tuple[int, int]] = None,
) -> ContactForceStats:
    """EN 50318 statistics of a raw contact-force record.

    The whole record is low-pass filtered at 20 Hz (zero phase), then the statistics are taken
    over ``window = (start, stop)`` sample indices (default: the whole record); the loss of
    contact is counted on the unfiltered samples of the window.
    """
    f = _vector(force, "force")
    start, stop = (0, f.shape[0]) if window is None else window
    return ContactForceStats(
        **json.loads(_dpcs.en50318_stats(f, float(sample_rate_hz), int(start), int(stop)))
    )


def max_uplift(supports: ArrayLike) -> MaxUplift:
    """Maximum uplift over supports; ``supports[i, k]`` is support i at sample k [m, upwards].
    A 1-D array is one support."""
    a = np.ascontiguousarray(supports, dtype=np.float64)
    if a.ndim == 1:
        a = a[np.newaxis, :]
    if a.ndim != 2:
        raise invalid("supports", f"expected a 1-D or 2-D array, got shape {a.shape}")
    return MaxUplift(**json.loads(_dpcs.max_uplift(a)))


@overload
def quantile_type5(data: ArrayLike, p: float) -> float: ...
@overload
def quantile_type5(data: ArrayLike, p: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...


def quantile_type5(
    data: ArrayLike, p: Union[float, ArrayLike]
) -> Union[float, npt.NDArray[np.float64]]:
    """MATLAB-style quantile (Hyndman–Fan type 5) of ``data`` at probability ``p`` (scalar or
    array; the result has the shape of ``p``)."""
    ps = np.asarray(p, dtype=np.float64)
    q = _dpcs.quantiles_type5(_vector(data, "data"), np.ascontiguousarray(ps.ravel()))
    if ps.ndim == 0:
        return float(q[0])
    return q.reshape(ps.shape)


def boxplot_stats(data: ArrayLike, *, whisker: float = 1.5) -> BoxplotStats:
    """Boxplot statistics as in the seed's figures (MATLAB ``boxplot`` conventions)."""
    return BoxplotStats(**json.loads(_dpcs.boxplot_stats(_vector(data, "data"), float(whisker))))


def sd_reduction_pct(sigma_passive: float, sigma_active: float) -> float:
    """SD reduction η = (σ_passive − σ_active) / σ_passive × 100 [%]."""
    return _dpcs.sd_reduction_pct(float(sigma_passive), float(sigma_active))


def sd_reduction_pct_of_series(passive: ArrayLike, active: ArrayLike) -> float:
    """SD reduction of two force series (σ with N − 1 each)."""
    return _dpcs.sd_reduction_pct_of_series(_vector(passive, "passive"), _vector(active, "active"))


def acceptance_ranges(speed_kmh: float) -> Dict[str, Tuple[float, float]]:
    """EN 50318:2002 acceptance ranges at 250 or 300 km/h: ``{statistic: (lo, hi)}``, inclusive."""
    raw = json.loads(_dpcs.en50318_acceptance_ranges(float(speed_kmh)))
    return {k: (float(v[0]), float(v[1])) for k, v in raw.items()}


def check_acceptance(metrics: En50318Metrics, speed_kmh: float) -> Dict[str, Optional[bool]]:
    """Pass/fail of each statistic at 250 or 300 km/h (``uplift_max_mm`` is None if not recorded)."""
    return json.loads(_dpcs.en50318_check(json.dumps(metrics.to_dict()), float(speed_kmh)))
