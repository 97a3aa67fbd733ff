r"""Lumped LuGre parameters from a stationary characteristic (thesis §2.5.5, ``docs/tyre-lugre.md``).

The steady state of the lumped LuGre tyre at practical slip ``k`` and speed ``vx`` is

.. math::
    \mu_{ss}(k, v_x) = \frac{k}{k / g(k v_x) + r (1 - k)} + \sigma_2 k v_x,
    \qquad r = \kappa / \sigma_0,

with the Stribeck function :math:`g(v) = \mu_c + (\mu_s - \mu_c) e^{-|v/v_s|^\alpha}`. The
steady state depends on :math:`\sigma_0` and :math:`\kappa` only through their ratio
``r``; one of them is held at the base value and the ratio is fitted (or both are held,
e.g. for the road surfaces). :math:`\sigma_1` does not enter the steady state and keeps
its base value.

A target is a set of points ``(k_i, vx_i, mu_i)``: an empirical curve (Burckhardt, Magic
Formula) sampled on a slip grid at each fit speed, or CSV data. The fit minimises

.. math:: \sum_i \left(\mu_{ss}(k_i, v_{x,i}; \theta) - \mu_i\right)^2

over :math:`\theta = (\mu_c, \mu_s, v_s, \alpha[, r][, \sigma_2])` with
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds; positive parameters
in logarithmic coordinates). Burckhardt's and the Magic Formula's curves do not depend on
speed while the LuGre curve does (through ``g(k vx)``), so fitting at one speed matches
that speed best and fitting over several speeds gives a compromise; the choice of speeds
is the user's. With a single speed, ``v_s`` and ``alpha`` are poorly separated.

A fit that does not converge, or whose RMS residual (in mu) exceeds
``FitOptions.max_rms``, raises :class:`~flatbrake.errors.FitError`; the exception carries
the (rejected) :class:`FitResult` as ``exc.result`` for inspection.
"""

from __future__ import annotations

import csv
import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flatbrake.errors import FitError, ParameterError, ScenarioError
from flatbrake.params import Params, choice, param
from flatbrake.tyre.lugre import LUGRE_SET_B, LuGreParams, lumped_steady_force_per_load
from flatbrake.tyre.lugre_lumped import lumped_peak
from flatbrake.tyre.peak import steady_peak

__all__ = [
    "DEFAULT_FIT_SPEEDS",
    "FitOptions",
    "FitResult",
    "FitTarget",
    "SpeedPeak",
    "burckhardt_target",
    "csv_target",
    "fit_from_target",
    "fit_lumped",
    "load_lugre_toml",
    "magic_formula_target",
]

#: Speeds (m/s) at which an empirical curve is fitted unless the caller says otherwise.
DEFAULT_FIT_SPEEDS: tuple[float, ...] = (10.0, 20.0, 30.0)

# (lower, upper) bounds of the fitted quantities; positive ones are fitted as logarithms.
_BOUNDS: dict[str, tuple[float, float]] = {
    "mu_c": (1e-3, 5.0),
    "mu_s": (1e-3, 5.0),
    "v_s": (1e-2, 200.0),
    "alpha": (0.05, 5.0),
    "ratio": (1e-5, 1.0),
    "sigma2": (0.0, 0.05),
}
_LOG = ("mu_c", "mu_s", "v_s", "alpha", "ratio")


