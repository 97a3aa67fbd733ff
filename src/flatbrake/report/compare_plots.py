"""Figures of ``flatbrake compare``: runs of one scenario overlaid, and metric bar charts.

matplotlib is imported lazily; figures are built with :class:`matplotlib.figure.Figure`
(no pyplot state), so they render on any backend, including none.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "RUN_PANELS",
    "controller_colors",
    "plot_adhesion_bars",
    "plot_metric_bars",
    "plot_ratio_bars",
    "plot_scenario_runs",
]

#: Panels of :func:`plot_scenario_runs`: (column of the time series, axis label).
RUN_PANELS: tuple[tuple[str, str], ...] = (
    ("vx", "vehicle speed $v_x$ (m/s)"),
    ("wheel_speed", r"wheel speed $r_e\Omega$ (m/s)"),
    ("slip", "practical slip (-)"),
    ("brake_torque", "brake torque $M_b$ (N m)"),
    ("decel", "deceleration $-dv_x/dt$ (m/s$^2$)"),
)

#: Colour of the ideal reference (d_ideal) in every chart.
IDEAL_COLOR = "black"
#: Axis limits of the bar charts: a comfort stop at 0.3 g on dry asphalt has d / d_ideal of
#: about 4; an adhesion utilisation much above 1 is not physical (z_AL cannot beat k_M by much).
RATIO_AXIS_MAX = 6.0
ADHESION_AXIS_MAX = 1.5


def _axis_limit(values: np.ndarray, cap: float) -> float | None:
    """``cap`` if some finite value exceeds it, else None (matplotlib's own limits)."""
    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    return cap if finite.size and float(np.max(finite)) > cap else None


def controller_colors(controllers: Sequence[str]) -> dict[str, str]:
    """A fixed colour per controller (matplotlib's ``tab10`` cycle in the given order)."""
    cycle = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
             "#bcbd22", "#17becf"]
    return {c: cycle[i % len(cycle)] for i, c in enumerate(controllers)}


def _series(bundle: Any, key: str) -> list[tuple[str, np.ndarray]]:
    if hasattr(bundle, "wheel_columns"):
        return bundle.wheel_columns(key)
    return [(key, np.asarray(bundle[key], dtype=float))]


