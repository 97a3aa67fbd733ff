r"""The peak of a steady friction characteristic: the one peak finder of flatbrake.

Every "largest friction coefficient over practical slip" in the package -- the fit report,
the lumped and distributed LuGre peaks, the road's ``mu_road``, the metrics' physical
limit and peak slip, the R13-H sweep -- is :func:`steady_peak`:

1. the characteristic is evaluated on :data:`PEAK_SLIP_GRID` (2001 slips on ``[0, 1]``);
2. around the best grid point ``k_i`` the maximum is refined on ``[k_{i-1}, k_{i+1}]`` by
   bounded Brent minimisation of ``-mu`` (golden section with parabolic steps; the
   algorithm of :func:`scipy.optimize.fminbound`, R.P. Brent, *Algorithms for Minimization
   without Derivatives*, 1973), to the slip tolerance :data:`PEAK_XATOL`;
3. the refined value is kept when it is not below the best grid value.

Step 2 runs on many characteristics at once (one per column, e.g. one per speed): each
column takes exactly the steps of the scalar algorithm. A column agrees with a lone call
to round-off (numpy may evaluate a 0-d and an n-d array in the last bit differently).

The lumped LuGre characteristic has a compiled twin, :func:`lumped_steady_peak` (what
:meth:`~flatbrake.vehicle.tyre_spec.TyreSpec.steady_peak` uses for the LuGre kinds): the
same steps one speed at a time, the grid's maximum found from about 300 of its points by
the shape of the characteristic (``docs/metrics.md``, "Cost of the metrics").
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np

from flatbrake.tyre.lugre import stribeck

__all__ = ["COARSE_STEP", "PEAK_SLIP_GRID", "PEAK_XATOL", "SteadyPeak", "lumped_grid_argmax",
           "lumped_steady_peak", "steady_peak"]

#: Practical slips on which a characteristic is searched first (-).
PEAK_SLIP_GRID: np.ndarray = np.linspace(0.0, 1.0, 2001)
PEAK_SLIP_GRID.flags.writeable = False
#: Absolute slip tolerance of the refinement (-).
PEAK_XATOL: float = 1e-12
_MAX_EVALUATIONS = 500
_SQRT_EPS = math.sqrt(2.2e-16)
_GOLDEN = 0.5 * (3.0 - math.sqrt(5.0))


@dataclass(frozen=True)
class SteadyPeak:
    """Maximum of a steady-state characteristic (floats, or arrays with one entry per curve).

    Attributes
    ----------
    slip : float or ndarray
        Practical slip of the maximum (-).
    mu : float or ndarray
        Maximum brake force per unit load (-).
    interior : bool or ndarray
        True when the maximum lies strictly inside (0, 1) and above the locked-wheel value,
        i.e. the characteristic has a peak; False when it rises all the way to ``slip = 1``.
    locked_mu : float or ndarray
        Value at the locked wheel, ``slip = 1`` (-).
    """

    slip: Any
    mu: Any
    interior: Any
    locked_mu: Any


def _bounded_minimum(f: Callable[[np.ndarray], np.ndarray], a: np.ndarray, b: np.ndarray,
                     xatol: float) -> tuple[np.ndarray, np.ndarray]:
    """Bounded Brent minimisation of ``f`` on ``[a, b]``, elementwise over the entries of ``a, b``.

    Each entry performs the steps of the scalar algorithm (``scipy.optimize.fminbound``)
    and stops on its own tolerance; ``f`` maps an array of abscissae to the values of the
    same entries. Returns ``(x, f(x))`` of the best point of each entry.
    """
    a = a.copy()
    b = b.copy()
    fulc = a + _GOLDEN * (b - a)
    nfc, xf = fulc.copy(), fulc.copy()
    rat = np.zeros_like(a)
    e = np.zeros_like(a)
    fx = np.asarray(f(xf), dtype=float)
    ffulc, fnfc = fx.copy(), fx.copy()
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    num = 1
    with np.errstate(divide="ignore", invalid="ignore"):
        while True:
            act = np.abs(xf - xm) > (tol2 - 0.5 * (b - a))
            if not act.any():
                break
            # parabolic step where the last steps were large enough
            para = act & (np.abs(e) > tol1)
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            p = np.where(q > 0.0, -p, p)
            q = np.abs(q)
            e_old = e
            e = np.where(para, rat, e)
            accept = para & (np.abs(p) < np.abs(0.5 * q * e_old)) & (p > q * (a - xf)) & (p < q * (b - xf))
            rat_p = (p + 0.0) / q
            x_p = xf + rat_p
            near = ((x_p - a) < tol2) | ((b - x_p) < tol2)
            si = np.sign(xm - xf) + ((xm - xf) == 0)
            rat_p = np.where(near, tol1 * si, rat_p)
            rat = np.where(accept, rat_p, rat)
            # golden-section step elsewhere
            golden = act & ~accept
            e_g = np.where(xf >= xm, a - xf, b - xf)
            e = np.where(golden, e_g, e)
            rat = np.where(golden, _GOLDEN * e_g, rat)

            si = np.sign(rat) + (rat == 0)
            x = np.where(act, xf + si * np.maximum(np.abs(rat), tol1), xf)
            fu = np.asarray(f(x), dtype=float)
            num += 1

            better = act & (fu <= fx)
            worse = act & ~(fu <= fx)
            a_new = np.where(better & (x >= xf), xf, np.where(worse & (x < xf), x, a))
            b_new = np.where(better & (x < xf), xf, np.where(worse & (x >= xf), x, b))
            c1 = worse & ((fu <= fnfc) | (nfc == xf))
            c2 = worse & ~c1 & ((fu <= ffulc) | (fulc == xf) | (fulc == nfc))
            fulc_new = np.where(better | c1, nfc, np.where(c2, x, fulc))
            ffulc_new = np.where(better | c1, fnfc, np.where(c2, fu, ffulc))
            nfc_new = np.where(better, xf, np.where(c1, x, nfc))
            fnfc_new = np.where(better, fx, np.where(c1, fu, fnfc))
            xf = np.where(better, x, xf)
            fx = np.where(better, fu, fx)
            a, b, fulc, ffulc, nfc, fnfc = a_new, b_new, fulc_new, ffulc_new, nfc_new, fnfc_new

            xm = 0.5 * (a + b)
            tol1 = _SQRT_EPS * np.abs(xf) + xatol / 3.0
            tol2 = 2.0 * tol1
            if num >= _MAX_EVALUATIONS:
                break
    return xf, fx


def steady_peak(mu_of_slip: Callable[[np.ndarray], Any], n_curves: int | None = None) -> SteadyPeak:
    """Largest value of a steady characteristic ``mu(slip)`` over ``0 <= slip <= 1``.

    Parameters
    ----------
    mu_of_slip : callable
        ``mu(k)`` -> brake force per unit load (-), elementwise in the practical slip ``k``.
        With ``n_curves = None`` it receives the grid (a 1-D array), then single slips
        (floats). With ``n_curves = n`` it evaluates ``n`` characteristics at once: given
        ``k`` of shape ``(m, 1)`` it returns shape ``(m, n)`` (or ``(m, 1)`` for the same
        curve in every column), and given ``k`` of shape ``(n,)`` the value of curve ``j``
        at ``k[j]``.
    n_curves : int, optional
        Number of characteristics evaluated together (e.g. one per speed).

    Returns
    -------
    SteadyPeak
        Floats for ``n_curves = None``, else arrays of shape ``(n_curves,)``.
    """
    grid = PEAK_SLIP_GRID
    n = 1 if n_curves is None else int(n_curves)
    if n_curves is None:
        mu = np.asarray(mu_of_slip(grid), dtype=float).reshape(grid.size, 1)
    else:
        mu = np.broadcast_to(np.asarray(mu_of_slip(grid[:, None]), dtype=float), (grid.size, n))
    cols = np.arange(n)
    i = np.argmax(mu, axis=0)
    best_grid = mu[i, cols]
    locked = mu[-1, :].copy()
    lo = grid[np.maximum(i - 1, 0)]
    hi = grid[np.minimum(i + 1, grid.size - 1)]
    if n_curves is None:
        def minus_mu(s: np.ndarray) -> np.ndarray:
            return np.array([-float(mu_of_slip(s[0]))])
    else:
        def minus_mu(s: np.ndarray) -> np.ndarray:
            return -np.asarray(mu_of_slip(s), dtype=float).reshape(n)
    x, f = _bounded_minimum(minus_mu, lo, hi, PEAK_XATOL)
    refined = -f >= best_grid
    slip = np.where(refined, x, grid[i])
    best = np.maximum(-f, best_grid)
    interior = (best > locked + 1e-12) & (slip < 1.0 - 1e-9)
    if n_curves is None:
        return SteadyPeak(slip=float(slip[0]), mu=float(best[0]), interior=bool(interior[0]),
                          locked_mu=float(locked[0]))
    return SteadyPeak(slip=slip, mu=best, interior=interior, locked_mu=locked)


# -- the lumped LuGre characteristic, compiled: the same grid and the same Brent steps ------------
@numba.njit(cache=True, error_model="numpy")
def _lumped_mu(k: float, v: float, s0: float, s2: float, kappa: float, mu_c: float, mu_s: float,
               v_s: float, alpha: float) -> float:
    """:func:`~flatbrake.tyre.lugre.lumped_steady_force_per_load` at one slip and speed (same operations)."""
    vr = k * v
    g = stribeck(vr, mu_c, mu_s, v_s, alpha)
    den = s0 * abs(vr) / g + kappa * abs(v - vr)
    z = vr / den if den > 0.0 else 0.0
    return s0 * z + s2 * vr


#: Every :data:`COARSE_STEP`-th grid point is evaluated first; the grid's maximum is then searched
#: point by point only next to the coarse maxima and near the ends (:func:`_grid_argmax`).
COARSE_STEP: int = 8
#: Coarse intervals searched point by point at the free-rolling and at the locked end.
_END_INTERVALS = (2, 4)


@numba.njit(cache=True, error_model="numpy")
def _grid_argmax_full(grid: np.ndarray, v: float, s0: float, s2: float, kappa: float, mu_c: float,
                      mu_s: float, v_s: float, alpha: float) -> tuple[int, float]:
    """``(i, mu[i])`` over every grid point, ``i`` as :func:`numpy.argmax` picks it (the first maximum)."""
    best, ib = -np.inf, 0
    for i in range(grid.size):
        m = _lumped_mu(grid[i], v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        if m != m:  # numpy's argmax stops at the first NaN
            return i, m
        if m > best:
            best, ib = m, i
    return ib, best


@numba.njit(cache=True, error_model="numpy")
def _grid_argmax(grid: np.ndarray, v: float, s0: float, s2: float, kappa: float, mu_c: float, mu_s: float,
                 v_s: float, alpha: float, step: int) -> tuple[int, float, float]:
    """``(i, mu[i], mu[-1])`` of the characteristic on ``grid``: its first maximum, as :func:`numpy.argmax`.

    The lumped characteristic rises, may fall past an interior peak and may rise again towards
    the locked wheel (``docs/metrics.md``, "Cost of the metrics"); on every ``step``-th point it
    then shows at most one interior maximum, and the grid's maximum lies within one coarse
    interval of a coarse maximum or near an end. Those intervals are searched point by
    point. A coarse sequence with more than one interior maximum, or a NaN, is searched
    point by point everywhere.
    """
    last = grid.size - 1
    n = last // step + 1
    if last % step != 0 or n < 2 + _END_INTERVALS[0] + _END_INTERVALS[1]:
        i, b = _grid_argmax_full(grid, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        return i, b, _lumped_mu(grid[last], v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
    coarse = np.empty(n)
    top = 0
    for j in range(n):
        coarse[j] = _lumped_mu(grid[j * step], v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        if coarse[j] != coarse[j]:
            i, b = _grid_argmax_full(grid, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
            return i, b, _lumped_mu(grid[last], v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        if coarse[j] > coarse[top]:
            top = j
    fine = np.zeros(n - 1, dtype=np.bool_)  # coarse interval j: grid points j*step .. (j+1)*step
    fine[:_END_INTERVALS[0]] = True
    fine[n - 1 - _END_INTERVALS[1]:] = True
    fine[max(top - 1, 0)] = True
    fine[min(top, n - 2)] = True
    peaks = 0
    for j in range(1, n - 1):
        if coarse[j] >= coarse[j - 1] and coarse[j] >= coarse[j + 1]:
            peaks += 1
            fine[j - 1] = True
            fine[j] = True
    if peaks > 1:
        i, b = _grid_argmax_full(grid, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        return i, b, coarse[n - 1]
    best, ib = -np.inf, 0
    for j in range(n):  # in grid order, so that the first of equal maxima wins
        if coarse[j] > best:
            best, ib = coarse[j], j * step
        if j < n - 1 and fine[j]:
            for i in range(j * step + 1, (j + 1) * step):
                m = _lumped_mu(grid[i], v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
                if m != m:
                    i2, b2 = _grid_argmax_full(grid, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
                    return i2, b2, coarse[n - 1]
                if m > best:
                    best, ib = m, i
    return ib, best, coarse[n - 1]


@numba.njit(cache=True, error_model="numpy")
def _brent_lumped(a: float, b: float, xatol: float, v: float, s0: float, s2: float, kappa: float,
                  mu_c: float, mu_s: float, v_s: float, alpha: float) -> tuple[float, float]:
    """One column of :func:`_bounded_minimum` on ``-mu``: the scalar steps of ``scipy.optimize.fminbound``."""
    fulc = a + _GOLDEN * (b - a)
    nfc, xf = fulc, fulc
    rat, e = 0.0, 0.0
    fx = -_lumped_mu(xf, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
    ffulc, fnfc = fx, fx
    xm = 0.5 * (a + b)
    tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    num = 1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        r = (xf - nfc) * (fx - ffulc)
        q = (xf - fulc) * (fx - fnfc)
        p = (xf - fulc) * q - (xf - nfc) * r
        q = 2.0 * (q - r)
        if q > 0.0:
            p = -p
        q = abs(q)
        para = abs(e) > tol1
        e_old = e
        if para:
            e = rat
        if para and abs(p) < abs(0.5 * q * e_old) and p > q * (a - xf) and p < q * (b - xf):
            rat = (p + 0.0) / q  # parabolic step
            x_p = xf + rat
            if (x_p - a) < tol2 or (b - x_p) < tol2:
                rat = tol1 * (np.sign(xm - xf) + (1.0 if xm - xf == 0.0 else 0.0))
        else:  # golden-section step
            e = a - xf if xf >= xm else b - xf
            rat = _GOLDEN * e
        x = xf + (np.sign(rat) + (1.0 if rat == 0.0 else 0.0)) * max(abs(rat), tol1)
        fu = -_lumped_mu(x, v, s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc, nfc, fnfc, xf, fx = nfc, fnfc, xf, fx, x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc, nfc, fnfc = nfc, fnfc, x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = _SQRT_EPS * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= _MAX_EVALUATIONS:
            break
    return xf, fx


@numba.njit(cache=True, error_model="numpy")
def _lumped_peaks(grid: np.ndarray, v: np.ndarray, s0: float, s2: float, kappa: float, mu_c: float,
                  mu_s: float, v_s: float, alpha: float, xatol: float) -> np.ndarray:
    """Rows ``slip, mu, interior, locked_mu`` per speed: :func:`steady_peak` of the lumped characteristic."""
    out = np.empty((4, v.size))
    last = grid.size - 1
    for j in range(v.size):
        i, best_grid, locked = _grid_argmax(grid, v[j], s0, s2, kappa, mu_c, mu_s, v_s, alpha, COARSE_STEP)
        lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, last)]
        x, f = _brent_lumped(lo, hi, xatol, v[j], s0, s2, kappa, mu_c, mu_s, v_s, alpha)
        mf = -f
        slip = x if mf >= best_grid else grid[i]
        best = mf if mf != mf else (best_grid if best_grid != best_grid else max(mf, best_grid))  # np.maximum
        out[0, j], out[1, j], out[3, j] = slip, best, locked
        out[2, j] = 1.0 if (best > locked + 1e-12 and slip < 1.0 - 1e-9) else 0.0
    return out


def lumped_steady_peak(vx: np.ndarray, s0: float, s2: float, kappa: float, mu_c: float, mu_s: float,
                       v_s: float, alpha: float) -> SteadyPeak:
    r""":func:`steady_peak` of the lumped LuGre characteristic at each speed of ``vx``, compiled.

    The characteristic is :func:`~flatbrake.tyre.lugre.lumped_steady_force_per_load` (``s2 = 0``:
    the ideal tyre); the algorithm is that of :func:`steady_peak` -- the grid
    :data:`PEAK_SLIP_GRID`, its first maximum, then bounded Brent on the two grid intervals
    around it, the refined value kept when not below the grid's -- but one speed at a time
    in compiled code, without the ``(2001, n)`` temporaries. The arithmetic is the same; only
    ``exp`` (and ``pow`` for ``alpha`` other than 1/2 and 1) come from the C library instead
    of numpy's vector routines, which differ in the last bit for a few per cent of
    arguments, so ``mu`` agrees with :func:`steady_peak` to about ``1e-15`` relative and
    the slip to the refinement's tolerance (``docs/metrics.md``, "Cost of the metrics").
    """
    v = np.ascontiguousarray(np.atleast_1d(np.asarray(vx, dtype=float)))
    rows = _lumped_peaks(PEAK_SLIP_GRID, v, float(s0), float(s2), float(kappa), float(mu_c), float(mu_s),
                         float(v_s), float(alpha), PEAK_XATOL)
    return SteadyPeak(slip=rows[0].copy(), mu=rows[1].copy(), interior=rows[2] > 0.5,
                      locked_mu=rows[3].copy())


@numba.njit(cache=True, error_model="numpy")
def _lumped_grid_slips(grid: np.ndarray, v: np.ndarray, s0: float, s2: float, kappa: float, mu_c: float,
                       mu_s: float, v_s: float, alpha: float) -> np.ndarray:
    out = np.empty(v.size, dtype=np.int64)
    for j in range(v.size):
        out[j] = _grid_argmax(grid, v[j], s0, s2, kappa, mu_c, mu_s, v_s, alpha, COARSE_STEP)[0]
    return out


def lumped_grid_argmax(vx: np.ndarray, s0: float, s2: float, kappa: float, mu_c: float, mu_s: float,
                       v_s: float, alpha: float) -> np.ndarray:
    """Index into :data:`PEAK_SLIP_GRID` of the grid maximum at each speed (the first step of the peak)."""
    v = np.ascontiguousarray(np.atleast_1d(np.asarray(vx, dtype=float)))
    return _lumped_grid_slips(PEAK_SLIP_GRID, v, float(s0), float(s2), float(kappa), float(mu_c), float(mu_s),
                              float(v_s), float(alpha))
