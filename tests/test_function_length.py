"""No function of ``src/flatbrake`` is longer than 80 lines.

Read from the source with :mod:`ast` (nothing is imported): every ``def`` and ``async def``,
methods and nested functions included, counts from its ``def`` line (decorators excluded)
to its last line, docstring and comments included.
"""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "flatbrake"
MAX_LINES = 80


def function_lengths(root: Path) -> list[tuple[str, int]]:
    """``(path:qualified name, lines)`` of every function under ``root``."""
    out: list[tuple[str, int]] = []

    def visit(node: ast.AST, prefix: str, rel: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
                name = f"{prefix}{child.name}"
                if not isinstance(child, ast.ClassDef):
                    out.append((f"{rel}:{name}", child.end_lineno - child.lineno + 1))  # type: ignore[operator]
                visit(child, f"{name}.", rel)
            else:
                visit(child, prefix, rel)

    for path in sorted(root.rglob("*.py")):
        visit(ast.parse(path.read_text(), filename=str(path)), "", path.relative_to(root).as_posix())
    return out


def test_the_counter_sees_methods_and_nested_functions(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text("class A:\n    def f(self):\n        def g():\n            pass\n"
                                   "        return g\n\n\nasync def h():\n    pass\n")
    assert function_lengths(tmp_path) == [("m.py:A.f", 4), ("m.py:A.f.g", 2), ("m.py:h", 2)]


def test_no_function_is_longer_than_80_lines() -> None:
    lengths = function_lengths(SRC)
    assert len(lengths) > 100  # the package was found
    long = sorted(((n, name) for name, n in lengths if n > MAX_LINES), reverse=True)
    for n, name in long:
        print(f"{n:4d} lines  {name}")
    assert not long, "functions over 80 lines: " + ", ".join(f"{name} ({n})" for n, name in long)
