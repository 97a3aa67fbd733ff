"""A comparison's files say what was run, each run's scenario file replays it, no stale entries."""

from __future__ import annotations

import hashlib
import json
import os
import stat
from pathlib import Path

import pytest

from flatbrake._version import __version__
from flatbrake.cli import main
from flatbrake.experiments.compare import Comparison, RunOutcome, compare, serial_runner
from flatbrake.experiments.suite import Suite
from flatbrake.io.scenario import load_scenario
from flatbrake.report.compare_files import write_comparison
from flatbrake.report.tables import results_markdown

SCENARIO = "r13h-adhesion-dry"


@pytest.fixture(scope="module")
def one_run() -> Comparison:
    sc = load_scenario(SCENARIO, overrides=["initial_speed_kmh=30"])
    return compare(Suite("one", (sc,)), ["constant"], runner=serial_runner)


def _fake(names: tuple[str, ...]) -> Comparison:
    suite = Suite("fake", tuple(load_scenario(n) for n in names), source="test")
    outs = tuple(RunOutcome(n, c, summary={"stopped": n != names[-1], "stop_reason": "standstill"
                                           if n != names[-1] else "t_max", "stopping_distance_m": 1.0})
                 for n in names for c in ("constant", "full"))
    return Comparison(suite, ("constant", "full"), outs)


def test_meta_json_and_scenario_files(tmp_path: Path) -> None:
    cmp = _fake(("r13h-adhesion-dry", "emergency-wet"))
    out = write_comparison(cmp, tmp_path / "cmp", report=False)
    meta = json.loads((out / "meta.json").read_text())
    assert meta["flatbrake_version"] == __version__ and meta["created_utc"].endswith("Z")
    assert meta["suite"] == {"name": "fake", "source": "test",
                             "scenarios": ["r13h-adhesion-dry", "emergency-wet"]}
    assert meta["controllers"] == ["constant", "full"] and meta["overrides"] == []
    assert [(r["scenario"], r["controller"]) for r in meta["runs"]] == [(o.scenario, o.controller)
                                                                        for o in cmp.outcomes]
    for r in meta["runs"]:
        path = out / r["scenario_file"]
        assert r["scenario_file"] == f"scenarios/{r['scenario']}/{r['controller']}.toml"
        assert hashlib.sha256(path.read_bytes()).hexdigest() == r["scenario_sha256"]
        replay = load_scenario(path)
        assert replay.name == r["scenario"] and replay.controller.name == r["controller"]
    assert [r["stop_reason"] for r in meta["runs"]] == ["standstill", "standstill", "t_max", "t_max"]
    md = (out / "results.md").read_text()
    title, blank, line, rest = md.split("\n", 3)
    assert title == "# flatbrake compare: suite `fake`" and blank == ""
    assert line.startswith(f"flatbrake {__version__}, {meta['created_utc']}; ")
    assert f"{title}\n{rest}" == results_markdown(cmp)                    # the tables unchanged


def test_a_smaller_comparison_leaves_no_stale_entries(one_run: Comparison, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    old = os.umask(0o022)
    try:
        write_comparison(_fake(("emergency-wet", "comfort-dry")), out, report=False)
        (out / "notes.txt").write_text("mine")
        write_comparison(one_run, out, report=True)
        assert sorted(p.name for p in (out / "scenarios").iterdir()) == [SCENARIO]
        assert (out / "report.html").exists()
        write_comparison(one_run, out, report=False)
    finally:
        os.umask(old)
    assert sorted(p.name for p in out.iterdir()) == ["meta.json", "notes.txt", "results.csv", "results.md",
                                                     "runs", "scenarios"]
    assert [p.name for p in tmp_path.iterdir()] == ["cmp"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o755
    assert {stat.S_IMODE(p.stat().st_mode) for p in out.rglob("*") if p.is_file() and p.name != "notes.txt"} \
        == {0o644}
    assert {stat.S_IMODE(p.stat().st_mode) for p in out.rglob("*") if p.is_dir()} == {0o755}


def test_run_scenario_file_replays_the_run(one_run: Comparison, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    out = write_comparison(one_run, tmp_path / "cmp", report=False)
    entry = json.loads((out / "meta.json").read_text())["runs"][0]
    code = main(["simulate", "--scenario", str(out / entry["scenario_file"]), "--out", str(tmp_path / "sim"),
                 "--quiet", "--no-plot"])
    assert code == 0, capsys.readouterr().err
    again = json.loads((tmp_path / "sim" / "summary.json").read_text())
    assert again.pop("run")["scenario_sha256"] == entry["scenario_sha256"]
    assert again == dict(one_run.outcomes[0].summary)