@dataclass(frozen=True)
class FitOptions(Params):
    """Settings of the lumped-LuGre fit.

    The default ``max_rms = 0.12`` accepts the structural mismatch of a speed-independent
    curve fitted over 10-30 m/s (RMS 0.06-0.10 for Burckhardt's dry/wet asphalt, concrete and dry
    cobblestone curves and the sample Magic Formula; below 0.01 at a single speed) and rejects targets
    the model cannot follow at all (random data: about 0.4).
    """

    label = "fit"

    fit_ratio: bool = field(default=True, metadata={
        "doc": "fit kappa/sigma0 (else both keep the base values)"})
    hold: str = choice("kappa", ("kappa", "sigma0"),
                       doc="which of kappa, sigma0 keeps its base value when the ratio is fitted")
    fit_sigma2: bool = field(default=False, metadata={"doc": "also fit the viscous term sigma2"})
    max_rms: float = param(0.12, unit="-", lo=0.0, lo_open=True,
                           doc="largest accepted RMS residual in mu; larger raises FitError")
    n_slip: int = param(100, unit="-", lo=5, hi=100000, doc="slip grid points per speed (curve targets)")
    slip_min: float = param(0.005, unit="-", lo=0.0, hi=1.0, doc="smallest slip of the grid")
    slip_max: float = param(1.0, unit="-", lo=0.0, lo_open=True, hi=1.0, doc="largest slip of the grid")
    max_nfev: int = param(3000, unit="-", lo=10, hi=10**7, doc="evaluation budget of least_squares")

    def check(self) -> None:
        if self.slip_min >= self.slip_max:
            raise ParameterError(
                f"fit.slip_min = {self.slip_min} must be below fit.slip_max = {self.slip_max}")


@dataclass(frozen=True)
class FitTarget:
    """Points ``(slip, vx, mu)`` of a stationary characteristic to fit.

    Attributes
    ----------
    name : str
        Description used in messages, TOML headers and plots.
    slip, vx, mu : ndarray
        Practical slip (-), speed (m/s) and ``Fb/Fn`` (-) of each point.
    curve : callable or None
        ``mu(slip)`` of a speed-independent empirical curve (for peaks and plots); None
        for data.
    peak : (float, float) or None
        ``(slip, mu)`` of the curve's peak when known in closed form; else it is searched
        on ``curve`` with :func:`~flatbrake.tyre.peak.steady_peak` (or taken as the largest
        data point per speed).
    """

    name: str
    slip: np.ndarray
    vx: np.ndarray
    mu: np.ndarray
    curve: Callable[[np.ndarray], np.ndarray] | None = None
    peak: tuple[float, float] | None = None

    @property
    def speeds(self) -> tuple[float, ...]:
        """Distinct speeds of the points (m/s), ascending."""
        return tuple(float(v) for v in np.unique(self.vx))


@dataclass(frozen=True)
class SpeedPeak:
    """Friction peak of target and fit at one speed."""

    vx: float
    target_mu: float
    target_slip: float
    fitted_mu: float
    fitted_slip: float


@dataclass(frozen=True)
class FitResult:
    """Outcome of :func:`fit_lumped`.

    Attributes
    ----------
    params : LuGreParams
        Fitted parameters (unfitted ones from the base set).
    target : FitTarget
        What was fitted.
    fitted : tuple of str
        Names of the fitted quantities (``ratio`` is ``kappa/sigma0``).
    held : str
        Which of ``sigma0``/``kappa`` kept its base value (``"both"`` if the ratio was fixed).
    rms, max_abs : float
        RMS and largest absolute residual in mu.
    peaks : tuple of SpeedPeak
        Per target speed, the peak of target and fit.
    success : bool
        Converged and within ``max_rms``.
    message : str
        Solver message.
    nfev : int
        Residual evaluations.
    max_rms : float
        The threshold applied.
    """

    params: LuGreParams
    target: FitTarget
    fitted: tuple[str, ...]
    held: str
    rms: float
    max_abs: float
    peaks: tuple[SpeedPeak, ...]
    success: bool
    message: str
    nfev: int
    max_rms: float

    def fitted_mu(self, slip: Any, vx: Any) -> Any:
        """Steady ``Fb/Fn`` of the fitted lumped model at practical slip and speed."""
        return _steady_mu(self.params, slip, vx)

    def summary_lines(self) -> list[str]:
        """Human-readable summary: target, residual, per-speed peaks, parameters."""
        p = self.params
        lines = [
            f"target: {self.target.name}",
            f"fitted: {', '.join(self.fitted)}; held: {self.held}",
            f"residual: RMS {self.rms:.4f}, max {self.max_abs:.4f} (mu); threshold {self.max_rms:g}; "
            f"{'accepted' if self.success else 'REJECTED'}",
            "peaks (vx m/s: target mu @ slip -> fitted mu @ slip):",
        ]
        for pk in self.peaks:
            lines.append(f"  {pk.vx:6.2f}: {pk.target_mu:.4f} @ {pk.target_slip:.3f} -> "
                         f"{pk.fitted_mu:.4f} @ {pk.fitted_slip:.3f}")
        lines.append(f"mu_c = {p.mu_c:.5g}, mu_s = {p.mu_s:.5g}, v_s = {p.v_s:.5g} m/s, "
                     f"alpha = {p.alpha:.5g}")
        lines.append(f"sigma0 = {p.sigma0:.5g} 1/m, kappa = {p.kappa:.5g} 1/m (kappa/sigma0 = "
                     f"{p.kappa / p.sigma0:.5g} m), sigma1 = {p.sigma1:.5g} s/m, sigma2 = {p.sigma2:.5g} s/m")
        return lines

    def to_toml(self) -> str:
        """A ``[tyre]`` table with every :class:`LuGreParams` field, headed by the fit summary.

        Read back with :func:`load_lugre_toml`.
        """
        from flatbrake.io.toml_write import format_key, format_value

        head = ["# flatbrake: lumped LuGre parameters fitted to a stationary characteristic (thesis 2.5.5)"]
        head += [f"# {line}" for line in self.summary_lines()]
        body = ["[tyre]"] + [f"{format_key(k)} = {format_value(v)}" for k, v in self.params.to_dict().items()]
        return "\n".join(head + body) + "\n"

    def write_toml(self, path: str | Path) -> None:
        """Write :meth:`to_toml` to ``path`` (nothing is written if formatting fails)."""
        text = self.to_toml()
        Path(path).write_text(text, encoding="utf-8")


