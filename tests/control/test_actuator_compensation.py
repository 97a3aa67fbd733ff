"""The feed-forward's lead on the actuator's nominal lag and delay (docs/feedback.md §9)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.control.flatness_law import FLATNESS_PARAMS, FlatnessParam, lead_stage
from flatbrake.control.limiter import quasi_static_torque_core
from flatbrake.control.model import ControllerModelParams
from flatbrake.control.registry import make_controller
from flatbrake.experiments.run import run_scenario
from flatbrake.io.scenario import apply_overrides, load_scenario
from flatbrake.sim.metrics import stopping_distance
from flatbrake.sim.simulator import actuator_lag, controller_env
from flatbrake.vehicle.params import ActuatorParams


def _gain(mp: np.ndarray) -> float:
    return float(quasi_static_torque_core(1.0, mp))


def _planned(t: np.ndarray) -> np.ndarray:
    """A smooth torque plan (N m): a rise to 1500 N m and back, as the feed-forward of a stop."""
    return 1500.0 * np.sin(math.pi * t / 0.5) ** 2 + 200.0


def _planned_rate(t: np.ndarray) -> np.ndarray:
    return 1500.0 * (math.pi / 0.5) * np.sin(2.0 * math.pi * t / 0.5)


def _applied_error(tau: float, delay: float, dt: float, lead: bool) -> float:
    """Largest |applied - planned| (N m) of an exact first-order lag behind a pure delay.

    The plan and its rate are evaluated at mid-sample and the command held over the sample,
    as in the law; ``lead``: the command through :func:`lead_stage` with ``ACT_LEAD = tau + delay``.
    """
    params = FLATNESS_PARAMS.defaults()
    params[FlatnessParam.ACT_LEAD] = tau + delay if lead else 0.0
    params[FlatnessParam.TORQUE_MAX] = 1.0e4
    mp = ControllerModelParams().packed()
    n = round(1.0 / dt)
    nd = round(delay / dt)
    t = np.arange(n) * dt
    plan = _planned(t + 0.5 * dt)
    jerk = -_planned_rate(t + 0.5 * dt) / _gain(mp)  # the plan's jerk: dM/dt = -(m re + J/re) j
    cmd = np.array([lead_stage(params, mp, p, j) for p, j in zip(plan, jerk, strict=True)])
    a = math.exp(-dt / tau)
    m = np.empty(n + 1)
    m[0] = _planned(np.array([0.0]))[0]
    for k in range(n):
        u = cmd[k - nd] if k >= nd else cmd[0]
        m[k + 1] = u + (m[k] - u) * a
    sel = t > 0.1  # the initial condition has died out (e^{-0.1/tau})
    return float(np.max(np.abs(m[:-1] - _planned(t))[sel]))


def test_lead_inverts_a_first_order_lag() -> None:
    # (1 + s tau)/(1 + s tau) = 1: only the sampling is left
    dt = 2e-5
    for tau in (0.02, 0.01):
        without = _applied_error(tau, 0.0, dt, False)
        assert without == pytest.approx(tau * 1500.0 * math.pi / 0.5, rel=0.05)  # T max|dM/dt|
        assert _applied_error(tau, 0.0, dt, True) < 2e-4 * without


@pytest.mark.parametrize("delay_share", [0.5, 1.0])
def test_lead_on_lag_and_delay_leaves_the_second_order_term(delay_share: float) -> None:
    # e^{-s T_d} (1 + s (tau + T_d))/(1 + s tau) = 1 - s^2 (tau T_d + T_d^2/2) + O(s^3)
    dt = 2e-5
    curv = 1500.0 * 2.0 * (math.pi / 0.5) ** 2  # max |d2M/dt2| of the plan
    err = {}
    for tau in (0.02, 0.01):
        td = delay_share * tau
        err[tau] = _applied_error(tau, td, dt, True)
        assert err[tau] == pytest.approx((tau * td + 0.5 * td * td) * curv, rel=0.1)
        assert err[tau] < 0.25 * _applied_error(tau, td, dt, False)
    assert err[0.02] / err[0.01] == pytest.approx(4.0, rel=0.1)


def test_no_lead_is_the_torque_itself_and_never_negative() -> None:
    params = FLATNESS_PARAMS.defaults()
    mp = ControllerModelParams().packed()
    for mb, j in ((800.0, -50.0), (0.0, math.nan), (123.456, 5.0)):
        assert lead_stage(params, mp, mb, j) == mb  # ACT_LEAD 0: bitwise the torque
    params[FlatnessParam.ACT_LEAD] = 0.038
    k = _gain(mp)
    assert lead_stage(params, mp, 500.0, -100.0) == pytest.approx(500.0 + 0.038 * k * 100.0)
    assert lead_stage(params, mp, 300.0, 1.0e4) == 0.0  # releasing fast: cut at 0
    assert lead_stage(params, mp, 0.0, -100.0) == 0.0  # no torque asked: none sent
    assert lead_stage(params, mp, 300.0, math.nan) == 300.0
    assert lead_stage(params, mp, 2400.0, -1.0e6) == params[FlatnessParam.TORQUE_MAX]


def _leads(env) -> dict[str, float]:  # type: ignore[no-untyped-def]
    """The feed-forward's lead (s) of ``flatness`` in ``env`` per ``actuator_compensation`` mode."""
    return {mode: make_controller("flatness", {"actuator_compensation": mode}, env).compiled().params[
        FlatnessParam.ACT_LEAD] for mode in ("off", "first-order", "all")}


