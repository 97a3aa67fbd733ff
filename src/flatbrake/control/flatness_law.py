r"""The compiled law of the flatness controllers: declared vectors, named stages, one step.

``flatness``, ``flatness-ff-inner`` and ``flatness-ff`` run the same step function,
:func:`flatness_step`, configured by their packed parameters (:data:`FLATNESS_PARAMS`):

* ``flatness`` (thesis §6): feed-forward + inner wheel-speed loop + outer deceleration
  loop with switching;
* ``flatness-ff-inner``: the outer loop off (``OUTER_KIND`` off, ``SW_KIND`` never);
* ``flatness-ff`` (thesis §5): both loops off and ``PLANNED_SPEED`` on -- the inverse takes
  the planned flag as it is, at the planned speed (pure feed-forward). The loop slots'
  defaults are exactly this configuration.

Per controller sample ``t_k`` the step runs these stages (each a small jitable function):

1. :func:`sanitise_stage` -- a NaN/inf speed, acceleration or wheel speed is replaced by the
   last finite value (a negative speed by 0), and the loops that need it hold; the first
   sample initialises the state. :func:`radius_stage` -- the rolling radius measured while
   the wheel rolls free (:func:`~flatbrake.control.feedback.rolling_radius_core`; the
   model's ``re`` when ``RE_EST`` is off), ``docs/feedback.md`` §8.
2. :func:`limiter_stage` -- the request cut to the domain at the measured speed
   (:mod:`flatbrake.control.limiter`); :func:`filter_mid_stage` -- the shaping filter's flag
   ``(v_d, a_d, j_d, u_d)`` at mid-sample ``t_k + dt/2`` (:mod:`flatbrake.control.shaping`),
   so the torque held over ``[t_k, t_k + dt)`` is the interval mean of the continuous
   feed-forward to ``O(dt^2)``.
3. :func:`outer_stage` (:mod:`flatbrake.control.feedback`) -- ``delta u`` of the correction
   chain ``(delta a, delta j)``, blended between feedback and decay by ``beta``;
   :func:`command_stage` -- the commanded flag ``a_c = a_d + delta a`` (kept inside
   ``[-(1 - margin) a_max(vx), 0]``, anti-windup), ``j_c``, ``u_c``. With ``PLANNED_SPEED``
   the commanded flag is the planned one.
4. :func:`inverse_stage` -- the inverse (:mod:`flatbrake.control.flatness`) on the
   commanded flag at the measured speed ``vx + a_c dt/2`` (``PLANNED_SPEED``: at the planned
   speed) -> ``Mb_ff`` and the slip velocity at ``t_k``; outside its domain the
   quasi-static torque stands in. :func:`load_rate_stage` first corrects ``(j_c, u_c)`` for a
   model ``K = Fn s0/m`` that a multi-wheel caller varies in time (``docs/half-car-control.md``).
5. :func:`inner_stage` -- ``Mb = Mb_ff + K_p (Omega_meas - Omega_ref) + I`` with
   ``Omega_ref = (vx_meas - vr_ref(t_k))/re_hat``.
6. :func:`final_phase_stage` -- blend into ``(m re + J/re) d_c`` below ``stop.v_hi`` (on the
   measured speed; ``PLANNED_SPEED``: on the lower of measured and planned speed);
   :func:`constraints_stage` -- torque limits, conditional integration of the inner loop.
7. :func:`switch_stage` (thesis §6.3) -- the measured slip velocity, low-passed, through the
   model's steady characteristic (:func:`~flatbrake.control.feedback.peak_ratio_core`) and
   the measured deceleration against the plan decide whether the outer loop is on
   (:func:`~flatbrake.control.feedback.switch_core`); ``beta`` ramps over
   ``switch.blend_time``. When it is switched back on, the planned speed is re-initialised
   to the measured one and the speed integral is cleared; while it is off the planned
   speed follows the measured one.
8. :func:`outputs_stage`, then :func:`advance_stage` -- the filter one exact sample on
   (:func:`~flatbrake.control.shaping.filter_step_core`), the correction chain (kept inside
   the limits), the idle reset.

Outputs (:data:`FLATNESS_OUTPUTS`): ``mode`` (:class:`FlatnessMode`), ``vx_ref`` and
``decel_ref`` (planned speed and deceleration at ``t_k``), ``slip_velocity_ref``,
``torque_flag``; the feedback controllers also ``outer_blend`` (beta), ``decel_cmd``
(``-a_c``), ``omega_ref``, ``torque_ff``, ``peak_ratio``. Derivations and the choice of
defaults: ``docs/flatness.md``, ``docs/feedback.md``.

The flatness controllers control one wheel with one quarter-car model
(:func:`check_one_wheel`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from enum import IntEnum
from typing import Any

import numpy as np
from numba.extending import register_jitable

from flatbrake.control.base import ArrayController, CompiledController, ControllerEnv, MeasIndex
from flatbrake.control.feedback import (
    INNER_OFF,
    INNER_PI,
    OUTER_OFF,
    SWITCH_NEVER,
    InnerLoopParams,
    OuterLoopParams,
    SwitchParams,
    blend_step_core,
    inner_integrate_core,
    outer_correction_core,
    outer_gains,
    peak_ratio_at_core,
    rolling_radius_core,
    switch_core,
)
from flatbrake.control.flatness import inverse_core, peak_core
from flatbrake.control.friction_estimator import (
    ESTIMATOR_SLOTS,
    ESTIMATOR_STATE,
    ESTIMATOR_STATE_SIZE,
    EstParam,
    EstState,
    estimator_initial_state,
    estimator_slot_values,
    estimator_step_core,
)
from flatbrake.control.limiter import (
    apply_limiter_core,
    constrain_torque_core,
    final_phase_torque_core,
    quasi_static_torque_core,
    stop_weight_core,
)
from flatbrake.control.model import CONTROLLER_MODEL, ModelIndex
from flatbrake.control.shaping import (
    ShapingFilter,
    filter_output_core,
    filter_step_core,
    peak_impulse_factor,
    unpack_filter,
)
from flatbrake.control.wheel_filter import (
    SPEED_FILTER_STATE,
    WHEEL_FILTER_PARAMS,
    WHEEL_FILTER_STATE,
    WheelFilterParams,
    accel_filter_step,
    pack_wheel_filter,
    speed_filter_step,
    wheel_filter_command,
    wheel_filter_predict,
    wheel_filter_spin_up,
    wheel_filter_spread,
    wheel_filter_step,
)
from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot

__all__ = [
    "FILTER_AT",
    "FLATNESS_KIND",
    "FLATNESS_OUTPUTS",
    "FLATNESS_PARAMS",
    "FLATNESS_STATE",
    "LOOP_SLOTS",
    "MODEL_AT",
    "PLAN_SLOTS",
    "STATE_FILTER_AT",
    "FlatnessBaseController",
    "FlatnessMode",
    "FlatnessOutput",
    "FlatnessParam",
    "FlatnessState",
    "advance_stage",
    "band_error_core",
    "check_one_wheel",
    "command_stage",
    "constraints_stage",
    "filter_mid_stage",
    "final_phase_stage",
    "flatness_step",
    "inner_stage",
    "inverse_stage",
    "law_params",
    "law_state",
    "lead_on",
    "lead_stage",
    "limiter_peak_stage",
    "limiter_stage",
    "load_rate_stage",
    "loop_values",
    "measure_stage",
    "outer_stage",
    "outputs_stage",
    "peak_guard_stage",
    "peak_ratio_stage",
    "plan_values",
    "predict_stage",
    "radius_stage",
    "road_stage",
    "sanitise_stage",
    "state_views",
    "switch_stage",
]


class FlatnessMode(IntEnum):
    """Codes of the ``mode`` output of every flatness controller."""

    IDLE = 0  #: no request, no torque
    TRACKING = 1  #: inverse (+ inner loop), outer loop fully on or not configured
    FINAL = 2  #: final phase of the stop (quasi-static torque blended in)
    OUTSIDE = 3  #: flag outside the inverse's domain: quasi-static torque (+ inner loop)
    OUTER_OFF = 4  #: outer loop switched off (wheel near the friction peak): inverse + inner loop
    SWITCHING = 5  #: outer loop being blended in or out (0 < outer_blend < 1)


#: Kernel code the whole family compiles under (one kernel specialisation for the three).
FLATNESS_KIND = 11

#: The plan: request limiter, shaping-filter gain, final phase, torque limits -- every
#: flatness controller's header, and all that ``flatness-ff`` sets.
PLAN_SLOTS: tuple[Slot, ...] = (
    Slot("LIM_KIND", "-", 1.0, "request limiter: 0 'decel', 1 'jerk'"),
    Slot("MARGIN", "-", 0.05, "share of the attainable deceleration kept in reserve"),
    Slot("JERK_MARGIN", "-", 0.2, "share of the jerk bound kept in reserve"),
    Slot("GAIN", "s", 0.0, "1 / (c_n omega) of the shaping filter (jerk-aware limiter)"),
    Slot("V_JERK_OFF", "m/s", 0.5, "below this speed the jerk cap is off"),
    Slot("V_LO", "m/s", 0.5, "only the quasi-static torque below this speed"),
    Slot("V_HI", "m/s", 1.0, "the final phase's blend starts below this speed"),
    Slot("TORQUE_MAX", "N m", 2500.0, "actuator torque limit"),
    Slot("RATE_MAX", "N m/s", 1.0e9, "actuator torque-rate limit"),
    Slot("PLANNED_SPEED", "-", 1.0, "1: the inverse takes the planned flag at the planned speed (pure "
                                    "feed-forward); 0: the commanded flag at the measured speed"),
    Slot("ACT_LEAD", "s", 0.0, "lead of the feed-forward torque: the actuator's nominal lag + delay "
                               "(0: no compensation; docs/feedback.md §9)"),
)

#: The loops: inner wheel-speed loop, outer deceleration loop, its switch, the radius
#: estimate. The defaults are the loops off (the feed-forward controller).
LOOP_SLOTS: tuple[Slot, ...] = (
    Slot("INNER_KIND", "-", float(INNER_OFF), "inner loop: 0 'pi', 1 'p', 2 'off'"),
    Slot("KP", "N m s/rad", 0.0, "inner-loop gain"),
    Slot("KI", "N m/rad", 0.0, "inner-loop integral gain K_p / T_i"),
    Slot("OUTER_KIND", "-", float(OUTER_OFF), "outer loop: 0 'pid', 1 'pd', 2 'jerk', 3 'off'"),
    Slot("G_J", "1/s", 0.0, "outer-loop gain on the jerk error"),
    Slot("G_A", "1/s^2", 0.0, "outer-loop gain on the acceleration error"),
    Slot("G_V", "1/s^3", 0.0, "outer-loop gain on the speed error"),
    Slot("G_I", "1/s^4", 0.0, "outer-loop gain on the integral of the speed error"),
    Slot("T_C", "s", 0.0, "lag of the 'jerk' variant"),
    Slot("POLE", "rad/s", 0.0, "decay rate of the correction while the outer loop is off"),
    Slot("T_D", "s", 0.0, "derivative filter time constant (jerk estimate)"),
    Slot("SW_KIND", "-", float(SWITCH_NEVER), "switch: 0 'model', 1 'fixed', 2 'never'"),
    Slot("OFF_LEVEL", "-", 0.0, "'model': off above this share of the peak force"),
    Slot("ON_LEVEL", "-", 0.0, "'model': back on below this share"),
    Slot("OFF_SLIP", "-", 0.0, "'fixed': off above this practical slip"),
    Slot("ON_SLIP", "-", 0.0, "'fixed': back on below this practical slip"),
    Slot("T_BLEND", "s", 0.0, "ramp time of the outer loop's blend factor"),
    Slot("T_SLIP", "s", 0.0, "low-pass time constant of the measured slip velocity"),
    Slot("V_SWITCH", "m/s", 0.0, "below this speed the switch is frozen (and no radius estimate)"),
    Slot("BAND", "-", 0.0, "deceleration band of the switch, share of a_max"),
    Slot("RE_EST", "-", 0.0, "1: estimate the rolling radius while free rolling, 0: the model's"),
    Slot("FREE_TORQUE", "N m", 0.0, "largest torque at which the wheel counts as free rolling"),
    Slot("T_RE", "s", 0.0, "low-pass time constant of the radius estimate"),
    Slot("T_E", "s", 0.0, "low-pass time constant of the inner loop's proportional error (0: none)"),
    Slot("E_BAND", "-", 0.0, "noise band of the inner loop's proportional term, in spreads of the wheel "
                             "filter's speed estimate (0: none; docs/wheel-filter.md §6)"),
)

#: The packed parameter vector of every flatness controller: the plan, the loops, the road
#: (friction estimator, :mod:`flatbrake.control.friction_estimator`), then the wheel filter,
#: the controller model and the shaping filter.
FLATNESS_PARAMS = Layout("flatness parameters", PLAN_SLOTS + LOOP_SLOTS + ESTIMATOR_SLOTS,
                         enum="FlatnessParam",
                         tail="wheel filter (WHEEL_FILTER_PARAMS), controller model (CONTROLLER_MODEL), "
                              "then the shaping filter (SHAPING_FILTER)")
FlatnessParam = FLATNESS_PARAMS.index

#: The state vector; the shaping filter's three vectors follow the scalars.
FLATNESS_STATE = Layout("flatness state", [
    Slot("GUESS", "m/s", 0.0, "previous root vr of the inverse (warm start)"),
    Slot("MB", "N m", 0.0, "previous torque"),
    Slot("STARTED", "-", 0.0, "0 before the first sample, 1 during it, 2 after"),
    Slot("DA", "m/s^2", 0.0, "outer correction delta a"),
    Slot("DJ", "m/s^3", 0.0, "outer correction delta j"),
    Slot("IV", "m", 0.0, "integral of the speed error"),
    Slot("A_LP", "m/s^2", 0.0, "low-passed measured acceleration (derivative filter state)"),
    Slot("I_INNER", "N m", 0.0, "inner-loop integral"),
    Slot("BETA", "-", 0.0, "outer-loop blend factor"),
    Slot("ON", "-", 0.0, "outer loop switched on (1) or off (0)"),
    Slot("VR_F", "m/s", 0.0, "low-passed measured slip velocity"),
    Slot("VX", "m/s", 0.0, "last finite measured speed"),
    Slot("OMEGA", "rad/s", 0.0, "last finite measured wheel speed"),
    Slot("AX", "m/s^2", 0.0, "last finite measured acceleration"),
    Slot("AD_LP", "m/s^2", 0.0, "low-passed desired acceleration (same derivative filter)"),
    Slot("RE_HAT", "m", 0.0, "rolling radius for the kinematic conversions"),
    Slot("K_RATE", "1/s", 0.0, "K'/K of a time-varying model K = Fn s0/m, set by a caller whose load "
                               "varies (the half car, docs/half-car-control.md); 0: constant K"),
    Slot("K_RATE2", "1/s^2", 0.0, "K''/K of that time-varying K; 0: constant K"),
    Slot("E_LP", "rad/s", 0.0, "low-passed wheel-speed error of the inner loop's proportional term"),
], enum="FlatnessState", tail="wheel and acceleration filters (WHEEL_FILTER_STATE each), the speed filter "
                                "(SPEED_FILTER_STATE), then the "
                                "shaping filter: state x, mid-sample state, scratch (m values each), "
                                "the friction estimator (ESTIMATOR_STATE + the scaled model)")
FlatnessState = FLATNESS_STATE.index

#: The outputs; ``flatness-ff`` records the first five (up to ``TORQUE_FLAG``).
FLATNESS_OUTPUTS = Layout("flatness outputs", [
    Slot("MODE", "-", 0.0, "FlatnessMode"),
    Slot("VX_REF", "m/s", 0.0, "planned speed at t_k"),
    Slot("DECEL_REF", "m/s^2", 0.0, "planned deceleration at t_k"),
    Slot("SLIP_VELOCITY_REF", "m/s", 0.0, "slip velocity of the inverse"),
    Slot("TORQUE_FLAG", "-", 0.0, "TorqueFlag bits"),
    Slot("OUTER_BLEND", "-", 0.0, "outer-loop blend factor beta"),
    Slot("DECEL_CMD", "m/s^2", 0.0, "commanded deceleration -a_c"),
    Slot("OMEGA_REF", "rad/s", 0.0, "reference wheel speed of the inner loop"),
    Slot("TORQUE_FF", "N m", 0.0, "torque of the inverse"),
    Slot("PEAK_RATIO", "-", 0.0, "model's steady force at the measured slip over its peak"),
    Slot("FRICTION_SCALE", "-", 1.0, "friction scale of the model in use (1: the prior or the known road)"),
    Slot("MU_PEAK_EST", "-", 0.0, "peak friction coefficient of the model in use at the measured speed"),
    Slot("SLIP_PEAK_EST", "-", 0.0, "practical slip of that peak"),
    Slot("ROAD_CONFIDENCE", "-", 0.0, "confidence of the friction estimate, 0 (prior) to 1"),
], enum="FlatnessOutput")
FlatnessOutput = FLATNESS_OUTPUTS.index

# offsets in the packed vectors, as plain ints (compiled code cannot read the Layout objects):
# the wheel filter, the model and the shaping-filter block in the parameters; the wheel and
# speed filters' states and the shaping filter's vectors in the state (the friction
# estimator's block after them)
_WF_AT = FLATNESS_PARAMS.size
_MODEL_AT = _WF_AT + WHEEL_FILTER_PARAMS.size
_FILTER_AT = _MODEL_AT + CONTROLLER_MODEL.size
_WFS_AT = FLATNESS_STATE.size
_AFS_AT = _WFS_AT + WHEEL_FILTER_STATE.size
_SFS_AT = _AFS_AT + WHEEL_FILTER_STATE.size
_X_AT = _SFS_AT + SPEED_FILTER_STATE.size
#: Where the controller model and the shaping filter start in the packed parameters, and the
#: shaping filter's state in the packed state: for callers that run the law on slices (the
#: per-axle controllers of the half car, ``docs/half-car-control.md``).
MODEL_AT, FILTER_AT, STATE_FILTER_AT = _MODEL_AT, _FILTER_AT, _X_AT
_EST_P_AT = FLATNESS_PARAMS.names.index(ESTIMATOR_SLOTS[0].name)
_EST_P_END = _EST_P_AT + len(ESTIMATOR_SLOTS)
_EST_MODEL = ESTIMATOR_STATE.size


# -- stages ------------------------------------------------------------------------------------


@register_jitable(inline="always")
def state_views(state: Any, m: int) -> tuple[Any, Any, Any, Any]:
    """Views of the state: the :data:`FLATNESS_STATE` scalars, the filter state ``x``, mid-sample, scratch."""
    return (state[:_X_AT], state[_X_AT:_X_AT + m], state[_X_AT + m:_X_AT + 2 * m],
            state[_X_AT + 2 * m:_X_AT + 3 * m])


@register_jitable(inline="always")
def sanitise_stage(s: Any, x: Any, meas: Any, re: float,
                   outer_on: bool) -> tuple[float, float, float, bool, bool, bool]:
    """Measured ``(vx, omega, ax)`` with the last finite value for NaN/inf (``vx >= 0``), and their validity.

    On the first sample (``STARTED == 0``) initialises the state: the planned speed to the
    measured one, the radius estimate to the model's, the outer loop on.
    """
    vx_raw = meas[MeasIndex.VX]
    ok_v = math.isfinite(vx_raw)
    om_raw = meas[MeasIndex.OMEGA0]
    ok_om = math.isfinite(om_raw)
    ax_raw = meas[MeasIndex.AX]
    ok_ax = math.isfinite(ax_raw)
    if s[FlatnessState.STARTED] == 0.0:
        s[FlatnessState.VX] = max(vx_raw, 0.0) if ok_v else 0.0
        s[FlatnessState.OMEGA] = om_raw if ok_om else s[FlatnessState.VX] / re
        s[FlatnessState.RE_HAT] = re
        s[FlatnessState.AX] = ax_raw if ok_ax else 0.0
        x[x.size - 1] = s[FlatnessState.VX]
        s[FlatnessState.GUESS] = math.nan
        s[FlatnessState.ON] = 1.0
        s[FlatnessState.BETA] = 1.0 if outer_on else 0.0
        s[FlatnessState.A_LP] = s[FlatnessState.AX]
        s[FlatnessState.AD_LP] = s[FlatnessState.AX]
        s[FlatnessState.STARTED] = 1.0
    vx = max(vx_raw, 0.0) if ok_v else s[FlatnessState.VX]
    om = om_raw if ok_om else s[FlatnessState.OMEGA]
    ax = ax_raw if ok_ax else s[FlatnessState.AX]
    s[FlatnessState.VX] = vx
    s[FlatnessState.OMEGA] = om
    s[FlatnessState.AX] = ax
    return vx, om, ax, ok_v, ok_om, ok_ax


@register_jitable(inline="always")
def measure_stage(state: Any, params: Any, vx: float, om: float, ax: float,
                  dt: float) -> tuple[float, float, float]:
    """The sanitised ``(vx, omega, ax)`` through the speed, wheel and acceleration filters."""
    fp = params[_WF_AT:_MODEL_AT]
    om_f, _ = wheel_filter_step(state[_WFS_AT:_AFS_AT], fp, om, dt)
    ax_f = accel_filter_step(state[_AFS_AT:_SFS_AT], fp, ax, dt)
    return speed_filter_step(state[_SFS_AT:_X_AT], fp, vx, ax, dt), om_f, ax_f


@register_jitable(inline="always")
def predict_stage(state: Any, params: Any, mb: float, alpha: float, jerk: float,
                  peak_torque: float = math.nan) -> None:
    """The filters' inputs for the coming interval: the torque, the model's wheel acceleration and jerk.

    ``alpha = (a_c - dvr/dt)/re`` of the inverse at mid-sample (NaN outside its domain and in
    the final phase: the last prediction stays); ``jerk`` the commanded ``j_c``;
    ``peak_torque`` the model's peak tyre torque ``re m a_max`` for the spin-up bound
    (``docs/wheel-filter.md`` §7; NaN: none).
    """
    fs = state[_WFS_AT:_AFS_AT]
    fp = params[_WF_AT:_MODEL_AT]
    wheel_filter_command(fs, mb)
    wheel_filter_spin_up(fs, fp, peak_torque, mb, params[_MODEL_AT + ModelIndex.INERTIA])
    wheel_filter_predict(fs, fp, alpha)
    wheel_filter_predict(state[_AFS_AT:_SFS_AT], fp, jerk)


@register_jitable(inline="always")
def radius_stage(s: Any, params: Any, request: float, vx: float, om: float, ok: bool, re: float,
                 dt: float) -> float:
    """The rolling radius of the kinematic conversions (``Omega <-> vx - vr``), m.

    With ``RE_EST`` the ratio ``vx/Omega`` while the wheel rolls free: the first sample (no
    torque applied yet), or no request and no torque (a wheel spinning up after a release
    also has no torque but still slips). The model's ``re`` stays in the dynamics.
    """
    if params[FlatnessParam.RE_EST] > 0.0 and ok:
        first = s[FlatnessState.STARTED] == 1.0
        free = s[FlatnessState.MB] <= params[FlatnessParam.FREE_TORQUE] and (first or not (request > 0.0))
        s[FlatnessState.RE_HAT] = rolling_radius_core(s[FlatnessState.RE_HAT], re, vx, om, free, first,
                                                      params[FlatnessParam.V_SWITCH], dt,
                                                      params[FlatnessParam.T_RE])
    s[FlatnessState.STARTED] = 2.0
    return s[FlatnessState.RE_HAT]


@register_jitable(inline="always")
def limiter_stage(params: Any, mp: Any, request: float, vx: float, d_filt: float) -> float:
    """The request after the limiter at the measured speed (m/s^2); ``d_filt`` the filter's deceleration."""
    return apply_limiter_core(request, vx, d_filt, mp, int(params[FlatnessParam.LIM_KIND]),
                              params[FlatnessParam.MARGIN], params[FlatnessParam.JERK_MARGIN],
                              params[FlatnessParam.GAIN], params[FlatnessParam.V_JERK_OFF])


