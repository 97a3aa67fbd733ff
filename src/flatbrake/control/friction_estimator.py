r"""Online estimation of the road's friction from what a car measures (``docs/friction-estimation.md``).

The thesis's limiter and inverse need the road's friction (thesis §5.3, §7: too low a value
costs distance, too high a value locks the wheel without the inner loop). A car does not
know the road; it measures its wheel speed ``Omega``, its longitudinal acceleration
``ax``, a speed estimate ``vx`` and knows its own torque command ``Mb``. Per wheel and per
controller sample, the measured friction coefficient and practical slip are

.. math::
    \mu_m = -\frac{m\,a_x}{F_n} \;(\text{``vehicle''}) \quad\text{or}\quad
    \mu_m = \frac{M_b - J\dot\Omega}{r_e F_n} \;(\text{``wheel''}), \qquad
    \kappa_m = \frac{v_x - r_e\Omega}{v_x},

all four signals low-passed with one time constant ``T_f`` so that they stay aligned (the
wheel's ``dOmega/dt`` is the derivative of the low-passed speed). Two estimators turn the
points ``(kappa_m, mu_m)`` into the road's friction:

* ``rls`` -- recursive least squares of the **friction scale** ``theta`` of the controller's
  own lumped LuGre model (thesis §2.5; the recursive fit of a friction parameter to the
  measured force/slip points is the approach of Lee, Hedrick & Yi, IEEE/ASME Trans.
  Mechatronics 9(2), 2004). The model's steady characteristic with ``g -> theta g``,

  .. math::
      h(\kappa, v_x; \theta) = \frac{\kappa}{\kappa/(\theta\,g(\kappa v_x)) + (\kappa_L/s_0)(1-\kappa)},
      \qquad \frac{\partial h}{\partial\theta} = \frac{h^2}{\theta^2 g},

  is fitted by an extended (Gauss-Newton) RLS with a prior ``theta = 1`` of variance ``P0``,
  forgetting over ``T_mem`` and a covariance reset when the normalised innovation stays
  large (a mu-jump). At small slip ``dh/dtheta`` vanishes (the characteristic is the
  tread's stiffness there, the same on every road), so the estimate moves only where the
  measurement says something about the friction. The confidence is ``1 - sqrt(P/P0)``.
* ``xbs`` -- a peak detector on the **extended braking stiffness** ``X = dmu/dkappa``, the
  slope of the characteristic at the operating point (Aguado-Rojas, Pasillas-Lépine & Loria,
  IFAC AAC 2019; used to find the informative braking intervals by Villagra, d'Andréa-Novel,
  Fliess & Mounier, NOLCOS 2010), estimated as the exponentially weighted least-squares slope
  of ``mu_m`` against ``kappa_m``. Where ``X`` falls below ``XBS_LEVEL`` times the
  small-slip stiffness the wheel is at its peak: the measured friction there *is* the peak.
  Elsewhere the estimate is at least the measured friction, and before the peak it rises
  back towards the prior at ``XBS_PROBE`` per second (the road may give more).

Either estimate becomes a friction scale ``theta`` of the controller's model; scaling the
Stribeck function scales its constants in closed form (:func:`scale_model_core`), so the
limiter's ``a_max(vx)``, the inverse and the switch of the flatness law all follow the
estimate with no root finding at run time. Slip-slope estimation (Gustafsson, Automatica
33(6), 1997), which reads the road from the small-slip stiffness, has nothing to read in
this model family: every built-in surface shares ``sigma0`` and ``kappa`` (thesis §2.5,
``docs/tyre-empirical.md``), so it is not implemented.

Everything per sample is scalar ``register_jitable`` code; the state is a float vector
declared with :class:`flatbrake.layout.Layout` (:data:`ESTIMATOR_STATE`), followed by the
scaled model (:data:`~flatbrake.control.model.CONTROLLER_MODEL`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from flatbrake.control.model import CONTROLLER_MODEL, ModelIndex, stribeck_w
from flatbrake.errors import ParameterError
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, choice, param

__all__ = [
    "ESTIMATOR_KINDS",
    "ESTIMATOR_SLOTS",
    "ESTIMATOR_STATE",
    "EST_RLS",
    "EST_XBS",
    "EstState",
    "FrictionEstimatorParams",
    "estimator_initial_state",
    "estimator_slot_values",
    "estimator_step_core",
    "measure_core",
    "model_steady_mu",
    "rls_core",
    "scale_model_core",
    "xbs_core",
]

#: ``controller.params.estimator.kind``.
ESTIMATOR_KINDS: tuple[str, ...] = ("rls", "xbs")
EST_RLS = 0
EST_XBS = 1
_FORCES: tuple[str, ...] = ("vehicle", "wheel")
_SCALINGS: tuple[str, ...] = ("characteristic", "stribeck")


@dataclass(frozen=True)
class FrictionEstimatorParams(Params):
    """The online friction estimator (``[controller.params.estimator]``; ``docs/friction-estimation.md``).

    Used when ``controller.params.model.road = "estimate"``.
    """

    label = "controller.estimator"

    kind: str = choice("rls", ESTIMATOR_KINDS,
                       doc="'rls': recursive least squares of the model's friction scale; 'xbs': peak "
                           "detector on the extended braking stiffness")
    scaling: str = choice("characteristic", _SCALINGS,
                          doc="what the friction scale theta scales: 'characteristic' the whole steady "
                              "characteristic (peak slip kept; g -> theta g, kappa -> kappa/theta), "
                              "'stribeck' the Stribeck function only (g -> theta g)")
    force: str = choice("vehicle", _FORCES,
                        doc="measured tyre force: 'vehicle' -m ax (one braked wheel), 'wheel' "
                            "(Mb - J dOmega/dt)/re from the torque command")
    filter_time: float = param(0.01, unit="s", lo=0.0, lo_open=True, hi=1.0,
                               doc="low-pass time constant of the measured friction and slip")
    memory_time: float = param(0.1, unit="s", lo=0.0, lo_open=True, hi=100.0,
                               doc="memory of the estimate (RLS forgetting; xbs: the confidence's decay)")
    noise: float = param(0.02, unit="-", lo=0.0, lo_open=True, hi=1.0,
                         doc="standard deviation of the measured friction coefficient")
    model_error: float = param(0.03, unit="-", lo=0.0, hi=1.0,
                               doc="relative error of the model's characteristic (adds to the noise)")
    prior_std: float = param(0.5, unit="-", lo=0.0, lo_open=True, hi=10.0,
                             doc="standard deviation of the prior friction scale 1 (the prior's weight)")
    reset_level: float = param(25.0, unit="-", lo=1.0, hi=1.0e6,
                               doc="low-passed normalised squared innovation above which the RLS "
                                   "forgets everything (a mu-jump)")
    scale_min: float = param(0.02, unit="-", lo=1.0e-3, hi=1.0, doc="smallest friction scale")
    scale_max: float = param(2.0, unit="-", lo=1.0, hi=10.0, doc="largest friction scale")
    v_min: float = param(2.0, unit="m/s", lo=0.0, hi=50.0, doc="no update below this speed")
    slip_gate: float = param(0.3, unit="-", lo=0.0, hi=1.0,
                             doc="rls: no update below this share of the prior's peak slip (the tyre's "
                                 "transient at the start of a stop is not its steady characteristic)")
    gate_up: float = param(2.0, unit="-", lo=0.0, hi=100.0,
                           doc="rls: below the slip gate, a point more than this many standard deviations "
                               "of the innovation above the model still counts (a low-to-high jump, where "
                               "the wheel rolls at a small slip; docs/friction-estimation.md §3; 0: none)")
    slip_min: float = param(0.0005, unit="-", lo=0.0, hi=0.5, doc="no update below this practical slip")
    xbs_level: float = param(0.1, unit="-", lo=0.0, hi=1.0,
                             doc="xbs: the wheel is at its peak where dmu/dslip falls below this share of "
                                 "the small-slip stiffness")
    xbs_time: float = param(0.03, unit="s", lo=0.0, lo_open=True, hi=10.0,
                            doc="xbs: memory of the slope regression")
    xbs_probe: float = param(1.0, unit="1/s", lo=0.0, hi=100.0,
                             doc="xbs: relative rate at which the estimate rises towards the prior before "
                                 "the peak")

    above_prior_time: float = param(0.05, unit="s", lo=0.0, hi=10.0,
                                    doc="the controller's model follows an estimate above the prior (a "
                                        "road better than the prior) low-passed over this time; below the "
                                        "prior at once (0: at once above it too)")

    def check(self) -> None:
        if not self.scale_min < self.scale_max:
            raise ParameterError(f"{self._where('scale_min')} = {self.scale_min} must be below "
                                 f"{self._where('scale_max')} = {self.scale_max}")

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind` for the compiled path."""
        return EST_RLS if self.kind == "rls" else EST_XBS


