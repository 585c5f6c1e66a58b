"""Scenario and parameter classes.

Each class is a thin, immutable view of the JSON of a Rust serde struct (``Scenario``,
``CatenaryParams``, ``PantographParams``): Rust fills the defaults, rejects unknown fields and
validates values, so there is one schema, and ``to_json`` output is what the Rust side reads.
Change a copy with :meth:`replace`; equality compares the JSON content; pickling rebuilds from
the JSON.
"""

from __future__ import annotations

import copy
import json
from typing import Any, Dict, Optional, Sequence, TypeVar, Union

from . import _dpcs

__all__ = ["Catenary", "Pantograph", "Scenario"]

_T = TypeVar("_T", bound="_JsonConfig")


class _JsonConfig:
    """Common machinery: a validated dict, read-only attribute access, JSON, pickle."""

    _kind: str = ""
    __slots__ = ("_data",)
    _data: Dict[str, Any]

    @classmethod
    def _from_data(cls: type[_T], data: Dict[str, Any]) -> _T:
        obj = object.__new__(cls)
        normalised = _dpcs.normalise(cls._kind, json.dumps(data))
        object.__setattr__(obj, "_data", json.loads(normalised))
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
        """A validated copy with top-level fields changed (nested values as dicts or objects)."""
        data = self.to_dict()
        for key, value in changes.items():
            if key not in data:
                raise TypeError(f"{type(self).__name__} has no field {key!r}")
            data[key] = value.to_dict() if isinstance(value, _JsonConfig) else value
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


class Catenary(_JsonConfig):
    """Catenary parameters (``dpcs_core::catenary::CatenaryParams``), from a preset.

    Presets: ``wuhan_guangzhou`` (default: 20 spans of 50 m, stitched, 350 km/h line),
    ``en50318_2002`` (the reference model of the standard), ``benchmark_55m``. Keyword arguments
    change top-level fields, e.g. ``Catenary(n_spans=10)``.
    """

    _kind = "catenary"
    __slots__ = ()

    def __init__(self, preset: str = "wuhan_guangzhou", **changes: Any) -> None:
        base = type(self).from_json(_dpcs.catenary_preset(preset))
        object.__setattr__(self, "_data", base.replace(**changes)._data if changes else base._data)

    @classmethod
    def wuhan_guangzhou(cls, **changes: Any) -> "Catenary":
        """The Wuhan–Guangzhou preset."""
        return cls("wuhan_guangzhou", **changes)

    @classmethod
    def en50318_2002(cls, **changes: Any) -> "Catenary":
        """The EN 50318:2002 reference catenary."""
        return cls("en50318_2002", **changes)

    @classmethod
    def benchmark_55m(cls, **changes: Any) -> "Catenary":
        """The 55 m-span benchmark catenary."""
        return cls("benchmark_55m", **changes)

    def __repr__(self) -> str:
        d = self._data
        return (
            f"Catenary({d['name']!r}, n_spans={d['n_spans']}, span_length={d['span_length']}, "
            f"element_length={d['mesh']['element_length']})"
        )


class Pantograph(_JsonConfig):
    """Pantograph parameters (``dpcs_core::pantograph::PantographParams``), from a preset.

    Presets: ``sss400plus`` (default), ``dsa380``, ``en50318``.
    """

    _kind = "pantograph"
    __slots__ = ()

    def __init__(self, preset: str = "sss400plus", **changes: Any) -> None:
        base = type(self).from_json(_dpcs.pantograph_preset(preset))
        object.__setattr__(self, "_data", base.replace(**changes)._data if changes else base._data)

    @classmethod
    def sss400plus(cls, **changes: Any) -> "Pantograph":
        """The SSS400+ preset."""
        return cls("sss400plus", **changes)

    @classmethod
    def dsa380(cls, **changes: Any) -> "Pantograph":
        """The DSA380 preset."""
        return cls("dsa380", **changes)

    @classmethod
    def en50318(cls, **changes: Any) -> "Pantograph":
        """The EN 50318 reference pantograph."""
        return cls("en50318", **changes)

    def __repr__(self) -> str:
        d = self._data
        return (
            f"Pantograph({d['name']!r}, stages={len(d['stages'])}, "
            f"static_lift={d['static_lift']})"
        )