def plot_scenario_runs(runs: Mapping[str, Any], *, title: str | None = None,
                       colors: Mapping[str, str] | None = None) -> Figure:
    """Every controller's run of one scenario overlaid, five panels against time.

    1. vehicle speed ``vx`` (m/s); 2. wheel circumferential speed ``re*Omega`` (m/s);
    3. practical slip (-); 4. applied brake torque (N m); 5. deceleration ``-dvx/dt``
    (m/s^2) with the pedal's request (dashed, black).

    Parameters
    ----------
    runs : Mapping[str, SeriesBundle]
        Controller name -> time series (:class:`flatbrake.experiments.compare.SeriesBundle`, or
        any mapping of column name -> array with ``t``, ``vx``, ``wheel_speed``, ``slip``,
        ``brake_torque``, ``decel``, ``decel_request``). Several wheels: one line per
        wheel column (``slip_front``, ...).
    title : str, optional
        Figure title.
    colors : Mapping[str, str], optional
        Colour per controller; default :func:`controller_colors`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    colors = dict(colors) if colors is not None else controller_colors(list(runs))
    fig = Figure(figsize=(11.0, 10.5), layout="constrained")
    axes = fig.subplots(len(RUN_PANELS), 1, sharex=True)
    request_drawn = False
    for name, bundle in runs.items():
        t = _series(bundle, "t")[0][1]
        for ax, (key, _) in zip(axes, RUN_PANELS, strict=True):
            for col, y in _series(bundle, key):
                label = name if col == key else f"{name} ({col[len(key) + 1:]})"
                ax.plot(t, y, color=colors.get(name), linewidth=1.0, label=label)
        if not request_drawn:
            axes[-1].plot(t, _series(bundle, "decel_request")[0][1], color="black", linestyle="--",
                          linewidth=1.0, label="pedal request")
            request_drawn = True
    for ax, (key, label) in zip(axes, RUN_PANELS, strict=True):
        ax.set_ylabel(label, fontsize="small")
        ax.grid(True, alpha=0.3)
        if key == "slip":
            ax.set_ylim(-0.05, 1.05)
    axes[-1].set_xlabel("time (s)")
    # one legend beside the panels: inside, it would hide the lines of some panel
    handles, labels = axes[0].get_legend_handles_labels()
    req_handles, req_labels = axes[-1].get_legend_handles_labels()
    handles += [h for h, lab in zip(req_handles, req_labels, strict=True) if lab == "pedal request"]
    labels += [lab for lab in req_labels if lab == "pedal request"]
    fig.legend(handles, labels, loc="outside right upper", fontsize="small")
    if title:
        fig.suptitle(title)
    return fig


def plot_metric_bars(scenarios: Sequence[str], controllers: Sequence[str], values: np.ndarray, *,
                     xlabel: str, title: str | None = None,
                     references: Sequence[tuple[float, str]] = (),
                     colors: Mapping[str, str] | None = None, x_max: float | None = None) -> Figure:
    """Grouped horizontal bars: one group per scenario, one bar per controller.

    Parameters
    ----------
    scenarios, controllers : sequence of str
        Group and bar names.
    values : ndarray, shape (len(scenarios), len(controllers))
        The metric; NaN = no value (failed run, metric not applicable): no bar, an ``x``
        at zero.
    xlabel : str
        Axis label with unit.
    title : str, optional
        Figure title.
    references : sequence of (float, str)
        Vertical reference lines ``(value, label)`` (e.g. ``(1.0, "ideal")``).
    colors : Mapping[str, str], optional
        Colour per controller; default :func:`controller_colors`.
    x_max : float, optional
        Axis limit; longer bars are cut there, marked ``>`` and labelled with their value,
        so that one absurd value does not flatten every other bar.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    values = np.asarray(values, dtype=float).reshape(len(scenarios), len(controllers))
    colors = dict(colors) if colors is not None else controller_colors(controllers)
    n_s, n_c = values.shape
    fig = Figure(figsize=(11.0, max(2.8, 1.2 + 0.32 * n_s * max(1.0, n_c / 3.0))), layout="constrained")
    ax = fig.subplots()
    height = 0.8 / max(n_c, 1)
    base = np.arange(n_s, dtype=float)
    for j, c in enumerate(controllers):
        y = base - 0.4 + height * (j + 0.5)
        v = values[:, j]
        ok = np.isfinite(v)
        shown = np.minimum(v, x_max) if x_max is not None else v
        ax.barh(y[ok], shown[ok], height=height, color=colors.get(c), label=c)
        if (~ok).any():
            ax.plot(np.zeros(int((~ok).sum())), y[~ok], linestyle="none", marker="x", color=colors.get(c))
        cut = ok & (v > shown)
        for yi, vi in zip(y[cut], v[cut], strict=True):
            ax.plot([x_max], [yi], linestyle="none", marker=">", color="black", markersize=4)
            ax.annotate(f"{vi:.3g}", (x_max, yi), xytext=(-4, 0), textcoords="offset points", ha="right",
                        va="center", fontsize="x-small", color="white")
    styles = ["-", "--", ":", "-."]
    for i, (x, label) in enumerate(references):
        ax.axvline(x, color=IDEAL_COLOR, linestyle=styles[i % len(styles)], linewidth=1.2, label=label)
    if x_max is not None:
        ax.set_xlim(0.0, x_max)
    ax.set_yticks(base, list(scenarios), fontsize="small")
    ax.invert_yaxis()
    ax.set_xlabel(xlabel)
    ax.grid(True, axis="x", alpha=0.3)
    # outside the axes: with many scenarios any inside corner covers bars
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    if title:
        ax.set_title(title)
    return fig


def plot_ratio_bars(cmp: Any, *, colors: Mapping[str, str] | None = None) -> Figure:
    """Stopping distance over ``d_ideal`` per scenario and controller; the ideal is the line at 1."""
    return plot_metric_bars(cmp.suite.names, cmp.controllers, cmp.metric("distance_ratio"),
                            xlabel="stopping distance / d_ideal (-)", title="Stopping distance ratio",
                            references=[(1.0, "ideal (d_ideal)")], colors=colors,
                            x_max=_axis_limit(cmp.metric("distance_ratio"), RATIO_AXIS_MAX))


def plot_adhesion_bars(cmp: Any, *, colors: Mapping[str, str] | None = None) -> Figure:
    """Adhesion utilisation ``epsilon = z_AL/k_M`` (UN R13-H) per scenario and controller.

    Lines at 0.75 (the regulation's minimum) and 1 (``k_M``, the best constant-torque stop).
    """
    return plot_metric_bars(cmp.suite.names, cmp.controllers, cmp.metric("adhesion_utilisation"),
                            xlabel=r"adhesion utilisation $\epsilon = z_{AL}/k_M$ (-)",
                            title="Adhesion utilisation (UN R13-H Annex 6)",
                            references=[(0.75, "R13-H minimum 0.75"), (1.0, "k_M")], colors=colors,
                            x_max=_axis_limit(cmp.metric("adhesion_utilisation"), ADHESION_AXIS_MAX))
