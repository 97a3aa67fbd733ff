"""Gain limits with actuator dynamics: margins and K_max against hand calculations and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import control
from flatbrake.analysis.gains import (
    InnerLoop,
    actuator_tf,
    analysis_table,
    format_table,
    gain_for_phase_margin,
    gain_interval,
    inner_loop,
    inner_loop_plant,
    margins,
    phase_margin,
    table_csv,
)
from flatbrake.analysis.linearise import PlantSpec, linearise
from flatbrake.analysis.stability import k_min_p, peak_slip
from flatbrake.errors import DomainError, ParameterError
from flatbrake.vehicle.params import ActuatorParams

J = 1.1


def _first_order(c: float, tau: float | None = None, delay: float = 0.0) -> InnerLoop:
    """Hand-built loop 1/(J s + c) [1/(tau s + 1)] e^{-s T}."""
    g = control.tf([1.0], [J, c])
    if tau is not None:
        g = g * control.tf([1.0], [tau, 1.0])
    return InnerLoop(rational=g, delay=delay)


# -- closed forms (kept next to their tests) -------------------------------------------------


def _pm_first_order_lag(k: float, c: float, tau: float) -> tuple[float, float]:
    """|K/((J jw + c)(tau jw + 1))| = 1: a quadratic in w^2; PM = 180 - atan(J w/c) - atan(tau w)."""
    a2, a1, a0 = J**2 * tau**2, J**2 + c**2 * tau**2, c**2 - k**2
    u = (-a1 + math.sqrt(a1**2 - 4 * a2 * a0)) / (2 * a2)
    w = math.sqrt(u)
    return 180.0 - math.degrees(math.atan2(J * w, c) + math.atan(tau * w)), w


def _k_max_first_order_delay(c: float, delay: float) -> tuple[float, float]:
    """Phase of e^{-sT}/(J s + c) reaches -180 deg: atan2(J w, c) + w T = pi; K_max = |J j w + c|."""
    if c > 0:
        w = brentq(lambda x: math.atan2(J * x, c) + x * delay - math.pi, 1e-9, math.pi / delay)
    else:  # unstable pole: the phase starts at -180 deg, rises, and comes back
        w = brentq(lambda x: math.atan2(J * x, -c) - x * delay, 1e-6, math.pi / (2 * delay))
    return math.hypot(c, J * w), w


def test_first_order_lag_margins_match_hand_calculation() -> None:
    c, tau = 8.0, 0.02
    loop = _first_order(c, tau)
    for k in (20.0, 80.0, 300.0):
        m = margins(loop, k)
        pm, w = _pm_first_order_lag(k, c, tau)
        assert m.phase_margin == pytest.approx(pm, abs=1e-6)
        assert m.w_gc == pytest.approx(w, rel=1e-8)
        assert phase_margin(loop, k) == pytest.approx(pm, abs=1e-6)
        assert math.isinf(m.gm_upper) and m.gm_lower == 0.0 and m.stable
        gm, pm_pc, *_ = control.margin(k * loop.rational)
        assert math.isinf(gm) and pm_pc == pytest.approx(pm, abs=1e-6)
    iv = gain_interval(loop)
    assert iv.k_min == 0.0 and math.isinf(iv.k_max)


@pytest.mark.parametrize("c", [8.0, 0.5, -6.0])
def test_k_max_of_a_first_order_plant_with_delay_is_the_closed_form(c: float) -> None:
    delay = 0.008
    iv = gain_interval(_first_order(c, delay=delay))
    k_max, w = _k_max_first_order_delay(c, delay)
    assert iv.k_max == pytest.approx(k_max, rel=1e-9)
    assert iv.w_k_max == pytest.approx(w, rel=1e-9)
    assert iv.k_min == pytest.approx(max(0.0, -c), rel=1e-12)


def test_unstable_plant_with_too_much_delay_cannot_be_stabilised() -> None:
    """1/(J s - a) e^{-sT} is P-stabilisable iff a T / J < 1."""
    a = 100.0
    assert gain_interval(_first_order(-a, delay=1.2 * J / a)).empty
    assert not gain_interval(_first_order(-a, delay=0.8 * J / a)).empty


def test_integrator_with_hydraulic_actuator_closed_form() -> None:
    """At the peak the reduced plant is 1/(J s); with w_n^2/(s^2 + 2 zeta w_n s + w_n^2) the
    phase reaches -180 deg at w_n, so K_max = 2 zeta J w_n."""
    act = ActuatorParams(kind="hydraulic", omega_n=120.0, zeta=0.6)
    loop = InnerLoop(rational=control.tf([1.0], [J, 0.0]) * actuator_tf(act), delay=0.0)
    iv = gain_interval(loop)
    assert iv.k_max == pytest.approx(2 * 0.6 * J * 120.0, rel=1e-9)
    assert iv.w_k_max == pytest.approx(120.0, rel=1e-9)
    gm = control.stability_margins(10.0 * loop.rational)[0]
    assert margins(loop, 10.0).gm_upper == pytest.approx(gm, rel=1e-9)


def test_pade_poles_agree_with_the_exact_boundary() -> None:
    plant = PlantSpec.for_surface("dry")
    loop = inner_loop(plant, 20.0, 0.3, ActuatorParams(kind="lag", tau=0.02, delay=0.006))
    iv = gain_interval(loop)
    assert 0.0 < iv.k_min < iv.k_max < math.inf
    k_pade = brentq(lambda k: float(np.max(loop.closed_loop_poles(k).real)), 1.1 * iv.k_min, 3.0 * iv.k_max,
                    xtol=1e-10)
    assert k_pade == pytest.approx(iv.k_max, rel=1e-6)
    assert iv.k_min == pytest.approx(float(k_min_p(plant, 20.0, 0.3)), rel=1e-9)


def test_closed_loop_poles_are_the_roots_of_the_characteristic_polynomial() -> None:
    plant = PlantSpec.for_surface("wet")
    act = ActuatorParams(kind="hydraulic", omega_n=90.0, zeta=0.7)
    loop = inner_loop(plant, 15.0, 0.4, act)
    af = linearise(plant, 15.0, 0.4).frozen_speed().A
    jw = plant.car.inertia
    tr, det, p = np.trace(af), np.linalg.det(af), -af[1, 1]
    k = 35.0
    char = np.polyadd(np.polymul([jw, -jw * tr, jw * det], [1.0, 2 * 0.7 * 90.0, 90.0**2]),
                      k * 90.0**2 * np.array([1.0, p]))
    poles = np.sort_complex(loop.closed_loop_poles(k))
    assert poles == pytest.approx(np.sort_complex(np.roots(char)), rel=1e-8)


def test_plant_transfer_functions() -> None:
    plant = PlantSpec.for_surface("dry")
    lm = linearise(plant, 20.0, 0.25).frozen_speed()
    ref = control.ss2tf(control.ss(lm.A, -lm.B, [[1.0, 0.0]], [[0.0]]))  # Mb -> -Omega
    p_full = inner_loop_plant(plant, 20.0, 0.25, "full")
    w = np.array([0.3, 3.0, 30.0, 300.0])
    assert p_full(1j * w) == pytest.approx(ref(1j * w), rel=1e-9)
    p_red = inner_loop_plant(plant, 20.0, 0.25, "reduced")
    pole = -plant.car.radius**2 * lm.op.force_slope / plant.car.inertia
    assert p_red.poles()[0].real == pytest.approx(pole)
    # the reduced model is the low-frequency limit of the full one (tyre much faster than the wheel)
    assert abs(p_full(0.1j)) == pytest.approx(abs(p_red(0.1j)), rel=2e-2)
    lag = actuator_tf(ActuatorParams(kind="lag", tau=0.025))
    assert lag.poles() == pytest.approx([-40.0])
    assert actuator_tf(ActuatorParams(kind="ideal"))(1j) == pytest.approx(1.0)
    hyd = actuator_tf(ActuatorParams(kind="hydraulic", omega_n=100.0, zeta=0.5))
    assert np.sort(np.abs(hyd.poles())) == pytest.approx([100.0, 100.0])
    assert hyd(0.0) == pytest.approx(1.0)


def test_phase_margin_with_delay_matches_python_control() -> None:
    plant = PlantSpec.for_surface("snow")
    loop = inner_loop(plant, 10.0, 0.3, ActuatorParams(kind="hydraulic", delay=0.005))
    w = np.geomspace(1e-2, 1e4, 3000)
    for k in (5.0, 30.0, 60.0):
        pm_pc = control.stability_margins(control.frd(k * loop.response(w), w))[1]
        assert phase_margin(loop, k) == pytest.approx(pm_pc, abs=1e-4)
        assert margins(loop, k).phase_margin == pytest.approx(pm_pc, abs=1e-4)


def test_gain_for_phase_margin_hits_the_target() -> None:
    plant = PlantSpec.for_surface("dry")
    k_pk = peak_slip(plant, 20.0)
    loop = inner_loop(plant, 20.0, k_pk, ActuatorParams(kind="hydraulic", delay=0.005))
    k50 = gain_for_phase_margin(loop, 50.0)
    assert phase_margin(loop, k50) == pytest.approx(50.0, abs=1e-6)
    assert phase_margin(loop, 1.05 * k50) < 50.0 < phase_margin(loop, 0.95 * k50)
    # first-order lag with hand-computed margin: the gain at PM = 60 deg
    c, tau = 8.0, 0.02
    k60 = gain_for_phase_margin(_first_order(c, tau), 60.0)
    assert _pm_first_order_lag(k60, c, tau)[0] == pytest.approx(60.0, abs=1e-6)
    assert math.isinf(gain_for_phase_margin(_first_order(c), 60.0))  # ideal: PM never below 90 deg
    with pytest.raises(DomainError, match="largest phase margin"):
        gain_for_phase_margin(inner_loop(plant, 20.0, 0.3, ActuatorParams(kind="lag", tau=0.05)), 60.0)


def test_analysis_table_rows_and_formats() -> None:
    act = ActuatorParams(kind="lag", tau=0.01, delay=0.004)
    rows = analysis_table(["dry"], [20.0], act, gain=25.0)
    (r,) = rows
    plant = PlantSpec.for_surface("dry")
    assert r.peak_slip == pytest.approx(peak_slip(plant, 20.0))
    assert r.k_max == pytest.approx(gain_interval(inner_loop(plant, 20.0, r.peak_slip, act)).k_max)
    assert r.k_min_beyond == pytest.approx(float(k_min_p(plant, 20.0, r.slip_k_min)), rel=1e-9)
    assert r.gm_upper_db == pytest.approx(20 * math.log10(r.k_max / 25.0))
    text = format_table(rows)
    assert r.k_max_beyond == pytest.approx(gain_interval(inner_loop(plant, 20.0, r.slip_k_min, act)).k_max)
    assert r.k_min_beyond < r.k_max_beyond
    assert "K_max peak" in text.splitlines()[0] and "dry" in text.splitlines()[1]
    csv = table_csv(rows).splitlines()
    assert csv[0].startswith("surface,vx_m_s,peak_slip") and csv[1].startswith("dry,20.0,")


def test_parameter_errors() -> None:
    plant = PlantSpec.for_surface("dry")
    with pytest.raises(ParameterError, match="plant order = 'third'"):
        inner_loop_plant(plant, 20.0, 0.1, "third")
    with pytest.raises(ParameterError, match=r"ti = 0.0 s is outside the allowed range \(0, inf\)"):
        inner_loop(plant, 20.0, 0.1, ActuatorParams(), ti=0.0)
    with pytest.raises(ParameterError, match=r"pm_deg = 200"):
        gain_for_phase_margin(_first_order(1.0), 200.0)
    with pytest.raises(ParameterError, match=r"gain = -3\.0"):
        margins(_first_order(1.0), -3.0)


def test_pi_loop_interval_matches_the_pi_closed_form() -> None:
    """PI as C0 = 1 + 1/(Ti s) with the ideal actuator: K_min equals k_min_pi at Ki = K/Ti."""
    from flatbrake.analysis.stability import k_min_pi

    plant = PlantSpec.for_surface("dry")
    ti = 0.05
    loop = inner_loop(plant, 20.0, 0.3, ActuatorParams(kind="ideal", delay=0.0), ti=ti)
    iv = gain_interval(loop)
    # fixed point K = k_min_pi(Ki = K / Ti)
    k = brentq(lambda x: x - float(k_min_pi(plant, 20.0, 0.3, x / ti)), 1e-3, 1e3, xtol=1e-12)
    assert iv.k_min == pytest.approx(k, rel=1e-7)


def test_analyse_command_prints_the_table_and_writes_files(tmp_path, capsys) -> None:  # type: ignore[no-untyped-def]
    from flatbrake.cli import main

    rc = main(["analyse", "--surface", "wet", "--speed", "15", "--actuator", "lag", "--tau", "0.01",
               "--delay", "0.004", "--gain", "25", "--out", str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.strip().startswith("wet"))
    plant = PlantSpec.for_surface("wet")
    assert f"{peak_slip(plant, 15.0):.3f}" in row.split()
    written = sorted(p.name for p in tmp_path.iterdir())
    assert written == ["analysis.csv", "eigenvalues.png", "gain_limits.png"]
    assert main(["analyse", "--surface", "mud"]) == 2


def test_analyse_accepts_every_actuator_kind_and_servo_valve_is_its_second_order(capsys) -> None:  # type: ignore[no-untyped-def]
    """Every kind the simulator has is an `--actuator` choice; the servo valve analyses as hydraulic."""
    from flatbrake.cli import main
    from flatbrake.vehicle.actuator import ACTUATOR_KINDS

    tables = {}
    for kind in ACTUATOR_KINDS:
        assert main(["analyse", "--surface", "dry", "--speed", "20", "--actuator", kind]) == 0
        out = capsys.readouterr().out
        tables[kind] = [line for line in out.splitlines() if line.strip().startswith("dry")]
    assert tables["servo-valve"] == tables["hydraulic"]
    assert tables["servo-valve"] != tables["ideal"]
