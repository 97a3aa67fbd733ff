"""Shaping filters and polynomial planning against closed forms (thesis §5.1, ``docs/trajectory.md``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import gammainc

from flatbrake.control.trajectory import (
    PolynomialTrajectory,
    ShapingFilter,
    ShapingFilterParams,
    peak_impulse_factor,
    plan_point_to_point,
    request_value,
    rest_to_rest,
    shape_request,
)
from flatbrake.errors import ParameterError
from flatbrake.vehicle.params import RequestParams


def _step_response(n: int, w: float, t: np.ndarray) -> tuple[np.ndarray, ...]:
    """Unit-step response of w^n/(s+w)^n and its first two derivatives, and the integral of d.

    d = P(n, wt) (regularised lower incomplete gamma), d' = w (wt)^{n-1} e^{-wt}/(n-1)!,
    int_0^t d = t - sum_{k<n} P(k+1, wt)/w.
    """
    x = w * t
    d = gammainc(n, x)
    d1 = w * x ** (n - 1) * np.exp(-x) / math.factorial(n - 1)
    d2 = w**2 * np.exp(-x) * ((n - 1) * x ** (n - 2) - x ** (n - 1)) / math.factorial(n - 1)
    integral = t - sum(gammainc(k + 1, x) for k in range(n)) / w
    return d, d1, d2, integral


@pytest.mark.parametrize("order", [3, 4, 6])
def test_discrete_filter_equals_continuous_step_response_at_samples(order: int) -> None:
    p = ShapingFilterParams(order=order, omega=30.0)
    f = ShapingFilter(p, 2e-3)
    r, v0 = 7.0, 20.0
    x = f.initial_state(v0)
    states = [x]
    for _ in range(300):
        x = f.step(x, r)
        states.append(x)
    t = 2e-3 * np.arange(301)
    flag = f.output(np.array(states))
    d, d1, d2, integral = _step_response(order, 30.0, t)
    np.testing.assert_allclose(-flag.a, r * d, atol=1e-12 * r)
    np.testing.assert_allclose(-flag.j, r * d1, atol=1e-10 * r * 30)
    np.testing.assert_allclose(-flag.u, r * d2, atol=1e-9 * r * 900)
    np.testing.assert_allclose(flag.vx, v0 - r * integral, atol=1e-12 * v0)


def test_eval_between_samples_is_exact_and_half_step_matrices_compose() -> None:
    p = ShapingFilterParams(order=4, omega=40.0)
    plan = shape_request(5.0, 25.0, dt=1e-3, t_end=0.5, filter_params=p)
    t = np.linspace(0.0, 0.5, 777)
    flag = plan.eval(t)
    d, d1, _, integral = _step_response(4, 40.0, t)
    np.testing.assert_allclose(-flag.a, 5.0 * d, atol=1e-11)
    np.testing.assert_allclose(-flag.j, 5.0 * d1, atol=1e-8)
    np.testing.assert_allclose(flag.vx, 25.0 - 5.0 * integral, atol=1e-11)
    f = plan.filter
    np.testing.assert_allclose(f.ad_mid @ f.ad_mid, f.ad, atol=1e-14)
    np.testing.assert_allclose(f.ad_mid @ f.bd_mid + f.bd_mid, f.bd, atol=1e-14)


def test_filter_reacts_at_once_without_overshoot_and_with_unity_gain() -> None:
    p = ShapingFilterParams(order=3, omega=25.0)
    req = RequestParams(times=(0.0, 0.2, 0.2, 0.6, 0.6), decel=(0.0, 0.0, 8.0, 8.0, 2.0))
    plan = shape_request(req, 30.0, dt=1e-3, t_end=1.5, filter_params=p)
    s = plan.samples
    d = -s.a
    k_step = 200
    assert d[k_step] == 0.0 and d[k_step + 1] > 0.0  # moves within the sample after the step
    assert d.max() <= 8.0 and np.all(d >= 0.0)  # no overshoot: positive impulse response
    assert np.all(np.diff(d[k_step:600]) >= 0.0)  # monotone step response from rest
    assert np.all(d[600:] >= 2.0)  # nor undershoot after the step down
    assert d[-1] == pytest.approx(2.0, abs=1e-3)  # unity DC gain
    # speed lost = integral of the request less the part still in the filter: the mean
    # delay n/omega times the final request (unity DC gain)
    assert 30.0 - s.vx[-1] == pytest.approx(8.0 * 0.4 + 2.0 * (plan.t_end - 0.6) - 2.0 * 3 / 25.0, abs=1e-6)
    # peak rate after a step from rest: c_n omega D at t = (n-1)/omega
    rate = -s.j[k_step:600]
    assert rate.max() == pytest.approx(peak_impulse_factor(3) * 25.0 * 8.0, rel=1e-3)
    assert peak_impulse_factor(3) == pytest.approx(2 * math.exp(-2))


def test_a_j_u_are_continuous_and_u_bounded_for_a_step() -> None:
    # n = 3: a, j, u are filter states (continuous); only du/dt jumps at a step, so the
    # largest change of u per sample halves with the sample time.
    jumps = []
    for dt in (2e-3, 1e-3):
        req = RequestParams(times=(0.0, 0.1, 0.1), decel=(0.0, 0.0, 9.0))
        fp = ShapingFilterParams(order=3, omega=25.0)
        plan = shape_request(req, 30.0, dt=dt, t_end=0.6, filter_params=fp)
        s = plan.samples
        jumps.append(np.abs(np.diff(s.u)).max())
        assert np.abs(s.u).max() < 9.0 * 25.0**2  # bounded by D omega^2
    assert jumps[1] == pytest.approx(jumps[0] / 2, rel=0.05)


def test_request_value_is_right_continuous_at_steps() -> None:
    req = RequestParams(times=(0.0, 1.0, 1.0, 3.0), decel=(0.0, 2.0, 6.0, 4.0))
    np.testing.assert_allclose(request_value(req, [-1.0, 0.5, 1.0, 2.0, 3.0, 9.0]), [0, 1, 6, 5, 4, 4])


def test_rest_to_rest_is_the_degree_7_closed_form() -> None:
    traj = rest_to_rest(20.0, 15.0, 1.0, 3.0)
    t = np.linspace(1.0, 3.0, 101)
    tau = (t - 1.0) / 2.0
    shape = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    flag = traj.eval(t)
    np.testing.assert_allclose(flag.vx, 20.0 - 5.0 * shape, atol=1e-12)
    dshape = (140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6) / 2.0
    np.testing.assert_allclose(flag.a, -5.0 * dshape, atol=1e-11)
    assert traj.coeffs.size == 8
    # outside [t0, t1]: rest
    out = traj.eval([0.0, 4.0])
    np.testing.assert_allclose(out.vx, [20.0, 15.0])
    np.testing.assert_allclose([out.a, out.j, out.u], 0.0, atol=1e-12)


def test_general_boundary_conditions_are_met_and_derivatives_consistent() -> None:
    flag0, flag1 = (20.0, -3.0, -40.0, 100.0), (12.0, -8.0, 0.0)
    traj = plan_point_to_point(0.5, 1.7, flag0, flag1)
    assert traj.coeffs.size == 7
    a0, a1 = traj.eval(0.5), traj.eval(1.7)
    np.testing.assert_allclose([a0.vx, a0.a, a0.j, a0.u], flag0, rtol=1e-11, atol=1e-9)
    np.testing.assert_allclose([a1.vx, a1.a, a1.j], flag1, rtol=1e-11, atol=1e-9)
    t = np.linspace(0.6, 1.6, 11)
    h = 1e-5
    for lo, hi in (("vx", "a"), ("a", "j"), ("j", "u")):
        fd = (getattr(traj.eval(t + h), lo) - getattr(traj.eval(t - h), lo)) / (2 * h)
        np.testing.assert_allclose(fd, getattr(traj.eval(t), hi), rtol=1e-6, atol=1e-4)
    # the continuation beyond t1 keeps the flag continuous
    e = traj.eval([1.7 - 1e-9, 1.7 + 1e-9])
    np.testing.assert_allclose(e.u[0], e.u[1], rtol=1e-6)


def test_planning_and_filter_inputs_are_validated() -> None:
    with pytest.raises(ParameterError, match=r"filter\.order = 2 is outside the allowed range \[3, 12\]"):
        ShapingFilterParams(order=2)
    with pytest.raises(ParameterError, match="t1 > t0"):
        plan_point_to_point(1.0, 1.0, (1.0,), (2.0,))
    with pytest.raises(ParameterError, match="flag1 must hold"):
        plan_point_to_point(0.0, 1.0, (1.0,), ())
    with pytest.raises(ParameterError, match="dt = 0"):
        ShapingFilter(ShapingFilterParams(), 0.0)
    with pytest.raises(ParameterError, match="t1 > t0"):
        PolynomialTrajectory(0.0, -1.0, [1.0])
    plan = shape_request(1.0, 10.0, dt=1e-3, t_end=0.1, filter_params=ShapingFilterParams())
    with pytest.raises(ParameterError, match="t0"):
        plan.eval(-1.0)


def test_shape_request_stops_at_v_end() -> None:
    plan = shape_request(5.0, 3.0, dt=1e-3, t_end=10.0, filter_params=ShapingFilterParams(), v_end=0.0)
    assert plan.samples.vx[-1] <= 0.0 < plan.samples.vx[-2]
    # time to lose 3 m/s at 5 m/s^2 plus the filter's mean delay n/omega
    assert plan.t_end == pytest.approx(3.0 / 5.0 + 3 / 25.0, abs=2e-3)
