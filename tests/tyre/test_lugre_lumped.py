"""Lumped LuGre: steady state vs long transients, slip stiffness, peaks (docs/tyre-lugre.md), kappa choice."""

from __future__ import annotations

import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import LUGRE_SET_A, LUGRE_SET_B, Kinematics, LuGreParams
from flatbrake.tyre.lugre_distributed import distributed_curve, distributed_slip_stiffness
from flatbrake.tyre.lugre_lumped import (
    kappa_equivalent,
    kappa_equivalent_limits,
    kappa_for_slip_stiffness,
    lumped_curve,
    lumped_peak,
    lumped_rate,
    lumped_slip_stiffness,
    lumped_steady_deformation,
    simulate_lumped,
)

B = LUGRE_SET_B
FN = 4000.0
L = B.length
CONST = B.replace(stiffness="constant", c_x0=2.0 * B.sigma0 * FN, c_x1=B.sigma1 * FN, c_x2=B.sigma2 * FN)
BRISTLE = B.replace(sliding_speed="bristle")


@pytest.mark.parametrize("params", [B, CONST, BRISTLE], ids=["load", "constant", "bristle"])
@pytest.mark.parametrize("slip", [0.03, 0.2, 0.7, 1.0])
def test_steady_characteristic_equals_long_transient(params: LuGreParams, slip: float) -> None:
    vx = 15.0
    res = simulate_lumped(params, [0.0, 0.5, 1.0], Kinematics.from_practical_slip(vx, slip), FN)
    assert res.force[-1] == pytest.approx(float(lumped_curve(params, slip, vx, FN)), rel=1e-7)
    assert abs(res.zdot[-1]) < 1e-9


def test_step_response_is_the_linear_closed_form() -> None:
    # Constant vr, vc: zdot = vr - (sigma0|vr|/g + kappa|vc|) z is linear, z = z_ss (1 - e^{-t/tau}).
    vr, vc = 1.2, 18.0
    rate = B.sigma0 * vr / B.stribeck(vr) + B.kappa * vc
    t = np.linspace(0.0, 5.0 / rate, 40)
    res = simulate_lumped(B, t, Kinematics.from_speeds(vr + vc, vc), FN)
    z_ss = vr / rate
    np.testing.assert_allclose(res.z, z_ss * -np.expm1(-rate * t), rtol=1e-7, atol=1e-13)
    np.testing.assert_allclose(res.force, FN * (B.sigma0 * res.z + B.sigma1 * res.zdot + B.sigma2 * vr),
                               rtol=1e-12)


def test_wheel_speed_input_and_breakpoints() -> None:
    # A step in Omega at t = 0.05 s: the response before it is the free-rolling zero state.
    omega = lambda t: 20.0 / 0.3 if t < 0.05 else 16.0 / 0.3  # noqa: E731
    kin = Kinematics.from_wheel_speed(20.0, omega, 0.3, breakpoints=(0.05,))
    res = simulate_lumped(B, [0.0, 0.04, 0.5], kin, FN)
    assert res.z[1] == 0.0
    assert res.force[-1] == pytest.approx(float(lumped_curve(B, 0.2, 20.0, FN)), rel=1e-7)


@pytest.mark.parametrize("params", [B, CONST], ids=["load", "constant"])
def test_slip_stiffness_matches_finite_difference(params: LuGreParams) -> None:
    vx, k = 20.0, 1e-7
    slope = float(lumped_curve(params, k, vx, FN)) / (k / (1 - k))
    assert slope == pytest.approx(lumped_slip_stiffness(params, FN, vx), rel=1e-5)
    s0, _, _ = params.effective(FN)
    assert lumped_slip_stiffness(params, FN, 0.0) == pytest.approx(FN * s0 / params.kappa)  # thesis §2.5


def test_bristle_steady_state_satisfies_both_equations() -> None:
    k = np.array([0.02, 0.1, 0.4])
    vx = 10.0
    vr, vc = k * vx, (1 - k) * vx
    z = lumped_steady_deformation(BRISTLE, k, vx, FN)
    np.testing.assert_allclose(lumped_rate(z, vr, vc, BRISTLE, FN), 0.0, atol=1e-12)
    assert np.all(z > lumped_steady_deformation(B, k, vx, FN))


def test_peak_matches_dense_grid() -> None:
    for params, vx in ((B, 7.0), (CONST, 25.0), (BRISTLE, 10.0)):
        peak = lumped_peak(params, vx, FN)
        k = np.linspace(0.0, 1.0, 200001)
        mu = lumped_curve(params, k, vx, FN) / FN
        assert peak.mu == pytest.approx(mu.max(), rel=1e-9)
        assert peak.slip == pytest.approx(k[np.argmax(mu)], abs=2e-4)
        assert peak.interior


