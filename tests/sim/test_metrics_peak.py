"""The compiled peak of the lumped LuGre characteristic against the reference computations.

The metrics' physical limit and peak slip take the peak through
:meth:`TyreSpec.steady_peak`, which for the LuGre kinds is the compiled
:func:`flatbrake.tyre.peak.lumped_steady_peak`. Here it is held against the numpy peak
finder it replaces (:func:`flatbrake.tyre.peak.steady_peak` over the full grid),
against scipy's bounded Brent and against a dense grid, on every built-in surface, both
LuGre kinds and several loads, and the metrics built on it against the same metrics on
the reference peak.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from flatbrake.sim import metrics as M
from flatbrake.tyre.lugre import LUGRE_SET_A, LUGRE_SET_B, LuGreParams
from flatbrake.tyre.peak import (
    COARSE_STEP,
    PEAK_SLIP_GRID,
    PEAK_XATOL,
    _brent_lumped,
    _grid_argmax,
    _grid_argmax_full,
    _lumped_mu,
    steady_peak,
)
from flatbrake.tyre.surfaces import stored_surfaces
from flatbrake.vehicle.params import QuarterCarParams, RoadParams, RoadSegment
from flatbrake.vehicle.tyre_spec import TyreSpec

SURFACES = {**stored_surfaces(), "set-a": LUGRE_SET_A, "set-b": LUGRE_SET_B}
KINDS = ("lugre", "lugre-ideal")
LOADS = (1500.0, 3500.0, 6000.0)
SPEEDS = np.concatenate([np.geomspace(1e-6, 70.0, 400), np.linspace(0.05, 70.0, 250)])


def _reference_peak(tyre: TyreSpec, surface: LuGreParams, fn: float, v: np.ndarray):
    """The numpy peak finder on the full grid: what :meth:`TyreSpec.steady_peak` computed before."""
    return steady_peak(lambda s: tyre.steady_mu(surface, s, v, fn), v.size)


def _args(tyre: TyreSpec, surface: LuGreParams, fn: float) -> tuple[float, ...]:
    return tyre._lumped_args(surface, fn)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", sorted(SURFACES))
def test_grid_maximum_is_numpys_argmax_of_the_full_grid(kind: str, name: str) -> None:
    tyre, surface = TyreSpec(kind=kind), SURFACES[name]
    for fn in LOADS:
        mu = tyre.steady_mu(surface, PEAK_SLIP_GRID[:, None], SPEEDS[None, :], fn)
        assert np.array_equal(tyre.grid_argmax(surface, fn, SPEEDS), np.argmax(mu, axis=0))


def test_coarse_search_equals_the_full_search_on_random_lugre_sets() -> None:
    rng = np.random.default_rng(12)
    v = np.geomspace(1e-4, 70.0, 120)
    for _ in range(60):
        mu_c = rng.uniform(0.05, 1.5)
        args = (rng.uniform(20.0, 1000.0), rng.uniform(0.0, 0.01), rng.uniform(0.5, 40.0), mu_c,
                mu_c * rng.uniform(0.8, 3.0), rng.uniform(0.5, 30.0), rng.uniform(0.3, 2.5))
        for speed in v:
            full = _grid_argmax_full(PEAK_SLIP_GRID, speed, *args)
            fast = _grid_argmax(PEAK_SLIP_GRID, speed, *args, COARSE_STEP)
            assert fast[:2] == full, (args, speed)


def test_coarse_search_falls_back_to_every_point_for_two_interior_maxima() -> None:
    # a flat Stribeck law (mu_s = mu_c): the characteristic rises to the locked wheel, no interior peak
    grid = PEAK_SLIP_GRID
    args = (180.0, 0.0, 4.0, 0.8, 0.8, 8.0, 0.8)
    assert _grid_argmax(grid, 20.0, *args, COARSE_STEP)[:2] == _grid_argmax_full(grid, 20.0, *args)
    # a grid whose length is not a multiple of the step is searched point by point
    odd = np.linspace(0.0, 1.0, 1000)
    i, best, locked = _grid_argmax(odd, 20.0, *SURFACE_ARGS, COARSE_STEP)
    values = np.array([_lumped_mu(k, 20.0, *SURFACE_ARGS) for k in odd])
    assert i == int(np.argmax(values)) and best == values[i] and locked == values[-1]


SURFACE_ARGS = (LUGRE_SET_B.sigma0, LUGRE_SET_B.sigma2, LUGRE_SET_B.kappa, LUGRE_SET_B.mu_c, LUGRE_SET_B.mu_s,
                LUGRE_SET_B.v_s, LUGRE_SET_B.alpha)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("name", sorted(SURFACES))
def test_compiled_peak_equals_the_numpy_peak_to_round_off(kind: str, name: str) -> None:
    tyre, surface = TyreSpec(kind=kind), SURFACES[name]
    for fn in LOADS:
        new, ref = tyre.steady_peak(surface, fn, SPEEDS), _reference_peak(tyre, surface, fn, SPEEDS)
        # exp and pow of the C library and of numpy differ in the last bit for a few per cent of
        # arguments: the peak value to round-off; its slip as well as a flat maximum defines it
        # (where mu is within round-off of the peak: the two slips give the same mu)
        np.testing.assert_allclose(new.mu, ref.mu, rtol=4e-15, atol=0.0)
        np.testing.assert_allclose(new.locked_mu, ref.locked_mu, rtol=4e-15, atol=1e-300)
        np.testing.assert_allclose(new.slip, ref.slip, rtol=0.0, atol=2e-6)
        np.testing.assert_allclose(tyre.steady_mu(surface, new.slip, SPEEDS, fn),
                                   tyre.steady_mu(surface, ref.slip, SPEEDS, fn), rtol=4e-15, atol=0.0)
        assert np.array_equal(new.interior, ref.interior)


@pytest.mark.parametrize("name", ["dry", "wet", "snow", "ice"])
def test_compiled_brent_is_scipys_bounded_brent_bit_for_bit(name: str) -> None:
    tyre, surface = TyreSpec(kind="lugre"), SURFACES[name]
    args = _args(tyre, surface, 3500.0)
    for v in (0.3, 2.0, 8.75078125, 20.0, 44.4):
        i = tyre.grid_argmax(surface, 3500.0, v)[0]
        lo, hi = PEAK_SLIP_GRID[max(i - 1, 0)], PEAK_SLIP_GRID[min(i + 1, PEAK_SLIP_GRID.size - 1)]
        res = minimize_scalar(lambda s, v=v: -_lumped_mu(s, v, *args), bounds=(lo, hi), method="bounded",
                              options={"xatol": PEAK_XATOL})
        x, f = _brent_lumped(lo, hi, PEAK_XATOL, v, *args)
        assert (x, f) == (res.x, res.fun)


@pytest.mark.parametrize("name", sorted(SURFACES))
def test_compiled_peak_is_the_maximum_of_a_dense_grid(name: str) -> None:
    tyre, surface = TyreSpec(kind="lugre"), SURFACES[name]
    dense = np.linspace(0.0, 1.0, 400_001)[:, None]
    v = np.array([0.5, 5.0, 15.0, 30.0, 45.0])
    pk = tyre.steady_peak(surface, 3500.0, v)
    top = np.max(tyre.steady_mu(surface, dense, v[None, :], 3500.0), axis=0)
    # never below the dense grid's maximum (beyond round-off), and attained at the returned slip
    assert np.all(pk.mu >= top * (1.0 - 1e-14))
    np.testing.assert_allclose(tyre.steady_mu(surface, pk.slip, v, 3500.0), pk.mu, rtol=1e-14)


def test_physical_limit_and_peak_slip_agree_with_the_reference_peak(monkeypatch: pytest.MonkeyPatch) -> None:
    """The metrics built on the peak: the same values as on the numpy peak finder, to round-off."""
    car = QuarterCarParams()
    surfaces = {n: SURFACES[n] for n in ("dry", "ice", "snow", "wet")}
    roads = [RoadParams(segments=(RoadSegment(start=0.0, surface=a), RoadSegment(start=s, surface=b)))
             for a, b, s in (("dry", "ice", 30.0), ("ice", "dry", 10.0), ("wet", "snow", 50.0))]
    roads.append(RoadParams(segments=(RoadSegment(start=0.0, surface="snow"),)))
    speeds = (12.0, 27.7, 44.4)
    fast = [M.ideal_stopping_distance(v, car, r, surfaces) for r in roads for v in speeds]
    kp = M.peak_mu(surfaces["dry"], np.linspace(1e-3, 44.0, 200), car.normal_load)
    monkeypatch.setattr(TyreSpec, "steady_peak", lambda self, s, fn, vx, compiled=True: _reference_peak(
        self, s, fn, np.atleast_1d(np.asarray(vx, dtype=float))))
    monkeypatch.setattr(TyreSpec, "grid_argmax", lambda self, s, fn, vx, compiled=True: np.argmax(
        self.steady_mu(s, PEAK_SLIP_GRID[:, None], np.atleast_1d(vx)[None, :], fn), axis=0))
    slow = [M.ideal_stopping_distance(v, car, r, surfaces) for r in roads for v in speeds]
    kp_ref = M.peak_mu(surfaces["dry"], np.linspace(1e-3, 44.0, 200), car.normal_load)
    np.testing.assert_allclose(fast, slow, rtol=1e-13, atol=0.0)
    np.testing.assert_allclose(kp[0], kp_ref[0], rtol=4e-15)
    np.testing.assert_allclose(kp[1], kp_ref[1], rtol=0.0, atol=2e-6)


def test_numpy_peaks_gives_the_numpy_peak_finder_bit_for_bit() -> None:
    tyre, surface = TyreSpec(kind="lugre"), SURFACES["ice"]
    v = np.linspace(0.5, 44.0, 37)
    with M.numpy_peaks():
        mu, slip = M.peak_mu(surface, v, 3500.0)
    ref = _reference_peak(tyre, surface, 3500.0, v)
    assert np.array_equal(mu, ref.mu) and np.array_equal(slip, ref.slip)
    assert not M._NUMPY_PEAKS.get()  # only inside the block


def test_mu_jump_position_of_a_case_keeps_its_last_bit(monkeypatch: pytest.MonkeyPatch) -> None:
    """The jump is a fraction of d_ideal on the first surface: computed with the numpy peak finder."""
    from flatbrake.experiments.studies import montecarlo as mc
    from flatbrake.io.study import builtin_study_path, load_study

    spec = load_study(builtin_study_path("robustness"))

    def cases() -> list:  # 45 and 165: cases whose jump the compiled peak moves by 2.5e-16
        return [j for i in (45, 165, 0) for j in mc.montecarlo_jobs(spec, 1, controllers=["flatness"],
                                                                     start=i)]

    jobs = cases()
    assert all(len(j[1]["road"]["segments"]) == 2 for j in jobs[:2])
    monkeypatch.setattr(TyreSpec, "steady_peak", lambda self, s, fn, vx, compiled=True: _reference_peak(
        self, s, fn, np.atleast_1d(np.asarray(vx, dtype=float))))
    monkeypatch.setattr(TyreSpec, "grid_argmax", lambda self, s, fn, vx, compiled=True: np.argmax(
        self.steady_mu(s, PEAK_SLIP_GRID[:, None], np.atleast_1d(vx)[None, :], fn), axis=0))
    ref = cases()
    assert [j[1]["road"]["segments"] for j in jobs] == [j[1]["road"]["segments"] for j in ref]
    assert [j[0] for j in jobs] == [j[0] for j in ref]  # run ids hash the whole scenario
