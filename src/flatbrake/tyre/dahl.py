r"""Dahl friction for a single bristle (thesis §2.3.1-§2.3.2, ``docs/tyre-brush-dahl.md``).

Three equivalent forms of one law, with ``xr`` the relative displacement of the bristle
base against the road and ``vr = dxr/dt``:

* force form (2.29)-(2.30), pre-sliding stiffness ``c_x`` (N/m), Coulomb force
  ``fc = mu_c f_n``:

  .. math:: \dot f_b = c_x v_r \left(1 - \frac{f_b}{f_c}\,\mathrm{sgn}\, v_r\right)

* internal-state form with load-proportional stiffness (2.31)-(2.35),
  ``fb = sigma0 f_n z``, ``c_x = sigma0 f_n``:

  .. math:: \dot z = v_r - \frac{\sigma_0 |v_r|}{\mu_c} z

* internal-state form with constant shear stiffness (2.36)-(2.38), ``fb = c_x0 z``:

  .. math:: \dot z = v_r - \frac{c_{x0} |v_r|}{\mu_c f_n} z

The last two are the first with ``z = fb / c_x``; both are the same function of an
*effective normalised stiffness* ``s0`` (``sigma0``, or ``c_x0/f_n``), as in
:mod:`flatbrake.tyre.lugre`.

Rate independence. Dividing by ``vr`` gives
:math:`dz/dx_r = 1 - \sigma_0\,\mathrm{sgn}(\dot x_r)\, z/\mu_c`, a function of the
displacement path only. Along a monotone stroke from ``(xr0, z0)`` it integrates exactly
(derivation in ``docs/tyre-brush-dahl.md``) to

.. math:: z(x_r) = s\,z_{ss} + (z_0 - s\,z_{ss})\, e^{-|x_r - x_{r0}|/z_{ss}},
    \qquad s = \mathrm{sgn}(x_r - x_{r0}),\quad z_{ss} = \mu_c/\sigma_0

which :func:`dahl_response` applies sample by sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError
from flatbrake.params import Params, choice, param

__all__ = [
    "DahlParams",
    "dahl_dz_dxr",
    "dahl_force",
    "dahl_force_rate",
    "dahl_response",
    "dahl_stroke",
    "dahl_zdot",
    "dahl_zdot_constant",
]


@dataclass(frozen=True)
class DahlParams(Params):
    """Parameters of the Dahl bristle model.

    Defaults are those of the thesis's Fig. 2.8 (``sigma0 = 50 1/m``, ``mu_c = 1``). The
    default ``c_x0`` equals ``sigma0 * 4000 N``, so both variants agree at a 4000 N load.
    """

    label = "dahl"

    sigma0: float = param(50.0, unit="1/m", lo=0.0, lo_open=True,
                          doc="normalised pre-sliding stiffness, load-proportional variant")
    mu_c: float = param(1.0, unit="-", lo=0.0, lo_open=True, doc="Coulomb friction coefficient")
    stiffness: str = choice("load", ("load", "constant"),
                            doc="'load': fb = sigma0*fn*z; 'constant': fb = c_x0*z")
    c_x0: float = param(50.0 * 4000.0, unit="N/m", lo=0.0, lo_open=True,
                        doc="constant shear (pre-sliding) stiffness (used when stiffness='constant')")

    def effective(self, fn: float) -> float:
        """Effective normalised stiffness ``s0`` (1/m) at normal load ``fn`` (N)."""
        fn = _check_fn(fn)
        return self.sigma0 if self.stiffness == "load" else self.c_x0 / fn

    def saturation(self, fn: float) -> float:
        r"""Steady sliding deformation :math:`z_{ss} = \mu_c / s_0` (m), the limit of ``|z|``."""
        return self.mu_c / self.effective(fn)


def _check_fn(fn: float) -> float:
    value = float(fn)
    if not value > 0.0:
        raise ParameterError(f"fn = {fn!r} N is outside the allowed range (0, inf)")
    return value


def _out(x: np.ndarray) -> Any:
    return x.item() if x.ndim == 0 else x


def dahl_force_rate(fb: ArrayLike, vr: ArrayLike, c_x: float, fc: float) -> Any:
    r"""Time derivative of the Dahl bristle force (2.30), in N/s.

    .. math:: \dot f_b = c_x v_r \left(1 - \frac{f_b}{f_c}\,\mathrm{sgn}\, v_r\right)

    Parameters
    ----------
    fb : float or ndarray
        Bristle force in the direction opposing the motion of the base (N).
    vr : float or ndarray
        Relative velocity (m/s).
    c_x : float
        Pre-sliding stiffness (N/m).
    fc : float
        Coulomb force ``mu_c * f_n`` (N), > 0.
    """
    v = np.asarray(vr, dtype=float)
    return _out(c_x * v * (1.0 - np.asarray(fb, dtype=float) / fc * np.sign(v)))


def dahl_zdot(z: ArrayLike, vr: ArrayLike, s0: float, mu_c: float) -> Any:
    r"""Time derivative of the Dahl deformation state (2.35), in m/s.

    .. math:: \dot z = v_r - \frac{\sigma_0 |v_r|}{\mu_c} z

    Parameters
    ----------
    z : float or ndarray
        Deformation state (m).
    vr : float or ndarray
        Relative velocity (m/s).
    s0 : float
        Effective normalised stiffness (1/m): ``sigma0``, or ``c_x0/f_n``.
    mu_c : float
        Coulomb friction coefficient (-).
    """
    v = np.asarray(vr, dtype=float)
    return _out(v - s0 * np.abs(v) * np.asarray(z, dtype=float) / mu_c)


def dahl_zdot_constant(z: ArrayLike, vr: ArrayLike, c_x0: float, mu_c: float, fn: float) -> Any:
    r"""Dahl state derivative with constant shear stiffness (2.38), in m/s.

    .. math:: \dot z = v_r - \frac{c_{x0} |v_r|}{\mu_c f_n} z
    """
    return dahl_zdot(z, vr, c_x0 / _check_fn(fn), mu_c)


def dahl_force(z: ArrayLike, s0: float, fn: float) -> Any:
    r"""Bristle force from the deformation state, :math:`f_b = s_0 f_n z` (2.31), in N.

    With ``s0 = c_x0/f_n`` this is the constant-stiffness force :math:`c_{x0} z` (2.36).
    """
    return _out(s0 * _check_fn(fn) * np.asarray(z, dtype=float))


def dahl_dz_dxr(z: ArrayLike, direction: ArrayLike, s0: float, mu_c: float) -> Any:
    r"""Slope of deformation against displacement.

    .. math:: \frac{dz}{dx_r} = 1 - s_0\,\mathrm{sgn}(\dot x_r)\, \frac{z}{\mu_c}

    Depends on the direction of motion only, not on its rate (the Dahl model is
    rate independent). Equal to 1 at ``z = 0``: in pre-sliding all relative motion
    becomes deformation.

    Parameters
    ----------
    z : float or ndarray
        Deformation state (m).
    direction : float or ndarray
        Direction of motion; only its sign is used.
    s0, mu_c : float
        Effective normalised stiffness (1/m) and Coulomb coefficient (-).
    """
    return _out(1.0 - s0 * np.sign(np.asarray(direction, dtype=float)) * np.asarray(z, dtype=float) / mu_c)


def dahl_stroke(z0: ArrayLike, dxr: ArrayLike, s0: float, mu_c: float) -> Any:
    r"""Exact deformation after a monotone displacement ``dxr`` starting from ``z0``.

    .. math:: z = s\,z_{ss} + (z_0 - s\,z_{ss})\, e^{-|\Delta x_r|/z_{ss}},
        \qquad s = \mathrm{sgn}\,\Delta x_r,\quad z_{ss} = \mu_c/s_0

    Parameters
    ----------
    z0 : float or ndarray
        Deformation at the start of the stroke (m).
    dxr : float or ndarray
        Displacement of the stroke (m), either sign; zero leaves ``z0`` unchanged.
    s0, mu_c : float
        Effective normalised stiffness (1/m) and Coulomb coefficient (-).
    """
    d = np.asarray(dxr, dtype=float)
    zss = mu_c / s0
    target = np.sign(d) * zss
    return _out(target + (np.asarray(z0, dtype=float) - target) * np.exp(-np.abs(d) / zss))


def dahl_response(
    params: DahlParams, t: ArrayLike, xr: ArrayLike, fn: float, z0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    r"""Response of a Dahl bristle to a prescribed relative displacement history.

    The displacement is taken as piecewise linear between samples (monotone on each
    interval), and :func:`dahl_stroke` is applied interval by interval, which is exact
    for that history whatever its speed. Turning points of ``xr`` must therefore be
    samples; ``t`` only orders them (the model is rate independent).

    Parameters
    ----------
    params : DahlParams
    t : array_like, shape (n,)
        Sample times (s), non-decreasing.
    xr : array_like, shape (n,)
        Relative displacement of the bristle base against the road (m).
    fn : float
        Normal load on the bristle (N), > 0.
    z0 : float
        Initial deformation (m), at ``t[0]``; 0 for an unloaded bristle.

    Returns
    -------
    z : ndarray, shape (n,)
        Deformation state (m).
    fb : ndarray, shape (n,)
        Bristle force (N), ``s0 * fn * z``.

    Raises
    ------
    ParameterError
        If ``t`` and ``xr`` are not 1-D of equal length, ``t`` decreases, or any value is
        not finite.
    """
    tt = np.asarray(t, dtype=float)
    x = np.asarray(xr, dtype=float)
    if tt.ndim != 1 or x.shape != tt.shape or tt.size == 0:
        raise ParameterError(
            f"t and xr must be 1-D arrays of equal non-zero length, got shapes {tt.shape} and {x.shape}"
        )
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(x)) and np.isfinite(z0)):
        raise ParameterError("t, xr and z0 must be finite")
    if np.any(np.diff(tt) < 0.0):
        raise ParameterError("t must be non-decreasing")
    s0 = params.effective(fn)
    zss = params.mu_c / s0
    z = np.empty_like(x)
    zi = float(z0)
    z[0] = zi
    # Scalar loop with math: this is dahl_stroke per interval, without numpy overhead.
    for i, d in enumerate(np.diff(x).tolist()):
        target = math.copysign(zss, d) if d != 0.0 else 0.0
        zi = target + (zi - target) * math.exp(-abs(d) / zss)
        z[i + 1] = zi
    return z, np.asarray(dahl_force(z, s0, fn), dtype=float)
