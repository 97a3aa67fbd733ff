"""The online friction estimator (docs/friction-estimation.md): closed forms and convergence on the model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.constants import G
from flatbrake.control import friction_estimator as fe
from flatbrake.control.flatness import max_decel, peak_core, peak_slip_velocity
from flatbrake.control.model import CONTROLLER_MODEL, ControllerModelParams, ModelIndex
from flatbrake.errors import ParameterError
from flatbrake.tyre.surfaces import surface_params
from flatbrake.vehicle.params import QuarterCarParams

DRY = ControllerModelParams.from_plant(QuarterCarParams(), surface_params("dry"))
MP0 = DRY.packed()


def _step(es: np.ndarray, ep: np.ndarray, mp0: np.ndarray, vx: float, om: float, ax: float, ok: bool,
          ok_ax: bool, re: float, mb: float, braking: bool, dt: float) -> float:
    """One estimator sample with the prior's peak at ``vx`` (what the controller's peak search hands it)."""
    a_prior, vr_prior = peak_core(vx, mp0)
    return fe.estimator_step_core(es, ep, mp0, vx, om, ax, ok, ok_ax, re, mb, braking, a_prior, vr_prior, dt)


def _params(**kw: object) -> np.ndarray:
    values = fe.estimator_slot_values("estimate", fe.FrictionEstimatorParams(**kw))  # type: ignore[arg-type]
    return fe.ESTIMATOR_PARAMS.pack(values)


def _steady_mu(k: float, vx: float, theta: float, characteristic: bool) -> float:
    """The scaled model's steady friction from the scaled tyre parameters (an independent path)."""
    t = DRY.tyre
    tyre = t.replace(mu_c=theta * t.mu_c, mu_s=theta * t.mu_s,
                     kappa=t.kappa / theta if characteristic else t.kappa)
    w = (k * vx / tyre.v_s) ** tyre.alpha
    g = tyre.mu_c + (tyre.mu_s - tyre.mu_c) * math.exp(-w)
    return k / (k / g + tyre.kappa / tyre.sigma0 * (1.0 - k))


@pytest.mark.parametrize("characteristic", [True, False])
@pytest.mark.parametrize("theta", [0.05, 0.2, 0.7, 1.3])
def test_scaled_model_is_the_model_of_the_scaled_tyre(theta: float, characteristic: bool) -> None:
    out = np.zeros(CONTROLLER_MODEL.size)
    fe.scale_model_core(MP0, theta, characteristic, out)
    t = DRY.tyre
    ref = DRY.replace(tyre=t.replace(mu_c=theta * t.mu_c, mu_s=theta * t.mu_s,
                                     kappa=t.kappa / theta if characteristic else t.kappa)).packed()
    np.testing.assert_allclose(out, ref, rtol=1e-9)
    for vx in (5.0, 15.0, 28.0):
        scaled = DRY.replace(tyre=t.replace(mu_c=theta * t.mu_c, mu_s=theta * t.mu_s,
                                            kappa=t.kappa / theta if characteristic else t.kappa))
        if characteristic:  # the whole characteristic scales: peak times theta, peak slip kept
            assert max_decel(vx, scaled) == pytest.approx(theta * max_decel(vx, DRY), rel=1e-7)
            assert peak_slip_velocity(vx, scaled) == pytest.approx(peak_slip_velocity(vx, DRY), rel=1e-6)
        h, dh = fe.model_steady_mu(0.08, vx, theta, characteristic, MP0)
        assert h == pytest.approx(_steady_mu(0.08, vx, theta, characteristic), rel=1e-12)
        eps = 1e-6 * theta
        num = (fe.model_steady_mu(0.08, vx, theta + eps, characteristic, MP0)[0]
               - fe.model_steady_mu(0.08, vx, theta - eps, characteristic, MP0)[0]) / (2 * eps)
        assert dh == pytest.approx(num, rel=1e-6)


