"""The numba decorators of ``quadlaw._jit``: functions compiled without a CPython wrapper
(``njit_internal``, ``njit_callee``) must never be called from Python, where they would
crash the interpreter instead of raising."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NO_WRAPPER = ("njit_internal", "njit_callee")


def _decorator_names(fn: ast.FunctionDef) -> list[str]:
    out = []
    for d in fn.decorator_list:
        if isinstance(d, ast.Call):
            d = d.func
        if isinstance(d, ast.Name):
            out.append(d.id)
        elif isinstance(d, ast.Attribute):
            out.append(d.attr)
    return out


def _compiled(fn: ast.FunctionDef) -> bool:
    return any(n.startswith("njit") or n in ("jit", "njit") for n in _decorator_names(fn))


def _sources() -> list[Path]:
    files = []
    for folder in ("src", "experiments", "benchmarks", "tests", "examples"):
        files += sorted((ROOT / folder).rglob("*.py"))
    return files


def _wrapperless() -> set[str]:
    names = set()
    for path in sorted((ROOT / "src" / "quadlaw").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef) and any(n in NO_WRAPPER for n in _decorator_names(node)):
                names.add(node.name)
    return names


class _PythonCalls(ast.NodeVisitor):
    """Calls of given names made by Python code: module level or a function that is not compiled."""

    def __init__(self, names: set[str]) -> None:
        self.names, self.compiled, self.found = names, [False], []

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self.compiled.append(_compiled(node))
        self.generic_visit(node)
        self.compiled.pop()

    visit_AsyncFunctionDef = visit_FunctionDef  # type: ignore[assignment]

    def visit_Call(self, node: ast.Call) -> None:
        f = node.func
        name = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None
        if name in self.names and not self.compiled[-1]:
            self.found.append((name, node.lineno))
        self.generic_visit(node)


def test_wrapperless_functions_exist():
    # (quadlaw.kernels' functions keep their wrappers: they are callable from Python too)
    assert {"cascade_step", "attitude_reference_derivatives", "_body_rates_cs"} <= _wrapperless()


def test_no_python_code_calls_a_function_compiled_without_a_wrapper():
    names = _wrapperless()
    offenders = []
    for path in _sources():
        v = _PythonCalls(names)
        v.visit(ast.parse(path.read_text()))
        offenders += [f"{path.relative_to(ROOT)}:{line} calls {name}" for name, line in v.found]
    assert not offenders, "\n".join(offenders)
