r"""Distributed LuGre tyre (thesis §2.4, ``docs/tyre-lugre.md``): a brush of LuGre bristles.

Deformation field :math:`z(\xi, t)` over the contact :math:`\xi \in [0, L]`, leading edge
at 0, bristles convected at the rolling speed:

.. math::
    \frac{\partial z}{\partial t} = v_r - \frac{\sigma_0(\xi) |v_r|}{g} z
        - |v_c| \frac{\partial z}{\partial \xi}, \qquad z(0, t) = 0,

    F = \int_0^L f_n(\xi) \left(\sigma_0(\xi) z + \sigma_1(\xi) \frac{\partial z}{\partial t}\right)
        d\xi + F_n \sigma_2 v_r.

Normal-load density ``f_n``: uniform ``Fn/L`` or parabolic ``6 Fn/L u (1-u)``, ``u = xi/L``.
Stiffness variants (:attr:`LuGreParams.stiffness`):

* ``'load'`` — bristle stiffness proportional to the local load: ``sigma0(xi) = sigma0``;
  the deformation field does not depend on the load distribution, only the force does.
* ``'constant'`` (§2.4.3) — constant shear stiffness per unit length ``c_x0/L``, so the
  local normalised stiffness is ``sigma0(xi) = (c_x0/Fn) rho(xi)`` with
  ``rho = (Fn/L)/f_n(xi)``; under parabolic load the sliding limit is the parabola
  ``g f_n L / c_x0``, as in the brush model.

Closed-form steady states (``sliding_speed = 'slip'``) are derived in
``docs/tyre-lugre.md``; with :math:`\lambda = L\sigma_0|v_r|/(g|v_c|) = L/Z`:

.. math::
    F/F_n = g(v_r)\,\operatorname{sgn}(v_r)\, \Phi(\lambda) + \sigma_2 v_r,

with the shape factor :math:`\Phi` of :func:`steady_shape`. The method-of-lines model
(:func:`simulate_distributed`) discretises the contact in ``N`` cells with first-order
upwinding; its steady state converges to the closed forms like ``1/N``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import FlatbrakeError, ParameterError
from flatbrake.tyre.lugre import (
    Kinematics,
    LuGreParams,
    bristle_sliding_speed,
    check_positive,
    deformation_rate,
    integrate_segments,
    time_grid,
)
from flatbrake.tyre.peak import steady_peak

__all__ = [
    "LOADS",
    "ContactGrid",
    "DistributedResponse",
    "check_load_kind",
    "contact_grid",
    "contact_number",
    "distributed_curve",
    "distributed_peak",
    "distributed_slip_stiffness",
    "distributed_steady_force_per_load",
    "distributed_steady_profile",
    "load_density",
    "mol_force",
    "mol_steady_state",
    "mol_zdot",
    "simulate_distributed",
    "sliding_limit",
    "steady_shape",
    "steady_shape_deficit",
]

#: Normal-load distributions over the contact.
LOADS: tuple[str, ...] = ("uniform", "parabolic")

_SERIES_BELOW = 2.0  # lambda below which the shape factors use their Taylor series
_SERIES_TERMS = 40
_HYP_SERIES_ABOVE = 30.0  # beta above which 2F1(1,2;2+beta;u) is summed directly


def check_load_kind(load: str) -> None:
    """Raise :class:`ParameterError` unless ``load`` is one of :data:`LOADS`."""
    if load not in LOADS:
        raise ParameterError(f"load = {load!r} is not one of: {', '.join(LOADS)}")


def _constant_parabolic(params: LuGreParams, load: str) -> bool:
    """Whether the local stiffness varies over the contact (constant shear stiffness, parabolic load)."""
    return params.stiffness == "constant" and load == "parabolic"


def load_density(xi: ArrayLike, length: float, fn: float, load: str) -> Any:
    r"""Normal-load density :math:`f_n(\xi)` (N/m) over the contact; zero outside ``[0, L]``.

    Uniform :math:`F_n/L`; parabolic :math:`6 F_n/L\, u(1-u)`, :math:`u = \xi/L`. Both
    integrate to ``fn``.
    """
    check_load_kind(load)
    u = np.asarray(xi, dtype=float) / length
    inside = (u >= 0.0) & (u <= 1.0)
    if load == "uniform":
        return np.where(inside, fn / length, 0.0)
    return np.where(inside, 6.0 * fn / length * u * (1.0 - u), 0.0)


# -- closed-form steady states ------------------------------------------------------------


def contact_number(vr: Any, vc: Any, s0: float, g: Any, length: float) -> Any:
    r"""Contact number :math:`\lambda = L\sigma_0|v_r|/(g|v_c|)` (inf for a locked wheel, 0 at no slip)."""
    num = length * s0 * np.abs(vr)
    den = g * np.abs(vc)
    safe = np.where(den > 0.0, den, 1.0)
    return np.where(den > 0.0, num / safe, np.where(num > 0.0, np.inf, 0.0))


def _series(lam: np.ndarray, coef: np.ndarray) -> np.ndarray:
    """``sum_n coef[n] lam^n`` by Horner's rule."""
    out = np.zeros_like(lam)
    for c in coef[::-1]:
        out = out * lam + c
    return out