@register_jitable(inline="always")
def limiter_peak_stage(params: Any, mp: Any, request: float, vx: float, d_filt: float, a_max: float) -> float:
    """:func:`limiter_stage` given the model's ``a_max(vx)``: the static cut searches no peak of its own."""
    if int(params[FlatnessParam.LIM_KIND]) != 0:
        return limiter_stage(params, mp, request, vx, d_filt)
    if not (request > 0.0):
        return 0.0
    return min(request, (1.0 - params[FlatnessParam.MARGIN]) * a_max)


@register_jitable(inline="always")
def filter_mid_stage(adm: Any, bdm: Any, c: Any, x: Any, xm: Any, work: Any,
                     r: float) -> tuple[float, float, float, float]:
    """The planned flag ``(v, a, j, u)`` at mid-sample: the filter half a sample on from ``x`` (in ``xm``)."""
    for i in range(x.size):
        xm[i] = x[i]
    filter_step_core(adm, bdm, xm, r, work)
    return filter_output_core(c, xm)


@register_jitable(inline="always")
def outer_stage(s: Any, params: Any, dt: float, outer_kind: int, beta: float, ax: float, ok_v: bool,
                ok_ax: bool, v_err: float, a_k: float, dj: float) -> float:
    """``delta u`` of the outer loop (m/s^4): ``beta du_fb + (1 - beta) du_decay``.

    The jerk error uses the same filtered derivative of the measured and the desired
    acceleration, so that the filter's lag cancels in the error (zero error on the nominal
    plant); ``v_err`` is desired - measured speed at ``t_k``. While off the correction is
    held: ``delta a`` stays, the jerk correction dies out.
    """
    td = params[FlatnessParam.T_D]
    k_d = 1.0 - math.exp(-dt / td)
    j_est = (ax - s[FlatnessState.A_LP]) / td
    j_k = (a_k - s[FlatnessState.AD_LP]) / td
    if ok_ax:
        s[FlatnessState.A_LP] += k_d * (ax - s[FlatnessState.A_LP])
    s[FlatnessState.AD_LP] += k_d * (a_k - s[FlatnessState.AD_LP])
    du_fb = 0.0
    if beta > 0.0 and ok_v and ok_ax:
        du_fb = outer_correction_core(outer_kind, params[FlatnessParam.G_J], params[FlatnessParam.G_A],
                                      params[FlatnessParam.G_V], params[FlatnessParam.G_I],
                                      params[FlatnessParam.T_C], v_err, a_k - ax, j_k - j_est,
                                      s[FlatnessState.IV], dj)
    du_off = -2.0 * params[FlatnessParam.POLE] * dj
    return beta * du_fb + (1.0 - beta) * du_off


