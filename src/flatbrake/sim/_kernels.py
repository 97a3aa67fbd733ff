"""Compiled (numba) kernels of the simulator: plant step, sensors, closed loop.

Private: :mod:`flatbrake.sim.simulator` builds the arrays and calls these. Everything a
run changes lives in the arrays of the *state* tuple, so a run can be resumed in chunks
(progress bars) and the Python-controller path shares every line of plant code with the
compiled closed loop.

Named tuples passed to the entry points (built by ``simulator._Run``):

:class:`Model` (read only)
    configuration, packed plant / road / actuator / request, and ``ptag``: the plant's
    compile-time tag (:func:`flatbrake.vehicle.registry.plant_tag`), so the kernels are
    specialised per plant;
:class:`State` (mutated)
    plant, actuator and sensor states, the controller's command and outputs, clocks, scratch;
:class:`Rec` (written)
    the recorded samples.

The packed vectors are declared once as :class:`~flatbrake.layout.Layout` s (``ICONF``,
``FCONF``, ``CLOCK``, ``FCLOCK``, ``WREC``, ``VREC``, ``WORK``, ``WWORK``); the kernels read
them by their index enums. The inner loop allocates nothing: all scratch space is in
``work``/``wwork``.

Stiffness: every plant step is split into ``n = ceil(rate h / stiffness_bound)`` RK4
sub-steps, ``rate`` the plant's bound on its fastest eigenvalue at the step start
(:func:`~flatbrake.vehicle.registry.rate_by_tag`); ``n = 1`` wherever RK4 at ``h`` is
comfortably stable (dry and wet roads), so those runs are unchanged. See ``docs/simulator.md``.

Cache: the entry points are ``cache=True``. numba keys its on-disk cache on this file
only, not on the modules whose functions it compiles in (plants, tyre laws, actuator,
controllers), so :func:`refresh_cache` drops a stale cache when any of them changed. A
plant or controller registered at run time gets a kernel code that another session may
give to other code: runs with one use the uncached twins (:func:`entry_points`).
"""

from __future__ import annotations

import math
from enum import IntEnum
from pathlib import Path
from typing import Any, NamedTuple

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic, register_jitable

from flatbrake.control.base import MeasIndex
from flatbrake.control.registry import step_by_tag
from flatbrake.disk_cache import source_fingerprint
from flatbrake.layout import Layout, Slot
from flatbrake.vehicle.actuator import ActParam, ActState, actuator_update
from flatbrake.vehicle.plant import WHEEL_OUTPUTS
from flatbrake.vehicle.registry import rate_by_tag, rhs_by_tag
from flatbrake.vehicle.road import contact_blend, wheel_surfaces
from flatbrake.vehicle.tone_wheel import tone_wheel_edges, tone_wheel_speed

__all__ = [
    "CLOCK",
    "FCLOCK",
    "FCONF",
    "ICONF",
    "VREC",
    "WREC",
    "Clock",
    "EntryPoints",
    "FClock",
    "FConf",
    "IConf",
    "Model",
    "Rec",
    "State",
    "Status",
    "StopReason",
    "VRec",
    "WRec",
    "entry_points",
    "refresh_cache",
    "run_compiled",
    "run_period",
    "seed_noise",
    "sense",
    "signature_of",
    "will_compile",
]

#: Integer configuration of a run.
ICONF = Layout("integer run configuration", [
    Slot("IX", "-", 0, "state index of the travelled distance"),
    Slot("IVX", "-", 0, "state index of the vehicle speed"),
    Slot("N_WHEELS", "-", 1, "wheels of the plant"),
    Slot("N_SUB", "-", 1, "plant steps per controller sample"),
    Slot("RECORD_EVERY", "-", 1, "record every this many plant steps"),
    Slot("N_STEPS_MAX", "-", 0, "plant steps until t_max"),
    Slot("HOLD_STEPS", "-", 0, "plant steps held at standstill"),
    Slot("TEETH", "-", 0, "tone-wheel teeth (0: ideal wheel speed)"),
    Slot("MAX_SUBSTEPS", "-", 1, "cap of RK4 sub-steps per plant step"),
    Slot("METHOD", "-", 0, "Method: 0 fixed-step RK4, 1 adaptive Bogacki-Shampine 3(2)"),
    Slot("STIFF_METHOD", "-", 0, "StiffMethod of the adaptive method's stiff tyre mode"),
], enum="IConf")
IConf = ICONF.index

#: Float configuration of a run.
FCONF = Layout("float run configuration", [
    Slot("DT", "s", 0.0, "plant step"),
    Slot("DT_CONTROL", "s", 0.0, "controller sample time"),
    Slot("V_STOP", "m/s", 0.0, "standstill speed"),
    Slot("WHEEL_NOISE", "rad/s", 0.0, "std of the wheel-speed noise"),
    Slot("ACCEL_NOISE", "m/s^2", 0.0, "std of the accelerometer noise"),
    Slot("VX_NOISE", "m/s", 0.0, "std of the vehicle-speed noise"),
    Slot("STIFFNESS_BOUND", "-", 0.0, "largest rate * sub-step of RK4"),
    Slot("EDGE_TIMEOUT", "s", 0.0, "tone wheel: no edge for this long reads 0"),
    Slot("CONTACT_LENGTH", "m", 0.0, "the road's friction ramps over this length at a boundary (0: a step)"),
    Slot("RTOL", "-", 1e-6, "adaptive: relative tolerance of the local error"),
    Slot("ATOL", "-", 1e-6, "adaptive: absolute tolerance (times the state's tolerance scale)"),
    Slot("STIFF_SWITCH", "-", 1.0, "adaptive: linearly implicit steps where explicit ones would cost this "
                                   "many times more evaluations (inf: never)"),
], enum="FConf")
FConf = FCONF.index

#: Integer run state.
CLOCK = Layout("integer run state", [
    Slot("STEP", "-", 0, "plant steps done"),
    Slot("N_REC", "-", 0, "samples recorded"),
    Slot("STATUS", "-", 0, "Status"),
    Slot("STOP_REASON", "-", 0, "StopReason"),
    Slot("HOLD_LEFT", "-", 0, "plant steps left at standstill"),
    Slot("RK4_STEPS", "-", 0, "RK4 sub-steps taken (lock-event splits included)"),
    Slot("MAX_SUB", "-", 0, "most sub-steps in one plant step"),
    Slot("RHS_EVALS", "-", 0, "right-hand-side evaluations of the plant"),
    Slot("STEPS_OK", "-", 0, "adaptive: accepted steps (event re-steps included)"),
    Slot("STEPS_REJECTED", "-", 0, "adaptive: steps rejected by the error test"),
    Slot("K4_VALID", "-", 0, "adaptive: work[K4] holds f(x) under the applied torque"),
    Slot("JAC_AGE", "-", -1, "adaptive: samples since the Jacobian was taken (-1: none, or a mode changed)"),
], enum="Clock")
Clock = CLOCK.index

#: Float run state.
FCLOCK = Layout("float run state", [
    Slot("T_STOP", "s", math.nan, "time of the standstill (NaN before)"),
    Slot("REQUEST", "m/s^2", 0.0, "pedal request at the current controller sample"),
    Slot("H_NEXT", "s", 0.0, "adaptive: step size proposed by the error control (0: start with dt_plant)"),
    Slot("T_LOCK", "s", math.nan, "first instant a wheel entered the locked mode (NaN before)"),
    Slot("RATE", "1/s", 0.0, "adaptive: the plant's rate bound, refreshed per sample and after events"),
    Slot("STIFF", "-", 0.0, "adaptive: 1 while the linearly implicit step is used"),
    Slot("LU_HD", "s", 0.0, "adaptive: h d of the LU factors in ``lu`` (0: none for the current Jacobian)"),
], enum="FClock")
FClock = FCLOCK.index


class Status(IntEnum):
    RUNNING = 0
    HOLD = 1
    DONE = 2


class Method(IntEnum):
    RK4 = 0
    ADAPTIVE = 1


class StiffMethod(IntEnum):
    ROS23 = 0
    ROS34PW2 = 1


class StopReason(IntEnum):
    NONE = 0
    STANDSTILL = 1
    T_MAX = 2
    NON_FINITE = 3


#: Recorded per-wheel quantities (middle axis of ``rec.w``): the plant's outputs (brake force
#: and wheel torque 0 at standstill), then actuator, controller and sensor quantities.
WREC = Layout("recorded wheel quantities", [
    *WHEEL_OUTPUTS.slots,
    Slot("BRAKE_TORQUE", "N m", 0.0, "applied brake torque"),
    Slot("TORQUE_REQUEST", "N m", 0.0, "controller's torque command"),
    Slot("OMEGA_MEAS", "rad/s", 0.0, "measured wheel speed"),
    Slot("LOCKED", "-", 0.0, "1 in the locked mode"),
    Slot("SURFACE", "-", 0.0, "row of the surface table under the wheel"),
], enum="WRec")
WRec = WREC.index

#: Recorded vehicle quantities (columns of ``rec.v``).
VREC = Layout("recorded vehicle quantities", [
    Slot("DECEL", "m/s^2", 0.0, "deceleration -dvx/dt (0 at standstill)"),
    Slot("DECEL_REQUEST", "m/s^2", 0.0, "pedal request"),
    Slot("AX_MEAS", "m/s^2", 0.0, "measured acceleration"),
    Slot("VX_MEAS", "m/s", 0.0, "measured vehicle speed"),
], enum="VRec")
VRec = VREC.index

