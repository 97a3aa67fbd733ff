"""Baseline figures: built without pyplot, labelled axes with units, the expected curves."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from flatbrake.experiments.run import run_scenario
from flatbrake.report.fig_baselines import cycle_samples, five_phase_cycle_figure, simulink_demo_figure


def test_five_phase_cycle_figure_one_panel_per_surface() -> None:
    res = run_scenario("emergency-wet", controller="five-phase-abs")
    slip, x2 = cycle_samples(res)
    assert slip.size > 100 and x2.min() < -1.0 < 1.0 < x2.max()
    fig = five_phase_cycle_figure(("emergency-wet",), results={"emergency-wet": res})
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert "(-)" in ax.get_xlabel() and "(m/s$^2$)" in ax.get_ylabel()
    (cycle,) = [ln for ln in ax.get_lines() if ln.get_label() == "five-phase-abs"]
    np.testing.assert_array_equal(cycle.get_xdata(), slip)


def test_simulink_demo_figure_shows_both_controllers() -> None:
    runs = {c: run_scenario("simulink-abs-demo", controller=c, overrides=["sim.t_max=2.0"])
            for c in ("bang-bang", "full")}
    fig = simulink_demo_figure(results=runs)
    ax_v, ax_s, ax_x = fig.axes
    assert ax_v.get_ylabel() == "speed (m/s)" and ax_x.get_xlabel() == "time (s)"
    assert "(-)" in ax_s.get_ylabel()
    assert len(ax_v.get_lines()) == 4 and len(ax_x.get_lines()) == 2
