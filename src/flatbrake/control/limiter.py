r"""Constraints of the flatness-based controller (thesis §5.2-§5.5, ``docs/flatness.md``).

* **Request limiter** (§5.3), applied to the raw pedal request *before* the shaping
  filter, so that the filtered ``(a, j, u)`` stay smooth:
  :math:`d_{lim} = \min(d_{req}, (1-\mathrm{margin})\, a_{max}(v_x))` with
  :math:`a_{max}` from :func:`flatbrake.control.flatness.max_decel` on the controller's
  model (its mu, m, Fn: wrong values here cost performance, thesis §7). The jerk-aware
  variant also caps the step the filter sees, so that the rate of increase of the
  filtered deceleration stays below the domain's jerk bound (``docs/flatness.md``).
* **Torque constraints** (§5.2): ``0 <= Mb <= Mb_max`` and ``|dMb/dt| <= rate_max`` with
  flags that report when the feed-forward asked for more.
* **Braking to a full stop** (§5.4): below ``v_hi`` the inverse's torque is blended into
  the quasi-static torque ``(m re + J/re) d``, which needs no tyre model and is regular at
  ``vx = 0``; below ``v_lo`` only the latter acts, and it holds the car at standstill.
* **Release** (§5.5): handled by the filter (its impulse response is positive, so a
  request falling to zero gives a filtered deceleration falling monotonically to zero)
  and by the torque constraint (never negative).

Every per-step function is scalar ``numba`` code (suffix ``_core``); the public functions
are vectorised and validated.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntFlag
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from flatbrake.control.flatness import decel_max_core, jerk_max_core
from flatbrake.control.model import ControllerModelParams, ModelIndex
from flatbrake.control.shaping import ShapingFilterParams, peak_impulse_factor
from flatbrake.errors import ParameterError
from flatbrake.params import Params, choice, param

__all__ = [
    "LimiterParams",
    "StopParams",
    "TorqueFlag",
    "apply_limiter_core",
    "constrain_torque",
    "constrain_torque_core",
    "final_phase_torque",
    "final_phase_torque_core",
    "limit_decel_core",
    "limit_jerk_core",
    "limit_request",
    "limit_request_jerk_aware",
    "quasi_static_torque",
    "quasi_static_torque_core",
    "stop_weight",
    "stop_weight_core",
]

_KIND_DECEL = 0
_KIND_JERK = 1
_JERK_TOL = 1e-6  #: bracket width of the jerk-aware step search, relative to 1 + d (m/s^2)
_JERK_ITER = 60  #: most Illinois steps of that search


@dataclass(frozen=True)
class LimiterParams(Params):
    """Request limiter before the shaping filter (thesis §5.3)."""

    label = "controller.limiter"

    kind: str = choice("jerk", ("decel", "jerk"),
                       doc="'decel': cut to (1-margin) a_max(vx); 'jerk': also cap the step the "
                           "filter sees by the domain's jerk bound")
    margin: float = param(0.05, unit="-", lo=0.0, hi=0.9,
                          doc="share of the attainable deceleration kept in reserve")
    jerk_margin: float = param(0.2, unit="-", lo=0.0, hi=0.99,
                               doc="share of the jerk bound kept in reserve (kind 'jerk')")
    v_jerk_off: float = param(0.5, unit="m/s", lo=0.0,
                              doc="below this speed the jerk cap is off (the final phase acts there; "
                                  "keep it <= StopParams.v_hi)")

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind` for the compiled path."""
        return _KIND_DECEL if self.kind == "decel" else _KIND_JERK


@dataclass(frozen=True)
class StopParams(Params):
    """Final phase of a stop (thesis §5.4): blend to the quasi-static torque between v_hi and v_lo."""

    label = "controller.stop"

    v_hi: float = param(1.0, unit="m/s", lo=0.0, lo_open=True, doc="blend starts below this speed")
    v_lo: float = param(0.5, unit="m/s", lo=0.0, lo_open=True,
                        doc="only the quasi-static torque below this speed (and at standstill)")

    def check(self) -> None:
        if not self.v_lo < self.v_hi:
            raise ParameterError(
                f"controller.stop.v_lo = {self.v_lo} m/s must be below controller.stop.v_hi = {self.v_hi} m/s"
            )


class TorqueFlag(IntFlag):
    """Bits set by :func:`constrain_torque` when the feed-forward asked for more than allowed."""

    NONE = 0
    NEGATIVE = 1  #: asked for Mb < 0 (cut to 0)
    ABOVE_MAX = 2  #: asked for Mb > torque_max
    RATE = 4  #: asked for |dMb/dt| > rate_max
    NOT_FINITE = 8  #: NaN/inf torque replaced by the previous value


# -- compiled cores ---------------------------------------------------------------------------