#: Rows of the state-sized scratch ``work``.
WORK = Layout("state scratch rows", [
    Slot("K1", doc="RK4 stage 1 (k1 of the step start, kept across the step)"),
    Slot("K2", doc="RK4 stage 2; also the derivative at a stop or at t_max"),
    Slot("K3", doc="RK4 stage 3"),
    Slot("K4", doc="RK4 stage 4; also the derivative at a sensor sample"),
    Slot("X_TMP", doc="stage state"),
    Slot("X_START", doc="sub-step start"),
    Slot("X_END", doc="sub-step end"),
    Slot("X_OLD", doc="state at the plant-step start"),
    Slot("SPARE", doc="unused"),
    Slot("X_DENSE", doc="adaptive: state from the dense output"),
    Slot("K_DENSE", doc="adaptive: derivative at the dense-output state"),
], enum="Work")
Work = WORK.index

#: Rows of the wheel-sized scratch ``wwork``.
WWORK = Layout("wheel scratch rows", [
    Slot("MB_START", "N m", doc="brake torque at the step start"),
    Slot("MB_END", "N m", doc="brake torque at the step end"),
    Slot("MB_STAGE", "N m", doc="brake torque at the current RK4 stage"),
    Slot("FB", "N", doc="brake force of the last rhs evaluation"),
    Slot("FN", "N", doc="normal load of the last rhs evaluation"),
    Slot("TQ", "N m", doc="wheel torque of the last rhs evaluation"),
    Slot("SPARE", doc="unused"),
    Slot("TQ_START", "N m", doc="adaptive: wheel torque at the step start"),
    Slot("FB_SAVE", "N", doc="adaptive: FB of the step end, kept across a dense-output evaluation"),
    Slot("FN_SAVE", "N", doc="adaptive: FN of the step end"),
    Slot("TQ_SAVE", "N m", doc="adaptive: TQ of the step end"),
    Slot("SURF_PREV", "-", doc="adaptive: table row under each wheel at the last step start"),
], enum="WWork")
WWork = WWORK.index

N_WREC = WREC.size
N_VREC = VREC.size
N_WORK = WORK.size
N_WWORK = WWORK.size


class Model(NamedTuple):
    """What a run reads (never written by the kernels)."""

    iconf: Any  #: ICONF (int64)
    fconf: Any  #: FCONF
    pp: Any  #: packed plant parameters (the plant's PARAM)
    widx: Any  #: (3, n_wheels) int64: state index of each wheel's speed, angle, tyre state
    vel_idx: Any  #: states set to 0 at standstill
    table: Any  #: (n_surfaces [+ n_wheels], N_TYRE_PARAMS) packed surfaces [+ the wheels' blended rows,
    #: the one exception to "read only": written by contact_blend]
    seg_start: Any  #: road segment starts (m)
    seg_surf: Any  #: table row of each segment
    ap: Any  #: packed actuator (ACT_PARAM)
    req_t: Any  #: pedal request breakpoint times (s)
    req_a: Any  #: pedal request (m/s^2)
    offset: Any  #: wheel offsets ahead of the reference point (m)
    tol: Any  #: per state: scale of the absolute tolerance (adaptive method)
    ptag: Any  #: the plant's compile-time tag (plant_tag)


class State(NamedTuple):
    """What a run changes."""

    x: Any  #: plant state
    act: Any  #: (n_wheels, ACT_STATE) actuator states
    abuf: Any  #: (n_wheels, n_delay) actuator delay buffers
    locked: Any  #: 1.0 per wheel in the locked mode
    tone: Any  #: (n_wheels, TONE_STATE) tone-wheel states
    meas: Any  #: measurement vector (MeasIndex)
    u_cmd: Any  #: controller torque command per wheel (N m)
    outs: Any  #: controller outputs
    clock: Any  #: CLOCK (int64)
    fclock: Any  #: FCLOCK
    surf: Any  #: table row under each wheel
    work: Any  #: WORK rows x n_states
    wwork: Any  #: WWORK rows x n_wheels
    wseg: Any  #: road segment of each wheel
    act0: Any  #: actuator states at the start of the controller sample (adaptive method)
    abuf0: Any  #: actuator delay buffers at the start of the sample (adaptive method)
    mbn: Any  #: (2, n_sub, n_wheels) applied torque at the start and end of each plant step of the sample
    jac: Any  #: (n_states, n_states) Jacobian of the plant (adaptive method, stiff mode)
    lu: Any  #: (n_states, n_states) LU factors of the Rosenbrock matrix
    piv: Any  #: (n_states,) int64 pivots


class Rec(NamedTuple):
    """The recorded samples."""

    t: Any  #: (n,) time (s)
    x: Any  #: (n, n_states)
    w: Any  #: (n, WREC, n_wheels)
    v: Any  #: (n, VREC)
    o: Any  #: (n, n_outputs) controller outputs


_TWO_PI = 2.0 * math.pi


# -- unmanaged views ------------------------------------------------------------------------
@intrinsic
def _data_pointer(typingctx: Any, arr: Any) -> Any:
    """Data pointer of an array (no reference taken)."""
    if not isinstance(arr, types.Array):
        return None
    sig = types.CPointer(arr.dtype)(arr)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return context.make_array(signature.args[0])(context, builder, args[0]).data

    return sig, codegen


@register_jitable
def _unmanaged(a: Any) -> Any:
    """A view of the C-contiguous array ``a`` without a reference count.

    Why: numba increments and decrements (atomically) the reference count of every array
    argument of every call; with a dozen arrays per call that costs more than the physics.
    The entry points convert their arrays once; the views never outlive the call, and the
    caller (Python) holds the arrays.
    """
    return numba.carray(_data_pointer(a), a.shape)


@register_jitable
def _unmanaged_tuples(model: Any, state: Any, rec: Any) -> Any:
    u = _unmanaged
    m = Model(u(model.iconf), u(model.fconf), u(model.pp), u(model.widx), u(model.vel_idx), u(model.table),
              u(model.seg_start), u(model.seg_surf), u(model.ap), u(model.req_t), u(model.req_a),
              u(model.offset), u(model.tol), model.ptag)
    s = State(u(state.x), u(state.act), u(state.abuf), u(state.locked), u(state.tone), u(state.meas),
              u(state.u_cmd), u(state.outs), u(state.clock), u(state.fclock), u(state.surf), u(state.work),
              u(state.wwork), u(state.wseg), u(state.act0), u(state.abuf0), u(state.mbn), u(state.jac),
              u(state.lu), u(state.piv))
    r = Rec(u(rec.t), u(rec.x), u(rec.w), u(rec.v), u(rec.o))
    return m, s, r


@register_jitable
def n_substeps(rate: float, h: float, bound: float, n_max: int) -> int:
    """RK4 sub-steps for one plant step: ``ceil(rate h / bound)``, at least 1, at most ``n_max``."""
    r = rate * h / bound
    if not r > 1.0:  # also catches NaN
        return 1
    if r >= n_max:
        return n_max
    return math.ceil(r)


@register_jitable
def _eval(ptag: Any, pp: Any, x: Any, mb: Any, locked: Any, table: Any, surf: Any,
          dx: Any, fb: Any, fn: Any, tq: Any) -> None:
    """Right-hand side outside the RK4 stages (one shared, not inlined, copy)."""
    rhs_by_tag(ptag, pp, x, mb, locked, table, surf, dx, fb, fn, tq)


@register_jitable
def request_at(t: float, times: Any, decel: Any) -> float:
    """Piecewise-linear pedal request, right-continuous at steps (two equal times)."""
    n = times.shape[0]
    if t < times[0]:
        return decel[0]
    i = n - 1
    while i > 0 and times[i] > t:
        i -= 1
    if i == n - 1:
        return decel[n - 1]
    return decel[i] + (decel[i + 1] - decel[i]) * (t - times[i]) / (times[i + 1] - times[i])


