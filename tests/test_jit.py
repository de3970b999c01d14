"""The numba decorators of ``quadlaw._jit``: functions compiled without numba's CPython
wrapper (``njit_borrow``, ``njit_callee``, ``njit_pointer``, ``njit_hot``), which Python
cannot call, are called from Python through a twin compiled with the wrapper; the package's
own Python code calls none of them (each such call would compile its twin as well)."""

from __future__ import annotations

import ast
import functools
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
NO_WRAPPER = ("njit_borrow", "njit_callee", "njit_pointer", "njit_hot")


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


@functools.cache
def _tree(path: Path) -> ast.Module:
    """A source file's syntax tree, parsed once (the checks below only read it)."""
    return ast.parse(path.read_text())


def _wrapperless() -> set[str]:
    names = set()
    for path in sorted((ROOT / "src" / "quadlaw").rglob("*.py")):
        for node in ast.walk(_tree(path)):
            if isinstance(node, ast.FunctionDef) and any(n in NO_WRAPPER for n in _decorator_names(node)):
                names.add(node.name)
    return names


def _imported_plain(path: Path, tree: ast.Module) -> set[str]:
    """Names the module imports (relatively) of plain functions of its package's modules: a
    Python function that shares a compiled one's name (the symbolic twin of a limit, say)."""
    out = set()
    for node in tree.body:
        if not isinstance(node, ast.ImportFrom) or node.level == 0 or not node.module:
            continue
        base = path.parent
        for _ in range(node.level - 1):
            base = base.parent
        stem = base.joinpath(*node.module.split("."))
        source = stem.with_suffix(".py") if stem.with_suffix(".py").is_file() else stem / "__init__.py"
        if not source.is_file():
            continue
        defs = {n.name for n in _tree(source).body
                if isinstance(n, ast.FunctionDef) and not _compiled(n)}
        out |= {a.asname or a.name for a in node.names if a.name in defs}
    return out


class _PythonCalls(ast.NodeVisitor):
    """Direct calls (``f(...)``, not ``obj.f(...)``) of given names made by Python code: module
    level or a function that is not compiled."""

    def __init__(self, names: set[str]) -> None:
        self.names, self.compiled, self.found = names, [False], []

    def visit_FunctionDef(self, node: ast.FunctionDef) -> None:
        self.compiled.append(_compiled(node))
        self.generic_visit(node)
        self.compiled.pop()

    visit_AsyncFunctionDef = visit_FunctionDef  # type: ignore[assignment]

    def visit_Call(self, node: ast.Call) -> None:
        f = node.func
        if isinstance(f, ast.Name) and f.id in self.names and not self.compiled[-1]:
            self.found.append((f.id, node.lineno))
        self.generic_visit(node)


def test_wrapperless_functions_exist():
    # (quadlaw.kernels' functions keep their wrappers: they are public, for Python callers)
    assert {"cascade_step", "attitude_reference_derivatives", "_body_rates_cs", "outer_law", "step_fl"} <= _wrapperless()


def test_the_package_calls_no_wrapperless_function_from_python():
    names = _wrapperless()
    offenders = []
    for path in sorted((ROOT / "src" / "quadlaw").rglob("*.py")):
        tree = _tree(path)
        # a plain function of the module's own by the same name is what its calls call
        plain = {n.name for n in tree.body if isinstance(n, ast.FunctionDef) and not _compiled(n)}
        plain |= _imported_plain(path, tree)
        v = _PythonCalls(names - plain)
        v.visit(tree)
        offenders += [f"{path.relative_to(ROOT)}:{line} calls {name}" for name, line in v.found]
    assert not offenders, "\n".join(offenders)


TWIN = r"""
import math, sys
import numpy as np
import quadlaw
from quadlaw.control.families.cascade import wrap_angle
from quadlaw.sim._kernel import _position_error

def python_calls():
    y = np.zeros(12)
    y[:3] = 1.0, 2.0, 2.0
    ref = np.zeros((2, 4, 5))
    ref[1, :3, 0] = 1.0, 0.0, 0.0
    return wrap_angle(1.5 * math.pi), _position_error(y, ref, 1)

if sys.argv[1] == "fly-first":
    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0)
print(*python_calls())
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_a_python_call_of_a_wrapperless_function_goes_to_its_twin(tmp_path):
    """A wrapperless function called from Python, after compiled code has compiled it (and
    cached it on disk, without the wrapper), and again in a process that finds both in the
    cache: the twin's answer, no crash (the disk cache does not record the wrapper options,
    so the twin must not load the wrapperless code)."""
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_COMPILE_WORKERS="1")
    outs = []
    for mode in ("fly-first", "call-first", "fly-first"):
        run = subprocess.run([sys.executable, "-c", TWIN, mode], env=env, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr[-2000:]
        outs.append(run.stdout.split())
    for wrapped, e2 in outs:
        assert float(wrapped) == pytest.approx(-0.5 * 3.141592653589793, abs=1e-15)
        assert float(e2) == 8.0  # |(1, 2, 2) - (1, 0, 0)|^2