@register_jitable(inline="always")
def command_stage(a_mid: float, j_mid: float, u_mid: float, da: float, dj: float, du: float, dt: float,
                  a_lim: float, a_hi: float) -> tuple[float, float, float, int]:
    """The commanded flag ``(a_c, j_c, u_c)`` at mid-sample, ``a_c`` kept in ``[a_lim, a_hi]``.

    Returns the flag and the saturation (-1 at ``a_lim``, +1 at ``a_hi``, 0 inside).
    """
    a_c = a_mid + da + 0.5 * dt * dj + 0.125 * dt * dt * du
    j_c = j_mid + dj + 0.5 * dt * du
    u_c = u_mid + du
    saturated = 0
    if a_c < a_lim:
        a_c = a_lim
        saturated = -1
    elif a_c > a_hi:
        a_c = a_hi
        saturated = 1
    return a_c, j_c, u_c, saturated


@register_jitable(inline="always")
def load_rate_stage(s: Any, a: float, j: float, u: float) -> tuple[float, float]:
    r"""The flag ``(j, u)`` the constant-``K`` inverse needs when the model's ``K`` varies in time.

    With ``z = -a/K(t)``: ``dz/dt = -(j - a g_1)/K``, ``d2z/dt2 = -(u - 2 j g_1 - a g_2 + 2 a g_1^2)/K``,
    ``g_1 = K'/K``, ``g_2 = K''/K`` (state ``K_RATE``, ``K_RATE2``; ``docs/half-car-control.md`` §3).
    Both 0 (the quarter car): ``(j, u)`` unchanged.
    """
    g1 = s[FlatnessState.K_RATE]
    g2 = s[FlatnessState.K_RATE2]
    if g1 == 0.0 and g2 == 0.0:
        return j, u
    return j - a * g1, u - 2.0 * j * g1 - a * g2 + 2.0 * a * g1 * g1


