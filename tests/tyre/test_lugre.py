"""Core LuGre laws: Stribeck curve, steady lumped formula, §2.3.4 bristle speed, surfaces, inputs."""

from __future__ import annotations

import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import (
    LUGRE_SET_A,
    LUGRE_SET_B,
    Kinematics,
    LuGreParams,
    abs_power,
    as_signal,
    bristle_sliding_speed,
    bristle_uniqueness_margin,
    deformation_rate,
    lumped_steady_force_per_load,
    lumped_steady_z,
    lumped_zdot,
    sampled_signal,
    scale_surface,
    stribeck,
)

B = LUGRE_SET_B
FN = 4000.0


def test_stribeck_limits_and_symmetry() -> None:
    assert stribeck(0.0, 0.8, 1.55, 6.57, 0.5) == pytest.approx(1.55, rel=1e-15)
    assert stribeck(6.57, 0.8, 1.55, 6.57, 0.5) == pytest.approx(0.8 + 0.75 / np.e, rel=1e-14)
    assert stribeck(1e9, 0.8, 1.55, 6.57, 0.5) == pytest.approx(0.8, rel=1e-6)
    v = np.linspace(-30, 30, 61)
    np.testing.assert_array_equal(B.stribeck(v), B.stribeck(-v))


@pytest.mark.parametrize("alpha", [0.5, 1.0, 0.37, 2.0])
def test_abs_power_fast_paths_equal_the_power_to_rounding(alpha: float) -> None:
    u = np.concatenate([-np.logspace(-12, 3, 200), [0.0, -0.0], np.logspace(-12, 3, 200)])
    reference = np.array([float(abs(v)) ** alpha for v in u])  # Python's pow, scalar by scalar
    np.testing.assert_allclose(abs_power(u, alpha), reference, rtol=4e-16, atol=0.0)
    assert abs_power(-0.25, alpha) == pytest.approx(0.25**alpha, rel=4e-16)
    if alpha == 0.5:  # the square root's defining identity, not the code's own output
        np.testing.assert_allclose(abs_power(u, alpha) ** 2, np.abs(u), rtol=3e-16)


def test_stribeck_compiled_fast_path_matches_numpy() -> None:
    import numba

    compiled = numba.njit(lambda v, a: stribeck(v, 0.8, 1.55, 6.57, a))
    for a in (0.5, 1.0, 0.8):
        for v in (-7.0, 0.0, 1e-6, 3.3, 40.0):
            expected = 0.8 + 0.75 * np.exp(-(abs(v) / 6.57) ** a)
            assert compiled(v, a) == pytest.approx(expected, rel=1e-15)


def test_lumped_steady_formula_matches_the_written_out_expression() -> None:
    # Independent form: F/Fn = k / (k/g + (kappa/sigma0)(1-k)) + sigma2 k vx (thesis §2.5).
    k = np.linspace(0.01, 1.0, 50)
    for vx in (5.0, 20.0):
        g = B.stribeck(k * vx)
        expected = k / (k / g + (B.kappa / B.sigma0) * (1 - k)) + B.sigma2 * k * vx
        got = lumped_steady_force_per_load(k, vx, B.sigma0, B.sigma2, B.kappa, B.mu_c, B.mu_s, B.v_s, B.alpha)
        np.testing.assert_allclose(got, expected, rtol=1e-13)


def test_lumped_steady_z_is_zero_at_standstill_and_a_fixed_point() -> None:
    assert lumped_steady_z(0.0, 0.0, B.sigma0, B.kappa, 1.0) == 0.0
    vr, vc = 2.0, 8.0
    z = lumped_steady_z(vr, vc, B.sigma0, B.kappa, B.stribeck(vr))
    assert lumped_zdot(z, vr, vc, B.sigma0, B.kappa, B.stribeck(vr)) == pytest.approx(0.0, abs=1e-13)


def test_deformation_rate_slip_option_is_the_point_law() -> None:
    z = np.linspace(-0.01, 0.01, 9)
    for vr in (-3.0, 0.5, 4.0):
        np.testing.assert_allclose(deformation_rate(z, vr, B.sigma0, B),
                                   lumped_zdot(z, vr, 0.0, B.sigma0, 0.0, B.stribeck(vr)), rtol=1e-14)


def test_bristle_sliding_speed_solves_implicit_equation() -> None:
    p = B.replace(sliding_speed="bristle")
    z = np.linspace(-1.2, 1.2, 25) * B.mu_s / B.sigma0
    for vr in (-5.0, 0.3, 3.0):
        w = bristle_sliding_speed(z, vr, B.sigma0, p)
        np.testing.assert_allclose(w * p.stribeck(w), B.sigma0 * abs(vr) * z, rtol=1e-13, atol=1e-15)
        assert np.all(np.sign(w) == np.sign(z))
        assert np.all(np.diff(w) > 0)  # unique, increasing in z
    # Steady sliding: at z = g(vr)/sigma0 the tip slides at vr, so Dz/Dt = 0.
    vr = 3.0
    zs = B.stribeck(vr) / B.sigma0
    assert bristle_sliding_speed(zs, vr, B.sigma0, p) == pytest.approx(vr, rel=1e-13)
    assert deformation_rate(zs, vr, B.sigma0, p) == pytest.approx(0.0, abs=1e-12)
    # Adhesion: no deformation, no tip motion, all of vr goes into deformation.
    assert deformation_rate(0.0, vr, B.sigma0, p) == vr


