"""Flatness-based inverse, forward map and domain (thesis §4, docs/flatness.md) against independent truths.

Truths used: central finite differences; brute-force grids of the z-dynamics and of the
steady characteristic of :mod:`flatbrake.tyre.lugre`; and an independent scipy
integration of the ideal quarter car driven by the inverse's torque (the acceptance test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from flatbrake.constants import G
from flatbrake.control import flatness as fl
from flatbrake.control.model import ControllerModelParams
from flatbrake.control.trajectory import ShapingFilterParams, shape_request
from flatbrake.errors import DomainError, ParameterError
from flatbrake.tyre.lugre import LUGRE_SET_A, LUGRE_SET_B, lumped_steady_force_per_load, scale_surface
from flatbrake.tyre.surfaces import surface_params

NOMINAL = ControllerModelParams()
SURFACES = ("dry", "wet", "snow", "ice")


def _model(surface: str) -> ControllerModelParams:
    return ControllerModelParams(tyre=surface_params(surface))


# -- partial derivatives -------------------------------------------------------------------------


@pytest.mark.parametrize("model", [NOMINAL, _model("dry"), ControllerModelParams(tyre=LUGRE_SET_A)])
def test_partials_match_central_differences(model: ControllerModelParams) -> None:
    rng = np.random.default_rng(1)
    vx = rng.uniform(0.5, 40.0, 200)
    vr = rng.uniform(-3.0, 1.0, 200) * vx * 0.5
    vr = np.where(np.abs(vr) < 1e-2, 0.05, vr)  # keep away from the kink of |vr|
    z = rng.uniform(-0.002, 0.008, 200)
    f_vx, f_vr, f_z = fl.partials(vx, vr, z, model)
    h = 1e-6
    f = lambda a, b, c: fl.zdot_function(a, b, c, model)  # noqa: E731
    np.testing.assert_allclose(f_vx, (f(vx + h, vr, z) - f(vx - h, vr, z)) / (2 * h), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(f_vr, (f(vx, vr + h, z) - f(vx, vr - h, z)) / (2 * h), rtol=1e-6, atol=1e-8)
    hz = 1e-9
    np.testing.assert_allclose(f_z, (f(vx, vr, z + hz) - f(vx, vr, z - hz)) / (2 * hz), rtol=1e-6, atol=1e-6)


def test_f_vr_at_zero_slip_is_the_smaller_one_sided_slope() -> None:
    # alpha = 0.5: g'(vr) ~ |vr|^(-1/2) is singular at 0, but |vr| g'(vr) -> 0, so the
    # one-sided slopes are finite: 1 + kappa z -/+ s0 z / mu_s.
    m, t = NOMINAL, NOMINAL.tyre
    vx, z = 20.0, 0.004
    _, f_vr, _ = fl.partials(vx, 0.0, z, m)
    h = 1e-12
    right = (fl.zdot_function(vx, h, z, m) - fl.zdot_function(vx, 0.0, z, m)) / h
    left = (fl.zdot_function(vx, 0.0, z, m) - fl.zdot_function(vx, -h, z, m)) / h
    assert f_vr == pytest.approx(1 + t.kappa * z - m.s0 * z / t.mu_s, rel=1e-12)
    assert f_vr == pytest.approx(min(left, right), rel=1e-4)
    assert left > right


# -- inverse and forward -------------------------------------------------------------------------


def _inside_grid(model: ControllerModelParams, n: int = 400) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(7)
    vx = rng.uniform(0.5, 45.0, n)
    a = -rng.uniform(0.0, 0.97, n) * fl.max_decel(vx, model)
    jm = fl.max_jerk(vx, a, model)
    j = -rng.uniform(-2.0, 0.9, n) * jm * rng.uniform(0.0, 1.0, n) ** 3
    u = rng.normal(0.0, 300.0, n)
    return vx, a, j, u


@pytest.mark.parametrize("surface", SURFACES)
def test_inverse_then_forward_reproduces_flat_flag(surface: str) -> None:
    m = _model(surface)
    vx, a, j, u = _inside_grid(m)
    r = fl.inverse(vx, a, j, u, m)
    assert np.all(r.flag == fl.DomainFlag.INSIDE) and np.all(r.f_vr > 0)
    fs = fl.forward(vx, r.omega, r.z, r.brake_torque, m)
    np.testing.assert_allclose(fs.a, a, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fs.j, j, rtol=1e-9, atol=1e-7 * np.abs(a).max())
    np.testing.assert_allclose(fs.u, u, rtol=1e-7, atol=1e-6)


def test_forward_then_inverse_reproduces_state_and_torque() -> None:
    m = NOMINAL
    rng = np.random.default_rng(3)
    vx = rng.uniform(2.0, 40.0, 300)
    z_peak = fl.max_decel(vx, m) / m.k_acc
    z = rng.uniform(0.02, 0.9, 300) * z_peak
    # a slip velocity below the steady one keeps the state on the branch f_vr > 0
    vr = rng.uniform(-0.3, 0.9, 300) * fl.peak_slip_velocity(vx, m)
    omega = (vx - vr) / m.radius
    mb = rng.uniform(0.0, 2000.0, 300)
    fs = fl.forward(vx, omega, z, mb, m)
    _, f_vr, _ = fl.partials(vx, vr, z, m)
    keep = f_vr > 0.02
    r = fl.inverse(vx[keep], fs.a[keep], fs.j[keep], fs.u[keep], m)
    np.testing.assert_allclose(r.omega, omega[keep], rtol=1e-10)
    np.testing.assert_allclose(r.z, z[keep], rtol=1e-12)
    np.testing.assert_allclose(r.brake_torque, mb[keep], rtol=1e-7, atol=1e-6)


def test_root_is_the_first_crossing_on_a_brute_force_grid() -> None:
    m = NOMINAL
    vx = 20.0
    grid = np.linspace(-10.0, vx, 3_000_001)
    for a, j in [(-3.0, 0.0), (-9.0, -20.0), (-10.0, 0.0), (-5.0, -5000.0), (-6.0, 300.0)]:
        r = fl.inverse(vx, a, j, 0.0, m)
        f = fl.zdot_function(vx, grid, r.z, m) + j / m.k_acc
        first = grid[np.flatnonzero(np.diff(np.sign(f)) > 0)[0]]
        assert float(r.slip_velocity) == pytest.approx(first, abs=2e-5)
        assert float(fl.zdot_function(vx, r.slip_velocity, r.z, m)) == pytest.approx(-j / m.k_acc, abs=1e-12)


def test_traction_side_small_positive_acceleration_round_trips() -> None:
    m = NOMINAL
    vx, a, j, u = np.full(5, 15.0), np.linspace(0.0, 2.0, 5), np.linspace(-5, 5, 5), np.full(5, 10.0)
    r = fl.inverse(vx, a, j, u, m)
    assert np.all(r.slip_velocity[1:] < 0.0)
    fs = fl.forward(vx, r.omega, r.z, r.brake_torque, m)
    np.testing.assert_allclose(fs.j, j, atol=1e-9)
    np.testing.assert_allclose(fs.u, u, atol=1e-6)


def test_stiffness_variants_agree_when_c_x0_equals_sigma0_fn() -> None:
    fn = NOMINAL.normal_load
    const = NOMINAL.replace(tyre=LUGRE_SET_B.replace(stiffness="constant", c_x0=LUGRE_SET_B.sigma0 * fn))
    vx, a, j, u = _inside_grid(NOMINAL, 50)
    r1, r2 = fl.inverse(vx, a, j, u, NOMINAL), fl.inverse(vx, a, j, u, const)
    np.testing.assert_allclose(r2.brake_torque, r1.brake_torque, rtol=1e-12)
    # a different c_x0 is the load variant with sigma0 = c_x0 / Fn ...
    stiff = NOMINAL.replace(tyre=LUGRE_SET_B.replace(stiffness="constant", c_x0=2.0e5))
    load = NOMINAL.replace(tyre=LUGRE_SET_B.replace(sigma0=2.0e5 / fn))
    np.testing.assert_allclose(fl.max_decel(vx, stiff), fl.max_decel(vx, load), rtol=1e-12)
    # ... and, unlike it, keeps its stiffness when the load changes
    assert stiff.replace(normal_load=2 * fn).s0 == pytest.approx(stiff.s0 / 2)
    assert load.replace(normal_load=2 * fn).s0 == load.s0


# -- domain --------------------------------------------------------------------------------------


def _brute_peak_decel(model: ControllerModelParams, vx: float) -> float:
    """First maximum over slip of the steady force of tyre/lugre.py (sigma2 = 0), as deceleration."""
    t = model.tyre
    f = lambda k: lumped_steady_force_per_load(k, vx, model.s0, 0.0, t.kappa, t.mu_c, t.mu_s, t.v_s, t.alpha)  # noqa: E731
    k = np.linspace(0.0, 1.0, 20001)
    F = f(k)
    down = np.flatnonzero(np.diff(F) < 0)
    i = down[0] if down.size else k.size - 1
    if i == k.size - 1:
        best = F[-1]
    else:
        res = minimize_scalar(lambda s: -f(s), bounds=(k[max(i - 1, 0)], k[i + 1]), method="bounded",
                              options={"xatol": 1e-12})
        best = -res.fun
    return best * model.normal_load / model.mass


@pytest.mark.parametrize(
    "model",
    [NOMINAL, ControllerModelParams(tyre=LUGRE_SET_A)]
    + [_model(s) for s in SURFACES]
    + [NOMINAL.replace(tyre=scale_surface(LUGRE_SET_B, 0.1))],
)
def test_max_decel_is_the_peak_of_the_steady_characteristic(model: ControllerModelParams) -> None:
    for vx in (0.3, 2.0, 8.0, 20.0, 35.0):
        assert fl.max_decel(vx, model) == pytest.approx(_brute_peak_decel(model, vx), rel=1e-7)


def test_without_convection_the_supremum_is_static_friction() -> None:
    # kappa = 0: z_ss = g(vr)/s0 falls with vr, so the peak is the limit vr -> 0+: Fn mu_s / m
    m = NOMINAL.replace(tyre=LUGRE_SET_B.replace(kappa=0.0))
    for vx in (2.0, 20.0):
        assert fl.max_decel(vx, m) == pytest.approx(m.normal_load * m.tyre.mu_s / m.mass, rel=1e-12)
        assert _brute_peak_decel(m, vx) == pytest.approx(fl.max_decel(vx, m), rel=1e-2)
        assert _brute_peak_decel(m, vx) < fl.max_decel(vx, m)


def test_set_b_peaks_match_spec_numbers() -> None:
    # docs/tyre-lugre.md "Reference parameter sets": set B, kappa = 1/L: mu_peak about
    # 1.12 @ 0.26 (10 m/s), 1.05 @ 0.22 (20), 1.00 @ 0.21 (30)
    # (those include sigma2 vr; the controller model drops it, hence slightly lower values)
    for vx, mu, k in [(10.0, 1.12, 0.26), (20.0, 1.05, 0.22), (30.0, 1.00, 0.21)]:
        assert fl.max_decel(vx, NOMINAL) / G == pytest.approx(mu, abs=0.015)
        assert fl.peak_slip_velocity(vx, NOMINAL) / vx == pytest.approx(k, abs=0.02)


def test_without_stribeck_drop_the_branch_ends_at_the_locked_wheel() -> None:
    # mu_s = mu_c: z_ss = vr / (s0 vr / mu + kappa (vx - vr)) rises up to lock, g(vx)/s0 there
    m = ControllerModelParams(tyre=LUGRE_SET_B.replace(mu_s=0.8, mu_c=0.8))
    vx = np.array([5.0, 20.0, 40.0])
    np.testing.assert_array_equal(fl.peak_slip_velocity(vx, m), vx)
    np.testing.assert_allclose(fl.max_decel(vx, m), m.k_acc * 0.8 / m.s0, rtol=1e-12)
    info = fl.domain_check(20.0, -0.999 * fl.max_decel(20.0, m), 0.0, m)
    assert info.inside and info.slip_velocity > 0.9 * 20.0 and info.f_vr > 0.0
    assert fl.domain_check(20.0, -1.001 * fl.max_decel(20.0, m), 0.0, m).flag == fl.DomainFlag.WHEEL_LOCK


def test_set_a_without_sigma2_has_a_flat_interior_peak() -> None:
    # docs/tyre-lugre.md "Reference parameter sets": "set A has no interior peak" holds with
    # sigma2 vr in the force; the controller's model drops sigma2 and keeps a flat peak well
    # below lock.
    m = ControllerModelParams(tyre=LUGRE_SET_A)
    k_peak = fl.peak_slip_velocity(20.0, m) / 20.0
    assert 0.4 < k_peak < 0.7
    assert fl.max_decel(20.0, m) / G == pytest.approx(_brute_peak_decel(m, 20.0) / G, rel=1e-9)


@pytest.mark.parametrize("surface", SURFACES)
def test_f_vr_vanishes_at_the_decel_boundary(surface: str) -> None:
    m = _model(surface)
    for vx in (5.0, 15.0, 30.0):
        amax = fl.max_decel(vx, m)
        eps = np.array([1e-2, 1e-4, 1e-6])
        info = fl.domain_check(vx, -amax * (1 - eps), 0.0, m)
        assert np.all(info.inside)
        assert np.all(np.diff(info.f_vr) < 0) and info.f_vr[-1] < 0.02 * info.f_vr[0]
        beyond = fl.domain_check(vx, -amax * (1 + 1e-9), 0.0, m)
        assert not beyond.inside and beyond.flag in (fl.DomainFlag.BEYOND_PEAK, fl.DomainFlag.WHEEL_LOCK)
        assert abs(fl.max_jerk(vx, -amax, m)) < 1e-6 * m.k_acc


@pytest.mark.parametrize("a", [-6.0, -9.0])
def test_jerk_bound_is_the_first_maximum_of_f(a: float) -> None:
    # a = -6: f rises up to the locked wheel; a = -9: f has an interior maximum where f_vr = 0
    m, vx = NOMINAL, 20.0
    jm = fl.max_jerk(vx, a, m)
    vr = np.linspace(-1.0, vx, 2_000_001)
    f = fl.zdot_function(vx, vr, -a / m.k_acc, m)
    down = np.flatnonzero(np.diff(f) < 0)
    first_max = f[: down[0] + 1].max() if down.size else f[-1]
    assert jm == pytest.approx(m.k_acc * first_max, rel=1e-9)
    info = fl.domain_check(vx, a, -jm * np.array([0.9, 0.999, 0.999999]), m)
    assert np.all(info.inside) and np.all(np.diff(info.f_vr) < 0)
    beyond = fl.domain_check(vx, a, -jm * 1.000001, m)
    assert not beyond.inside
    if down.size:
        assert info.f_vr[-1] < 1e-2 and beyond.flag == fl.DomainFlag.BEYOND_PEAK
    else:
        assert beyond.flag == fl.DomainFlag.WHEEL_LOCK and beyond.slip_velocity == vx


def test_beyond_the_domain_the_checked_api_raises_and_the_fast_path_flags() -> None:
    m = NOMINAL
    amax = fl.max_decel(20.0, m)
    with pytest.raises(DomainError, match=r"largest attainable deceleration is 10\.19 m/s"):
        fl.inverse(20.0, -1.01 * amax, 0.0, 0.0, m)
    with pytest.raises(DomainError, match="vx <= 0"):
        fl.inverse(0.0, -1.0, 0.0, 0.0, m)
    with pytest.raises(DomainError, match="-j must stay below"):
        fl.inverse(20.0, -5.0, -1.01 * fl.max_jerk(20.0, -5.0, m), 0.0, m)
    r = fl.inverse([20.0, 20.0, -1.0], [-5.0, -1.01 * amax, -1.0], 0.0, 0.0, m, check=False)
    assert list(r.flag) == [fl.DomainFlag.INSIDE, fl.DomainFlag.BEYOND_PEAK, fl.DomainFlag.LOW_SPEED]
    assert np.isfinite(r.brake_torque[0]) and np.isnan(r.brake_torque[1:]).all()
    d = fl.inverse_core(20.0, math.nan, 0.0, 0.0, m.packed(), math.nan)
    assert d[-1] == fl.DomainFlag.INVALID


def test_low_speed_limits() -> None:
    m = NOMINAL
    # vx -> 0: locked-wheel branch end, static friction: a_max -> Fn mu_s / m; jerk bound -> 0
    assert fl.max_decel(0.0, m) == pytest.approx(m.normal_load * m.tyre.mu_s / m.mass)
    assert fl.max_decel(1e-6, m) == pytest.approx(fl.max_decel(0.0, m), rel=1e-3)
    jm = fl.max_jerk(np.array([1e-3, 1e-2, 1e-1]), -5.0, m)
    assert np.all(jm > 0) and np.all(np.diff(np.log(jm)) == pytest.approx(np.log(10.0), rel=1e-2))


def test_model_parameters_are_validated() -> None:
    with pytest.raises(ParameterError, match=r"controller.model.mass = -1.0 kg"):
        ControllerModelParams(mass=-1.0)
    with pytest.raises(ParameterError, match="mu_s >= mu_c"):
        ControllerModelParams(tyre=LUGRE_SET_B.replace(mu_s=0.5))
    with pytest.raises(ParameterError, match="sliding_speed"):
        ControllerModelParams(tyre=LUGRE_SET_B.replace(sliding_speed="bristle"))
    with pytest.raises(ParameterError, match="ControllerModelParams"):
        fl.max_decel(10.0, LUGRE_SET_B)  # type: ignore[arg-type]


# -- acceptance: the inverse's torque drives the ideal quarter car along the plan -------------


def _ideal_quarter_car(model: ControllerModelParams, t_grid: np.ndarray, mb_grid: np.ndarray):  # type: ignore[no-untyped-def]
    """Right-hand side of the ideal rigid-wheel quarter car (Fb = Fn s0 z), torque interpolated."""
    m, J, re, fn, s0 = model.mass, model.inertia, model.radius, model.normal_load, model.s0
    t = model.tyre

    def rhs(time: float, x: np.ndarray) -> list[float]:
        vx, omega, z = x
        mb = float(np.interp(time, t_grid, mb_grid))
        vr = vx - re * omega
        g = t.mu_c + (t.mu_s - t.mu_c) * math.exp(-(abs(vr) / t.v_s) ** t.alpha)
        fb = fn * s0 * z
        return [-fb / m, (re * fb - mb) / J, vr - s0 * abs(vr) * z / g - t.kappa * abs(vx - vr) * z]

    return rhs


@pytest.mark.parametrize(("surface", "decel", "horizon"), [
    ("dry", 1.2 * G, 3.0), ("wet", 1.2 * G, 3.0), ("snow", 1.2 * G, 4.0), ("ice", 1.2 * G, 4.0),
    ("dry", 0.3 * G, 4.0), ("ice", 0.3 * G, 4.0),
])
def test_inverse_torque_reproduces_planned_speed(surface: str, decel: float, horizon: float) -> None:
    from flatbrake.control.limiter import LimiterParams

    m = _model(surface)
    v0 = 100.0 / 3.6
    plan = shape_request(decel, v0, dt=1e-3, t_end=horizon, filter_params=ShapingFilterParams(), model=m,
                         limiter=LimiterParams(), v_end=2.0)
    t_end = plan.t_end
    t_grid = np.linspace(0.0, t_end, int(t_end / 5e-5) + 1)
    flag = plan.eval(t_grid)
    inv = fl.inverse(flag.vx, flag.a, flag.j, flag.u, m)
    x0 = [v0, float(inv.omega[0]), float(inv.z[0])]
    sol = solve_ivp(_ideal_quarter_car(m, t_grid, inv.brake_torque), (0.0, t_end), x0, method="DOP853",
                    rtol=1e-10, atol=1e-12, dense_output=True, max_step=5e-3)
    tt = np.linspace(0.0, t_end, 1001)
    err = np.abs(sol.sol(tt)[0] - plan.eval(tt).vx)
    assert err.max() < 1e-4  # acceptance: 0.01 m/s; measured ~1e-7 (interpolated torque)
    assert np.all(np.diff(inv.brake_torque) < 5.0)  # continuous torque: < 5 N m per 50 us