def _factorials(n: int) -> np.ndarray:
    return np.cumprod(np.concatenate(([1.0], np.arange(1.0, n))))


def _uniform_shape(lam: np.ndarray) -> np.ndarray:
    # Phi_u = 1 - (1 - e^-lam)/lam = -sum_{n>=1} (-lam)^n/(n+1)!
    n = np.arange(_SERIES_TERMS)
    fact = _factorials(_SERIES_TERMS + 2)
    coef = np.where(n >= 1, -((-1.0) ** n) / fact[n + 1], 0.0)
    out = np.empty_like(lam)
    small = lam < _SERIES_BELOW
    out[small] = _series(lam[small], coef)
    big = lam[~small]
    out[~small] = 1.0 + np.expm1(-big) / big
    return out


def _parabolic_i(lam: np.ndarray) -> np.ndarray:
    r""":math:`I(\lambda) = \int_0^1 u(1-u) e^{-\lambda u} du`."""
    n = np.arange(_SERIES_TERMS)
    fact = _factorials(_SERIES_TERMS)
    coef = (-1.0) ** n / (fact * (n + 2.0) * (n + 3.0))
    out = np.empty_like(lam)
    small = lam < _SERIES_BELOW
    out[small] = _series(lam[small], coef)
    big = lam[~small]
    inv = 1.0 / big
    out[~small] = inv**2 * (1.0 - 2.0 * inv) + np.exp(-big) * (inv**2 + 2.0 * inv**3)
    return out


# Tanh-sinh (double-exponential) rule on (0, 1): exact to ~1e-13 for the end-point power
# singularities of the constant-stiffness profile (Takahasi & Mori 1974).
_TS_T = np.arange(-3.1, 3.1 + 1e-12, 0.05)
_TS_Q = 0.5 * np.pi * np.sinh(_TS_T)
_TS_U = 1.0 / (1.0 + np.exp(-2.0 * _TS_Q))
_TS_1MU = 1.0 / (1.0 + np.exp(2.0 * _TS_Q))
_TS_W = 0.05 * np.pi * np.cosh(_TS_T) * _TS_U * _TS_1MU


