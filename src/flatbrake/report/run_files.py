"""Write a run's results (series, summary, plots, scenario) so that a failure leaves nothing half-written.

``summary.json`` holds the metrics (``docs/metrics.md``) and, under the key ``"run"``, what
the run was: scenario name, where it came from and the SHA-256 of its resolved TOML, the
controller, the ``--set`` overrides, the flatbrake version and the UTC time
(:func:`run_metadata`). ``scenario.toml`` is that resolved TOML: ``flatbrake simulate
--scenario DIR/scenario.toml`` replays the run (same metrics, same time series).
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from flatbrake._version import __version__
from flatbrake.report.out_dir import write_folder

__all__ = ["OUTPUT_FILES", "RUN_KEY", "SCENARIO_FILE", "run_metadata", "scenario_sha256", "utc_now",
           "write_outputs"]

#: Files written by :func:`write_outputs` (the ones a run does not produce are removed from ``--out``).
OUTPUT_FILES = ("timeseries.csv", "summary.json", "plots.png", "scenario.toml")
#: The resolved scenario of the run, in its output folder.
SCENARIO_FILE = "scenario.toml"
#: Key of the run's metadata in ``summary.json`` (the metric keys stay top-level).
RUN_KEY = "run"


def utc_now() -> str:
    """The current UTC time as ISO 8601 to the second, e.g. ``2026-12-16T16:30:05Z``."""
    return _dt.datetime.now(_dt.UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")


def scenario_sha256(toml_text: str) -> str:
    """SHA-256 (hex) of a scenario's resolved TOML text, the bytes of ``scenario.toml``."""
    return hashlib.sha256(toml_text.encode("utf-8")).hexdigest()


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


def _write_all(result: Any, summary: Mapping[str, Any], folder: Path, *, plots: bool,
               scenario_toml: str | None) -> list[str]:
    result.write_csv(folder / "timeseries.csv")  # t first; the bytes of to_frame().to_csv()
    # allow_nan=False: a NaN that slipped through fails here instead of writing invalid JSON
    text = json.dumps(dict(summary), indent=2, allow_nan=False)
    (folder / "summary.json").write_text(text + "\n", encoding="utf-8")
    names = ["timeseries.csv", "summary.json"]
    if scenario_toml is not None:
        (folder / SCENARIO_FILE).write_text(scenario_toml, encoding="utf-8")
        names.append(SCENARIO_FILE)
    if plots:
        from flatbrake.report.plots import DPI, plot_result

        plot_result(result).savefig(folder / "plots.png", dpi=DPI)
        names.append("plots.png")
    return names


def write_outputs(result: Any, summary: Mapping[str, Any], out_dir: str | Path, *,
                  plots: bool = True, scenario_toml: str | None = None) -> Path:
    """Write ``timeseries.csv``, ``summary.json``, ``plots.png`` and ``scenario.toml`` into ``out_dir``.

    ``plots.png`` only with ``plots``, ``scenario.toml`` only when ``scenario_toml`` (the
    resolved scenario's text) is given. The folder rule of :mod:`flatbrake.report.out_dir`:
    written in a temporary folder next to ``out_dir`` first; a new ``out_dir`` is that
    folder renamed, in an existing one each file is replaced atomically and the files of
    :data:`OUTPUT_FILES` this run does not write are removed; other files are left alone.
    On any error ``out_dir`` is unchanged.

    Returns
    -------
    Path
        ``out_dir``.
    """
    return write_folder(out_dir, lambda folder: _write_all(result, summary, folder, plots=plots,
                                                           scenario_toml=scenario_toml), OUTPUT_FILES)