#: The estimator's slots of a controller's packed parameters (the defaults: road known).
ESTIMATOR_SLOTS: tuple[Slot, ...] = (
    Slot("ROAD", "-", 0.0, "0: the model's friction as given (road known); 1: estimated online"),
    Slot("EST_KIND", "-", 0.0, "estimator: 0 'rls', 1 'xbs'"),
    Slot("EST_SCALING", "-", 0.0, "theta scales: 0 the whole characteristic, 1 the Stribeck function only"),
    Slot("EST_GATE", "-", 0.3, "RLS: no update below this share of the prior's peak slip"),
    Slot("EST_GATE_UP", "-", 0.0, "RLS: below the gate, points this many innovation deviations above the "
                                  "model still count (0: none)"),
    Slot("EST_FORCE", "-", 0.0, "measured force: 0 'vehicle' (-m ax), 1 'wheel' ((Mb - J dOmega/dt)/re)"),
    Slot("EST_T_F", "s", 0.01, "low-pass time constant of the measured friction and slip"),
    Slot("EST_T_MEM", "s", 0.1, "memory of the estimate"),
    Slot("EST_NOISE", "-", 0.02, "standard deviation of the measured friction coefficient"),
    Slot("EST_REL", "-", 0.03, "relative error of the model's characteristic"),
    Slot("EST_P0", "-", 0.25, "prior variance of the friction scale"),
    Slot("EST_RESET", "-", 25.0, "normalised squared innovation that resets the covariance"),
    Slot("EST_SCALE_MIN", "-", 0.02, "smallest friction scale"),
    Slot("EST_SCALE_MAX", "-", 2.0, "largest friction scale"),
    Slot("EST_V_MIN", "m/s", 2.0, "no update below this speed"),
    Slot("EST_SLIP_MIN", "-", 0.0005, "no update below this practical slip"),
    Slot("XBS_LEVEL", "-", 0.1, "share of the small-slip stiffness that marks the peak"),
    Slot("XBS_T", "s", 0.03, "memory of the slope regression"),
    Slot("XBS_PROBE", "1/s", 1.0, "relative rate of the estimate back towards the prior before the peak"),
    Slot("EST_T_UP", "s", 0.0, "time constant of the model's friction scale above the prior (0: none)"),
)
#: The estimator's parameter block on its own (tests, :func:`estimator_step_core`).
ESTIMATOR_PARAMS = Layout("friction estimator parameters", list(ESTIMATOR_SLOTS), enum="EstParam")
EstParam = ESTIMATOR_PARAMS.index

