"""Figures of the LuGre tyre models: steady states per speed, profiles, lumped vs distributed, hysteresis.

Every function computes its data from :mod:`flatbrake.tyre.lugre_point`,
:mod:`~flatbrake.tyre.lugre_distributed` and :mod:`~flatbrake.tyre.lugre_lumped` and returns
a :class:`matplotlib.figure.Figure` made without pyplot (headless-safe; matplotlib is
imported only when a figure is built). Defaults: set B (``docs/tyre-lugre.md``,
"Reference parameter sets") and the wheel load :data:`FIG_FN`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from flatbrake.tyre.lugre import LUGRE_SET_B, LuGreParams
from flatbrake.tyre.lugre_distributed import (
    distributed_curve,
    distributed_steady_profile,
    load_density,
    sliding_limit,
)
from flatbrake.tyre.lugre_lumped import kappa_equivalent, kappa_equivalent_limits, lumped_curve, lumped_peak
from flatbrake.tyre.lugre_point import displacement_response, triangle_displacement

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "FIG_FN",
    "HYSTERESIS_PARAMS",
    "fig_distributed_profiles",
    "fig_lugre_steady_speeds",
    "fig_lumped_vs_distributed",
    "fig_point_hysteresis",
]

#: Wheel load of the figures (N), a passenger-car corner of about 408 kg.
FIG_FN: float = 4000.0

#: Point-friction parameters of :func:`fig_point_hysteresis`: the Fig. 2.8 stiffness
#: (sigma0 = 50 1/m, mu_c = 1) with a Stribeck peak mu_s = 1.5 at v_s = 0.5 m/s, so that the
#: §2.3.4 option has something to act on; no damping, no viscous friction.
HYSTERESIS_PARAMS = LuGreParams(sigma0=50.0, sigma1=0.0, sigma2=0.0, mu_c=1.0, mu_s=1.5, v_s=0.5, alpha=1.0)

_SLIPS = np.linspace(0.0, 1.0, 401)


def fig_lugre_steady_speeds(
    params: LuGreParams = LUGRE_SET_B, speeds: tuple[float, ...] = (5.0, 10.0, 20.0, 30.0),
    fn: float = FIG_FN,
) -> Figure:
    """Lumped LuGre steady state ``Fb/Fn`` against practical slip at several speeds, peaks marked.

    With set B and ``kappa = 1/L`` the peaks are about 1.12 at slip 0.26 (10 m/s), 1.05 at
    0.22 (20 m/s), 1.00 at 0.21 (30 m/s) (``docs/tyre-lugre.md``, "Reference parameter sets").

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    speeds : tuple of float
        Vehicle speeds (m/s).
    fn : float
        Normal load (N).
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.add_subplot()
    for vx in speeds:
        (line,) = ax.plot(_SLIPS, lumped_curve(params, _SLIPS, vx, fn) / fn, label=f"{vx:g} m/s")
        peak = lumped_peak(params, vx, fn)
        if peak.interior:
            ax.plot([peak.slip], [peak.mu], "o", color=line.get_color())
            ax.annotate(f"{peak.mu:.3f} @ {peak.slip:.3f}", (peak.slip, peak.mu), textcoords="offset points",
                        xytext=(6, 4), fontsize=8, color=line.get_color())
    ax.set_xlabel(r"practical slip $\kappa_x$ (-)")
    ax.set_ylabel(r"$F_b / F_n$ (-)")
    ax.set_title(rf"Lumped LuGre steady state, $\kappa$ = {params.kappa:g} 1/m")
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(bottom=0.0)
    ax.grid(True, alpha=0.3)
    ax.legend(title=r"$v_x$")
    return fig


