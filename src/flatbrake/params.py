"""Validated, immutable parameter dataclasses.

Every parameter set of flatbrake is a frozen dataclass deriving from :class:`Params`.
Each field is declared with :func:`param`, which records its unit, its allowed range and
a one-line description; :meth:`Params.validate` (run on construction) rejects NaN, wrong
types and out-of-range values with a :class:`~flatbrake.errors.ParameterError` that names
the field, the value and the range.

Example
-------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Wheel(Params):
...     radius: float = param(0.3, unit="m", lo=0.0, lo_open=True, doc="rolling radius")
>>> Wheel(radius=-1.0)
Traceback (most recent call last):
...
flatbrake.errors.ParameterError: Wheel.radius = -1.0 m is outside the allowed range (0, inf)
"""

from __future__ import annotations

import dataclasses
import functools
import math
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, Self, TypeVar

from flatbrake.errors import ParameterError

__all__ = ["Params", "choice", "param", "range_text"]

_INF = math.inf
P = TypeVar("P", bound="Params")


def param(
    default: Any,
    *,
    unit: str = "-",
    lo: float = -_INF,
    hi: float = _INF,
    lo_open: bool = False,
    hi_open: bool = False,
    doc: str = "",
) -> Any:
    """Declare a numeric dataclass field with unit and allowed range.

    Parameters
    ----------
    default
        Default value (a number, or a tuple of numbers for a sequence field).
    unit
        SI unit, shown in messages and ``describe()``.
    lo, hi
        Bounds of the allowed range; each element of a tuple field is checked.
    lo_open, hi_open
        Whether the bound itself is excluded.
    doc
        One-line description.
    """
    meta = {"unit": unit, "lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "doc": doc}
    return dataclasses.field(default=default, metadata=meta)


def choice(default: str, options: tuple[str, ...], *, doc: str = "") -> Any:
    """Declare a string field restricted to ``options``."""
    if default not in options:
        raise ValueError(f"default {default!r} not in {options}")
    return dataclasses.field(default=default, metadata={"choices": options, "doc": doc, "unit": ""})


def range_text(meta: Mapping[str, Any]) -> str:
    """Human-readable interval of a field, e.g. ``(0, inf)`` or ``[0, 1]``."""
    lo, hi = meta.get("lo", -_INF), meta.get("hi", _INF)
    left = "(" if meta.get("lo_open") or lo == -_INF else "["
    right = ")" if meta.get("hi_open") or hi == _INF else "]"
    return f"{left}{_fmt(lo)}, {_fmt(hi)}{right}"


def _fmt(x: float) -> str:
    if x == _INF:
        return "inf"
    if x == -_INF:
        return "-inf"
    return f"{x:g}"


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    """``typing.get_type_hints`` of a parameter class, evaluated once per class.

    The annotations are strings (``from __future__ import annotations``), and evaluating
    them compiles each one: done on every validation, it was a sixth of building a run.
    """
    return typing.get_type_hints(cls)


def _in_range(x: float, meta: Mapping[str, Any]) -> bool:
    lo, hi = meta.get("lo", -_INF), meta.get("hi", _INF)
    if meta.get("lo_open") and not x > lo:
        return False
    if not meta.get("lo_open") and not x >= lo:
        return False
    if meta.get("hi_open") and not x < hi:
        return False
    return meta.get("hi_open") or x <= hi


#: magnitudes a number may have where its range is open-ended: beyond them the model's
#: arithmetic overflows or divides by (nearly) zero (an unbounded ``hi``; an open ``lo = 0``)
MAX_MAGNITUDE = 1e12
MIN_MAGNITUDE = 1e-12


def _supported_magnitude(x: float, meta: Mapping[str, Any]) -> bool:
    if meta.get("hi", _INF) == _INF and abs(x) > MAX_MAGNITUDE:
        return False
    if meta.get("lo", -_INF) == -_INF and abs(x) > MAX_MAGNITUDE:
        return False
    return not (meta.get("lo_open") and meta.get("lo") == 0.0 and 0.0 < abs(x) < MIN_MAGNITUDE)


def _tuple_item(tp: Any) -> Any:
    args = typing.get_args(tp)
    return args[0] if args else Any


def _over_default(f: dataclasses.Field, tp: type, value: Any) -> Any:
    """A nested table laid over its field's default group, key by key.

    A field whose default is not the group's class defaults (``default_factory`` returns,
    say, a limiter with its own margin) keeps those defaults for the keys a table leaves
    out; a table of one key changes that key only.
    """
    factory = f.default_factory
    if not isinstance(value, Mapping) or factory is dataclasses.MISSING or factory is tp:
        return value
    base = factory()
    if not isinstance(base, Params):
        return value
    return _deep_merge(base.to_dict(), value)


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def _is_params_type(tp: Any) -> bool:
    return isinstance(tp, type) and issubclass(tp, Params)


class Params:
    """Base of every frozen parameter dataclass: validation and (de)serialisation.

    Subclasses are declared with ``@dataclass(frozen=True)`` and fields from :func:`param`
    or :func:`choice`; nested parameter groups are fields whose type is another
    :class:`Params` subclass. Subclasses may override :meth:`check` for relations between
    fields (call ``super().check()`` is not needed; :meth:`validate` calls it after the
    per-field checks).
    """

    #: Optional name shown in messages instead of the class name (e.g. a TOML table).
    label: ClassVar[str] = ""

    def __post_init__(self) -> None:
        self.validate()

    # -- validation -------------------------------------------------------------------
    def _where(self, name: str) -> str:
        return f"{self.label or type(self).__name__}.{name}"

    def validate(self) -> None:
        """Check every field's type and range, then :meth:`check`.

        Raises
        ------
        ParameterError
            Naming the field, the value and the allowed range.
        """
        hints = _type_hints(type(self))
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            tp = hints.get(f.name, Any)
            where = self._where(f.name)
            meta = f.metadata
            if _is_params_type(tp):
                if not isinstance(value, tp):
                    raise ParameterError(f"{where} must be a {tp.__name__}, got {type(value).__name__}")
                continue
            if "choices" in meta:
                if value not in meta["choices"]:
                    opts = ", ".join(meta["choices"])
                    raise ParameterError(f"{where} = {value!r} is not one of: {opts}")
                continue
            if tp is bool:
                if not isinstance(value, bool):
                    raise ParameterError(f"{where} must be true or false, got {value!r}")
                continue
            if tp is str:
                if not isinstance(value, str):
                    raise ParameterError(f"{where} must be a string, got {value!r}")
                continue
            if tp in (float, int):
                self._check_number(where, value, meta, integer=tp is int)
                continue
            origin = typing.get_origin(tp)
            if origin is tuple:
                if not isinstance(value, tuple):
                    raise ParameterError(f"{where} must be a sequence, got {value!r}")
                item = _tuple_item(tp)
                for i, v in enumerate(value):
                    if _is_params_type(item):
                        if not isinstance(v, item):
                            raise ParameterError(f"{where}[{i}] must be a {item.__name__}")
                    else:
                        self._check_number(f"{where}[{i}]", v, meta, integer=False)
                continue
        self.check()

    @staticmethod
    def _check_number(where: str, value: Any, meta: Mapping[str, Any], *, integer: bool) -> None:
        unit = meta.get("unit", "-")
        unit_txt = "" if unit in ("-", "") else f" {unit}"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f"{where} must be a number, got {value!r}")
        if integer and not float(value).is_integer():
            raise ParameterError(f"{where} must be a whole number, got {value!r}")
        if math.isnan(value):
            raise ParameterError(f"{where} is NaN; allowed range {range_text(meta)}{unit_txt}")
        if not _in_range(float(value), meta):
            raise ParameterError(
                f"{where} = {value!r}{unit_txt} is outside the allowed range {range_text(meta)}"
            )
        if not _supported_magnitude(float(value), meta):
            raise ParameterError(
                f"{where} = {value!r}{unit_txt} is outside the allowed range {range_text(meta)} "
                f"with magnitudes in [{_fmt(MIN_MAGNITUDE)}, {_fmt(MAX_MAGNITUDE)}] on its open side"
            )

    def check(self) -> None:
        """Relations between fields; override in subclasses. Raise :class:`ParameterError`."""

    # -- construction -----------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, where: str = "") -> Self:
        """Build from a mapping (e.g. a TOML table), rejecting unknown keys.

        Parameters
        ----------
        data
            Field values; missing fields take their defaults, nested tables build nested
            parameter groups.
        where
            Prefix for messages (the TOML table path), e.g. ``"plant.tyre"``.
        """
        prefix = where or cls.label or cls.__name__
        if not isinstance(data, Mapping):
            raise ParameterError(f"{prefix} must be a table of parameters, got {data!r}")
        hints = _type_hints(cls)
        names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        unknown = sorted(set(data) - names)
        if unknown:
            allowed = ", ".join(sorted(names))
            raise ParameterError(f"{prefix}: unknown key(s) {', '.join(unknown)}; allowed: {allowed}")
        kwargs: dict[str, Any] = {}
        fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
        for key, value in data.items():
            tp = hints.get(key, Any)
            if _is_params_type(tp):
                kwargs[key] = tp.from_dict(_over_default(fields[key], tp, value), where=f"{prefix}.{key}")
            elif tp is float and isinstance(value, int) and not isinstance(value, bool):
                kwargs[key] = float(value)
            elif typing.get_origin(tp) is tuple:
                if not isinstance(value, (list, tuple)):
                    raise ParameterError(f"{prefix}.{key} must be a list, got {value!r}")
                item = _tuple_item(tp)
                if _is_params_type(item):
                    kwargs[key] = tuple(
                        item.from_dict(v, where=f"{prefix}.{key}[{i}]") for i, v in enumerate(value)
                    )
                else:
                    kwargs[key] = tuple(
                        float(v) if isinstance(v, int) and not isinstance(v, bool) else v for v in value
                    )
            else:
                kwargs[key] = value
        try:
            obj = cls(**kwargs)
        except ParameterError as exc:
            msg = str(exc)
            cls_name = cls.label or cls.__name__
            if where and msg.startswith(cls_name + "."):
                msg = prefix + msg[len(cls_name):]
            raise ParameterError(msg) from None
        return obj

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of all fields (nested groups as nested dicts, tuples as lists)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            if isinstance(v, Params):
                out[f.name] = v.to_dict()
            elif isinstance(v, tuple):
                out[f.name] = [e.to_dict() if isinstance(e, Params) else e for e in v]
            else:
                out[f.name] = v
        return out

    def replace(self, **changes: Any) -> Self:
        """Copy with some fields changed (validated), like :func:`dataclasses.replace`."""
        return dataclasses.replace(self, **changes)  # type: ignore[type-var]

    @classmethod
    def describe(cls) -> list[tuple[str, str, str, str]]:
        """Rows ``(name, unit, range, doc)`` for every field, for help texts and docs."""
        rows = []
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            m = f.metadata
            rng = ", ".join(m["choices"]) if "choices" in m else range_text(m)
            rows.append((f.name, m.get("unit", ""), rng, m.get("doc", "")))
        return rows

