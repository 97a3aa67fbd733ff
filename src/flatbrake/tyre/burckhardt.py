r"""Burckhardt's empirical friction-slip curve and its standard road surfaces.

.. math:: \mu(k) = c_1 \left(1 - e^{-c_2 k}\right) - c_3 k, \qquad 0 \le k \le 1

with the practical slip ``k = kappa_x`` (``docs/conventions.md``). The curve is speed
independent. :func:`burckhardt_mu_odd` is the one implementation of the law (scalars in
the compiled plant, arrays for plots and fits); :func:`burckhardt_mu` takes the
coefficients as a :class:`BurckhardtParams`.

Coefficients (``docs/tyre-empirical.md``) are the table of M. Burckhardt, *Fahrwerktechnik:
Radschlupf-Regelsysteme*, Vogel, Würzburg 1993, as reproduced in U. Kiencke and
L. Nielsen, *Automotive Control Systems*, Springer 2000/2005. The primary book was not
available to check; the values agree with independent public reproductions that cite
it (several ABS simulation codes tabulate exactly 1.2801/23.99/0.52, 0.857/33.822/0.347,
1.1973/25.168/0.5373, 0.1946/94.129/0.0646, 0.05/306.39/0, and the cobblestone rows to
the rounding 1.37/6.46/0.67 and 0.400/33.71/0.12). Some sources give a different dry
asphalt set (1.029/17.16/0.523) or ``c3 = 0.01`` for ice; they are not used here. See
``docs/tyre-empirical.md``.

Peak (closed form): :math:`\mu'(k) = c_1 c_2 e^{-c_2 k} - c_3 = 0` gives
:math:`k^* = \ln(c_1 c_2 / c_3) / c_2`, :math:`\mu^* = c_1 - c_3/c_2 - c_3 k^*`.
With ``c3 = 0`` the curve rises monotonically and has no interior peak.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.params import Params, param

__all__ = [
    "BURCKHARDT_SURFACES",
    "SURFACE_DESCRIPTIONS",
    "BurckhardtParams",
    "burckhardt_curve",
    "burckhardt_has_interior_peak",
    "burckhardt_mu",
    "burckhardt_mu_odd",
    "burckhardt_peak",
    "burckhardt_peak_slip",
    "burckhardt_slip_stiffness",
    "burckhardt_surface",
]


@dataclass(frozen=True)
class BurckhardtParams(Params):
    """Coefficients of Burckhardt's curve; defaults: dry asphalt."""

    label = "burckhardt"

    c1: float = param(1.2801, unit="-", lo=0.0, lo_open=True, doc="asymptote of the exponential rise")
    c2: float = param(23.99, unit="-", lo=0.0, lo_open=True, doc="rate of the rise with slip")
    c3: float = param(0.52, unit="-", lo=0.0, doc="linear fall with slip (sliding loss)")


_TABLE: dict[str, tuple[str, BurckhardtParams]] = {
    "dry": ("dry asphalt", BurckhardtParams(1.2801, 23.99, 0.52)),
    "wet": ("wet asphalt", BurckhardtParams(0.857, 33.822, 0.347)),
    "concrete": ("dry concrete", BurckhardtParams(1.1973, 25.168, 0.5373)),
    "cobble-dry": ("dry cobblestone", BurckhardtParams(1.3713, 6.4565, 0.6691)),
    "cobble-wet": ("wet cobblestone", BurckhardtParams(0.4004, 33.7080, 0.1204)),
    "snow": ("snow", BurckhardtParams(0.1946, 94.129, 0.0646)),
    "ice": ("ice", BurckhardtParams(0.05, 306.39, 0.0)),
}

#: Burckhardt (1993) coefficients by short surface name.
BURCKHARDT_SURFACES: Mapping[str, BurckhardtParams] = MappingProxyType({k: v[1] for k, v in _TABLE.items()})
#: Long description of each short surface name.
SURFACE_DESCRIPTIONS: Mapping[str, str] = MappingProxyType({k: v[0] for k, v in _TABLE.items()})


