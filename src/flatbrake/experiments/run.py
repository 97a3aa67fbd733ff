"""Run a scenario: build plant, road, actuator, sensors and controller, then simulate.

This is the glue between the scenario schema (:mod:`flatbrake.io.scenario`), the
controller registry and :func:`flatbrake.sim.simulator.simulate`; the command line's
``simulate`` and the suite runners call :func:`run_scenario`.

The schema keeps the controller's parameters as a raw table; :func:`resolve_controller`
checks the name and the parameters against the registry and fills in the defaults. It runs
when a run is built, when a scenario is loaded here (:func:`load_scenario`) and when a
controller is swapped in (:func:`with_controller`), so that a misspelt key is reported on
load and ``flatbrake scenarios show`` prints every controller parameter
(:func:`scenario_toml`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flatbrake.control.model import PRIOR_SURFACE, ControllerModelParams
from flatbrake.errors import ParameterError, ScenarioError
from flatbrake.io import scenario as schema
from flatbrake.io.overrides import blame_overrides
from flatbrake.io.scenario import (
    ControllerSection,
    Scenario,
    apply_overrides,
    scenario_from_dict,
    scenario_to_dict,
    scenario_to_toml,
)

__all__ = ["RunSetup", "build_run", "load_scenario", "nominal_controller_model", "resolve_controller",
           "run_scenario", "scenario_sha256", "scenario_toml", "with_controller"]


@dataclass(frozen=True)
class RunSetup:
    """Everything :func:`simulate` needs, built from one scenario."""

    scenario: Scenario
    plant: Any
    controller: Any
    road: Any


def resolve_controller(scenario: Scenario) -> Scenario:
    """``scenario`` with its controller checked against the registry and every parameter filled in.

    Raises
    ------
    ScenarioError
        An unknown controller name (the registered ones listed), or a parameter the
        controller does not accept (its key path named, e.g. ``controller.params.filter``).
    """
    from flatbrake.control.registry import CONTROLLERS

    section = scenario.controller
    cls = CONTROLLERS.get(section.name)
    if cls is None:
        raise ScenarioError(f"controller.name = {section.name!r} is not one of: {', '.join(CONTROLLERS)}")
    resolved = _resolved_section(cls, section)
    return scenario if resolved == section else scenario.replace(controller=resolved)


#: Sections resolved lately, by controller class and ``repr`` (which tells 1 from 1.0 and 0.0
#: from -0.0, unlike ``==``): a run resolves its scenario's controller three times.
_RESOLVED: dict[tuple[Any, str], ControllerSection] = {}
_RESOLVED_MAX = 64


def _resolved_section(cls: Any, section: ControllerSection) -> ControllerSection:
    key = (cls, repr(section))
    hit = _RESOLVED.get(key)
    if hit is not None:
        return hit
    try:
        params = cls.Params.from_dict(section.mapping(), where="controller.params")
    except ParameterError as exc:
        raise ScenarioError(str(exc)) from None
    resolved = ControllerSection.from_dict({"name": section.name, "params": params.to_dict()})
    if len(_RESOLVED) >= _RESOLVED_MAX:
        _RESOLVED.pop(next(iter(_RESOLVED)))
    _RESOLVED[key] = resolved
    return resolved


def load_scenario(name_or_path: str | Path, *, overrides: Iterable[str] = (),
                  controller: str | None = None) -> Scenario:
    """Load a scenario (:func:`flatbrake.io.scenario.load_scenario`) and resolve its controller.

    The built-in scenario or scenario file as the schema reads it, then
    :func:`resolve_controller`: the form the command line and :func:`flatbrake.load_scenario`
    give. ``controller`` (a registry name) replaces the file's controller, with its default
    parameters, before the overrides: ``controller.params.*`` overrides are checked against it.

    Raises
    ------
    ScenarioError
        Everything the schema reports, and an unknown controller or controller parameter
        (prefixed by the file).
    """
    if controller is not None:
        _check_controller_name(controller)
    overrides = list(overrides)
    sc = schema.load_scenario(name_or_path, overrides=overrides, controller=controller)
    try:
        return resolve_controller(sc)
    except ScenarioError as exc:
        if overrides and _resolves(name_or_path, controller):
            raise ScenarioError(blame_overrides(overrides, str(exc))) from None
        raise ScenarioError(f"{name_or_path}: {exc}") from None


def _resolves(name_or_path: str | Path, controller: str | None) -> bool:
    """Whether the scenario's controller resolves without overrides (an error with them is theirs)."""
    try:
        resolve_controller(schema.load_scenario(name_or_path, controller=controller))
    except ScenarioError:
        return False
    return True


