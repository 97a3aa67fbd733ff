"""The controller's own model of the quarter car (thesis §4): parameters and packed form.

The flatness-based inverse (``docs/flatness.md``) is built on the rigid-wheel quarter car
(thesis §2.6, ``docs/plants.md``; no resistance terms) with the lumped LuGre tyre whose
force depends on the deformation only:

.. math::
    m \\dot v_x = -F_b,\\qquad J \\dot\\Omega = r_e F_b - M_b,\\qquad
    \\dot z = f(v_x, v_r, z),\\qquad F_b = F_n \\sigma_0 z \\;(\\text{or } c_{x0} z)

with :math:`v_r = v_x - r_e\\Omega` and
:math:`f(v_x, v_r, z) = v_r - \\sigma_0 |v_r| z / g(v_r) - \\kappa |v_x - v_r| z`.
The damping :math:`\\sigma_1` and the viscous term :math:`\\sigma_2` of the tyre parameters
are *not* used by this model (they would raise the relative degree's structure of the
inverse; ``docs/flatness.md``). Both stiffness variants reduce to one effective normalised
stiffness :math:`s_0 = \\sigma_0` or :math:`s_0 = c_{x0}/F_n` (:meth:`LuGreParams.effective`).

Compiled code does not take Python objects, so :meth:`ControllerModelParams.packed`
returns the model as a float64 array (layout :data:`CONTROLLER_MODEL`, indices
:class:`ModelIndex`), with the constants of the Stribeck law that the domain computations
need (computed once, here). The scalar
functions of the Stribeck law used by :mod:`flatbrake.control.flatness` live here too.

Stribeck law in the variable :math:`w = (|v_r|/v_s)^\\alpha` (smooth in ``w`` even for
``alpha < 1``, where :math:`dg/dv_r` is singular at :math:`v_r = 0`), with
:math:`\\Delta = \\mu_s - \\mu_c`:

.. math::
    g = \\mu_c + \\Delta e^{-w}, \\qquad
    H(w) = \\frac{d}{d|v_r|}\\frac{|v_r|}{g} = \\frac{g + \\Delta\\alpha w e^{-w}}{g^2},
    \\qquad
    P(w) = -\\frac{|v_r|^2 g'(|v_r|)}{g^2} = \\frac{v_s w^{1/\\alpha}\\,\\Delta\\alpha w e^{-w}}{g^2}.

``H`` gives the slope :math:`\\partial f/\\partial v_r`; ``P`` locates the peak of the
steady characteristic. See ``docs/flatness.md``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numba
import numpy as np

from flatbrake.constants import G
from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, choice, param
from flatbrake.tyre.lugre import LUGRE_SET_B, LuGreParams
from flatbrake.vehicle.params import QuarterCarParams

__all__ = [
    "CONTROLLER_MODEL",
    "FACTOR_NAMES",
    "MODEL_SOURCES",
    "PRIOR_SURFACE",
    "ROADS",
    "ControllerModelParams",
    "ModelIndex",
    "log_peak_function_dw",
    "peak_function",
    "sliding_slope",
    "sliding_slope_dw",
    "stribeck_w",
]


#: The packed (effective) controller model (:meth:`ControllerModelParams.packed`): the
#: parameters and the constants of the Stribeck law that the domain computations need.
CONTROLLER_MODEL = Layout("controller model", [
    Slot("MASS", "kg", 400.0, "corner mass m"),
    Slot("INERTIA", "kg m^2", 1.0, "wheel spin inertia J"),
    Slot("RADIUS", "m", 0.31, "rolling radius re"),
    Slot("NORMAL_LOAD", "N", 0.0, "normal tyre load Fn"),
    Slot("S0", "1/m", 0.0, "effective normalised stiffness sigma0 or c_x0/Fn"),
    Slot("KAPPA", "1/m", 0.0, "convection coefficient"),
    Slot("MU_C", "-", 0.0, "Coulomb friction"),
    Slot("MU_S", "-", 0.0, "static friction"),
    Slot("V_S", "m/s", 0.0, "Stribeck velocity"),
    Slot("ALPHA", "-", 1.0, "Stribeck exponent"),
    Slot("K_ACC", "1/s^2", 0.0, "Fn s0 / m: a = -K_ACC z"),
    Slot("W_H", "-", 0.0, "w at the maximum of H(w)"),
    Slot("H_MAX", "-", 0.0, "max_w H(w)"),
    Slot("W_P", "-", 0.0, "w at the maximum of P(w)"),
    Slot("P_MAX", "m/s", 0.0, "max_w P(w)"),
], enum="ModelIndex")
#: Index constants of :data:`CONTROLLER_MODEL` (``mp[ModelIndex.S0]`` in compiled code).
ModelIndex = CONTROLLER_MODEL.index


#: ``road``: the friction estimated online (default) or known (docs/friction-estimation.md).
ROADS: tuple[str, ...] = ("estimate", "known")
#: The built-in surface whose tyre is the prior of the estimate when ``surface`` is not given.
PRIOR_SURFACE = "dry"

#: Where the controller model's m, J, re, Fn and tyre come from.
MODEL_SOURCES: tuple[str, ...] = ("scenario", "explicit")

#: The relative error factors of :class:`ControllerModelParams` (thesis §7 sensitivity study).
FACTOR_NAMES: tuple[str, ...] = ("mu_factor", "mass_factor", "normal_load_factor", "sigma0_factor",
                                 "kappa_factor", "inertia_factor", "radius_factor")


def _factor(doc: str) -> float:
    return param(1.0, unit="-", lo=0.2, hi=5.0, doc=doc)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class ControllerModelParams(Params):
    """Parameters of the model the flatness-based controller assumes (thesis §4).

    These are the controller's beliefs, deliberately separate from the plant's: the
    sensitivity study of the thesis (§7) varies them (mu, m, Fn, sigma0, kappa, J, re) one
    at a time. ``normal_load`` is therefore its own field and not derived from ``mass``;
    :meth:`from_plant` builds the nominal model (``Fn = m G``) from plant parameters.

    In a scenario, ``source = "scenario"`` (the default) takes m, J, re, Fn and the tyre
    from the scenario's plant and first road surface (:meth:`with_plant`), so the
    controller knows the nominal car; the ``*_factor`` fields then put a relative error on
    top (``mu_factor = 0.9``: the controller believes 10 % less friction than the nominal
    surface has). Everything the controller computes uses :meth:`effective`.

    The tyre's ``sigma1``/``sigma2`` (``c_x1``/``c_x2``) are ignored: the model's tyre
    force is ``Fn sigma0 z`` (or ``c_x0 z``).
    """

    label = "controller.model"

    mass: float = param(400.0, unit="kg", lo=0.0, lo_open=True, doc="corner mass m")
    inertia: float = param(1.0, unit="kg m^2", lo=0.0, lo_open=True, doc="wheel spin inertia J")
    radius: float = param(0.31, unit="m", lo=0.0, lo_open=True, doc="effective rolling radius re")
    normal_load: float = param(400.0 * G, unit="N", lo=0.0, lo_open=True, doc="normal tyre load Fn")
    tyre: LuGreParams = field(default=LUGRE_SET_B, metadata={"doc": "lumped LuGre tyre parameters"})
    source: str = choice("scenario", MODEL_SOURCES,
                         doc="'scenario': m, J, re, Fn and the tyre are the nominal values of the scenario's "
                             "plant and first road surface (the fields above are then ignored); 'explicit': "
                             "the fields above")
    surface: str = field(default="", metadata={
        "doc": "built-in road surface whose fitted tyre parameters the model takes instead (e.g. 'dry' on a "
               "wet road: the unknown-surface case); '' for none"})
    road: str = choice("estimate", ROADS,
                       doc="'estimate': the controllers with feedback learn the road's friction while they "
                           "brake, starting from the prior 'surface' (default: the built-in dry surface); "
                           "'known': the tyre of the scenario's first road segment, or 'surface', as it is "
                           "(the thesis's studies; docs/friction-estimation.md)")
    mu_factor: float = _factor("relative error of the friction: mu_c and mu_s times this")
    mass_factor: float = _factor("relative error of the mass m")
    normal_load_factor: float = _factor("relative error of the normal load Fn (not Fn/(m g))")
    sigma0_factor: float = _factor("relative error of the tread stiffness sigma0 (or c_x0)")
    kappa_factor: float = _factor("relative error of the convection coefficient kappa")
    inertia_factor: float = _factor("relative error of the wheel inertia J")
    radius_factor: float = _factor("relative error of the rolling radius re")

    def check(self) -> None:
        if self.surface:
            from flatbrake.tyre.surfaces import SURFACES

            if self.surface not in SURFACES:
                raise ParameterError(f"{self._where('surface')} = {self.surface!r} is not a built-in "
                                     "surface; "
                                     f"known: {', '.join(SURFACES)} (or '' for none)")
        t = self.tyre
        if getattr(t, "sliding_speed", "slip") != "slip":
            raise ParameterError(
                f"{self._where('tyre')}.sliding_speed = {t.sliding_speed!r}: the flatness inverse "
                "assumes the Stribeck function of the slip velocity, g(vr); use 'slip'"
            )
        if t.mu_s < t.mu_c:
            raise ParameterError(
                f"{self._where('tyre')}.mu_s = {t.mu_s} is below mu_c = {t.mu_c}; the flatness "
                "domain computation needs a Stribeck law that falls from mu_s to mu_c (mu_s >= mu_c)"
            )

    @classmethod
    def from_plant(cls, plant: QuarterCarParams, tyre: LuGreParams) -> ControllerModelParams:
        """Nominal controller model of a rigid-wheel quarter car: same m, J, re, Fn (source explicit)."""
        return cls(source="explicit").with_plant(plant, tyre)

    def with_plant(self, plant: QuarterCarParams, tyre: LuGreParams) -> ControllerModelParams:
        """Copy whose m, J, re, Fn and tyre are the plant's (``source`` and the error factors kept).

        This is how a scenario gives the controller its nominal knowledge
        (``source = "scenario"``, resolved in :func:`flatbrake.experiments.run.build_run`). The
        tyre's ``sliding_speed`` is set to ``'slip'``, the only Stribeck argument the
        inverse knows; ``sigma1``/``sigma2`` are kept but unused by the model.
        """
        if tyre.sliding_speed != "slip":
            tyre = tyre.replace(sliding_speed="slip")
        return self.replace(mass=plant.mass, inertia=plant.inertia, radius=plant.radius,
                            normal_load=plant.normal_load, tyre=tyre)

    @property
    def has_errors(self) -> bool:
        """Whether any relative error factor differs from 1."""
        return any(getattr(self, n) != 1.0 for n in FACTOR_NAMES)

    def effective(self) -> ControllerModelParams:
        r"""The model the controller uses: every parameter times its error factor (factors then 1).

        :math:`\mu_{c,s} \to f_\mu \mu_{c,s}`, :math:`m \to f_m m`, :math:`F_n \to f_{F_n} F_n`,
        :math:`\sigma_0 \to f_{\sigma_0}\sigma_0` (:math:`c_{x0}` likewise),
        :math:`\kappa \to f_\kappa \kappa`,
        :math:`J \to f_J J`, :math:`r_e \to f_r r_e`. :meth:`packed`, :attr:`s0` and
        :attr:`k_acc` are those of the effective model.
        """
        if not self.has_errors:
            return self
        t = self.tyre
        tyre = t.replace(mu_c=t.mu_c * self.mu_factor, mu_s=t.mu_s * self.mu_factor,
                         sigma0=t.sigma0 * self.sigma0_factor, c_x0=t.c_x0 * self.sigma0_factor,
                         kappa=t.kappa * self.kappa_factor)
        ones = {n: 1.0 for n in FACTOR_NAMES}
        return self.replace(mass=self.mass * self.mass_factor, inertia=self.inertia * self.inertia_factor,
                            radius=self.radius * self.radius_factor,
                            normal_load=self.normal_load * self.normal_load_factor, tyre=tyre, **ones)

    @property
    def s0(self) -> float:
        """Effective normalised stiffness ``sigma0`` or ``c_x0/Fn`` (1/m), error factors applied."""
        e = self.effective()
        return e.tyre.effective(e.normal_load)[0]

    @property
    def k_acc(self) -> float:
        """``K = Fn s0 / m`` (1/s^2): the deceleration per unit deformation, ``a = -K z`` (effective)."""
        e = self.effective()
        return e.normal_load * e.s0 / e.mass

    def packed(self) -> np.ndarray:
        """The effective model (:meth:`effective`) as a read-only float64 array (:class:`ModelIndex`)."""
        return _pack(self.effective())


@functools.lru_cache(maxsize=256)
def _pack(model: ControllerModelParams) -> np.ndarray:
    t = model.tyre
    w_h, h_max, w_p, p_max = _stribeck_peaks(t.mu_c, t.mu_s, t.v_s, t.alpha)
    mp = CONTROLLER_MODEL.pack(
        MASS=model.mass, INERTIA=model.inertia, RADIUS=model.radius, NORMAL_LOAD=model.normal_load,
        S0=model.s0, KAPPA=t.kappa, MU_C=t.mu_c, MU_S=t.mu_s, V_S=t.v_s, ALPHA=t.alpha, K_ACC=model.k_acc,
        W_H=w_h, H_MAX=h_max, W_P=w_p, P_MAX=p_max)
    mp.flags.writeable = False
    return mp


# -- Stribeck law in w = (|vr|/v_s)^alpha: scalar, compiled ----------------------------------


@numba.njit(cache=True)
def stribeck_w(w: float, mu_c: float, mu_s: float) -> float:
    """Stribeck function as a function of ``w = (|vr|/v_s)^alpha``: ``mu_c + (mu_s-mu_c) e^-w``."""
    return mu_c + (mu_s - mu_c) * math.exp(-w)


@numba.njit(cache=True)
def sliding_slope(w: float, mu_c: float, mu_s: float, alpha: float) -> float:
    r"""Slope of the sliding term, :math:`H = d(|v_r|/g)/d|v_r| = (g + \Delta\alpha w e^{-w})/g^2` (1/-).

    Finite at ``vr = 0`` for every ``alpha > 0`` (:math:`H(0) = 1/\mu_s`), although
    :math:`g'(v_r)` is singular there for ``alpha < 1``: the singular factor
    :math:`|v_r|^{\alpha-1}` is always multiplied by :math:`|v_r|`.
    """
    e = math.exp(-w)
    d = mu_s - mu_c
    g = mu_c + d * e
    return (g + d * alpha * w * e) / (g * g)


@numba.njit(cache=True)
def sliding_slope_dw(w: float, mu_c: float, mu_s: float, alpha: float) -> float:
    r""":math:`dH/dw = (\Delta e^{-w}/g^2)\,[1 + \alpha(1-w) + 2\alpha\Delta w e^{-w}/g]`."""
    e = math.exp(-w)
    d = mu_s - mu_c
    g = mu_c + d * e
    return d * e / (g * g) * (1.0 + alpha * (1.0 - w) + 2.0 * alpha * d * w * e / g)


@numba.njit(cache=True)
def peak_function(w: float, mu_c: float, mu_s: float, v_s: float, alpha: float) -> float:
    r"""Peak function :math:`P = -|v_r|^2 g'/g^2 = v_s w^{1/\alpha}\Delta\alpha w e^{-w}/g^2` (m/s).

    The steady characteristic at speed ``vx`` peaks where :math:`P = \kappa v_x/s_0`.
    """
    e = math.exp(-w)
    d = mu_s - mu_c
    g = mu_c + d * e
    return v_s * w ** (1.0 / alpha) * d * alpha * w * e / (g * g)


@numba.njit(cache=True)
def log_peak_function_dw(w: float, mu_c: float, mu_s: float, alpha: float) -> float:
    r""":math:`d\ln P/dw = (1 + 1/\alpha)/w - 1 + 2\Delta e^{-w}/g` (strictly decreasing in ``w``)."""
    e = math.exp(-w)
    d = mu_s - mu_c
    g = mu_c + d * e
    return (1.0 + 1.0 / alpha) / w - 1.0 + 2.0 * d * e / g


@numba.njit(cache=True)
def _max_sliding_slope(grid: np.ndarray, mu_c: float, mu_s: float, alpha: float) -> float:
    """``max(sliding_slope(w) for w in grid)``: the same scalar calls, in one compiled loop."""
    best = -np.inf
    for w in grid:
        h = sliding_slope(w, mu_c, mu_s, alpha)
        if h > best or h != h:
            best = h
    return best


# -- constants of the Stribeck law, computed once per model ----------------------------------


def _stribeck_peaks(mu_c: float, mu_s: float, v_s: float, alpha: float) -> tuple[float, float, float, float]:
    """``(w_H, H_max, w_P, P_max)`` of :func:`_h_peak` and :func:`_p_peak`, kept on disk.

    Root finding needs scipy, whose import costs more than a whole run; the four numbers
    depend only on the four arguments, so they are stored by :func:`flatbrake.disk_cache.remember`
    (exactly: JSON floats round-trip) and scipy is imported only the first time.
    """
    def compute() -> dict[str, list[float]]:
        return {"peaks": [*_h_peak(mu_c, mu_s, alpha), *_p_peak(mu_c, mu_s, v_s, alpha)]}

    from flatbrake import disk_cache

    peaks = disk_cache.remember("stribeck_peaks", (float(mu_c), float(mu_s), float(v_s), float(alpha)),
                                compute)["peaks"]
    w_h, h_max, w_p, p_max = (float(v) for v in peaks)
    return w_h, h_max, w_p, p_max


def _h_peak(mu_c: float, mu_s: float, alpha: float) -> tuple[float, float]:
    """``(w_H, H_max)``: the maximum of ``H(w)``.

    ``dH/dw`` has the sign of ``q(w) = 1 + alpha(1-w) + 2 alpha Delta w e^-w / g``; ``q >= 1``
    on ``[0, 1]`` and ``q -> -inf``, so ``H`` rises first. We find the first zero of ``q``
    and check on a grid that ``H`` never exceeds its value there again (a single peak), which
    the inverse's bracket relies on.
    """
    if mu_s == mu_c:
        return 0.0, 1.0 / mu_c

    def q(w: float) -> float:
        e = math.exp(-w)
        d = mu_s - mu_c
        return 1.0 + alpha * (1.0 - w) + 2.0 * alpha * d * w * e / (mu_c + d * e)

    from scipy.optimize import brentq

    hi = 2.0
    while q(hi) > 0.0:
        hi *= 2.0
    w_h = brentq(q, 1.0, hi, xtol=1e-14, rtol=1e-14)
    h_max = sliding_slope(w_h, mu_c, mu_s, alpha)
    grid = np.linspace(w_h, w_h + 60.0, 6001)
    if _max_sliding_slope(grid, mu_c, mu_s, alpha) > h_max * (1.0 + 1e-12):
        raise ParameterError(
            f"controller.model.tyre: Stribeck law (mu_c={mu_c}, mu_s={mu_s}, alpha={alpha}) gives a "
            "slope H(w) with more than one peak; the flatness domain is not defined for it"
        )
    return float(w_h), float(h_max)


def _p_peak(mu_c: float, mu_s: float, v_s: float, alpha: float) -> tuple[float, float]:
    """``(w_P, P_max)``: ``ln P`` is strictly concave, so its maximum is the zero of ``d ln P/dw``."""
    if mu_s == mu_c:
        return 0.0, 0.0
    from scipy.optimize import brentq

    hi = 2.0 + 1.0 / alpha
    while log_peak_function_dw(hi, mu_c, mu_s, alpha) > 0.0:
        hi *= 2.0
    w_p = brentq(lambda w: log_peak_function_dw(w, mu_c, mu_s, alpha), 1e-12, hi, xtol=1e-14, rtol=1e-14)
    return float(w_p), float(peak_function(w_p, mu_c, mu_s, v_s, alpha))
