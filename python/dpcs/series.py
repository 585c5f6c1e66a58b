"""A run's recorded series as tables: the same files and columns as ``dpcs run FILE --series DIR``
(``src/run/series_export.rs``), from :class:`~dpcs.simulation.SimulationResult` arrays.

:func:`frames` gives pandas DataFrames; :func:`write_series` writes them as CSV (numbers in
round-trip form, as the command line writes them) or Parquet (pandas + pyarrow), each file
finished or absent.

Tables: ``pantographs`` — ``time_s``, per pantograph ``i`` (0 leads) ``p{i}_x_m``,
``p{i}_contact_force_n`` (unfiltered), ``p{i}_actuator_n``, per stage ``k`` (0 = head)
``p{i}_stage{k}_displacement_m``, ``p{i}_stage{k}_velocity_m_s``; ``supports`` — ``time_s`` at
the field rate, ``support{s}_uplift_m``; ``droppers`` (when recorded) — ``time_s``,
``dropper{d}_force_n``; ``positions`` — ``kind, index, x_m`` of the supports (the Python result
does not carry dropper positions; ``dpcs run --series`` adds them).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Dict, List, Protocol, Union

import numpy as np

from ._files import _finished_file
from .errors import invalid

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["frames", "write_series"]


class Recorded(Protocol):
    """What :func:`frames` reads of a run's result: the arrays of a
    :class:`~dpcs.simulation.SimulationResult` (this module needs nothing else of it)."""

    time: np.ndarray
    x: np.ndarray
    contact_force: np.ndarray
    control_force: np.ndarray
    displacement: np.ndarray
    velocity: np.ndarray
    field_time: np.ndarray
    support_x: np.ndarray
    uplift: np.ndarray
    dropper_force: np.ndarray

    @property
    def n_pantographs(self) -> int: ...


def _pandas():  # type: ignore[no-untyped-def]
    try:
        import pandas as pd
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("dpcs.series needs pandas (pip install pandas)") from e
    return pd


def frames(result: Recorded) -> Dict[str, "pd.DataFrame"]:
    """The result's series as DataFrames keyed ``pantographs``, ``supports``, ``droppers``
    (only when recorded) and ``positions``."""
    pd = _pandas()
    cols: Dict[str, np.ndarray] = {"time_s": np.asarray(result.time)}
    for i in range(result.n_pantographs):
        cols[f"p{i}_x_m"] = result.x[i]
        cols[f"p{i}_contact_force_n"] = result.contact_force[i]
        cols[f"p{i}_actuator_n"] = result.control_force[i]
        for k in range(result.displacement.shape[1]):
            cols[f"p{i}_stage{k}_displacement_m"] = result.displacement[i, k]
            cols[f"p{i}_stage{k}_velocity_m_s"] = result.velocity[i, k]
    out = {"pantographs": pd.DataFrame(cols)}
    rows: List[tuple] = []
    if result.uplift.size:
        sup = {"time_s": np.asarray(result.field_time)}
        for s in range(result.uplift.shape[0]):
            sup[f"support{s}_uplift_m"] = result.uplift[s]
        out["supports"] = pd.DataFrame(sup)
        rows = [("support", s, float(x)) for s, x in enumerate(result.support_x)]
    if result.dropper_force.size:
        drop = {"time_s": np.asarray(result.field_time)}
        for d in range(result.dropper_force.shape[0]):
            drop[f"dropper{d}_force_n"] = result.dropper_force[d]
        out["droppers"] = pd.DataFrame(drop)
    out["positions"] = pd.DataFrame(rows, columns=["kind", "index", "x_m"])
    return out


def write_series(
    result: Recorded, directory: Union[str, Path], format: str = "csv"
) -> List[Path]:
    """Writes :func:`frames` into ``directory`` (created if absent) as ``NAME.csv`` or
    ``NAME.parquet``; returns the files written."""
    if format not in ("csv", "parquet"):
        raise invalid("format", f"{format!r}: expected 'csv' or 'parquet'")
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, df in frames(result).items():
        path = directory / f"{name}.{format}"
        if format == "csv":
            # repr(float) is the shortest round-trip form, as Rust's Display writes it.
            _finished_file(path, lambda f, df=df: df.to_csv(f, index=False), text=True)
        else:
            _finished_file(path, lambda f, df=df: df.to_parquet(f, index=False), text=False)
        written.append(path)
    return written
