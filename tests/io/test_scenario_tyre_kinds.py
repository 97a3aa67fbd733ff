"""Scenario files with the empirical tyre kinds and the rigid ring from a ``.tir`` file."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from flatbrake.constants import G
from flatbrake.errors import ScenarioError
from flatbrake.io.scenario import load_scenario, scenario_from_dict, scenario_to_toml
from flatbrake.tyre.burckhardt import BurckhardtParams, burckhardt_peak, burckhardt_surface
from flatbrake.tyre.magic_formula import MagicFormulaLongitudinal
from flatbrake.tyre.tir import read_tir, sample_tir_path
from flatbrake.vehicle.mf_surface import MagicFormulaSurface
from flatbrake.vehicle.params import RigidRingParams

BASE = """
name = "t"
description = "test"
initial_speed_kmh = 80.0
[plant]
model = "{model}"
[tyre]
kind = "{kind}"
tir_file = "{tir}"
{surfaces}
[[road.segments]]
start = 0.0
surface = "dry"
[[road.segments]]
start = 30.0
surface = "{second}"
[controller]
name = "full"
[request]
times = [0.0, 0.0]
decel = [0.0, 11.8]
"""


def write(tmp_path: Path, *, model: str = "quarter-car", kind: str = "lugre", tir: str = "",
          surfaces: str = "", second: str = "ice") -> Path:
    path = tmp_path / "s.toml"
    path.write_text(BASE.format(model=model, kind=kind, tir=tir, surfaces=surfaces, second=second))
    return path


def round_trips(sc) -> bool:
    return scenario_from_dict(tomllib.loads(scenario_to_toml(sc))) == sc


def test_burckhardt_surfaces_are_the_named_curves_with_single_keys_overridden(tmp_path: Path) -> None:
    extra = '[[tyre.surfaces]]\nname = "ice"\n[tyre.surfaces.burckhardt]\nc1 = 0.07\n'
    sc = load_scenario(write(tmp_path, kind="burckhardt", surfaces=extra))
    m = sc.surface_map()
    assert m["dry"] == burckhardt_surface("dry")
    assert m["ice"] == burckhardt_surface("ice").replace(c1=0.07)
    assert round_trips(sc)


def test_burckhardt_needs_all_coefficients_for_an_unknown_surface(tmp_path: Path) -> None:
    extra = '[[tyre.surfaces]]\nname = "gravel"\n[tyre.surfaces.burckhardt]\nc1 = 0.6\n'
    with pytest.raises(ScenarioError, match=r"tyre\.surfaces\[0\]\.burckhardt: 'gravel'.*give c2, c3"):
        load_scenario(write(tmp_path, kind="burckhardt", surfaces=extra, second="gravel"))
    extra = '[[tyre.surfaces]]\nname = "gravel"\n[tyre.surfaces.burckhardt]\nc1 = 0.6\nc2 = 20.0\nc3 = 0.1\n'
    sc = load_scenario(write(tmp_path, kind="burckhardt", surfaces=extra, second="gravel"))
    assert sc.surface_map()["gravel"] == BurckhardtParams(c1=0.6, c2=20.0, c3=0.1)
    with pytest.raises(ScenarioError, match=r"burckhardt\.c2 = -1"):
        bad = extra.replace("20.0", "-1.0")
        load_scenario(write(tmp_path, kind="burckhardt", surfaces=bad, second="gravel"))


def test_magic_formula_surfaces_come_from_the_tir_at_the_plant_load(tmp_path: Path) -> None:
    sc = load_scenario(write(tmp_path, kind="magic-formula"))  # no tir_file: the bundled sample
    mf = MagicFormulaLongitudinal.from_tir(read_tir(sample_tir_path()))
    fn = sc.plant.normal_load
    m = sc.surface_map()
    assert m["dry"] == MagicFormulaSurface.from_mf(mf, fn)
    # ice: the tyre's peak friction scaled (LMUX) by the Burckhardt ice / dry peak ratio
    ratio = burckhardt_peak(burckhardt_surface("ice"))[1] / burckhardt_peak(burckhardt_surface("dry"))[1]
    assert m["ice"].D == pytest.approx(m["dry"].D * ratio, rel=1e-12)
    assert round_trips(sc)
    # a key given in the file wins over the .tir
    extra = '[[tyre.surfaces]]\nname = "ice"\n[tyre.surfaces.magic_formula]\nD = 0.1\n'
    sc2 = load_scenario(write(tmp_path, kind="magic-formula", tir=str(sample_tir_path()), surfaces=extra))
    assert sc2.surface_map()["ice"].D == 0.1 and sc2.surface_map()["ice"].C == m["ice"].C


def test_switching_the_kind_by_override_starts_from_the_new_kinds_base(tmp_path: Path) -> None:
    from flatbrake.io.scenario import apply_overrides

    sc = load_scenario(write(tmp_path))
    assert apply_overrides(sc, ["tyre.kind=burckhardt"]).surface_map()["ice"] == burckhardt_surface("ice")
    mf = apply_overrides(sc, ["tyre.kind=magic-formula"]).surface_map()["dry"]
    assert mf.D == pytest.approx(1.1, abs=0.02)  # the sample tyre's peak friction at 3.9 kN


def test_bad_tyre_kind_and_tir_file_are_named(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"tyre\.kind = 'brush'.*magic-formula"):
        load_scenario(write(tmp_path, kind="brush"))
    bad = tmp_path / "bad.tir"
    bad.write_text("[MODEL]\nFITTYP = 61\n")
    with pytest.raises(ScenarioError, match=r"tyre\.tir_file"):
        load_scenario(write(tmp_path, kind="magic-formula", tir=str(bad)))


def test_rigid_ring_takes_the_belt_from_the_tir_unless_given(tmp_path: Path) -> None:
    text = sample_tir_path().read_text()
    own = tmp_path / "own.tir"
    own.write_text(text.replace("FREQ_WINDUP              = 70", "FREQ_WINDUP              = 63")
                   .replace("BELT_MASS                = 7 ", "BELT_MASS                = 6.5 "))
    assert "= 63" in own.read_text() and "= 6.5" in own.read_text()
    sc = load_scenario(write(tmp_path, model="rigid-ring", tir="own.tir"))
    ring = sc.plant.rigid_ring
    assert (ring.freq_windup, ring.belt_mass) == (63.0, 6.5)
    assert (ring.belt_inertia, ring.freq_long, ring.damp_long) == (0.6, 80.0, 0.04)
    assert round_trips(sc)
    # explicit keys win; the bundled sample gives the RigidRingParams defaults (the same data)
    path = write(tmp_path, model="rigid-ring", tir="own.tir")
    given = 'model = "rigid-ring"\n[plant.rigid_ring]\nfreq_windup = 75.0'
    path.write_text(path.read_text().replace('model = "rigid-ring"', given))
    assert load_scenario(path).plant.rigid_ring.freq_windup == 75.0
    assert load_scenario(path).plant.rigid_ring.belt_mass == 6.5
    sample = load_scenario(write(tmp_path, model="rigid-ring", tir=str(sample_tir_path())))
    assert sample.plant.rigid_ring == RigidRingParams()
    # the rigid-wheel plant ignores the belt data
    assert load_scenario(write(tmp_path, tir="own.tir")).plant.rigid_ring == RigidRingParams()


def test_rigid_ring_tir_without_belt_data_names_the_key(tmp_path: Path) -> None:
    text = sample_tir_path().read_text().replace("BELT_IYY", "XBELT_IYY")
    own = tmp_path / "nobelt.tir"
    own.write_text(text)
    with pytest.raises(ScenarioError, match=r"\[INERTIA\] BELT_IYY.*plant\.rigid_ring\.belt_inertia"):
        load_scenario(write(tmp_path, model="rigid-ring", tir="nobelt.tir"))


def test_locked_wheel_stop_on_a_burckhardt_scenario_is_v2_over_2_mu_g(tmp_path: Path) -> None:
    from flatbrake.experiments.run import run_scenario

    sc = load_scenario(write(tmp_path, kind="burckhardt", second="dry"))
    r = run_scenario(sc)
    b = burckhardt_surface("dry")
    mu_locked = b.c1 * (1 - math.exp(-b.c2)) - b.c3
    # the wheel locks within tens of ms at higher friction: slightly shorter than the formula
    assert r.stopped and r.vehicle["x"][-1] == pytest.approx(sc.v0**2 / (2 * mu_locked * G), rel=0.03)
    assert r.meta["tyre"] == "burckhardt"


def test_locked_wheel_stop_on_a_magic_formula_scenario(tmp_path: Path) -> None:
    from flatbrake.experiments.run import run_scenario
    from flatbrake.vehicle.tyre_spec import magic_formula_brake_mu

    sc = load_scenario(write(tmp_path, kind="magic-formula", second="dry"))
    r = run_scenario(sc)
    m = sc.surface_map()["dry"]
    mu_locked = float(magic_formula_brake_mu(1.0, m.B, m.C, m.D, m.E, m.SH, m.SV))
    assert r.stopped and r.vehicle["x"][-1] == pytest.approx(sc.v0**2 / (2 * mu_locked * G), rel=0.03)
