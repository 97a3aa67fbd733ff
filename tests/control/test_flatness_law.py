"""The stages of the flatness controllers' compiled law, one by one (thesis §5-§6, ``docs/feedback.md``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.control import flatness_law as fl
from flatbrake.control.base import ControllerEnv, MeasIndex
from flatbrake.control.feedback import INNER_OFF, INNER_P, INNER_PI
from flatbrake.control.flatness import decel_max_core, inverse_core
from flatbrake.control.flatness_law import FLATNESS_PARAMS, FLATNESS_STATE, FlatnessMode, FlatnessParam
from flatbrake.control.flatness_law import FlatnessState as S
from flatbrake.control.limiter import apply_limiter_core, final_phase_torque_core, quasi_static_torque_core
from flatbrake.control.model import ControllerModelParams, ModelIndex
from flatbrake.control.registry import make_controller
from flatbrake.control.shaping import SHAPING_FILTER, ShapingFilter, ShapingFilterParams, unpack_filter

ENV = ControllerEnv(1, ("wheel",), 1e-3, 2500.0, 1e9, (0.31,))
MP = ControllerModelParams().packed()
RE = float(MP[ModelIndex.RADIUS])


def _state() -> np.ndarray:
    return FLATNESS_STATE.defaults()


def _params(name: str = "flatness", **kw: float) -> np.ndarray:
    p = make_controller(name, {}, ENV).compiled().params.copy()
    for k, v in kw.items():
        p[FlatnessParam[k]] = v
    return p


def _meas(vx: float, ax: float, omega: float) -> np.ndarray:
    a = np.zeros(MeasIndex.OMEGA0 + 1)
    a[MeasIndex.VX], a[MeasIndex.AX], a[MeasIndex.OMEGA0] = vx, ax, omega
    return a


def test_sanitise_initialises_then_holds_the_last_finite_values() -> None:
    s, x = _state(), np.zeros(4)
    vx, om, ax, ok_v, ok_om, ok_ax = fl.sanitise_stage(s, x, _meas(20.0, -1.0, 64.0), RE, True)
    assert (vx, om, ax, ok_v, ok_om, ok_ax) == (20.0, 64.0, -1.0, True, True, True)
    assert x[-1] == 20.0 and s[S.STARTED] == 1.0 and s[S.BETA] == 1.0 and s[S.RE_HAT] == RE
    assert math.isnan(s[S.GUESS])
    vx, om, ax, ok_v, ok_om, ok_ax = fl.sanitise_stage(s, x, _meas(math.nan, math.inf, -math.inf), RE, True)
    assert (vx, om, ax) == (20.0, 64.0, -1.0) and not (ok_v or ok_om or ok_ax)
    assert fl.sanitise_stage(s, x, _meas(-3.0, 0.0, 1.0), RE, True)[0] == 0.0  # negative speed -> 0
    s2 = _state()
    fl.sanitise_stage(s2, np.zeros(4), _meas(10.0, 0.0, 30.0), RE, False)
    assert s2[S.BETA] == 0.0  # no outer loop: blend factor 0 from the start


def test_radius_stage_measures_the_free_rolling_radius_only_when_asked() -> None:
    s = _state()
    s[S.STARTED], s[S.RE_HAT] = 1.0, RE
    assert fl.radius_stage(s, _params(), 0.0, 20.0, 20.0 / 0.3, True, RE, 1e-3) == pytest.approx(0.3)
    assert s[S.STARTED] == 2.0
    s2 = _state()
    s2[S.STARTED], s2[S.RE_HAT] = 1.0, RE
    assert fl.radius_stage(s2, _params(RE_EST=0.0), 0.0, 20.0, 20.0 / 0.3, True, RE, 1e-3) == RE


def test_limiter_stage_is_the_configured_limiter() -> None:
    p = _params()
    d = fl.limiter_stage(p, MP, 12.0, 20.0, 1.0)
    kind = int(p[FlatnessParam.LIM_KIND])
    assert d == apply_limiter_core(12.0, 20.0, 1.0, MP, kind, p[FlatnessParam.MARGIN],
                                   p[FlatnessParam.JERK_MARGIN], p[FlatnessParam.GAIN],
                                   p[FlatnessParam.V_JERK_OFF])
    assert d < 12.0  # beyond the attainable deceleration: cut


def test_filter_block_is_self_describing_and_mid_stage_is_the_half_step() -> None:
    filt = ShapingFilter(ShapingFilterParams(order=3, omega=40.0), 1e-3)
    block = filt.packed()
    assert SHAPING_FILTER.unpack(block) == {"N": 4.0} and "Ad" in SHAPING_FILTER.describe(block)
    m, ad, _, adm, bdm, c = unpack_filter(block, 0)
    assert m == 4 and np.array_equal(ad, filt.ad) and np.array_equal(bdm, filt.bd_mid)
    x = filt.initial_state(20.0, 3.0)
    xm, work = np.zeros(4), np.zeros(4)
    v, a, j, u = fl.filter_mid_stage(adm, bdm, c, x, xm, work, 6.0)
    half = filt.output(x @ filt.ad_mid.T + 6.0 * filt.bd_mid)
    ref = tuple(float(q) for q in (half.vx, half.a, half.j, half.u))
    assert (v, a, j, u) == pytest.approx(ref, rel=1e-12)
    assert x.tolist() == filt.initial_state(20.0, 3.0).tolist()  # the plan itself does not move


def test_outer_stage_decays_the_jerk_correction_while_off() -> None:
    p = _params()
    s = _state()
    du = fl.outer_stage(s, p, 1e-3, 0, 0.0, -8.0, True, True, 0.1, -8.0, 0.5)
    assert du == pytest.approx(-2.0 * p[FlatnessParam.POLE] * 0.5)
    du_on = fl.outer_stage(_state(), p, 1e-3, 0, 1.0, -8.0, True, True, 0.1, -8.0, 0.0)
    assert du_on > 0.0  # planned speed above the measured one (speed error 0.1 m/s): du > 0


def test_command_stage_keeps_the_commanded_deceleration_inside_the_limits() -> None:
    assert fl.command_stage(-5.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1e-3, -9.0, 0.0) == (-5.0, 0.0, 0.0, 0)
    assert fl.command_stage(-5.0, 0.0, 0.0, -6.0, 0.0, 0.0, 1e-3, -9.0, 0.0)[::3] == (-9.0, -1)
    assert fl.command_stage(-5.0, 0.0, 0.0, 6.0, 0.0, 0.0, 1e-3, -9.0, 0.0)[::3] == (0.0, 1)


def test_inverse_stage_warm_starts_and_gives_the_slip_velocity_at_the_sample() -> None:
    s = _state()
    s[S.GUESS] = math.nan
    vr, vr_k, mb, flag = fl.inverse_stage(s, MP, 20.0, -5.0, -1.0, 0.0, 1e-3)
    ref = inverse_core(20.0, -5.0, -1.0, 0.0, MP, math.nan)
    assert flag == 0 and s[S.GUESS] == vr == ref[0] and mb == ref[4]
    assert vr_k == vr - 0.5e-3 * ref[3]
    a_out = -1.5 * decel_max_core(20.0, MP)
    vr, vr_k, mb, flag = fl.inverse_stage(s, MP, 20.0, a_out, -1.0, 0.0, 1e-3)
    assert flag != 0 and math.isnan(mb) and s[S.GUESS] == ref[0]


def test_inner_stage_p_pi_and_off() -> None:
    p = _params()
    s = _state()
    s[S.I_INNER] = 7.0
    e, om_ref, fb = fl.inner_stage(s, p, INNER_PI, 20.0, 60.0, True, 1.0, 0.3, 1e-3)
    assert om_ref == pytest.approx(19.0 / 0.3) and e == pytest.approx(60.0 - 19.0 / 0.3)
    assert fb == pytest.approx(p[FlatnessParam.KP] * e + 7.0)
    kp = p[FlatnessParam.KP]
    assert fl.inner_stage(s, p, INNER_P, 20.0, 60.0, True, 1.0, 0.3, 1e-3)[2] == pytest.approx(kp * e)
    assert fl.inner_stage(s, p, INNER_OFF, 20.0, 60.0, True, 1.0, 0.3, 1e-3)[::2] == (0.0, 0.0)
    assert fl.inner_stage(s, p, INNER_PI, 20.0, 60.0, False, 1.0, 0.3, 1e-3)[0] == 0.0  # invalid measurement
    assert s[S.E_LP] == 0.0  # T_E = 0: no error filter


def test_inner_stage_error_filter_low_passes_the_proportional_term_only() -> None:
    p = _params()
    p[FlatnessParam.T_E] = 0.005
    s = _state()
    e_raw = 60.0 - 19.0 / 0.3
    a = 1.0 - math.exp(-1e-3 / 0.005)
    e, _, fb = fl.inner_stage(s, p, INNER_P, 20.0, 60.0, True, 1.0, 0.3, 1e-3)
    assert e == pytest.approx(e_raw) and fb == pytest.approx(p[FlatnessParam.KP] * a * e_raw)
    for _ in range(200):  # a constant error: the filter's output goes to it (first order)
        e, _, fb = fl.inner_stage(s, p, INNER_P, 20.0, 60.0, True, 1.0, 0.3, 1e-3)
    assert fb == pytest.approx(p[FlatnessParam.KP] * e_raw * (1.0 - (1.0 - a) ** 201), rel=1e-9)


def test_noise_band_closed_form() -> None:
    # e^3/(e^2 + b^2): odd, monotone, slope 0 at 0 and -> 1, within b/2 of e (equality at |e| = b)
    b = 0.2
    e = np.linspace(-3.0, 3.0, 6001)
    f = np.array([fl.band_error_core(float(x), b) for x in e])
    np.testing.assert_allclose(f, -f[::-1], atol=1e-15)
    assert np.all(np.diff(f) > 0.0)
    assert np.max(np.abs(f - e)) == pytest.approx(b / 2.0, rel=1e-6)
    assert fl.band_error_core(b, b) == pytest.approx(b / 2.0)
    h = 1e-6
    assert (fl.band_error_core(h, b) - fl.band_error_core(-h, b)) / (2 * h) == pytest.approx(0.0, abs=1e-9)
    assert fl.band_error_core(100.0, b) == pytest.approx(100.0, rel=1e-5)
    assert fl.band_error_core(0.37, 0.0) == 0.37  # no band: the error itself


def test_inner_stage_noise_band_acts_on_the_proportional_term_only() -> None:
    p = _params()
    s = _state()
    s[S.I_INNER] = 7.0
    kp = p[FlatnessParam.KP]
    e_raw = 60.0 - 19.0 / 0.3
    e, _, fb = fl.inner_stage(s, p, INNER_PI, 20.0, 60.0, True, 1.0, 0.3, 1e-3, 0.5)
    assert e == pytest.approx(e_raw)  # the integral takes the raw error
    assert fb == pytest.approx(kp * e_raw ** 3 / (e_raw ** 2 + 0.25) + 7.0)


def test_final_phase_stage_blends_and_stands_in_outside_the_domain() -> None:
    q = quasi_static_torque_core(6.0, MP)
    assert fl.final_phase_stage(900.0, 10.0, 6.0, 0.2, 1.0, MP, 0.5, 1.0) == q
    assert fl.final_phase_stage(math.nan, 10.0, 6.0, 5.0, 0.0, MP, 0.5, 1.0) == q + 10.0
    assert fl.final_phase_stage(900.0, 10.0, 6.0, 0.75, 0.5, MP, 0.5, 1.0) == \
        final_phase_torque_core(910.0, 6.0, 0.75, MP, 0.5, 1.0)


def test_constraints_stage_limits_and_stops_the_integral_at_a_limit() -> None:
    p = _params(RATE_MAX=1e5)
    s = _state()
    mb, flag = fl.constraints_stage(s, p, INNER_PI, 5000.0, 1.0, 0.0, 1e-3)
    assert mb == 100.0 and flag & 4 and s[S.MB] == 100.0 and s[S.I_INNER] == 0.0  # pushing into the limit
    mb, _ = fl.constraints_stage(s, p, INNER_PI, 150.0, 1.0, 0.0, 1e-3)
    assert mb == 150.0 and s[S.I_INNER] == pytest.approx(p[FlatnessParam.KI] * 1e-3)


def test_switch_stage_turns_the_outer_loop_off_near_the_peak() -> None:
    p = _params()
    s = _state()
    s[S.ON], s[S.BETA], s[S.A_LP] = 1.0, 1.0, -6.0
    x = np.array([9.0, 9.0, 9.0, 20.0])
    tracking = FlatnessMode.TRACKING.value
    a_max = decel_max_core(20.0, MP)
    mode = fl.switch_stage(s, p, x, 1e-3, 20.0, True, 0.99, a_max, 1.0, 0.0, -9.0, 0, tracking)
    assert s[S.ON] == 0.0 and s[S.BETA] < 1.0 and mode == FlatnessMode.SWITCHING
    s[S.BETA] = 0.0
    mode = fl.switch_stage(s, p, x, 1e-3, 19.0, True, 0.99, a_max, 0.0, 0.0, -9.0, 0, tracking)
    assert mode == FlatnessMode.OUTER_OFF and x[-1] == 19.0  # off: the plan follows the measured speed


def test_advance_stage_steps_the_filter_and_resets_when_idle() -> None:
    filt = ShapingFilter(ShapingFilterParams(), 1e-3)
    _, ad, bd, _, _, c = unpack_filter(filt.packed(), 0)
    x = filt.initial_state(20.0, 2.0)
    s = _state()
    s[S.I_INNER] = 5.0
    fl.advance_stage(s, ad, bd, c, x, np.zeros(4), 4.0, False, 0.0, 0.0, 0.0, 1e-3, -9.0, False, True)
    assert x.tolist() == filt.step(filt.initial_state(20.0, 2.0), 4.0).tolist() and s[S.I_INNER] == 0.0
    fl.advance_stage(s, ad, bd, c, x, np.zeros(4), 4.0, True, -1.0, 0.0, 0.0, 1e-3, -9.0, False, False)
    assert s[S.DA] == -1.0


@pytest.mark.parametrize("name", ["flatness", "flatness-ff-inner", "flatness-ff"])
def test_every_flatness_controller_runs_the_one_step_and_stops_a_car(name: str) -> None:
    c = make_controller(name, {}, ENV)
    assert type(c).step_fn is fl.flatness_step
    from flatbrake.control.base import Measurement

    vx, tq = 20.0, []
    for k in range(300):
        tq.append(c.step(Measurement(1e-3 * k, vx, -5.0, np.array([0.97 * vx / RE])), 8.0)[0])
        vx -= 5e-3
    assert 0.0 < tq[-1] <= ENV.torque_max and np.all(np.diff(tq[:100]) >= 0.0)
    assert c.outputs()[0] in {FlatnessMode.TRACKING, FlatnessMode.OUTER_OFF, FlatnessMode.SWITCHING}


def test_layouts_name_every_slot_once() -> None:
    assert FLATNESS_PARAMS.size == len(fl.PLAN_SLOTS) + len(fl.LOOP_SLOTS) + len(fl.ESTIMATOR_SLOTS)
    assert int(FlatnessParam.LIM_KIND) == 0 and FLATNESS_STATE.names[0] == "GUESS"
    assert "INNER_KIND" in FLATNESS_PARAMS.describe()

