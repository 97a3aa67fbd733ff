"""The recipes of ``docs/architecture.md`` run as written and do what the page says.

The code blocks under "Recipe: adding a plant" and "Recipe: adding a controller" (and the
``Layout`` example of §4) are taken from the page itself, written to a module file,
imported and run; the figures the page quotes for them are read from the page and
checked against the run. A recipe that no longer matches the code fails here.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
import pytest

from flatbrake.constants import KMH, G
from flatbrake.control.registry import COMPILED_STEPS, CONTROLLERS, make_controller
from flatbrake.experiments.run import build_run, run_scenario
from flatbrake.io.scenario import apply_overrides, load_scenario
from flatbrake.sim.simulator import controller_env, simulate
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.vehicle.params import ActuatorParams, RequestParams, SensorParams, SimParams
from flatbrake.vehicle.registry import PLANTS, is_builtin_plant, make_plant
from flatbrake.vehicle.road import Road
from flatbrake.vehicle.tyre_spec import TyreSpec

DOCS = Path(__file__).resolve().parents[1] / "docs"
ARCHITECTURE = (DOCS / "architecture.md").read_text(encoding="utf-8")


def section(text: str, heading: str) -> str:
    """The text of the ``## `` section whose heading starts with ``heading``."""
    found = re.search(rf"^## {re.escape(heading)}.*?$(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert found is not None, f"no section {heading!r}"
    return found.group(1)


def python_blocks(text: str) -> list[str]:
    """The fenced ```python blocks of ``text``, in order."""
    return re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)


def number(pattern: str, text: str) -> list[float]:
    """The numbers a regular expression with groups finds in ``text`` (the page's claim)."""
    found = re.search(pattern, " ".join(text.split()))
    assert found is not None, f"the page no longer says {pattern!r}"
    return [float(g) for g in found.groups()]


