"""``flatness`` and ``flatness-ff-inner``: the complete thesis controller (thesis §6, docs/feedback.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from flatbrake.cli import main
from flatbrake.constants import KMH, G
from flatbrake.control.base import ControllerEnv, Measurement
from flatbrake.control.flatness_fb import FlatnessController, FlatnessFFInnerController
from flatbrake.control.flatness_law import FlatnessMode
from flatbrake.control.registry import compiled_step, make_controller
from flatbrake.errors import ParameterError
from flatbrake.experiments.run import run_scenario, with_controller
from flatbrake.experiments.summary import summary
from flatbrake.io.scenario import apply_overrides, load_scenario, scenario_from_dict, scenario_to_dict
from flatbrake.sim.metrics import wheel_lock_time

ENV = ControllerEnv(1, ("wheel",), 1e-3, 2500.0, 1e9, (0.31,))
#: flatness-ff with the filter and limiter of `flatness`, so the two differ only by the loops
SAME_FF = ["controller.params.filter.omega=100", "controller.params.limiter.kind=decel",
           "controller.params.limiter.margin=0.015"]
#: the road as the scenario's first segment gives it (the thesis's studies, docs/friction-estimation.md)
KNOWN = "controller.params.model.road=known"


def _run(name: str, controller: str = "flatness", overrides: tuple[str, ...] = ()):  # type: ignore[no-untyped-def]
    sc = apply_overrides(with_controller(load_scenario(name), controller), overrides)
    res = run_scenario(sc)
    return res, res.to_frame().reset_index()


@pytest.mark.parametrize("name", ["nominal-emergency-dry", "nominal-emergency-ice", "nominal-comfort-wet"])
@pytest.mark.parametrize(("wheel_filter", "v_tol", "tq_tol"), [("off", 1e-4, 2e-3), ("kalman", 5e-4, 5e-3)])
def test_feedback_changes_nothing_on_the_nominal_plant(name: str, wheel_filter: str, v_tol: float,
                                                       tq_tol: float) -> None:
    # the thesis's nominal case: the model equals the plant, road included; the law with the
    # measurement as it is, and with the measurement filters (docs/wheel-filter.md §4)
    res, fb = _run(name, overrides=(KNOWN, f"controller.params.wheel_filter.kind={wheel_filter}"))
    _, ff = _run(name, "flatness-ff", tuple(SAME_FF))
    assert res.stopped
    moving = fb.vx_ref > 1.0
    assert (fb.vx - fb.vx_ref)[moving].abs().max() < v_tol  # tracking as the feed-forward
    n = min(len(fb), len(ff))
    tq_fb, tq_ff = fb.brake_torque.to_numpy()[:n], ff.brake_torque.to_numpy()[:n]
    sel = (fb.vx.to_numpy()[:n] > 1.0)
    assert np.max(np.abs(tq_fb - tq_ff)[sel]) < tq_tol * np.max(tq_ff)
    # the commanded deceleration is the plan at mid-sample: the outer correction is ~0
    mid = 0.5 * (fb.decel_ref + fb.decel_ref.shift(-1))
    assert np.nanmax(np.abs(fb.decel_cmd - mid)[moving & (fb.t.diff().shift(-1) < 1.5e-3)]) < 0.01
    assert FlatnessMode.OUTSIDE not in set(fb["mode"])
    assert wheel_lock_time(res, 5 * KMH) == 0.0


@pytest.mark.parametrize(("name", "overrides"), [
    ("emergency-dry", ("controller.params.model.mu_factor=0.9",)),
    ("emergency-dry", ("controller.params.model.mu_factor=1.1",)),
    ("emergency-wet", ()),
    ("rigid-ring-emergency-dry", ()),
    ("emergency-snow", ("controller.params.model.surface=dry",)),
])
def test_no_wheel_lock_above_15_kmh_on_a_mismatched_plant(name: str, overrides: tuple[str, ...]) -> None:
    res, df = _run(name, overrides=overrides)
    assert res.stopped
    assert wheel_lock_time(res, 15 * KMH) == 0.0
    assert np.isfinite(df.brake_torque).all() and (df.brake_torque >= 0.0).all()


def test_feed_forward_alone_on_the_same_mismatch_does_worse() -> None:
    """The motivation for the feedback: dry model on a snow road, feed-forward only, locks."""
    res, _ = _run("emergency-snow", "flatness-ff", ("controller.params.model.surface=dry",))
    assert wheel_lock_time(res, 15 * KMH) > 1.0


def _jump_scenario(controller: str):  # type: ignore[no-untyped-def]
    data = scenario_to_dict(load_scenario("comfort-dry"))
    data["name"] = "comfort-jump"
    data["road"] = {"segments": [{"start": 0.0, "surface": "dry"}, {"start": 50.0, "surface": "ice"},
                                 {"start": 90.0, "surface": "dry"}]}
    data["tyre"]["surfaces"] = []
    data["controller"] = {"name": controller, "params": {}}
    return scenario_from_dict(data)


def test_outer_loop_switches_off_on_ice_and_back_on_after_it() -> None:
    sc = apply_overrides(_jump_scenario("flatness"), [KNOWN])  # the dry model meets ice: the switch's case
    res = run_scenario(sc)
    df = res.to_frame()
    assert res.stopped and wheel_lock_time(res, 15 * KMH) == 0.0
    before, on_ice, after = df.x < 45.0, (df.x > 60.0) & (df.x < 90.0), (df.x > 110.0) & (df.vx > 5.0)
    assert (df.outer_blend[before] == 1.0).all() and set(df["mode"][before]) == {FlatnessMode.TRACKING}
    assert (df.outer_blend[on_ice] == 0.0).mean() > 0.8
    assert FlatnessMode.OUTER_OFF in set(df["mode"][on_ice])
    assert (df.outer_blend[after] == 1.0).all()
    # with the outer loop back on, the request is tracked again (0.3 g on dry)
    assert (df.decel[after] - 0.3 * G).abs().max() < 0.1
    assert np.isfinite(df.brake_torque).all()


def test_garbage_measurements_give_a_safe_finite_torque() -> None:
    ctrl = FlatnessController(FlatnessController.Params(), ENV)
    comp = ctrl.compiled()
    state, outs_c, tq_c = comp.state0.copy(), np.zeros(len(ctrl.output_names)), np.zeros(1)
    nan, inf = float("nan"), float("inf")
    seq = [Measurement(0.001 * k, 25.0 - 0.01 * k, -8.0, np.array([(25.0 - 0.01 * k) / 0.31 * 0.95]))
           for k in range(200)]
    seq += [Measurement(0.2, nan, -8.0, np.array([70.0])), Measurement(0.201, 24.0, nan, np.array([inf])),
            Measurement(0.202, -5.0, -8.0, np.array([-3.0])), Measurement(0.203, inf, -inf, np.array([nan])),
            Measurement(0.204, nan, nan, np.array([nan]))] * 40
    requests = [10.0] * 200 + [10.0, nan, inf, -1.0, 10.0] * 40
    for meas, req in zip(seq, requests, strict=True):
        tq = ctrl.step(meas, req)
        compiled_step(comp.kind, state, comp.params, meas.to_array(), req, ENV.dt, tq_c, outs_c)
        assert np.all(np.isfinite(tq)) and 0.0 <= tq[0] <= ENV.torque_max
        assert tq_c[0] == pytest.approx(tq[0], rel=1e-12, abs=1e-9)  # compiled and Python paths agree
        assert np.isfinite(ctrl.outputs()[0])
    assert tq[0] > 100.0  # still braking: the last good measurements are held


def test_python_and_compiled_paths_agree_in_a_run() -> None:
    sc = apply_overrides(load_scenario("emergency-wet"), ["initial_speed_kmh=40", "sim.t_max=1.0"])
    from flatbrake.experiments.run import build_run
    from flatbrake.sim.simulator import simulate

    out = []
    for compiled in (True, False):
        setup = build_run(sc)
        r = simulate(setup.plant, setup.controller, v0=sc.v0, request=sc.request, sim=sc.sim,
                     actuator=sc.actuator, sensors=sc.sensors, road=setup.road, compiled=compiled)
        out.append(r.to_frame())
    np.testing.assert_allclose(out[0].brake_torque, out[1].brake_torque, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(out[0].outer_blend, out[1].outer_blend)


def test_parameters_and_registry() -> None:
    c = make_controller("flatness", {"outer": {"kind": "jerk", "pole": 4.0}, "inner": {"kind": "p"},
                                     "switch": {"kind": "fixed"}}, ENV)
    assert isinstance(c, FlatnessController) and c.params.outer.pole == 4.0
    inner = make_controller("flatness-ff-inner", {"inner": {"gain": 50.0}}, ENV)
    assert isinstance(inner, FlatnessFFInnerController)
    assert inner.compiled().kind == c.compiled().kind  # one kernel specialisation for both
    with pytest.raises(ParameterError, match=r"controller\.outer: unknown key\(s\) pol"):
        make_controller("flatness", {"outer": {"pol": 4.0}}, ENV)
    with pytest.raises(ParameterError, match=r"unknown key\(s\) outer"):
        make_controller("flatness-ff-inner", {"outer": {}}, ENV)
    with pytest.raises(ParameterError, match="one wheel"):
        FlatnessController(FlatnessController.Params(), ControllerEnv(2, ("f", "r"), 1e-3, 2500.0, 1e9,
                                                                      (0.31, 0.31)))


def test_the_jerk_estimate_is_slower_where_the_measurements_are_filtered() -> None:
    # docs/feedback.md §3: a tone wheel (the wheel filter on) takes outer.filtered_derivative_time
    from dataclasses import replace

    from flatbrake.control.flatness_law import FlatnessParam

    def t_d(env: ControllerEnv, params: dict) -> float:
        return float(make_controller("flatness", params, env).compiled().params[FlatnessParam.T_D])

    toothed = replace(ENV, teeth=48)
    assert t_d(ENV, {}) == 0.02 and t_d(toothed, {}) == 0.05
    assert t_d(toothed, {"wheel_filter": {"kind": "off"}}) == 0.02
    assert t_d(ENV, {"wheel_filter": {"kind": "kalman"}, "outer": {"filtered_derivative_time": 0.03}}) == 0.03


def test_ff_inner_holds_the_wheel_on_a_mismatch() -> None:
    res, df = _run("emergency-dry", "flatness-ff-inner", ("controller.params.model.mu_factor=1.1",))
    assert res.stopped and wheel_lock_time(res, 15 * KMH) == 0.0
    assert (df.outer_blend == 0.0).all()


def test_cli_default_is_flatness_and_writes_the_references(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["simulate", "--scenario", "nominal-comfort-dry", "--no-plot", "--quiet", "--out", str(out),
                 "--set", "controller.params.filter.omega=30"])
    assert code == 0, capsys.readouterr().err
    df = pd.read_csv(out / "timeseries.csv")
    assert {"vx_ref", "decel_ref", "outer_blend", "mode"} <= set(df.columns)
    moving = df.vx_ref > 1.0
    assert (df.vx - df.vx_ref)[moving].abs().max() < 1e-3
    # the planned deceleration is the filtered request: rises to 0.3 g with the 30 rad/s filter
    assert df.decel_ref.iloc[-len(df) // 2] == pytest.approx(0.3 * G, rel=1e-3)
    assert load_scenario("emergency-dry").controller.name == "flatness"


@pytest.mark.parametrize("override", [
    "radius_factor=0.9", "radius_factor=1.1", "mass_factor=0.9", "normal_load_factor=1.1",
])
def test_robust_to_10_percent_errors_in_radius_mass_and_normal_load(override: str) -> None:
    # adhesion utilisation >= 0.93 and no lock above 15 km/h with the
    # model's re, m or Fn wrong by 10 % (before the free-rolling radius estimate and the
    # switch levels of docs/feedback.md §8: 0.697, 0.911, 0.921)
    sc = load_scenario("emergency-dry", overrides=[f"controller.params.model.{override}"])
    res = run_scenario(sc)
    m = summary(res, sc)
    assert res.stopped
    assert m["adhesion_utilisation"] >= 0.93
    assert wheel_lock_time(res, 15 * KMH) == 0.0
    assert m["distance_ratio"] < 1.07


def test_one_layout_for_the_family_feed_forward_is_the_loops_off() -> None:
    """The parameter vector is the plan header extended by the loops; flatness-ff sets only the plan."""
    from flatbrake.control.flatness_law import FLATNESS_PARAMS, LOOP_SLOTS, PLAN_SLOTS
    from flatbrake.control.friction_estimator import ESTIMATOR_SLOTS

    assert FLATNESS_PARAMS.slots == PLAN_SLOTS + LOOP_SLOTS + ESTIMATOR_SLOTS
    ff = make_controller("flatness-ff", {}, ENV)
    values = FLATNESS_PARAMS.unpack(ff.compiled().params)
    assert all(values[s.name] == s.default for s in LOOP_SLOTS + ESTIMATOR_SLOTS)  # ROAD 0: no estimate
    assert values["PLANNED_SPEED"] == 1.0 and values["TORQUE_MAX"] == ENV.torque_max
    fb = FLATNESS_PARAMS.unpack(make_controller("flatness", {}, ENV).compiled().params)
    assert fb["PLANNED_SPEED"] == 0.0 and fb["OUTER_KIND"] == 0.0 and fb["RE_EST"] == 1.0
    # the three controllers share one compiled law and one kernel code
    names = ("flatness", "flatness-ff-inner", "flatness-ff")
    kinds = {make_controller(n, {}, ENV).compiled().kind for n in names}
    assert kinds == {FlatnessController.kind}
    assert "PLANNED_SPEED" in FLATNESS_PARAMS.describe(ff.compiled().params)
