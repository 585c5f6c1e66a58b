"""Scenario classes: the root package's schema and defaults, JSON and pickle round-trips,
equality, repr, bad input."""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest

import dpcs
from dpcs import _dpcs

REPO = Path(__file__).resolve().parents[2]


def test_defaults_are_the_root_scenario_defaults() -> None:
    s = dpcs.Scenario()
    assert json.loads(s.to_json()) == json.loads(_dpcs.default_scenario())
    assert s.speed_kmh == 360.0
    assert s.catenary == dpcs.Catenary("wuhan_guangzhou")
    assert [p.offset_m for p in s.pantographs] == [0.0, 150.0]
    assert all(p.preset == "sss400plus" for p in s.pantographs)
    assert s.passage.analysed_spans == 8
    assert s.integrator.dt_s == 1e-3 and s.integrator.scheme == "hht"
    assert s.integrator.hht_alpha == -0.05
    assert s.control is None and not s.is_controlled
    assert s.catenary.params()["n_spans"] == 20
    assert s.pantographs[0].params()["name"] == "sss400plus"


def test_presets_and_keyword_changes() -> None:
    c = dpcs.Catenary.en50318_2002(n_spans=12)
    assert c.preset == "en50318_2002" and c.n_spans == 12
    assert c.params()["n_spans"] == 12 and c.params()["name"] == "en50318_2002"
    assert dpcs.Pantograph.dsa380().params()["name"] == "dsa380"
    assert dpcs.Pantograph(static_lift_n=90.0).params()["static_lift"] == 90.0
    s = dpcs.Scenario(catenary="benchmark_55m", pantographs=["dsa380"], speed_kmh=300)
    assert s.catenary.preset == "benchmark_55m" and s.pantographs == [dpcs.Pantograph("dsa380")]
    assert s.speed_kmh == 300.0
    assert dpcs.Scenario.double() == dpcs.Scenario()
    assert dpcs.Scenario.double(spacing_m=200.0).pantographs[1].offset_m == 200.0
    assert len(dpcs.Scenario.single().pantographs) == 1
    assert "benchmark_55m" in dpcs.catenary_presets() and "en50318" in dpcs.pantograph_presets()


def test_the_same_document_as_a_scenario_file() -> None:
    """The Python JSON is the `dpcs run` file format: the example TOML files read as the
    Scenarios built from keywords with the same values."""
    scenarios = REPO / "examples" / "scenarios"
    assert dpcs.Scenario.from_file(scenarios / "default.toml") == dpcs.Scenario()
    controlled = dpcs.Scenario.from_file(scenarios / "controlled.toml")
    assert controlled.is_controlled and controlled.control.controller == "III"
    assert dpcs.Scenario.from_json(controlled.to_json()) == controlled
    with pytest.raises(dpcs.RecordError, match="cannot read"):
        dpcs.Scenario.from_file(scenarios / "missing.toml")


@pytest.mark.parametrize(
    "scenario",
    [
        dpcs.Scenario(),
        dpcs.Scenario(
            catenary=dpcs.Catenary(n_spans=10, contact_tension_n=28_000.0),
            pantographs=[dpcs.Pantograph("dsa380"), dpcs.Pantograph("dsa380", offset_m=200)],
            speed_kmh=320.5,
            integrator=dpcs.Integrator(scheme="newmark", solver="refactor"),
            output=dpcs.Output(decimation=2, field_decimation=5),
            recording=dpcs.Recording(decimation=10),
            control=dpcs.Control(controller="II", delay={"kind": "fixed", "ms": 20.0}),
        ),
    ],
)
def test_json_and_pickle_round_trips(scenario: dpcs.Scenario) -> None:
    assert dpcs.Scenario.from_json(scenario.to_json()) == scenario
    assert dpcs.Scenario.from_json(scenario.to_json(indent=2)) == scenario
    assert pickle.loads(pickle.dumps(scenario)) == scenario
    parts = [scenario.catenary, scenario.passage, scenario.integrator, *scenario.pantographs]
    if scenario.control is not None:
        parts.append(scenario.control)
    for part in parts:
        assert pickle.loads(pickle.dumps(part)) == part
        assert type(part).from_json(part.to_json()) == part


