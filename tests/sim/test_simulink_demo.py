"""The Simulink ABS demo scenarios, the ``table`` tyre kind and ``plant.normal_load_factor``."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

from flatbrake.constants import G
from flatbrake.errors import ParameterError, ScenarioError
from flatbrake.experiments.run import run_scenario
from flatbrake.experiments.summary import summary
from flatbrake.io.scenario import load_scenario, scenario_from_dict, scenario_to_dict, scenario_to_toml
from flatbrake.tyre.table import SIMULINK_DEMO_TABLE, MuSlipTable
from flatbrake.vehicle.params import QuarterCarParams
from flatbrake.vehicle.tyre_spec import TyreSpec, contact_per_load

FT, SLUG, SLUG_FT2, LBF_FT = 0.3048, 14.5939, 1.35582, 1.35582
DEMO_MU = [0, .4, .8, .97, 1.0, .98, .96, .94, .92, .9, .88, .855, .83, .81, .79, .77, .75, .73, .72, .71, .7]


@pytest.fixture(scope="module")
def demo_runs() -> dict[str, object]:
    return {c: run_scenario("simulink-abs-demo", controller=c) for c in ("bang-bang", "full")}


# -- table tyre kind -------------------------------------------------------------------
def test_table_interpolates_linearly_and_is_odd() -> None:
    t = SIMULINK_DEMO_TABLE
    assert list(t.mu) == DEMO_MU and t.slip[-1] == 1.0 and len(t.slip) == 21
    mid = 0.5 * (np.array(t.slip[1:]) + np.array(t.slip[:-1]))
    expected = 0.5 * (np.array(DEMO_MU[1:]) + np.array(DEMO_MU[:-1]))
    tyre = TyreSpec(kind="table")
    np.testing.assert_allclose(tyre.steady_mu(t, mid, 20.0, 1000.0), expected, rtol=1e-14)
    np.testing.assert_allclose(tyre.steady_mu(t, -mid, 20.0, 1000.0), -expected, rtol=1e-14)
    assert tyre.steady_mu(t, 1.3, 20.0, 1000.0) == pytest.approx(0.7)
    assert tyre.peak_mu(t, 1000.0) == pytest.approx(1.0)


def test_table_contact_law_uses_the_guarded_slip() -> None:
    tp = TyreSpec(kind="table").pack_surface(SIMULINK_DEMO_TABLE)
    f, zdot = contact_per_load(4, tp, 3.0, 17.0, 20.0, 0.0, 1000.0, 1.0)  # slip 0.15
    assert (f, zdot) == (pytest.approx(0.97), 0.0)
    f_slow, _ = contact_per_load(4, tp, 0.1, 0.2, 0.3, 0.0, 1000.0, 1.0)  # slip 0.1/max(0.3, 1) = 0.1
    assert f_slow == pytest.approx(0.8)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"slip": (0.0, 0.1), "mu": (0.0,)}, "equal length"),
    ({"slip": (0.05, 0.1), "mu": (0.0, 0.5)}, "start at slip 0"),
    ({"slip": (0.0, 0.2, 0.1), "mu": (0.0, 0.5, 0.6)}, "increase strictly"),
    ({"slip": (0.0, 1.2), "mu": (0.0, 0.5)}, "outside the allowed range"),
    ({"slip": (0.0,), "mu": (0.0,)}, "points"),
])
def test_table_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        MuSlipTable(**kwargs)


def test_table_tyre_rejects_an_empty_or_wrong_surface() -> None:
    with pytest.raises(ParameterError, match="non-empty MuSlipTable"):
        TyreSpec(kind="table").pack_surface(MuSlipTable())


def test_normal_load_factor() -> None:
    car = QuarterCarParams(mass=100.0, normal_load_factor=0.25)
    assert car.normal_load == pytest.approx(0.25 * 100.0 * G)
    with pytest.raises(ParameterError, match="normal_load_factor"):
        QuarterCarParams(normal_load_factor=0.0)


# -- scenarios -------------------------------------------------------------------------
def test_demo_plant_in_si() -> None:
    sc = load_scenario("simulink-abs-demo")
    p = sc.plant
    assert sc.v0 == pytest.approx(88 * FT, rel=1e-9)
    assert (p.mass, p.inertia, p.radius) == (pytest.approx(50 * SLUG), pytest.approx(5 * SLUG_FT2),
                                             pytest.approx(1.25 * FT))
    assert p.normal_load == pytest.approx(50 * SLUG * G / 4)  # the demo's quirk
    assert sc.tyre.kind == "table" and list(sc.surface_map()["demo"].mu) == DEMO_MU
    assert sc.actuator.torque_max == pytest.approx(1500 * LBF_FT)
    assert sc.actuator.rate_max == pytest.approx(100 * LBF_FT)
    ctl = sc.controller.mapping()
    assert sc.controller.name == "bang-bang" and ctl["kf"] == pytest.approx(LBF_FT)
    assert (ctl["p_max"], ctl["rate_gain"], ctl["tau"], ctl["target_slip"]) == (1500.0, 100.0, 0.01, 0.2)
    cons = load_scenario("simulink-abs-demo-consistent")
    assert cons.plant.mass == pytest.approx(50 * SLUG / 4)
    assert cons.plant.normal_load == pytest.approx(p.normal_load)
    assert cons.plant.normal_load_factor == 1.0


@pytest.mark.parametrize("name", ["simulink-abs-demo", "simulink-abs-demo-consistent"])
def test_demo_scenarios_round_trip(name: str) -> None:
    sc = load_scenario(name)
    assert scenario_from_dict(tomllib.loads(scenario_to_toml(sc))) == sc


def test_table_kind_needs_a_table_for_every_road_surface() -> None:
    data = scenario_to_dict(load_scenario("simulink-abs-demo"))
    data["tyre"]["surfaces"][0]["table"] = {"slip": [], "mu": []}
    with pytest.raises(ScenarioError, match=r"tyre.kind = 'table' needs \[tyre.surfaces.table\]"):
        scenario_from_dict(data)


# -- runs ------------------------------------------------------------------------------
def test_locked_wheel_decelerates_at_a_quarter_of_mu_g(demo_runs: dict) -> None:
    full = demo_runs["full"]
    locked = (full.wheels["locked"][:, 0] == 1.0) & (full.vehicle["vx"] > 1.0)
    assert locked.sum() > 100
    # m dv/dt = -mu(1) Fn with Fn = m g/4: a = 0.7 g / 4, independent of m
    np.testing.assert_allclose(full.vehicle["decel"][locked], 0.7 * G / 4, rtol=1e-9)


def test_full_is_the_demos_pressure_ramp(demo_runs: dict) -> None:
    full = demo_runs["full"]
    t, torque = full.t, full.wheels["brake_torque"][:, 0]
    early = t < 10.0
    np.testing.assert_allclose(torque[early], np.minimum(100 * LBF_FT * t[early], 1500 * LBF_FT), atol=0.2)


def test_bang_bang_holds_slip_near_0_2_and_stops_shorter_than_full(demo_runs: dict) -> None:
    bb, full = demo_runs["bang-bang"], demo_runs["full"]
    s_bb, s_full = summary(bb), summary(full)
    slip, vx, t = bb.wheels["slip"][:, 0], bb.vehicle["vx"], bb.t
    engaged = t[np.flatnonzero(slip > 0.15)[0]]
    hold = (t > engaged + 0.5) & (vx > 2.0)
    assert abs(np.mean(slip[hold]) - 0.2) < 0.02
    assert np.all((slip[hold] > 0.1) & (slip[hold] < 0.35))
    assert s_bb["wheel_lock_time_s"] == 0.0 and s_full["wheel_lock_time_s"] > 5.0
    assert s_bb["stopping_distance_m"] < 0.95 * s_full["stopping_distance_m"]


@pytest.mark.parametrize("controller", ["none", "constant", "full", "five-phase-abs", "slip-pi", "bang-bang"])
def test_every_baseline_runs_on_the_demo(controller: str) -> None:
    res = run_scenario("simulink-abs-demo", controller=controller, overrides=["sim.t_max=3.0"])
    torque = res.wheels["brake_torque"]
    assert not np.isnan(torque).any() and torque.min() >= 0.0 and res.t[-1] == pytest.approx(3.0)