@register_jitable(inline="always")
def inverse_stage(s: Any, mp: Any, v: float, a: float, j: float, u: float,
                  dt: float) -> tuple[float, float, float, int]:
    """The inverse at mid-sample: ``(vr, vr(t_k), Mb_ff, DomainFlag)``; NaN torque outside the domain."""
    vr, _, _, vr_dot, mb_ff, _, flag = inverse_core(v, a, j, u, mp, s[FlatnessState.GUESS])
    if flag == 0:
        s[FlatnessState.GUESS] = vr
        return vr, vr - 0.5 * dt * vr_dot, mb_ff, flag
    return vr, vr, mb_ff, flag


@register_jitable(inline="always")
def band_error_core(e: float, b: float) -> float:
    r"""The wheel-speed error outside the noise band ``b`` (rad/s): :math:`e^3/(e^2 + b^2)`.

    Odd and monotone; slope :math:`(e^4 + 3 e^2 b^2)/(e^2 + b^2)^2`, 0 at ``e = 0`` and 1 for
    :math:`|e| \gg b`; it differs from ``e`` by at most ``b/2`` (at ``|e| = b``). ``b = 0``: ``e``.
    """
    if not b > 0.0:
        return e
    e2 = e * e
    return e * e2 / (e2 + b * b)


