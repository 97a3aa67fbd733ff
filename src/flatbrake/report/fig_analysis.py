"""Figures of the local analysis: eigenvalues against slip, minimal gains and actuator limits.

Built from :mod:`flatbrake.analysis.stability` and :mod:`flatbrake.analysis.gains`; every
function returns a :class:`matplotlib.figure.Figure` made without pyplot (matplotlib is
imported only when a figure is built). Defaults: the built-in surfaces
(:func:`flatbrake.tyre.surfaces.surface_params`) on the default quarter car.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from flatbrake.analysis.gains import gain_interval, inner_loop
from flatbrake.analysis.linearise import PlantSpec
from flatbrake.analysis.stability import k_min_p, peak_slip, stability_grid
from flatbrake.vehicle.params import ActuatorParams

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["DEFAULT_ACTUATORS", "DEFAULT_GAIN", "fig_eigenvalues_vs_slip", "fig_gain_limits"]

#: Inner-loop gain of the closed-loop curves (N m s/rad); see ``docs/analysis.md``.
DEFAULT_GAIN: float = 30.0

#: Actuators whose upper gain limits :func:`fig_gain_limits` draws (typical values of ``docs/plants.md`` §4).
DEFAULT_ACTUATORS: Mapping[str, ActuatorParams] = {
    "EMB lag 7 ms": ActuatorParams(kind="lag", tau=0.007, delay=0.002),
    "hydraulic 15 Hz + 5 ms": ActuatorParams(kind="hydraulic", delay=0.005),
    "lag 30 ms + 10 ms": ActuatorParams(kind="lag", tau=0.03, delay=0.01),
}

_SLIPS = np.linspace(0.005, 0.995, 199)


def fig_eigenvalues_vs_slip(surface: str = "dry", speeds: Sequence[float] = (10.0, 20.0, 30.0),
                            kp: float = DEFAULT_GAIN, slips: Sequence[float] | None = None) -> Figure:
    """Real parts of the frozen-speed eigenvalues against slip, open loop and with the P inner loop.

    Left: the wheel-speed mode (largest real part); it crosses zero at the friction peak
    (dotted lines) in open loop and stays negative with ``kp`` above ``K_min``. Right: the
    tyre (deformation) mode. Symmetric-log axes: the modes span 0.01-10 000 1/s.

    Parameters
    ----------
    surface : str
        Built-in surface.
    speeds : sequence of float
        Vehicle speeds (m/s).
    kp : float
        Proportional inner-loop gain (N m s/rad).
    slips : sequence of float, optional
        Practical slips in (0, 1) (default: 199 points from 0.005 to 0.995).
    """
    from matplotlib.figure import Figure

    plant = PlantSpec.for_surface(surface)
    k = _SLIPS if slips is None else np.asarray(slips, dtype=float)
    grid = stability_grid(plant, speeds, k, kp)
    fig = Figure(figsize=(10.0, 4.4), layout="constrained")
    ax_w, ax_t = fig.subplots(1, 2)
    for i, vx in enumerate(grid.speeds):
        (line,) = ax_w.plot(k, grid.open_loop[i, :, 0].real, "--", label=f"open, {vx:g} m/s")
        ax_w.plot(k, grid.closed_loop[i, :, 0].real, "-", color=line.get_color(),
                  label=f"K = {kp:g}, {vx:g} m/s")
        ax_w.axvline(grid.peak_slip[i], color=line.get_color(), linestyle=":", linewidth=1.0)
        ax_t.plot(k, grid.open_loop[i, :, -1].real, "--", color=line.get_color())
        ax_t.plot(k, grid.closed_loop[i, :, -1].real, "-", color=line.get_color(), label=f"{vx:g} m/s")
    ax_w.axhline(0.0, color="k", linewidth=0.8)
    for ax in (ax_w, ax_t):
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_xlabel(r"practical slip $\kappa_x$ (-)")
        ax.grid(True, alpha=0.3)
    ax_w.set_ylabel(r"Re $\lambda$, wheel-speed mode (1/s)")
    ax_t.set_ylabel(r"Re $\lambda$, tyre mode (1/s)")
    ax_w.set_title(f"{surface}: wheel mode, open (--) / inner loop (-); peaks dotted")
    ax_t.set_title("tyre deformation mode")
    ax_w.legend(fontsize=7, ncol=2)
    ax_t.legend(fontsize=7)
    return fig


def fig_gain_limits(surfaces: Sequence[str] = ("dry", "wet", "snow", "ice"), vx: float = 20.0,
                    actuators: Mapping[str, ActuatorParams] = DEFAULT_ACTUATORS,
                    slips: Sequence[float] | None = None) -> Figure:
    """Minimal inner-loop gain against slip per surface, with the actuators' upper limits.

    ``K_min = max(0, -re^2 dF_ss/dvr)`` (frozen speed, P loop) is zero before the peak and
    positive beyond it; the horizontal lines are ``K_max`` of each actuator at the peak of
    the first surface (they barely depend on the surface: the actuator sets them).

    Parameters
    ----------
    surfaces : sequence of str
        Built-in surfaces.
    vx : float
        Vehicle speed (m/s).
    actuators : mapping of label to ActuatorParams
        Actuators whose ``K_max`` is drawn.
    slips : sequence of float, optional
        Practical slips in (0, 1).
    """
    from matplotlib.figure import Figure

    k = _SLIPS if slips is None else np.asarray(slips, dtype=float)
    fig = Figure(figsize=(6.8, 4.6), layout="constrained")
    ax = fig.add_subplot()
    for name in surfaces:
        plant = PlantSpec.for_surface(name)
        kmin = k_min_p(plant, vx, k)
        ax.plot(k, np.where(kmin > 0.0, kmin, np.nan), label=f"K_min {name}")
    ref = PlantSpec.for_surface(surfaces[0])
    k_peak = min(peak_slip(ref, vx), 1.0 - 1e-6)
    for i, (label, act) in enumerate(actuators.items()):
        k_max = gain_interval(inner_loop(ref, vx, k_peak, act)).k_max
        if np.isfinite(k_max):
            ax.axhline(k_max, linestyle="--", linewidth=1.0, color="0.3")
            # staggered so that close limits stay readable
            ax.annotate(f"K_max {label}: {k_max:.0f}", (0.02 + 0.34 * (i % 3), k_max),
                        xycoords=("axes fraction", "data"),
                        xytext=(0, 3), textcoords="offset points", fontsize=7)
    ax.set_yscale("log")
    ax.set_xlabel(r"practical slip $\kappa_x$ (-)")
    ax.set_ylabel(r"inner-loop gain $K_p$ (N m s/rad)")
    ax.set_title(f"Admissible P gains at {vx:g} m/s: K_min (surfaces), K_max (actuators)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    return fig