def _feed(kind: str, theta_true: float, n: int = 600, noise: float = 0.0, seed: int = 0,
          **kw: object) -> tuple[np.ndarray, np.ndarray]:
    """Steady points of the scaled model along a slip ramp 0 -> 0.2 (a stop's apply), 1 ms apart."""
    rng = np.random.default_rng(seed)
    ep = _params(kind=kind, **kw)
    es = fe.estimator_initial_state(MP0)
    dt, vx, re = 1e-3, 25.0, 0.31
    m, fn = MP0[ModelIndex.MASS], MP0[ModelIndex.NORMAL_LOAD]
    thetas = np.empty(n)
    for i in range(n):
        k = min(0.2, 0.2 * i / 200.0)
        mu = theta_true * fe.model_steady_mu(k, vx, 1.0, True, MP0)[0] + noise * rng.standard_normal()
        ax = -mu * fn / m
        _step(es, ep, MP0, vx, vx * (1.0 - k) / re, ax, True, True, re, 0.0, True,
                               dt)
        thetas[i] = es[fe.EstState.THETA]
    return thetas, es


@pytest.mark.parametrize("theta_true", [1.0, 0.66, 0.17, 0.05])
def test_rls_finds_the_friction_scale_of_the_characteristic(theta_true: float) -> None:
    thetas, es = _feed("rls", theta_true)
    assert thetas[-1] == pytest.approx(theta_true, rel=0.01)
    assert abs(thetas[300] / theta_true - 1.0) < 0.05  # 0.3 s after the apply began
    assert 0.9 < es[fe.EstState.CONF] <= 1.0


@pytest.mark.parametrize("ramp_ms", [50.0, 100.0])
def test_a_right_prior_stays_while_the_slip_ramps_along_the_concave_characteristic(ramp_ms: float) -> None:
    # the apply of a stop: the slip rises to 0.12 in 50-100 ms on the prior's own road. The regressor
    # h1 passes the measured friction's low-pass, so the low-passed points fit theta = 1 exactly;
    # h1 of the low-passed slip (above the low-passed friction on the concave part) moved the
    # estimate by 7.7 % (50 ms) and 2.6 % (100 ms)
    ep = _params()
    es = fe.estimator_initial_state(MP0)
    dt, vx, re = 1e-3, 25.0, 0.31
    m, fn = MP0[ModelIndex.MASS], MP0[ModelIndex.NORMAL_LOAD]
    for i in range(400):
        k = min(0.12, 0.12 * i / ramp_ms)
        ax = -fe.model_steady_mu(k, vx, 1.0, True, MP0)[0] * fn / m
        _step(es, ep, MP0, vx, vx * (1.0 - k) / re, ax, True, True, re, 0.0, True, dt)
        assert es[fe.EstState.THETA] == pytest.approx(1.0, abs=1e-9)


def test_rls_keeps_the_prior_below_the_slip_gate_and_is_bounded_by_what_it_measures() -> None:
    ep = _params()
    es = fe.estimator_initial_state(MP0)
    re, vx = 0.31, 25.0
    # slip 0.01 on a road that gives 0.5 there: below the gate the prior stays (it is above the measurement)
    ax = -0.5 * MP0[ModelIndex.NORMAL_LOAD] / MP0[ModelIndex.MASS]
    for _ in range(100):
        _step(es, ep, MP0, vx, vx * 0.99 / re, ax, True, True, re, 0.0, True, 1e-3)
    assert es[fe.EstState.THETA] == 1.0 and es[fe.EstState.CONF] == 0.0
    es2 = fe.estimator_initial_state(MP0)
    es2[fe.EstState.THETA] = 0.05  # believing ice, measuring 0.5: at least 0.5 - noise of peak
    for _ in range(100):
        _step(es2, ep, MP0, vx, vx * 0.99 / re, ax, True, True, re, 0.0, True, 1e-3)
    mu_prior = max_decel(vx, DRY) * DRY.mass / DRY.normal_load
    assert es2[fe.EstState.THETA] >= (0.5 - 0.02) / mu_prior * (1 - 1e-3)


