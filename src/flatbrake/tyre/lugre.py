"""LuGre friction: parameters, Stribeck function and the lumped tyre model's core laws.

These are the small pure formulas that every other part builds on (the point,
distributed and lumped models, the fit, the plants' compiled right-hand sides, the
flatness inverse). The laws used by the compiled simulator (:func:`abs_power`,
:func:`stribeck`, :func:`stribeck_of_power`, :func:`lumped_zdot`,
:func:`lugre_force_per_load`) carry ``numba.extending.register_jitable``: written with
``numpy`` operations only, the same function evaluates arrays for plots and scalars
inside ``numba``-compiled kernels.

Sign convention (``docs/conventions.md``): ``vr = vx - vc`` is the slip velocity,
positive while braking; the returned force is the brake force ``Fb`` (positive while
braking), per unit normal load where the name says ``_per_load``.

Stiffness variants (thesis §2.5.1/§2.5.2, ``docs/tyre-lugre.md``): with load-proportional
stiffness the bristle force is ``Fn sigma0 z``; with constant shear stiffness it is
``c_x0 z``. Both reduce to the same formulas with an *effective normalised stiffness*
``s0 = sigma0`` or ``s0 = c_x0 / Fn`` (see :meth:`LuGreParams.effective`), which is what
the core functions take.

The steady state of the lumped model (:func:`lumped_steady_deformation`, both Stribeck
arguments) lives here as well, so that :meth:`LuGreParams.steady_force` needs no model
module: :mod:`~flatbrake.tyre.lugre_point`, :mod:`~flatbrake.tyre.lugre_distributed` and
:mod:`~flatbrake.tyre.lugre_lumped` build on this module and never on each other's
private names.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike

from flatbrake.errors import FlatbrakeError, ParameterError
from flatbrake.params import Params, choice, param

__all__ = [
    "LUGRE_SET_A",
    "LUGRE_SET_B",
    "Kinematics",
    "LuGreParams",
    "Signal",
    "abs_power",
    "as_signal",
    "bristle_sliding_speed",
    "bristle_uniqueness_margin",
    "check_positive",
    "deformation_rate",
    "integrate_segments",
    "lugre_force_per_load",
    "lumped_steady_deformation",
    "lumped_steady_force_per_load",
    "lumped_steady_z",
    "lumped_zdot",
    "sampled_signal",
    "scale_surface",
    "stribeck",
    "stribeck_of_power",
    "time_grid",
]


@dataclass(frozen=True)
class LuGreParams(Params):
    """Parameters of the LuGre friction/tyre models (point, distributed, lumped).

    Defaults are set B (Canudas de Wit, Tsiotras, Velenis, Basset, Gissinger 2003, fitted
    to a Magic Formula curve; thesis §2.5, ``docs/tyre-lugre.md`` "Reference parameter
    sets"), with ``kappa = 1/L``.
    """

    label = "lugre"

    sigma0: float = param(181.54, unit="1/m", lo=0.0, lo_open=True,
                          doc="normalised bristle (tread) stiffness, load-proportional variant")
    sigma1: float = param(0.7, unit="s/m", lo=0.0, doc="normalised bristle damping")
    sigma2: float = param(0.0018, unit="s/m", lo=0.0, doc="normalised viscous friction")
    mu_c: float = param(0.8, unit="-", lo=0.0, lo_open=True, doc="Coulomb (sliding) friction coefficient")
    mu_s: float = param(1.55, unit="-", lo=0.0, lo_open=True, doc="static friction coefficient")
    v_s: float = param(6.57, unit="m/s", lo=0.0, lo_open=True, doc="Stribeck velocity")
    alpha: float = param(0.5, unit="-", lo=0.0, lo_open=True, hi=20.0, doc="Stribeck exponent")
    kappa: float = param(4.0, unit="1/m", lo=0.0, doc="lumped convection coefficient (lumped model)")
    length: float = param(0.25, unit="m", lo=0.0, lo_open=True, doc="contact length L (distributed model)")
    stiffness: str = choice("load", ("load", "constant"),
                            doc="'load': force Fn*sigma0*z; 'constant': force c_x0*z (shear stiffness)")
    c_x0: float = param(181.54 * 4000.0, unit="N/m", lo=0.0, lo_open=True,
                        doc="constant shear stiffness (used when stiffness='constant')")
    c_x1: float = param(0.7 * 4000.0, unit="N s/m", lo=0.0,
                        doc="constant bristle damping (used when stiffness='constant')")
    c_x2: float = param(0.0018 * 4000.0, unit="N s/m", lo=0.0,
                        doc="constant viscous friction (used when stiffness='constant')")
    sliding_speed: str = choice(
        "slip", ("slip", "bristle"),
        doc="speed in the Stribeck function: 'slip' g(vr) (thesis §2.3); 'bristle' g(vr - Dz/Dt), "
            "the bristle-tip sliding speed of thesis §2.3.4 (see docs/tyre-lugre.md)")

    def check(self) -> None:
        """Reject a bristle sliding speed that is not a unique root (:func:`bristle_sliding_speed`)."""
        if self.sliding_speed == "bristle":
            margin = bristle_uniqueness_margin(self.mu_c, self.mu_s, self.alpha)
            if margin <= 0.0:
                raise ParameterError(
                    f"{self._where('sliding_speed')} = 'bristle' needs mu_c > (mu_s - mu_c) alpha "
                    f"exp(-(1+alpha)/alpha) so that the bristle sliding speed is unique; got "
                    f"mu_c = {self.mu_c}, mu_s = {self.mu_s}, alpha = {self.alpha} (margin {margin:.3g})"
                )

    def effective(self, fn: float) -> tuple[float, float, float]:
        """Normalised ``(sigma0, sigma1, sigma2)`` at normal load ``fn`` (N).

        For ``stiffness='load'`` these are the fields themselves; for ``'constant'`` they
        are ``c_x0/fn, c_x1/fn, c_x2/fn``, so the core laws apply unchanged.
        """
        if self.stiffness == "load":
            return self.sigma0, self.sigma1, self.sigma2
        return self.c_x0 / fn, self.c_x1 / fn, self.c_x2 / fn

    def stribeck(self, vs: ArrayLike) -> Any:
        """Stribeck function ``g(vs)`` of these parameters."""
        return stribeck(vs, self.mu_c, self.mu_s, self.v_s, self.alpha)

    def steady_force(self, slip: ArrayLike, vx: ArrayLike, fn: float) -> Any:
        """Steady-state brake force (N) of the lumped model at practical slip and speed.

        Honours :attr:`sliding_speed`; with the default ``'slip'`` this is the closed form
        :func:`lumped_steady_force_per_load` times ``fn``.
        """
        if self.sliding_speed == "bristle":
            k = np.asarray(slip, dtype=float)
            s0, _, s2 = self.effective(fn)
            return fn * (s0 * lumped_steady_deformation(self, k, vx, fn) + s2 * k * vx)
        s0, _, s2 = self.effective(fn)
        return fn * lumped_steady_force_per_load(
            slip, vx, s0, s2, self.kappa, self.mu_c, self.mu_s, self.v_s, self.alpha
        )


#: Set A, "nominal" (Canudas de Wit & Tsiotras 1999; ``docs/tyre-lugre.md`` "Reference
#: parameter sets"). kappa from L is set by the slip-stiffness match of thesis §2.5.4;
#: here the large-slip value 1/L is used.
LUGRE_SET_A = LuGreParams(
    sigma0=40.0, sigma1=4.9487, sigma2=0.0018, mu_c=0.5, mu_s=0.9, v_s=12.5, alpha=0.5,
    kappa=4.0, length=0.25,
)

#: Set B, fitted to a Magic Formula curve (Canudas de Wit et al. 2003; ``docs/tyre-lugre.md``
#: "Reference parameter sets").
LUGRE_SET_B = LuGreParams()


@register_jitable
def stribeck(vs: ArrayLike, mu_c: float, mu_s: float, v_s: float, alpha: float) -> Any:
    r"""Stribeck friction curve.

    .. math:: g(v) = \mu_c + (\mu_s - \mu_c)\, e^{-|v/v_s|^{\alpha}}

    Parameters
    ----------
    vs : float or ndarray
        Sliding speed (m/s); the sign does not matter.
    mu_c, mu_s : float
        Coulomb and static friction coefficients (-).
    v_s : float
        Stribeck velocity (m/s), > 0.
    alpha : float
        Stribeck exponent (-), > 0.
    """
    return stribeck_of_power(abs_power(vs / v_s, alpha), mu_c, mu_s)


@register_jitable
def stribeck_of_power(u: Any, mu_c: float, mu_s: float) -> Any:
    r"""Stribeck curve in terms of :math:`u = |v/v_s|^\alpha`: :math:`\mu_c + (\mu_s - \mu_c) e^{-u}`.

    For callers that need ``u`` themselves (the contact Jacobian); :func:`stribeck` is
    ``stribeck_of_power(abs_power(v / v_s, alpha), mu_c, mu_s)``.
    """
    return mu_c + (mu_s - mu_c) * np.exp(-u)


@register_jitable
def abs_power(u: Any, alpha: float) -> Any:
    r""":math:`|u|^\alpha` (-), with exact fast paths for the common exponents.

    Why: ``pow`` is the most expensive operation of the plant's right-hand side;
    :math:`\alpha = 1/2` (sets A/B) is a correctly rounded ``sqrt`` and :math:`\alpha = 1`
    is ``abs``, both the value of ``pow`` to within its last-bit rounding. Any other
    :math:`\alpha > 0` uses the power; ``u`` may be a float or an array.
    """
    if alpha == 0.5:
        return np.sqrt(np.abs(u))
    if alpha == 1.0:
        return np.abs(u)
    return np.abs(u) ** alpha


@register_jitable
def lumped_zdot(z: Any, vr: Any, vc: Any, s0: float, kappa: float, g: Any) -> Any:
    r"""Time derivative of the lumped LuGre deformation (m/s).

    .. math:: \dot z = v_r - \frac{\sigma_0 |v_r|}{g(v_r)} z - \kappa |v_c| z

    Parameters
    ----------
    z : float or ndarray
        Mean bristle deformation (m).
    vr, vc : float or ndarray
        Slip velocity and circumferential speed (m/s).
    s0 : float
        Effective normalised stiffness (1/m).
    kappa : float
        Convection coefficient (1/m).
    g : float or ndarray
        Stribeck value ``g(vr)`` (-), > 0.
    """
    return vr - s0 * np.abs(vr) * z / g - kappa * np.abs(vc) * z


@register_jitable
def lugre_force_per_load(z: Any, zdot: Any, vr: Any, s0: float, s1: float, s2: float) -> Any:
    r"""LuGre friction force per unit normal load, :math:`\sigma_0 z + \sigma_1 \dot z + \sigma_2 v_r`."""
    return s0 * z + s1 * zdot + s2 * vr


def lumped_steady_z(vr: Any, vc: Any, s0: float, kappa: float, g: Any) -> Any:
    r"""Steady deformation of the lumped model, :math:`z = v_r / (\sigma_0|v_r|/g + \kappa|v_c|)`.

    Returns 0 where both ``vr`` and ``vc`` vanish (standstill).
    """
    den = s0 * np.abs(vr) / g + kappa * np.abs(vc)
    return np.where(den > 0.0, vr / np.where(den > 0.0, den, 1.0), 0.0)


def lumped_steady_force_per_load(
    slip: ArrayLike, vx: ArrayLike, s0: float, s2: float, kappa: float,
    mu_c: float, mu_s: float, v_s: float, alpha: float,
) -> Any:
    r"""Steady-state brake force per unit load of the lumped LuGre tyre.

    With practical slip :math:`k = v_r / v_x` (``vx > 0``, ``0 <= k <= 1``):

    .. math::
        \frac{F_{ss}}{F_n} = \frac{k}{k/g(k v_x) + (\kappa/\sigma_0)(1-k)} + \sigma_2 k v_x

    Parameters
    ----------
    slip : float or ndarray
        Practical slip ``kappa_x`` (-).
    vx : float or ndarray
        Vehicle speed (m/s), > 0.
    s0, s2 : float
        Effective normalised stiffness (1/m) and viscous coefficient (s/m).
    kappa : float
        Convection coefficient (1/m).
    mu_c, mu_s, v_s, alpha : float
        Stribeck parameters.
    """
    k = np.asarray(slip, dtype=float)
    v = np.asarray(vx, dtype=float)
    vr = k * v
    g = stribeck(vr, mu_c, mu_s, v_s, alpha)
    z = lumped_steady_z(vr, v - vr, s0, kappa, g)
    return s0 * z + s2 * vr


# -- §2.3.4: the Stribeck function at the true bristle sliding speed ----------------------


def bristle_uniqueness_margin(mu_c: float, mu_s: float, alpha: float) -> float:
    r"""Margin of the condition that makes the bristle sliding speed unique (-).

    The tip sliding speed :math:`w` solves :math:`h(|w|) = |w|\, g(|w|) = c` (see
    :func:`bristle_sliding_speed`). With :math:`x = (u/v_s)^\alpha`,

    .. math::
        h'(u) = \mu_c + (\mu_s - \mu_c)\, e^{-x} (1 - \alpha x)
        \ \ge\ \mu_c - (\mu_s - \mu_c)\, \alpha\, e^{-(1+\alpha)/\alpha},

    the minimum being taken at :math:`x = (1+\alpha)/\alpha`. ``h`` is strictly increasing,
    so the root is unique, exactly when the returned margin is positive (for
    ``mu_s <= mu_c`` it is at least ``mu_c``). Set B: 0.8 - 0.75 * 0.5 e^-3 = 0.781.
    """
    drop = max(mu_s - mu_c, 0.0)
    return mu_c - drop * alpha * float(np.exp(-(1.0 + alpha) / alpha))


def _inverse_flux(c: Any, mu_c: float, mu_s: float, v_s: float, alpha: float) -> Any:
    """Solve ``u g(u) = c`` for ``u >= 0`` elementwise (safeguarded Newton, bracketed).

    ``h(u) = u g(u)`` is increasing under :func:`bristle_uniqueness_margin` > 0, and
    ``c/max(mu) <= u <= c/min(mu)`` brackets the root.
    """
    c = np.asarray(c, dtype=float)
    lo = c / max(mu_c, mu_s)
    hi = c / min(mu_c, mu_s)
    u = 0.5 * (lo + hi)
    for _ in range(80):
        x = (u / v_s) ** alpha
        g = stribeck_of_power(x, mu_c, mu_s)
        h = u * g - c
        dh = g - alpha * x * (g - mu_c)  # d(u g)/du, with u dg/du = -alpha x (mu_s - mu_c) e^-x
        hi = np.where(h > 0.0, u, hi)
        lo = np.where(h <= 0.0, u, lo)
        new = u - h / dh
        new = np.where((new < lo) | (new > hi), 0.5 * (lo + hi), new)
        done = np.all(np.abs(new - u) <= 1e-15 * np.abs(new) + 1e-300)
        u = new
        if done:
            break
    return u


def bristle_sliding_speed(z: Any, vr: Any, s0: Any, params: LuGreParams) -> Any:
    r"""Sliding speed of the bristle tip relative to the road, :math:`w = v_r - Dz/Dt` (m/s).

    The bristle root moves at ``vr`` relative to the road and the tip lags it by the
    deformation, so the tip slides at ``vr - Dz/Dt`` (``Dz/Dt``: rate of deformation of one
    bristle, i.e. the material derivative in the tyre models). With the Stribeck function
    evaluated at the tip speed (thesis §2.3.4), ``Dz/Dt = vr - s0 |vr| z / g(w)`` gives the
    implicit equation

    .. math:: w\, g(w) = \sigma_0 |v_r|\, z, \qquad \operatorname{sgn} w = \operatorname{sgn} z,

    solved here exactly (to round-off) at every evaluation; the root is unique under
    :func:`bristle_uniqueness_margin`. ``w = vr`` in steady sliding, ``w = 0`` in adhesion.

    Parameters
    ----------
    z : float or ndarray
        Bristle deformation (m).
    vr : float or ndarray
        Slip velocity (m/s).
    s0 : float or ndarray
        Effective normalised stiffness (1/m), per bristle where it varies over the contact.
    params : LuGreParams
        Stribeck parameters.
    """
    c = np.abs(s0 * vr * z)
    return np.sign(z) * _inverse_flux(c, params.mu_c, params.mu_s, params.v_s, params.alpha)


def deformation_rate(z: Any, vr: Any, s0: Any, params: LuGreParams) -> Any:
    r"""Rate of deformation of one bristle, :math:`Dz/Dt = v_r - \sigma_0 |v_r| z / g(v_s)` (m/s).

    This is the point LuGre law (thesis §2.3, ``docs/tyre-lugre.md``). The tyre models
    subtract the convection:
    lumped ``dz/dt = Dz/Dt - kappa |vc| z``, distributed ``dz/dt = Dz/Dt - |vc| dz/dxi``.
    The Stribeck argument ``v_s`` is ``vr`` (``params.sliding_speed == 'slip'``) or the
    bristle-tip speed of :func:`bristle_sliding_speed` (``'bristle'``), in which case
    ``Dz/Dt = vr - w``.

    Parameters
    ----------
    z : float or ndarray
        Bristle deformation (m).
    vr : float or ndarray
        Slip velocity (m/s).
    s0 : float or ndarray
        Effective normalised stiffness (1/m).
    params : LuGreParams
        Friction parameters (Stribeck curve and sliding-speed option).
    """
    if params.sliding_speed == "slip":
        return vr - s0 * np.abs(vr) * z / params.stribeck(vr)
    return vr - bristle_sliding_speed(z, vr, s0, params)


# -- steady state of the lumped model (both Stribeck arguments) ---------------------------


def check_positive(name: str, value: float, unit: str) -> None:
    """Raise :class:`ParameterError` unless ``value`` is a finite number > 0 (message: name, unit)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) \
            or value <= 0.0:
        raise ParameterError(f"{name} = {value!r} {unit} is outside the allowed range (0, inf)")


