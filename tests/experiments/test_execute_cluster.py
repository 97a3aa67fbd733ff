"""A study on a cluster started apart: ``dask scheduler`` and two ``dask worker`` processes.

The same jobs give the same rows through ``scheduler=`` (and ``flatbrake compare
--scheduler`` the same ``results.csv``) as in this process.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pandas as pd
import pytest

import flatbrake
from flatbrake.cli import main
from flatbrake.errors import ParameterError
from flatbrake.experiments import execute
from flatbrake.experiments.execute import Job, run_many
from flatbrake.experiments.run import load_scenario
from flatbrake.io.scenario import scenario_to_dict

#: The folder holding the ``flatbrake`` package under test (the workers import it from there).
SRC = Path(flatbrake.__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _dask_command() -> list[str]:
    exe = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    return [exe] if exe else [sys.executable, "-m", "dask"]


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """Address of a scheduler with two single-threaded workers, each its own process."""
    from dask.distributed import Client

    logs = tmp_path_factory.mktemp("dask")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in (str(SRC), os.environ.get("PYTHONPATH"))
                                                       if p)}
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    commands = [["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]]
    commands += [["worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", f"w{i}",
                  "--local-directory", str(logs / f"w{i}")] for i in range(2)]
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for i, args in enumerate(commands):
            with open(logs / f"{i}.log", "wb") as log:
                procs.append(subprocess.Popen([*_dask_command(), *args], stdout=log, stderr=subprocess.STDOUT,
                                              env=env, cwd=logs))
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(2, timeout=120)
            assert len(client.scheduler_info()["workers"]) == 2
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=5)  # a worker closing gracefully can take 30 s; nothing to keep
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def _jobs() -> list[Job]:
    out = []
    for controller in ("full", "slip-pi"):
        for speed in (60.0, 100.0):
            sc = load_scenario("emergency-wet", controller=controller,
                               overrides=[f"initial_speed_kmh={speed}"])
            out.append(Job(f"{controller}/{speed:g}", scenario_to_dict(sc),
                           {"controller": controller, "speed_kmh": speed}))
    return out


def test_the_cluster_gives_the_rows_of_the_local_run(scheduler: str, tmp_path: Path) -> None:
    jobs = _jobs()
    local = run_many(jobs, workers=1, progress=False)
    assert set(local["status"]) == {"ok"}
    remote = run_many(jobs, scheduler=scheduler, progress=False, out=tmp_path / "study.parquet")
    pd.testing.assert_frame_equal(remote, local)
    pd.testing.assert_frame_equal(pd.read_parquet(tmp_path / "study.parquet"), local)


def test_compare_through_the_scheduler_writes_the_local_results(scheduler: str, tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    args = ["compare", "--suite", "r13h-adhesion-wet", "--controllers", "full,constant", "--quiet"]
    assert main([*args, "--jobs", "1", "--out", str(tmp_path / "local")]) == 0, capsys.readouterr().err
    assert main([*args, "--scheduler", scheduler, "--out", str(tmp_path / "remote")]) == 0, \
        capsys.readouterr().err
    local = (tmp_path / "local" / "results.csv").read_text()
    assert (tmp_path / "remote" / "results.csv").read_text() == local
    assert local.count("\n") == 3


def test_an_unreachable_scheduler_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(execute, "CONNECT_TIMEOUT", "2s")
    with pytest.raises(ParameterError, match="cannot connect"):
        run_many(_jobs()[:1], scheduler=f"tcp://127.0.0.1:{_free_port()}", progress=False)
