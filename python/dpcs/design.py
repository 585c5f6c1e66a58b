"""Robust H∞ state-feedback design (the Rust ``dpcs-lmi`` synthesis) from numpy matrices.

The plant is polytopic: ``ẋ = A_j x + B1_j w + B2 u(t − τ)``, ``z = C1_j x + D11 w + D12 u``,
one ``A_j`` (and optionally ``B1_j``, ``C1_j``) per vertex. Controllers: ``"I"`` (no delay),
``"II"`` (constant delay ``h``), ``"III"`` (interval delay ``[h1, h2]``). The result holds
``K`` (``u = K x``), the certified γ, the whole synthesis record and, when a gain was found,
the frequency-domain verification record.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _dpcs

__all__ = ["ControllerDesign", "design_controller"]

ArrayLike = npt.ArrayLike


def _m(a: ArrayLike) -> npt.NDArray[np.float64]:
    return np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=np.float64)))


def _vertices(a: Union[ArrayLike, Sequence[ArrayLike]]) -> list:
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 3:
        return [_m(x) for x in arr]
    if arr.ndim <= 2:
        return [_m(arr)]
    raise ValueError(f"expected a matrix or a stack of matrices, got shape {arr.shape}")


def _matrix_from_serde(value: Any) -> npt.NDArray[np.float64]:
    """nalgebra's serde form of a DMatrix: ``[column-major data, nrows, ncols]``."""
    data, nrows, ncols = value
    return np.asarray(data, dtype=np.float64).reshape((ncols, nrows)).T.copy()


@dataclass(frozen=True)
class ControllerDesign:
    """Outcome of :func:`design_controller`.

    ``status`` is ``"Feasible"`` (``gain`` and ``gamma`` set), ``"Infeasible"`` or ``"Unknown"``;
    ``record`` is the full synthesis record (ε trace, every solve, LMI checks, timings) and
    ``verification`` the check of the gain (spectral abscissa per vertex, frequency-response
    peaks against γ, force peaks), ``None`` without a gain.
    """

    status: str
    gain: Optional[npt.NDArray[np.float64]]
    gamma: Optional[float]
    record: Dict[str, Any]
    verification: Optional[Dict[str, Any]]


def design_controller(
    a: Union[ArrayLike, Sequence[ArrayLike]],
    b1: Union[ArrayLike, Sequence[ArrayLike]],
    c1: Union[ArrayLike, Sequence[ArrayLike]],
    b2: ArrayLike,
    d11: ArrayLike,
    d12: ArrayLike,
    *,
    controller: str = "III",
    h: float = 0.0,
    h1: float = 0.0,
    h2: float = 0.0,
    u_max: Optional[Sequence[float]] = None,
    rho: float = 1.0,
    settings: Optional[Dict[str, Any]] = None,
    verify_settings: Optional[Dict[str, Any]] = None,
) -> ControllerDesign:
    """Designs ``u = K x``; delays in seconds; ``u_max`` (one per input) adds the force bound
    with Lyapunov level ``rho``; ``settings`` are ``SynthesisSettings`` fields (JSON form)."""
    spec: Any
    if controller == "I":
        spec = "NoDelay"
    elif controller == "II":
        spec = {"ConstantDelay": {"h": float(h)}}
    elif controller == "III":
        spec = {"IntervalDelay": {"h1": float(h1), "h2": float(h2)}}
    else:
        from .errors import invalid

        raise invalid("controller", f"expected 'I', 'II' or 'III', got {controller!r}")
    synthesis, verification = _dpcs.design_controller(
        _vertices(a),
        _vertices(b1),
        _vertices(c1),
        _m(b2),
        _m(d11),
        _m(d12),
        json.dumps(spec),
        json.dumps(settings or {}),
        None if u_max is None else [float(u) for u in u_max],
        None if u_max is None else float(rho),
        None if verify_settings is None else json.dumps(verify_settings),
    )
    record = json.loads(synthesis)
    return ControllerDesign(
        status=record["status"],
        gain=None if record["gain"] is None else _matrix_from_serde(record["gain"]),
        gamma=record["gamma"],
        record=record,
        verification=None if verification is None else json.loads(verification),
    )