#: The estimator's state; the scaled controller model (:data:`CONTROLLER_MODEL`) follows it.
ESTIMATOR_STATE = Layout("friction estimator state", [
    Slot("STARTED", "-", 0.0, "0 before the first sample"),
    Slot("THETA", "-", 1.0, "the estimated friction scale"),
    Slot("P", "-", 0.25, "RLS: variance of THETA"),
    Slot("NIS", "-", 0.0, "RLS: low-passed normalised squared innovation"),
    Slot("CONF", "-", 0.0, "confidence of the estimate, 0 (prior) to 1"),
    Slot("MU_F", "-", 0.0, "low-passed measured friction coefficient"),
    Slot("MU_PREV", "-", 0.0, "MU_F of the previous sample"),
    Slot("VR_F", "m/s", 0.0, "low-passed measured slip velocity"),
    Slot("VX_F", "m/s", 0.0, "low-passed measured speed"),
    Slot("OM_F", "rad/s", 0.0, "low-passed wheel speed (force 'wheel')"),
    Slot("MB_F", "N m", 0.0, "low-passed torque command (force 'wheel')"),
    Slot("M_K", "-", 0.0, "xbs: weighted mean slip"),
    Slot("M_MU", "-", 0.0, "xbs: weighted mean friction"),
    Slot("S_KK", "-", 0.0, "xbs: weighted variance of the slip"),
    Slot("S_KMU", "-", 0.0, "xbs: weighted covariance of slip and friction"),
    Slot("SLOPE", "-", 0.0, "xbs: extended braking stiffness dmu/dslip"),
    Slot("MU_HAT", "-", 0.0, "xbs: estimated peak friction coefficient"),
    Slot("H1_F", "-", 0.0, "rls: the regressor, the steady friction h1 at the measured slip, low-passed"),
    Slot("EXCESS", "-", 0.0, "the model's scale above the prior: THETA - 1 low-passed over EST_T_UP"),
], enum="EstState", tail="the scaled controller model (CONTROLLER_MODEL)")
EstState = ESTIMATOR_STATE.index
_MODEL_AT = ESTIMATOR_STATE.size
#: Length of the estimator's state block (scalars + the scaled model).
ESTIMATOR_STATE_SIZE = ESTIMATOR_STATE.size + CONTROLLER_MODEL.size


