r"""Trajectories of the flat output: shaping filters and polynomial planning (thesis §5.1).

Two ways to produce the flat flag ``(vx, a, j, u)`` the inverse needs:

* **Shaping filter** (§5.1.2, :mod:`flatbrake.control.shaping`): the pedal's deceleration
  request drives a chain of identical first-order lags and the planned speed integrates
  the filtered deceleration; :func:`shape_request` plans offline as the controller does
  (sample, limit, filter, integrate) and returns a :class:`FilteredTrajectory`.
* **Polynomial point-to-point** (§5.1.1): ``vx(t)`` a polynomial of degree
  ``q0 + q1 - 1`` meeting ``q0`` boundary values (v, a, j, u, ...) at ``t0`` and ``q1`` at
  ``t1``; rest-to-rest in (a, j, u) gives degree 7.

Both return trajectory objects with ``eval(timepts) -> FlatState``. Derivations:
``docs/trajectory.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.control.flatness import FlatState
from flatbrake.control.limiter import LimiterParams, apply_limiter_core
from flatbrake.control.model import ControllerModelParams

# the shaping filter is the planner's input: re-exported so that planning needs one import
from flatbrake.control.shaping import (
    ShapingFilter,
    ShapingFilterParams,
    filter_output_core,
    filter_step_core,
    peak_impulse_factor,
)
from flatbrake.errors import ParameterError
from flatbrake.params import Params
from flatbrake.vehicle.params import RequestParams

__all__ = [
    "FilteredTrajectory",
    "PolynomialTrajectory",
    "ShapingFilter",
    "ShapingFilterParams",
    "filter_output_core",
    "filter_step_core",
    "peak_impulse_factor",
    "plan_point_to_point",
    "request_value",
    "rest_to_rest",
    "shape_request",
]


def request_value(request: RequestParams, t: ArrayLike) -> np.ndarray:
    """Pedal request (m/s^2) at times ``t``: piecewise linear, right-continuous at steps."""
    times = np.asarray(request.times, dtype=float)
    decel = np.asarray(request.decel, dtype=float)
    tt = np.asarray(t, dtype=float)
    i = np.searchsorted(times, tt, side="right")
    out = np.empty(tt.shape)
    before = i == 0
    after = i >= times.size
    mid = ~(before | after)
    out[before] = decel[0]
    out[after] = decel[-1]
    im = i[mid]
    t0, t1 = times[im - 1], times[im]
    out[mid] = decel[im - 1] + (decel[im] - decel[im - 1]) * (tt[mid] - t0) / (t1 - t0)
    return out


class FilteredTrajectory:
    """Flat-output trajectory produced by a :class:`ShapingFilter` from a sampled request.

    Holds the filter state at the samples ``t0 + k dt`` and the request held over each
    sample; :meth:`eval` is exact at any time in between (the filter is linear).

    Attributes
    ----------
    times : ndarray, shape (N,)
    states : ndarray, shape (N, n+1)
    requests : ndarray, shape (N,)
        Request (after the limiter, if any) held over ``[t_k, t_{k+1})`` (m/s^2).
    """

    def __init__(self, filt: ShapingFilter, t0: float, states: np.ndarray, requests: np.ndarray) -> None:
        self.filter = filt
        self.t0 = float(t0)
        self.states = np.asarray(states, dtype=float)
        self.requests = np.asarray(requests, dtype=float)
        self.times = self.t0 + filt.dt * np.arange(self.states.shape[0])

    @property
    def samples(self) -> FlatState:
        """Flat flag at the sample times."""
        return self.filter.output(self.states)

    @property
    def t_end(self) -> float:
        """Time of the last sample (s)."""
        return float(self.times[-1])

    def eval(self, timepts: ArrayLike) -> FlatState:
        """Flat flag ``(vx, a, j, u)`` at ``timepts`` (s, >= t0), exact between samples."""
        t = np.atleast_1d(np.asarray(timepts, dtype=float))
        dt = self.filter.dt
        if np.any(t < self.t0 - 1e-12) or not np.all(np.isfinite(t)):
            raise ParameterError(f"FilteredTrajectory.eval: times must be finite and >= t0 = {self.t0} s")
        k = np.clip(np.floor((t - self.t0) / dt + 1e-9).astype(int), 0, self.states.shape[0] - 1)
        h = t - self.times[k]
        out = np.empty((t.size, self.filter.n_states))
        keys = np.round(h, 13)
        for hk in np.unique(keys):
            sel = keys == hk
            phi, gam = self.filter._transition_cached(float(hk))
            out[sel] = self.states[k[sel]] @ phi.T + np.outer(self.requests[k[sel]], gam)
        res = self.filter.output(out)
        shape = np.shape(timepts)
        return FlatState(*(np.reshape(v, shape) for v in (res.vx, res.a, res.j, res.u)))


RequestLike = RequestParams | Callable[[float], float] | float


def _request_fn(request: RequestLike) -> Callable[[float], float]:
    if isinstance(request, RequestParams):
        return lambda t: float(request_value(request, t))
    if callable(request):
        return request
    if isinstance(request, (int, float)) and not isinstance(request, bool) and math.isfinite(request):
        value = float(request)
        return lambda t: value
    raise ParameterError(
        f"shape_request: request must be RequestParams, a function or a number, got {request!r}"
    )


def shape_request(
    request: RequestLike,
    v0: float,
    *,
    dt: float,
    t_end: float,
    filter_params: ShapingFilterParams,
    t0: float = 0.0,
    model: ControllerModelParams | None = None,
    limiter: Params | None = None,
    v_end: float = 0.0,
) -> FilteredTrajectory:
    """Plan the flat output offline as the controller does: sample, limit, filter, integrate.

    Parameters
    ----------
    request : RequestParams, callable or float
        Requested deceleration (m/s^2) as a function of time, sampled at ``t0 + k dt``.
    v0 : float
        Initial speed (m/s); the filter starts at rest at zero deceleration.
    dt, t_end : float
        Sample time and last time (s).
    filter_params : ShapingFilterParams
    model, limiter : optional
        The controller model and a :class:`~flatbrake.control.limiter.LimiterParams`; when
        given, each sample is limited with the planned speed as the measured speed (the
        nominal case) before it enters the filter.
    v_end : float
        Stop once the planned speed falls to ``v_end`` (m/s).
    """
    filt = ShapingFilter(filter_params, dt)
    fn = _request_fn(request)
    if not (math.isfinite(t_end) and math.isfinite(t0) and t_end > t0):
        raise ParameterError(f"shape_request: need t_end > t0, got t0 = {t0} s, t_end = {t_end} s")
    n_max = math.ceil((t_end - t0) / filt.dt - 1e-9) + 1
    if (model is None) != (limiter is None):
        raise ParameterError("shape_request: give both model and limiter, or neither")
    if limiter is not None and not isinstance(limiter, LimiterParams):
        raise ParameterError(f"shape_request: limiter must be LimiterParams, got {type(limiter).__name__}")
    mp = model.packed() if model is not None else None
    x = filt.initial_state(v0)
    work = np.empty_like(x)
    states = [x.copy()]
    reqs = []
    gain = 1.0 / (peak_impulse_factor(filter_params.order) * filter_params.omega)
    for k in range(n_max - 1):
        r = float(fn(t0 + k * filt.dt))
        if mp is not None and limiter is not None:
            r = apply_limiter_core(r, x[-1], x[-2], mp, limiter.kind_code, limiter.margin,
                                   limiter.jerk_margin, gain, limiter.v_jerk_off)
        reqs.append(r)
        filter_step_core(filt.ad, filt.bd, x, r, work)
        states.append(x.copy())
        if x[-1] <= v_end:
            break
    reqs.append(reqs[-1] if reqs else 0.0)
    return FilteredTrajectory(filt, t0, np.array(states), np.array(reqs))


# -- polynomial point-to-point ----------------------------------------------------------------


class PolynomialTrajectory:
    r"""Polynomial flat output ``vx(t) = sum_k c_k tau^k``, ``tau = (t - t0)/(t1 - t0)``.

    Outside ``[t0, t1]`` the end flags are continued with constant ``u`` (a cubic), so
    ``vx, a, j, u`` stay continuous.
    """

    def __init__(self, t0: float, t1: float, coeffs: ArrayLike) -> None:
        if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
            raise ParameterError(f"PolynomialTrajectory: need t1 > t0, got t0 = {t0} s, t1 = {t1} s")
        self.t0, self.t1 = float(t0), float(t1)
        self.coeffs = np.asarray(coeffs, dtype=float)

    @property
    def duration(self) -> float:
        """``t1 - t0`` (s)."""
        return self.t1 - self.t0

    def _inside(self, t: np.ndarray) -> np.ndarray:
        T = self.duration
        tau = (t - self.t0) / T
        out = np.empty((4, t.size))
        c = self.coeffs
        for k in range(4):
            out[k] = np.polynomial.polynomial.polyval(tau, c) / T**k
            c = np.polynomial.polynomial.polyder(c) if c.size > 1 else np.zeros(1)
        return out

    def eval(self, timepts: ArrayLike) -> FlatState:
        """Flat flag ``(vx, a, j, u)`` at ``timepts`` (s)."""
        t = np.atleast_1d(np.asarray(timepts, dtype=float))
        tc = np.clip(t, self.t0, self.t1)
        out = self._inside(tc)
        h = t - tc
        v, a, j, u = out
        out = np.stack([v + a * h + j * h**2 / 2 + u * h**3 / 6, a + j * h + u * h**2 / 2, j + u * h, u])
        shape = np.shape(timepts)
        return FlatState(*(np.reshape(row, shape) for row in out))


def plan_point_to_point(t0: float, t1: float, flag0: Sequence[float],
                        flag1: Sequence[float]) -> PolynomialTrajectory:
    r"""Polynomial flat output meeting boundary flags at ``t0`` and ``t1``.

    ``flag0 = (v, a, j, u, ...)`` at ``t0`` (``q0`` values) and ``flag1`` at ``t1`` (``q1``
    values); the polynomial has degree ``q0 + q1 - 1`` and is unique. In ``tau``:
    :math:`p^{(k)}(0) = T^k\,\mathrm{flag0}_k`, :math:`p^{(k)}(1) = T^k\,\mathrm{flag1}_k`.

    Raises
    ------
    ParameterError
        If ``t1 <= t0``, a flag is empty, longer than 8 or not finite.
    """
    f0 = np.asarray(flag0, dtype=float).ravel()
    f1 = np.asarray(flag1, dtype=float).ravel()
    for name, f in (("flag0", f0), ("flag1", f1)):
        if not 1 <= f.size <= 8 or not np.all(np.isfinite(f)):
            raise ParameterError(
                f"plan_point_to_point: {name} must hold 1..8 finite values, got {f.tolist()}"
            )
    if not (math.isfinite(t0) and math.isfinite(t1) and t1 > t0):
        raise ParameterError(f"plan_point_to_point: need t1 > t0, got t0 = {t0} s, t1 = {t1} s")
    T = t1 - t0
    n = f0.size + f1.size
    m = np.zeros((n, n))
    rhs = np.zeros(n)
    for k in range(f0.size):
        m[k, k] = math.factorial(k)
        rhs[k] = f0[k] * T**k
    for k in range(f1.size):
        row = f0.size + k
        for i in range(k, n):
            m[row, i] = math.factorial(i) / math.factorial(i - k)
        rhs[row] = f1[k] * T**k
    return PolynomialTrajectory(t0, t1, np.linalg.solve(m, rhs))


def rest_to_rest(v0: float, v1: float, t0: float, t1: float) -> PolynomialTrajectory:
    """Degree-7 transition from ``v0`` to ``v1`` with ``a = j = u = 0`` at both ends."""
    return plan_point_to_point(t0, t1, (v0, 0.0, 0.0, 0.0), (v1, 0.0, 0.0, 0.0))