def fig_distributed_profiles(
    params: LuGreParams = LUGRE_SET_B, slips: tuple[float, ...] = (0.01, 0.03, 0.1, 0.3),
    vx: float = 10.0, fn: float = FIG_FN,
) -> Figure:
    r"""Steady deformation profiles :math:`z(\xi)` of the distributed model at several slips.

    (a) Load-proportional stiffness: :math:`z(\xi)` is the same for uniform and parabolic
    load, approaching the sliding limit :math:`g(v_r)/\sigma_0` (dashed). (b) Constant shear
    stiffness :math:`c_{x0} = \sigma_0 F_n` under parabolic load (§2.4.3): the sliding limit
    is the parabola :math:`g f_n L/c_{x0}` (dashed), as in the brush model. (c) Shear force
    per unit length :math:`f_n \sigma_0 z` of (a) for both load distributions.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters (load-proportional variant is used for (a), (c)).
    slips : tuple of float
        Practical slips.
    vx : float
        Speed (m/s).
    fn : float
        Normal load (N).
    """
    from matplotlib.figure import Figure

    load_p = params.replace(stiffness="load")
    s0, _, _ = load_p.effective(fn)
    const_p = params.replace(stiffness="constant", c_x0=s0 * fn)
    xi = np.linspace(0.0, params.length, 301)
    mm = 1e3
    fig = Figure(figsize=(11.0, 3.8), layout="constrained")
    ax_a, ax_b, ax_c = fig.subplots(1, 3)
    for k in slips:
        vr = k * vx
        z = distributed_steady_profile(load_p, xi, k, vx, fn)
        (line,) = ax_a.plot(xi * mm, z * mm, label=f"{k:g}")
        ax_a.plot(xi * mm, sliding_limit(load_p, xi, vr, fn) * mm, "--", color=line.get_color(), lw=0.8)
        zc = distributed_steady_profile(const_p, xi, k, vx, fn, "parabolic")
        ax_b.plot(xi * mm, zc * mm, color=line.get_color(), label=f"{k:g}")
        ax_b.plot(xi * mm, sliding_limit(const_p, xi, vr, fn, "parabolic") * mm, "--", color=line.get_color(),
                  lw=0.8)
        for load, style in (("uniform", "-"), ("parabolic", ":")):
            q = load_density(xi, params.length, fn, load) * s0 * z
            ax_c.plot(xi * mm, q * 1e-3, style, color=line.get_color())
    ax_a.set_title("(a) load-proportional stiffness, any load", fontsize=9)
    ax_b.set_title("(b) constant shear stiffness, parabolic load", fontsize=9)
    ax_c.set_title("(c) force density of (a); dotted: parabolic load", fontsize=9)
    for ax in (ax_a, ax_b):
        ax.set_ylabel(r"deformation $z$ (mm)")
    ax_c.set_ylabel(r"$f_n \sigma_0 z$ (kN/m)")
    for ax in (ax_a, ax_b, ax_c):
        ax.set_xlabel(r"position in contact $\xi$ from leading edge (mm)")
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, params.length * mm)
        ax.set_ylim(bottom=0.0)
    ax_a.legend(title=rf"$\kappa_x$ at $v_x$ = {vx:g} m/s", fontsize=8, title_fontsize=8, loc="lower right")
    fig.suptitle("Distributed LuGre steady deformation; dashed: sliding limit", fontsize=10)
    return fig


def fig_lumped_vs_distributed(
    params: LuGreParams = LUGRE_SET_B, vx: float = 10.0, fn: float = FIG_FN,
) -> Figure:
    r"""Lumped against distributed steady states, and the equivalent convection :math:`\kappa(\kappa_x)`.

    (a) :math:`F_b/F_n` of the distributed model (uniform and parabolic load) and of the
    lumped model with :math:`\kappa = 1/L` and :math:`2/L`. (b) :math:`\kappa L` that makes
    the lumped steady state equal to the distributed one at each slip, with the limits 2
    (small slip) and 1 (uniform load, large slip); parabolic load tends to 0.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    vx : float
        Speed (m/s).
    fn : float
        Normal load (N).
    """
    from matplotlib.figure import Figure

    length = params.length
    fig = Figure(figsize=(10.0, 4.2), layout="constrained")
    ax_f, ax_k = fig.subplots(1, 2)
    for load, style in (("uniform", "-"), ("parabolic", "-.")):
        ax_f.plot(_SLIPS, distributed_curve(params, _SLIPS, vx, fn, load) / fn, style, color="k",
                  label=f"distributed, {load} load")
    for factor, color in ((1.0, "C0"), (2.0, "C1")):
        lumped = lumped_curve(params.replace(kappa=factor / length), _SLIPS, vx, fn) / fn
        ax_f.plot(_SLIPS, lumped, "--", color=color, label=rf"lumped, $\kappa$ = {factor:g}/L")
    ax_f.set_xlabel(r"practical slip $\kappa_x$ (-)")
    ax_f.set_ylabel(r"$F_b / F_n$ (-)")
    ax_f.set_title(rf"Steady state at $v_x$ = {vx:g} m/s")
    ax_f.set_xlim(0.0, 1.0)
    ax_f.set_ylim(bottom=0.0)
    ax_f.legend(fontsize=8)
    k = np.linspace(1e-4, 1.0, 400)
    cases = (("uniform", "load", "-", "uniform load"), ("parabolic", "load", "-.", "parabolic load"),
             ("parabolic", "constant", ":", "parabolic load, constant stiffness"))
    for load, stiffness, style, label in cases:
        p = params.replace(stiffness=stiffness, c_x0=params.effective(fn)[0] * fn)
        ax_k.plot(k, kappa_equivalent(p, k, vx, fn, load) * length, style, color="k", label=label)
    small, large = kappa_equivalent_limits(length, "uniform")
    for level, text in ((small * length, "2/L"), (large * length, "1/L")):
        ax_k.axhline(level, color="0.5", lw=0.8)
        ax_k.annotate(text, (1.0, level), xytext=(-24, 3), textcoords="offset points", fontsize=8)
    ax_k.set_xlabel(r"practical slip $\kappa_x$ (-)")
    ax_k.set_ylabel(r"equivalent convection $\kappa L$ (-)")
    ax_k.set_title(r"$\kappa$ equating lumped and distributed steady states")
    ax_k.set_xlim(0.0, 1.0)
    ax_k.set_ylim(0.0, 2.2)
    ax_k.legend(fontsize=8)
    for ax in (ax_f, ax_k):
        ax.grid(True, alpha=0.3)
    return fig