def _hyp_profile(u: Any, beta: Any) -> Any:
    r""":math:`p(u; \beta) = u(1-u)\, {}_2F_1(1, 2; 2+\beta; u)` on ``[0, 1]``, broadcast.

    The steady profile of the constant-stiffness/parabolic-load contact is
    :math:`z = \operatorname{sgn}(v_r) (6g/\sigma_0)\, \beta/(1+\beta)\, p(u;\beta)`.
    ``beta = inf`` gives ``u(1-u)``; ``beta = 0`` gives ``u``.
    """
    from scipy.special import hyp2f1

    u, beta = np.broadcast_arrays(np.asarray(u, dtype=float), np.asarray(beta, dtype=float))
    out = np.zeros(u.shape)
    inner = (u > 0.0) & (u < 1.0)
    # beta < 1: Euler's transformation 2F1(1,2;2+b;u) = (1-u)^(b-1) 2F1(1+b,b;2+b;u) keeps the
    # factor that diverges at u -> 1 analytic, so nothing overflows at the trailing edge.
    euler = inner & (beta < 1.0)
    if np.any(euler):
        ue, be = u[euler], beta[euler]
        out[euler] = ue * (1.0 - ue) ** be * hyp2f1(1.0 + be, be, 2.0 + be, ue)
    low = inner & (beta >= 1.0) & (beta < _HYP_SERIES_ABOVE)
    if np.any(low):
        val = u[low] * (1.0 - u[low]) * hyp2f1(1.0, 2.0, 2.0 + beta[low], u[low])
        # Only within ~1e-12 of the trailing edge (log singularity of 2F1 at beta = 1),
        # where the profile itself is ~1e-11 and its share of the force nil.
        out[low] = np.where(np.isfinite(val), val, 0.0)
    high = inner & (beta >= _HYP_SERIES_ABOVE)
    if np.any(high):
        uh, bh = u[high], beta[high]
        term = np.ones_like(uh)
        total = np.ones_like(uh)
        # Terms shrink at least like prod (n+2)/(n+2+beta) <= n^-30: 400 terms are ample.
        for n in range(400):
            term = term * (n + 2.0) * uh / (n + 2.0 + bh)
            total = total + term
            if np.all(term <= 1e-17 * total):
                break
        out[high] = uh * (1.0 - uh) * total
    return out


def _constant_parabolic_shape(lam: np.ndarray) -> np.ndarray:
    r""":math:`\Phi = \frac{6\beta}{1+\beta}\int_0^1 p(u;\beta)\,du`, :math:`\beta = \lambda/6`."""
    beta = lam / 6.0
    quad = np.sum(_TS_W * _hyp_profile(_TS_U, beta[..., None]), axis=-1)
    frac = np.where(np.isinf(beta), 1.0, beta / (1.0 + np.where(np.isinf(beta), 0.0, beta)))
    # The rule integrates 6u(1-u) to 1 within ~4e-15; keep Phi a fraction.
    return np.minimum(6.0 * frac * quad, 1.0)


def steady_shape(lam: ArrayLike, load: str = "uniform", stiffness: str = "load") -> Any:
    r"""Shape factor :math:`\Phi(\lambda)` of the steady distributed force, ``F/Fn = g Phi + sigma2 vr``.

    .. math::
        \Phi_\text{uniform} = 1 - \frac{1 - e^{-\lambda}}{\lambda}, \qquad
        \Phi_\text{parabolic} = 1 - 6\,\frac{\lambda - 2 + (\lambda + 2) e^{-\lambda}}{\lambda^3},

    and, for constant shear stiffness under parabolic load, with :math:`\beta = \lambda/6`,
    :math:`\Phi = \frac{6\beta}{1+\beta}\int_0^1 u(1-u)\,{}_2F_1(1,2;2+\beta;u)\,du`
    (evaluated by tanh-sinh quadrature). All rise like :math:`\lambda/2` from 0 and tend to 1.
    Taylor series are used for small :math:`\lambda` to avoid cancellation.

    Parameters
    ----------
    lam : float or ndarray
        :math:`\lambda = L \sigma_0 |v_r| / (g |v_c|) \ge 0` (-), may be ``inf``.
    load : {'uniform', 'parabolic'}
        Normal-load distribution.
    stiffness : {'load', 'constant'}
        Stiffness variant (matters only for parabolic load).
    """
    check_load_kind(load)
    lam = np.asarray(lam, dtype=float)
    flat = np.atleast_1d(lam).astype(float)
    if load == "uniform":
        out = _uniform_shape(flat)
    elif stiffness == "load":
        out = 1.0 - 6.0 * _parabolic_i(flat)
    else:
        out = _constant_parabolic_shape(flat)
    return out.reshape(lam.shape) if lam.ndim else float(out[0])