def test_equality_repr_and_immutability() -> None:
    a, b = dpcs.Scenario(), dpcs.Scenario()
    assert a == b and a is not b
    c = a.replace(speed_kmh=300.0)
    assert c != a and c.speed_kmh == 300.0 and a.speed_kmh == 360.0
    assert repr(a) == (
        "Scenario(speed_kmh=360.0, catenary=Catenary('wuhan_guangzhou'), pantographs="
        "[Pantograph('sss400plus'), Pantograph('sss400plus', offset_m=150.0)])"
    )
    assert eval(repr(a), {"Scenario": dpcs.Scenario, **vars(dpcs)}) == a
    d = a.replace(passage=dpcs.Passage(analysed_spans=4)).controlled()
    assert "passage=Passage(analysed_spans=4)" in repr(d) and "control=Control()" in repr(d)
    assert eval(repr(d), vars(dpcs)) == d
    assert d.passive() == a.replace(passage=dpcs.Passage(analysed_spans=4))
    with pytest.raises(AttributeError):
        a.speed_kmh = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        a.replace(sped_kmh=1.0)


def test_missing_fields_take_defaults() -> None:
    assert dpcs.Scenario.from_json('{"speed_kmh": 300}') == dpcs.Scenario(speed_kmh=300)
    assert dpcs.Scenario.from_json('{"catenary": {"n_spans": 12}}').catenary == dpcs.Catenary(
        n_spans=12
    )


def test_schema_errors_are_value_errors_naming_the_key() -> None:
    with pytest.raises(dpcs.InvalidError, match="unknown field `sped`") as e:
        dpcs.Scenario.from_json('{"sped": 3}')
    assert isinstance(e.value, ValueError) and e.value.field == "sped"
    with pytest.raises(dpcs.InvalidError, match="unknown field `analysed_span`") as e:
        dpcs.Passage(analysed_span=3)
    assert e.value.field == "analysed_span"
    # serde's type errors name no field: the Python side finds it.
    with pytest.raises(dpcs.InvalidError, match="invalid type") as e:
        dpcs.Scenario(speed_kmh="fast")  # type: ignore[arg-type]
    assert e.value.field == "speed_kmh" and str(e.value).startswith("speed_kmh: ")
    with pytest.raises(dpcs.InvalidError) as e:
        dpcs.Scenario.from_dict({"pantographs": [{}, {"offset_m": "far"}]})
    assert e.value.field == "pantographs[1].offset_m", e.value.field
    with pytest.raises(dpcs.InvalidError, match="unknown variant") as e:
        dpcs.Integrator(scheme="euler")
    assert e.value.field == "integrator.scheme"


def test_value_errors_name_the_field_with_the_rust_message() -> None:
    """Values are checked when the scenario is compiled (validate() or Simulation()); the
    message is the root package's, e.g. what `dpcs run` prints for the same file."""
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.Scenario(speed_kmh=-5.0).validate()
    assert isinstance(e.value, ValueError) and isinstance(e.value, dpcs.DpcsError)
    assert e.value.field == "speed_kmh" and "speed_kmh" in str(e.value)
    with pytest.raises(dpcs.InvalidError, match="unknown preset") as e:
        dpcs.Catenary("nowhere").params()
    assert e.value.field == "catenary.preset"
    with pytest.raises(dpcs.InvalidError, match="offset") as e:
        dpcs.Scenario(pantographs=[dpcs.Pantograph(offset_m=10.0)]).validate()
    assert e.value.field == "pantographs[0].offset_m"
    with pytest.raises(ValueError, match="integrator.dt_s"):
        dpcs.Simulation(dpcs.Scenario(integrator=dpcs.Integrator(dt_s=0.0)))
    with pytest.raises(dpcs.OutOfRangeError, match="passage.analysed_spans") as e:
        dpcs.Simulation(
            dpcs.Scenario(catenary=dpcs.Catenary(n_spans=8), passage=dpcs.Passage(analysed_spans=9))
        )
    assert e.value.field == "passage.analysed_spans"
    assert dpcs.Scenario().validate() == dpcs.Scenario()


