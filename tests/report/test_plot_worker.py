"""plots.png drawn by a child process (flatbrake.report.plot_worker): the same file, and a fallback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from flatbrake.experiments.run import load_scenario, run_scenario
from flatbrake.report.plot_worker import PlotWorker, plot_inputs
from flatbrake.report.plots import DPI, plot_result
from flatbrake.report.run_files import write_outputs


@pytest.fixture(scope="module")
def result():  # type: ignore[no-untyped-def]
    return run_scenario(load_scenario("emergency-dry", overrides=["initial_speed_kmh=40"]))


def test_the_child_draws_the_same_file_as_this_process(result, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    worker = PlotWorker()
    assert worker.submit(result, tmp_path / "child.png")
    assert worker.finish()
    plot_result(result).savefig(tmp_path / "here.png", dpi=DPI)
    assert (tmp_path / "child.png").read_bytes() == (tmp_path / "here.png").read_bytes()
    inputs = plot_inputs(result)
    assert set(inputs) == {"t", "wheels", "vehicle", "meta"} and len(inputs["t"]) == len(result.t)


def test_an_empty_input_ends_the_child_quietly() -> None:
    done = subprocess.run([sys.executable, "-m", "flatbrake.report.plot_worker"], input=b"",
                          capture_output=True, timeout=120, check=False)
    assert done.returncode == 0 and done.stderr == b""


class _Failing:
    """A plotter whose child failed: the parent draws the plot itself."""

    def __init__(self) -> None:
        self.submitted = 0

    def submit(self, result, path) -> bool:  # type: ignore[no-untyped-def]
        self.submitted += 1
        return True

    def finish(self) -> bool:
        return False


def test_a_failed_child_leaves_the_plot_to_this_process(result, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plotter = _Failing()
    out = write_outputs(result, {"stopped": True}, tmp_path / "out", plotter=plotter)
    assert plotter.submitted == 1 and (out / "plots.png").stat().st_size > 0
    worker = PlotWorker()  # a child that cannot write its file: finish() says so
    assert worker.submit(result, tmp_path / "no" / "such" / "dir.png")
    assert not worker.finish()
    worker.close()  # idempotent
