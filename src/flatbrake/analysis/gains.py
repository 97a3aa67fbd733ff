r"""Inner-loop gain limits with actuator dynamics (thesis §6.4): margins and admissible gains.

Local loop at an operating point (frozen speed, :mod:`flatbrake.analysis.linearise`):

.. math:: L(s) = K\,C_0(s)\,P(s)\,A(s)\,e^{-sT_d}

* :math:`P(s)`: brake torque to *minus* wheel speed (the loop feeds back
  :math:`+K(\Omega - \Omega_{ref})`, and more torque slows the wheel), either the full
  frozen-speed model :math:`P = (s + p)/(J(s^2 - \operatorname{tr}A_f\,s + \det A_f))`,
  :math:`p = -f_z`, or the *reduced-order* model with the tyre at its steady state
  (:math:`f_z \to -\infty`), :math:`P_r = 1/(Js + r_e^2\,\partial F_{ss}/\partial v_r)`;
* :math:`A(s)`: actuator (:class:`~flatbrake.vehicle.params.ActuatorParams`): ideal 1,
  lag :math:`1/(\tau s + 1)`, hydraulic :math:`\omega_n^2/(s^2 + 2\zeta\omega_n s + \omega_n^2)`,
  and the pure delay :math:`T_d` (exact in frequency responses, Padé for poles);
* :math:`C_0(s)`: 1 (P) or :math:`1 + 1/(T_i s)` (PI with integral time :math:`T_i`).

The closed loop :math:`1 + L = 0` loses stability where a root crosses the imaginary axis,
i.e. at gains :math:`K = -1/L_0(j\omega)` for real negative :math:`L_0(j\omega)` (``L0`` the
loop without ``K``): at :math:`\omega = 0` this is the lower limit
:math:`K_{min} = -r_e^2\,\partial F_{ss}/\partial v_r` beyond the peak, at the phase
crossover the upper limit :math:`K_{max}` set by the actuator's lag and delay.
:func:`gain_interval` finds all these crossings on the exact frequency response and
tests which interval between them is stable (closed-loop poles with a Padé delay).
Margins at a given gain come from :func:`control.stability_margins` on the exact
frequency response (an FRD). See ``docs/analysis.md``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from flatbrake.analysis.linearise import PlantSpec, linearise
from flatbrake.analysis.stability import peak_slip, worst_k_min
from flatbrake.errors import DomainError, ParameterError
from flatbrake.vehicle.params import ActuatorParams

__all__ = [
    "PLANT_ORDERS",
    "AnalysisRow",
    "GainInterval",
    "InnerLoop",
    "Margins",
    "actuator_tf",
    "analysis_table",
    "format_table",
    "gain_for_phase_margin",
    "gain_interval",
    "inner_loop",
    "inner_loop_plant",
    "margins",
    "phase_margin",
    "table_csv",
]

#: Plant models of the local loop: the frozen-speed (Omega, z) model, or the reduced one.
PLANT_ORDERS: tuple[str, ...] = ("full", "reduced")

_N_GRID = 3000


def actuator_tf(actuator: ActuatorParams) -> Any:
    """Rational part of the actuator as a :class:`control.TransferFunction` (the delay is separate).

    ``servo-valve``: its hydraulic second order. The flow limit bounds the torque rate of
    large steps only; around an operating point below that bound the small-signal loop is
    the linear one (``docs/actuator-bandwidth.md`` measures the large-signal side).
    """
    import control

    if actuator.kind == "ideal":
        return control.tf([1.0], [1.0])
    if actuator.kind == "lag":
        return control.tf([1.0], [actuator.tau, 1.0])
    wn, zeta = actuator.omega_n, actuator.zeta
    return control.tf([wn * wn], [1.0, 2.0 * zeta * wn, wn * wn])


def inner_loop_plant(plant: PlantSpec, vx: float, slip: float, order: str = "full") -> Any:
    """Local plant ``P(s)`` from brake torque to minus wheel speed (rad/s per N m), frozen speed.

    Parameters
    ----------
    plant : PlantSpec
    vx, slip : float
        Operating point (m/s, -), ``0 < slip < 1``.
    order : {"full", "reduced"}
        ``full``: the 2-state (Omega, z) model; ``reduced``: ``1/(J s + re^2 dF_ss/dvr)``.
    """
    import control

    if order not in PLANT_ORDERS:
        raise ParameterError(f"plant order = {order!r} is not one of: {', '.join(PLANT_ORDERS)}")
    lm = linearise(plant, vx, slip)
    jw = plant.car.inertia
    if order == "reduced":
        return control.tf([1.0], [jw, plant.car.radius**2 * lm.op.force_slope])
    af = lm.frozen_speed().A
    tr = af[0, 0] + af[1, 1]
    det = af[0, 0] * af[1, 1] - af[0, 1] * af[1, 0]
    return control.tf([1.0, -af[1, 1]], [jw, -jw * tr, jw * det])


@dataclass(frozen=True)
class InnerLoop:
    """Loop transfer without the gain: rational part ``C0 P A`` and the delay ``T_d``."""

    rational: Any  #: control.TransferFunction
    delay: float  #: pure delay, s

    def response(self, omega: Any) -> np.ndarray:
        """Exact frequency response ``L0(j omega)`` including the delay."""
        w = np.asarray(omega, dtype=float)
        num = np.asarray(self.rational.num[0][0], dtype=float)
        den = np.asarray(self.rational.den[0][0], dtype=float)
        s = 1j * w
        return np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * self.delay)

    def frequency_grid(self) -> np.ndarray:
        """Frequencies (rad/s) that resolve the loop's poles, zeros and delay phase."""
        roots = np.concatenate([np.atleast_1d(self.rational.poles()), np.atleast_1d(self.rational.zeros())])
        mags = np.abs(roots[np.abs(roots) > 1e-12])
        hi = max(mags.max() if mags.size else 1.0, 1.0 / self.delay if self.delay > 0 else 1.0, 1.0)
        lo = min(mags.min() if mags.size else 1.0, 1.0)
        w = np.logspace(math.log10(lo) - 4.0, math.log10(hi) + 2.0, _N_GRID)
        if self.delay > 0.0:  # the delay's phase turns by pi every pi/T_d: resolve it linearly too
            w = np.union1d(w, np.linspace(0.0, 20.0 * math.pi / self.delay, _N_GRID)[1:])
        return w

    def phase(self, omega: Any) -> np.ndarray:
        """Continuous phase of ``L0(j omega)`` (rad) (increasing grid), low-frequency value in (-2 pi, 0]."""
        ph = np.unwrap(np.angle(self.response(omega)))
        shift = 2.0 * math.pi * math.ceil(ph[0] / (2.0 * math.pi) - 1e-12)
        return ph - shift

    def closed_loop_poles(self, gain: float, pade_order: int = 8) -> np.ndarray:
        """Poles (1/s) of ``1 + gain L0 = 0``, the delay replaced by a Padé approximant."""
        import control

        g = self.rational
        if self.delay > 0.0:
            num, den = control.pade(self.delay, pade_order)
            g = g * control.tf(num, den)
        cl = control.feedback(gain * control.ss(g), 1)
        return np.asarray(cl.poles())


