"""The controller interface every brake controller implements.

A controller sees only sensor values (:class:`Measurement`) and the pedal's requested
deceleration, and returns a brake torque per wheel. It has two execution paths:

* the Python path: :meth:`Controller.reset`, :meth:`Controller.step`,
  :meth:`Controller.outputs` (debuggable, any Python);
* the compiled path: :meth:`Controller.compiled` returns a :class:`CompiledController`
  ``(kind, params, state0)``; the simulator's numba kernel dispatches on ``kind`` to a
  numba step function ``step(state, params, meas, request, dt, torque_out, outputs_out)``.
  All changing values live in the float array ``state``, so a controller is serialisable
  (process pools, FMU export).

:class:`ArrayController` joins both: its logic is one numba-compilable function that the
Python path interprets and the kernel compiles, so both paths give the same result. Its
packed parameter and state vectors are best declared with :class:`flatbrake.layout.Layout`
(slot names, units, defaults -> index enum, ``pack``, ``describe``), as the built-in
controllers do.

Adding a controller: one new file with the class, plus one line in
:data:`flatbrake.control.registry.CONTROLLERS` -- or, from outside the package, one call of
:func:`flatbrake.control.registry.register_controller`. A compiled controller needs a kernel
code ``kind`` no other controller uses; the simulator's kernel finds its ``step_fn`` through
the registry (nothing else to edit). Kernels that contain a controller registered at run
time are compiled in memory, never into the on-disk cache.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params

__all__ = [
    "MEASUREMENT",
    "ArrayController",
    "CompiledController",
    "Controller",
    "ControllerEnv",
    "MeasIndex",
    "Measurement",
]


#: The kernel's measurement vector: ``[t, vx, ax, omega_0, omega_1, ..., omega_{n-1}]``.
MEASUREMENT = Layout("measurement", [
    Slot("T", "s", 0.0, "sample time"),
    Slot("VX", "m/s", 0.0, "measured vehicle speed"),
    Slot("AX", "m/s^2", 0.0, "measured longitudinal acceleration dvx/dt, negative while braking"),
    Slot("OMEGA0", "rad/s", 0.0, "measured speed of wheel 0; wheel i at OMEGA0 + i"),
], enum="MeasIndex", tail="measured speeds of wheels 1..n-1 (rad/s)")
#: Index constants of :data:`MEASUREMENT` (``MeasIndex.T``, ``VX``, ``AX``, ``OMEGA0``).
MeasIndex = MEASUREMENT.index


@dataclass(frozen=True)
class Measurement:
    """What the sensors report at one controller sample.

    Attributes
    ----------
    t : float
        Sample time (s).
    vx : float
        Measured vehicle speed (m/s), ideal or noisy.
    ax : float
        Measured longitudinal acceleration ``dvx/dt`` (m/s^2), negative while braking.
    omega : ndarray, shape (n_wheels,)
        Measured wheel speeds (rad/s), quantised and/or noisy.
    """

    t: float
    vx: float
    ax: float
    omega: np.ndarray

    @classmethod
    def from_array(cls, a: np.ndarray, n_wheels: int) -> Measurement:
        """From the kernel's measurement vector (:class:`MeasIndex`)."""
        o = MeasIndex.OMEGA0
        return cls(float(a[MeasIndex.T]), float(a[MeasIndex.VX]), float(a[MeasIndex.AX]),
                   np.array(a[o:o + n_wheels], dtype=float))

    def to_array(self) -> np.ndarray:
        """As the kernel's measurement vector (:data:`MEASUREMENT`)."""
        omega = np.asarray(self.omega, dtype=float)
        a = np.empty(MeasIndex.OMEGA0 + omega.size)
        a[MeasIndex.T] = self.t
        a[MeasIndex.VX] = self.vx
        a[MeasIndex.AX] = self.ax
        a[MeasIndex.OMEGA0:] = omega
        return a


