"""Declared layouts of the packed float vectors the compiled kernels read.

A compiled plant, controller or simulator reads its parameters and keeps its state in flat
``float64`` arrays. Each such vector is declared once, as a :class:`Layout` of named
:class:`Slot` s (name, unit, default, description); everything else is generated from that
declaration:

* the index constants, as an :class:`~enum.IntEnum` (``layout.index``), which numba
  folds into integer constants inside compiled code (``p[QC.MASS]``);
* :meth:`Layout.pack` -- the vector from keyword values (defaults for the rest, unknown
  names rejected);
* :meth:`Layout.unpack` and :meth:`Layout.describe` -- the vector read back by name, and
  as a readable table with units.

A layout may end in a variable-length *tail* (e.g. the shaping filter's matrices after a
controller's header): :attr:`Layout.size` is the header length, and :meth:`pack` takes
the tail as ``tail=``.

Example
-------
>>> L = Layout("wheel", [Slot("RADIUS", "m", 0.3, "rolling radius"), Slot("INERTIA", "kg m^2", 1.2)],
...            enum="W")
>>> W = L.index
>>> int(W.INERTIA), L.size
(1, 2)
>>> L.pack(RADIUS=0.31).tolist()
[0.31, 1.2]
>>> print(L.describe(L.pack()))
wheel
  RADIUS   0.3  m       rolling radius
  INERTIA  1.2  kg m^2
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Mapping, Sequence
from enum import IntEnum
from typing import Any, NamedTuple

import numpy as np

from flatbrake.errors import ParameterError

__all__ = ["Layout", "Slot"]


class Slot(NamedTuple):
    """One named entry of a packed vector."""

    name: str
    unit: str = "-"
    default: float = 0.0
    doc: str = ""


class Layout:
    """A packed float vector declared once: slots in order, optional variable tail.

    Parameters
    ----------
    name : str
        What the vector is (shown by :meth:`describe` and in error messages); also the
        name of the generated index enum.
    slots : sequence of Slot or tuple
        The entries in order; a tuple is ``Slot(*tuple)``. Names must be unique
        identifiers in upper case.
    enum : str, optional
        Name of the generated index enum (default: ``name`` in CamelCase); bind the enum
        under this name in the declaring module so that it pickles.
    tail : str, optional
        Description of a variable-length tail after the slots (empty: none).
    """

    def __init__(self, name: str, slots: Iterable[Slot | Sequence[Any]], *, enum: str = "",
                 tail: str = "") -> None:
        self.name = name
        self.slots: tuple[Slot, ...] = tuple(s if isinstance(s, Slot) else Slot(*s) for s in slots)
        names = [s.name for s in self.slots]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ValueError(f"layout {name!r}: duplicate slot names {dup}")
        for n in names:
            if not n.isidentifier() or n != n.upper():
                raise ValueError(f"layout {name!r}: slot name {n!r} must be an upper-case identifier")
        self.tail = tail
        words = name.replace("-", " ").replace("_", " ").split()
        enum_name = enum or "".join(w.capitalize() for w in words)
        # The enum claims the declaring module, so that binding it there under ``enum``
        # (``QCParam = QC_PARAM.index``) makes it picklable (process pools, numba's cache).
        module = sys._getframe(1).f_globals.get("__name__", __name__)
        #: The index constants (an IntEnum; numba folds its members to integer constants).
        self.index: type[IntEnum] = IntEnum(enum_name, [(n, i) for i, n in enumerate(names)], module=module)
        self._pos = {n: i for i, n in enumerate(names)}

    # -- structure -------------------------------------------------------------------------
    @property
    def size(self) -> int:
        """Number of declared slots (the header length when there is a tail)."""
        return len(self.slots)

    @property
    def names(self) -> tuple[str, ...]:
        """Slot names in order."""
        return tuple(s.name for s in self.slots)

    def __len__(self) -> int:
        return self.size

    def __contains__(self, name: object) -> bool:
        return name in self._pos

    def __getitem__(self, name: str) -> Slot:
        return self.slots[self.position(name)]

    def position(self, name: str) -> int:
        """Index of slot ``name``; :class:`ParameterError` naming the known slots if absent."""
        try:
            return self._pos[name]
        except KeyError:
            raise ParameterError(
                f"{self.name}: no slot {name!r}; slots: {', '.join(self.names)}"
            ) from None

    def defaults(self) -> np.ndarray:
        """The vector of defaults (no tail)."""
        return np.array([float(s.default) for s in self.slots], dtype=float)

    # -- packing ---------------------------------------------------------------------------
    def pack(self, values: Mapping[str, Any] | None = None, *, tail: Any = None, **kw: Any) -> np.ndarray:
        """The packed vector: defaults overwritten by ``values`` and keywords, then ``tail``.

        Raises
        ------
        ParameterError
            For a name that is not a slot, or a value that is not a real number.
        """
        v = self.defaults()
        for source in (values or {}, kw):
            for key, val in source.items():
                i = self.position(key)
                try:
                    v[i] = float(val)
                except (TypeError, ValueError):
                    raise ParameterError(
                        f"{self.name}.{key} = {val!r} must be a real number"
                    ) from None
        if tail is None:
            return v
        if not self.tail:
            raise ParameterError(f"{self.name} has no variable tail")
        return np.concatenate((v, np.asarray(tail, dtype=float).ravel()))

    def unpack(self, vector: Any) -> dict[str, float]:
        """The declared slots of ``vector`` by name (the tail is left out)."""
        a = np.asarray(vector, dtype=float)
        if a.ndim != 1 or a.shape[0] < self.size:
            raise ParameterError(f"{self.name}: vector of shape {a.shape} is shorter than {self.size} slots")
        return {s.name: float(a[i]) for i, s in enumerate(self.slots)}

    def describe(self, vector: Any | None = None) -> str:
        """A readable table of the slots: name, value (default if no vector), unit, description."""
        a = self.defaults() if vector is None else np.asarray(vector, dtype=float)
        if a.ndim != 1 or a.shape[0] < self.size:
            raise ParameterError(f"{self.name}: vector of shape {a.shape} is shorter than {self.size} slots")
        rows = [(s.name, f"{a[i]:.6g}", s.unit, s.doc) for i, s in enumerate(self.slots)]
        if a.shape[0] > self.size:
            rows.append(("(tail)", f"{a.shape[0] - self.size} values", "", self.tail))
        widths = [max(len(r[k]) for r in rows) for k in range(3)]
        lines = [self.name]
        for r in rows:
            line = f"  {r[0]:<{widths[0]}}  {r[1]:<{widths[1]}}  {r[2]:<{widths[2]}}  {r[3]}"
            lines.append(line.rstrip())
        return "\n".join(lines)

    def __repr__(self) -> str:
        tail = f", tail={self.tail!r}" if self.tail else ""
        return f"Layout({self.name!r}, {len(self.slots)} slots{tail})"
