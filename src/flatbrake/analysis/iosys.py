r"""The quarter car and its inner wheel-speed loop as python-control systems (thesis §6).

Derivations and checks: ``docs/analysis.md`` §6.

:func:`quarter_car_iosys` wraps the plant's numpy right-hand side
(:meth:`flatbrake.vehicle.quarter_car.QuarterCar.rhs`, the physics the simulator runs) as
a :class:`control.NonlinearIOSystem` on the states ``(vx, Omega, z)`` (optionally the
travelled distance ``x`` last), so python-control users simulate, linearise
(:func:`control.linearize`) and interconnect our plant directly. With
``PlantSpec.tyre.kind = "lugre-ideal"`` it is the controller's own model
(``Fb = Fn s0 z``, thesis §4; ``docs/flatness.md`` §1).

Signals
-------
States ``vx`` (m/s), ``omega`` (rad/s), ``z`` (m) [, ``x`` (m)]; input ``Mb`` (N m);
outputs ``vx``, ``omega`` and the practical ``slip``
:math:`= (v_x - r_e\Omega)/\max(v_x, v_{min})` with :data:`SLIP_SPEED_MIN` as in
:class:`~flatbrake.sim.result.SimulationResult`.

The wheel is always free here (no locked-wheel mode, no torque limits): these systems
serve local analysis and short open-loop or inner-loop simulations above standstill.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from flatbrake.analysis.linearise import PlantSpec
from flatbrake.errors import ParameterError
from flatbrake.vehicle.quarter_car import QCState, QuarterCar

__all__ = [
    "SLIP_SPEED_MIN",
    "closed_inner_loop_iosys",
    "inner_loop_iosys",
    "quarter_car_iosys",
]

#: Speed (m/s) below which the slip output divides by this value instead of vx.
SLIP_SPEED_MIN: float = 0.1

_PLANT_STATES = ("vx", "omega", "z")
_SLOTS = (QCState.VX, QCState.OMEGA, QCState.Z)


def quarter_car_iosys(plant: PlantSpec, *, position: bool = False, name: str = "quarter_car") -> Any:
    """The rigid-wheel quarter car as a :class:`control.NonlinearIOSystem`.

    Parameters
    ----------
    plant : PlantSpec
        Car, contact law (``lugre`` or ``lugre-ideal``) and surface.
    position : bool
        Add the travelled distance ``x`` as a fourth state.
    name : str
        System name for :func:`control.interconnect`.
    """
    import control

    qc = QuarterCar(plant.car, plant.tyre)
    table = plant.tyre.pack_surface(plant.surface)
    re = plant.car.radius
    slots = [*_SLOTS, QCState.X] if position else list(_SLOTS)

    def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        full = np.zeros(len(QCState))
        full[slots] = x
        return qc.rhs(t, full, u, table)[slots]

    def outfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
        vx, om = x[0], x[1]
        return np.array([vx, om, (vx - re * om) / max(vx, SLIP_SPEED_MIN)])

    states = [*_PLANT_STATES, "x"] if position else list(_PLANT_STATES)
    return control.nlsys(updfcn, outfcn, states=states, inputs=["Mb"], outputs=["vx", "omega", "slip"],
                         name=name)


def inner_loop_iosys(radius: float, kp: float, ki: float = 0.0, name: str = "inner_loop") -> Any:
    r"""Inner wheel-speed loop (thesis §6.2) as a :class:`control.NonlinearIOSystem`.

    .. math::
        e = \Omega - \Omega_{ref},\quad \Omega_{ref} = (v_x - v_{r,ref})/r_e,\qquad
        M_b = M_{b,ff} + K_p e + K_i \xi,\quad \dot\xi = e

    (more torque when the wheel turns faster than the reference). Inputs ``omega``,
    ``vx`` (the actual speed), ``vr_ref``, ``Mb_ff``; output ``Mb``; state ``xi`` only for
    ``ki > 0``. No torque limits or anti-windup: this is the loop's linear core.

    Parameters
    ----------
    radius : float
        Rolling radius the controller assumes (m), > 0.
    kp : float
        Proportional gain (N m s/rad), >= 0.
    ki : float
        Integral gain (N m/rad), >= 0.
    """
    import control

    for key, value, unit, lo_open in (("radius", radius, "m", True), ("kp", kp, "N m s/rad", False),
                                      ("ki", ki, "N m/rad", False)):
        if not np.isfinite(value) or value < 0.0 or (lo_open and value == 0.0):
            bracket = "(0, inf)" if lo_open else "[0, inf)"
            raise ParameterError(
                f"inner loop {key} = {value!r} {unit} is outside the allowed range {bracket}")
    inputs = ["omega", "vx", "vr_ref", "Mb_ff"]

    def error(u: np.ndarray) -> float:
        return float(u[0] - (u[1] - u[2]) / radius)

    if ki == 0.0:
        return control.nlsys(None, lambda t, x, u, p: np.array([u[3] + kp * error(u)]), inputs=inputs,
                             outputs=["Mb"], name=name)
    return control.nlsys(lambda t, x, u, p: np.array([error(u)]),
                         lambda t, x, u, p: np.array([u[3] + kp * error(u) + ki * x[0]]),
                         states=["xi"], inputs=inputs, outputs=["Mb"], name=name)


def closed_inner_loop_iosys(plant: PlantSpec, kp: float, ki: float = 0.0,
                            name: str = "closed_inner_loop") -> Any:
    """Plant and inner loop interconnected (:func:`control.interconnect`).

    External inputs ``vr_ref`` (m/s) and ``Mb_ff`` (N m); outputs ``vx, omega, slip, Mb``;
    states ``quarter_car.vx, quarter_car.omega, quarter_car.z`` [, ``inner_loop.xi``].
    The controller uses the plant's radius and the actual ``vx``.
    """
    import control

    car = quarter_car_iosys(plant)
    loop = inner_loop_iosys(plant.car.radius, kp, ki)
    return control.interconnect(
        [car, loop],
        connections=[["quarter_car.Mb", "inner_loop.Mb"], ["inner_loop.omega", "quarter_car.omega"],
                     ["inner_loop.vx", "quarter_car.vx"]],
        inplist=["inner_loop.vr_ref", "inner_loop.Mb_ff"], inputs=["vr_ref", "Mb_ff"],
        outlist=["quarter_car.vx", "quarter_car.omega", "quarter_car.slip", "inner_loop.Mb"],
        outputs=["vx", "omega", "slip", "Mb"], name=name,
    )
