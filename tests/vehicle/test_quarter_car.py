"""Rigid-wheel quarter car: golden right-hand side values and the python-control wrapper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flatbrake.constants import G
from flatbrake.errors import ParameterError
from flatbrake.tyre.burckhardt import BURCKHARDT_SURFACES
from flatbrake.tyre.lugre import LUGRE_SET_B
from flatbrake.vehicle.params import QuarterCarParams
from flatbrake.vehicle.quarter_car import QCState, QuarterCar
from flatbrake.vehicle.tyre_spec import TyreSpec

CAR = QuarterCarParams(mass=400.0, inertia=1.1, radius=0.31, rolling_resistance=0.012, aero_drag=0.35)


def test_rhs_golden_values_lugre():
    plant = QuarterCar(CAR, TyreSpec())
    tp = TyreSpec().pack_surface(LUGRE_SET_B)
    x = np.array([12.0, 25.0, 76.0, 3.0, 0.0045])
    mb = 900.0
    dx = plant.rhs(0.0, x, [mb], tp)
    # independent evaluation of thesis §2.5 / §2.6 (docs/tyre-lugre.md, docs/plants.md)
    p = LUGRE_SET_B
    fn = 400.0 * G
    vc = 0.31 * 76.0
    vr = 25.0 - vc
    g = p.mu_c + (p.mu_s - p.mu_c) * math.exp(-((vr / p.v_s) ** 0.5))
    zdot = vr - p.sigma0 * vr * 0.0045 / g - p.kappa * vc * 0.0045
    fb = fn * (p.sigma0 * 0.0045 + p.sigma1 * zdot + p.sigma2 * vr)
    fres = 0.012 * fn + 0.35 * 25.0**2
    expected = [25.0, -(fb + fres) / 400.0, (0.31 * fb - mb) / 1.1, 76.0, zdot]
    assert dx == pytest.approx(expected, rel=1e-12)
    assert plant.brake_force(x, tp)[0] == pytest.approx(fb, rel=1e-12)
    assert plant.wheel_torque(x, tp)[0] == pytest.approx(0.31 * fb, rel=1e-12)


def test_locked_wheel_has_zero_spin_acceleration():
    plant = QuarterCar(CAR, TyreSpec(kind="burckhardt"))
    tp = TyreSpec(kind="burckhardt").pack_surface(BURCKHARDT_SURFACES["dry"])
    x = plant.initial_state(20.0)
    x[QCState.OMEGA] = 0.0
    dx = plant.rhs(0.0, x, 2000.0, tp, locked=[True])
    assert dx[QCState.OMEGA] == 0.0
    mu1 = BURCKHARDT_SURFACES["dry"].c1 * (1 - math.exp(-BURCKHARDT_SURFACES["dry"].c2)) - 0.52
    fres = 0.012 * 400 * G + 0.35 * 400.0
    assert dx[QCState.VX] == pytest.approx(-(mu1 * 400 * G + fres) / 400.0, rel=1e-12)


def test_initial_state_is_free_rolling_with_no_force():
    plant = QuarterCar(QuarterCarParams(), TyreSpec())
    tp = TyreSpec().pack_surface(LUGRE_SET_B)
    x0 = plant.initial_state(30.0)
    assert x0[QCState.OMEGA] * 0.31 == pytest.approx(30.0)
    assert plant.brake_force(x0, tp)[0] == 0.0
    assert plant.state_names == ("x", "vx", "omega", "theta", "z")


def test_iosystem_wraps_the_same_rhs():
    plant = QuarterCar(CAR, TyreSpec())
    tp = TyreSpec().pack_surface(LUGRE_SET_B)
    sys = plant.to_iosystem(tp)
    x = np.array([0.0, 20.0, 60.0, 0.0, 0.002])
    assert np.allclose(sys._rhs(0.0, x, np.array([500.0])), plant.rhs(0.0, x, [500.0], tp))
    assert sys.ninputs == 1 and sys.nstates == 5


def test_bad_road_tyre_shape_is_rejected():
    plant = QuarterCar(CAR, TyreSpec())
    with pytest.raises(ParameterError, match="road_tyre"):
        plant.rhs(0.0, plant.initial_state(10.0), 0.0, np.zeros(3))


def _fd_jacobian(plant, x: np.ndarray, tp: np.ndarray, locked: bool) -> np.ndarray:
    n = x.size
    jac = np.zeros((n, n))
    for j in range(n):
        h = 1e-7 * max(1.0, abs(x[j])) if j != QCState.Z else 1e-9
        e = np.zeros(n)
        e[j] = h
        jac[:, j] = (plant.rhs(0, x + e, 0.0, tp, locked=[locked])
                     - plant.rhs(0, x - e, 0.0, tp, locked=[locked])) / (2 * h)
    return jac


@pytest.mark.parametrize(("kind", "surface", "vx", "slip", "locked"), [
    ("lugre", "ice", 100 / 3.6, 1.0, True),  # the case that broke plain RK4 at 1e-4 s
    ("lugre", "snow", 20.0, 1.0, True),
    ("lugre", "dry", 25.0, 0.02, False),  # free wheel: sigma1 couples z into the wheel (complex pair)
    ("lugre", "wet", 15.0, 0.3, False),
    ("lugre-ideal", "dry", 25.0, 0.05, False),
    ("burckhardt", "dry", 3.0, 0.05, False),
])
def test_stiffness_rate_bounds_the_fastest_eigenvalue_of_the_linearised_plant(kind, surface, vx, slip,
                                                                              locked):
    from flatbrake.tyre.burckhardt import burckhardt_surface
    from flatbrake.tyre.lugre import lumped_steady_z
    from flatbrake.tyre.surfaces import surface_params

    spec = TyreSpec(kind=kind)
    params = burckhardt_surface(surface) if kind == "burckhardt" else surface_params(surface)
    tp = spec.pack_surface(params)
    plant = QuarterCar(QuarterCarParams(), spec)
    x = plant.initial_state(vx)
    x[QCState.OMEGA] = vx * (1 - slip) / 0.31
    if spec.has_state:  # on the slow manifold: z at its steady value
        vr, vc = vx * slip, vx * (1 - slip)
        x[QCState.Z] = float(lumped_steady_z(vr, vc, params.sigma0, params.kappa, params.stribeck(vr)))
    rho = plant.rate(x, tp, locked=[locked])
    lam = np.max(np.abs(np.linalg.eigvals(_fd_jacobian(plant, x, tp, locked))))
    assert lam <= rho * 1.02
    assert rho <= math.sqrt(2) * lam * 1.02
    if surface == "ice":
        # sigma0 |vr| / g(vr) at 100 km/h: |lambda| h = 10.5 at h = 1e-4 s (RK4 is stable to 2.8)
        assert rho * 1e-4 == pytest.approx(10.5, abs=0.2)