@register_jitable(inline="always")
def inner_stage(s: Any, params: Any, inner_kind: int, vx: float, om: float, ok: bool, vr_k: float,
                re_k: float, dt: float, band: float = 0.0) -> tuple[float, float, float]:
    """The inner wheel-speed loop: ``(error, Omega_ref, torque)``; error and torque 0 when off.

    With ``T_E > 0`` the proportional term acts on the error low-passed over ``T_E``
    (``docs/wheel-filter.md`` §5); with a noise band ``band > 0`` (rad/s) on the part of the
    error outside it (:func:`band_error_core`, §6). The returned error, which the integral
    takes, is the raw one.
    """
    e = 0.0
    omega_ref = math.nan
    if math.isfinite(vr_k):
        omega_ref = (vx - vr_k) / re_k
        if inner_kind != INNER_OFF and ok:
            e = om - omega_ref
    e_p = e
    t_e = params[FlatnessParam.T_E]
    if t_e > 0.0:
        s[FlatnessState.E_LP] += (1.0 - math.exp(-dt / t_e)) * (e - s[FlatnessState.E_LP])
        e_p = s[FlatnessState.E_LP]
    e_p = band_error_core(e_p, band)
    fb = params[FlatnessParam.KP] * e_p + (s[FlatnessState.I_INNER] if inner_kind == INNER_PI else 0.0)
    if inner_kind == INNER_OFF:
        fb = 0.0
    return e, omega_ref, fb


@register_jitable(inline="always")
def final_phase_stage(mb_ff: float, fb: float, d_c: float, v: float, w: float, mp: Any, v_lo: float,
                      v_hi: float) -> float:
    """The torque asked for (N m): the inverse's plus the inner loop's, blended into the quasi-static one.

    ``w`` is the stop weight at speed ``v``. Outside the domain (``Mb_ff`` NaN) the
    quasi-static torque stands in and the inner loop stays on.
    """
    if w >= 1.0:
        return quasi_static_torque_core(d_c, mp)
    if math.isfinite(mb_ff):
        return final_phase_torque_core(mb_ff + fb, d_c, v, mp, v_lo, v_hi)
    return quasi_static_torque_core(d_c, mp) + fb


@register_jitable(inline="always")
def constraints_stage(s: Any, params: Any, inner_kind: int, mb_total: float, e: float, w: float,
                      dt: float) -> tuple[float, int]:
    """Torque limits and the inner loop's conditional integration: ``(Mb, TorqueFlag bits)``."""
    torque_max = params[FlatnessParam.TORQUE_MAX]
    mb, tflag = constrain_torque_core(mb_total, s[FlatnessState.MB], dt, torque_max,
                                      params[FlatnessParam.RATE_MAX])
    s[FlatnessState.MB] = mb
    if inner_kind == INNER_PI and w == 0.0:
        s[FlatnessState.I_INNER] = inner_integrate_core(s[FlatnessState.I_INNER], e, params[FlatnessParam.KI],
                                                        dt, mb_total, mb, torque_max)
    return mb, tflag


@register_jitable(inline="always")
def peak_ratio_stage(s: Any, params: Any, mp: Any, dt: float, vx: float, om: float, ok: bool, re_k: float,
                     a_max: float, vr_peak: float) -> float:
    """The measured slip velocity, low-passed, through the model's steady characteristic (-).

    ``a_max`` and ``vr_peak``: the model's peak at ``vx`` (:func:`~flatbrake.control.flatness.peak_core`).
    """
    t_slip = params[FlatnessParam.T_SLIP]
    k_slip = 1.0 - math.exp(-dt / t_slip) if t_slip > 0.0 else 1.0
    if ok:
        s[FlatnessState.VR_F] += k_slip * (vx - re_k * om - s[FlatnessState.VR_F])
    return peak_ratio_at_core(vx, s[FlatnessState.VR_F], mp, a_max, vr_peak)