@register_jitable
def _rk4(ptag: Any, pp: Any, table: Any, surf: Any, locked: Any, x0: Any, sa: float, sb: float, h_full: float,
         have_k1: bool, work: Any, wwork: Any, out: Any) -> int:
    """Classical RK4 from fraction ``sa`` to ``sb`` of the current plant step into ``out``.

    The brake torque is interpolated linearly between ``wwork[WWork.MB_START]`` (start of the step)
    and ``wwork[WWork.MB_END]`` (end). ``work[Work.K1]`` must hold k1 when ``have_k1``.
    Returns the right-hand-side evaluations (3 or 4).
    """
    nx = x0.shape[0]
    nw = locked.shape[0]
    h = (sb - sa) * h_full
    ma, me, ms = wwork[WWork.MB_START], wwork[WWork.MB_END], wwork[WWork.MB_STAGE]
    fb, fn, tq = wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ]
    xt = work[Work.X_TMP]
    for stage in range(4):
        if stage == 0:
            if have_k1:
                continue
            s = sa
            for i in range(nx):
                xt[i] = x0[i]
        elif stage < 3:
            s = 0.5 * (sa + sb)
            kp = work[Work.K1 + stage - 1]
            for i in range(nx):
                xt[i] = x0[i] + 0.5 * h * kp[i]
        else:
            s = sb
            kp = work[Work.K3]
            for i in range(nx):
                xt[i] = x0[i] + h * kp[i]
        for w in range(nw):
            ms[w] = ma[w] + s * (me[w] - ma[w])
        rhs_by_tag(ptag, pp, xt, ms, locked, table, surf, work[Work.K1 + stage], fb, fn, tq)
    k1, k2, k3, k4 = work[Work.K1], work[Work.K2], work[Work.K3], work[Work.K4]
    for i in range(nx):
        out[i] = x0[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    return 3 if have_k1 else 4


@register_jitable
def _integrate(ptag: Any, pp: Any, table: Any, surf: Any, locked: Any, widx: Any, x: Any, h: float,
               n_sub: int, work: Any, wwork: Any) -> tuple[int, int, float]:
    """One plant step of the hybrid system in ``n_sub`` RK4 sub-steps; returns the RK4 steps taken,
    the right-hand-side evaluations and the fraction of the step where a wheel first locked (-1: none).

    k1 of the step start must already be in ``work[Work.K1]``. A free wheel whose speed would
    cross zero in a sub-step is stopped at the crossing: the sub-step is split at the
    secant estimate of the crossing fraction, the speed set to exactly 0 and the wheel put
    in the locked mode for the rest of the step. With ``n_sub = 1`` this is exactly the
    single RK4 step.
    """
    nx = x.shape[0]
    nw = locked.shape[0]
    x0, x1 = work[Work.X_START], work[Work.X_END]
    for i in range(nx):
        x0[i] = x[i]
    have_k1 = True
    n_rk4 = 0
    n_ev = 0
    s_lock = -1.0
    for k in range(n_sub):
        s = k / n_sub
        s_end = 1.0 if k == n_sub - 1 else (k + 1) / n_sub
        done = False
        for _attempt in range(2 * nw + 2):
            n_ev += _rk4(ptag, pp, table, surf, locked, x0, s, s_end, h, have_k1, work, wwork, x1)
            n_rk4 += 1
            have_k1 = True  # work[Work.K1] now holds k1 at (x0, s)
            hit = -1
            th_min = 2.0
            for w in range(nw):
                j = widx[0, w]
                if locked[w] == 0.0 and x1[j] < 0.0:
                    o0 = x0[j]
                    th = o0 / (o0 - x1[j]) if o0 > 0.0 else 0.0
                    if th < th_min:
                        th_min = th
                        hit = w
            if hit < 0:
                for i in range(nx):
                    x0[i] = x1[i]
                done = True
                break
            s_hit = s + th_min * (s_end - s)
            if s_hit > s:
                n_ev += _rk4(ptag, pp, table, surf, locked, x0, s, s_hit, h, True, work, wwork, x1)
                n_rk4 += 1
                for i in range(nx):
                    x0[i] = x1[i]
            x0[widx[0, hit]] = 0.0
            locked[hit] = 1.0
            if s_lock < 0.0:
                s_lock = s_hit
            s = s_hit
            have_k1 = False
        if not done:
            # Not reached for n_wheels crossings per sub-step; keep the constraint anyway.
            for i in range(nx):
                x0[i] = x1[i]
            for w in range(nw):
                if x0[widx[0, w]] < 0.0:
                    x0[widx[0, w]] = 0.0
                    locked[w] = 1.0
        have_k1 = False
    for i in range(nx):
        x[i] = x0[i]
    return n_rk4, n_ev, s_lock


# -- bookkeeping ----------------------------------------------------------------------------
@register_jitable
def _record(model: Any, state: Any, rec: Any, t: float, x: Any, dvx: float, mb: Any, moving: bool) -> None:
    """Store one sample; per-wheel forces come from ``wwork`` (the last rhs evaluation)."""
    iconf, req_t, req_a = model.iconf, model.req_t, model.req_a
    locked, meas, u_cmd, outs, clock = state.locked, state.meas, state.u_cmd, state.outs, state.clock
    wwork = state.wwork
    rec_t, rec_x, rec_w, rec_v, rec_o = rec.t, rec.x, rec.w, rec.v, rec.o
    n = clock[Clock.N_REC]
    if n >= rec_t.shape[0]:
        return
    rec_t[n] = t
    for i in range(x.shape[0]):
        rec_x[n, i] = x[i]
    for w in range(iconf[IConf.N_WHEELS]):
        rec_w[n, WRec.BRAKE_FORCE, w] = wwork[WWork.FB, w] if moving else 0.0
        rec_w[n, WRec.FN, w] = wwork[WWork.FN, w]
        rec_w[n, WRec.WHEEL_TORQUE, w] = wwork[WWork.TQ, w] if moving else 0.0
        rec_w[n, WRec.BRAKE_TORQUE, w] = mb[w]
        rec_w[n, WRec.TORQUE_REQUEST, w] = u_cmd[w]
        rec_w[n, WRec.OMEGA_MEAS, w] = meas[MeasIndex.OMEGA0 + w]
        rec_w[n, WRec.LOCKED, w] = locked[w]
        rec_w[n, WRec.SURFACE, w] = model.seg_surf[state.wseg[w]]  # the surface at the contact centre
    rec_v[n, VRec.DECEL] = -dvx if moving else 0.0
    rec_v[n, VRec.DECEL_REQUEST] = request_at(t, req_t, req_a)
    rec_v[n, VRec.AX_MEAS] = meas[MeasIndex.AX]
    rec_v[n, VRec.VX_MEAS] = meas[MeasIndex.VX]
    for k in range(outs.shape[0]):
        rec_o[n, k] = outs[k]
    clock[Clock.N_REC] = n + 1


@register_jitable
def _standstill(vel_idx: Any, x: Any, locked: Any) -> None:
    """Hold the vehicle: velocities 0, wheels locked."""
    for j in vel_idx:
        x[j] = 0.0
    for w in range(locked.shape[0]):
        locked[w] = 1.0


@register_jitable
def _hold_step(model: Any, state: Any, rec: Any, i: int, record_now: bool) -> None:
    """Plant step ``i`` at standstill: the state is frozen, time and the records advance."""
    clock, wwork, dt = state.clock, state.wwork, model.fconf[FConf.DT]
    if record_now:
        _record(model, state, rec, i * dt, state.x, 0.0, wwork[WWork.MB_START], False)
    clock[Clock.STEP] = i + 1
    clock[Clock.HOLD_LEFT] -= 1
    if clock[Clock.HOLD_LEFT] <= 0:
        _record(model, state, rec, (i + 1) * dt, state.x, 0.0, wwork[WWork.MB_END], False)
        clock[Clock.STATUS] = Status.DONE


@register_jitable
def _stop(model: Any, state: Any, rec: Any, t: float, th: float) -> None:
    """The standstill at ``t + th dt`` (the state already interpolated there): record it, then hold or end."""
    iconf, x, locked, work, wwork = model.iconf, state.x, state.locked, state.work, state.wwork
    ma, me, ms = wwork[WWork.MB_START], wwork[WWork.MB_END], wwork[WWork.MB_STAGE]
    dt = model.fconf[FConf.DT]
    for w in range(iconf[IConf.N_WHEELS]):
        ms[w] = ma[w] + th * (me[w] - ma[w])
    _eval(model.ptag, model.pp, x, ms, locked, model.table, state.surf, work[Work.K2], wwork[WWork.FB],
          wwork[WWork.FN], wwork[WWork.TQ])
    state.clock[Clock.RHS_EVALS] += 1
    _record(model, state, rec, t + th * dt, x, work[Work.K2][iconf[IConf.IVX]], ms, True)
    state.fclock[FClock.T_STOP] = t + th * dt
    state.clock[Clock.STOP_REASON] = StopReason.STANDSTILL
    _standstill(model.vel_idx, x, locked)
    if iconf[IConf.HOLD_STEPS] > 0:
        state.clock[Clock.STATUS] = Status.HOLD
        state.clock[Clock.HOLD_LEFT] = iconf[IConf.HOLD_STEPS]
    else:
        state.clock[Clock.STATUS] = Status.DONE


@register_jitable
def _time_out(model: Any, state: Any, rec: Any, i: int) -> None:
    """Step ``i`` was the last before ``t_max``: record its end and stop the run."""
    x, work, wwork = state.x, state.work, state.wwork
    me = wwork[WWork.MB_END]
    _eval(model.ptag, model.pp, x, me, state.locked, model.table, state.surf, work[Work.K2], wwork[WWork.FB],
          wwork[WWork.FN], wwork[WWork.TQ])
    state.clock[Clock.RHS_EVALS] += 1
    _record(model, state, rec, (i + 1) * model.fconf[FConf.DT], x, work[Work.K2][model.iconf[IConf.IVX]], me,
            True)
    state.clock[Clock.STOP_REASON] = StopReason.T_MAX
    state.clock[Clock.STATUS] = Status.DONE


@register_jitable
def _finite(x: Any) -> bool:
    """Whether every entry of the state is finite."""
    for j in range(x.shape[0]):
        if not math.isfinite(x[j]):
            return False
    return True


@register_jitable
def _diverged(model: Any, state: Any, rec: Any, i: int) -> None:
    """Step ``i`` left a non-finite state (the integration diverged): record it and end the run."""
    _record(model, state, rec, (i + 1) * model.fconf[FConf.DT], state.x, math.nan,
            state.wwork[WWork.MB_END], True)
    state.clock[Clock.STOP_REASON] = StopReason.NON_FINITE
    state.clock[Clock.STATUS] = Status.DONE


@register_jitable(inline="always")
def _blend_at(model: Any, state: Any, xpos: float) -> None:
    """The wheels' friction rows at the travelled distance ``xpos``: each wheel's segment row (the
    segments as :func:`wheel_surfaces` last set them), blended where a contact patch straddles a
    road boundary (:func:`contact_blend`). A no-op without a contact length or on one-segment roads."""
    if model.fconf[FConf.CONTACT_LENGTH] > 0.0 and model.seg_start.shape[0] > 1:
        surf = state.surf
        for w in range(surf.shape[0]):
            surf[w] = model.seg_surf[state.wseg[w]]
        contact_blend(xpos, model.offset, model.seg_start, model.seg_surf, state.wseg, surf, model.table,
                      model.fconf[FConf.CONTACT_LENGTH], model.table.shape[0] - surf.shape[0])


@register_jitable
def _plant_steps(model: Any, state: Any, rec: Any, n: int) -> None:
    """Advance the run by up to ``n`` plant steps under the held controller torque.

    Per step: actuator, surface under each wheel, lock release, k1 (recorded every
    ``record_every`` steps), stiffness -> sub-steps, RK4 with lock events, tone-wheel
    edges, standstill / time-out logic.
    """
    iconf, fconf, pp, widx, table = model.iconf, model.fconf, model.pp, model.widx, model.table
    seg_start, seg_surf, ap, offset = model.seg_start, model.seg_surf, model.ap, model.offset
    ptag = model.ptag
    x, ast, abuf, locked, tone = state.x, state.act, state.abuf, state.locked, state.tone
    u_cmd, clock, surf = state.u_cmd, state.clock, state.surf
    work, wwork, wseg = state.work, state.wwork, state.wseg
    teeth = iconf[IConf.TEETH]
    pitch = _TWO_PI / teeth if teeth > 0 else 1.0
    nw = iconf[IConf.N_WHEELS]
    nx = x.shape[0]
    dt = fconf[FConf.DT]
    ivx = iconf[IConf.IVX]
    vstop = fconf[FConf.V_STOP]
    ma, me = wwork[WWork.MB_START], wwork[WWork.MB_END]
    fb, fn, tq = wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ]
    k1, xold = work[Work.K1], work[Work.X_OLD]
    for _ in range(n):
        if clock[Clock.STATUS] == Status.DONE:
            return
        i = clock[Clock.STEP]
        t = i * dt
        for w in range(nw):
            a, b = actuator_update(ap, ast[w], abuf[w], u_cmd[w])
            ma[w] = a
            me[w] = b
        record_now = i % iconf[IConf.RECORD_EVERY] == 0
        if clock[Clock.STATUS] == Status.HOLD:
            _hold_step(model, state, rec, i, record_now)
            continue
        wheel_surfaces(x[iconf[IConf.IX]], offset, seg_start, seg_surf, wseg, surf)
        _blend_at(model, state, x[iconf[IConf.IX]])
        _eval(ptag, pp, x, ma, locked, table, surf, k1, fb, fn, tq)
        clock[Clock.RHS_EVALS] += 1
        released = False
        for w in range(nw):
            if locked[w] != 0.0 and tq[w] > ma[w]:
                locked[w] = 0.0
                released = True
        if released:
            _eval(ptag, pp, x, ma, locked, table, surf, k1, fb, fn, tq)
            clock[Clock.RHS_EVALS] += 1
        if record_now:
            _record(model, state, rec, t, x, k1[ivx], ma, True)
        for j in range(nx):
            xold[j] = x[j]
        rate = rate_by_tag(ptag, pp, x, locked, table, surf, fconf[FConf.STIFFNESS_BOUND] / dt)
        n_sub = n_substeps(rate, dt, fconf[FConf.STIFFNESS_BOUND], iconf[IConf.MAX_SUBSTEPS])
        n_rk4, n_ev, s_lock = _integrate(ptag, pp, table, surf, locked, widx, x, dt, n_sub, work, wwork)
        clock[Clock.RK4_STEPS] += n_rk4
        clock[Clock.RHS_EVALS] += n_ev
        if s_lock >= 0.0 and math.isnan(state.fclock[FClock.T_LOCK]):
            state.fclock[FClock.T_LOCK] = t + s_lock * dt
        if n_sub > clock[Clock.MAX_SUB]:
            clock[Clock.MAX_SUB] = n_sub
        clock[Clock.STEP] = i + 1
        if not _finite(x):
            _diverged(model, state, rec, i)
            return
        stopping = x[ivx] < vstop
        th = (xold[ivx] - vstop) / (xold[ivx] - x[ivx]) if stopping else 1.0
        if stopping:
            for j in range(nx):
                x[j] = xold[j] + th * (x[j] - xold[j])
        if teeth > 0:
            for w in range(nw):
                j = widx[1, w]
                tone_wheel_edges(tone[w], xold[j], x[j], t, th * dt, pitch)
        if stopping:
            _stop(model, state, rec, t, th)
        elif i + 1 >= iconf[IConf.N_STEPS_MAX]:
            _time_out(model, state, rec, i)