def _bristle_tip_steady(vr: np.ndarray, vc: np.ndarray, s0: float, params: LuGreParams) -> np.ndarray:
    r"""Steady tip speed :math:`w \in [0, |v_r|]` with the Stribeck function at the bristle-tip speed.

    In steady state ``Dz/Dt = kappa |vc| z`` so ``w = |vr| - kappa|vc||z|`` and
    ``w g(w) = sigma0 |vr| |z|``; eliminating ``z``:
    :math:`q(w) = \kappa|v_c|\, w g(w) + \sigma_0 |v_r| (w - |v_r|) = 0`, increasing in ``w``.
    """
    a = params.kappa * np.abs(vc)
    b = s0 * np.abs(vr)
    top = np.abs(vr)
    lo = np.zeros_like(top)
    hi = top.copy()
    w = 0.5 * top
    for _ in range(100):
        x = (w / params.v_s) ** params.alpha
        g = stribeck_of_power(x, params.mu_c, params.mu_s)
        q = a * w * g + b * (w - top)
        dq = a * (g - params.alpha * x * (g - params.mu_c)) + b
        hi = np.where(q > 0.0, w, hi)
        lo = np.where(q <= 0.0, w, lo)
        safe = np.where(dq > 0.0, dq, 1.0)
        new = np.where(dq > 0.0, w - q / safe, 0.5 * (lo + hi))
        new = np.where((new < lo) | (new > hi), 0.5 * (lo + hi), new)
        done = np.all(np.abs(new - w) <= 1e-15 * np.abs(new) + 1e-300)
        w = new
        if done:
            break
    return w


