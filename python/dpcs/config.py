"""Scenario classes: views of the root package's scenario file schema.

A :class:`Scenario` is the JSON of the Rust ``dpcs::scenario::Scenario`` — the same document
``dpcs run FILE.json`` reads (``Scenario.from_file`` also reads the TOML form). Its sections
have classes of their own: :class:`Catenary` (a preset and overrides), :class:`Pantograph` (a
preset or explicit parameters, and its offset behind the leader), :class:`Passage`,
:class:`Integrator`, :class:`Output`, :class:`Recording` and :class:`Control`.

Rust is the one schema: it fills the defaults, rejects unknown keys and wrong types when an
object is made, and checks the values when the scenario is compiled (:meth:`Scenario.validate`
or :class:`~dpcs.Simulation`), naming the offending field (``ValueError`` subclasses from
:mod:`dpcs.errors`). Objects are immutable; change a copy with :meth:`replace`. Equality compares
the JSON content; pickling rebuilds from the JSON.
"""

from __future__ import annotations

import copy
import json
import os
from typing import Any, Dict, List, Optional, Sequence, TypeVar, Union

from . import _dpcs
from .errors import InvalidError

__all__ = [
    "Catenary",
    "Control",
    "Integrator",
    "Output",
    "Passage",
    "Pantograph",
    "Recording",
    "Scenario",
    "catenary_presets",
    "pantograph_presets",
]

_T = TypeVar("_T", bound="_JsonConfig")


def catenary_presets() -> List[str]:
    """Names of the catenary presets (``dpcs presets`` describes them)."""
    return list(_dpcs.preset_names()[0])


def pantograph_presets() -> List[str]:
    """Names of the pantograph presets."""
    return list(_dpcs.preset_names()[1])


def _plain(value: Any) -> Any:
    """The JSON form of a value that may hold config objects or paths."""
    if isinstance(value, _JsonConfig):
        return value.to_dict()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def _normalise(kind: str, data: Dict[str, Any]) -> Dict[str, Any]:
    return json.loads(_dpcs.normalise(kind, json.dumps(data)))


def _locate(kind: str, data: Any) -> Optional[str]:
    """The path of the value Rust refused (its type errors name no field): each key is tried
    alone, descending into sections and the pantograph list."""
    if not isinstance(data, dict):
        return None
    for key, value in data.items():
        try:
            _normalise(kind, {key: value})
            continue
        except InvalidError:
            pass
        inner: Optional[str] = None
        if kind == "scenario" and key == "pantographs" and isinstance(value, list):
            for i, p in enumerate(value):
                try:
                    _normalise("pantograph", p)
                except InvalidError:
                    sub = _locate("pantograph", p)
                    inner = f"[{i}]" + (f".{sub}" if sub else "")
                    break
            return key + (inner or "")
        if kind == "scenario" and key in _SECTION_KINDS:
            inner = _locate(key, value)
        return key + (f".{inner}" if inner else "")
    return None


