"""Road surfaces of the scenario suite as lumped LuGre parameter sets.

Each surface is the lumped LuGre tyre (thesis §2.5, ``docs/tyre-lugre.md``) fitted to
the Burckhardt curve of the same name (:mod:`flatbrake.tyre.burckhardt`; dry asphalt, wet
asphalt, dry concrete, dry and wet cobblestone, snow, ice) over the reference speed range
:data:`SURFACE_FIT_SPEEDS` (10-30 m/s), with ``sigma0``, ``sigma1``, ``sigma2`` of set B
(:data:`~flatbrake.tyre.lugre.LUGRE_SET_B`; ``sigma2`` scaled with the surface's peak
friction, see :func:`surface_base`) and ``kappa = 1/L = 4 1/m`` held, so only the
Stribeck parameters ``mu_c, mu_s, v_s, alpha`` are fitted (:func:`flatbrake.tyre.fit.fit_lumped`).

The fitted numbers are stored in ``flatbrake/data/surfaces.toml`` so nothing is fitted at
import time; :func:`regenerate_surfaces` reproduces that file, and a test checks that it
still does. Burckhardt's curves are speed independent while the LuGre curve falls with
speed (the Stribeck function of ``k vx``), so the stored surfaces match the Burckhardt
peak near 10-15 m/s and have lower peaks at higher speeds; the residual of each fit is in
the file header (see ``docs/tyre-empirical.md``).
"""

from __future__ import annotations

import functools
import tomllib
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

from flatbrake.errors import ParameterError
from flatbrake.tyre.burckhardt import BURCKHARDT_SURFACES, SURFACE_DESCRIPTIONS
from flatbrake.tyre.fit import FitOptions, FitResult, burckhardt_target, fit_lumped
from flatbrake.tyre.lugre import LUGRE_SET_B, LuGreParams
from flatbrake.tyre.lugre_lumped import lumped_peak

__all__ = [
    "SURFACES",
    "SURFACE_BASE",
    "SURFACE_FIT_OPTIONS",
    "SURFACE_FIT_SPEEDS",
    "fit_surface",
    "regenerate_surfaces",
    "stored_surfaces",
    "surface_base",
    "surface_params",
    "surface_peaks",
    "surfaces_file",
]

#: Names of the built-in surfaces (the Burckhardt short names).
SURFACES: tuple[str, ...] = tuple(BURCKHARDT_SURFACES)
#: Speeds (m/s) at which each Burckhardt curve is fitted.
SURFACE_FIT_SPEEDS: tuple[float, ...] = (10.0, 15.0, 20.0, 25.0, 30.0)
#: Held parameters: set B (sigma0 = 181.54 1/m, sigma1 = 0.7 s/m, sigma2 = 0.0018 s/m), kappa = 1/L.
SURFACE_BASE: LuGreParams = LUGRE_SET_B.replace(kappa=1.0 / LUGRE_SET_B.length)
#: Fit settings: only the Stribeck parameters are free. A speed-independent curve cannot be
#: matched over a 3:1 speed range by the lumped model (RMS about 0.1 on dry asphalt), hence
#: the wide residual threshold.
SURFACE_FIT_OPTIONS: FitOptions = FitOptions(fit_ratio=False, fit_sigma2=False, max_rms=0.15)

_FILE = "surfaces.toml"


def surfaces_file() -> Path:
    """Path of the stored surface parameters (``flatbrake/data/surfaces.toml``)."""
    from importlib.resources import files

    return Path(str(files("flatbrake") / "data" / _FILE))


def fit_surface(name: str) -> FitResult:
    """Fit the lumped LuGre model to Burckhardt surface ``name`` (the stored recipe)."""
    if name not in BURCKHARDT_SURFACES:
        raise ParameterError(f"surface = {name!r} is not a built-in surface; known: {', '.join(SURFACES)}")
    target = burckhardt_target(name, SURFACE_FIT_SPEEDS, SURFACE_FIT_OPTIONS)
    return fit_lumped(target, surface_base(name), SURFACE_FIT_OPTIONS)


