"""The .tir reader: syntax, case, comments, tables, errors naming file/line/key, belt data."""

from __future__ import annotations

from pathlib import Path

import pytest

from flatbrake.errors import TirFileError
from flatbrake.tyre.tir import (
    parse_tir,
    read_tir,
    rigid_ring_from_tir,
    sample_tir_path,
)
from flatbrake.vehicle.params import RigidRingParams

TEXT = """\
[MDI_HEADER]
FILE_TYPE = 'tir'
$------------------------------------- comment line
! another comment
[model]
FitTyp = 61 $ version
tyreside = 'LEFT  $not a comment'
[Dimension]
UNLOADED_RADIUS = 0.313   $ free radius
width = 2.05E-01
RIM_RADIUS = 1.905D-01
ASPECT_RATIO =
MASS = kg
[SHAPE]
{radial width}
 1.0    0.0
 1.0    0.4
 0.9,   0.9
"""


def test_sections_keys_values() -> None:
    t = parse_tir(TEXT, source="x.tir")
    assert list(t.sections) == ["MDI_HEADER", "MODEL", "DIMENSION", "SHAPE"]
    assert t.get("model", "fittyp") == 61 and isinstance(t.get("MODEL", "FITTYP"), int)
    assert t.fittyp == 61
    assert t.get("MODEL", "TYRESIDE") == "LEFT  $not a comment"
    assert t.number("DIMENSION", "UNLOADED_RADIUS") == 0.313
    assert t.number("DIMENSION", "WIDTH") == 0.205
    assert t.number("DIMENSION", "RIM_RADIUS") == pytest.approx(0.1905, rel=1e-15)
    assert t.get("DIMENSION", "ASPECT_RATIO") is None and not t.has("DIMENSION", "ASPECT_RATIO")
    assert t.get("DIMENSION", "MASS") == "kg"
    assert t.tables["SHAPE"] == ((1.0, 0.0), (1.0, 0.4), (0.9, 0.9))
    assert t.lines[("DIMENSION", "WIDTH")] == 10
    assert t.number_or("DIMENSION", "NOSUCH", 7.0) == 7.0
    assert t.missing("DIMENSION", ["width", "aspect_ratio", "nosuch"]) == ["ASPECT_RATIO", "NOSUCH"]


@pytest.mark.parametrize(
    ("section", "key", "fragment"),
    [
        ("NOSUCH", "X", r"x\.tir: section \[NOSUCH\] is missing"),
        ("DIMENSION", "NOSUCH", r"\[DIMENSION\] NOSUCH is missing"),
        ("DIMENSION", "ASPECT_RATIO", r"line 12: \[DIMENSION\] ASPECT_RATIO is blank"),
        ("DIMENSION", "MASS", r"line 13: \[DIMENSION\] MASS = 'kg' is not a number"),
    ],
)
def test_number_errors_name_the_key(section: str, key: str, fragment: str) -> None:
    t = parse_tir(TEXT, source="x.tir")
    with pytest.raises(TirFileError, match=fragment):
        t.number(section, key)


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("FNOMIN = 4000\n[VERTICAL]\n", r"f\.tir, line 1: FNOMIN appears before any \[SECTION\]"),
        ("[A]\nX = 1\nx = 2\n", r"line 3: \[A\] X is given twice \(first on line 2\)"),
        ("[A]\n[B]\n[a]\n", r"line 3: section \[A\] appears twice"),
        ("[A]\nX = 'open\n", r"line 2: unterminated quoted string"),
        ("[A]\nthis is not a line\n", r"line 2: cannot read 'this is not a line'"),
        ("$ only comments\n", r"no \[SECTION\] found"),
    ],
)
def test_syntax_errors_name_file_and_line(text: str, fragment: str) -> None:
    with pytest.raises(TirFileError, match=fragment):
        parse_tir(text, source="f.tir")


def test_unreadable_file_is_named(tmp_path: Path) -> None:
    missing = tmp_path / "nosuch.tir"
    with pytest.raises(TirFileError, match=r"nosuch\.tir"):
        read_tir(missing)


def test_sample_is_package_data_with_belt_data() -> None:
    path = sample_tir_path()
    assert path.is_file() and path.parent.name == "tir"
    t = read_tir(path)
    assert t.fittyp == 61
    for section in ("MODEL", "DIMENSION", "OPERATING_CONDITIONS", "INERTIA", "VERTICAL", "STRUCTURAL",
                    "SCALING_COEFFICIENTS", "LONGITUDINAL_COEFFICIENTS"):
        assert section in t.sections
    assert rigid_ring_from_tir(t) == {"belt_mass": 7.0, "belt_inertia": 0.6, "freq_long": 80.0,
                                      "freq_windup": 70.0, "damp_long": 0.04, "damp_windup": 0.04}
    assert RigidRingParams.from_tir(t) == RigidRingParams()


def test_missing_belt_data_is_named() -> None:
    t = parse_tir("[INERTIA]\nBELT_MASS = 7\nBELT_IYY =\n[STRUCTURAL]\nFREQ_LONG = 80\n", source="b.tir")
    with pytest.raises(TirFileError, match=r"b\.tir: rigid-ring data missing: \[INERTIA\] BELT_IYY, "
                                           r"\[STRUCTURAL\] FREQ_WINDUP"):
        rigid_ring_from_tir(t)