@register_jitable
def _sense(model: Any, state: Any) -> None:
    """Sensor sample at the current step: fills ``meas`` and the pedal request."""
    iconf, fconf, pp, widx, table = model.iconf, model.fconf, model.pp, model.widx, model.table
    req_t, req_a = model.req_t, model.req_a
    x, ast, locked, tone, meas = state.x, state.act, state.locked, state.tone, state.meas
    clock, fclock, surf, work, wwork = state.clock, state.fclock, state.surf, state.work, state.wwork
    t = clock[Clock.STEP] * fconf[FConf.DT]
    nw = iconf[IConf.N_WHEELS]
    meas[MeasIndex.T] = t
    n_v = np.random.standard_normal()  # noqa: NPY002 - numba's generator
    n_a = np.random.standard_normal()  # noqa: NPY002 - numba's generator
    meas[MeasIndex.VX] = x[iconf[IConf.IVX]] + fconf[FConf.VX_NOISE] * n_v
    dvx = 0.0
    if clock[Clock.STATUS] == Status.RUNNING:
        if clock[Clock.K4_VALID] == 0:  # the adaptive method's last stage is f(x) under this torque
            ms = wwork[WWork.MB_STAGE]
            for w in range(nw):
                ms[w] = ast[w, ActState.TORQUE]
            _eval(model.ptag, pp, x, ms, locked, table, surf, work[Work.K4], wwork[WWork.FB], wwork[WWork.FN],
                  wwork[WWork.TQ])
            clock[Clock.RHS_EVALS] += 1
            if iconf[IConf.METHOD] == Method.ADAPTIVE:
                clock[Clock.K4_VALID] = 1
        dvx = work[Work.K4][iconf[IConf.IVX]]
    meas[MeasIndex.AX] = dvx + fconf[FConf.ACCEL_NOISE] * n_a
    teeth = iconf[IConf.TEETH]
    for w in range(nw):
        n_w = np.random.standard_normal()  # noqa: NPY002 - numba's generator
        if teeth > 0:
            om = tone_wheel_speed(tone[w], t, _TWO_PI / teeth, fconf[FConf.EDGE_TIMEOUT])
        else:
            om = x[widx[0, w]]
        meas[MeasIndex.OMEGA0 + w] = om + fconf[FConf.WHEEL_NOISE] * n_w
    fclock[FClock.REQUEST] = request_at(t, req_t, req_a)


# -- adaptive method ------------------------------------------------------------------------
#: Largest |lambda| h of an adaptive step (Bogacki-Shampine 3(2): stable on the real axis to 2.51).
BS3_STABLE = 2.0

#: The linearly implicit step's Jacobian is taken again after this many samples (and after mode changes).
JAC_EVERY = 10

#: Smallest adaptive step (plant steps): below it a step is taken whatever its error.
_H_MIN = 1e-6

#: Error norm below which the next step grows by the cap 5 (0.9 err^(-1/3) >= 5).
_ERR_GROW_MAX = (0.9 / 5.0) ** 3


@register_jitable(inline="always")
def _torque_at(mbn: Any, u: float, j_lo: int, j_hi: int, ms: Any) -> None:
    """Applied torque at ``u`` plant steps into the sample (linear in each plant step) into ``ms``.

    The plant step is clamped to ``[j_lo, j_hi]``, the steps the current integration step
    covers: at a jump of the torque (a break, never inside a step) the side of the step is used.
    """
    j = min(max(math.floor(u), j_lo), j_hi)
    f = u - j
    for w in range(ms.shape[0]):
        ms[w] = mbn[0, j, w] + f * (mbn[1, j, w] - mbn[0, j, w])


@register_jitable
def _hermite(y0: float, f0: float, y1: float, f1: float, h: float, th: float) -> float:
    """Cubic Hermite interpolant of a step (the dense output of Bogacki-Shampine, order 3) at ``th``."""
    th2 = th * th
    th3 = th2 * th
    return ((2.0 * th3 - 3.0 * th2 + 1.0) * y0 + (th3 - 2.0 * th2 + th) * h * f0
            + (3.0 * th2 - 2.0 * th3) * y1 + (th3 - th2) * h * f1)


@register_jitable
def _crossing(y0: float, f0: float, y1: float, f1: float, h: float, level: float) -> float:
    """Fraction of the step where the dense output crosses ``level`` (signs differ at 0 and 1): Illinois."""
    a, b = 0.0, 1.0
    ga, gb = y0 - level, y1 - level
    side = 0
    for _ in range(60):
        c = (a * gb - b * ga) / (gb - ga)
        gc = _hermite(y0, f0, y1, f1, h, c) - level
        if gc == 0.0 or b - a < 1e-13:
            return c
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return 0.5 * (a + b)


@register_jitable
def _dense_state(work: Any, h: float, th: float) -> None:
    """The state at fraction ``th`` of the last step into ``work[Work.X_DENSE]``."""
    x0, x1, xd = work[Work.X_START], work[Work.X_END], work[Work.X_DENSE]
    k1, k4 = work[Work.K1], work[Work.K4]
    for i in range(x0.shape[0]):
        xd[i] = _hermite(x0[i], k1[i], x1[i], k4[i], h, th)


