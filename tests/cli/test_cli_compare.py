"""``flatbrake compare`` on the terminal: a run that reaches sim.t_max without stopping is named."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flatbrake.cli import main


def test_compare_names_runs_without_stop(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["scenarios", "show", "r13h-adhesion-dry", "--set", "sim.t_max=0.3"]) == 0
    scenario = tmp_path / "short.toml"
    scenario.write_text(capsys.readouterr().out)
    out = tmp_path / "cmp"
    code = main(["compare", "--suite", str(scenario), "--controllers", "constant", "--jobs", "1", "--quiet",
                 "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0, err
    lines = [ln for ln in err.splitlines() if "did not stop" in ln]
    assert len(lines) == 1 and "1 of 1 runs" in lines[0] and "r13h-adhesion-dry x constant" in lines[0]
    run = json.loads((out / "meta.json").read_text())["runs"][0]
    assert run["stopped"] is False and run["stop_reason"] == "t_max"