def test_uniqueness_margin_predicts_monotonicity() -> None:
    u = np.linspace(0.0, 200.0, 400001)
    cases = ((0.8, 1.55, 0.5, True), (0.05, 2.0, 2.0, False), (1.0, 0.5, 1.0, True))
    for mu_c, mu_s, alpha, monotone in cases:
        h = u * stribeck(u, mu_c, mu_s, 1.0, alpha)
        assert (bristle_uniqueness_margin(mu_c, mu_s, alpha) > 0) == monotone
        assert bool(np.all(np.diff(h) > 0)) == monotone


def test_bristle_option_rejects_non_unique_parameters() -> None:
    with pytest.raises(ParameterError, match=r"lugre.sliding_speed = 'bristle' needs mu_c"):
        LuGreParams(sliding_speed="bristle", mu_c=0.05, mu_s=2.0, alpha=2.0)
    with pytest.raises(ParameterError, match="sliding_speed = 'tip' is not one of: slip, bristle"):
        LuGreParams.from_dict({"sliding_speed": "tip"})
    assert LuGreParams.from_dict({"sliding_speed": "bristle"}).sliding_speed == "bristle"
    assert LuGreParams().sliding_speed == "slip"


def test_scale_surface_scales_friction_not_stiffness() -> None:
    wet = scale_surface(B, 0.6)
    assert (wet.mu_c, wet.mu_s) == pytest.approx((0.48, 0.93))
    assert wet.sigma0 == B.sigma0 and wet.kappa == B.kappa
    # Locked wheel: pure sliding, the Coulomb part scales by the factor exactly.
    vx = 15.0
    f_dry, f_wet = B.steady_force(1.0, vx, FN), wet.steady_force(1.0, vx, FN)
    visc = FN * B.sigma2 * vx
    assert (f_wet - visc) == pytest.approx(0.6 * (f_dry - visc), rel=1e-13)
    # Small-slip stiffness Fn sigma0/kappa is unchanged (finite differences).
    h = 1e-7
    assert wet.steady_force(h, vx, FN) / h == pytest.approx(B.steady_force(h, vx, FN) / h, rel=1e-5)
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match=r"scale_surface factor = .* \(0, inf\)"):
            scale_surface(B, bad)


def test_steady_force_honours_bristle_option() -> None:
    p = B.replace(sliding_speed="bristle")
    k = np.array([0.05, 0.2])
    assert np.all(p.steady_force(k, 10.0, FN) > B.steady_force(k, 10.0, FN))  # g(w) > g(vr) for w < vr
    assert p.steady_force(1.0, 10.0, FN) == pytest.approx(B.steady_force(1.0, 10.0, FN), rel=1e-12)


def test_kinematics_constructors() -> None:
    kin = Kinematics.from_wheel_speed(20.0, lambda t: 50.0 + t, 0.3)
    assert kin.vc(2.0) == pytest.approx(0.3 * 52.0)
    assert kin.slip_velocity(2.0) == pytest.approx(20.0 - 15.6)
    kin = Kinematics.from_practical_slip(10.0, 0.2)
    assert kin.slip_velocity(0.0) == pytest.approx(2.0)
    kin = Kinematics.from_slip_velocity(lambda t: 10.0 - t, 1.5, breakpoints=(0.5,))
    assert kin.vc(1.0) == pytest.approx(7.5) and kin.breakpoints == (0.5,)
    with pytest.raises(ParameterError, match=r"radius = -0.3 m"):
        Kinematics.from_wheel_speed(20.0, 60.0, -0.3)


def test_signals_validate() -> None:
    assert as_signal(3.0)(10.0) == 3.0
    s = sampled_signal([0.0, 1.0], [0.0, 2.0])
    assert s(0.25) == pytest.approx(0.5)
    with pytest.raises(ParameterError, match="vr = nan"):
        as_signal(float("nan"), name="vr")
    with pytest.raises(ParameterError, match="strictly increasing"):
        sampled_signal([0.0, 0.0], [1.0, 2.0])


def test_reference_sets() -> None:
    assert (LUGRE_SET_A.sigma0, LUGRE_SET_A.mu_c, LUGRE_SET_A.mu_s, LUGRE_SET_A.v_s) == (40.0, 0.5, 0.9, 12.5)
    assert (B.sigma0, B.mu_c, B.mu_s, B.v_s, B.kappa, B.length) == (181.54, 0.8, 1.55, 6.57, 4.0, 0.25)