def _check_controller_name(name: str) -> None:
    from flatbrake.control.registry import CONTROLLERS

    if name not in CONTROLLERS:
        raise ScenarioError(f"--controller {name!r} is not one of: {', '.join(CONTROLLERS)}")


def scenario_toml(scenario: Scenario) -> str:
    """The scenario as commented TOML, every controller parameter written out.

    :func:`flatbrake.io.scenario.scenario_to_toml` of the resolved scenario, the controller's
    keys commented with their unit, range and meaning from its parameter class.
    """
    from flatbrake.control.registry import CONTROLLERS

    sc = resolve_controller(scenario)
    return scenario_to_toml(sc, controller_params=CONTROLLERS[sc.controller.name].Params)


def scenario_sha256(toml_text: str) -> str:
    """SHA-256 (hex) of a scenario's resolved TOML (:func:`scenario_toml`), the bytes of ``scenario.toml``.

    The one scenario hash: of a run's ``summary.json``, a comparison's ``meta.json`` and a
    study's rows.
    """
    import hashlib

    return hashlib.sha256(toml_text.encode("utf-8")).hexdigest()


def with_controller(scenario: Scenario, name: str, params: dict[str, Any] | None = None) -> Scenario:
    """Copy of ``scenario`` with another controller, resolved (its parameters reset unless given)."""
    if name == scenario.controller.name and params is None:
        return scenario
    data = scenario_to_dict(scenario)
    data["controller"] = {"name": name, "params": dict(params or {})}
    return resolve_controller(scenario_from_dict(data))


def build_run(scenario: Scenario, *, controller: Any = None) -> RunSetup:
    """Build plant, road and controller of ``scenario``.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    controller : Controller, optional
        A ready controller object to use instead of ``scenario.controller``.

    Raises
    ------
    ScenarioError
        If the controller name or parameters are not accepted (key named).
    """
    from flatbrake.control.registry import get_controller
    from flatbrake.sim.simulator import controller_env, make_plant
    from flatbrake.vehicle.road import Road
    from flatbrake.vehicle.tyre_spec import TyreSpec

    try:
        tyre = TyreSpec(kind=scenario.tyre.kind)
        params, groups = scenario.plant.plant_params()
        plant = make_plant(scenario.plant.model, params, tyre, **groups)
        road = Road(scenario.road, scenario.surface_map())
    except ParameterError as exc:
        raise ScenarioError(f"scenario {scenario.name}: {exc}") from None
    if controller is None:
        scenario = resolve_controller(scenario)
        env = controller_env(plant, scenario.sim, scenario.actuator, scenario.sensors)
        try:
            # the parameters first, the controller once: packing a flatness law (its shaping filter,
            # wheel filter and model) is most of the Python cost of a run (docs/execute.md, "Costs")
            cls = get_controller(scenario.controller.name)
            params = cls.Params.from_dict(dict(scenario.controller.mapping()), where="controller")
            model = getattr(params, "model", None)
            if isinstance(model, ControllerModelParams) and (model.source == "scenario" or model.surface):
                estimates = getattr(params, "estimator", None) is not None
                params = params.replace(model=nominal_controller_model(scenario, model, estimates=estimates))
            controller = cls(params, env)
            with_plant = getattr(controller, "with_plant", None)
            if callable(with_plant):  # a controller that takes more of the nominal car (the half car's)
                controller = with_plant(plant)
        except ParameterError as exc:
            raise ScenarioError(f"controller: {exc}") from None
    return RunSetup(scenario=scenario, plant=plant, controller=controller, road=road)


