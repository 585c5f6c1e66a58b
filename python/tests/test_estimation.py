"""Estimators from numpy: step by step = batch, Kalman vs an independent numpy Kalman filter,
robust with λ = 0 = Kalman, bad input."""

from __future__ import annotations

import numpy as np
import pytest

import dpcs

# A sampled mass-spring-damper (1 kg, 400 N/m, 2 N·s/m, 1 ms, forward-Euler-free exact ZOH is
# not needed here: any stable model serves), position measured, force input and noise.
DT = 1e-3
A = np.array([[1.0, DT], [-400.0 * DT, 1.0 - 2.0 * DT]])
BU = np.array([[0.0], [DT]])
BW = np.array([[0.0], [DT]])
C = np.array([[1.0, 0.0]])
Q = np.array([[4.0]])
R = np.array([[1e-6]])


def record(t: int = 400, seed: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = np.zeros(2)
    u = np.sin(np.arange(t) * 0.05)[:, None]
    y = np.empty((t, 1))
    for k in range(t):
        x = A @ x + BU @ u[k] + BW @ rng.normal(0.0, 2.0, 1)
        y[k] = C @ x + rng.normal(0.0, 1e-3, 1)
    arrived = rng.random(t) < 0.7
    return u, y, arrived


def numpy_kalman(u: np.ndarray, y: np.ndarray, arrived: np.ndarray) -> np.ndarray:
    """Textbook predict/update, skipping the update when the sample is lost."""
    x, p = np.zeros(2), np.eye(2)
    out = []
    for k in range(len(y)):
        x = A @ x + BU @ u[k]
        p = A @ p @ A.T + BW @ Q @ BW.T
        if arrived[k]:
            s = C @ p @ C.T + R
            g = p @ C.T @ np.linalg.inv(s)
            x = x + g @ (y[k] - C @ x)
            p = (np.eye(2) - g @ C) @ p
        out.append(x.copy())
    return np.array(out)


def test_kalman_step_by_step_equals_batch_and_numpy() -> None:
    u, y, arrived = record()
    one = dpcs.KalmanFilter(A, BU, BW, C, Q, R)
    steps = np.array([one.step(u[k], y[k], bool(arrived[k])).copy() for k in range(len(y))])
    batch = dpcs.KalmanFilter(A, BU, BW, C, Q, R).filter(u, y, arrived)
    assert batch.shape == (len(y), 2) and batch.dtype == np.float64
    np.testing.assert_array_equal(steps, batch)
    np.testing.assert_allclose(batch, numpy_kalman(u, y, arrived), rtol=1e-8, atol=1e-12)
    assert one.covariance.shape == (2, 2)


def sensitivities() -> dict[str, list[np.ndarray]]:
    # Two uncertain parameters: the stiffness (∂A/∂k scaled by a ±40 N/m half-width; it reaches
    # the measured position only after two steps) and a ±5 % sensor gain (∂C).
    d_a = [np.array([[0.0, 0.0], [-40.0 * DT, 0.0]]), np.zeros((2, 2))]
    d_c = [np.zeros((1, 2)), np.array([[0.05, 0.0]])]
    zeros = [np.zeros((2, 1))] * 2
    return {"d_a": d_a, "d_bw": zeros, "d_bu": zeros, "d_c": d_c}


def test_robust_lambda_zero_is_kalman_and_step_equals_batch() -> None:
    u, y, arrived = record()
    kf = dpcs.KalmanFilter(A, BU, BW, C, Q, R).filter(u, y, arrived)
    r0 = dpcs.RobustEstimator(A, BU, BW, C, Q, R, lam=0.0, **sensitivities()).filter(u, y, arrived)
    np.testing.assert_allclose(r0, kf, rtol=1e-8, atol=1e-12)
    # λ weighs the unwhitened sensitivity ‖S x + T w + U u‖² against the prior's Π⁻¹ and Q⁻¹:
    # on this model the estimate moves by 9e-10 of its range at λ = 0.5, 1.7e-6 at 1e3 and
    # 1.7e-3 at 1e6 (measured), so the check uses 1e6.
    lam = 1e6
    rob = dpcs.RobustEstimator(A, BU, BW, C, Q, R, lam=lam, **sensitivities())
    steps = np.array([rob.step(u[k], y[k], bool(arrived[k])).copy() for k in range(len(y))])
    batch = dpcs.RobustEstimator(A, BU, BW, C, Q, R, lam=lam, **sensitivities()).filter(u, y, arrived)
    np.testing.assert_array_equal(steps, batch)
    # The penalty moves the estimate by what the independent recursion predicts, far beyond
    # round-off.
    np.testing.assert_allclose(batch, numpy_robust(u, y, arrived, lam), rtol=1e-8, atol=1e-12)
    moved = np.max(np.abs(batch - kf)) / np.max(np.abs(kf))
    assert moved > 1e-3, moved


def numpy_robust(u: np.ndarray, y: np.ndarray, arrived: np.ndarray, lam: float) -> np.ndarray:
    """The sensitivity-penalised estimator in its information form (docs/control-estimation.md
    §F.3), written from the formulas with dense inverses: when the sample arrives, the
    prediction minimises ‖x − x̂‖²_{Π⁻¹} + ‖w‖²_{Q⁻¹} + λ‖S x + T w + U u‖², then the Kalman
    update; when it is lost, the plain prediction."""
    sens = sensitivities()
    s_mat = np.vstack([C @ da + dc @ A for da, dc in zip(sens["d_a"], sens["d_c"])])
    t_mat = np.vstack([C @ dw + dc @ BW for dw, dc in zip(sens["d_bw"], sens["d_c"])])
    u_mat = np.vstack([C @ db + dc @ BU for db, dc in zip(sens["d_bu"], sens["d_c"])])
    g = np.hstack([A, BW])
    l_mat = np.hstack([s_mat, t_mat])
    x, p = np.zeros(2), np.eye(2)
    out = []
    for k in range(len(y)):
        if arrived[k]:
            n_inv = np.linalg.inv(np.block([[p, np.zeros((2, 1))], [np.zeros((1, 2)), Q]]))
            m = n_inv + lam * l_mat.T @ l_mat
            b = n_inv @ np.concatenate([x, [0.0]]) - lam * l_mat.T @ (u_mat @ u[k])
            z = np.linalg.solve(m, b)
            x = g @ z + BU @ u[k]
            p = g @ np.linalg.inv(m) @ g.T
            gain = p @ C.T @ np.linalg.inv(C @ p @ C.T + R)
            x = x + gain @ (y[k] - C @ x)
            p = p - gain @ C @ p
        else:
            x = A @ x + BU @ u[k]
            p = A @ p @ A.T + BW @ Q @ BW.T
        out.append(x.copy())
    return np.array(out)


def test_estimator_bad_input() -> None:
    with pytest.raises(dpcs.InvalidError) as e:
        dpcs.KalmanFilter(A, BU, BW, C, Q, np.eye(2))
    assert isinstance(e.value, ValueError)
    kf = dpcs.KalmanFilter(A, BU, BW, C, Q, R)
    with pytest.raises(dpcs.InvalidError, match="u"):
        kf.step([1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="lambda"):
        dpcs.RobustEstimator(A, BU, BW, C, Q, R, lam=-1.0, **sensitivities())
