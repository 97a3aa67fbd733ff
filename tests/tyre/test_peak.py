"""The one peak finder: grid + bounded Brent, scalar and column modes."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from flatbrake.tyre.burckhardt import BURCKHARDT_SURFACES, burckhardt_mu, burckhardt_peak
from flatbrake.tyre.lugre import LUGRE_SET_B, lumped_steady_force_per_load
from flatbrake.tyre.peak import PEAK_SLIP_GRID, PEAK_XATOL, steady_peak


def _set_b(k, v):
    p = LUGRE_SET_B
    return lumped_steady_force_per_load(k, v, p.sigma0, p.sigma2, p.kappa, p.mu_c, p.mu_s, p.v_s, p.alpha)


def test_smooth_peak_found_to_round_off() -> None:
    pk = steady_peak(lambda s: s / 0.2 * np.exp(1 - s / 0.2))
    assert (pk.slip, pk.mu) == pytest.approx((0.2, 1.0), rel=1e-7)
    assert pk.interior and pk.locked_mu == pytest.approx(5 * np.exp(-4))


def test_monotone_curve_peaks_at_the_locked_wheel() -> None:
    pk = steady_peak(lambda s: np.asarray(s))
    assert (pk.slip, pk.mu, pk.interior, pk.locked_mu) == (1.0, 1.0, False, 1.0)


@pytest.mark.parametrize("name", ["dry", "wet", "snow", "concrete"])
def test_matches_the_closed_form_burckhardt_peak(name: str) -> None:
    p = BURCKHARDT_SURFACES[name]
    pk = steady_peak(lambda s: burckhardt_mu(s, p))
    k, mu = burckhardt_peak(p)
    assert pk.mu == pytest.approx(mu, rel=1e-14)
    assert pk.slip == pytest.approx(k, abs=1e-6)


@pytest.mark.parametrize("vx", [2.0, 8.75078125, 20.0, 33.3])
def test_scalar_mode_is_scipy_bounded_brent_bit_for_bit(vx: float) -> None:
    def f(s):
        return _set_b(s, vx)
    mu = f(PEAK_SLIP_GRID)
    i = int(np.argmax(mu))
    res = minimize_scalar(lambda s: -float(f(s)), bounds=(PEAK_SLIP_GRID[i - 1], PEAK_SLIP_GRID[i + 1]),
                          method="bounded", options={"xatol": PEAK_XATOL})
    pk = steady_peak(f)
    assert pk.mu == max(-res.fun, mu[i])
    assert pk.slip == (res.x if -res.fun >= mu[i] else PEAK_SLIP_GRID[i])


def test_columns_agree_with_lone_calls() -> None:
    speeds = np.linspace(0.5, 40.0, 37)
    many = steady_peak(lambda s: _set_b(s, speeds), speeds.size)
    assert many.mu.shape == many.slip.shape == (speeds.size,)
    for j, v in enumerate(speeds):
        one = steady_peak(lambda s, v=v: _set_b(s, v))
        assert many.mu[j] == pytest.approx(one.mu, rel=1e-15)
        assert many.slip[j] == pytest.approx(one.slip, abs=1e-8)
        assert bool(many.interior[j]) == one.interior


def test_speed_independent_curve_broadcasts_over_columns() -> None:
    p = BURCKHARDT_SURFACES["dry"]
    many = steady_peak(lambda s: burckhardt_mu(s, p), 5)
    assert np.all(many.mu == many.mu[0]) and many.mu[0] == pytest.approx(burckhardt_peak(p)[1], rel=1e-14)
