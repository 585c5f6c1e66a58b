"""dpcs.metrics against numpy-computed references and an independent type-5 implementation."""

from __future__ import annotations

import ast
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

import dpcs
from dpcs import _dpcs

FS = 1000.0


def butterworth_zero_phase_gain(f: float, fs: float, fc: float, order: int) -> float:
    """|H|² of a bilinear (pre-warped) Butterworth: the analytic reference for filtfilt."""
    r = math.tan(math.pi * f / fs) / math.tan(math.pi * fc / fs)
    return 1.0 / (1.0 + r ** (2 * order))


def amplitude(y: np.ndarray, f: float, sl: slice) -> float:
    """Amplitude of the f component of y[sl] by least squares on sin and cos (numpy)."""
    t = np.arange(len(y))[sl] / FS
    basis = np.column_stack([np.sin(2 * np.pi * f * t), np.cos(2 * np.pi * f * t)])
    coef, *_ = np.linalg.lstsq(basis, y[sl], rcond=None)
    return float(np.hypot(*coef))


def type5_reference(data: list[float], p: float) -> float:
    """Hyndman–Fan type 5 written from the definition: sample k (1-based) sits at (k − 0.5)/n."""
    xs = sorted(data)
    n = len(xs)
    pos = n * p + 0.5  # 1-based fractional rank
    if pos <= 1:
        return xs[0]
    if pos >= n:
        return xs[-1]
    k = int(pos)
    return xs[k - 1] + (pos - k) * (xs[k] - xs[k - 1])


# --- low-pass -----------------------------------------------------------------------------


def test_low_pass_gain_matches_the_analytic_butterworth_response() -> None:
    t = np.arange(20_000) / FS
    freqs = [2.0, 5.0, 20.0, 35.0, 100.0]
    x = sum(np.sin(2 * np.pi * f * t + i) for i, f in enumerate(freqs))
    y = dpcs.low_pass(x, FS)
    assert y.shape == x.shape and y.dtype == np.float64
    for f in freqs:
        ref = butterworth_zero_phase_gain(f, FS, 20.0, 4)
        got = amplitude(y, f, slice(4000, 16000))
        assert got == pytest.approx(ref, rel=1e-3, abs=1e-7), f
    assert dpcs.low_pass_gain(20.0, FS)[1] == pytest.approx(0.5, abs=1e-12)
    assert dpcs.low_pass_gain(20.0, FS)[0] == pytest.approx(math.sqrt(0.5), abs=1e-12)


def test_low_pass_keeps_constants_and_ramps_up_to_the_ends() -> None:
    ramp = 100.0 + 0.05 * np.arange(3000)
    np.testing.assert_allclose(dpcs.low_pass(ramp, FS), ramp, rtol=0, atol=2e-4)
    np.testing.assert_allclose(dpcs.low_pass(np.full(500, 7.0), FS), 7.0, rtol=0, atol=1e-12)


def test_low_pass_accepts_lists_and_strided_views() -> None:
    x = np.sin(np.arange(4000) * 0.01)
    ref = dpcs.low_pass(x, FS)
    np.testing.assert_array_equal(dpcs.low_pass(list(x), FS), ref)
    wide = np.repeat(x, 2)[::2]  # non-contiguous view of the same samples
    np.testing.assert_array_equal(dpcs.low_pass(wide, FS), ref)


# --- EN 50318 statistics --------------------------------------------------------------------


def test_contact_force_stats_match_numpy() -> None:
    rng = np.random.default_rng(5)
    f = rng.uniform(-20.0, 250.0, 4001)
    s = dpcs.contact_force_stats(f)
    assert s.mean == pytest.approx(np.mean(f), rel=1e-12)
    assert s.std == pytest.approx(np.std(f, ddof=1), rel=1e-12)
    assert s.stat_max == pytest.approx(np.mean(f) + 3 * np.std(f, ddof=1), rel=1e-12)
    assert s.stat_min == pytest.approx(np.mean(f) - 3 * np.std(f, ddof=1), rel=1e-12)
    assert (s.max, s.min) == (f.max(), f.min())
    assert s.loss_pct == pytest.approx(100.0 * np.mean(f <= 0.0), abs=1e-12)


