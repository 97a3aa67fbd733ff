"""Reader of TNO / MF-Tyre tyre property files (``.tir``).

The format (MF-Tyre/MF-Swift user manual; the ADAMS ``PAC2002`` files use the same
layout) is INI-like:

* ``[SECTION]`` headers, e.g. ``[MODEL]``, ``[DIMENSION]``, ``[OPERATING_CONDITIONS]``,
  ``[INERTIA]``, ``[VERTICAL]``, ``[STRUCTURAL]``, ``[SCALING_COEFFICIENTS]``,
  ``[LONGITUDINAL_COEFFICIENTS]``, ...;
* ``KEY = value $comment`` lines; the value is a number (``61``, ``-0.4``, ``2.5e-06``,
  Fortran ``1.0D-3``), a quoted string (``'meter'``) or empty (a field left blank);
* comment lines starting with ``$`` or ``!``; blank lines;
* inside some sections (``[SHAPE]``) a table: a ``{...}`` column header and rows of
  numbers.

Keys and section names are case-insensitive; they are normalised to upper case. Unknown
sections and keys are kept (other models read them) and never an error. Values that are
neither numbers nor quoted strings (``MASS = kg`` appears in public files) are kept as
bare strings; asking for them as a number is an error.

Errors (:class:`~flatbrake.errors.TirFileError`) name the file, the line number and the
problem, or the section and key a caller needed.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

from flatbrake.errors import TirFileError

__all__ = [
    "RIGID_RING_KEYS",
    "TirFile",
    "TirValue",
    "parse_tir",
    "read_tir",
    "rigid_ring_from_tir",
    "sample_tir_path",
]

#: A value in a property file: number, string, or ``None`` for a blank field.
TirValue = int | float | str | None

_SECTION = re.compile(r"^\[\s*([A-Za-z0-9_ ]+?)\s*\]$")
_ASSIGN = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.*)$")
_INT = re.compile(r"^[+-]?\d+$")
_FLOAT = re.compile(r"^[+-]?(\d+\.?\d*|\.\d+)([eEdD][+-]?\d+)?$")


@dataclass(frozen=True)
class TirFile:
    """Contents of a property file: ``sections[SECTION][KEY] -> value``.

    Attributes
    ----------
    source : str
        File name (or ``"<string>"``), used in messages.
    sections : Mapping[str, Mapping[str, TirValue]]
        Every section in file order, keys upper case.
    tables : Mapping[str, tuple[tuple[float, ...], ...]]
        Numeric table rows found inside sections (e.g. ``[SHAPE]``).
    lines : Mapping[tuple[str, str], int]
        Line number of each ``(SECTION, KEY)``, for messages.
    """

    source: str
    sections: Mapping[str, Mapping[str, TirValue]]
    tables: Mapping[str, tuple[tuple[float, ...], ...]] = field(default_factory=dict)
    lines: Mapping[tuple[str, str], int] = field(default_factory=dict)

    def has(self, section: str, key: str) -> bool:
        """Whether ``key`` is present in ``section`` with a non-blank value."""
        return self.sections.get(section.upper(), {}).get(key.upper()) is not None

    def get(self, section: str, key: str) -> TirValue:
        """Raw value of ``key`` in ``section``; ``None`` if absent or blank."""
        return self.sections.get(section.upper(), {}).get(key.upper())

    def number(self, section: str, key: str) -> float:
        """Numeric value of ``key`` in ``section``.

        Raises
        ------
        TirFileError
            If the section or key is missing, blank, or not a number.
        """
        sec, k = section.upper(), key.upper()
        if sec not in self.sections:
            raise TirFileError(f"{self.source}: section [{sec}] is missing (needed for {k})")
        if k not in self.sections[sec]:
            raise TirFileError(f"{self.source}: [{sec}] {k} is missing")
        value = self.sections[sec][k]
        if value is None:
            raise TirFileError(f"{self.source}, line {self.lines.get((sec, k), '?')}: [{sec}] {k} is blank")
        if isinstance(value, str):
            line = self.lines.get((sec, k), "?")
            raise TirFileError(f"{self.source}, line {line}: [{sec}] {k} = {value!r} is not a number")
        return float(value)

    def number_or(self, section: str, key: str, default: float) -> float:
        """Numeric value of ``key``, or ``default`` when it is absent or blank."""
        return self.number(section, key) if self.has(section, key) else default

    def missing(self, section: str, keys: Iterable[str]) -> list[str]:
        """Those of ``keys`` that are absent or blank in ``section``."""
        return [k.upper() for k in keys if not self.has(section, k)]

    @property
    def fittyp(self) -> int | None:
        """``[MODEL] FITTYP`` (6/52: MF 5.2, 61: MF 6.1, 62: MF 6.2), if given."""
        v = self.get("MODEL", "FITTYP")
        return int(v) if isinstance(v, (int, float)) else None


def _strip_comment(text: str) -> str:
    """Drop a trailing ``$`` or ``!`` comment that is not inside quotes."""
    quote = ""
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "'\"":
            quote = ch
        elif ch in "$!":
            return text[:i]
    return text


def _parse_value(raw: str, where: str) -> TirValue:
    v = raw.strip()
    if not v:
        return None
    if v[0] in "'\"":
        if len(v) < 2 or v[-1] != v[0]:
            raise TirFileError(f"{where}: unterminated quoted string {v}")
        return v[1:-1]
    if _INT.match(v):
        return int(v)
    if _FLOAT.match(v):
        return float(v.replace("D", "e").replace("d", "e"))
    return v


def _table_row(line: str) -> tuple[float, ...] | None:
    parts = line.replace(",", " ").split()
    if parts and all(_FLOAT.match(p) for p in parts):
        return tuple(float(p.replace("D", "e").replace("d", "e")) for p in parts)
    return None


def parse_tir(text: str, *, source: str = "<string>") -> TirFile:
    """Parse the text of a property file.

    Parameters
    ----------
    text : str
        File contents.
    source : str
        Name used in error messages.

    Raises
    ------
    TirFileError
        On a key outside any section, a repeated section or key, an unterminated
        string, or a line that is none of the forms above (file and line named).
    """
    sections: dict[str, dict[str, TirValue]] = {}
    tables: dict[str, list[tuple[float, ...]]] = {}
    lines: dict[tuple[str, str], int] = {}
    current: str | None = None
    for n, raw in enumerate(text.splitlines(), start=1):
        where = f"{source}, line {n}"
        line = raw.strip()
        if not line or line[0] in "$!":
            continue
        line = _strip_comment(line).strip()
        if not line:
            continue
        m = _SECTION.match(line)
        if m:
            current = m.group(1).strip().upper().replace(" ", "_")
            if current in sections:
                raise TirFileError(f"{where}: section [{current}] appears twice")
            sections[current] = {}
            continue
        m = _ASSIGN.match(line)
        if m:
            key = m.group(1).upper()
            if current is None:
                raise TirFileError(f"{where}: {key} appears before any [SECTION] header")
            if key in sections[current]:
                raise TirFileError(
                    f"{where}: [{current}] {key} is given twice (first on line {lines[(current, key)]})"
                )
            sections[current][key] = _parse_value(m.group(2), where)
            lines[(current, key)] = n
            continue
        if current is not None and line.startswith("{"):
            continue  # column header of a table section
        row = _table_row(line) if current is not None else None
        if row is not None and current is not None:
            tables.setdefault(current, []).append(row)
            continue
        raise TirFileError(
            f"{where}: cannot read {raw.strip()!r} (expected [SECTION], KEY = value or a comment)")
    if not sections:
        raise TirFileError(f"{source}: no [SECTION] found; not a tyre property file")
    return TirFile(
        source=source,
        sections=MappingProxyType({k: MappingProxyType(v) for k, v in sections.items()}),
        tables=MappingProxyType({k: tuple(v) for k, v in tables.items()}),
        lines=MappingProxyType(lines),
    )


#: File name of the bundled synthetic MF 6.1 sample (``flatbrake/data/tir/``).
SAMPLE_TIR = "sample_205_60R15_mf61.tir"


def sample_tir_path() -> Path:
    """Path of the bundled sample property file (synthetic 205/60R15, MF 6.1)."""
    from importlib.resources import files

    return Path(str(files("flatbrake") / "data" / "tir" / SAMPLE_TIR))


def read_tir(path: str | Path) -> TirFile:
    """Read and parse a ``.tir`` file.

    Raises
    ------
    TirFileError
        If the file cannot be read (named) or does not parse.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise TirFileError(f"{p}: cannot read tyre property file ({exc.strerror or exc})") from None
    return parse_tir(text, source=str(p))