def import_block(code: str, name: str, where: Path) -> ModuleType:
    """``code`` as the module ``name`` (a file of its own, as the recipe says)."""
    path = where / f"{name}.py"
    path.write_text(code, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # the layouts' enums pickle by module name
    spec.loader.exec_module(module)
    return module


# -- §4: packed vectors ---------------------------------------------------------------------------


def test_layout_example_runs_as_written(capsys: pytest.CaptureFixture[str]) -> None:
    (block,) = python_blocks(section(ARCHITECTURE, "4. Packed vectors"))
    ns: dict[str, Any] = {"__name__": "docs_layout_example"}
    exec(compile(block, "architecture.md §4", "exec"), ns)
    wheel, layout = ns["Wheel"], ns["WHEEL"]
    assert (int(wheel.RADIUS), int(wheel.INERTIA)) == (0, 1)
    np.testing.assert_array_equal(ns["p"], [0.31, 1.2])
    assert layout.unpack(ns["p"]) == {"RADIUS": 0.31, "INERTIA": 1.2}
    assert "rolling radius" in capsys.readouterr().out


# -- §5: adding a plant ---------------------------------------------------------------------------

PLANT_RECIPE = section(ARCHITECTURE, "5. Recipe: adding a plant")


@pytest.fixture(scope="module")
def sliding_mass(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ModuleType]:
    plant_file, registration = python_blocks(PLANT_RECIPE)
    module = import_block(plant_file, "sliding_mass", tmp_path_factory.mktemp("recipe_plant"))
    exec(compile(registration, "architecture.md §5", "exec"), vars(module))
    try:
        yield module
    finally:
        # the name goes, the kernel code stays taken: a compiled kernel keyed on it stays valid
        PLANTS.pop("sliding-mass", None)
        sys.modules.pop("sliding_mass", None)


def test_plant_recipe_registers_the_plant(sliding_mass: ModuleType) -> None:
    cls = sliding_mass.SlidingMass
    assert PLANTS["sliding-mass"] is cls and cls.kind >= 1 and not is_builtin_plant(cls.kind)
    plant = make_plant("sliding-mass", sliding_mass.SlidingMassParams(), TyreSpec())
    assert isinstance(plant, cls) and plant.state_names == ("x", "vx", "omega", "theta", "z")


def test_plant_recipe_stops_as_the_page_says(sliding_mass: ModuleType) -> None:
    params = sliding_mass.SlidingMassParams()
    plant = make_plant("sliding-mass", params, TyreSpec())
    sim, actuator = SimParams(), ActuatorParams()
    ctrl = make_controller("full", {}, controller_env(plant, sim, actuator))
    v0 = 100.0 * KMH
    res = simulate(plant, ctrl, v0=v0, request=RequestParams(), sim=sim, actuator=actuator,
                   sensors=SensorParams(), road=Road.uniform(LUGRE_SET_B))
    assert res.meta["compiled"] and res.meta["plant"] == "sliding-mass" and res.stopped
    measured, closed_form = number(r"stop after ([\d.]+) m against `v0\^2/\(2 mu G\)` = ([\d.]+) m",
                                   PLANT_RECIPE)
    decel = params.mu * G
    assert v0**2 / (2.0 * decel) == pytest.approx(closed_form, abs=5e-6)
    # the distance below the standstill speed v_stop is not travelled
    assert res.vehicle["x"][-1] == pytest.approx((v0**2 - sim.v_stop**2) / (2.0 * decel), rel=1e-9)
    assert res.vehicle["x"][-1] == pytest.approx(measured, abs=5e-6)


# -- §6: adding a controller ----------------------------------------------------------------------

CONTROLLER_RECIPE = section(ARCHITECTURE, "6. Recipe: adding a controller")


@pytest.fixture(scope="class")
def pedal_map(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ModuleType]:
    (controller_file,) = python_blocks(CONTROLLER_RECIPE)
    module = import_block(controller_file, "pedal_map", tmp_path_factory.mktemp("recipe_controller"))
    registration = re.search(r"`(register_controller\(\w+\))`", CONTROLLER_RECIPE)
    assert registration is not None, "the recipe no longer names its registry call"
    exec(f"from flatbrake.control.registry import register_controller\n{registration.group(1)}",
         vars(module))
    cls = module.PedalMapController
    try:
        yield module
    finally:  # leave the registry as the other tests expect it
        CONTROLLERS.pop(cls.name, None)
        COMPILED_STEPS.pop(cls.kind, None)
        sys.modules.pop("pedal_map", None)


class TestControllerRecipe:
    """Registered for these tests only (the name ``pedal-map`` is the simulator page's too)."""

    def test_python_and_compiled_paths_agree(self, pedal_map: ModuleType) -> None:
        assert CONTROLLERS["pedal-map"] is pedal_map.PedalMapController
        short = ["controller.name=pedal-map", "sim.t_max=0.3"]
        by_name = run_scenario("comfort-dry", overrides=short)
        assert by_name.meta["compiled"] and by_name.meta["controller"] == "pedal-map"
        sc = apply_overrides(load_scenario("comfort-dry"), short)
        setup = build_run(sc)
        kw = dict(v0=sc.v0, request=sc.request, sim=sc.sim, actuator=sc.actuator, sensors=sc.sensors,
                  road=setup.road)
        a = simulate(setup.plant, setup.controller, compiled=True, **kw)
        b = simulate(setup.plant, setup.controller, compiled=False, **kw)
        assert a.meta["compiled"] and not b.meta["compiled"]
        np.testing.assert_array_equal(a.wheels["torque_request"], b.wheels["torque_request"])
        np.testing.assert_array_equal(a.wheels["torque_request"], by_name.wheels["torque_request"])

    def test_stops_as_the_page_says(self, pedal_map: ModuleType) -> None:
        distance, torque, gain, distance_gain = number(
            r"stop in ([\d.]+) m, torque at most ([\d.]+) N m .*?compiled path; "
            r"with `--set controller.params.gain=(\d+)` ([\d.]+) m", CONTROLLER_RECIPE)
        res = run_scenario("comfort-dry", controller="pedal-map")
        assert res.meta["compiled"] and res.stopped
        assert res.vehicle["x"][-1] == pytest.approx(distance, abs=5e-3)
        assert np.max(res.wheels["torque_request"]) == pytest.approx(torque, abs=0.05)
        assert np.max(res.wheels["torque_request"]) == pytest.approx(124.0 * 0.3 * G, rel=1e-9)
        other = run_scenario("comfort-dry", overrides=["controller.name=pedal-map",
                                                       f"controller.params.gain={gain:g}"])
        assert other.vehicle["x"][-1] == pytest.approx(distance_gain, abs=5e-3)


# -- docs/simulator.md: the building blocks and the Python-path controller ---------------------------

SIMULATOR = (DOCS / "simulator.md").read_text(encoding="utf-8")


def test_simulator_page_imports_exist() -> None:
    block = python_blocks(section(SIMULATOR, "Building blocks"))[0]
    exec(compile(block, "simulator.md", "exec"), {})


def test_simulator_page_python_controller_stops_as_the_page_says(tmp_path: Path) -> None:
    blocks = [b for b in python_blocks(SIMULATOR) if "@register_controller" in b]
    assert len(blocks) == 1, "simulator.md has no Python-path controller example"
    cls = import_block(blocks[0], "python_pedal_map", tmp_path).PedalMap
    try:
        distance, torque = number(r'`run_scenario\("comfort-dry", controller="pedal-map"\)`.*?'
                                  r"stops the car in ([\d.]+) m with at most ([\d.]+) N m", SIMULATOR)
        res = run_scenario("comfort-dry", controller="pedal-map")
        assert not res.meta["compiled"] and res.stopped
        assert res.vehicle["x"][-1] == pytest.approx(distance, abs=5e-3)
        assert np.max(res.wheels["torque_request"]) == pytest.approx(torque, abs=0.05)
    finally:
        CONTROLLERS.pop(cls.name, None)
        sys.modules.pop("python_pedal_map", None)