def steady_shape_deficit(lam: ArrayLike, load: str = "uniform", stiffness: str = "load") -> Any:
    r""":math:`\lambda (1 - \Phi(\lambda))`, evaluated without cancellation at large :math:`\lambda`.

    Uniform: :math:`1 - e^{-\lambda}` (-> 1); parabolic: :math:`6\lambda I(\lambda)` with
    :math:`I = \int_0^1 u(1-u)e^{-\lambda u}du` (-> :math:`6/\lambda`). Used for the
    equivalent lumped convection :math:`\kappa L = \lambda(1-\Phi)/\Phi`.
    """
    check_load_kind(load)
    lam = np.asarray(lam, dtype=float)
    flat = np.atleast_1d(lam).astype(float)
    finite = np.isfinite(flat)
    out = np.zeros_like(flat)
    if load == "uniform":
        out = -np.expm1(-flat)
    elif stiffness == "load":
        out[finite] = 6.0 * flat[finite] * _parabolic_i(flat[finite])
    else:
        # Accurate while lam (1 - Phi) >> lam * 1e-15, i.e. up to lam ~ 1e5 (slip ~ 0.999 for set B).
        out[finite] = flat[finite] * (1.0 - _constant_parabolic_shape(flat[finite]))
    return out.reshape(lam.shape) if lam.ndim else float(out[0])


def _stiffness_ratio(u: Any, params: LuGreParams, load: str) -> Any:
    """``rho(u) = (Fn/L)/f_n``: local stiffness over the effective one (1 unless constant/parabolic)."""
    u = np.asarray(u, dtype=float)
    if not _constant_parabolic(params, load):
        return np.ones_like(u)
    with np.errstate(divide="ignore"):
        return 1.0 / (6.0 * u * (1.0 - u))


def sliding_limit(params: LuGreParams, xi: ArrayLike, vr: float, fn: float, load: str = "uniform") -> Any:
    r"""Full-sliding deformation :math:`z_s(\xi) = g(v_r)\operatorname{sgn}(v_r)/\sigma_0(\xi)` (m).

    ``g/sigma0`` everywhere for load-proportional stiffness or uniform load; the parabola
    :math:`g f_n(\xi) L / c_{x0}` for constant shear stiffness under parabolic load.
    """
    check_load_kind(load)
    s0, _, _ = params.effective(fn)
    u = np.asarray(xi, dtype=float) / params.length
    zs = np.sign(vr) * params.stribeck(vr) / s0
    if _constant_parabolic(params, load):
        return zs * 6.0 * u * (1.0 - u)
    return zs * np.ones_like(u)


