r"""The closed-loop simulator: plant + actuator + sensors + sampled controller.

:func:`simulate` validates and packs everything once, then runs either

* the compiled closed loop (the controller offers :meth:`~flatbrake.control.base.Controller.compiled`):
  one numba kernel runs sensors, controller and plant, with no Python per step; or
* the Python loop: per controller sample, Python calls the controller and a numba
  function integrates the plant over the sample.

Both share every line of plant, actuator and sensor code (:mod:`flatbrake.sim._kernels`).

Time base: plant steps :math:`t_i = i h` (``sim.dt_plant``, fixed-step RK4, split into
sub-steps where the tyre is stiff: ``sim.stiffness_bound``), controller
samples every ``n = dt_control/dt_plant`` steps with zero-order hold of its torque.
Order within a sample: sensors at :math:`t_k` -> controller -> ``n`` plant steps.
Stop: when :math:`v_x` falls below ``v_stop`` the crossing is interpolated inside the
step and recorded, then ``hold_time`` is simulated at standstill (velocities 0, wheels
locked, position and tyre state frozen, brake force reported as 0; controller and
actuator keep running), or the run ends at ``t_max``. See ``docs/simulator.md``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, nullcontext
from typing import Any

import numpy as np

from flatbrake.control.base import CompiledController, Controller, ControllerEnv, MeasIndex, Measurement
from flatbrake.control.registry import is_builtin_kind, kind_tag
from flatbrake.errors import ParameterError
from flatbrake.sim import _kernels as K
from flatbrake.sim.result import SimulationResult, practical_slip
from flatbrake.vehicle.actuator import ACT_STATE, delay_steps, pack_actuator
from flatbrake.vehicle.params import (
    ActuatorParams,
    RequestParams,
    SensorParams,
    SimParams,
)
from flatbrake.vehicle.plant import Plant
from flatbrake.vehicle.registry import PLANTS, is_builtin_plant, make_plant, plant_tag
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tone_wheel import TONE_STATE, tone_wheel_start

__all__ = ["CompileHook", "actuator_lag", "actuator_order", "compile_kernels", "controller_env", "make_plant",
           "set_compile_hook", "simulate", "warm_up"]

#: Simulated time per kernel call when a progress callback is given (s).
_PROGRESS_CHUNK = 0.25

#: ``hook(plant_name, controller_name)`` -> a context manager around a kernel compile.
CompileHook = Callable[[str, str], AbstractContextManager[Any]]
_compile_hook: CompileHook | None = None


def set_compile_hook(hook: CompileHook | None) -> CompileHook | None:
    """Install ``hook`` (None: none), called when a run's kernels must be compiled; returns the previous one.

    Before the first kernel call of a run, :func:`simulate` asks numba whether it has the
    machine code of this (plant, controller kind) specialisation in memory or in its on-disk
    cache (:func:`flatbrake.sim._kernels.will_compile`); if not, it compiles it inside
    ``with hook(plant.name, controller.name):``, so a front end can say what it is doing and
    how long it took. Compiled once, a specialisation is cached on disk (built-in plants and
    controllers) and in memory: later runs do not call the hook.
    """
    global _compile_hook
    previous, _compile_hook = _compile_hook, hook
    return previous


def controller_env(plant: Plant, sim: SimParams, actuator: ActuatorParams,
                   sensors: SensorParams | None = None) -> ControllerEnv:
    """What a controller may know: wheels, sample time, actuator limits and nominal dynamics
    (:func:`actuator_lag`), nominal radii, inertias and static loads, the tone wheel
    (``sensors.teeth``; not the sensors' noise).

    A two-axle plant adds its mass, axle geometry and brake distribution (its ``controller_facts()``).
    """
    facts = plant.controller_facts() if hasattr(plant, "controller_facts") else {}
    j = getattr(plant.params, "inertia", None)
    inertia = (float(j),) * plant.n_wheels if isinstance(j, int | float) and j > 0 else ()
    inertia = tuple(float(v) for v in facts.pop("inertia", inertia))
    return ControllerEnv(n_wheels=plant.n_wheels, wheel_names=plant.wheel_names, dt=sim.dt_control,
                         torque_max=actuator.torque_max, rate_max=actuator.rate_max, radius=plant.radius,
                         static_load=plant.normal_load, teeth=sensors.teeth if sensors is not None else 0,
                         inertia=inertia, actuator_tau=actuator_lag(actuator), actuator_delay=actuator.delay,
                         actuator_order=actuator_order(actuator), **facts)


#: Actuator kinds with a second-order (small-signal) response.
_SECOND_ORDER = ("hydraulic", "servo-valve")


def actuator_order(actuator: ActuatorParams) -> int:
    """Order of the actuator's lag: 2 for the second-order kinds, else 1 (``ideal``: no lag at all)."""
    return 2 if actuator.kind in _SECOND_ORDER else 1


def actuator_lag(actuator: ActuatorParams) -> float:
    """The actuator's nominal first-order lag (s): the ``s`` coefficient of ``1/G(s)``.

    ``lag``: ``tau``; ``hydraulic`` and ``servo-valve`` (small signal):
    ``1/G = 1 + 2 zeta s/omega_n + s^2/omega_n^2``, so ``2 zeta/omega_n``; ``ideal``: 0.
    """
    if actuator.kind == "lag":
        return float(actuator.tau)
    if actuator.kind in _SECOND_ORDER:
        return 2.0 * float(actuator.zeta) / float(actuator.omega_n)
    return 0.0


def _check_inputs(plant: Plant, controller: Controller, v0: float, request: RequestParams, sim: SimParams,
                  actuator: ActuatorParams, sensors: SensorParams, road: Road) -> None:
    for name, obj, cls in (("plant", plant, Plant), ("controller", controller, Controller),
                           ("request", request, RequestParams), ("sim", sim, SimParams),
                           ("actuator", actuator, ActuatorParams), ("sensors", sensors, SensorParams),
                           ("road", road, Road)):
        if not isinstance(obj, cls):
            raise ParameterError(f"{name} must be a {cls.__name__}, got {type(obj).__name__}")
    if PLANTS.get(plant.name) is not type(plant):
        # the kernel dispatches on the registered class's code: an unregistered (sub)class
        # would run another plant's physics
        raise ParameterError(
            f"plant class {type(plant).__name__} is not registered; add it with "
            "flatbrake.vehicle.registry.register_plant"
        )
    if isinstance(v0, bool) or not isinstance(v0, (int, float)) or not math.isfinite(v0):
        raise ParameterError(f"v0 = {v0!r} m/s must be a finite number")
    if not sim.v_stop < v0 <= 150.0:
        raise ParameterError(f"v0 = {v0} m/s is outside the allowed range (sim.v_stop = {sim.v_stop}, 150]")
    env = controller.env
    if env.n_wheels != plant.n_wheels:
        raise ParameterError(f"controller has {env.n_wheels} wheel(s), the plant {plant.n_wheels}")
    if abs(env.dt - sim.dt_control) > 1e-12 * sim.dt_control:
        raise ParameterError(
            f"controller dt = {env.dt} s differs from sim.dt_control = {sim.dt_control} s; "
            "build the env with controller_env(plant, sim, actuator)"
        )


#: ``meta["stop_reason"]`` by the kernel's stop code.
_STOP_REASONS = {K.StopReason.NONE: "t_max", K.StopReason.STANDSTILL: "standstill",
                 K.StopReason.T_MAX: "t_max", K.StopReason.NON_FINITE: "non_finite"}


#: ``IConf.METHOD`` by ``sim.method``.
_METHODS = {"rk4": K.Method.RK4, "adaptive": K.Method.ADAPTIVE}

#: ``IConf.STIFF_METHOD`` by ``sim.stiff_method``.
_STIFF_METHODS = {"ros23": K.StiffMethod.ROS23, "ros34pw2": K.StiffMethod.ROS34PW2}

#: Scale of the adaptive method's absolute tolerance on a tyre-deformation state (m): a
#: deformation of 1e-3 m carries the full friction force (sigma0 of order 1e2-1e3 1/m).
TYRE_STATE_TOLERANCE = 1e-3


def _tolerance_scale(plant: Plant) -> np.ndarray:
    """Per state, the factor on ``sim.atol``: 1, except ``TYRE_STATE_TOLERANCE`` for the tyre deformations."""
    tol = np.ones(plant.n_states)
    tol[list(plant.idx_z)] = TYRE_STATE_TOLERANCE
    return tol


def _table_with_blend_rows(packed: Any, n_wheels: int) -> np.ndarray:
    """The surface table, with one scratch row per wheel for a ramp over the contact length."""
    table = np.ascontiguousarray(packed.table, dtype=float)
    if packed.contact_length > 0.0:
        table = np.ascontiguousarray(np.vstack([table, np.zeros((n_wheels, table.shape[1]))]))
    return table


class _Run:
    """The packed arrays of one run (see :mod:`flatbrake.sim._kernels`)."""

    def __init__(self, plant: Plant, n_out: int, v0: float, request: RequestParams, sim: SimParams,
                 actuator: ActuatorParams, sensors: SensorParams, road: Road) -> None:
        nw, nx = plant.n_wheels, plant.n_states
        dt = sim.dt_plant
        # peak_mu per wheel at its own load (the result's mu_road); the table is load-free
        self.packed = road.pack(plant.tyre, plant.normal_load)
        n_sub = round(sim.dt_control / dt)
        n_max = math.ceil(sim.t_max / dt - 1e-9)
        hold = round(sim.hold_time / dt)
        iconf = K.ICONF.pack(IX=plant.idx_x, IVX=plant.idx_vx, N_WHEELS=nw, N_SUB=n_sub,
                             RECORD_EVERY=sim.record_every, N_STEPS_MAX=n_max, HOLD_STEPS=hold,
                             TEETH=sensors.teeth, MAX_SUBSTEPS=sim.max_substeps,
                             METHOD=_METHODS[sim.method],
                             STIFF_METHOD=_STIFF_METHODS[sim.stiff_method]).astype(np.int64)
        fconf = K.FCONF.pack(DT=dt, DT_CONTROL=sim.dt_control, V_STOP=sim.v_stop,
                             WHEEL_NOISE=sensors.wheel_speed_noise, ACCEL_NOISE=sensors.accel_noise,
                             VX_NOISE=sensors.vx_noise, STIFFNESS_BOUND=sim.stiffness_bound,
                             EDGE_TIMEOUT=sensors.edge_timeout, CONTACT_LENGTH=self.packed.contact_length,
                             RTOL=sim.rtol, ATOL=sim.atol)
        widx = np.array([plant.idx_omega, plant.idx_theta, plant.idx_z], dtype=np.int64)
        self.model = K.Model(
            iconf=iconf, fconf=fconf, pp=np.ascontiguousarray(plant.pack()), widx=widx,
            vel_idx=np.array(plant.idx_velocities, dtype=np.int64),
            table=_table_with_blend_rows(self.packed, nw), seg_start=self.packed.starts,
            seg_surf=self.packed.segment_surface, ap=pack_actuator(actuator, dt),
            req_t=np.array(request.times, dtype=float), req_a=np.array(request.decel, dtype=float),
            offset=np.array(plant.wheel_offset, dtype=float), tol=_tolerance_scale(plant),
            ptag=plant_tag(plant.kind),
        )
        x0 = plant.initial_state(v0)
        nd = max(delay_steps(actuator, dt), 1)
        tone = np.zeros((nw, TONE_STATE.size))
        if sensors.teeth > 0:
            # the wheel was rolling at its initial speed before t = 0
            pitch = 2.0 * math.pi / sensors.teeth
            for w in range(nw):
                tone_wheel_start(tone[w], x0[plant.idx_theta[w]], x0[plant.idx_omega[w]], 0.0, pitch)
        wseg = np.array([int(road.segment_index(x0[plant.idx_x] + off)) for off in plant.wheel_offset],
                        dtype=np.int64)
        self.state = K.State(
            x=x0.copy(), act=np.zeros((nw, ACT_STATE.size)), abuf=np.zeros((nw, nd)), locked=np.zeros(nw),
            tone=tone, meas=np.zeros(int(MeasIndex.OMEGA0) + nw), u_cmd=np.zeros(nw), outs=np.zeros(n_out),
            clock=K.CLOCK.pack().astype(np.int64), fclock=K.FCLOCK.pack(),
            surf=self.packed.segment_surface[wseg].astype(np.int64), work=np.zeros((K.N_WORK, nx)),
            wwork=np.zeros((K.N_WWORK, nw)), wseg=wseg, act0=np.zeros((nw, ACT_STATE.size)),
            abuf0=np.zeros((nw, nd)), mbn=np.zeros((2, n_sub, nw)), jac=np.zeros((nx, nx)),
            lu=np.zeros((nx, nx)), piv=np.zeros(nx, dtype=np.int64),
        )
        n_rec = (n_max + hold) // sim.record_every + 4
        self.rec = K.Rec(t=np.zeros(n_rec), x=np.zeros((n_rec, nx)), w=np.zeros((n_rec, K.N_WREC, nw)),
                         v=np.zeros((n_rec, K.N_VREC)), o=np.zeros((n_rec, n_out)))

    @property
    def status(self) -> int:
        return int(self.state.clock[K.Clock.STATUS])

    @property
    def t(self) -> float:
        return float(self.state.clock[K.Clock.STEP] * self.model.fconf[K.FConf.DT])


def simulate(
    plant: Plant,
    controller: Controller,
    *,
    v0: float,
    request: RequestParams,
    sim: SimParams,
    actuator: ActuatorParams,
    sensors: SensorParams,
    road: Road,
    progress: Callable[[float, float], None] | None = None,
    meta: Mapping[str, Any] | None = None,
    compiled: bool | None = None,
) -> SimulationResult:
    """Simulate a straight-line stop in closed loop.

    Parameters
    ----------
    plant : Plant
        Any registered plant (:mod:`flatbrake.vehicle.registry`), with its tyre model.
    controller : Controller
        Built with an env from :func:`controller_env` (same ``dt_control``, wheel count).
    v0 : float
        Initial speed (m/s), free rolling, in ``(v_stop, 150]``.
    request : RequestParams
        Pedal deceleration request over time.
    sim : SimParams
        Steps, time-out, standstill and recording settings.
    actuator : ActuatorParams
        Brake actuator (one per wheel, identical).
    sensors : SensorParams
        Noise, quantisation, seed.
    road : Road
        Surfaces along the road; their parameters must fit ``plant.tyre.kind``.
    progress : callable, optional
        ``progress(t_done, t_total)`` in simulated seconds, about every 0.25 s and at the end.
    meta : Mapping, optional
        Extra metadata stored in the result (e.g. scenario name).
    compiled : bool, optional
        None: the compiled loop if the controller offers it; False: always the Python loop;
        True: require the compiled loop.

    Returns
    -------
    SimulationResult
    """
    _check_inputs(plant, controller, v0, request, sim, actuator, sensors, road)
    controller.reset()
    cc = controller.compiled() if compiled is not False else None
    if compiled is True and cc is None:
        raise ParameterError(f"controller {controller.name!r} has no compiled path (compiled=True)")
    n_out = len(controller.output_names)
    run = _Run(plant, n_out, float(v0), request, sim, actuator, sensors, road)
    K.seed_noise(int(sensors.seed % 2**32))
    entry = _entry_points(plant, cc)
    compile_kernels(entry, run, cc, plant.name, controller.name)
    if cc is not None:
        _loop_compiled(entry, run, cc, sim, progress)
    else:
        _loop_python(entry, run, controller, plant.n_wheels, sim, progress)
    return _build_result(plant, controller, run, v0, sim, cc is not None, meta)


def _entry_points(plant: Plant, cc: CompiledController | None) -> K.EntryPoints:
    """The kernels of a run: only built-in plants and controllers go into the on-disk cache (see _kernels)."""
    return K.entry_points(is_builtin_plant(plant.kind) and (cc is None or is_builtin_kind(cc.kind)))


def _kernel_calls(entry: K.EntryPoints, run: _Run, cc: CompiledController | None) -> list[tuple[Any, tuple]]:
    """The (dispatcher, example arguments) of the kernels a run calls, typed as the loops pass them."""
    if cc is None:
        return [(entry.sense, (run.model, run.state)), (entry.run_period, (run.model, run.state, run.rec))]
    cparams = np.ascontiguousarray(cc.params, dtype=float)
    cstate = np.array(cc.state0, dtype=float)
    return [(entry.run_compiled, (run.model, run.state, run.rec, kind_tag(cc.kind), cparams, cstate, 1))]


def compile_kernels(entry: K.EntryPoints, run: _Run, cc: CompiledController | None, plant_name: str,
                    controller_name: str) -> bool:
    """Compile (or load from the disk cache) the kernels of a run ahead of its loop; True if numba compiled.

    Only the specialisations numba does not have yet are compiled, inside the compile hook
    (:func:`set_compile_hook`). Nothing runs: the state of ``run`` is untouched.
    """
    pending = [(d, a) for d, a in _kernel_calls(entry, run, cc) if K.will_compile(d, a)]
    if not pending:
        return False
    hook = _compile_hook
    with hook(plant_name, controller_name) if hook is not None else nullcontext():
        for dispatcher, args in pending:
            dispatcher.compile(K.signature_of(dispatcher, args))
    return True


def warm_up(plant: Plant, controller: Controller, *, v0: float, request: RequestParams, sim: SimParams,
            actuator: ActuatorParams, sensors: SensorParams, road: Road) -> bool:
    """Compile (and cache on disk) the kernels :func:`simulate` would use for these inputs, without running.

    Returns True if numba compiled, False if everything was cached already.
    """
    _check_inputs(plant, controller, v0, request, sim, actuator, sensors, road)
    controller.reset()
    cc = controller.compiled()
    run = _Run(plant, len(controller.output_names), float(v0), request, sim, actuator, sensors, road)
    return compile_kernels(_entry_points(plant, cc), run, cc, plant.name, controller.name)


def _loop_compiled(entry: K.EntryPoints, run: _Run, cc: CompiledController, sim: SimParams,
                   progress: Callable[[float, float], None] | None) -> None:
    """The compiled closed loop: one kernel call per progress chunk (the whole run without ``progress``)."""
    total_samples = math.ceil((sim.t_max + sim.hold_time) / sim.dt_control) + 2
    chunk = max(1, round(_PROGRESS_CHUNK / sim.dt_control)) if progress is not None else total_samples
    cparams = np.ascontiguousarray(cc.params, dtype=float)
    cstate = np.array(cc.state0, dtype=float)
    while run.status != K.Status.DONE:
        entry.run_compiled(run.model, run.state, run.rec, kind_tag(cc.kind), cparams, cstate, chunk)
        if progress is not None:
            progress(min(run.t, sim.t_max), sim.t_max)


def _loop_python(entry: K.EntryPoints, run: _Run, controller: Controller, nw: int, sim: SimParams,
                 progress: Callable[[float, float], None] | None) -> None:
    """The Python loop: per sample, sensors (numba), the controller's ``step`` (Python), the plant (numba)."""
    meas_vec, u_cmd, outs = run.state.meas, run.state.u_cmd, run.state.outs
    fclock = run.state.fclock
    next_report = _PROGRESS_CHUNK
    while run.status != K.Status.DONE:
        entry.sense(run.model, run.state)
        meas = Measurement.from_array(meas_vec, nw)
        u_cmd[:] = controller.step(meas, float(fclock[K.FClock.REQUEST]))
        outs[:] = controller.outputs()
        entry.run_period(run.model, run.state, run.rec)
        if progress is not None and run.t >= next_report:
            progress(min(run.t, sim.t_max), sim.t_max)
            next_report += _PROGRESS_CHUNK
    if progress is not None:
        progress(min(run.t, sim.t_max), sim.t_max)


def _build_result(plant: Plant, controller: Controller, run: _Run, v0: float, sim: SimParams,
                  was_compiled: bool, meta: Mapping[str, Any] | None) -> SimulationResult:
    rec_t, rec_x, rec_w, rec_v, rec_o = run.rec.t, run.rec.x, run.rec.w, run.rec.v, run.rec.o
    n = int(run.state.clock[K.Clock.N_REC])
    t = rec_t[:n].copy()
    xs = rec_x[:n]
    re = np.array(plant.radius)
    omega = xs[:, list(plant.idx_omega)]
    vx = xs[:, plant.idx_vx].copy()
    wheel_speed = omega * re
    surf_idx = rec_w[:n, K.WRec.SURFACE, :].astype(np.int64)
    wheels = {
        "omega": omega.copy(),
        "wheel_speed": wheel_speed,
        "slip": practical_slip(vx[:, None], wheel_speed),
        "brake_torque": rec_w[:n, K.WRec.BRAKE_TORQUE, :].copy(),
        "torque_request": rec_w[:n, K.WRec.TORQUE_REQUEST, :].copy(),
        "z": xs[:, list(plant.idx_z)].copy(),
        "mu_road": run.packed.peak_mu[surf_idx, np.arange(plant.n_wheels)],
        "fn": rec_w[:n, K.WRec.FN, :].copy(),
        "brake_force": rec_w[:n, K.WRec.BRAKE_FORCE, :].copy(),
        "omega_meas": rec_w[:n, K.WRec.OMEGA_MEAS, :].copy(),
        "slip_velocity": vx[:, None] - wheel_speed,
        "wheel_torque": rec_w[:n, K.WRec.WHEEL_TORQUE, :].copy(),
        "locked": rec_w[:n, K.WRec.LOCKED, :].copy(),
    }
    vehicle = {
        "x": xs[:, plant.idx_x].copy(),
        "vx": vx,
        "decel": rec_v[:n, K.VRec.DECEL].copy(),
        "decel_request": rec_v[:n, K.VRec.DECEL_REQUEST].copy(),
        "ax_meas": rec_v[:n, K.VRec.AX_MEAS].copy(),
        "vx_meas": rec_v[:n, K.VRec.VX_MEAS].copy(),
    }
    for name in getattr(plant, "vehicle_states", ()):  # e.g. the half car's pitch, pitch_rate, heave
        vehicle[name.lower()] = xs[:, plant.STATE.position(name)].copy()
    for k, name in enumerate(controller.output_names):
        vehicle[name] = rec_o[:n, k].copy()
    states = {name: xs[:, j].copy() for j, name in enumerate(plant.state_names)}
    reason = int(run.state.clock[K.Clock.STOP_REASON])
    core = {
        "n_wheels": plant.n_wheels,
        "wheel_names": plant.wheel_names,
        "radius": plant.radius,
        "dt_plant": sim.dt_plant,
        "dt_control": sim.dt_control,
        "v0": float(v0),
        "stop_reason": _STOP_REASONS[reason],
        "stop_time": float(run.state.fclock[K.FClock.T_STOP]),
        "plant": plant.name,
        "tyre": plant.tyre.kind,
        "controller": controller.name,
        "compiled": was_compiled,
        "surfaces": run.packed.names,
        "rk4_steps": int(run.state.clock[K.Clock.RK4_STEPS]),
        "max_substeps": int(run.state.clock[K.Clock.MAX_SUB]),
        "method": sim.method,
        "lock_time": float(run.state.fclock[K.FClock.T_LOCK]),
        "rhs_evals": int(run.state.clock[K.Clock.RHS_EVALS]),
        "steps_accepted": int(run.state.clock[K.Clock.STEPS_OK]),
        "steps_rejected": int(run.state.clock[K.Clock.STEPS_REJECTED]),
    }
    return SimulationResult(t=t, vehicle=vehicle, wheels=wheels, meta={**dict(meta or {}), **core},
                            states=states)
