"""Figures of a simulation run. matplotlib is imported lazily; figures use no pyplot state.

The run figure is drawn for speed: fixed margins instead of a layout engine, legends at a
fixed corner, and each series thinned to at most two points (its minimum and maximum) per
pixel column of the saved image (:func:`decimate`), which looks the same as all of them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["decimate", "plot_result"]

#: Figure size (in) and the resolution the run figure is saved with (``plots.png``).
FIG_SIZE = (9.0, 8.0)
DPI = 120


def decimate(t: np.ndarray, columns: list[np.ndarray], width: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Thin series over a common time axis to about ``width`` buckets, keeping each extreme.

    With at most ``2 width`` samples the input is returned as it is. Otherwise the samples
    are split into buckets of ``ceil(n / width)`` consecutive samples and, in each bucket,
    the samples where *any* column reaches its minimum or maximum are kept (in time order,
    plus the first and the last sample), so every drawn line keeps its envelope at pixel
    resolution.

    Returns
    -------
    (t, columns)
        The kept times and the same samples of every column.
    """
    n = len(t)
    if n <= 2 * width or not columns:
        return t, columns
    k = -(-n // width)
    rows = -(-n // k)
    base = np.arange(rows) * k
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    for c in columns:
        block = np.full(rows * k, np.nan)
        block[:n] = c
        block = block.reshape(rows, k)
        finite = np.isfinite(block)
        lo = np.where(finite, block, np.inf).argmin(axis=1)
        hi = np.where(finite, block, -np.inf).argmax(axis=1)
        keep[np.minimum(base + lo, n - 1)] = True
        keep[np.minimum(base + hi, n - 1)] = True
    return t[keep], [c[keep] for c in columns]


def plot_result(result: Any, *, title: str | None = None) -> Figure:
    """Four panels of one run against time.

    1. vehicle speed ``vx`` and wheel circumferential speed ``re*Omega`` (m/s);
    2. practical slip (-);
    3. applied and requested brake torque (N m);
    4. deceleration ``-dvx/dt`` and the pedal's requested deceleration (m/s^2).

    Parameters
    ----------
    result : SimulationResult
        The run (N wheels: one line per wheel, labelled by wheel name).
    title : str, optional
        Figure title; default: scenario and controller from ``result.meta``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    t = np.asarray(result.t, dtype=float)
    n = len(t)
    names = list(result.meta.get("wheel_names", ())) or ["wheel"]

    def wheel(key: str) -> list[np.ndarray]:
        return list(np.asarray(result.wheels[key], dtype=float).reshape(n, -1).T)

    def label(base: str, i: int) -> str:
        return base if len(names) == 1 else f"{base} ({names[i]})"

    # (panel, series, line style, colour, label) of every line, then thinned together
    lines: list[tuple[int, np.ndarray, str, str | None, str]] = [
        (0, np.asarray(result.vehicle["vx"], dtype=float), "-", "k", "vehicle speed $v_x$")]
    speed_label = r"wheel speed $r_e\Omega$"
    lines += [(0, c, "-", None, label(speed_label, i)) for i, c in enumerate(wheel("wheel_speed"))]
    lines += [(1, c, "-", None, label("practical slip", i)) for i, c in enumerate(wheel("slip"))]
    lines += [(2, c, "-", None, label("applied $M_b$", i)) for i, c in enumerate(wheel("brake_torque"))]
    if "torque_request" in result.wheels:
        lines += [(2, c, "--", None, label("requested", i)) for i, c in enumerate(wheel("torque_request"))]
    lines.append((3, np.asarray(result.vehicle["decel"], dtype=float), "-", None, "deceleration $-dv_x/dt$"))
    lines.append((3, np.asarray(result.vehicle["decel_request"], dtype=float), "--", "k", "pedal request"))
    td, cols = decimate(t, [c for _, c, _, _, _ in lines], int(FIG_SIZE[0] * DPI))

    fig = Figure(figsize=FIG_SIZE)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.06, top=0.95, hspace=0.12)
    ax = fig.subplots(4, 1, sharex=True)
    for (panel, _, style, colour, text), c in zip(lines, cols, strict=True):
        ax[panel].plot(td, c, linestyle=style, color=colour, label=text)
    ax[0].set_ylabel("speed (m/s)")
    ax[1].set_ylabel("slip (-)")
    ax[1].set_ylim(-0.05, 1.05)
    ax[2].set_ylabel("brake torque (N m)")
    ax[3].set_ylabel("deceleration (m/s$^2$)")
    ax[3].set_xlabel("time (s)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(loc="upper right", fontsize="small")
    if title is None:
        scen, ctrl = result.meta.get("scenario"), result.meta.get("controller")
        title = " - ".join(str(s) for s in (scen, ctrl) if s) or None
    if title:
        fig.suptitle(title)
    return fig
