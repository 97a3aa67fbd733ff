"""Parameter groups of the plants, actuators, road, sensors, pedal request and simulator.

These frozen dataclasses are the contract between scenario files (:mod:`flatbrake.io`),
the simulator (:mod:`flatbrake.sim`) and the controllers. All SI units.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from flatbrake.constants import G
from flatbrake.errors import ParameterError
from flatbrake.params import Params, choice, param

if TYPE_CHECKING:
    from flatbrake.tyre.tir import TirFile

__all__ = [
    "ActuatorParams",
    "QuarterCarParams",
    "RequestParams",
    "RigidRingParams",
    "RoadParams",
    "RoadSegment",
    "SensorParams",
    "SimParams",
]


@dataclass(frozen=True)
class QuarterCarParams(Params):
    """Quarter car with rigid wheel (thesis §2.6, ``docs/plants.md``).

    States: ``x`` (m), ``vx`` (m/s), ``Omega`` (rad/s), tyre state ``z`` (m).
    The static normal load is ``Fn = f_n m g`` with ``f_n = normal_load_factor`` (1 for a
    consistent quarter car; the Simulink ABS demo's plant uses 1/4, see ``docs/baselines.md``).
    """

    label = "plant"

    mass: float = param(400.0, unit="kg", lo=0.0, lo_open=True, doc="corner mass m (quarter of the car)")
    inertia: float = param(1.0, unit="kg m^2", lo=0.0, lo_open=True, doc="wheel spin inertia J")
    radius: float = param(0.31, unit="m", lo=0.0, lo_open=True, doc="effective rolling radius re")
    rolling_resistance: float = param(0.0, unit="-", lo=0.0, hi=0.1,
                                      doc="rolling-resistance coefficient f_r (force f_r*Fn)")
    aero_drag: float = param(0.0, unit="N s^2/m^2", lo=0.0, hi=5.0,
                             doc="aerodynamic drag coefficient c (force c*vx^2) per corner (a whole "
                                 "passenger car: 0.5 rho cd A ~ 0.4)")
    normal_load_factor: float = param(1.0, unit="-", lo=0.0, lo_open=True, hi=10.0,
                                      doc="tyre normal load Fn = factor*m*g (1: the corner's weight)")

    @property
    def normal_load(self) -> float:
        """Static normal load ``Fn = f_n m g`` (N)."""
        return self.normal_load_factor * self.mass * G


@dataclass(frozen=True)
class RigidRingParams(Params):
    """Rigid-ring additions to the quarter car (thesis §2.6.1, ``docs/plants.md``): belt as a second body.

    The rim takes ``QuarterCarParams.inertia - belt_inertia``; belt modes follow from
    ``c_rot = J_b (2 pi f_windup)^2`` and ``c_x = m_b (2 pi f_long)^2`` with the rim held.
    Defaults: a typical MF 6.1 property file (BELT_MASS 7 kg, BELT_IYY 0.6 kg m^2,
    FREQ_LONG 80 Hz, FREQ_WINDUP 70 Hz, DAMP_LONG = DAMP_WINDUP = 0.04).
    """

    label = "plant.rigid_ring"

    belt_mass: float = param(7.0, unit="kg", lo=0.0, lo_open=True, doc="belt mass m_b (BELT_MASS)")
    belt_inertia: float = param(0.6, unit="kg m^2", lo=0.0, lo_open=True, doc="belt inertia J_b (BELT_IYY)")
    freq_long: float = param(80.0, unit="Hz", lo=0.0, lo_open=True, doc="longitudinal belt mode, rim held")
    freq_windup: float = param(70.0, unit="Hz", lo=0.0, lo_open=True, doc="rotational (wind-up) belt mode")
    damp_long: float = param(0.04, unit="-", lo=0.0, hi=2.0, doc="damping ratio of the longitudinal mode")
    damp_windup: float = param(0.04, unit="-", lo=0.0, hi=2.0, doc="damping ratio of the wind-up mode")

    @classmethod
    def from_tir(cls, tir: TirFile) -> RigidRingParams:
        """Belt parameters from the ``[INERTIA]``/``[STRUCTURAL]`` sections of a ``.tir`` file (validated).

        See :func:`flatbrake.tyre.tir.rigid_ring_from_tir` for the keys read.
        """
        from flatbrake.tyre.tir import rigid_ring_from_tir

        return cls(**rigid_ring_from_tir(tir))


@dataclass(frozen=True)
class ActuatorParams(Params):
    """Brake actuator (thesis §6.4, ``docs/plants.md``): torque request -> applied torque."""

    label = "actuator"

    kind: str = choice("ideal", ("ideal", "lag", "hydraulic", "servo-valve"),
                       doc="ideal; first-order lag (tau); second-order hydraulic (omega_n, zeta); "
                           "servo-valve: hydraulic with the valve's flow limit (flow_gain)")
    tau: float = param(0.02, unit="s", lo=0.0, lo_open=True, doc="time constant of the first-order lag")
    omega_n: float = param(2 * 3.141592653589793 * 15.0, unit="rad/s", lo=0.0, lo_open=True,
                           doc="natural frequency of the hydraulic (second-order) actuator")
    zeta: float = param(0.7, unit="-", lo=0.0, lo_open=True, doc="damping ratio of the hydraulic actuator")
    delay: float = param(0.0, unit="s", lo=0.0, hi=0.5, doc="pure transport delay")
    torque_max: float = param(2500.0, unit="N m", lo=0.0, lo_open=True, doc="maximum brake torque")
    rate_max: float = param(1.0e9, unit="N m/s", lo=0.0, lo_open=True, doc="maximum torque rate |dMb/dt|")
    flow_gain: float = param(10.0, unit="1/s", lo=0.0, lo_open=True, hi=1.0e6,
                             doc="servo-valve flow limit: |dMb/dt| <= flow_gain * (torque difference to "
                                 "supply torque_max, or to 0 on release)")


@dataclass(frozen=True)
class RoadSegment(Params):
    """A stretch of road from ``start`` (m of travel) on, with a named surface."""

    label = "road.segment"

    start: float = param(0.0, unit="m", lo=0.0, doc="position where this surface begins")
    surface: str = field(default="dry", metadata={"doc": "surface name (dry, wet, snow, ice, ...)"})


@dataclass(frozen=True)
class RoadParams(Params):
    """Road as surface segments along the travelled distance (mu-jumps, ``docs/plants.md``).

    ``segments`` is ordered by ``start``; the first starts at 0.
    """

    label = "road"

    segments: tuple[RoadSegment, ...] = (RoadSegment(),)

    def check(self) -> None:
        if not self.segments:
            raise ParameterError("road.segments must hold at least one segment")
        if self.segments[0].start != 0.0:
            raise ParameterError(f"road.segments[0].start = {self.segments[0].start} m must be 0")
        starts = [s.start for s in self.segments]
        if any(b <= a for a, b in itertools.pairwise(starts)):
            raise ParameterError(f"road.segments start positions must increase strictly, got {starts}")


@dataclass(frozen=True)
class SensorParams(Params):
    """Sensors the controller sees (sampled at the controller rate)."""

    label = "sensors"

    wheel_speed_noise: float = param(0.0, unit="rad/s", lo=0.0, doc="std of white noise on Omega")
    teeth: int = param(0, unit="-", lo=0, hi=1000,
                       doc="tone-wheel teeth: speed = pitch / time between the last two tooth edges "
                           "(0: the ideal wheel speed)")
    edge_timeout: float = param(0.1, unit="s", lo=0.0, lo_open=True, hi=10.0,
                                doc="tone wheel: no edge for this long reads 0 (standstill)")
    accel_noise: float = param(0.0, unit="m/s^2", lo=0.0, doc="std of white noise on the accelerometer")
    vx_noise: float = param(0.0, unit="m/s", lo=0.0, doc="std of white noise on the measured vehicle speed")
    seed: int = param(0, unit="-", lo=0, hi=2**63 - 1, doc="seed of the noise generator (runs are pure)")


@dataclass(frozen=True)
class RequestParams(Params):
    """Pedal deceleration request: piecewise-linear table ``decel(t)`` (m/s^2, >= 0).

    Between breakpoints the request is interpolated linearly; two equal times make a step.
    Before the first and after the last breakpoint it holds the end values.
    """

    label = "request"

    times: tuple[float, ...] = param((0.0, 0.0), unit="s", lo=0.0, doc="breakpoint times")
    decel: tuple[float, ...] = param((0.0, 1.2 * G), unit="m/s^2", lo=0.0, hi=100.0,
                                     doc="requested deceleration at the breakpoints")

    def check(self) -> None:
        if len(self.times) != len(self.decel) or not self.times:
            raise ParameterError(
                f"request.times ({len(self.times)} values) and request.decel ({len(self.decel)}) "
                "must be non-empty and of equal length"
            )
        if any(b < a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise ParameterError(f"request.times must not decrease, got {list(self.times)}")


@dataclass(frozen=True)
class SimParams(Params):
    """Simulator settings."""

    label = "sim"

    dt_plant: float = param(1.0e-4, unit="s", lo=1e-7, hi=1e-2, doc="plant integration step (RK4)")
    dt_control: float = param(1.0e-3, unit="s", lo=1e-6, hi=0.1, doc="controller sample time (ZOH)")
    t_max: float = param(30.0, unit="s", lo=0.0, lo_open=True, hi=3600.0, doc="time-out")
    v_stop: float = param(0.05, unit="m/s", lo=0.0, lo_open=True, hi=5.0,
                          doc="standstill: the run ends once vx falls below this (plus hold_time)")
    hold_time: float = param(0.0, unit="s", lo=0.0, hi=60.0, doc="time simulated at standstill after stop")
    record_every: int = param(10, unit="-", lo=1, hi=100000, doc="record one sample every N plant steps")
    stiffness_bound: float = param(1.5, unit="-", lo=0.0, lo_open=True, hi=2.5,
                                   doc="largest |lambda| h of one RK4 sub-step; a plant step is split into "
                                       "ceil(rate dt_plant / bound) sub-steps (RK4 is stable to 2.6)")
    max_substeps: int = param(1000, unit="-", lo=1, hi=1000000,
                              doc="most RK4 sub-steps per plant step (a cap against runaway rates)")
    method: str = choice("rk4", ("rk4", "adaptive"),
                         doc="plant integrator: fixed-step RK4 at dt_plant, or the error-controlled "
                             "Bogacki-Shampine 3(2) pair (docs/simulator.md, 'Adaptive steps')")
    stiff_method: str = choice("ros23", ("ros23", "ros34pw2"),
                               doc="adaptive: the linearly implicit step of the stiff tyre mode, the "
                                   "Rosenbrock 2(3) pair or the third-order Rosenbrock-W method ROS34PW2 "
                                   "(docs/simulator.md, 'Stiff tyre mode')")
    rtol: float = param(1.0e-6, unit="-", lo=1e-12, hi=1e-2,
                        doc="adaptive: relative tolerance of the local error per step")
    atol: float = param(1.0e-6, unit="-", lo=1e-14, hi=1e-2,
                        doc="adaptive: absolute tolerance (state units; tyre deformations x 1e-3)")

    def check(self) -> None:
        ratio = self.dt_control / self.dt_plant
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            raise ParameterError(
                f"sim.dt_control = {self.dt_control} s must be a whole multiple of "
                f"sim.dt_plant = {self.dt_plant} s"
            )
