"""Command-line rough edges: option order, error messages naming the option, output paths, pipes."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from flatbrake.cli import main


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def error_line(err: str) -> str:
    """The one error line of a failed command (click's usage errors add a hint above it)."""
    lines = [line for line in err.splitlines() if line.startswith(("flatbrake: error:", "Error:"))]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


# -- --controller applies before the --set controller keys are checked -----------------
def test_controller_option_applies_before_controller_overrides(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code, _, err = run(capsys, "simulate", "--scenario", "r13h-adhesion-dry", "--controller", "constant",
                       "--set", "controller.params.torque=900", "--set", "controller.params.ramp_time=0.01",
                       "--out", str(out), "--no-plot", "--quiet")
    assert code == 0, err
    frame = pd.read_csv(out / "timeseries.csv")
    assert frame["brake_torque"].max() == pytest.approx(900.0, rel=0.1)


def test_simulate_help_example_runs_as_shown(capsys: pytest.CaptureFixture[str]) -> None:
    code, text, _ = run(capsys, "simulate", "--help")
    assert code == 0
    flat = " ".join(text.split())
    assert "--controller constant" in flat and "controller.params.torque=900" in flat


def test_controller_override_still_checked_against_the_controller(capsys: pytest.CaptureFixture[str],
                                                                  tmp_path: Path) -> None:
    code, _, err = run(capsys, "simulate", "--controller", "constant", "--set", "controller.params.filter=1",
                       "--out", str(tmp_path / "o"), "--quiet")
    assert code == 2
    line = error_line(err)
    assert "controller.params" in line and "filter" in line and "torque" in line
    assert not (tmp_path / "o").exists()


# -- --set errors name the --set ---------------------------------------------------------
@pytest.mark.parametrize("item", ["plant.mass=-3", "plant.masss=3", "controller.params.nosuch=1",
                                  "road.segments[5].surface=ice"])
def test_set_errors_name_the_set_option(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                        item: str) -> None:
    code, _, err = run(capsys, "simulate", "--set", item, "--out", str(tmp_path / "o"), "--quiet")
    assert code == 2
    line = error_line(err)
    assert f"--set {item}" in line
    assert ".toml" not in line


def test_set_error_names_the_wrong_one_of_several(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "scenarios", "show", "emergency-dry", "--set", "plant.mass=420",
                       "--set", "plant.radius=-1")
    assert code == 2
    line = error_line(err)
    assert "--set plant.radius=-1" in line and "plant.mass" not in line


def test_file_errors_still_name_the_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, text, _ = run(capsys, "scenarios", "show", "emergency-dry")
    path = tmp_path / "bad.toml"
    path.write_text(text.replace("mass = 400.0", "mass = -400.0", 1))
    code, _, err = run(capsys, "scenarios", "show", str(path), "--set", "plant.radius=0.3")
    assert code == 2
    line = error_line(err)
    assert "bad.toml" in line and "plant.mass" in line and "--set" not in line