def test_en50318_stats_filter_the_record_then_take_the_window() -> None:
    rng = np.random.default_rng(9)
    t = np.arange(10_000) / FS
    force = 115.0 + 30.0 * np.sin(2 * np.pi * 1.5 * t) + 15.0 * rng.standard_normal(t.size)
    force[6000:6050] = 0.0  # a short loss of contact inside the window
    s = dpcs.en50318_stats(force, FS, window=(2000, 8000))
    filtered = dpcs.low_pass(force, FS)[2000:8000]
    assert s.mean == pytest.approx(filtered.mean(), rel=1e-12)
    assert s.std == pytest.approx(filtered.std(ddof=1), rel=1e-12)
    assert (s.max, s.min) == (filtered.max(), filtered.min())
    # Loss of contact is counted on the raw window: exactly the 50 zeroed samples.
    assert s.loss_pct == pytest.approx(100.0 * 50 / 6000, abs=1e-12)
    # The filter removes the white noise above 20 Hz, so σ drops towards the ripple's.
    assert s.std < force[2000:8000].std(ddof=1)


def test_max_uplift_and_metrics_names() -> None:
    supports = np.array([[0.0, 0.030, 0.012], [0.001, 0.0521, -0.004]])
    u = dpcs.max_uplift(supports)
    assert u.uplift_max_mm == pytest.approx(1e3 * supports.max(), rel=1e-12)
    assert (u.support, u.sample) == np.unravel_index(np.argmax(supports), supports.shape)
    m = dpcs.En50318Metrics.from_parts(dpcs.contact_force_stats([100.0, 120.0, 110.0]), u)
    assert list(m.to_dict()) == [
        "mean", "std", "stat_max", "stat_min", "max", "min", "uplift_max_mm", "loss_pct"
    ]


def test_acceptance_ranges_and_check() -> None:
    r = dpcs.acceptance_ranges(300)
    assert r["std"] == (32.0, 40.0) and r["stat_min"] == (-5.0, 20.0)
    inside = dpcs.En50318Metrics(
        mean=115.0, std=28.0, stat_max=199.0, stat_min=31.0, max=190.0, min=60.0,
        uplift_max_mm=50.0, loss_pct=0.0,
    )
    assert all(dpcs.check_acceptance(inside, 250).values())
    p = dpcs.check_acceptance(inside, 300)
    assert p["std"] is False and p["mean"] is True
    no_uplift = dpcs.En50318Metrics(**{**inside.to_dict(), "uplift_max_mm": None})
    assert dpcs.check_acceptance(no_uplift, 250)["uplift_max_mm"] is None
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.acceptance_ranges(275)
    assert e.value.field == "speed_kmh"


# --- quantiles, boxplots, SD reduction ----------------------------------------------------


def test_type5_quartiles_hand_computed() -> None:
    one_to_nine = np.arange(1.0, 10.0)
    np.testing.assert_allclose(
        dpcs.quantile_type5(one_to_nine, np.array([0.25, 0.5, 0.75])), [2.75, 5.0, 7.25]
    )
    assert dpcs.quantile_type5([4.0, 1.0, 3.0, 2.0], 0.25) == pytest.approx(1.5)
    assert isinstance(dpcs.quantile_type5([1.0, 2.0], 0.5), float)


def test_type5_matches_an_independent_python_implementation() -> None:
    rng = np.random.default_rng(1)
    for n in (1, 2, 3, 10, 257):
        data = rng.normal(100.0, 30.0, n)
        ps = np.linspace(0.0, 1.0, 101)
        got = dpcs.quantile_type5(data, ps)
        want = [type5_reference(list(data), p) for p in ps]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    # p's shape is kept.
    assert dpcs.quantile_type5(data, np.full((2, 3), 0.5)).shape == (2, 3)


