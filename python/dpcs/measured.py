"""A measured contact-force trace against a simulated pantograph (``dpcs.compare_measured``).

The trace (CSV with columns ``position_m`` and ``force_n``, stations along the line in the
model's frame, strictly increasing) is resampled linearly onto the pantograph's recorded
positions, low-passed by the same zero-phase Butterworth filter as the statistics (EN 50318:
20 Hz, order 4 — pass ``cutoff_hz``/``order`` if the scenario's ``[postprocess]`` sets another)
over every sample it covers, and its statistics are taken over the pantograph's passage of the
analysed section, the loss of contact on the unfiltered resampled samples. The work is the
Rust ``dpcs::study::measured_trace::compare`` (the ``dpcs compare`` command's); a bad file raises
:class:`dpcs.InvalidError` naming the row and the column.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import Dict, Union

import numpy as np
import numpy.typing as npt

from . import _dpcs
from .simulation import SimulationResult

__all__ = ["MeasuredComparison", "compare_measured", "STATISTICS"]

#: The compared statistics, in order (N; ``loss_pct`` in %).
STATISTICS = ("mean", "std", "max", "min", "stat_max", "stat_min", "loss_pct")


@dataclass(frozen=True)
class MeasuredComparison:
    """Simulated against measured: ``table[statistic] = {"simulated", "measured",
    "difference"}`` (difference = measured − simulated) for every name of :data:`STATISTICS`;
    ``position_m`` the pantograph's positions over its section passage and ``simulated_n`` /
    ``measured_n`` both filtered forces there."""

    table: Dict[str, Dict[str, float]]
    position_m: npt.NDArray[np.float64]
    simulated_n: npt.NDArray[np.float64]
    measured_n: npt.NDArray[np.float64]

    def difference(self, statistic: str) -> float:
        """measured − simulated of one statistic."""
        return self.table[statistic]["difference"]


def compare_measured(
    result: SimulationResult,
    pantograph: int,
    trace: Union[str, "os.PathLike[str]"],
    *,
    cutoff_hz: float = 20.0,
    order: int = 4,
) -> MeasuredComparison:
    """Compares the measured trace in the CSV file ``trace`` with pantograph ``pantograph``
    (0 leads) of a finished run; the trace must cover that pantograph's passage of the section."""
    if not 0 <= pantograph < result.n_pantographs:
        from .errors import OutOfRangeError

        err = OutOfRangeError(
            f"pantograph = {pantograph} is out of range: expected in [0, {result.n_pantographs})"
        )
        err.field, err.value, err.expected = (
            "pantograph",
            float(pantograph),
            f"in [0, {result.n_pantographs})",
        )
        raise err
    w = result.window(pantograph)
    text = _dpcs.compare_measured_trace(
        np.ascontiguousarray(result.x[pantograph], dtype=np.float64),
        np.ascontiguousarray(result.contact_force[pantograph], dtype=np.float64),
        int(w.start),
        int(w.stop),
        result.sample_rate_hz,
        float(cutoff_hz),
        int(order),
        os.fspath(trace),
    )
    data = json.loads(text)
    table = {
        row["statistic"]: {k: float(row[k]) for k in ("simulated", "measured", "difference")}
        for row in data["statistics"]
    }
    return MeasuredComparison(
        table=table,
        position_m=np.asarray(data["position_m"], dtype=np.float64),
        simulated_n=np.asarray(data["simulated_n"], dtype=np.float64),
        measured_n=np.asarray(data["measured_n"], dtype=np.float64),
    )
