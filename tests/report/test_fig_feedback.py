"""Figure of the outer loop's switching."""

from __future__ import annotations

from flatbrake.experiments.run import run_scenario
from flatbrake.report.fig_feedback import fig_outer_loop_switching, switching_demo_scenario


def test_switching_figure_has_labelled_axes_and_shows_both_switches() -> None:
    res = run_scenario(switching_demo_scenario())
    blend = res.vehicle["outer_blend"]
    assert blend.min() == 0.0  # switched off on the ice
    assert blend[res.vehicle["vx"] > 2.0][-1] == 1.0  # and back on before the stop
    fig = fig_outer_loop_switching(res)
    axes = fig.get_axes()
    assert len(axes) == 4
    assert all(a.get_ylabel() for a in axes) and axes[-1].get_xlabel() == "time (s)"