def lumped_steady_deformation(params: LuGreParams, slip: ArrayLike, vx: float, fn: float) -> Any:
    r"""Steady deformation :math:`z_{ss}` (m) of the lumped model at practical slip and speed.

    Both Stribeck arguments (:attr:`LuGreParams.sliding_speed`):

    ``'slip'``: :math:`z_{ss} = v_r/(\sigma_0|v_r|/g(v_r) + \kappa|v_c|)`. ``'bristle'``:
    :math:`z_{ss} = \operatorname{sgn}(v_r)\, w g(w)/(\sigma_0|v_r|)` with the steady tip
    speed ``w`` of the implicit equation (see ``docs/tyre-lugre.md``).
    """
    check_positive("vx", vx, "m/s")
    check_positive("fn", fn, "N")
    k = np.asarray(slip, dtype=float)
    s0, _, s2 = params.effective(fn)
    vr = k * vx
    vc = vx - vr
    if params.sliding_speed == "slip":
        return (lumped_steady_force_per_load(k, vx, s0, s2, params.kappa, params.mu_c, params.mu_s,
                                             params.v_s, params.alpha) - s2 * vr) / s0
    flat_vr, flat_vc = np.atleast_1d(vr).ravel(), np.atleast_1d(vc).ravel()
    w = _bristle_tip_steady(flat_vr, flat_vc, s0, params)
    den = s0 * np.abs(flat_vr)
    z = np.where(den > 0.0, np.sign(flat_vr) * w * params.stribeck(w) / np.where(den > 0.0, den, 1.0), 0.0)
    return z.reshape(k.shape) if k.ndim else float(z[0])


