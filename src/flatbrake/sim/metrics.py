"""Metrics of a braking run (``docs/metrics.md``): pure functions of a :class:`SimulationResult`.

A result is read through its named series only: ``t``; ``vehicle['x' | 'vx' | 'decel' |
'decel_request']``; ``wheels['omega' | 'wheel_speed' | 'slip' | 'brake_torque']`` (each
``(n, n_wheels)``; ``wheels['locked']`` is used when present); ``meta['v0' | 'stop_time' |
'stop_reason']`` and ``stopped``. Definitions, windows and thresholds are in
``docs/metrics.md``. Metrics that do not apply to a run (no stop, speed window never passed)
are ``None``. Inputs that need more than the result (the physical limit's tyre and road, the
peak slip along the road, k_M of the R13-H sweep) are explicit arguments: the summary of a
scenario's run that gathers them is :func:`flatbrake.experiments.summary.summary`.

Physical limit (:func:`ideal_stopping_distance`):

.. math:: d_{ideal} = \\int_0^{v_0} \\frac{v}{a_{max}(v)}\\,dv,\\qquad
          a_{max}(v) = \\frac{\\sum_w (\\mu_{peak}(v, F_{n,w}) + f_r) F_{n,w} + c v^2}{m}

with :math:`\\mu_{peak}(v) = \\max_k F_{ss}(k, v)/F_n` the peak of the tyre's steady-state
characteristic on the surface under the car; with mu-jumps the integral is taken along the
road, each segment on its own surface.
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import math
from collections.abc import Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from flatbrake.constants import KMH
from flatbrake.tyre.lugre import LuGreParams
from flatbrake.vehicle.params import RoadParams

if TYPE_CHECKING:
    from flatbrake.vehicle.plant import BrakingBody

__all__ = [
    "LOCK_SPEED",
    "WINDOW_SPEED",
    "axle_ideal_stopping_distance",
    "axle_max_decel",
    "braking_start",
    "braking_window",
    "crossing_time",
    "decel_tracking_error",
    "first_lock_times",
    "friction_use",
    "ideal_stopping_distance",
    "initial_speed",
    "jerk_rms",
    "lift_times",
    "mean_brake_torque",
    "mfdd",
    "numpy_peaks",
    "peak_mu",
    "rear_lock_first",
    "slip_statistics",
    "stopping_distance",
    "stopping_time",
    "time_above_peak_slip",
    "torque_modulation",
    "torque_smoothness",
    "wheel_lock_time",
    "wheel_lock_times",
]

#: Lower speed of the evaluation window for tracking error, slip and lock metrics (m/s):
#: 15 km/h, where UN R13-H stops caring about wheel lock (Annex 6).
WINDOW_SPEED: float = 15.0 * KMH
#: A wheel counts as locked when its circumferential speed re*Omega is below this (m/s).
LOCK_SPEED: float = 0.1


# -- helpers ---------------------------------------------------------------------------
def _vx(result: Any) -> np.ndarray:
    return np.asarray(result.vehicle["vx"], dtype=float)


def _wheel(result: Any, key: str) -> np.ndarray:
    a = np.asarray(result.wheels[key], dtype=float)
    return a.reshape(len(result.t), -1)


def initial_speed(result: Any) -> float:
    """Speed (m/s) at the start of the run: ``meta['v0']``, else the first recorded ``vx``."""
    v0 = result.meta.get("v0") if hasattr(result, "meta") else None
    return float(v0) if v0 is not None and math.isfinite(float(v0)) else float(_vx(result)[0])


def crossing_time(t: np.ndarray, v: np.ndarray, level: float) -> float | None:
    """First time ``v`` falls to ``level`` (linear interpolation); None if it never does.

    Parameters
    ----------
    t, v : ndarray
        Time (s) and a decreasing-on-average signal (e.g. speed, m/s).
    level : float
        Threshold in the units of ``v``.
    """
    v = np.asarray(v, dtype=float)
    t = np.asarray(t, dtype=float)
    if v.size == 0:
        return None
    if v[0] <= level:
        return float(t[0])
    below = np.flatnonzero(v <= level)
    if below.size == 0:
        return None
    i = int(below[0])
    v_hi, v_lo = v[i - 1], v[i]
    frac = (v_hi - level) / (v_hi - v_lo)
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _interp(t: np.ndarray, y: np.ndarray, at: float) -> float:
    return float(np.interp(at, t, y))


def braking_start(result: Any) -> float:
    """Pedal application (s): first sample with ``decel_request > 0`` (``t[0]`` if none)."""
    req = np.asarray(result.vehicle["decel_request"], dtype=float)
    on = np.flatnonzero(req > 0.0)
    return float(result.t[on[0]]) if on.size else float(result.t[0])


def _stop_time(result: Any) -> float | None:
    if not bool(getattr(result, "stopped", False)):
        return None
    st = result.meta.get("stop_time")
    if st is not None and math.isfinite(float(st)):
        return float(st)
    return float(result.t[-1])


def braking_window(result: Any, min_speed: float = WINDOW_SPEED) -> np.ndarray:
    """Boolean mask of samples after the pedal application with ``vx > min_speed``."""
    t = np.asarray(result.t, dtype=float)
    return (t >= braking_start(result)) & (_vx(result) > min_speed)


def _durations(t: np.ndarray) -> np.ndarray:
    """Length of the interval that starts at each sample (0 for the last one)."""
    return np.append(np.diff(t), 0.0)


# -- stop ------------------------------------------------------------------------------
def stopping_time(result: Any) -> float | None:
    """Time (s) from the pedal application to standstill; None if the car did not stop."""
    st = _stop_time(result)
    return None if st is None else st - braking_start(result)


def stopping_distance(result: Any) -> float | None:
    """Distance (m) from the pedal application to standstill; None if the car did not stop."""
    st = _stop_time(result)
    if st is None:
        return None
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.vehicle["x"], dtype=float)
    return _interp(t, x, st) - _interp(t, x, braking_start(result))


def mfdd(result: Any) -> float | None:
    r"""Mean fully developed deceleration (m/s^2) between 0.8 v0 and 0.1 v0.

    .. math:: d_m = \frac{v_b^2 - v_e^2}{2 (s_e - s_b)}

    the SI form of UN R13-H's :math:`(v_b^2 - v_e^2)/(25.92 (s_e - s_b))` (km/h, m):
    :math:`v_b = 0.8 v_0`, :math:`v_e = 0.1 v_0`, :math:`s_b, s_e` the distances at
    which they are reached. None if the run does not reach ``0.1 v0``.
    """
    v0 = initial_speed(result)
    t = np.asarray(result.t, dtype=float)
    x = np.asarray(result.vehicle["x"], dtype=float)
    vx = _vx(result)
    vb, ve = 0.8 * v0, 0.1 * v0
    tb, te = crossing_time(t, vx, vb), crossing_time(t, vx, ve)
    if tb is None or te is None:
        return None
    ds = _interp(t, x, te) - _interp(t, x, tb)
    return (vb * vb - ve * ve) / (2.0 * ds) if ds > 0.0 else None


# -- tracking, slip, lock, torque ------------------------------------------------------
def decel_tracking_error(result: Any, min_speed: float = WINDOW_SPEED) -> tuple[float | None, float | None]:
    """RMS and max |error| (m/s^2) of the deceleration against the pedal request.

    Error ``e = decel - decel_request`` over the braking window (after the pedal
    application, ``vx > min_speed``), time-weighted. ``(None, None)`` for an empty window.
    """
    mask = braking_window(result, min_speed)
    if not mask.any():
        return None, None
    t = np.asarray(result.t, dtype=float)
    e = np.asarray(result.vehicle["decel"], dtype=float) - np.asarray(result.vehicle["decel_request"], float)
    w = _durations(t) * mask
    if np.sum(w) > 0:
        rms = math.sqrt(float(np.sum(w * e * e) / np.sum(w)))
    else:
        rms = float(np.sqrt(np.mean(e[mask] ** 2)))
    return rms, float(np.max(np.abs(e[mask])))


def slip_statistics(result: Any, min_speed: float = WINDOW_SPEED) -> tuple[float | None, float | None]:
    """Max and time-weighted RMS practical slip over the braking window (all wheels)."""
    mask = braking_window(result, min_speed)
    if not mask.any():
        return None, None
    slip = _wheel(result, "slip")
    w = (_durations(np.asarray(result.t, dtype=float)) * mask)[:, None] * np.ones_like(slip)
    rms = math.sqrt(float(np.sum(w * slip**2) / np.sum(w))) if np.sum(w) > 0 else None
    return float(np.max(slip[mask])), rms


def _locked(result: Any) -> np.ndarray:
    if "locked" in result.wheels:
        return _wheel(result, "locked") > 0.5
    return np.abs(_wheel(result, "wheel_speed")) < LOCK_SPEED


def wheel_lock_time(result: Any, min_speed: float = WINDOW_SPEED) -> float:
    """Time (s) a wheel is locked while ``vx > min_speed``; the worst wheel.

    Locked: the simulator's ``locked`` flag, or ``re*Omega < LOCK_SPEED``.
    """
    t = np.asarray(result.t, dtype=float)
    mask = (_vx(result) > min_speed)[:, None] & _locked(result)
    return float(np.max(np.sum(_durations(t)[:, None] * mask, axis=0)))


def time_above_peak_slip(result: Any, peak: np.ndarray, min_speed: float = WINDOW_SPEED) -> float:
    """Time (s) the slip exceeds the peak slip ``peak`` (same shape as the slip), worst wheel."""
    t = np.asarray(result.t, dtype=float)
    slip = _wheel(result, "slip")
    mask = braking_window(result, min_speed)[:, None] & (slip > np.asarray(peak).reshape(slip.shape))
    return float(np.max(np.sum(_durations(t)[:, None] * mask, axis=0)))


def mean_brake_torque(result: Any) -> float | None:
    """Time mean of the brake torque from pedal application to the stop (or the end), N m.

    Averaged over the wheels (trapezoidal in time); the level of the torque signal whose
    change the thesis's sensitivity study reports (§7.3.1). None for a run without samples
    after the pedal application.
    """
    t = np.asarray(result.t, dtype=float)
    t0 = braking_start(result)
    st = _stop_time(result)
    t1 = st if st is not None else float(t[-1])
    sel = (t >= t0) & (t <= t1)
    ts = t[sel]
    if ts.size < 2 or t1 <= t0:
        return None
    mb = np.mean(_wheel(result, "brake_torque")[sel], axis=1)
    return float(np.sum(0.5 * (mb[1:] + mb[:-1]) * np.diff(ts)) / (ts[-1] - ts[0]))


def torque_smoothness(result: Any) -> tuple[float, float, int]:
    """Torque smoothness over braking (pedal application to stop or end).

    Returns
    -------
    tv_per_s : float
        Total variation :math:`\\sum |\\Delta M_b|` divided by the braking duration (N m/s);
        the worst wheel.
    max_rate : float
        Largest :math:`|\\Delta M_b/\\Delta t|` between recorded samples (N m/s).
    sign_changes : int
        Number of sign changes of :math:`\\Delta M_b`, ignoring steps below
        ``1e-6 max|Mb|`` (numerical plateaus); the worst wheel.
    """
    t = np.asarray(result.t, dtype=float)
    t0 = braking_start(result)
    st = _stop_time(result)
    t1 = st if st is not None else float(t[-1])
    sel = (t >= t0) & (t <= t1)
    mb = _wheel(result, "brake_torque")[sel]
    ts = t[sel]
    if ts.size < 2 or t1 <= t0:
        return 0.0, 0.0, 0
    dmb = np.diff(mb, axis=0)
    dt = np.diff(ts)
    keep = dt > 0.0
    rate = np.abs(dmb[keep]) / dt[keep, None]
    tv = float(np.max(np.sum(np.abs(dmb), axis=0))) / (t1 - t0)
    tol = 1e-6 * max(float(np.max(np.abs(mb))), 1e-12)
    changes = 0
    for w in range(mb.shape[1]):
        d = dmb[:, w]
        s = np.sign(d[np.abs(d) > tol])
        changes = max(changes, int(np.count_nonzero(s[1:] != s[:-1])))
    return tv, float(np.max(rate)) if rate.size else 0.0, changes


def _braking_torque(result: Any) -> tuple[np.ndarray, float]:
    """Brake torque from pedal application to the stop (or the end), ``(n, n_wheels)``, and the duration."""
    t = np.asarray(result.t, dtype=float)
    t0 = braking_start(result)
    st = _stop_time(result)
    t1 = st if st is not None else float(t[-1])
    sel = (t >= t0) & (t <= t1)
    return _wheel(result, "brake_torque")[sel], t1 - t0


def torque_modulation(result: Any) -> float:
    r"""The brake torque's variation beyond one apply and one release, per second of braking (N m/s).

    .. math:: \frac{TV(M_b) - (2\max M_b - M_{b,0} - M_{b,end})}{t_s - t_b}

    over pedal application ``t_b`` to the stop ``t_s`` (or the end); the worst wheel. A torque
    that rises once and falls once has ``TV = 2 max - M_0 - M_end``, so 0; every further
    release and re-apply adds twice its depth. ``docs/metrics.md``.
    """
    mb, duration = _braking_torque(result)
    if mb.shape[0] < 2 or duration <= 0.0:
        return 0.0
    tv = np.sum(np.abs(np.diff(mb, axis=0)), axis=0)
    once = 2.0 * np.max(mb, axis=0) - mb[0] - mb[-1]
    return float(np.max(tv - once)) / duration


def jerk_rms(result: Any, min_speed: float = WINDOW_SPEED) -> float | None:
    r"""RMS of the vehicle jerk :math:`d(\text{decel})/dt` over the braking window (m/s^3).

    From the recorded deceleration by differences between samples, time-weighted, over the
    intervals that start in the braking window (``t >= t_b``, ``vx > min_speed``; the stop's
    release of the deceleration at standstill is outside it). None if the window has fewer
    than two samples.
    """
    t = np.asarray(result.t, dtype=float)
    decel = np.asarray(result.vehicle["decel"], dtype=float)
    win = braking_window(result, min_speed)
    if t.size < 2:
        return None
    dt = np.diff(t)
    ok = win[:-1] & win[1:] & (dt > 0.0)
    if not ok.any():
        return None
    jerk = np.diff(decel)[ok] / dt[ok]
    return float(np.sqrt(np.sum(jerk ** 2 * dt[ok]) / np.sum(dt[ok])))


# -- physical limit --------------------------------------------------------------------
def peak_mu(lugre: LuGreParams, vx: np.ndarray | float, fn: float, *, ideal: bool = False) -> tuple[Any, Any]:
    """Peak of the steady characteristic over practical slip at each speed.

    :meth:`~flatbrake.vehicle.tyre_spec.TyreSpec.steady_peak` (the one peak finder,
    :func:`flatbrake.tyre.peak.steady_peak`) of the surface's tyre kind.

    Parameters
    ----------
    lugre : LuGreParams or a steady-curve surface
        Tyre parameters on the surface (``MuSlipTable``, Burckhardt or Magic Formula
        surfaces are speed independent).
    vx : float or ndarray
        Speeds (m/s), > 0.
    fn : float
        Normal load (N); matters for the constant-stiffness variant.
    ideal : bool
        The controller's model ``Fb = Fn s0 z`` (no viscous term sigma2).

    Returns
    -------
    mu_peak, slip_peak : float or ndarray
        Peak force per unit load (-) and the practical slip where it occurs (-).
    """
    from flatbrake.vehicle.tyre_spec import surface_tyre_kind

    peak = _tyre_spec(surface_tyre_kind(lugre, ideal=ideal)).steady_peak(lugre, fn, vx,
                                                                         compiled=not _NUMPY_PEAKS.get())
    if np.ndim(vx) == 0:
        return float(peak.mu[0]), float(peak.slip[0])
    return peak.mu, peak.slip


#: Set by :func:`numpy_peaks`: the peaks of the numpy peak finder instead of the compiled one.
_NUMPY_PEAKS: contextvars.ContextVar[bool] = contextvars.ContextVar("numpy_peaks", default=False)


@contextlib.contextmanager
def numpy_peaks() -> Iterator[None]:
    """Inside, :func:`peak_mu` and the physical limit take the LuGre peak from numpy's peak finder.

    :func:`flatbrake.tyre.peak.steady_peak` over the full grid, as before the compiled peak
    (``docs/metrics.md``, "Cost of the metrics"), which agrees with it to round-off only. For
    numbers that become part of a scenario and must keep their last bit: the mu-jump
    position of a Monte-Carlo case (a fraction of ``d_ideal``; the closed loop, with its
    noise and lock logic, is sensitive to that bit).
    """
    token = _NUMPY_PEAKS.set(True)
    try:
        yield
    finally:
        _NUMPY_PEAKS.reset(token)


@functools.lru_cache(maxsize=16)
def _tyre_spec(kind: str) -> Any:
    """The (frozen) :class:`~flatbrake.vehicle.tyre_spec.TyreSpec` of a kind, built and validated once."""
    from flatbrake.vehicle.tyre_spec import TyreSpec

    return TyreSpec(kind=kind)


def _max_decel(v: np.ndarray, lugre: LuGreParams, plant: BrakingBody,
               ideal: bool) -> tuple[np.ndarray, np.ndarray]:
    """Largest deceleration: every wheel at its peak friction at its own load, plus resistance.

    Returns the deceleration (m/s^2) per speed and the peak slip per speed and wheel,
    ``(n, n_wheels)`` (where the maximum may switch branch, :class:`SpeedIntegral`).
    """
    force: Any = 0.0
    slips = []
    for w, fn in enumerate(float(f) for f in np.atleast_1d(plant.normal_load)):
        mu, slip = peak_mu(lugre, np.maximum(v, 1e-6), fn, ideal=ideal)
        wheel = mu * fn + plant.rolling_resistance * fn
        force = wheel if w == 0 else force + wheel
        slips.append(np.atleast_1d(slip))
    return (force + plant.aero_drag * v * v) / plant.mass, np.stack(slips, axis=1)


#: Gauss-Legendre nodes per panel of the speed integral of the physical limit.
LIMIT_NODES: int = 8
#: Panel edges of ``D(v) = ∫_0^v u/a_max(u) du`` as fractions of the top speed: graded towards
#: standstill, where the peak friction changes like a power below 1 of the speed (the
#: Stribeck law's ``|v/v_s|^alpha``), so that each panel holds a smooth integrand.
LIMIT_PANELS: tuple[float, ...] = (0.0, 2.0**-10, 2.0**-8, 2.0**-6, 2.0**-4, 2.0**-2, 2.0**-1, 1.0)
#: A change of the peak slip between neighbouring nodes above this (-), or the peak reaching
#: or leaving the locked wheel (slip 1), marks a switch of the maximum to another branch
#: (a kink of ``mu_peak(v)``); the switch speed is located and made a panel edge.
SWITCH_SLIP_JUMP: float = 0.1
#: The search for a switch: rounds, and speeds per round (each round narrows it 9-fold).
SWITCH_ROUNDS: int = 6
SWITCH_POINTS: int = 8
_GL_X, _GL_W = np.polynomial.legendre.leggauss(LIMIT_NODES)


def _gauss(lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of the Gauss-Legendre rule on each ``[lo_j, hi_j]``, shapes ``(n, LIMIT_NODES)``."""
    half = 0.5 * (hi - lo)[:, None]
    return 0.5 * (lo + hi)[:, None] + half * _GL_X, half * _GL_W


