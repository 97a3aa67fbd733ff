"""Built-in simple controllers: ``none``, ``constant``, ``full`` (no ABS).

Each law is one ``register_jitable`` function (Python path and compiled kernel share it).
Output ``mode``: 0 no torque requested, 1 braking.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba.extending import register_jitable

from flatbrake.control.base import ArrayController, MeasIndex
from flatbrake.layout import Layout, Slot
from flatbrake.params import Params, param

__all__ = [
    "CONSTANT_PARAMS",
    "CONSTANT_STATE",
    "FULL_PARAMS",
    "ConstantController",
    "ConstantParam",
    "ConstantParams",
    "ConstantState",
    "FullController",
    "FullParam",
    "FullParams",
    "NoBrakeController",
    "NoBrakeParams",
]

#: Parameters of ``constant``.
CONSTANT_PARAMS = Layout("constant parameters", [
    Slot("TORQUE", "N m", 1000.0, "brake torque per wheel"),
    Slot("RAMP_TIME", "s", 0.0, "time of the linear ramp from 0 (0: a step)"),
], enum="ConstantParam")
ConstantParam = CONSTANT_PARAMS.index

#: State of ``constant``.
CONSTANT_STATE = Layout("constant state", [
    Slot("STARTED", "-", 0.0, "1 once the first sample is seen"),
    Slot("T0", "s", 0.0, "time of the first sample"),
], enum="ConstantState")
ConstantState = CONSTANT_STATE.index

#: Parameters of ``full``.
FULL_PARAMS = Layout("full parameters", [Slot("TORQUE_MAX", "N m", 2500.0, "actuator torque limit")],
                     enum="FullParam")
FullParam = FULL_PARAMS.index


@dataclass(frozen=True)
class NoBrakeParams(Params):
    """The ``none`` controller has no parameters."""

    label = "controller"


@dataclass(frozen=True)
class ConstantParams(Params):
    """Constant brake torque, optionally ramped up linearly from the first sample."""

    label = "controller"

    torque: float = param(1000.0, unit="N m", lo=0.0, doc="brake torque per wheel")
    ramp_time: float = param(0.0, unit="s", lo=0.0, doc="time of the linear ramp from 0 (0: a step)")


@dataclass(frozen=True)
class FullParams(Params):
    """The ``full`` controller has no parameters (it uses the actuator's torque_max)."""

    label = "controller"


@register_jitable
def no_brake_step(state: Any, params: Any, meas: Any, request: float, dt: float,
                  torque_out: Any, outputs_out: Any) -> None:
    """Zero torque on every wheel."""
    for w in range(torque_out.shape[0]):
        torque_out[w] = 0.0
    outputs_out[0] = 0.0


@register_jitable
def constant_step(state: Any, params: Any, meas: Any, request: float, dt: float,
                  torque_out: Any, outputs_out: Any) -> None:
    r"""Constant torque ``TORQUE``, ramped over ``RAMP_TIME`` s from the first sample.

    ``M = T min(1, (t - t_0)/t_r)`` (``t_r = 0``: ``M = T``). The pedal request is ignored
    (this is the constant brake input of R13-H's k_M test).
    """
    if state[ConstantState.STARTED] == 0.0:
        state[ConstantState.STARTED] = 1.0
        state[ConstantState.T0] = meas[MeasIndex.T]
    ramp = params[ConstantParam.RAMP_TIME]
    frac = 1.0 if ramp <= 0.0 else min(1.0, (meas[MeasIndex.T] - state[ConstantState.T0]) / ramp)
    m = params[ConstantParam.TORQUE] * frac
    for w in range(torque_out.shape[0]):
        torque_out[w] = m
    outputs_out[0] = 1.0 if m > 0.0 else 0.0


@register_jitable
def full_step(state: Any, params: Any, meas: Any, request: float, dt: float,
              torque_out: Any, outputs_out: Any) -> None:
    """``torque_max`` on every wheel whenever ``request > 0``, else 0: locks the wheel."""
    m = params[FullParam.TORQUE_MAX] if request > 0.0 else 0.0
    for w in range(torque_out.shape[0]):
        torque_out[w] = m
    outputs_out[0] = 1.0 if m > 0.0 else 0.0


class NoBrakeController(ArrayController):
    """``none``: never brakes."""

    name = "none"
    Params = NoBrakeParams
    kind = 0
    step_fn = staticmethod(no_brake_step)

    def pack_params(self) -> np.ndarray:
        return np.zeros(1)

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)


class ConstantController(ArrayController):
    """``constant``: a given brake torque (N m per wheel), optionally ramped."""

    name = "constant"
    Params = ConstantParams
    kind = 1
    step_fn = staticmethod(constant_step)

    def pack_params(self) -> np.ndarray:
        p: ConstantParams = self.params  # type: ignore[assignment]
        return CONSTANT_PARAMS.pack(TORQUE=p.torque, RAMP_TIME=p.ramp_time)

    def initial_state(self) -> np.ndarray:
        return CONSTANT_STATE.defaults()


class FullController(ArrayController):
    """``full``: maximum torque whenever the pedal is pressed, no ABS (locks the wheel)."""

    name = "full"
    Params = FullParams
    kind = 2
    step_fn = staticmethod(full_step)

    def pack_params(self) -> np.ndarray:
        return FULL_PARAMS.pack(TORQUE_MAX=self.env.torque_max)

    def initial_state(self) -> np.ndarray:
        return np.zeros(1)