def test_rls_follows_a_mu_jump_within_half_a_second() -> None:
    ep = _params()
    es = fe.estimator_initial_state(MP0)
    re, vx, k = 0.31, 25.0, 0.12
    m, fn = MP0[ModelIndex.MASS], MP0[ModelIndex.NORMAL_LOAD]
    h1 = fe.model_steady_mu(k, vx, 1.0, True, MP0)[0]
    hist = []
    for i in range(1500):
        theta_true = 1.0 if i < 500 else 0.05
        _step(es, ep, MP0, vx, vx * (1 - k) / re, -theta_true * h1 * fn / m, True, True, re,
                               0.0, True, 1e-3)
        hist.append(es[fe.EstState.THETA])
    assert abs(hist[499] - 1.0) < 0.01 and abs(hist[1000] / 0.05 - 1.0) < 0.05


def test_xbs_finds_the_peak_when_the_wheel_passes_it() -> None:
    ep = _params(kind="xbs")
    es = fe.estimator_initial_state(MP0)
    re, vx = 0.31, 25.0
    m, fn = MP0[ModelIndex.MASS], MP0[ModelIndex.NORMAL_LOAD]
    mu_prior = max_decel(vx, DRY) * m / fn
    k_peak = peak_slip_velocity(vx, DRY) / vx
    for i in range(800):  # on a road of half the friction, a slip ramp through the peak to 2 k_peak
        k = 2.0 * k_peak * min(1.0, i / 400.0)
        mu = 0.5 * fe.model_steady_mu(k, vx, 1.0, True, MP0)[0]
        _step(es, ep, MP0, vx, vx * (1 - k) / re, -mu * fn / m, True, True, re, 0.0, True,
                               1e-3)
    # beyond the peak the measured friction is below the peak; the estimate sits between the two
    mu_at_end = 0.5 * fe.model_steady_mu(2.0 * k_peak, vx, 1.0, True, MP0)[0]
    assert mu_at_end / mu_prior - 0.01 < es[fe.EstState.THETA] < 0.5 + 0.01
    assert es[fe.EstState.CONF] == 1.0


def test_the_model_follows_an_estimate_above_the_prior_low_passed_and_below_it_at_once() -> None:
    # docs/friction-estimation.md §5: 1 + min(EXCESS, theta - 1), EXCESS the first-order lag of theta - 1
    dt, t_up = 1e-3, 0.05
    ep = _params(above_prior_time=t_up)
    es = fe.estimator_initial_state(MP0)
    es[fe.EstState.THETA] = 1.2
    used = [fe.model_scale_core(es, ep, dt) for _ in range(100)]
    n = np.arange(1, 101)
    np.testing.assert_allclose(used, 1.0 + 0.2 * (1.0 - np.exp(-n * dt / t_up)), rtol=1e-12)
    es[fe.EstState.THETA] = 1.05  # falling back towards the prior: never above the estimate
    assert fe.model_scale_core(es, ep, dt) == 1.05
    es[fe.EstState.THETA] = 0.3  # a road below the prior: at once, and the lag starts afresh above it
    assert fe.model_scale_core(es, ep, dt) == 0.3 and es[fe.EstState.EXCESS] == 0.0
    es[fe.EstState.THETA] = 1.2
    first = 1.0 + 0.2 * (1.0 - math.exp(-dt / t_up))
    assert fe.model_scale_core(es, ep, dt) == pytest.approx(first, rel=1e-12)
    off = _params(above_prior_time=0.0)
    assert fe.model_scale_core(es, off, dt) == 1.2


def test_the_scaled_model_is_that_of_the_friction_scale_in_use() -> None:
    ep = _params(above_prior_time=0.05)
    es = fe.estimator_initial_state(MP0)
    es[fe.EstState.THETA] = 1.5
    es[fe.EstState.STARTED] = 1.0
    theta = _step(es, ep, MP0, 25.0, 25.0 / 0.31, 0.0, True, True, 0.31, 0.0, False, 1e-3)
    assert 1.0 < theta < 1.5 and es[fe.EstState.THETA] == 1.5
    expect = np.empty(CONTROLLER_MODEL.size)
    fe.scale_model_core(MP0, theta, True, expect)
    np.testing.assert_array_equal(es[fe.ESTIMATOR_STATE.size:], expect)


def test_estimator_parameters_are_checked() -> None:
    with pytest.raises(ParameterError, match="scale_min"):
        fe.FrictionEstimatorParams(scale_min=1.0, scale_max=1.0)
    with pytest.raises(ParameterError, match="kind"):
        fe.FrictionEstimatorParams(kind="magic")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="road"):
        ControllerModelParams(road="guess")


