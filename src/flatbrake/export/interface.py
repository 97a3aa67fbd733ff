"""What a controller FMU exposes: inputs, outputs, parameters, units and its configuration.

A compiled controller (:class:`~flatbrake.control.base.ArrayController`) is described for
export by a plain, JSON-able *configuration* (:func:`controller_config`): its registry
name, the module that registers it, its resolved parameter table, what it knows of the car
(:class:`~flatbrake.control.base.ControllerEnv`) and the names of its outputs. The FMU's
variables follow from the configuration alone (:func:`fmu_variables`), in a fixed order,
so that the model description written when the FMU is built and the variables the FMU
registers when it is instantiated are the same list (their value references are the
positions in it). Layout of the list (``docs/fmu.md``, "Variables"):

* inputs: ``vx`` (m/s), ``ax`` (m/s2), ``omega_<wheel>`` (rad/s) per wheel -- the
  measurement vector :data:`~flatbrake.control.base.MEASUREMENT` without the time, which is
  the FMU's own -- and ``request``, the pedal's requested deceleration (m/s2);
* outputs: ``brake_torque_<wheel>`` (N.m) per wheel, then the controller's outputs
  (``mode`` first, as :attr:`~flatbrake.control.base.Controller.output_names`);
* parameters: every field of the controller's parameter table by its dotted key
  (``inner.gain``, ``model.tyre.sigma0``: the keys of ``[controller.params]``), then the
  controller's knowledge of the car, ``env.torque_max``, ``env.rate_max`` and
  ``env.radius_<wheel>``.

Units are written in the FMI/Modelica unit syntax (:func:`fmi_unit`: ``N m`` -> ``N.m``,
``m/s^2`` -> ``m/s2``) with their SI base-unit exponents (:func:`base_unit`).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from flatbrake._version import __version__
from flatbrake.control.base import ArrayController, Controller, ControllerEnv
from flatbrake.errors import ParameterError
from flatbrake.params import Params

__all__ = ["CONFIG_FILE", "FORMAT", "FmuVariable", "base_unit", "check_config", "controller_class",
           "controller_config", "env_from_config", "fmi_unit", "fmu_variables", "nest_values", "output_units",
           "param_fields"]

#: Version of the configuration's layout (a newer flatbrake refuses an unknown one).
FORMAT = 1
#: Name of the configuration file in the FMU's ``resources`` folder.
CONFIG_FILE = "flatbrake_fmu.json"

#: SI base-unit exponents of the unit symbols flatbrake's parameters use.
_SYMBOLS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2}, "1": {},
}


@dataclass(frozen=True)
class FmuVariable:
    """One scalar variable of the FMU.

    Attributes
    ----------
    name : str
        FMI name (structured naming convention).
    causality : str
        ``input``, ``output`` or ``parameter``.
    type : str
        ``Real``, ``Integer``, ``Boolean`` or ``String``.
    start : float, int, bool or str
        Start value (the scenario's value for a parameter, 0 for inputs and outputs).
    unit : str
        flatbrake's unit text (``N m``, ``m/s^2``; ``""`` for none); :func:`fmi_unit` gives the
        FMI form.
    description : str
    role : str
        Where the value goes: ``meas`` (a slot of the measurement vector, ``index``),
        ``request``, ``torque`` (wheel ``index``), ``output`` (controller output ``index``),
        ``param`` (the parameter table's key ``name``) or ``env`` (a field of the env).
    index : int
        Position within its role (-1 where there is none).
    """

    name: str
    causality: str
    type: str
    start: Any
    unit: str
    description: str
    role: str
    index: int = -1


def fmi_unit(unit: str | None) -> str:
    """flatbrake's unit text in the FMI/Modelica syntax; ``""`` for a dimensionless or absent unit.

    Factors separated by spaces become ``.``-products and exponents lose their caret:
    ``N m s/rad`` -> ``N.m.s/rad``, ``kg m^2`` -> ``kg.m2``, ``m/s^2`` -> ``m/s2``.
    """
    if unit in (None, "", "-"):
        return ""
    return ".".join(unit.split()).replace("^", "").replace("./", "/").replace("/.", "/")


def base_unit(unit: str | None) -> dict[str, int] | None:
    """SI base-unit exponents of flatbrake's unit text (``N m`` -> kg 1, m 2, s -2), or None if unknown."""
    if unit in (None, "", "-"):
        return None
    num, _, den = unit.partition("/")
    out: dict[str, int] = {}
    for text, sign in ((num, 1), (den, -1)):
        for factor in text.split():
            sym, _, exp = factor.partition("^")
            if sym not in _SYMBOLS or (exp and not exp.lstrip("-").isdigit()):
                return None
            for base, e in _SYMBOLS[sym].items():
                out[base] = out.get(base, 0) + sign * e * (int(exp) if exp else 1)
    return {k: v for k, v in out.items() if v != 0}


def param_fields(cls: type[Params], values: Mapping[str, Any],
                 prefix: str = "") -> list[tuple[str, str, Any, str, str]]:
    """Rows ``(key, type, value, unit, doc)`` of every scalar field of a parameter table, nested ones dotted.

    ``values`` is the resolved table (:meth:`Params.to_dict`). Types: ``Real`` (float),
    ``Integer`` (int), ``Boolean`` (bool), ``String`` (str, also a choice).

    Raises
    ------
    ParameterError
        For a field of a sequence type, which an FMU parameter cannot hold.
    """
    hints = typing.get_type_hints(cls)
    rows: list[tuple[str, str, Any, str, str]] = []
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        tp = hints.get(f.name, Any)
        key = f"{prefix}{f.name}"
        value = values[f.name]
        if isinstance(tp, type) and issubclass(tp, Params):
            rows.extend(param_fields(tp, value, prefix=f"{key}."))
            continue
        kind = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}.get(tp)
        if kind is None:
            raise ParameterError(f"controller.params.{key}: a {tp} field cannot be an FMU parameter")
        rows.append((key, kind, value, f.metadata.get("unit") or "", f.metadata.get("doc", "")))
    return rows


def nest_values(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The nested parameter table from dotted keys (the inverse of :func:`param_fields`)."""
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return out


def output_units(cls: type[Controller]) -> list[tuple[str, str]]:
    """``(unit, doc)`` of each of the controller's outputs, from the output layout its modules declare.

    The output layouts (e.g. ``FLATNESS_OUTPUTS``) name their slots as the outputs in upper
    case; an output no layout describes gets no unit.
    """
    import sys

    from flatbrake.layout import Layout

    names = [n.upper() for n in cls.output_names]
    for klass in cls.__mro__:
        module = sys.modules.get(klass.__module__)
        for obj in vars(module).values() if module is not None else ():
            if isinstance(obj, Layout) and list(obj.names[:len(names)]) == names:
                return [(obj[n].unit, obj[n].doc) for n in names]
    return [("", "controller output") for _ in names]


def controller_config(controller: Controller, *, scenario: str = "", t_max: float = 0.0) -> dict[str, Any]:
    """The JSON-able configuration of a compiled controller's FMU (module docstring).

    The controller's parameters are taken as built, so a model resolved from a scenario
    (``model.source = "scenario"``, ``model.surface``) is written with its values and
    ``source = "explicit"``: the FMU knows no scenario. The controller rebuilt from the
    configuration must pack the same parameter vector (checked).

    Raises
    ------
    ParameterError
        A controller without a compiled path, one registered in ``__main__`` (an FMU
        cannot import it), or one that does not rebuild from its parameters.
    """
    if not isinstance(controller, ArrayController):
        raise ParameterError(f"controller {controller.name!r} has no compiled path: only an ArrayController "
                             "can be exported as an FMU")
    cls = type(controller)
    if cls.__module__ == "__main__":
        raise ParameterError(f"controller {controller.name!r} is defined in __main__: define it in an "
                             "importable module to export it")
    from flatbrake.control.model import ControllerModelParams

    params = controller.params
    model = getattr(params, "model", None)
    if isinstance(model, ControllerModelParams):
        params = params.replace(model=model.replace(source="explicit", surface=""))
    env = controller.env
    config = {
        "format": FORMAT, "flatbrake_version": __version__, "controller": controller.name,
        "module": cls.__module__, "kind": int(cls.kind), "scenario": scenario, "t_max": float(t_max),
        "params": params.to_dict(), "output_names": list(cls.output_names),
        "env": {f.name: list(v) if isinstance(v := getattr(env, f.name), tuple) else v
                for f in dataclasses.fields(ControllerEnv)},
    }
    check_config(config, controller.compiled().params)
    return config


#: Units and meanings of the env fields that become FMU parameters (others: no unit).
_ENV_DOC: dict[str, tuple[str, str]] = {
    "torque_max": ("N m", "largest brake torque the actuator applies"),
    "rate_max": ("N m/s", "largest torque rate of the actuator"),
    "radius": ("m", "nominal rolling radius"),
    "static_load": ("N", "static normal load of the tyre"),
    "vehicle_mass": ("kg", "mass of the whole vehicle"),
    "braked_mass": ("kg", "mass braked by the simulated wheels"),
    "cog_height": ("m", "height of the centre of gravity"),
    "lf": ("m", "centre of gravity to front axle"),
    "lr": ("m", "centre of gravity to rear axle"),
    "front_share": ("-", "front share of the brake force (fixed distribution)"),
    "distribution": ("", "brake-force distribution of the pedal map (equal, fixed, ideal)"),
    "teeth": ("-", "teeth of the tone wheel (0: the sensor reports the speed itself)"),
    "inertia": ("kg m^2", "nominal spin inertia of the wheel"),
    "actuator_tau": ("s", "nominal first-order lag of the brake actuator (the feed-forward's lead)"),
    "actuator_delay": ("s", "nominal pure delay of the brake actuator (the feed-forward's lead)"),
    "actuator_order": ("-", "order of the brake actuator's lag: 1 (first-order lag), 2 (hydraulic)"),
}
#: Env fields that are the FMU's structure, not parameters.
_ENV_STRUCTURE = ("n_wheels", "wheel_names", "dt")


def _env_parameters(env: Mapping[str, Any]) -> list[FmuVariable]:
    """``env.<field>`` per scalar field, ``env.<field>_<wheel>`` per element of a per-wheel field."""
    wheels = list(env["wheel_names"])
    out = []
    for f in dataclasses.fields(ControllerEnv):
        if f.name in _ENV_STRUCTURE or f.name not in env:
            continue
        unit, doc = _ENV_DOC.get(f.name, ("", f"controller env {f.name}"))
        value = env[f.name]
        if isinstance(value, list):
            if len(value) == len(wheels):  # per wheel (an empty tuple: the plant does not say)
                out += [FmuVariable(f"env.{f.name}_{w}", "parameter", "Real", float(x), unit, f"{doc} ({w})",
                                    "env", i) for i, (w, x) in enumerate(zip(wheels, value, strict=True))]
        elif isinstance(value, str):
            out.append(FmuVariable(f"env.{f.name}", "parameter", "String", value, "", doc, "env"))
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            out.append(FmuVariable(f"env.{f.name}", "parameter", "Real", float(value), unit, doc, "env"))
    return out


def env_from_config(config: Mapping[str, Any], values: Mapping[str, Any] | None = None) -> ControllerEnv:
    """The controller's env from the configuration, ``env.*`` parameter values (by FMU name) applied."""
    e = config["env"]
    wheels = list(e["wheel_names"])
    v = dict(values or {})
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(ControllerEnv):
        if f.name not in e:
            continue  # a field this configuration does not know keeps its default
        x = e[f.name]
        if f.name in _ENV_STRUCTURE:
            kw[f.name] = tuple(x) if isinstance(x, list) else x
        elif isinstance(x, list):
            per_wheel = len(x) == len(wheels)
            kw[f.name] = tuple(float(v.get(f"env.{f.name}_{w}", xi)) if per_wheel else xi
                               for w, xi in zip(wheels if per_wheel else x, x, strict=True))
        else:
            kw[f.name] = v.get(f"env.{f.name}", x)
    return ControllerEnv(**kw)


def check_config(config: Mapping[str, Any], packed: Sequence[float] | None = None) -> None:
    """Refuse a configuration of another format; with ``packed``, check the rebuilt controller packs it."""
    if config.get("format") != FORMAT:
        raise ParameterError(f"FMU configuration format = {config.get('format')!r}; this flatbrake reads "
                             f"format {FORMAT} (re-export the FMU with flatbrake {__version__})")
    if packed is None:
        return
    import numpy as np

    from flatbrake.control.registry import make_controller

    rebuilt = make_controller(config["controller"], config["params"], env_from_config(config)).compiled()
    if not np.array_equal(np.asarray(rebuilt.params), np.asarray(packed)):
        raise ParameterError(f"controller {config['controller']!r} does not rebuild from its parameter table "
                             "(its packed parameters differ): it cannot be exported")


def _check_start(name: str, value: Any) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"FMU variable {name} = {value!r}: start values must be finite")


def fmu_variables(config: Mapping[str, Any]) -> list[FmuVariable]:
    """The FMU's variables in value-reference order (module docstring)."""
    wheels = list(config["env"]["wheel_names"])
    out = [FmuVariable("vx", "input", "Real", 0.0, "m/s", "measured vehicle speed", "meas", 1),
           FmuVariable("ax", "input", "Real", 0.0, "m/s^2",
                       "measured longitudinal acceleration dvx/dt, negative while braking", "meas", 2)]
    out += [FmuVariable(f"omega_{w}", "input", "Real", 0.0, "rad/s", f"measured speed of wheel {w}", "meas",
                        3 + i) for i, w in enumerate(wheels)]
    out.append(FmuVariable("request", "input", "Real", 0.0, "m/s^2",
                           "pedal's requested deceleration (>= 0)", "request"))
    out += [FmuVariable(f"brake_torque_{w}", "output", "Real", 0.0, "N m",
                        f"brake torque command of wheel {w} (>= 0)", "torque", i)
            for i, w in enumerate(wheels)]
    cls = controller_class(config)
    units = output_units(cls)
    out += [FmuVariable(n, "output", "Real", 0.0, u, d or "controller output", "output", k)
            for k, (n, (u, d)) in enumerate(zip(config["output_names"], units, strict=True))]
    for key, kind, value, unit, doc in param_fields(cls.Params, config["params"]):
        out.append(FmuVariable(key, "parameter", kind, value, unit, doc, "param"))
    out += _env_parameters(config["env"])
    for v in out:
        _check_start(v.name, v.start)
    return out


def controller_class(config: Mapping[str, Any]) -> type[Controller]:
    """The controller class, importing the module that registers it first if it is not built in."""
    import importlib

    from flatbrake.control.registry import CONTROLLERS, get_controller

    if config["controller"] not in CONTROLLERS:
        importlib.import_module(config["module"])
    return get_controller(config["controller"])
