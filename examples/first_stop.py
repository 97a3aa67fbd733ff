"""A first braking simulation from Python: the thesis controller against ABS baselines.

Run with ``python examples/first_stop.py``. Loads the built-in dry-asphalt emergency stop,
runs three controllers on it, prints their stopping distances against the physical limit
and writes a plot of the thesis controller's run to ``first_stop.png``.
"""

from __future__ import annotations

from flatbrake.experiments.run import run_scenario, with_controller
from flatbrake.experiments.summary import summary
from flatbrake.io.scenario import load_scenario
from flatbrake.report.plots import plot_result


def main() -> None:
    scenario = load_scenario("emergency-dry")
    for name in ("flatness", "five-phase-abs", "full"):
        sc = with_controller(scenario, name)
        result = run_scenario(sc)
        m = summary(result, sc)
        print(f"{name:15s} stop {m['stopping_distance_m']:6.2f} m  "
              f"ideal {m['ideal_stopping_distance_m']:6.2f} m  ratio {m['distance_ratio']:.3f}  "
              f"wheel locked {m['wheel_lock_time_s']:.2f} s")
        if name == "flatness":
            plot_result(result).savefig("first_stop.png", dpi=110)
    print("wrote first_stop.png")


if __name__ == "__main__":
    main()
