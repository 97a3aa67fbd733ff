r"""Jacobian linearisation of the rigid-wheel quarter car with the lumped LuGre tyre (thesis §6, App. III).

Plant (thesis §2.5-2.6; ``docs/plants.md`` §1, ``docs/analysis.md`` §1), states
:class:`LinState` ``(vx, Omega, z)``, input ``Mb``:

.. math::
    m \dot v_x = -F_b - F_{res}(v_x),\qquad
    J \dot\Omega = r_e F_b - M_b,\qquad
    \dot z = f(v_r, v_c, z) = v_r - \frac{s_0 |v_r|}{g(v_r)} z - \kappa |v_c| z,

    F_b = F_n\,\varphi,\qquad \varphi = s_0 z + s_1 \dot z + s_2 v_r
    \;(\text{``lugre''}),\qquad \varphi = s_0 z \;(\text{``lugre-ideal''}),

with :math:`v_c = r_e\Omega`, :math:`v_r = v_x - v_c` and :math:`F_{res} = f_r F_n + c_a v_x^2`.
The Jacobians are analytic (derivation in ``docs/analysis.md``); the tests check them
against central differences of the plant's own right-hand side
(:meth:`flatbrake.vehicle.quarter_car.QuarterCar.rhs`) and against
:func:`control.linearize`.

Operating point ``(vx, slip)`` (*quasi-steady braking*): the vehicle decelerates, so no
state is an equilibrium of the full model. We take the state on the steady tyre branch,

.. math:: v_r^* = k v_x,\quad \Omega^* = (1-k) v_x/r_e,\quad z^* = z_{ss}(v_r^*, v_c^*),\quad \dot z^* = 0,

and the brake torque that keeps the slip constant while the car decelerates at
:math:`a^* = -(F_b^* + F_{res})/m`, i.e. :math:`\dot\Omega^* = (1-k)a^*/r_e`:

.. math:: M_b^* = r_e F_b^* + J (1-k)(F_b^* + F_{res})/(m r_e).

The remaining time derivative, the *drift* :math:`(a^*, (1-k)a^*/r_e, 0)`, is the slow
motion along the family of operating points (time scale :math:`v_x/|a|` of seconds,
against wheel and tyre modes of 10-1000 1/s). The Jacobian does not depend on ``Mb``.
The *frozen-speed* model treats ``vx`` as a parameter: it is the ``(Omega, z)`` block of
the Jacobian, and its equilibrium is exact with :math:`M_b = r_e F_b^*`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flatbrake.errors import DomainError, ParameterError
from flatbrake.params import Params
from flatbrake.tyre.lugre import LuGreParams, lumped_steady_z, stribeck
from flatbrake.vehicle.params import QuarterCarParams
from flatbrake.vehicle.quarter_car import resistance_force
from flatbrake.vehicle.tyre_spec import TyreSpec

__all__ = [
    "FROZEN_STATES",
    "LinState",
    "LinearModel",
    "OperatingPoint",
    "PlantSpec",
    "closed_loop_matrix",
    "jacobian",
    "jacobian_fd",
    "linearise",
    "operating_point",
    "sliding_slope",
    "steady_force",
    "steady_force_slope",
    "zdot_partials",
]


class LinState(IntEnum):
    """States of the local models (full: all three; frozen speed: ``OMEGA, Z``)."""

    VX = 0  #: vehicle speed (m/s)
    OMEGA = 1  #: wheel speed (rad/s)
    Z = 2  #: LuGre deformation (m)


#: States of the frozen-speed model (vx is a parameter).
FROZEN_STATES: tuple[LinState, ...] = (LinState.OMEGA, LinState.Z)

_VX, _OM, _Z = int(LinState.VX), int(LinState.OMEGA), int(LinState.Z)
_LUGRE_KINDS = ("lugre", "lugre-ideal")


@dataclass(frozen=True)
class PlantSpec(Params):
    """The plant of the local analysis: quarter car, contact law and road surface.

    ``tyre.kind`` must be ``lugre`` (full lumped LuGre) or ``lugre-ideal`` (the
    controller's model, ``Fb = Fn s0 z``). The Stribeck function is evaluated at the slip
    velocity ``g(vr)`` as in the plant's kernel (``surface.sliding_speed`` is not used by
    the plant, so it is not used here either).
    """

    label = "analysis.plant"

    car: QuarterCarParams = field(default_factory=QuarterCarParams, metadata={"doc": "quarter car"})
    tyre: TyreSpec = field(default_factory=TyreSpec, metadata={"doc": "contact law (lugre, lugre-ideal)"})
    surface: LuGreParams = field(default_factory=LuGreParams, metadata={"doc": "LuGre road/tyre parameters"})

    def check(self) -> None:
        if self.tyre.kind not in _LUGRE_KINDS:
            raise ParameterError(
                f"{self._where('tyre')}.kind = {self.tyre.kind!r}: the local analysis needs the LuGre "
                f"state z; allowed: {', '.join(_LUGRE_KINDS)}"
            )

    @classmethod
    def for_surface(cls, name: str, car: QuarterCarParams | None = None, kind: str = "lugre") -> PlantSpec:
        """Plant on built-in surface ``name`` (:func:`flatbrake.tyre.surfaces.surface_params`)."""
        from flatbrake.tyre.surfaces import surface_params

        return cls(car=QuarterCarParams() if car is None else car, tyre=TyreSpec(kind=kind),
                   surface=surface_params(name))

    @property
    def fn(self) -> float:
        """Normal load ``Fn = m G`` (N)."""
        return self.car.normal_load

    def coefficients(self) -> tuple[float, float, float]:
        """Normalised ``(s0, s1, s2)`` of the force law (``s1 = s2 = 0`` for ``lugre-ideal``)."""
        s0, s1, s2 = self.surface.effective(self.fn)
        if self.tyre.kind == "lugre-ideal":
            return s0, 0.0, 0.0
        return s0, s1, s2


# -- small laws: Stribeck slope, partials of the z-dynamics, steady force ----------------------


def sliding_slope(vr: ArrayLike, p: LuGreParams) -> Any:
    r"""Slope of the sliding term, :math:`H = \frac{d}{d|v_r|}\frac{|v_r|}{g(v_r)}` (-).

    .. math:: H = \frac{g + \Delta\alpha w e^{-w}}{g^2},\qquad w = (|v_r|/v_s)^\alpha,\ \Delta = \mu_s - \mu_c

    Finite at ``vr = 0`` (:math:`1/\mu_s`) for every ``alpha > 0``, although
    :math:`g'(v_r) \propto |v_r|^{\alpha-1}` is singular there for ``alpha < 1``.
    """
    w = (np.abs(np.asarray(vr, dtype=float)) / p.v_s) ** p.alpha
    e = np.exp(-w)
    d = p.mu_s - p.mu_c
    g = p.mu_c + d * e
    return (g + d * p.alpha * w * e) / (g * g)


def zdot_partials(vr: ArrayLike, vc: ArrayLike, z: ArrayLike, s0: float,
                  p: LuGreParams) -> tuple[Any, Any, Any]:
    r"""Partial derivatives of :math:`f(v_r, v_c, z)` with ``vr`` and ``vc`` independent.

    .. math::
        f_{v_r} = 1 - s_0 z\,\mathrm{sgn}(v_r) H(|v_r|),\qquad
        f_{v_c} = -\kappa z\,\mathrm{sgn}(v_c),\qquad
        f_z = -s_0 |v_r|/g(v_r) - \kappa |v_c|

    Returns ``(f_vr, f_vc, f_z)`` (-, -, 1/s). At the kinks ``vr = 0`` and ``vc = 0``
    ``sgn`` is 0, the mean of the one-sided derivatives; the operating points of this
    module keep ``0 < slip < 1`` and so stay off them.
    """
    vr_, vc_, z_ = (np.asarray(a, dtype=float) for a in (vr, vc, z))
    g = stribeck(vr_, p.mu_c, p.mu_s, p.v_s, p.alpha)
    f_vr = 1.0 - s0 * z_ * np.sign(vr_) * sliding_slope(vr_, p)
    f_vc = -p.kappa * z_ * np.sign(vc_)
    f_z = -s0 * np.abs(vr_) / g - p.kappa * np.abs(vc_)
    return f_vr, f_vc, f_z


def steady_force(plant: PlantSpec, vx: ArrayLike, slip: ArrayLike) -> Any:
    r"""Steady brake force :math:`F_{ss} = F_n(s_0 z_{ss} + s_2 v_r)` (N) at speed and practical slip."""
    s0, _, s2 = plant.coefficients()
    p = plant.surface
    vx_, k = np.broadcast_arrays(np.asarray(vx, dtype=float), np.asarray(slip, dtype=float))
    vr = k * vx_
    g = stribeck(vr, p.mu_c, p.mu_s, p.v_s, p.alpha)
    z = lumped_steady_z(vr, vx_ - vr, s0, p.kappa, g)
    return plant.fn * (s0 * z + s2 * vr)


def steady_force_slope(plant: PlantSpec, vx: ArrayLike, slip: ArrayLike) -> Any:
    r"""Slope :math:`\partial F_{ss}/\partial v_r` at constant ``vx`` (N s/m).

    From :math:`f(v_r, v_x - v_r, z_{ss}) = 0` (implicit function theorem):

    .. math::
        \frac{\partial z_{ss}}{\partial v_r} = \frac{f_{v_r} - f_{v_c}}{-f_z},\qquad
        \frac{\partial F_{ss}}{\partial v_r} = F_n\left(s_0 \frac{\partial z_{ss}}{\partial v_r} + s_2\right).

    The slope in practical slip is ``vx`` times this. It vanishes at the friction peak.
    """
    s0, _, s2 = plant.coefficients()
    p = plant.surface
    vx_, k = np.broadcast_arrays(np.asarray(vx, dtype=float), np.asarray(slip, dtype=float))
    vr = k * vx_
    vc = vx_ - vr
    g = stribeck(vr, p.mu_c, p.mu_s, p.v_s, p.alpha)
    z = lumped_steady_z(vr, vc, s0, p.kappa, g)
    f_vr, f_vc, f_z = zdot_partials(vr, vc, z, s0, p)
    return plant.fn * (s0 * (f_vr - f_vc) / -f_z + s2)


# -- Jacobian ------------------------------------------------------------------------------------


def jacobian(plant: PlantSpec, vx: ArrayLike, omega: ArrayLike,
             z: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    r"""Analytic Jacobian ``(A, B)`` of the plant at states ``(vx, Omega, z)`` (broadcast arrays).

    With :math:`\varphi_x = s_1 f_{v_r} + s_2`, :math:`\varphi_\Omega = r_e(s_1(f_{v_c} - f_{v_r}) - s_2)`,
    :math:`\varphi_z = s_0 + s_1 f_z`:

    .. math::
        A = \begin{pmatrix}
            -(F_n\varphi_x + F'_{res})/m & -F_n\varphi_\Omega/m & -F_n\varphi_z/m \\
            r_e F_n\varphi_x/J & r_e F_n\varphi_\Omega/J & r_e F_n\varphi_z/J \\
            f_{v_r} & r_e(f_{v_c} - f_{v_r}) & f_z
        \end{pmatrix},\qquad
        B = \begin{pmatrix} 0 \\ -1/J \\ 0 \end{pmatrix}

    Returns
    -------
    A : ndarray, shape (..., 3, 3)
        State matrix (rows/columns :class:`LinState`).
    B : ndarray, shape (3, 1)
        Input matrix (input: brake torque, N m).
    """
    car = plant.car
    s0, s1, s2 = plant.coefficients()
    re, fn, m, jw = car.radius, plant.fn, car.mass, car.inertia
    vx_, om_, z_ = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (vx, omega, z)))
    vc = re * om_
    vr = vx_ - vc
    f_vr, f_vc, f_z = zdot_partials(vr, vc, z_, s0, plant.surface)
    phi = (s1 * f_vr + s2, re * (s1 * (f_vc - f_vr) - s2), s0 + s1 * f_z)
    dres = np.where(vx_ > 0.0, 2.0 * car.aero_drag * vx_, 0.0)
    a = np.zeros((*vx_.shape, 3, 3))
    for j, dphi in enumerate(phi):
        a[..., _VX, j] = -fn * dphi / m
        a[..., _OM, j] = re * fn * dphi / jw
    a[..., _VX, _VX] -= dres / m
    a[..., _Z, _VX] = f_vr
    a[..., _Z, _OM] = re * (f_vc - f_vr)
    a[..., _Z, _Z] = f_z
    b = np.zeros((3, 1))
    b[_OM, 0] = -1.0 / jw
    return a, b


def _rhs3(plant: PlantSpec, x: np.ndarray, mb: float) -> np.ndarray:
    """The plant's own right-hand side, restricted to ``(vx, Omega, z)``."""
    from flatbrake.vehicle.quarter_car import QCState, QuarterCar

    qc = QuarterCar(plant.car, plant.tyre)
    full = np.zeros(len(QCState))
    full[QCState.VX], full[QCState.OMEGA], full[QCState.Z] = x[_VX], x[_OM], x[_Z]
    d = qc.rhs(0.0, full, [mb], plant.tyre.pack_surface(plant.surface))
    return np.array([d[QCState.VX], d[QCState.OMEGA], d[QCState.Z]])


def jacobian_fd(plant: PlantSpec, x: ArrayLike, mb: float = 0.0,
                rel_step: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Central-difference Jacobian ``(A, B)`` of the plant's numpy right-hand side at one state.

    An independent check of :func:`jacobian`: it differentiates
    :meth:`flatbrake.vehicle.quarter_car.QuarterCar.rhs`, the physics the simulator runs.
    Steps are ``rel_step`` times a scale per state (speed, wheel speed, sliding limit of z).
    """
    x0 = np.asarray(x, dtype=float)
    scale = np.array([max(abs(x0[_VX]), 1.0), max(abs(x0[_OM]), 1.0),
                      max(abs(x0[_Z]), plant.surface.mu_s / plant.coefficients()[0])])
    a = np.empty((3, 3))
    for j in range(3):
        h = rel_step * scale[j]
        xp, xm = x0.copy(), x0.copy()
        xp[j] += h
        xm[j] -= h
        a[:, j] = (_rhs3(plant, xp, mb) - _rhs3(plant, xm, mb)) / (2.0 * h)
    hb = rel_step * max(abs(mb), 100.0)
    b = ((_rhs3(plant, x0, mb + hb) - _rhs3(plant, x0, mb - hb)) / (2.0 * hb)).reshape(3, 1)
    return a, b


# -- operating point and the local model --------------------------------------------------------


@dataclass(frozen=True)
class OperatingPoint:
    """Quasi-steady braking point at ``(vx, slip)`` (see the module docstring). SI units."""

    vx: float  #: vehicle speed, m/s
    slip: float  #: practical slip k = vr/vx, -
    slip_velocity: float  #: vr = k vx, m/s
    omega: float  #: wheel speed (1-k) vx/re, rad/s
    z: float  #: steady deformation z_ss, m
    brake_force: float  #: Fb at the point, N
    decel: float  #: deceleration -a = (Fb + F_res)/m, m/s^2 (> 0 while braking)
    brake_torque: float  #: Mb* keeping the slip constant, N m
    brake_torque_frozen: float  #: re Fb, the equilibrium torque of the frozen-speed model, N m
    force_slope: float  #: dF_ss/dvr at constant vx, N s/m
    radius: float  #: rolling radius re of the car, m

    @property
    def state(self) -> np.ndarray:
        """``(vx, Omega, z)``, ordered by :class:`LinState`."""
        return np.array([self.vx, self.omega, self.z])

    @property
    def drift(self) -> np.ndarray:
        """Time derivative of the state at ``(x*, Mb*)``: ``(a, (1-k) a/re, 0)``."""
        a = -self.decel
        return np.array([a, (1.0 - self.slip) * a / self.radius, 0.0])


def _check_point(vx: float, slip: float) -> None:
    if not (np.isfinite(vx) and vx > 0.0):
        raise DomainError(f"operating point vx = {vx!r} m/s is outside the allowed range (0, inf)")
    if not (np.isfinite(slip) and 0.0 < slip < 1.0):
        raise DomainError(
            f"operating point slip = {slip!r} is outside the allowed range (0, 1): the Jacobian has kinks "
            "at free rolling (vr = 0) and at the locked wheel (Omega = 0)"
        )


def operating_point(plant: PlantSpec, vx: float, slip: float) -> OperatingPoint:
    """The quasi-steady braking point at speed ``vx`` (m/s) and practical slip ``slip`` in (0, 1).

    Raises
    ------
    DomainError
        If ``vx <= 0`` or ``slip`` is not inside (0, 1).
    """
    _check_point(vx, slip)
    car = plant.car
    s0, _, _ = plant.coefficients()
    p = plant.surface
    vr = slip * vx
    vc = vx - vr
    g = float(stribeck(vr, p.mu_c, p.mu_s, p.v_s, p.alpha))
    z = float(lumped_steady_z(vr, vc, s0, p.kappa, g))
    fb = float(steady_force(plant, vx, slip))
    fres = float(resistance_force(vx, car.rolling_resistance, plant.fn, car.aero_drag))
    decel = (fb + fres) / car.mass
    mb = car.radius * fb + car.inertia * (1.0 - slip) * decel / car.radius
    return OperatingPoint(vx=float(vx), slip=float(slip), slip_velocity=vr, omega=vc / car.radius, z=z,
                          brake_force=fb, decel=decel, brake_torque=mb, brake_torque_frozen=car.radius * fb,
                          force_slope=float(steady_force_slope(plant, vx, slip)), radius=car.radius)


@dataclass(frozen=True)
class LinearModel:
    """Local linear model ``dx' = A dx + B dMb``, ``dy = C dx + D dMb`` at an operating point.

    Outputs ``(vx, Omega, slip)`` of the full model (slip linearised:
    :math:`\\delta k = ((1-k)\\delta v_x - r_e \\delta\\Omega)/v_x`); the frozen-speed model
    has states ``(Omega, z)`` and outputs ``(Omega, slip)``.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    outputs: tuple[str, ...]
    op: OperatingPoint
    inputs: tuple[str, ...] = ("Mb",)

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of ``A`` (1/s), sorted by real part, largest first."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.argsort(-ev.real, kind="stable")]

    def frozen_speed(self) -> LinearModel:
        """The frozen-speed model: ``vx`` held as a parameter, states ``(Omega, z)``."""
        if self.states == ("omega", "z"):
            return self
        idx = [int(s) for s in FROZEN_STATES]
        keep_out = [i for i, n in enumerate(self.outputs) if n != "vx"]
        return LinearModel(A=self.A[np.ix_(idx, idx)], B=self.B[idx, :], C=self.C[np.ix_(keep_out, idx)],
                           D=self.D[keep_out, :], states=("omega", "z"),
                           outputs=tuple(self.outputs[i] for i in keep_out), op=self.op)

    def ss(self) -> Any:
        """The model as a :class:`control.StateSpace` with named signals."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states), inputs=list(self.inputs),
                          outputs=list(self.outputs))


def linearise(plant: PlantSpec, vx: float, slip: float) -> LinearModel:
    """Full local model (states ``vx, Omega, z``) at the quasi-steady point ``(vx, slip)``.

    Use :meth:`LinearModel.frozen_speed` for the frozen-speed ``(Omega, z)`` model.
    """
    op = operating_point(plant, vx, slip)
    a, b = jacobian(plant, op.vx, op.omega, op.z)
    re = plant.car.radius
    c = np.zeros((3, 3))
    c[0, _VX] = 1.0
    c[1, _OM] = 1.0
    c[2, _VX] = (1.0 - slip) / vx
    c[2, _OM] = -re / vx
    return LinearModel(A=a, B=b, C=c, D=np.zeros((3, 1)), states=("vx", "omega", "z"),
                       outputs=("vx", "omega", "slip"), op=op)


def closed_loop_matrix(model: LinearModel, kp: float, ki: float = 0.0) -> np.ndarray:
    r"""State matrix of the plant with the linearised inner loop (thesis §6.2).

    Inner loop :math:`M_b = M_{b,ff} + K_p(\Omega - \Omega_{ref}) + K_i\xi`,
    :math:`\dot\xi = \Omega - \Omega_{ref}`, :math:`\Omega_{ref} = (v_{x} - v_{r,ref})/r_e` with the
    actual speed. Perturbing about the point (``Mb_ff`` and ``vr_ref`` held):
    :math:`\delta e = \delta\Omega - \delta v_x/r_e` (full model) or :math:`\delta\Omega` (frozen
    speed), and

    .. math::
        \begin{pmatrix}\delta\dot x\\ \delta\dot\xi\end{pmatrix} =
        \begin{pmatrix} A + K_p B E & K_i B \\ E & 0 \end{pmatrix}
        \begin{pmatrix}\delta x\\ \delta\xi\end{pmatrix},

    ``E`` the row giving ``delta e``. With ``ki = 0`` the integrator is left out.

    Parameters
    ----------
    model : LinearModel
        Full or frozen-speed model.
    kp : float
        Proportional gain (N m s/rad), >= 0.
    ki : float
        Integral gain (N m/rad), >= 0.
    """
    if not (np.isfinite(kp) and kp >= 0.0):
        raise ParameterError(f"inner-loop gain kp = {kp!r} N m s/rad is outside the allowed range [0, inf)")
    if not (np.isfinite(ki) and ki >= 0.0):
        raise ParameterError(f"inner-loop gain ki = {ki!r} N m/rad is outside the allowed range [0, inf)")
    n = model.A.shape[0]
    e = np.zeros((1, n))
    e[0, model.states.index("omega")] = 1.0
    if "vx" in model.states:
        e[0, model.states.index("vx")] = -1.0 / model.op.radius
    a = model.A + kp * model.B @ e
    if ki == 0.0:
        return a
    top = np.hstack([a, ki * model.B])
    bottom = np.hstack([e, np.zeros((1, 1))])
    return np.vstack([top, bottom])

