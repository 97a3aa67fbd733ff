r"""Feedback loops of the thesis controller (thesis §6, ``docs/feedback.md``): parameters, compiled cores.

* **Inner loop** (§6.2, the ABS function): the measured wheel speed tracks
  :math:`\Omega_{ref} = (v_{x,meas} - v_{r,ref})/r_e`, with :math:`v_{r,ref}` from the
  inverse and the *measured* vehicle speed,

  .. math::
      M_b = M_{b,ff} + K_p (\Omega_{meas} - \Omega_{ref})
            + \frac{K_p}{T_i}\int (\Omega_{meas} - \Omega_{ref})\,dt

  (P or PI; conditional integration as anti-windup at ``0``, ``torque_max`` and the rate limit).
  In the kinematic conversions ``r_e`` is the radius measured on the free-rolling wheel
  (:func:`rolling_radius_core`), so a wrong model radius does not bias the slip.
* **Outer loop** (§6.1) on the flat coordinates: a correction :math:`(\delta a, \delta j, \delta u)`
  added to the planned flag :math:`(a_d, j_d, u_d)` before the inverse, integrated as a chain
  :math:`\delta a' = \delta j`, :math:`\delta j' = \delta u`, so the commanded flag is
  consistent (``a_c' = j_c``, ``j_c' = u_c``). Variants of :math:`\delta u`:

  - ``pid``: :math:`k_2 (j_d - \hat j) + k_1 (a_d - a_m) + k_0 (v_d - v_m) [+ k_I \int (v_d - v_m)]`;
  - ``pd``: :math:`k_2 (j_d - \hat j) + k_1 (a_d - a_m)` (measured deceleration only);
  - ``jerk``: :math:`\delta j \to k (a_d - a_m)` through a lag :math:`T_c`,
    :math:`\delta u = (k (a_d - a_m) - \delta j)/T_c` (jerk assigned by feedback of the
    measured deceleration).

  Gains by pole placement on the triple integrator (:func:`outer_gains`, ``docs/feedback.md``).
* **Switching** (§6.3): the outer loop is blended out (factor :math:`\beta` ramped to 0 over
  ``blend_time``) while the wheel works near the friction peak, judged from the *measured*
  slip velocity through the controller's model (:func:`peak_ratio_core`), and the car
  decelerates less than planned; it is blended back in below a lower level or when the
  plan is met again (hysteresis, :func:`switch_core`). While off, the correction is held
  (:math:`\delta u = -2p\,\delta j`: the jerk correction decays, :math:`\delta a` stays), so
  the inner loop keeps the wheel at the slip where the outer loop stopped.

Every per-step function is scalar ``numba`` code (suffix ``_core``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from flatbrake.control.flatness import peak_core
from flatbrake.control.model import ModelIndex, stribeck_w
from flatbrake.errors import ParameterError
from flatbrake.params import Params, choice, param

__all__ = [
    "INNER_KINDS",
    "OUTER_KINDS",
    "SWITCH_KINDS",
    "InnerLoopParams",
    "OuterLoopParams",
    "SwitchParams",
    "blend_step_core",
    "characteristic_gains",
    "inner_integrate_core",
    "outer_correction_core",
    "outer_gains",
    "peak_ratio",
    "peak_ratio_at_core",
    "peak_ratio_core",
    "rolling_radius_core",
    "switch_core",
]

INNER_KINDS: tuple[str, ...] = ("pi", "p", "off")
OUTER_KINDS: tuple[str, ...] = ("pid", "pd", "jerk", "off")
SWITCH_KINDS: tuple[str, ...] = ("model", "fixed", "never")

# integer codes for the compiled step
INNER_PI, INNER_P, INNER_OFF = 0, 1, 2
OUTER_PID, OUTER_PD, OUTER_JERK, OUTER_OFF = 0, 1, 2, 3
SWITCH_MODEL, SWITCH_FIXED, SWITCH_NEVER = 0, 1, 2


@dataclass(frozen=True)
class InnerLoopParams(Params):
    """Inner wheel-speed loop (thesis §6.2). Default gain: ``docs/feedback.md`` §2."""

    label = "controller.inner"

    kind: str = choice("pi", INNER_KINDS, doc="'pi', 'p' or 'off' (feed-forward only)")
    gain: float = param(30.0, unit="N m s/rad", lo=0.0, hi=1.0e5,
                        doc="K_p: torque per wheel-speed error Omega_meas - Omega_ref")
    integral_time: float = param(0.2, unit="s", lo=0.0, lo_open=True, hi=100.0,
                                 doc="T_i of the PI variant (K_i = K_p/T_i)")
    radius_estimate: bool = field(default=True, metadata={
        "doc": "convert wheel speed <-> circumferential speed with the rolling radius estimated from "
               "the measurement while the wheel rolls free (vx/Omega before braking), not with "
               "the model's radius (docs/feedback.md §8)"})
    free_torque: float = param(0.0, unit="N m", lo=0.0, hi=1.0e4,
                               doc="the wheel counts as free rolling for the radius estimate while there is "
                                   "no brake request and the applied torque is at most this (0: no torque "
                                   "at all; a braked wheel slips and would bias the estimate)")
    radius_filter_time: float = param(0.5, unit="s", lo=0.0, hi=10.0,
                                      doc="time constant of the low-pass on vx/Omega while free rolling "
                                          "(the first sample initialises it)")
    error_filter_time: float = param(0.0, unit="s", lo=0.0, hi=0.1,
                                     doc="time constant of a first-order low-pass on the wheel-speed error "
                                         "of the proportional term (0: none); the integral takes the error "
                                         "as it is (docs/wheel-filter.md §5)")
    noise_band: float = param(4.0, unit="-", lo=0.0, hi=100.0,
                              doc="the proportional term acts on the wheel-speed error e as e^3/(e^2 + b^2), "
                                  "b this many standard deviations of the wheel filter's speed estimate at "
                                  "the learnt reading noise (0: none; docs/wheel-filter.md §6)")

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind` for the compiled path."""
        return INNER_KINDS.index(self.kind)


