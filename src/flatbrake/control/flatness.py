r"""Flatness-based inverse of the quarter car with the lumped LuGre tyre (thesis §4, ``docs/flatness.md``).

Flat output ``vx``; flat state ``(vx, a, j)`` with ``a = dvx/dt``, ``j = d2vx/dt2``; flat
input ``u = d3vx/dt3``. With the z-dynamics

.. math:: f(v_x, v_r, z) = v_r - s_0 |v_r| z / g(v_r) - \kappa |v_x - v_r| z

and ``K = Fn s0 / m`` (so that ``a = -K z``) the inverse is

.. math::
    z = -a/K,\quad \dot z = -j/K,\quad f(v_x, v_r, z) = \dot z \;(\text{branch } f_{v_r} > 0),
    \quad \Omega = (v_x - v_r)/r_e,

    \ddot z = -u/K,\quad \dot v_r = (\ddot z - f_{v_x} a - f_z \dot z)/f_{v_r},\quad
    M_b = r_e F_b - (J/r_e)(a - \dot v_r),\quad F_b = -m a.

Every per-step computation is a scalar ``numba`` function (suffix ``_core``) taking the
packed model array (:meth:`ControllerModelParams.packed`); they never raise but return a
:class:`DomainFlag`. The public functions are vectorised, validated wrappers; the checked
:func:`inverse` raises :class:`~flatbrake.errors.DomainError` outside the domain.

Conventions at the kinks of ``|.|`` (see ``docs/flatness.md``): at ``vr = 0`` the partial
``f_vr`` is the smaller one-sided derivative, ``1 + kappa z - s0 |z| / mu_s`` (the one that
can vanish, so the domain test is conservative); at ``vx - vr = 0`` (locked wheel) the
one-sided derivatives of the rolling side ``Omega >= 0`` are used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from flatbrake.control.model import (
    ControllerModelParams,
    ModelIndex,
    sliding_slope,
    sliding_slope_dw,
    stribeck_w,
)
from flatbrake.errors import DomainError, ParameterError
from flatbrake.tyre.lugre import lumped_zdot, stribeck

__all__ = [
    "DomainFlag",
    "DomainInfo",
    "FlatState",
    "InverseResult",
    "decel_max_core",
    "domain_check",
    "domain_core",
    "forward",
    "forward_core",
    "inverse",
    "inverse_core",
    "jerk_max_core",
    "max_decel",
    "max_jerk",
    "max_zdot",
    "partials",
    "partials_core",
    "peak_core",
    "peak_slip_velocity",
    "peak_slip_velocity_core",
    "solve_slip_velocity_core",
    "zdot_core",
    "zdot_function",
    "zdot_max_core",
]


class DomainFlag(IntEnum):
    """Outcome of the inverse / domain test (returned by the compiled path)."""

    INSIDE = 0  #: a root with f_vr > 0 exists, Omega > 0
    BEYOND_PEAK = 1  #: dz/dt above the maximum of f on the branch (friction peak)
    WHEEL_LOCK = 2  #: the branch ends at the locked wheel and dz/dt is above f there
    BELOW_MIN = 3  #: traction side (z < 0): dz/dt below the minimum of f on the branch
    LOW_SPEED = 4  #: vx <= 0: the model is singular
    INVALID = 5  #: NaN input, or kappa |z| >= 1 on the traction side


# integer flags for the compiled code
_F_INSIDE = int(DomainFlag.INSIDE)
_F_BEYOND_PEAK = int(DomainFlag.BEYOND_PEAK)
_F_WHEEL_LOCK = int(DomainFlag.WHEEL_LOCK)
_F_BELOW_MIN = int(DomainFlag.BELOW_MIN)
_F_LOW_SPEED = int(DomainFlag.LOW_SPEED)
_F_INVALID = int(DomainFlag.INVALID)

# branch-end kinds
_OPEN = 0
_PEAK = 1
_LOCK = 2

_MAX_ITER = 100
_XTOL = 1e-14

_lumped_zdot = numba.njit(cache=True)(lumped_zdot)


# -- z-dynamics and its partial derivatives ----------------------------------------------------


@numba.njit(cache=True)
def _terms(vx: float, vr: float, z: float, mp: np.ndarray) -> tuple[float, float, float, float]:
    s0 = mp[ModelIndex.S0]
    kappa = mp[ModelIndex.KAPPA]
    mu_c = mp[ModelIndex.MU_C]
    mu_s = mp[ModelIndex.MU_S]
    alpha = mp[ModelIndex.ALPHA]
    s = abs(vr)
    vc = vx - vr
    w = (s / mp[ModelIndex.V_S]) ** alpha
    g = stribeck_w(w, mu_c, mu_s)
    f = _lumped_zdot(z, vr, vc, s0, kappa, g)
    h = sliding_slope(w, mu_c, mu_s, alpha)
    if vr > 0.0:
        sv = 1.0
    elif vr < 0.0:
        sv = -1.0
    else:
        # kink of |vr|: the smaller one-sided slope (conservative for the domain test)
        sv = 1.0 if z >= 0.0 else -1.0
    sc = 1.0 if vc >= 0.0 else -1.0
    f_vr = 1.0 - s0 * z * sv * h + kappa * z * sc
    f_vx = -kappa * z * sc
    f_z = -s0 * s / g - kappa * abs(vc)
    return f, f_vx, f_vr, f_z


@numba.njit(cache=True)
def zdot_core(vx: float, vr: float, z: float, mp: np.ndarray) -> float:
    """``f(vx, vr, z)`` (m/s), scalar, compiled."""
    return _terms(vx, vr, z, mp)[0]


@numba.njit(cache=True)
def partials_core(vx: float, vr: float, z: float, mp: np.ndarray) -> tuple[float, float, float]:
    """``(f_vx, f_vr, f_z)`` at one point (-, -, 1/s), scalar, compiled."""
    _, f_vx, f_vr, f_z = _terms(vx, vr, z, mp)
    return f_vx, f_vr, f_z


# -- branch of f_vr > 0 -----------------------------------------------------------------------


@numba.njit(cache=True)
def _first_slope_zero(r: float, mp: np.ndarray) -> tuple[float, bool]:
    """Smallest ``s >= 0`` with ``H(s) = r`` (where ``f_vr`` first vanishes), and whether it exists.

    ``H`` rises from ``1/mu_s`` to its single maximum ``H_MAX`` at ``W_H`` and then falls to
    ``1/mu_c``; so the first crossing lies in ``[0, W_H]`` where ``H`` is increasing:
    bracketed Newton in ``w``, where ``H`` is smooth.
    """
    mu_c = mp[ModelIndex.MU_C]
    mu_s = mp[ModelIndex.MU_S]
    alpha = mp[ModelIndex.ALPHA]
    h0 = 1.0 / mu_s
    h_max = mp[ModelIndex.H_MAX]
    if r <= h0:
        return 0.0, True
    if r >= h_max:
        return math.inf, False
    lo = 0.0
    hi = mp[ModelIndex.W_H]
    w = hi * (r - h0) / (h_max - h0)
    for _ in range(_MAX_ITER):
        fw = sliding_slope(w, mu_c, mu_s, alpha) - r
        if fw > 0.0:
            hi = w
        elif fw < 0.0:
            lo = w
        else:
            break
        dw = sliding_slope_dw(w, mu_c, mu_s, alpha)
        wn = w - fw / dw if dw > 0.0 else -1.0
        if abs(wn - w) <= _XTOL * (1.0 + w):
            w = wn
            break
        if not (lo < wn < hi):
            wn = 0.5 * (lo + hi)
        w = wn
    return mp[ModelIndex.V_S] * w ** (1.0 / alpha), True


@numba.njit(cache=True)
def _branch(vx: float, z: float, d: float, mp: np.ndarray) -> tuple[float, float, int, int, bool]:
    """Bracket ``[lo, hi]`` of the branch ``f_vr > 0`` at ``(vx, z)`` for target rate ``d``.

    Returns ``(lo, hi, lo_kind, hi_kind, valid)``. On an ``_OPEN`` end the bracket is a
    finite point with ``f(lo) <= d`` (from ``f <= c_min vr - kappa z vx`` for ``vr <= 0``).
    """
    s0 = mp[ModelIndex.S0]
    kappa = mp[ModelIndex.KAPPA]
    if z > 0.0:
        # peak on the braking side vr > 0; f_vr > 0 on all of vr < 0
        s_star, has = _first_slope_zero((1.0 + kappa * z) / (s0 * z), mp)
        if has and s_star < vx:
            hi, hi_kind = s_star, _PEAK
        else:
            hi, hi_kind = vx, _LOCK
        return min(0.0, d + kappa * z * vx), hi, _OPEN, hi_kind, True
    if z == 0.0:
        return min(0.0, d), vx, _OPEN, _LOCK, True
    c1 = 1.0 + kappa * z
    if c1 <= 0.0:
        return math.nan, math.nan, _OPEN, _OPEN, False
    zeta = -z
    s_star, has = _first_slope_zero(c1 / (s0 * zeta), mp)
    if has:
        return -s_star, vx, _PEAK, _LOCK, True
    c_min = c1 - s0 * zeta / mp[ModelIndex.MU_C]
    if c_min <= 0.0:
        return math.nan, math.nan, _OPEN, _OPEN, False
    return min(0.0, (d + kappa * z * vx) / c_min), vx, _OPEN, _LOCK, True


@numba.njit(cache=True)
def solve_slip_velocity_core(vx: float, z: float, zdot: float, mp: np.ndarray,
                             guess: float) -> tuple[float, int]:
    """Root ``vr`` of ``f(vx, vr, z) = zdot`` on the branch ``f_vr > 0``; ``(vr, DomainFlag)``.

    ``f`` is increasing on the bracket of :func:`_branch`; safeguarded Newton (a Newton step
    that leaves the shrinking bracket is replaced by bisection). ``guess`` (e.g. the
    previous step's root; NaN for none) only affects the iteration count. Outside the
    domain the nearest end of the branch is returned with the flag.
    """
    if not (vx > 0.0):
        return math.nan, _F_LOW_SPEED
    if not (math.isfinite(z) and math.isfinite(zdot)):
        return math.nan, _F_INVALID
    lo, hi, lo_kind, hi_kind, valid = _branch(vx, z, zdot, mp)
    if not valid:
        return math.nan, _F_INVALID
    if zdot >= zdot_core(vx, hi, z, mp):
        return hi, _F_BEYOND_PEAK if hi_kind == _PEAK else _F_WHEEL_LOCK
    flo = zdot_core(vx, lo, z, mp) - zdot
    if flo >= 0.0:
        if lo_kind == _PEAK:
            return lo, _F_BELOW_MIN
        return lo, _F_INSIDE
    x = guess if lo < guess < hi else 0.5 * (lo + hi)
    for _ in range(_MAX_ITER):
        fx, _, dfx, _ = _terms(vx, x, z, mp)
        fx -= zdot
        if fx > 0.0:
            hi = x
        elif fx < 0.0:
            lo = x
        else:
            break
        xn = x - fx / dfx if dfx > 0.0 else math.nan
        if abs(xn - x) <= _XTOL * (1.0 + abs(x)):
            x = xn
            break
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        x = xn
    return x, _F_INSIDE


# -- inverse and forward maps -----------------------------------------------------------------


@numba.njit(cache=True)
def inverse_core(vx: float, a: float, j: float, u: float, mp: np.ndarray,
                 guess: float) -> tuple[float, float, float, float, float, float, int]:
    """Flat flag ``(vx, a, j, u)`` -> ``(vr, Omega, z, dvr/dt, Mb, f_vr, flag)``, scalar, compiled.

    Outside the domain (``flag != 0``) ``vr``/``Omega`` are at the end of the branch and
    ``dvr/dt`` and ``Mb`` are NaN: the caller decides what to do.
    """
    k = mp[ModelIndex.K_ACC]
    re = mp[ModelIndex.RADIUS]
    z = -a / k
    zd = -j / k
    vr, flag = solve_slip_velocity_core(vx, z, zd, mp, guess)
    omega = (vx - vr) / re
    if flag != _F_INSIDE:
        return vr, omega, z, math.nan, math.nan, math.nan, flag
    _, f_vx, f_vr, f_z = _terms(vx, vr, z, mp)
    zdd = -u / k
    vr_dot = (zdd - f_vx * a - f_z * zd) / f_vr
    fb = -mp[ModelIndex.MASS] * a
    mb = re * fb - mp[ModelIndex.INERTIA] / re * (a - vr_dot)
    return vr, omega, z, vr_dot, mb, f_vr, flag


@numba.njit(cache=True)
def forward_core(vx: float, omega: float, z: float, mb: float,
                 mp: np.ndarray) -> tuple[float, float, float]:
    """State ``(vx, Omega, z)`` and input ``Mb`` -> ``(a, j, u)`` (``Omega > 0``), scalar, compiled."""
    k = mp[ModelIndex.K_ACC]
    re = mp[ModelIndex.RADIUS]
    vr = vx - re * omega
    a = -k * z
    zd, f_vx, f_vr, f_z = _terms(vx, vr, z, mp)
    fb = mp[ModelIndex.MASS] * k * z
    omega_dot = (re * fb - mb) / mp[ModelIndex.INERTIA]
    vr_dot = a - re * omega_dot
    zdd = f_vx * a + f_vr * vr_dot + f_z * zd
    return a, -k * zd, -k * zdd


# -- domain -----------------------------------------------------------------------------------


@numba.njit(cache=True)
def _peak_slip(vx: float, mp: np.ndarray) -> tuple[float, int]:
    """Slip velocity of the first peak of ``z_ss(vr)`` at ``vx``, or ``(vx, _LOCK)``.

    ``dz_ss/dvr = 0`` where ``P(vr) = kappa vx / s0``; ``ln P`` is strictly concave in ``w``,
    so the first root lies in ``(0, W_P]``. In ``u = ln w``,
    ``ln P = ln(v_s Delta alpha) + (1 + 1/alpha) u - w - 2 ln g`` is nearly linear for small
    ``w`` (``g -> mu_s``): Newton in ``u`` from the root of that asymptote, bracketed in ``w``
    (``docs/flatness.md`` §3, "Largest steady deceleration").
    """
    c = mp[ModelIndex.KAPPA] * vx / mp[ModelIndex.S0]
    if c <= 0.0:
        return 0.0, _PEAK
    if c >= mp[ModelIndex.P_MAX]:
        return vx, _LOCK
    mu_c = mp[ModelIndex.MU_C]
    mu_s = mp[ModelIndex.MU_S]
    v_s = mp[ModelIndex.V_S]
    alpha = mp[ModelIndex.ALPHA]
    d = mu_s - mu_c
    e1 = 1.0 + 1.0 / alpha
    # F(u) = ln P(e^u) - ln c
    f0 = math.log(v_s * d * alpha) - math.log(c)
    lo = 0.0
    hi = mp[ModelIndex.W_P]
    u = (2.0 * math.log(mu_s) - f0) / e1
    w = math.exp(u)
    if not (lo < w < hi):
        w = 0.5 * hi
        u = math.log(w)
    for _ in range(_MAX_ITER):
        e = math.exp(-w)
        g = mu_c + d * e
        fu = f0 + e1 * u - w - 2.0 * math.log(g)
        if fu > 0.0:
            hi = w
        elif fu < 0.0:
            lo = w
        else:
            break
        dfu = e1 - w + 2.0 * d * w * e / g
        un = u - fu / dfu if dfu > 0.0 else math.nan
        if abs(un - u) * w <= _XTOL * (1.0 + w):
            u = un
            break
        wn = math.exp(un)
        if not (lo < wn < hi):
            wn = 0.5 * (lo + hi)
            un = math.log(wn)
        w = wn
        u = un
    s = v_s * math.exp(u / alpha)
    if s >= vx:
        return vx, _LOCK
    return s, _PEAK


@numba.njit(cache=True)
def peak_slip_velocity_core(vx: float, mp: np.ndarray) -> float:
    """Slip velocity of the first peak of the steady characteristic at ``vx`` (m/s; ``vx`` if none)."""
    return _peak_slip(vx, mp)[0]


@numba.njit(cache=True)
def _decel_at_peak(vx: float, s: float, kind: int, mp: np.ndarray) -> float:
    """``K z_ss`` at the peak slip velocity ``s`` of :func:`_peak_slip` (``vx > 0``)."""
    s0 = mp[ModelIndex.S0]
    k = mp[ModelIndex.K_ACC]
    mu_c = mp[ModelIndex.MU_C]
    mu_s = mp[ModelIndex.MU_S]
    if kind == _LOCK or s == 0.0:
        w = (s / mp[ModelIndex.V_S]) ** mp[ModelIndex.ALPHA]
        return k * stribeck_w(w, mu_c, mu_s) / s0
    w = (s / mp[ModelIndex.V_S]) ** mp[ModelIndex.ALPHA]
    g = stribeck_w(w, mu_c, mu_s)
    return k * s / (s0 * s / g + mp[ModelIndex.KAPPA] * (vx - s))


@numba.njit(cache=True)
def decel_max_core(vx: float, mp: np.ndarray) -> float:
    """Largest attainable steady deceleration ``K z_peak(vx)`` (m/s^2), scalar, compiled.

    For ``vx <= 0`` the limit ``vx -> 0+``, ``Fn mu_s / m``.
    """
    if not (vx > 0.0):
        return mp[ModelIndex.K_ACC] * mp[ModelIndex.MU_S] / mp[ModelIndex.S0]
    s, kind = _peak_slip(vx, mp)
    return _decel_at_peak(vx, s, kind, mp)


@numba.njit(cache=True)
def peak_core(vx: float, mp: np.ndarray) -> tuple[float, float]:
    """``(decel_max_core(vx), peak_slip_velocity_core(vx))`` from one peak search, compiled."""
    s, kind = _peak_slip(vx, mp)
    if not (vx > 0.0):
        return mp[ModelIndex.K_ACC] * mp[ModelIndex.MU_S] / mp[ModelIndex.S0], s
    return _decel_at_peak(vx, s, kind, mp), s


@numba.njit(cache=True)
def zdot_max_core(vx: float, z: float, mp: np.ndarray) -> float:
    """Largest deformation rate on the branch, ``max f(vx, ., z)`` (m/s); NaN if ``vx < 0``."""
    if not (vx >= 0.0):
        return math.nan
    _, hi, _, _, valid = _branch(vx, z, 0.0, mp)
    if not valid:
        return math.nan
    return zdot_core(vx, hi, z, mp)


@numba.njit(cache=True)
def jerk_max_core(vx: float, a: float, mp: np.ndarray) -> float:
    """Largest rate of increase of deceleration ``-j`` at ``(vx, a)``: ``K max f`` (m/s^3)."""
    k = mp[ModelIndex.K_ACC]
    return k * zdot_max_core(vx, -a / k, mp)


@numba.njit(cache=True)
def domain_core(vx: float, a: float, j: float, mp: np.ndarray) -> tuple[int, float, float]:
    """``(flag, vr, f_vr)`` for the flat state ``(vx, a, j)``, scalar, compiled."""
    k = mp[ModelIndex.K_ACC]
    z = -a / k
    vr, flag = solve_slip_velocity_core(vx, z, -j / k, mp, math.nan)
    if flag == _F_INSIDE or flag == _F_BEYOND_PEAK or flag == _F_BELOW_MIN:
        return flag, vr, _terms(vx, vr, z, mp)[2]
    return flag, vr, math.nan


# -- array loops ------------------------------------------------------------------------------


@numba.njit(cache=True)
def _inverse_many(vx, a, j, u, mp, out):  # type: ignore[no-untyped-def]
    guess = math.nan
    for i in range(vx.size):
        vr, om, z, vr_dot, mb, f_vr, flag = inverse_core(vx[i], a[i], j[i], u[i], mp, guess)
        out[0, i] = vr
        out[1, i] = om
        out[2, i] = z
        out[3, i] = vr_dot
        out[4, i] = mb
        out[5, i] = f_vr
        out[6, i] = flag
        if flag == _F_INSIDE:
            guess = vr


@numba.njit(cache=True)
def _forward_many(vx, omega, z, mb, mp, out):  # type: ignore[no-untyped-def]
    for i in range(vx.size):
        r0, r1, r2 = forward_core(vx[i], omega[i], z[i], mb[i], mp)
        out[0, i] = r0
        out[1, i] = r1
        out[2, i] = r2


@numba.njit(cache=True)
def _domain_many(vx, a, j, mp, out):  # type: ignore[no-untyped-def]
    for i in range(vx.size):
        flag, vr, f_vr = domain_core(vx[i], a[i], j[i], mp)
        out[0, i] = flag
        out[1, i] = vr
        out[2, i] = f_vr
        out[3, i] = decel_max_core(vx[i], mp)
        out[4, i] = jerk_max_core(vx[i], a[i], mp)


@numba.njit(cache=True)
def _scalar_many(kind, x, y, mp, out):  # type: ignore[no-untyped-def]
    for i in range(x.size):
        if kind == 0:
            out[i] = decel_max_core(x[i], mp)
        elif kind == 1:
            out[i] = zdot_max_core(x[i], y[i], mp)
        elif kind == 2:
            out[i] = jerk_max_core(x[i], y[i], mp)
        else:
            out[i] = _peak_slip(x[i], mp)[0]


@numba.njit(cache=True)
def _partials_many(vx, vr, z, mp, out):  # type: ignore[no-untyped-def]
    for i in range(vx.size):
        r0, r1, r2 = partials_core(vx[i], vr[i], z[i], mp)
        out[0, i] = r0
        out[1, i] = r1
        out[2, i] = r2


# -- public, vectorised API -------------------------------------------------------------------


def _flat(*arrays: ArrayLike) -> tuple[tuple[int, ...], list[np.ndarray]]:
    try:
        b = np.broadcast_arrays(*[np.asarray(x, dtype=float) for x in arrays])
    except ValueError as exc:
        raise ParameterError(f"flatness: input shapes do not broadcast: {exc}") from None
    return b[0].shape, [np.ascontiguousarray(x).ravel() for x in b]


def _shape(x: np.ndarray, shape: tuple[int, ...]) -> Any:
    y = x.reshape(shape)
    return y[()] if shape == () else y


def _model_array(model: ControllerModelParams) -> np.ndarray:
    if not isinstance(model, ControllerModelParams):
        raise ParameterError(f"flatness: model must be a ControllerModelParams, got {type(model).__name__}")
    return model.packed()


@dataclass(frozen=True)
class InverseResult:
    """Result of :func:`inverse` (arrays of the broadcast input shape, SI units)."""

    slip_velocity: Any  #: vr, m/s
    omega: Any  #: wheel speed Omega, rad/s
    z: Any  #: tyre deformation, m
    slip_velocity_rate: Any  #: dvr/dt, m/s^2
    brake_torque: Any  #: Mb, N m
    f_vr: Any  #: partial df/dvr at the root, -
    flag: Any  #: DomainFlag values (int)


@dataclass(frozen=True)
class FlatState:
    """Flat output and its derivatives ``(vx, a, j, u)`` (m/s, m/s^2, m/s^3, m/s^4)."""

    vx: Any
    a: Any
    j: Any
    u: Any

    def as_array(self) -> np.ndarray:
        """Stacked ``(4, ...)`` array ``[vx, a, j, u]``."""
        return np.stack(np.broadcast_arrays(self.vx, self.a, self.j, self.u))


@dataclass(frozen=True)
class DomainInfo:
    """Result of :func:`domain_check` (arrays of the broadcast input shape)."""

    inside: Any  #: bool: a root with f_vr > 0 and Omega > 0 exists
    flag: Any  #: DomainFlag values (int)
    slip_velocity: Any  #: root vr on the branch (end of the branch if outside), m/s
    f_vr: Any  #: df/dvr at that point, -
    decel_max: Any  #: largest attainable steady deceleration at vx, m/s^2
    jerk_max: Any  #: largest attainable rate of increase of deceleration at (vx, a), m/s^3


def zdot_function(vx: ArrayLike, vr: ArrayLike, z: ArrayLike, model: ControllerModelParams) -> Any:
    r"""z-dynamics :math:`f(v_x, v_r, z) = v_r - s_0|v_r|z/g(v_r) - \kappa|v_x - v_r| z` (m/s).

    Built from :func:`flatbrake.tyre.lugre.lumped_zdot` and :func:`~flatbrake.tyre.lugre.stribeck`.
    """
    model = model.effective()
    t = model.tyre
    vx_, vr_, z_ = (np.asarray(x, dtype=float) for x in (vx, vr, z))
    g = stribeck(vr_, t.mu_c, t.mu_s, t.v_s, t.alpha)
    return lumped_zdot(z_, vr_, vx_ - vr_, model.s0, t.kappa, g)


def partials(vx: ArrayLike, vr: ArrayLike, z: ArrayLike,
             model: ControllerModelParams) -> tuple[Any, Any, Any]:
    r"""Analytic partial derivatives ``(f_vx, f_vr, f_z)`` of :func:`zdot_function`.

    .. math::
        f_{v_x} = -\kappa z\,\mathrm{sgn}(v_c),\quad
        f_{v_r} = 1 - s_0 z\,\mathrm{sgn}(v_r) H(|v_r|) + \kappa z\,\mathrm{sgn}(v_c),\quad
        f_z = -s_0|v_r|/g - \kappa |v_c|

    with :math:`v_c = v_x - v_r` and :math:`H = (g + \Delta\alpha w e^{-w})/g^2`,
    :math:`w = (|v_r|/v_s)^\alpha`; kink conventions as in the module docstring.
    """
    mp = _model_array(model)
    shape, (vx_, vr_, z_) = _flat(vx, vr, z)
    out = np.empty((3, vx_.size))
    _partials_many(vx_, vr_, z_, mp, out)
    return _shape(out[0], shape), _shape(out[1], shape), _shape(out[2], shape)


def inverse(vx: ArrayLike, a: ArrayLike, j: ArrayLike, u: ArrayLike, model: ControllerModelParams,
            *, check: bool = True) -> InverseResult:
    """Flatness-based inverse: flat flag ``(vx, a, j, u)`` -> states and brake torque.

    Parameters
    ----------
    vx : array_like
        Speed (m/s), > 0.
    a, j, u : array_like
        Acceleration (m/s^2, < 0 while braking), jerk (m/s^3) and its rate (m/s^4).
    model : ControllerModelParams
        The controller's model.
    check : bool
        Raise :class:`DomainError` if any point lies outside the domain (default); with
        ``False`` return the flags and NaN torques there instead.

    Returns
    -------
    InverseResult
        ``slip_velocity, omega, z, slip_velocity_rate, brake_torque, f_vr, flag``.
    """
    mp = _model_array(model)
    shape, (vx_, a_, j_, u_) = _flat(vx, a, j, u)
    out = np.empty((7, vx_.size))
    _inverse_many(vx_, a_, j_, u_, mp, out)
    flag = out[6].astype(np.int64)
    if check and np.any(flag != DomainFlag.INSIDE):
        i = int(np.flatnonzero(flag != DomainFlag.INSIDE)[0])
        raise DomainError(_domain_message(vx_[i], a_[i], j_[i], int(flag[i]), mp))
    return InverseResult(*(_shape(out[k], shape) for k in range(6)), flag=_shape(flag, shape))


def forward(vx: ArrayLike, omega: ArrayLike, z: ArrayLike, brake_torque: ArrayLike,
            model: ControllerModelParams) -> FlatState:
    """Forward map: state ``(vx, Omega, z)`` and input ``Mb`` -> flat flag ``(vx, a, j, u)``.

    .. math::
        a = -K z,\\quad j = -K f,\\quad
        u = -K (f_{v_x} a + f_{v_r}\\dot v_r + f_z f),\\quad
        \\dot v_r = a - r_e (r_e F_n s_0 z - M_b)/J.
    """
    mp = _model_array(model)
    shape, (vx_, om_, z_, mb_) = _flat(vx, omega, z, brake_torque)
    out = np.empty((3, vx_.size))
    _forward_many(vx_, om_, z_, mb_, mp, out)
    return FlatState(_shape(vx_.copy(), shape), *(_shape(out[k], shape) for k in range(3)))


def domain_check(vx: ArrayLike, a: ArrayLike, j: ArrayLike, model: ControllerModelParams) -> DomainInfo:
    """Whether the flat state ``(vx, a, j)`` lies inside the domain of the inverse.

    Inside means: ``vx > 0`` and the equation ``f(vx, vr, -a/K) = -j/K`` has a root on the
    branch ``f_vr > 0`` with ``vr < vx`` (wheel turning). Equivalently
    ``-j < jerk_max(vx, a)``. Also returns the bounds at ``vx``; see ``docs/flatness.md``.
    """
    mp = _model_array(model)
    shape, (vx_, a_, j_) = _flat(vx, a, j)
    out = np.empty((5, vx_.size))
    _domain_many(vx_, a_, j_, mp, out)
    flag = out[0].astype(np.int64)
    return DomainInfo(
        inside=_shape(flag == DomainFlag.INSIDE, shape), flag=_shape(flag, shape),
        slip_velocity=_shape(out[1], shape), f_vr=_shape(out[2], shape),
        decel_max=_shape(out[3], shape), jerk_max=_shape(out[4], shape),
    )


def _scalar_api(kind: int, x: ArrayLike, y: ArrayLike, model: ControllerModelParams) -> Any:
    mp = _model_array(model)
    shape, (x_, y_) = _flat(x, y)
    out = np.empty(x_.size)
    _scalar_many(kind, x_, y_, mp, out)
    return _shape(out, shape)


def max_decel(vx: ArrayLike, model: ControllerModelParams) -> Any:
    """Largest attainable steady deceleration at speed ``vx`` (m/s^2, positive).

    ``K z_peak(vx)`` with ``z_peak`` the first maximum over ``vr in [0, vx]`` of the steady
    deformation ``z_ss = vr / (s0 vr / g(vr) + kappa (vx - vr))``, i.e. ``Fn mu_peak(vx) / m``.
    """
    return _scalar_api(0, vx, 0.0, model)


def max_zdot(vx: ArrayLike, z: ArrayLike, model: ControllerModelParams) -> Any:
    """Largest deformation rate ``max_vr f(vx, vr, z)`` on the branch ``f_vr > 0`` (m/s)."""
    return _scalar_api(1, vx, z, model)


def max_jerk(vx: ArrayLike, a: ArrayLike, model: ControllerModelParams) -> Any:
    """Jerk bound at ``(vx, a)``: the domain requires ``-j < max_jerk`` (m/s^3).

    ``K max_zdot(vx, -a/K)``: the largest rate at which the deceleration can grow. It is
    zero at ``|a| = max_decel(vx)`` and negative beyond (the deceleration must then fall).
    The rate of *decrease* is not bounded by the model.
    """
    return _scalar_api(2, vx, a, model)


def peak_slip_velocity(vx: ArrayLike, model: ControllerModelParams) -> Any:
    """Slip velocity of the first peak of the steady characteristic at ``vx`` (m/s; ``vx`` if none)."""
    return _scalar_api(3, vx, 0.0, model)


_FLAG_TEXT = {
    DomainFlag.BEYOND_PEAK: "beyond the friction peak (f_vr would be <= 0)",
    DomainFlag.WHEEL_LOCK: "beyond the locked wheel (Omega would be <= 0)",
    DomainFlag.BELOW_MIN: "beyond the traction peak",
    DomainFlag.LOW_SPEED: "at vx <= 0, where the model is singular",
    DomainFlag.INVALID: "not a valid flat state (NaN, or kappa |z| >= 1)",
}


def _domain_message(vx: float, a: float, j: float, flag: int, mp: np.ndarray) -> str:
    txt = _FLAG_TEXT[DomainFlag(flag)]
    msg = (f"flatness inverse: flat state (vx, a, j) = ({vx:g} m/s, {a:g} m/s^2, {j:g} m/s^3) "
           f"is outside the domain, {txt}")
    if vx > 0 and math.isfinite(a):
        msg += (f"; at vx = {vx:g} m/s the largest attainable deceleration is "
                f"{decel_max_core(vx, mp):.4g} m/s^2 and -j must stay below "
                f"{jerk_max_core(vx, a, mp):.4g} m/s^3")
    return msg