def test_boxplot_stats_match_numpy_counts() -> None:
    rng = np.random.default_rng(2)
    data = np.concatenate([rng.normal(110.0, 20.0, 3000), [300.0, 320.0, -80.0]])
    b = dpcs.boxplot_stats(data)
    q1, med, q3 = (type5_reference(list(data), p) for p in (0.25, 0.5, 0.75))
    assert (b.q1, b.median, b.q3) == pytest.approx((q1, med, q3), abs=1e-9)
    lo, hi = q1 - 1.5 * (q3 - q1), q3 + 1.5 * (q3 - q1)
    assert b.outliers_below == int(np.sum(data < lo))
    assert b.outliers_above == int(np.sum(data > hi))
    assert b.lower_adjacent == data[data >= lo].min()
    assert b.upper_adjacent == data[data <= hi].max()
    assert b.mean == pytest.approx(data.mean(), rel=1e-12)
    assert b.n == data.size


def test_sd_reduction_against_numpy() -> None:
    rng = np.random.default_rng(3)
    passive = 110.0 + 35.0 * rng.standard_normal(5000)
    active = 112.0 + 28.0 * rng.standard_normal(5000)
    ref = (passive.std(ddof=1) - active.std(ddof=1)) / passive.std(ddof=1) * 100.0
    assert dpcs.sd_reduction_pct_of_series(passive, active) == pytest.approx(ref, rel=1e-12)
    assert dpcs.sd_reduction_pct(40.0, 30.0) == pytest.approx(25.0)


# --- errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "exc", "field"),
    [
        (lambda: dpcs.low_pass([], FS), dpcs.TooShortError, "x"),
        (lambda: dpcs.low_pass([1.0, float("nan")], FS), dpcs.NonFiniteError, "x"),
        (lambda: dpcs.low_pass([1.0, 2.0], 0.0), dpcs.OutOfRangeError, "sample_rate_hz"),
        (lambda: dpcs.low_pass([1.0, 2.0], -1.0), dpcs.OutOfRangeError, "sample_rate_hz"),
        (lambda: dpcs.low_pass([1.0, 2.0], 40.0), dpcs.OutOfRangeError, "cutoff_hz"),
        (lambda: dpcs.low_pass(np.zeros((2, 2)), FS), dpcs.InvalidError, None),
        (lambda: dpcs.contact_force_stats([1.0]), dpcs.TooShortError, "force"),
        (lambda: dpcs.en50318_stats(np.ones(100), FS, window=(50, 20)), dpcs.InvalidError, "window"),
        (lambda: dpcs.quantile_type5([1.0], 1.5), dpcs.OutOfRangeError, "ps[0]"),
        (lambda: dpcs.boxplot_stats([]), dpcs.TooShortError, "data"),
        (lambda: dpcs.sd_reduction_pct(0.0, 1.0), dpcs.OutOfRangeError, "sigma_passive"),
        (lambda: dpcs.max_uplift(np.zeros((0, 3))), dpcs.TooShortError, "supports"),
    ],
)
def test_bad_input_raises_typed_value_errors(call, exc, field) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(exc) as e:
        call()
    assert isinstance(e.value, dpcs.DpcsError) and isinstance(e.value, ValueError)
    if field is not None:
        assert e.value.field == field
        assert field in str(e.value)


# --- package surface ------------------------------------------------------------------------


def test_results_pickle_and_compare() -> None:
    s = dpcs.contact_force_stats([100.0, 120.0, 110.0])
    assert pickle.loads(pickle.dumps(s)) == s
    b = dpcs.boxplot_stats(np.arange(10.0))
    assert pickle.loads(pickle.dumps(b)) == b


def test_all_names_exist() -> None:
    for name in dpcs.__all__:
        assert hasattr(dpcs, name), name


def test_stub_matches_the_extension_module() -> None:
    """Stale-stub check: _dpcs.pyi declares exactly the extension's public names."""
    stub = Path(dpcs.__file__).with_name("_dpcs.pyi")
    tree = ast.parse(stub.read_text())
    declared = {n.name for n in tree.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    declared |= {
        n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
    }
    public = {n for n in dir(_dpcs) if not n.startswith("_")} | {"__version__"}
    assert declared == public


def test_installed_extension_is_this_version() -> None:
    info = dpcs.build_info()
    assert info["version"] == dpcs.__version__
    assert info["profile"] == "release"