@dataclass(frozen=True)
class OuterLoopParams(Params):
    """Outer deceleration loop on the flat coordinates (thesis §6.1). Poles: ``docs/feedback.md`` §3."""

    label = "controller.outer"

    kind: str = choice("pid", OUTER_KINDS,
                       doc="'pid': state feedback on (v, a, j) with feed-forward; 'pd': on the measured "
                           "deceleration only; 'jerk': jerk assigned by feedback of the measured "
                           "deceleration; 'off'")
    pole: float = param(6.0, unit="rad/s", lo=0.0, lo_open=True, hi=1.0e3,
                        doc="p: all closed-loop poles of the error dynamics at s = -p")
    integral: bool = field(default=False, metadata={
        "doc": "'pid': add the integral of the speed error (four poles at -pole instead of three)"})
    derivative_time: float = param(0.02, unit="s", lo=0.0, lo_open=True, hi=1.0,
                                   doc="time constant of the filtered derivative of the measured "
                                       "acceleration (jerk estimate)")
    filtered_derivative_time: float = param(0.05, unit="s", lo=0.0, lo_open=True, hi=1.0,
                                            doc="the same where the controller filters its measurements "
                                                "(a tone wheel: the wheel filter on), against the "
                                                "accelerometer's noise (docs/feedback.md §3)")

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind` for the compiled path."""
        return OUTER_KINDS.index(self.kind)


@dataclass(frozen=True)
class SwitchParams(Params):
    """When the outer loop is switched off and on again (thesis §6.3)."""

    label = "controller.switch"

    kind: str = choice("model", SWITCH_KINDS,
                       doc="'model': by the model's force at the measured slip relative to its peak; "
                           "'fixed': by fixed practical-slip thresholds; 'never': outer loop always on")
    off_level: float = param(0.97, unit="-", lo=0.0, lo_open=True, hi=1.0,
                             doc="'model': off when the model's steady force at the measured slip "
                                 "exceeds this share of its peak (or the slip is beyond the peak)")
    on_level: float = param(0.9, unit="-", lo=0.0, lo_open=True, hi=1.0,
                            doc="'model': back on below this share (before the peak)")
    off_slip: float = param(0.15, unit="-", lo=0.0, lo_open=True, hi=1.0,
                            doc="'fixed': off above this measured practical slip")
    on_slip: float = param(0.08, unit="-", lo=0.0, lo_open=True, hi=1.0,
                           doc="'fixed': back on below this measured practical slip")
    decel_band: float = param(0.05, unit="-", lo=0.0, hi=1.0,
                              doc="hysteresis on the deceleration: off only while the measured "
                                  "deceleration is below the plan by more than this share of the model's "
                                  "largest deceleration a_max(vx)")
    blend_time: float = param(0.1, unit="s", lo=0.0, lo_open=True, hi=10.0,
                              doc="the blend factor of the outer loop ramps between 0 and 1 in this time")
    slip_filter_time: float = param(0.01, unit="s", lo=0.0, hi=1.0,
                                    doc="time constant of the low-pass on the measured slip velocity")
    v_min: float = param(2.0, unit="m/s", lo=0.0, hi=50.0,
                         doc="below this measured speed the switch state is frozen (slip is ill-defined)")

    def check(self) -> None:
        if not self.on_level < self.off_level:
            raise ParameterError(f"controller.switch.on_level = {self.on_level} must be below "
                                 f"controller.switch.off_level = {self.off_level} (hysteresis)")
        if not self.on_slip < self.off_slip:
            raise ParameterError(f"controller.switch.on_slip = {self.on_slip} must be below "
                                 f"controller.switch.off_slip = {self.off_slip} (hysteresis)")

    @property
    def kind_code(self) -> int:
        """Integer code of :attr:`kind` for the compiled path."""
        return SWITCH_KINDS.index(self.kind)


# -- gains by pole placement --------------------------------------------------------------------


def characteristic_gains(poles: np.ndarray | list[complex] | tuple[complex, ...]) -> np.ndarray:
    r"""Coefficients :math:`c_{n-1}, ..., c_0` of :math:`\prod (s - p_i) = s^n + c_{n-1}s^{n-1} + ... + c_0`.

    For the chain of integrators :math:`e^{(n)} = -\sum c_k e^{(k)}` these are the
    state-feedback gains that put the error dynamics' poles at ``poles`` (real, or
    conjugate pairs; all in the left half plane).
    """
    p = np.asarray(poles, dtype=complex)
    if p.size == 0 or not np.all(p.real < 0.0):
        raise ParameterError(f"outer loop poles {p.tolist()} must all have negative real part")
    c = np.poly(p)
    if np.max(np.abs(c.imag)) > 1e-9 * np.max(np.abs(c)):
        raise ParameterError(f"outer loop poles {p.tolist()} must come in conjugate pairs")
    return np.asarray(c.real[1:], dtype=float)


def outer_gains(params: OuterLoopParams) -> tuple[np.ndarray, float]:
    r"""Gains ``(g, T_c)`` of the outer loop with all poles at ``-pole``.

    ``g = [g_j, g_a, g_v, g_I]`` multiply ``(j_d - j), (a_d - a), (v_d - v), \int (v_d - v)``:

    * ``pid``: :math:`(s+p)^3` → ``[3p, 3p^2, p^3, 0]``; with ``integral``, :math:`(s+p)^4`
      → ``[4p, 6p^2, 4p^3, p^4]``;
    * ``pd``: the deceleration error :math:`e_a'' + g_j e_a' + g_a e_a = 0`, :math:`(s+p)^2`
      → ``[2p, p^2, 0, 0]``;
    * ``jerk``: :math:`T_c e_a'' + e_a' + k e_a = 0` with :math:`T_c = 1/(2p)`, :math:`k = p/2`
      (double pole at ``-p``) → ``[0, p/2, 0, 0]``;
    * ``off``: zeros.

    ``T_c`` is the lag of the ``jerk`` variant (0 for the others).
    """
    p = params.pole
    g = np.zeros(4)
    tc = 0.0
    if params.kind == "pid":
        n = 4 if params.integral else 3
        c = characteristic_gains([-p] * n)
        g[:n] = c  # [c_{n-1}, ..., c_0]: jerk, acceleration, speed, (integral) error
    elif params.kind == "pd":
        g[:2] = characteristic_gains([-p, -p])
    elif params.kind == "jerk":
        g[1] = 0.5 * p
        tc = 0.5 / p
    return g, tc


# -- compiled cores -----------------------------------------------------------------------------


@numba.njit(cache=True)
def outer_correction_core(kind: int, g_j: float, g_a: float, g_v: float, g_i: float, tc: float,
                          e_v: float, e_a: float, e_j: float, e_int: float, dj: float) -> float:
    """``delta u`` of the outer loop (m/s^4) from the errors ``desired - measured`` (see module docstring)."""
    if kind == OUTER_PID:
        return g_j * e_j + g_a * e_a + g_v * e_v + g_i * e_int
    if kind == OUTER_PD:
        return g_j * e_j + g_a * e_a
    if kind == OUTER_JERK:
        return (g_a * e_a - dj) / tc
    return 0.0


@numba.njit(cache=True)
def blend_step_core(beta: float, target: float, dt: float, blend_time: float) -> float:
    """Ramp the blend factor towards ``target`` (0 or 1) by ``dt/blend_time``; stays in [0, 1]."""
    step = dt / blend_time
    if target > beta:
        return min(target, beta + step)
    return max(target, beta - step)


@numba.njit(cache=True)
def peak_ratio_core(vx: float, vr: float, mp: np.ndarray) -> float:
    r"""How close to the friction peak the wheel works, by the controller's model (-).

    :math:`K z_{ss}(v_r)/a_{max}(v_x)` with the model's steady deformation
    :math:`z_{ss} = v_r/(s_0 v_r/g(v_r) + \kappa (v_x - v_r))`: the share of the model's
    peak force at the measured slip velocity ``vr``; 1 at and beyond the model's peak slip
    (``vr >= vr_peak(vx)``), 0 for ``vr <= 0`` (traction side) and for ``vx <= 0``.
    """
    if not (vx > 0.0) or not (vr > 0.0):
        return 0.0
    a_max, vr_peak = peak_core(vx, mp)
    return peak_ratio_at_core(vx, vr, mp, a_max, vr_peak)


@numba.njit(cache=True)
def peak_ratio_at_core(vx: float, vr: float, mp: np.ndarray, a_max: float, vr_peak: float) -> float:
    """:func:`peak_ratio_core` given the model's peak at ``vx``, ``a_max`` and ``vr_peak`` (``peak_core``)."""
    if not (vx > 0.0) or not (vr > 0.0):
        return 0.0
    if vr >= vr_peak:
        return 1.0
    w = (vr / mp[ModelIndex.V_S]) ** mp[ModelIndex.ALPHA]
    g = stribeck_w(w, mp[ModelIndex.MU_C], mp[ModelIndex.MU_S])
    z = vr / (mp[ModelIndex.S0] * vr / g + mp[ModelIndex.KAPPA] * (vx - vr))
    return min(1.0, mp[ModelIndex.K_ACC] * z / a_max)


