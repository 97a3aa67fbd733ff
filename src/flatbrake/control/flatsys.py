"""The controller's quarter car as a python-control ``FlatSystem`` (``docs/flatness.md``).

States ``(vx, Omega, z)`` (m/s, rad/s, m), input ``Mb`` (N m), flat output ``vx`` with the
flag ``[vx, a, j, u]`` (4 entries: the state dimension plus one). ``forward`` and
``reverse`` follow python-control's conventions (``forward(x, u, params) -> zflag``, a list
with one 1-D array; ``reverse(zflag, params) -> (x, u)``), so
``control.flatsys.point_to_point`` plans braking manoeuvres with it directly::

    sys = quarter_car_flatsys(ControllerModelParams())
    x0, u0 = sys.reverse([np.array([20.0, 0.0, 0.0, 0.0])])
    xf, uf = sys.reverse([np.array([15.0, 0.0, 0.0, 0.0])])
    traj = control.flatsys.point_to_point(sys, 2.0, x0, u0, xf, uf)

The update function is the ideal rigid-wheel quarter car (``Fb = Fn s0 z``, ``Omega > 0``):

.. math::
    m\\dot v_x = -F_n s_0 z,\\quad J\\dot\\Omega = r_e F_n s_0 z - M_b,\\quad
    \\dot z = f(v_x, v_x - r_e\\Omega, z).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from control.flatsys import FlatSystem

from flatbrake.control.flatness import forward, inverse, zdot_function
from flatbrake.control.model import ControllerModelParams
from flatbrake.errors import ParameterError

__all__ = ["QuarterCarFlatSystem", "quarter_car_flatsys"]


class QuarterCarFlatSystem(FlatSystem):
    """Differentially flat quarter car of the controller's model (python-control I/O system).

    Parameters
    ----------
    model : ControllerModelParams
    name : str
        python-control system name.

    Notes
    -----
    :meth:`reverse` raises :class:`~flatbrake.errors.DomainError` for a flag outside the
    inverse's domain (beyond the friction peak, or at ``vx <= 0``).
    """

    def __init__(self, model: ControllerModelParams, name: str = "quarter_car") -> None:
        if not isinstance(model, ControllerModelParams):
            raise ParameterError(
                f"QuarterCarFlatSystem needs ControllerModelParams, got {type(model).__name__}"
            )
        self.model = model.effective()
        super().__init__(
            None, None, updfcn=self._update, outfcn=self._output,
            inputs=["brake_torque"], outputs=["vx"], states=["vx", "omega", "z"], name=name,
        )

    def _update(self, t: float, x: Any, u: Any, params: Any = None) -> np.ndarray:
        m = self.model
        vx, omega, z = (float(v) for v in np.asarray(x, dtype=float).ravel()[:3])
        mb = float(np.asarray(u, dtype=float).ravel()[0])
        fb = m.normal_load * m.s0 * z
        vr = vx - m.radius * omega
        return np.array([-fb / m.mass, (m.radius * fb - mb) / m.inertia, float(zdot_function(vx, vr, z, m))])

    def _output(self, t: float, x: Any, u: Any, params: Any = None) -> np.ndarray:
        return np.array([np.asarray(x, dtype=float).ravel()[0]])

    def forward(self, x: Any, u: Any, params: Any = None) -> list[np.ndarray]:
        """Flat flag ``[[vx, a, j, u]]`` of state ``x = (vx, Omega, z)`` and input ``u = (Mb,)``."""
        vx, omega, z = np.asarray(x, dtype=float).ravel()[:3]
        mb = np.asarray(u, dtype=float).ravel()[0]
        fs = forward(vx, omega, z, mb, self.model)
        return [np.array([float(fs.vx), float(fs.a), float(fs.j), float(fs.u)])]

    def reverse(self, zflag: Any, params: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """State ``(vx, Omega, z)`` and input ``(Mb,)`` of the flat flag ``[[vx, a, j, u]]``."""
        flag = np.asarray(zflag[0], dtype=float).ravel()
        if flag.size < 4:
            raise ParameterError(
                f"QuarterCarFlatSystem.reverse: the flag needs 4 entries (vx, a, j, u), got {flag.size}"
            )
        r = inverse(flag[0], flag[1], flag[2], flag[3], self.model)
        x = np.array([flag[0], float(r.omega), float(r.z)])
        return x, np.array([float(r.brake_torque)])


def quarter_car_flatsys(model: ControllerModelParams, name: str = "quarter_car") -> QuarterCarFlatSystem:
    """The controller's quarter car as a ``control.flatsys.FlatSystem``."""
    return QuarterCarFlatSystem(model, name=name)
