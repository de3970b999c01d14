"""A griffe extension for the API pages: the docstrings' Sphinx roles as links, their
argument lines as a numpy-style ``Parameters`` section (mkdocstrings draws it as a table).

The docstrings cross-reference in reStructuredText (``:func:`quadlaw.simulate```,
``:class:`SimResult```), which mkdocstrings shows as raw text. Each role becomes an autorefs
link to the object it names, looked up as written, then beside the documented object (its
class, its module) and under ``quadlaw``; a link that finds no page is shown as code, without
a warning (autorefs' ``optional``).

The style guide's one line per argument (``state : (..., 12) array  [x y z (m), ...]``, at the
left margin, outside code, its continuation lines indented; several on one line separated by
``; ``) would run together into one paragraph. The lines of the object's own parameters move
to a ``Parameters`` section at the end of the docstring, which the numpy parser (``docstring_style:
numpy`` in mkdocs.yml) reads: one row per parameter, its type from the signature, its default,
the line as its description. A line whose names are not parameters (a record's attributes, a
returned tuple's parts) stays in place as an item of a list.
"""

from __future__ import annotations

import re
from typing import Any

from griffe import Extension, Object

ARG = re.compile(r"^([A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)*)\s+:\s+(\S.*)$")
ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj|const):`(~?)(\.*[A-Za-z_][\w.]*)`")


class SphinxRoles(Extension):
    """Rewrite every docstring of the package once it is loaded."""

    def on_package(self, *, pkg: Any, **kwargs: Any) -> None:
        for obj in _objects(pkg):
            doc = obj.docstring
            if doc is not None and ":" in doc.value:
                doc.value = _arguments(ROLE.sub(lambda m, o=obj: _link(pkg, o, m), doc.value), _parameters(obj))


def _parameters(obj: Object) -> set[str]:
    """Names of the parameters of a function, a method or a class (its ``__init__``)."""
    for of in (lambda: obj.parameters, lambda: obj.members["__init__"].parameters):  # type: ignore[attr-defined]
        try:  # (a class's own __init__ when its bases are not resolved yet)
            names = {p.name for p in of() if p.name not in ("self", "cls")}
        except Exception:  # noqa: BLE001, S112 - a module, an attribute, a class without __init__
            continue
        if names:
            return names
    if any("dataclass" in str(d.value) for d in getattr(obj, "decorators", ())):
        # griffe gives a dataclass its __init__ after this extension runs: its fields
        return {n for n, m in obj.members.items() if not m.is_alias and m.is_attribute and m.annotation is not None
                and "ClassVar" not in str(m.annotation)}
    return set()


def _objects(obj: Object):
    yield obj
    for member in list(obj.members.values()):
        if not member.is_alias:
            yield from _objects(member)


def _resolve(pkg: Any, path: str) -> str | None:
    """The path of the object ``path`` names (an alias: where it is defined), or None."""
    if path == pkg.path:
        return path
    if not path.startswith(pkg.path + "."):
        return None
    try:
        found = pkg[path[len(pkg.path) + 1:]]
        return found.target_path if found.is_alias else path
    except Exception:  # noqa: BLE001 - KeyError, an alias that does not resolve
        return None


def _link(pkg: Any, obj: Object, m: re.Match) -> str:
    short, name = m.group(1), m.group(2)
    if name.startswith("."):  # relative to the module's package, as in an import
        dots = len(name) - len(name.lstrip("."))
        base = obj.module.path.rsplit(".", dots)[0]
        name = f"{base}.{name.lstrip('.')}"
        short = short or "~"
    shown = name.rsplit(".", 1)[-1] if short else name
    scopes = [obj.path, obj.parent.path if obj.parent else "", obj.module.path, pkg.path]
    candidates = [name] + [f"{s}.{name}" for s in scopes if s]
    target = next((t for t in map(lambda c: _resolve(pkg, c), candidates) if t), None)
    if target is None:
        return f"`{shown}`"
    return f'<autoref identifier="{target}" optional><code>{shown}</code></autoref>'


SPLIT = re.compile(r";\s+(?=([A-Za-z_]\w*)\s+:\s+\S)")


def _split(line: str, params: set[str]) -> list[str]:
    """``a : x; b : y`` as two lines where ``b`` is a parameter (else as it is)."""
    parts, start = [], 0
    for m in SPLIT.finditer(line):
        if m.group(1) in params:
            parts.append(line[start:m.start()].rstrip() + ("" if line[m.start() - 1] in ".)" else "."))
            start = m.end()
    return [*parts, line[start:]]


HEADING = re.compile(r"^-{3,}\s*$")
SECTIONS = ("Parameters", "Attributes")  # the numpy sections the docstrings write themselves


def _arguments(text: str, params: set[str] = frozenset()) -> str:
    """Lines ``name : what`` at the left margin: the parameters' (and those under a written
    ``Attributes`` heading) into sections at the end, the others as list items; any other
    underlined heading as a bold line, so that the numpy parser sees no section of its own."""
    lines = text.splitlines()
    out: list[str] = []
    rows: dict[str, list[list[str]]] = {k: [] for k in SECTIONS}  # [names, description...]
    fence = in_list = False
    row: list[str] | None = None
    under: str | None = None  # a written section heading whose items follow
    k = 0
    while k < len(lines):
        raw = lines[k]
        k += 1
        if raw.lstrip().startswith(("```", "~~~")):
            fence = not fence
        if not fence and raw.strip() and k < len(lines) and HEADING.match(lines[k]):
            k += 1  # the underline
            row, in_list = None, False
            if raw.strip() in SECTIONS:
                under = raw.strip()
            else:
                out += ["", f"**{raw.strip()}**", ""]
            continue
        for line in [raw] if fence or not ARG.match(raw) else _split(raw, params):
            m = None if fence else ARG.match(line)
            names = [n.strip() for n in m.group(1).split(",")] if m else []
            if m and (under or all(n in params for n in names)):
                row = [", ".join(names), m.group(2)]
                rows[under or "Parameters"].append(row)
                in_list = False
                continue
            if row is not None and line.startswith(" ") and line.strip():
                row.append(line.strip())
                continue
            row = None
            if line.strip():
                under = None  # a written section ends at its first line of prose
            if m:
                if not in_list and out and out[-1].strip():
                    out.append("")
                out.append(f"* {', '.join(f'`{n}`' for n in names)}: {m.group(2)}")
                in_list = True
                continue
            if in_list and line.strip() and not line.startswith(" "):
                out.append("")  # the list ends at the next unindented line
                in_list = False
            elif not line.strip():
                in_list = False
            out.append(line)
    while out and not out[-1].strip():
        out.pop()
    for title, items in rows.items():
        if items:
            out += ["", title, "-" * len(title)]
            for names, *desc in items:
                for name in names.split(", "):  # a row each: the numpy parser gives a shared
                    out.append(name)           # entry the first name's default
                    out += [f"    {d}" for d in desc]
    return "\n".join(out)