@numba.njit(cache=True)
def switch_core(on: bool, kind: int, ratio: float, slip: float, off_level: float, on_level: float,
                off_slip: float, on_slip: float, decel: float, decel_des: float, band: float) -> bool:
    """Hysteresis of the outer loop's switch: the new on/off state.

    Off when the wheel works near the peak (``ratio >= off_level``, or for kind 'fixed'
    ``slip > off_slip``) *and* the car decelerates less than planned by more than ``band``
    (m/s^2): only then would the outer loop push the wheel further into the peak. Back on
    when the wheel is clearly before the peak (``ratio < on_level`` / ``slip < on_slip``) or
    the plan is met again (``decel >= decel_des``, e.g. after a low-to-high mu jump).
    """
    if kind == SWITCH_NEVER:
        return True
    if kind == SWITCH_MODEL:
        near, clear = ratio >= off_level, ratio < on_level
    else:
        near, clear = slip > off_slip, slip < on_slip
    if on:
        return not (near and decel < decel_des - band)
    return clear or decel >= decel_des


@numba.njit(cache=True)
def rolling_radius_core(re_hat: float, re_model: float, vx: float, omega: float, free: bool, first: bool,
                        v_min: float, dt: float, tau: float) -> float:
    r"""Rolling-radius estimate from a free-rolling wheel: :math:`\hat r_e \to v_x/\Omega` (m).

    A free-rolling wheel has no slip, :math:`v_r = v_x - r_e\Omega = 0`, so
    :math:`v_x/\Omega` is the plant's rolling radius. ``free`` says the wheel rolls free
    (no brake request and no torque: the caller decides); the first valid sample sets the
    estimate, later free samples low-pass it (time constant ``tau``); otherwise, below
    ``v_min`` or for :math:`\Omega \le 0` it is held. The ratio is kept within ``±30 %`` of
    the model's radius (a wheel-speed sensor fault must not hand the loop an absurd radius).
    """
    if not free or not (vx > v_min) or not (omega > 0.0):
        return re_hat
    ratio = min(1.3 * re_model, max(0.7 * re_model, vx / omega))
    if first or not (tau > 0.0):
        return ratio
    return re_hat + (1.0 - math.exp(-dt / tau)) * (ratio - re_hat)


