"""Simulator speed against the solve_ivp reference (pytest-benchmark).

Run: ``pytest -n 0 benchmarks/bench_simulator.py --benchmark-only -s`` (one process: timings
from parallel workers would disturb each other). Not part of the test
suite (no timed assertions); prints the ratios measured in the same run.
"""

from __future__ import annotations

import json
import time

from flatbrake.control.registry import make_controller
from flatbrake.experiments.bench import _bench_case, reference_stop, run_bench
from flatbrake.sim.simulator import controller_env, simulate
from flatbrake.vehicle.params import RequestParams, SensorParams

V0 = 100.0 / 3.6


def _setup():
    plant, road, sim, act = _bench_case()
    ctrl = make_controller("full", {}, controller_env(plant, sim, act))
    kw = dict(v0=V0, request=RequestParams(), sim=sim, actuator=act, sensors=SensorParams(), road=road)
    simulate(plant, ctrl, **kw)  # JIT compile (or load the cache) outside the timing
    return plant, road, sim, act, ctrl, kw


def test_closed_loop_vs_sampled_solve_ivp(benchmark):
    plant, road, sim, act, ctrl, kw = _setup()
    res = benchmark(simulate, plant, ctrl, **kw)
    tp = road.pack(plant.tyre, plant.normal_load[0]).table[0]
    reference_stop(plant, tp, act.torque_max, V0, method="RK45", rtol=1e-3, compiled_rhs=True)
    t0 = time.perf_counter()
    ref = reference_stop(plant, tp, act.torque_max, V0, method="RK45", rtol=1e-6, compiled_rhs=True,
                         controller=ctrl, request=RequestParams().decel[-1], dt_control=sim.dt_control)
    t_ivp = time.perf_counter() - t0
    t_sim = benchmark.stats.stats.min
    steps = round(res.meta["stop_time"] / sim.dt_plant)
    print(f"\nsimulate: {t_sim * 1e3:.1f} ms ({steps / t_sim:.3g} plant steps/s incl. setup); "
          f"solve_ivp sampled loop (RK45, rtol 1e-6): {t_ivp * 1e3:.0f} ms; ratio {t_ivp / t_sim:.1f}; "
          f"distance difference {abs(res.vehicle['x'][-1] - ref.x_stop[0]):.2e} m")


def test_run_bench_report(benchmark):
    out = benchmark.pedantic(run_bench, kwargs={"quick": True}, rounds=1, iterations=1)
    print("\n" + json.dumps({k: v for k, v in out.items() if k != "details"}, indent=1))