def inner_loop(plant: PlantSpec, vx: float, slip: float, actuator: ActuatorParams, order: str = "full",
               ti: float | None = None) -> InnerLoop:
    """Loop ``C0 P A e^{-s T_d}`` at ``(vx, slip)`` with ``actuator``; ``ti`` (s) makes it PI."""
    import control

    if not isinstance(actuator, ActuatorParams):
        raise ParameterError(f"actuator must be ActuatorParams, got {type(actuator).__name__}")
    rational = inner_loop_plant(plant, vx, slip, order) * actuator_tf(actuator)
    if ti is not None:
        if not (math.isfinite(ti) and ti > 0.0):
            raise ParameterError(f"integral time ti = {ti!r} s is outside the allowed range (0, inf)")
        rational = rational * control.tf([ti, 1.0], [ti, 0.0])
    return InnerLoop(rational=control.minreal(rational, verbose=False) if ti is None else rational,
                     delay=float(actuator.delay))


@dataclass(frozen=True)
class GainInterval:
    """Admissible inner-loop gains: the stable set is ``(k_min, k_max)`` (N m s/rad)."""

    k_min: float  #: lower limit (0 when the open loop is stable)
    k_max: float  #: upper limit (inf when no phase crossover limits it)
    w_k_max: float  #: frequency of the closed-loop poles on the axis at k_max, rad/s (nan if inf)
    intervals: tuple[tuple[float, float], ...]  #: the stable interval(s) found (the lowest one)

    @property
    def empty(self) -> bool:
        """No gain stabilises the loop."""
        return not self.intervals


