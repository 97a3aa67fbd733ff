"""Lumped-LuGre fit: recovery of known parameters, empirical targets, refusal, CSV, TOML."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from flatbrake.errors import FitError, ParameterError, ScenarioError
from flatbrake.tyre.burckhardt import burckhardt_mu, burckhardt_peak, burckhardt_surface
from flatbrake.tyre.fit import (
    FitOptions,
    FitResult,
    FitTarget,
    burckhardt_target,
    csv_target,
    fit_from_target,
    fit_lumped,
    load_lugre_toml,
)
from flatbrake.tyre.lugre import LUGRE_SET_B, LuGreParams, lumped_steady_force_per_load
from flatbrake.tyre.lugre_lumped import lumped_peak

TRUE = LUGRE_SET_B.replace(mu_c=0.7, mu_s=1.3, v_s=5.0, alpha=0.7, sigma0=250.0)


def synthetic(p: LuGreParams, speeds: tuple[float, ...], n: int = 60) -> FitTarget:
    k, v = np.meshgrid(np.linspace(0.01, 1.0, n), speeds)
    k, v = k.ravel(), v.ravel()
    mu = lumped_steady_force_per_load(k, v, p.sigma0, p.sigma2, p.kappa, p.mu_c, p.mu_s, p.v_s, p.alpha)
    return FitTarget("synthetic", k, v, mu)


def test_recovers_known_parameters_from_two_speeds() -> None:
    r = fit_lumped(synthetic(TRUE, (8.0, 25.0)))
    p = r.params
    assert (p.mu_c, p.mu_s, p.v_s, p.alpha, p.sigma0) == pytest.approx(
        (TRUE.mu_c, TRUE.mu_s, TRUE.v_s, TRUE.alpha, TRUE.sigma0), rel=1e-6)
    assert p.kappa == LUGRE_SET_B.kappa and p.sigma1 == LUGRE_SET_B.sigma1
    assert p.c_x0 == pytest.approx(250.0 * 4000.0, rel=1e-6)  # rescaled with sigma0
    assert r.rms < 1e-8 and r.success
    assert r.fitted == ("mu_c", "mu_s", "v_s", "alpha", "ratio") and r.held == "kappa"


def test_recovers_kappa_when_sigma0_is_held_and_sigma2() -> None:
    true = LUGRE_SET_B.replace(mu_c=0.6, mu_s=1.1, v_s=8.0, alpha=0.9, kappa=6.0, sigma2=0.004)
    opt = FitOptions(hold="sigma0", fit_sigma2=True)
    p = fit_lumped(synthetic(true, (5.0, 15.0, 30.0)), options=opt).params
    assert p.sigma0 == LUGRE_SET_B.sigma0
    assert (p.kappa, p.sigma2, p.mu_c, p.v_s) == pytest.approx((6.0, 0.004, 0.6, 8.0), rel=1e-5)


def test_held_ratio_is_kept() -> None:
    r = fit_lumped(synthetic(TRUE, (10.0, 20.0)), options=FitOptions(fit_ratio=False))
    assert r.params.sigma0 == LUGRE_SET_B.sigma0 and r.params.kappa == LUGRE_SET_B.kappa
    assert r.held == "both" and "ratio" not in r.fitted


def test_burckhardt_dry_single_speed_fits_closely() -> None:
    r = fit_from_target("burckhardt", surface="dry", speeds=(20.0,))
    assert r.rms < 0.015
    k_t, mu_t = burckhardt_peak(burckhardt_surface("dry"))
    (pk,) = r.peaks
    assert (pk.target_slip, pk.target_mu) == pytest.approx((k_t, mu_t))
    assert pk.fitted_mu == pytest.approx(mu_t, rel=0.02)
    assert pk.fitted_slip == pytest.approx(k_t, abs=0.04)


def test_burckhardt_over_speed_range_is_a_compromise() -> None:
    r = fit_from_target("burckhardt", surface="dry", speeds=(10.0, 20.0, 30.0))
    assert 0.03 < r.rms < 0.12  # speed-independent target, speed-dependent model
    peaks = [pk.fitted_mu for pk in r.peaks]
    assert peaks[0] > peaks[1] > peaks[2]  # LuGre friction falls with speed
    assert peaks[1] == pytest.approx(1.17, rel=0.1)


def test_magic_formula_sample_fit() -> None:
    r = fit_from_target("magic-formula", speeds=(15.0,))
    assert r.rms < 0.02
    assert r.peaks[0].target_mu == pytest.approx(1.10, rel=1e-6)
    assert r.peaks[0].fitted_mu == pytest.approx(1.10, rel=0.03)


def test_noise_target_is_refused_with_residual_and_threshold() -> None:
    rng = np.random.default_rng(1)
    t = synthetic(TRUE, (10.0, 20.0))
    noisy = FitTarget("noise", t.slip, t.vx, rng.normal(0.3, 0.5, t.mu.size))
    fragment = r"noise: RMS residual 0\.\d+ .*exceeds the threshold max_rms = 0\.12"
    with pytest.raises(FitError, match=fragment) as exc:
        fit_lumped(noisy)
    result = exc.value.result  # type: ignore[attr-defined]
    assert isinstance(result, FitResult) and not result.success and result.rms > 0.12


def test_negative_forces_are_refused() -> None:
    t = synthetic(TRUE, (10.0,))
    with pytest.raises(FitError, match="no positive friction"):
        fit_lumped(FitTarget("neg", t.slip, t.vx, -t.mu))


def test_non_convergence_is_refused() -> None:
    with pytest.raises(FitError, match="did not converge"):
        fit_from_target("burckhardt", surface="dry", options=FitOptions(max_nfev=10))


def test_bad_arguments() -> None:
    with pytest.raises(ParameterError, match="nosuch"):
        fit_from_target("nosuch")
    with pytest.raises(ParameterError, match="surface"):
        fit_from_target("burckhardt")
    with pytest.raises(ParameterError, match="speeds"):
        burckhardt_target("dry", speeds=(0.0,))
    with pytest.raises(ParameterError, match="slip_min"):
        FitOptions(slip_min=0.5, slip_max=0.4)
    with pytest.raises(ParameterError, match="stiffness"):
        fit_lumped(synthetic(TRUE, (10.0,)), base=LUGRE_SET_B.replace(stiffness="constant"))


def test_lumped_peak_of_set_b_matches_the_reference_set() -> None:
    # docs/tyre-lugre.md "Reference parameter sets": 1.12 at 0.26 (10 m/s), 1.05 at 0.22
    # (20 m/s), 1.00 at 0.21 (30 m/s)
    for v, (k, mu) in {10.0: (0.26, 1.12), 20.0: (0.22, 1.05), 30.0: (0.21, 1.00)}.items():
        peak = lumped_peak(LUGRE_SET_B, v, 1.0)
        kp, mup = peak.slip, peak.mu
        assert kp == pytest.approx(k, abs=0.006) and mup == pytest.approx(mu, abs=0.006)
        h = 1e-5  # a stationary point
        f = LUGRE_SET_B.steady_force(np.array([kp - h, kp + h]), v, 1.0)
        assert abs(f[1] - f[0]) / (2 * h) < 1e-4


# -- CSV -------------------------------------------------------------------------------
def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_csv_of_tyre_curve_output(tmp_path: Path) -> None:
    k = np.linspace(0.0, 1.0, 41)
    fb = 4000.0 * burckhardt_mu(k, burckhardt_surface("wet"))
    lines = ["practical_slip,theoretical_slip,brake_force_n"]
    lines += [f"{a!r},{(a / (1 - a) if a < 1 else float('inf'))!r},{b!r}"
              for a, b in zip(k.tolist(), fb.tolist(), strict=True)]
    path = write(tmp_path / "wet.csv", "\n".join(lines) + "\n")
    t = csv_target(path, speeds=(20.0,), fn=4000.0)
    np.testing.assert_allclose(t.mu, fb / 4000.0)
    r = fit_from_target("csv", csv=path, fn=4000.0, speeds=(20.0,))
    assert r.rms < 0.02 and r.peaks[0].target_mu == pytest.approx(np.max(fb) / 4000.0)


def test_csv_with_mu_and_speed_columns(tmp_path: Path) -> None:
    t = synthetic(TRUE, (8.0, 25.0), n=20)
    points = zip(t.slip.tolist(), t.vx.tolist(), t.mu.tolist(), strict=True)
    rows = ["Slip,MU,vx", ""] + [f"{a!r},{b!r},{c!r}" for a, c, b in points]
    path = write(tmp_path / "d.csv", "\n".join(rows) + "\n")
    tt = csv_target(path, speeds=(99.0,))
    assert tt.speeds == (8.0, 25.0)  # the file's speeds, not the argument
    assert fit_lumped(tt).params.sigma0 == pytest.approx(250.0, rel=1e-5)


@pytest.mark.parametrize(
    ("text", "fn", "fragment"),
    [
        ("a,b\n1,2\n", None, r"line 1: need a header with a slip column"),
        ("0.1,0.5\n0.2,0.6\n", None, r"need a header"),
        ("slip,force_n\n0.1,100\n", None, r"normal load fn is needed"),
        ("slip,mu\n0.1,0.5\n\n0.2,x\n", None, r"line 4: expected numbers in columns slip, mu"),
        ("slip,mu\n0.1,0.5\n1.5,0.6\n", None, r"line 3: slip = 1.5 is outside \[0, 1\]"),
        ("slip,mu,vx\n0.1,0.5,-2\n", None, r"line 2: speed = -2.0 m/s must be > 0"),
        ("slip,mu\n0.1,nan\n", None, r"line 2: non-finite"),
        ("slip,mu\n0.1,0.5\n0.2,0.6\n", None, r"2 data points; at least 6"),
        ("", None, r"empty"),
    ],
)
def test_csv_errors(tmp_path: Path, text: str, fn: float | None, fragment: str) -> None:
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(FitError, match=fragment):
        csv_target(path, fn=fn)


def test_csv_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FitError, match=r"nosuch\.csv"):
        csv_target(tmp_path / "nosuch.csv")


# -- TOML ------------------------------------------------------------------------------
def test_toml_round_trip(tmp_path: Path) -> None:
    r = fit_from_target("burckhardt", surface="snow", speeds=(20.0,))
    text = r.to_toml()
    assert text.startswith("#") and "RMS" in text and "Burckhardt snow" in text
    data = tomllib.loads(text)
    assert set(data) == {"tyre"}
    assert LuGreParams.from_dict(data["tyre"]) == r.params
    path = tmp_path / "snow.toml"
    r.write_toml(path)
    assert load_lugre_toml(path) == r.params
    assert any("20.00:" in line for line in r.summary_lines())


def test_load_lugre_toml_variants_and_errors(tmp_path: Path) -> None:
    a = write(tmp_path / "a.toml", "[lugre]\nmu_c = 0.5\n")
    assert load_lugre_toml(a) == LUGRE_SET_B.replace(mu_c=0.5)
    assert load_lugre_toml(write(tmp_path / "b.toml", "mu_s = 1.2\n")) == LUGRE_SET_B.replace(mu_s=1.2)
    with pytest.raises(ScenarioError, match=r"c\.toml: not valid TOML"):
        load_lugre_toml(write(tmp_path / "c.toml", "[tyre\n"))
    with pytest.raises(ParameterError, match="nosuch"):
        load_lugre_toml(write(tmp_path / "d.toml", "[tyre]\nnosuch = 1\n"))
    with pytest.raises(ParameterError, match="mu_c"):
        load_lugre_toml(write(tmp_path / "e.toml", "[tyre]\nmu_c = -1.0\n"))
    with pytest.raises(ScenarioError, match="cannot read"):
        load_lugre_toml(tmp_path / "nosuch.toml")
