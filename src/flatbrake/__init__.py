"""flatbrake: model-based continuous brake control including tyre behaviour.

Sub-packages follow the field's vocabulary:

- :mod:`flatbrake.tyre` -- brush, Dahl, LuGre (point, distributed, lumped), Burckhardt,
  Magic Formula, and the empirical parameterisation of the lumped LuGre model;
- :mod:`flatbrake.vehicle` -- plants (quarter car, rigid ring), actuators, road;
- :mod:`flatbrake.control` -- the flatness-based brake controller and baselines;
- :mod:`flatbrake.sim` -- the fast simulator, its result object and the metrics;
- :mod:`flatbrake.analysis` -- linearisation, stability, sensitivity;
- :mod:`flatbrake.io` -- the scenario schema and TOML files;
- :mod:`flatbrake.experiments` -- running scenarios, suites, comparisons, the R13-H sweep;
- :mod:`flatbrake.report` -- tables, plots, figures, the HTML report.

The Python API at the top level, loaded on first use so that ``import flatbrake`` stays
fast: :func:`simulate`, :func:`load_scenario`, :func:`summary`, :func:`compare`,
:func:`register_controller` (:mod:`flatbrake.api`).

All quantities are SI; sign conventions are those of ``docs/conventions.md``
(``vr = vx - re Omega`` > 0 while braking, brake force ``Fb`` > 0 while braking).
"""

from flatbrake._version import __version__
from flatbrake.errors import (
    DomainError,
    FitError,
    FlatbrakeError,
    ParameterError,
    ScenarioError,
    TirFileError,
)

# not ``typing.TYPE_CHECKING``: importing typing would triple the time of ``import flatbrake``
TYPE_CHECKING = False
if TYPE_CHECKING:
    from flatbrake.api import compare, load_scenario, register_controller, simulate, summary

#: Names served by :mod:`flatbrake.api`, imported on first access.
_API = ("compare", "load_scenario", "register_controller", "simulate", "summary")

__all__ = [
    "DomainError",
    "FitError",
    "FlatbrakeError",
    "ParameterError",
    "ScenarioError",
    "TirFileError",
    "__version__",
    "compare",
    "load_scenario",
    "register_controller",
    "simulate",
    "summary",
]


def __getattr__(name: str) -> object:
    if name in _API:
        from flatbrake import api

        value = getattr(api, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flatbrake' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
