"""The scenario's controller table resolved against the registry when a run is built or loaded."""

from __future__ import annotations

import tomllib

import pytest

from flatbrake.errors import ScenarioError
from flatbrake.experiments.run import build_run, load_scenario, resolve_controller, scenario_toml
from flatbrake.io import scenario as schema


def test_nested_controller_tables_load_override_and_round_trip() -> None:
    s = load_scenario("nominal-emergency-dry", overrides=["controller.params.filter.omega=30",
                                                          "controller.params.model.mu_factor=0.9",
                                                          "controller.params.model.tyre.kappa=3.5"])
    assert s.controller.name == "flatness"
    m = s.controller.mapping()
    assert m["filter"] == {"order": 3, "omega": 30.0}
    assert m["model"]["mu_factor"] == 0.9 and m["model"]["tyre"]["kappa"] == 3.5
    assert m["inner"]["kind"] == "pi" and m["switch"]["kind"] == "model"  # defaults filled in
    text = scenario_toml(s)
    assert "[controller.params.model.tyre]" in text and "\nomega = 30.0  # rad/s" in text
    back = schema.scenario_from_dict(tomllib.loads(text))
    assert back == s and hash(back) == hash(s)
    assert resolve_controller(s) is s   # resolved once: nothing left to fill in


@pytest.mark.parametrize(("override", "match"), [
    ("controller.params.filter.omeg=30", r"controller\.params\.filter: unknown key\(s\) omeg"),
    ("controller.params.model.tyre.mu_s=-1", r"controller\.params\.model\.tyre\.mu_s = -1\.0 is outside"),
    ("controller.params.model.mu_factor=9",
     r"controller\.params\.model\.mu_factor = 9\.0 is outside .*\[0\.2, 5\]"),
    ("controller.params.inner.kind=pid", r"controller\.params\.inner\.kind = 'pid' is not one of"),
    ("controller.params.model.surface=mud", r"controller\.params\.model\.surface = 'mud' is not a built-in"),
    ("controller.params.filter.omega=nan", r"controller\.params\.filter\.omega"),
])
def test_nested_controller_errors_name_the_key_path(override: str, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        load_scenario("emergency-dry", overrides=[override])


def test_one_key_of_a_group_with_controller_defaults_keeps_the_others() -> None:
    # flatness's limiter is a 'decel' cut with a 1.5 % margin, its filter 100 rad/s: setting
    # one key of either table changes that key only, not the group back to its class defaults
    s = load_scenario("emergency-dry", overrides=["controller.params.limiter.margin=0.02",
                                                  "controller.params.filter.order=4"])
    m = s.controller.mapping()
    assert m["limiter"]["kind"] == "decel" and m["limiter"]["margin"] == 0.02
    assert m["filter"] == {"order": 4, "omega": 100.0}


def test_changing_the_controller_fills_in_its_defaults() -> None:
    s = load_scenario("emergency-dry", overrides=["controller.params.torque=900", "controller.name=constant"])
    assert s.controller.mapping() == {"torque": 900.0, "ramp_time": 0.0, "only_wheel": -1}


def test_unknown_controller_is_named_on_load_and_when_built() -> None:
    # an error the override causes names the override (docs/scenarios.md, "Validation")
    with pytest.raises(ScenarioError,
                       match=r"^--set controller\.name=abs: controller\.name = 'abs' is not one of: .*full"):
        load_scenario("emergency-dry", overrides=["controller.name=abs"])
    raw = schema.load_scenario("emergency-dry", overrides=["controller.name=abs"])
    with pytest.raises(ScenarioError, match=r"controller\.name = 'abs' is not one of"):
        build_run(raw)


def test_build_run_resolves_a_raw_scenario() -> None:
    raw = schema.load_scenario("emergency-dry", overrides=["controller.name=constant",
                                                           "controller.params.torque=900"])
    setup = build_run(raw)
    assert setup.scenario.controller.mapping() == {"torque": 900.0, "ramp_time": 0.0, "only_wheel": -1}
    assert setup.controller.params.torque == 900.0