# -- road surfaces --------------------------------------------------------------------------


def scale_surface(params: LuGreParams, factor: float) -> LuGreParams:
    r"""Scale the Stribeck curve for another road surface, :math:`g \to g/\theta`, ``factor = 1/theta``.

    Multiplies ``mu_c`` and ``mu_s`` by ``factor`` (``docs/tyre-lugre.md``; Canudas de Wit et al. 2003
    put :math:`\theta` in front of :math:`\sigma_0|v_r|/g` in the state equation, which is
    the same thing). Typical ``factor``: 1 dry, 0.6-0.7 wet, 0.3 snow, 0.1 ice. The sliding
    limit ``g/sigma0`` and the peak force scale with it, but the small-slip stiffness
    ``Fn sigma0/kappa`` does not, so the peak moves to a smaller slip.

    Raises
    ------
    ParameterError
        If ``factor`` is not a finite number > 0.
    """
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not np.isfinite(factor) \
            or factor <= 0.0:
        raise ParameterError(f"scale_surface factor = {factor!r} is outside the allowed range (0, inf)")
    return params.replace(mu_c=params.mu_c * factor, mu_s=params.mu_s * factor)


# -- prescribed inputs for the transient simulators ----------------------------------------

#: A prescribed input: a constant (float) or a function of time ``t (s) -> value``.
Signal = float | Callable[[float], float]


