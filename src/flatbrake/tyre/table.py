r"""A steady mu-slip characteristic given as a lookup table (tyre kind ``table``).

Engineers often have the friction curve only as measured points; the MathWorks Simulink
ABS demo ("Modeling an Anti-Lock Braking System", ``sldemo_absbrake``) defines its plant
this way (21 points at slips 0, 0.05, ..., 1). The curve is interpolated linearly,

.. math:: \mu(s) = \mathrm{sgn}(s)\,\mathrm{interp}(|s|;\ s_i, \mu_i),

held at the last value beyond the last slip and continued as an odd function, so that a
wheel spinning faster than the road (``s < 0``) gets a driving force.

:func:`table_mu_odd` is the one implementation of the law, ``register_jitable`` so that
the compiled plant calls the same function as plots and metrics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from flatbrake.errors import ParameterError
from flatbrake.params import Params, param

__all__ = ["SIMULINK_DEMO_TABLE", "TABLE_MAX_POINTS", "MuSlipTable", "table_mu_odd"]

#: Most points of a mu-slip lookup table.
TABLE_MAX_POINTS = 32


@dataclass(frozen=True)
class MuSlipTable(Params):
    """A steady mu-slip characteristic as a lookup table.

    ``mu(s)`` is interpolated linearly between the points, held at the last value beyond
    the last slip, and continued as an odd function for ``s < 0``. The table must start at
    ``(0, 0)`` (no force without slip), with strictly increasing slips and between 2 and
    :data:`TABLE_MAX_POINTS` points. The empty default means "no table"; a ``table`` tyre
    rejects it.
    """

    label = "table"

    slip: tuple[float, ...] = param((), unit="-", lo=0.0, hi=1.0, doc="practical slips of the points, from 0")
    mu: tuple[float, ...] = param((), unit="-", lo=0.0, hi=5.0,
                                  doc="friction coefficient Fb/Fn at the points")

    def check(self) -> None:
        n = len(self.slip)
        if len(self.mu) != n:
            raise ParameterError(
                f"table.slip ({n} values) and table.mu ({len(self.mu)}) must have equal length"
            )
        if n == 0:
            return
        if not 2 <= n <= TABLE_MAX_POINTS:
            raise ParameterError(f"table: {n} points; allowed 2 to {TABLE_MAX_POINTS}")
        if self.slip[0] != 0.0 or self.mu[0] != 0.0:
            raise ParameterError(f"table must start at slip 0 with mu 0, got ({self.slip[0]}, {self.mu[0]})")
        if any(b <= a for a, b in zip(self.slip, self.slip[1:], strict=False)):
            raise ParameterError(f"table.slip must increase strictly, got {list(self.slip)}")

    @property
    def empty(self) -> bool:
        """Whether no points are given."""
        return not self.slip

    def mu_at(self, slip: Any) -> Any:
        """Friction coefficient at practical slip ``slip`` (scalar or array)."""
        if self.empty:
            raise ParameterError("table has no points")
        return table_mu_odd(np.asarray(slip, dtype=float), np.array(self.slip), np.array(self.mu))


@register_jitable
def table_mu_odd(slip: Any, slips: Any, mus: Any) -> Any:
    r"""Friction of a lookup table: linear interpolation, odd in ``slip``.

    .. math:: \mu(s) = \mathrm{sgn}(s)\,\mathrm{interp}(|s|;\ s_i, \mu_i)

    held at :math:`\mu_{n-1}` beyond the last slip :math:`s_{n-1}`.

    Parameters
    ----------
    slip : float or ndarray
        Practical slip (-).
    slips, mus : ndarray, shape (n,)
        Table points, ``slips`` increasing from 0, ``mus[0] = 0``.
    """
    return np.sign(slip) * np.interp(np.abs(slip), slips, mus)


#: The mu-slip table of the Simulink ABS demo (``sldemo_absdata.m``: ``slip = 0:.05:1``).
SIMULINK_DEMO_TABLE = MuSlipTable(
    slip=tuple(round(0.05 * i, 2) for i in range(21)),
    mu=(0.0, 0.4, 0.8, 0.97, 1.0, 0.98, 0.96, 0.94, 0.92, 0.9, 0.88, 0.855, 0.83, 0.81, 0.79, 0.77,
        0.75, 0.73, 0.72, 0.71, 0.7),
)
