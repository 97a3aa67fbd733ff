"""The controller FMU (``docs/fmu.md``) checked with an independent FMI tool, fmpy.

* the FMU that ``flatbrake export fmu`` writes passes fmpy's validation without problems,
  and its model description holds the variables, units, start values and step the page
  documents;
* closed loop: the scenario's plant stepped by flatbrake at each controller sample, the
  torque from the FMU's ``doStep`` (fmpy), equals the native ``flatbrake simulate`` run of
  the same scenario: stopping distance within 1e-9 relative, torque within 1e-6 N m;
* parameters set through the FMU act as the scenario's overrides do; bad values and bad
  inputs are refused with the key and the range; the FMU samples at its own sample time
  whatever the communication step.
"""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy.validation import validate_fmu  # noqa: E402

from flatbrake.cli import main  # noqa: E402
from flatbrake.control.base import Controller, ControllerEnv, Measurement  # noqa: E402
from flatbrake.control.flatness_law import FLATNESS_OUTPUTS  # noqa: E402
from flatbrake.control.registry import make_controller  # noqa: E402
from flatbrake.errors import FlatbrakeError, ParameterError  # noqa: E402
from flatbrake.experiments.run import load_scenario, run_scenario  # noqa: E402
from flatbrake.export.fmu import build_fmu, export_scenario_fmu  # noqa: E402
from flatbrake.export.fmu_controller import FmuController, simulate_with_fmu  # noqa: E402
from flatbrake.export.interface import base_unit, controller_config, env_from_config, fmi_unit  # noqa: E402
from flatbrake.params import Params  # noqa: E402
from flatbrake.sim.metrics import stopping_distance  # noqa: E402

