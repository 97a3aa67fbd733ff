"""Result files are written completely or not at all, with normal permissions, and only this run's."""

from __future__ import annotations

import csv
import json
import math
import os
import stat
from collections.abc import Iterator
from pathlib import Path

import pytest

from _synthetic_results import constant_decel_result
from flatbrake._version import __version__
from flatbrake.experiments.summary import summary
from flatbrake.report.run_files import OUTPUT_FILES, RUN_KEY, run_metadata, scenario_sha256, write_outputs

COLUMNS = ["t", "x", "vx", "omega", "wheel_speed", "slip", "brake_torque", "decel", "decel_request", "z",
           "mu_road", "mode"]


def test_writes_three_files_into_a_new_folder(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    out = write_outputs(r, summary(r), tmp_path / "run")
    assert sorted(p.name for p in out.iterdir()) == sorted(set(OUTPUT_FILES) - {"scenario.toml"})
    with open(out / "timeseries.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header[: len(COLUMNS)] == COLUMNS
    data = json.loads((out / "summary.json").read_text())
    assert data["stopping_distance_m"] == pytest.approx(20.0**2 / 16.0)
    assert (out / "plots.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]   # no temporary folder left


def test_existing_folder_keeps_other_files(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "summary.json").write_text("old")
    write_outputs(r, summary(r), tmp_path, plots=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    assert json.loads((tmp_path / "summary.json").read_text())["stopped"] is True


def test_failure_leaves_nothing(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    bad = {**summary(r), "oops": math.nan}
    with pytest.raises(ValueError, match="Out of range float values"):
        write_outputs(r, bad, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "kept").mkdir()
    (tmp_path / "kept" / "summary.json").write_text("old")
    with pytest.raises(ValueError):
        write_outputs(r, bad, tmp_path / "kept")
    assert (tmp_path / "kept" / "summary.json").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"]


TOML = 'name = "synthetic"\n'


def test_metadata_under_one_key_metrics_unchanged(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    metrics = summary(r)
    meta = run_metadata("synthetic", TOML, "flatness", overrides=["plant.mass=420"], source="x.toml",
                        created_utc="2026-01-02T03:04:05Z")
    out = write_outputs(r, {**metrics, RUN_KEY: meta}, tmp_path / "run", plots=False, scenario_toml=TOML)
    data = json.loads((out / "summary.json").read_text())
    assert list(data) == [*metrics, RUN_KEY]                       # metric keys first, in their order
    assert {k: data[k] for k in metrics} == metrics
    assert data[RUN_KEY] == {
        "scenario": "synthetic", "scenario_source": "x.toml", "scenario_file": "scenario.toml",
        "scenario_sha256": scenario_sha256(TOML), "controller": "flatness", "overrides": ["plant.mass=420"],
        "flatbrake_version": __version__, "created_utc": "2026-01-02T03:04:05Z"}
    assert (out / "scenario.toml").read_text() == TOML
    import hashlib

    digest = hashlib.sha256((out / "scenario.toml").read_bytes()).hexdigest()
    assert digest == data[RUN_KEY]["scenario_sha256"]
    assert run_metadata("s", TOML, "c")["created_utc"].endswith("Z")


def test_stale_files_of_an_earlier_run_are_removed(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    write_outputs(r, summary(r), tmp_path, plots=True, scenario_toml=TOML)
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "plots.pdf").write_text("mine too")
    assert {"plots.png", "scenario.toml"} <= {p.name for p in tmp_path.iterdir()}
    write_outputs(r, summary(r), tmp_path, plots=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "plots.pdf", "summary.json",
                                                          "timeseries.csv"]
    assert (tmp_path / "notes.txt").read_text() == "mine"


@pytest.fixture
def umask() -> Iterator[None]:
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.usefixtures("umask")
def test_folders_and_files_follow_the_umask(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    out = write_outputs(r, summary(r), tmp_path / "a" / "run", plots=False, scenario_toml=TOML)
    assert _mode(out) == 0o750 and _mode(out.parent) == 0o750     # as mkdir -p under umask 027
    assert {p.name: _mode(p) for p in out.iterdir()} == {n: 0o640 for n in
                                                         ("timeseries.csv", "summary.json", "scenario.toml")}
    os.umask(0o022)
    out = write_outputs(r, summary(r), tmp_path / "b", plots=False)
    assert _mode(out) == 0o755 and {_mode(p) for p in out.iterdir()} == {0o644}