@register_jitable
def _bs3(model: Any, state: Any, u: float, hu: float, j_lo: int, j_hi: int) -> float:
    """One Bogacki-Shampine 3(2) step of ``hu`` plant steps from ``work[X_START]`` at ``u``.

    ``work[K1]`` must hold f at the start; leaves the new state in ``work[X_END]`` and
    f there in ``work[K4]`` (first stage of the next step, FSAL). Returns the error norm
    ``max_i |err_i| / (atol tol_i + rtol max(|x0_i|, |x1_i|))`` (accept at <= 1).
    """
    work, wwork, fconf = state.work, state.wwork, model.fconf
    x0, xt, x1 = work[Work.X_START], work[Work.X_TMP], work[Work.X_END]
    k1, k2, k3, k4 = work[Work.K1], work[Work.K2], work[Work.K3], work[Work.K4]
    ms = wwork[WWork.MB_STAGE]
    nx = x0.shape[0]
    h = hu * fconf[FConf.DT]
    for stage in range(3):
        if stage == 0:
            c = 0.5
            for i in range(nx):
                xt[i] = x0[i] + 0.5 * h * k1[i]
        elif stage == 1:
            c = 0.75
            for i in range(nx):
                xt[i] = x0[i] + 0.75 * h * k2[i]
        else:
            c = 1.0
            for i in range(nx):
                xt[i] = x0[i] + h * (2.0 / 9.0 * k1[i] + 1.0 / 3.0 * k2[i] + 4.0 / 9.0 * k3[i])
        _torque_at(state.mbn, u + c * hu, j_lo, j_hi, ms)
        _blend_at(model, state, xt[model.iconf[IConf.IX]])
        rhs_by_tag(model.ptag, model.pp, xt, ms, state.locked, model.table, state.surf, work[Work.K2 + stage],
                   wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ])
    state.clock[Clock.RHS_EVALS] += 3
    rtol, atol, tol = fconf[FConf.RTOL], fconf[FConf.ATOL], model.tol
    err = 0.0
    for i in range(nx):
        x1[i] = xt[i]
        e = h * (-5.0 / 72.0 * k1[i] + 1.0 / 12.0 * k2[i] + 1.0 / 9.0 * k3[i] - 1.0 / 8.0 * k4[i])
        r = abs(e) / (atol * tol[i] + rtol * max(abs(x0[i]), abs(x1[i])))
        if not r <= err:  # NaN propagates
            err = r
    return err


#: Modified Rosenbrock (Wolfbrandt) 2(3) pair of Shampine & Reichelt: ``d = 1/(2 + sqrt 2)``.
_ROS_D = 1.0 / (2.0 + math.sqrt(2.0))
_ROS_E32 = 6.0 + math.sqrt(2.0)


@register_jitable
def _lu(a: Any, piv: Any) -> None:
    """LU decomposition with partial pivoting of the square ``a`` in place (row swaps in ``piv``)."""
    n = a.shape[0]
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(a[i, k]) > abs(a[p, k]):
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        if a[k, k] == 0.0:
            continue
        for i in range(k + 1, n):
            a[i, k] /= a[k, k]
            for j in range(k + 1, n):
                a[i, j] -= a[i, k] * a[k, j]


@register_jitable
def _lu_solve(a: Any, piv: Any, b: Any) -> None:
    """Solve ``A y = b`` in place with the factors of :func:`_lu`."""
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(n):
        for j in range(i):
            b[i] -= a[i, j] * b[j]
    for i in range(n - 1, -1, -1):
        for j in range(i + 1, n):
            b[i] -= a[i, j] * b[j]
        b[i] /= a[i, i]


@register_jitable
def _jacobian(model: Any, state: Any, u: float, j_lo: int) -> None:
    """Forward-difference Jacobian of f at ``work[X_START]`` (f there in ``work[K1]``) into ``state.jac``."""
    work, wwork = state.work, state.wwork
    x0, xt, kd, k1 = work[Work.X_START], work[Work.X_TMP], work[Work.K_DENSE], work[Work.K1]
    ms = wwork[WWork.MB_STAGE]
    nx = x0.shape[0]
    _torque_at(state.mbn, u, j_lo, j_lo, ms)
    _blend_at(model, state, x0[model.iconf[IConf.IX]])
    for j in range(nx):
        for i in range(nx):
            xt[i] = x0[i]
        d = 1e-7 * max(abs(x0[j]), model.tol[j])
        xt[j] = x0[j] + d
        d = xt[j] - x0[j]
        rhs_by_tag(model.ptag, model.pp, xt, ms, state.locked, model.table, state.surf, kd,
                   wwork[WWork.FB_SAVE], wwork[WWork.FN_SAVE], wwork[WWork.TQ_SAVE])
        for i in range(nx):
            state.jac[i, j] = (kd[i] - k1[i]) / d
    state.clock[Clock.RHS_EVALS] += nx
    state.fclock[FClock.LU_HD] = 0.0


@register_jitable
def _factor_w(state: Any, hd: float) -> None:
    """LU factors of ``W = I - hd J`` into ``state.lu``, unless they are those of this ``hd`` and Jacobian."""
    if hd == state.fclock[FClock.LU_HD]:
        return
    lu, jac = state.lu, state.jac
    nx = lu.shape[0]
    for i in range(nx):
        for j in range(nx):
            lu[i, j] = (1.0 if i == j else 0.0) - hd * jac[i, j]
    _lu(lu, state.piv)
    state.fclock[FClock.LU_HD] = hd


@register_jitable
def _ros23(model: Any, state: Any, u: float, hu: float, j_lo: int, j_hi: int) -> float:
    """One linearly implicit step (the modified Rosenbrock 2(3) pair) of ``hu`` plant steps, as :func:`_bs3`.

    ``W = I - h d J`` with the Jacobian of :func:`_jacobian` (a W-method: order 2 with any
    ``J``); ``k1 = W^-1 F0``, ``F1 = f(x0 + h k1 / 2)``, ``k2 = W^-1 (F1 - k1) + k1``,
    ``x1 = x0 + h k2``, ``F2 = f(x1)``, ``k3 = W^-1 (F2 - e32 (k2 - F1) - 2 (k1 - F0))``,
    error ``h (k1 - 2 k2 + k3) / 6`` (the torque's time derivative is left out).
    """
    work, wwork, fconf = state.work, state.wwork, model.fconf
    x0, xt, x1 = work[Work.X_START], work[Work.X_TMP], work[Work.X_END]
    f0, r1, f1, r2, f2, r3 = work[Work.K1], work[Work.K2], work[Work.K3], work[Work.K_DENSE], work[Work.K4], \
        work[Work.X_DENSE]
    lu, piv = state.lu, state.piv
    ms = wwork[WWork.MB_STAGE]
    nx = x0.shape[0]
    h = hu * fconf[FConf.DT]
    _factor_w(state, h * _ROS_D)
    for i in range(nx):
        r1[i] = f0[i]
    _lu_solve(lu, piv, r1)
    for stage in range(2):
        if stage == 0:
            c = 0.5
            for i in range(nx):
                xt[i] = x0[i] + 0.5 * h * r1[i]
        else:
            c = 1.0
            for i in range(nx):
                r2[i] = f1[i] - r1[i]
            _lu_solve(lu, piv, r2)
            for i in range(nx):
                r2[i] += r1[i]
                xt[i] = x0[i] + h * r2[i]
        _torque_at(state.mbn, u + c * hu, j_lo, j_hi, ms)
        _blend_at(model, state, xt[model.iconf[IConf.IX]])
        rhs_by_tag(model.ptag, model.pp, xt, ms, state.locked, model.table, state.surf,
                   f1 if stage == 0 else f2, wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ])
    state.clock[Clock.RHS_EVALS] += 2
    for i in range(nx):
        x1[i] = xt[i]
        r3[i] = f2[i] - _ROS_E32 * (r2[i] - f1[i]) - 2.0 * (r1[i] - f0[i])
    _lu_solve(lu, piv, r3)
    rtol, atol, tol = fconf[FConf.RTOL], fconf[FConf.ATOL], model.tol
    err = 0.0
    for i in range(nx):
        e = h / 6.0 * (r1[i] - 2.0 * r2[i] + r3[i])
        r = abs(e) / (atol * tol[i] + rtol * max(abs(x0[i]), abs(x1[i])))
        if not r <= err:
            err = r
    return err


#: Rosenbrock-W method ROS34PW2 (Rang & Angermann 2005): 4 stages, order 3 with any Jacobian,
#: embedded order 2, L-stable. ``gamma``, ``alpha_ij``, ``gamma_ij`` (i > j), ``b``, ``b - b_hat``.
_RW_G = 0.435866521508459
_RW_A21 = 0.87173304301691801
_RW_A31, _RW_A32 = 0.84457060015369423, -0.11299064236484185
_RW_G21 = -0.87173304301691801
_RW_G31, _RW_G32 = -0.90338057013044082, 0.054180672388095326
_RW_G41, _RW_G42, _RW_G43 = 0.24212380706095346, -1.2232505839045147, 0.54526025533510214
_RW_B = (0.24212380706095346, -1.2232505839045147, 1.5452602553351020, 0.435866521508459)
_RW_E = (0.24212380706095346 - 0.37810903145819369, -1.2232505839045147 + 0.096042292212423178,
         1.5452602553351020 - 0.5, 0.435866521508459 - 0.2179332607542295)
_RW_C = (0.0, _RW_A21, _RW_A31 + _RW_A32, 1.0)