def _crossings(loop: InnerLoop) -> list[tuple[float, float]]:
    """``(K, omega)`` with ``K = -1/L0(j omega) > 0`` real: where closed-loop roots cross the axis."""
    out: list[tuple[float, float]] = []
    w = loop.frequency_grid()
    l0 = loop.response(w)
    if _finite_at_zero(loop):  # no pole at the origin: L0(0) is real
        l_zero = loop.response(np.array([0.0]))[0]
        if l_zero.real < 0.0:
            out.append((-1.0 / l_zero.real, 0.0))
    im = l0.imag
    idx = np.flatnonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0.0)
    for i in idx:
        wc = brentq(lambda x: float(loop.response(np.array([x]))[0].imag), w[i], w[i + 1], xtol=1e-14,
                    rtol=1e-13)
        re_l = float(loop.response(np.array([wc]))[0].real)
        if re_l < 0.0:
            out.append((-1.0 / re_l, wc))
    return sorted(set(out))


def _finite_at_zero(loop: InnerLoop) -> bool:
    den = np.asarray(loop.rational.den[0][0], dtype=float)
    return abs(den[-1]) > 1e-14 * np.max(np.abs(den))


def gain_interval(loop: InnerLoop, pade_order: int = 8) -> GainInterval:
    """Stable gain interval of ``1 + K L0 = 0``, exact boundaries from the frequency response.

    The boundary gains are :math:`K = -1/L_0(j\\omega)` where ``L0`` is real and negative;
    between consecutive boundaries the number of unstable roots is constant, so one pole
    computation (Padé order ``pade_order`` for the delay) per interval decides it.
    ``k_min``/``k_max`` are the ends of the lowest stable interval (the scan stops there).
    """
    cross = _crossings(loop)
    ks = [k for k, _ in cross]
    edges = [0.0, *ks, math.inf]
    stable: list[tuple[float, float]] = []
    for lo, hi in itertools.pairwise(edges):
        if hi <= lo:
            continue
        if stable and stable[-1][1] < lo:
            break  # the lowest stable interval is complete
        if math.isinf(hi):
            probe = 10.0 * lo if lo > 0.0 else 1.0
        elif lo == 0.0:
            probe = 0.1 * hi
        else:
            probe = math.sqrt(lo * hi)
        if np.max(loop.closed_loop_poles(probe, pade_order).real) < 0.0:
            if stable and stable[-1][1] == lo:
                stable[-1] = (stable[-1][0], hi)
            else:
                stable.append((lo, hi))
    if not stable:
        return GainInterval(k_min=math.nan, k_max=math.nan, w_k_max=math.nan, intervals=())
    k_lo, k_hi = stable[0]
    w_hi = next((w for k, w in cross if k == k_hi), math.nan)
    return GainInterval(k_min=k_lo, k_max=k_hi, w_k_max=w_hi, intervals=tuple(stable))


@dataclass(frozen=True)
class Margins:
    """Stability margins of the loop at one gain."""

    gain: float  #: K, N m s/rad
    gm_upper: float  #: K_max / K: factor by which the gain may grow (inf: unlimited)
    gm_lower: float  #: K_min / K: factor by which it may shrink (0: any)
    phase_margin: float  #: deg, at the gain crossover (python-control)
    w_gc: float  #: gain-crossover frequency, rad/s
    stability_margin: float  #: smallest distance of L(j omega) to -1
    stable: bool  #: K inside the admissible interval

    @property
    def gm_upper_db(self) -> float:
        """Upper gain margin in dB."""
        return 20.0 * math.log10(self.gm_upper) if self.gm_upper > 0 else -math.inf


def margins(loop: InnerLoop, gain: float, interval: GainInterval | None = None) -> Margins:
    """Gain and phase margins at ``gain``.

    Phase margin, crossover and stability margin from :func:`control.stability_margins`
    (on the transfer function, or on its exact frequency response as an FRD when there is
    a delay); the gain margins from the admissible interval (:func:`gain_interval`), which
    also covers the lower limit of an unstable open loop.
    """
    import control

    if not (math.isfinite(gain) and gain > 0.0):
        raise ParameterError(f"inner-loop gain = {gain!r} N m s/rad is outside the allowed range (0, inf)")
    iv = gain_interval(loop) if interval is None else interval
    if loop.delay == 0.0:
        _, pm, sm, _, wgc, _ = control.stability_margins(gain * loop.rational)
    else:
        full = loop.frequency_grid()
        w = np.geomspace(full[full > 0.0][0], full[-1], 2000)
        _, pm, sm, _, wgc, _ = control.stability_margins(control.frd(gain * loop.response(w), w))
    stable = bool(not iv.empty and iv.k_min < gain < iv.k_max)
    return Margins(gain=float(gain), gm_upper=iv.k_max / gain if not iv.empty else math.nan,
                   gm_lower=iv.k_min / gain if not iv.empty else math.nan, phase_margin=float(pm),
                   w_gc=float(wgc), stability_margin=float(sm), stable=stable)


