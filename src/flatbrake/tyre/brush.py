r"""Brush tyre model: steady-state forces in pure and combined slip (thesis §2.2).

A row of elastic bristles (stiffness per unit length ``c_px``, ``c_py``) spans the
contact ``xi in [-a, a]`` (leading edge at ``+a``) under the parabolic pressure (2.15).
A bristle entering at the leading edge sticks to the road and deflects linearly,
``delta = zeta (a - xi)`` (2.12), until its shear stress reaches the friction bound
``mu q_n(xi)``; from the break-away point ``xi_s = a(2 theta s - 1)`` rearward it
slides. Integrating gives the closed forms (2.19)-(2.27), written here with the
dimensionless shape

.. math:: \phi(u) = 3u - 3u^2 + u^3 = 1 - (1 - u)^3 \quad (0 \le u \le 1),\qquad \phi(u) = 1 \quad (u > 1)

so that :math:`F_b = \mu F_n\, \phi(\theta_x |\zeta_x|)\, \mathrm{sgn}\,\zeta_x` with
:math:`\theta_x = 2 c_{px} a^2 / (3 \mu F_n)` (2.18).

Sign convention (``docs/conventions.md``): forces are returned as the force *opposing* the slip, i.e.
the brake force ``Fb = -Fx`` (positive while braking, ``zeta_x > 0``) and the lateral
force ``Fs = -Fy`` (positive for positive lateral slip ``zeta_y``, as plotted in the
thesis's Fig. 2.5). Slips are theoretical slips (2.7) unless a name says ``practical``.

:func:`numerical_force` integrates the bristle deflections along the contact without the
closed forms; it is the independent truth the tests compare against.
Derivations: ``docs/tyre-brush-dahl.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.params import Params, param
from flatbrake.tyre.slip import practical_lateral_slip, practical_to_theoretical

__all__ = [
    "BrushParams",
    "breakaway_point",
    "brush_curve",
    "brush_shape",
    "combined_force",
    "cornering_stiffness",
    "full_sliding_slip",
    "lateral_force",
    "longitudinal_force",
    "longitudinal_force_slope",
    "normal_pressure",
    "numerical_deflection",
    "numerical_force",
    "shear_stress",
    "slip_stiffness",
    "theta",
    "theta_lateral",
]


@dataclass(frozen=True)
class BrushParams(Params):
    """Parameters of the brush tyre model (thesis §2.2, ``docs/tyre-brush-dahl.md``).

    The defaults describe a passenger-car tyre: contact length ``2a = 0.14 m`` and
    ``c_px = c_py = 1.0e7 N/m^2`` give the slip stiffness ``C = 2 c_px a^2 = 9.8e4 N``
    per unit slip (2.21), about 24.5 times a wheel load of 4000 N, and full sliding at
    ``zeta_x = 1/theta = 0.122`` for ``mu = 1`` and ``Fn = 4000 N``, which matches the
    scale of the thesis's Fig. 2.4 (saturation before ``zeta_x = 0.25``). For comparison,
    the lumped LuGre set B (``docs/tyre-lugre.md`` "Reference parameter sets") has
    ``C = Fn sigma0/kappa = 1.8e5 N`` at 4000 N.
    These are representative values chosen for the examples, not a measured tyre.
    """

    label = "brush"

    mu: float = param(1.0, unit="-", lo=0.0, lo_open=True,
                      doc="friction coefficient, static = sliding (dry road about 1)")
    c_px: float = param(1.0e7, unit="N/m^2", lo=0.0, lo_open=True,
                        doc="longitudinal tread stiffness per unit contact length")
    c_py: float = param(1.0e7, unit="N/m^2", lo=0.0, lo_open=True,
                        doc="lateral tread stiffness per unit contact length (isotropic: = c_px)")
    a: float = param(0.07, unit="m", lo=0.0, lo_open=True, doc="half contact length")

    @property
    def isotropic(self) -> bool:
        """Whether ``c_px == c_py`` (required by the combined-slip closed form)."""
        return self.c_px == self.c_py


def _check_fn(fn: float) -> float:
    value = float(fn)
    if not value > 0.0:  # also rejects NaN
        raise ParameterError(f"fn = {fn!r} N is outside the allowed range (0, inf)")
    return value


def _out(x: np.ndarray) -> Any:
    return x.item() if x.ndim == 0 else x


def normal_pressure(params: BrushParams, xi: ArrayLike, fn: float) -> Any:
    r"""Parabolic normal-load density over the contact (2.15), in N/m.

    .. math:: q_n(\xi) = \frac{3 F_n}{4 a}\left(1 - \left(\frac{\xi}{a}\right)^2\right),
        \qquad |\xi| \le a

    zero outside the contact; :math:`\int_{-a}^{a} q_n\, d\xi = F_n`.
    """
    fn = _check_fn(fn)
    x = np.asarray(xi, dtype=float) / params.a
    return _out(np.where(np.abs(x) <= 1.0, 0.75 * fn / params.a * (1.0 - x**2), 0.0))


def theta(params: BrushParams, fn: float) -> float:
    r"""Longitudinal brush parameter (2.18), :math:`\theta_x = 2 c_{px} a^2 / (3 \mu F_n)` (-).

    Raises
    ------
    ParameterError
        If ``fn <= 0``.
    """
    return 2.0 * params.c_px * params.a**2 / (3.0 * params.mu * _check_fn(fn))


def theta_lateral(params: BrushParams, fn: float) -> float:
    r"""Lateral brush parameter, :math:`\theta_y = 2 c_{py} a^2 / (3 \mu F_n)` (-)."""
    return 2.0 * params.c_py * params.a**2 / (3.0 * params.mu * _check_fn(fn))


def full_sliding_slip(params: BrushParams, fn: float) -> float:
    r"""Theoretical slip at which the whole contact slides, :math:`\zeta_{sl} = 1/\theta_x`.

    In combined isotropic slip the same value bounds the slip magnitude
    :math:`\sigma = |(\zeta_x, \zeta_y)|` (2.26).
    """
    return 1.0 / theta(params, fn)


def brush_shape(u: ArrayLike) -> Any:
    r"""Normalised brush characteristic :math:`\phi(u) = 1 - (1 - \min(u, 1))^3` for ``u >= 0``.

    Equal to :math:`3u - 3u^2 + u^3` below full sliding (``u = theta*s < 1``), 1 beyond;
    ``phi(0) = 0``, ``phi'(0) = 3``, ``phi'(1) = 0``.
    """
    v = np.minimum(np.asarray(u, dtype=float), 1.0)
    return _out(1.0 - (1.0 - v) ** 3)


def longitudinal_force(params: BrushParams, zeta_x: ArrayLike, fn: float) -> Any:
    r"""Steady brake force in pure longitudinal slip (2.19), in N.

    .. math::
        F_b = \mu F_n \left(3\theta s - 3(\theta s)^2 + (\theta s)^3\right)\mathrm{sgn}\,\zeta_x
        \quad (s \le 1/\theta), \qquad F_b = \mu F_n\, \mathrm{sgn}\,\zeta_x \quad (s > 1/\theta)

    with :math:`s = |\zeta_x|`.

    Parameters
    ----------
    params : BrushParams
    zeta_x : float or ndarray
        Theoretical slip (-), signed (> 0 braking); ``+inf`` (locked wheel) gives ``mu Fn``.
    fn : float
        Normal load (N), > 0.
    """
    z = np.asarray(zeta_x, dtype=float)
    th = theta(params, fn)
    return _out(params.mu * fn * np.asarray(brush_shape(th * np.abs(z))) * np.sign(z))


def longitudinal_force_slope(params: BrushParams, zeta_x: ArrayLike, fn: float) -> Any:
    r"""Derivative of :func:`longitudinal_force` with respect to theoretical slip, in N.

    .. math:: \frac{dF_b}{d\zeta_x} = 3\theta\mu F_n (1 - \theta s)^2 = 2 c_{px} a^2 (1 - \theta s)^2
        \quad (s < 1/\theta), \qquad 0 \quad (s \ge 1/\theta)

    At zero slip this is the slip stiffness (2.21); it vanishes continuously at full sliding.
    """
    s = np.abs(np.asarray(zeta_x, dtype=float))
    th = theta(params, fn)
    rest = 1.0 - np.minimum(th * s, 1.0)
    return _out(2.0 * params.c_px * params.a**2 * rest**2)


def lateral_force(params: BrushParams, zeta_y: ArrayLike, fn: float) -> Any:
    r"""Steady lateral force in pure side slip (N).

    .. math:: F_s = \mu F_n\, \phi(\theta_y |\zeta_y|)\, \mathrm{sgn}\,\zeta_y

    ``(2.19)`` with the suffix x replaced by y; ``Fs = -Fy`` opposes the lateral slip.
    """
    z = np.asarray(zeta_y, dtype=float)
    th = theta_lateral(params, fn)
    return _out(params.mu * fn * np.asarray(brush_shape(th * np.abs(z))) * np.sign(z))


def _require_isotropic(params: BrushParams) -> None:
    if not params.isotropic:
        raise ParameterError(
            f"brush.c_py = {params.c_py!r} N/m^2 must equal brush.c_px = {params.c_px!r} N/m^2 "
            "for the combined-slip closed form (isotropic model, thesis §2.2.3)"
        )


def _unit_vector(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Magnitude and direction of (x, y), robust to infinite components and to zero."""
    m = np.maximum(np.abs(x), np.abs(y))
    inf = np.isinf(m)
    safe_m = np.where((m > 0.0) & ~inf, m, 1.0)
    xs = np.where(inf, np.where(np.isinf(x), np.sign(x), 0.0), x / safe_m)
    ys = np.where(inf, np.where(np.isinf(y), np.sign(y), 0.0), y / safe_m)
    r = np.hypot(xs, ys)
    safe_r = np.where(r > 0.0, r, 1.0)
    return m * r, xs / safe_r, ys / safe_r


