"""Feedback cores of the thesis controller: pole placement, switching, anti-windup, peak ratio."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from flatbrake.control.feedback import (
    OuterLoopParams,
    SwitchParams,
    blend_step_core,
    characteristic_gains,
    inner_integrate_core,
    outer_correction_core,
    outer_gains,
    peak_ratio,
    rolling_radius_core,
    switch_core,
)
from flatbrake.control.flatness import peak_slip_velocity
from flatbrake.control.model import ControllerModelParams
from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import lumped_steady_force_per_load
from flatbrake.tyre.surfaces import surface_params
from flatbrake.vehicle.params import QuarterCarParams

KINDS = {"pid": 0, "pd": 1, "jerk": 2, "off": 3}


def _closed_loop(kind: str, integral: bool, p: float, e0: float, t: np.ndarray) -> np.ndarray:
    """Acceleration error of the flat triple integrator under the outer law, integrated by scipy.

    Plant ``v''' = u_d + du`` following the desired flag exactly except for an initial
    speed (pid) or acceleration (pd, jerk) offset; returns the error ``v_d - v`` (pid) or
    ``a_d - a`` (pd, jerk) at ``t``.
    """
    g, tc = outer_gains(OuterLoopParams(kind=kind, pole=p, integral=integral))

    def rhs(_t: float, y: np.ndarray) -> np.ndarray:
        ev, ea, ej, ei, dj = y  # errors desired - plant; dj the jerk correction (jerk variant)
        du = outer_correction_core(KINDS[kind], g[0], g[1], g[2], g[3], tc, ev, ea, ej, ei, dj)
        if kind == "jerk":
            # the plant's jerk is j_d + dj, so the error is -dj and dj' = du
            return np.array([ea, -dj, 0.0, ev, du])
        return np.array([ea, ej, -du, ev, 0.0])

    y0 = np.array([e0, 0.0, 0.0, 0.0, 0.0]) if kind == "pid" else np.array([0.0, e0, 0.0, 0.0, 0.0])
    sol = solve_ivp(rhs, (0.0, t[-1]), y0, t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[0] if kind == "pid" else sol.y[1]


@pytest.mark.parametrize("p", [3.0, 8.0])
def test_pid_places_a_triple_pole_at_minus_p(p: float) -> None:
    t = np.linspace(0.0, 3.0, 61)
    e = _closed_loop("pid", False, p, 0.5, t)
    # closed form of (s + p)^3 with e(0) = e0, e'(0) = e''(0) = 0
    exact = 0.5 * np.exp(-p * t) * (1.0 + p * t + 0.5 * (p * t) ** 2)
    np.testing.assert_allclose(e, exact, atol=1e-8)


def test_pid_with_integral_places_a_quadruple_pole() -> None:
    p = 5.0
    t = np.linspace(0.0, 4.0, 81)
    e = _closed_loop("pid", True, p, 1.0, t)
    # (s + p)^4 on y = integral of e with y(0) = 0, y'(0) = e0, y''(0) = y'''(0) = 0:
    # y = e0 e^-pt (t + p t^2 + p^2 t^3 / 2), so e = y' = e0 e^-pt (1 + pt + (pt)^2/2 - (pt)^3/2)
    x = p * t
    np.testing.assert_allclose(e, np.exp(-x) * (1 + x + x**2 / 2 - x**3 / 2), atol=1e-8)


def test_pd_places_a_double_pole_on_the_deceleration_error() -> None:
    p = 6.0
    t = np.linspace(0.0, 2.0, 41)
    e = _closed_loop("pd", False, p, 1.0, t)
    np.testing.assert_allclose(e, np.exp(-p * t) * (1.0 + p * t), atol=1e-8)


def test_jerk_assignment_with_its_lag_is_a_double_pole() -> None:
    p = 6.0
    t = np.linspace(0.0, 2.0, 41)
    e = _closed_loop("jerk", False, p, 1.0, t)
    np.testing.assert_allclose(e, np.exp(-p * t) * (1.0 + p * t), atol=1e-8)


def test_characteristic_gains_reject_unstable_or_unpaired_poles() -> None:
    np.testing.assert_allclose(characteristic_gains([-1.0, -2.0]), [3.0, 2.0])
    np.testing.assert_allclose(characteristic_gains([-1 + 2j, -1 - 2j]), [2.0, 5.0])
    with pytest.raises(ParameterError, match="negative real part"):
        characteristic_gains([-1.0, 0.5])
    with pytest.raises(ParameterError, match="conjugate"):
        characteristic_gains([-1 + 2j, -3.0])


def test_switch_hysteresis_and_blend_ramp() -> None:
    lv = (0.9, 0.8, 0.15, 0.08)
    # model kind: off at ratio >= 0.9 only while the car decelerates less than planned (by > band)
    assert switch_core(True, 0, 0.89, 0.0, *lv, 5.0, 8.0, 0.5)
    assert not switch_core(True, 0, 0.9, 0.0, *lv, 5.0, 8.0, 0.5)
    assert switch_core(True, 0, 0.95, 0.0, *lv, 7.8, 8.0, 0.5)  # plan (nearly) met: stays on
    # back on only below 0.8, or when the plan is met again
    assert not switch_core(False, 0, 0.85, 0.0, *lv, 5.0, 8.0, 0.5)
    assert switch_core(False, 0, 0.79, 0.0, *lv, 5.0, 8.0, 0.5)
    assert switch_core(False, 0, 0.95, 0.0, *lv, 8.0, 8.0, 0.5)
    # fixed kind on the practical slip; never
    assert not switch_core(True, 1, 0.0, 0.16, *lv, 5.0, 8.0, 0.5)
    assert not switch_core(False, 1, 0.0, 0.1, *lv, 5.0, 8.0, 0.5)
    assert switch_core(False, 1, 0.0, 0.07, *lv, 5.0, 8.0, 0.5)
    assert switch_core(False, 2, 1.0, 1.0, *lv, 0.0, 8.0, 0.5)
    beta, n = 1.0, 0
    while beta > 0.0:
        beta = blend_step_core(beta, 0.0, 1e-3, 0.1)
        n += 1
    assert n == pytest.approx(100, abs=1)
    assert blend_step_core(0.95, 1.0, 1e-3, 0.01) == 1.0
    with pytest.raises(ParameterError, match="on_level"):
        SwitchParams(on_level=0.9, off_level=0.9)