@register_jitable(inline="always")
def switch_stage(s: Any, params: Any, x: Any, dt: float, vx: float, ok: bool, ratio: float, a_max: float,
                 beta: float, v_err: float, a_k: float, saturated: int, mode: int) -> int:
    """The outer loop's switch and blend factor; returns the mode (``OUTER_OFF``, ``SWITCHING``).

    ``a_max`` is the model's largest deceleration at ``vx`` (the scale of the deceleration band).
    """
    was_on = s[FlatnessState.ON] > 0.0
    now_on = was_on
    if vx > params[FlatnessParam.V_SWITCH] and ok:
        band = params[FlatnessParam.BAND] * a_max
        now_on = switch_core(was_on, int(params[FlatnessParam.SW_KIND]), ratio, s[FlatnessState.VR_F] / vx,
                             params[FlatnessParam.OFF_LEVEL], params[FlatnessParam.ON_LEVEL],
                             params[FlatnessParam.OFF_SLIP], params[FlatnessParam.ON_SLIP],
                             -s[FlatnessState.A_LP], -a_k, band)
    if now_on and not was_on:
        # re-initialise the flat trajectory's speed from the measurement (no error jump)
        x[x.size - 1] = vx
        s[FlatnessState.IV] = 0.0
    s[FlatnessState.ON] = 1.0 if now_on else 0.0
    beta_new = blend_step_core(beta, s[FlatnessState.ON], dt, params[FlatnessParam.T_BLEND])
    if beta_new == 0.0:
        x[x.size - 1] = vx  # while off the planned speed follows the measured one
    if beta > 0.0 and saturated == 0:
        s[FlatnessState.IV] += v_err * dt
    s[FlatnessState.BETA] = beta_new
    if mode == FlatnessMode.TRACKING:
        if beta_new == 0.0 and beta == 0.0:
            return FlatnessMode.OUTER_OFF.value
        if beta_new < 1.0 or beta < 1.0:
            return FlatnessMode.SWITCHING.value
    return mode


@register_jitable(inline="always")
def outputs_stage(out: Any, mode: int, v_k: float, a_k: float, vr: float, tflag: int, beta: float,
                  d_c: float, omega_ref: float, mb_ff: float, ratio: float) -> None:
    """Write the outputs at ``t_k`` (as many of :data:`FLATNESS_OUTPUTS` as ``out`` holds)."""
    out[FlatnessOutput.MODE] = mode
    out[FlatnessOutput.VX_REF] = max(v_k, 0.0)
    out[FlatnessOutput.DECEL_REF] = -a_k
    out[FlatnessOutput.SLIP_VELOCITY_REF] = vr
    out[FlatnessOutput.TORQUE_FLAG] = tflag
    if out.shape[0] > FlatnessOutput.PEAK_RATIO:
        out[FlatnessOutput.OUTER_BLEND] = beta
        out[FlatnessOutput.DECEL_CMD] = d_c
        out[FlatnessOutput.OMEGA_REF] = omega_ref
        out[FlatnessOutput.TORQUE_FF] = mb_ff
        out[FlatnessOutput.PEAK_RATIO] = ratio


@register_jitable(inline="always")
def advance_stage(s: Any, ad: Any, bd: Any, c: Any, x: Any, work: Any, r: float, outer_on: bool, da: float,
                  dj: float, du: float, dt: float, a_lim: float, limited: bool, idle: bool) -> None:
    """The filter one exact sample on, the correction chain (kept inside the limits), the idle reset."""
    filter_step_core(ad, bd, x, r, work)
    if outer_on:
        da += dt * dj + 0.5 * dt * dt * du
        dj += dt * du
        a_next = filter_output_core(c, x)[1]
        if a_next + da < a_lim:
            da = a_lim - a_next
            dj = max(dj, 0.0)
        elif da > 0.0 and limited:
            da = 0.0
            dj = min(dj, 0.0)
        elif a_next + da > 0.0:
            da = -a_next
            dj = min(dj, 0.0)
        if idle:
            da = 0.0
            dj = 0.0
            s[FlatnessState.IV] = 0.0
        s[FlatnessState.DA] = da
        s[FlatnessState.DJ] = dj
    if idle:
        s[FlatnessState.I_INNER] = 0.0


@register_jitable(inline="always")
def road_stage(state: Any, m: int, params: Any, mp0: Any, vx: float, om: float, ax: float, ok: bool,
               ok_ax: bool, re_k: float, request: float,
               dt: float) -> tuple[bool, Any, Any, float, float]:
    """The road (``docs/friction-estimation.md``): ``(estimate, estimator state, model, a_max, vr_peak)``.

    With the road known (``ROAD`` 0) the model as given; otherwise the friction estimator
    one sample on (:mod:`flatbrake.control.friction_estimator`) and the controller model
    with its friction scaled to the estimate, so that the limiter's ``a_max``, the inverse,
    the peak ratio and the switch all follow the road. When the estimate falls below the
    plan (the filter's deceleration above the new limit), the plan is re-initialised at the
    new limit, so that the commanded flag stays inside the new model's domain.

    ``(a_max, vr_peak)``: the peak of the model in use at ``vx``, from one peak search per
    sample. Scaling the whole characteristic, the scaled model's peak is ``theta`` times the
    prior's at the prior's slip velocity, so the prior's peak serves the estimator and the
    controller alike.
    """
    es = state[_X_AT + 3 * m:_X_AT + 3 * m + ESTIMATOR_STATE_SIZE]
    a_max, vr_peak = peak_core(vx, mp0)
    if not params[FlatnessParam.ROAD] > 0.0:
        return False, es, mp0, a_max, vr_peak
    ep = params[_EST_P_AT:_EST_P_END]
    theta = estimator_step_core(es, ep, mp0, vx, om, ax, ok, ok_ax, re_k, state[FlatnessState.MB],
                                request > 0.0, a_max, vr_peak, dt)
    mp = es[_EST_MODEL:]
    if ep[EstParam.EST_SCALING] == 0.0:
        a_max *= theta
    else:
        a_max, vr_peak = peak_core(vx, mp)
    # the road gives less than planned: re-plan from the new limit. The filter is a chain of
    # lags (docs/trajectory.md); every stage above the limit is set to it, so the plan rests
    # there (no jerk into the new peak); the planned speed stays
    x = state[_X_AT:_X_AT + m]
    d_cap = (1.0 - params[FlatnessParam.MARGIN]) * a_max
    if x[m - 2] > d_cap > 0.0:
        for i in range(m - 1):
            x[i] = min(x[i], d_cap)
    return True, es, mp, a_max, vr_peak


@register_jitable(inline="always")
def peak_guard_stage(out: Any, s: Any, es: Any, estimate: bool, outer_on: bool, da: float, vx: float,
                     mp: Any, a_max: float, vr_peak: float) -> None:
    """The road's outputs; a wheel at the estimated peak slip is not pushed beyond it by the outer loop.

    ``da`` is the correction before :func:`advance_stage`; at or beyond the estimated peak
    slip velocity ``vr_peak`` (measured: the estimator's low-passed slip velocity) ``delta a``
    may not grow in deceleration. Outputs: the friction scale, the model's peak ``(mu, slip)``
    at ``vx`` and the estimate's confidence (1 with the road known).
    """
    if estimate and outer_on and es[EstState.VR_F] >= vr_peak and s[FlatnessState.DA] < da:
        s[FlatnessState.DA] = da
        s[FlatnessState.DJ] = max(s[FlatnessState.DJ], 0.0)
    if out.shape[0] > FlatnessOutput.ROAD_CONFIDENCE:
        out[FlatnessOutput.FRICTION_SCALE] = es[EstState.THETA] if estimate else 1.0
        out[FlatnessOutput.MU_PEAK_EST] = a_max * mp[ModelIndex.MASS] / mp[ModelIndex.NORMAL_LOAD]
        out[FlatnessOutput.SLIP_PEAK_EST] = vr_peak / vx if vx > 0.0 else 0.0
        out[FlatnessOutput.ROAD_CONFIDENCE] = es[EstState.CONF] if estimate else 1.0