@numba.njit(cache=True)
def inner_integrate_core(integral: float, e: float, ki: float, dt: float, mb_unsat: float, mb: float,
                         limit: float) -> float:
    """Conditional integration (anti-windup): integrate ``ki e dt`` unless it pushes further into a limit.

    ``mb_unsat`` is the torque asked for, ``mb`` the one after the torque and rate limits.
    The integral stays in ``[-limit, limit]`` (N m).
    """
    if not math.isfinite(e):
        return integral
    push = ki * e * dt
    if (mb_unsat > mb and push > 0.0) or (mb_unsat < mb and push < 0.0):
        return integral
    return min(limit, max(-limit, integral + push))


# -- public, vectorised ---------------------------------------------------------------------------


def peak_ratio(vx: np.ndarray | float, vr: np.ndarray | float, model: object) -> np.ndarray:
    """Vectorised :func:`peak_ratio_core` for a :class:`~flatbrake.control.model.ControllerModelParams`."""
    from flatbrake.control.model import ControllerModelParams

    if not isinstance(model, ControllerModelParams):
        raise ParameterError(f"peak_ratio: model must be a ControllerModelParams, got {type(model).__name__}")
    mp = model.packed()
    v, r = np.broadcast_arrays(np.asarray(vx, dtype=float), np.asarray(vr, dtype=float))
    out = np.array([peak_ratio_core(a, b, mp) for a, b in zip(v.ravel(), r.ravel(), strict=True)])
    return out.reshape(v.shape)
