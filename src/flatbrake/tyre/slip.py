"""Slip kinematics of a rolling wheel (thesis §2.1, equations (2.2)-(2.11)).

Sign convention (``docs/conventions.md``): ``vx > 0`` forward, ``Omega >= 0`` rolling forward, slip
velocity ``vr = vx - re*Omega`` positive while braking. The practical slip
``kappa_x = vr/vx`` is 0 for free rolling and 1 for a locked wheel; the theoretical slip
``zeta_x = vr/vc`` uses the circumferential speed ``vc = re*Omega`` as reference and
grows to infinity as the wheel locks.

Domain of the conversions. The library assumes forward motion, ``vx > 0``, and a wheel
that does not spin backwards, ``vc >= 0``. Then

* practical slip ``kappa_x = 1 - vc/vx`` lies in ``(-inf, 1]`` (negative while driving),
* theoretical slip ``zeta_x = vx/vc - 1`` lies in ``(-1, inf]``.

A locked wheel (``kappa_x = 1``) is a legitimate state, so its theoretical slip is
returned as ``+inf`` (every brush/saturating characteristic has a finite limit there).
Values outside these intervals mean a reversed wheel or a reversed vehicle and raise
:class:`~flatbrake.errors.ParameterError` naming the argument, the offending value and
the allowed range. All functions are vectorised (scalars or arrays).

See ``docs/tyre-brush-dahl.md`` for the derivations.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError

__all__ = [
    "circumferential_speed",
    "dzeta_dkappa",
    "effective_rolling_radius",
    "practical_lateral_slip",
    "practical_slip",
    "practical_to_theoretical",
    "slip_ratio",
    "slip_velocity",
    "stiffness_practical_to_theoretical",
    "stiffness_theoretical_to_practical",
    "theoretical_lateral_slip",
    "theoretical_slip",
    "theoretical_to_practical",
]


def _as_float(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=float)


def _reject(name: str, values: np.ndarray, bad: np.ndarray, allowed: str, unit: str = "") -> None:
    """Raise ParameterError naming the first offending element, if any."""
    if np.any(bad):
        first = float(np.atleast_1d(values)[np.atleast_1d(bad)][0])
        unit_txt = f" {unit}" if unit else ""
        raise ParameterError(f"{name} = {first!r}{unit_txt} is outside the allowed range {allowed}")


def _out(x: np.ndarray) -> Any:
    """Return a Python float for 0-d results, the array otherwise."""
    return x.item() if x.ndim == 0 else x


def effective_rolling_radius(vx: ArrayLike, omega: ArrayLike) -> Any:
    r"""Effective rolling radius from a free-rolling measurement (2.2).

    .. math:: r_e = \left.\frac{v_x}{\Omega}\right|_{M_b = 0}

    Parameters
    ----------
    vx : float or ndarray
        Speed of the wheel centre while the wheel rolls freely (m/s).
    omega : float or ndarray
        Measured angular speed of the freely rolling wheel (rad/s), > 0.

    Returns
    -------
    float or ndarray
        ``re`` (m).

    Raises
    ------
    ParameterError
        If ``omega <= 0`` (a free-rolling wheel turns forward) or ``vx <= 0``.
    """
    v, w = _as_float(vx), _as_float(omega)
    _reject("omega", w, ~(w > 0.0), "(0, inf)", "rad/s")
    _reject("vx", v, ~(v > 0.0), "(0, inf)", "m/s")
    return _out(v / w)


def circumferential_speed(omega: ArrayLike, re: float) -> Any:
    r"""Circumferential speed of the wheel, :math:`v_c = r_e \Omega` (2.3), in m/s."""
    return _out(_as_float(omega) * re)


def slip_velocity(vx: ArrayLike, omega: ArrayLike, re: float) -> Any:
    r"""Longitudinal slip velocity (2.4), positive while braking.

    .. math:: v_r = v_x - v_c = v_x - r_e \Omega

    Parameters
    ----------
    vx : float or ndarray
        Wheel-centre speed (m/s).
    omega : float or ndarray
        Wheel angular speed (rad/s).
    re : float
        Effective rolling radius (m).
    """
    return _out(_as_float(vx) - re * _as_float(omega))


def practical_slip(vx: ArrayLike, omega: ArrayLike, re: float) -> Any:
    r"""Practical longitudinal slip (2.6), :math:`\kappa_x = v_r / v_x`.

    0 while rolling freely, 1 for a locked wheel, negative while driving.

    Raises
    ------
    ParameterError
        If ``vx <= 0`` (slip is undefined at standstill and not modelled in reverse) or
        ``omega < 0`` (wheel turning backwards).
    """
    v, w = _as_float(vx), _as_float(omega)
    _reject("vx", v, ~(v > 0.0), "(0, inf)", "m/s")
    _reject("omega", w, ~(w >= 0.0), "[0, inf)", "rad/s")
    return _out((v - re * w) / v)


def theoretical_slip(vx: ArrayLike, omega: ArrayLike, re: float) -> Any:
    r"""Theoretical longitudinal slip (2.7), :math:`\zeta_x = v_r / v_c`.

    Returns ``+inf`` for a locked wheel (``omega = 0`` with ``vx > 0``).

    Raises
    ------
    ParameterError
        If ``vx <= 0`` or ``omega < 0``.
    """
    v, w = _as_float(vx), _as_float(omega)
    _reject("vx", v, ~(v > 0.0), "(0, inf)", "m/s")
    _reject("omega", w, ~(w >= 0.0), "[0, inf)", "rad/s")
    vc = re * w
    safe = np.where(vc > 0.0, vc, 1.0)
    return _out(np.where(vc > 0.0, (v - vc) / safe, np.inf))


def slip_ratio(practical: ArrayLike) -> Any:
    r"""Slip ratio in ISO/SAE sign (2.8), :math:`\lambda = -\kappa_x`."""
    return _out(-_as_float(practical))


def practical_to_theoretical(kappa_x: ArrayLike) -> Any:
    r"""Theoretical from practical slip (2.9a).

    .. math:: \zeta_x = \frac{\kappa_x}{1 - \kappa_x}

    Parameters
    ----------
    kappa_x : float or ndarray
        Practical slip, in ``(-inf, 1]``.

    Returns
    -------
    float or ndarray
        Theoretical slip in ``(-1, inf]``; ``+inf`` at ``kappa_x = 1`` (locked wheel).

    Raises
    ------
    ParameterError
        If any ``kappa_x > 1`` (the wheel would turn backwards) or is NaN.
    """
    k = _as_float(kappa_x)
    _reject("kappa_x", k, ~(k <= 1.0), "(-inf, 1]")
    den = 1.0 - k
    return _out(np.where(den > 0.0, k / np.where(den > 0.0, den, 1.0), np.inf))


def theoretical_to_practical(zeta_x: ArrayLike) -> Any:
    r"""Practical from theoretical slip (2.9a).

    .. math:: \kappa_x = \frac{\zeta_x}{1 + \zeta_x}

    Parameters
    ----------
    zeta_x : float or ndarray
        Theoretical slip, in ``(-1, inf]``; ``+inf`` maps to 1.

    Raises
    ------
    ParameterError
        If any ``zeta_x <= -1`` (the vehicle would stand still or move backwards) or is NaN.
    """
    z = _as_float(zeta_x)
    _reject("zeta_x", z, ~(z > -1.0), "(-1, inf]")
    finite = np.isfinite(z)
    zf = np.where(finite, z, 0.0)
    return _out(np.where(finite, zf / (1.0 + zf), 1.0))


def practical_lateral_slip(alpha: ArrayLike) -> Any:
    r"""Practical lateral slip, :math:`\kappa_y = v_y / v_x = \tan\alpha` (2.1), slip angle in rad.

    Raises
    ------
    ParameterError
        If ``|alpha| >= pi/2`` (no forward motion component).
    """
    a = _as_float(alpha)
    _reject("alpha", a, ~(np.abs(a) < 0.5 * np.pi), "(-pi/2, pi/2)", "rad")
    return _out(np.tan(a))


def theoretical_lateral_slip(zeta_x: ArrayLike, alpha: ArrayLike) -> Any:
    r"""Theoretical lateral slip (2.9b), :math:`\zeta_y = v_y / v_c = (1 + \zeta_x)\tan\alpha`.

    Parameters
    ----------
    zeta_x : float or ndarray
        Theoretical longitudinal slip, in ``(-1, inf)``.
    alpha : float or ndarray
        Slip angle (rad), in ``(-pi/2, pi/2)``.

    Raises
    ------
    ParameterError
        If ``zeta_x`` is outside ``(-1, inf)`` (at a locked wheel ``zeta_y`` is unbounded;
        use the practical slips and their direction instead) or ``alpha`` is out of range.
    """
    z = _as_float(zeta_x)
    _reject("zeta_x", z, ~((z > -1.0) & np.isfinite(z)), "(-1, inf)")
    return _out((1.0 + z) * _as_float(practical_lateral_slip(alpha)))


def dzeta_dkappa(kappa_x: ArrayLike) -> Any:
    r"""Derivative of theoretical with respect to practical slip.

    .. math:: \frac{d\zeta_x}{d\kappa_x} = \frac{1}{(1-\kappa_x)^2} = (1 + \zeta_x)^2

    Equal to 1 at zero slip. Defined for ``kappa_x < 1``.

    Raises
    ------
    ParameterError
        If any ``kappa_x >= 1``.
    """
    k = _as_float(kappa_x)
    _reject("kappa_x", k, ~(k < 1.0), "(-inf, 1)")
    return _out(1.0 / (1.0 - k) ** 2)


def stiffness_theoretical_to_practical(df_dzeta: ArrayLike, kappa_x: ArrayLike) -> Any:
    r"""Local slope of a force characteristic w.r.t. practical slip, from the slope w.r.t. theoretical slip.

    .. math:: \frac{dF}{d\kappa_x} = \frac{dF}{d\zeta_x}\,\frac{1}{(1-\kappa_x)^2}

    At zero slip the factor is 1: the slip stiffness (2.11) is the same number in both
    slip definitions, :math:`C_\kappa = C_\zeta`. Since :math:`F_x = -F_b` and
    :math:`\lambda = -\kappa_x`, also :math:`dF_x/d\lambda = dF_b/d\kappa_x`.

    Parameters
    ----------
    df_dzeta : float or ndarray
        :math:`dF/d\zeta_x` (N per unit slip).
    kappa_x : float or ndarray
        Practical slip where the slope is taken, ``< 1``.
    """
    return _out(_as_float(df_dzeta) * _as_float(dzeta_dkappa(kappa_x)))


def stiffness_practical_to_theoretical(df_dkappa: ArrayLike, kappa_x: ArrayLike) -> Any:
    r"""Inverse of :func:`stiffness_theoretical_to_practical`.

    .. math:: \frac{dF}{d\zeta_x} = (1-\kappa_x)^2\, \frac{dF}{d\kappa_x}
    """
    return _out(_as_float(df_dkappa) / _as_float(dzeta_dkappa(kappa_x)))