@register_jitable(inline="always")
def lead_stage(params: Any, mp: Any, mb: float, jerk: float) -> float:
    r"""The torque sent to the actuator: ``Mb + T dMb_qs/dt``, in ``[0, TORQUE_MAX]`` (N m).

    ``T = ACT_LEAD`` is the actuator's nominal lag + delay (``docs/feedback.md`` §9): the
    first-order lag with delay ``G(s) = e^{-s T_d}/(1 + s tau)`` has
    ``1/G = 1 + s (tau + T_d) + O(s^2)``, so its output of ``M + T dM/dt`` is ``M`` to second
    order. ``dMb_qs/dt = -(m re + J/re) j`` is the rate of the planned torque from the shaping
    filter's jerk ``jerk`` at mid-sample (the plan's, smooth and free of measurement noise).
    ``T = 0``: ``Mb`` itself. ``Mb`` (state ``MB``) stays the torque the filters, the estimator
    and the rate limit see: what the compensated actuator applies.
    """
    lead = params[FlatnessParam.ACT_LEAD]
    if lead == 0.0 or not mb > 0.0 or not math.isfinite(jerk):
        return mb
    out = mb + lead * quasi_static_torque_core(-jerk, mp)
    return min(max(out, 0.0), params[FlatnessParam.TORQUE_MAX])


# -- the step ----------------------------------------------------------------------------------


@register_jitable
def flatness_step(state: Any, params: Any, meas: Any, request: float, dt: float,
                  torque_out: Any, outputs_out: Any) -> None:
    """One sample of a flatness controller (see the module docstring for the stages)."""
    mp = params[_MODEL_AT:_FILTER_AT]
    m, ad, bd, adm, bdm, c = unpack_filter(params, _FILTER_AT)
    s, x, xm, work = state_views(state, m)
    re = mp[ModelIndex.RADIUS]
    outer_kind = int(params[FlatnessParam.OUTER_KIND])
    outer_on = outer_kind != OUTER_OFF
    inner_kind = int(params[FlatnessParam.INNER_KIND])
    planned = params[FlatnessParam.PLANNED_SPEED] > 0.0

    # 1. measurement (the loops use the filtered om, ax_f, the estimator the readings om_r, ax), radius
    vx, om_r, ax, ok_v, ok_om, ok_ax = sanitise_stage(s, x, meas, re, outer_on)
    vx, om, ax_f = measure_stage(state, params, vx, om_r, ax, dt)
    ok = ok_v and ok_om
    re_k = radius_stage(s, params, request, vx, om, ok, re, dt)
    estimate, es, mp, a_max, vr_peak = road_stage(state, m, params, mp, vx, om_r, ax, ok, ok_ax, re_k,
                                                  request, dt)

    # 2. limiter and shaping filter (one peak search serves limit, peak ratio and switch)
    r = limiter_peak_stage(params, mp, request, vx, x[m - 2], a_max)
    v_mid, a_mid, j_mid, u_mid = filter_mid_stage(adm, bdm, c, x, xm, work, r)
    v_k, a_k, _, _ = filter_output_core(c, x)

    # 3. outer loop and the commanded flag
    beta = s[FlatnessState.BETA]
    da, dj, du = s[FlatnessState.DA], s[FlatnessState.DJ], 0.0
    a_lim = -math.inf
    limited, saturated = False, 0
    if planned:
        v_inv = max(v_mid, 0.0)
        v_stop = min(vx, v_inv)
        a_c, j_c, u_c = a_mid, j_mid, u_mid
    else:
        a_lim = -(1.0 - params[FlatnessParam.MARGIN]) * a_max
        if outer_on:
            du = outer_stage(s, params, dt, outer_kind, beta, ax_f, ok_v, ok_ax, v_k - vx, a_k, dj)
        # the limiter cut the request: the driver wants more, so the outer loop may add
        # deceleration but not take any away from the plan
        limited = request > r + 1e-9
        a_c, j_c, u_c, saturated = command_stage(a_mid, j_mid, u_mid, da, dj, du, dt, a_lim,
                                                 a_mid if limited else 0.0)
        v_stop = vx
        v_inv = max(vx + 0.5 * dt * a_c, 0.0)

    # 4. inverse (skipped where only the quasi-static torque acts)
    v_lo, v_hi = params[FlatnessParam.V_LO], params[FlatnessParam.V_HI]
    w = stop_weight_core(v_stop, v_lo, v_hi)
    mode = FlatnessMode.FINAL.value if w > 0.0 else FlatnessMode.TRACKING.value
    vr = vr_k = mb_ff = math.nan
    if w < 1.0:
        j_inv, u_inv = load_rate_stage(s, a_c, j_c, u_c)
        vr, vr_k, mb_ff, flag = inverse_stage(s, mp, v_inv, a_c, j_inv, u_inv, dt)
        if flag != 0 and (planned or w == 0.0):
            mode = FlatnessMode.OUTSIDE.value

    # 5.-6. inner loop, final phase, torque limits
    spread = wheel_filter_spread(state[_WFS_AT:_AFS_AT], params[_WF_AT:_MODEL_AT])
    band = params[FlatnessParam.E_BAND] * spread
    e, omega_ref, fb = inner_stage(s, params, inner_kind, vx, om, ok, vr_k, re_k, dt, band)
    mb_total = final_phase_stage(mb_ff, fb, -a_c, v_stop, w, mp, v_lo, v_hi)
    mb, tflag = constraints_stage(s, params, inner_kind, mb_total, e, w, dt)

    # 7. switch of the outer loop (the peak ratio also when it is recorded)
    ratio = 0.0
    if outer_on or outputs_out.shape[0] > FlatnessOutput.PEAK_RATIO:
        ratio = peak_ratio_stage(s, params, mp, dt, vx, om, ok, re_k, a_max, vr_peak)
    if outer_on:
        mode = switch_stage(s, params, x, dt, vx, ok, ratio, a_max, beta, v_k - vx, a_k, saturated, mode)

    # 8. outputs at t_k, then advance
    idle = r <= 0.0 and -a_c <= 0.0 and mb <= 0.0
    mode = FlatnessMode.IDLE.value if idle else mode
    outputs_stage(outputs_out, mode, v_k, a_k, vr, tflag, beta, -a_c, omega_ref, mb_ff, ratio)
    advance_stage(s, ad, bd, c, x, work, r, outer_on, da, dj, du, dt, a_lim, limited, idle)
    peak_guard_stage(outputs_out, s, es, estimate, outer_on, da, vx, mp, a_max, vr_peak)
    predict_stage(state, params, mb, (a_c - 2.0 * (vr - vr_k) / dt) / re_k, j_c,
                  re * mp[ModelIndex.MASS] * a_max)
    torque_out[:] = lead_stage(params, mp, mb, j_mid)


