"""Distributed LuGre: closed-form steady states vs quadrature/ODE, method of lines, convergence."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import LUGRE_SET_B, Kinematics, LuGreParams
from flatbrake.tyre.lugre_distributed import (
    contact_grid,
    distributed_curve,
    distributed_slip_stiffness,
    distributed_steady_force_per_load,
    distributed_steady_profile,
    load_density,
    mol_force,
    mol_steady_state,
    simulate_distributed,
    sliding_limit,
    steady_shape,
    steady_shape_deficit,
)

B = LUGRE_SET_B
FN = 4000.0
L = B.length
#: Constant shear stiffness equal to the load-proportional one at FN.
CONST = B.replace(stiffness="constant", c_x0=B.sigma0 * FN, c_x1=B.sigma1 * FN, c_x2=B.sigma2 * FN)


def _weight(load: str) -> Callable[[float], float]:
    return (lambda u: 1.0) if load == "uniform" else (lambda u: 6.0 * u * (1.0 - u))


@pytest.mark.parametrize("load", ["uniform", "parabolic"])
def test_load_density_integrates_to_fn(load: str) -> None:
    total = quad(lambda x: float(load_density(x, L, FN, load)), 0.0, L)[0]
    assert total == pytest.approx(FN, rel=1e-12)
    assert load_density(-0.01, L, FN, load) == 0.0


@pytest.mark.parametrize("load", ["uniform", "parabolic"])
@pytest.mark.parametrize("lam", [1e-7, 1e-3, 0.3, 1.999, 2.001, 7.0, 80.0, 3e4])
def test_shape_factor_matches_quadrature(load: str, lam: float) -> None:
    # Phi = int_0^1 w(u) (1 - exp(-lam u)) du with the load weight w (load-proportional stiffness).
    w = _weight(load)
    ref = quad(lambda u: w(u) * -np.expm1(-lam * u), 0.0, 1.0, epsabs=0.0, epsrel=1e-13, limit=200)[0]
    # 1 - Phi = int w(u) exp(-lam u) du, integrated where the exponential lives.
    cut = min(1.0, 60.0 / lam)
    rest = sum(quad(lambda u: w(u) * np.exp(-lam * u), a, b, epsabs=0.0, epsrel=1e-13, limit=200)[0]
               for a, b in ((0.0, cut), (cut, 1.0)) if b > a)
    assert steady_shape(lam, load) == pytest.approx(ref if lam < 10 else 1.0 - rest, rel=1e-11)
    assert steady_shape_deficit(lam, load) == pytest.approx(lam * rest, rel=1e-9)


def test_shape_factor_limits() -> None:
    for load in ("uniform", "parabolic"):
        for stiff in ("load", "constant"):
            assert steady_shape(1e-9, load, stiff) == pytest.approx(0.5e-9, rel=1e-6)
            assert steady_shape(np.inf, load, stiff) == 1.0
    assert steady_shape_deficit(np.inf, "uniform") == 1.0
    assert steady_shape_deficit(1e6, "parabolic") == pytest.approx(6e-6, rel=1e-5)


def test_uniform_force_matches_the_closed_form() -> None:
    # docs/tyre-lugre.md: F/Fn = g [1 - (Z/L)(1 - exp(-L/Z))] + sigma2 vr, Z = (1-k) g/(sigma0 k).
    k = np.linspace(0.005, 0.995, 60)
    vx = 12.0
    g = B.stribeck(k * vx)
    zz = (1 - k) * g / (B.sigma0 * k)
    expected = g * (1 - zz / L * (1 - np.exp(-L / zz))) + B.sigma2 * k * vx
    np.testing.assert_allclose(distributed_steady_force_per_load(B, k, vx, FN), expected, rtol=1e-12)


def _profile_by_ode(params: LuGreParams, slip: float, vx: float, load: str, xi: np.ndarray) -> np.ndarray:
    """Integrate the steady PDE |vc| z' = vr - sigma0(xi)|vr| z/g directly (independent truth)."""
    s0, _, _ = params.effective(FN)
    vr, vc = slip * vx, (1 - slip) * vx
    g = params.stribeck(vr)

    def local(x: float) -> float:
        if params.stiffness == "constant" and load == "parabolic":
            return s0 / (6 * (x / L) * (1 - x / L))
        return s0

    x0 = 1e-10 * L
    sol = solve_ivp(lambda x, z: [(vr - local(x) * abs(vr) * z[0] / g) / vc], (x0, xi[-1]), [vr * x0 / vc],
                    method="Radau", t_eval=xi, rtol=1e-11, atol=1e-15)
    return sol.y[0]