def as_signal(value: Signal, *, name: str = "signal") -> Callable[[float], float]:
    """Turn a constant or a callable into a function of time.

    Raises
    ------
    ParameterError
        If ``value`` is neither a finite number nor callable.
    """
    if callable(value):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ParameterError(f"{name} = {value!r} must be a finite number or a function of time")
    const = float(value)
    return lambda t: const


def sampled_signal(t: ArrayLike, values: ArrayLike) -> Callable[[float], float]:
    """Piecewise-linear signal through samples ``(t_i, values_i)``; constant outside.

    Pass ``t`` as ``breakpoints`` to the simulators so that the integrator restarts at the
    kinks.
    """
    ts = np.asarray(t, dtype=float)
    vs = np.asarray(values, dtype=float)
    if ts.ndim != 1 or ts.shape != vs.shape or ts.size < 2 or np.any(np.diff(ts) <= 0.0):
        raise ParameterError("sampled_signal needs 1-D t (strictly increasing, >= 2 samples) and values of "
                             f"the same shape; got shapes {ts.shape} and {vs.shape}")
    return lambda tt: float(np.interp(tt, ts, vs))


@dataclass(frozen=True)
class Kinematics:
    """Prescribed wheel-centre speed ``vx(t)`` and circumferential speed ``vc(t) = re Omega(t)``.

    Build with one of the constructors; the slip velocity is ``vr = vx - vc``
    (``docs/conventions.md``).

    Attributes
    ----------
    vx, vc : callable
        ``t (s) -> speed (m/s)``.
    breakpoints : tuple of float
        Times (s) where an input is not smooth; the integrators restart there.
    """

    vx: Callable[[float], float]
    vc: Callable[[float], float]
    breakpoints: tuple[float, ...] = ()

    @classmethod
    def from_speeds(cls, vx: Signal, vc: Signal, breakpoints: Sequence[float] = ()) -> Kinematics:
        """From ``vx(t)`` and ``vc(t)`` (m/s)."""
        return cls(as_signal(vx, name="vx"), as_signal(vc, name="vc"), tuple(breakpoints))

    @classmethod
    def from_wheel_speed(cls, vx: Signal, omega: Signal, radius: float,
                         breakpoints: Sequence[float] = ()) -> Kinematics:
        """From ``vx(t)`` (m/s), wheel speed ``Omega(t)`` (rad/s) and rolling radius ``re`` (m)."""
        if not radius > 0.0:
            raise ParameterError(f"radius = {radius!r} m is outside the allowed range (0, inf)")
        om = as_signal(omega, name="omega")
        return cls(as_signal(vx, name="vx"), lambda t: radius * om(t), tuple(breakpoints))

    @classmethod
    def from_slip_velocity(cls, vx: Signal, vr: Signal, breakpoints: Sequence[float] = ()) -> Kinematics:
        """From ``vx(t)`` and the slip velocity ``vr(t)`` (m/s): ``vc = vx - vr``."""
        fx, fr = as_signal(vx, name="vx"), as_signal(vr, name="vr")
        return cls(fx, lambda t: fx(t) - fr(t), tuple(breakpoints))

    @classmethod
    def from_practical_slip(cls, vx: Signal, slip: Signal, breakpoints: Sequence[float] = ()) -> Kinematics:
        """From ``vx(t)`` (m/s) and the practical slip ``kappa_x(t)`` (-): ``vc = (1 - kappa_x) vx``."""
        fx, fk = as_signal(vx, name="vx"), as_signal(slip, name="slip")
        return cls(fx, lambda t: (1.0 - fk(t)) * fx(t), tuple(breakpoints))

    def slip_velocity(self, t: float) -> float:
        """``vr(t) = vx(t) - vc(t)`` (m/s)."""
        return self.vx(t) - self.vc(t)


