"""Property tests of the scenario constructors (hypothesis): any numbers given to the sections
the input bounds concern (step, decimations, spacing, duration, delays, probabilities) either
construct and validate, or raise a typed :class:`dpcs.InputError` naming a scenario key — never
another exception, never a crash — and every input that breaks a bound stated in its key's
documentation (not finite, ≤ 0 where it must be positive, a zero decimation, a probability
outside (0, 1]) is refused: "accepted" is never enough for those. (Which key the refusal names
depends on the order of the checks — a value may also break a bound derived from the others,
such as a step too long for the mesh — so any scenario key is accepted there.) Validation
only: nothing is simulated.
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


def _outcome(build, must_refuse: dict) -> None:
    """Builds and validates; a failure must be a typed input error naming a scenario key.
    ``must_refuse`` maps a key to whether its value breaks a documented bound: if any does,
    the input must be refused."""
    bad = sorted(k for k, broken in must_refuse.items() if broken)
    try:
        build().validate()
    except dpcs.InputError as e:
        field = getattr(e, "field", "")
        head = field.split(".")[0].split("[")[0]
        assert head in SCENARIO_KEYS, f"{type(e).__name__} names {field!r}: {e}"
        assert str(e)
    else:
        assert not bad, f"accepted although {bad} break their bounds"


def _not_positive(x: float) -> bool:
    return not (math.isfinite(x) and x > 0.0)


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
        ),
        {
            "dt_s": _not_positive(dt),
            "output.decimation": decimation == 0,
            "recording.decimation": recording == 0,
            "duration_s": duration is not None and _not_positive(duration),
        },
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
        ),
        {"offset_m": any(not (math.isfinite(o) and o >= 0.0) for o in offsets)},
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
        ),
        {
            "arrival_probability": not (math.isfinite(p) and 0.0 < p <= 1.0),
            "control_period_ms": _not_positive(period),
            "max_ms": not (math.isfinite(max_ms) and max_ms >= 0.0),
        },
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


@pytest.mark.parametrize(
    "section, field",
    [
        ({"integrator": {"dt_s": float("nan")}}, "integrator.dt_s"),
        ({"integrator": {"dt_s": -1e-3}}, "integrator.dt_s"),
        ({"integrator": {"dt_s": 0.0}}, "integrator.dt_s"),
        ({"output": {"decimation": 0}}, "output.decimation"),
        ({"passage": {"analysed_spans": 2, "duration_s": float("inf")}}, "passage.duration_s"),
        ({"speed_kmh": float("nan")}, "speed_kmh"),
        ({"speed_kmh": -10.0}, "speed_kmh"),
    ],
)
def test_one_broken_bound_is_refused_naming_its_key(section: dict, field: str) -> None:
    args = dict(catenary=small["catenary"], pantographs=["sss400plus"], passage=small["passage"])
    args.update(section)
    with pytest.raises(dpcs.InputError) as e:
        dpcs.Scenario(**args).validate()
    assert e.value.field == field, str(e.value)  # type: ignore[attr-defined]