@register_jitable
def _ros34(model: Any, state: Any, u: float, hu: float, j_lo: int, j_hi: int) -> float:
    """One linearly implicit step (the Rosenbrock-W method ROS34PW2) of ``hu`` plant steps, as :func:`_ros23`.

    Increments ``W k_i = h f(x0 + sum_j alpha_ij k_j) + h J sum_j gamma_ij k_j`` with
    ``W = I - h gamma J``, ``x1 = x0 + sum b_i k_i``; error ``sum (b_i - b_hat_i) k_i``; f at
    ``x1`` into ``work[K4]`` (one more evaluation, for the dense output and the next step).
    """
    work, wwork, fconf = state.work, state.wwork, model.fconf
    x0, xt, x1, f0, fs = work[Work.X_START], work[Work.X_TMP], work[Work.X_END], work[Work.K1], work[Work.K4]
    k1, k2, k3, k4 = work[Work.K2], work[Work.K3], work[Work.X_DENSE], work[Work.K_DENSE]
    jv = work[Work.SPARE]
    lu, piv, jac = state.lu, state.piv, state.jac
    ms = wwork[WWork.MB_STAGE]
    nx = x0.shape[0]
    h = hu * fconf[FConf.DT]
    _factor_w(state, h * _RW_G)
    for i in range(nx):
        k1[i] = h * f0[i]
    _lu_solve(lu, piv, k1)
    for stage in range(1, 4):
        if stage == 1:
            for i in range(nx):
                xt[i] = x0[i] + _RW_A21 * k1[i]
                jv[i] = _RW_G21 * k1[i]
        elif stage == 2:
            for i in range(nx):
                xt[i] = x0[i] + _RW_A31 * k1[i] + _RW_A32 * k2[i]
                jv[i] = _RW_G31 * k1[i] + _RW_G32 * k2[i]
        else:
            for i in range(nx):
                xt[i] = x0[i] + k3[i]
                jv[i] = _RW_G41 * k1[i] + _RW_G42 * k2[i] + _RW_G43 * k3[i]
        _torque_at(state.mbn, u + _RW_C[stage] * hu, j_lo, j_hi, ms)
        _blend_at(model, state, xt[model.iconf[IConf.IX]])
        rhs_by_tag(model.ptag, model.pp, xt, ms, state.locked, model.table, state.surf, fs,
                   wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ])
        kk = k2 if stage == 1 else k3 if stage == 2 else k4
        for i in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += jac[i, j] * jv[j]
            kk[i] = h * (fs[i] + acc)
        _lu_solve(lu, piv, kk)
    b1, b2, b3, b4 = _RW_B
    for i in range(nx):
        x1[i] = x0[i] + b1 * k1[i] + b2 * k2[i] + b3 * k3[i] + b4 * k4[i]
    _torque_at(state.mbn, u + hu, j_lo, j_hi, ms)
    _blend_at(model, state, x1[model.iconf[IConf.IX]])
    rhs_by_tag(model.ptag, model.pp, x1, ms, state.locked, model.table, state.surf, fs,
               wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ])
    state.clock[Clock.RHS_EVALS] += 4
    rtol, atol, tol = fconf[FConf.RTOL], fconf[FConf.ATOL], model.tol
    e1, e2, e3, e4 = _RW_E
    err = 0.0
    for i in range(nx):
        e = e1 * k1[i] + e2 * k2[i] + e3 * k3[i] + e4 * k4[i]
        r = abs(e) / (atol * tol[i] + rtol * max(abs(x0[i]), abs(x1[i])))
        if not r <= err:
            err = r
    return err


@register_jitable(inline="always")
def _stiff_step(model: Any, state: Any, u: float, hu: float, j_lo: int, j_hi: int) -> float:
    """The run's linearly implicit step (``IConf.STIFF_METHOD``: 0 ROS2(3), 1 ROS34PW2)."""
    if model.iconf[IConf.STIFF_METHOD] == StiffMethod.ROS34PW2:
        return _ros34(model, state, u, hu, j_lo, j_hi)
    return _ros23(model, state, u, hu, j_lo, j_hi)


@register_jitable(inline="always")
def _try_step(model: Any, state: Any, u: float, hu: float, h_prop: float, j_lo: int,
              stiff: bool) -> tuple[float, float, float]:
    """Steps from ``u`` until the error test passes (each failure shrinks the step): ``(hu, h_prop, err)``."""
    while True:
        j_hi = max(j_lo, math.ceil(u + hu) - 1)
        err = _stiff_step(model, state, u, hu, j_lo, j_hi) if stiff else _bs3(model, state, u, hu, j_lo, j_hi)
        if err <= 1.0 or hu <= _H_MIN:
            return hu, h_prop, err
        state.clock[Clock.STEPS_REJECTED] += 1
        if stiff and state.clock[Clock.JAC_AGE] > 0:  # a stale Jacobian may be the cause: take it again
            _jacobian(model, state, u, j_lo)
            state.clock[Clock.JAC_AGE] = 0
        fac = 0.9 * err ** (-1.0 / 3.0) if math.isfinite(err) else 0.2
        hu = max(hu * max(fac, 0.2), _H_MIN)
        h_prop = hu


@register_jitable
def _actuator_nodes(model: Any, state: Any, n: int) -> None:
    """Advance the actuators over the ``n`` plant steps of the sample under the held command.

    The applied torque at the start and end of each plant step goes into ``state.mbn``; the
    actuator states at the sample start are kept (``act0``, ``abuf0``) for :func:`_replay_actuator`.
    """
    ast, abuf = state.act, state.abuf
    mbn, u_cmd = state.mbn, state.u_cmd
    nw, ns = ast.shape
    for w in range(nw):
        for k in range(ns):
            state.act0[w, k] = ast[w, k]
        for k in range(abuf.shape[1]):
            state.abuf0[w, k] = abuf[w, k]
    # Without a delay line the update is a function of (state, command) only: once a step leaves
    # the state unchanged, every later step of the sample repeats it.
    still = model.ap[ActParam.N_DELAY] == 0.0
    for w in range(nw):
        aw = ast[w]
        j = 0
        while j < n:
            y0, r0, p0 = aw[ActState.TORQUE], aw[ActState.RATE], aw[ActState.PTR]
            a, b = actuator_update(model.ap, aw, abuf[w], u_cmd[w])
            mbn[0, j, w] = a
            mbn[1, j, w] = b
            j += 1
            if still and aw[ActState.TORQUE] == y0 and aw[ActState.RATE] == r0 and aw[ActState.PTR] == p0:
                while j < n:
                    mbn[0, j, w] = a
                    mbn[1, j, w] = b
                    j += 1


@register_jitable
def _replay_actuator(model: Any, state: Any, n: int) -> None:
    """The actuators back at the sample start, then ``n`` plant steps forward (a standstill in the sample)."""
    ast, abuf = state.act, state.abuf
    u_cmd, wwork = state.u_cmd, state.wwork
    ast[:] = state.act0
    abuf[:] = state.abuf0
    for _ in range(n):
        for w in range(ast.shape[0]):
            a, b = actuator_update(model.ap, ast[w], abuf[w], u_cmd[w])
            wwork[WWork.MB_START, w] = a
            wwork[WWork.MB_END, w] = b


@register_jitable(inline="always")
def _next_break(mbn: Any, j: int, n: int) -> int:
    """First plant-step boundary after step ``j`` where the applied torque jumps (``n``: none)."""
    for k in range(j + 1, n):
        for w in range(mbn.shape[2]):
            if mbn[0, k, w] != mbn[1, k - 1, w]:
                return k
    return n


@register_jitable(inline="always")
def _step_start(model: Any, state: Any, rec: Any, i0: int, u: float, fresh: bool) -> None:
    """Before a step at ``u``: surfaces under the wheels, f at the start (unless FSAL), release, record."""
    iconf, fconf, x, locked = model.iconf, model.fconf, state.x, state.locked
    work, wwork = state.work, state.wwork
    nw = iconf[IConf.N_WHEELS]
    surf, prev = state.surf, wwork[WWork.SURF_PREV]
    wheel_surfaces(x[iconf[IConf.IX]], model.offset, model.seg_start, model.seg_surf, state.wseg, surf)
    _blend_at(model, state, x[iconf[IConf.IX]])
    for w in range(nw):
        if prev[w] != surf[w]:
            fresh = True
            state.clock[Clock.JAC_AGE] = -1
        prev[w] = surf[w]
    j = math.floor(u)
    ms = wwork[WWork.MB_START]
    _torque_at(state.mbn, u, j, j, ms)
    released = False
    for n_eval in range(2):
        if fresh or released:
            _eval(model.ptag, model.pp, x, ms, locked, model.table, surf, work[Work.K1], wwork[WWork.FB],
                  wwork[WWork.FN], wwork[WWork.TQ])
            state.clock[Clock.RHS_EVALS] += 1
        elif n_eval == 0:
            for i in range(x.shape[0]):
                work[Work.K1, i] = work[Work.K4, i]
        if n_eval == 1 and not released:
            break
        released = False
        for w in range(nw):
            if locked[w] != 0.0 and wwork[WWork.TQ, w] > ms[w]:
                locked[w] = 0.0
                released = True
                state.clock[Clock.JAC_AGE] = -1
        if not released:
            break
    if u == j and (i0 + j) % iconf[IConf.RECORD_EVERY] == 0:
        _record(model, state, rec, (i0 + j) * fconf[FConf.DT], x, work[Work.K1][iconf[IConf.IVX]], ms, True)
    for i in range(x.shape[0]):
        work[Work.X_START, i] = x[i]
    for w in range(nw):
        wwork[WWork.TQ_START, w] = wwork[WWork.TQ, w]