def distributed_steady_profile(
    params: LuGreParams, xi: ArrayLike, slip: float, vx: float, fn: float, load: str = "uniform",
) -> Any:
    r"""Steady deformation :math:`z(\xi)` (m) at practical slip ``slip`` and speed ``vx``.

    Uniform load or load-proportional stiffness, with :math:`Z = |v_c| g/(\sigma_0|v_r|)`:

    .. math:: z(\xi) = \frac{g(v_r)}{\sigma_0}\operatorname{sgn}(v_r)\,\bigl(1 - e^{-\xi/Z}\bigr).

    Constant shear stiffness under parabolic load, :math:`\beta = L/(6Z)`:

    .. math:: z(\xi) = \operatorname{sgn}(v_r)\frac{6 g}{\sigma_0}\frac{\beta}{1+\beta}\,
              u(1-u)\,{}_2F_1(1, 2; 2+\beta; u), \quad u = \xi/L.

    With ``sliding_speed = 'bristle'`` there is no closed form; the steady ODE in
    :math:`\xi`, :math:`|v_c| z' = v_r - w(z)`, is integrated numerically.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters (``length`` is the contact length L).
    xi : array_like
        Positions in the contact (m), ``0 <= xi <= L``.
    slip : float
        Practical slip ``kappa_x = vr/vx`` (-).
    vx : float
        Speed (m/s), > 0.
    fn : float
        Normal load (N), > 0.
    load : {'uniform', 'parabolic'}
        Normal-load distribution.
    """
    check_load_kind(load)
    check_positive("vx", vx, "m/s")
    check_positive("fn", fn, "N")
    xi_arr = np.asarray(xi, dtype=float)
    length = params.length
    if np.any((xi_arr < 0.0) | (xi_arr > length)):
        raise ParameterError(f"xi must lie in the contact [0, {length:g}] m")
    s0, _, _ = params.effective(fn)
    vr = slip * vx
    vc = vx - vr
    g = params.stribeck(vr)
    if params.sliding_speed == "bristle":
        z, _ = _bristle_steady(params, xi_arr.ravel(), vr, vc, s0, load)
        return z.reshape(xi_arr.shape)
    lam = float(contact_number(vr, vc, s0, g, length))
    u = xi_arr / length
    zs = np.sign(vr) * g / s0
    if _constant_parabolic(params, load):
        beta = lam / 6.0
        frac = 1.0 if np.isinf(beta) else beta / (1.0 + beta)
        return zs * 6.0 * frac * _hyp_profile(u, beta)
    if np.isinf(lam):
        return zs * np.where(u > 0.0, 1.0, 0.0)
    return -zs * np.expm1(-lam * u)


def _bristle_steady(
    params: LuGreParams, xi: np.ndarray, vr: float, vc: float, s0: float, load: str,
) -> tuple[np.ndarray, float]:
    r"""Steady profile with the Stribeck function at the bristle-tip speed, and ``int f_n sigma0 z / Fn``.

    Integrates :math:`z' = (v_r - w(z))/|v_c|` together with the force quadrature
    :math:`I' = \sigma_0\rho(\xi) (f_n/F_n) z` from the leading edge.
    """
    from scipy.integrate import solve_ivp

    length = params.length
    if vr == 0.0:
        return np.zeros_like(xi), 0.0

    def dens(x: float) -> float:
        return float(load_density(x, length, 1.0, load))

    def local_s0(x: float) -> float:
        return s0 * float(_stiffness_ratio(x / length, params, load))

    if vc == 0.0:
        # Locked wheel: every bristle slides at vr, so z is the sliding limit and the load
        # integral of sigma0 z is g(vr) sgn(vr).
        zs = np.sign(vr) * params.stribeck(vr) / s0
        u = xi / length
        shape = 6.0 * u * (1.0 - u) if _constant_parabolic(params, load) else np.ones_like(u)
        return zs * shape, float(np.sign(vr) * params.stribeck(vr))
    avc = abs(vc)
    x0 = 1e-9 * length  # start just inside the edge where rho may be infinite

    def rhs(x: float, y: np.ndarray) -> np.ndarray:
        sl = local_s0(x)
        w = bristle_sliding_speed(y[0], vr, sl, params)
        return np.array([(vr - w) / avc, sl * dens(x) * y[0]])

    order = np.argsort(xi)
    pts = np.clip(xi[order], x0, length * (1.0 - 1e-12))
    pts_eval = np.union1d(pts, [length * (1.0 - 1e-12)])
    sol = solve_ivp(rhs, (x0, length * (1.0 - 1e-12)), np.array([vr * x0 / avc, 0.0]), method="LSODA",
                    t_eval=pts_eval, rtol=1e-10, atol=1e-14)
    if not sol.success:
        raise FlatbrakeError(f"steady bristle-speed profile failed: {sol.message}")
    z_sorted = np.interp(pts, sol.t, sol.y[0])
    z = np.empty_like(xi)
    z[order] = np.where(xi[order] <= 0.0, 0.0, z_sorted)
    return z, float(sol.y[1, -1])


