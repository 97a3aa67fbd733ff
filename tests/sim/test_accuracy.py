"""Accuracy of the simulator against independent truths.

* a stiff reference integrator (scipy Radau, tight tolerances, lock as an event) on the
  same model, with the numpy reference right-hand side;
* closed-form locked-wheel stops, constant and speed-dependent friction;
* momentum and energy balances;
* the steady-state slip that the tyre characteristic predicts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from flatbrake.constants import G
from flatbrake.control.registry import make_controller
from flatbrake.experiments.bench import reference_stop
from flatbrake.sim.simulator import controller_env, simulate
from flatbrake.tyre.burckhardt import BurckhardtParams
from flatbrake.tyre.lugre import LUGRE_SET_B, lumped_steady_force_per_load
from flatbrake.vehicle.params import ActuatorParams, QuarterCarParams, RequestParams, SensorParams, SimParams
from flatbrake.vehicle.quarter_car import QuarterCar
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import TyreSpec

V0 = 100.0 / 3.6
CAR = QuarterCarParams()


def run(tyre: TyreSpec, surface, controller: str, params: dict, sim: SimParams | None = None, v0: float = V0):
    plant = QuarterCar(CAR, tyre)
    sim = sim or SimParams()
    act = ActuatorParams()
    ctrl = make_controller(controller, params, controller_env(plant, sim, act))
    res = simulate(plant, ctrl, v0=v0, request=RequestParams(), sim=sim, actuator=act, sensors=SensorParams(),
                   road=Road.uniform(surface))
    return plant, res


@pytest.mark.parametrize(("controller", "params", "torque"), [
    ("constant", {"torque": 1200.0}, 1200.0),  # below the lock limit: the wheel rolls to a stop
    ("full", {}, 2500.0),  # locks within 0.07 s, slides to a stop
])
def test_stopping_distance_and_trajectory_match_radau(controller, params, torque):
    plant, res = run(TyreSpec(), LUGRE_SET_B, controller, params)
    tp = TyreSpec().pack_surface(LUGRE_SET_B)
    ref = reference_stop(plant, tp, torque, V0, v_stop=0.05, method="Radau", rtol=1e-10)
    assert res.stopped and not math.isnan(ref.t_stop)
    # accuracy targets: stopping distance 1 cm, trajectory 1 mm/s and 0.01 rad/s
    assert res.vehicle["x"][-1] == pytest.approx(ref.x_stop[0], abs=0.01)
    assert res.meta["stop_time"] == pytest.approx(ref.t_stop, abs=1e-3)
    xs = ref.sol(res.t[:-1])
    assert np.max(np.abs(xs[1] - res.vehicle["vx"][:-1])) < 1e-3
    assert np.max(np.abs(xs[2] - res.wheels["omega"][:-1, 0])) < 1e-2
    # measured: the distances agree to about 1e-8 m; keep a margin that still catches an O(h) error
    assert abs(res.vehicle["x"][-1] - ref.x_stop[0]) < 1e-5
    if controller == "full":
        t_lock = res.t[np.argmax(res.wheels["locked"][:, 0] > 0)]
        assert t_lock == pytest.approx(ref.t_lock, abs=2e-3)


def test_locked_wheel_stop_with_constant_friction_is_v2_over_2_mu_g():
    # Burckhardt with c3 = 0 and a steep rise: mu = c1 on a locked wheel down to ~1 cm/s
    surface = BurckhardtParams(c1=0.8, c2=300.0, c3=0.0)
    tyre = TyreSpec(kind="burckhardt", slip_speed_guard=1.0)
    _, res = run(tyre, surface, "full", {}, SimParams(record_every=1))
    locked = res.wheels["locked"][:, 0] > 0
    i = int(np.argmax(locked))
    assert locked[i:].all()
    va, xa = res.vehicle["vx"][i], res.vehicle["x"][i]

    def mu(v: float) -> float:  # the steady curve at the guarded locked-wheel slip
        return surface.c1 * (1.0 - math.exp(-surface.c2 * min(1.0, v / tyre.slip_speed_guard)))

    d_exact = quad(lambda v: v / (mu(v) * G), 0.05, va, limit=200, points=[1.0])[0]
    assert res.vehicle["x"][-1] - xa == pytest.approx(d_exact, abs=1e-4)
    # and the textbook formula, which ignores the last centimetres below the guard speed
    assert res.vehicle["x"][-1] - xa == pytest.approx(va**2 / (2 * surface.c1 * G), rel=2e-3)


def test_lugre_locked_wheel_stop_follows_the_speed_dependent_integral():
    # locked wheel: vc = 0, steady F/Fn = g(v) + sigma2 v; d = int v / (a(v)) dv
    _, res = run(TyreSpec(), LUGRE_SET_B, "full", {}, SimParams(record_every=1))
    i = int(np.argmax(res.wheels["locked"][:, 0] > 0)) + 200  # let z settle (time constant < 5 ms)
    va, xa = res.vehicle["vx"][i], res.vehicle["x"][i]
    p = LUGRE_SET_B
    d_exact = quad(lambda v: v / ((p.stribeck(v) + p.sigma2 * v) * G), 0.05, va)[0]
    # the bristle state lags the falling speed: measured 9 mm short of 37.48 m
    assert res.vehicle["x"][-1] - xa == pytest.approx(d_exact, rel=1e-3)


def test_impulse_of_the_tyre_force_equals_the_momentum_change():
    _, res = run(TyreSpec(), LUGRE_SET_B, "constant", {"torque": 1000.0}, SimParams(record_every=1))
    impulse = np.trapezoid(res.wheels["brake_force"][:, 0], res.t)
    assert impulse == pytest.approx(CAR.mass * (V0 - res.vehicle["vx"][-1]), rel=1e-5)


def test_kinetic_energy_goes_into_tyre_slip_and_brake():
    _, res = run(TyreSpec(), LUGRE_SET_B, "constant", {"torque": 1000.0}, SimParams(record_every=1))
    vx, om = res.vehicle["vx"], res.wheels["omega"][:, 0]
    e_kin = 0.5 * CAR.mass * vx**2 + 0.5 * CAR.inertia * om**2
    w = res.wheels
    power = w["brake_force"][:, 0] * w["slip_velocity"][:, 0] + w["brake_torque"][:, 0] * om
    dissipated = np.trapezoid(power, res.t)
    assert e_kin[0] - e_kin[-1] == pytest.approx(dissipated, rel=1e-4)


def test_constant_torque_converges_to_the_steady_state_slip():
    torque = 800.0
    _, res = run(TyreSpec(), LUGRE_SET_B, "constant", {"torque": torque})
    p, fn, m, j, re = LUGRE_SET_B, CAR.normal_load, CAR.mass, CAR.inertia, CAR.radius
    for v in (25.0, 20.0, 15.0, 10.0):
        i = int(np.argmin(np.abs(res.vehicle["vx"] - v)))
        vx = res.vehicle["vx"][i]

        def residual(k: float, vx: float = vx) -> float:
            # quasi-steady wheel: J dOmega/dt = re Fb - Mb with dOmega/dt = (1-k) dvx/dt / re, m dvx/dt = -Fb
            fb = torque / (re + j * (1.0 - k) / (m * re))
            mu = lumped_steady_force_per_load(k, vx, p.sigma0, p.sigma2, p.kappa, p.mu_c, p.mu_s, p.v_s,
                                              p.alpha)
            return float(mu) - fb / fn

        k_ss = brentq(residual, 1e-6, 0.2)
        assert res.wheels["slip"][i, 0] == pytest.approx(k_ss, rel=2e-3)
