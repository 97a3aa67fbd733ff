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
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PEAK_SLIP_GRID", "PEAK_XATOL", "SteadyPeak", "steady_peak"]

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