def distributed_steady_force_per_load(
    params: LuGreParams, slip: ArrayLike, vx: float, fn: float, load: str = "uniform",
) -> Any:
    r"""Steady brake force per unit load of the distributed model (-).

    .. math:: F/F_n = g(v_r)\operatorname{sgn}(v_r)\,\Phi(\lambda) + \sigma_2 v_r,
              \qquad \lambda = \frac{L\sigma_0 k}{(1-k) g(k v_x)}

    (``sliding_speed = 'slip'``; with ``'bristle'`` the profile ODE is integrated for each
    slip). Uniform load: :math:`F/F_n = g[1 - (Z/L)(1 - e^{-L/Z})] + \sigma_2 v_r`
    (``docs/tyre-lugre.md``).
    """
    check_load_kind(load)
    check_positive("vx", vx, "m/s")
    check_positive("fn", fn, "N")
    k = np.asarray(slip, dtype=float)
    s0, _, s2 = params.effective(fn)
    vr = k * vx
    vc = vx - vr
    g = params.stribeck(vr)
    if params.sliding_speed == "bristle":
        flat = np.atleast_1d(k).ravel()
        out = np.empty_like(flat)
        for i, ki in enumerate(flat):
            vri = ki * vx
            _, integral = _bristle_steady(params, np.array([0.0]), vri, vx - vri, s0, load)
            out[i] = integral + s2 * vri
        return out.reshape(k.shape) if k.ndim else float(out[0])
    lam = contact_number(vr, vc, s0, g, params.length)
    return np.sign(vr) * g * steady_shape(lam, load, params.stiffness) + s2 * vr


def distributed_curve(
    params: LuGreParams, practical_slip: ArrayLike, vx: float, fn: float, load: str = "uniform",
) -> Any:
    """Steady-state brake force ``Fb`` (N) of the distributed LuGre tyre (``--model lugre-distributed``).

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters (``length``, Stribeck curve, stiffness variant).
    practical_slip : float or ndarray
        ``kappa_x`` (-), 0 free rolling, 1 locked.
    vx : float
        Speed (m/s), > 0.
    fn : float
        Normal load (N), > 0.
    load : {'uniform', 'parabolic'}
        Normal-load distribution.
    """
    return fn * distributed_steady_force_per_load(params, practical_slip, vx, fn, load)


def distributed_slip_stiffness(params: LuGreParams, fn: float, vx: float) -> float:
    r"""Small-slip stiffness :math:`dF/d\zeta` at 0 (N) of the distributed model.

    At small slip every bristle adheres, :math:`z = \zeta\xi`, so
    :math:`F = \sigma_0\zeta\int f_n\xi\,d\xi = F_n\sigma_0\zeta\bar\xi` with the load
    centroid :math:`\bar\xi = L/2` for uniform and parabolic load alike (and
    :math:`c_{x0} L \zeta/2` with constant stiffness), plus the viscous part:
    :math:`C = F_n(\sigma_0 L/2 + \sigma_2 v_x)`. Pass ``vx = 0`` to drop the viscous part.
    """
    check_positive("fn", fn, "N")
    s0, _, s2 = params.effective(fn)
    return fn * (0.5 * s0 * params.length + s2 * vx)


def distributed_peak(
    params: LuGreParams, vx: float, fn: float, load: str = "uniform",
) -> tuple[float, float]:
    """Peak ``(slip, mu)`` of the steady distributed characteristic at ``vx`` (``steady_peak``)."""
    peak = steady_peak(lambda k: distributed_steady_force_per_load(params, k, vx, fn, load))
    return peak.slip, peak.mu