@pytest.mark.parametrize(("params", "load"), [(B, "uniform"), (B, "parabolic"), (CONST, "parabolic")],
                         ids=["load-uniform", "load-parabolic", "constant-parabolic"])
@pytest.mark.parametrize("slip", [0.01, 0.1, 0.6])
def test_profile_closed_form_matches_ode(params: LuGreParams, load: str, slip: float) -> None:
    xi = np.linspace(0.01, 0.99, 25) * L
    np.testing.assert_allclose(distributed_steady_profile(params, xi, slip, 10.0, FN, load),
                               _profile_by_ode(params, slip, 10.0, load, xi), rtol=1e-7, atol=1e-12)


def test_profile_limits_adhesion_and_sliding() -> None:
    xi = np.linspace(0.0, L, 11)
    # Small slip: every bristle adheres, z = zeta xi.
    k = 1e-6
    np.testing.assert_allclose(distributed_steady_profile(B, xi, k, 10.0, FN), k / (1 - k) * xi, rtol=1e-4)
    # Locked wheel: the whole contact slides at the sliding limit (zero at xi = 0 by the boundary condition).
    for params, load in ((B, "uniform"), (CONST, "parabolic")):
        prof = distributed_steady_profile(params, xi, 1.0, 10.0, FN, load)
        np.testing.assert_allclose(prof[1:], sliding_limit(params, xi, 10.0, FN, load)[1:], rtol=1e-12)
    # Load-proportional stiffness: z rises monotonically towards, never beyond, g/sigma0.
    for k in (0.05, 0.3):
        prof = distributed_steady_profile(B, xi, k, 10.0, FN)
        assert np.all(np.diff(prof) > 0) and np.all(prof < sliding_limit(B, xi, k * 10.0, FN))
    # Constant stiffness, parabolic load: the local limit falls to 0 at the trailing edge
    # faster than the convected bristles can slide back, so z overshoots it there.
    prof = distributed_steady_profile(CONST, xi, 0.05, 10.0, FN, "parabolic")
    lim = sliding_limit(CONST, xi, 0.5, FN, "parabolic")
    assert np.all(prof[1:5] < lim[1:5]) and prof[-2] > lim[-2]


def test_parabolic_limit_is_the_brush_parabola() -> None:
    xi = np.linspace(0.0, L, 5)
    zs = sliding_limit(CONST, xi, 3.0, FN, "parabolic")
    np.testing.assert_allclose(zs, B.stribeck(3.0) * load_density(xi, L, FN, "parabolic") * L / CONST.c_x0,
                               rtol=1e-12)


@pytest.mark.parametrize(("params", "load"), [(B, "uniform"), (B, "parabolic"), (CONST, "parabolic")],
                         ids=["load-uniform", "load-parabolic", "constant-parabolic"])
@pytest.mark.parametrize("slip", [0.01, 0.15])
def test_mol_steady_state_converges_first_order(params: LuGreParams, load: str, slip: float) -> None:
    vx = 10.0
    exact = distributed_curve(params, slip, vx, FN, load)
    errs = []
    for n in (100, 200, 400):
        grid = contact_grid(params, n, load)
        z = mol_steady_state(params, grid, slip, vx, FN)
        errs.append(mol_force(z, 0 * z, slip * vx, params, FN, grid) - exact)
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(1.7 < r < 2.4 for r in ratios), ratios  # error ~ 1/N (upwind)
    assert abs(errs[-1]) < 3e-3 * exact


def test_mol_uniform_force_error_is_exponentially_small_at_large_slip() -> None:
    # Upwind steady state z_i = z_s (1 - r^(i+1)), r = 1/(1 + lam/N): its mean is exactly
    # z_s (1 - (1 - r^N)/lam), the closed form with exp(-lam) replaced by r^N.
    slip, vx, n = 0.5, 10.0, 50
    grid = contact_grid(B, n)
    z = mol_steady_state(B, grid, slip, vx, FN)
    g = B.stribeck(slip * vx)
    lam = L * B.sigma0 * slip / ((1 - slip) * g)
    r = 1.0 / (1.0 + lam / n)
    assert np.mean(z) == pytest.approx(g / B.sigma0 * (1 - (1 - r**n) / lam), rel=1e-13)
    exact = distributed_curve(B, slip, vx, FN)
    assert mol_force(z, 0 * z, slip * vx, B, FN, grid) == pytest.approx(exact, rel=1e-12)


