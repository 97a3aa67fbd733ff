"""Start-up and wall time of the command line, each in a fresh process (pytest-benchmark).

Run: ``pytest -n 0 benchmarks/bench_cli.py --benchmark-only -s`` (one process: timings from
parallel workers would disturb each other). Not part of the test suite (no timed
assertions). Measured in subprocesses, as a user meets them:

* ``python -c pass`` -- the interpreter's own start-up, the yardstick of the ratios;
* ``import flatbrake.cli`` -- what every command pays before it parses its arguments;
* a warm ``flatbrake simulate`` (default scenario, ``--quiet``) -- numba's and flatbrake's
  disk caches filled by one untimed run first;
* the same command split into its parts in one process: imports (everything the command
  loads), scenario loading, simulation (incl. loading the compiled kernels), metrics (incl.
  k_M), ``timeseries.csv``, ``summary.json`` and ``plots.png``.

The caches live in a temporary ``FLATBRAKE_CACHE_DIR``, so the run neither reads nor
changes the user's.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

#: The console script's entry point, called the way the installed ``flatbrake`` calls it.
CLI = "import sys; from flatbrake.cli import main; sys.exit(main())"

#: The parts of a ``simulate`` run, timed in one fresh process; prints a JSON dict.
PARTS = r"""
import json, sys, time
from pathlib import Path
out = Path(sys.argv[1])
tic = time.perf_counter()
t = {}
def lap(name):
    global tic
    now = time.perf_counter(); t[name] = now - tic; tic = now
import numpy, click
import flatbrake.cli
from flatbrake.experiments.run import load_scenario, run_scenario
from flatbrake.experiments.summary import summary
from flatbrake.report.plots import DPI, plot_result
import matplotlib.figure, matplotlib.backends.backend_agg
lap("imports")
sc = load_scenario("emergency-dry")
lap("load scenario")
result = run_scenario(sc)
lap("simulation (kernels from numba's cache)")
metrics = summary(result, sc)
lap("metrics (k_M from the disk cache)")
out.mkdir(parents=True, exist_ok=True)
result.write_csv(out / "timeseries.csv")
lap("timeseries.csv")
(out / "summary.json").write_text(json.dumps(metrics, indent=2) + "\n")
lap("summary.json")
plot_result(result).savefig(out / "plots.png", dpi=DPI)
lap("plots.png")
print(json.dumps(t))
"""


@pytest.fixture(scope="module")
def env() -> dict[str, str]:
    cache = tempfile.mkdtemp(prefix="flatbrake-bench-cache-")
    e = dict(os.environ, FLATBRAKE_CACHE_DIR=cache)
    return e


def _run(args: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, env=env, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def _best(args: list[str], env: dict[str, str], rounds: int) -> float:
    return min(_run(args, env) for _ in range(rounds))


def test_cli_start_up_and_warm_simulate(benchmark, env: dict[str, str], tmp_path: Path) -> None:
    out = tmp_path / "run"
    simulate = [sys.executable, "-c", CLI, "simulate", "--quiet", "--out", str(out)]
    _run(simulate, env)                       # compile or load the kernels, fill the disk cache
    t_pass = _best([sys.executable, "-c", "pass"], env, 5)
    t_import = _best([sys.executable, "-c", "import flatbrake.cli"], env, 5)
    benchmark.pedantic(_run, args=(simulate, env), rounds=5, iterations=1)
    t_sim = benchmark.stats.stats.min
    parts = json.loads(subprocess.run([sys.executable, "-c", PARTS, str(tmp_path / "parts")], env=env,
                                      check=True, capture_output=True, text=True).stdout)
    print(f"\npython -c pass:             {t_pass * 1e3:7.0f} ms")
    print(f"import flatbrake.cli:       {t_import * 1e3:7.0f} ms  ({t_import / t_pass:.1f} x python -c pass)")
    print(f"warm flatbrake simulate:    {t_sim * 1e3:7.0f} ms  ({t_sim / t_pass:.1f} x python -c pass)"
          " (best of 5)")
    print("its parts (one process):")
    for name, sec in parts.items():
        print(f"  {name:<42} {sec * 1e3:7.0f} ms")
    print(f"  {'sum':<42} {sum(parts.values()) * 1e3:7.0f} ms")
