"""``plots.png`` drawn by a second process while the first one simulates.

Importing matplotlib and drawing the four panels of :func:`flatbrake.report.plots.plot_result`
take about as long as loading the kernels and simulating a short stop. ``flatbrake simulate``
therefore starts this module as a child process before it loads the scenario: the child
imports matplotlib while the parent simulates, then reads the series the plot needs from its
standard input (a pickle written by the parent, which is the only writer), draws the figure
into the path it was given and exits. The parent writes the other files meanwhile and waits
for the child before the output folder is published (``docs/execute.md``, "The command
line"); if the child fails for any reason the parent draws the plot itself, so the result is
the same file either way. On one core the parent draws it itself (nothing to overlap).

Run as ``python -m flatbrake.report.plot_worker``; an empty standard input (the parent
stopped before it had a result) ends it quietly.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["PlotWorker", "plot_inputs", "start_plot_worker"]

#: Series of ``result.wheels`` and ``result.vehicle`` that :func:`~flatbrake.report.plots.plot_result` draws.
_WHEEL_KEYS = ("wheel_speed", "slip", "brake_torque", "torque_request")
_VEHICLE_KEYS = ("vx", "decel", "decel_request")
_META_KEYS = ("wheel_names", "scenario", "controller")


def plot_inputs(result: Any) -> dict[str, Any]:
    """What :func:`~flatbrake.report.plots.plot_result` reads of ``result``, as plain arrays and values."""
    return {
        "t": np.asarray(result.t, dtype=float),
        "wheels": {k: np.asarray(result.wheels[k]) for k in _WHEEL_KEYS if k in result.wheels},
        "vehicle": {k: np.asarray(result.vehicle[k]) for k in _VEHICLE_KEYS},
        "meta": {k: result.meta[k] for k in _META_KEYS if k in result.meta},
    }


class PlotWorker:
    """A child process that draws one ``plots.png`` (module docstring)."""

    def __init__(self) -> None:
        # this interpreter, this package's module
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "flatbrake.report.plot_worker"],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self._path: Path | None = None

    def submit(self, result: Any, path: str | Path) -> bool:
        """Hand the child the run to draw into ``path``; False if it is gone already."""
        self._path = Path(path)
        try:
            pickle.dump((plot_inputs(result), str(path)), self._proc.stdin, protocol=pickle.HIGHEST_PROTOCOL)
        except (OSError, ValueError):
            return False
        finally:
            self._end_input()
        return True

    def _end_input(self) -> None:
        stdin, self._proc.stdin = self._proc.stdin, None  # communicate() must not touch it again
        try:
            if stdin is not None:
                stdin.close()
        except OSError:
            pass

    def finish(self, timeout: float = 120.0) -> bool:
        """Wait for the child; True if it exited cleanly and wrote the file."""
        try:
            self._proc.communicate(timeout=timeout)
        except (subprocess.TimeoutExpired, OSError, ValueError):
            self.close()
            return False
        return self._proc.returncode == 0 and self._path is not None and self._path.is_file()

    def close(self) -> None:
        """End the child whatever state it is in (idempotent)."""
        self._end_input()
        try:
            self._proc.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()


def start_plot_worker() -> PlotWorker | None:
    """A :class:`PlotWorker`, or None on a single core or where no child process can be started."""
    if (os.cpu_count() or 1) < 2:
        return None
    try:
        return PlotWorker()
    except OSError:
        return None


def main() -> int:
    """The child: import the plotting code first, then draw what arrives on standard input."""
    from flatbrake.report.plots import DPI, plot_result

    _warm_up()
    data = sys.stdin.buffer.read()
    if not data:
        return 0
    inputs, path = pickle.loads(data)  # written by the parent process only
    run = SimpleNamespace(**inputs)
    plot_result(run).savefig(path, dpi=DPI)
    return 0


def _warm_up() -> None:
    """Draw a small figure with text and math text first: the fonts and the math-text parser load
    while the parent still simulates, not after."""
    import io

    from matplotlib.figure import Figure

    fig = Figure(figsize=(1.0, 1.0))
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], label=r"$r_e\Omega$ $-dv_x/dt$ $M_b$")
    ax.set_xlabel("time (s)")
    ax.legend(loc="upper right", fontsize="small")
    fig.suptitle("warm-up")
    fig.savefig(io.BytesIO(), format="png", dpi=20)


if __name__ == "__main__":
    code = main()
    sys.stderr.flush()
    os._exit(code)  # the file is written and closed; skip the interpreter's teardown