def phase_margin(loop: InnerLoop, gain: float) -> float:
    """Phase margin (deg) at ``gain``: :math:`180° + \\arg L(j\\omega_{gc})`, smallest over gain crossovers.

    The phase is continuous from low frequency (:meth:`InnerLoop.phase`), so a delay's
    turns are counted. ``inf`` without a gain crossover. Vectorised on the loop's grid,
    crossovers refined by root finding; agrees with :func:`control.stability_margins`.
    """
    w = loop.frequency_grid()
    w = w[w > 0.0]
    logmag = np.log(np.abs(loop.response(w))) + math.log(gain)
    while logmag[-1] > 0.0 and w[-1] < 1e12:  # a gain crossover above the grid: extend it
        w = np.concatenate([w, np.geomspace(w[-1], 100.0 * w[-1], 400)[1:]])
        logmag = np.log(np.abs(loop.response(w))) + math.log(gain)
    ph = loop.phase(w)
    idx = np.flatnonzero(np.sign(logmag[:-1]) * np.sign(logmag[1:]) < 0.0)
    if idx.size == 0:
        return math.inf
    pms = []
    for i in idx:
        wc = brentq(lambda x: math.log(abs(loop.response(np.array([x]))[0])) + math.log(gain), w[i], w[i + 1],
                    xtol=1e-14, rtol=1e-13)
        # continuous phase at wc: the grid value plus the wrapped local increment
        d = np.angle(loop.response(np.array([wc]))[0] / loop.response(np.array([w[i]]))[0])
        pms.append(180.0 + math.degrees(ph[i] + d))
    return float(min(pms))


def gain_for_phase_margin(loop: InnerLoop, pm_deg: float = 50.0, interval: GainInterval | None = None,
                          n: int = 80) -> float:
    """Largest admissible gain whose phase margin is at least ``pm_deg`` (deg).

    This is the fastest inner loop with the wanted damping (45-60 deg is the classical
    choice). Searched on ``n`` log-spaced gains across the admissible interval, refined
    by root finding; ``inf`` if the margin never falls below the target (ideal actuator).

    Raises
    ------
    DomainError
        If no admissible gain reaches ``pm_deg``.
    ParameterError
        If ``pm_deg`` is not in (0, 180).
    """
    if not (0.0 < pm_deg < 180.0):
        raise ParameterError(f"phase margin target pm_deg = {pm_deg!r} deg is outside the allowed range "
                             "(0, 180)")
    iv = gain_interval(loop) if interval is None else interval
    if iv.empty:
        raise DomainError("no inner-loop gain stabilises this loop (empty admissible interval)")
    lo = iv.k_min * (1.0 + 1e-6) if iv.k_min > 0.0 else 1e-3
    hi = iv.k_max * (1.0 - 1e-6) if math.isfinite(iv.k_max) else 1e6 * max(lo, 1.0)
    ks = np.geomspace(lo, hi, n)
    pm = np.array([phase_margin(loop, k) for k in ks])
    ok = np.flatnonzero(pm >= pm_deg)
    if ok.size == 0:
        raise DomainError(f"the largest phase margin of this loop is {np.max(pm):.1f} deg (at K = "
                          f"{ks[int(np.argmax(pm))]:.4g} N m s/rad), below the target {pm_deg:g} deg")
    i = int(ok[-1])
    if i == n - 1:
        return math.inf if not math.isfinite(iv.k_max) else float(hi)
    return float(math.exp(brentq(lambda x: phase_margin(loop, math.exp(x)) - pm_deg, math.log(ks[i]),
                                 math.log(ks[i + 1]), xtol=1e-10)))


# -- the table of `flatbrake analyse` -------------------------------------------------------------


@dataclass(frozen=True)
class AnalysisRow:
    """One line of the analysis table: a surface at one speed with one actuator."""

    surface: str
    vx: float  #: m/s
    peak_slip: float  #: -
    mu_peak: float  #: Fb/Fn at the peak, -
    k_min_beyond: float  #: largest K_min over all slips (beyond the peak), N m s/rad
    slip_k_min: float  #: slip where it occurs, -
    k_max: float  #: upper limit from the actuator at the peak, N m s/rad
    k_max_beyond: float  #: upper limit at slip_k_min, N m s/rad
    gain: float  #: gain of the margins, N m s/rad
    gm_upper_db: float  #: dB
    phase_margin: float  #: deg, at the peak
    pm_beyond: float  #: deg, at slip_k_min
    k_pm: float  #: largest gain with the target phase margin at the peak, N m s/rad (nan if none)


