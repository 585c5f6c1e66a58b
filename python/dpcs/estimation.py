"""State estimators for randomly missing measurements, usable step by step from numpy.

Model: ``x[k+1] = A x[k] + Bu u[k] + Bw w[k]``, ``y[k] = C x[k] + v[k]``, ``w ~ N(0, Q)``,
``v ~ N(0, R)``. One :meth:`step` is the prediction with ``u`` followed by the update with the
channels of ``y`` that arrived. :meth:`filter` runs a whole record in Rust (GIL released) and
gives exactly the numbers of the same steps taken one by one.
"""

from __future__ import annotations

from typing import Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from . import _dpcs

__all__ = ["KalmanFilter", "RobustEstimator"]

ArrayLike = npt.ArrayLike
Array = npt.NDArray[np.float64]


def _m(a: ArrayLike) -> Array:
    m = np.ascontiguousarray(a, dtype=np.float64)
    return m.reshape(1, 1) if m.ndim == 0 else m if m.ndim == 2 else np.atleast_2d(m)


def _v(a: ArrayLike) -> Array:
    return np.ascontiguousarray(np.atleast_1d(np.asarray(a, dtype=np.float64)))


class _Estimator:
    """What both estimators share: their model's conversion and the calls on the Rust handle."""

    _est: "_dpcs.Estimator"

    @staticmethod
    def _model(
        matrices: tuple[ArrayLike, ...], x0: Optional[ArrayLike], p0: Optional[ArrayLike]
    ) -> tuple[tuple[Array, ...], Array, Array]:
        """The model ``(a, b_u, b_w, c, q, r)`` as float arrays and the start ``x0`` (default 0),
        ``p0`` (default the identity): the first arguments of both Rust constructors."""
        a2 = _m(matrices[0])
        x, p = _initial(a2.shape[0], x0, p0)
        return (a2, *(_m(m) for m in matrices[1:])), x, p

    @property
    def n_states(self) -> int:
        """State dimension n."""
        return self._est.n_states

    @property
    def n_outputs(self) -> int:
        """Measurement dimension p."""
        return self._est.n_outputs

    @property
    def n_inputs(self) -> int:
        """Input dimension nu."""
        return self._est.n_inputs

    def step(
        self, u: ArrayLike, y: ArrayLike, arrived: Union[bool, Sequence[bool]] = True
    ) -> Array:
        """Predicts with ``u``, updates with the channels of ``y`` flagged in ``arrived`` (one
        flag for all or one per channel); returns the estimate x̂[k|k]."""
        flags = [bool(arrived)] * self.n_outputs if np.ndim(arrived) == 0 else list(arrived)
        self._est.step(_v(u), _v(y), [bool(f) for f in flags])
        return self._est.estimate

    @property
    def estimate(self) -> Array:
        """Current estimate x̂[k|k]."""
        return self._est.estimate

    @property
    def covariance(self) -> Array:
        """Current (pseudo-)covariance P[k|k]."""
        return self._est.covariance

    def reset(self, x0: ArrayLike, p0: ArrayLike) -> None:
        """Restarts from ``x0`` with covariance ``p0``."""
        self._est.reset(_v(x0), _m(p0))

    def filter(
        self, u: ArrayLike, y: ArrayLike, arrived: Union[bool, ArrayLike] = True
    ) -> Array:
        """Runs over a record: ``u`` (T, nu), ``y`` (T, p), ``arrived`` (T,) or (T, p) flags;
        returns the estimates after each step, (T, n)."""
        u2 = _m(u) if np.ndim(u) == 2 else _m(np.reshape(u, (-1, self.n_inputs)))
        y2 = _m(y) if np.ndim(y) == 2 else _m(np.reshape(y, (-1, self.n_outputs)))
        t = y2.shape[0]
        a = np.asarray(arrived, dtype=bool)
        if a.ndim == 0:
            a = np.full((t, self.n_outputs), bool(a))
        elif a.ndim == 1:
            a = np.repeat(a[:, None], self.n_outputs, axis=1)
        return self._est.filter(u2, y2, np.ascontiguousarray(a))


def _initial(n: int, x0: Optional[ArrayLike], p0: Optional[ArrayLike]) -> tuple[Array, Array]:
    return (
        np.zeros(n) if x0 is None else _v(x0),
        np.eye(n) if p0 is None else _m(p0),
    )


class KalmanFilter(_Estimator):
    """Kalman filter with intermittent observations (arrival known); ``x0`` defaults to 0 and
    ``p0`` to the identity."""

    def __init__(
        self,
        a: ArrayLike,
        b_u: ArrayLike,
        b_w: ArrayLike,
        c: ArrayLike,
        q: ArrayLike,
        r: ArrayLike,
        *,
        x0: Optional[ArrayLike] = None,
        p0: Optional[ArrayLike] = None,
    ) -> None:
        self._est = _dpcs.Estimator.kalman(*self._model((a, b_u, b_w, c, q, r), x0, p0))


class RobustEstimator(_Estimator):
    """Sensitivity-penalised estimator: the Kalman model plus, per uncertain parameter εᵢ, the
    derivatives ``d_a[i] = ∂A/∂εᵢ``, ``d_bw``, ``d_bu``, ``d_c``; penalty ``lam`` ≥ 0 (0 is
    the Kalman filter)."""

    def __init__(
        self,
        a: ArrayLike,
        b_u: ArrayLike,
        b_w: ArrayLike,
        c: ArrayLike,
        q: ArrayLike,
        r: ArrayLike,
        *,
        d_a: Sequence[ArrayLike],
        d_bw: Sequence[ArrayLike],
        d_bu: Sequence[ArrayLike],
        d_c: Sequence[ArrayLike],
        lam: float,
        x0: Optional[ArrayLike] = None,
        p0: Optional[ArrayLike] = None,
    ) -> None:
        model, x, p = self._model((a, b_u, b_w, c, q, r), x0, p0)
        self._est = _dpcs.Estimator.robust(
            model,
            x,
            p,
            [_m(d) for d in d_a],
            [_m(d) for d in d_bw],
            [_m(d) for d in d_bu],
            [_m(d) for d in d_c],
            float(lam),
        )
