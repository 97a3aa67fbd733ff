r"""Lumped LuGre tyre (thesis §2.5, ``docs/tyre-lugre.md``; Canudas de Wit et al. 2003).

One mean deformation ``z`` replaces the deformation field of the distributed model; the
convection ``|vc| dz/dxi`` becomes ``kappa |vc| z``:

.. math::
    \dot z = v_r - \frac{\sigma_0 |v_r|}{g(v_s)} z - \kappa |v_c| z, \qquad
    F_b = F_n (\sigma_0 z + \sigma_1 \dot z + \sigma_2 v_r),

with ``sigma_i`` replaced by ``c_xi/Fn`` for constant shear stiffness
(:meth:`LuGreParams.effective`, §2.5.2) and ``v_s`` the slip velocity or the bristle-tip
speed (:attr:`LuGreParams.sliding_speed`, §2.3.4).

States: ``z`` (m, :class:`LumpedState`). Inputs: ``vx(t)``, ``vc(t) = re Omega(t)``
(:class:`~flatbrake.tyre.lugre.Kinematics`). Output: brake force ``Fb`` (N).

Steady state in practical slip ``k`` (thesis §2.5, ``sliding_speed = 'slip'``), with the
distributed model's contact number :math:`\lambda = L\sigma_0 k/((1-k) g)`:

.. math::
    \frac{F_{ss}}{F_n} = \frac{k}{k/g(k v_x) + (\kappa/\sigma_0)(1-k)} + \sigma_2 k v_x
                       = g\,\frac{\lambda}{\lambda + \kappa L} + \sigma_2 k v_x .
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import (
    Kinematics,
    LuGreParams,
    check_positive,
    deformation_rate,
    integrate_segments,
    lugre_force_per_load,
    lumped_steady_deformation,
    time_grid,
)
from flatbrake.tyre.lugre_distributed import (
    check_load_kind,
    contact_number,
    steady_shape,
    steady_shape_deficit,
)
from flatbrake.tyre.peak import SteadyPeak, steady_peak

__all__ = [
    "LumpedResponse",
    "LumpedState",
    "SteadyPeak",
    "kappa_equivalent",
    "kappa_equivalent_limits",
    "kappa_for_slip_stiffness",
    "lumped_curve",
    "lumped_force",
    "lumped_peak",
    "lumped_rate",
    "lumped_slip_stiffness",
    "lumped_steady_deformation",
    "simulate_lumped",
]


class LumpedState(IntEnum):
    """State index of the lumped model."""

    Z = 0  #: mean tread deformation (m)


def lumped_rate(z: Any, vr: Any, vc: Any, params: LuGreParams, fn: float) -> Any:
    r"""Deformation rate :math:`\dot z = Dz/Dt - \kappa |v_c| z` (m/s), honouring both options.

    Parameters
    ----------
    z : float or ndarray
        Mean deformation (m).
    vr, vc : float or ndarray
        Slip velocity and circumferential speed (m/s).
    params : LuGreParams
        Tyre parameters.
    fn : float
        Normal load (N), > 0.
    """
    s0, _, _ = params.effective(fn)
    return deformation_rate(z, vr, s0, params) - params.kappa * np.abs(vc) * z


def lumped_force(z: Any, zdot: Any, vr: Any, params: LuGreParams, fn: float) -> Any:
    r"""Brake force :math:`F_b = F_n(\sigma_0 z + \sigma_1\dot z + \sigma_2 v_r)` (N)."""
    s0, s1, s2 = params.effective(fn)
    return fn * lugre_force_per_load(z, zdot, vr, s0, s1, s2)


def lumped_curve(params: LuGreParams, practical_slip: ArrayLike, vx: float, fn: float) -> Any:
    """Steady-state brake force ``Fb`` (N) of the lumped LuGre tyre (``--model lugre-lumped``).

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    practical_slip : float or ndarray
        ``kappa_x`` (-), 0 free rolling, 1 locked.
    vx : float
        Speed (m/s), > 0.
    fn : float
        Normal load (N), > 0.
    """
    k = np.asarray(practical_slip, dtype=float)
    s0, _, s2 = params.effective(fn)
    return fn * (s0 * lumped_steady_deformation(params, k, vx, fn) + s2 * k * vx)


def lumped_slip_stiffness(params: LuGreParams, fn: float, vx: float) -> float:
    r"""Small-slip stiffness :math:`C_\zeta = dF_b/d\zeta` at :math:`\zeta = 0` (N).

    From the steady state, :math:`F/F_n \approx (\sigma_0/\kappa)\zeta + \sigma_2 v_x\zeta`,
    so :math:`C_\zeta = F_n(\sigma_0/\kappa + \sigma_2 v_x)` (``= c_x0/kappa + c_x2 vx``
    with constant stiffness). ``vx = 0`` gives the :math:`F_n\sigma_0/\kappa` of thesis §2.5. The slope in
    practical slip at 0 is the same, since :math:`d\zeta/dk = 1` there.

    Raises
    ------
    ParameterError
        If ``kappa = 0`` (no convection: the stiffness is infinite).
    """
    check_positive("fn", fn, "N")
    if params.kappa <= 0.0:
        raise ParameterError(f"{params._where('kappa')} = {params.kappa} 1/m gives an infinite slip "
                             "stiffness; allowed range (0, inf)")
    s0, _, s2 = params.effective(fn)
    return fn * (s0 / params.kappa + s2 * vx)


def lumped_peak(params: LuGreParams, vx: float, fn: float) -> SteadyPeak:
    """Peak of the lumped steady characteristic ``Fb/Fn`` at ``vx`` (:func:`.peak.steady_peak`).

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    vx : float
        Speed (m/s), > 0.
    fn : float
        Normal load (N), > 0 (matters for the constant-stiffness variant only).
    """
    return steady_peak(lambda k: lumped_curve(params, k, vx, fn) / fn)


def kappa_for_slip_stiffness(params: LuGreParams, fn: float, target: float, vx: float) -> float:
    r"""Convection coefficient :math:`\kappa` (1/m) that gives the lumped model a target slip stiffness.

    Solves :math:`C_\zeta = F_n(\sigma_0/\kappa + \sigma_2 v_x) = C_\text{target}` (§2.5.4):

    .. math:: \kappa = \frac{\sigma_0}{C_\text{target}/F_n - \sigma_2 v_x}.

    Targets: the brush model's :math:`2 c_{px} a^2` (2.21); the distributed model's
    :func:`~flatbrake.tyre.lugre_distributed.distributed_slip_stiffness` (gives
    :math:`\kappa = 2/L`); an empirical curve's slope at zero slip times ``Fn`` (e.g.
    Burckhardt :math:`F_n(c_1 c_2 - c_3)`).

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters (``sigma0``, ``sigma2`` or their constant-stiffness forms).
    fn : float
        Normal load (N), > 0.
    target : float
        Slip stiffness :math:`dF_b/d\zeta` at 0 (N per unit slip), > 0.
    vx : float
        Speed (m/s) for the viscous part; 0 to ignore it.

    Raises
    ------
    ParameterError
        If the target is not above the viscous part ``Fn sigma2 vx``.
    """
    check_positive("fn", fn, "N")
    check_positive("target", target, "N")
    s0, _, s2 = params.effective(fn)
    den = target / fn - s2 * vx
    if den <= 0.0:
        raise ParameterError(f"target slip stiffness = {target!r} N must exceed the viscous part "
                             f"Fn sigma2 vx = {fn * s2 * vx:g} N")
    return s0 / den


def kappa_equivalent(
    params: LuGreParams, slip: ArrayLike, vx: float, fn: float, load: str = "uniform",
) -> Any:
    r"""Convection :math:`\kappa` (1/m) for which lumped and distributed steady forces agree at ``slip``.

    Equating :math:`g\lambda/(\lambda + \kappa L)` (lumped) and :math:`g\Phi(\lambda)`
    (distributed, :func:`~flatbrake.tyre.lugre_distributed.steady_shape`); the
    :math:`\sigma_2` terms are identical and cancel:

    .. math:: \kappa L = \frac{\lambda (1 - \Phi(\lambda))}{\Phi(\lambda)}.

    Uniform load: :math:`\kappa L = (1 - e^{-\lambda})/\Phi` falls from 2 (small slip) to 1
    (locked wheel). Parabolic load: from 2 to 0, like :math:`6/\lambda` at large slip. See
    :func:`kappa_equivalent_limits`.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters (``sliding_speed`` must be ``'slip'``).
    slip : float or ndarray
        Practical slip (-); ``slip = 0`` returns the small-slip limit.
    vx : float
        Speed (m/s), > 0.
    fn : float
        Normal load (N), > 0.
    load : {'uniform', 'parabolic'}
        Normal-load distribution of the distributed model.
    """
    check_load_kind(load)
    check_positive("vx", vx, "m/s")
    check_positive("fn", fn, "N")
    if params.sliding_speed != "slip":
        raise ParameterError("kappa_equivalent has a closed form for sliding_speed = 'slip' only")
    k = np.asarray(slip, dtype=float)
    s0, _, _ = params.effective(fn)
    vr = k * vx
    lam = np.atleast_1d(contact_number(vr, vx - vr, s0, params.stribeck(vr), params.length)).astype(float)
    phi = np.atleast_1d(steady_shape(lam, load, params.stiffness))
    deficit = np.atleast_1d(steady_shape_deficit(lam, load, params.stiffness))
    small, _ = kappa_equivalent_limits(params.length, load)
    out = np.where(lam > 0.0, deficit / np.where(phi > 0.0, phi, 1.0) / params.length, small)
    return out.reshape(k.shape) if k.ndim else float(out[0])


def kappa_equivalent_limits(length: float, load: str = "uniform") -> tuple[float, float]:
    r"""Small- and large-slip limits of :func:`kappa_equivalent` (1/m).

    Small slip: all bristles adhere and the force is :math:`F_n\sigma_0\zeta\bar\xi` with
    the load centroid :math:`\bar\xi = L/2` for any symmetric load, so :math:`\kappa = 2/L`
    for uniform and parabolic load alike. Large slip (:math:`\lambda\to\infty`): uniform
    :math:`\kappa L = (1-e^{-\lambda})/\Phi \to 1`; parabolic :math:`\kappa L \approx 6/\lambda \to 0`
    (the parabolic load puts little weight near the leading edge, where the deformation is
    still building up).

    Returns
    -------
    small, large : float
        ``(2/L, 1/L)`` uniform; ``(2/L, 0)`` parabolic.
    """
    check_load_kind(load)
    check_positive("length", length, "m")
    return (2.0 / length, 1.0 / length) if load == "uniform" else (2.0 / length, 0.0)


@dataclass(frozen=True)
class LumpedResponse:
    """Transient response of the lumped model.

    Attributes
    ----------
    t : ndarray
        Times (s).
    vx, vc, vr : ndarray
        Speeds (m/s).
    z, zdot : ndarray
        Mean deformation (m) and its rate (m/s).
    force : ndarray
        Brake force (N).
    """

    t: np.ndarray
    vx: np.ndarray
    vc: np.ndarray
    vr: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    force: np.ndarray


def simulate_lumped(
    params: LuGreParams, t_eval: ArrayLike, kinematics: Kinematics, fn: float, *,
    z0: float = 0.0, rtol: float = 1e-9, atol: float = 1e-12,
) -> LumpedResponse:
    """Lumped LuGre response to prescribed ``vx(t)`` and ``vc(t)`` (or ``Omega(t)``, ``vr(t)``).

    Integrated with LSODA (:func:`scipy.integrate.solve_ivp`), restarting at
    ``kinematics.breakpoints``. This is the reference simulator for tests and plots; the
    plants use their own compiled right-hand sides.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    t_eval : array_like
        Output times (s), strictly increasing; ``z0`` holds at ``t_eval[0]``.
    kinematics : Kinematics
        Prescribed speeds.
    fn : float
        Normal load (N), > 0.
    z0 : float
        Initial deformation (m).
    rtol, atol : float
        Integrator tolerances.
    """
    check_positive("fn", fn, "N")
    t = time_grid(t_eval)

    def rhs(tt: float, y: np.ndarray) -> np.ndarray:
        return np.array([lumped_rate(y[0], kinematics.slip_velocity(tt), kinematics.vc(tt), params, fn)])

    y = integrate_segments(rhs, t, np.array([z0], dtype=float), kinematics.breakpoints,
                            method="LSODA", rtol=rtol, atol=atol)
    z = y[:, LumpedState.Z]
    vx = np.array([kinematics.vx(tt) for tt in t])
    vc = np.array([kinematics.vc(tt) for tt in t])
    vr = vx - vc
    zdot = lumped_rate(z, vr, vc, params, fn)
    force = lumped_force(z, zdot, vr, params, fn)
    return LumpedResponse(t=t, vx=vx, vc=vc, vr=vr, z=z, zdot=zdot, force=force)