def analysis_table(surfaces: Sequence[str], speeds: Sequence[float], actuator: ActuatorParams,
                   gain: float, pm_target: float = 50.0, order: str = "full",
                   plant_kind: str = "lugre") -> list[AnalysisRow]:
    """Rows of ``flatbrake analyse``: peak, ``K_min`` beyond it, ``K_max``, margins at ``gain``.

    ``K_max`` and the margins are evaluated at the friction peak (where the wheel mode sits
    at the origin) and again at the slip of the largest ``K_min`` (the binding point beyond
    the peak), where ``[k_min_beyond, k_max_beyond]`` is the admissible interval.
    """
    from flatbrake.analysis.linearise import steady_force

    rows: list[AnalysisRow] = []
    for name in surfaces:
        plant = PlantSpec.for_surface(name, kind=plant_kind)
        for vx in speeds:
            k_pk = min(peak_slip(plant, vx), 1.0 - 1e-6)
            mu_pk = float(steady_force(plant, vx, k_pk)) / plant.fn
            kmin, k_at = worst_k_min(plant, vx)
            loop = inner_loop(plant, vx, k_pk, actuator, order)
            iv = gain_interval(loop)
            m = margins(loop, gain, iv)
            loop_beyond = inner_loop(plant, vx, k_at, actuator, order)
            iv_beyond = gain_interval(loop_beyond)
            m_beyond = margins(loop_beyond, gain, iv_beyond)
            try:
                k_pm = gain_for_phase_margin(loop, pm_target, iv)
            except DomainError:
                k_pm = math.nan
            rows.append(AnalysisRow(
                surface=name, vx=float(vx), peak_slip=k_pk, mu_peak=mu_pk, k_min_beyond=kmin, slip_k_min=k_at,
                k_max=iv.k_max, k_max_beyond=iv_beyond.k_max, gain=float(gain), gm_upper_db=m.gm_upper_db,
                phase_margin=m.phase_margin, pm_beyond=m_beyond.phase_margin, k_pm=k_pm))
    return rows


_COLUMNS = (
    ("surface", "surface", "{}"), ("vx", "vx m/s", "{:.1f}"), ("peak_slip", "peak slip", "{:.3f}"),
    ("mu_peak", "mu peak", "{:.3f}"), ("k_min_beyond", "K_min N m s", "{:.3g}"),
    ("slip_k_min", "@ slip", "{:.3f}"), ("k_max_beyond", "K_max@slip", "{:.4g}"),
    ("k_max", "K_max peak", "{:.4g}"), ("gain", "K N m s", "{:.4g}"),
    ("gm_upper_db", "GM dB", "{:.1f}"), ("phase_margin", "PM deg", "{:.1f}"),
    ("pm_beyond", "PM@slip deg", "{:.1f}"), ("k_pm", "K(PM target) N m s", "{:.4g}"),
)


def format_table(rows: Sequence[AnalysisRow]) -> str:
    """Plain-text table of :func:`analysis_table` rows (``inf``: no limit)."""
    header = [c[1] for c in _COLUMNS]
    body = [[fmt.format(getattr(r, key)) for key, _, fmt in _COLUMNS] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths, strict=True))]
    lines += ["  ".join(c.rjust(w) for c, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


def table_csv(rows: Sequence[AnalysisRow]) -> str:
    """The rows as CSV text, SI units in the column names."""
    names = ("surface", "vx_m_s", "peak_slip", "mu_peak", "k_min_n_m_s", "slip_k_min", "k_max_at_slip_n_m_s",
             "k_max_n_m_s", "gain_n_m_s", "gm_upper_db", "phase_margin_deg", "phase_margin_at_k_min_slip_deg",
             "k_phase_margin_target_n_m_s")
    keys = ("surface", "vx", "peak_slip", "mu_peak", "k_min_beyond", "slip_k_min", "k_max_beyond", "k_max",
            "gain", "gm_upper_db", "phase_margin", "pm_beyond", "k_pm")
    lines = [",".join(names)]
    lines += [",".join(str(getattr(r, k)) if k == "surface" else repr(float(getattr(r, k))) for k in keys)
              for r in rows]
    return "\n".join(lines) + "\n"