@dataclass(frozen=True)
class ControllerEnv:
    """What a controller may know about the car and its actuator, nominally.

    Attributes
    ----------
    n_wheels : int
        Number of braked wheels (outputs of :meth:`Controller.step`).
    wheel_names : tuple of str
    dt : float
        Controller sample time (s).
    torque_max : float
        Largest brake torque the actuator applies (N m).
    rate_max : float
        Largest torque rate of the actuator (N m/s).
    radius : tuple of float
        Nominal rolling radius per wheel (m), for converting wheel speed to m/s.
    static_load : tuple of float
        Static normal load of each wheel's tyre (N); ``()`` when the plant does not say.
    vehicle_mass : float
        Mass of the whole vehicle (kg); 0 for a one-wheel plant (the quarter car is its own vehicle).
    braked_mass : float
        Mass braked by the simulated wheels (kg): the half car's ``m/2`` (its wheels are one
        side of the car, counted twice); 0 for a one-wheel plant, whose controllers use their
        own ``mass`` parameter for the pedal map.
    cog_height, lf, lr : float
        Axle geometry of a two-axle plant (``docs/half-car.md``): CoG height, CoG to front
        and to rear axle (m); 0 for a one-wheel plant. Wheel 0 is the front axle, wheel 1 the rear.
    distribution : str
        Brake-force distribution of the pedal map (``docs/half-car.md`` §4): ``"equal"`` (every
        wheel the same; the one-wheel plants), ``"fixed"`` (front share ``front_share`` of the
        force), ``"ideal"`` (both axles at the same friction use at the requested deceleration).
    front_share : float
        Front share of the brake force of the fixed distribution (-).
    teeth : int
        Teeth of the tone wheel the wheel speed is measured with (0: the sensor reports the
        speed itself); the wheel filter's measurement model (``docs/wheel-filter.md``).
    inertia : tuple of float
        Nominal spin inertia per wheel (kg m^2; empty: unknown), for the wheel filter's model.
    actuator_tau : float
        Nominal first-order lag of the brake actuator (s): ``tau`` of a ``lag`` actuator,
        ``2 zeta/omega_n`` of a ``hydraulic`` or ``servo-valve`` one (the first-order term of its
        transfer function), 0 for an ideal one (``docs/feedback.md`` §9).
    actuator_delay : float
        Nominal pure delay of the brake actuator (s).
    actuator_order : int
        Order of the actuator's lag: 1 for a first-order ``lag`` actuator (``1 + s tau`` inverts
        it exactly), 2 for a ``hydraulic`` or ``servo-valve`` one (``docs/feedback.md`` §9).
    """

    n_wheels: int
    wheel_names: tuple[str, ...]
    dt: float
    torque_max: float
    rate_max: float
    radius: tuple[float, ...]
    static_load: tuple[float, ...] = ()
    vehicle_mass: float = 0.0
    braked_mass: float = 0.0
    cog_height: float = 0.0
    lf: float = 0.0
    lr: float = 0.0
    distribution: str = "equal"
    front_share: float = 0.5
    teeth: int = 0
    inertia: tuple[float, ...] = ()
    actuator_tau: float = 0.0
    actuator_delay: float = 0.0
    actuator_order: int = 1

    def __post_init__(self) -> None:
        if self.n_wheels < 1 or len(self.wheel_names) != self.n_wheels or len(self.radius) != self.n_wheels:
            raise ParameterError(
                f"ControllerEnv: n_wheels = {self.n_wheels} must be >= 1 and match wheel_names "
                f"{self.wheel_names} and radius {self.radius}"
            )
        if self.inertia and len(self.inertia) != self.n_wheels:
            raise ParameterError(
                f"ControllerEnv: inertia {self.inertia} must have one value per wheel ({self.n_wheels})"
            )
        if not (self.actuator_tau >= 0.0 and self.actuator_delay >= 0.0):
            raise ParameterError(
                f"ControllerEnv: actuator_tau = {self.actuator_tau} s and actuator_delay = "
                f"{self.actuator_delay} s must be >= 0"
            )
        if self.actuator_order not in (1, 2):
            raise ParameterError(f"ControllerEnv: actuator_order = {self.actuator_order!r} is not 1 or 2")
        if not self.dt > 0.0 or not self.torque_max > 0.0:
            raise ParameterError(
                f"ControllerEnv: dt = {self.dt} s and torque_max = {self.torque_max} N m must be > 0"
            )
        if self.distribution not in ("equal", "fixed", "ideal"):
            raise ParameterError(f"ControllerEnv: distribution = {self.distribution!r} is not one of "
                                 "equal, fixed, ideal")
        if self.distribution != "equal" and (self.n_wheels != 2 or not self.lf + self.lr > 0.0):
            raise ParameterError(
                f"ControllerEnv: distribution = {self.distribution!r} needs two wheels (front, rear) and "
                f"the axle geometry lf + lr > 0, got {self.n_wheels} wheel(s), lf = {self.lf}, lr = {self.lr}"
            )


