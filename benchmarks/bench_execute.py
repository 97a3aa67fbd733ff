"""Throughput of many runs: runs per minute per core (with the metrics), the local cluster, 10 000 stops.

Run: ``python benchmarks/bench_execute.py [--n 200] [--serial 40] [--workers N] [--set KEY=VALUE ...]
[--compare] [--profile 12] [--overhead 16]``.
Not part of the test suite (no timed assertions); prints what it measured and the ratios.

The jobs are a Monte-Carlo campaign of the thesis controller ``flatness``
(``docs/execute.md``): emergency stops on dry, wet, snow and ice in turn, initial speed
uniform in 60-120 km/h, vehicle mass uniform within +-10 %, a sensor-noise seed per run;
summary metrics without the R13-H sweep (``run_many``'s default).

1. *in this process*: ``run_job`` one after another (the kernels loaded first): seconds per
   run, hence runs per minute per core;
2. *local cluster*: ``run_many`` over ``--workers`` processes (default all cores), with the
   Parquet file: wall time including the cluster's start, runs per second, the parallel
   efficiency against 1., and the 10 000-run campaign extrapolated from it (start-up +
   10 000 / rate); ``--n 10000`` runs it;
3. ``--compare``: ``flatbrake compare --suite standard`` in a fresh process (wall time,
   size of its output folder);
4. ``--profile K``: ``cProfile`` of K runs in this process, the functions with the most
   cumulative time (where a run's CPU goes);
5. ``--overhead K``: the CPU of the compiled closed loop and of the Python around it per run,
   with the compiled peak finder and with the numpy reference it replaced, alternating over
   the same K runs in this process, and their ratio (the loop is the yardstick the load
   changes least).

``--set KEY=VALUE`` overrides a value of every run's scenario first (e.g. ``sim.method=adaptive``).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# the in-process runs as in a dask worker, whose nanny sets one BLAS thread (docs/execute.md, "Costs")
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

SURFACES = ("dry", "wet", "snow", "ice")


def campaign(n: int, seed: int = 12, overrides: tuple[str, ...] = ()) -> list:
    """``n`` jobs of the benchmark campaign (module docstring), ``overrides`` set on every scenario."""
    from flatbrake.experiments.execute import Job
    from flatbrake.experiments.run import load_scenario
    from flatbrake.io.scenario import scenario_to_dict

    rng = np.random.default_rng(seed)
    base = {s: scenario_to_dict(load_scenario(f"emergency-{s}", overrides=overrides, controller="flatness"))
            for s in SURFACES}
    jobs = []
    for i in range(n):
        surface = SURFACES[i % len(SURFACES)]
        data = _copy(base[surface])
        speed = float(rng.uniform(60.0, 120.0))
        mass = float(data["plant"]["mass"]) * float(rng.uniform(0.9, 1.1))
        data["initial_speed_kmh"] = speed
        data["plant"]["mass"] = mass
        data["sensors"]["seed"] = i
        jobs.append(Job(f"mc{i:05d}", data, {"surface": surface, "speed_kmh": speed, "mass": mass}))
    return jobs


def _copy(data):
    if isinstance(data, dict):
        return {k: _copy(v) for k, v in data.items()}
    if isinstance(data, list):
        return [_copy(v) for v in data]
    return data


def in_process(jobs: list) -> float:
    """Seconds per run (``run_job`` in this process, kernels loaded first)."""
    from flatbrake.experiments.execute import run_job

    for s in range(len(SURFACES)):
        run_job(jobs[s])                          # load the kernels, fill the caches
    t0, c0 = time.perf_counter(), time.process_time()
    rows, per_surface = [], {s: [] for s in SURFACES}
    for job in jobs:
        c = time.process_time()
        rows.append(run_job(job))
        per_surface[job.tags["surface"]].append(time.process_time() - c)
    dt = (time.perf_counter() - t0) / len(jobs)
    cpu = (time.process_time() - c0) / len(jobs)
    by_surface = ", ".join(f"{s} {np.mean(v) * 1e3:.0f} ms" for s, v in per_surface.items() if v)
    print(f"CPU per run by surface: {by_surface}")
    bad = [r["run_id"] for r in rows if r["status"] != "ok"]
    print(f"in this process: {len(jobs)} runs, {dt * 1e3:.0f} ms wall ({cpu * 1e3:.0f} ms CPU) per run with "
          f"metrics -> {60.0 / dt:.0f} runs per minute per core ({60.0 / cpu:.0f} per CPU-minute)"
          + (f"; not ok: {bad}" if bad else ""))
    return dt


def _reference_peaks() -> dict:
    """Patches that put the numpy peak finder (the full grid, vectorised Brent) back in place of
    the compiled one in :meth:`TyreSpec.steady_peak` / :meth:`TyreSpec.grid_argmax`."""
    from flatbrake.tyre.peak import PEAK_SLIP_GRID, steady_peak
    from flatbrake.vehicle.tyre_spec import TyreSpec

    def peak(self, surface, fn, vx):
        v = np.atleast_1d(np.asarray(vx, dtype=float))
        return steady_peak(lambda s: self.steady_mu(surface, s, v, fn), v.size)

    def argmax(self, surface, fn, vx):
        v = np.atleast_1d(np.asarray(vx, dtype=float))
        return np.argmax(self.steady_mu(surface, PEAK_SLIP_GRID[:, None], v[None, :], fn), axis=0)

    return {"steady_peak": (TyreSpec, peak), "grid_argmax": (TyreSpec, argmax)}


def overhead(jobs: list, rounds: int = 2) -> None:
    """Per run: the compiled closed loop and the Python around it, with the compiled peak and with the
    numpy reference peak finder, alternating in this process (the same load for both).

    The closed loop is the yardstick: the overhead ratio (Python / loop) is what the load changes least.
    """
    import flatbrake.sim.simulator as sim
    from flatbrake.experiments.execute import run_job

    loop = sim._loop_compiled
    spent = [0.0]

    def timed(*a, **k):
        c = time.process_time()
        try:
            return loop(*a, **k)
        finally:
            spent[0] += time.process_time() - c

    sim._loop_compiled = timed
    patches = _reference_peaks()
    saved = {name: getattr(cls, name) for name, (cls, _) in patches.items()}
    totals = {"compiled": [0.0, 0.0], "reference": [0.0, 0.0]}
    try:
        for s in range(len(SURFACES)):
            run_job(jobs[s])
        for _ in range(rounds):
            for label in totals:
                for name, (cls, fn) in patches.items():
                    setattr(cls, name, fn if label == "reference" else saved[name])
                spent[0] = 0.0
                c = time.process_time()
                for job in jobs:
                    run_job(job)
                totals[label][0] += time.process_time() - c
                totals[label][1] += spent[0]
    finally:
        sim._loop_compiled = loop
        for name, (cls, _) in patches.items():
            setattr(cls, name, saved[name])
    n = rounds * len(jobs)
    ms = {k: (1e3 * (t - k_) / n, 1e3 * k_ / n) for k, (t, k_) in totals.items()}
    for label, (py, kernel) in ms.items():
        print(f"per run ({label} peak): closed loop {kernel:.0f} ms CPU, Python around it {py:.1f} ms "
              f"(ratio {py / kernel:.3f})")
    ratio = (ms["compiled"][0] / ms["compiled"][1]) / (ms["reference"][0] / ms["reference"][1])
    print(f"Python overhead per run, compiled / reference peak: {ms['compiled'][0] / ms['reference'][0]:.2f} "
          f"({ratio:.2f} relative to the closed loop)")


def on_cluster(jobs: list, workers: int | None) -> tuple[float, float]:
    """Wall time of ``run_many`` over a local cluster (incl. start-up) and the start-up alone."""
    from dask.distributed import Client, LocalCluster

    from flatbrake.experiments.execute import run_many

    n_workers = workers or os.cpu_count() or 1
    t0 = time.perf_counter()
    with LocalCluster(n_workers=n_workers, threads_per_worker=1, dashboard_address=":0") as cluster, \
            Client(cluster):
        pass
    startup = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "study.parquet"
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        frame = run_many(jobs, out=out, workers=n_workers, progress=sys.stderr.isatty())
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        size = out.stat().st_size
    workers_cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    counts = frame["status"].value_counts().to_dict()
    print(f"local cluster of {n_workers} processes: {len(jobs)} runs in {wall:.1f} s wall incl. start-up "
          f"(start-up alone {startup:.1f} s) -> {len(jobs) / wall:.2f} runs/s; workers' CPU "
          f"{workers_cpu:.1f} s = {workers_cpu / len(jobs) * 1e3:.0f} ms per run; "
          f"Parquet file {size / 1e3:.0f} kB; status {counts}")
    return wall, startup


def profile(jobs: list, top: int = 30) -> None:
    """``cProfile`` of ``run_job`` over ``jobs`` in this process (kernels loaded first)."""
    import cProfile
    import pstats

    from flatbrake.experiments.execute import run_job

    for s in range(len(SURFACES)):
        run_job(jobs[s])
    prof = cProfile.Profile()
    prof.enable()
    for job in jobs:
        run_job(job)
    prof.disable()
    pstats.Stats(prof, stream=sys.stdout).sort_stats("cumulative").print_stats(top)


def compare_standard() -> None:
    """``flatbrake compare --suite standard`` in a fresh process: wall time and output size."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "cmp"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import sys; from flatbrake.cli import main; sys.exit(main())",
                        "compare", "--suite", "standard", "--quiet", "--out", str(out)], check=True)
        wall = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    print(f"flatbrake compare --suite standard: {wall:.1f} s wall, output {size / 1e6:.1f} MB "
          "(targets 60 s, 25 MB)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="runs on the local cluster")
    ap.add_argument("--serial", type=int, default=40, help="runs in this process (at least 4)")
    ap.add_argument("--workers", type=int, default=None, help="cluster processes [default: CPUs]")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="override a scenario value of every run (repeatable), e.g. sim.method=adaptive")
    ap.add_argument("--compare", action="store_true", help="also time compare --suite standard")
    ap.add_argument("--profile", type=int, default=0, metavar="K", help="cProfile K runs in this process")
    ap.add_argument("--overhead", type=int, default=0, metavar="K",
                    help="the Python around the closed loop over K runs, against the numpy peak finder")
    args = ap.parse_args()
    sets = tuple(args.overrides)
    print(f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.1f} at the start; "
          f"overrides {list(sets)}")
    if args.profile:
        profile(campaign(args.profile, seed=1, overrides=sets))
    if args.overhead:
        overhead(campaign(max(args.overhead, len(SURFACES)), seed=2, overrides=sets))
    per_run = in_process(campaign(max(args.serial, len(SURFACES)), seed=1, overrides=sets))
    if args.n <= 0:
        return
    wall, startup = on_cluster(campaign(args.n, overrides=sets), args.workers)
    n_workers = args.workers or os.cpu_count() or 1
    rate = args.n / max(wall - startup, 1e-9)
    efficiency = rate * per_run / n_workers
    print(f"parallel efficiency {efficiency:.2f} (runs/s on the cluster after start-up / "
          f"({n_workers} x runs/s in this process))")
    total = startup + 10_000 / rate
    print(f"10 000 runs extrapolated: {total:.0f} s = {total / 60:.1f} min (target 10 min)")
    if args.compare:
        compare_standard()


if __name__ == "__main__":
    main()