def _as_data(value: Union[str, _JsonConfig, Dict[str, Any]], cls: type[_JsonConfig]) -> Any:
    if isinstance(value, str):
        return cls(value).to_dict()  # type: ignore[call-arg]
    if isinstance(value, _JsonConfig):
        return value.to_dict()
    return copy.deepcopy(value)


class Scenario(_JsonConfig):
    """One train passage (the Rust ``Scenario`` of ``dpcs._dpcs``).

    Every argument is keyword-only; ``None`` keeps the Rust default, which is the
    ``double_pantograph`` example's set-up: ``catenary="wuhan_guangzhou"``,
    ``pantograph="sss400plus"``, ``offsets=(0.0, 150.0)`` [m behind the leader],
    ``analysed_spans=8`` (the middle spans; each pantograph's own passage over them is
    analysed), ``speed_kmh=360.0``, ``dt=1e-3`` [s], ``integrator={"Hht": {"alpha": -0.05}}``
    (or ``"Newmark"``), ``contact_stiffness=50000.0`` [N/m], ``solver="LowRank"`` (or
    ``"Refactor"``), ``output={"decimation": 1, "field_decimation": 1, "supports": True,
    "droppers": False}``.
    """

    _kind = "scenario"
    __slots__ = ()

    def __init__(
        self,
        *,
        catenary: Union[str, Catenary, Dict[str, Any], None] = None,
        pantograph: Union[str, Pantograph, Dict[str, Any], None] = None,
        offsets: Optional[Sequence[float]] = None,
        analysed_spans: Optional[int] = None,
        speed_kmh: Optional[float] = None,
        dt: Optional[float] = None,
        integrator: Union[str, Dict[str, Any], None] = None,
        contact_stiffness: Optional[float] = None,
        solver: Optional[str] = None,
        output: Optional[Dict[str, Any]] = None,
    ) -> None:
        data: Dict[str, Any] = {}
        if catenary is not None:
            data["catenary"] = _as_data(catenary, Catenary)
        if pantograph is not None:
            data["pantograph"] = _as_data(pantograph, Pantograph)
        for key, value in (
            ("offsets", None if offsets is None else [float(o) for o in offsets]),
            ("analysed_spans", analysed_spans),
            ("speed_kmh", speed_kmh),
            ("dt", dt),
            ("integrator", integrator),
            ("contact_stiffness", contact_stiffness),
            ("solver", solver),
            ("output", output),
        ):
            if value is not None:
                data[key] = value
        object.__setattr__(self, "_data", type(self)._from_data(data)._data)

    @classmethod
    def default(cls) -> "Scenario":
        """The default scenario (as ``Scenario()``)."""
        return cls()

    @property
    def catenary(self) -> Catenary:  # type: ignore[override]
        """The catenary parameters."""
        return Catenary.from_dict(self._data["catenary"])

    @property
    def pantograph(self) -> Pantograph:  # type: ignore[override]
        """The pantograph parameters (every pantograph of the train)."""
        return Pantograph.from_dict(self._data["pantograph"])

    def __repr__(self) -> str:
        d = self._data
        return (
            f"Scenario(catenary={self.catenary!r}, pantograph={self.pantograph!r}, "
            f"offsets={d['offsets']}, analysed_spans={d['analysed_spans']}, "
            f"speed_kmh={d['speed_kmh']}, dt={d['dt']}, integrator={d['integrator']!r}, "
            f"contact_stiffness={d['contact_stiffness']}, solver={d['solver']!r}, "
            f"output={d['output']!r})"
        )
