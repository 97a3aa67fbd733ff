"""Detecting, before a kernel call, whether numba will compile (docs/simulator.md, "Compile time")."""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import ModuleType, SimpleNamespace
from typing import Any

import numba
import pytest

from flatbrake.experiments.run import run_scenario
from flatbrake.sim import _kernels as K
from flatbrake.sim import simulator


def _module(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def test_cached_dispatcher_compiles_once_then_finds_its_disk_cache(tmp_path: Path) -> None:
    # a real cache=True function in a fresh source file: numba caches next to it (__pycache__)
    src = tmp_path / "fb_tiny_kernel.py"
    src.write_text("import numba\n\n\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1.0\n")
    mod = _module(src, "fb_tiny_kernel")
    assert K.will_compile(mod.f, (1.0,))
    assert mod.f(1.0) == 2.0  # compiles and writes the cache
    assert not K.will_compile(mod.f, (1.0,))  # in memory
    assert K.will_compile(mod.f, (1,))  # another signature (int64) is another specialisation
    # a new dispatcher of the same function has nothing in memory: found in the on-disk index
    twin = numba.njit(cache=True)(mod.f.py_func)
    assert not twin.overloads
    assert not K.will_compile(twin, (1.0,))
    twin.compile(K.signature_of(twin, (1.0,)))
    assert twin._cache_hits  # loaded, not compiled


def test_uncached_dispatcher_compiles_unless_in_memory() -> None:
    g = numba.njit(cache=False)(lambda x: x * 2.0)
    assert K.will_compile(g, (3.0,))
    assert g(3.0) == 6.0
    assert not K.will_compile(g, (3.0,))


class _FakeDispatcher:
    """The parts of a numba dispatcher :func:`will_compile` reads, with a given cache index."""

    def __init__(self, index: dict[Any, str], in_memory: bool = False, enabled: bool = True) -> None:
        self.overloads = {("float64",): object()} if in_memory else {}
        self.targetctx = SimpleNamespace(codegen=lambda: "cg")
        self._cache = SimpleNamespace(
            _enabled=enabled, _index_key=lambda sig, cg: (sig, cg),
            _cache_file=SimpleNamespace(_load_index=lambda: index))

    def typeof_pyval(self, value: Any) -> str:
        return "float64"


@pytest.mark.parametrize(("index", "in_memory", "enabled", "expected"), [
    ({}, False, True, True),  # empty cache folder
    ({((("float64",), "cg")): "f-1.nbc"}, False, True, False),  # cached on disk
    ({}, True, True, False),  # compiled earlier in this process
    ({((("float64",), "cg")): "f-1.nbc"}, False, False, True),  # caching disabled
])
def test_will_compile_reads_memory_then_the_cache_index(index: dict[Any, str], in_memory: bool,
                                                        enabled: bool, expected: bool) -> None:
    assert K.will_compile(_FakeDispatcher(index, in_memory, enabled), (1.0,)) is expected


def test_unreadable_index_means_compile() -> None:
    fake = _FakeDispatcher({})

    def broken() -> dict[Any, str]:
        raise OSError("unreadable")

    fake._cache._cache_file._load_index = broken
    assert K.will_compile(fake, (1.0,))


def test_simulate_calls_the_hook_only_when_it_compiles(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[tuple[str, str]] = []

    @contextmanager
    def hook(plant: str, controller: str) -> Iterator[None]:
        calls.append((plant, controller))
        yield

    previous = simulator.set_compile_hook(hook)
    try:
        run_scenario("emergency-dry", controller="constant")  # compiled or loaded now: in memory
        calls.clear()
        run_scenario("emergency-dry", controller="constant")
        assert calls == []
        with monkeypatch.context() as m:
            m.setattr(K, "will_compile", lambda dispatcher, args: True)
            run_scenario("emergency-dry", controller="constant")
        assert calls == [("quarter-car", "constant")]
    finally:
        simulator.set_compile_hook(previous)
