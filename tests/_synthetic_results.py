"""Synthetic simulation results with closed-form answers, for the metric tests.

Real :class:`SimulationResult` objects filled with exact motions, so the metric tests do
not depend on the simulator's accuracy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from flatbrake.sim.result import SimulationResult


def make_result(t: np.ndarray, vehicle: dict[str, np.ndarray], wheels: dict[str, np.ndarray],
                meta: dict[str, Any]) -> SimulationResult:
    """A :class:`SimulationResult` holding the given series."""
    return SimulationResult(t=t, vehicle=vehicle, wheels=wheels, meta=meta)


def piecewise_decel_result(
    v0: float, phases: list[tuple[float, float]], *, dt: float = 1e-3, slip: float = 0.1, radius: float = 0.3,
    torque: Callable[[np.ndarray], np.ndarray] | None = None,
    request: Callable[[np.ndarray], np.ndarray] | None = None,
) -> SimulationResult:
    """Exact motion with piecewise-constant deceleration, sampled every ``dt``.

    ``phases`` = [(a_1, v_1), (a_2, v_2), ...]: decelerate at a_i (m/s^2) until the speed is
    v_i (m/s); the last v must be 0 (standstill). The stop instant is added as a sample, as
    the simulator does.
    """
    # phase start times, speeds, positions
    t_starts, v_starts, x_starts = [0.0], [v0], [0.0]
    for a, v_end in phases:
        dur = (v_starts[-1] - v_end) / a
        x_starts.append(x_starts[-1] + (v_starts[-1] ** 2 - v_end**2) / (2 * a))
        t_starts.append(t_starts[-1] + dur)
        v_starts.append(v_end)
    t_stop = t_starts[-1]
    tt = np.append(np.arange(0.0, t_stop, dt), t_stop)
    j = np.clip(np.searchsorted(t_starts, tt, side="right") - 1, 0, len(phases) - 1)
    acc = np.array([p[0] for p in phases])[j]
    tau = tt - np.array(t_starts)[j]
    vx = np.maximum(np.array(v_starts)[j] - acc * tau, 0.0)
    xx = np.array(x_starts)[j] + np.array(v_starts)[j] * tau - 0.5 * acc * tau**2
    req = request(tt) if request is not None else acc.copy()
    mb = torque(tt) if torque is not None else np.full_like(tt, 1000.0)
    omega = (1.0 - slip) * vx / radius
    wheels = {
        "omega": omega[:, None],
        "wheel_speed": (radius * omega)[:, None],
        "slip": np.where(vx > 0.0, slip, 0.0)[:, None],
        "brake_torque": np.asarray(mb, dtype=float)[:, None],
        "torque_request": np.asarray(mb, dtype=float)[:, None],
    }
    zeros = np.zeros_like(tt)
    wheels.update({"z": zeros[:, None], "mu_road": np.ones_like(tt)[:, None],
                   "fn": np.full((tt.size, 1), 3900.0),
                   "brake_force": (3900.0 * acc / 9.8)[:, None], "locked": zeros[:, None].copy()})
    vehicle = {"x": xx, "vx": vx, "decel": acc, "decel_request": np.asarray(req, dtype=float),
               "mode": np.ones_like(tt)}
    meta = {"v0": v0, "stop_time": t_stop, "n_wheels": 1, "wheel_names": ("wheel",), "radius": (radius,),
            "stop_reason": "standstill", "scenario": "synthetic", "controller": "closed form"}
    return make_result(tt, vehicle, wheels, meta)


def constant_decel_result(v0: float, a: float, **kw: Any) -> SimulationResult:
    """Constant deceleration ``a`` (m/s^2) from ``v0`` (m/s): stops after v0/a s and v0^2/(2a) m."""
    return piecewise_decel_result(v0, [(a, 0.0)], **kw)


def with_series(result: SimulationResult, meta: dict[str, Any] | None = None,
                **series: np.ndarray) -> SimulationResult:
    """Copy with some vehicle (1-D) or wheel (2-D) series replaced."""
    vehicle = dict(result.vehicle)
    wheels = dict(result.wheels)
    for k, v in series.items():
        v = np.asarray(v, dtype=float)
        if k in wheels:
            wheels[k] = v.reshape(len(result.t), -1)
        else:
            vehicle[k] = v
    return make_result(result.t, vehicle, wheels, {**result.meta, **(meta or {})})