def test_env_knows_the_nominal_actuator() -> None:
    sc = load_scenario("lag-emergency-dry")
    from flatbrake.experiments.run import build_run

    setup = build_run(sc)
    env = controller_env(setup.plant, sc.sim, sc.actuator)
    assert (env.actuator_tau, env.actuator_delay) == (0.03, 0.008)
    assert actuator_lag(ActuatorParams()) == 0.0
    hyd = ActuatorParams(kind="hydraulic", omega_n=100.0, zeta=0.7)
    assert actuator_lag(hyd) == pytest.approx(0.014)
    assert env.actuator_order == 1
    lead = _leads(env)
    default = make_controller("flatness", {}, env).compiled().params[FlatnessParam.ACT_LEAD]
    assert lead == {"off": 0.0, "first-order": pytest.approx(0.038), "all": pytest.approx(0.038)}
    assert default == lead["first-order"]  # a first-order lag is led by default


def test_second_order_actuator_is_led_only_when_asked() -> None:
    sc = apply_overrides(load_scenario("lag-emergency-dry"),
                         ["actuator.kind=hydraulic", "actuator.omega_n=100", "actuator.zeta=0.7"])
    from flatbrake.experiments.run import build_run

    setup = build_run(sc)
    env = controller_env(setup.plant, sc.sim, sc.actuator)
    assert env.actuator_order == 2
    lead = _leads(env)
    assert lead == {"off": 0.0, "first-order": 0.0, "all": pytest.approx(0.014 + 0.008)}


def test_bad_compensation_mode_is_named() -> None:
    from flatbrake.errors import ScenarioError
    from flatbrake.experiments.run import load_scenario as load_resolved

    with pytest.raises(ScenarioError, match="compensation = True is not one of: off, first-order, all"):
        load_resolved("lag-emergency-dry", overrides=["controller.params.actuator_compensation=true"])


def test_ideal_actuator_runs_bitwise_unchanged() -> None:
    base = apply_overrides(load_scenario("emergency-wet"), ["initial_speed_kmh=40"])
    runs = [run_scenario(apply_overrides(base, [f"controller.params.actuator_compensation={v}"])).to_frame()
            for v in ("all", "off")]
    np.testing.assert_array_equal(runs[0].brake_torque.to_numpy(), runs[1].brake_torque.to_numpy())
    np.testing.assert_array_equal(runs[0].vx.to_numpy(), runs[1].vx.to_numpy())


def test_lead_shortens_the_lagging_stop_and_keeps_the_torque_safe() -> None:
    d = {}
    for v in ("first-order", "off"):
        sc = apply_overrides(load_scenario("lag-emergency-dry"),
                             [f"controller.params.actuator_compensation={v}"])
        res = run_scenario(sc)
        df = res.to_frame()
        assert res.stopped
        assert np.isfinite(df.brake_torque).all() and (df.brake_torque >= 0.0).all()
        d[v] = stopping_distance(res)
    assert d["first-order"] < d["off"]
