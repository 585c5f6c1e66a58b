"""Property tests of the scenario constructors (hypothesis): any numbers given to the sections
the input bounds concern (step, decimations, spacing, duration, delays, probabilities) either
construct and validate, or raise a typed :class:`dpcs.InputError` naming a scenario key — never
another exception, never a crash. Validation only: nothing is simulated.
"""

from __future__ import annotations

import math

import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import dpcs  # noqa: E402

SCENARIO_KEYS = (
    "speed_kmh",
    "catenary",
    "pantographs",
    "passage",
    "integrator",
    "output",
    "recording",
    "control",
    # A section built on its own (dpcs.Pantograph(...)) names its kind: it has no index yet.
    "pantograph",
)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=1e-6, max_value=1e3),
    st.sampled_from([0.0, -1.0, 1e-3, 5e-3, 0.02, 10.0, 1e300]),
)
counts = st.one_of(st.integers(min_value=0, max_value=2**64 - 1), st.integers(min_value=0, max_value=60))


def _outcome(build) -> None:
    """Builds and validates; a failure must be a typed input error naming a scenario key."""
    try:
        build().validate()
    except dpcs.InputError as e:
        field = getattr(e, "field", "")
        head = field.split(".")[0].split("[")[0]
        assert head in SCENARIO_KEYS, f"{type(e).__name__} names {field!r}: {e}"
        assert str(e)


small = dict(catenary=dpcs.Catenary(n_spans=4, element_length_m=1.0), passage={"analysed_spans": 2})


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(dt=numbers, decimation=counts, recording=counts, duration=st.one_of(st.none(), numbers))
def test_integrator_output_and_passage_values(dt, decimation, recording, duration) -> None:
    passage = {"analysed_spans": 2}
    if duration is not None:
        passage["duration_s"] = duration
    _outcome(
        lambda: dpcs.Scenario(
            catenary=small["catenary"],
            pantographs=["sss400plus"],
            passage=passage,
            integrator={"dt_s": dt},
            output={"decimation": decimation},
            recording={"decimation": max(recording, 0)},
        )
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(offsets=st.lists(st.one_of(numbers, st.just(0.0)), min_size=1, max_size=4))
def test_pantograph_offsets(offsets) -> None:
    offsets = [0.0] + [o for o in offsets[1:]]
    _outcome(
        lambda: dpcs.Scenario(
            catenary=small["catenary"],
            pantographs=[dpcs.Pantograph(offset_m=o) for o in offsets],
            passage=small["passage"],
        )
    )


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=numbers, max_ms=numbers, period=numbers)
def test_control_probabilities_and_delays(p, max_ms, period) -> None:
    control = {
        "controller": "I",
        "control_period_ms": period,
        "delay": {"kind": "time_varying", "max_ms": max_ms},
        "sensors": {"arrival_probability": p},
    }
    _outcome(
        lambda: dpcs.Scenario(
            catenary=small["catenary"],
            pantographs=["sss400plus"],
            passage=small["passage"],
            control=control,
        )
    )
    if not (math.isfinite(p) and 0.0 < p <= 1.0):
        with pytest.raises(dpcs.InputError):
            dpcs.Scenario(
                catenary=small["catenary"],
                pantographs=["sss400plus"],
                passage=small["passage"],
                control=dict(control, delay={"kind": "none"}, control_period_ms=1.0),
            ).validate()


def test_a_nan_reading_names_the_estimator_step() -> None:
    """A sensor fault mid-record: a typed NonFiniteError with the step and channel; the estimate
    is left as it was, so the next good reading continues the record."""
    one = [[1.0]]
    kf = dpcs.KalmanFilter(one, one, one, one, [[0.01]], one)
    for k in range(3):
        kf.step([0.0], [0.1 * k])
    before = kf.estimate.copy() if hasattr(kf, "estimate") else None
    with pytest.raises(dpcs.NonFiniteError) as e:
        kf.step([0.0], [float("nan")])
    assert e.value.step == 3 and e.value.index == 0 and math.isnan(e.value.value)
    assert "estimator step 3" in str(e.value)
    if before is not None:
        assert (kf.estimate == before).all()
    kf.step([0.0], [0.3])  # still usable