@numba.njit(cache=True)
def limit_decel_core(d_req: float, vx: float, mp: np.ndarray, margin: float) -> float:
    """``clip(d_req, 0, (1 - margin) a_max(vx))`` (m/s^2); NaN request -> 0."""
    if not (d_req > 0.0):
        return 0.0
    return min(d_req, (1.0 - margin) * decel_max_core(vx, mp))


@numba.njit(cache=True)
def limit_jerk_core(d_req: float, vx: float, d_filt: float, mp: np.ndarray, margin: float,
                    jerk_margin: float, gain: float, v_off: float) -> float:
    r"""Jerk-aware limit: the static cut, and a step ``D = d - d_filt`` small enough for the jerk bound.

    A step of ``D`` into a filter at rest raises the filtered deceleration at a peak rate
    ``c_n omega D`` (``gain = 1/(c_n omega)``, see
    :func:`~flatbrake.control.trajectory.peak_impulse_factor`), and the jerk bound
    ``J_max(vx, d)`` of the domain falls as ``d`` grows. The step is therefore cut to the
    largest ``D`` with ``D <= (1 - jerk_margin) J_max(vx, d_filt + D) gain``, i.e. the bound
    at the *target* level (found by Illinois false-position steps until the bracket is
    below ``1e-6 (1 + d)`` m/s^2, keeping the feasible side: the bound falls steeply near
    the peak, where a few steps would leave the feasible end at zero and the filter at
    rest). Beyond the peak (``J_max(vx, d_filt) <= 0``) the request falls to the static
    cut. Below ``v_off`` only the static cut.
    """
    d = limit_decel_core(d_req, vx, mp, margin)
    if not (vx > v_off) or d <= d_filt:
        return d
    k = 1.0 - jerk_margin
    d_hi = d - d_filt
    g_hi = k * jerk_max_core(vx, -d, mp) * gain - d_hi
    if not math.isfinite(g_hi) or g_hi >= 0.0:
        return d
    g_lo = k * jerk_max_core(vx, -d_filt, mp) * gain
    if not (g_lo > 0.0):
        return max(0.0, min(d, d_filt))
    d_lo = 0.0
    side = 0
    tol = _JERK_TOL * (1.0 + d)
    for _ in range(_JERK_ITER):
        if d_hi - d_lo <= tol:
            break
        x = d_lo - g_lo * (d_hi - d_lo) / (g_hi - g_lo)
        gx = k * jerk_max_core(vx, -(d_filt + x), mp) * gain - x
        if gx >= 0.0:
            d_lo, g_lo = x, gx
            if side == 1:
                g_hi *= 0.5
            side = 1
        else:
            d_hi, g_hi = x, gx
            if side == -1:
                g_lo *= 0.5
            side = -1
    return max(0.0, d_filt + d_lo)


@numba.njit(cache=True)
def apply_limiter_core(d_req: float, vx: float, d_filt: float, mp: np.ndarray, kind: int, margin: float,
                       jerk_margin: float, gain: float, v_off: float) -> float:
    """Dispatch on the limiter kind (0 decel, 1 jerk)."""
    if kind == _KIND_DECEL:
        return limit_decel_core(d_req, vx, mp, margin)
    return limit_jerk_core(d_req, vx, d_filt, mp, margin, jerk_margin, gain, v_off)


@numba.njit(cache=True)
def stop_weight_core(vx: float, v_lo: float, v_hi: float) -> float:
    """Share of the quasi-static torque: 0 above ``v_hi``, 1 below ``v_lo``, C2 smoothstep between."""
    s = (v_hi - vx) / (v_hi - v_lo)
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


@numba.njit(cache=True)
def quasi_static_torque_core(d: float, mp: np.ndarray) -> float:
    """``(m re + J/re) d`` (N m): the inverse's torque for constant deceleration and slip velocity."""
    re = mp[ModelIndex.RADIUS]
    return (mp[ModelIndex.MASS] * re + mp[ModelIndex.INERTIA] / re) * d


@numba.njit(cache=True)
def final_phase_torque_core(mb_inv: float, d: float, vx: float, mp: np.ndarray, v_lo: float,
                            v_hi: float) -> float:
    """Blend ``(1 - w) Mb_inv + w Mb_qs(d)``, ``w = stop_weight(vx)``; NaN ``Mb_inv`` counts as ``w = 1``."""
    w = stop_weight_core(vx, v_lo, v_hi)
    mq = quasi_static_torque_core(d, mp)
    if w >= 1.0 or not math.isfinite(mb_inv):
        return mq
    return (1.0 - w) * mb_inv + w * mq


