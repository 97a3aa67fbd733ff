"""Contact models of the plant: packing, the shared contact law, steady peaks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.tyre.burckhardt import BURCKHARDT_SURFACES, BurckhardtParams
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.tyre.table import SIMULINK_DEMO_TABLE
from flatbrake.vehicle.tyre_spec import (
    N_TYRE_PARAMS,
    MagicFormulaSurface,
    TyreSpec,
    contact_jacobian,
    contact_per_load,
    contact_rate,
    contact_rate_bound,
)

FN = 3922.66


def test_lugre_contact_matches_the_lumped_equations_written_out():
    p = LUGRE_SET_B
    tp = TyreSpec().pack_surface(p)
    assert tp.shape == (N_TYRE_PARAMS,)
    vr, vc, z = 1.3, 18.7, 0.004
    f, zdot = contact_per_load(0, tp, vr, vc, vr + vc, z, FN, 1.0)
    g = p.mu_c + (p.mu_s - p.mu_c) * math.exp(-math.sqrt(vr / p.v_s))
    zdot_hand = vr - p.sigma0 * vr * z / g - p.kappa * vc * z
    assert zdot == pytest.approx(zdot_hand, rel=1e-13)
    assert f == pytest.approx(p.sigma0 * z + p.sigma1 * zdot_hand + p.sigma2 * vr, rel=1e-13)
    f_ideal, zdot_ideal = contact_per_load(1, tp, vr, vc, vr + vc, z, FN, 1.0)
    assert zdot_ideal == pytest.approx(zdot_hand, rel=1e-13)
    assert f_ideal == pytest.approx(p.sigma0 * z, rel=1e-13)


def test_constant_stiffness_variant_uses_c_x_over_load():
    p = LUGRE_SET_B.replace(stiffness="constant", c_x0=5.0e5, c_x1=2000.0, c_x2=10.0)
    tp = TyreSpec().pack_surface(p)
    f, zdot = contact_per_load(0, tp, 0.8, 20.0, 20.8, 0.003, FN, 1.0)
    s0 = p.effective(FN)[0]
    g = p.stribeck(0.8)
    zd = 0.8 - s0 * 0.8 * 0.003 / g - p.kappa * 20.0 * 0.003
    assert zdot == pytest.approx(zd, rel=1e-13)
    assert f * FN == pytest.approx(p.c_x0 * 0.003 + p.c_x1 * zd + p.c_x2 * 0.8, rel=1e-12)


def test_burckhardt_contact_is_the_curve_with_a_low_speed_guard():
    b = BURCKHARDT_SURFACES["dry"]
    tp = TyreSpec(kind="burckhardt").pack_surface(b)
    f, zdot = contact_per_load(2, tp, 2.0, 18.0, 20.0, 0.0, FN, 1.0)
    assert zdot == 0.0
    assert f == pytest.approx(b.c1 * (1 - math.exp(-b.c2 * 0.1)) - b.c3 * 0.1, rel=1e-13)
    # below the guard speed the slip is vr / guard: locked at 0.5 m/s -> slip 0.5
    f_slow, _ = contact_per_load(2, tp, 0.5, 0.0, 0.5, 0.0, FN, 1.0)
    assert f_slow == pytest.approx(b.c1 * (1 - math.exp(-b.c2 * 0.5)) - b.c3 * 0.5, rel=1e-13)
    # odd continuation: driving slip gives a driving force
    f_drive, _ = contact_per_load(2, tp, -2.0, 22.0, 20.0, 0.0, FN, 1.0)
    assert f_drive == pytest.approx(-f, rel=1e-13)


def test_magic_formula_contact_in_mf_sign_convention():
    m = MagicFormulaSurface(B=12.0, C=1.6, D=1.1, E=0.2, SH=0.001, SV=0.002)
    tp = TyreSpec(kind="magic-formula").pack_surface(m)
    f, _ = contact_per_load(3, tp, 3.0, 17.0, 20.0, 0.0, FN, 1.0)
    x = -0.15 + m.SH
    fx = m.D * math.sin(m.C * math.atan(m.B * x - m.E * (m.B * x - math.atan(m.B * x)))) + m.SV
    assert f == pytest.approx(-fx, rel=1e-13)
    assert f > 0.0


def test_peak_mu_burckhardt_matches_the_closed_form():
    b = BURCKHARDT_SURFACES["wet"]
    k = math.log(b.c1 * b.c2 / b.c3) / b.c2
    mu_star = b.c1 * (1 - math.exp(-b.c2 * k)) - b.c3 * k
    assert TyreSpec(kind="burckhardt").peak_mu(b, FN) == pytest.approx(mu_star, rel=1e-9)


def test_peak_mu_lugre_set_b_at_20_m_s_is_the_reference_value():
    # docs/tyre-lugre.md "Reference parameter sets": set B peaks at about 1.05 at 20 m/s
    assert TyreSpec().peak_mu(LUGRE_SET_B, FN) == pytest.approx(1.05, abs=0.01)
    # the ideal model has no sigma2 term: its peak is lower by about sigma2 vr
    assert TyreSpec(kind="lugre-ideal").peak_mu(LUGRE_SET_B, FN) < TyreSpec().peak_mu(LUGRE_SET_B, FN)


def test_wrong_surface_type_is_rejected_naming_the_kind():
    with pytest.raises(ParameterError, match=r"lugre.*LuGreParams"):
        TyreSpec().pack_surface(BurckhardtParams())
    with pytest.raises(ParameterError, match=r"burckhardt.*c1"):
        TyreSpec(kind="burckhardt").pack_surface(LUGRE_SET_B)
    with pytest.raises(ParameterError, match="magic-formula"):
        TyreSpec(kind="magic-formula").pack_surface(BurckhardtParams())
    with pytest.raises(ParameterError, match=r"plant\.tyre\.kind"):
        TyreSpec(kind="brush")


def test_steady_mu_vectorises():
    mu = TyreSpec().steady_mu(LUGRE_SET_B, np.linspace(0, 1, 5), 20.0, FN)
    assert mu.shape == (5,) and mu[0] == 0.0 and np.all(mu[1:] > 0.5)


JACOBIAN_CASES = [
    ("lugre", LUGRE_SET_B, 1.3, 18.7, 0.004),
    ("lugre", LUGRE_SET_B, 27.0, 0.0, 0.004),  # locked wheel
    ("lugre", LUGRE_SET_B, 1e-3, 25.0, 1e-5),  # nearly free rolling: d(|vr|/g)/dvr stays finite
    ("lugre", LUGRE_SET_B.replace(stiffness="constant", alpha=0.8), 2.0, 20.0, -0.001),
    ("lugre-ideal", LUGRE_SET_B, 3.0, 15.0, 0.003),
    ("burckhardt", BURCKHARDT_SURFACES["wet"], 2.0, 18.0, 0.0),
    ("burckhardt", BURCKHARDT_SURFACES["ice"], 0.3, 0.0, 0.0),  # below the guard speed
    ("magic-formula", MagicFormulaSurface(B=12.0, C=1.6, D=1.1, E=0.2), 3.0, 17.0, 0.0),
    ("table", SIMULINK_DEMO_TABLE, 2.2, 17.8, 0.0),
]


@pytest.mark.parametrize(("kind", "surface", "vr", "vc", "z"), JACOBIAN_CASES)
def test_contact_jacobian_matches_finite_differences_of_the_contact_law(kind, surface, vr, vc, z):
    spec = TyreSpec(kind=kind)
    tp = spec.pack_surface(surface)
    code, v = spec.code, vr + vc
    got = contact_jacobian(code, tp, vr, vc, v, z, FN, 1.0)
    hz, hv = 1e-7 * max(abs(z), 1e-4), 1e-6 * max(abs(vr), 1e-3)

    def law(zz: float, vv: float) -> np.ndarray:  # contact speed v held: vc = v - vr
        return np.array(contact_per_load(code, tp, vv, v - vv, v, zz, FN, 1.0))

    d_z = (law(z + hz, vr) - law(z - hz, vr)) / (2 * hz)
    d_v = (law(z, vr + hv) - law(z, vr - hv)) / (2 * hv)
    # (dzdot/dz, dzdot/dvr, df/dz, df/dvr)
    fd = [d_z[1], d_v[1], d_z[0], d_v[0]]
    assert got == pytest.approx(fd, rel=1e-5, abs=1e-6 * max(1.0, max(abs(q) for q in fd)))


@pytest.mark.parametrize(("m", "expected"), [
    (np.array([[-5.0, 1.0], [0.0, -200.0]]), 200.0),  # real eigenvalues: exact
    (np.array([[-3.0, 1.0], [-4.0e4, -10.0]]), None),  # complex pair: at most sqrt(2) too large
])
def test_contact_rate_bounds_the_eigenvalues_of_the_two_by_two_block(m, expected):
    b = 2.0
    rho = contact_rate(m[0, 0], m[0, 1], -m[1, 0] / b, -m[1, 1] / b, b)
    lam = np.max(np.abs(np.linalg.eigvals(m)))
    assert lam <= rho * (1 + 1e-12) <= math.sqrt(2) * lam * (1 + 1e-12)
    if expected is not None:
        assert rho == pytest.approx(expected, rel=1e-12)


def test_cheap_rate_bound_is_never_below_the_linearisation():
    from flatbrake.tyre.surfaces import surface_params

    rng = np.random.default_rng(3)
    for surface in ("dry", "wet", "snow", "ice"):
        for stiffness in ("load", "constant"):
            p = surface_params(surface).replace(stiffness=stiffness)
            for kind in ("lugre", "lugre-ideal"):
                spec = TyreSpec(kind=kind)
                tp = spec.pack_surface(p)
                for _ in range(200):
                    vx = rng.uniform(0.0, 40.0)
                    vr = vx * rng.uniform(-0.2, 1.0)
                    z = rng.normal(0.0, 0.01)
                    b = rng.choice([FN / 400.0, FN * (1 / 400.0 + 0.31**2)])
                    exact = contact_rate(*contact_jacobian(spec.code, tp, vr, vx - vr, vx, z, FN, 1.0), b)
                    cheap = contact_rate_bound(spec.code, tp, vr, vx - vr, z, FN, b)
                    assert cheap >= exact * (1 - 1e-12)
    # locked on dry at 100 km/h the cheap bound is within 10 % and below the one-sub-step limit
    p = surface_params("dry")
    tp = TyreSpec().pack_surface(p)
    vx = 100 / 3.6
    z = p.stribeck(vx) / p.sigma0
    exact = contact_rate(*contact_jacobian(0, tp, vx, 0.0, vx, z, FN, 1.0), FN / 400.0)
    cheap = contact_rate_bound(0, tp, vx, 0.0, z, FN, FN / 400.0)
    assert cheap == pytest.approx(exact, rel=0.1) and cheap * 1e-4 < 1.5
    assert contact_rate_bound(2, TyreSpec(kind="burckhardt").pack_surface(BurckhardtParams()), 1.0, 1.0, 0.0,
                              FN, 1.0) == math.inf


def test_tyre_kinds_are_listed_once():
    from flatbrake.tyre.kinds import STATEFUL_TYRE_KINDS, TYRE_KINDS, TyreKind, tyre_kind

    assert TYRE_KINDS == ("lugre", "lugre-ideal", "burckhardt", "magic-formula", "table")
    assert STATEFUL_TYRE_KINDS == ("lugre", "lugre-ideal")
    for name in TYRE_KINDS:
        spec = TyreSpec(kind=name)
        assert spec.code == int(tyre_kind(name)) == TYRE_KINDS.index(name)
        assert spec.has_state == (name in STATEFUL_TYRE_KINDS) == TyreKind(spec.code).has_state


def test_steady_peak_over_speeds_matches_peak_mu_and_names_the_surface_kind():
    from flatbrake.vehicle.tyre_spec import surface_tyre_kind

    surfaces = {"lugre": LUGRE_SET_B, "burckhardt": BURCKHARDT_SURFACES["wet"], "table": SIMULINK_DEMO_TABLE,
                "magic-formula": MagicFormulaSurface()}
    speeds = np.array([5.0, 20.0, 35.0])
    for kind, surface in surfaces.items():
        assert surface_tyre_kind(surface) == kind
        spec = TyreSpec(kind=kind)
        peaks = spec.steady_peak(surface, FN, speeds)
        assert peaks.mu.shape == (3,)
        assert peaks.mu[1] == pytest.approx(spec.peak_mu(surface, FN), rel=1e-15)
    assert surface_tyre_kind(LUGRE_SET_B, ideal=True) == "lugre-ideal"
    # the table's peak is a node: found exactly, not overshot by interpolation
    table = TyreSpec(kind="table").steady_peak(SIMULINK_DEMO_TABLE, FN, speeds)
    assert np.all(table.mu == 1.0) and np.all(table.slip == 0.2)
    with pytest.raises(TypeError, match="no steady-state characteristic"):
        surface_tyre_kind(object())
