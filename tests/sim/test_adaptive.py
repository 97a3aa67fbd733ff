"""The error-controlled method (``sim.method = "adaptive"``, docs/simulator.md "Adaptive steps").

Against a tight Radau reference of the same hybrid model (lock and stop as events), against
fixed-step RK4 on the other plants and surfaces, and the bookkeeping: records at the
requested rate, the Python path, the parameter check.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.control.registry import make_controller
from flatbrake.errors import ParameterError
from flatbrake.experiments.bench import reference_stop
from flatbrake.experiments.run import run_scenario
from flatbrake.sim.simulator import controller_env, simulate
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.tyre.surfaces import surface_params
from flatbrake.vehicle.params import ActuatorParams, QuarterCarParams, RequestParams, SensorParams, SimParams
from flatbrake.vehicle.quarter_car import QuarterCar
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import TyreSpec

V0 = 100.0 / 3.6


def _run(surface, controller: str, params: dict, method: str, compiled=None, **sim_settings):
    plant = QuarterCar(QuarterCarParams(), TyreSpec())
    sim = SimParams(method=method, t_max=80.0, **sim_settings)  # the locked ice stop takes 56 s
    act = ActuatorParams()
    ctrl = make_controller(controller, params, controller_env(plant, sim, act))
    res = simulate(plant, ctrl, v0=V0, request=RequestParams(), sim=sim, actuator=act, sensors=SensorParams(),
                   road=Road.uniform(surface), compiled=compiled)
    return plant, res


@pytest.mark.parametrize(("surface", "controller", "params", "torque"), [
    (LUGRE_SET_B, "full", {}, 2500.0),            # locks at 64 ms, slides 39.9 m (explicit steps)
    (LUGRE_SET_B, "constant", {"torque": 1200.0}, 1200.0),  # rolls to a stop, never locks
    (surface_params("ice"), "full", {}, 2500.0),  # stiff bristle mode: linearly implicit steps
])
def test_adaptive_matches_radau_within_1mm_and_0_1ms(surface, controller, params, torque):
    plant, res = _run(surface, controller, params, "adaptive")
    tp = TyreSpec().pack_surface(surface)
    ref = reference_stop(plant, tp, torque, V0, v_stop=0.05, method="Radau", rtol=1e-10, t_max=80.0)
    assert res.stopped
    assert abs(res.vehicle["x"][-1] - ref.x_stop[0]) < 1e-3
    assert abs(res.meta["stop_time"] - ref.t_stop) < 1e-4
    if math.isnan(ref.t_lock):
        assert math.isnan(res.meta["lock_time"])
    else:
        assert abs(res.meta["lock_time"] - ref.t_lock) < 1e-4
    # the recorded trajectory (dense output) follows the reference too
    xs = ref.sol(res.t[:-1])
    assert np.max(np.abs(xs[1] - res.vehicle["vx"][:-1])) < 1e-3


@pytest.mark.parametrize("surface", ["ice", "snow"])
def test_third_order_stiff_step_is_more_accurate_at_the_same_tolerance(surface):
    """ROS34PW2 (third order, local extrapolation) against the Rosenbrock 2(3) pair in the stiff mode.

    Measured at rtol = atol = 1e-6 against Radau: on ice 0.0005 mm against 0.0034 mm in the
    distance, 2.1e-8 against 3.2e-7 m/s in the recorded speed; on snow 6.2e-8 against 4.9e-7
    m/s (docs/simulator.md, "Stiff tyre mode").
    """
    surf = surface_params(surface)
    runs = {m: _run(surf, "full", {}, "adaptive", stiff_method=m, rtol=1e-6, atol=1e-6)
            for m in ("ros23", "ros34pw2")}
    plant = runs["ros23"][0]
    ref = reference_stop(plant, TyreSpec().pack_surface(surf), 2500.0, V0, v_stop=0.05, method="Radau",
                         rtol=1e-10, t_max=80.0)
    dv, dx = {}, {}
    for m, (_, res) in runs.items():
        assert res.stopped and abs(res.meta["lock_time"] - ref.t_lock) < 1e-4
        dx[m] = abs(res.vehicle["x"][-1] - ref.x_stop[0])
        dv[m] = np.max(np.abs(ref.sol(res.t[:-1])[1] - res.vehicle["vx"][:-1]))
    assert dx["ros34pw2"] < 1e-3 and dx["ros34pw2"] < dx["ros23"]
    assert dv["ros34pw2"] < 0.3 * dv["ros23"]
    # the same steps (at the 1 ms sample cap once the wheel is locked), more evaluations per step
    # (measured 1.7-1.8 times as many)
    assert runs["ros34pw2"][1].meta["rhs_evals"] > runs["ros23"][1].meta["rhs_evals"]


def test_adaptive_takes_fewer_evaluations_than_rk4():
    """Measured: 7.3x fewer on the dry locked stop, 39x on the first 5 s on ice (docs/simulator.md)."""
    _, rk4 = _run(LUGRE_SET_B, "full", {}, "rk4")
    _, ad = _run(LUGRE_SET_B, "full", {}, "adaptive")
    assert ad.meta["rhs_evals"] * 5 < rk4.meta["rhs_evals"]
    assert ad.meta["steps_accepted"] > 0 and rk4.meta["steps_accepted"] == 0


def test_records_on_the_requested_grid_and_python_path_agrees():
    _, res = _run(LUGRE_SET_B, "full", {}, "adaptive")
    sim = SimParams(t_max=80.0)
    grid = sim.record_every * sim.dt_plant
    k = res.t[:-1] / grid  # the last sample is the stop instant
    assert np.allclose(k, np.round(k), atol=1e-9)
    assert np.allclose(np.diff(res.t[:-1]), grid)
    _, py = _run(LUGRE_SET_B, "full", {}, "adaptive", compiled=False)
    assert not py.meta["compiled"]
    assert py.vehicle["x"][-1] == pytest.approx(res.vehicle["x"][-1], abs=1e-9)


@pytest.mark.parametrize("scenario", ["rigid-ring-emergency-dry", "emergency-snow", "lag-emergency-dry"])
def test_adaptive_agrees_with_rk4_on_scenarios(scenario):
    """Rigid ring, a stiff surface with ABS, a lagging actuator: within 1 mm of fixed-step RK4."""
    rk4 = run_scenario(scenario, overrides=['sim.method="rk4"'])
    ad = run_scenario(scenario, overrides=['sim.method="adaptive"'])
    assert ad.meta["method"] == "adaptive" and ad.stopped
    assert abs(ad.vehicle["x"][-1] - rk4.vehicle["x"][-1]) < 1e-3


def test_half_car_runs_adaptive():
    from flatbrake.experiments.bench import _Case
    from flatbrake.vehicle.half_car import HalfCar, HalfCarBase

    case = _Case.build(HalfCar(HalfCarBase(), TyreSpec()))
    rk4 = case.simulate(case.sim.replace(method="rk4"))
    ad = case.simulate(case.sim.replace(method="adaptive"))
    assert ad.stopped and ad.meta["rhs_evals"] * 3 < rk4.meta["rhs_evals"]
    assert abs(ad.vehicle["x"][-1] - rk4.vehicle["x"][-1]) < 1e-3


@pytest.mark.parametrize(("key", "value"), [("method", "euler"), ("rtol", 0.5), ("atol", -1.0),
                                            ("stiff_method", "ros4")])
def test_bad_method_settings_are_named(key, value):
    with pytest.raises(ParameterError, match=key):
        SimParams(**{key: value})
