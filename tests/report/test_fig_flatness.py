"""Flatness figures: they build, axes are labelled, and the plotted data are right."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib.figure import Figure

from flatbrake.constants import G
from flatbrake.control import flatness as fl
from flatbrake.report import fig_flatness as figs


def _labelled(fig: Figure) -> None:
    axes = fig.get_axes()
    assert axes
    for ax in axes:
        assert ax.get_ylabel()
    assert any(ax.get_xlabel() for ax in axes)


def test_domain_figure_plots_the_attainable_deceleration_per_surface() -> None:
    fig = figs.fig_domain()
    assert isinstance(fig, Figure)
    _labelled(fig)
    ax = fig.get_axes()[0]
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == list(figs.DOMAIN_SURFACES)
    peaks = [ln.get_ydata().max() for ln in lines]
    assert peaks == sorted(peaks, reverse=True)  # dry > wet > snow > ice
    x, y = lines[0].get_data()
    m = figs.surface_model("dry")
    np.testing.assert_allclose(y[::50], fl.max_decel(np.asarray(x[::50]) / 3.6, m) / G, rtol=1e-12)
    # jerk bound: smaller the closer to the peak
    jerk_lines = fig.get_axes()[1].get_lines()
    assert np.all(jerk_lines[0].get_ydata() > jerk_lines[-1].get_ydata())


def test_branch_figure_marks_the_end_of_the_branch_at_zero_slope() -> None:
    m = figs._NOMINAL
    fig = figs.fig_zdot_branch(vx=20.0, model=m)
    _labelled(fig)
    ax = fig.get_axes()[0]
    markers = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert markers
    for mk in markers:
        vr, f = mk.get_xdata()[0], mk.get_ydata()[0]
        z = None
        for ln in ax.get_lines():
            if ln.get_linestyle() == "-" and ln.get_color() == mk.get_color():
                z_label = ln.get_label()
                z = float(z_label.split("=")[1].split()[0]) * fl.max_decel(20.0, m) / m.k_acc
        assert z is not None
        assert abs(float(fl.partials(20.0, vr, z, m)[1])) < 0.02  # slope ~ 0 at the marker
        # z is rebuilt from the label's rounded fraction
        assert f == pytest.approx(float(fl.zdot_function(20.0, vr, z, m)), rel=1e-12)


def test_filter_vs_polynomial_figure_loses_the_same_speed() -> None:
    fig = figs.fig_filter_vs_polynomial(v0=20.0, v1=15.0, duration=1.5)
    _labelled(fig)
    axes = fig.get_axes()
    assert len(axes) == 5
    poly, filt = axes[0].get_lines()[:2]
    assert abs(poly.get_ydata()[-1] - 15.0) < 1e-10 and abs(filt.get_ydata()[-1] - 15.0) < 1e-3
    torques = axes[4].get_lines()
    assert all(np.all(np.isfinite(ln.get_ydata())) for ln in torques)
