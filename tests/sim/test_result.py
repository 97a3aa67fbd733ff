"""SimulationResult: columns, N-wheel suffixes, slip guard."""

from __future__ import annotations

import numpy as np
import pytest

from flatbrake.control.registry import make_controller
from flatbrake.sim.result import FIRST_COLUMNS, SimulationResult, practical_slip
from flatbrake.sim.simulator import controller_env, make_plant, simulate
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.vehicle.params import ActuatorParams, QuarterCarParams, RequestParams, SensorParams, SimParams
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import TyreSpec


def one_wheel() -> SimulationResult:
    plant = make_plant("quarter-car", QuarterCarParams(), TyreSpec())
    sim, act = SimParams(), ActuatorParams()
    ctrl = make_controller("full", {}, controller_env(plant, sim, act))
    return simulate(plant, ctrl, v0=10.0, request=RequestParams(), sim=sim, actuator=act,
                    sensors=SensorParams(), road=Road.uniform(LUGRE_SET_B))


def test_frame_starts_with_the_documented_columns():
    res = one_wheel()
    frame = res.to_frame()
    assert frame.index.name == "t" and np.array_equal(frame.index.to_numpy(), res.t)
    assert tuple(frame.reset_index().columns[: len(FIRST_COLUMNS)]) == FIRST_COLUMNS
    assert tuple(frame.columns[: len(FIRST_COLUMNS) - 1]) == FIRST_COLUMNS[1:]
    assert len(frame) == len(res)
    assert {"ax_meas", "torque_request", "brake_force", "fn", "locked", "state_theta"} <= set(frame.columns)
    assert frame["wheel_speed"].to_numpy() == pytest.approx(0.31 * frame["omega"].to_numpy())
    assert res.n_wheels == 1 and res.stopped


def test_result_mappings_are_read_only():
    res = one_wheel()
    with pytest.raises(TypeError):
        res.vehicle["vx"] = np.zeros(3)  # type: ignore[index]


def test_two_wheel_frame_suffixes_wheel_columns():
    n = 4
    w = {k: np.arange(2 * n, dtype=float).reshape(n, 2) for k in
         ("omega", "wheel_speed", "slip", "brake_torque", "z", "mu_road")}
    v = {k: np.zeros(n) for k in ("x", "vx", "decel", "decel_request", "mode")}
    res = SimulationResult(t=np.arange(n, dtype=float), vehicle=v, wheels=w,
                           meta={"n_wheels": 2, "wheel_names": ("front", "rear"), "stop_reason": "t_max"})
    cols = list(res.to_frame().reset_index().columns)
    assert cols[:5] == ["t", "x", "vx", "omega_front", "omega_rear"]
    assert "slip_rear" in cols and "mode" in cols and not res.stopped
    assert res.to_frame()["omega_rear"].tolist() == [1.0, 3.0, 5.0, 7.0]


def test_frame_units_in_attrs():
    frame = one_wheel().to_frame()
    units = frame.attrs["units"]
    assert units["t"] == "s" and units["x"] == "m" and units["vx"] == "m/s" and units["omega"] == "rad/s"
    assert units["brake_torque"] == "N m" and units["decel"] == "m/s^2" and units["slip"] == "-"
    assert set(units) - {"t"} <= set(frame.columns)
    assert {c for c in frame.columns if not c.startswith("state_")} <= set(units)
    two = SimulationResult(t=np.arange(3.0), vehicle={"x": np.zeros(3)},
                           wheels={"omega": np.zeros((3, 2))},
                           meta={"n_wheels": 2, "wheel_names": ("front", "rear"), "stop_reason": "t_max"})
    expected = {"t": "s", "x": "m", "omega_front": "rad/s", "omega_rear": "rad/s"}
    assert two.to_frame().attrs["units"] == expected


def test_practical_slip_is_finite_and_zero_at_standstill():
    vx = np.array([20.0, 1.0, 0.005, 0.0])
    ws = np.array([18.0, 0.0, 0.0, 0.0])
    s = practical_slip(vx, ws)
    assert s == pytest.approx([0.1, 1.0, 0.5, 0.0])