@register_jitable(inline="always")
def _step_size(model: Any, state: Any, u: float, u_brk: float, fresh: bool) -> tuple[float, float]:
    """The step to try from ``u`` (plant steps): the error control's proposal, capped by the stability of
    the stiff tyre mode (``BS3_STABLE`` over the plant's rate bound) and ending at ``u_brk`` if it
    would reach it; returns ``(step, uncut proposal)``.

    The rate bound is evaluated at the sample start and after an event (``fresh``) only: it
    changes with the speed, by far less than 1 % over a sample, and a step beyond the
    stability limit fails the error test anyway.
    """
    fconf, fclock, dt = model.fconf, state.fclock, model.fconf[FConf.DT]
    h_next = fclock[FClock.H_NEXT]
    hu = h_next / dt if h_next > 0.0 else 1.0
    hu = min(hu, float(model.iconf[IConf.N_SUB]))
    if fresh or u == 0.0:
        enough = BS3_STABLE / (model.iconf[IConf.N_SUB] * dt)
        fclock[FClock.RATE] = rate_by_tag(model.ptag, model.pp, state.x, state.locked, model.table,
                                          state.surf, enough)
        # explicit: 3 evaluations per 2/rate seconds; linearly implicit: n_states for the Jacobian
        # (every JAC_EVERY samples and after mode changes) + 2 per step, about 1.5 steps a sample
        sample = model.iconf[IConf.N_SUB] * dt
        explicit = 3.0 * fclock[FClock.RATE] * sample / BS3_STABLE
        implicit = 3.0 + state.x.shape[0] / JAC_EVERY
        fclock[FClock.STIFF] = 1.0 if explicit > fconf[FConf.STIFF_SWITCH] * implicit else 0.0
    rate = fclock[FClock.RATE]
    if rate * hu * dt > BS3_STABLE and fclock[FClock.STIFF] == 0.0:
        hu = BS3_STABLE / (rate * dt)
    hu = max(hu, _H_MIN)
    if u + 1.1 * hu >= u_brk:
        return u_brk - u, hu
    return hu, hu


@register_jitable(inline="always")
def _event(model: Any, state: Any, h: float) -> tuple[int, int, float]:
    """The first event inside the last step (``h`` seconds): ``(kind, wheel, fraction of the step)``.

    Kinds: 0 none, 1 standstill (vx falls below v_stop), 2 wheel lock (a free wheel's speed
    crosses 0), 3 release (a locked wheel's torque exceeds the brake torque; linear in the
    step), 4 a wheel reaches the next road segment. Crossings of states are located on the
    dense output.
    """
    iconf, widx, work, wwork, locked = model.iconf, model.widx, state.work, state.wwork, state.locked
    x0, x1, k1, k4 = work[Work.X_START], work[Work.X_END], work[Work.K1], work[Work.K4]
    kind, wheel, th = 0, -1, 2.0
    ivx, ix = iconf[IConf.IVX], iconf[IConf.IX]
    nseg = model.seg_start.shape[0]
    for w in range(iconf[IConf.N_WHEELS]):
        j = widx[0, w]
        if locked[w] == 0.0 and x1[j] < 0.0:
            c = _crossing(x0[j], k1[j], x1[j], k4[j], h, 0.0) if x0[j] > 0.0 else 0.0
            if c < th:
                kind, wheel, th = 2, w, c
        elif locked[w] != 0.0:
            g1 = wwork[WWork.TQ, w] - wwork[WWork.MB_STAGE, w]
            g0 = wwork[WWork.TQ_START, w] - wwork[WWork.MB_START, w]
            if g1 > 0.0 >= g0:
                c = g0 / (g0 - g1)
                if c < th:
                    kind, wheel, th = 3, w, c
        seg = state.wseg[w]
        if seg + 1 < nseg:
            xb = model.seg_start[seg + 1] - model.offset[w]
            if x1[ix] >= xb > x0[ix] + 1e-6:
                c = _crossing(x0[ix], k1[ix], x1[ix], k4[ix], h, xb)
                c = min(c * (1.0 + 1e-9) + 1e-12, 1.0)  # just beyond the boundary
                if c < th:
                    kind, wheel, th = 4, w, c
    vstop = model.fconf[FConf.V_STOP]
    if x1[ivx] < vstop <= x0[ivx]:
        c = _crossing(x0[ivx], k1[ivx], x1[ivx], k4[ivx], h, vstop)
        if c <= th:
            kind, wheel, th = 1, -1, c
    return kind, wheel, th


@register_jitable(inline="always")
def _step_outputs(model: Any, state: Any, rec: Any, i0: int, u: float, hu: float, th: float) -> None:
    """Tone-wheel edges and the records due inside the accepted step ``[u, u + th hu]`` (dense output).

    Edges: the angle from the dense output at every plant-step boundary, linear between them
    (as the fixed-step method). Records: at the plant steps ``i`` with ``i % record_every == 0``
    strictly inside the step, with f at the interpolated state.
    """
    iconf, fconf, work, wwork = model.iconf, model.fconf, state.work, state.wwork
    dt = fconf[FConf.DT]
    h = hu * dt
    u_e = u + th * hu
    x0, x1, k1, k4 = work[Work.X_START], work[Work.X_END], work[Work.K1], work[Work.K4]
    teeth = iconf[IConf.TEETH]
    if teeth > 0:
        pitch = _TWO_PI / teeth
        for w in range(iconf[IConf.N_WHEELS]):
            j = model.widx[1, w]
            ua, tha = u, x0[j]
            while ua < u_e:
                ub = min(math.floor(ua) + 1.0, u_e)
                thb = _hermite(x0[j], k1[j], x1[j], k4[j], h, (ub - u) / hu)
                tone_wheel_edges(state.tone[w], tha, thb, (i0 + ua) * dt, (ub - ua) * dt, pitch)
                ua, tha = ub, thb
    every = iconf[IConf.RECORD_EVERY]
    first = math.floor(u) + 1
    first += (-(i0 + first)) % every
    if first >= u_e:
        return
    fb, fn, tq = wwork[WWork.FB], wwork[WWork.FN], wwork[WWork.TQ]
    for w in range(iconf[IConf.N_WHEELS]):
        wwork[WWork.FB_SAVE, w], wwork[WWork.FN_SAVE, w], wwork[WWork.TQ_SAVE, w] = fb[w], fn[w], tq[w]
    ms = wwork[WWork.MB_STAGE]
    j_lo = math.floor(u)
    j_hi = max(j_lo, math.ceil(u_e) - 1)
    for jr in range(first, math.ceil(u_e), every):
        if jr >= u_e:
            break
        _dense_state(work, h, (jr - u) / hu)
        _torque_at(state.mbn, float(jr), j_lo, j_hi, ms)
        _blend_at(model, state, work[Work.X_DENSE, iconf[IConf.IX]])
        _eval(model.ptag, model.pp, work[Work.X_DENSE], ms, state.locked, model.table, state.surf,
              work[Work.K_DENSE], fb, fn, tq)
        state.clock[Clock.RHS_EVALS] += 1
        _record(model, state, rec, (i0 + jr) * dt, work[Work.X_DENSE], work[Work.K_DENSE][iconf[IConf.IVX]],
                ms, True)
    for w in range(iconf[IConf.N_WHEELS]):
        fb[w], fn[w], tq[w] = wwork[WWork.FB_SAVE, w], wwork[WWork.FN_SAVE, w], wwork[WWork.TQ_SAVE, w]
    _blend_at(model, state, x1[iconf[IConf.IX]])


@register_jitable
def _adaptive_stop(model: Any, state: Any, rec: Any, i0: int, n: int, u_s: float, j_lo: int) -> None:
    """Standstill at ``u_s`` plant steps into the sample (state already there): record, hold the rest."""
    wwork, clock = state.wwork, state.clock
    ma, me = wwork[WWork.MB_START], wwork[WWork.MB_END]
    _torque_at(state.mbn, u_s, j_lo, max(j_lo, math.ceil(u_s) - 1), ma)
    for w in range(ma.shape[0]):
        me[w] = ma[w]
    _stop(model, state, rec, (i0 + u_s) * model.fconf[FConf.DT], 0.0)
    k = min(math.floor(u_s) + 1, n)
    clock[Clock.STEP] = i0 + k
    clock[Clock.K4_VALID] = 0
    _replay_actuator(model, state, k)
    if clock[Clock.STATUS] == Status.HOLD:
        _plant_steps(model, state, rec, n - k)


