r"""Quarter car with a rigid-ring tyre (thesis §2.6.1, ``docs/plants.md``).

Bodies: the corner without the belt (mass :math:`m_r = m - m_b`, carries the axle), the
rim (inertia :math:`J_a = J - J_b`, carries the brake and the tone wheel) and the belt
(mass :math:`m_b`, inertia :math:`J_b`), connected to the rim/axle by a rotational spring
-damper (:math:`c_{rot}, k_{rot}`) and a longitudinal one (:math:`c_x, k_x`). The contact
law acts on the belt. With :math:`x_b` the belt centre relative to the axle,
:math:`\varphi = \theta_b - \theta_a` the twist:

.. math::
    F_s &= c_x x_b + k_x \dot x_b, \qquad T_r = c_{rot}\varphi + k_{rot}(\Omega_b - \Omega_a) \\
    m_r \dot v_x &= F_s - F_{res}, \qquad
    m_b(\dot v_x + \ddot x_b) = -F_s - F_b \\
    J_a \dot\Omega_a &= T_r - M_b, \qquad
    J_b \dot\Omega_b = -T_r + r_e F_b \\
    v_r &= (v_x + \dot x_b) - r_e\Omega_b, \qquad v_c = r_e \Omega_b

Stiffness and damping from the modes with the rim held (``.tir`` FREQ_LONG, FREQ_WINDUP,
DAMP_LONG, DAMP_WINDUP): :math:`c_x = m_b (2\pi f_{long})^2`,
:math:`k_x = 2\zeta_{long}\sqrt{c_x m_b}`, :math:`c_{rot} = J_b(2\pi f_{windup})^2`,
:math:`k_{rot} = 2\zeta_{windup}\sqrt{c_{rot}J_b}`. Derivation: ``docs/plants.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params
from flatbrake.vehicle.params import QuarterCarParams, RigidRingParams
from flatbrake.vehicle.plant import Plant
from flatbrake.vehicle.quarter_car import resistance_force
from flatbrake.vehicle.tyre_spec import (
    contact_jacobian,
    contact_per_load,
    contact_rate,
    contact_rate_bound,
)

__all__ = ["RR_PARAM", "RR_STATE", "RRParam", "RRState", "RigidRingQuarterCar", "rigid_ring_rate",
           "rigid_ring_rhs", "ring_rate", "ring_stiffness"]

#: States of the rigid-ring quarter car.
RR_STATE = Layout("rigid-ring state", [
    Slot("X", "m", 0.0, "travelled distance of the axle"),
    Slot("VX", "m/s", 0.0, "axle (vehicle) speed"),
    Slot("OMEGA", "rad/s", 0.0, "rim speed: braked body, tone wheel"),
    Slot("THETA", "rad", 0.0, "rim angle"),
    Slot("XB", "m", 0.0, "belt centre relative to the axle"),
    Slot("VB", "m/s", 0.0, "belt velocity relative to the axle"),
    Slot("PHI", "rad", 0.0, "belt twist relative to the rim"),
    Slot("OMEGA_B", "rad/s", 0.0, "belt speed"),
    Slot("Z", "m", 0.0, "LuGre deformation"),
], enum="RRState")
RRState = RR_STATE.index

#: Packed rigid-ring parameters (the kernel's ``pp``).
RR_PARAM = Layout("rigid-ring parameters", [
    Slot("MASS_REST", "kg", 0.0, "corner mass without the belt, m - m_b"),
    Slot("MASS_BELT", "kg", 0.0, "belt mass m_b"),
    Slot("J_RIM", "kg m^2", 0.0, "rim inertia J - J_b"),
    Slot("J_BELT", "kg m^2", 0.0, "belt inertia J_b"),
    Slot("RADIUS", "m", 0.0, "effective rolling radius re"),
    Slot("FN", "N", 0.0, "static normal load Fn"),
    Slot("F_ROLL", "-", 0.0, "rolling-resistance coefficient f_r"),
    Slot("C_AERO", "N s^2/m^2", 0.0, "aerodynamic drag coefficient"),
    Slot("C_X", "N/m", 0.0, "longitudinal belt stiffness"),
    Slot("K_X", "N s/m", 0.0, "longitudinal belt damping"),
    Slot("C_ROT", "N m/rad", 0.0, "rotational belt stiffness"),
    Slot("K_ROT", "N m s/rad", 0.0, "rotational belt damping"),
    Slot("TYRE_KIND", "-", 0.0, "kernel code of the tyre law (TyreSpec.code)"),
    Slot("GUARD", "m/s", 0.0, "slip-speed guard of the tyre law"),
    Slot("RING_RATE", "1/s", 0.0, "fastest eigenvalue magnitude of the belt suspension (ring_rate)"),
], enum="RRParam")
RRParam = RR_PARAM.index


def ring_stiffness(ring: RigidRingParams) -> tuple[float, float, float, float]:
    """``(c_x, k_x, c_rot, k_rot)`` from the belt modes with the rim held (N/m, N s/m, N m/rad, N m s/rad)."""
    wl = 2.0 * math.pi * ring.freq_long
    ww = 2.0 * math.pi * ring.freq_windup
    c_x = ring.belt_mass * wl**2
    c_rot = ring.belt_inertia * ww**2
    k_x = 2.0 * ring.damp_long * math.sqrt(c_x * ring.belt_mass)
    k_rot = 2.0 * ring.damp_windup * math.sqrt(c_rot * ring.belt_inertia)
    return c_x, k_x, c_rot, k_rot


def ring_rate(params: QuarterCarParams, ring: RigidRingParams) -> float:
    r"""Fastest eigenvalue magnitude of the belt suspension alone (no contact), 1/s.

    Each belt mode is a spring-damper between two free bodies: reduced mass
    :math:`\mu_x = (1/m_b + 1/m_r)^{-1}` (longitudinal) and
    :math:`\mu_r = (1/J_b + 1/J_a)^{-1}` (wind-up); the roots of
    :math:`\mu\lambda^2 + k\lambda + c = 0`, the larger magnitude of the two modes.
    """
    c_x, k_x, c_rot, k_rot = ring_stiffness(ring)
    mu_x = 1.0 / (1.0 / ring.belt_mass + 1.0 / (params.mass - ring.belt_mass))
    mu_r = 1.0 / (1.0 / ring.belt_inertia + 1.0 / (params.inertia - ring.belt_inertia))
    modes = ((mu_x, k_x, c_x), (mu_r, k_rot, c_rot))
    return float(max(np.max(np.abs(np.roots([mu, k, c]))) for mu, k, c in modes))


@register_jitable
def rigid_ring_rate(pp: Any, x: Any, locked: Any, table: Any, surf: Any, enough: float) -> float:
    r"""Bound on the fastest eigenvalue of the rigid-ring plant at state ``x`` (1/s).

    The contact acts on the belt, so :func:`~flatbrake.vehicle.tyre_spec.contact_rate` is
    taken with :math:`b = F_n(1/m_b + r_e^2/J_b)` (from
    :math:`\dot v_r = (\dot v_x + \dot v_b) - r_e\dot\Omega_b`, whatever the rim does),
    plus the belt-suspension rate :func:`ring_rate` (a sum, so the bound holds when the two
    are comparable). ``enough``: as for
    :func:`~flatbrake.vehicle.quarter_car.quarter_car_rate`.
    """
    re = pp[RRParam.RADIUS]
    load = pp[RRParam.FN]
    v_belt = x[RRState.VX] + x[RRState.VB]
    vc = re * x[RRState.OMEGA_B]
    vr = v_belt - vc
    kind = int(pp[RRParam.TYRE_KIND])
    tp = table[surf[0]]
    b = load * (1.0 / pp[RRParam.MASS_BELT] + re * re / pp[RRParam.J_BELT])
    cheap = contact_rate_bound(kind, tp, vr, vc, x[RRState.Z], load, b) + pp[RRParam.RING_RATE]
    if cheap <= enough:
        return cheap
    zz, zv, fz, fv = contact_jacobian(kind, tp, vr, vc, v_belt, x[RRState.Z], load, pp[RRParam.GUARD])
    return contact_rate(zz, zv, fz, fv, b) + pp[RRParam.RING_RATE]


# Inlined at the kernel's two call sites: a call with ten array arguments costs more than the physics.
@register_jitable(inline="always")
def rigid_ring_rhs(pp: Any, x: Any, mb: Any, locked: Any, table: Any, surf: Any,
                   dx: Any, fb: Any, fn: Any, tq: Any) -> None:
    """Right-hand side of the rigid-ring quarter car (same calling convention as ``quarter_car_rhs``).

    ``tq`` receives the torque of the belt on the rim, ``T_r`` (the lock releases when it exceeds Mb).
    """
    re = pp[RRParam.RADIUS]
    load = pp[RRParam.FN]
    v_belt = x[RRState.VX] + x[RRState.VB]
    vc = re * x[RRState.OMEGA_B]
    vr = v_belt - vc
    f, zdot = contact_per_load(int(pp[RRParam.TYRE_KIND]), table[surf[0]], vr, vc, v_belt, x[RRState.Z], load,
                               pp[RRParam.GUARD])
    force = load * f
    f_spring = pp[RRParam.C_X] * x[RRState.XB] + pp[RRParam.K_X] * x[RRState.VB]
    t_ring = pp[RRParam.C_ROT] * x[RRState.PHI] + pp[RRParam.K_ROT] * (x[RRState.OMEGA_B] - x[RRState.OMEGA])
    f_res = resistance_force(x[RRState.VX], pp[RRParam.F_ROLL], load, pp[RRParam.C_AERO])
    dvx = (f_spring - f_res) / pp[RRParam.MASS_REST]
    dx[RRState.X] = x[RRState.VX]
    dx[RRState.VX] = dvx
    dx[RRState.OMEGA] = 0.0 if locked[0] != 0.0 else (t_ring - mb[0]) / pp[RRParam.J_RIM]
    dx[RRState.THETA] = x[RRState.OMEGA]
    dx[RRState.XB] = x[RRState.VB]
    dx[RRState.VB] = (-f_spring - force) / pp[RRParam.MASS_BELT] - dvx
    dx[RRState.PHI] = x[RRState.OMEGA_B] - x[RRState.OMEGA]
    dx[RRState.OMEGA_B] = (re * force - t_ring) / pp[RRParam.J_BELT]
    dx[RRState.Z] = zdot
    fb[0] = force
    fn[0] = load
    tq[0] = t_ring


class RigidRingQuarterCar(Plant):
    """Quarter car with rigid-ring tyre: rim and belt as two bodies (thesis §2.6.1).

    Parameters
    ----------
    params : QuarterCarParams
        ``mass`` is the whole corner (belt included), ``inertia`` the whole wheel (rim + belt).
    tyre : TyreSpec
        Contact model acting on the belt.
    wheel_offset : float
        Position of the wheel ahead of the vehicle reference point (m); default 0.
    rigid_ring : RigidRingParams, optional
        Belt mass, inertia, modes and damping (default ``RigidRingParams()``).

    Raises
    ------
    ParameterError
        If the belt inertia is not smaller than the wheel inertia, or the belt mass not
        smaller than the corner mass.
    """

    name: ClassVar[str] = "rigid-ring"
    kind: ClassVar[int] = 2
    Params = QuarterCarParams
    sub_params: ClassVar[Mapping[str, type[Params]]] = MappingProxyType({"rigid_ring": RigidRingParams})
    STATE = RR_STATE
    PARAM = RR_PARAM
    velocity_states = ("VX", "OMEGA", "VB", "OMEGA_B")
    rhs_kernel = staticmethod(rigid_ring_rhs)
    rate_kernel = staticmethod(rigid_ring_rate)

    params: QuarterCarParams

    @property
    def ring(self) -> RigidRingParams:
        """The belt parameters."""
        ring = self.sub["rigid_ring"]
        assert isinstance(ring, RigidRingParams)
        return ring

    def check(self) -> None:
        p, ring = self.params, self.ring
        if ring.belt_inertia >= p.inertia:
            raise ParameterError(
                f"plant.rigid_ring.belt_inertia = {ring.belt_inertia} kg m^2 must be smaller than "
                f"plant.inertia = {p.inertia} kg m^2 (the rim gets the difference)"
            )
        if ring.belt_mass >= p.mass:
            raise ParameterError(
                f"plant.rigid_ring.belt_mass = {ring.belt_mass} kg must be smaller than "
                f"plant.mass = {p.mass} kg"
            )

    @property
    def rim_inertia(self) -> float:
        """Rim inertia ``J - J_b`` (kg m^2)."""
        return self.params.inertia - self.ring.belt_inertia

    def initial_state(self, v0: float) -> np.ndarray:
        x = super().initial_state(v0)
        x[RRState.OMEGA_B] = v0 / self.params.radius
        return x

    def pack(self) -> np.ndarray:
        p, r = self.params, self.ring
        c_x, k_x, c_rot, k_rot = ring_stiffness(r)
        return RR_PARAM.pack(
            MASS_REST=p.mass - r.belt_mass, MASS_BELT=r.belt_mass, J_RIM=p.inertia - r.belt_inertia,
            J_BELT=r.belt_inertia, RADIUS=p.radius, FN=p.normal_load, F_ROLL=p.rolling_resistance,
            C_AERO=p.aero_drag, C_X=c_x, K_X=k_x, C_ROT=c_rot, K_ROT=k_rot, TYRE_KIND=self.tyre.code,
            GUARD=self.tyre.slip_speed_guard, RING_RATE=ring_rate(p, r),
        )