@numba.njit(cache=True)
def constrain_torque_core(mb: float, mb_prev: float, dt: float, torque_max: float,
                          rate_max: float) -> tuple[float, int]:
    """Clip to ``[0, torque_max]`` and to ``|dMb| <= rate_max dt``; returns ``(Mb, TorqueFlag bits)``."""
    flags = 0
    if not math.isfinite(mb):
        mb = mb_prev
        flags |= 8
    if mb < 0.0:
        mb = 0.0
        flags |= 1
    if mb > torque_max:
        mb = torque_max
        flags |= 2
    step = rate_max * dt
    if mb > mb_prev + step:
        mb = mb_prev + step
        flags |= 4
    elif mb < mb_prev - step:
        mb = mb_prev - step
        flags |= 4
    return mb, flags


# -- public API -------------------------------------------------------------------------------


@numba.njit(cache=True)
def _limit_many(kind, d_req, vx, d_filt, mp, margin, jerk_margin, gain, v_off, out):  # type: ignore[no-untyped-def]
    for i in range(d_req.size):
        out[i] = apply_limiter_core(d_req[i], vx[i], d_filt[i], mp, kind, margin, jerk_margin, gain, v_off)


def _arrays(*xs: ArrayLike) -> tuple[tuple[int, ...], list[np.ndarray]]:
    try:
        b = np.broadcast_arrays(*[np.asarray(x, dtype=float) for x in xs])
    except ValueError as exc:
        raise ParameterError(f"limiter: input shapes do not broadcast: {exc}") from None
    return b[0].shape, [np.ascontiguousarray(x).ravel() for x in b]


def _out(x: np.ndarray, shape: tuple[int, ...]) -> Any:
    y = x.reshape(shape)
    return y[()] if shape == () else y


def limit_request(d_req: ArrayLike, vx_meas: ArrayLike, model: ControllerModelParams,
                  params: LimiterParams) -> Any:
    """Static cut ``min(d_req, (1 - margin) max_decel(vx_meas))``, and ``>= 0`` (m/s^2)."""
    shape, (d, v) = _arrays(d_req, vx_meas)
    out = np.empty(d.size)
    _limit_many(_KIND_DECEL, d, v, np.zeros_like(d), model.packed(), params.margin, 0.0, 0.0, 0.0, out)
    return _out(out, shape)


def limit_request_jerk_aware(d_req: ArrayLike, vx_meas: ArrayLike, d_filt: ArrayLike,
                             model: ControllerModelParams, params: LimiterParams,
                             filter_params: ShapingFilterParams) -> Any:
    """Jerk-aware cut (see :func:`limit_jerk_core`) given the current filtered deceleration ``d_filt``."""
    shape, (d, v, df) = _arrays(d_req, vx_meas, d_filt)
    gain = 1.0 / (peak_impulse_factor(filter_params.order) * filter_params.omega)
    out = np.empty(d.size)
    _limit_many(_KIND_JERK, d, v, df, model.packed(), params.margin, params.jerk_margin, gain,
                params.v_jerk_off, out)
    return _out(out, shape)


def stop_weight(vx: ArrayLike, stop: StopParams) -> Any:
    """Weight of the quasi-static torque in the final phase (-), vectorised."""
    shape, (v,) = _arrays(vx)
    out = np.array([stop_weight_core(x, stop.v_lo, stop.v_hi) for x in v])
    return _out(out, shape)


def quasi_static_torque(decel: ArrayLike, model: ControllerModelParams) -> Any:
    """``(m re + J/re) d`` (N m) for deceleration ``d`` (m/s^2)."""
    e = model.effective()
    return (e.mass * e.radius + e.inertia / e.radius) * np.asarray(decel, dtype=float)


def final_phase_torque(mb_inverse: ArrayLike, decel: ArrayLike, vx: ArrayLike, model: ControllerModelParams,
                       stop: StopParams) -> Any:
    """Torque of the final phase: the inverse's torque blended into the quasi-static one (N m)."""
    shape, (mb, d, v) = _arrays(mb_inverse, decel, vx)
    mp = model.packed()
    out = np.array([final_phase_torque_core(mb[i], d[i], v[i], mp, stop.v_lo, stop.v_hi)
                    for i in range(mb.size)])
    return _out(out, shape)


def constrain_torque(mb: ArrayLike, dt: float, torque_max: float, rate_max: float,
                     mb0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Apply the torque constraints to a sequence sampled at ``dt``; returns ``(Mb, flags)``.

    ``flags[k]`` are :class:`TorqueFlag` bits: what the feed-forward asked for that the
    actuator does not have.
    """
    for name, v in (("dt", dt), ("torque_max", torque_max), ("rate_max", rate_max)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ParameterError(f"constrain_torque: {name} = {v!r} is outside the allowed range (0, inf)")
    x = np.asarray(mb, dtype=float).ravel()
    out = np.empty_like(x)
    flags = np.zeros(x.size, dtype=np.int64)
    prev = float(mb0)
    for i in range(x.size):
        prev, flags[i] = constrain_torque_core(x[i], prev, dt, torque_max, rate_max)
        out[i] = prev
    return out, flags