# -- method of lines ---------------------------------------------------------------------


@dataclass(frozen=True)
class ContactGrid:
    """Finite-volume grid of the contact for the method of lines.

    Attributes
    ----------
    edges : ndarray, shape (N+1,)
        Cell edges (m), ``0 .. L``.
    centres : ndarray, shape (N,)
        Cell centres (m).
    weights : ndarray, shape (N,)
        Share of the normal load carried by each cell (-), summing to 1 (exact integrals).
    ratio : ndarray, shape (N,)
        Local stiffness relative to the effective one, ``rho_i = (h/L)/weights_i`` for
        constant stiffness under parabolic load, else 1.
    """

    edges: np.ndarray
    centres: np.ndarray
    weights: np.ndarray
    ratio: np.ndarray

    @property
    def n_cells(self) -> int:
        """Number of cells N."""
        return int(self.centres.size)

    @property
    def h(self) -> float:
        """Cell width (m)."""
        return float(self.edges[1] - self.edges[0])


def contact_grid(params: LuGreParams, n_cells: int, load: str = "uniform") -> ContactGrid:
    """Uniform grid of ``n_cells`` cells over ``[0, L]`` with exact cell load shares."""
    check_load_kind(load)
    if isinstance(n_cells, bool) or not isinstance(n_cells, int) or n_cells < 2:
        raise ParameterError(f"n_cells = {n_cells!r} is outside the allowed range [2, inf) (whole number)")
    edges = np.linspace(0.0, params.length, n_cells + 1)
    u = edges / params.length
    cum = u if load == "uniform" else 3.0 * u**2 - 2.0 * u**3
    weights = np.diff(cum)
    ratio = (1.0 / n_cells) / weights if _constant_parabolic(params, load) else np.ones(n_cells)
    return ContactGrid(edges=edges, centres=0.5 * (edges[1:] + edges[:-1]), weights=weights, ratio=ratio)


def mol_zdot(z: np.ndarray, vr: float, vc: float, params: LuGreParams, fn: float, grid: ContactGrid) -> Any:
    r"""Cell rates :math:`\dot z_i = Dz/Dt(z_i) - |v_c| (z_i - z_{i-1})/h`, :math:`z_{-1} = 0` (m/s).

    First-order upwind finite volumes; the flux enters at the leading edge with the
    boundary condition ``z(0) = 0``.
    """
    s0, _, _ = params.effective(fn)
    upstream = np.concatenate(([0.0], z[:-1]))
    return deformation_rate(z, vr, s0 * grid.ratio, params) - abs(vc) * (z - upstream) / grid.h


def mol_force(z: Any, zdot: Any, vr: Any, params: LuGreParams, fn: float, grid: ContactGrid) -> Any:
    r"""Force of the discretised contact (N).

    .. math:: F = F_n\sum_i w_i\rho_i(\sigma_0 z_i + \sigma_1\dot z_i) + F_n\sigma_2 v_r

    ``z`` and ``zdot`` may carry a leading time axis, shape ``(..., N)``.
    """
    s0, s1, s2 = params.effective(fn)
    wr = grid.weights * grid.ratio
    return fn * (np.sum(wr * (s0 * z + s1 * zdot), axis=-1) + s2 * np.asarray(vr))


def mol_steady_state(params: LuGreParams, grid: ContactGrid, slip: float, vx: float, fn: float) -> np.ndarray:
    r"""Exact steady state of the discretised contact (``sliding_speed = 'slip'``), shape (N,) (m).

    :math:`0 = v_r - a_i z_i - c (z_i - z_{i-1})` with :math:`a_i = \sigma_0\rho_i|v_r|/g`,
    :math:`c = |v_c|/h`, solved cell by cell from the leading edge.
    """
    if params.sliding_speed != "slip":
        raise ParameterError("mol_steady_state supports sliding_speed = 'slip' only; "
                             "use simulate_distributed for 'bristle'")
    s0, _, _ = params.effective(fn)
    vr = slip * vx
    c = abs(vx - vr) / grid.h
    a = s0 * grid.ratio * abs(vr) / params.stribeck(vr)
    z = np.empty(grid.n_cells)
    prev = 0.0
    for i in range(grid.n_cells):
        prev = (vr + c * prev) / (a[i] + c)
        z[i] = prev
    return z


