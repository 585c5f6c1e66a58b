"""Scenario/config classes: Rust defaults, JSON and pickle round-trips, equality, bad input."""

from __future__ import annotations

import json
import pickle

import pytest

import dpcs
from dpcs import _dpcs


def test_defaults_are_the_rust_defaults() -> None:
    s = dpcs.Scenario()
    assert json.loads(s.to_json()) == json.loads(_dpcs.default_scenario())
    assert s.speed_kmh == 360.0
    assert s.offsets == [0.0, 150.0]
    assert s.analysed_spans == 8
    assert s.dt == 1e-3
    assert s.integrator == {"Hht": {"alpha": -0.05}}
    assert s.catenary.name == "wuhan_guangzhou"
    assert s.catenary.n_spans == 20
    assert s.pantograph.name == "sss400plus"


def test_presets_and_keyword_changes() -> None:
    c = dpcs.Catenary.en50318_2002(n_spans=12)
    assert c.name == "en50318_2002" and c.n_spans == 12
    assert dpcs.Pantograph.dsa380().name == "dsa380"
    s = dpcs.Scenario(catenary="benchmark_55m", pantograph=dpcs.Pantograph.dsa380(), speed_kmh=300)
    assert s.catenary.name == "benchmark_55m" and s.pantograph.name == "dsa380"
    assert s.speed_kmh == 300.0


@pytest.mark.parametrize(
    "scenario",
    [
        dpcs.Scenario(),
        dpcs.Scenario(
            catenary=dpcs.Catenary(n_spans=10),
            speed_kmh=320.5,
            integrator="Newmark",
            solver="Refactor",
            output={"decimation": 2, "field_decimation": 5, "supports": True, "droppers": True},
        ),
    ],
)
def test_json_and_pickle_round_trips(scenario: dpcs.Scenario) -> None:
    assert dpcs.Scenario.from_json(scenario.to_json()) == scenario
    assert dpcs.Scenario.from_json(scenario.to_json(indent=2)) == scenario
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    for part in (scenario.catenary, scenario.pantograph):
        assert pickle.loads(pickle.dumps(part)) == part
        assert type(part).from_json(part.to_json()) == part


def test_equality_repr_and_immutability() -> None:
    a, b = dpcs.Scenario(), dpcs.Scenario()
    assert a == b and a is not b
    c = a.replace(speed_kmh=300.0)
    assert c != a and c.speed_kmh == 300.0 and a.speed_kmh == 360.0
    assert "speed_kmh=360.0" in repr(a) and "wuhan_guangzhou" in repr(a)
    with pytest.raises(AttributeError):
        a.speed_kmh = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        a.replace(sped_kmh=1.0)


def test_missing_fields_take_defaults() -> None:
    assert dpcs.Scenario.from_json('{"speed_kmh": 300}') == dpcs.Scenario(speed_kmh=300)


def test_bad_input_raises_value_errors_naming_the_field() -> None:
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.Scenario(speed_kmh=-5.0)
    assert isinstance(e.value, ValueError) and isinstance(e.value, dpcs.DpcsError)
    assert e.value.field == "speed_kmh" and "speed_kmh" in str(e.value)
    with pytest.raises(dpcs.InvalidError, match="sped"):
        dpcs.Scenario.from_json('{"sped": 3}')
    with pytest.raises(dpcs.InvalidError, match="unknown preset"):
        dpcs.Catenary("nowhere")
    with pytest.raises(dpcs.InvalidError, match="offsets"):
        dpcs.Scenario(offsets=[10.0, 150.0])
    with pytest.raises(ValueError, match="dt"):
        dpcs.Scenario(dt=0.0)


def test_bad_value_found_at_build_names_the_field() -> None:
    # Too many analysed spans is only known against the catenary: reported at Simulation().
    with pytest.raises(dpcs.OutOfRangeError, match="analysed_spans") as e:
        dpcs.Simulation(dpcs.Scenario(catenary=dpcs.Catenary(n_spans=8), analysed_spans=9))
    assert e.value.field == "analysed_spans"
