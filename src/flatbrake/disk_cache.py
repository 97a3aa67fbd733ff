"""A small on-disk cache of results that take simulations (JSON files, one per key).

The folder is ``$FLATBRAKE_CACHE_DIR`` if set (an empty value turns the cache off), else
``$XDG_CACHE_HOME/flatbrake``, else ``~/.cache/flatbrake``. An entry's key is the SHA-256
of the exact inputs that determine it (their ``repr``: frozen parameter dataclasses and
floats, which round-trip) together with a fingerprint of the code that computes it: the
source of every module of the package and the numpy and numba versions. A change of any
input or of the code is therefore a miss, never a stale hit. Values are JSON, whose floats
round-trip exactly, so a hit returns the very numbers that were computed.

Reading or writing the cache never fails a run: an unreadable entry is a miss, an
unwritable folder only means the next run computes again. Entries are written to a
temporary name and moved into place, so concurrent runs see whole files or none.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

__all__ = ["cache_dir", "code_fingerprint", "entry_key", "load", "remember", "source_fingerprint", "store"]

#: Environment variable naming the cache folder (empty: no disk cache).
ENV_VAR = "FLATBRAKE_CACHE_DIR"


def cache_dir() -> Path | None:
    """The cache folder (not created here), or None when the cache is turned off."""
    own = os.environ.get(ENV_VAR)
    if own is not None:
        return Path(own).expanduser() if own.strip() else None
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "flatbrake"


def source_fingerprint(patterns: Sequence[str] = ("**/*.py",), prefix: str = "") -> str:
    """SHA-256 of ``prefix`` and the package's source files matching ``patterns`` (path and bytes).

    ``patterns`` are globs below the package folder; an unreadable file counts as ``?``.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256(prefix.encode())
    for pattern in patterns:
        for path in sorted(root.glob(pattern)):
            h.update(str(path.relative_to(root)).encode())
            h.update(b"\0")
            try:
                h.update(path.read_bytes())
            except OSError:
                h.update(b"?")
            h.update(b"\0")
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """SHA-256 of every ``.py`` file of the package (path and bytes) and the numpy and numba versions."""
    import numba
    import numpy as np

    return source_fingerprint(prefix=f"numpy {np.__version__} numba {numba.__version__}")


def entry_key(kind: str, inputs: Any) -> str:
    """The key of ``inputs`` (anything with an exact, deterministic ``repr``) in the ``kind`` cache."""
    text = f"{kind}\n{code_fingerprint()}\n{inputs!r}"
    return hashlib.sha256(text.encode()).hexdigest()


def _path(kind: str, key: str) -> Path | None:
    folder = cache_dir()
    return None if folder is None else folder / kind / f"{key}.json"


def load(kind: str, key: str) -> dict[str, Any] | None:
    """The stored value of ``key``, or None (no entry, cache off, unreadable entry)."""
    path = _path(kind, key)
    if path is None:
        return None
    try:
        entry = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != key or not isinstance(entry.get("value"), dict):
        return None
    return entry["value"]


def store(kind: str, key: str, value: dict[str, Any], inputs: Any = None) -> None:
    """Store ``value`` (JSON-safe, finite floats) under ``key``; failures are ignored."""
    path = _path(kind, key)
    if path is None:
        return
    entry = {"key": key, "value": value, "inputs": None if inputs is None else repr(inputs)}
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{key[:16]}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(entry, fh, allow_nan=False)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except (OSError, ValueError, TypeError):
        return


def remember(kind: str, inputs: Any, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """``compute()`` (a JSON-safe dict), or the value stored for ``inputs`` by an earlier call.

    A value that JSON cannot hold exactly (NaN, inf, other types) is returned but not stored.
    """
    key = entry_key(kind, inputs)
    hit = load(kind, key)
    if hit is not None:
        return hit
    value = compute()
    store(kind, key, value, inputs)
    return value