# -- packing and the controllers' common base --------------------------------------------------


def check_one_wheel(name: str, env: ControllerEnv) -> None:
    """:class:`ParameterError` unless the plant has one braked wheel (the controller's one model)."""
    if isinstance(env, ControllerEnv) and env.n_wheels != 1:
        raise ParameterError(
            f"controller {name!r} controls one wheel with one quarter-car model, but the plant has "
            f"{env.n_wheels} braked wheels ({', '.join(env.wheel_names)}); use a one-wheel plant "
            "(quarter-car, rigid-ring) or a controller that runs per wheel (five-phase-abs, slip-pi, "
            "bang-bang)"
        )


def plan_values(p: Any, env: ControllerEnv) -> dict[str, float]:
    """The :data:`PLAN_SLOTS` of ``p`` (``filter``, ``limiter``, ``stop`` groups) and ``env``."""
    return {
        "LIM_KIND": p.limiter.kind_code,
        "MARGIN": p.limiter.margin,
        "JERK_MARGIN": p.limiter.jerk_margin,
        "GAIN": 1.0 / (peak_impulse_factor(p.filter.order) * p.filter.omega),
        "V_JERK_OFF": p.limiter.v_jerk_off,
        "V_LO": p.stop.v_lo,
        "V_HI": p.stop.v_hi,
        "TORQUE_MAX": env.torque_max,
        "RATE_MAX": env.rate_max,
        "ACT_LEAD": (env.actuator_tau + env.actuator_delay)
        if lead_on(getattr(p, "actuator_compensation", "off"), env) else 0.0,
    }


def lead_on(mode: str, env: ControllerEnv) -> bool:
    """Whether the feed-forward is led (``docs/feedback.md`` §9): ``mode`` ``"all"``, or
    ``"first-order"`` with a first-order actuator (``env.actuator_order`` 1)."""
    return mode == "all" or (mode == "first-order" and env.actuator_order == 1)


def loop_values(inner: InnerLoopParams, outer: OuterLoopParams, switch: SwitchParams,
                filtered: bool = False) -> dict[str, float]:
    """The :data:`LOOP_SLOTS` of the three loop groups; the commanded flag at the measured speed.

    ``filtered``: the controller filters its measurements (the wheel filter runs), so the jerk
    estimate takes ``outer.filtered_derivative_time``.
    """
    g, tc = outer_gains(outer)
    return {
        "PLANNED_SPEED": 0.0,
        "INNER_KIND": inner.kind_code,
        "KP": inner.gain,
        "KI": inner.gain / inner.integral_time,
        "OUTER_KIND": outer.kind_code,
        "G_J": g[0], "G_A": g[1], "G_V": g[2], "G_I": g[3],
        "T_C": tc,
        "POLE": outer.pole,
        "T_D": outer.filtered_derivative_time if filtered else outer.derivative_time,
        "SW_KIND": switch.kind_code,
        "OFF_LEVEL": switch.off_level,
        "ON_LEVEL": switch.on_level,
        "OFF_SLIP": switch.off_slip,
        "ON_SLIP": switch.on_slip,
        "T_BLEND": switch.blend_time,
        "T_SLIP": switch.slip_filter_time,
        "V_SWITCH": switch.v_min,
        "BAND": switch.decel_band,
        "RE_EST": 1.0 if inner.radius_estimate else 0.0,
        "FREE_TORQUE": inner.free_torque,
        "T_RE": inner.radius_filter_time,
        "T_E": inner.error_filter_time,
        "E_BAND": inner.noise_band,
    }


def law_params(p: Any, env: ControllerEnv, model: np.ndarray, slots: Mapping[str, float]) -> np.ndarray:
    """Packed parameters of the one-wheel law: plan and loop/estimator ``slots``, wheel filter,
    the packed controller ``model`` (:data:`~flatbrake.control.model.CONTROLLER_MODEL`), the
    shaping filter of ``p.filter``. Also the per-axle blocks of the half car's controllers."""
    filt = ShapingFilter(p.filter, env.dt)
    wf = pack_wheel_filter(getattr(p, "wheel_filter", WheelFilterParams(kind="off")), env.dt, env.teeth,
                           float(model[ModelIndex.INERTIA]))
    return FLATNESS_PARAMS.pack(plan_values(p, env), **slots, tail=np.concatenate([wf, model, filt.packed()]))


def law_state(p: Any, model: np.ndarray) -> np.ndarray:
    """Initial state of the one-wheel law for parameters ``p`` and the packed controller ``model``."""
    m = p.filter.order + 1
    wf = WHEEL_FILTER_STATE.defaults()
    filters = [FLATNESS_STATE.defaults(), wf, wf.copy(), SPEED_FILTER_STATE.defaults()]
    return np.concatenate([*filters, np.zeros(3 * m), estimator_initial_state(model)])


class FlatnessBaseController(ArrayController):
    """Common base of the flatness controllers: one step, one kernel code, one wheel.

    Subclasses implement :meth:`loop_values` (the :data:`LOOP_SLOTS`; none for the pure
    feed-forward) and set ``Params`` with ``model``, ``filter``, ``limiter`` and ``stop``.
    """

    step_fn = staticmethod(flatness_step)
    output_names = tuple(n.lower() for n in FLATNESS_OUTPUTS.names)
    wheel_counts = (1,)

    def __init__(self, params: Any, env: ControllerEnv) -> None:
        check_one_wheel(self.name, env)
        super().__init__(params, env)

    def loop_values(self) -> dict[str, float]:
        """Values of the :data:`LOOP_SLOTS` (empty: their defaults, the loops off)."""
        return {}

    def road_values(self) -> dict[str, float]:
        """Values of the estimator's slots: ``model.road`` and the ``estimator`` group, if there is one.

        Without an ``estimator`` group (``flatness-ff``, no feedback) the slots keep their
        defaults: the road as the model gives it.
        """
        est = getattr(self.params, "estimator", None)
        if est is None:
            return {}
        return estimator_slot_values(self.params.model.road, est)  # type: ignore[attr-defined]

    def pack_params(self) -> np.ndarray:
        return law_params(self.params, self.env, self.params.model.packed(),  # type: ignore[attr-defined]
                          {**self.loop_values(), **self.road_values()})

    def initial_state(self) -> np.ndarray:
        return law_state(self.params, self.params.model.packed())  # type: ignore[attr-defined]

    def compiled(self) -> CompiledController:
        # one law for the family: share one kernel specialisation instead of compiling it per kind
        return CompiledController(FLATNESS_KIND, self._p.copy(), np.array(self.initial_state(), dtype=float))
