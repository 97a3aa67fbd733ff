"""``bang-bang`` (Simulink ABS demo controller): exact pressure law, limits, suite behaviour."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.control.bang_bang import BangBangController, BangBangParams
from flatbrake.control.base import ControllerEnv, Measurement
from flatbrake.errors import ParameterError
from flatbrake.experiments.run import build_run, run_scenario, with_controller
from flatbrake.experiments.summary import summary
from flatbrake.io.scenario import load_scenario
from flatbrake.sim.simulator import simulate

ENV = ControllerEnv(n_wheels=1, wheel_names=("wheel",), dt=1e-3, torque_max=2500.0, rate_max=1e9,
                    radius=(0.31,))

#: Full-lock references need a smaller plant step on snow: the LuGre bristle decay rate
#: sigma0 |vr| / g(vr) of a locked wheel (about 4e4 1/s at 100 km/h) exceeds RK4's stability
#: bound at the default 0.1 ms (see the report); the controlled runs keep |vr| small.
FULL_REFERENCE = {"emergency-dry": [], "emergency-wet": [], "emergency-snow": ["sim.dt_plant=5e-05"]}


def meas(vx: float, slip: float, re: float = 0.31) -> Measurement:
    return Measurement(t=0.0, vx=vx, ax=0.0, omega=np.array([vx * (1.0 - slip) / re]))


def test_pressure_follows_the_exact_lag_integral() -> None:
    # u = +1 from rest: y = K (1 - e^{-t/tau}), P = K (t - tau (1 - e^{-t/tau}))
    p = BangBangParams(follow_pedal=False, rate_gain=100.0, tau=0.01, kf=2.0, p_max=1e6)
    c = BangBangController(p, ENV)
    for k in range(50):
        torque = c.step(meas(20.0, 0.0), 5.0)[0]
        t = k * ENV.dt
        exact = 2.0 * 100.0 * (t - 0.01 * (1.0 - math.exp(-t / 0.01)))
        assert torque == pytest.approx(exact, rel=1e-12, abs=1e-12)
    assert c.outputs()[0] == 1.0


def test_pressure_stays_in_its_limits_and_resets_with_the_pedal() -> None:
    p = BangBangParams(follow_pedal=False, rate_gain=1e5, p_max=300.0)
    c = BangBangController(p, ENV)
    torques = [c.step(meas(20.0, 0.0), 5.0)[0] for _ in range(200)]
    assert max(torques) == pytest.approx(300.0) and min(torques) >= 0.0
    down = [c.step(meas(20.0, 0.9), 5.0)[0] for _ in range(200)]
    assert down[-1] == 0.0 and min(down) >= 0.0
    c.step(meas(20.0, 0.0), 5.0)
    assert c.step(meas(20.0, 0.0), 0.0)[0] == 0.0
    assert c.step(meas(20.0, 0.0), 5.0)[0] == 0.0  # pressure restarts from 0


def test_pedal_bounds_the_pressure() -> None:
    p = BangBangParams(follow_pedal=True, rate_gain=1e5, kf=2.0, mass=400.0)
    c = BangBangController(p, ENV)
    torques = [c.step(meas(20.0, 0.0), 3.0)[0] for _ in range(100)]
    assert max(torques) == pytest.approx(400.0 * 0.31 * 3.0)


def test_parameters_are_validated() -> None:
    with pytest.raises(ParameterError, match="target_slip"):
        BangBangParams(target_slip=1.5)
    with pytest.raises(ParameterError, match="tau"):
        BangBangParams(tau=0.0)


def test_compiled_and_python_paths_agree() -> None:
    over = ["sim.t_max=0.6"]
    a = run_scenario("emergency-dry", controller="bang-bang", overrides=over)
    sc = with_controller(load_scenario("emergency-dry", overrides=over), "bang-bang")
    setup = build_run(sc)
    b = simulate(setup.plant, setup.controller, v0=sc.v0, request=sc.request, sim=sc.sim,
                 actuator=sc.actuator, sensors=sc.sensors, road=setup.road, compiled=False)
    assert a.meta["compiled"] and not b.meta["compiled"]
    np.testing.assert_allclose(a.wheels["torque_request"], b.wheels["torque_request"], rtol=0, atol=1e-9)
    assert np.ptp(a.wheels["torque_request"]) > 500.0


@pytest.mark.parametrize("name", sorted(FULL_REFERENCE))
def test_suite_stop_without_lock_and_shorter_than_full(name: str) -> None:
    res = run_scenario(name, controller="bang-bang")
    full = run_scenario(name, controller="full", overrides=FULL_REFERENCE[name])
    s, s_full = summary(res), summary(full)
    torque = res.wheels["brake_torque"]
    assert res.stopped and not np.isnan(torque).any() and torque.min() >= 0.0
    assert s["wheel_lock_time_s"] == 0.0 and s_full["wheel_lock_time_s"] > 1.0
    assert s["stopping_distance_m"] < 0.95 * s_full["stopping_distance_m"]