def fig_point_hysteresis(
    params: LuGreParams = HYSTERESIS_PARAMS, stroke: float = 0.12, speed: float = 1.0, cycles: float = 1.5,
) -> Figure:
    r"""Point LuGre under an alternating displacement: histories and the hysteresis loop :math:`z(x_r)`.

    The Stribeck function is evaluated at ``vr`` (standard LuGre, solid) and at the bristle
    sliding speed (§2.3.4, dashed); Dahl friction (``mu_s = mu_c``, dotted) for reference.
    All loops start with slope 1 and saturate at :math:`\pm g/\sigma_0`.

    Parameters
    ----------
    params : LuGreParams
        Friction parameters (the ``sliding_speed`` field is overridden per curve).
    stroke : float
        Peak-to-peak displacement (m).
    speed : float
        Magnitude of the relative velocity (m/s).
    cycles : float
        Full cycles after the first quarter stroke.
    """
    from matplotlib.figure import Figure

    t, xr = triangle_displacement(stroke, speed, cycles)
    fig = Figure(figsize=(11.5, 4.2), layout="constrained")
    gs = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.3))
    ax_x = fig.add_subplot(gs[0, 0])
    ax_v = fig.add_subplot(gs[1, 0], sharex=ax_x)
    ax_z = fig.add_subplot(gs[:, 1])
    cases = (
        (params.replace(mu_s=params.mu_c), ":", "Dahl ($\\mu_s = \\mu_c$)"),
        (params.replace(sliding_speed="slip"), "-", r"LuGre, $g(v_r)$"),
        (params.replace(sliding_speed="bristle"), "--", r"LuGre, $g$(bristle sliding speed)"),
    )
    res = None
    mm = 1e3
    for p, style, label in cases:
        res = displacement_response(p, t, xr, 1.0)
        ax_z.plot(xr * mm, res.z * mm, style, label=label)
    assert res is not None
    ax_x.plot(t, xr * mm, color="k")
    ax_v.step(t, res.vr, where="pre", color="k")
    ax_x.set_ylabel(r"$x_r$ (mm)")
    ax_v.set_ylabel(r"$v_r$ (m/s)")
    ax_v.set_xlabel("time (s)")
    ax_x.set_title("imposed motion")
    zs = params.stribeck(speed) / params.sigma0
    for level in (zs, -zs):
        ax_z.axhline(level * mm, color="0.5", lw=0.8)
    ax_z.annotate(r"$\pm g(v_r)/\sigma_0$", (xr.min() * mm, zs * mm), xytext=(2, 3),
                  textcoords="offset points", fontsize=8)
    span = np.array([-0.5, 0.5]) * zs
    ax_z.plot(span * mm, span * mm, color="0.6", lw=0.8, label="slope 1")
    ax_z.set_xlabel(r"relative displacement $x_r$ (mm)")
    ax_z.set_ylabel(r"deformation $z$ (mm)")
    ax_z.set_title(rf"Point LuGre hysteresis, $\sigma_0$ = {params.sigma0:g} 1/m")
    ax_z.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    for ax in (ax_x, ax_v, ax_z):
        ax.grid(True, alpha=0.3)
    return fig
