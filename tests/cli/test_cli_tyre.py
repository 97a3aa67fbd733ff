"""Command-line contract of ``flatbrake tyre``: columns, exit status, one-line errors."""

from __future__ import annotations

import csv
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from flatbrake.cli import main
from flatbrake.constants import G
from flatbrake.tyre.lugre import LUGRE_SET_B


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


MODELS = ["brush", "lugre-lumped", "lugre-distributed", "burckhardt", "magic-formula"]


@pytest.mark.parametrize("model", MODELS)
def test_curve_writes_exact_columns(tmp_path: Path, capsys: pytest.CaptureFixture[str], model: str) -> None:
    out = tmp_path / "curve.csv"
    code, text, err = run(capsys, "tyre", "curve", "--model", model, "--points", "21", "--out", str(out))
    assert code == 0, err
    assert "peak_mu" in text
    with out.open() as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["practical_slip", "theoretical_slip", "brake_force_n"]
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (21, 3)
    assert data[0, 0] == 0.0 and data[-1, 0] == 1.0
    np.testing.assert_allclose(data[:-1, 1], data[:-1, 0] / (1 - data[:-1, 0]), rtol=1e-8)
    assert np.isinf(data[-1, 1])
    assert abs(data[0, 2]) < 1e-6 * 4000.0  # no force at free rolling
    assert np.all(data[1:, 2] > 0.0)


def test_lumped_curve_matches_library(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c.csv"
    code, _, err = run(capsys, "tyre", "curve", "--model", "lugre-lumped", "--vx", "10", "--fn", "4000",
                       "--points", "11", "--out", str(out))
    assert code == 0, err
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 2], LUGRE_SET_B.steady_force(data[:, 0], 10.0, 4000.0), rtol=1e-9)


def test_brush_slip_angle_adds_lateral_column(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "c.csv"
    code, _, err = run(capsys, "tyre", "curve", "--model", "brush", "--slip-angle-deg", "5",
                       "--slip-max", "0.5", "--points", "11", "--out", str(out))
    assert code == 0, err
    assert out.read_text().splitlines()[0] == "practical_slip,theoretical_slip,brake_force_n,lateral_force_n"


def test_param_override_changes_curve(capsys: pytest.CaptureFixture[str]) -> None:
    code, text, _ = run(capsys, "tyre", "curve", "--model", "burckhardt", "--param", "c1=0.6",
                        "--param", "c3=0.0", "--fn", str(G))
    assert code == 0
    peak = float(next(line for line in text.splitlines() if line.startswith("peak_mu")).split()[1])
    assert peak < 0.61


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["tyre", "curve", "--model", "lugre-lumped", "--param", "sigma0=-1"], "sigma0"),
        (["tyre", "curve", "--model", "lugre-lumped", "--param", "mu_c=nan"], "mu_c"),
        (["tyre", "curve", "--model", "lugre-lumped", "--param", "nosuch=1"], "nosuch"),
        (["tyre", "curve", "--model", "brush", "--param", "mu=0"], "mu"),
        (["tyre", "curve", "--model", "lugre-lumped", "--fn", "-5"], "fn"),
        (["tyre", "curve", "--model", "magic-formula", "--tir", "/nonexistent/x.tir"], "x.tir"),
        (["tyre", "curve", "--model", "nosuchmodel"], "nosuchmodel"),
    ],
)
def test_bad_input_is_one_line_exit_2(
    capsys: pytest.CaptureFixture[str], args: list[str], fragment: str
) -> None:
    code, _, err = run(capsys, *args)
    assert code == 2
    assert fragment in err
    assert "Traceback" not in err
    # exactly one error line (click's usage errors add a usage hint above it)
    error_lines = [line for line in err.splitlines() if line.startswith(("flatbrake: error:", "Error:"))]
    assert len(error_lines) == 1 and fragment in error_lines[0]


def test_failed_run_leaves_no_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "curve.csv"
    code, _, _ = run(capsys, "tyre", "curve", "--param", "sigma0=-1", "--out", str(out))
    assert code == 2
    assert list(tmp_path.iterdir()) == []


def test_params_prints_toml(capsys: pytest.CaptureFixture[str]) -> None:
    import tomllib

    code, text, err = run(capsys, "tyre", "params", "--model", "lugre-lumped")
    assert code == 0, err
    data = tomllib.loads(text)
    assert data["tyre"]["sigma0"] == pytest.approx(LUGRE_SET_B.sigma0)


@pytest.mark.parametrize("mask", [0o022, 0o027])
def test_written_file_follows_the_umask(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        mask: int) -> None:
    out = tmp_path / "curve.csv"
    old = os.umask(mask)
    try:
        code, _, err = run(capsys, "tyre", "curve", "--model", "brush", "--points", "5", "--out", str(out))
    finally:
        os.umask(old)
    assert code == 0, err
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~mask