class CompiledController(NamedTuple):
    """The compiled path of a controller: kernel code, parameters and initial state."""

    kind: int
    params: np.ndarray
    state0: np.ndarray


class Controller(ABC):
    """Base of all brake controllers.

    Subclasses set the class attributes and implement :meth:`reset`, :meth:`_step` and
    :meth:`outputs`; :meth:`step` does the bookkeeping (shape and type of the torque).

    Parameters
    ----------
    params : Params
        An instance of the class attribute :attr:`Params`.
    env : ControllerEnv
    """

    #: Registry name.
    name: ClassVar[str]
    #: Parameter class.
    Params: ClassVar[type[Params]]
    #: Names of the values :meth:`outputs` returns (recorded in the result).
    output_names: ClassVar[tuple[str, ...]] = ("mode",)
    #: Numbers of braked wheels the controller drives (None: any); the comparison's default
    #: controllers of a scenario are those that drive its plant.
    wheel_counts: ClassVar[tuple[int, ...] | None] = None

    def __init__(self, params: Params, env: ControllerEnv) -> None:
        if not isinstance(params, self.Params):
            raise ParameterError(
                f"controller {self.name!r} needs {self.Params.__name__}, got {type(params).__name__}"
            )
        if not isinstance(env, ControllerEnv):
            raise ParameterError(f"controller env must be a ControllerEnv, got {type(env).__name__}")
        self.params = params
        self.env = env

    @abstractmethod
    def reset(self) -> None:
        """Return to the initial state (called by the simulator before a run)."""

    @abstractmethod
    def _step(self, meas: Measurement, request: float) -> Any:
        """Controller law: brake torque per wheel (N m)."""

    def step(self, meas: Measurement, request: float) -> np.ndarray:
        """One sample: brake torque per wheel (N m), shape ``(n_wheels,)``.

        Parameters
        ----------
        meas : Measurement
            Sensor values at this sample.
        request : float
            Pedal's requested deceleration (m/s^2), >= 0.
        """
        torque = np.asarray(self._step(meas, float(request)), dtype=float)
        return np.broadcast_to(torque, (self.env.n_wheels,)).copy()

    @abstractmethod
    def outputs(self) -> np.ndarray:
        """Values of :attr:`output_names` after the last step."""

    def compiled(self) -> CompiledController | None:
        """The compiled path, or None if the controller runs in Python only."""
        return None


class ArrayController(Controller):
    """A controller whose law is one numba-compilable function over float arrays.

    Subclasses define the class attributes :attr:`kind` (unique kernel code) and
    :attr:`step_fn` (``staticmethod`` of a ``register_jitable`` function
    ``step_fn(state, params, meas, request, dt, torque_out, outputs_out) -> None``), and
    the methods :meth:`pack_params` and :meth:`initial_state`.
    """

    kind: ClassVar[int]
    step_fn: ClassVar[Callable[..., None]]

    def __init__(self, params: Params, env: ControllerEnv) -> None:
        super().__init__(params, env)
        self._p = np.ascontiguousarray(self.pack_params(), dtype=float)
        self.reset()

    @abstractmethod
    def pack_params(self) -> np.ndarray:
        """Parameters (and what the law needs of ``env``) as a float vector."""

    @abstractmethod
    def initial_state(self) -> np.ndarray:
        """State vector at reset."""

    def reset(self) -> None:
        self._state = np.array(self.initial_state(), dtype=float)
        self._outs = np.zeros(len(self.output_names))

    def _step(self, meas: Measurement, request: float) -> np.ndarray:
        torque = np.zeros(self.env.n_wheels)
        type(self).step_fn(self._state, self._p, meas.to_array(), request, self.env.dt, torque, self._outs)
        return torque

    def outputs(self) -> np.ndarray:
        return self._outs.copy()

    def compiled(self) -> CompiledController:
        return CompiledController(int(self.kind), self._p.copy(), np.array(self.initial_state(), dtype=float))
