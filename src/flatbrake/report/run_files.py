"""Write a run's results (time series, summary, plots) so that a failure leaves nothing half-written."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["OUTPUT_FILES", "write_outputs"]

#: Files written by :func:`write_outputs`.
OUTPUT_FILES = ("timeseries.csv", "summary.json", "plots.png")


def _write_all(result: Any, summary: Mapping[str, Any], folder: Path, *, plots: bool) -> list[str]:
    result.write_csv(folder / "timeseries.csv")  # t first; the bytes of to_frame().to_csv()
    # allow_nan=False: a NaN that slipped through fails here instead of writing invalid JSON
    text = json.dumps(dict(summary), indent=2, allow_nan=False)
    (folder / "summary.json").write_text(text + "\n", encoding="utf-8")
    names = ["timeseries.csv", "summary.json"]
    if plots:
        from flatbrake.report.plots import DPI, plot_result

        plot_result(result).savefig(folder / "plots.png", dpi=DPI)
        names.append("plots.png")
    return names


def write_outputs(result: Any, summary: Mapping[str, Any], out_dir: str | Path, *,
                  plots: bool = True) -> Path:
    """Write ``timeseries.csv``, ``summary.json`` and ``plots.png`` into ``out_dir``.

    Everything is first written into a temporary folder next to ``out_dir``. If ``out_dir``
    does not exist, that folder is renamed to it (one atomic step); otherwise each file is
    moved into place with :func:`os.replace` (atomic per file) and other files in
    ``out_dir`` are left alone. On any error the temporary folder is removed and
    ``out_dir`` is unchanged.

    Returns
    -------
    Path
        ``out_dir``.
    """
    out = Path(out_dir).expanduser().absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        names = _write_all(result, summary, tmp, plots=plots)
        if not out.exists():
            os.rename(tmp, out)
            return out
        if not out.is_dir():
            raise NotADirectoryError(f"--out {out} exists and is not a directory")
        for name in names:
            os.replace(tmp / name, out / name)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out