def burckhardt_surface(name: str) -> BurckhardtParams:
    """Coefficients of a named surface (``dry``, ``wet``, ``concrete``, ``cobble-dry``, ...).

    Raises
    ------
    ParameterError
        For an unknown name; the message lists the known ones.
    """
    try:
        return BURCKHARDT_SURFACES[name]
    except KeyError:
        known = ", ".join(BURCKHARDT_SURFACES)
        raise ParameterError(f"surface = {name!r} is not a Burckhardt surface; known: {known}") from None


@register_jitable
def burckhardt_mu_odd(slip: Any, c1: float, c2: float, c3: float) -> Any:
    r"""Burckhardt's curve continued as an odd function, :math:`\mathrm{sgn}(s)\,\mu(|s|)`.

    .. math:: \mu(s) = \mathrm{sgn}(s)\left[c_1(1 - e^{-c_2|s|}) - c_3|s|\right]

    ``1 - e^{-x}`` is evaluated as ``-expm1(-x)``, which keeps full precision at tiny
    slips where the difference cancels. Scalars (also in compiled code) or arrays.
    """
    a = np.abs(slip)
    return np.sign(slip) * (c1 * -np.expm1(-c2 * a) - c3 * a)


def burckhardt_mu(slip: ArrayLike, p: BurckhardtParams) -> Any:
    r"""Friction coefficient :math:`\mu(k) = c_1(1-e^{-c_2 |k|}) - c_3 |k|`, odd in ``k``.

    Parameters
    ----------
    slip : float or ndarray
        Practical slip ``kappa_x`` (-); the curve is defined for braking, ``0 <= k <= 1``;
        negative slips (driving) give the mirrored value.
    p : BurckhardtParams
        Coefficients.

    Returns
    -------
    float or ndarray
        ``mu = Fb/Fn`` (-), positive while braking.
    """
    return burckhardt_mu_odd(np.asarray(slip, dtype=float), p.c1, p.c2, p.c3)


def burckhardt_curve(p: BurckhardtParams, practical_slip: ArrayLike, fn: float) -> Any:
    """Steady brake force ``Fb = Fn mu(kappa_x)`` (N) of Burckhardt's curve."""
    return fn * burckhardt_mu(practical_slip, p)


def burckhardt_slip_stiffness(p: BurckhardtParams) -> float:
    r"""Normalised slip stiffness at free rolling, :math:`\mu'(0) = c_1 c_2 - c_3` (-)."""
    return p.c1 * p.c2 - p.c3


def burckhardt_has_interior_peak(p: BurckhardtParams) -> bool:
    """Whether the maximum of ``mu`` on ``0 < k < 1`` is a stationary point."""
    if p.c3 == 0.0 or p.c1 * p.c2 <= p.c3:
        return False
    return math.log(p.c1 * p.c2 / p.c3) / p.c2 < 1.0


def burckhardt_peak_slip(p: BurckhardtParams) -> float:
    r"""Slip of the largest ``mu`` on ``[0, 1]``.

    :math:`k^* = \ln(c_1 c_2 / c_3)/c_2` when that lies inside ``(0, 1)``; ``1`` when the
    curve still rises at the locked wheel (always for ``c3 = 0``); ``0`` when it falls
    from the start (``c1 c2 <= c3``, not a physical tyre).
    """
    if p.c3 == 0.0:
        return 1.0
    if p.c1 * p.c2 <= p.c3:
        return 0.0
    return min(math.log(p.c1 * p.c2 / p.c3) / p.c2, 1.0)


def burckhardt_peak(p: BurckhardtParams) -> tuple[float, float]:
    """``(slip, mu)`` of the largest friction coefficient on ``[0, 1]``."""
    k = burckhardt_peak_slip(p)
    return k, float(burckhardt_mu(k, p))