@dataclass(frozen=True)
class DistributedResponse:
    """Transient response of the method-of-lines distributed model.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Times (s).
    xi : ndarray, shape (N,)
        Cell centres (m).
    vx, vc, vr : ndarray, shape (T,)
        Speeds (m/s).
    z, zdot : ndarray, shape (T, N)
        Cell deformations (m) and their rates (m/s).
    force : ndarray, shape (T,)
        Brake force (N).
    mean_z : ndarray, shape (T,)
        Force-equivalent mean deformation :math:`\\sum w_i\\rho_i z_i` (m), comparable
        with the lumped state.
    """

    t: np.ndarray
    xi: np.ndarray
    vx: np.ndarray
    vc: np.ndarray
    vr: np.ndarray
    z: np.ndarray
    zdot: np.ndarray
    force: np.ndarray
    mean_z: np.ndarray


def simulate_distributed(
    params: LuGreParams, t_eval: ArrayLike, kinematics: Kinematics, fn: float, *,
    n_cells: int = 100, load: str = "uniform", z0: ArrayLike = 0.0,
    rtol: float = 1e-8, atol: float = 1e-11,
) -> DistributedResponse:
    """Method-of-lines simulation of the distributed LuGre tyre for prescribed ``vx(t)``, ``vc(t)``.

    The semi-discrete system is stiff (the convection rate ``|vc|/h`` reaches 1e4 1/s at
    20 m/s and N = 100), so it is integrated with the implicit BDF method of
    :func:`scipy.integrate.solve_ivp` and the bidiagonal Jacobian sparsity.

    Parameters
    ----------
    params : LuGreParams
        Tyre parameters.
    t_eval : array_like
        Output times (s), strictly increasing; ``z0`` holds at ``t_eval[0]``.
    kinematics : Kinematics
        Prescribed ``vx(t)`` and ``vc(t)``.
    fn : float
        Normal load (N), > 0.
    n_cells : int
        Number of cells N.
    load : {'uniform', 'parabolic'}
        Normal-load distribution.
    z0 : float or array_like
        Initial deformation, scalar or per cell (m).
    rtol, atol : float
        Integrator tolerances.
    """
    from scipy.sparse import diags

    check_positive("fn", fn, "N")
    t = time_grid(t_eval)
    grid = contact_grid(params, n_cells, load)
    y0 = np.broadcast_to(np.asarray(z0, dtype=float), (grid.n_cells,)).copy()

    def rhs(tt: float, z: np.ndarray) -> np.ndarray:
        return mol_zdot(z, kinematics.slip_velocity(tt), kinematics.vc(tt), params, fn, grid)

    sparsity = diags([np.ones(grid.n_cells), np.ones(grid.n_cells - 1)], [0, -1], format="csc")
    z = integrate_segments(rhs, t, y0, kinematics.breakpoints, method="BDF", rtol=rtol, atol=atol,
                            jac_sparsity=sparsity)
    vx = np.array([kinematics.vx(tt) for tt in t])
    vc = np.array([kinematics.vc(tt) for tt in t])
    vr = vx - vc
    zdot = np.array([mol_zdot(zi, vri, vci, params, fn, grid)
                     for zi, vri, vci in zip(z, vr, vc, strict=True)])
    return DistributedResponse(
        t=t, xi=grid.centres, vx=vx, vc=vc, vr=vr, z=z, zdot=zdot,
        force=mol_force(z, zdot, vr, params, fn, grid),
        mean_z=np.sum(grid.weights * grid.ratio * z, axis=-1),
    )
