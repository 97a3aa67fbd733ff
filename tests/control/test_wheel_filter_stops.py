"""The flatness controller's wheel filter in whole stops: the noise kept out of the torque, no lock
behind a slow brake."""

from __future__ import annotations

import functools

from flatbrake.experiments.run import load_scenario, run_scenario
from flatbrake.experiments.summary import summary
from flatbrake.io.scenario import apply_overrides

#: A stop of the robustness campaign (docs/studies.md §5, case 119) that locked the wheel: 40 km/h on
#: dry asphalt, a 25 ms brake lag, 0.26 rad/s of wheel-speed noise on a 59-tooth wheel, model errors
LAGGING = (
    "initial_speed_kmh=40.51", "actuator.kind=lag", "actuator.tau=0.02463",
    "sensors.wheel_speed_noise=0.2627", "sensors.accel_noise=0.0395", "sensors.vx_noise=0.0115",
    "sensors.teeth=59", "sensors.seed=1025346057",
    "controller.params.model.mass_factor=1.0679", "controller.params.model.normal_load_factor=1.0877",
    "controller.params.model.radius_factor=1.0882", "controller.params.model.inertia_factor=1.1131",
    "controller.params.model.sigma0_factor=1.1209", "controller.params.model.mu_factor=1.0923",
)


@functools.cache
def _summary(name: str, overrides: tuple[str, ...] = ()) -> dict:
    sc = apply_overrides(load_scenario(name), list(overrides))
    return summary(run_scenario(sc), sc, adhesion=False)


def _assert_noisy_stop_cuts_modulation(off: str, share: float) -> None:
    """``noisy-emergency-dry`` as it is against the same stop with the override ``off``: no lock, less
    than ``share`` of the modulation, the stop within 0.1 %."""
    noisy = _summary("noisy-emergency-dry")
    without = _summary("noisy-emergency-dry", (off,))
    assert noisy["wheel_lock_time_s"] == 0.0
    assert noisy["torque_modulation_nm_per_s"] < share * without["torque_modulation_nm_per_s"]
    assert abs(noisy["stopping_distance_m"] / without["stopping_distance_m"] - 1.0) < 1e-3


def test_wheel_speed_noise_stays_out_of_the_torque() -> None:
    # noisy-emergency-dry: the noise band of the inner loop's proportional term (docs/wheel-filter.md
    # §6) cuts the torque modulation the wheel-speed noise causes (measured 310.6 -> 188.6 N m/s),
    # the stop unchanged
    _assert_noisy_stop_cuts_modulation("controller.params.inner.noise_band=0", 0.7)


def test_noise_on_a_road_better_than_the_prior_stays_out_of_the_torque() -> None:
    # noisy-emergency-dry: the estimate jumps above the dry prior with the first noisy points past the
    # slip gate; the model follows an estimate above the prior low-passed (docs/friction-estimation.md
    # §5; measured 195.4 -> 102.5 N m/s), the stop within 0.1 %
    _assert_noisy_stop_cuts_modulation("controller.params.estimator.above_prior_time=0", 0.6)


def test_noisy_stop_modulates_at_most_twice_the_noise_free_one() -> None:
    # the accelerometer's noise reaches the plan through the outer loop's jerk estimate; with
    # filtered measurements its derivative time is 50 ms instead of 20 (docs/feedback.md §3;
    # measured 102.5 -> 60.1 N m/s against 39.4 for the same stop with ideal sensors)
    noisy = _summary("noisy-emergency-dry")
    ideal = _summary("emergency-dry")
    fast = _summary("noisy-emergency-dry", ("controller.params.outer.filtered_derivative_time=0.02",))
    assert noisy["torque_modulation_nm_per_s"] <= 2.0 * ideal["torque_modulation_nm_per_s"]
    assert noisy["torque_modulation_nm_per_s"] < 0.7 * fast["torque_modulation_nm_per_s"]
    assert noisy["distance_ratio"] <= 1.05 and noisy["wheel_lock_time_s"] == 0.0


def test_lagging_brake_with_noise_does_not_lock_the_wheel() -> None:
    # the wheel filter's estimate stays below the reading of a decelerating wheel (docs/wheel-filter.md
    # §7): the inner loop sees the wheel fall over the peak behind the lagging brake and releases
    s = _summary("emergency-dry", LAGGING)
    off = _summary("emergency-dry", (*LAGGING, "controller.params.wheel_filter.reading_bound=0"))
    assert s["wheel_lock_time_s"] == 0.0
    assert off["wheel_lock_time_s"] > 0.0