def _combined_polar(params: BrushParams, sigma: np.ndarray, ex: np.ndarray, ey: np.ndarray,
                    fn: float) -> tuple[Any, Any]:
    magnitude = params.mu * fn * np.asarray(brush_shape(theta(params, fn) * sigma))
    return _out(magnitude * ex), _out(magnitude * ey)


def combined_force(params: BrushParams, zeta_x: ArrayLike, zeta_y: ArrayLike, fn: float) -> tuple[Any, Any]:
    r"""Steady forces of the isotropic brush model in combined slip (2.23)-(2.27).

    With :math:`\sigma = \sqrt{\zeta_x^2 + \zeta_y^2}` and :math:`\theta = 2 c_p a^2/(3\mu F_n)`:

    .. math::
        F = \mu F_n \left(3\theta\sigma - 3(\theta\sigma)^2 + (\theta\sigma)^3\right)
        \quad (\sigma \le 1/\theta), \qquad F = \mu F_n \quad (\sigma > 1/\theta)

        F_b = F \zeta_x / \sigma, \qquad F_s = F \zeta_y / \sigma

    i.e. the force opposes the slip vector; at zero slip both vanish.

    Parameters
    ----------
    params : BrushParams
        Must be isotropic (``c_py == c_px``).
    zeta_x, zeta_y : float or ndarray
        Theoretical longitudinal and lateral slip (-), broadcast together.
    fn : float
        Normal load (N), > 0.

    Returns
    -------
    fb, fs : float or ndarray
        Brake force ``-Fx`` and lateral force ``-Fy`` (N).

    Raises
    ------
    ParameterError
        If the parameters are anisotropic or ``fn <= 0``.
    """
    _require_isotropic(params)
    zx, zy = np.broadcast_arrays(np.asarray(zeta_x, dtype=float), np.asarray(zeta_y, dtype=float))
    sigma, ex, ey = _unit_vector(zx, zy)
    return _combined_polar(params, sigma, ex, ey, fn)


