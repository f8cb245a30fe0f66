"""Rules of the code that no linter checks: no module imports another module's private
names, no function is longer than a screen, and the budget reads as its steps.

Each rule is a function of source text (so that it is shown failing on a snippet built
to fail) applied to every module of ``statics`` and ``robots``.
"""

from __future__ import annotations

import ast
import inspect
from pathlib import Path

import statics

ROOT = Path(__file__).resolve().parents[1]
#: The longest function allowed anywhere in the packages [lines].
MAX_FUNCTION_LINES = 80
#: The longest ``torque_budget`` allowed [lines]: it reads as the sequence of its steps.
MAX_BUDGET_LINES = 60


def modules() -> dict[str, str]:
    """Dotted name -> source of every module of the project's packages."""
    found = {}
    for package in ("statics", "robots"):
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            found[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path.read_text()
    return found


def private_imports(module: str, source: str) -> list[str]:
    """``from statics.x import _name`` (or robots) of another module's private names."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.split(".")[0] in ("statics", "robots") and node.module != module:
                found += [
                    f"{module}: {node.module}.{alias.name}"
                    for alias in node.names
                    if alias.name.startswith("_") and not alias.name.startswith("__")
                ]
    return found


def long_functions(module: str, source: str, limit: int = MAX_FUNCTION_LINES) -> list[str]:
    """Functions (and methods) of more than ``limit`` lines."""
    return [
        f"{module}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno is not None
        and node.end_lineno - node.lineno + 1 > limit
    ]


def test_no_module_imports_another_modules_private_names() -> None:
    offenders = [hit for name, source in modules().items() for hit in private_imports(name, source)]
    assert not offenders, "\n".join(offenders)


def test_no_function_is_longer_than_a_screen() -> None:
    offenders = [hit for name, source in modules().items() for hit in long_functions(name, source)]
    assert not offenders, "\n".join(offenders)


def test_the_budget_reads_as_its_steps() -> None:
    lines, _ = inspect.getsourcelines(statics.torque_budget)
    assert len(lines) <= MAX_BUDGET_LINES


def test_the_rules_fail_on_code_built_to_fail() -> None:
    assert private_imports("statics.a", "from statics.b import _hidden, shown") == [
        "statics.a: statics.b._hidden"
    ]
    assert private_imports("statics.a", "from statics.a import _own") == []
    assert private_imports("statics.a", "from numpy import _private") == []
    body = "\n".join(f"    x = {i}" for i in range(MAX_FUNCTION_LINES))
    assert long_functions("m", f"def f():\n{body}\n") == [f"m:1 f ({MAX_FUNCTION_LINES + 1} lines)"]
    assert long_functions("m", "def g():\n    return 1\n") == []