def _branch(slip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The peak slip and whether it is the locked wheel (slip 1): what tells two branches apart."""
    return slip, slip >= 1.0 - 1e-9


def _grid_branch(surfaces: Sequence[Any], loads: Sequence[float], ideal: bool) -> Any:
    """``branch(v)`` of :class:`SpeedIntegral`: per column (a surface at a load) the slip of the grid maximum.

    The first step of :func:`flatbrake.tyre.peak.steady_peak` alone (no refinement).
    """
    from flatbrake.tyre.peak import PEAK_SLIP_GRID
    from flatbrake.vehicle.tyre_spec import surface_tyre_kind

    def branch(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        v = np.maximum(np.asarray(v, dtype=float), 1e-6)
        compiled = not _NUMPY_PEAKS.get()
        cols = [_tyre_spec(surface_tyre_kind(surface, ideal=ideal)).grid_argmax(surface, fn, v,
                                                                              compiled=compiled)
                for surface, fn in zip(surfaces, loads, strict=True)]
        i = np.stack(cols, axis=1)
        return PEAK_SLIP_GRID[i], i == PEAK_SLIP_GRID.size - 1

    return branch


class SpeedIntegral:
    r"""``D(v) = ∫_0^v u / a(u) du`` on ``0 <= v <= top`` for a deceleration ``a(u) > 0`` (m).

    Composite Gauss-Legendre (:data:`LIMIT_NODES` per panel) on the panels
    :data:`LIMIT_PANELS` of ``top``; where the peak slip that comes with ``a`` jumps between
    neighbouring nodes (two maxima swap, or the peak reaches the locked wheel) the switch
    speed is located by bisection and becomes a panel edge, so that no panel holds a kink.
    ``docs/metrics.md`` ("Physical limit") gives the error against an adaptive reference.

    Parameters
    ----------
    decel : callable
        ``decel(v) -> (a, slips)``: the deceleration (m/s^2) at the speeds ``v`` (1-D) and the
        peak slip per speed and wheel (or axle), shape ``(len(v), k)``.
    top : float
        Highest speed (m/s) at which ``D`` is asked for.
    branch : callable, optional
        ``branch(v) -> (slip, at_lock)``: the grid maximum's slip and whether it is the locked
        wheel, shapes ``(len(v), k)`` -- a cheap locator of a switch (:func:`_grid_branch`);
        None: no switch is searched.
    """

    def __init__(self, decel: Any, top: float, branch: Any = None) -> None:
        self.decel = decel
        self.branch = branch
        edges = float(top) * np.asarray(LIMIT_PANELS)
        x, w = _gauss(edges[:-1], edges[1:])
        a, slips = decel(x.ravel())
        parts = list(np.sum(w * x / np.asarray(a).reshape(x.shape), axis=1))
        out_edges, out_parts = [edges[0]], []
        for j, s in enumerate(self._switches(x.ravel(), np.asarray(slips), edges)):
            if s.size == 0:
                out_parts.append(parts[j])
            else:
                sub = np.concatenate(([edges[j]], s, [edges[j + 1]]))
                xs, ws = _gauss(sub[:-1], sub[1:])
                out_parts.extend(np.sum(ws * xs / decel(xs.ravel())[0].reshape(xs.shape), axis=1))
                out_edges.extend(s)
            out_edges.append(edges[j + 1])
        self.edges = np.asarray(out_edges)
        self.cumulative = np.concatenate(([0.0], np.cumsum(out_parts)))

    def _switches(self, x: np.ndarray, slips: np.ndarray, edges: np.ndarray) -> list[np.ndarray]:
        """Per panel of :data:`LIMIT_PANELS` the speeds inside it where the maximum switches branch.

        Between neighbouring nodes whose peaks lie on different branches (:func:`_branch`), the
        switch is searched with ``branch`` (the grid maximum of the characteristic) by
        :data:`SWITCH_ROUNDS` rounds of :data:`SWITCH_POINTS` speeds each.
        """
        s, end = _branch(slips)
        pair = np.any((np.abs(np.diff(s, axis=0)) > SWITCH_SLIP_JUMP) | (end[1:] != end[:-1]), axis=1)
        idx = np.flatnonzero(pair)
        found: list[list[float]] = [[] for _ in range(len(edges) - 1)]
        if idx.size and self.branch is not None:
            lo, hi = x[idx].copy(), x[idx + 1].copy()
            s_lo, s_hi, e_lo = s[idx][:, None, :], s[idx + 1][:, None, :], end[idx][:, None, :]
            by_end = e_lo != end[idx + 1][:, None, :]
            frac = np.arange(1, SWITCH_POINTS + 1) / (SWITCH_POINTS + 1)
            for _ in range(SWITCH_ROUNDS):
                pts = lo[:, None] + (hi - lo)[:, None] * frac                  # (n_switch, points)
                sm, em = self.branch(pts.ravel())
                sm, em = sm.reshape(*pts.shape, -1), em.reshape(*pts.shape, -1)
                left = np.all(np.where(by_end, em == e_lo, np.abs(sm - s_lo) <= np.abs(sm - s_hi)), axis=2)
                k = np.sum(np.cumprod(left, axis=1), axis=1)                   # points still left of it
                lo_new = np.where(k > 0, pts[np.arange(len(k)), np.maximum(k - 1, 0)], lo)
                hi = np.where(k < SWITCH_POINTS, pts[np.arange(len(k)), np.minimum(k, SWITCH_POINTS - 1)], hi)
                lo = lo_new
            for i, v in zip(idx, 0.5 * (lo + hi), strict=True):
                j = int(i // LIMIT_NODES)
                found[j + 1 if v >= edges[j + 1] else j].append(float(v))
        return [np.unique(np.asarray(f, dtype=float)) for f in found]

    def _partial(self, j: int, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``D(v)`` and the integrand ``v/a(v)`` for speeds ``v`` inside panel ``j``."""
        lo = np.full(v.shape, self.edges[j])
        x, w = _gauss(lo, v)
        a, _ = self.decel(np.concatenate((x.ravel(), v)))
        a = np.asarray(a)
        f = x / a[: x.size].reshape(x.shape)
        return self.cumulative[j] + np.sum(w * f, axis=1), v / a[x.size:]

    def __call__(self, v: float) -> float:
        """``D(v)`` (m), ``0 <= v <= top``."""
        j = int(np.searchsorted(self.edges, v, side="right")) - 1
        if j >= len(self.edges) - 1 or v == self.edges[j]:
            return float(self.cumulative[min(j, len(self.edges) - 1)])
        return float(self._partial(j, np.array([float(v)]))[0][0])

    def inverse(self, d: float) -> float:
        """The speed ``v`` with ``D(v) = d`` (m/s), ``0 <= d <= D(top)``: safeguarded Newton in its panel."""
        j = int(np.clip(np.searchsorted(self.cumulative, d, side="right") - 1, 0, len(self.edges) - 2))
        lo, hi = float(self.edges[j]), float(self.edges[j + 1])
        d_lo, d_hi = float(self.cumulative[j]), float(self.cumulative[j + 1])
        v = lo + (hi - lo) * (d - d_lo) / (d_hi - d_lo) if d_hi > d_lo else lo
        tol = 1e-14 * max(d_hi, 1e-300)
        for _ in range(60):
            dv, f = self._partial(j, np.array([v]))
            g = float(dv[0]) - d
            if abs(g) <= tol:
                break
            lo, hi = (v, hi) if g < 0.0 else (lo, v)
            step = v - g / float(f[0]) if f[0] > 0.0 else math.nan
            v = step if lo < step < hi else 0.5 * (lo + hi)
            if hi - lo <= 1e-15 * max(hi, 1e-300):
                break
        return v


def _stop_along(v0: float, x_start: float, bounds: Sequence[float], key_at: Any, integral_of: Any) -> float:
    """Distance (m) from ``x_start`` at ``v0`` to standstill along stretches with their own ``D``.

    The stretches end at ``bounds`` (positions along the road, m); ``key_at(x)`` names the
    stretch that starts at ``x`` and ``integral_of(key)`` its :class:`SpeedIntegral`. A stretch
    of length ``L`` entered at ``v_in`` is left at ``D^{-1}(D(v_in) - L)``, or the car stops in
    it after ``D(v_in)``.
    """
    x, speed = x_start, v0
    for end in [*sorted({b for b in bounds if b > x_start}), math.inf]:
        d_tab = integral_of(key_at(x))
        d_in = d_tab(speed)
        if d_in <= end - x:
            return x - x_start + d_in
        speed = d_tab.inverse(d_in - (end - x))
        x = end
    raise AssertionError("unreachable: the last stretch is unbounded")


def ideal_stopping_distance(
    v0: float, plant: BrakingBody, road: RoadParams, surfaces: Mapping[str, LuGreParams],
    *, ideal_tyre: bool = False, x_start: float = 0.0,
) -> float:
    r"""Physical limit of the stopping distance (m) at peak friction all the way.

    Per surface :math:`s` the integral :math:`D_s(v) = \int_0^v u/a_{max,s}(u)\,du`
    (:class:`SpeedIntegral`); a segment of length :math:`L` entered at :math:`v_{in}` is left
    at :math:`v_{out} = D_s^{-1}(D_s(v_{in}) - L)`, or the car stops in it after
    :math:`D_s(v_{in})`.

    Parameters
    ----------
    v0 : float
        Speed at the pedal application (m/s).
    plant : BrakingBody
        What the limit needs of the plant: ``mass`` (kg), ``normal_load`` (N, per wheel or
        one number), ``rolling_resistance``, ``aero_drag`` -- a
        :class:`~flatbrake.vehicle.plant.Plant`, the scenario's plant section or
        :class:`~flatbrake.vehicle.params.QuarterCarParams`.
    road : RoadParams
        Surface segments along the travelled distance.
    surfaces : Mapping
        Surface name -> LuGre parameters (or a steady curve: table, Burckhardt, Magic Formula).
    ideal_tyre : bool
        Use the force-from-deformation-only model (``lugre-ideal``).
    x_start : float
        Position (m) of the pedal application.
    """
    starts = [s.start for s in road.segments]
    names = [s.surface for s in road.segments]
    tables: dict[str, SpeedIntegral] = {}

    def integral_of(name: str) -> SpeedIntegral:
        if name not in tables:
            surface = surfaces[name]
            loads = [float(f) for f in np.atleast_1d(plant.normal_load)]
            tables[name] = SpeedIntegral(lambda v: _max_decel(v, surface, plant, ideal_tyre), v0,
                                         _grid_branch([surface] * len(loads), loads, ideal_tyre))
        return tables[name]

    return _stop_along(v0, x_start, starts, lambda x: names[_segment_at(starts, x)], integral_of)


def _segment_at(starts: Sequence[float], x: float) -> int:
    """Index of the road segment under position ``x`` (the first one before the road starts)."""
    return max(int(np.searchsorted(starts, x, side="right")) - 1, 0)


# -- two-axle vehicle (docs/half-car.md §5) ---------------------------------------------------
def wheel_lock_times(result: Any, min_speed: float = WINDOW_SPEED) -> np.ndarray:
    """Time (s) each wheel is locked while ``vx > min_speed``, shape ``(n_wheels,)``."""
    t = np.asarray(result.t, dtype=float)
    mask = (_vx(result) > min_speed)[:, None] & _locked(result)
    return np.sum(_durations(t)[:, None] * mask, axis=0)


def first_lock_times(result: Any, min_speed: float = WINDOW_SPEED) -> list[float | None]:
    """Per wheel the first time (s) it is locked while ``vx > min_speed``; None if never."""
    t = np.asarray(result.t, dtype=float)
    mask = (_vx(result) > min_speed)[:, None] & _locked(result)
    return [float(t[np.argmax(mask[:, w])]) if mask[:, w].any() else None for w in range(mask.shape[1])]


def rear_lock_first(result: Any, min_speed: float = WINDOW_SPEED) -> bool:
    """Whether the rear wheel (wheel 1) locks above ``min_speed`` before the front (wheel 0) does.

    True also when the rear locks and the front never does: the rear axle loses its side
    force first, the unstable case on a real car. False for a one-wheel result.
    """
    first = first_lock_times(result, min_speed)
    if len(first) < 2 or first[1] is None:
        return False
    return first[0] is None or first[1] < first[0]


def friction_use(result: Any, min_speed: float = WINDOW_SPEED) -> tuple[np.ndarray, np.ndarray]:
    """Per wheel the time-weighted mean and the max of ``Fb/Fn`` over the braking window.

    Samples with no load (a lifted wheel) are left out. Shapes ``(n_wheels,)``; NaN for an
    empty window.
    """
    t = np.asarray(result.t, dtype=float)
    fb, fn = _wheel(result, "brake_force"), _wheel(result, "fn")
    use = np.divide(fb, fn, out=np.zeros_like(fb), where=fn > 0.0)
    mask = braking_window(result, min_speed)[:, None] & (fn > 0.0)
    w = _durations(t)[:, None] * mask
    total = np.sum(w, axis=0)
    mean = np.divide(np.sum(w * use, axis=0), total, out=np.full(total.shape, np.nan), where=total > 0.0)
    peak = np.array([float(np.max(use[mask[:, i], i])) if mask[:, i].any() else math.nan
                     for i in range(use.shape[1])])
    return mean, peak


def lift_times(result: Any) -> np.ndarray:
    """Time (s) each wheel carries no load (a lifted axle of the half car), shape ``(n_wheels,)``."""
    t = np.asarray(result.t, dtype=float)
    return np.sum(_durations(t)[:, None] * (_wheel(result, "fn") <= 0.0), axis=0)


def _peak_at_loads(surface: Any, v: np.ndarray, loads: np.ndarray, ideal: bool) -> np.ndarray:
    """Peak friction at each speed ``v`` and tyre load ``loads`` (same shapes).

    Evaluated at the smallest and largest load; if they agree (a load-independent law) that
    is the answer, else the peak is interpolated linearly in the load between 5 loads.
    """
    lo, hi = float(np.min(loads)), float(np.max(loads))
    mu_lo, _ = peak_mu(surface, v, lo, ideal=ideal)
    if hi <= lo:
        return np.asarray(mu_lo, dtype=float)
    mu_hi, _ = peak_mu(surface, v, hi, ideal=ideal)
    if np.array_equal(mu_lo, mu_hi):
        return np.asarray(mu_lo, dtype=float)
    levels = np.linspace(lo, hi, 5)
    table = np.array([mu_lo, *(peak_mu(surface, v, f, ideal=ideal)[0] for f in levels[1:-1]), mu_hi])
    pos = np.clip((loads - lo) / (hi - lo) * 4.0, 0.0, 4.0)
    k = np.minimum(pos.astype(int), 3)
    frac = pos - k
    cols = np.arange(v.size)
    return table[k, cols] * (1.0 - frac) + table[k + 1, cols] * frac


def axle_max_decel(v: np.ndarray, car: Any, surface_f: Any, surface_r: Any, *, ideal: bool = False,
                   n_iter: int = 30) -> np.ndarray:
    r"""Largest deceleration of a two-axle car with both axles at their peak (m/s^2), per speed.

    .. math:: m a = \mu_f(v, F_{n,f}) F_{n,f} + \mu_r(v, F_{n,r}) F_{n,r} + f_r m g + c v^2,
              \quad F_{n,f} = m g l_r/l + m a h/l,\ F_{n,r} = m g l_f/l - m a h/l

    (quasi-static loads, ``docs/half-car.md`` §5). For given peaks the equation is linear in
    :math:`a`; the peaks are re-evaluated at the loads of the new :math:`a` until the loads
    settle (at once for the load-proportional LuGre law, whose peak does not depend on the
    load; the constant-stiffness law's peak is interpolated between 5 loads,
    :func:`_peak_at_loads`). A rear load that would be negative is 0 (the rear axle lifts).

    Parameters
    ----------
    v : ndarray
        Speeds (m/s).
    car : HalfCarParams
        Mass, geometry, resistances.
    surface_f, surface_r : LuGreParams or a steady-curve surface
        The surfaces under the front and the rear axle.
    """
    v = np.maximum(np.asarray(v, dtype=float), 1e-6)
    f0, r0 = car.static_axle_loads
    m, h, length = car.mass, car.cog_height, car.wheelbase
    res = car.rolling_resistance * (f0 + r0) + car.aero_drag * v * v
    load_f, load_r = np.full(v.shape, f0), np.full(v.shape, r0)
    a = np.zeros(v.shape)
    for _ in range(n_iter):
        mu_f = _peak_at_loads(surface_f, v, 0.5 * load_f, ideal)
        mu_r = _peak_at_loads(surface_r, v, 0.5 * np.maximum(load_r, 1e-6), ideal)
        a_new = (mu_f * f0 + mu_r * r0 + res) / (m * (1.0 - (mu_f - mu_r) * h / length))
        lifted = m * a_new * h / length > r0
        a_new = np.where(lifted, (mu_f * (f0 + r0) + res) / m, a_new)
        dfn = np.minimum(m * a_new * h / length, r0)
        new_f, new_r = f0 + dfn, r0 - dfn
        done = np.allclose(new_f, load_f, rtol=1e-9, atol=0.0) and np.allclose(a_new, a, rtol=1e-12, atol=0.0)
        load_f, load_r, a = new_f, new_r, a_new
        if done:
            break
    return a


def axle_ideal_stopping_distance(v0: float, car: Any, road: RoadParams, surfaces: Mapping[str, Any], *,
                                 ideal_tyre: bool = False, x_start: float = 0.0) -> float:
    r"""Physical limit of a two-axle car's stopping distance (m): :func:`axle_max_decel` all the way.

    The rear axle is ``l`` behind the front axle (whose travel is ``x``), so along the road
    the pair of surfaces under the axles changes at every segment start ``s`` (front) and at
    ``s + l`` (rear); each stretch uses the :class:`SpeedIntegral` of its pair, walked as in
    :func:`ideal_stopping_distance`. A switch of either axle's peak is searched at its static
    tyre load.
    """
    starts = [s.start for s in road.segments]
    names = [s.surface for s in road.segments]
    loads = [0.5 * float(f) for f in car.static_axle_loads]
    tables: dict[tuple[str, str], SpeedIntegral] = {}

    def integral_of(pair: tuple[str, str]) -> SpeedIntegral:
        if pair not in tables:
            front, rear = surfaces[pair[0]], surfaces[pair[1]]

            def decel(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                a = axle_max_decel(v, car, front, rear, ideal=ideal_tyre)
                slips = [np.atleast_1d(peak_mu(srf, np.maximum(v, 1e-6), fn, ideal=ideal_tyre)[1])
                         for srf, fn in ((front, loads[0]), (rear, loads[1]))]
                return a, np.stack(slips, axis=1)

            tables[pair] = SpeedIntegral(decel, v0, _grid_branch([front, rear], loads, ideal_tyre))
        return tables[pair]

    def pair_at(x: float) -> tuple[str, str]:
        return names[_segment_at(starts, x)], names[_segment_at(starts, x - car.wheelbase)]

    return _stop_along(v0, x_start, [*starts, *(s + car.wheelbase for s in starts)], pair_at, integral_of)