def breakaway_point(params: BrushParams, zeta_x: ArrayLike, fn: float) -> Any:
    r"""Break-away point :math:`\xi_s = a(2\theta|\zeta_x| - 1)`, clipped to ``[-a, a]`` (m).

    Adhesion on :math:`\xi_s \le \xi \le a` (front), sliding on :math:`-a \le \xi < \xi_s`
    (rear). ``-a`` at zero slip (no sliding), ``+a`` from full sliding on.
    """
    s = np.abs(np.asarray(zeta_x, dtype=float))
    u = np.minimum(theta(params, fn) * s, 1.0)
    return _out(params.a * (2.0 * u - 1.0))


def shear_stress(params: BrushParams, xi: ArrayLike, zeta_x: float, fn: float) -> tuple[Any, Any]:
    r"""Longitudinal shear stress distribution in pure slip (Fig. 2.3), in N/m.

    .. math::
        q_x(\xi) = c_{px}\,\zeta_x (a - \xi) \quad (\xi \ge \xi_s,\ \text{adhesion}), \qquad
        q_x(\xi) = \mu q_n(\xi)\,\mathrm{sgn}\,\zeta_x \quad (\xi < \xi_s,\ \text{sliding})

    Positive in the brake-force direction; integrates to :func:`longitudinal_force`.

    Parameters
    ----------
    params : BrushParams
    xi : float or ndarray
        Positions in the contact (m), ``-a <= xi <= a``.
    zeta_x : float
        Theoretical slip (-), finite.
    fn : float
        Normal load (N).

    Returns
    -------
    q : float or ndarray
        Shear stress (N/m).
    adhesion : bool or ndarray
        True where the bristle adheres.
    """
    x = np.asarray(xi, dtype=float)
    z = float(zeta_x)
    if not np.isfinite(z):
        raise ParameterError(f"zeta_x = {zeta_x!r} is outside the allowed range (-inf, inf)")
    xs = float(breakaway_point(params, z, fn))
    full_slide = theta(params, fn) * abs(z) >= 1.0
    adhesion = (x >= xs) & (not full_slide)
    q_adh = params.c_px * z * (params.a - x)
    q_sld = params.mu * np.asarray(normal_pressure(params, x, fn)) * np.sign(z)
    q = np.where(adhesion, q_adh, q_sld)
    return _out(q), (adhesion.item() if adhesion.ndim == 0 else adhesion)


