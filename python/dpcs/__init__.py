"""dpcs: double-pantograph–catenary simulation and active pantograph control.

The numerical work happens in Rust (the extension module ``dpcs._dpcs``); this package gives it
a Python surface: metrics on numpy arrays today, simulation, estimators and controller design as
they land.
"""

from __future__ import annotations

from ._dpcs import __version__, build_info
from .errors import (
    DpcsError,
    InputError,
    InvalidError,
    NonFiniteError,
    OutOfRangeError,
    TooShortError,
)
from .metrics import (
    BoxplotStats,
    ContactForceStats,
    En50318Metrics,
    MaxUplift,
    acceptance_ranges,
    boxplot_stats,
    check_acceptance,
    contact_force_stats,
    en50318_stats,
    low_pass,
    low_pass_gain,
    max_uplift,
    quantile_type5,
    sd_reduction_pct,
    sd_reduction_pct_of_series,
)

__all__ = [
    "__version__",
    "build_info",
    "DpcsError",
    "InputError",
    "InvalidError",
    "NonFiniteError",
    "OutOfRangeError",
    "TooShortError",
    "BoxplotStats",
    "ContactForceStats",
    "En50318Metrics",
    "MaxUplift",
    "acceptance_ranges",
    "boxplot_stats",
    "check_acceptance",
    "contact_force_stats",
    "en50318_stats",
    "low_pass",
    "low_pass_gain",
    "max_uplift",
    "quantile_type5",
    "sd_reduction_pct",
    "sd_reduction_pct_of_series",
]
