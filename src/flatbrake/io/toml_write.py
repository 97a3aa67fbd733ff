"""A small TOML writer for flatbrake's own parameter dictionaries.

The standard library reads TOML (:mod:`tomllib`) but does not write it. ``tomli-w`` would
write it, but it cannot attach comments, and the scenario files we print
(``flatbrake scenarios show``) carry each parameter's unit, range and meaning as a
trailing comment, so a user can edit them without the docs at hand. Our data are plain
trees of tables, strings, booleans, numbers and lists, which this module covers:

* scalars and lists of scalars are written as ``key = value`` (lists inline);
* nested mappings as ``[a.b]`` tables, after the scalars of their parent;
* lists of mappings as arrays of tables ``[[a.b]]``;
* a mapping inside an inline list as an inline table ``{ k = v }``.

Floats are written with :func:`repr`, the shortest string that reads back to the same
double, so ``tomllib.loads(dumps(d)) == d`` for every supported ``d``.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

__all__ = ["dumps", "format_key", "format_value"]

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}

#: ``comment(path) -> str``: the comment for a key, given its dotted path without list
#: indices (e.g. ``"road.segments.start"``); "" for none.
CommentFn = Callable[[str], str]


def format_key(key: str) -> str:
    """A TOML key: bare when possible, else a quoted basic string."""
    if not isinstance(key, str):
        raise TypeError(f"TOML keys must be strings, got {key!r}")
    return _format_key(key)


@functools.lru_cache(maxsize=4096)
def _format_key(key: str) -> str:
    # a study writes the same few hundred keys for every run (its scenario's hash)
    return key if _BARE_KEY.fullmatch(key) else _string(key)  # fullmatch: ``$`` would let 'a\n' pass as bare


def _string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04x}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _float(x: float) -> str:
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def format_value(value: Any) -> str:
    """One TOML value written inline (scalar, inline array or inline table)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, Mapping):
        items = ", ".join(f"{format_key(k)} = {format_value(v)}" for k, v in value.items())
        return "{ " + items + " }" if items else "{}"
    if isinstance(value, Sequence):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} value {value!r} as TOML")


#: Types that are never an array of tables (most values: checked before the Sequence/Mapping ABCs).
_SCALARS = (bool, int, float, str)


def _is_table_array(value: Any) -> bool:
    if type(value) in _SCALARS:
        return False
    return (
        isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 0
        and all(isinstance(v, Mapping) for v in value)
    )


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _body(table: Mapping[str, Any], header: str, path: str, comment: CommentFn, lines: list[str]) -> None:
    """Write the scalars of ``table``, then its sub-tables and arrays of tables.

    ``header`` is the TOML header path (keys formatted), ``path`` the plain dotted path for
    comments (no list indices).
    """
    for key, value in table.items():
        if isinstance(value, Mapping) or _is_table_array(value):
            continue
        line = f"{format_key(key)} = {format_value(value)}"
        note = comment(_join(path, key))
        lines.append(f"{line}  # {note}" if note else line)
    for key, value in table.items():
        sub_header = _join(header, format_key(key))
        sub_path = _join(path, key)
        if isinstance(value, Mapping):
            has_scalars = any(not (isinstance(v, Mapping) or _is_table_array(v)) for v in value.values())
            if has_scalars or not value:
                # a table holding only sub-tables is defined by their headers
                lines.extend(["", f"[{sub_header}]"])
            _body(value, sub_header, sub_path, comment, lines)
        elif _is_table_array(value):
            for element in value:
                lines.extend(["", f"[[{sub_header}]]"])
                _body(element, sub_header, sub_path, comment, lines)


def dumps(data: Mapping[str, Any], *, comment: CommentFn | None = None, header: str = "") -> str:
    """Write a mapping as a TOML document.

    Parameters
    ----------
    data : Mapping
        Tree of mappings, lists, strings, booleans, ints and floats.
    comment : callable, optional
        ``comment(dotted_path) -> str`` giving a trailing comment per key ("" for none).
    header : str
        Comment block put first (each line is prefixed with ``# ``).

    Returns
    -------
    str
        The document; ``tomllib.loads(dumps(data)) == data`` for supported data.
    """
    note: CommentFn = comment if comment is not None else (lambda _path: "")
    lines: list[str] = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
    _body(data, "", "", note, lines)
    while lines and lines[0] == "":
        lines.pop(0)
    return "\n".join(lines) + "\n"
