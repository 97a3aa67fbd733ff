r"""Wheel-speed and vehicle-speed filters of the controllers (``docs/wheel-filter.md``).

What a brake ECU knows of its sensors: the tone wheel (teeth), its own sample time, the
wheel inertia and its own torque command -- not the noise of the run. From these the
controllers estimate the wheel speed and acceleration they act on:

* :func:`wheel_filter_step`: a Kalman filter per wheel on :math:`(\Omega, d)`, with
  :math:`d = r_e F_x / J` the tyre's torque on the wheel per inertia (a random walk) and the
  controller's own brake torque :math:`M_b` as a known input of the wheel equation
  (thesis §2.6, :math:`J\dot\Omega = r_e F_x - M_b`):

  .. math::
      \Omega_{k+1} = \Omega_k + h\,(d_k - M_{b,k}/J), \qquad d_{k+1} = d_k + w_k,
      \qquad \hat\alpha = \hat d - M_b/J .

  The measurement of a tone wheel with :math:`N` teeth is the mean speed over the last
  tooth interval (:mod:`flatbrake.vehicle.tone_wheel`), i.e. the speed about one tooth
  period :math:`T_p = (2\pi/N)/z` ago (the interval the reading measured):
  :math:`z = \Omega - T_p\alpha + v` with
  :math:`\operatorname{var} v = \sigma^2 + (\alpha T_p)^2/12` (the lag varies uniformly over
  one period). :math:`\sigma` is the design noise of the sensor, the process-noise
  intensity :math:`q = \omega_0^4 \sigma^2 h` puts the filter's poles at the bandwidth
  :math:`\omega_0` (the Butterworth pair :math:`\omega_0 e^{\pm 3\pi i/4}` of the steady
  filter); a coarse tone wheel at low speed slows it down by itself.
* :func:`speed_filter_step`: the measured vehicle speed through a complementary filter
  with the measured acceleration, :math:`\hat v \leftarrow \hat v + h \bar a_x + g (v_m - \hat v
  - h \bar a_x)`, :math:`\bar a_x` the mean of the last two measured accelerations,
  :math:`g = 1 - e^{-h/\tau}`.

A filter's parameters are one :data:`WHEEL_FILTER_PARAMS` block (:func:`pack_wheel_filter`),
its state one :data:`WHEEL_FILTER_STATE` block per wheel and one :data:`SPEED_FILTER_STATE`
block. With ``kind = "off"`` both filters return the measurement unchanged (the
controllers' behaviour before the filter), and the acceleration estimate is NaN.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numba.extending import register_jitable

from flatbrake.control.base import MeasIndex
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, choice, param

__all__ = [
    "FILTER_KINDS",
    "SPEED_FILTER_STATE",
    "WHEEL_FILTER_PARAMS",
    "WHEEL_FILTER_STATE",
    "SFState",
    "WFParam",
    "WFState",
    "WheelFilterParams",
    "accel_filter_step",
    "filter_measurements",
    "filter_on",
    "filter_params",
    "filter_state",
    "kalman2_start",
    "kalman2_step",
    "noise_variance",
    "pack_wheel_filter",
    "speed_filter_step",
    "steady_covariance",
    "wheel_blocks",
    "wheel_filter_command",
    "wheel_filter_predict",
    "wheel_filter_spin_up",
    "wheel_filter_spread",
    "wheel_filter_step",
]

FILTER_KINDS = ("auto", "kalman", "off")

#: Start of the Riccati recursion of :func:`steady_covariance` (rad/s^2; its end does not depend on it).
ALPHA_PRIOR = 100.0
#: A second difference counts at most this many times the current noise estimate.
OUTLIER = 9.0


@dataclass(frozen=True)
class WheelFilterParams(Params):
    """The ``wheel_filter`` group of a controller's parameters (``docs/wheel-filter.md``).

    Defaults: a bandwidth of 80 rad/s is above the wheel-slip dynamics the controllers act
    on (inner loop, slip PI about 25 rad/s) and below the tone-wheel and noise content;
    the design noise 0.1 rad/s is the order of a period-measuring ABS sensor's jitter.
    """

    label = "controller.wheel_filter"

    kind: str = choice("auto", FILTER_KINDS,
                       doc="'kalman': model-based Kalman filter of the wheel speed and acceleration; "
                           "'off': the measurement as it is; 'auto': 'kalman' when the wheel speed "
                           "comes from a tone wheel (sensors.teeth > 0), else 'off'")
    bandwidth: float = param(44.0, unit="rad/s", lo=1.0, hi=1.0e4,
                             doc="omega_0: poles of the steady filter at omega_0 exp(+-3 pi i/4) when the "
                                 "readings' noise is `noise` (at a learnt noise s: omega_0 (noise/s)^0.5)")
    noise: float = param(0.01, unit="rad/s", lo=1.0e-6, hi=100.0,
                         doc="design standard deviation of one wheel-speed reading, the least the filter "
                             "assumes (not the run's noise)")
    noise_time: float = param(0.0, unit="s", lo=0.0, hi=100.0,
                              doc="time constant of the noise estimate from second differences of the "
                                  "readings (0, the default: the design noise is taken as the noise; a "
                                  "learnt noise slows the filter, which locked wheels in random stops)")
    speed_time: float = param(0.2, unit="s", lo=0.0, hi=10.0,
                              doc="time constant of the vehicle-speed filter with the accelerometer (0: off)")
    accel_bandwidth: float = param(18.0, unit="rad/s", lo=0.0, hi=1.0e4,
                                   doc="bandwidth of the acceleration filter at `accel_noise` (0: off)")
    accel_noise: float = param(0.01, unit="m/s^2", lo=1.0e-6, hi=100.0,
                               doc="design standard deviation of an accelerometer reading, the least assumed")
    band_time: float = param(0.1, unit="s", lo=0.0, hi=100.0,
                             doc="time constant of the reading-noise estimate that sets the spread of the "
                                 "speed estimate, the inner loop's noise band (docs/wheel-filter.md §6; 0: "
                                 "no estimate, spread 0); the filter's own gain uses a learnt noise only "
                                 "with noise_time > 0")
    reading_bound: float = param(0.0, unit="-", lo=0.0, hi=100.0,
                                 doc="the speed estimate of a decelerating wheel stays at most this many "
                                     "standard deviations of a reading (the learnt noise, at least `noise`) "
                                     "above the reading, the mean speed over the last tooth interval "
                                     "(docs/wheel-filter.md §7; 0: no bound)")
    spin_up_margin: float = param(0.0, unit="-", lo=0.0, hi=100.0,
                                  doc="flatness controllers, with `reading_bound`: an accelerating wheel's "
                                      "estimate stays below twice the reading + sqrt(2 pitch a_up), a_up the "
                                      "largest spin-up the wheel equation allows with the model's peak force "
                                      "times this factor against the brake torque (docs/wheel-filter.md §7; "
                                      "0: no bound)")
    period_max: float = param(0.1, unit="s", lo=1.0e-4, hi=10.0,
                              doc="longest tooth period the measurement model assumes (low speed)")
    prediction: bool = field(default=True, metadata={
        "doc": "flatness controllers: the wheel acceleration their model predicts for the commanded flag "
               "is the filter's input, d the deviation from it (docs/wheel-filter.md §1)"})
    torque_input: bool = field(default=False, metadata={
        "doc": "use the brake-torque command in the wheel equation (d = re Fx/J a random walk); "
               "false: d is the wheel acceleration (docs/wheel-filter.md, choice of the model)"})


#: The packed design of a filter (one block, shared by the wheels).
WHEEL_FILTER_PARAMS = Layout("wheel-filter parameters", [
    Slot("KIND", "-", 0.0, "1 Kalman filter, 0 off"),
    Slot("NOISE", "rad/s", 0.1, "design standard deviation of a reading"),
    Slot("Q", "rad^2/s^5", 0.0, "process-noise intensity of d, omega_0^4 sigma^2 h"),
    Slot("PITCH", "rad", 0.0, "tooth pitch 2 pi / N (0: no tone wheel)"),
    Slot("INV_J", "1/(kg m^2)", 0.0, "1/J of the wheel equation (0: no input model)"),
    Slot("SPEED_GAIN", "-", 0.0, "gain g of the vehicle-speed filter (0: off)"),
    Slot("PERIOD_MAX", "s", 0.1, "longest tooth period of the measurement model"),
    Slot("NOISE_GAIN", "-", 0.0, "h / noise_time: weight of a new sample in the noise estimate (0: fixed)"),
    Slot("ACCEL_NOISE", "m/s^2", 0.1, "design standard deviation of an accelerometer reading"),
    Slot("ACCEL_Q", "m^2/s^7", 0.0, "process-noise intensity of the jerk (0: acceleration filter off)"),
    Slot("PREDICT", "-", 0.0, "1: a controller's predicted wheel acceleration is the filter's input"),
    Slot("P11_0", "rad^2/s^2", 0.0, "steady covariance of the wheel filter at the design noise (start)"),
    Slot("P12_0", "rad^2/s^3", 0.0, "steady covariance of the wheel filter at the design noise (start)"),
    Slot("P22_0", "rad^2/s^4", 0.0, "steady covariance of the wheel filter at the design noise (start)"),
    Slot("AP11_0", "m^2/s^4", 0.0, "steady covariance of the acceleration filter (start)"),
    Slot("AP12_0", "m^2/s^5", 0.0, "steady covariance of the acceleration filter (start)"),
    Slot("AP22_0", "m^2/s^6", 0.0, "steady covariance of the acceleration filter (start)"),
    Slot("BOUND", "-", 0.0, "a decelerating wheel's estimate at most the reading + BOUND reading deviations"),
    Slot("SPIN_UP", "-", 0.0, "factor on the model's peak tyre torque of the spin-up bound (0: none)"),
    Slot("SPREAD_GAIN", "-", 0.0, "h / band_time: weight of a new sample in the noise estimate of the "
                                  "speed spread when the filter's noise is fixed (0: no spread)"),
], enum="WFParam")
WFParam = WHEEL_FILTER_PARAMS.index

#: Per-wheel state of the Kalman filter.
WHEEL_FILTER_STATE = Layout("wheel-filter state", [
    Slot("OMEGA", "rad/s", 0.0, "estimated wheel speed"),
    Slot("D", "rad/s^2", 0.0, "estimated tyre torque per inertia r_e F_x / J"),
    Slot("P11", "rad^2/s^2", 0.0, "covariance of the estimate"),
    Slot("P12", "rad^2/s^3", 0.0, "covariance of the estimate"),
    Slot("P22", "rad^2/s^4", 0.0, "covariance of the estimate"),
    Slot("MB", "N m", 0.0, "brake torque commanded for the current interval"),
    Slot("STARTED", "-", 0.0, "1 once initialised"),
    Slot("Z1", "rad/s", 0.0, "previous finite reading"),
    Slot("Z2", "rad/s", 0.0, "the reading before it"),
    Slot("NOISE_VAR", "rad^2/s^2", 0.0, "estimated variance of one reading (second differences / 6)"),
    Slot("N_READ", "-", 0.0, "finite readings so far"),
    Slot("A_IN", "rad/s^2", 0.0, "predicted wheel acceleration over the current interval (input)"),
    Slot("A_UP", "rad/s^2", -1.0, "largest spin-up of the wheel over the current interval (< 0: none)"),
], enum="WFState")
WFState = WHEEL_FILTER_STATE.index

#: State of the vehicle-speed filter.
SPEED_FILTER_STATE = Layout("speed-filter state", [
    Slot("VX", "m/s", 0.0, "estimated vehicle speed"),
    Slot("AX", "m/s^2", 0.0, "last finite measured acceleration"),
    Slot("STARTED", "-", 0.0, "1 once initialised"),
], enum="SFState")
SFState = SPEED_FILTER_STATE.index


def filter_on(p: WheelFilterParams, teeth: int) -> bool:
    """Whether the filter runs: ``kind = "kalman"``, or ``"auto"`` with a tone wheel (``teeth > 0``)."""
    return p.kind == "kalman" or (p.kind == "auto" and teeth > 0)


def pack_wheel_filter(p: WheelFilterParams, dt: float, teeth: int = 0, inertia: float = 0.0) -> np.ndarray:
    """The :data:`WHEEL_FILTER_PARAMS` block of ``p`` for sample time ``dt`` (s).

    ``teeth``: the tone wheel (0: the sensor reports the speed itself); ``inertia``: the
    wheel's nominal J (kg m^2) for ``torque_input``; without it (or 0: unknown) the filter
    has no input model and ``d`` is the wheel acceleration.
    """
    on = filter_on(p, teeth)
    r = p.noise ** 2 * dt  # spectral density of the reading noise
    q_a = p.accel_bandwidth ** 4 * p.accel_noise ** 2 * dt if on else 0.0
    q = p.bandwidth ** 4 * r
    p0 = steady_covariance(q, p.noise ** 2, dt)
    a0 = steady_covariance(q_a, p.accel_noise ** 2, dt) if q_a > 0.0 else (0.0, 0.0, 0.0)
    return WHEEL_FILTER_PARAMS.pack(
        P11_0=p0[0], P12_0=p0[1], P22_0=p0[2], AP11_0=a0[0], AP12_0=a0[1], AP22_0=a0[2],
        KIND=1.0 if on else 0.0,
        NOISE=p.noise,
        Q=q,
        PITCH=2.0 * math.pi / teeth if teeth > 0 else 0.0,
        INV_J=1.0 / inertia if inertia > 0.0 and p.torque_input else 0.0,
        SPEED_GAIN=1.0 - math.exp(-dt / p.speed_time) if on and p.speed_time > 0.0 else 0.0,
        PERIOD_MAX=p.period_max,
        NOISE_GAIN=dt / p.noise_time if p.noise_time > 0.0 else 0.0,
        ACCEL_NOISE=p.accel_noise,
        ACCEL_Q=q_a,
        PREDICT=1.0 if p.prediction else 0.0,
        SPREAD_GAIN=dt / p.band_time if on and p.band_time > 0.0 else 0.0,
        BOUND=p.reading_bound,
        SPIN_UP=p.spin_up_margin if teeth > 0 else 0.0,
    )


@functools.lru_cache(maxsize=256)
def steady_covariance(q: float, sigma2: float, dt: float) -> tuple[float, float, float]:
    """``(P11, P12, P22)`` of the steady filter (after the update), by the Riccati recursion.

    The filter starts from it: at the first samples it already weighs a reading as it will
    later (an uninformed start would take the differences of the first noisy readings for
    the acceleration). A pure function of its three numbers, kept for the last 256 of them
    (the recursion takes about a millisecond; a campaign builds one filter per run).
    """
    p11, p12, p22 = sigma2, 0.0, ALPHA_PRIOR ** 2
    for _ in range(200000):
        m11 = p11 + dt * (2.0 * p12 + dt * p22) + q * dt ** 3 / 3.0
        m12 = p12 + dt * p22 + 0.5 * q * dt * dt
        m22 = p22 + q * dt
        s = m11 + sigma2
        n11, n12, n22 = m11 - m11 * m11 / s, m12 - m11 * m12 / s, m22 - m12 * m12 / s
        done = abs(n22 - p22) <= 1e-13 * abs(n22) and abs(n11 - p11) <= 1e-13 * abs(n11)
        p11, p12, p22 = n11, n12, n22
        if done:
            break
    return p11, p12, p22


def filter_params(p: WheelFilterParams, env: Any) -> np.ndarray:
    """:func:`pack_wheel_filter` with what the :class:`~flatbrake.control.base.ControllerEnv` knows.

    The tone wheel is ``env.teeth``; the inertia the first wheel's (0 if unknown).
    """
    inertia = float(env.inertia[0]) if env.inertia else 0.0
    return pack_wheel_filter(p, env.dt, env.teeth, inertia)


def filter_state(n_wheels: int) -> np.ndarray:
    """Initial state of the filters of ``n_wheels`` wheels: the wheel blocks, then the speed block."""
    return np.concatenate([np.tile(WHEEL_FILTER_STATE.defaults(), n_wheels), SPEED_FILTER_STATE.defaults()])


N_WF_PARAMS = WHEEL_FILTER_PARAMS.size
N_WF_STATE = WHEEL_FILTER_STATE.size
N_SF_STATE = SPEED_FILTER_STATE.size


@register_jitable
def wheel_blocks(state: Any, params: Any, at_state: int, at_params: int, w: int,
                 n_wheels: int) -> tuple[Any, Any, Any]:
    """Views ``(parameters, wheel w's state, speed-filter state)`` of the filter blocks.

    The blocks start at ``at_params`` in ``params`` and at ``at_state`` in ``state``
    (:func:`filter_state`: one :data:`WHEEL_FILTER_STATE` per wheel, then the speed filter).
    """
    fp = params[at_params:at_params + N_WF_PARAMS]
    b = at_state + w * N_WF_STATE
    sb = at_state + n_wheels * N_WF_STATE
    return fp, state[b:b + N_WF_STATE], state[sb:sb + N_SF_STATE]


@register_jitable
def wheel_filter_command(fs: Any, mb: float) -> None:
    """Tell the filter the brake torque commanded for the coming interval (N m)."""
    fs[WFState.MB] = mb


@register_jitable
def wheel_filter_spin_up(fs: Any, fp: Any, peak_torque: float, mb: float, inertia: float) -> None:
    """Tell the filter the largest spin-up of the coming interval: ``(c re F_peak - Mb)/J`` (rad/s^2).

    ``peak_torque`` is the model's peak tyre torque ``re F_peak`` (N m), ``c`` the parameter
    ``spin_up_margin`` (``SPIN_UP``); without it, or a non-finite value, no bound.
    """
    c = fp[WFParam.SPIN_UP]
    if c > 0.0 and inertia > 0.0 and math.isfinite(peak_torque) and math.isfinite(mb):
        fs[WFState.A_UP] = max(c * peak_torque - mb, 0.0) / inertia
    else:
        fs[WFState.A_UP] = -1.0


@register_jitable
def wheel_filter_predict(fs: Any, fp: Any, alpha: float) -> None:
    """Tell the filter the wheel acceleration predicted for the coming interval (rad/s^2).

    Only with ``prediction`` on and a finite ``alpha``; otherwise the last prediction stays
    (the filter then assumes the deviation from it continues).
    """
    if fp[WFParam.PREDICT] > 0.0 and math.isfinite(alpha):
        fs[WFState.A_IN] = alpha


@register_jitable
def _tooth_period(fp: Any, omega: float) -> float:
    """Tooth period at speed ``omega`` (s), at most ``PERIOD_MAX``; 0 without a tone wheel."""
    pitch = fp[WFParam.PITCH]
    if pitch <= 0.0:
        return 0.0
    t_max = fp[WFParam.PERIOD_MAX]
    return pitch / max(omega, pitch / t_max)


@register_jitable
def kalman2_step(fs: Any, z: float, dt: float, sigma2: float, q: float, bu: float, tp: float) -> None:
    r"""One predict/update of the two-state filter in the :data:`WHEEL_FILTER_STATE` block ``fs``.

    Model :math:`y_{k+1} = y_k + h (d_k - bu)`, :math:`d` a random walk of intensity ``q``;
    reading :math:`z = y - t_p (d - bu) + v`, :math:`\operatorname{var} v = \sigma^2 + ((d - bu) t_p)^2/12`
    (``tp = 0``: the reading is ``y``). A non-finite ``z``: prediction only.
    """
    p11, p12, p22 = fs[WFState.P11], fs[WFState.P12], fs[WFState.P22]
    y = fs[WFState.OMEGA] + dt * (fs[WFState.D] - bu)
    d = fs[WFState.D]
    p11 = p11 + dt * (2.0 * p12 + dt * p22) + q * dt ** 3 / 3.0
    p12 = p12 + dt * p22 + 0.5 * q * dt * dt
    p22 = p22 + q * dt
    if math.isfinite(z):
        alpha = d - bu
        h2 = -tp
        ph1 = p11 + h2 * p12
        ph2 = p12 + h2 * p22
        s = ph1 + h2 * ph2 + sigma2 + (alpha * tp) ** 2 / 12.0
        k1 = ph1 / s
        k2 = ph2 / s
        nu = z - (y + h2 * alpha)
        y += k1 * nu
        d += k2 * nu
        p11 = max(p11 - k1 * k1 * s, 1e-12 * sigma2)
        p22 = max(p22 - k2 * k2 * s, 1e-12)
        lim = math.sqrt(p11 * p22)
        p12 = min(max(p12 - k1 * k2 * s, -lim), lim)
    fs[WFState.OMEGA] = y
    fs[WFState.D] = d
    fs[WFState.P11] = p11
    fs[WFState.P12] = p12
    fs[WFState.P22] = p22


@register_jitable
def noise_variance(fs: Any, z: float, floor2: float, gain: float, learn: float = 0.0) -> float:
    r"""The variance of one reading the filter assumes: at least ``floor2``, learnt with ``gain > 0``.

    White noise of variance :math:`\sigma^2` gives second differences
    :math:`\Delta^2 z_k = z_k - 2 z_{k-1} + z_{k-2}` of variance :math:`6\sigma^2`, while a
    smooth signal contributes only :math:`h^2\ddot z`; their mean square over about
    ``h / gain`` seconds (the running mean at first), over 6, is the estimate. A sample
    counts at most :data:`OUTLIER` times the current estimate, so that the step of the
    acceleration at a mu-jump is not taken for noise. With ``gain = 0`` the design variance
    ``floor2`` is returned, and the estimate is still learnt at ``learn > 0`` (for the speed
    spread, :func:`wheel_filter_spread`).
    """
    rate = gain if gain > 0.0 else learn
    if rate <= 0.0:
        return floor2
    if math.isfinite(z):
        n = fs[WFState.N_READ]
        if n >= 2.0:
            d2 = z - 2.0 * fs[WFState.Z1] + fs[WFState.Z2]
            w = max(1.0 / (n - 1.0), rate)
            var = fs[WFState.NOISE_VAR]
            # a single jump (a step of the wheel's acceleration) is not noise: each sample
            # counts at most OUTLIER times the current estimate
            sample = min(d2 * d2 / 6.0, OUTLIER * max(var, floor2))
            fs[WFState.NOISE_VAR] = var + w * (sample - var)
        fs[WFState.Z2] = fs[WFState.Z1]
        fs[WFState.Z1] = z
        fs[WFState.N_READ] = n + 1.0
    if gain <= 0.0:
        return floor2
    return max(fs[WFState.NOISE_VAR], floor2)


@register_jitable
def kalman2_start(fs: Any, z: float, d0: float, p11: float, p12: float, p22: float) -> None:
    """Initialise a two-state filter block at the reading ``z`` (0 if not finite), ``d = d0`` and ``P``."""
    fs[WFState.OMEGA] = z if math.isfinite(z) else 0.0
    fs[WFState.D] = d0
    fs[WFState.P11] = p11
    fs[WFState.P12] = p12
    fs[WFState.P22] = p22
    fs[WFState.STARTED] = 1.0


@register_jitable
def wheel_filter_step(fs: Any, fp: Any, z: float, dt: float) -> tuple[float, float]:
    r"""One sample of the wheel filter: ``(Omega_hat, alpha_hat)`` from the reading ``z`` (rad/s).

    Predicts over the last interval (with ``torque_input``: with the torque of
    :func:`wheel_filter_command`), then updates with ``z`` (a non-finite reading:
    prediction only). ``kind = off``: ``(z, NaN)``. The speed estimate is never negative.
    """
    if fp[WFParam.KIND] == 0.0:
        return z, math.nan
    bu = fp[WFParam.INV_J] * fs[WFState.MB] - fs[WFState.A_IN]
    sigma2 = noise_variance(fs, z, fp[WFParam.NOISE] ** 2, fp[WFParam.NOISE_GAIN], fp[WFParam.SPREAD_GAIN])
    if fs[WFState.STARTED] == 0.0:
        kalman2_start(fs, max(z, 0.0), bu, fp[WFParam.P11_0], fp[WFParam.P12_0], fp[WFParam.P22_0])
        return fs[WFState.OMEGA], 0.0
    # the reading is the pitch over the last tooth interval: that interval is the lag's scale
    tp = _tooth_period(fp, z if math.isfinite(z) else fs[WFState.OMEGA])
    kalman2_step(fs, z, dt, sigma2, fp[WFParam.Q], bu, tp)
    bound = fp[WFParam.BOUND]
    if bound > 0.0 and math.isfinite(z):
        spread = math.sqrt(max(fs[WFState.NOISE_VAR], fp[WFParam.NOISE] ** 2))
        if fs[WFState.D] - bu < 0.0:
            # a decelerating wheel was faster during the tooth interval the reading averages (or,
            # without an edge, turned less than a pitch since the last one): it is not faster now
            fs[WFState.OMEGA] = min(fs[WFState.OMEGA], z + bound * spread)
        elif fs[WFState.A_UP] >= 0.0:
            # an accelerating wheel ended the interval the reading averages below twice the
            # reading (constant acceleration from a speed >= 0), and since the last edge it turned
            # less than a pitch, gaining less than sqrt(2 pitch a_up)
            gain = math.sqrt(2.0 * fp[WFParam.PITCH] * fs[WFState.A_UP])
            fs[WFState.OMEGA] = min(fs[WFState.OMEGA], 2.0 * max(z, 0.0) + gain + bound * spread)
    if fs[WFState.OMEGA] <= 0.0:
        # a wheel at rest does not decelerate further (else a negative acceleration and the lag
        # model could explain a reading > 0 with a wheel "at rest" for ever)
        fs[WFState.OMEGA] = 0.0
        fs[WFState.D] = max(fs[WFState.D], bu)
    return fs[WFState.OMEGA], fs[WFState.D] - bu


@register_jitable
def wheel_filter_spread(fs: Any, fp: Any) -> float:
    r"""Standard deviation of the filter's speed estimate at the learnt reading noise (rad/s).

    At a fixed bandwidth the filter's gains do not depend on the noise level (``q`` scales
    with :math:`\sigma^2`), so its steady covariance scales with the reading variance:
    :math:`\sigma_{\hat\Omega} = \sqrt{P_{11,0}}\, s/\sigma_d`, :math:`s` the learnt noise
    (at least the design noise :math:`\sigma_d`, ``docs/wheel-filter.md`` §6). 0 with the filter
    off or nothing learnt (``band_time = 0`` and ``noise_time = 0``).
    """
    if fp[WFParam.KIND] == 0.0 or (fp[WFParam.SPREAD_GAIN] <= 0.0 and fp[WFParam.NOISE_GAIN] <= 0.0):
        return 0.0
    n2 = fp[WFParam.NOISE] ** 2
    return math.sqrt(fp[WFParam.P11_0] * max(fs[WFState.NOISE_VAR], n2) / n2)


@register_jitable
def speed_filter_step(vs: Any, fp: Any, vx: float, ax: float, dt: float) -> float:
    r"""One sample of the vehicle-speed filter: :math:`\hat v_x` (m/s, >= 0) from ``vx`` and ``ax``.

    The estimate moves by ``h`` times the mean of the previous and the current measured
    acceleration (the trapezoid over the last interval) and by ``g`` times the remaining
    difference to the reading; a non-finite
    reading: prediction only. ``SPEED_GAIN = 0`` (off): ``vx`` unchanged.
    """
    g = fp[WFParam.SPEED_GAIN]
    if g <= 0.0:
        return vx
    if vs[SFState.STARTED] == 0.0:
        vs[SFState.VX] = max(vx, 0.0) if math.isfinite(vx) else 0.0
        vs[SFState.AX] = ax if math.isfinite(ax) else 0.0
        vs[SFState.STARTED] = 1.0
        return vs[SFState.VX]
    a_now = ax if math.isfinite(ax) else vs[SFState.AX]
    v = vs[SFState.VX] + 0.5 * dt * (vs[SFState.AX] + a_now)  # trapezoid: exact for a linear ax
    if math.isfinite(vx):
        v += g * (vx - v)
    vs[SFState.VX] = max(v, 0.0)
    if math.isfinite(ax):
        vs[SFState.AX] = ax
    return vs[SFState.VX]


@register_jitable
def filter_measurements(state: Any, params: Any, meas: Any, dt: float, at_state: int, at_params: int,
                        nw: int, block: int, omega_slot: int) -> float:
    """The filters of a per-wheel law: the vehicle speed, returned, and each wheel's speed,
    written to ``state[w * block + omega_slot]``. They run before braking too, so they are
    settled when the pedal is pressed."""
    fp, _, vs = wheel_blocks(state, params, at_state, at_params, 0, nw)
    vx = speed_filter_step(vs, fp, meas[MeasIndex.VX], meas[MeasIndex.AX], dt)
    for w in range(nw):
        fs = wheel_blocks(state, params, at_state, at_params, w, nw)[1]
        state[w * block + omega_slot] = wheel_filter_step(fs, fp, meas[MeasIndex.OMEGA0 + w], dt)[0]
    return vx


@register_jitable
def accel_filter_step(fa: Any, fp: Any, ax: float, dt: float) -> float:
    """The measured acceleration through the two-state filter on ``(a, da/dt)`` (m/s^2).

    ``fa`` is a :data:`WHEEL_FILTER_STATE` block; ``ACCEL_Q = 0`` (off): ``ax`` unchanged. A
    ramp of the acceleration passes without lag (the model's constant jerk); a predicted jerk
    (:func:`wheel_filter_predict` on ``fa``) is the model's input, as for the wheel.
    """
    q = fp[WFParam.ACCEL_Q]
    if q <= 0.0:
        return ax
    sigma2 = noise_variance(fa, ax, fp[WFParam.ACCEL_NOISE] ** 2, fp[WFParam.NOISE_GAIN])
    if fa[WFState.STARTED] == 0.0:
        kalman2_start(fa, ax, 0.0, fp[WFParam.AP11_0], fp[WFParam.AP12_0], fp[WFParam.AP22_0])
    else:
        kalman2_step(fa, ax, dt, sigma2, q, -fa[WFState.A_IN], 0.0)
    return fa[WFState.OMEGA]
