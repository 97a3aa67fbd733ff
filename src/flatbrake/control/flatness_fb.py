r"""``flatness`` and ``flatness-ff-inner``: the complete thesis controller (thesis §4-§6).

The feed-forward of ``flatness-ff`` with the inner wheel-speed loop (thesis §6.2) and, for
``flatness``, the outer deceleration loop on the flat coordinates with its switch near the
friction peak (thesis §6.1, §6.3). Both run the compiled law
:func:`~flatbrake.control.flatness_law.flatness_step`; its stages, the outputs and the
packed vectors are described in :mod:`flatbrake.control.flatness_law`. Derivations and the
choice of defaults: ``docs/feedback.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from flatbrake.control.feedback import InnerLoopParams, OuterLoopParams, SwitchParams
from flatbrake.control.flatness_law import FLATNESS_KIND, FlatnessBaseController, loop_values
from flatbrake.control.friction_estimator import FrictionEstimatorParams
from flatbrake.control.limiter import LimiterParams, StopParams
from flatbrake.control.model import ControllerModelParams
from flatbrake.control.shaping import ShapingFilterParams
from flatbrake.control.wheel_filter import WheelFilterParams, filter_on
from flatbrake.params import Params, choice

__all__ = [
    "FlatnessController",
    "FlatnessFFInnerController",
    "FlatnessFFInnerParams",
    "FlatnessParams",
    "default_filter",
    "default_limiter",
]


def default_filter() -> ShapingFilterParams:
    """The shaping filter of ``flatness`` and ``flatness-ff-inner`` (order 3, 100 rad/s)."""
    # faster than flatness-ff's 25 rad/s: the filter's mean delay n/omega costs stopping
    # distance (v0 n/omega) and comfort tracking error; docs/feedback.md §5
    return ShapingFilterParams(order=3, omega=100.0)


def default_limiter() -> LimiterParams:
    """The request limiter of ``flatness`` and ``flatness-ff-inner`` (deceleration cut, 1.5 % margin)."""
    return LimiterParams(kind="decel", margin=0.015)


def _default_wheel_filter() -> WheelFilterParams:
    """The flatness controllers' wheel filter: the shared defaults, the estimate bounded by the reading
    (a decelerating wheel's) and by the wheel equation (an accelerating wheel's, docs/wheel-filter.md §7)."""
    return WheelFilterParams(reading_bound=10.0, spin_up_margin=1.5)


@dataclass(frozen=True)
class FlatnessFFInnerParams(Params):
    """Parameters of ``flatness-ff-inner`` (feed-forward + inner loop; TOML ``[controller.params]``)."""

    label = "controller"

    model: ControllerModelParams = field(default_factory=ControllerModelParams,
                                         metadata={"doc": "the model the inverse and limiter assume"})
    filter: ShapingFilterParams = field(default_factory=default_filter,
                                        metadata={"doc": "shaping filter (order, omega)"})
    limiter: LimiterParams = field(default_factory=default_limiter, metadata={"doc": "request limiter"})
    stop: StopParams = field(default_factory=StopParams, metadata={"doc": "final phase of a stop"})
    inner: InnerLoopParams = field(default_factory=InnerLoopParams,
                                   metadata={"doc": "inner wheel-speed loop"})
    estimator: FrictionEstimatorParams = field(default_factory=FrictionEstimatorParams,
                                               metadata={"doc": "online friction estimator (model.road = "
                                                                "'estimate')"})
    wheel_filter: WheelFilterParams = field(default_factory=_default_wheel_filter,
                                            metadata={"doc": "wheel- and vehicle-speed filter (the "
                                                             "estimate bounded by the reading, "
                                                             "docs/wheel-filter.md §7)"})
    actuator_compensation: str = choice("first-order", ("off", "first-order", "all"), doc=(
        "lead the feed-forward torque by the actuator's nominal lag + delay, so that the applied "
        "torque follows the planned one (docs/feedback.md §9): 'first-order' only for a first-order "
        "'lag' actuator, which the lead inverts exactly; 'all' also a hydraulic or servo-valve one by "
        "its first-order term (more brief locks in the robustness campaign); no effect with an ideal "
        "actuator"))


@dataclass(frozen=True)
class FlatnessParams(FlatnessFFInnerParams):
    """Parameters of ``flatness`` (feed-forward + inner + outer loop with switching)."""

    outer: OuterLoopParams = field(default_factory=OuterLoopParams,
                                   metadata={"doc": "outer deceleration loop"})
    switch: SwitchParams = field(default_factory=SwitchParams,
                                 metadata={"doc": "switching the outer loop off near the friction peak"})


class FlatnessFFInnerController(FlatnessBaseController):
    """``flatness-ff-inner``: ``flatness-ff`` plus the inner wheel-speed loop (no outer loop).

    The tyre model is evaluated at the measured speed. One braked wheel (the quarter car).
    """

    name = "flatness-ff-inner"
    Params = FlatnessFFInnerParams
    kind = 12

    def loop_values(self) -> dict[str, float]:
        return loop_values(self.params.inner, OuterLoopParams(kind="off"),  # type: ignore[attr-defined]
                           SwitchParams(kind="never"))


class FlatnessController(FlatnessBaseController):
    """``flatness``: the thesis controller, FF + inner loop + outer loop with switching (thesis §6).

    The default controller of the built-in scenarios and of ``flatbrake simulate``.
    """

    name = "flatness"
    Params = FlatnessParams
    kind = FLATNESS_KIND

    def loop_values(self) -> dict[str, float]:
        p: FlatnessParams = self.params  # type: ignore[assignment]
        return loop_values(p.inner, p.outer, p.switch, filter_on(p.wheel_filter, self.env.teeth))