class _JsonConfig:
    """Common machinery: a normalised dict, read-only attribute access, JSON, pickle."""

    _kind: str = ""
    __slots__ = ("_data",)
    _data: Dict[str, Any]

    @classmethod
    def _from_data(cls: type[_T], data: Dict[str, Any]) -> _T:
        obj = object.__new__(cls)
        plain = _plain(data)
        try:
            normalised = _normalise(cls._kind, plain)
        except InvalidError as e:
            if getattr(e, "field", None) != "scenario":
                raise
            where = _locate(cls._kind, plain)
            if where is None:
                raise
            prefix = "" if cls._kind == "scenario" else f"{cls._kind}."
            err = InvalidError(f"{prefix}{where}: {e.reason}")  # type: ignore[attr-defined]
            err.field = f"{prefix}{where}"
            err.reason = e.reason  # type: ignore[attr-defined]
            raise err from None
        object.__setattr__(obj, "_data", normalised)
        return obj

    @classmethod
    def from_json(cls: type[_T], text: str) -> _T:
        """Parses JSON (missing fields take their defaults; unknown fields are an error)."""
        return cls._from_data(json.loads(text))

    @classmethod
    def from_dict(cls: type[_T], data: Dict[str, Any]) -> _T:
        """Builds from a dict of the JSON form."""
        return cls._from_data(copy.deepcopy(data))

    def to_json(self, *, indent: Optional[int] = None) -> str:
        """The JSON form (what the Rust side reads)."""
        return json.dumps(self._data, indent=indent)

    def to_dict(self) -> Dict[str, Any]:
        """A deep copy of the JSON form as a dict."""
        return copy.deepcopy(self._data)

    def replace(self: _T, **changes: Any) -> _T:
        """A copy with fields changed (section values as objects or dicts)."""
        data = self.to_dict()
        for key, value in changes.items():
            if key not in data:
                raise TypeError(f"{type(self).__name__} has no field {key!r}")
            data[key] = _plain(value)
        return type(self)._from_data(data)

    def __getattr__(self, name: str) -> Any:
        try:
            value = object.__getattribute__(self, "_data")[name]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no field {name!r}") from None
        return copy.deepcopy(value)

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is immutable; use .replace({name}=...)")

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self._data))

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        return self._data == other._data  # type: ignore[attr-defined]

    __hash__ = None  # type: ignore[assignment]

    def __reduce__(self) -> Any:
        return (type(self).from_json, (self.to_json(),))

    def _changed(self, skip: Sequence[str] = ()) -> str:
        """``key=value`` for every field that differs from the section's default."""
        default = _normalise(self._kind, {})
        return ", ".join(
            f"{k}={v!r}"
            for k, v in self._data.items()
            if k not in skip and v != default.get(k)
        )

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._changed()})"


class _Section(_JsonConfig):
    """A scenario section given by keyword (``None`` keeps a field's default)."""

    __slots__ = ()

    def __init__(self, **fields: Any) -> None:
        data = {k: v for k, v in fields.items() if v is not None}
        object.__setattr__(self, "_data", type(self)._from_data(data)._data)


class Catenary(_Section):
    """The ``catenary`` section: a preset and overrides of its most-varied parameters, or a
    catenary of one's own given whole.

    Presets (:func:`catenary_presets`): ``wuhan_guangzhou`` (default: 20 spans of 50 m),
    ``en50318_2002`` (the standard's reference model), ``benchmark_55m``. Overrides, ``None``
    keeping the preset's value: ``n_spans``, ``element_length_m``, ``contact_tension_n``,
    ``messenger_tension_n``, ``presag_m``, ``rayleigh_alpha`` [1/s], ``rayleigh_beta`` [s],
    ``height_errors`` (``{"std_m": …, "seed": …}``: random contact-wire height errors at the
    droppers, std in [0, 0.05] m; the same seed gives the same line), ``line`` (a CSV line
    table, one row per dropper: ``span``, ``span_length_m``, ``dropper_x_m``, optional
    ``height_offset_m``; it replaces the spans and droppers and excludes ``n_spans``),
    ``height_profile`` (a CSV ``x_m``, ``z_m`` contact-wire height deviation, interpolated to the
    droppers and added to their design heights). Instead of a preset: ``params`` (a full ``CatenaryParams`` dict, as :meth:`params` returns)
    or ``file`` (a ``.json`` or ``.toml`` file holding one); either excludes the preset and the
    overrides. :meth:`params` gives the full parameter set.
    """

    _kind = "catenary"
    __slots__ = ()

    def __init__(
        self,
        preset: Optional[str] = None,
        *,
        params: Optional[Dict[str, Any]] = None,
        file: Union[str, "os.PathLike[str]", None] = None,
        n_spans: Optional[int] = None,
        element_length_m: Optional[float] = None,
        contact_tension_n: Optional[float] = None,
        messenger_tension_n: Optional[float] = None,
        presag_m: Optional[float] = None,
        rayleigh_alpha: Optional[float] = None,
        rayleigh_beta: Optional[float] = None,
        height_errors: Optional[Dict[str, Any]] = None,
        line: Union[str, "os.PathLike[str]", None] = None,
        height_profile: Union[str, "os.PathLike[str]", None] = None,
    ) -> None:
        super().__init__(
            preset=preset,
            params=params,
            file=file,
            n_spans=n_spans,
            element_length_m=element_length_m,
            contact_tension_n=contact_tension_n,
            messenger_tension_n=messenger_tension_n,
            presag_m=presag_m,
            rayleigh_alpha=rayleigh_alpha,
            rayleigh_beta=rayleigh_beta,
            height_errors=height_errors,
            line=line,
            height_profile=height_profile,
        )

    @classmethod
    def wuhan_guangzhou(cls, **overrides: Any) -> "Catenary":
        """The Wuhan–Guangzhou preset."""
        return cls("wuhan_guangzhou", **overrides)

    @classmethod
    def en50318_2002(cls, **overrides: Any) -> "Catenary":
        """The EN 50318:2002 reference catenary."""
        return cls("en50318_2002", **overrides)

    @classmethod
    def benchmark_55m(cls, **overrides: Any) -> "Catenary":
        """The 55 m-span benchmark catenary."""
        return cls("benchmark_55m", **overrides)

    @property
    def preset(self) -> Optional[str]:
        """The preset's name; ``None`` for a catenary of one's own (``params`` or ``file``)."""
        return self._data.get("preset")  # type: ignore[no-any-return]

    def params(self) -> Dict[str, Any]:
        """The full catenary parameters (``CatenaryParams``): the preset with the overrides, or
        the catenary of one's own (read from ``file``)."""
        return json.loads(_dpcs.catenary_params(self.to_json()))

    def __repr__(self) -> str:
        rest = self._changed(skip=("preset",))
        preset = self._data.get("preset")
        head = repr(preset) if preset is not None else ""
        sep = ", " if head and rest else ""
        return f"Catenary({head}{sep}{rest})"