def nominal_controller_model(scenario: Scenario, model: ControllerModelParams, *,
                             estimates: bool = False) -> ControllerModelParams:
    """The controller model with the scenario's nominal plant knowledge (``model.source = "scenario"``).

    m, J, re and ``Fn`` are the plant's (``plant.normal_load``), the tyre is the LuGre
    parameter set of the first road segment's surface, or of the built-in surface
    ``model.surface`` when that is given (then also with ``source = "explicit"``, which keeps
    the explicit m, J, re, Fn). A controller that ``estimates`` the road
    (``model.road = "estimate"``, ``docs/friction-estimation.md``) is not told the road: its
    tyre is the prior, ``model.surface`` or the built-in dry surface. The relative error
    factors of ``model`` stay and apply on top (:meth:`ControllerModelParams.effective`).

    Raises
    ------
    ScenarioError
        If that surface has no LuGre parameters (a scenario built in code whose surface is
        neither defined nor built in): use ``model.source = "explicit"``.
    """
    from flatbrake.io.scenario import builtin_surface
    from flatbrake.tyre.lugre import LuGreParams
    from flatbrake.tyre.surfaces import surface_params

    surface = model.surface
    if not surface and estimates and model.road == "estimate":
        surface = PRIOR_SURFACE
    if surface:
        tyre_of_surface = surface_params(surface)
        if model.source == "explicit":
            return model.replace(tyre=tyre_of_surface)
        return model.with_plant(scenario.plant.quarter_car(), tyre_of_surface)
    name = scenario.road.segments[0].surface
    # the surface's LuGre set, also for tyre.kind = "table" (its [tyre.surfaces.lugre])
    spec = next((s for s in scenario.tyre.surfaces if s.name == name), None)
    tyre = spec.lugre if spec is not None else builtin_surface(name)
    if not isinstance(tyre, LuGreParams):
        raise ScenarioError(
            f"controller.params.model.source = 'scenario': road surface {name!r} has no LuGre parameters "
            "to take the controller's tyre model from; set controller.params.model.source = 'explicit'"
        )
    return model.with_plant(scenario.plant.quarter_car(), tyre)


def run_scenario(
    scenario: Scenario | str | Path,
    *,
    controller: Any = None,
    overrides: Iterable[str] | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> Any:
    """Simulate one scenario.

    Parameters
    ----------
    scenario : Scenario, str or Path
        A scenario, a built-in scenario name or a scenario file.
    controller : str or Controller, optional
        A controller registry name (replaces the scenario's controller, with that
        controller's default parameters) or a ready controller object.
    overrides : iterable of str, optional
        ``KEY=VALUE`` overrides (dotted keys) applied before validation.
    progress : callable, optional
        ``progress(t_done, t_total)`` (s of simulated time), passed to the simulator.

    Returns
    -------
    SimulationResult
        With ``meta['scenario']`` the scenario name and ``meta['controller']`` the controller.
    """
    from flatbrake.sim.simulator import simulate

    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if isinstance(controller, str):
        sc = with_controller(sc, controller)
        controller = None
    sc = apply_overrides(sc, overrides or ())
    setup = build_run(sc, controller=controller)
    return simulate(
        setup.plant, setup.controller, v0=sc.v0, request=sc.request, sim=sc.sim, actuator=sc.actuator,
        sensors=sc.sensors, road=setup.road, progress=progress,
        meta={"scenario": sc.name, "scenario_description": sc.description},
    )
