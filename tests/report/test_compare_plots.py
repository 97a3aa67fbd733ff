"""Figures of ``flatbrake compare``: overlaid runs and metric bar charts."""

from __future__ import annotations

import numpy as np

from flatbrake.experiments.compare import SeriesBundle
from flatbrake.report.compare_plots import (
    RUN_PANELS,
    controller_colors,
    plot_metric_bars,
    plot_scenario_runs,
)


def bundle(decel: float, wheels: tuple[str, ...] = ()) -> SeriesBundle:
    t = np.linspace(0.0, 2.0, 50)
    cols = {"t": t, "vx": 20.0 - decel * t, "decel": np.full_like(t, decel),
            "decel_request": np.full_like(t, 9.0)}
    for key in ("wheel_speed", "slip", "brake_torque"):
        if wheels:
            cols.update({f"{key}_{w}": np.full_like(t, i + 1.0) for i, w in enumerate(wheels)})
        else:
            cols[key] = np.full_like(t, 0.5)
    return SeriesBundle(tuple(cols), np.column_stack(list(cols.values())))


def test_runs_overlaid_per_panel() -> None:
    fig = plot_scenario_runs({"a": bundle(5.0), "b": bundle(8.0)}, title="s")
    axes = fig.axes
    assert len(axes) == len(RUN_PANELS)
    for ax, (_, label) in zip(axes, RUN_PANELS, strict=True):
        assert ax.get_ylabel() == label and "(" in label       # unit given
    assert axes[-1].get_xlabel() == "time (s)"
    assert [len(ax.lines) for ax in axes] == [2, 2, 2, 2, 3]   # + pedal request
    np.testing.assert_allclose(axes[0].lines[1].get_ydata(), 20.0 - 8.0 * np.linspace(0.0, 2.0, 50))
    colors = controller_colors(["a", "b"])
    assert axes[2].lines[0].get_color() == colors["a"] != colors["b"]
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == ["a", "b", "pedal request"]


def test_runs_with_several_wheels() -> None:
    fig = plot_scenario_runs({"a": bundle(5.0, wheels=("front", "rear"))})
    assert [len(ax.lines) for ax in fig.axes] == [1, 2, 2, 2, 2]
    assert [ln.get_label() for ln in fig.axes[2].lines] == ["a (front)", "a (rear)"]


def test_metric_bars_skip_missing_values() -> None:
    values = np.array([[1.1, np.nan], [1.3, 1.05], [np.nan, np.nan]])
    fig = plot_metric_bars(["s1", "s2", "s3"], ["a", "b"], values, xlabel="ratio (-)",
                           references=[(1.0, "ideal")])
    ax = fig.axes[0]
    widths = sorted(round(p.get_width(), 6) for p in ax.patches)
    assert widths == [1.05, 1.1, 1.3]
    markers = [ln for ln in ax.lines if ln.get_marker() == "x"]
    assert sum(len(ln.get_xdata()) for ln in markers) == 3          # one x per missing value
    refs = [ln for ln in ax.lines if ln.get_label() == "ideal"]
    assert refs and refs[0].get_xdata()[0] == 1.0
    assert [t.get_text() for t in ax.get_yticklabels()] == ["s1", "s2", "s3"]
    assert ax.get_xlabel() == "ratio (-)"


def test_metric_bars_cut_at_the_axis_limit() -> None:
    values = np.array([[1.1, 4.2e5]])
    fig = plot_metric_bars(["s1"], ["a", "b"], values, xlabel="eps (-)", x_max=1.5)
    ax = fig.axes[0]
    assert ax.get_xlim() == (0.0, 1.5)
    assert sorted(round(p.get_width(), 6) for p in ax.patches) == [1.1, 1.5]
    assert [t.get_text() for t in ax.texts] == ["4.2e+05"]      # the true value is printed
