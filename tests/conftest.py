"""Test-session set-up shared by every test folder.

Merge aid, to be deleted once no test imports the old paths: the experiment modules moved
from :mod:`flatbrake.sim` to :mod:`flatbrake.experiments` and the metric summary from
:mod:`flatbrake.sim.metrics` to :mod:`flatbrake.experiments.summary`; test files of other
areas that still import them by the old names get the new objects under them.
"""

from __future__ import annotations

import importlib
import sys

_MOVED = {f"flatbrake.sim.{name}": f"flatbrake.experiments.{name}"
          for name in ("run", "suite", "compare", "adhesion", "bench")}

for _old, _new in _MOVED.items():
    sys.modules.setdefault(_old, importlib.import_module(_new))

import flatbrake.sim.metrics as _metrics  # noqa: E402
from flatbrake.experiments.summary import summary as _summary  # noqa: E402

_metrics.summary = _summary  # type: ignore[attr-defined]
