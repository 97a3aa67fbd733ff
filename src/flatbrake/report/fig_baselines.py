"""Figures of the baseline controllers (``docs/baselines.md``).

* :func:`five_phase_cycle_figure`: the limit cycle of ``five-phase-abs`` in the
  (slip, x2) plane, one panel per surface, with the surface's peak slip;
* :func:`simulink_demo_figure`: ``bang-bang`` against ``full`` on the Simulink ABS demo's
  plant: vehicle and wheel speed, slip and travelled distance against time, as in the
  demo's plots.

Every function builds and returns a :class:`matplotlib.figure.Figure` (no pyplot);
matplotlib is imported inside the functions. Each function runs its simulations unless
results are passed in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["CYCLE_SCENARIOS", "cycle_samples", "five_phase_cycle_figure", "simulink_demo_figure"]

#: Scenarios of the limit-cycle figure.
CYCLE_SCENARIOS: tuple[str, ...] = ("emergency-dry", "emergency-wet", "emergency-snow")
#: Speed window of the cycle plots (m/s): after the first cycle, before the low-speed end.
_CYCLE_WINDOW = (8.0, 22.0)


def cycle_samples(result: Any, window: tuple[float, float] = _CYCLE_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """Slip (-) and the controller's x2 estimate (m/s^2) of a ``five-phase-abs`` run inside a speed window.

    Parameters
    ----------
    result : SimulationResult
        A run of ``five-phase-abs`` (it records ``vehicle['x2']``).
    window : (float, float)
        Vehicle speeds (m/s) between which the samples are taken.
    """
    vx = np.asarray(result.vehicle["vx"])
    sel = (vx > window[0]) & (vx < window[1])
    return np.asarray(result.wheels["slip"])[sel, 0], np.asarray(result.vehicle["x2"])[sel]


def _peak_slip(scenario_name: str, vx: float) -> float:
    from flatbrake.constants import G
    from flatbrake.io.scenario import load_scenario
    from flatbrake.sim.metrics import peak_mu

    sc = load_scenario(scenario_name)
    surface = sc.surface_map()[sc.road.segments[0].surface]
    return float(peak_mu(surface, vx, sc.plant.normal_load_factor * sc.plant.mass * G)[1])


def five_phase_cycle_figure(scenarios: Sequence[str] = CYCLE_SCENARIOS,
                            results: Mapping[str, Any] | None = None) -> Figure:
    """Limit cycle of ``five-phase-abs`` in the (slip, x2) plane, one panel per scenario.

    Dashed vertical lines: the peak slip of the surface's steady characteristic at the two
    ends of the speed window (the peak moves with speed for the LuGre tyre); dotted
    horizontal lines: the first-cycle threshold ``+-eps`` of the default parameters.

    Parameters
    ----------
    scenarios : sequence of str
        Built-in scenario names with a LuGre tyre.
    results : Mapping, optional
        Scenario name -> ``five-phase-abs`` result (runs them if missing).
    """
    from matplotlib.figure import Figure

    from flatbrake.control.five_phase import FivePhaseParams
    from flatbrake.experiments.run import run_scenario

    eps = FivePhaseParams().eps
    fig = Figure(figsize=(4.0 * len(scenarios), 4.0), layout="constrained")
    axes = fig.subplots(1, len(scenarios), squeeze=False)[0]
    for ax, name in zip(axes, scenarios, strict=True):
        res = (results or {}).get(name) or run_scenario(name, controller="five-phase-abs")
        slip, x2 = cycle_samples(res)
        ax.plot(slip, x2, lw=0.6, color="C0", label="five-phase-abs")
        for v, style in zip(_CYCLE_WINDOW, ("--", "-."), strict=True):
            ax.axvline(_peak_slip(name, v), color="k", ls=style, lw=0.8, label=f"peak slip at {v:g} m/s")
        for sign in (-1.0, 1.0):
            ax.axhline(sign * eps, color="0.5", ls=":", lw=0.8)
        ax.set_xlabel("practical slip $\\kappa_x$ (-)")
        ax.set_ylabel("$x_2 = r_e\\dot\\Omega - \\dot v_x$ (m/s$^2$)")
        ax.set_title(f"{name}, {_CYCLE_WINDOW[0]:g}-{_CYCLE_WINDOW[1]:g} m/s", fontsize="medium")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="lower right", fontsize="small")
    return fig


def simulink_demo_figure(scenario: str = "simulink-abs-demo",
                         results: Mapping[str, Any] | None = None) -> Figure:
    """``bang-bang`` and ``full`` on the Simulink ABS demo's plant, as in the demo's plots.

    Panels: vehicle speed and wheel circumferential speed (m/s), slip (-), travelled
    distance (m), all against time (s).

    Parameters
    ----------
    scenario : str
        ``simulink-abs-demo`` or ``simulink-abs-demo-consistent`` (or a file).
    results : Mapping, optional
        Controller name (``bang-bang``, ``full``) -> result (runs them if missing).
    """
    from matplotlib.figure import Figure

    from flatbrake.experiments.run import run_scenario

    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    ax_v, ax_s, ax_x = fig.subplots(3, 1, sharex=True)
    for i, name in enumerate(("bang-bang", "full")):
        res = (results or {}).get(name) or run_scenario(scenario, controller=name)
        t = res.t
        color = f"C{i}"
        ax_v.plot(t, res.vehicle["vx"], color=color, label=f"vehicle speed, {name}")
        ax_v.plot(t, res.wheels["wheel_speed"][:, 0], color=color, ls="--", lw=0.8,
                  label=f"wheel speed $r_e\\Omega$, {name}")
        ax_s.plot(t, res.wheels["slip"][:, 0], color=color, lw=0.8, label=name)
        ax_x.plot(t, res.vehicle["x"], color=color, label=f"{name}: {res.vehicle['x'][-1]:.1f} m")
    ax_s.axhline(0.2, color="k", ls=":", lw=0.8, label="target slip 0.2")
    ax_v.set_ylabel("speed (m/s)")
    ax_s.set_ylabel("practical slip $\\kappa_x$ (-)")
    ax_x.set_ylabel("distance (m)")
    ax_x.set_xlabel("time (s)")
    ax_v.set_title(f"{scenario}: bang-bang (Simulink ABS demo controller) against full braking",
                   fontsize="medium")
    for ax in (ax_v, ax_s, ax_x):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    return fig