def test_no_update_without_a_request_or_at_low_speed() -> None:
    ep = _params()
    for vx, request in ((20.0, False), (1.0, True)):
        es = fe.estimator_initial_state(MP0)
        for _ in range(50):
            _step(es, ep, MP0, vx, vx * 0.9 / 0.31, -0.1 * G, True, True, 0.31, 0.0, request,
                                   1e-3)
        assert es[fe.EstState.THETA] == 1.0
        np.testing.assert_array_equal(es[fe.ESTIMATOR_STATE.size:], MP0)


# -- closed loop: the controller on an unknown road ------------------------------------------


@pytest.mark.parametrize(("name", "limit"), [("emergency-wet", 1.05), ("mu-jump-low-high", 1.08)])
def test_flatness_learns_the_road_and_stops_near_the_limit(name: str, limit: float) -> None:
    from flatbrake.constants import KMH
    from flatbrake.experiments.run import load_scenario, run_scenario
    from flatbrake.experiments.summary import summary
    from flatbrake.report.fig_friction import true_peak_mu
    from flatbrake.sim.metrics import wheel_lock_time

    sc = load_scenario(name)  # the default: road unknown, prior dry
    res = run_scenario(sc)
    s = summary(res, sc, adhesion=False)
    assert res.stopped and s["distance_ratio"] <= limit and wheel_lock_time(res, 15 * KMH) == 0.0
    t = np.asarray(res.t)
    x = np.asarray(res.vehicle["x"])
    err = np.asarray(res.vehicle["mu_peak_est"]) / true_peak_mu(sc, res) - 1.0
    start = t[np.argmax(x >= sc.road.segments[-1].start)] if len(sc.road.segments) > 1 else 0.0
    after = (t > start + 0.5) & (np.asarray(res.vehicle["vx"]) > 3.0)
    assert np.max(np.abs(err[after])) < 0.05
    known = load_scenario(name, overrides=["controller.params.model.road=known"])
    assert np.all(np.asarray(run_scenario(known).vehicle["friction_scale"]) == 1.0)


def _below_gate(theta0: float, mu_of_k, k: float, n: int, **kw: object) -> np.ndarray:  # type: ignore[no-untyped-def]
    """``n`` steady points at slip ``k`` (below the gate) from a confident estimate ``theta0``."""
    ep = _params(**kw)
    es = fe.estimator_initial_state(MP0)
    re, vx, dt = 0.31, 15.0, 1e-3
    m, fn = MP0[ModelIndex.MASS], MP0[ModelIndex.NORMAL_LOAD]
    thetas = np.empty(n)
    for i in range(n):
        _step(es, ep, MP0, vx, vx * (1.0 - k) / re, -mu_of_k(k) * fn / m, True, True, re, 0.0, True, dt)
        if i == 0:
            es[fe.EstState.THETA], es[fe.EstState.P] = theta0, 1e-4  # a confident estimate, e.g. snow
        thetas[i] = es[fe.EstState.THETA]
    return thetas


def test_below_the_gate_a_point_far_above_the_model_counts_and_one_below_does_not() -> None:
    # snow, then dry: the wheel rolls at a slip far below the gate (0.3 x the peak slip) with the
    # dry road's friction there; the model believing snow is far below it
    dry = lambda k: fe.model_steady_mu(k, 15.0, 1.0, True, MP0)[0]  # noqa: E731
    k = 0.015
    assert k < 0.3 * peak_slip_velocity(15.0, DRY) / 15.0
    up = _below_gate(0.3, dry, k, 300)
    off = _below_gate(0.3, dry, k, 300, gate_up=0.0)
    assert up[200] == pytest.approx(1.0, abs=0.05)  # within 0.2 s
    mu_prior = max_decel(15.0, DRY) * DRY.mass / DRY.normal_load
    assert off[-1] == pytest.approx((dry(k) - 0.02) / mu_prior, rel=1e-6)  # only the lower bound
    # the apply's transient reads less than the model at a small slip: it does not lower the estimate
    low = _below_gate(1.0, lambda k: 0.5 * dry(k), k, 300)
    assert (low == 1.0).all()