def estimator_slot_values(road: str, p: FrictionEstimatorParams) -> dict[str, float]:
    """Values of :data:`ESTIMATOR_SLOTS` for ``model.road = road`` and the estimator group ``p``."""
    return {
        "ROAD": 1.0 if road == "estimate" else 0.0,
        "EST_KIND": float(p.kind_code),
        "EST_SCALING": 0.0 if p.scaling == "characteristic" else 1.0,
        "EST_GATE": p.slip_gate,
        "EST_GATE_UP": p.gate_up,
        "EST_FORCE": 0.0 if p.force == "vehicle" else 1.0,
        "EST_T_F": p.filter_time,
        "EST_T_MEM": p.memory_time,
        "EST_NOISE": p.noise,
        "EST_REL": p.model_error,
        "EST_P0": p.prior_std ** 2,
        "EST_RESET": p.reset_level,
        "EST_SCALE_MIN": p.scale_min,
        "EST_SCALE_MAX": p.scale_max,
        "EST_V_MIN": p.v_min,
        "EST_SLIP_MIN": p.slip_min,
        "XBS_LEVEL": p.xbs_level,
        "XBS_T": p.xbs_time,
        "XBS_PROBE": p.xbs_probe,
        "EST_T_UP": p.above_prior_time,
    }


def estimator_initial_state(mp0: np.ndarray) -> np.ndarray:
    """The estimator's state block at reset: the prior (scale 1), the model as given."""
    return np.concatenate([ESTIMATOR_STATE.defaults(), np.asarray(mp0, dtype=float)])


# -- compiled cores ----------------------------------------------------------------------------


@register_jitable(inline="always")
def scale_model_core(mp0: Any, theta: float, characteristic: bool, out: Any) -> None:
    r"""``out`` = the model ``mp0`` with its friction scaled by ``theta``.

    ``characteristic``: the whole steady characteristic, ``F_ss -> theta F_ss`` at every slip
    (``g -> theta g`` and ``kappa -> kappa/theta``: ``z_ss = vr/(s0 vr/g + kappa vc)`` scales
    with ``theta``; the peak slip stays). Otherwise the Stribeck function only, ``g -> theta g``.

    ``mu_c, mu_s`` scale with ``theta``; ``H = d(|vr|/g)/d|vr|`` and the peak function
    ``P = -|vr|^2 g'/g^2`` scale with ``1/theta`` at fixed ``w = (|vr|/v_s)^alpha``, so the
    abscissae ``w_H, w_P`` stay and ``H_max, P_max`` divide by ``theta`` (the same model as
    ``mu_factor = theta``, without the root finding). With ``kappa/theta`` the peak condition
    ``P = kappa vx/s0`` scales like ``P``, so the peak's ``w`` stays too.
    """
    for i in range(out.size):
        out[i] = mp0[i]
    if characteristic:
        out[ModelIndex.KAPPA] = mp0[ModelIndex.KAPPA] / theta
    out[ModelIndex.MU_C] = theta * mp0[ModelIndex.MU_C]
    out[ModelIndex.MU_S] = theta * mp0[ModelIndex.MU_S]
    out[ModelIndex.H_MAX] = mp0[ModelIndex.H_MAX] / theta
    out[ModelIndex.P_MAX] = mp0[ModelIndex.P_MAX] / theta