#: ``(section, key) -> RigidRingParams field`` for the rigid-ring belt (thesis §2.6.1, ``docs/plants.md``).
RIGID_RING_KEYS: Mapping[tuple[str, str], str] = MappingProxyType({
    ("INERTIA", "BELT_MASS"): "belt_mass",
    ("INERTIA", "BELT_IYY"): "belt_inertia",
    ("STRUCTURAL", "FREQ_LONG"): "freq_long",
    ("STRUCTURAL", "FREQ_WINDUP"): "freq_windup",
    ("STRUCTURAL", "DAMP_LONG"): "damp_long",
    ("STRUCTURAL", "DAMP_WINDUP"): "damp_windup",
})


def rigid_ring_from_tir(tir: TirFile) -> dict[str, float]:
    """Belt data of the rigid-ring model as keyword arguments of ``RigidRingParams``.

    Reads ``[INERTIA] BELT_MASS, BELT_IYY`` and ``[STRUCTURAL] FREQ_LONG, FREQ_WINDUP,
    DAMP_LONG, DAMP_WINDUP`` (kg, kg m^2, Hz, Hz, -, -).

    Raises
    ------
    TirFileError
        Naming every missing or blank key.
    """
    absent = [f"[{s}] {k}" for (s, k) in RIGID_RING_KEYS if not tir.has(s, k)]
    if absent:
        raise TirFileError(f"{tir.source}: rigid-ring data missing: {', '.join(absent)}")
    return {name: tir.number(s, k) for (s, k), name in RIGID_RING_KEYS.items()}
