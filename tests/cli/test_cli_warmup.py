"""``flatbrake warmup`` and the compile notice of ``simulate`` (docs/simulator.md, "Compile time")."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from flatbrake.cli import main
from flatbrake.sim import _kernels as K
from flatbrake.sim import simulator

SRC = Path(__file__).resolve().parents[2] / "src"
CLI = [sys.executable, "-c", "import sys; from flatbrake.cli import main; sys.exit(main(sys.argv[1:]))"]


def test_warmup_help(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["warmup", "--help"]) == 0
    out = capsys.readouterr().out
    assert "--controllers" in out and "--plants" in out and "all" in out


def test_warmup_of_a_cached_pair_says_cached(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["warmup", "--controllers", "constant", "--plants", "quarter-car"]
    assert main(args) == 0  # compiles or finds the disk cache
    capsys.readouterr()
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "quarter-car + constant: cached" in out
    assert "everything was cached already" in out


def test_warmup_rejects_an_unknown_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["warmup", "--controllers", "pid"]) == 2
    assert "unknown name 'pid'" in capsys.readouterr().err
    assert main(["warmup", "--plants", "bicycle"]) == 2


def test_simulate_announces_a_compile_on_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    previous = simulator.set_compile_hook(None)
    monkeypatch.setattr(K, "will_compile", lambda dispatcher, args: True)
    try:
        code = main(["simulate", "--controller", "constant", "--out", str(tmp_path / "o"), "--no-plot",
                     "--quiet"])
    finally:
        simulator.set_compile_hook(previous)
    err = capsys.readouterr().err
    assert code == 0, err
    assert "flatbrake: compiling the simulator for quarter-car + constant (once; usually" in err
    assert "flatbrake: ... done in" in err


@pytest.mark.slow
def test_empty_numba_cache_compiles_then_is_cached(tmp_path: Path) -> None:
    # a fresh process with an empty NUMBA_CACHE_DIR: the cheapest pair (constant), still the whole
    # integrator and plant (about 2 min on 2 cores)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "PYTHONPATH": str(SRC)}
    warm = [*CLI, "warmup", "--controllers", "constant", "--plants", "quarter-car"]
    first = subprocess.run(warm, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert first.returncode == 0, first.stderr
    assert "quarter-car + constant: compiled in" in first.stdout
    second = subprocess.run(warm, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert second.returncode == 0, second.stderr
    assert "quarter-car + constant: cached" in second.stdout
    sim = [*CLI, "simulate", "--controller", "constant", "--no-plot", "--quiet",
           "--out", str(tmp_path / "o")]
    run = subprocess.run(sim, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert run.returncode == 0, run.stderr
    assert "compiling" not in run.stderr


def test_warmup_skips_controllers_that_do_not_drive_the_plant(capsys: pytest.CaptureFixture[str]) -> None:
    from flatbrake.control.registry import CONTROLLERS

    two_axle = [n for n, c in CONTROLLERS.items() if c.wheel_counts is not None and 1 not in c.wheel_counts]
    if not two_axle:
        pytest.skip("no controller for two-axle plants only is registered")
    assert main(["warmup", "--controllers", two_axle[0], "--plants", "quarter-car"]) == 0
    out = capsys.readouterr().out
    assert f"quarter-car + {two_axle[0]}: skipped" in out