@register_jitable(inline="always")
def model_steady_mu(k: float, vx: float, theta: float, characteristic: bool, mp0: Any) -> tuple[float, float]:
    r"""``(h, dh/dtheta)``: the model's steady friction at practical slip ``k`` with scale ``theta``.

    ``characteristic``: :math:`h = \theta h_1`, :math:`h_1 = k/(k/g + (\kappa/s_0)(1-k))`
    (linear in ``theta``); otherwise :math:`h = k/(k/(\theta g) + (\kappa/s_0)(1-k))`,
    :math:`\partial h/\partial\theta = h^2/(\theta^2 g)`.
    """
    w = (k * vx / mp0[ModelIndex.V_S]) ** mp0[ModelIndex.ALPHA]
    g = stribeck_w(w, mp0[ModelIndex.MU_C], mp0[ModelIndex.MU_S])
    c = mp0[ModelIndex.KAPPA] / mp0[ModelIndex.S0]
    if characteristic:
        h1 = k / (k / g + c * (1.0 - k))
        return theta * h1, h1
    h = k / (k / (theta * g) + c * (1.0 - k))
    return h, h * h / (theta * theta * g)


@register_jitable(inline="always")
def measure_core(es: Any, ep: Any, mp0: Any, vx: float, om: float, ax: float, ok: bool, re_k: float,
                 mb_prev: float, a: float, dt: float) -> tuple[float, float, float]:
    """Low-pass the measurements; returns ``(vx_f, slip_f, mu_f)`` (aligned by one time constant).

    ``a = 1 - exp(-dt/T_f)``. The RLS's regressor, the unscaled steady friction ``h1`` at the
    slip of the sample, passes the same low-pass (``H1_F``): the low-pass of ``theta h1(k)`` is
    ``theta`` times the low-pass of ``h1(k)``, whereas ``h1`` of the low-passed slip lies above
    the low-passed friction wherever the slip moves along the concave characteristic (the
    apply at the start of a stop).
    """
    if es[EstState.STARTED] == 0.0:
        es[EstState.VX_F] = vx
        es[EstState.OM_F] = om
        es[EstState.MB_F] = mb_prev
        es[EstState.VR_F] = 0.0
        es[EstState.MU_F] = 0.0
        es[EstState.H1_F] = 0.0
        es[EstState.THETA] = 1.0
        es[EstState.P] = ep[EstParam.EST_P0]
        es[EstState.MU_HAT] = math.nan
        es[EstState.SLOPE] = mp0[ModelIndex.S0] / mp0[ModelIndex.KAPPA]  # before the peak
        es[EstState.STARTED] = 1.0
    if ok:
        fn = mp0[ModelIndex.NORMAL_LOAD]
        if ep[EstParam.EST_FORCE] > 0.0:
            om_f_new = es[EstState.OM_F] + a * (om - es[EstState.OM_F])
            es[EstState.MB_F] += a * (mb_prev - es[EstState.MB_F])
            om_dot = (om_f_new - es[EstState.OM_F]) / dt
            es[EstState.OM_F] = om_f_new
            mu = (es[EstState.MB_F] - mp0[ModelIndex.INERTIA] * om_dot) / (mp0[ModelIndex.RADIUS] * fn)
            es[EstState.MU_F] = mu
        else:
            es[EstState.MU_F] += a * (-mp0[ModelIndex.MASS] * ax / fn - es[EstState.MU_F])
        vr = vx - re_k * om
        es[EstState.VX_F] += a * (vx - es[EstState.VX_F])
        es[EstState.VR_F] += a * (vr - es[EstState.VR_F])
        k = min(max(vr / vx, 0.0), 1.0) if vx > 0.0 else 0.0
        es[EstState.H1_F] += a * (model_steady_mu(k, vx, 1.0, True, mp0)[1] - es[EstState.H1_F])
    vx_f = es[EstState.VX_F]
    slip = es[EstState.VR_F] / vx_f if vx_f > 0.0 else 0.0
    return vx_f, slip, es[EstState.MU_F]


