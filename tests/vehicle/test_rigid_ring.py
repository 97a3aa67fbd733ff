"""Rigid-ring quarter car: belt modes from the linearised right-hand side."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.errors import ParameterError
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.vehicle.params import QuarterCarParams, RigidRingParams
from flatbrake.vehicle.rigid_ring import RigidRingQuarterCar, RRState, ring_stiffness
from flatbrake.vehicle.tyre_spec import N_TYRE_PARAMS, TyreSpec

#: A Burckhardt surface with c1 = 0: no contact force (the tyre is off the road).
NO_CONTACT = np.zeros(N_TYRE_PARAMS)
NO_CONTACT[1] = 1.0


def jacobian(plant: RigidRingQuarterCar, x: np.ndarray, tp: np.ndarray) -> np.ndarray:
    n = x.size
    jac = np.zeros((n, n))
    for j in range(n):
        h = 1e-6 * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = h
        jac[:, j] = (plant.rhs(0, x + e, 0.0, tp) - plant.rhs(0, x - e, 0.0, tp)) / (2 * h)
    return jac


def oscillatory_modes(jac: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lam = np.linalg.eigvals(jac)
    lam = lam[lam.imag > 1.0]
    freq = np.abs(lam) / (2 * math.pi)
    order = np.argsort(freq)
    return freq[order], (-lam.real / np.abs(lam))[order]


def test_belt_modes_with_the_rim_held_are_the_tir_frequencies():
    # rim and axle held: make them (practically) infinitely heavy
    ring = RigidRingParams(freq_long=80.0, freq_windup=70.0, damp_long=0.04, damp_windup=0.04)
    plant = RigidRingQuarterCar(QuarterCarParams(mass=1e12, inertia=1e12), TyreSpec(kind="burckhardt"),
                                rigid_ring=ring)
    x = plant.initial_state(20.0)
    freq, damp = oscillatory_modes(jacobian(plant, x, NO_CONTACT))
    assert freq == pytest.approx([70.0, 80.0], rel=1e-6)
    assert damp == pytest.approx([0.04, 0.04], rel=1e-5)


def test_free_rim_and_axle_give_the_two_mass_frequencies():
    ring = RigidRingParams(damp_long=0.0, damp_windup=0.0)
    car = QuarterCarParams()
    plant = RigidRingQuarterCar(car, TyreSpec(kind="burckhardt"), rigid_ring=ring)
    freq, damp = oscillatory_modes(jacobian(plant, plant.initial_state(20.0), NO_CONTACT))
    m_r, j_a = car.mass - ring.belt_mass, car.inertia - ring.belt_inertia
    expected = sorted([ring.freq_long * math.sqrt(1 + ring.belt_mass / m_r),
                       ring.freq_windup * math.sqrt(1 + ring.belt_inertia / j_a)])
    assert freq == pytest.approx(expected, rel=1e-6)
    assert np.all(np.abs(damp) < 1e-6)


def test_stiff_ring_reduces_to_the_rigid_wheel_momentum_balance():
    plant = RigidRingQuarterCar(QuarterCarParams(), TyreSpec(), rigid_ring=RigidRingParams())
    tp = TyreSpec().pack_surface(LUGRE_SET_B)
    x = plant.initial_state(20.0)
    x[RRState.Z] = 0.003
    x[RRState.OMEGA_B] -= 1.0
    x[RRState.XB], x[RRState.VB], x[RRState.PHI] = 1e-4, 0.01, 2e-3
    dx = plant.rhs(0.0, x, 500.0, tp)
    fb = plant.brake_force(x, tp)[0]
    m_b, m_r = 7.0, 400.0 - 7.0
    # total momentum changes by the road force only
    assert m_r * dx[RRState.VX] + m_b * (dx[RRState.VX] + dx[RRState.VB]) == pytest.approx(-fb, rel=1e-10)
    # total angular momentum changes by the road torque and the brake only
    ja, jb = 0.4, 0.6
    assert ja * dx[RRState.OMEGA] + jb * dx[RRState.OMEGA_B] == pytest.approx(0.31 * fb - 500.0, rel=1e-10)


def test_ring_stiffness_formulas():
    ring = RigidRingParams()
    c_x, k_x, c_rot, k_rot = ring_stiffness(ring)
    assert c_x == pytest.approx(7.0 * (2 * math.pi * 80.0) ** 2)
    assert k_rot == pytest.approx(2 * 0.04 * math.sqrt(c_rot * 0.6))
    assert k_x > 0


def test_belt_inertia_must_be_smaller_than_the_wheel():
    with pytest.raises(ParameterError, match="belt_inertia"):
        RigidRingQuarterCar(QuarterCarParams(inertia=0.5), TyreSpec(),
                            rigid_ring=RigidRingParams(belt_inertia=0.6))


def test_ring_rate_is_the_faster_free_belt_mode():
    from flatbrake.vehicle.rigid_ring import ring_rate

    car, ring = QuarterCarParams(), RigidRingParams()
    # the two-mass wind-up mode (106.9 Hz, see test_free_rim_and_axle_give_the_two_mass_frequencies);
    # lightly damped, so |lambda| is its undamped angular frequency
    f_windup = ring.freq_windup * math.sqrt(1 + ring.belt_inertia / (car.inertia - ring.belt_inertia))
    assert ring_rate(car, ring) == pytest.approx(2 * math.pi * f_windup, rel=1e-9)
    # overdamped: the fast root of mu s^2 + k s + c
    stiff = ring.replace(damp_windup=2.0)
    assert ring_rate(car, stiff) > 2 * math.pi * f_windup * 3.0


@pytest.mark.parametrize(("surface", "locked", "slip"), [("ice", True, 1.0), ("dry", False, 0.05)])
def test_rigid_ring_rate_bounds_the_fastest_eigenvalue(surface, locked, slip):
    from flatbrake.tyre.lugre import lumped_steady_z
    from flatbrake.tyre.surfaces import surface_params

    p = surface_params(surface)
    tp = TyreSpec().pack_surface(p)
    plant = RigidRingQuarterCar(QuarterCarParams(), TyreSpec(), rigid_ring=RigidRingParams())
    vx = 25.0
    x = plant.initial_state(vx)
    x[RRState.OMEGA] = 0.0 if locked else vx * (1 - slip) / 0.31
    x[RRState.OMEGA_B] = vx * (1 - slip) / 0.31
    vr = vx * slip
    x[RRState.Z] = float(lumped_steady_z(vr, vx - vr, p.sigma0, p.kappa, p.stribeck(vr)))
    n = x.size
    jac = np.zeros((n, n))
    for j in range(n):
        h = 1e-9 if j == RRState.Z else 1e-7 * max(1.0, abs(x[j]))
        e = np.zeros(n)
        e[j] = h
        jac[:, j] = (plant.rhs(0, x + e, 0.0, tp, locked=[locked])
                     - plant.rhs(0, x - e, 0.0, tp, locked=[locked])) / (2 * h)
    lam = np.max(np.abs(np.linalg.eigvals(jac)))
    rho = plant.rate(x, tp, locked=[locked])
    assert lam <= rho * 1.02 <= 2.0 * lam