def surface_base(name: str) -> LuGreParams:
    """Held parameters of surface ``name``: set B with ``sigma2`` scaled by the surface's friction.

    The viscous term ``sigma2 vr`` of set B (0.0018 s/m) adds 0.054 to ``mu`` at a locked
    wheel at 30 m/s -- the whole friction of ice. It is a property of the rubber sliding
    on that surface, so it is scaled with the Burckhardt peak friction relative to dry
    asphalt, ``sigma2 = 0.0018 mu_peak(surface)/mu_peak(dry)``.
    """
    from flatbrake.tyre.burckhardt import burckhardt_peak

    ratio = burckhardt_peak(BURCKHARDT_SURFACES[name])[1] / burckhardt_peak(BURCKHARDT_SURFACES["dry"])[1]
    return SURFACE_BASE.replace(sigma2=SURFACE_BASE.sigma2 * ratio, c_x2=SURFACE_BASE.c_x2 * ratio)


def surface_peaks(params: LuGreParams,
                  speeds: tuple[float, ...] = (10.0, 20.0, 30.0)) -> list[tuple[float, float, float]]:
    """``(vx, slip, mu)`` of the steady friction peak of ``params`` at each speed (normalised load)."""
    out = []
    for v in speeds:
        peak = lumped_peak(params, v, 1.0)
        out.append((v, peak.slip, peak.mu))
    return out


def regenerate_surfaces(path: str | Path | None = None) -> str:
    """Re-run every surface fit and return the TOML text of ``surfaces.toml``.

    Parameters
    ----------
    path : path, optional
        Where to write the text (e.g. :func:`surfaces_file` to update the package data);
        nothing is written when omitted.
    """
    from flatbrake.io.toml_write import format_key, format_value

    head = [
        "# flatbrake built-in road surfaces: lumped LuGre parameters (thesis 2.5, 2.5.5).",
        "# GENERATED by flatbrake.tyre.surfaces.regenerate_surfaces(); do not edit by hand.",
        "# Each surface: the lumped LuGre steady state fitted by least squares to the Burckhardt",
        "# curve of the same name (Burckhardt 1993, via Kiencke & Nielsen) on slips "
        f"{SURFACE_FIT_OPTIONS.slip_min:g}..{SURFACE_FIT_OPTIONS.slip_max:g}",
        f"# ({SURFACE_FIT_OPTIONS.n_slip} points) at vx = "
        f"{', '.join(f'{v:g}' for v in SURFACE_FIT_SPEEDS)} m/s.",
        "# Held: sigma0, sigma1 of set B, kappa = 1/L = 4 1/m, sigma2 of set B scaled by the surface's",
        "# Burckhardt peak friction relative to dry asphalt; fitted: mu_c, mu_s, v_s, alpha.",
        "# rms/max_abs: residual in mu over all fit points. Peaks: steady-state peak mu @ slip.",
    ]
    body: list[str] = []
    for name in SURFACES:
        res = fit_surface(name)
        b = BURCKHARDT_SURFACES[name]
        peaks = surface_peaks(res.params)
        head.append(f"#   {name:10s} rms {res.rms:.4f}  Burckhardt peak {res.peaks[0].target_mu:.3f} @ "
                    f"{res.peaks[0].target_slip:.3f};  LuGre " +
                    ", ".join(f"{v:g} m/s {m:.3f} @ {k:.3f}" for v, k, m in peaks))
        body += [
            "",
            f"[surfaces.{format_key(name)}]",
            f"description = {format_value(SURFACE_DESCRIPTIONS[name])}",
            f"burckhardt = {format_value([b.c1, b.c2, b.c3])}",
            f"rms = {format_value(res.rms)}",
            f"max_abs = {format_value(res.max_abs)}",
            f"[surfaces.{format_key(name)}.lugre]",
        ]
        body += [f"{format_key(k)} = {format_value(v)}" for k, v in res.params.to_dict().items()]
    text = "\n".join(head + body) + "\n"
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text


@functools.cache
def stored_surfaces() -> Mapping[str, LuGreParams]:
    """All stored surfaces, read once from ``surfaces.toml``."""
    data = tomllib.loads(surfaces_file().read_text(encoding="utf-8"))
    out = {name: LuGreParams.from_dict(entry["lugre"], where=f"surfaces.{name}.lugre")
           for name, entry in data["surfaces"].items()}
    return MappingProxyType(out)


def surface_params(name: str) -> LuGreParams:
    """Lumped LuGre parameters of built-in surface ``name`` (``dry``, ``wet``, ``snow``, ``ice``, ...).

    Raises
    ------
    ParameterError
        For an unknown name; the message lists the known ones.
    """
    surfaces = stored_surfaces()
    try:
        return surfaces[name]
    except KeyError:
        known = ", ".join(surfaces)
        raise ParameterError(f"surface = {name!r} is not a built-in surface; known: {known}") from None
