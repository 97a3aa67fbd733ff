"""Adding a controller: one class and one ``register_controller`` call, then it runs in a simulation."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from numba.extending import register_jitable

from flatbrake.control.base import ArrayController, MeasIndex
from flatbrake.control.registry import (
    COMPILED_STEPS,
    CONTROLLERS,
    get_controller,
    is_builtin_kind,
    make_controller,
    register_controller,
)
from flatbrake.errors import ParameterError
from flatbrake.experiments.run import build_run
from flatbrake.io.scenario import apply_overrides, load_scenario
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, param
from flatbrake.sim.simulator import controller_env, simulate

# -- the new controller: a file of its own in real use -----------------------------------------

PEDAL_PARAMS = Layout("pedal parameters", [
    Slot("GAIN", "N m s^2/m", 100.0, "brake torque per unit of requested deceleration"),
    Slot("TORQUE_MAX", "N m", 2500.0, "actuator torque limit"),
], enum="PedalParam")
PedalParam = PEDAL_PARAMS.index


@dataclass(frozen=True)
class PedalParams(Params):
    """Parameters of the test controller ``pedal-map``."""

    label = "controller"

    gain: float = param(100.0, unit="N m s^2/m", lo=0.0, doc="torque per requested deceleration")


@register_jitable
def pedal_step(state: Any, params: Any, meas: Any, request: float, dt: float, torque_out: Any,
               outputs_out: Any) -> None:
    """Torque = gain * request (capped), on every wheel; counts its samples in the state."""
    m = min(params[PedalParam.GAIN] * max(request, 0.0), params[PedalParam.TORQUE_MAX])
    for w in range(torque_out.shape[0]):
        torque_out[w] = m
    state[0] += 1.0
    outputs_out[0] = 1.0 if m > 0.0 else 0.0
    outputs_out[1] = meas[MeasIndex.VX]


class PedalController(ArrayController):
    """``pedal-map``: the open-loop pedal map, registered at run time."""

    name = "pedal-map"
    Params = PedalParams
    kind = 97
    step_fn = staticmethod(pedal_step)
    output_names = ("mode", "vx_seen")

    def pack_params(self) -> np.ndarray:
        p: PedalParams = self.params  # type: ignore[assignment]
        return PEDAL_PARAMS.pack(GAIN=p.gain, TORQUE_MAX=self.env.torque_max)

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)


# -----------------------------------------------------------------------------------------------


@pytest.fixture()
def registered() -> Iterator[type[PedalController]]:
    register_controller(PedalController)
    try:
        yield PedalController
    finally:  # leave the registry as the other tests expect it
        CONTROLLERS.pop(PedalController.name, None)
        COMPILED_STEPS.pop(PedalController.kind, None)


def _setup(sc: Any) -> tuple[Any, Any]:
    setup = build_run(sc)
    return setup, controller_env(setup.plant, sc.sim, sc.actuator)


def test_a_controller_registered_at_run_time_runs_in_a_simulation(registered: type) -> None:
    assert get_controller("pedal-map") is registered and not is_builtin_kind(registered.kind)
    assert COMPILED_STEPS[registered.kind] is pedal_step
    sc = apply_overrides(load_scenario("emergency-dry"), ["sim.t_max=0.3"])
    setup, env = _setup(sc)
    ctrl = make_controller("pedal-map", {"gain": 120.0}, env)
    res = simulate(setup.plant, ctrl, v0=sc.v0, request=sc.request, sim=sc.sim, actuator=sc.actuator,
                   sensors=sc.sensors, road=setup.road, compiled=False)
    req = np.asarray(res.vehicle["decel_request"])
    np.testing.assert_allclose(np.asarray(res.wheels["torque_request"]).ravel(),
                               np.minimum(120.0 * req, env.torque_max))
    assert res.vehicle["vx_seen"][-1] < sc.v0


def test_a_controller_registered_at_run_time_runs_compiled(registered: type) -> None:
    sc = apply_overrides(load_scenario("emergency-dry"), ["sim.t_max=0.3"])
    setup, env = _setup(sc)
    ctrl = make_controller("pedal-map", {"gain": 120.0}, env)
    kw = dict(v0=sc.v0, request=sc.request, sim=sc.sim, actuator=sc.actuator, sensors=sc.sensors,
              road=setup.road)
    a = simulate(setup.plant, ctrl, compiled=True, **kw)
    b = simulate(setup.plant, ctrl, compiled=False, **kw)
    np.testing.assert_array_equal(a.wheels["torque_request"], b.wheels["torque_request"])


def test_register_controller_rejects_taken_names_and_kinds(registered: type) -> None:
    with pytest.raises(ParameterError, match="already registered"):
        register_controller(registered)

    class Clash(PedalController):
        name = "pedal-clash"
        kind = 11  # the flatness family's

    with pytest.raises(ParameterError, match="kind = 11 is taken"):
        register_controller(Clash)
    with pytest.raises(ParameterError, match="not a Controller subclass"):
        register_controller(int)  # type: ignore[arg-type]
    assert "pedal-clash" not in CONTROLLERS
