"""Markdown tables with one spelling of "undefined": ``n/a``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["NA", "format_cell", "markdown_table"]

NA = "n/a"


def format_cell(value: Any, floatfmt: str = ".4g") -> str:
    """One cell: None and NaN become ``n/a``, floats use ``floatfmt``, bools ``yes``/``no``.

    ``|`` is escaped and newlines become spaces, so any text fits in a table cell.
    """
    if value is None:
        return NA
    if isinstance(value, bool):
        return "yes" if value else "no"
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):  # numpy scalars
        try:
            value = value.item()
        except (TypeError, ValueError):
            pass
        if isinstance(value, bool):
            return "yes" if value else "no"
    if isinstance(value, float):
        if math.isnan(value):
            return NA
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return format(value, floatfmt)
    text = str(value)
    if text.strip().lower() in ("nan", "none"):
        return NA
    return text.replace("|", "\\|").replace("\r", " ").replace("\n", " ")


def markdown_table(
    rows: Sequence[Mapping[str, Any]] | Sequence[Sequence[Any]],
    columns: Sequence[str] | None = None,
    floatfmt: str = ".4g",
    align: Mapping[str, str] | None = None,
) -> str:
    """A GitHub-flavoured markdown table.

    rows : a sequence of mappings (column -> value) or of sequences (then ``columns`` is
        required and gives the header). Missing keys, None and NaN are written ``n/a``.
    columns : header order (default: the keys of the first mapping, then new keys in order).
    floatfmt : format spec for floats (default ``.4g``).
    align : optional column -> ``"l"``, ``"r"`` or ``"c"``.
    Returns the table text ending with a newline (an empty table is just the header).
    """
    dict_rows = [r for r in rows if isinstance(r, Mapping)]
    if dict_rows and len(dict_rows) != len(rows):
        raise TypeError("rows must be all mappings or all sequences")
    if columns is None:
        if not dict_rows:
            raise ValueError("columns is required when rows are sequences (or there are no rows)")
        cols: list[str] = []
        for r in dict_rows:
            for k in r:
                if k not in cols:
                    cols.append(k)
    else:
        cols = list(columns)
    body: list[list[str]] = []
    for r in rows:
        if isinstance(r, Mapping):
            cells = [format_cell(r.get(c), floatfmt) for c in cols]
        else:
            if len(r) != len(cols):
                raise ValueError(f"row has {len(r)} cells, header has {len(cols)}: {r!r}")
            cells = [format_cell(v, floatfmt) for v in r]
        body.append(cells)
    marks = {"l": ":---", "r": "---:", "c": ":---:"}
    align = align or {}
    for c, a in align.items():
        if a not in marks:
            raise ValueError(f"align[{c!r}] must be 'l', 'r' or 'c', got {a!r}")
    header = "| " + " | ".join(format_cell(c) for c in cols) + " |"
    rule = "| " + " | ".join(marks.get(align.get(c, ""), "---") for c in cols) + " |"
    lines = [header, rule] + ["| " + " | ".join(cells) + " |" for cells in body]
    return "\n".join(lines) + "\n"