@register_jitable(inline="always")
def _adaptive_step(model: Any, state: Any, rec: Any, i0: int, n: int, u: float,
                   fresh: bool) -> tuple[float, bool]:
    """One accepted step from ``u`` plant steps into the sample, events handled.

    Returns the new ``u`` and whether f at the new state must be evaluated afresh (an event
    changed the mode or the state); ``u = -1`` if the run ended in the step (standstill or a
    non-finite state).
    """
    work, clock, fclock, x, locked = state.work, state.clock, state.fclock, state.x, state.locked
    widx = model.widx
    dt = model.fconf[FConf.DT]
    j_lo = math.floor(u)
    _step_start(model, state, rec, i0, u, fresh)
    u_brk = float(_next_break(state.mbn, j_lo, n))
    hu, h_prop = _step_size(model, state, u, u_brk, fresh)
    stiff = fclock[FClock.STIFF] != 0.0
    if stiff and (clock[Clock.JAC_AGE] < 0 or clock[Clock.JAC_AGE] >= JAC_EVERY):
        _jacobian(model, state, u, j_lo)
        clock[Clock.JAC_AGE] = 0
    hu, h_prop, err = _try_step(model, state, u, hu, h_prop, j_lo, stiff)
    clock[Clock.STEPS_OK] += 1
    grow = 5.0 if not err > _ERR_GROW_MAX else 0.9 * err ** (-1.0 / 3.0)
    fclock[FClock.H_NEXT] = max(hu * grow, h_prop if hu < h_prop else 0.0) * dt
    u_end = u_brk if u + hu == u_brk or hu == u_brk - u else u + hu
    kind, wheel, th = _event(model, state, hu * dt)
    if kind >= 2:
        hu *= th
        u_end = u + hu
        if stiff:
            _stiff_step(model, state, u, hu, j_lo, max(j_lo, math.ceil(u_end) - 1))
        else:
            _bs3(model, state, u, hu, j_lo, max(j_lo, math.ceil(u_end) - 1))
        clock[Clock.STEPS_OK] += 1
        clock[Clock.JAC_AGE] = -1  # a new mode or surface: a new Jacobian
    _step_outputs(model, state, rec, i0, u, hu, th if kind == 1 else 1.0)
    if kind == 1:
        _dense_state(work, hu * dt, th)
        for i in range(x.shape[0]):
            x[i] = work[Work.X_DENSE, i]
        _blend_at(model, state, x[model.iconf[IConf.IX]])
        _adaptive_stop(model, state, rec, i0, n, u + th * hu, j_lo)
        return -1.0, True
    for i in range(x.shape[0]):
        x[i] = work[Work.X_END, i]
    if kind == 2:
        x[widx[0, wheel]] = 0.0
        locked[wheel] = 1.0
        if math.isnan(fclock[FClock.T_LOCK]):
            fclock[FClock.T_LOCK] = (i0 + u_end) * dt
    elif kind == 3:
        locked[wheel] = 0.0
    if not _finite(x):
        clock[Clock.STEP] = i0 + min(math.ceil(u_end), n)
        _diverged(model, state, rec, clock[Clock.STEP] - 1)
        return -1.0, True
    return u_end, kind >= 2


@register_jitable
def _adaptive_sample(model: Any, state: Any, rec: Any) -> None:
    """One controller sample of the running plant with the adaptive method (``docs/simulator.md``).

    The actuators are advanced over the sample's plant steps first (their output does not
    depend on the plant); steps end at the sample's end and at jumps of the applied torque,
    so the zero-order hold is exact; the standstill, wheel lock and release and road-segment
    boundaries are located inside the steps.
    """
    iconf, clock, wwork, mbn = model.iconf, state.clock, state.wwork, state.mbn
    i0 = clock[Clock.STEP]
    n = min(iconf[IConf.N_SUB], iconf[IConf.N_STEPS_MAX] - i0)
    _actuator_nodes(model, state, n)
    fresh = clock[Clock.K4_VALID] == 0
    if clock[Clock.JAC_AGE] >= 0:
        clock[Clock.JAC_AGE] += 1
    for w in range(iconf[IConf.N_WHEELS]):
        if mbn[0, 0, w] != state.act0[w, ActState.TORQUE]:
            fresh = True
    u = 0.0
    while u < n:
        u, fresh = _adaptive_step(model, state, rec, i0, n, u, fresh)
        if u < 0.0:
            return
    clock[Clock.STEP] = i0 + n
    clock[Clock.K4_VALID] = 0 if fresh else 1
    for w in range(iconf[IConf.N_WHEELS]):
        wwork[WWork.MB_START, w] = mbn[0, n - 1, w]
        wwork[WWork.MB_END, w] = mbn[1, n - 1, w]
    if i0 + n >= iconf[IConf.N_STEPS_MAX]:
        clock[Clock.K4_VALID] = 0
        _time_out(model, state, rec, i0 + n - 1)


@register_jitable
def _period(model: Any, state: Any, rec: Any) -> None:
    """One controller period of the plant under the held command, by the run's method."""
    if model.iconf[IConf.METHOD] == Method.ADAPTIVE and state.clock[Clock.STATUS] == Status.RUNNING:
        _adaptive_sample(model, state, rec)
    else:
        _plant_steps(model, state, rec, model.iconf[IConf.N_SUB])


# -- entry points ---------------------------------------------------------------------------
@numba.njit(cache=True)
def seed_noise(seed: int) -> None:
    """Seed numba's generator (used by the sensors) for this thread."""
    np.random.seed(seed)  # noqa: NPY002 - numba's generator has only the legacy seeding API


@numba.njit(cache=True)
def sense(model: Any, state: Any) -> None:
    """Python path: take the sensor sample for the next controller step."""
    _sense(model, state)


@numba.njit(cache=True)
def run_period(model: Any, state: Any, rec: Any) -> int:
    """Python path: one controller period of plant steps under the held ``u_cmd``; returns the status."""
    m, s, r = _unmanaged_tuples(model, state, rec)
    _period(m, s, r)
    return s.clock[Clock.STATUS]


@numba.njit(cache=True)
def run_compiled(model: Any, state: Any, rec: Any, ctag: Any, cparams: Any, cstate: Any,
                 n_samples: int) -> int:
    """Compiled closed loop: up to ``n_samples`` controller samples; returns the status.

    ``ctag`` is :func:`flatbrake.control.registry.kind_tag` of the controller's kind: the
    kernel is specialised per controller (see there).
    """
    m, s, r = _unmanaged_tuples(model, state, rec)
    cparams, cstate = _unmanaged(cparams), _unmanaged(cstate)
    fconf = m.fconf
    meas, u_cmd, outs, clock, fclock = s.meas, s.u_cmd, s.outs, s.clock, s.fclock
    dtc = fconf[FConf.DT_CONTROL]
    for _ in range(n_samples):
        if clock[Clock.STATUS] == Status.DONE:
            break
        _sense(m, s)
        step_by_tag(ctag, cstate, cparams, meas, fclock[FClock.REQUEST], dtc, u_cmd, outs)
        _period(m, s, r)
    return clock[Clock.STATUS]


class EntryPoints(NamedTuple):
    """The kernel entry points of one run (cached or in-memory twins)."""

    sense: Any
    run_period: Any
    run_compiled: Any


#: Uncached twins of the entry points: the same code compiled in memory only, for runs with a
#: plant or controller registered at run time (their kernel codes are not stable between
#: sessions, so their machine code must not go into the on-disk cache).
_UNCACHED = EntryPoints(
    numba.njit(cache=False)(sense.py_func),
    numba.njit(cache=False)(run_period.py_func),
    numba.njit(cache=False)(run_compiled.py_func),
)
_CACHED = EntryPoints(sense, run_period, run_compiled)


def entry_points(builtin: bool) -> EntryPoints:
    """The entry points for a run: cached ones if plant and controller are built in (``builtin``)."""
    return _CACHED if builtin else _UNCACHED


# -- compile detection ----------------------------------------------------------------------
def signature_of(dispatcher: Any, args: tuple[Any, ...]) -> tuple[Any, ...]:
    """The numba argument types a call ``dispatcher(*args)`` dispatches on (as numba types them)."""
    return tuple(dispatcher.typeof_pyval(a) for a in args)


def will_compile(dispatcher: Any, args: tuple[Any, ...]) -> bool:
    """Whether calling ``dispatcher(*args)`` now would make numba compile.

    False if that specialisation is already in memory (``dispatcher.overloads``, keyed by
    the argument types) or if the on-disk cache holds machine code for it. The on-disk test
    asks the cache what ``Dispatcher.compile`` asks it before compiling: numba looks the
    key ``(argument types, target machine, hash of the function's bytecode)`` up in the
    index file next to the cached code (``*.nbi``) and compiles when it is missing. Reading
    that small index is cheap (no machine code is loaded), and the index is dropped by
    numba when this file changed and by :func:`refresh_cache` when a dependency did. An
    uncached dispatcher (the twins below) has no index: it compiles unless in memory.
    A damaged data file behind a present index entry is not detected (numba then compiles).
    """
    sig = signature_of(dispatcher, args)
    if sig in dispatcher.overloads:
        return False
    cache = getattr(dispatcher, "_cache", None)
    try:
        if not cache._enabled:
            return True
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key not in cache._cache_file._load_index()
    except (AttributeError, OSError, EOFError, ValueError, TypeError):
        return True  # no on-disk cache (or an unreadable one): numba compiles


# -- cache freshness ------------------------------------------------------------------------
#: Source files whose functions or constants the kernels compile in (globs below the package).
_DEPENDENCIES = ("constants.py", "errors.py", "layout.py", "params.py", "tyre/*.py", "vehicle/*.py",
                 "control/*.py", "sim/_kernels.py")


def refresh_cache(entries: tuple[Any, ...] | None = None, stamp_name: str = "flatbrake_kernels") -> bool:
    """Drop the on-disk cache of the entry points if a dependency's source changed.

    ``entries`` (default: this module's entry points) are ``cache=True`` dispatchers that
    compile in code from :data:`_DEPENDENCIES` (e.g. the bench's controller loop, with its
    own ``stamp_name``). Returns True when the cache was flushed. Best effort: an
    unwritable cache directory only means numba recompiles in memory.
    """
    if entries is None:
        entries = (run_compiled, run_period, sense)
    try:
        cache_dir = Path(entries[0]._cache._cache_path)
        stamp = cache_dir / f"{stamp_name}.fingerprint"
        fp = source_fingerprint(_DEPENDENCIES)
        old = stamp.read_text() if stamp.exists() else ""
        if old == fp:
            return False
        for e in entries:
            e._cache.flush()
        cache_dir.mkdir(parents=True, exist_ok=True)
        stamp.write_text(fp)
        return True
    except (AttributeError, OSError):
        return False


refresh_cache()
