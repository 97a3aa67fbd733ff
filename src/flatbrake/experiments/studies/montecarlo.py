"""Randomised campaigns: stops drawn from the distributions of a study file (``docs/studies.md`` §3).

Case ``i`` of a campaign is a pure function of ``(study seed, i)``: its random numbers come
from ``numpy.random.default_rng([seed, i])``, a fixed count per ``[[vary]]`` entry (drawn
whether or not the entry applies), so a case does not depend on how many cases are run
nor on the other entries' conditions. Every controller brakes the same cases (same road,
speed, actuator, sensors and noise seed); keys under ``controller.params.`` apply to the
controllers that have them.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from flatbrake.errors import ScenarioError
from flatbrake.experiments.run import load_scenario, with_controller
from flatbrake.experiments.studies.common import Job, job, mapping_of, scenario_of
from flatbrake.io.overrides import apply_dict_overrides, deepcopy_tree
from flatbrake.io.scenario import apply_overrides
from flatbrake.io.study import StudySpec, VarySpec
from flatbrake.io.toml_write import format_value

__all__ = [
    "Case",
    "campaign_summary",
    "draw_case",
    "failing_runs",
    "montecarlo_jobs",
    "paired_ratio",
    "replay_files",
    "worst_runs",
]

#: Metrics whose median per controller the summary also gives (besides any ``*modulation*`` column).
MEDIAN_KEYS: tuple[str, ...] = ("decel_rms_error_m_s2", "max_slip", "torque_tv_nm_per_s")
#: Summary key of the lock time above 15 km/h (a lock counts when it is > 0).
LOCK_KEY = "wheel_lock_time_s"


@dataclass(frozen=True)
class Case:
    """The draws of one case: ``(key, value)`` per applicable entry, the mu-jump, the noise seed."""

    index: int
    values: tuple[tuple[str, Any], ...]
    jump_surface: str
    jump_at: float
    seed: int


def _draw(v: VarySpec, u: float) -> Any:
    """The value of entry ``v`` at the uniform number ``u`` in [0, 1) (inverse CDF)."""
    if v.dist == "uniform":
        return v.lo + (v.hi - v.lo) * u
    if v.dist == "loguniform":
        return math.exp(math.log(v.lo) + (math.log(v.hi) - math.log(v.lo)) * u)
    if v.dist == "integers":
        return int(min(v.lo + math.floor(u * (v.hi - v.lo + 1)), v.hi))
    if v.dist == "normal":
        x = (
            v.mean
            if v.std == 0.0
            else statistics.NormalDist(v.mean, v.std).inv_cdf(min(max(u, 1e-12), 1 - 1e-12))
        )
        return min(max(x, v.lo), v.hi)
    weights = np.asarray(v.weights or [1.0] * len(v.values), dtype=float)
    edges = np.cumsum(weights) / weights.sum()
    return v.values[int(min(np.searchsorted(edges, u, side="right"), len(v.values) - 1))]


def draw_case(spec: StudySpec, index: int) -> Case:
    """The draws of case ``index`` (conditions of ``when_key`` applied)."""
    rng = np.random.default_rng([spec.seed, index])
    u = rng.random(len(spec.vary) + 2)
    seed = int(rng.integers(0, 2**31 - 1))
    drawn: dict[str, Any] = {}
    for v, ui in zip(spec.vary, u, strict=False):
        if v.when_key and drawn.get(v.when_key) not in v.when_in:
            continue
        drawn[v.key] = _draw(v, float(ui))
    jump, at = "", math.nan
    mj = spec.mu_jump
    if mj.probability > 0.0 and u[-2] < mj.probability:
        # the second of the two numbers picks the surface and, rescaled, the position
        w = float(u[-1])
        jump = mj.surfaces[min(int(w * len(mj.surfaces)), len(mj.surfaces) - 1)]
        frac = w * len(mj.surfaces) - math.floor(w * len(mj.surfaces))
        at = mj.at[0] + (mj.at[1] - mj.at[0]) * frac
    return Case(index=index, values=tuple(drawn.items()), jump_surface=jump, jump_at=at, seed=seed)


def _has_path(data: Mapping[str, Any], key: str) -> bool:
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False
        node = node[part]
    return True


def jump_start(data: Mapping[str, Any], case: Case) -> float:
    """Where the case's second road segment starts (m): ``jump_at`` x d_ideal on the first surface.

    d_ideal of the case's speed, plant and first surface (``docs/metrics.md``), with the numpy
    peak finder (:func:`flatbrake.sim.metrics.numpy_peaks`); NaN without a jump (none drawn,
    or the drawn surface is the first one).
    """
    from flatbrake.sim.metrics import ideal_stopping_distance, numpy_peaks

    first = data["road"]["segments"][0]["surface"]
    if not case.jump_surface or case.jump_surface == first:
        return math.nan
    sc = scenario_of(data)
    road = sc.road.replace(segments=sc.road.segments[:1])
    ideal = sc.tyre.kind == "lugre-ideal"
    # the position is part of the case's scenario: the numpy peak finder keeps its last bit
    # (the compiled one agrees to round-off only; the closed loop is sensitive to that bit)
    with numpy_peaks():
        d = ideal_stopping_distance(sc.v0, sc.plant, road, sc.surface_map(), ideal_tyre=ideal)
    return float(case.jump_at * d)


def case_mapping(
    base: Mapping[str, Any], spec: StudySpec, case: Case, *, start: float | None = None, validate: bool = True
) -> dict[str, Any]:
    """The job mapping of ``case`` on ``base`` (a resolved scenario mapping with its controller).

    ``start``: the mu-jump's position (:func:`jump_start`, computed here when None).
    ``validate``: build the scenario to check it (errors name the study and the case);
    without, the mapping is the base with the drawn values set, which the run validates
    (:func:`montecarlo_jobs` checks every entry's extreme values once instead).
    """
    params = base["controller"]["params"]
    items = [f"sensors.seed={case.seed}"]
    for key, value in case.values:
        if key.startswith("controller.params.") and not _has_path(params, key[len("controller.params.") :]):
            continue
        items.append(f"{key}={format_value(value)}")
    try:
        data = apply_dict_overrides(dict(base), items)
        _set_jump(data, case, jump_start(data, case) if start is None else start)
        return mapping_of(scenario_of(data)) if validate else data
    except ScenarioError as exc:
        raise ScenarioError(
            f"study {spec.source}: case {case.index} ({base['controller']['name']}): {exc}"
        ) from None


def _set_jump(data: dict[str, Any], case: Case, at: float) -> dict[str, Any]:
    """``data`` with the case's mu-jump segment from ``at`` (m) on; unchanged for a NaN ``at``."""
    if math.isfinite(at):
        data["road"]["segments"] = [data["road"]["segments"][0], {"start": at, "surface": case.jump_surface}]
    return data


def _extremes(v: VarySpec) -> list[Any]:
    """The values of an entry that bound what it can draw (each is checked against the scenario)."""
    if v.dist == "choice":
        return list(v.values)
    if v.dist == "normal":
        return [x for x in (v.lo, v.mean, v.hi) if math.isfinite(x)]
    return [v.lo, v.hi]


def check_entries(spec: StudySpec, bases: Mapping[str, Mapping[str, Any]]) -> None:
    """Every ``[[vary]]`` entry's extreme values and the mu-jump surfaces, set on each base.

    Raises
    ------
    ScenarioError
        Naming the study, the entry (``vary[i]``), the key and value, and the scenario's complaint.
    """
    for name, base in bases.items():
        params = base["controller"]["params"]
        for i, v in enumerate(spec.vary):
            if v.controller_key and not _has_path(params, v.key[len("controller.params.") :]):
                continue
            for value in _extremes(v):
                item = f"{v.key}={format_value(value)}"
                try:
                    scenario_of(apply_dict_overrides(dict(base), [item]))
                except ScenarioError as exc:
                    raise ScenarioError(f"study {spec.source}: vary[{i}] ({name}): {exc}") from None
        for surface in spec.mu_jump.surfaces if spec.mu_jump.probability > 0.0 else ():
            data = deepcopy_tree(base)
            data["road"]["segments"] = [data["road"]["segments"][0], {"start": 1.0, "surface": surface}]
            try:
                scenario_of(data)
            except ScenarioError as exc:
                raise ScenarioError(f"study {spec.source}: mu_jump.surfaces ({name}): {exc}") from None


def _tags(spec: StudySpec, case: Case, controller: str, mapping: Mapping[str, Any]) -> dict[str, Any]:
    drawn = dict(case.values)
    tags: dict[str, Any] = {"study": spec.name, "case": case.index, "controller": controller}
    for v in spec.vary:
        applies = v.key in drawn and (
            not v.controller_key
            or _has_path(mapping["controller"]["params"], v.key[len("controller.params.") :])
        )
        value = drawn.get(v.key) if applies else None
        if v.dist == "choice" and (value is None or isinstance(value, str)):
            tags[v.key] = "" if value is None else value
        elif isinstance(value, bool) or value is None:
            tags[v.key] = math.nan if value is None else float(value)
        else:
            tags[v.key] = value
    tags["surface"] = mapping["road"]["segments"][0]["surface"]
    segs = mapping["road"]["segments"]
    tags["mu_jump_surface"] = segs[1]["surface"] if len(segs) > 1 else ""
    tags["mu_jump_at_m"] = float(segs[1]["start"]) if len(segs) > 1 else math.nan
    tags["noise_seed"] = case.seed
    return tags


def montecarlo_jobs(
    spec: StudySpec, n: int, *, controllers: Sequence[str] | None = None, start: int = 0
) -> list[Job]:
    """The jobs of cases ``start .. start + n - 1`` of ``spec``, for each controller.

    Raises
    ------
    ScenarioError
        An unknown base scenario or controller, or a ``[[vary]]`` key or value that the
        scenario does not accept (the study file, the entry or case and the key named). The
        first case is validated in full, the others by the entry checks of
        :func:`check_entries` (each run validates its scenario again).
    """
    if n < 1:
        raise ScenarioError(f"--n = {n} must be at least 1")
    names = list(controllers or spec.controllers)
    base = load_scenario(spec.base)
    bases = {}
    for name in names:
        try:
            bases[name] = mapping_of(apply_overrides(with_controller(base, name), spec.set))
        except ScenarioError as exc:
            raise ScenarioError(f"study {spec.source}: controller {name}: {exc}") from None
    check_entries(spec, bases)
    jobs: list[Job] = []
    for i in range(start, start + n):
        case = draw_case(spec, i)
        # each controller's mapping built once; the jump's position from the first one's
        drawn = {n: case_mapping(bases[n], spec, case, start=math.nan, validate=False) for n in names}
        at = jump_start(drawn[names[0]], case)
        for name in names:
            m = _set_jump(drawn[name], case, at)
            if i == start:
                case_mapping(bases[name], spec, case, start=at)  # the first case in full
            jobs.append(
                job(f"montecarlo/{spec.name}/s{spec.seed}/{i:06d}/{name}", m, _tags(spec, case, name, m))
            )
    return jobs


def _num(frame: Any, key: str) -> Any:
    if key not in frame:
        return np.full(len(frame), np.nan)
    return frame[key].astype(float).to_numpy()


def paired_ratio(frame: Any, reference: str) -> Any:
    """Per row: its stopping distance over ``reference``'s on the same case (NaN where either failed)."""
    d = _num(frame, "stopping_distance_m")
    ref = {
        int(c): dd
        for c, dd, ctrl in zip(frame["case"], d, frame["controller"], strict=True)
        if ctrl == reference
    }
    return np.array(
        [
            dd / ref.get(int(c), np.nan) if ref.get(int(c)) else np.nan
            for c, dd in zip(frame["case"], d, strict=True)
        ]
    )


def campaign_summary(frame: Any, reference: str | None = None) -> Any:
    """Per controller: runs, failed, non-finite, no stop, locks above 15 km/h, d/d_ideal statistics.

    With ``reference`` (a controller of the campaign): the median and the largest ratio of a
    controller's stopping distance to the reference's on the same cases. Columns whose name
    holds ``modulation`` (the torque-modulation metric) and those of :data:`MEDIAN_KEYS`
    get their median.
    """
    import pandas as pd

    rows = []
    ratio_ref = paired_ratio(frame, reference) if reference else None
    mod_cols = [c for c in frame.columns if "modulation" in c or c in MEDIAN_KEYS]
    for ctrl, grp in frame.groupby("controller", sort=False):
        ok = grp["status"] == "ok"
        r = _num(grp[ok], "distance_ratio")
        stopped = grp[ok]["stopped"].astype(bool) if "stopped" in grp else pd.Series([], dtype=bool)
        row = {
            "controller": ctrl,
            "runs": len(grp),
            "ok": int(ok.sum()),
            "failed": int((grp["status"] == "failed").sum()),
            "non_finite": int((grp["status"] == "non_finite").sum()),
            "no_stop": int((~stopped).sum()),
            "locks_above_15_kmh": int(np.sum(_num(grp[ok], LOCK_KEY) > 0.0)),
            "ratio_median": _stat(np.nanmedian, r),
            "ratio_p95": _stat(lambda a: np.nanpercentile(a, 95), r),
            "ratio_max": _stat(np.nanmax, r),
        }
        for c in mod_cols:
            row[f"{c}_median"] = _stat(np.nanmedian, _num(grp[ok], c))
        if ratio_ref is not None:
            rr = ratio_ref[np.asarray(frame["controller"] == ctrl)]
            row[f"d_over_{reference}_median"] = _stat(np.nanmedian, rr)
            row[f"d_over_{reference}_max"] = _stat(np.nanmax, rr)
        rows.append(row)
    return pd.DataFrame(rows)


def _stat(fn: Any, a: Any) -> float:
    a = np.asarray(a, dtype=float)
    return float(fn(a)) if np.isfinite(a).any() else math.nan


def failing_runs(frame: Any) -> Any:
    """Rows of runs that failed, were not finite, did not stop or locked above 15 km/h."""
    bad = frame["status"] != "ok"
    if "stopped" in frame:
        bad |= ~frame["stopped"].fillna(False).astype(bool)
    bad |= _num(frame, LOCK_KEY) > 0.0
    return frame[bad]


def worst_runs(frame: Any, k: int = 5, key: str = "distance_ratio") -> Any:
    """Per controller the ``k`` successful runs with the largest ``key``."""
    import pandas as pd

    parts = []
    for _, grp in frame[frame["status"] == "ok"].groupby("controller", sort=False):
        g = grp.assign(_v=_num(grp, key)).sort_values("_v", ascending=False, na_position="last")
        parts.append(g.head(k).drop(columns="_v"))
    return pd.concat(parts) if parts else frame.head(0)


def replay_files(frame: Any, jobs: Sequence[Job], worst: int = 5) -> dict[str, str]:
    """Scenario files (name -> TOML) of the failing runs and of the ``worst`` runs per controller.

    ``flatbrake simulate --scenario FILE`` replays each run exactly (the job's resolved
    scenario, noise seed included). Names are the run ids without their hash, ``/`` as ``_``.
    """
    import pandas as pd

    from flatbrake.experiments.studies.common import replay_toml

    picked = pd.concat([failing_runs(frame), worst_runs(frame, worst) if worst else frame.head(0)])
    by_id = {j[0]: j[1] for j in jobs}
    return {
        f"{rid.partition('#')[0].replace('/', '_')}.toml": replay_toml(by_id[rid])
        for rid in dict.fromkeys(picked["run_id"])
        if rid in by_id
    }
