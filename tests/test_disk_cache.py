"""The on-disk cache: its folder, exact hits, misses on any changed input, and k_M through it."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from flatbrake import disk_cache
from flatbrake.experiments import adhesion
from flatbrake.io.scenario import load_scenario


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setenv(disk_cache.ENV_VAR, str(tmp_path / "c"))
    return tmp_path / "c"


def test_cache_folder_from_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(disk_cache.ENV_VAR, str(tmp_path / "own"))
    assert disk_cache.cache_dir() == tmp_path / "own"
    monkeypatch.setenv(disk_cache.ENV_VAR, "")
    assert disk_cache.cache_dir() is None
    monkeypatch.delenv(disk_cache.ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert disk_cache.cache_dir() == tmp_path / "xdg" / "flatbrake"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert disk_cache.cache_dir() == tmp_path / "home" / ".cache" / "flatbrake"


def test_remember_hits_exactly_and_misses_on_other_inputs(cache: Path) -> None:
    calls: list[float] = []

    def compute(x: float) -> dict[str, list[float]]:
        calls.append(x)
        return {"v": [x / 3.0, np.nextafter(x, 2.0 * x)]}

    first = disk_cache.remember("t", (0.1, "a"), lambda: compute(0.1))
    again = disk_cache.remember("t", (0.1, "a"), lambda: compute(0.1))
    assert calls == [0.1] and again == first          # hit: bit for bit the computed floats
    disk_cache.remember("t", (0.1, "b"), lambda: compute(0.1))
    disk_cache.remember("t", (float(np.nextafter(0.1, 1.0)), "a"), lambda: compute(0.1))  # next float
    assert len(calls) == 3
    (entry,) = [p for p in (cache / "t").iterdir() if json.loads(p.read_text())["inputs"] == repr((0.1, "a"))]
    entry.write_text("{broken", encoding="utf-8")      # an unreadable entry is a miss, not an error
    disk_cache.remember("t", (0.1, "a"), lambda: compute(0.1))
    assert len(calls) == 4


def test_cache_off_and_unwritable_folder_compute(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    for value in ("", str(blocker / "sub")):
        monkeypatch.setenv(disk_cache.ENV_VAR, value)
        assert disk_cache.remember("t", 1, lambda: {"v": 2}) == {"v": 2}


def test_k_m_hit_is_identical_and_a_changed_input_misses(cache: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    sc = load_scenario("emergency-dry")
    params, groups = sc.plant.plant_params()
    surface = sc.surface_map()[sc.road.segments[0].surface]
    args = (sc.plant.model, params, tuple(groups.items()), sc.tyre.kind)
    computed = adhesion.k_m(*args, surface)
    assert adhesion.k_m_stored(*args, surface) == computed        # miss: computes (in-memory sweep)
    sweeps: list[object] = []
    monkeypatch.setattr(adhesion, "k_m", lambda *a, **k: sweeps.append(a) or computed)
    assert adhesion.k_m_stored(*args, surface) == computed        # hit: the same KmResult, no sweep
    assert sweeps == []
    other = dataclasses.replace(surface, mu_s=surface.mu_s * (1.0 + 1e-12))
    adhesion.k_m_stored(*args, other)
    heavier = dataclasses.replace(params, mass=params.mass + 1.0)
    adhesion.k_m_stored(sc.plant.model, heavier, *args[2:], surface)
    adhesion.k_m_stored(*args, surface, dt_plant=5e-5)
    assert len(sweeps) == 3                                        # each changed input misses
