r"""The plant interface: what a vehicle model declares, and the bookkeeping built from it.

A plant is a class deriving from :class:`Plant` that *declares* (class attributes)

* ``name`` -- its registry name (``quarter-car``, ``rigid-ring``; the scenario's
  ``plant.model``);
* ``Params`` -- the parameter class of the ``[plant]`` table, and ``sub_params`` -- further
  parameter groups by keyword (``rigid_ring`` -> ``[plant.rigid_ring]``);
* ``n_wheels``, ``wheel_names`` and, per wheel, the names of its spin speed, angle and
  tyre state (``wheel_states``);
* ``STATE`` -- the state vector as a :class:`~flatbrake.layout.Layout` (slot names, units,
  defaults; it must have ``X`` and ``VX``), and ``velocity_states`` -- the states set to 0
  at standstill;
* ``PARAM`` -- the packed parameter vector as a :class:`~flatbrake.layout.Layout`, filled
  by :meth:`Plant.pack`;
* ``rhs_kernel`` and ``rate_kernel`` -- the jitable right-hand side and stiffness bound
  with the calling convention below, compiled into the simulator;
* ``outputs`` -- what the right-hand side reports per wheel (:data:`WHEEL_OUTPUTS`).

and registers itself with :func:`flatbrake.vehicle.registry.register_plant`. The base
builds the index bookkeeping the simulator reads (``idx_x``, ``idx_omega``, ...), checks
the parameters, and offers the numpy reference path (:meth:`Plant.rhs`,
:meth:`Plant.rate`, :meth:`Plant.to_iosystem`). Equations of the shipped plants: thesis
§2.6, §2.6.1 and ``docs/plants.md``.

Kernel calling convention::

    rhs_kernel(pp, x, mb, locked, table, surf, dx, fb, fn, tq) -> None
    rate_kernel(pp, x, locked, table, surf, enough) -> float

``pp`` the packed parameters, ``x`` the state, ``mb`` the applied brake torque per wheel
(N m, >= 0), ``locked`` 1.0 for a wheel in the locked mode (its speed derivative is 0),
``table`` the packed surface parameters (one row per surface), ``surf`` the row under each
wheel; outputs ``dx`` (state derivative) and per wheel ``fb`` brake force (N), ``fn``
normal load (N), ``tq`` torque on the braked body other than the brake (N m; the lock
releases when it exceeds the brake torque). ``rate_kernel`` bounds the fastest eigenvalue
magnitude of the dynamics (1/s); if a cheap bound is at most ``enough`` it may return that.

Locked wheel: the brake's :math:`-M_b\,\mathrm{sgn}(\Omega)` is a set-valued friction law
at :math:`\Omega = 0`. The simulator treats it as a hybrid mode per wheel: *stick* when
:math:`\Omega` reaches 0 (located inside the step) while :math:`M_b \ge` the wheel torque;
then :math:`\dot\Omega = 0` until the wheel torque exceeds the brake torque.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, Protocol

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params
from flatbrake.vehicle.tyre_spec import N_TYRE_PARAMS, TyreSpec

__all__ = ["WHEEL_OUTPUTS", "BrakingBody", "Plant", "WheelOutput"]

#: Per-wheel outputs of every plant's right-hand side (recorded by the simulator).
WHEEL_OUTPUTS = Layout("plant wheel outputs", [
    Slot("BRAKE_FORCE", "N", 0.0, "longitudinal tyre force opposing the motion, Fb"),
    Slot("FN", "N", 0.0, "tyre normal load"),
    Slot("WHEEL_TORQUE", "N m", 0.0, "torque on the braked body other than the brake"),
], enum="WheelOutput")
WheelOutput = WHEEL_OUTPUTS.index


class BrakingBody(Protocol):
    """What the physical limit of the stopping distance needs of a plant.

    :class:`Plant` has these attributes, and so do :class:`~flatbrake.vehicle.params.QuarterCarParams`
    and the scenario's plant section (one wheel, ``normal_load`` a number).
    """

    @property
    def mass(self) -> float: ...  # kg, the braked mass

    @property
    def normal_load(self) -> float | Sequence[float]: ...  # N, per wheel

    @property
    def rolling_resistance(self) -> float: ...  # -, force f_r * Fn per wheel

    @property
    def aero_drag(self) -> float: ...  # N s^2/m^2, force c * vx^2


class Plant(ABC):
    """Base of the plants: declared layouts -> index bookkeeping, checks, numpy reference path.

    Parameters
    ----------
    params : Params
        Parameters of the ``[plant]`` table, an instance of the class's ``Params``.
    tyre : TyreSpec
        Contact model.
    wheel_offset : float or sequence of float
        Longitudinal position of each wheel ahead of the vehicle's reference point (m); the
        road surface under wheel ``w`` is the one at ``x + wheel_offset[w]``. Default 0.
    **sub_params
        The groups of ``sub_params`` by keyword (their defaults when left out).

    Attributes
    ----------
    state_names : tuple of str
        Lower-case slot names of ``STATE``.
    radius, normal_load : tuple of float
        Effective rolling radius (m) and static normal load (N) per wheel.
    idx_x, idx_vx : int
        Indices of travelled distance and vehicle speed.
    idx_omega, idx_theta, idx_z : tuple of int
        Per wheel: speed and angle of the braked body (the tone-wheel carrier), tyre state.
    idx_velocities : tuple of int
        States set to 0 when the vehicle is held at standstill.
    kind : int
        Kernel code, given by :func:`~flatbrake.vehicle.registry.register_plant`.
    """

    # -- declaration (set by each plant class) ----------------------------------------------
    name: ClassVar[str]
    Params: ClassVar[type[Params]]
    sub_params: ClassVar[Mapping[str, type[Params]]] = {}
    n_wheels: ClassVar[int] = 1
    wheel_names: ClassVar[tuple[str, ...]] = ("wheel",)
    #: Per wheel: ``(speed, angle, tyre state)`` slot names of ``STATE``.
    wheel_states: ClassVar[tuple[tuple[str, str, str], ...]] = (("OMEGA", "THETA", "Z"),)
    velocity_states: ClassVar[tuple[str, ...]]
    STATE: ClassVar[Layout]
    PARAM: ClassVar[Layout]
    rhs_kernel: ClassVar[Any]
    rate_kernel: ClassVar[Any]
    outputs: ClassVar[Layout] = WHEEL_OUTPUTS
    kind: ClassVar[int] = 0

    def __init__(self, params: Params, tyre: TyreSpec, *, wheel_offset: float | Sequence[float] = 0.0,
                 **sub_params: Params) -> None:
        cls = type(self)
        if not isinstance(params, cls.Params):
            raise ParameterError(f"plant params must be {cls.Params.__name__}, got {type(params).__name__}")
        if not isinstance(tyre, TyreSpec):
            raise ParameterError(f"plant.tyre must be a TyreSpec, got {type(tyre).__name__}")
        unknown = sorted(set(sub_params) - set(cls.sub_params))
        if unknown:
            raise ParameterError(
                f"plant {cls.name!r}: unknown parameter group(s) {', '.join(unknown)}; "
                f"known: {', '.join(cls.sub_params) or '(none)'}"
            )
        self.params = params
        self.tyre = tyre
        self.sub: dict[str, Params] = {}
        for key, pcls in cls.sub_params.items():
            value = sub_params.get(key)
            value = pcls() if value is None else value
            if not isinstance(value, pcls):
                raise ParameterError(f"plant.{key} must be {pcls.__name__}, got {type(value).__name__}")
            self.sub[key] = value
        offsets = (wheel_offset,) * cls.n_wheels if np.ndim(wheel_offset) == 0 else tuple(wheel_offset)
        if len(offsets) != cls.n_wheels or not all(math.isfinite(float(o)) for o in offsets):
            raise ParameterError(
                f"wheel_offset = {wheel_offset!r} m must be {cls.n_wheels} finite number(s)"
            )
        self.wheel_offset: tuple[float, ...] = tuple(float(o) for o in offsets)
        self.check()
        st = cls.STATE
        self.state_names: tuple[str, ...] = tuple(n.lower() for n in st.names)
        self.idx_x, self.idx_vx = st.position("X"), st.position("VX")
        self.idx_omega = tuple(st.position(w[0]) for w in cls.wheel_states)
        self.idx_theta = tuple(st.position(w[1]) for w in cls.wheel_states)
        self.idx_z = tuple(st.position(w[2]) for w in cls.wheel_states)
        self.idx_velocities = tuple(st.position(n) for n in cls.velocity_states)
        self.radius: tuple[float, ...] = self.wheel_radius()
        self.normal_load: tuple[float, ...] = self.wheel_loads()
        self._pp = self.pack()

    # -- hooks -------------------------------------------------------------------------------
    def check(self) -> None:  # noqa: B027 - an optional hook
        """Relations between the parameters; raise :class:`ParameterError`. Default: none."""

    def wheel_radius(self) -> tuple[float, ...]:
        """Effective rolling radius per wheel (m); default ``params.radius`` for every wheel."""
        return (float(self.params.radius),) * self.n_wheels  # type: ignore[attr-defined]

    def wheel_loads(self) -> tuple[float, ...]:
        """Static normal load per wheel (N); default ``params.normal_load`` for every wheel."""
        return (float(self.params.normal_load),) * self.n_wheels  # type: ignore[attr-defined]

    def initial_state(self, v0: float) -> np.ndarray:
        """Free rolling at ``v0`` (m/s) with the tyre undeformed: the state defaults, ``VX = v0``
        and every wheel's speed ``v0 / radius``."""
        x = self.STATE.defaults()
        x[self.idx_vx] = v0
        for w, j in enumerate(self.idx_omega):
            x[j] = v0 / self.radius[w]
        return x

    @abstractmethod
    def pack(self) -> np.ndarray:
        """Parameters as the kernel's float64 vector (``PARAM.pack(...)``)."""

    # -- what the physical limit needs (BrakingBody) -----------------------------------------
    @property
    def mass(self) -> float:
        """Braked mass (kg); default ``params.mass``."""
        return float(self.params.mass)  # type: ignore[attr-defined]

    @property
    def rolling_resistance(self) -> float:
        """Rolling-resistance coefficient (force ``f_r Fn`` per wheel); default from ``params``."""
        return float(getattr(self.params, "rolling_resistance", 0.0))

    @property
    def aero_drag(self) -> float:
        """Aerodynamic drag coefficient (force ``c vx^2``, N s^2/m^2); default ``params.aero_drag``."""
        return float(getattr(self.params, "aero_drag", 0.0))

    # -- structure ---------------------------------------------------------------------------
    @property
    def n_states(self) -> int:
        """Number of states."""
        return self.STATE.size

    def describe(self) -> str:
        """The packed parameter vector and the initial layout of the state, as readable tables."""
        return f"{self.PARAM.describe(self._pp)}\n{self.STATE.describe()}"

    # -- numpy reference path ----------------------------------------------------------------
    def _tables(self, road_tyre: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        table = np.atleast_2d(np.asarray(road_tyre, dtype=float))
        if table.shape[1] != N_TYRE_PARAMS or table.shape[0] not in (1, self.n_wheels):
            raise ParameterError(
                f"road_tyre must have shape ({N_TYRE_PARAMS},) or ({self.n_wheels}, {N_TYRE_PARAMS}), "
                f"got {np.shape(road_tyre)}"
            )
        surf = np.arange(self.n_wheels) if table.shape[0] == self.n_wheels else np.zeros(self.n_wheels, int)
        return table, surf

    def _locked(self, locked: ArrayLike | None) -> np.ndarray:
        if locked is None:
            return np.zeros(self.n_wheels)
        return np.asarray(locked, dtype=float).reshape(self.n_wheels)

    def _evaluate(self, x: ArrayLike, u: ArrayLike, road_tyre: ArrayLike,
                  locked: ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        xa = np.asarray(x, dtype=float)
        mb = np.broadcast_to(np.asarray(u, dtype=float), (self.n_wheels,)).copy()
        table, surf = self._tables(road_tyre)
        dx = np.empty(self.n_states)
        fb, fn, tq = np.empty(self.n_wheels), np.empty(self.n_wheels), np.empty(self.n_wheels)
        type(self).rhs_kernel(self._pp, xa, mb, self._locked(locked), table, surf, dx, fb, fn, tq)
        return dx, fb, fn, tq

    def rhs(self, t: float, x: ArrayLike, u: ArrayLike, road_tyre: ArrayLike,
            locked: ArrayLike | None = None) -> np.ndarray:
        """Time derivative of the state (python-control argument order).

        Parameters
        ----------
        t : float
            Time (s); the plants are time invariant.
        x : array_like, shape (n_states,)
        u : array_like, shape (n_wheels,) or scalar
            Applied brake torque per wheel (N m), >= 0; it opposes forward rotation.
        road_tyre : array_like, shape (N_TYRE_PARAMS,) or (n_wheels, N_TYRE_PARAMS)
            Packed surface parameters under the wheels (:meth:`TyreSpec.pack_surface`).
        locked : array_like of bool, shape (n_wheels,), optional
            Wheels in the locked mode (their speed derivative is 0). Default: none.
        """
        return self._evaluate(x, u, road_tyre, locked)[0]

    def rate(self, x: ArrayLike, road_tyre: ArrayLike, locked: ArrayLike | None = None,
             enough: float = 0.0) -> float:
        """Bound on the fastest eigenvalue magnitude of the tyre-wheel dynamics at ``x`` (1/s).

        The simulator splits a plant step ``h`` into ``ceil(rate h / sim.stiffness_bound)``
        RK4 sub-steps (``docs/simulator.md``). ``enough > 0``: a cheaper, larger bound is
        returned when it does not exceed ``enough``.
        """
        xa = np.asarray(x, dtype=float)
        table, surf = self._tables(road_tyre)
        return float(type(self).rate_kernel(self._pp, xa, self._locked(locked), table, surf, float(enough)))

    def brake_force(self, x: ArrayLike, road_tyre: ArrayLike) -> np.ndarray:
        """Brake force per wheel (N) at state ``x``."""
        return self._evaluate(x, np.zeros(self.n_wheels), road_tyre, None)[1]

    def wheel_torque(self, x: ArrayLike, road_tyre: ArrayLike) -> np.ndarray:
        """Torque on each braked body other than the brake (N m); the lock releases when it exceeds Mb."""
        return self._evaluate(x, np.zeros(self.n_wheels), road_tyre, None)[3]

    def to_iosystem(self, road_tyre: ArrayLike, name: str | None = None) -> Any:
        """The plant as a :class:`control.NonlinearIOSystem` on a fixed surface (free wheels).

        Inputs: brake torque per wheel ``Mb[<wheel>]``; outputs: the full state.
        """
        import control

        table = np.asarray(road_tyre, dtype=float)

        def updfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
            return self.rhs(t, x, u, table)

        def outfcn(t: float, x: np.ndarray, u: np.ndarray, params: Any) -> np.ndarray:
            return np.asarray(x, dtype=float)

        return control.nlsys(
            updfcn, outfcn, states=list(self.state_names), inputs=[f"Mb[{w}]" for w in self.wheel_names],
            outputs=list(self.state_names), name=name or self.name,
        )

    def __repr__(self) -> str:
        subs = "".join(f", {k}={v!r}" for k, v in self.sub.items())
        return f"{type(self).__name__}({self.params!r}, {self.tyre!r}{subs})"
