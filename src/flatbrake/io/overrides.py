"""``KEY=VALUE`` overrides of a scenario's raw tables (``flatbrake simulate --set``).

Keys are dotted paths with list indices (``plant.mass``, ``road.segments[1].surface``);
values are TOML values. Applied to the plain dict read from a scenario file, before
validation (:func:`flatbrake.io.scenario.scenario_from_dict`).
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from flatbrake.errors import ScenarioError

__all__ = ["apply_dict_overrides", "blame_overrides", "deepcopy_tree"]


def deepcopy_tree(node: Any) -> Any:
    """A copy of nested mappings and sequences as dicts and lists (leaves shared)."""
    if isinstance(node, Mapping):
        return {k: deepcopy_tree(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [deepcopy_tree(v) for v in node]
    return node


_TOKEN = re.compile(r"([^.\[\]]+)|\[(\d+)\]")


def _parse_path(path: str, item: str = "") -> list[str | int]:
    parts: list[str | int] = []
    pos = 0
    text = path.strip()
    while pos < len(text):
        if text[pos] == "." and parts:
            pos += 1
        m = _TOKEN.match(text, pos)
        if m is None:
            raise ScenarioError(
                f"--set {item or path}: cannot parse key {path!r} (use dotted keys, e.g. plant.mass)")
        parts.append(m.group(1) if m.group(1) is not None else int(m.group(2)))
        pos = m.end()
    if not parts or not isinstance(parts[0], str):
        raise ScenarioError(f"--set {item or path}: cannot parse key {path!r}")
    return parts


def _parse_value(text: str) -> Any:
    """A TOML value (number, bool, string, list, inline table); bare words are strings."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _set_path(data: dict[str, Any], path: str, value: Any, item: str) -> None:
    """Set ``path`` to ``value``; errors name the ``--set`` ``item`` (``KEY=VALUE``)."""
    parts = _parse_path(path, item)
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(f"--set {item}: index [{part}] out of range (list has {size} entries)")
            node = node[part]
            continue
        if not isinstance(node, dict):
            raise ScenarioError(f"--set {item}: {part!r} is not inside a table")
        if part not in node:
            node[part] = [] if isinstance(nxt, int) else {}
        node = node[part]
    last = parts[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise ScenarioError(f"--set {item}: index [{last}] out of range")
        node[last] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ScenarioError(f"--set {item}: {last!r} is not inside a table")


def apply_dict_overrides(data: dict[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """A copy of ``data`` with ``KEY=VALUE`` items set (dotted keys, ``[i]`` list indices).

    Values are TOML (``420``, ``true``, ``"x y"``, ``[1, 2]``, ``{ a = 1 }``); a bare word is a
    string. A new ``controller.name`` clears the old controller's parameters first.

    Raises
    ------
    ScenarioError
        A malformed item, or a key path that does not fit the data (its ``--set`` named).
    """
    out = deepcopy_tree(data)
    items = []
    for item in overrides:
        key, sep, text = item.partition("=")
        if not sep or not key.strip():
            raise ScenarioError(f"--set {item!r}: expected KEY=VALUE, e.g. plant.mass=420")
        items.append((key.strip(), _parse_value(text), item.strip()))
    ctrl = out.get("controller")
    for key, value, _ in items:
        # another controller: the old one's parameters do not apply to it
        if key == "controller.name" and isinstance(ctrl, dict) and ctrl.get("name") != value:
            ctrl["params"] = {}
    for key, value, item in items:
        _set_path(out, key, value, item)
    return out


_MESSAGE_PATH = re.compile(r"([A-Za-z_][\w.\[\]]*)(?::\s*unknown key\(s\)\s*([\w, ]+))?")


def _under(path: str, parent: str) -> bool:
    return path == parent or path.startswith((parent + ".", parent + "["))


def blame_overrides(overrides: Iterable[str], message: str) -> str:
    """``message`` prefixed by the ``--set KEY=VALUE`` items it is about.

    For an error that the overrides caused (the scenario validates without them). The key
    path the message starts with (``plant.mass = ...``, or ``plant: unknown key(s) masss``
    for the path ``plant.masss``) picks the items: one setting that key, else one setting
    a table around it, else one setting a key inside it; when none fits, every item.
    """
    items = [item.strip() for item in overrides]
    keys = [item.partition("=")[0].strip() for item in items]
    m = _MESSAGE_PATH.match(message)
    paths: list[str] = []
    if m is not None:
        head = m.group(1)
        unknown = [k.strip() for k in (m.group(2) or "").split(",") if k.strip()]
        paths = [f"{head}.{k}" for k in unknown] or [head]
    tiers = (
        lambda key, path: key == path,
        lambda key, path: _under(path, key),
        lambda key, path: _under(key, path) and not m.group(2),  # type: ignore[union-attr]
    )
    chosen = items
    for fits in tiers:
        hits = [item for item, key in zip(items, keys, strict=True) if any(fits(key, p) for p in paths)]
        if hits:
            chosen = hits
            break
    return " ".join(f"--set {item}" for item in chosen) + f": {message}"