@register_jitable(inline="always")
def rls_core(es: Any, ep: Any, mp0: Any, vx: float, k: float, mu: float, mu_prior: float, k_prior: float,
             a: float, lam: float, dt: float) -> None:
    """One (extended) RLS step of the friction scale ``THETA`` on the point ``(k, mu)`` at speed ``vx``.

    ``mu_prior``, ``k_prior``: the prior model's peak at ``vx``; ``a = 1 - exp(-dt/T_f)``,
    ``lam = exp(-dt/T_mem)``. Points below ``EST_GATE`` times the peak slip are not used; the
    scale is kept where the model's peak is at least the measured friction. Scaling the whole
    characteristic, the regressor is the low-passed ``h1`` (``H1_F``, :func:`measure_core`).
    """
    # the road gives at least the friction measured: the model's peak may not lie below it
    # (the scaled model's peak is at least theta times the prior's)
    theta_lo = min((mu - ep[EstParam.EST_NOISE]) / mu_prior, ep[EstParam.EST_SCALE_MAX])
    below = k < ep[EstParam.EST_GATE] * k_prior
    if below and not ep[EstParam.EST_GATE_UP] > 0.0:
        es[EstState.THETA] = max(es[EstState.THETA], theta_lo)
        return
    p0 = ep[EstParam.EST_P0]
    theta = es[EstState.THETA]
    p = min(es[EstState.P] / lam, p0)
    if ep[EstParam.EST_SCALING] == 0.0:
        phi = es[EstState.H1_F]
        h = theta * phi
    else:
        h, phi = model_steady_mu(k, vx, theta, False, mp0)
    # a steady characteristic describes the tyre only after its relaxation: a point taken while
    # the friction changes fast counts less (relaxation time 1/(s0 vr/g + kappa vc) <= 1/(kappa vc))
    t_relax = 1.0 / (mp0[ModelIndex.KAPPA] * vx * (1.0 - k)
                     + mp0[ModelIndex.S0] * k * vx / mp0[ModelIndex.MU_S])
    r = (ep[EstParam.EST_NOISE] ** 2 + (ep[EstParam.EST_REL] * h) ** 2
         + (t_relax * (mu - es[EstState.MU_PREV]) / dt) ** 2)
    s = phi * phi * p + r
    e = mu - h
    if below and not e > ep[EstParam.EST_GATE_UP] * math.sqrt(s):
        # below the gate only a point with clearly more friction than the model counts (the
        # apply's transient, force behind slip, reads as less; noise alone would bias it up)
        es[EstState.THETA] = max(theta, theta_lo)
        return
    es[EstState.NIS] += a * (e * e / s - es[EstState.NIS])
    if es[EstState.NIS] > ep[EstParam.EST_RESET]:
        # the road changed: forget what was learnt (the innovation stayed far outside its spread)
        p = p0
        s = phi * phi * p + r
        es[EstState.NIS] = 0.0
    gain = p * phi / s
    theta = min(max(theta + gain * e, ep[EstParam.EST_SCALE_MIN]), ep[EstParam.EST_SCALE_MAX])
    theta = max(theta, theta_lo)
    es[EstState.THETA] = theta
    es[EstState.P] = (1.0 - gain * phi) * p
    es[EstState.CONF] = 1.0 - math.sqrt(es[EstState.P] / p0)


@register_jitable(inline="always")
def xbs_core(es: Any, ep: Any, mp0: Any, vx: float, k: float, mu: float, mu_prior: float, dt: float) -> None:
    """One step of the peak detector on the extended braking stiffness; sets ``THETA`` from ``MU_HAT``."""
    a = 1.0 - math.exp(-dt / ep[EstParam.XBS_T])
    es[EstState.M_K] += a * (k - es[EstState.M_K])
    es[EstState.M_MU] += a * (mu - es[EstState.M_MU])
    dk = k - es[EstState.M_K]
    dmu = mu - es[EstState.M_MU]
    es[EstState.S_KK] += a * (dk * dk - es[EstState.S_KK])
    es[EstState.S_KMU] += a * (dk * dmu - es[EstState.S_KMU])
    if es[EstState.S_KK] > 1.0e-8:  # slip excitation: the slope is observable
        es[EstState.SLOPE] = es[EstState.S_KMU] / es[EstState.S_KK]
    mu_hat = es[EstState.MU_HAT]
    if not math.isfinite(mu_hat):
        mu_hat = mu_prior
    stiffness = mp0[ModelIndex.S0] / mp0[ModelIndex.KAPPA]
    at_peak = es[EstState.SLOPE] < ep[EstParam.XBS_LEVEL] * stiffness
    if at_peak:
        mu_hat += a * (mu - mu_hat)  # at (or beyond) the peak the measured friction is the peak
        es[EstState.CONF] = 1.0
    else:
        mu_hat = max(mu_hat, mu)  # the road gives at least what is measured
        if mu_hat < mu_prior:
            mu_hat = min(mu_prior, mu_hat * (1.0 + ep[EstParam.XBS_PROBE] * dt))
        es[EstState.CONF] *= math.exp(-dt / ep[EstParam.EST_T_MEM])
    es[EstState.MU_HAT] = mu_hat
    theta = mu_hat / mu_prior if mu_prior > 0.0 else 1.0
    es[EstState.THETA] = min(max(theta, ep[EstParam.EST_SCALE_MIN]), ep[EstParam.EST_SCALE_MAX])


