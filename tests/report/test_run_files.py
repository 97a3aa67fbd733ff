"""Result files are written completely or not at all."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

from _synthetic_results import constant_decel_result
from flatbrake.experiments.summary import summary
from flatbrake.report.run_files import OUTPUT_FILES, write_outputs

COLUMNS = ["t", "x", "vx", "omega", "wheel_speed", "slip", "brake_torque", "decel", "decel_request", "z",
           "mu_road", "mode"]


def test_writes_three_files_into_a_new_folder(tmp_path: Path) -> None:
    r = constant_decel_result(20.0, 8.0)
    out = write_outputs(r, summary(r), tmp_path / "run")
    assert sorted(p.name for p in out.iterdir()) == sorted(OUTPUT_FILES)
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