DOC = (Path(__file__).resolve().parents[2] / "docs" / "fmu.md").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def flatness_fmu(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The FMU of the thesis controller on the dry emergency stop, written by the command line."""
    out = tmp_path_factory.mktemp("fmu") / "flatness.fmu"
    assert main(["export", "fmu", "--controller", "flatness", "--scenario", "emergency-dry",
                 "--out", str(out), "--quiet"]) == 0
    return out


# -- the model description ---------------------------------------------------------------------
def test_fmpy_validates_the_fmu_without_problems(flatness_fmu: Path) -> None:
    assert validate_fmu(str(flatness_fmu)) == []


def _documented_interface() -> list[tuple[str, str, str]]:
    """Rows (name, causality, unit) of the page's interface table (quarter car: wheel ``wheel``)."""
    table = re.search(r"^\| name \| causality \|.*?\n((?:\|.*\n)+)", DOC, re.M)
    assert table is not None, "docs/fmu.md has no variable table"
    rows = []
    for line in table.group(1).splitlines()[1:]:
        cells = [c.strip().strip("`") for c in line.strip("|").split("|")]
        rows.append((cells[0], cells[1], cells[2]))
    return rows


def test_variables_are_those_the_page_documents(flatness_fmu: Path) -> None:
    md = fmpy.read_model_description(str(flatness_fmu))
    io = [(v.name, v.causality, v.unit or "-") for v in md.modelVariables
          if v.causality in ("input", "output")]
    documented = [(n.replace("<wheel>", "wheel"), c, u) for n, c, u in _documented_interface()]
    fixed = [r for r in documented if r[0] != "..."]
    assert io[:len(fixed)] == fixed
    # the controller's outputs follow mode in its own order and units
    outs = [(n.lower(), "output", fmi_unit(FLATNESS_OUTPUTS[n].unit) or "-") for n in FLATNESS_OUTPUTS.names]
    assert io[len(fixed) - 1:] == outs
    assert md.coSimulation.modelIdentifier == "flatbrake_flatness"
    assert float(md.defaultExperiment.stepSize) == 0.001


def test_parameters_carry_the_scenario_values_and_units(flatness_fmu: Path) -> None:
    md = fmpy.read_model_description(str(flatness_fmu))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    sc = load_scenario("emergency-dry", controller="flatness")
    table = sc.controller.mapping()
    # every key of [controller.params] by its dotted name, then the env
    assert {k for k in params if not k.startswith("env.")} == set(_dotted(table))
    env = {"env.torque_max", "env.rate_max", "env.radius_wheel", "env.static_load_wheel", "env.inertia_wheel",
           "env.teeth", "env.vehicle_mass", "env.braked_mass", "env.cog_height", "env.lf", "env.lr",
           "env.distribution", "env.front_share", "env.actuator_tau", "env.actuator_delay",
           "env.actuator_order"}
    assert {k for k in params if k.startswith("env.")} == env
    assert all(v.variability == "fixed" and v.initial == "exact" for v in params.values())
    # the nominal model is the scenario's plant (model.source = "scenario" resolved at export)
    assert float(params["model.mass"].start) == sc.plant.quarter_car().mass
    assert float(params["model.normal_load"].start) == sc.plant.quarter_car().normal_load
    assert params["model.source"].start == "explicit"
    assert (params["model.mass"].unit, params["inner.gain"].unit, params["env.torque_max"].unit) == \
        ("kg", "N.m.s/rad", "N.m")
    assert float(params["inner.gain"].start) == table["inner"]["gain"]
    assert params["inner.radius_estimate"].type == "Boolean" and params["filter.order"].type == "Integer"
    assert float(params["env.torque_max"].start) == sc.actuator.torque_max


def _dotted(table: dict[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in table.items():
        out.extend(_dotted(v, f"{prefix}{k}.") if isinstance(v, dict) else [f"{prefix}{k}"])
    return out


def test_fmu_holds_the_configuration_and_the_resolved_scenario(flatness_fmu: Path) -> None:
    names = set(zipfile.ZipFile(flatness_fmu).namelist())
    assert {"modelDescription.xml", "binaries/linux64/flatbrake_flatness.so", "resources/flatbrake_fmu.py",
            "resources/flatbrake_fmu.json", "resources/scenario.toml"} <= names


@pytest.mark.parametrize(("unit", "fmi", "base"), [
    ("N m", "N.m", {"kg": 1, "m": 2, "s": -2}),
    ("m/s^2", "m/s2", {"m": 1, "s": -2}),
    ("kg m^2", "kg.m2", {"kg": 1, "m": 2}),
    ("N m s/rad", "N.m.s/rad", {"kg": 1, "m": 2, "s": -1, "rad": -1}),
    ("1/s", "1/s", {"s": -1}),
    ("N m/m", "N.m/m", {"kg": 1, "m": 1, "s": -2}),
    ("-", "", None),
])
def test_units_in_fmi_syntax_with_si_base_exponents(unit: str, fmi: str, base: dict[str, int] | None) -> None:
    assert fmi_unit(unit) == fmi
    assert base_unit(unit) == base


# -- closed loop against the native run -------------------------------------------------------
def _assert_same_stop(fmu_run: Any, native: Any) -> None:
    d_fmu, d_native = stopping_distance(fmu_run), stopping_distance(native)
    assert d_native is not None and d_native > 10.0
    assert abs(d_fmu - d_native) <= 1e-9 * d_native
    assert fmu_run.t.shape == native.t.shape
    for key in ("torque_request", "brake_torque"):
        assert np.max(np.abs(fmu_run.wheels[key] - native.wheels[key])) <= 1e-6
    assert np.max(native.wheels["brake_torque"]) > 100.0  # it braked


def test_closed_loop_equals_native_simulate(flatness_fmu: Path) -> None:
    sc = load_scenario("emergency-dry", controller="flatness")
    fmu_run = simulate_with_fmu(sc, flatness_fmu)
    native = run_scenario(sc)
    _assert_same_stop(fmu_run, native)
    np.testing.assert_allclose(fmu_run.vehicle["mode"], native.vehicle["mode"], atol=0.0)
    assert fmu_run.meta["compiled"] is False and native.meta["compiled"] is True


@pytest.mark.parametrize(("scenario", "controller"), [
    ("noisy-emergency-dry", "slip-pi"),      # noisy sensors: the same seeded samples reach the FMU
    ("mu-jump-high-low", "five-phase-abs"),  # a surface change under the wheel
])
def test_closed_loop_equals_native_on_other_scenarios(tmp_path: Path, scenario: str, controller: str) -> None:
    sc = load_scenario(scenario, controller=controller)
    fmu = export_scenario_fmu(sc, tmp_path / "c.fmu").path
    _assert_same_stop(simulate_with_fmu(sc, fmu), run_scenario(sc))


def test_fmu_parameters_act_as_scenario_overrides(tmp_path: Path) -> None:
    sc = load_scenario("emergency-wet", controller="slip-pi")
    fmu = export_scenario_fmu(sc, tmp_path / "sp.fmu").path
    changed = simulate_with_fmu(sc, fmu, parameters={"kp": 90.0, "target_slip": 0.09})
    overrides = ["controller.params.kp=90", "controller.params.target_slip=0.09"]
    native = run_scenario(load_scenario("emergency-wet", controller="slip-pi", overrides=overrides))
    _assert_same_stop(changed, native)
    assert stopping_distance(changed) != stopping_distance(run_scenario(sc))


# -- errors ---------------------------------------------------------------------------------------
def test_parameter_outside_its_range_is_refused_with_key_and_range(flatness_fmu: Path) -> None:
    sc = load_scenario("emergency-dry", controller="flatness")
    with pytest.raises(FlatbrakeError, match=r"(?s)exitInitializationMode failed.*inner\.gain.*-5.*range"):
        simulate_with_fmu(sc, flatness_fmu, parameters={"inner.gain": -5.0})
    with pytest.raises(ParameterError, match=r"'inner\.gains' is not a parameter"):
        simulate_with_fmu(sc, flatness_fmu, parameters={"inner.gains": 5.0})


def test_non_finite_input_is_refused(flatness_fmu: Path) -> None:
    env = ControllerEnv(1, ("wheel",), 1e-3, 2500.0, 1e9, (0.31,))
    with FmuController(flatness_fmu, env) as c, pytest.raises(FlatbrakeError, match=r"input vx = nan"):
        c.step(Measurement(0.0, float("nan"), 0.0, np.array([80.0])), 9.0)


def test_python_only_controller_cannot_be_exported(tmp_path: Path) -> None:
    class _P(Params):
        pass

    class PythonOnly(Controller):
        name = "python-only"
        Params = _P

        def reset(self) -> None: ...
        def _step(self, meas: Measurement, request: float) -> float: return 0.0
        def outputs(self) -> np.ndarray: return np.zeros(1)

    env = ControllerEnv(1, ("wheel",), 1e-3, 2500.0, 1e9, (0.31,))
    with pytest.raises(ParameterError, match="has no compiled path"):
        build_fmu(PythonOnly(_P(), env), tmp_path / "p.fmu")
    assert list(tmp_path.iterdir()) == []


def test_cli_refuses_bad_out_and_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["export", "fmu", "--controller", "full", "--out", str(tmp_path / "c.zip")]) == 2
    assert "must end in .fmu" in capsys.readouterr().err
    assert main(["export", "fmu", "--controller", "full", "--out", str(tmp_path / "no" / "c.fmu")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_failed_build_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from pythonfmu.builder import FmuBuilder

    def broken(script: Any, dest: Path, **kw: Any) -> None:
        Path(dest).write_bytes(b"half an FMU")
        raise RuntimeError("disk full")

    monkeypatch.setattr(FmuBuilder, "build_FMU", staticmethod(broken))
    with pytest.raises(RuntimeError, match="disk full"):
        export_scenario_fmu(load_scenario("emergency-dry", controller="full"), tmp_path / "c.fmu")
    assert list(tmp_path.iterdir()) == []


# -- sampling and wheels ------------------------------------------------------------------------
def _fmpy_run(fmu: Path, h: float, t_end: float, inputs: Any) -> list[tuple[float, list[float]]]:
    """Step an FMU with fmpy at communication step ``h``; (time, outputs) after each step."""
    from fmpy.fmi2 import FMU2Slave

    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    where = fmpy.extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    rows = []
    for k in range(round(t_end / h)):
        t = k * h
        names, values = zip(*inputs(t).items(), strict=True)
        slave.setReal([vr[n] for n in names], list(values))
        slave.doStep(t, h)
        rows.append((t + h, slave.getReal(outs)))
    slave.terminate()
    slave.freeInstance()
    return rows


def test_fmu_samples_at_its_sample_time_whatever_the_step(tmp_path: Path) -> None:
    """A step of dt/4 holds the torque between samples and samples as a step of dt does."""
    sc = load_scenario("emergency-dry", controller="slip-pi")
    fmu = export_scenario_fmu(sc, tmp_path / "sp.fmu").path
    dt = sc.sim.dt_control

    def inputs(t: float) -> dict[str, float]:  # inputs that change only at the samples
        k = int(t / dt + 1e-9)
        return {"vx": 25.0 - 9.0 * k * dt, "ax": -9.0, "omega_wheel": (25.0 - 12.0 * k * dt) / 0.31,
                "request": 9.0}

    coarse = _fmpy_run(fmu, dt, 0.05, inputs)
    fine = _fmpy_run(fmu, dt / 4, 0.05, inputs)
    assert len(fine) == 4 * len(coarse)
    for k, (_, out) in enumerate(coarse):
        for j in range(4):
            assert fine[4 * k + j][1] == out  # held for the whole sample, equal to the dt run
    assert len({tuple(o) for _, o in coarse}) > 10  # the torque moved


def test_two_wheel_fmu_has_an_input_and_output_per_wheel(tmp_path: Path) -> None:
    env = ControllerEnv(2, ("front", "rear"), 1e-3, 2500.0, 1e9, (0.31, 0.30))
    controller = make_controller("slip-pi", {}, env)
    fmu = build_fmu(controller, tmp_path / "two.fmu").path
    assert validate_fmu(str(fmu)) == []
    md = fmpy.read_model_description(str(fmu))
    names = [v.name for v in md.modelVariables if v.causality in ("input", "output")]
    assert names == ["vx", "ax", "omega_front", "omega_rear", "request", "brake_torque_front",
                     "brake_torque_rear", "mode", "slip_est"]
    # the FMU's torque per wheel is the controller's own step on the same measurements
    rng = np.random.default_rng(3)
    ref = make_controller("slip-pi", {}, env)
    with FmuController(fmu, env) as c:
        for k in range(200):
            vx = 20.0 - 0.01 * k
            meas = Measurement(k * 1e-3, vx, -8.0, vx / np.array([0.31, 0.30]) * (1 - rng.uniform(0, 0.3, 2)))
            np.testing.assert_allclose(c.step(meas, 8.0), ref.step(meas, 8.0), rtol=1e-12, atol=1e-9)


# -- a host that is not Python --------------------------------------------------------------------
HOST_C = Path(__file__).with_name("fmi_host.c")


def _braking_inputs(dt: float) -> Any:
    def inputs(t: float) -> dict[str, float]:
        vx = 100 / 3.6 - 9.0 * t
        slip = 0.0 if t < 0.05 else 0.06 + 0.02 * math.sin(40.0 * t)
        return {"vx": vx, "ax": -9.0, "omega_wheel": vx * (1.0 - slip) / 0.31, "request": 9.0}

    return inputs


def test_fmu_runs_in_a_host_that_is_not_python(flatness_fmu: Path, tmp_path: Path) -> None:
    """The C host of tests/export/fmi_host.c, its own process with the variables docs/fmu.md names."""
    import os
    import shutil
    import subprocess
    import sys
    import sysconfig

    cc = shutil.which("gcc") or shutil.which("cc")
    libpython = Path(sysconfig.get_config_var("LIBDIR") or "") / (sysconfig.get_config_var("LDLIBRARY") or "")
    if cc is None or not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libpython.is_file():
        pytest.skip("needs a C compiler and a shared libpython")
    host = tmp_path / "fmi_host"
    subprocess.run([cc, "-O1", "-o", str(host), str(HOST_C), "-ldl"], check=True)
    md = fmpy.read_model_description(str(flatness_fmu))
    where = Path(fmpy.extract(str(flatness_fmu), str(tmp_path / "unzipped")))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    ins = ["vx", "ax", "omega_wheel", "request"]
    outs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    dt = float(md.defaultExperiment.stepSize)
    inputs = _braking_inputs(dt)
    n = 400
    lines = [" ".join(repr(x) for x in (k * dt, *(inputs(k * dt)[i] for i in ins))) for k in range(n)]
    path = os.pathsep.join(p for p in sys.path if p and Path(p).is_dir())
    env = dict(os.environ, LD_PRELOAD=str(libpython), PYTHONHOME=sys.base_prefix, PYTHONPATH=path)
    lib = where / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    done = subprocess.run([str(host), str(lib), (where / "resources").as_uri(), md.guid,
                           ",".join(str(vr[i]) for i in ins), ",".join(map(str, outs)), repr(dt)],
                          input="\n".join(lines) + "\n", capture_output=True, text=True, env=env, timeout=900)
    # every step answered; the process may then abort on its way out (pythonfmu's interpreter
    # shutdown with numpy loaded aborts in libgfortran's exit handler: docs/fmu.md "Limits"),
    # so its exit status is not asserted
    assert done.returncode in (0, -6, -11), done.stderr
    assert "freed" in done.stderr.splitlines(), done.stderr  # fmi2Terminate and fmi2FreeInstance returned
    from_c = [[float(x) for x in line.split()] for line in done.stdout.splitlines()]
    in_process = [out for _, out in _fmpy_run(flatness_fmu, dt, n * dt, inputs)]
    assert len(from_c) == n and from_c == in_process
    assert max(row[0] for row in from_c) > 100.0  # it braked


def test_fmpy_recipe_of_the_page_runs(flatness_fmu: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The page's fmpy example, run as written next to the FMU: it brakes at the first sample."""
    (block,) = re.findall(r"^```python\n(.*?)^```", DOC, re.S | re.M)
    monkeypatch.chdir(flatness_fmu.parent)
    ns: dict[str, Any] = {}
    exec(compile(block, "docs/fmu.md", "exec"), ns)
    assert ns["torque"] > 0.0 and math.isfinite(ns["mode"])


def test_env_round_trips_through_the_configuration() -> None:
    env = ControllerEnv(2, ("front", "rear"), 2e-3, 2000.0, 5e4, (0.31, 0.30))
    config = controller_config(make_controller("slip-pi", {}, env))
    assert env_from_config(config) == env
    changed = env_from_config(config, {"env.radius_rear": 0.29, "env.torque_max": 1800.0})
    assert (changed.radius, changed.torque_max) == ((0.31, 0.29), 1800.0)