def slip_stiffness(params: BrushParams) -> float:
    r"""Longitudinal slip stiffness (2.21), :math:`C_{F\kappa} = 2 c_{px} a^2` (N per unit slip).

    The same number for practical and theoretical slip (their derivative ratio is 1 at
    zero slip, see :func:`flatbrake.tyre.slip.dzeta_dkappa`); independent of the load.
    """
    return 2.0 * params.c_px * params.a**2


def cornering_stiffness(params: BrushParams) -> float:
    r"""Cornering stiffness (2.22), :math:`C_{F\alpha} = 2 c_{py} a^2` (N per unit lateral slip = N/rad)."""
    return 2.0 * params.c_py * params.a**2


def numerical_deflection(
    params: BrushParams, zeta_x: float, zeta_y: float, fn: float, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Bristle deflections along the contact by marching a bristle from the leading edge.

    Independent of the closed forms: the contact is cut into ``n`` steps of
    :math:`h = 2a/n`. A bristle enters at :math:`\xi = a` undeformed; while it travels
    one step rearward its base moves by :math:`\zeta h` relative to its tip
    (:math:`d\delta/d(-\xi) = \zeta`, (2.12)); if the resulting shear stress
    :math:`|(c_{px}\delta_x, c_{py}\delta_y)|` exceeds the friction bound
    :math:`\mu q_n(\xi)` the tip slides and the deflection is scaled back onto the bound
    (direction kept). This handles any history, including re-adhesion.

    Parameters
    ----------
    params : BrushParams
    zeta_x, zeta_y : float
        Theoretical slips (-), finite.
    fn : float
        Normal load (N).
    n : int
        Number of steps (>= 2).

    Returns
    -------
    xi : ndarray, shape (n+1,)
        Node positions from ``+a`` (leading edge) to ``-a`` (m).
    delta_x, delta_y : ndarray, shape (n+1,)
        Deflections at the nodes (m), signed so that positive deflection gives positive
        brake (lateral) force.
    """
    if int(n) != n or n < 2:
        raise ParameterError(f"n = {n!r} is outside the allowed range [2, inf) (whole number)")
    zx, zy = float(zeta_x), float(zeta_y)
    if not (np.isfinite(zx) and np.isfinite(zy)):
        raise ParameterError(f"slips ({zeta_x!r}, {zeta_y!r}) must be finite")
    n = int(n)
    h = 2.0 * params.a / n
    xi = params.a - h * np.arange(n + 1)
    bound = params.mu * np.asarray(normal_pressure(params, xi, fn))
    dx = np.zeros(n + 1)
    dy = np.zeros(n + 1)
    px = py = 0.0
    for j in range(1, n + 1):
        px += zx * h
        py += zy * h
        stress = np.hypot(params.c_px * px, params.c_py * py)
        if stress > bound[j]:
            scale = bound[j] / stress
            px *= scale
            py *= scale
        dx[j], dy[j] = px, py
    return xi, dx, dy


def numerical_force(
    params: BrushParams, zeta_x: float, zeta_y: float, fn: float, n: int = 2000
) -> tuple[float, float]:
    r"""Steady brush forces by numerical integration of the bristle stresses (independent truth).

    .. math:: F_b = \int_{-a}^{a} c_{px}\,\delta_x\, d\xi, \qquad F_s = \int_{-a}^{a} c_{py}\,\delta_y\, d\xi

    with the deflections of :func:`numerical_deflection` and the trapezoidal rule. The
    nodal deflections are exact for the parabolic load; the quadrature error is
    :math:`O(h^2)` (the stress has a kink at the break-away point).

    Returns
    -------
    fb, fs : float
        Brake and lateral force (N).
    """
    xi, dx, dy = numerical_deflection(params, zeta_x, zeta_y, fn, n)
    h = xi[0] - xi[1]
    w = np.full(xi.shape, h)
    w[[0, -1]] = 0.5 * h
    return float(params.c_px * np.dot(w, dx)), float(params.c_py * np.dot(w, dy))


def brush_curve(
    params: BrushParams, practical_slip: np.ndarray, fn: float, slip_angle: float | None
) -> tuple[np.ndarray, np.ndarray | None]:
    r"""Steady-state brush characteristic over practical slip, for the CLI and plots.

    Without a slip angle: pure slip, :math:`F_b(\zeta_x)` with
    :math:`\zeta_x = \kappa_x/(1-\kappa_x)`. With a slip angle :math:`\alpha`: combined
    isotropic slip with :math:`\zeta_y = (1 + \zeta_x)\tan\alpha = \tan\alpha/(1-\kappa_x)`.
    The slip vector is collinear with the practical slip vector
    :math:`(\kappa_x, \tan\alpha)`, so its direction is taken from that and the locked
    wheel (:math:`\kappa_x = 1`, infinite theoretical slip) is handled exactly
    (full sliding, force :math:`\mu F_n` along :math:`(1, \tan\alpha)`).

    Parameters
    ----------
    params : BrushParams
    practical_slip : ndarray
        Practical slip :math:`\kappa_x` (-), each ``<= 1``.
    fn : float
        Normal load (N), > 0.
    slip_angle : float or None
        Slip angle (rad), ``|alpha| < pi/2``; ``None`` for pure longitudinal slip.

    Returns
    -------
    fb : ndarray
        Brake force (N).
    fs : ndarray or None
        Lateral force opposing the side slip (N), or ``None`` without a slip angle.

    Raises
    ------
    ParameterError
        For practical slip > 1, ``fn <= 0``, an out-of-range slip angle, or anisotropic
        parameters with a slip angle.
    """
    k = np.asarray(practical_slip, dtype=float)
    zeta_x = np.asarray(practical_to_theoretical(k), dtype=float)
    if slip_angle is None:
        return np.asarray(longitudinal_force(params, zeta_x, fn), dtype=float), None
    _require_isotropic(params)
    ky = np.full(k.shape, float(practical_lateral_slip(slip_angle)))
    mag, ex, ey = _unit_vector(k, ky)
    den = 1.0 - k
    sigma = np.where(den > 0.0, mag / np.where(den > 0.0, den, 1.0), np.where(mag > 0.0, np.inf, 0.0))
    fb, fs = _combined_polar(params, sigma, ex, ey, fn)
    return np.asarray(fb, dtype=float), np.asarray(fs, dtype=float)