def test_a_catenary_of_ones_own_inline_or_from_a_file() -> None:
    """`Catenary(params=...)` and `Catenary(file=...)` are the scenario's `[catenary] params` and
    `file`: the example file (a copy of benchmark_55m on 6 spans) gives the preset's parameters,
    and a preset key next to them is refused naming the keys."""
    scenarios = REPO / "examples" / "scenarios"
    own = dpcs.Scenario.from_file(scenarios / "own_catenary.toml")
    assert own.catenary.preset is None
    from_file = own.catenary.params()
    preset = dpcs.Catenary("benchmark_55m", n_spans=6, element_length_m=1.0).params()
    assert from_file["name"] == "my_line"
    assert {**from_file, "name": "benchmark_55m"} == preset
    inline = dpcs.Catenary(params=preset)
    assert inline.params() == preset and inline.preset is None
    assert dpcs.Catenary(file=scenarios / "own_catenary_line.json").params() == from_file
    assert dpcs.Scenario.from_json(dpcs.Scenario(catenary=inline).to_json()).catenary == inline
    with pytest.raises(dpcs.InvalidError, match="catenary.n_spans") as e:
        dpcs.Catenary(params=preset, n_spans=4).params()
    assert e.value.field == "catenary.params"
    bad = {**preset, "contact_wire": {**preset["contact_wire"], "tension": -1.0}}
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.Scenario(catenary=dpcs.Catenary(params=bad)).validate()
    assert e.value.field == "catenary.params.contact_wire.tension"


def test_height_errors_from_python() -> None:
    """``Catenary(height_errors=…)``: the key reaches the Rust catenary parameters (which
    otherwise equal the design line's) and an out-of-range spread is refused, naming the key."""
    irregular = dpcs.Catenary(n_spans=6, height_errors={"std_m": 0.001, "seed": 4})
    params = irregular.params()
    assert params["height_errors"] == {"std_m": 0.001, "seed": 4}
    design = dpcs.Catenary(n_spans=6).params()
    assert "height_errors" not in design
    assert {k: v for k, v in params.items() if k != "height_errors"} == design
    with pytest.raises(dpcs.OutOfRangeError) as e:
        dpcs.Simulation(
            dpcs.Scenario(
                catenary=dpcs.Catenary(n_spans=6, height_errors={"std_m": 0.2, "seed": 1}),
                passage=dpcs.Passage(analysed_spans=2),
            )
        )
    assert e.value.field == "catenary.height_errors.std_m"


def _documented_keys(doc: str) -> set:
    """The ``key`` and ``section.key`` names a docstring quotes (quoted values excluded)."""
    import re

    return set(re.findall(r"``([a-z][a-z0-9_]*(?:\.[a-z][a-z0-9_]*)?)``", doc))


def test_control_docstring_names_exactly_the_schema_keys() -> None:
    """Every key of the ``[control]`` schema (and of its delay, sensors, estimator and
    feedforward tables) is in ``dpcs.Control``'s docstring, and the docstring names no key the
    schema does not have."""
    defaults = dpcs.Control(feedforward={}).to_dict()
    schema = set(defaults)
    for section in ("delay", "sensors", "estimator", "feedforward"):
        schema |= {f"{section}.{k}" for k in defaults[section]}
    documented = _documented_keys(dpcs.Control.__doc__ or "")
    assert documented - schema == set(), "documented but not in the schema"
    assert schema - documented == set(), "in the schema but not documented"


def test_old_delay_kind_names_the_new_one() -> None:
    with pytest.raises(dpcs.InvalidError, match='"networked".*"time_varying"'):
        dpcs.Control(delay={"kind": "random"})
    for kind in ("none", "fixed", "time_varying", "networked"):
        assert dpcs.Control(delay={"kind": kind}).delay["kind"] == kind
