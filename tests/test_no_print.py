"""The package reports through `logging`; `print` only writes a command's genuine output."""

from __future__ import annotations

import ast
from collections import Counter
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "ippal"

ALLOWED = Counter({("cli.py", "main"): 1})
"""(module under src/ippal, enclosing function) -> number of print calls allowed there:
``ippal compose --print`` writes the composed YAML to stdout, the command's output."""


def print_calls(source: str) -> list[tuple[str, int]]:
    """(enclosing function or "<module>", line) of every ``print(...)`` call in ``source``."""
    found = []

    def visit(node: ast.AST, scope: str) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else scope
            if isinstance(child, ast.Call) and isinstance(child.func, ast.Name) and child.func.id == "print":
                found.append((scope, child.lineno))
            visit(child, inner)

    visit(ast.parse(source), "<module>")
    return found


def test_the_scan_finds_print_calls():
    source = "print('a')\ndef f():\n    x = 1\n    print(x, file=None)\n    def g():\n        print()\n"
    assert print_calls(source) == [("<module>", 1), ("f", 4), ("g", 6)]
    assert print_calls("logger.info('print(x)')\nself.print = 1\n") == []


def test_no_print_outside_the_allow_list():
    found: Counter = Counter()
    where: dict = {}
    for path in sorted(SRC.rglob("*.py")):
        module = path.relative_to(SRC).as_posix()
        for scope, line in print_calls(path.read_text()):
            found[(module, scope)] += 1
            where.setdefault((module, scope), []).append(line)
    extra = {key: where[key] for key, n in found.items() if n > ALLOWED.get(key, 0)}
    assert not extra, f"print() in src/ippal (use logging, see ippal.core.logs): {extra}"
    assert found == ALLOWED, "the allow-list names a print that is gone: shrink it"
