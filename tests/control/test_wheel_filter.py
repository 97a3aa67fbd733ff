"""Wheel- and vehicle-speed filters: steady gains and poles, unbiasedness, noise, tone wheel, input model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.control.wheel_filter import (
    SPEED_FILTER_STATE,
    WHEEL_FILTER_STATE,
    WFParam,
    WFState,
    WheelFilterParams,
    pack_wheel_filter,
    speed_filter_step,
    steady_covariance,
    wheel_filter_command,
    wheel_filter_spin_up,
    wheel_filter_spread,
    wheel_filter_step,
)
from flatbrake.vehicle.tone_wheel import TONE_STATE, tone_wheel_edges, tone_wheel_speed, tone_wheel_start

DT = 1e-3


def _kalman(**kw: object) -> WheelFilterParams:
    """The filter on whatever the sensor (its default ``auto`` runs it with a tone wheel only)."""
    return WheelFilterParams(kind="kalman", **kw)


def _run(fp: np.ndarray, z: np.ndarray, mb: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
    fs = WHEEL_FILTER_STATE.defaults()
    om = np.empty(z.size)
    acc = np.empty(z.size)
    for k in range(z.size):
        om[k], acc[k] = wheel_filter_step(fs, fp, float(z[k]), DT)
        if mb is not None:
            wheel_filter_command(fs, float(mb[k]))
    return om, acc, fs


def _steady_covariance(fs: np.ndarray) -> np.ndarray:
    return np.array([[fs[WFState.P11], fs[WFState.P12]], [fs[WFState.P12], fs[WFState.P22]]])


def test_steady_filter_is_the_riccati_solution_with_poles_at_the_bandwidth() -> None:
    linalg = pytest.importorskip("scipy.linalg")
    p = _kalman(bandwidth=80.0, noise=0.1, noise_time=0.0)
    fp = pack_wheel_filter(p, DT)
    _, _, fs = _run(fp, np.full(5000, 100.0))
    f = np.array([[1.0, DT], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    q = fp[WFParam.Q]
    qd = q * np.array([[DT ** 3 / 3, DT ** 2 / 2], [DT ** 2 / 2, DT]])
    r = np.array([[p.noise ** 2]])
    pp = linalg.solve_discrete_are(f.T, h.T, qd, r)
    k = pp @ h.T / (h @ pp @ h.T + r)
    np.testing.assert_allclose(_steady_covariance(fs), pp - k @ h @ pp, rtol=1e-6)
    # the filter starts from the steady covariance (no uninformed first samples)
    np.testing.assert_allclose(steady_covariance(q, p.noise ** 2, DT),
                               (fs[WFState.P11], fs[WFState.P12], fs[WFState.P22]), rtol=1e-9)
    start = WHEEL_FILTER_STATE.defaults()
    wheel_filter_step(start, fp, 100.0, DT)
    np.testing.assert_allclose(_steady_covariance(start), _steady_covariance(fs), rtol=1e-9)
    # the observer's poles: the Butterworth pair omega_0 exp(+-3 pi i/4) of the continuous filter
    poles = np.log(np.linalg.eigvals((np.eye(2) - k @ h) @ f)) / DT
    expected = 80.0 * np.exp(3j * np.pi / 4)
    assert np.min(np.abs(poles - expected)) < 1e-3 * 80.0
    assert np.min(np.abs(poles - np.conj(expected))) < 1e-3 * 80.0


def test_constant_deceleration_is_tracked_without_bias() -> None:
    t = np.arange(2000) * DT
    z = 90.0 - 30.0 * t
    om, acc, _ = _run(pack_wheel_filter(_kalman(), DT), z)
    assert abs(om[-1] - z[-1]) < 1e-6
    assert abs(acc[-1] + 30.0) < 1e-4


def test_noise_on_the_estimate_matches_the_steady_filter() -> None:
    # white reading noise on a constant speed: the estimate's error is the noise through the
    # steady filter, e = (I - K H) F e + K v, with the covariance X = A X A' + K R K'
    linalg = pytest.importorskip("scipy.linalg")
    p = _kalman(noise=0.3, bandwidth=80.0, noise_time=0.0)
    fp = pack_wheel_filter(p, DT)
    rng = np.random.default_rng(7)
    n = 60000
    om, _, fs = _run(fp, 50.0 + p.noise * rng.standard_normal(n))
    f = np.array([[1.0, DT], [0.0, 1.0]])
    h = np.array([[1.0, 0.0]])
    q = fp[WFParam.Q]
    pm = f @ _steady_covariance(fs) @ f.T + q * np.array([[DT ** 3 / 3, DT ** 2 / 2], [DT ** 2 / 2, DT]])
    k = pm @ h.T / (h @ pm @ h.T + p.noise ** 2)
    a = (np.eye(2) - k @ h) @ f
    x = linalg.solve_discrete_lyapunov(a, p.noise ** 2 * k @ k.T)
    err = om[2000:] - 50.0
    assert np.std(err) == pytest.approx(math.sqrt(x[0, 0]), rel=0.05)
    assert np.std(err) < 0.3 * p.noise


def test_torque_input_model_follows_a_torque_step_without_error() -> None:
    # J dOmega/dt = re Fx - Mb with constant re Fx: the model-based filter predicts the step exactly
    j, tyre = 1.0, 300.0
    fp = pack_wheel_filter(_kalman(torque_input=True), DT, inertia=j)
    n = 3000
    mb = np.where(np.arange(n) < 1500, 250.0, 350.0)
    omega = np.empty(n)
    w = 80.0
    for k in range(n):
        omega[k] = w
        w += DT * (tyre - mb[k]) / j
    om, acc, _ = _run(fp, omega, mb)
    assert np.max(np.abs(om[1000:] - omega[1000:])) < 1e-6
    # the acceleration of the interval just ended (torque of the previous sample)
    assert acc[-1] == pytest.approx((tyre - mb[-2]) / j, abs=1e-3)
    # without the input model the same step leaves a transient
    om_k, _, _ = _run(pack_wheel_filter(_kalman(), DT, inertia=j), omega, mb)
    assert np.max(np.abs(om_k[1500:] - omega[1500:])) > 1e-2


def test_tone_wheel_lag_is_compensated() -> None:
    # readings of a 48-tooth wheel decelerating at 40 rad/s^2: the mean over the last tooth
    # interval lags by about one tooth period; the filter knows the teeth and removes the bias
    teeth, alpha = 48, -40.0
    pitch = 2.0 * math.pi / teeth
    tw = TONE_STATE.defaults()
    w0 = 60.0
    tone_wheel_start(tw, 0.0, w0, 0.0, pitch)
    n = 1000
    true = w0 + alpha * np.arange(n) * DT
    z = np.empty(n)
    sub = 10
    h = DT / sub
    theta = 0.0
    for k in range(n):
        t = k * DT
        z[k] = tone_wheel_speed(tw, t, pitch, 0.1)
        for i in range(sub):
            ta = t + i * h
            th_new = theta + h * (w0 + alpha * (ta + 0.5 * h))
            tone_wheel_edges(tw, theta, th_new, ta, h, pitch)
            theta = th_new
    fp = pack_wheel_filter(_kalman(noise=0.02), DT, teeth=teeth)
    om, _, _ = _run(fp, z)
    raw_bias = abs(np.mean(z[300:] - true[300:]))
    filt_bias = abs(np.mean(om[300:] - true[300:]))
    period = pitch / np.mean(true[300:])
    assert raw_bias == pytest.approx(abs(alpha) * period, rel=0.3)  # the raw reading lags one period
    assert filt_bias < 0.2 * raw_bias


def test_off_returns_the_reading_and_a_non_finite_reading_only_predicts() -> None:
    fp_off = pack_wheel_filter(WheelFilterParams(kind="off"), DT)
    fs = WHEEL_FILTER_STATE.defaults()
    om, acc = wheel_filter_step(fs, fp_off, 12.5, DT)
    assert om == 12.5 and math.isnan(acc)
    fp = pack_wheel_filter(_kalman(), DT)
    om, _, fs = _run(fp, 50.0 - 20.0 * np.arange(500) * DT)
    om_nan, acc = wheel_filter_step(fs, fp, math.nan, DT)
    assert om_nan == pytest.approx(om[-1] - 20.0 * DT, abs=1e-6)
    assert acc == pytest.approx(-20.0, abs=1e-3)
    # never a negative speed, also from a reading below zero
    for _ in range(50):
        om_neg, _ = wheel_filter_step(fs, fp, -5.0, DT)
        assert om_neg >= 0.0


def test_speed_filter_closed_forms() -> None:
    tau = 0.05
    fp = pack_wheel_filter(_kalman(speed_time=tau), DT)
    g = fp[WFParam.SPEED_GAIN]
    assert g == pytest.approx(1.0 - math.exp(-DT / tau))
    # exact readings of a constant deceleration: exact estimate
    vs = SPEED_FILTER_STATE.defaults()
    for k in range(300):
        v = speed_filter_step(vs, fp, 30.0 - 8.0 * k * DT, -8.0, DT)
    assert v == pytest.approx(30.0 - 8.0 * 299 * DT, abs=1e-9)
    # white reading noise, exact acceleration: error variance g sigma^2 / (2 - g)
    rng = np.random.default_rng(3)
    vs = SPEED_FILTER_STATE.defaults()
    n, sigma = 100000, 0.05
    err = np.empty(n)
    for k in range(n):
        err[k] = speed_filter_step(vs, fp, 20.0 + sigma * rng.standard_normal(), 0.0, DT) - 20.0
    assert np.var(err[1000:]) == pytest.approx(g * sigma ** 2 / (2.0 - g), rel=0.1)
    # off: the reading unchanged
    fp_off = pack_wheel_filter(_kalman(speed_time=0.0), DT)
    assert speed_filter_step(SPEED_FILTER_STATE.defaults(), fp_off, 7.25, 0.0, DT) == 7.25


def test_noise_level_is_learnt_from_second_differences() -> None:
    # white noise of 0.3 rad/s on a decelerating wheel: the estimate finds 0.3 (a smooth
    # signal adds only h^2 d^2Omega/dt^2 to the second differences), and the steady filter
    # then has the poles of a filter designed for that noise, omega_0 (floor / sigma)^0.5
    p = _kalman(noise=0.01, bandwidth=70.0, noise_time=0.1)
    fp = pack_wheel_filter(p, DT)
    rng = np.random.default_rng(11)
    n = 5000
    true = 80.0 - 30.0 * np.arange(n) * DT
    _, _, fs = _run(fp, true + 0.3 * rng.standard_normal(n))
    assert math.sqrt(fs[WFState.NOISE_VAR]) == pytest.approx(0.3, rel=0.1)
    p_fixed = _kalman(noise=0.3, bandwidth=70.0 * math.sqrt(0.01 / 0.3), noise_time=0.0)
    _, _, fs_fixed = _run(pack_wheel_filter(p_fixed, DT), true)
    np.testing.assert_allclose(_steady_covariance(fs), _steady_covariance(fs_fixed), rtol=0.25)
    # exact readings: the floor stays
    _, _, fs_exact = _run(fp, true)
    assert fs_exact[WFState.NOISE_VAR] < 1e-12


def test_auto_filters_a_tone_wheel_and_reads_an_ideal_sensor_as_it_is() -> None:
    auto, kalman, off = (WheelFilterParams(kind=k) for k in ("auto", "kalman", "off"))
    assert WheelFilterParams().kind == "auto"
    assert pack_wheel_filter(auto, DT, teeth=48)[WFParam.KIND] == 1.0
    assert pack_wheel_filter(auto, DT, teeth=0)[WFParam.KIND] == 0.0
    assert pack_wheel_filter(kalman, DT, teeth=0)[WFParam.KIND] == 1.0
    assert pack_wheel_filter(off, DT, teeth=48)[WFParam.KIND] == 0.0
    same = pack_wheel_filter(kalman, DT, teeth=48)
    np.testing.assert_array_equal(pack_wheel_filter(auto, DT, teeth=48), same)


def test_speed_spread_is_the_steady_deviation_at_the_learnt_noise() -> None:
    # fixed gains (noise_time = 0): the filter's gain stays that of its design noise, but the
    # spread of its speed estimate at the learnt reading noise 0.3 rad/s is the steady
    # sqrt(P11) of the same bandwidth designed for 0.3 (P scales with sigma^2 at fixed gains)
    p = _kalman(noise=0.01, bandwidth=44.0, noise_time=0.0, band_time=0.1)
    fp = pack_wheel_filter(p, DT)
    rng = np.random.default_rng(3)
    n = 3000
    true = 80.0 - 30.0 * np.arange(n) * DT
    om_noisy, _, fs = _run(fp, true + 0.3 * rng.standard_normal(n))
    q = 44.0 ** 4 * 0.3 ** 2 * DT
    expected = math.sqrt(steady_covariance(q, 0.3 ** 2, DT)[0])
    assert wheel_filter_spread(fs, fp) == pytest.approx(expected, rel=0.1)
    # the filter's own estimate is unchanged by the learning (its gains use the design noise)
    om_fixed, _, _ = _run(pack_wheel_filter(_kalman(noise=0.01, bandwidth=44.0, band_time=0.0), DT),
                          true + 0.3 * np.random.default_rng(3).standard_normal(n))
    np.testing.assert_array_equal(om_noisy, om_fixed)
    # no learning, or the filter off: no spread
    assert wheel_filter_spread(WHEEL_FILTER_STATE.defaults(),
                               pack_wheel_filter(_kalman(band_time=0.0), DT)) == 0.0
    assert wheel_filter_spread(fs, pack_wheel_filter(WheelFilterParams(kind="off"), DT)) == 0.0


def _spinning_up(fp: np.ndarray) -> np.ndarray:
    """A started filter that believes its wheel spins up: 30 rad/s, +70 rad/s^2."""
    fs = WHEEL_FILTER_STATE.defaults()
    wheel_filter_step(fs, fp, 30.0, DT)
    fs[WFState.OMEGA], fs[WFState.D] = 30.0, 70.0
    return fs


def test_an_estimate_spinning_up_on_a_locked_wheel_is_bounded_by_the_wheel_equation() -> None:
    # the filter believes the wheel spins up (30 rad/s, +70 rad/s^2) while the reading of a locked
    # wheel has decayed to 0; with the brake torque above the model's peak tyre torque the wheel
    # cannot spin up at all, so the estimate stays below twice the reading + its noise band
    fp = pack_wheel_filter(_kalman(reading_bound=10.0, spin_up_margin=1.5), DT, 48, 1.2)
    free = pack_wheel_filter(_kalman(reading_bound=10.0), DT, 48, 1.2)
    out = {}
    for name, p in (("bounded", fp), ("free", free)):
        fs = _spinning_up(p)
        wheel_filter_spin_up(fs, p, 300.0, 500.0, 1.2)  # 1.5 x 300 N m < 500 N m of brake
        out[name], _ = wheel_filter_step(fs, p, 0.0, DT)
    assert out["bounded"] <= 10.0 * 0.01 + 1e-12  # the design noise is the spread
    assert out["free"] > 20.0
    # a torque below the peak allows a spin-up of (1.5 re F - Mb)/J: at most sqrt(2 pitch a_up) above 2 z
    fs = _spinning_up(fp)
    wheel_filter_spin_up(fs, fp, 300.0, 200.0, 1.2)
    a_up = (450.0 - 200.0) / 1.2
    assert fs[WFState.A_UP] == pytest.approx(a_up)
    om, _ = wheel_filter_step(fs, fp, 1.0, DT)
    assert om <= 2.0 + math.sqrt(2.0 * 2.0 * math.pi / 48 * a_up) + 10.0 * 0.01 + 1e-9