def test_conditional_integration_stops_at_a_saturated_torque() -> None:
    # asked 3000, got 2500: a positive push is dropped, a negative one kept
    assert inner_integrate_core(10.0, 2.0, 100.0, 1e-3, 3000.0, 2500.0, 2500.0) == 10.0
    assert inner_integrate_core(10.0, -2.0, 100.0, 1e-3, 3000.0, 2500.0, 2500.0) == pytest.approx(9.8)
    # asked -50, got 0: a negative push is dropped
    assert inner_integrate_core(-5.0, -2.0, 100.0, 1e-3, -50.0, 0.0, 2500.0) == -5.0
    assert inner_integrate_core(2499.99, 5.0, 100.0, 1e-3, 10.0, 10.0, 2500.0) == 2500.0
    assert inner_integrate_core(1.0, float("nan"), 100.0, 1e-3, 10.0, 10.0, 2500.0) == 1.0


@pytest.mark.parametrize("surface", ["dry", "snow"])
@pytest.mark.parametrize("vx", [5.0, 20.0])
def test_peak_ratio_matches_a_brute_force_steady_characteristic(surface: str, vx: float) -> None:
    tyre = surface_params(surface)
    model = ControllerModelParams.from_plant(QuarterCarParams(), tyre)
    slip = np.linspace(1e-4, 0.999, 200001)
    # the model's force has no sigma2 term
    f = lumped_steady_force_per_load(slip, vx, tyre.sigma0, 0.0, tyre.kappa, tyre.mu_c, tyre.mu_s, tyre.v_s,
                                     tyre.alpha)
    i_pk = int(np.argmax(f))
    probe = np.array([0.2, 0.5, 0.9, 0.99]) * slip[i_pk]
    want = np.interp(probe, slip, f) / f[i_pk]
    got = peak_ratio(vx, probe * vx, model)
    np.testing.assert_allclose(got, want, rtol=2e-5)
    assert peak_slip_velocity(vx, model) / vx == pytest.approx(slip[i_pk], abs=2e-5)
    np.testing.assert_array_equal(peak_ratio(vx, np.array([1.01, 2.0]) * slip[i_pk] * vx, model), 1.0)
    assert peak_ratio(vx, -0.1, model) == 0.0 and peak_ratio(0.0, 0.1, model) == 0.0


def test_rolling_radius_estimate_is_vx_over_omega_of_a_free_wheel_and_held_while_braking() -> None:
    re_true, re_model, vx = 0.31, 0.279, 25.0
    om = vx / re_true  # free rolling: no slip
    first = rolling_radius_core(re_model, re_model, vx, om, True, True, 2.0, 1e-3, 0.5)
    assert first == pytest.approx(re_true, rel=1e-12)
    # braking: a slipping wheel (vx/Omega > re) must not move the estimate
    assert rolling_radius_core(first, re_model, vx, 0.8 * om, False, False, 2.0, 1e-3, 0.5) == first
    # later free samples: first-order low-pass with time constant tau (closed form)
    est, tau, dt = re_model, 0.5, 1e-3
    for _ in range(500):
        est = rolling_radius_core(est, re_model, vx, om, True, False, 2.0, dt, tau)
    assert est == pytest.approx(re_true - (re_true - re_model) * np.exp(-0.5 / tau), rel=1e-9)
    # below v_min, a stopped wheel or an absurd ratio: held, or kept within ±30 % of the model
    assert rolling_radius_core(0.3, re_model, 1.0, 1.0 / re_true, True, True, 2.0, dt, tau) == 0.3
    assert rolling_radius_core(0.3, re_model, vx, 0.0, True, True, 2.0, dt, tau) == 0.3
    clamped = rolling_radius_core(0.3, re_model, vx, vx / 10.0, True, True, 2.0, dt, tau)
    assert clamped == pytest.approx(1.3 * re_model)


def test_one_peak_search_gives_the_peak_ratio_of_the_separate_cores() -> None:
    from flatbrake.control.feedback import peak_ratio_at_core, peak_ratio_core
    from flatbrake.control.flatness import decel_max_core, peak_core, peak_slip_velocity_core

    mp = ControllerModelParams().packed()
    for vx in (-1.0, 0.0, 0.5, 5.0, 20.0, 40.0):
        a_max, vr_peak = peak_core(vx, mp)
        assert a_max == decel_max_core(vx, mp) and vr_peak == peak_slip_velocity_core(vx, mp)
        for vr in (-0.1, 0.0, 0.3, 1.0, 3.0):
            # equal up to the last bits: the compiler may evaluate the peak search inlined
            # into peak_ratio_core with another rounding than the stand-alone peak_core
            assert peak_ratio_at_core(vx, vr, mp, a_max, vr_peak) == pytest.approx(
                peak_ratio_core(vx, vr, mp), rel=1e-14, abs=0.0)