@pytest.mark.parametrize(("vx", "mu", "slip"), [(10.0, 1.12, 0.26), (20.0, 1.05, 0.22), (30.0, 1.00, 0.21)])
def test_set_b_reproduces_the_reference_peaks(vx: float, mu: float, slip: float) -> None:
    # docs/tyre-lugre.md "Reference parameter sets": set B, kappa = 1/L = 4 1/m.
    peak = lumped_peak(B, vx, FN)
    assert peak.mu == pytest.approx(mu, abs=0.006)
    assert peak.slip == pytest.approx(slip, abs=0.006)
    assert 0.94 <= peak.locked_mu <= 1.04


def test_set_a_has_no_interior_peak() -> None:
    # With kappa = 2/L (the slip-stiffness match of the uniform-load distributed model,
    # §2.5.4) the characteristic rises all the way to the locked wheel at every speed.
    a = LUGRE_SET_A.replace(kappa=2.0 / LUGRE_SET_A.length)
    for vx in (1.0, 3.0, 5.0, 10.0, 20.0, 30.0, 40.0):
        peak = lumped_peak(a, vx, FN)
        assert not peak.interior and peak.slip == 1.0
    # With kappa = 1/L a maximum appears at 5-15 m/s, but it lies < 0.2 % above the locked value.
    for vx in (5.0, 10.0, 15.0):
        peak = lumped_peak(LUGRE_SET_A, vx, FN)
        assert peak.mu - peak.locked_mu < 2e-3 * peak.locked_mu


def test_kappa_for_target_stiffness_round_trips() -> None:
    target = 9.0e4  # N per unit slip, e.g. a brush 2 c_px a^2
    for params, vx in ((B, 0.0), (B, 25.0), (CONST, 10.0)):
        kappa = kappa_for_slip_stiffness(params, FN, target, vx)
        assert lumped_slip_stiffness(params.replace(kappa=kappa), FN, vx) == pytest.approx(target, rel=1e-13)
    # Matching the distributed model's stiffness gives kappa = 2/L.
    kappa = kappa_for_slip_stiffness(B, FN, distributed_slip_stiffness(B, FN, 30.0), 30.0)
    assert kappa == pytest.approx(2.0 / L, rel=1e-13)
    with pytest.raises(ParameterError, match="must exceed the viscous part"):
        kappa_for_slip_stiffness(B, FN, 1.0, 30.0)
    with pytest.raises(ParameterError, match=r"kappa = 0\.0 1/m gives an infinite slip stiffness"):
        lumped_slip_stiffness(B.replace(kappa=0.0), FN, 10.0)


@pytest.mark.parametrize(("load", "stiffness"), [("uniform", "load"), ("parabolic", "load"),
                                                   ("parabolic", "constant")])
def test_equivalent_kappa_makes_lumped_equal_distributed(load: str, stiffness: str) -> None:
    params = B.replace(stiffness=stiffness, c_x0=B.sigma0 * FN)
    vx = 12.0
    for k in (0.01, 0.1, 0.3, 0.8):
        kappa = kappa_equivalent(params, k, vx, FN, load)
        lumped = float(lumped_curve(params.replace(kappa=kappa), k, vx, FN))
        assert lumped == pytest.approx(float(distributed_curve(params, k, vx, FN, load)), rel=1e-10)


def test_equivalent_kappa_limits() -> None:
    vx = 10.0
    uni = kappa_equivalent(B, np.array([0.0, 1e-7, 0.999999, 1.0]), vx, FN, "uniform")
    np.testing.assert_allclose(uni, [2.0 / L, 2.0 / L, 1.0 / L, 1.0 / L], rtol=1e-5)
    assert kappa_equivalent_limits(L, "uniform") == (2.0 / L, 1.0 / L)
    k = np.linspace(0.001, 0.999, 200)
    assert np.all(np.diff(kappa_equivalent(B, k, vx, FN, "uniform")) < 0)  # falls from 2/L to 1/L
    # Parabolic load: same small-slip limit 2/L (symmetric load, centroid L/2), but kappa -> 0
    # at large slip, like 6/(lam L) with lam = L sigma0 k/((1-k) g).
    par = kappa_equivalent(B, np.array([0.0, 1e-7, 1.0]), vx, FN, "parabolic")
    np.testing.assert_allclose(par, [2.0 / L, 2.0 / L, 0.0], rtol=1e-5, atol=0.0)
    assert kappa_equivalent_limits(L, "parabolic") == (2.0 / L, 0.0)
    kb = 0.9999
    lam = L * B.sigma0 * kb / ((1 - kb) * B.stribeck(kb * vx))
    assert kappa_equivalent(B, kb, vx, FN, "parabolic") * L * lam == pytest.approx(6.0, rel=2e-3)


def test_errors() -> None:
    with pytest.raises(ParameterError, match=r"vx = -1.0 m/s"):
        lumped_curve(B, 0.1, -1.0, FN)
    with pytest.raises(ParameterError, match="sliding_speed = 'slip' only"):
        kappa_equivalent(BRISTLE, 0.1, 10.0, FN)
    with pytest.raises(ParameterError, match=r"fn = 0.0 N"):
        simulate_lumped(B, [0.0, 1.0], Kinematics.from_practical_slip(10.0, 0.1), 0.0)