@register_jitable(inline="always")
def model_scale_core(es: Any, ep: Any, dt: float) -> float:
    """The friction scale of the model the controller uses: the estimate, slower above the prior.

    At or below the prior (``THETA <= 1``) the estimate as it is (a road that gives less is
    believed at once); above it ``1 + min(EXCESS, THETA - 1)``, ``EXCESS`` the excess
    ``THETA - 1`` low-passed over ``EST_T_UP`` (``docs/friction-estimation.md`` §5).
    """
    theta = es[EstState.THETA]
    t_up = ep[EstParam.EST_T_UP]
    if not t_up > 0.0:
        return theta
    if theta <= 1.0:
        es[EstState.EXCESS] = 0.0
        return theta
    excess = es[EstState.EXCESS] + (1.0 - math.exp(-dt / t_up)) * (theta - 1.0 - es[EstState.EXCESS])
    es[EstState.EXCESS] = excess
    return 1.0 + min(excess, theta - 1.0)


@register_jitable
def estimator_step_core(es: Any, ep: Any, mp0: Any, vx: float, om: float, ax: float, ok: bool,
                        ok_ax: bool, re_k: float, mb_prev: float, braking: bool, a_prior: float,
                        vr_prior: float, dt: float) -> float:
    """One sample of the friction estimator: updates ``es`` and its scaled model; returns ``THETA``.

    ``es`` is the estimator's state block (:data:`ESTIMATOR_STATE` + the scaled model), ``ep``
    the :data:`ESTIMATOR_SLOTS` values, ``mp0`` the controller's prior model and
    ``(a_prior, vr_prior)`` its peak at ``vx`` (:func:`~flatbrake.control.flatness.peak_core`;
    the controller's own peak search serves). The estimate is updated only while braking,
    above ``EST_V_MIN`` and ``EST_SLIP_MIN``, with valid signals.
    """
    es[EstState.MU_PREV] = es[EstState.MU_F]
    a = 1.0 - math.exp(-dt / ep[EstParam.EST_T_F])
    vx_f, k, mu = measure_core(es, ep, mp0, vx, om, ax, ok and (ok_ax or ep[EstParam.EST_FORCE] > 0.0),
                               re_k, mb_prev, a, dt)
    update = (braking and ok and vx_f > ep[EstParam.EST_V_MIN] and k > ep[EstParam.EST_SLIP_MIN]
              and k < 1.0 and math.isfinite(mu))
    if update:
        mu_prior = a_prior * mp0[ModelIndex.MASS] / mp0[ModelIndex.NORMAL_LOAD]
        if ep[EstParam.EST_KIND] == EST_RLS:
            k_prior = vr_prior / vx if vx > 0.0 else 1.0  # a speed reading of 0: no point passes the gate
            lam = math.exp(-dt / ep[EstParam.EST_T_MEM])
            rls_core(es, ep, mp0, vx_f, k, mu, mu_prior, k_prior, a, lam, dt)
        else:
            xbs_core(es, ep, mp0, vx_f, k, mu, mu_prior, dt)
    theta = model_scale_core(es, ep, dt)
    scale_model_core(mp0, theta, ep[EstParam.EST_SCALING] == 0.0, es[_MODEL_AT:])
    return theta
