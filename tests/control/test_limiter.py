"""Request limiter, torque constraints, final phase of a stop and release (thesis §5.2-§5.5).

The plant in the closed-loop tests is an independent scipy integration of the ideal
rigid-wheel quarter car (``Fb = Fn s0 z``); the controller chain (limiter, filter, inverse,
final phase, torque constraint) runs at a 1 ms sample with the torque held in between.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flatbrake.constants import G
from flatbrake.control import flatness as fl
from flatbrake.control.limiter import (
    LimiterParams,
    StopParams,
    TorqueFlag,
    apply_limiter_core,
    constrain_torque,
    constrain_torque_core,
    final_phase_torque,
    final_phase_torque_core,
    limit_request,
    limit_request_jerk_aware,
    quasi_static_torque,
    stop_weight,
    stop_weight_core,
)
from flatbrake.control.model import ControllerModelParams
from flatbrake.control.shaping import (
    ShapingFilter,
    ShapingFilterParams,
    filter_output_core,
    filter_step_core,
    peak_impulse_factor,
)
from flatbrake.control.trajectory import shape_request
from flatbrake.errors import ParameterError
from flatbrake.tyre.surfaces import surface_params

SURFACES = ("dry", "wet", "snow", "ice")


def _model(surface: str) -> ControllerModelParams:
    return ControllerModelParams(tyre=surface_params(surface))


def test_static_limit_is_the_reduced_peak_and_never_negative() -> None:
    m, p = _model("wet"), LimiterParams(kind="decel", margin=0.1)
    vx = np.array([5.0, 20.0, 30.0, 30.0, 30.0])
    req = np.array([20.0, 20.0, 1.0, -3.0, np.nan])
    out = limit_request(req, vx, m, p)
    amax = fl.max_decel(vx, m)
    np.testing.assert_allclose(out[:2], 0.9 * amax[:2], rtol=1e-14)
    np.testing.assert_allclose(out[2:], [1.0, 0.0, 0.0])


@pytest.mark.parametrize("surface", SURFACES)
def test_far_beyond_friction_the_filtered_request_stays_in_the_domain(surface: str) -> None:
    """1.2 g on every surface, the whole stop from 100 km/h: inside the domain, no NaN."""
    m = _model(surface)
    lim = LimiterParams()
    plan = shape_request(1.2 * G, 100 / 3.6, dt=1e-3, t_end=80.0, filter_params=ShapingFilterParams(),
                         model=m, limiter=lim, v_end=StopParams().v_lo)
    s = plan.samples
    assert s.vx[-1] <= StopParams().v_lo  # the stop was planned to the end
    info = fl.domain_check(s.vx, s.a, s.j, m)
    assert np.all(info.inside)
    assert np.all(-s.a <= (1 - lim.margin) * info.decel_max + 1e-12)
    assert np.all(-s.j < info.jerk_max)
    inv = fl.inverse(s.vx, s.a, s.j, s.u, m, check=False)
    assert np.all(np.isfinite(inv.brake_torque)) and np.all(inv.f_vr > 0)


def test_the_jerk_aware_limiter_keeps_a_fast_filter_in_the_domain_where_the_static_one_does_not() -> None:
    # low speed: the jerk bound ~ K vx (1 - z/z_lock) collapses; a fast filter then locks the
    # wheel in the plan unless the step it sees is cut
    m = _model("dry")
    fp = ShapingFilterParams(order=3, omega=400.0)
    inside = {}
    for kind in ("decel", "jerk"):
        plan = shape_request(1.2 * G, 1.0, dt=1e-3, t_end=1.0, filter_params=fp, model=m,
                             limiter=LimiterParams(kind=kind), v_end=0.5)
        s = plan.samples
        info = fl.domain_check(s.vx, s.a, s.j, m)
        inside[kind] = bool(np.all(info.inside[s.vx > 0.5]))
        if kind == "decel":
            assert fl.DomainFlag.WHEEL_LOCK in info.flag
    assert inside == {"decel": False, "jerk": True}


def test_jerk_aware_cut_solves_its_defining_equation() -> None:
    m, p, fp = _model("dry"), LimiterParams(kind="jerk", jerk_margin=0.2), ShapingFilterParams(omega=400.0)
    gain = 1.0 / (peak_impulse_factor(fp.order) * fp.omega)
    d_filt = 2.0
    d = limit_request_jerk_aware(11.0, 1.0, d_filt, m, p, fp)
    step = d - d_filt
    assert 0.0 < step < 9.0
    # the cut step D satisfies D <= 0.8 J_max(vx, d_filt + D) gain, nearly with equality
    bound = 0.8 * fl.max_jerk(1.0, -d, m) * gain
    assert step <= bound and step == pytest.approx(bound, rel=2e-2)
    # no cut where the bound is far (high speed), and a falling request passes unchanged
    assert limit_request_jerk_aware(8.0, 20.0, 0.0, m, p, fp) == 8.0
    assert limit_request_jerk_aware(1.0, 1.0, d_filt, m, p, fp) == 1.0
    with pytest.raises(ParameterError, match=r"controller.limiter.margin = 1.5 is outside"):
        LimiterParams(margin=1.5)


def test_jerk_aware_cut_from_rest_with_a_fast_filter_is_not_stuck_at_zero() -> None:
    # flatness's 100 rad/s filter, default 1.5 % margin, 100 km/h, filter at rest: the bound
    # falls steeply near the peak, and a search that keeps only its feasible end must still
    # leave zero (it did not with 4 steps, and the filter stayed at rest for the whole stop)
    m, fp = ControllerModelParams(), ShapingFilterParams(order=3, omega=100.0)
    p = LimiterParams(kind="jerk", margin=0.015)
    gain = 1.0 / (peak_impulse_factor(fp.order) * fp.omega)
    d = limit_request_jerk_aware(11.77, 27.78, 0.0, m, p, fp)
    bound = 0.8 * fl.max_jerk(27.78, -d, m) * gain
    assert 0.9 * fl.max_decel(27.78, m) < d <= bound
    assert d == pytest.approx(bound, rel=1e-5)


def test_stop_weight_is_a_c2_smoothstep() -> None:
    stop = StopParams(v_hi=1.0, v_lo=0.5)
    v = np.linspace(0.0, 1.5, 3001)
    w = stop_weight(v, stop)
    assert w[0] == 1.0 and w[-1] == 0.0 and np.all(np.diff(w) <= 0.0)
    dw = np.gradient(w, v)
    assert abs(dw[np.searchsorted(v, 0.5)]) < 1e-4 and abs(dw[np.searchsorted(v, 1.0)]) < 1e-4
    assert stop_weight(0.75, stop) == pytest.approx(0.5)
    with pytest.raises(ParameterError, match=r"v_lo = 2\.0 m/s must be below"):
        StopParams(v_hi=1.0, v_lo=2.0)
    # the final-phase torque is continuous through the blend and the quasi-static one below
    m = _model("dry")
    mb = final_phase_torque(1000.0, 9.0, v, m, stop)
    assert np.abs(np.diff(mb)).max() < 1.0
    np.testing.assert_allclose(mb[v <= 0.5], quasi_static_torque(9.0, m))
    np.testing.assert_allclose(mb[v >= 1.0], 1000.0)
    fallback = final_phase_torque_core(math.nan, 9.0, 5.0, m.packed(), 0.5, 1.0)
    assert fallback == pytest.approx(quasi_static_torque(9.0, m))


def test_constrain_torque_clips_and_reports() -> None:
    mb, flags = constrain_torque([-5.0, 100.0, 3000.0, 3000.0, np.nan, 10.0], 1e-3, 2500.0, 2.0e5)
    np.testing.assert_allclose(mb, [0.0, 100.0, 300.0, 500.0, 500.0, 300.0])
    assert flags[0] == TorqueFlag.NEGATIVE
    assert flags[1] == TorqueFlag.NONE
    assert flags[2] == TorqueFlag.ABOVE_MAX | TorqueFlag.RATE
    assert flags[4] == TorqueFlag.NOT_FINITE
    assert flags[5] == TorqueFlag.RATE
    with pytest.raises(ParameterError, match="dt = 0"):
        constrain_torque([1.0], 0.0, 1.0, 1.0)


# -- closed loop on the ideal quarter car --------------------------------------------------------


def _plant_rhs(model: ControllerModelParams, mb: float):  # type: ignore[no-untyped-def]
    m, J, re, fn, s0, t = model.mass, model.inertia, model.radius, model.normal_load, model.s0, model.tyre

    def rhs(_: float, x: np.ndarray) -> list[float]:
        vx, omega, z = x
        vr = vx - re * omega
        g = t.mu_c + (t.mu_s - t.mu_c) * math.exp(-(abs(vr) / t.v_s) ** t.alpha)
        fb = fn * s0 * z
        domega = (re * fb - mb) / J
        if omega <= 0.0 and domega < 0.0:  # locked: static brake friction holds the wheel
            domega = 0.0
        return [-fb / m, domega, vr - s0 * abs(vr) * z / g - t.kappa * abs(vx - vr) * z]

    return rhs


def _run_feedforward(model: ControllerModelParams, request, v0: float, t_max: float,  # type: ignore[no-untyped-def]
                     decel0: float = 0.0, v_stop: float = 0.05):
    """Controller chain at 1 ms (flag at mid-sample, ZOH torque) on the ideal quarter car."""
    dt = 1e-3
    fp, lim, stop = ShapingFilterParams(), LimiterParams(), StopParams()
    filt = ShapingFilter(fp, dt)
    mp = model.packed()
    gain = 1.0 / (peak_impulse_factor(fp.order) * fp.omega)
    xf = filt.initial_state(v0, decel0)
    work, xm = np.empty_like(xf), np.empty_like(xf)
    inv0 = fl.inverse(v0, -decel0, 0.0, 0.0, model)
    x = np.array([v0, float(inv0.omega), float(inv0.z)])
    mb_prev = float(quasi_static_torque(decel0, model)) if decel0 > 0 else 0.0
    guess = math.nan
    rows = []
    for k in range(round(t_max / dt)):
        t = k * dt
        vx = x[0]
        r = apply_limiter_core(request(t), vx, xf[-2], mp, lim.kind_code, lim.margin, lim.jerk_margin, gain,
                               lim.v_jerk_off)
        xm[:] = filt.ad_mid @ xf + filt.bd_mid * r
        v_ref, a, j, u = filter_output_core(filt.c, xm)
        v_ref = max(v_ref, 0.0)
        w = max(stop_weight_core(vx, stop.v_lo, stop.v_hi), stop_weight_core(v_ref, stop.v_lo, stop.v_hi))
        mb_inv, flag = math.nan, -1
        if w < 1.0:
            vr, _, _, _, mb_inv, _, flag = fl.inverse_core(v_ref, a, j, u, mp, guess)
            guess = vr
        mb = final_phase_torque_core(mb_inv, -a, min(vx, v_ref), mp, stop.v_lo, stop.v_hi)
        raw = mb
        mb, _ = constrain_torque_core(mb, mb_prev, dt, 2500.0, 1.0e9)
        mb_prev = mb
        rows.append((t, vx, x[1], xf[-1], mb, raw, flag))
        filter_step_core(filt.ad, filt.bd, xf, r, work)
        if vx <= v_stop:
            break
        sol = solve_ivp(_plant_rhs(model, mb), (t, t + dt), x, rtol=1e-9, atol=1e-12)
        x = sol.y[:, -1]
    return np.array(rows)


@pytest.mark.parametrize(("surface", "decel"), [("dry", 1.2 * G), ("snow", 1.2 * G), ("wet", 0.3 * G)])
def test_final_phase_stops_without_lock_and_with_continuous_torque(surface: str, decel: float) -> None:
    m = _model(surface)
    v0 = 6.0
    rows = _run_feedforward(m, lambda t: decel, v0, t_max=20.0)
    t, vx, omega, v_ref, mb, raw, flag = rows.T
    assert vx[-1] <= 0.05  # came to rest
    assert np.all(omega[vx > 5 / 3.6] > 0.0)  # no wheel lock above 5 km/h
    assert np.all(mb >= 0.0) and np.all(raw >= 0.0)
    assert np.all(flag[flag >= 0] == fl.DomainFlag.INSIDE)  # the inverse stayed in its domain
    braking = t > 0.3
    assert np.abs(np.diff(mb[braking])).max() < 5.0  # N m per ms: continuous through the final phase
    # the plan is followed (flag at mid-sample: no half-sample lag of the held torque)
    above = v_ref > StopParams().v_hi
    assert np.abs(vx - v_ref)[above].max() < 1e-4
    assert np.abs(vx - v_ref)[v_ref > 0.1].max() < 0.01


def test_release_ramps_the_torque_down_smoothly_and_never_negative() -> None:
    m = _model("dry")
    rows = _run_feedforward(m, lambda t: 8.0 if t < 0.3 else 0.0, 20.0, t_max=1.0, decel0=8.0)
    t, vx, _, v_ref, mb, raw, _ = rows.T
    assert np.all(raw > -1e-9)  # the inverse did not ask for a negative torque
    assert np.all(mb >= 0.0)
    assert mb[-1] < 1e-2 * mb[0]  # released
    assert np.abs(np.diff(mb)).max() < 20.0  # smooth: < 20 N m per ms
    assert np.all(np.diff(mb[t > 0.4]) <= 1e-9)  # falls monotonically once released
    assert np.abs(vx - v_ref).max() < 1e-4


def test_quasi_static_torque_brings_the_ideal_car_to_rest_from_low_speed() -> None:
    # below v_lo only (m re + J/re) d acts: the ideal car decelerates at about d and stops
    m = _model("dry")
    d = 9.0
    x0 = [1.0, 1.0 / m.radius * 0.99, d / m.k_acc]
    stop = lambda t, x: x[0] - 0.02  # noqa: E731
    stop.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(_plant_rhs(m, float(quasi_static_torque(d, m))), (0.0, 1.0), x0, events=stop,
                    rtol=1e-9, atol=1e-12, max_step=1e-3)
    t_stop = sol.t_events[0][0]
    assert t_stop == pytest.approx(0.98 / d, rel=0.03)
    assert np.all(sol.y[1] > 0.0)


def test_constrain_core_matches_python_api() -> None:
    seq = np.array([10.0, 5.0, -1.0, 7.0])
    out, flags = constrain_torque(seq, 1e-3, 8.0, 1e4)
    prev = 0.0
    for i, v in enumerate(seq):
        prev, fl_ = constrain_torque_core(v, prev, 1e-3, 8.0, 1e4)
        assert prev == out[i] and fl_ == flags[i]
