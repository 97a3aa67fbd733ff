"""The files of ``flatbrake compare``: ``results.csv``, ``results.md``, ``runs/`` and ``report.html``.

``results.csv`` has one row per scenario x controller (``scenario, controller``, every
summary key, ``error``), ``results.md`` one table per scenario with the best value per
metric in bold (:mod:`flatbrake.report.tables`), ``runs/<scenario>/<controller>.csv.gz``
the time series (the columns of ``flatbrake simulate``'s ``timeseries.csv``) and
``report.html`` the self-contained report (:mod:`flatbrake.report.html`). They are written
into a temporary folder next to the target and moved into place only when complete.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

from flatbrake.experiments.compare import Comparison
from flatbrake.report.html import render_report
from flatbrake.report.tables import results_csv, results_markdown

__all__ = ["OUTPUT_FILES", "write_comparison"]

#: Top-level entries written by :func:`write_comparison`.
OUTPUT_FILES: tuple[str, ...] = ("results.csv", "results.md", "runs", "report.html")


# -- writing ---------------------------------------------------------------------------
def _safe_name(name: str) -> str:
    keep = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)
    return keep.strip(".") or "_"


def _write_all(cmp: Comparison, folder: Path, *, report: bool) -> list[str]:
    (folder / "results.csv").write_text(results_csv(cmp), encoding="utf-8")
    (folder / "results.md").write_text(results_markdown(cmp), encoding="utf-8")
    runs = folder / "runs"
    runs.mkdir()
    for o in cmp.outcomes:
        if o.series is not None:
            d = runs / _safe_name(o.scenario)
            d.mkdir(exist_ok=True)
            # gzip: the standard suite's series are ~0.5 GB as plain text, ~10x less compressed
            o.series.write_csv(d / f"{_safe_name(o.controller)}.csv.gz")
    names = ["results.csv", "results.md", "runs"]
    if report:
        (folder / "report.html").write_text(render_report(cmp), encoding="utf-8")
        names.append("report.html")
    return names


def write_comparison(cmp: Comparison, out_dir: str | Path, *, report: bool = True) -> Path:
    """Write ``results.csv``, ``results.md``, ``runs/`` and (``report``) ``report.html``.

    Everything is written into a temporary folder next to ``out_dir`` first. A new
    ``out_dir`` is that folder renamed (one atomic step); in an existing one each entry is
    replaced (files by :func:`os.replace`, ``runs/`` by two renames) and other files are
    left alone. On any error the temporary folder is removed and ``out_dir`` is unchanged.
    """
    out = Path(out_dir).expanduser().absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"--out {out} exists and is not a directory")
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    try:
        names = _write_all(cmp, tmp, report=report)
        if not out.exists():
            os.rename(tmp, out)
            return out
        for name in names:
            src, dst = tmp / name, out / name
            if src.is_dir():
                old = tmp / f".old-{name}"
                if dst.exists():
                    os.rename(dst, old)
                os.rename(src, dst)
            else:
                os.replace(src, dst)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return out
