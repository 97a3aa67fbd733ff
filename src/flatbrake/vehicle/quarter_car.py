r"""Quarter car with rigid wheel (thesis §2.6, ``docs/plants.md``).

Equations (free wheel, :math:`\Omega \ge 0`; the simulator keeps it so, see
:mod:`flatbrake.vehicle.plant`):

.. math::
    \dot x = v_x, \qquad
    m \dot v_x = -F_b - F_{res}(v_x), \qquad
    J \dot\Omega = r_e F_b - M_b, \qquad
    \dot\theta = \Omega, \qquad
    \dot z = f_z(z, v_r, v_c)

with :math:`v_c = r_e\Omega`, :math:`v_r = v_x - v_c`, the contact law of the plant's
:class:`~flatbrake.vehicle.tyre_spec.TyreSpec` giving :math:`F_b = F_n\,f(\ldots)` and
:math:`\dot z`, and :math:`F_{res} = f_r F_n + c_a v_x^2` for :math:`v_x > 0` (0 otherwise).
In the locked mode :math:`\dot\Omega = 0`.

State and parameter vectors are declared by :data:`QC_STATE` and :data:`QC_PARAM`
(indices :class:`QCState`, :class:`QCParam`). The physics is written once, in
:func:`quarter_car_rhs` (plain numpy on arrays, compiled by numba inside the simulator);
:meth:`QuarterCar.rhs` is its allocating, python-control style wrapper.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numba.extending import register_jitable

from flatbrake.layout import Layout, Slot
from flatbrake.vehicle.params import QuarterCarParams
from flatbrake.vehicle.plant import Plant
from flatbrake.vehicle.tyre_spec import (
    contact_jacobian,
    contact_per_load,
    contact_rate,
    contact_rate_bound,
)

__all__ = ["QC_PARAM", "QC_STATE", "QCParam", "QCState", "QuarterCar", "quarter_car_rate", "quarter_car_rhs",
           "resistance_force"]

#: States of the rigid-wheel quarter car.
QC_STATE = Layout("quarter-car state", [
    Slot("X", "m", 0.0, "travelled distance"),
    Slot("VX", "m/s", 0.0, "vehicle speed"),
    Slot("OMEGA", "rad/s", 0.0, "wheel speed"),
    Slot("THETA", "rad", 0.0, "wheel angle, for the tone wheel"),
    Slot("Z", "m", 0.0, "LuGre deformation; constant 0 for steady-state tyres"),
], enum="QCState")
QCState = QC_STATE.index

#: Packed quarter-car parameters (the kernel's ``pp``).
QC_PARAM = Layout("quarter-car parameters", [
    Slot("MASS", "kg", 0.0, "corner mass m"),
    Slot("INERTIA", "kg m^2", 0.0, "wheel spin inertia J"),
    Slot("RADIUS", "m", 0.0, "effective rolling radius re"),
    Slot("FN", "N", 0.0, "static normal load Fn"),
    Slot("F_ROLL", "-", 0.0, "rolling-resistance coefficient f_r"),
    Slot("C_AERO", "N s^2/m^2", 0.0, "aerodynamic drag coefficient"),
    Slot("TYRE_KIND", "-", 0.0, "kernel code of the tyre law (TyreSpec.code)"),
    Slot("GUARD", "m/s", 0.0, "slip-speed guard of the tyre law"),
], enum="QCParam")
QCParam = QC_PARAM.index


@register_jitable
def resistance_force(vx: float, f_roll: float, fn: float, c_aero: float) -> float:
    r"""Driving resistance :math:`F_{res} = f_r F_n + c_a v_x^2` for :math:`v_x > 0`, else 0 (N)."""
    if vx > 0.0:
        return f_roll * fn + c_aero * vx * vx
    return 0.0


# Inlined at the kernel's two call sites: a call with ten array arguments costs more than the physics.
@register_jitable(inline="always")
def quarter_car_rhs(pp: Any, x: Any, mb: Any, locked: Any, table: Any, surf: Any,
                    dx: Any, fb: Any, fn: Any, tq: Any) -> None:
    """Right-hand side of the rigid-wheel quarter car, written into ``dx``.

    Parameters
    ----------
    pp : ndarray
        Packed parameters (:class:`QCParam`).
    x : ndarray, shape (5,)
        State (:class:`QCState`).
    mb : ndarray, shape (1,)
        Applied brake torque (N m), >= 0.
    locked : ndarray, shape (1,)
        1.0 if the wheel is in the locked mode (dOmega/dt = 0), else 0.0.
    table : ndarray, shape (n_surfaces, N_TYRE_PARAMS)
        Packed surface parameters; ``surf[0]`` selects the row under the wheel.
    surf : ndarray of int, shape (1,)
    dx : ndarray, shape (5,)
        Output: time derivative of the state.
    fb, fn, tq : ndarray, shape (1,)
        Outputs: brake force (N), normal load (N), tyre torque on the wheel ``re Fb`` (N m).
    """
    re = pp[QCParam.RADIUS]
    load = pp[QCParam.FN]
    vx = x[QCState.VX]
    vc = re * x[QCState.OMEGA]
    vr = vx - vc
    f, zdot = contact_per_load(int(pp[QCParam.TYRE_KIND]), table[surf[0]], vr, vc, vx, x[QCState.Z], load,
                               pp[QCParam.GUARD])
    force = load * f
    dx[QCState.X] = vx
    f_res = resistance_force(vx, pp[QCParam.F_ROLL], load, pp[QCParam.C_AERO])
    dx[QCState.VX] = -(force + f_res) / pp[QCParam.MASS]
    dx[QCState.OMEGA] = 0.0 if locked[0] != 0.0 else (re * force - mb[0]) / pp[QCParam.INERTIA]
    dx[QCState.THETA] = x[QCState.OMEGA]
    dx[QCState.Z] = zdot
    fb[0] = force
    fn[0] = load
    tq[0] = re * force


@register_jitable
def quarter_car_rate(pp: Any, x: Any, locked: Any, table: Any, surf: Any, enough: float) -> float:
    r"""Bound on the fastest eigenvalue of the tyre-wheel dynamics at state ``x`` (1/s).

    :func:`~flatbrake.vehicle.tyre_spec.contact_rate` of the contact law with
    :math:`b = F_n(1/m + r_e^2/J)` for a free wheel (:math:`\dot v_r = \dot v_x - r_e\dot\Omega`)
    and :math:`b = F_n/m` for a locked one. The simulator sizes its RK4 sub-steps with it.
    If the cheap bound :func:`~flatbrake.vehicle.tyre_spec.contact_rate_bound` is at most
    ``enough`` (1/s) it is returned instead (the simulator passes ``bound / h``: one
    sub-step either way); ``enough = 0`` always gives the linearisation.
    """
    re = pp[QCParam.RADIUS]
    load = pp[QCParam.FN]
    vx = x[QCState.VX]
    vc = re * x[QCState.OMEGA]
    vr = vx - vc
    kind = int(pp[QCParam.TYRE_KIND])
    tp = table[surf[0]]
    inv_mass = 1.0 / pp[QCParam.MASS]
    if locked[0] == 0.0:
        inv_mass += re * re / pp[QCParam.INERTIA]
    b = load * inv_mass
    cheap = contact_rate_bound(kind, tp, vr, vc, x[QCState.Z], load, b)
    if cheap <= enough:
        return cheap
    zz, zv, fz, fv = contact_jacobian(kind, tp, vr, vc, vx, x[QCState.Z], load, pp[QCParam.GUARD])
    return contact_rate(zz, zv, fz, fv, b)


class QuarterCar(Plant):
    """Quarter car with rigid wheel (thesis §2.6, ``docs/plants.md``).

    Parameters
    ----------
    params : QuarterCarParams
        Mass, wheel inertia, radius, resistance; normal load ``Fn = f_n m g``.
    tyre : TyreSpec
        Contact model.
    wheel_offset : float
        Position of the wheel ahead of the vehicle reference point (m), where the road
        surface is looked up; 0 (the quarter car's reference is its wheel).

    States / Inputs / Outputs
    -------------------------
    States :class:`QCState` ``(x, vx, Omega, theta, z)``; input: brake torque ``Mb`` (N m);
    the simulator's outputs are in :class:`~flatbrake.sim.result.SimulationResult`.
    """

    name: ClassVar[str] = "quarter-car"
    kind: ClassVar[int] = 1
    Params = QuarterCarParams
    STATE = QC_STATE
    PARAM = QC_PARAM
    velocity_states = ("VX", "OMEGA")
    rhs_kernel = staticmethod(quarter_car_rhs)
    rate_kernel = staticmethod(quarter_car_rate)

    params: QuarterCarParams

    def pack(self) -> np.ndarray:
        p = self.params
        return QC_PARAM.pack(MASS=p.mass, INERTIA=p.inertia, RADIUS=p.radius, FN=p.normal_load,
                             F_ROLL=p.rolling_resistance, C_AERO=p.aero_drag, TYRE_KIND=self.tyre.code,
                             GUARD=self.tyre.slip_speed_guard)
