r"""The plant's tyre contact model: which law, and its parameters packed for the kernel.

A :class:`TyreSpec` says *how* the plant computes the brake force; the *values* come per
road surface (:mod:`flatbrake.vehicle.road`) and are packed into one float vector of
length :data:`N_TYRE_PARAMS` per surface, so the compiled simulator switches surfaces by
switching a row of a table.

Kinds (:class:`~flatbrake.tyre.kinds.TyreKind`; thesis §2.5, §4, ``docs/tyre-lugre.md``,
``docs/tyre-empirical.md``):

``lugre``
    Full lumped LuGre tyre, internal state ``z``:
    :math:`\dot z = v_r - \sigma_0 |v_r| z / g(v_r) - \kappa |v_c| z`,
    :math:`F_b = F_n(\sigma_0 z + \sigma_1 \dot z + \sigma_2 v_r)`, both stiffness variants
    (``LuGreParams.stiffness``; constant shear stiffness via ``effective(fn)`` semantics:
    :math:`s_i = c_{xi}/F_n`).
``lugre-ideal``
    The controller's model (thesis §4, ``docs/flatness.md``): the same ``z`` dynamics, force
    :math:`F_b = F_n \sigma_0 z` (``sigma1``, ``sigma2`` ignored).
``burckhardt``
    Steady curve :math:`\mu(s) = c_1(1 - e^{-c_2 s}) - c_3 s` (odd in ``s``), no ``z`` state
    (:func:`~flatbrake.tyre.burckhardt.burckhardt_mu_odd`).
``magic-formula``
    Steady curve, pure longitudinal slip, coefficients in the MF sign convention
    (slip :math:`\kappa_{MF} = -s`, force :math:`F_x = -F_b`):
    :math:`F_x/F_n = D\sin(C\arctan(Bx - E(Bx - \arctan Bx))) + S_V`, :math:`x = -s + S_H`
    (:func:`~flatbrake.tyre.magic_formula.magic_formula_brake_mu`).
``table``
    Steady curve given as a mu-slip lookup table (:class:`MuSlipTable`), linear
    interpolation, held constant beyond the last point, odd in ``s`` (as the Simulink ABS
    demo's plant, see ``docs/baselines.md``; :func:`~flatbrake.tyre.table.table_mu_odd`).

The laws are the tyre modules' own jitable functions; this module only packs their
parameters and dispatches on the kind (:func:`contact_per_load`). The peak of a steady
characteristic is :func:`flatbrake.tyre.peak.steady_peak` (:meth:`TyreSpec.steady_peak`).

For the steady-state kinds the slip is :math:`s = v_r / \max(|v_x|, v_g)` with the guard
``slip_speed_guard`` :math:`v_g`. Why a guard and why 1 m/s: the wheel equation with a
steady curve has the eigenvalue :math:`\lambda \approx -r_e^2 F_n \mu'(s)/(J\,v_x)`, which
grows without bound as :math:`v_x \to 0` (stiff, and 0/0 at standstill). With the
default car (re = 0.31 m, Fn = 3923 N, J = 1 kg m^2) and dry Burckhardt
(:math:`\mu'(0) = c_1 c_2 \approx 31`) the guard caps :math:`|\lambda|` at about
12 000 1/s, inside RK4's stability bound :math:`|\lambda| h < 2.78` at h = 1e-4 s. Below the
guard speed the curve is evaluated at a reduced slip, which matters only in the last
few centimetres of a stop (see ``docs/plants.md``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.params import Params, choice, param
from flatbrake.tyre.burckhardt import burckhardt_mu_odd
from flatbrake.tyre.kinds import TYRE_KINDS, TyreKind, tyre_kind
from flatbrake.tyre.lugre import (
    LuGreParams,
    abs_power,
    lugre_force_per_load,
    lumped_steady_force_per_load,
    lumped_zdot,
    stribeck,
    stribeck_of_power,
)
from flatbrake.tyre.magic_formula import magic_formula_brake_mu
from flatbrake.tyre.peak import (
    PEAK_SLIP_GRID,
    SteadyPeak,
    lumped_grid_argmax,
    lumped_steady_peak,
    steady_peak,
)
from flatbrake.tyre.table import TABLE_MAX_POINTS, MuSlipTable, table_mu_odd
from flatbrake.vehicle.mf_surface import MagicFormulaSurface

__all__ = [
    "N_TYRE_PARAMS",
    "TABLE_MAX_POINTS",
    "TYRE_KINDS",
    "BurckhardtSlot",
    "LuGreSlot",
    "MagicFormulaSlot",
    "MagicFormulaSurface",
    "MuSlipTable",
    "TableSlot",
    "TyreKind",
    "TyreSpec",
    "contact_jacobian",
    "contact_per_load",
    "contact_rate",
    "contact_rate_bound",
    "surface_tyre_kind",
]

#: Length of a packed surface vector (the longest kind, ``table``, uses all slots:
#: point count, slips, friction values).
N_TYRE_PARAMS = 1 + 2 * TABLE_MAX_POINTS

class LuGreSlot(IntEnum):
    """Slots of a packed LuGre surface vector."""

    STIFFNESS = 0  # 0: load-proportional (sigma_i), 1: constant shear stiffness (c_xi)
    SIGMA0 = 1
    SIGMA1 = 2
    SIGMA2 = 3
    C_X0 = 4
    C_X1 = 5
    C_X2 = 6
    MU_C = 7
    MU_S = 8
    V_S = 9
    ALPHA = 10
    KAPPA = 11


class BurckhardtSlot(IntEnum):
    """Slots of a packed Burckhardt surface vector."""

    C1 = 0
    C2 = 1
    C3 = 2


class MagicFormulaSlot(IntEnum):
    """Slots of a packed Magic Formula surface vector (D and SV per unit load)."""

    B = 0
    C = 1
    D = 2
    E = 3
    SH = 4
    SV = 5


class TableSlot(IntEnum):
    """Slots of a packed mu-slip table: point count, then slips, then friction values."""

    N = 0
    SLIP0 = 1  # slips in SLIP0 .. SLIP0 + n - 1
    MU0 = 1 + TABLE_MAX_POINTS  # friction values in MU0 .. MU0 + n - 1


# Plain ints for the compiled code (numba freezes module-level ints as constants).
_LUGRE = int(TyreKind.LUGRE)
_LUGRE_IDEAL = int(TyreKind.LUGRE_IDEAL)
_BURCKHARDT = int(TyreKind.BURCKHARDT)
_TABLE = int(TyreKind.TABLE)
_TN, _TS0, _TMU0 = int(TableSlot.N), int(TableSlot.SLIP0), int(TableSlot.MU0)
_STIFF, _S0, _S1, _S2 = (int(LuGreSlot.STIFFNESS), int(LuGreSlot.SIGMA0), int(LuGreSlot.SIGMA1),
                         int(LuGreSlot.SIGMA2))
_CX0, _CX1, _CX2 = int(LuGreSlot.C_X0), int(LuGreSlot.C_X1), int(LuGreSlot.C_X2)
_MUC, _MUS, _VS, _ALPHA, _KAPPA = (int(LuGreSlot.MU_C), int(LuGreSlot.MU_S), int(LuGreSlot.V_S),
                                   int(LuGreSlot.ALPHA), int(LuGreSlot.KAPPA))
_C1, _C2, _C3 = int(BurckhardtSlot.C1), int(BurckhardtSlot.C2), int(BurckhardtSlot.C3)
_MB, _MC, _MD, _ME, _MSH, _MSV = (int(MagicFormulaSlot.B), int(MagicFormulaSlot.C), int(MagicFormulaSlot.D),
                                  int(MagicFormulaSlot.E), int(MagicFormulaSlot.SH), int(MagicFormulaSlot.SV))


@register_jitable
def contact_per_load(kind: int, tp: Any, vr: float, vc: float, vx: float, z: float, fn: float,
                     guard: float) -> tuple[float, float]:
    r"""Brake force per unit load and tyre-state derivative of the contact model ``kind``.

    Parameters
    ----------
    kind : int
        :class:`TyreKind` code.
    tp : ndarray, shape (N_TYRE_PARAMS,)
        Packed surface vector (:meth:`TyreSpec.pack_surface`).
    vr, vc : float
        Slip velocity ``vx - re Omega`` and circumferential speed ``re Omega`` at the contact (m/s).
    vx : float
        Longitudinal speed of the wheel centre (contact) (m/s).
    z : float
        LuGre deformation (m); ignored by the steady-state kinds.
    fn : float
        Normal load (N), > 0.
    guard : float
        Low-speed guard of the steady-state slip (m/s).

    Returns
    -------
    f : float
        ``Fb / Fn`` (-), positive while braking.
    zdot : float
        ``dz/dt`` (m/s); 0 for the steady-state kinds.
    """
    if kind == _LUGRE or kind == _LUGRE_IDEAL:
        if tp[_STIFF] == 0.0:
            s0, s1, s2 = tp[_S0], tp[_S1], tp[_S2]
        else:
            s0, s1, s2 = tp[_CX0] / fn, tp[_CX1] / fn, tp[_CX2] / fn
        g = stribeck(vr, tp[_MUC], tp[_MUS], tp[_VS], tp[_ALPHA])
        zdot = lumped_zdot(z, vr, vc, s0, tp[_KAPPA], g)
        if kind == _LUGRE:
            return lugre_force_per_load(z, zdot, vr, s0, s1, s2), zdot
        return s0 * z, zdot
    slip = vr / max(abs(vx), guard)
    if kind == _BURCKHARDT:
        return burckhardt_mu_odd(slip, tp[_C1], tp[_C2], tp[_C3]), 0.0
    if kind == _TABLE:
        n = int(tp[_TN])
        return table_mu_odd(slip, tp[_TS0:_TS0 + n], tp[_TMU0:_TMU0 + n]), 0.0
    return magic_formula_brake_mu(slip, tp[_MB], tp[_MC], tp[_MD], tp[_ME], tp[_MSH], tp[_MSV]), 0.0


#: Slip step of the central difference that gives the slope of the steady-state curves (-).
_SLOPE_STEP = 1e-6


@register_jitable
def contact_jacobian(kind: int, tp: Any, vr: float, vc: float, vx: float, z: float, fn: float,
                     guard: float) -> tuple[float, float, float, float]:
    r"""Partial derivatives of the contact law of :func:`contact_per_load` in ``z`` and ``vr``.

    Taken at a fixed speed of the contact point (``vr + vc`` held, so
    :math:`\partial v_c/\partial v_r = -1`), the coordinates in which the wheel (belt)
    equation acts on the slip velocity. With :math:`u = |v_r/v_s|^\alpha` and
    :math:`a = \sigma_0|v_r|/g + \kappa|v_c|` (LuGre kinds):

    .. math::
        \frac{\partial\dot z}{\partial z} = -a, \qquad
        \frac{\partial\dot z}{\partial v_r} = 1
          - \frac{\sigma_0 z\,\mathrm{sgn}(v_r)}{g}\Big(1 + \alpha u\frac{g - \mu_C}{g}\Big)
          + \kappa z\,\mathrm{sgn}(v_c), \\
        \frac{\partial f}{\partial z} = \sigma_0 + \sigma_1\frac{\partial\dot z}{\partial z}, \qquad
        \frac{\partial f}{\partial v_r} = \sigma_1\frac{\partial\dot z}{\partial v_r} + \sigma_2

    (``lugre-ideal``: :math:`\sigma_0` and 0), using
    :math:`\mathrm{d}(|v_r|/g)/\mathrm{d}v_r = \mathrm{sgn}(v_r)(1 + \alpha u (g-\mu_C)/g)/g`,
    which stays finite at :math:`v_r \to 0` for any :math:`\alpha > 0`. Steady-state kinds
    have no ``z`` (three zeros) and
    :math:`\partial f/\partial v_r = \mu'(s)/\max(|v_x|, v_g)`, the slope by a central
    difference in slip.

    Returns
    -------
    dzdot_dz : float
        1/s.
    dzdot_dvr : float
        -.
    df_dz : float
        1/m (force per unit load per metre of deformation).
    df_dvr : float
        s/m.
    """
    if kind == _LUGRE or kind == _LUGRE_IDEAL:
        if tp[_STIFF] == 0.0:
            s0, s1, s2 = tp[_S0], tp[_S1], tp[_S2]
        else:
            s0, s1, s2 = tp[_CX0] / fn, tp[_CX1] / fn, tp[_CX2] / fn
        mu_c = tp[_MUC]
        u = abs_power(vr / tp[_VS], tp[_ALPHA])
        g = stribeck_of_power(u, mu_c, tp[_MUS])  # stribeck(vr), sharing u
        a = s0 * abs(vr) / g + tp[_KAPPA] * abs(vc)
        d_ratio = np.sign(vr) / g * (1.0 + tp[_ALPHA] * u * (g - mu_c) / g)
        dzdot_dvr = 1.0 - s0 * z * d_ratio + tp[_KAPPA] * z * np.sign(vc)
        if kind == _LUGRE:
            return -a, dzdot_dvr, s0 - s1 * a, s1 * dzdot_dvr + s2
        return -a, dzdot_dvr, s0, 0.0
    scale = max(abs(vx), guard)
    ds = _SLOPE_STEP * scale
    f_hi, _ = contact_per_load(kind, tp, vr + ds, vc - ds, vx, z, fn, guard)
    f_lo, _ = contact_per_load(kind, tp, vr - ds, vc + ds, vx, z, fn, guard)
    return 0.0, 0.0, 0.0, (f_hi - f_lo) / (2.0 * ds)


@register_jitable
def contact_rate(dzdot_dz: float, dzdot_dvr: float, df_dz: float, df_dvr: float, b: float) -> float:
    r"""Bound on the fastest eigenvalue of the contact's ``(z, vr)`` dynamics (1/s).

    The slip velocity obeys :math:`\dot v_r = -b f + \ldots` with ``b`` the normal load
    times the inverse effective mass of the slip coordinate (rigid wheel:
    :math:`b = F_n(1/m + r_e^2/J)`, locked: :math:`F_n/m`), so the linearised
    ``(z, vr)`` block is

    .. math:: M = \begin{pmatrix} z_z & z_v \\ -b f_z & -b f_v \end{pmatrix},\qquad
              \rho = \frac{|\mathrm{tr} M|}{2} + \sqrt{\Big|\frac{(\mathrm{tr} M)^2}{4} - \det M\Big|}

    :math:`\rho \ge \max|\lambda(M)|` always (equal for real eigenvalues, at most
    :math:`\sqrt 2` times larger for a complex pair). Note the :math:`\sigma_1`
    coupling: :math:`f_z = \sigma_0 - \sigma_1 a` puts the fast z-rate into the wheel
    equation; :math:`\det M = b(a\sigma_2 + z_v\sigma_0)` for the full LuGre law.
    """
    tr = dzdot_dz - b * df_dvr
    det = -dzdot_dz * b * df_dvr + b * df_dz * dzdot_dvr
    half = 0.5 * tr
    return abs(half) + math.sqrt(abs(half * half - det))


@register_jitable
def contact_rate_bound(kind: int, tp: Any, vr: float, vc: float, z: float, fn: float, b: float) -> float:
    r"""A cheap upper bound of :func:`contact_rate` (1/s): no transcendental functions.

    The simulator evaluates it every plant step and needs the exact linearisation
    (:func:`contact_jacobian`, one power and one exponential) only when this bound says
    sub-steps may be needed (locked wheels on snow and ice). With
    :math:`g \ge g_{min} = \min(\mu_C, \mu_S)` and :math:`u e^{-u} \le 1/e`:

    .. math::
        a \le \bar a = \frac{\sigma_0|v_r|}{g_{min}} + \kappa|v_c|, \qquad
        |z_v| \le \bar c = 1 + \frac{\sigma_0|z|}{g_{min}}
            \Big(1 + \frac{\alpha|\mu_S - \mu_C|}{e\,g_{min}}\Big) + \kappa|z|

    and, from :math:`\mathrm{tr} M = -a - b(\sigma_1 z_v + \sigma_2)`,
    :math:`\det M = b(a\sigma_2 + z_v\sigma_0)` (``lugre``; ``lugre-ideal``: :math:`-a`,
    :math:`b\sigma_0 z_v`): :math:`\rho \le T/2 + \sqrt{T^2/4 + D}` with
    :math:`T \ge |\mathrm{tr} M|`, :math:`D \ge |\det M|`. Steady-state kinds: ``inf``
    (their slope is always computed).
    """
    if kind != _LUGRE and kind != _LUGRE_IDEAL:
        return math.inf
    if tp[_STIFF] == 0.0:
        s0, s1, s2 = tp[_S0], tp[_S1], tp[_S2]
    else:
        s0, s1, s2 = tp[_CX0] / fn, tp[_CX1] / fn, tp[_CX2] / fn
    mu_c, mu_s, kappa = tp[_MUC], tp[_MUS], tp[_KAPPA]
    g_min = min(mu_c, mu_s)
    a = s0 * abs(vr) / g_min + kappa * abs(vc)
    c = 1.0 + s0 * abs(z) / g_min * (1.0 + tp[_ALPHA] * abs(mu_s - mu_c) / (math.e * g_min)) + kappa * abs(z)
    if kind == _LUGRE:
        t = a + b * (s1 * c + s2)
        d = b * (a * s2 + c * s0)
    else:
        t = a
        d = b * s0 * c
    return 0.5 * t + math.sqrt(0.25 * t * t + d)


@dataclass(frozen=True)
class TyreSpec(Params):
    """Contact model of a plant (thesis §2.5, ``docs/plants.md``): the law; surfaces give the values.

    Surface parameters by kind: :class:`~flatbrake.tyre.lugre.LuGreParams` for ``lugre``
    and ``lugre-ideal``; any object with attributes ``c1, c2, c3`` (e.g.
    :class:`flatbrake.tyre.burckhardt.BurckhardtParams`) for ``burckhardt``;
    :class:`MagicFormulaSurface` for ``magic-formula``; :class:`MuSlipTable` for ``table``.
    """

    label = "plant.tyre"

    kind: str = choice("lugre", TYRE_KINDS,
                       doc="contact model: lugre (full lumped LuGre), lugre-ideal (Fb = Fn sigma0 z), "
                           "burckhardt, magic-formula, table (steady-state curves)")
    slip_speed_guard: float = param(1.0, unit="m/s", lo=0.0, lo_open=True, hi=10.0,
                                    doc="steady-state kinds: slip = vr / max(|vx|, guard)")

    @property
    def code(self) -> int:
        """:class:`TyreKind` code of :attr:`kind`."""
        return int(tyre_kind(self.kind))

    @property
    def has_state(self) -> bool:
        """Whether the model has the LuGre deformation state ``z``."""
        return tyre_kind(self.kind).has_state

    def check_surface(self, surface: Any, name: str = "surface") -> None:
        """Raise :class:`ParameterError` if ``surface`` does not fit this kind."""
        if self.has_state:
            if not isinstance(surface, LuGreParams):
                raise ParameterError(
                    f"plant.tyre.kind = {self.kind!r} needs LuGreParams for {name}, "
                    f"got {type(surface).__name__}"
                )
        elif self.kind == "burckhardt":
            missing = [a for a in ("c1", "c2", "c3") if not hasattr(surface, a)]
            if missing:
                raise ParameterError(
                    f"plant.tyre.kind = 'burckhardt' needs c1, c2, c3 for {name}; "
                    f"{type(surface).__name__} lacks {', '.join(missing)}"
                )
        elif self.kind == "table":
            if not isinstance(surface, MuSlipTable) or surface.empty:
                got = "an empty table" if isinstance(surface, MuSlipTable) else type(surface).__name__
                raise ParameterError(
                    f"plant.tyre.kind = 'table' needs a non-empty MuSlipTable for {name}, got {got}"
                )
        elif not isinstance(surface, MagicFormulaSurface):
            raise ParameterError(
                f"plant.tyre.kind = 'magic-formula' needs MagicFormulaSurface for {name}, "
                f"got {type(surface).__name__}"
            )

    def pack_surface(self, surface: Any, name: str = "surface") -> np.ndarray:
        """Surface parameters as the kernel's float vector, shape ``(N_TYRE_PARAMS,)``."""
        self.check_surface(surface, name)
        v = np.zeros(N_TYRE_PARAMS)
        if self.has_state:
            p: LuGreParams = surface
            v[_STIFF] = 0.0 if p.stiffness == "load" else 1.0
            v[_S0], v[_S1], v[_S2] = p.sigma0, p.sigma1, p.sigma2
            v[_CX0], v[_CX1], v[_CX2] = p.c_x0, p.c_x1, p.c_x2
            v[_MUC], v[_MUS], v[_VS], v[_ALPHA], v[_KAPPA] = p.mu_c, p.mu_s, p.v_s, p.alpha, p.kappa
        elif self.kind == "burckhardt":
            v[_C1], v[_C2], v[_C3] = float(surface.c1), float(surface.c2), float(surface.c3)
        elif self.kind == "table":
            t: MuSlipTable = surface
            n = len(t.slip)
            v[_TN] = n
            v[_TS0:_TS0 + n] = t.slip
            v[_TMU0:_TMU0 + n] = t.mu
        else:
            m: MagicFormulaSurface = surface
            v[_MB], v[_MC], v[_MD], v[_ME], v[_MSH], v[_MSV] = m.B, m.C, m.D, m.E, m.SH, m.SV
        return v

    def steady_mu(self, surface: Any, slip: ArrayLike, vx: float, fn: float) -> Any:
        """Steady-state ``Fb/Fn`` at practical slip ``slip`` (array) and speed ``vx`` > guard.

        LuGre kinds: the lumped closed form (``lugre-ideal`` without ``sigma2``); steady kinds:
        the curve itself.
        """
        tp = self.pack_surface(surface)
        k = np.asarray(slip, dtype=float)
        if self.has_state:
            p: LuGreParams = surface
            s0, _, s2 = p.effective(fn)
            if self.kind == "lugre-ideal":
                s2 = 0.0
            return lumped_steady_force_per_load(k, vx, s0, s2, p.kappa, p.mu_c, p.mu_s, p.v_s, p.alpha)
        if self.kind == "burckhardt":
            return burckhardt_mu_odd(k, tp[_C1], tp[_C2], tp[_C3])
        if self.kind == "table":
            n = int(tp[_TN])
            return table_mu_odd(k, tp[_TS0:_TS0 + n], tp[_TMU0:_TMU0 + n])
        return magic_formula_brake_mu(k, tp[_MB], tp[_MC], tp[_MD], tp[_ME], tp[_MSH], tp[_MSV])

    def peak_mu(self, surface: Any, fn: float, vx: float = 20.0) -> float:
        """Peak of the steady characteristic ``max_{0<=s<=1} Fb/Fn`` at speed ``vx`` (m/s).

        :func:`~flatbrake.tyre.peak.steady_peak` of :meth:`steady_mu` (relative accuracy
        about 1e-12). Cached for hashable surfaces.
        """
        try:
            return _peak_mu_cached(self, surface, float(fn), float(vx))
        except TypeError:  # an unhashable duck-typed surface
            return self._peak_mu(surface, fn, vx)

    def _peak_mu(self, surface: Any, fn: float, vx: float) -> float:
        return float(steady_peak(lambda s: self.steady_mu(surface, s, vx, fn)).mu)

    def steady_peak(self, surface: Any, fn: float, vx: ArrayLike, *, compiled: bool = True) -> SteadyPeak:
        """Peak of the steady characteristic at each speed of ``vx`` (m/s), arrays of ``vx``'s length.

        All speeds are searched together (:func:`~flatbrake.tyre.peak.steady_peak` with one
        curve per speed); the steady-state kinds do not depend on the speed. The LuGre kinds
        use the compiled twin :func:`~flatbrake.tyre.peak.lumped_steady_peak` (same algorithm,
        equal to round-off: ``docs/metrics.md``, "Cost of the metrics") unless ``compiled`` is
        false.
        """
        v = np.atleast_1d(np.asarray(vx, dtype=float))
        if v.ndim != 1:
            raise ParameterError(f"vx must be a float or a 1-D array of speeds, got shape {v.shape}")
        if self.has_state and compiled:  # the lumped closed form (the same algorithm, one speed at a time)
            self.check_surface(surface)
            return lumped_steady_peak(v, *self._lumped_args(surface, fn))
        return steady_peak(lambda s: self.steady_mu(surface, s, v, fn), v.size)

    def grid_argmax(self, surface: Any, fn: float, vx: ArrayLike, *, compiled: bool = True) -> np.ndarray:
        """Index into :data:`~flatbrake.tyre.peak.PEAK_SLIP_GRID` of the grid maximum at each speed.

        The first step of :meth:`steady_peak` alone (no refinement); shape ``(len(vx),)``;
        ``compiled`` as there.
        """
        v = np.atleast_1d(np.asarray(vx, dtype=float))
        if self.has_state and compiled:
            self.check_surface(surface)
            return lumped_grid_argmax(v, *self._lumped_args(surface, fn))
        grid = PEAK_SLIP_GRID[:, None]
        mu = np.broadcast_to(np.asarray(self.steady_mu(surface, grid, v[None, :], fn), dtype=float),
                             (grid.size, v.size))
        return np.argmax(mu, axis=0)

    def _lumped_args(self, surface: LuGreParams, fn: float) -> tuple[float, ...]:
        """``(s0, s2, kappa, mu_c, mu_s, v_s, alpha)`` of :meth:`steady_mu`'s lumped closed form."""
        s0, _, s2 = surface.effective(fn)
        if self.kind == "lugre-ideal":
            s2 = 0.0
        p = surface
        return s0, s2, p.kappa, p.mu_c, p.mu_s, p.v_s, p.alpha


def surface_tyre_kind(surface: Any, *, ideal: bool = False) -> str:
    """Name of the tyre kind whose steady characteristic a surface parameter object describes.

    ``LuGreParams`` -> ``lugre`` (``lugre-ideal`` with ``ideal``), ``MuSlipTable`` ->
    ``table``, ``MagicFormulaSurface`` -> ``magic-formula``, an object with ``c1, c2, c3``
    -> ``burckhardt``.

    Raises
    ------
    TypeError
        For any other object.
    """
    if isinstance(surface, LuGreParams):
        return "lugre-ideal" if ideal else "lugre"
    if isinstance(surface, MuSlipTable):
        return "table"
    if isinstance(surface, MagicFormulaSurface):
        return "magic-formula"
    if all(hasattr(surface, a) for a in ("c1", "c2", "c3")):
        return "burckhardt"
    raise TypeError(f"no steady-state characteristic for surface type {type(surface).__name__}")


@functools.lru_cache(maxsize=256)
def _peak_mu_cached(tyre: TyreSpec, surface: Any, fn: float, vx: float) -> float:
    return tyre._peak_mu(surface, fn, vx)
