r"""Pacejka Magic Formula, pure longitudinal slip ``Fx0`` (MF 5.2 and MF 6.1).

Equations of H.B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), §4.3.2,
(4.E1)-(4.E18), which are those of the MF-Tyre/MF-Swift 6.1 equation manual; MF 5.2
(Pacejka 2002/2006, the ``PAC2002`` property files) is the same without the inflation
pressure terms. No turn slip (:math:`\zeta_1 = 1`).

.. math::

    F'_{z0} &= F_{z0} \lambda_{Fz0}, \quad
    df_z = \frac{F_z - F'_{z0}}{F'_{z0}}, \quad
    dp_i = \frac{p_i - p_{i0}}{p_{i0}} \\
    \kappa_x &= \kappa + S_{Hx}, \quad S_{Hx} = (p_{Hx1} + p_{Hx2} df_z)\lambda_{Hx} \\
    C_x &= p_{Cx1}\lambda_{Cx} \\
    \mu_x &= (p_{Dx1} + p_{Dx2} df_z)(1 + p_{px3} dp_i + p_{px4} dp_i^2)
             (1 - p_{Dx3}\gamma^2)\lambda_{\mu x}, \quad D_x = \mu_x F_z \\
    E_x &= (p_{Ex1} + p_{Ex2} df_z + p_{Ex3} df_z^2)(1 - p_{Ex4}\,\mathrm{sgn}\,\kappa_x)
           \lambda_{Ex} \quad (\le 1) \\
    K_{x\kappa} &= F_z (p_{Kx1} + p_{Kx2} df_z) e^{p_{Kx3} df_z}
                   (1 + p_{px1} dp_i + p_{px2} dp_i^2)\lambda_{Kx\kappa} \\
    B_x &= K_{x\kappa} / (C_x D_x + \varepsilon_x) \\
    S_{Vx} &= F_z (p_{Vx1} + p_{Vx2} df_z)\lambda_{Vx}\lambda'_{\mu x} \\
    F_{x0} &= D_x \sin[C_x \arctan\{B_x\kappa_x - E_x(B_x\kappa_x - \arctan B_x\kappa_x)\}] + S_{Vx}

with the degressive friction scaling :math:`\lambda'_{\mu x} = A_\mu\lambda_{\mu x} /
(1 + (A_\mu - 1)\lambda_{\mu x})`, :math:`A_\mu = 10` (4.E8) in MF 6.1 and
:math:`\lambda'_{\mu x} = \lambda_{\mu x}` in MF 5.2 (both 1 when ``LMUX = 1``).

Sign convention: MF uses the SAE/ISO longitudinal slip :math:`\kappa = -v_r/v_x`
(positive while driving) and ``Fx`` positive forward. flatbrake's practical slip is
:math:`\kappa_x = -\kappa` and the brake force is ``Fb = -Fx`` (``docs/conventions.md``),
so :func:`magic_formula_curve` returns ``Fb(kappa_x) = -Fx0(-kappa_x)``.

:func:`magic_formula` is the one implementation of the sine formula; it and
:func:`magic_formula_brake_mu` (the plant's ``magic-formula`` tyre kind, factors per unit
load) are ``register_jitable``, so the compiled plant and the plots share them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numba.extending import register_jitable
from numpy.typing import ArrayLike

from flatbrake.errors import ParameterError, TirFileError
from flatbrake.params import Params, choice, param
from flatbrake.tyre.tir import TirFile, sample_tir_path

__all__ = [
    "FX0_REQUIRED",
    "MF61_REQUIRED",
    "MagicFormulaLongitudinal",
    "MfCoefficients",
    "magic_formula",
    "magic_formula_brake_mu",
    "magic_formula_curve",
    "mf_fx0",
    "mf_fx0_coefficients",
    "mf_load_increment",
    "mf_pressure_increment",
    "sample_tir_path",
]

#: Small number in the denominator of ``Bx`` (4.E16), N.
EPS_X = 1e-6
#: Degressive friction factor ``A_mu`` of (4.E8), MF 6.1.
A_MU = 10.0

#: ``[LONGITUDINAL_COEFFICIENTS]`` keys every Fx0 needs (MF 5.2 and 6.1).
FX0_REQUIRED = ("PCX1", "PDX1", "PDX2", "PEX1", "PEX2", "PEX3", "PEX4",
                "PKX1", "PKX2", "PKX3", "PHX1", "PHX2", "PVX1", "PVX2")
#: Additional keys of MF 6.1 (camber and inflation pressure).
MF61_REQUIRED = ("PDX3", "PPX1", "PPX2", "PPX3", "PPX4")
_SCALING = ("LFZO", "LCX", "LMUX", "LEX", "LKX", "LHX", "LVX")
#: ``FITTYP`` -> equation version. 6 and 52: MF 5.2 (PAC2002); 61, 62: MF 6.1 (6.2 has the
#: same pure-slip Fx0).
FITTYP_VERSION = {6: "5.2", 21: "5.2", 52: "5.2", 61: "6.1", 62: "6.1"}


@dataclass(frozen=True)
class MagicFormulaLongitudinal(Params):
    """Coefficients of the pure-longitudinal Magic Formula.

    Defaults are the bundled synthetic sample ``sample_205_60R15_mf61.tir`` (a typical
    passenger-car tyre, not a measured one). Build from a property file with
    :meth:`from_tir`.
    """

    label = "magic_formula"

    version: str = choice("6.1", ("5.2", "6.1"), doc="equation version (FITTYP 6/52: 5.2; 61/62: 6.1)")
    fnomin: float = param(4000.0, unit="N", lo=0.0, lo_open=True, doc="nominal load FNOMIN")
    nompres: float = param(220000.0, unit="Pa", lo=0.0, lo_open=True, doc="nominal pressure NOMPRES")
    pcx1: float = param(1.6, lo=0.0, lo_open=True, doc="shape factor Cfx")
    pdx1: float = param(1.1, lo=0.0, lo_open=True, doc="friction mu_x at FNOMIN")
    pdx2: float = param(-0.08, doc="variation of mu_x with load")
    pdx3: float = param(2.0, doc="variation of mu_x with camber squared")
    pex1: float = param(0.2, doc="curvature Efx at FNOMIN")
    pex2: float = param(0.3, doc="variation of Efx with load")
    pex3: float = param(0.0, doc="variation of Efx with load squared")
    pex4: float = param(0.05, doc="factor in Efx while driving")
    pkx1: float = param(22.0, doc="slip stiffness Kfx/Fz at FNOMIN")
    pkx2: float = param(12.0, doc="variation of Kfx/Fz with load")
    pkx3: float = param(-0.4, doc="exponent in Kfx/Fz with load")
    phx1: float = param(0.0, doc="horizontal shift at FNOMIN")
    phx2: float = param(0.0, doc="variation of horizontal shift with load")
    pvx1: float = param(0.0, doc="vertical shift Svx/Fz at FNOMIN")
    pvx2: float = param(0.0, doc="variation of vertical shift with load")
    ppx1: float = param(-0.35, doc="linear pressure influence on slip stiffness (6.1)")
    ppx2: float = param(0.38, doc="quadratic pressure influence on slip stiffness (6.1)")
    ppx3: float = param(-0.1, doc="linear pressure influence on peak friction (6.1)")
    ppx4: float = param(0.065, doc="quadratic pressure influence on peak friction (6.1)")
    lfzo: float = param(1.0, lo=0.0, lo_open=True, doc="scale factor of nominal load LFZO")
    lcx: float = param(1.0, lo=0.0, lo_open=True, doc="scale factor of shape factor LCX")
    lmux: float = param(1.0, lo=0.0, lo_open=True, doc="scale factor of peak friction LMUX")
    lex: float = param(1.0, lo=0.0, doc="scale factor of curvature LEX")
    lkx: float = param(1.0, lo=0.0, lo_open=True, doc="scale factor of slip stiffness LKX")
    lhx: float = param(1.0, lo=0.0, doc="scale factor of horizontal shift LHX")
    lvx: float = param(1.0, lo=0.0, doc="scale factor of vertical shift LVX")

    @classmethod
    def from_tir(cls, tir: TirFile) -> MagicFormulaLongitudinal:
        """Coefficients from a parsed property file.

        The version follows ``[MODEL] FITTYP`` (6, 21, 52 -> 5.2; 61, 62 -> 6.1; absent ->
        6.1 if the pressure terms ``PPX1..4`` are present, else 5.2). Missing scaling
        factors are 1 (the format's convention); missing ``PDX3`` in a 5.2 file is 0.

        Raises
        ------
        TirFileError
            Naming the missing keys (``FNOMIN``, the ``Fx0`` coefficients, ``NOMPRES`` and
            the MF 6.1 terms), or an unsupported ``FITTYP``.
        """
        fittyp = tir.fittyp
        lon = "LONGITUDINAL_COEFFICIENTS"
        if fittyp is None:
            version = "6.1" if not tir.missing(lon, MF61_REQUIRED[1:]) else "5.2"
        elif fittyp in FITTYP_VERSION:
            version = FITTYP_VERSION[fittyp]
        else:
            known = ", ".join(str(k) for k in FITTYP_VERSION)
            raise TirFileError(f"{tir.source}: [MODEL] FITTYP = {fittyp} is not supported (known: {known})")
        needed = [f"[{lon}] {k}" for k in tir.missing(lon, FX0_REQUIRED)]
        if version == "6.1":
            needed += [f"[{lon}] {k}" for k in tir.missing(lon, MF61_REQUIRED)]
            if not tir.has("OPERATING_CONDITIONS", "NOMPRES"):
                needed.append("[OPERATING_CONDITIONS] NOMPRES")
        if not tir.has("VERTICAL", "FNOMIN"):
            needed.insert(0, "[VERTICAL] FNOMIN")
        if needed:
            raise TirFileError(f"{tir.source}: Magic Formula Fx0 (MF {version}) needs {', '.join(needed)}")
        kw: dict[str, Any] = {k.lower(): tir.number(lon, k) for k in FX0_REQUIRED}
        kw["pdx3"] = tir.number_or(lon, "PDX3", 0.0)
        for k in MF61_REQUIRED[1:]:
            kw[k.lower()] = tir.number(lon, k) if version == "6.1" else 0.0
        for k in _SCALING:
            kw[k.lower()] = tir.number_or("SCALING_COEFFICIENTS", k, 1.0)
        kw["fnomin"] = tir.number("VERTICAL", "FNOMIN")
        kw["nompres"] = tir.number_or("OPERATING_CONDITIONS", "NOMPRES", cls.nompres)
        try:
            return cls(version=version, **kw)
        except ParameterError as exc:
            raise TirFileError(f"{tir.source}: {exc}") from None

    @property
    def lmux_prime(self) -> float:
        """Friction scaling of the vertical shift, (4.E8) in 6.1, ``LMUX`` in 5.2."""
        if self.version == "5.2":
            return self.lmux
        return A_MU * self.lmux / (1.0 + (A_MU - 1.0) * self.lmux)


class MfCoefficients(NamedTuple):
    """Local Magic Formula factors at one load (arrays broadcast like the inputs)."""

    B: Any
    C: Any
    D: Any
    E: Any
    SH: Any
    SV: Any


def mf_load_increment(fz: ArrayLike, mf: MagicFormulaLongitudinal) -> Any:
    r"""Normalised load increment :math:`df_z = (F_z - F'_{z0})/F'_{z0}`.

    With the scaled nominal load :math:`F'_{z0} = F_{z0}\lambda_{Fz0}` (4.E1, 4.E2a).
    """
    fz0 = mf.fnomin * mf.lfzo
    return (np.asarray(fz, dtype=float) - fz0) / fz0


def mf_pressure_increment(pressure: float | None, mf: MagicFormulaLongitudinal) -> float:
    r"""Normalised pressure increment :math:`dp_i = (p_i - p_{i0})/p_{i0}`; 0 at nominal or in MF 5.2."""
    if pressure is None or mf.version == "5.2":
        return 0.0
    if not (np.isfinite(pressure) and pressure > 0.0):
        raise ParameterError(f"pressure = {pressure} Pa is outside the allowed range (0, inf)")
    return (pressure - mf.nompres) / mf.nompres


def mf_fx0_coefficients(
    kappa: ArrayLike, fz: ArrayLike, mf: MagicFormulaLongitudinal, *,
    pressure: float | None = None, camber: float = 0.0,
) -> MfCoefficients:
    """Factors ``B, C, D, E, SH, SV`` of (4.E10)-(4.E18) at SAE slip ``kappa`` and load ``fz``.

    ``E`` depends on the sign of ``kappa + SH`` through ``PEX4`` and is capped at 1.

    Parameters
    ----------
    kappa : float or ndarray
        SAE/ISO longitudinal slip (-), positive while driving.
    fz : float or ndarray
        Vertical load (N), > 0.
    mf : MagicFormulaLongitudinal
        Coefficients.
    pressure : float, optional
        Inflation pressure (Pa); nominal if omitted.
    camber : float
        Inclination angle (rad).
    """
    fz_ = np.asarray(fz, dtype=float)
    if np.any(~np.isfinite(fz_)) or np.any(fz_ <= 0.0):
        bad = float(fz_[~(np.isfinite(fz_) & (fz_ > 0.0))].flat[0]) if fz_.ndim else float(fz_)
        raise ParameterError(f"vertical load fz = {bad} N is outside the allowed range (0, inf)")
    dfz = mf_load_increment(fz_, mf)
    dpi = mf_pressure_increment(pressure, mf)
    sh = (mf.phx1 + mf.phx2 * dfz) * mf.lhx
    kx = np.asarray(kappa, dtype=float) + sh
    c = mf.pcx1 * mf.lcx
    mu = ((mf.pdx1 + mf.pdx2 * dfz) * (1.0 + mf.ppx3 * dpi + mf.ppx4 * dpi**2)
          * (1.0 - mf.pdx3 * camber**2) * mf.lmux)
    d = mu * fz_
    e = (mf.pex1 + mf.pex2 * dfz + mf.pex3 * dfz**2) * (1.0 - mf.pex4 * np.sign(kx)) * mf.lex
    e = np.minimum(e, 1.0)
    k = (fz_ * (mf.pkx1 + mf.pkx2 * dfz) * np.exp(mf.pkx3 * dfz)
         * (1.0 + mf.ppx1 * dpi + mf.ppx2 * dpi**2) * mf.lkx)
    b = k / (c * d + EPS_X)
    sv = fz_ * (mf.pvx1 + mf.pvx2 * dfz) * mf.lvx * mf.lmux_prime
    return MfCoefficients(b, c, d, e, sh, sv)


@register_jitable
def magic_formula(x: Any, b: Any, c: Any, d: Any, e: Any) -> Any:
    r"""The sine version of the Magic Formula, :math:`D\sin[C\arctan\{Bx - E(Bx - \arctan Bx)\}]`.

    ``x`` a float or an ndarray (also in compiled code).
    """
    bx = b * x
    return d * np.sin(c * np.arctan(bx - e * (bx - np.arctan(bx))))


@register_jitable
def magic_formula_brake_mu(slip: Any, b: float, c: float, d: float, e: float, sh: float, sv: float) -> Any:
    r"""Brake friction coefficient :math:`F_b/F_n` of the Magic Formula at practical slip ``slip``.

    .. math:: F_b/F_n = -\left[D\sin(C\arctan(Bx - E(Bx - \arctan Bx))) + S_V\right],\quad x = -s + S_H

    with the factors of :class:`~flatbrake.vehicle.mf_surface.MagicFormulaSurface` (``D``
    and ``SV`` per unit load, MF sign convention).
    """
    return -(magic_formula(sh - slip, b, c, d, e) + sv)


def mf_fx0(
    kappa_sae: ArrayLike, fz: ArrayLike, mf: MagicFormulaLongitudinal, *,
    pressure: float | None = None, camber: float = 0.0,
) -> Any:
    """Pure longitudinal force ``Fx0`` (N), MF sign convention (positive driving).

    Parameters
    ----------
    kappa_sae : float or ndarray
        SAE/ISO longitudinal slip ``kappa = -vr/vx`` (-), negative while braking.
    fz : float or ndarray
        Vertical load (N), > 0.
    mf : MagicFormulaLongitudinal
        Coefficients.
    pressure : float, optional
        Inflation pressure (Pa); ``NOMPRES`` if omitted (ignored in MF 5.2).
    camber : float
        Inclination angle (rad), 0 by default.
    """
    co = mf_fx0_coefficients(kappa_sae, fz, mf, pressure=pressure, camber=camber)
    return magic_formula(np.asarray(kappa_sae, dtype=float) + co.SH, co.B, co.C, co.D, co.E) + co.SV


def magic_formula_curve(
    mf: MagicFormulaLongitudinal, practical_slip: ArrayLike, fn: float, *,
    pressure: float | None = None, camber: float = 0.0,
) -> Any:
    """Steady brake force ``Fb = -Fx0(-kappa_x)`` (N) at practical slip ``kappa_x`` and load ``fn``."""
    k = np.asarray(practical_slip, dtype=float)
    return -mf_fx0(-k, fn, mf, pressure=pressure, camber=camber)
