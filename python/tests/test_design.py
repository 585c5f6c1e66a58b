"""Controller design from Python against the analytic H∞ optimum of a scalar plant."""

from __future__ import annotations

import numpy as np
import pytest

import dpcs


def test_scalar_state_feedback_reaches_the_analytic_optimum() -> None:
    # ẋ = a x + w + u, z = (x, u), u = k x: ‖T‖∞ = √(1 + k²)/|a + k| (peak at ω = 0), minimised
    # for a < 0 at k = 1/a with γ* = 1/√(1 + a²). a = −1: k = −1, γ* = 1/√2.
    d = dpcs.design_controller(
        [[-1.0]], [[1.0]], [[1.0], [0.0]], [[1.0]], [[0.0], [0.0]], [[0.0], [1.0]], controller="I"
    )
    assert d.status == "Feasible"
    assert d.gain is not None and d.gain.shape == (1, 1)
    assert d.gamma == pytest.approx(1.0 / np.sqrt(2.0), rel=2e-3)
    assert d.gain[0, 0] == pytest.approx(-1.0, abs=0.05)
    v = d.verification
    assert v is not None and v["peak_below_gamma"]
    assert max(v["spectral_abscissa"]) < 0.0
    k = d.gain[0, 0]
    assert v["peak_max"] == pytest.approx(np.sqrt(1 + k * k) / abs(-1.0 + k), rel=1e-3)
    assert d.record["stats"]["solves"] > 0


def test_design_bad_input() -> None:
    with pytest.raises(dpcs.InvalidError):
        dpcs.design_controller([[-1.0]], [[1.0]], [[1.0], [0.0]], [[1.0, 2.0]], [[0.0], [0.0]], [[0.0], [1.0]], controller="I")
    with pytest.raises(ValueError, match="h2"):
        dpcs.design_controller([[-1.0]], [[1.0]], [[1.0], [0.0]], [[1.0]], [[0.0], [0.0]], [[0.0], [1.0]], controller="III", h1=0.0, h2=-1.0)
