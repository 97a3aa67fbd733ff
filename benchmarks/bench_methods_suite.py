"""The two integrators on the whole standard suite: accuracy against fine-step RK4, and cost.

Run: ``python benchmarks/bench_methods_suite.py [RTOL ...]`` (default ``1e-6``, the
``sim.rtol`` default; ``sim.atol`` is set equal). Not part of the test suite (no timed
assertions). Every scenario of ``--suite standard`` with each one-wheel default controller
runs with ``sim.method = "rk4"``, with ``sim.method = "adaptive"`` at each tolerance, and as
the reference with RK4 at ``sim.dt_plant = 1e-5`` (ten times finer; the Radau reference of
``flatbrake bench`` covers one surface and ideal actuators and sensors only, so it cannot
serve the mu-jump, lag and noisy stops) and at ``5e-6``: a run whose two references differ
by more than 1 mm or 0.1 ms in the first lock is not converged (a switching controller
that takes another decision after a tiny difference of state), and the acceptance counts
only the converged ones. Printed per method: the runs more than 1 mm from the reference
stopping distance and the worst, the runs whose first wheel lock is more than 0.1 ms off
(all runs, then the converged ones), the CPU time of the suite (best of ``REPEAT`` per run)
and its ratio to RK4's, the runs slower than RK4 and the slowest ratio, the median ratio of
right-hand-side evaluations; then every run off by more than 1 mm, with the difference of
each method and of the two references. ``docs/simulator.md``, "Adaptive steps".
"""

from __future__ import annotations

import statistics
import sys
import time
from multiprocessing import Pool

REPEAT = 3


def _run(job: tuple[str, str, str, tuple[str, ...]]) -> dict[str, object]:
    from flatbrake.experiments.run import load_scenario, run_scenario
    from flatbrake.sim.metrics import stopping_distance

    name, controller, method, overrides = job
    scenario = load_scenario(name, controller=controller, overrides=list(overrides))
    cpu = float("inf")
    for _ in range(1 if method.startswith("reference") else REPEAT):
        start = time.process_time()
        result = run_scenario(scenario)
        cpu = min(cpu, time.process_time() - start)
    lock = result.meta.get("lock_time")
    return {"key": (name, controller), "method": method, "d": float(stopping_distance(result)),
            "lock": None if lock is None or lock != lock else float(lock),
            "rhs": result.meta.get("rhs_evals"), "cpu": cpu}


def _methods(rtols: list[str]) -> dict[str, tuple[str, ...]]:
    methods = {"reference": ("sim.dt_plant=1e-5",), "reference/2": ("sim.dt_plant=5e-6",),
               "rk4": ("sim.method=rk4",)}
    for rtol in rtols:
        methods[f"adaptive {rtol}"] = ("sim.method=adaptive", f"sim.rtol={rtol}", f"sim.atol={rtol}")
    return methods


def main(rtols: list[str]) -> None:
    from flatbrake.experiments.compare import default_controllers
    from flatbrake.experiments.suite import load_suite

    methods = _methods(rtols)
    pairs = [(s.name, c) for s in load_suite("standard").scenarios for c in default_controllers(1)]
    jobs = [(name, c, m, ov) for name, c in pairs for m, ov in methods.items()]
    with Pool(2) as pool:
        rows = pool.map(_run, jobs, chunksize=1)
    by = {(r["method"], r["key"]): r for r in rows}
    ref = {k: by[("reference", k)] for k in pairs}

    def mm(m: str, k: tuple[str, str]) -> float:
        return abs(by[(m, k)]["d"] - ref[k]["d"]) * 1e3

    def lock_off(m: str, k: tuple[str, str]) -> bool:
        a, b = by[(m, k)]["lock"], ref[k]["lock"]
        return (a is None) != (b is None) or (a is not None and abs(a - b) > 1e-4)

    conv = [k for k in pairs if mm("reference/2", k) <= 1.0 and not lock_off("reference/2", k)]
    print(f"standard suite: {len(pairs)} runs per method; reference RK4 at dt_plant = 1e-5; "
          f"{len(conv)} runs converged (within 1 mm and 0.1 ms of RK4 at 5e-6)")
    print("method           >1 mm  worst (mm)  lock >0.1 ms  converged: >1 mm  lock  suite CPU (s)  vs rk4"
          "  slower runs  slowest  rhs ratio (median)")
    rk4_cpu = sum(by[("rk4", k)]["cpu"] for k in pairs)
    for m in methods:
        if m == "reference":
            continue
        err = [mm(m, k) for k in pairs]
        n_lock, c_mm, c_lock = sum(lock_off(m, k) for k in pairs), sum(mm(m, k) > 1.0 for k in conv), \
            sum(lock_off(m, k) for k in conv)
        cpu = sum(by[(m, k)]["cpu"] for k in pairs)
        speed = [by[("rk4", k)]["cpu"] / by[(m, k)]["cpu"] for k in pairs]
        rhs = statistics.median(by[("rk4", k)]["rhs"] / by[(m, k)]["rhs"] for k in pairs)
        print(f"{m:15s}  {sum(e > 1.0 for e in err):5d}  {max(err):10.2f}  {n_lock:12d}"
              f"  {c_mm:16d}  {c_lock:4d}  {cpu:13.1f}"
              f"  {rk4_cpu / cpu:5.2f}x  {sum(s < 1.0 for s in speed):11d}  {min(speed):6.2f}x  {rhs:8.1f}")
    print("\nruns more than 1 mm off (mm from the reference; * not converged):")
    others = [m for m in methods if m != "reference"]
    print(f"{'scenario':28s} {'controller':18s} " + " ".join(f"{m:>12s}" for m in others))
    for k in pairs:
        if any(mm(m, k) > 1.0 for m in others):
            star = " " if k in conv else "*"
            print(f"{k[0]:28s} {k[1]:17s}{star} " + " ".join(f"{mm(m, k):12.3f}" for m in others))

if __name__ == "__main__":
    main(sys.argv[1:] or ["1e-6"])
