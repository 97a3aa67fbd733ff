r"""Point LuGre friction: one bristle (thesis §2.3.3-§2.3.4, ``docs/tyre-lugre.md``).

.. math::
    \dot z = v_r - \frac{\sigma_0 |v_r|}{g(v_s)} z, \qquad
    F = F_n (\sigma_0 z + \sigma_1 \dot z + \sigma_2 v_r)

with ``v_s = vr`` (standard LuGre) or the bristle-tip sliding speed ``v_s = vr - dz/dt``
(``LuGreParams.sliding_speed = 'bristle'``, §2.3.4; see :func:`~flatbrake.tyre.lugre.bristle_sliding_speed`).
With ``LuGreParams.stiffness = 'constant'`` the force is ``c_x0 z + c_x1 dz/dt + c_x2 vr``
and ``sigma0 Fn`` is replaced by ``c_x0`` in the state equation (Dahl form (2.36)-(2.38)).

States: ``z`` (m, :class:`PointState`). Input: slip velocity ``vr(t)`` (m/s), or a
relative displacement history ``xr(t)`` with ``vr = dxr/dt``. Output: friction force (N),
positive for ``vr > 0``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import (
    LuGreParams,
    Signal,
    as_signal,
    deformation_rate,
    integrate_segments,
    lugre_force_per_load,
    time_grid,
)

__all__ = [
    "PointResponse",
    "PointState",
    "displacement_response",
    "point_force",
    "point_steady_force",
    "point_steady_z",
    "point_zdot",
    "simulate_point",
    "triangle_displacement",
]


class PointState(IntEnum):
    """State index of the point model."""

    Z = 0  #: bristle deformation (m)


def _check_load(fn: float) -> None:
    if isinstance(fn, bool) or not isinstance(fn, (int, float)) or not np.isfinite(fn) or fn <= 0.0:
        raise ParameterError(f"fn = {fn!r} N is outside the allowed range (0, inf)")


def point_zdot(z: Any, vr: Any, params: LuGreParams, fn: float) -> Any:
    r"""Deformation rate of the point model, :math:`\dot z = v_r - \sigma_0|v_r| z/g(v_s)` (m/s).

    Parameters
    ----------
    z : float or ndarray
        Bristle deformation (m).
    vr : float or ndarray
        Slip velocity (m/s).
    params : LuGreParams
        Friction parameters.
    fn : float
        Normal load (N), > 0 (enters through ``c_x0/fn`` in the constant-stiffness variant).
    """
    s0, _, _ = params.effective(fn)
    return deformation_rate(z, vr, s0, params)


def point_force(z: Any, zdot: Any, vr: Any, params: LuGreParams, fn: float) -> Any:
    r"""Friction force :math:`F = F_n(\sigma_0 z + \sigma_1 \dot z + \sigma_2 v_r)` (N)."""
    s0, s1, s2 = params.effective(fn)
    return fn * lugre_force_per_load(z, zdot, vr, s0, s1, s2)


def point_steady_z(vr: ArrayLike, params: LuGreParams, fn: float) -> Any:
    r"""Steady deformation at constant ``vr``, :math:`z = g(v_r)\operatorname{sgn}(v_r)/\sigma_0` (m).

    The same for both Stribeck options: in steady sliding ``dz/dt = 0`` so the tip slides
    at ``vr``.
    """
    s0, _, _ = params.effective(fn)
    v = np.asarray(vr, dtype=float)
    return np.sign(v) * params.stribeck(v) / s0


def point_steady_force(vr: ArrayLike, params: LuGreParams, fn: float) -> Any:
    r"""Steady friction force at constant ``vr`` (N).

    .. math:: F = F_n \left(g(v_r) \operatorname{sgn} v_r + \sigma_2 v_r\right)
    """
    _, _, s2 = params.effective(fn)
    v = np.asarray(vr, dtype=float)
    return fn * (np.sign(v) * params.stribeck(v) + s2 * v)


@dataclass(frozen=True)
class PointResponse:
    """Time response of the point model.

    Attributes
    ----------
    t : ndarray
        Times (s).
    vr : ndarray
        Slip velocity (m/s).
    xr : ndarray
        Relative displacement (m), the integral of ``vr`` from ``t[0]`` (plus its start value).
    z, zdot : ndarray
        Deformation (m) and its rate (m/s).
    force : ndarray
        Friction force (N).
    """

    t: np.ndarray
    vr: np.ndarray
    xr: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    force: np.ndarray


def simulate_point(
    params: LuGreParams, t_eval: ArrayLike, vr: Signal, fn: float, *,
    z0: float = 0.0, xr0: float = 0.0, breakpoints: tuple[float, ...] = (),
    rtol: float = 1e-9, atol: float = 1e-12,
) -> PointResponse:
    """Response of the point model to a prescribed slip velocity ``vr(t)``.

    Integrates ``(z, xr)`` with :func:`scipy.integrate.solve_ivp` (LSODA, which switches to
    a stiff method when ``sigma0 |vr|/g`` is large), restarting at ``breakpoints``.

    Parameters
    ----------
    params : LuGreParams
        Friction parameters.
    t_eval : array_like
        Output times (s), strictly increasing; the initial state holds at ``t_eval[0]``.
    vr : float or callable
        Slip velocity (m/s), a constant or ``t -> vr``.
    fn : float
        Normal load (N), > 0.
    z0, xr0 : float
        Initial deformation and relative displacement (m).
    breakpoints : tuple of float
        Times (s) where ``vr(t)`` is not smooth.
    rtol, atol : float
        Integrator tolerances.
    """
    _check_load(fn)
    t = time_grid(t_eval)
    f_vr = as_signal(vr, name="vr")
    s0, _, _ = params.effective(fn)

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        v = f_vr(tt)
        return np.array([deformation_rate(y[0], v, s0, params), v])

    y = integrate_segments(rhs, t, np.array([z0, xr0], dtype=float), breakpoints,
                            method="LSODA", rtol=rtol, atol=atol)
    z = y[:, PointState.Z]
    v = np.array([f_vr(tt) for tt in t])
    zdot = point_zdot(z, v, params, fn)
    return PointResponse(t=t, vr=v, xr=y[:, 1], z=z, zdot=zdot, force=point_force(z, zdot, v, params, fn))


def displacement_response(
    params: LuGreParams, t: ArrayLike, xr: ArrayLike, fn: float, *, z0: float = 0.0,
) -> PointResponse:
    """Response to a relative displacement history ``xr(t)``, piecewise linear between samples.

    ``vr`` is the piecewise-constant slope of ``xr``; every stretch of constant slope (e.g.
    between the reversals of :func:`triangle_displacement`) is integrated separately, which
    is what the hysteresis loops (thesis Fig. 2.8) need. The reported ``vr`` at a sample is
    the slope of the stretch that ends there.

    Parameters
    ----------
    t, xr : array_like
        Sample times (s), strictly increasing, and displacements (m), same shape.
    fn : float
        Normal load (N).
    z0 : float
        Initial deformation (m).
    """
    ts = time_grid(t)
    xs = np.asarray(xr, dtype=float)
    if xs.shape != ts.shape:
        raise ParameterError(f"xr must have the shape of t {ts.shape}, got {xs.shape}")
    slope = np.diff(xs) / np.diff(ts)
    scale = float(np.max(np.abs(slope))) + 1e-300
    kinks = np.flatnonzero(np.abs(np.diff(slope)) > 1e-12 * scale) + 1
    edges = np.concatenate(([0], kinks, [ts.size - 1]))
    z = np.empty_like(ts)
    v = np.empty_like(ts)
    z[0], v[0] = z0, slope[0]
    # vr is constant between kinks, so each stretch is integrated on its own with a
    # constant input; the state carries over at the kink.
    for a, b in itertools.pairwise(edges):
        seg_v = float(slope[a])
        res = simulate_point(params, ts[a:b + 1], seg_v, fn, z0=float(z[a]))
        z[a + 1:b + 1] = res.z[1:]
        v[a + 1:b + 1] = seg_v
    zdot = point_zdot(z, v, params, fn)
    return PointResponse(t=ts, vr=v, xr=xs, z=z, zdot=zdot, force=point_force(z, zdot, v, params, fn))


def triangle_displacement(
    stroke: float, speed: float, cycles: float, *, samples_per_stroke: int = 200,
) -> tuple[np.ndarray, np.ndarray]:
    """Alternating displacement ``0 -> +stroke/2 -> -stroke/2 -> ...`` at constant ``|vr| = speed``.

    The input of thesis Fig. 2.8 (stroke 0.12 m, 1 m/s).

    Parameters
    ----------
    stroke : float
        Peak-to-peak displacement (m), > 0.
    speed : float
        Magnitude of the relative velocity (m/s), > 0.
    cycles : float
        Number of full cycles after the first quarter stroke, > 0.
    samples_per_stroke : int
        Samples per half cycle (one stroke).

    Returns
    -------
    t, xr : ndarray
        Times (s) and displacements (m).
    """
    for name, val in (("stroke", stroke), ("speed", speed), ("cycles", cycles)):
        if not val > 0.0:
            raise ParameterError(f"{name} = {val!r} is outside the allowed range (0, inf)")
    half = stroke / speed
    t_end = 0.5 * half + 2.0 * cycles * half
    n = max(int(np.ceil(t_end / half * samples_per_stroke)), 4)
    corners = np.arange(0.5 * half, t_end, half)
    t = np.union1d(np.linspace(0.0, t_end, n + 1), corners)
    # Triangle wave of amplitude stroke/2 that starts at 0 going up.
    phase = (t / half + 0.5) % 2.0
    xr = 0.5 * stroke * np.where(phase < 1.0, 2.0 * phase - 1.0, 3.0 - 2.0 * phase)
    return t, xr
