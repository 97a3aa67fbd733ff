"""The plant's tyre contact models, listed once.

:class:`TyreKind` is the integer code the compiled kernels switch on; :data:`TYRE_KINDS`
(the names used in scenario files, ``plant.tyre.kind``) and :data:`STATEFUL_TYRE_KINDS`
derive from it. The laws themselves live in :mod:`flatbrake.tyre.lugre`,
:mod:`flatbrake.tyre.burckhardt`, :mod:`flatbrake.tyre.magic_formula` and
:mod:`flatbrake.tyre.table`; :mod:`flatbrake.vehicle.tyre_spec` packs their parameters
for the plant (see ``docs/tyre-lugre.md`` and ``docs/tyre-empirical.md``).
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["STATEFUL_TYRE_KINDS", "TYRE_KINDS", "TyreKind", "tyre_kind"]


class TyreKind(IntEnum):
    """Integer code of a contact model in the compiled kernels; :attr:`label` is its name."""

    LUGRE = 0  #: full lumped LuGre tyre, state z
    LUGRE_IDEAL = 1  #: the controller's model Fb = Fn sigma0 z, state z
    BURCKHARDT = 2  #: Burckhardt's steady mu(slip) curve
    MAGIC_FORMULA = 3  #: Magic Formula, pure longitudinal slip, steady
    TABLE = 4  #: steady mu(slip) lookup table

    @property
    def label(self) -> str:
        """Name of the kind in scenario files (``lugre-ideal``, ``magic-formula``, ...)."""
        return self.name.lower().replace("_", "-")

    @property
    def has_state(self) -> bool:
        """Whether the model has the LuGre deformation state ``z``."""
        return self in (TyreKind.LUGRE, TyreKind.LUGRE_IDEAL)


#: Names of the contact models, in the order of :class:`TyreKind`.
TYRE_KINDS: tuple[str, ...] = tuple(k.label for k in TyreKind)
#: Names of the kinds with the LuGre deformation state ``z``.
STATEFUL_TYRE_KINDS: tuple[str, ...] = tuple(k.label for k in TyreKind if k.has_state)


def tyre_kind(name: str) -> TyreKind:
    """The :class:`TyreKind` of a name of :data:`TYRE_KINDS` (``KeyError`` for an unknown one)."""
    return TyreKind[name.upper().replace("-", "_")]
