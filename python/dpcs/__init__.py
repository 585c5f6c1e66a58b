"""dpcs: double-pantograph–catenary simulation and active pantograph control.

The numerical work happens in Rust (the extension module ``dpcs._dpcs``); this package gives it
a Python surface: scenarios (:class:`Scenario` — the root package's scenario file schema —
with its sections :class:`Catenary`, :class:`Pantograph`, :class:`Passage`, :class:`Integrator`,
:class:`Output`, :class:`Recording`, :class:`Control`),
simulation (:class:`Simulation`, :func:`run_many`), estimators (:class:`KalmanFilter`,
:class:`RobustEstimator`), metrics on numpy arrays, and figures in :mod:`dpcs.plot`
(matplotlib optional), and studies over many runs in :mod:`dpcs.study` (sweeps and Monte-Carlo
designs on local processes or a Dask cluster, one tidy table).
"""

from __future__ import annotations

from ._dpcs import __version__, build_info
from .config import (
    Catenary,
    Control,
    Integrator,
    Output,
    Pantograph,
    Passage,
    Recording,
    Scenario,
    catenary_presets,
    pantograph_presets,
)
from .errors import (
    ControlError,
    DivergedError,
    DpcsError,
    InputError,
    InvalidError,
    NonFiniteError,
    NotPositiveDefiniteError,
    OffTheWireError,
    OutOfRangeError,
    RecordError,
    SimulationError,
    SolverError,
    Terminated,
    TooShortError,
)
from .design import ControllerDesign, design_controller
from .estimation import KalmanFilter, RobustEstimator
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
from .progress import ProgressBar
from .simulation import Simulation, SimulationResult, run_many
from .measured import MeasuredComparison, compare_measured
from .study import StudyTable, grid, random_points, run_study, with_fields

__all__ = [
    "__version__",
    "build_info",
    "Catenary",
    "Control",
    "Integrator",
    "Output",
    "Pantograph",
    "Passage",
    "Recording",
    "Scenario",
    "catenary_presets",
    "pantograph_presets",
    "RecordError",
    "Simulation",
    "SimulationResult",
    "MeasuredComparison",
    "compare_measured",
    "run_many",
    "ProgressBar",
    "StudyTable",
    "grid",
    "random_points",
    "run_study",
    "with_fields",
    "KalmanFilter",
    "RobustEstimator",
    "SimulationError",
    "DivergedError",
    "OffTheWireError",
    "NotPositiveDefiniteError",
    "SolverError",
    "ControllerDesign",
    "design_controller",
    "DpcsError",
    "ControlError",
    "InputError",
    "InvalidError",
    "NonFiniteError",
    "OutOfRangeError",
    "TooShortError",
    "Terminated",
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
