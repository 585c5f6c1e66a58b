"""Bad input from Python is refused with a typed error that names the argument: array shapes
and lengths, matrices that are not positive definite, non-finite design matrices, malformed
checkpoints, a batch on no threads."""

from __future__ import annotations

import numpy as np
import pytest

import dpcs

A, BU, BW, C, Q, R = np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(2), np.eye(2), np.eye(2)


def kalman(**changes: object) -> dpcs.KalmanFilter:
    args = dict(a=A, b_u=BU, b_w=BW, c=C, q=Q, r=R)
    kwargs = {k: changes.pop(k) for k in ("x0", "p0") if k in changes}
    args.update(changes)
    return dpcs.KalmanFilter(*args.values(), **kwargs)


@pytest.mark.parametrize(
    "changes, field, words",
    [
        ({"a": np.ones((2, 3))}, "model.a", "2×2, got 2×3"),
        ({"b_u": np.ones((3, 1))}, "model.b_u", "2×1, got 3×1"),
        ({"c": np.ones((2, 3))}, "model.c", "2×2, got 2×3"),
        ({"x0": np.zeros(3)}, "x0", "length 2, got 3"),
        ({"q": -np.eye(2)}, "model.q", "positive definite"),
        ({"q": np.array([[1.0, 2.0], [0.0, 1.0]])}, "model.q", "symmetric"),
        ({"r": np.zeros((2, 2))}, "model.r", "positive definite"),
        ({"p0": -np.eye(2)}, "p0", "positive definite"),
        ({"a": np.array([[np.nan, 0.0], [0.0, 1.0]])}, "model.a", "finite"),
    ],
)
def test_estimator_model_faults_name_the_argument(changes: dict, field: str, words: str) -> None:
    with pytest.raises(dpcs.InvalidError, match=words) as e:
        kalman(**changes)
    assert e.value.field == field  # type: ignore[attr-defined]


def test_estimator_step_and_filter_faults_name_the_argument() -> None:
    k = kalman()
    for args, field in [
        (([0.0], [1.0, 2.0, 3.0]), "y"),
        (([0.0, 1.0], [1.0, 2.0]), "u"),
        (([0.0], [1.0, 2.0], [True]), "arrived"),
    ]:
        with pytest.raises(dpcs.InvalidError) as e:
            k.step(*args)
        assert e.value.field == field  # type: ignore[attr-defined]
    with pytest.raises(dpcs.NonFiniteError, match="channel 0"):
        k.step([0.0], [np.nan, 2.0])
    np.testing.assert_array_equal(k.estimate, np.zeros(2))  # left unchanged
    with pytest.raises(dpcs.InvalidError, match="5 rows") as e:
        k.filter(np.zeros((5, 1)), np.zeros((4, 2)))
    with pytest.raises(dpcs.InvalidError, match="positive definite") as e:
        k.reset(np.zeros(2), -np.eye(2))
    assert e.value.field == "p0"  # type: ignore[attr-defined]


def test_robust_estimator_sensitivities_and_penalty_are_checked() -> None:
    good = dict(d_a=[A], d_bw=[BW], d_bu=[BU], d_c=[C])
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.RobustEstimator(A, BU, BW, C, Q, R, **good, lam=-1.0)
    assert e.value.field == "lambda"  # type: ignore[attr-defined]
    with pytest.raises(dpcs.InvalidError, match="one entry per parameter") as e:
        dpcs.RobustEstimator(A, BU, BW, C, Q, R, **{**good, "d_a": [A, A]}, lam=1.0)
    assert e.value.field == "sensitivity.d_bw"  # type: ignore[attr-defined]
    with pytest.raises(dpcs.InvalidError, match="2×2, got 3×3") as e:
        dpcs.RobustEstimator(A, BU, BW, C, Q, R, **{**good, "d_a": [np.eye(3)]}, lam=1.0)
    assert e.value.field == "sensitivity.d_a[0]"  # type: ignore[attr-defined]


PLANT = dict(
    a=np.array([[0.0, 1.0], [-1.0, -1.0]]),
    b1=np.array([[0.0], [1.0]]),
    c1=np.array([[1.0, 0.0]]),
    b2=np.array([[0.0], [1.0]]),
    d11=np.zeros((1, 1)),
    d12=np.zeros((1, 1)),
)


def design(**changes: object) -> dpcs.ControllerDesign:
    plant = {**PLANT, **{k: v for k, v in changes.items() if k in PLANT}}
    options = {k: v for k, v in changes.items() if k not in PLANT}
    options.setdefault("controller", "I")
    return dpcs.design_controller(*plant.values(), **options)  # type: ignore[arg-type]


def test_design_matrices_that_are_not_finite_or_misshapen_are_named() -> None:
    nan_a = PLANT["a"].copy()
    nan_a[0, 0] = np.nan
    with pytest.raises(dpcs.NonFiniteError, match="NaN") as e:
        design(a=nan_a)
    assert e.value.field == "plant.A[0]"  # type: ignore[attr-defined]
    with pytest.raises(dpcs.NonFiniteError, match="inf") as e:
        design(b2=np.array([[np.inf], [1.0]]))
    assert e.value.field == "plant.B2"  # type: ignore[attr-defined]
    with pytest.raises(dpcs.InvalidError, match="3 × 1, expected 2 × 1") as e:
        design(b1=np.ones((3, 1)))
    assert e.value.field == "plant.B1[0]"  # type: ignore[attr-defined]


def test_design_options_out_of_range_are_named() -> None:
    for options, error, field in [
        ({"controller": "IV"}, dpcs.InvalidError, "controller"),
        ({"controller": "II", "h": -1.0}, dpcs.OutOfRangeError, "delay.h"),
        ({"u_max": [-1.0]}, dpcs.OutOfRangeError, "force.u_max[0]"),
        ({"settings": {"nope": 1}}, dpcs.InvalidError, "settings"),
    ]:
        with pytest.raises(error) as e:
            design(**options)
        assert e.value.field == field, options  # type: ignore[attr-defined]
    assert design().gamma > 0  # the unchanged plant designs


@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", "not a dpcs checkpoint"),
        ('{"a": 1}', "missing field `state`"),
        ("", "not a dpcs checkpoint"),
    ],
)
def test_malformed_checkpoints_are_refused(text: str, words: str) -> None:
    from conftest import short_scenario

    with pytest.raises(dpcs.InvalidError, match=words) as e:
        dpcs.Simulation.resume(short_scenario(), text)
    assert e.value.field == "checkpoint"  # type: ignore[attr-defined]


@pytest.mark.parametrize("threads", [0, -1])
def test_run_many_on_no_threads_is_refused(threads: int) -> None:
    with pytest.raises(dpcs.OutOfRangeError, match=">= 1") as e:
        dpcs.run_many([dpcs.Scenario()], threads=threads)
    assert e.value.field == "threads"  # type: ignore[attr-defined]
