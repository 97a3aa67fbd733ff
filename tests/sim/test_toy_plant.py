"""A plant added from outside the package: a point mass braked by constant friction.

The whole plant is this file plus one :func:`register_plant` call; it runs through
:func:`flatbrake.sim.simulator.simulate` with a compiled controller and stops as the closed
form says: constant deceleration :math:`\\mu g`, so from :math:`v_0` down to the simulator's
standstill speed :math:`v_s` it travels :math:`(v_0^2 - v_s^2)/(2\\mu g)` in
:math:`(v_0 - v_s)/(\\mu g)`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pytest
from numba.extending import register_jitable

from flatbrake.constants import G
from flatbrake.control.registry import make_controller
from flatbrake.errors import ScenarioError
from flatbrake.io import scenario as S
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, param
from flatbrake.sim import _kernels as K
from flatbrake.sim.simulator import controller_env, simulate
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.vehicle.params import ActuatorParams, RequestParams, SensorParams, SimParams
from flatbrake.vehicle.plant import Plant
from flatbrake.vehicle.registry import PLANTS, is_builtin_plant, make_plant, register_plant
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import TyreSpec


@dataclass(frozen=True)
class PointMassParams(Params):
    """A sliding point mass with a wheel that only rolls along."""

    mass: float = param(1000.0, unit="kg", lo=0.0, lo_open=True)
    mu: float = param(0.7, unit="-", lo=0.0, lo_open=True, doc="constant friction coefficient")
    radius: float = param(0.3, unit="m", lo=0.0, lo_open=True)

    @property
    def normal_load(self) -> float:
        return self.mass * G


PM_STATE = Layout("point-mass state", [Slot("X", "m"), Slot("VX", "m/s"), Slot("OMEGA", "rad/s"),
                                       Slot("THETA", "rad"), Slot("Z", "m", 0.0, "unused tyre state")],
                  enum="PMState")
PMState = PM_STATE.index
PM_PARAM = Layout("point-mass parameters", [Slot("MASS", "kg"), Slot("MU", "-"), Slot("RADIUS", "m"),
                                            Slot("FN", "N")], enum="PMParam")
PMParam = PM_PARAM.index


@register_jitable
def point_mass_rhs(pp: Any, x: Any, mb: Any, locked: Any, table: Any, surf: Any, dx: Any, fb: Any, fn: Any,
                   tq: Any) -> None:
    force = pp[PMParam.MU] * pp[PMParam.FN] if x[PMState.VX] > 0.0 else 0.0
    dvx = -force / pp[PMParam.MASS]
    dx[PMState.X] = x[PMState.VX]
    dx[PMState.VX] = dvx
    dx[PMState.OMEGA] = 0.0 if locked[0] != 0.0 else dvx / pp[PMParam.RADIUS]
    dx[PMState.THETA] = x[PMState.OMEGA]
    dx[PMState.Z] = 0.0
    fb[0] = force
    fn[0] = pp[PMParam.FN]
    tq[0] = 0.0


@register_jitable
def point_mass_rate(pp: Any, x: Any, locked: Any, table: Any, surf: Any, enough: float) -> float:
    return 0.0


class PointMass(Plant):
    name: ClassVar[str] = "point-mass"
    Params = PointMassParams
    STATE = PM_STATE
    PARAM = PM_PARAM
    velocity_states = ("VX", "OMEGA")
    rhs_kernel = staticmethod(point_mass_rhs)
    rate_kernel = staticmethod(point_mass_rate)

    def pack(self) -> np.ndarray:
        p = self.params
        return PM_PARAM.pack(MASS=p.mass, MU=p.mu, RADIUS=p.radius, FN=p.normal_load)


register_plant(PointMass)


@pytest.mark.parametrize("controller", ["full", "constant"])
def test_point_mass_stops_as_the_closed_form(controller: str) -> None:
    params = PointMassParams(mass=1200.0, mu=0.6)
    plant = make_plant("point-mass", params, TyreSpec())
    sim, actuator = SimParams(), ActuatorParams()
    ctrl = make_controller(controller, {}, controller_env(plant, sim, actuator))
    v0 = 25.0
    res = simulate(plant, ctrl, v0=v0, request=RequestParams(), sim=sim, actuator=actuator,
                   sensors=SensorParams(), road=Road.uniform(LUGRE_SET_B))
    assert res.meta["compiled"] and res.meta["plant"] == "point-mass"
    assert res.meta["stop_reason"] == "standstill"
    a = params.mu * G
    vs = sim.v_stop
    assert res.vehicle["x"][-1] == pytest.approx((v0**2 - vs**2) / (2.0 * a), rel=1e-9)
    assert res.meta["stop_time"] == pytest.approx((v0 - vs) / a, rel=1e-9)
    assert np.allclose(res.wheels["brake_force"][:-1], params.mu * params.normal_load, rtol=1e-12)
    assert np.allclose(res.vehicle["decel"][:-1], a, rtol=1e-12)


def _plant_codes(dispatcher: Any) -> set[int]:
    """Kernel codes of the plants a kernel entry point was compiled for (``Model.ptag``'s length)."""
    return {len(sig[0].types[-1].types) for sig in dispatcher.signatures}


def test_a_registered_plant_runs_in_memory_only() -> None:
    assert PLANTS["point-mass"] is PointMass and not is_builtin_plant(PointMass.kind)
    plant = make_plant("point-mass", PointMassParams(), TyreSpec())
    sim, actuator = SimParams(), ActuatorParams()
    ctrl = make_controller("full", {}, controller_env(plant, sim, actuator))
    simulate(plant, ctrl, v0=10.0, request=RequestParams(), sim=sim, actuator=actuator,
             sensors=SensorParams(), road=Road.uniform(LUGRE_SET_B))
    assert PointMass.kind in _plant_codes(K.entry_points(False).run_compiled)
    assert PointMass.kind not in _plant_codes(K.entry_points(True).run_compiled)


def test_the_scenario_schema_reads_the_registry() -> None:
    data = S.scenario_to_dict(S.load_scenario("emergency-dry"))
    data["plant"]["model"] = "point-mass"
    # the [plant] table was built before the point mass was registered: it lacks its keys
    with pytest.raises(ScenarioError, match=r"plant\.model = 'point-mass': the \[plant\] table has no mu"):
        S.scenario_from_dict(data)
    section = S._plant_section()  # built now, it has them (mass, radius shared with the quarter car)
    names = {f.name for f in dataclasses.fields(section)}
    assert {"model", "mass", "radius", "mu", "rigid_ring"} <= names
    plant = section(model="point-mass", mass=900.0, mu=0.4)
    params, groups = plant.plant_params()
    assert params == PointMassParams(mass=900.0, mu=0.4, radius=plant.radius) and groups == {}
