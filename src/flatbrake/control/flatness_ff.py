"""``flatness-ff``: the thesis's feed-forward brake controller (thesis §5, no feedback).

Per controller sample ``t_k`` (the compiled law :func:`~flatbrake.control.flatness_law.flatness_step`
with both loops off):

1. limiter (:mod:`flatbrake.control.limiter`): the pedal request cut to the domain at the
   *measured* speed, ``(1 - margin) a_max(vx_meas)`` (and the jerk-aware step cut);
2. shaping filter (:mod:`flatbrake.control.shaping`): the flat flag ``(vx_ref, a, j, u)``
   is taken at mid-sample ``t_k + dt/2`` (exact half-step transition), so the torque held
   over ``[t_k, t_k + dt)`` is the interval mean of the continuous feed-forward to
   ``O(dt^2)``; then the filter advances one exact sample;
3. inverse (:mod:`flatbrake.control.flatness`) on the planned flag ``-> Mb``; outside its
   domain (never in the nominal case) the quasi-static torque stands in;
4. final phase of the stop: blend into ``(m re + J/re) d`` below ``stop.v_hi`` (on the
   lower of measured and planned speed), only that below ``stop.v_lo`` and at standstill;
5. torque constraints ``0 <= Mb <= torque_max``, ``|dMb/dt| <= rate_max`` of the env.

Outputs: ``mode`` (:class:`~flatbrake.control.flatness_law.FlatnessMode`: idle, tracking,
final phase, outside the domain), ``vx_ref`` and ``decel_ref`` (planned speed and
deceleration at ``t_k``), ``slip_velocity_ref`` (the inverse's ``vr``), ``torque_flag``
(:class:`~flatbrake.control.limiter.TorqueFlag` bits).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from flatbrake.control.flatness_law import FlatnessBaseController, FlatnessOutput
from flatbrake.control.limiter import LimiterParams, StopParams
from flatbrake.control.model import ControllerModelParams
from flatbrake.control.shaping import ShapingFilterParams
from flatbrake.params import Params

__all__ = ["FlatnessFFController", "FlatnessFFParams"]


@dataclass(frozen=True)
class FlatnessFFParams(Params):
    """Parameters of ``flatness-ff`` (TOML table ``[controller]`` with sub-tables)."""

    label = "controller"

    model: ControllerModelParams = field(default_factory=ControllerModelParams,
                                         metadata={"doc": "the model the inverse and limiter assume"})
    filter: ShapingFilterParams = field(default_factory=ShapingFilterParams,
                                        metadata={"doc": "shaping filter (order, omega)"})
    limiter: LimiterParams = field(default_factory=LimiterParams, metadata={"doc": "request limiter"})
    stop: StopParams = field(default_factory=StopParams, metadata={"doc": "final phase of a stop"})


class FlatnessFFController(FlatnessBaseController):
    """``flatness-ff``: limiter -> shaping filter -> flatness inverse -> final phase -> torque limits.

    Feed-forward only (no feedback): on the nominal plant it tracks the planned speed to
    integration error; with a mismatched plant it drifts (``flatness`` adds the feedback
    loops). One braked wheel (the quarter car).
    """

    name = "flatness-ff"
    Params = FlatnessFFParams
    kind = 10
    output_names = FlatnessBaseController.output_names[:FlatnessOutput.OUTER_BLEND]