class Pantograph(_Section):
    """One entry of ``pantographs``: a preset (:func:`pantograph_presets`: ``sss400plus``
    (default), ``dsa380``, ``en50318``) or explicit ``params`` (a ``PantographParams`` dict, as
    :meth:`params` returns), its distance ``offset_m`` behind the leading pantograph [m] and an
    optional ``static_lift_n`` override [N]."""

    _kind = "pantograph"
    __slots__ = ()

    def __init__(
        self,
        preset: str = "sss400plus",
        *,
        offset_m: Optional[float] = None,
        static_lift_n: Optional[float] = None,
        params: Optional[Dict[str, Any]] = None,
    ) -> None:
        super().__init__(
            preset=preset,
            offset_m=offset_m,
            static_lift_n=static_lift_n,
            params=params,
        )

    @classmethod
    def sss400plus(cls, **fields: Any) -> "Pantograph":
        """The SSS400+ preset."""
        return cls("sss400plus", **fields)

    @classmethod
    def dsa380(cls, **fields: Any) -> "Pantograph":
        """The DSA380 preset."""
        return cls("dsa380", **fields)

    @classmethod
    def en50318(cls, **fields: Any) -> "Pantograph":
        """The EN 50318 reference pantograph."""
        return cls("en50318", **fields)

    def params(self) -> Dict[str, Any]:
        """The full, validated lumped parameters (``PantographParams``: ``name``, ``stages``
        head first, ``static_lift``, ``aero``, …)."""
        return json.loads(_dpcs.pantograph_params(self.to_json()))

    def __repr__(self) -> str:
        rest = self._changed(skip=("preset",))
        return f"Pantograph({self._data['preset']!r}{', ' + rest if rest else ''})"


class Passage(_Section):
    """The ``passage`` section: ``analysed_spans`` (default 8, the middle spans each
    pantograph's statistics are taken over), ``start_margin_m`` (default half a span),
    ``end_margin_m`` (default 5), ``duration_s`` (default: until the rearmost pantograph is past
    the section)."""

    _kind = "passage"
    __slots__ = ()


class Integrator(_Section):
    """The ``integrator`` section: ``dt_s`` (1e-3), ``scheme`` (``"hht"`` or ``"newmark"``),
    ``hht_alpha`` (−0.05), ``contact_stiffness_n_m`` (50 000), ``solver`` (``"low_rank"`` or
    ``"refactor"``), ``initial`` (``"static_equilibrium"`` or ``"undeformed"``),
    ``divergence_limit_m`` (5), ``max_active_set_iterations`` (20), ``step_threads`` (1, or 2:
    half of each step on a helper thread, the same results to the bit)."""

    _kind = "integrator"
    __slots__ = ()


class Output(_Section):
    """The ``output`` section (in-memory record): ``decimation`` of the pantograph signals and
    ``field_decimation`` of the support uplift (default 1 each)."""

    _kind = "output"
    __slots__ = ()


