"""The import graph of src/quadlaw has no cycle: read with ``ast`` from every ``import`` and
``from ... import`` at any depth (function-level imports included), so a circle cannot hide
behind a deferred import. Only quadlaw's own modules are nodes. Two kinds of import are no
arrows: those under ``if TYPE_CHECKING:`` (they never run: annotations only), and a
function-level import of a module that is imported on first use because it loads an optional
heavy package (:data:`LAZY_HEAVY`, by name)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = "quadlaw"

LAZY_HEAVY = {
    "quadlaw.report.plots": "matplotlib: SimResult.plot and its notebook view draw on first use",
}
"""quadlaw's modules that others import inside a function, on first use, because they load a
heavy package a simulation does not need; such an import is no arrow (a module-level one is)."""


def modules(src: Path = SRC, package: str = PACKAGE) -> dict[str, Path]:
    """Every module of the package by dotted name (a package by its ``__init__``)."""
    out = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


def _resolve(name: str, mods: dict[str, Path]) -> str | None:
    """The longest prefix of ``name`` that is one of quadlaw's modules."""
    parts = name.split(".")
    while parts:
        dotted = ".".join(parts)
        if dotted in mods:
            return dotted
        parts.pop()
    return None


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """(node, in a function) for every import statement that can run."""
    def walk(node: ast.AST, in_function: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for other in child.orelse:
                    yield from walk(other, in_function)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, in_function
            yield from walk(child, in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                                     ast.Lambda)))

    yield from walk(tree, False)


def import_graph(src: Path = SRC, package: str = PACKAGE) -> dict[str, set[str]]:
    """module -> the modules it imports (edges to itself dropped)."""
    mods = modules(src, package)
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for mod, path in mods.items():
        is_pkg = path.name == "__init__.py"
        here = mod.split(".") if is_pkg else mod.split(".")[:-1]
        for node, in_function in _imports(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                if node.level:
                    base = here[: len(here) - node.level + 1]
                    stem = ".".join(base + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                # "from . import x" names a submodule when there is one, else a name of the package
                targets = [f"{stem}.{a.name}" if f"{stem}.{a.name}" in mods else stem for a in node.names]
            for t in targets:
                r = _resolve(t, mods)
                if r is None or r == mod or (in_function and r in LAZY_HEAVY):
                    continue
                graph[mod].add(r)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    import sys

    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 10_000))
    try:
        for v in sorted(graph):
            if v not in index:
                visit(v)
    finally:
        sys.setrecursionlimit(limit)
    return sorted(out)


def test_the_cycle_finder_finds_a_planted_cycle(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from . import b\n")
    (pkg / "b.py").write_text("def f():\n    from .sub import c\n")  # function-level
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "c.py").write_text("from ..a import x\nimport numpy\n")
    (pkg / "d.py").write_text("from .a import y\n")  # imports into the circle, not part of it
    graph = import_graph(tmp_path, "pkg")
    assert cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c"]]
    assert graph["pkg.sub.c"] == {"pkg.a"} and graph["pkg.d"] == {"pkg.a"}
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .sub import c\n")
    assert cycles(import_graph(tmp_path, "pkg")) == []  # annotations only: no arrow
    (pkg / "b.py").write_text("")
    assert cycles(import_graph(tmp_path, "pkg")) == []


def test_a_lazy_heavy_module_is_no_arrow_only_inside_a_function(tmp_path):
    pkg = tmp_path / "quadlaw"
    (pkg / "report").mkdir(parents=True)
    for f in ("__init__.py", "report/__init__.py"):
        (pkg / f).write_text("")
    (pkg / "report" / "plots.py").write_text("from ..result import R\n")
    (pkg / "result.py").write_text("def plot():\n    from .report.plots import draw\n")
    assert cycles(import_graph(tmp_path, "quadlaw")) == []
    (pkg / "result.py").write_text("from .report.plots import draw\n")  # at module level: an arrow
    assert cycles(import_graph(tmp_path, "quadlaw")) == [["quadlaw.report.plots", "quadlaw.result"]]


LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundation", ("quadlaw.errors", "quadlaw.registry", "quadlaw.layout", "quadlaw._jit", "quadlaw._files",
                    "quadlaw._compile", "quadlaw.progress", "quadlaw._aliases", "quadlaw._version",
                    "quadlaw._disk_cache", "quadlaw.system_memory", "quadlaw._trig", "quadlaw._blend",
                    "quadlaw._buffers")),
    ("plant", ("quadlaw.plant", "quadlaw.units")),
    ("parts", ("quadlaw.references", "quadlaw.disturbances")),
    ("control", ("quadlaw.control", "quadlaw.kernels", "quadlaw.symbolic")),
    ("simulator", ("quadlaw.sim", "quadlaw.metrics")),
    ("descriptions and reports", ("quadlaw.scenario", "quadlaw.checks", "quadlaw.report")),
    ("front ends", ("quadlaw.studies", "quadlaw.gym", "quadlaw.gradient")),
    ("command line", ("quadlaw.cli",)),
    ("public surface", ("quadlaw",)),
)
"""The layers of docs/architecture.md, bottom first: a module may import its own layer and the
ones below (the longest matching prefix decides a module's layer)."""

DEPRECATED = frozenset({"quadlaw.control.check", "quadlaw.control._kernel"})
"""Deprecated aliases that forward to a module elsewhere: outside the layering."""


def layer_of(module: str) -> int:
    best = (-1, -1)
    for i, (_name, prefixes) in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best[1]:
                best = (i, len(p))
    return best[0]


def test_every_module_has_a_layer_and_every_arrow_points_down():
    graph = import_graph()
    assert [m for m in graph if layer_of(m) < 0] == []
    up = [f"{m} ({LAYERS[layer_of(m)][0]}) -> {t} ({LAYERS[layer_of(t)][0]})"
          for m in sorted(graph) if m not in DEPRECATED for t in sorted(graph[m]) if layer_of(t) > layer_of(m)]
    assert not up, "imports that point up a layer:\n" + "\n".join(up)


def test_quadlaw_has_no_import_cycle():
    found = cycles(import_graph())
    assert not found, f"{len(found)} import circle(s):\n" + "\n".join(" <-> ".join(c) for c in found)


def test_the_experiments_use_the_public_api_only():
    """experiments/ (quadlaw_experiments) imports no private module or name of quadlaw."""
    root = SRC.parent / "experiments"
    bad = []
    for path in sorted(root.rglob("*.py")):
        for node, _ in _imports(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names = [(a.name, None) for a in node.names]
            elif node.level == 0 and node.module:
                names = [(node.module, a.name) for a in node.names]
            else:
                continue
            for module, name in names:
                if module.split(".")[0] != PACKAGE:
                    continue
                private = [p for p in module.split(".") if p.startswith("_")]
                if private or (name is not None and name.startswith("_")):
                    bad.append(f"{path.relative_to(root)}:{node.lineno}: {module}{'' if name is None else ' ' + name}")
    assert not bad, "private quadlaw imports in experiments/:\n" + "\n".join(bad)