def load_lugre_toml(path: str | Path) -> LuGreParams:
    """LuGre parameters from a fitted-parameter TOML file.

    The parameters are the ``[tyre]`` table (as written by :meth:`FitResult.to_toml`), a
    ``[lugre]`` table, or top-level keys.

    Raises
    ------
    ScenarioError
        If the file cannot be read or parsed (file named).
    ParameterError
        For unknown keys or out-of-range values (key named).
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot read LuGre parameter file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{p}: not valid TOML ({exc})") from None
    for table in ("tyre", "lugre"):
        if table in data:
            if not isinstance(data[table], dict):
                raise ScenarioError(f"{p}: [{table}] must be a table of LuGre parameters")
            return LuGreParams.from_dict(data[table], where=f"{p.name}:{table}")
    return LuGreParams.from_dict(data, where=p.name)


def _steady_mu(p: LuGreParams, slip: Any, vx: Any) -> Any:
    """Closed-form steady ``Fb/Fn`` of the lumped model (load-proportional stiffness, g(vr))."""
    return lumped_steady_force_per_load(slip, vx, p.sigma0, p.sigma2, p.kappa, p.mu_c, p.mu_s, p.v_s, p.alpha)


# -- targets --------------------------------------------------------------------------
def _check_speeds(speeds: Sequence[float]) -> np.ndarray:
    v = np.asarray(tuple(speeds), dtype=float)
    if v.size == 0 or np.any(~np.isfinite(v)) or np.any(v <= 0.0):
        raise ParameterError(f"speeds = {list(speeds)} m/s: give at least one speed, each in (0, inf)")
    return v


def _curve_target(name: str, mu: Callable[[np.ndarray], Any], speeds: Sequence[float],
                  options: FitOptions, peak: tuple[float, float] | None = None) -> FitTarget:
    v = _check_speeds(speeds)
    k = np.linspace(options.slip_min, options.slip_max, options.n_slip)
    kk, vv = np.meshgrid(k, v)
    return FitTarget(name, kk.ravel(), vv.ravel(), np.asarray(mu(kk.ravel()), dtype=float), mu, peak)


def burckhardt_target(surface: str | Any, speeds: Sequence[float] = DEFAULT_FIT_SPEEDS,
                      options: FitOptions | None = None) -> FitTarget:
    """Burckhardt curve of a named surface (or a ``BurckhardtParams``) at ``speeds``."""
    from flatbrake.tyre.burckhardt import (
        SURFACE_DESCRIPTIONS,
        burckhardt_mu,
        burckhardt_peak,
        burckhardt_surface,
    )

    if isinstance(surface, str):
        p = burckhardt_surface(surface)
        name = f"Burckhardt {SURFACE_DESCRIPTIONS[surface]} ({surface})"
    else:
        p = surface
        name = f"Burckhardt c1={p.c1:g}, c2={p.c2:g}, c3={p.c3:g}"
    return _curve_target(name, lambda k: burckhardt_mu(k, p), speeds, options or FitOptions(),
                         burckhardt_peak(p))


def magic_formula_target(tir: str | Path, fn: float | None = None,
                         speeds: Sequence[float] = DEFAULT_FIT_SPEEDS,
                         options: FitOptions | None = None) -> FitTarget:
    """Magic Formula ``Fb/Fn`` of a ``.tir`` file at load ``fn`` (default ``FNOMIN``)."""
    from flatbrake.tyre.magic_formula import MagicFormulaLongitudinal, magic_formula_curve
    from flatbrake.tyre.tir import read_tir

    mf = MagicFormulaLongitudinal.from_tir(read_tir(tir))
    load = mf.fnomin if fn is None else float(fn)
    if not (math.isfinite(load) and load > 0.0):
        raise ParameterError(f"fn = {fn} N is outside the allowed range (0, inf)")
    name = f"Magic Formula {Path(tir).name} (MF {mf.version}) at Fz = {load:g} N"
    return _curve_target(name, lambda k: magic_formula_curve(mf, k, load) / load, speeds,
                         options or FitOptions())


_SLIP_COLS = ("slip", "practical_slip", "kappa_x")
_MU_COLS = ("mu", "mu_x", "force_per_load")
_FORCE_COLS = ("brake_force_n", "force_n", "force", "fb")
_SPEED_COLS = ("vx", "vx_m_s", "speed", "speed_m_s")


def _pick(header: list[str], names: tuple[str, ...]) -> int | None:
    for n in names:
        if n in header:
            return header.index(n)
    return None


def csv_target(path: str | Path, speeds: Sequence[float] = DEFAULT_FIT_SPEEDS,
               fn: float | None = None) -> FitTarget:
    """Measured points from a CSV file with a header row.

    Columns (case-insensitive): the slip (``slip``, ``practical_slip`` or ``kappa_x``), and
    either ``mu`` or a brake force (``brake_force_n``, ``force_n``, ``force``, ``fb``; then
    ``fn`` is needed); optionally a speed (``vx``, ``vx_m_s``, ``speed``, ``speed_m_s``).
    Without a speed column every point is used at every one of ``speeds``. The output of
    ``flatbrake tyre curve`` is accepted as it is.

    Raises
    ------
    FitError
        If the file cannot be read, lacks the columns, holds non-numbers, slips outside
        ``[0, 1]``, non-positive speeds, or fewer than 6 points (file and line named).
    """
    p = Path(path)
    try:
        with p.open(newline="", encoding="utf-8") as fh:
            reader = csv.reader(fh)
            rows = [(reader.line_num, r) for r in reader if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise FitError(f"{p}: cannot read CSV ({exc})") from None
    if not rows:
        raise FitError(f"{p}: the CSV file is empty")
    first, head = rows[0]
    header = [c.strip().lower() for c in head]
    i_slip, i_mu, i_f, i_v = (_pick(header, c) for c in (_SLIP_COLS, _MU_COLS, _FORCE_COLS, _SPEED_COLS))
    if i_slip is None or (i_mu is None and i_f is None):
        raise FitError(f"{p}, line {first}: need a header with a slip column ({', '.join(_SLIP_COLS)}) and a "
                       f"mu ({', '.join(_MU_COLS)}) or force ({', '.join(_FORCE_COLS)}) column; got {head}")
    if i_mu is None and fn is None:
        raise FitError(f"{p}: the file gives forces ({header[i_f]}); the normal load fn is needed to "  # type: ignore[index]
                       "convert them to mu")
    if fn is not None and not (math.isfinite(fn) and fn > 0.0):
        raise ParameterError(f"fn = {fn} N is outside the allowed range (0, inf)")
    cols = [i_slip, i_mu if i_mu is not None else i_f] + ([i_v] if i_v is not None else [])
    data = []
    for n, row in rows[1:]:
        try:
            data.append([float(row[c]) for c in cols])  # type: ignore[index]
        except (ValueError, IndexError):
            raise FitError(f"{p}, line {n}: expected numbers in columns "
                           f"{', '.join(header[c] for c in cols)}, got {row}") from None  # type: ignore[index]
        if not all(math.isfinite(x) for x in data[-1]):
            raise FitError(f"{p}, line {n}: non-finite value in {row}")
        if not 0.0 <= data[-1][0] <= 1.0:
            raise FitError(f"{p}, line {n}: slip = {data[-1][0]} is outside [0, 1] (braking)")
        if i_v is not None and data[-1][2] <= 0.0:
            raise FitError(f"{p}, line {n}: speed = {data[-1][2]} m/s must be > 0")
    arr = np.array(data, dtype=float).reshape(-1, len(cols))
    if arr.shape[0] < 6:
        raise FitError(f"{p}: {arr.shape[0]} data points; at least 6 are needed to fit the lumped model")
    mu = arr[:, 1] if i_mu is not None else arr[:, 1] / float(fn)  # type: ignore[arg-type]
    if i_v is not None:
        return FitTarget(f"CSV {p.name}", arr[:, 0], arr[:, 2], mu)
    v = _check_speeds(speeds)
    n = arr.shape[0]
    return FitTarget(f"CSV {p.name}", np.tile(arr[:, 0], v.size), np.repeat(v, n), np.tile(mu, v.size))


# -- the fit --------------------------------------------------------------------------
def _model_mu(names: tuple[str, ...], x: np.ndarray, fixed: dict[str, float], t: FitTarget) -> Any:
    q = dict(fixed)
    q.update(_decode(names, x))
    # F/Fn depends on sigma0 and kappa only via kappa/sigma0 = ratio, so evaluate with sigma0 = 1.
    return lumped_steady_force_per_load(t.slip, t.vx, 1.0, q["sigma2"], q["ratio"],
                                        q["mu_c"], q["mu_s"], q["v_s"], q["alpha"])


def _decode(names: tuple[str, ...], x: np.ndarray) -> dict[str, float]:
    return {n: float(math.exp(v)) if n in _LOG else float(v) for n, v in zip(names, x, strict=True)}


def _encode(names: tuple[str, ...], values: dict[str, float]) -> np.ndarray:
    return np.array([math.log(values[n]) if n in _LOG else values[n] for n in names])


def _bounds(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    lo = [math.log(_BOUNDS[n][0]) if n in _LOG else _BOUNDS[n][0] for n in names]
    hi = [math.log(_BOUNDS[n][1]) if n in _LOG else _BOUNDS[n][1] for n in names]
    return np.array(lo), np.array(hi)


def _starts(t: FitTarget, ratio0: float) -> list[dict[str, float]]:
    """A few initial guesses read off the target: sliding level, peak, small-slip slope."""
    peak = float(np.max(t.mu))
    at_end = t.slip >= np.max(t.slip) - 1e-12
    slide = float(np.clip(np.mean(t.mu[at_end]), 0.2 * peak, peak))
    out = []
    for v_s in (2.0, 6.0, 20.0):
        out.append({"mu_c": max(0.9 * slide, 1e-3), "mu_s": min(1.5 * peak, 4.0), "v_s": v_s, "alpha": 0.6,
                    "ratio": ratio0, "sigma2": 0.0})
    return out


def _clip_start(names: tuple[str, ...], values: dict[str, float]) -> dict[str, float]:
    out = dict(values)
    for n in names:
        lo, hi = _BOUNDS[n]
        out[n] = min(max(out[n], lo * 1.0001 if lo > 0 else lo), hi * 0.9999)
    return out


def fit_lumped(target: FitTarget, base: LuGreParams = LUGRE_SET_B,
               options: FitOptions | None = None) -> FitResult:
    """Least-squares fit of the lumped LuGre steady state to ``target``.

    Parameters
    ----------
    target : FitTarget
        Points to fit.
    base : LuGreParams
        Supplies ``sigma0``, ``kappa`` (the one held, or both), ``sigma1`` and, unless
        fitted, ``sigma2``. Must use ``stiffness='load'`` and ``sliding_speed='slip'``
        (the closed-form steady state); the constant-stiffness fields
        ``c_x0``, ``c_x2`` are rescaled with ``sigma0``, ``sigma2``.
    options : FitOptions, optional
        Fit settings; ``FitOptions()`` if omitted.

    Returns
    -------
    FitResult
        Accepted fit.

    Raises
    ------
    FitError
        If the target has no positive friction, the solver does not converge, or the RMS
        residual exceeds ``options.max_rms`` (``exc.result`` holds the rejected result).
    """
    opt = options or FitOptions()
    names = _fit_names(target, base, opt)
    base_ratio = base.kappa / base.sigma0
    fixed = {"ratio": base_ratio, "sigma2": base.sigma2}
    small = (target.slip > 0.0) & (target.slip <= 0.02) & (target.mu > 0.0)
    ratio0 = float(np.median(target.slip[small] / target.mu[small])) if opt.fit_ratio and np.any(small) \
        else base_ratio
    best = _best_of_starts(names, fixed, target, ratio0, opt)
    values = dict(fixed)
    values.update(_decode(names, best.x))
    params = _build_params(base, values, opt)
    r = _model_mu(names, best.x, fixed, target) - target.mu
    rms = float(np.sqrt(np.mean(r**2)))
    peaks = tuple(_speed_peak(target, params, v) for v in target.speeds)
    converged = bool(best.status > 0 and np.all(np.isfinite(r)))
    ok = converged and rms <= opt.max_rms
    held = ("kappa" if opt.hold == "kappa" else "sigma0") if opt.fit_ratio else "both"
    result = FitResult(params, target, names, held, rms, float(np.max(np.abs(r))), peaks, ok,
                       str(best.message), int(best.nfev), opt.max_rms)
    _reject(result, converged)
    return result


def _fit_names(target: FitTarget, base: LuGreParams, opt: FitOptions) -> tuple[str, ...]:
    """Check what :func:`fit_lumped` is given; the names of the fitted parameters."""
    if base.stiffness != "load":
        raise ParameterError("fit_lumped: base.stiffness must be 'load' (the fit works on normalised sigma0)")
    if getattr(base, "sliding_speed", "slip") != "slip":
        raise ParameterError("fit_lumped: base.sliding_speed must be 'slip' (the fit uses the closed-form "
                             "steady state with g(vr))")
    if np.any(~np.isfinite(target.mu)) or np.max(target.mu) <= 0.0:
        raise FitError(f"{target.name}: the target has no positive friction coefficient to fit")
    if opt.fit_ratio and opt.hold == "kappa" and base.kappa <= 0.0:
        raise ParameterError("fit: hold = 'kappa' needs base.kappa > 0 to define sigma0 = kappa/ratio")
    names = ("mu_c", "mu_s", "v_s", "alpha") + (("ratio",) if opt.fit_ratio else ()) + \
        (("sigma2",) if opt.fit_sigma2 else ())
    if target.mu.size <= len(names):
        raise FitError(f"{target.name}: {target.mu.size} points cannot determine {len(names)} parameters")
    return names


def _best_of_starts(names: tuple[str, ...], fixed: dict[str, float], target: FitTarget, ratio0: float,
                    opt: FitOptions) -> Any:
    """``least_squares`` from every start of :func:`_starts`; the best converged solution."""
    from scipy.optimize import least_squares  # only a fit needs scipy

    lo, hi = _bounds(names)

    def residual(x: np.ndarray) -> np.ndarray:
        return _model_mu(names, x, fixed, target) - target.mu

    best = None
    for start in _starts(target, ratio0):
        x0 = _encode(names, _clip_start(names, start))
        sol = least_squares(residual, x0, bounds=(lo, hi), method="trf", x_scale="jac",
                            max_nfev=opt.max_nfev, xtol=1e-12, ftol=1e-12, gtol=1e-12)
        if best is None or (sol.status > 0 and (best.status <= 0 or sol.cost < best.cost)):
            best = sol
    assert best is not None
    return best


def _reject(result: FitResult, converged: bool) -> None:
    """Raise :class:`FitError` (holding ``result``) for a fit that did not converge or is too poor."""
    target, rms, max_rms = result.target, result.rms, result.max_rms
    if not converged:
        err = FitError(f"{target.name}: the lumped LuGre fit did not converge ({result.message}); "
                       f"RMS residual {rms:.4g}")
        err.result = result  # type: ignore[attr-defined]
        raise err
    if not result.success:
        err = FitError(f"{target.name}: RMS residual {rms:.4g} (in mu) exceeds the threshold "
                       f"max_rms = {max_rms:g}; the lumped LuGre model cannot represent this target "
                       f"at speeds {', '.join(f'{v:g}' for v in target.speeds)} m/s (a speed-independent "
                       "curve fits better at fewer speeds; or raise max_rms)")
        err.result = result  # type: ignore[attr-defined]
        raise err


def _build_params(base: LuGreParams, v: dict[str, float], opt: FitOptions) -> LuGreParams:
    if opt.fit_ratio and opt.hold == "kappa":
        sigma0, kappa = base.kappa / v["ratio"], base.kappa
    elif opt.fit_ratio:
        sigma0, kappa = base.sigma0, v["ratio"] * base.sigma0
    else:
        sigma0, kappa = base.sigma0, base.kappa
    c_x2 = base.c_x2 * v["sigma2"] / base.sigma2 if base.sigma2 > 0.0 else base.c_x2
    try:
        return base.replace(mu_c=v["mu_c"], mu_s=v["mu_s"], v_s=v["v_s"], alpha=v["alpha"], sigma0=sigma0,
                            kappa=kappa, sigma2=v["sigma2"], c_x0=base.c_x0 * sigma0 / base.sigma0, c_x2=c_x2)
    except ParameterError as exc:
        raise FitError(f"the fit produced invalid LuGre parameters: {exc}") from None


def _speed_peak(t: FitTarget, p: LuGreParams, vx: float) -> SpeedPeak:
    peak = lumped_peak(p, vx, 1.0)
    fitted = (peak.slip, peak.mu)
    if t.peak is not None:
        target = t.peak
    elif t.curve is not None:
        curve = steady_peak(t.curve)
        target = (curve.slip, curve.mu)
    else:
        at = t.vx == vx
        i = int(np.argmax(t.mu[at]))
        target = (float(t.slip[at][i]), float(t.mu[at][i]))
    return SpeedPeak(vx, target[1], target[0], fitted[1], fitted[0])


def fit_from_target(
    target: str, *, surface: str | None = None, tir: str | Path | None = None, csv: str | Path | None = None,
    speeds: Sequence[float] = DEFAULT_FIT_SPEEDS, fn: float | None = None,
    base: LuGreParams = LUGRE_SET_B, options: FitOptions | None = None,
) -> FitResult:
    """Fit the lumped LuGre model to a named kind of target (the ``flatbrake tyre fit`` helper).

    Parameters
    ----------
    target : {"burckhardt", "magic-formula", "csv"}
        Kind of target.
    surface : str, optional
        Burckhardt surface name (target ``burckhardt``).
    tir : path, optional
        Property file (target ``magic-formula``); the bundled sample if omitted.
    csv : path, optional
        Data file (target ``csv``), see :func:`csv_target`.
    speeds : sequence of float
        Fit speeds (m/s) for speed-independent curves and CSV data without a speed column.
    fn : float, optional
        Normal load (N): the Magic Formula's load (default ``FNOMIN``), or the load that
        converts CSV forces to mu. Not used by Burckhardt's mu curve.
    base, options
        See :func:`fit_lumped`.
    """
    opt = options or FitOptions()
    if target == "burckhardt":
        if surface is None:
            raise ParameterError("target 'burckhardt' needs a surface name (dry, wet, snow, ice, ...)")
        t = burckhardt_target(surface, speeds, opt)
    elif target in ("magic-formula", "mf"):
        from flatbrake.tyre.tir import sample_tir_path

        t = magic_formula_target(tir if tir is not None else sample_tir_path(), fn, speeds, opt)
    elif target == "csv":
        if csv is None:
            raise ParameterError("target 'csv' needs a CSV file")
        t = csv_target(csv, speeds, fn)
    else:
        raise ParameterError(f"target = {target!r} is not one of: burckhardt, magic-formula, csv")
    return fit_lumped(t, base, opt)