class Recording(_Section):
    """The ``recording`` section (MCAP run log): ``mcap`` (output path; default none) and
    ``decimation`` (write every n-th step; default 1). ``Simulation.run(mcap=...)`` overrides
    the path."""

    _kind = "recording"
    __slots__ = ()


class Control(_Section):
    """The control section of a scenario: the active pantographs' controller design and closed loop — the
    keys of the ``[control]`` table of a scenario file (``src/scenario/control.rs`` documents
    each with its unit, default and range). ``Control()`` is Controller III designed for
    [0, 30] ms under a fixed 30 ms actuator delay.

    Design: ``controller`` (``"I"`` no delay, ``"II"`` known delay, ``"III"`` delay in a range),
    ``design_delay_ms`` and ``design_delay_min_ms`` (default: the actuator delay's range),
    ``delay_bound`` (``"jensen"`` or ``"wirtinger"``), weights ``q_force``, ``q_integral``,
    ``q_input``, ``rho``, the control-oriented model's ``com_spans`` and ``com_margin``, the
    collector box ``uncertainty``, the pantograph the design assumes ``nominal_preset`` or
    ``nominal_params``, or an explicit ``gain`` instead of a design.
    Loop: ``u_max_n`` (force bound [N]), ``control_period_ms``, ``delay_policy`` (``"warn"`` or
    ``"reject"`` an actuator delay outside the design range), and the sub-tables
    ``delay`` (``delay.kind``: ``"none"``, ``"fixed"`` with ``delay.ms``, ``"time_varying"`` —
    the seed's u(t − τ(t)), τ redrawn every control step — or ``"networked"`` — newest-arrived
    packets, milder — with ``delay.min_ms`` and ``delay.max_ms``),
    ``sensors`` (``sensors.displacement_noise_m``, ``sensors.velocity_noise_m_s``,
    ``sensors.force_noise_n``, ``sensors.actuator_force_noise_n`` — an actuator force sensor,
    absent by default: the estimator then takes the force the controller's own commands imply —,
    ``sensors.arrival_probability``, ``sensors.seed``),
    ``estimator`` (``estimator.kind``: ``"robust"`` or ``"kalman"``; ``estimator.lambda``,
    ``estimator.disturbance_std_n``, ``estimator.model_stiffness_n_m``) and ``feedforward``
    (absent: none; ``feedforward.max_frequency_hz``, ``feedforward.learning_rate``,
    ``feedforward.min_modulus_margin``, ``feedforward.coefficient_cap_n``,
    ``feedforward.max_phase_error_deg``, ``feedforward.divergence_factor``,
    ``feedforward.budget_fraction``, ``feedforward.contact_stiffness_n_m``,
    ``feedforward.contact_damping_n_s_m``, ``feedforward.nominal_delay_ms``)."""

    _kind = "control"
    __slots__ = ()


_SECTION_KINDS = ("catenary", "passage", "integrator", "output", "recording", "control")
_SECTION_CLASSES: Dict[str, type[_JsonConfig]] = {
    "catenary": Catenary,
    "passage": Passage,
    "integrator": Integrator,
    "output": Output,
    "recording": Recording,
    "control": Control,
}

_Sec = Union[_JsonConfig, Dict[str, Any], None]


