"""Write a run's results (series, summary, plots, scenario) so that a failure leaves nothing half-written.

The time series go to ``timeseries.csv`` (default) or ``timeseries.parquet``: at the
recorded rate in float64 (exact; the bytes of ``to_frame().to_csv()``), or every k-th
sample in float32 (``record_step``, what ``flatbrake simulate --record-rate HZ`` asks for;
:func:`record_step`).

``summary.json`` holds the metrics (``docs/metrics.md``) and, under the key ``"run"``, what
the run was: scenario name, where it came from and the SHA-256 of its resolved TOML, the
controller, the ``--set`` overrides, the flatbrake version and the UTC time
(:func:`run_metadata`). ``scenario.toml`` is that resolved TOML: ``flatbrake simulate
--scenario DIR/scenario.toml`` replays the run (same metrics, same time series).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flatbrake._version import __version__
from flatbrake.errors import ParameterError
from flatbrake.experiments.run import scenario_sha256
from flatbrake.report.out_dir import write_folder

__all__ = ["OUTPUT_FILES", "RUN_KEY", "SCENARIO_FILE", "SERIES_FORMATS", "record_step", "run_metadata",
           "scenario_sha256", "series_file", "utc_now", "write_outputs"]

#: Files written by :func:`write_outputs` (the ones a run does not produce are removed from ``--out``).
OUTPUT_FILES = ("timeseries.csv", "summary.json", "plots.png", "scenario.toml", "timeseries.parquet")
#: Formats of the time series file.
SERIES_FORMATS = ("csv", "parquet")
#: The resolved scenario of the run, in its output folder.
SCENARIO_FILE = "scenario.toml"
#: Key of the run's metadata in ``summary.json`` (the metric keys stay top-level).
RUN_KEY = "run"


def series_file(series_format: str) -> str:
    """The name of the time series file for ``series_format`` (``csv`` or ``parquet``)."""
    if series_format not in SERIES_FORMATS:
        raise ParameterError(f"series format {series_format!r} is not one of: {', '.join(SERIES_FORMATS)}")
    return f"timeseries.{series_format}"


def record_step(rate_hz: float | None, recorded_hz: float, *, what: str = "--record-rate") -> int:
    """Every how many recorded samples to write for ``rate_hz`` (None: all, step 1).

    ``recorded_hz`` is the recorder's rate, ``1 / (sim.dt_plant * sim.record_every)``. The
    step is ``round(recorded_hz / rate_hz)``, so the written rate is ``recorded_hz / step``
    (the asked rate when it divides the recorded one).

    Raises
    ------
    ParameterError
        A rate that is not a finite positive number, or above the recorded rate.
    """
    if rate_hz is None:
        return 1
    if not math.isfinite(rate_hz) or rate_hz <= 0.0:
        raise ParameterError(f"{what} {rate_hz!r}: must be a positive number of samples per second (Hz)")
    if rate_hz > recorded_hz * (1.0 + 1e-9):
        raise ParameterError(f"{what} {rate_hz:g} Hz is above the recorded rate {recorded_hz:g} Hz "
                             "(1 / (sim.dt_plant * sim.record_every)); lower it, or lower sim.record_every")
    return max(1, round(recorded_hz / rate_hz))


def utc_now() -> str:
    """The current UTC time as ISO 8601 to the second, e.g. ``2026-12-16T16:30:05Z``."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def run_metadata(scenario: str, toml_text: str, controller: str, *, overrides: Sequence[str] = (),
                 source: str | None = None, created_utc: str | None = None) -> dict[str, Any]:
    """What a run was, for ``summary.json``'s ``"run"`` table.

    Parameters
    ----------
    scenario : str
        The scenario's name.
    toml_text : str
        Its resolved TOML (:func:`flatbrake.experiments.run.scenario_toml`, overrides and
        controller applied): hashed here, written as ``scenario.toml``.
    controller : str
        The registry name of the controller that braked.
    overrides : sequence of str
        The ``KEY=VALUE`` overrides as given (already contained in ``toml_text``).
    source : str, optional
        The built-in name or file the scenario was loaded from.
    created_utc : str, optional
        Time of the run (default: now, :func:`utc_now`).
    """
    return {
        "scenario": scenario,
        "scenario_source": source if source is not None else scenario,
        "scenario_file": SCENARIO_FILE,
        "scenario_sha256": scenario_sha256(toml_text),
        "controller": controller,
        "overrides": list(overrides),
        "flatbrake_version": __version__,
        "created_utc": created_utc or utc_now(),
    }


def _write_series(result: Any, folder: Path, step: int | None, series_format: str) -> str:
    name = series_file(series_format)
    series = result if step is None else result.decimated(step)
    dtype = np.float64 if step is None else np.float32
    if series_format == "csv":
        series.write_csv(folder / name, dtype=dtype)  # t first; float64: the bytes of to_frame().to_csv()
    else:
        series.write_parquet(folder / name, dtype=dtype)
    return name


def _write_all(result: Any, summary: Mapping[str, Any], folder: Path, *, plots: bool,
               scenario_toml: str | None, step: int | None, series_format: str,
               plotter: Any = None) -> list[str]:
    drawing = plots and plotter is not None and plotter.submit(result, folder / "plots.png")
    names = [_write_series(result, folder, step, series_format)]
    # allow_nan=False: a NaN that slipped through fails here instead of writing invalid JSON
    text = json.dumps(dict(summary), indent=2, allow_nan=False)
    (folder / "summary.json").write_text(text + "\n", encoding="utf-8")
    names.append("summary.json")
    if scenario_toml is not None:
        (folder / SCENARIO_FILE).write_text(scenario_toml, encoding="utf-8")
        names.append(SCENARIO_FILE)
    if plots:
        if not (drawing and plotter.finish()):
            from flatbrake.report.plots import DPI, plot_result

            plot_result(result).savefig(folder / "plots.png", dpi=DPI)
        names.append("plots.png")
    return names


def write_outputs(result: Any, summary: Mapping[str, Any], out_dir: str | Path, *,
                  plots: bool = True, scenario_toml: str | None = None, record_step: int | None = None,
                  series_format: str = "csv", plotter: Any = None) -> Path:
    """Write ``timeseries.csv``, ``summary.json``, ``plots.png`` and ``scenario.toml`` into ``out_dir``.

    ``plots.png`` only with ``plots``, ``scenario.toml`` only when ``scenario_toml`` (the
    resolved scenario's text) is given. The time series: every recorded sample in float64
    (``record_step`` None), or every ``record_step``-th and the last in float32
    (:meth:`SimulationResult.decimated <flatbrake.sim.result.SimulationResult.decimated>`);
    as ``timeseries.csv`` or, with ``series_format="parquet"``, ``timeseries.parquet``. The
    plot is always drawn from the full result, by ``plotter`` (a started
    :class:`~flatbrake.report.plot_worker.PlotWorker`) while the other files are written if one
    is given, else (or if it fails) in this process. The folder rule of :mod:`flatbrake.report.out_dir`:
    written in a temporary folder next to ``out_dir`` first; a new ``out_dir`` is that
    folder renamed, in an existing one each file is replaced atomically and the files of
    :data:`OUTPUT_FILES` this run does not write are removed; other files are left alone.
    On any error ``out_dir`` is unchanged.

    Returns
    -------
    Path
        ``out_dir``.
    """
    series_file(series_format)  # an unknown format is an error before anything is written
    return write_folder(out_dir, lambda folder: _write_all(result, summary, folder, plots=plots,
                                                           scenario_toml=scenario_toml, step=record_step,
                                                           series_format=series_format, plotter=plotter),
                        OUTPUT_FILES)