def time_grid(t_eval: ArrayLike) -> np.ndarray:
    """``t_eval`` as a float array; :class:`ParameterError` unless 1-D, finite, increasing, >= 2 times."""
    t = np.asarray(t_eval, dtype=float)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0.0):
        raise ParameterError("t_eval must be a 1-D, finite, strictly increasing array of >= 2 times (s)")
    return t


def integrate_segments(
    rhs: Callable[[float, np.ndarray], np.ndarray], t_eval: np.ndarray, y0: np.ndarray,
    breakpoints: Sequence[float], **solver: Any,
) -> np.ndarray:
    """Integrate ``y' = rhs(t, y)`` from ``t_eval[0]``, restarting at ``breakpoints``.

    Returns the states at ``t_eval``, shape ``(len(t_eval), len(y0))``. Restarting at the
    kinks of a prescribed input keeps the adaptive step control from stumbling over them.
    """
    from scipy.integrate import solve_ivp

    t0, t1 = float(t_eval[0]), float(t_eval[-1])
    edges = np.unique(np.concatenate(([t0, t1], [b for b in breakpoints if t0 < b < t1])))
    out = np.empty((t_eval.size, y0.size))
    out[0] = y0
    y = np.asarray(y0, dtype=float)
    for a, b in itertools.pairwise(edges):
        inside = (t_eval > a) & (t_eval <= b)
        pts = np.union1d(t_eval[inside], [b])
        sol = solve_ivp(rhs, (a, b), y, t_eval=pts, **solver)
        if not sol.success:
            raise FlatbrakeError(f"integration failed on [{a:g}, {b:g}] s: {sol.message}")
        keep = np.isin(pts, t_eval[inside])
        out[np.flatnonzero(inside)] = sol.y[:, keep].T
        y = sol.y[:, -1]
    return out