def test_mol_transient_settles_to_discrete_steady_state() -> None:
    kin = Kinematics.from_practical_slip(10.0, 0.1)
    res = simulate_distributed(B, np.linspace(0.0, 0.2, 5), kin, FN, n_cells=40)
    grid = contact_grid(B, 40)
    np.testing.assert_allclose(res.z[-1], mol_steady_state(B, grid, 0.1, 10.0, FN), rtol=1e-6, atol=1e-12)
    assert np.max(np.abs(res.zdot[-1])) < 1e-8
    assert res.z[0].max() == 0.0 and res.force[0] == pytest.approx(FN * B.sigma1 * 1.0 + FN * B.sigma2 * 1.0)


def test_mol_bristle_option_converges_to_steady_ode() -> None:
    p = B.replace(sliding_speed="bristle")
    kin = Kinematics.from_practical_slip(10.0, 0.1)
    exact = distributed_curve(p, 0.1, 10.0, FN)
    errs = [simulate_distributed(p, [0.0, 0.2], kin, FN, n_cells=n).force[-1] - exact for n in (50, 100)]
    assert 1.7 < errs[0] / errs[1] < 2.4
    assert abs(errs[1]) < 1e-3 * exact
    # Tip speed below vr near the leading edge means g(w) > g(vr): more force than standard LuGre.
    assert exact > distributed_curve(B, 0.1, 10.0, FN)


def test_mol_step_response_builds_up_over_a_contact_length() -> None:
    # From rest at fixed slip, the leading cells reach steady state first; the field is
    # steady after the tread has travelled through the contact (t ~ L/vc plus relaxation).
    kin = Kinematics.from_practical_slip(10.0, 0.05)
    res = simulate_distributed(B, [0.0, 0.2 * L / 9.5, 3 * L / 9.5], kin, FN, n_cells=50)
    steady = mol_steady_state(B, contact_grid(B, 50), 0.05, 10.0, FN)
    early = res.z[1] / steady
    assert early[0] > 0.99 and early[-1] < 0.6
    np.testing.assert_allclose(res.z[2], steady, rtol=1e-3)


@pytest.mark.parametrize("load", ["uniform", "parabolic"])
@pytest.mark.parametrize("params", [B, CONST], ids=["load", "constant"])
def test_slip_stiffness_matches_finite_difference(params: LuGreParams, load: str) -> None:
    vx, k = 15.0, 1e-6
    zeta = k / (1 - k)
    slope = distributed_curve(params, k, vx, FN, load) / zeta
    assert slope == pytest.approx(distributed_slip_stiffness(params, FN, vx), rel=1e-4)


def test_constant_stiffness_uniform_equals_load_variant() -> None:
    k = np.linspace(0.0, 1.0, 21)
    np.testing.assert_allclose(distributed_curve(CONST, k, 20.0, FN), distributed_curve(B, k, 20.0, FN),
                               rtol=1e-12)


def test_curve_endpoints_and_errors() -> None:
    f = distributed_curve(B, np.array([0.0, 1.0]), 10.0, FN, "parabolic")
    assert f[0] == 0.0
    assert f[1] == pytest.approx(FN * (B.stribeck(10.0) + B.sigma2 * 10.0), rel=1e-12)
    with pytest.raises(ParameterError, match="load = 'triangular' is not one of: uniform, parabolic"):
        distributed_curve(B, 0.1, 10.0, FN, "triangular")
    with pytest.raises(ParameterError, match=r"vx = 0.0 m/s is outside the allowed range \(0, inf\)"):
        distributed_curve(B, 0.1, 0.0, FN)
    with pytest.raises(ParameterError, match="n_cells"):
        contact_grid(B, 1)
    with pytest.raises(ParameterError, match=r"xi must lie in the contact"):
        distributed_steady_profile(B, [0.3], 0.1, 10.0, FN)
