"""What the command groups share (``cli.py``, ``cli_study.py``, ``cli_export.py``).

The notice around numba's one-off compile: one line on standard error before it, its time
after (``docs/simulator.md``, "Compile time").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager

import click

__all__ = ["COMPILE_TIME_HINT", "announce_compile", "compile_notice"]

#: The cold-cache compile time of one (plant, controller) kernel, measured on a 2-core machine
#: (docs/simulator.md, "Compile time").
COMPILE_TIME_HINT = "usually 1-2 min on 2 cores"


@contextmanager
def announce_compile(what: str, hint: str = COMPILE_TIME_HINT) -> Iterator[None]:
    """``flatbrake: compiling <what> (once; <hint>) ...`` on standard error, then ``... done in N s``."""
    click.echo(f"flatbrake: compiling {what} (once; {hint}) ...", err=True)
    t0 = time.perf_counter()
    yield
    click.echo(f"flatbrake: ... done in {time.perf_counter() - t0:.1f} s", err=True)


def compile_notice(what: Callable[..., str],
                   hint: str = COMPILE_TIME_HINT) -> Callable[..., AbstractContextManager[None]]:
    """A compile hook: its arguments name the compiled thing through ``what(*args)``."""

    def hook(*args: str) -> AbstractContextManager[None]:
        return announce_compile(what(*args), hint)

    return hook