class Scenario(_JsonConfig):
    """One run: the train (speed and pantographs) on a catenary, and the numerical settings.

    Every argument is keyword-only and ``None`` keeps the default, which is the
    ``double_pantograph`` example's set-up: ``speed_kmh=360``, ``catenary="wuhan_guangzhou"``
    (a preset name, :class:`Catenary` or dict), ``pantographs`` two SSS400+ 150 m apart (a
    list of preset names, :class:`Pantograph` or dicts; a bare name leads at offset 0 — give
    the trailing ones as ``Pantograph(name, offset_m=...)``), and default :class:`Passage`,
    :class:`Integrator`, :class:`Output`, :class:`Recording`; ``control=None`` is the passive
    train, ``control=Control(...)`` (or ``True`` for the default controller) the active one.
    """

    _kind = "scenario"
    __slots__ = ()

    def __init__(
        self,
        *,
        speed_kmh: Optional[float] = None,
        catenary: Union[str, Catenary, Dict[str, Any], None] = None,
        pantographs: Optional[Sequence[Union[str, Pantograph, Dict[str, Any]]]] = None,
        passage: _Sec = None,
        integrator: _Sec = None,
        output: _Sec = None,
        recording: _Sec = None,
        control: Union[_JsonConfig, Dict[str, Any], bool, None] = None,
    ) -> None:
        data: Dict[str, Any] = {}
        if speed_kmh is not None:
            data["speed_kmh"] = speed_kmh
        if catenary is not None:
            data["catenary"] = Catenary(catenary) if isinstance(catenary, str) else catenary
        if pantographs is not None:
            data["pantographs"] = [Pantograph(p) if isinstance(p, str) else p for p in pantographs]
        for key, value in (
            ("passage", passage),
            ("integrator", integrator),
            ("output", output),
            ("recording", recording),
        ):
            if value is not None:
                data[key] = value
        if control is True:
            data["control"] = Control()
        elif control is not None and control is not False:
            data["control"] = control
        object.__setattr__(self, "_data", type(self)._from_data(data)._data)

    @classmethod
    def default(cls) -> "Scenario":
        """The default scenario (as ``Scenario()``)."""
        return cls()

    @classmethod
    def single(cls, pantograph: Union[str, Pantograph] = "sss400plus", **kw: Any) -> "Scenario":
        """One pantograph (the leader only); other keywords as for :class:`Scenario`."""
        return cls(pantographs=[pantograph], **kw)

    @classmethod
    def double(
        cls, spacing_m: float = 150.0, pantograph: str = "sss400plus", **kw: Any
    ) -> "Scenario":
        """Two identical pantographs ``spacing_m`` apart (the seed paper's 150 m by default)."""
        return cls(
            pantographs=[Pantograph(pantograph), Pantograph(pantograph, offset_m=spacing_m)], **kw
        )

    @classmethod
    def from_file(cls, path: Union[str, "os.PathLike[str]"]) -> "Scenario":
        """Reads a scenario file (``.toml`` or ``.json``, as ``dpcs run`` does)."""
        return cls.from_json(_dpcs.read_scenario_file(os.fspath(path)))

    def controlled(self, control: Union[Control, Dict[str, Any], None] = None) -> "Scenario":
        """This scenario with the active pantographs of ``control`` (default :class:`Control`)."""
        return self.replace(control=Control() if control is None else control)

    def passive(self) -> "Scenario":
        """This scenario without control."""
        return self.replace(control=None)

    def validate(self) -> "Scenario":
        """Checks every value by compiling the scenario (shape-finds the catenary; about 0.1 s
        for the default); raises the error naming the field, else returns ``self``."""
        _dpcs.validate(self.to_json())
        return self

    @property
    def catenary(self) -> Catenary:  # type: ignore[override]
        """The catenary section."""
        return Catenary.from_dict(self._data["catenary"])

    @property
    def pantographs(self) -> List[Pantograph]:  # type: ignore[override]
        """The pantographs, leading first."""
        return [Pantograph.from_dict(p) for p in self._data["pantographs"]]

    @property
    def passage(self) -> Passage:  # type: ignore[override]
        """The passage section."""
        return Passage.from_dict(self._data["passage"])

    @property
    def integrator(self) -> Integrator:  # type: ignore[override]
        """The integrator section."""
        return Integrator.from_dict(self._data["integrator"])

    @property
    def output(self) -> Output:  # type: ignore[override]
        """The output section."""
        return Output.from_dict(self._data["output"])

    @property
    def recording(self) -> Recording:  # type: ignore[override]
        """The recording section."""
        return Recording.from_dict(self._data["recording"])

    @property
    def control(self) -> Optional[Control]:  # type: ignore[override]
        """The control section, or ``None`` for passive pantographs."""
        c = self._data.get("control")
        return None if c is None else Control.from_dict(c)

    @property
    def is_controlled(self) -> bool:
        """Whether the scenario has a control section."""
        return self._data.get("control") is not None

    def __repr__(self) -> str:
        parts = [
            f"speed_kmh={self._data['speed_kmh']!r}",
            f"catenary={self.catenary!r}",
            f"pantographs={self.pantographs!r}",
        ]
        for key in _SECTION_KINDS[1:]:
            value = getattr(self, key)
            if value is None:
                continue
            if key == "control" or value != _SECTION_CLASSES[key]():
                parts.append(f"{key}={value!r}")
        return f"Scenario({', '.join(parts)})"
