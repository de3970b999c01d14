"""Whether two compile caches hold the same machine code, function by function: for a change
that should not touch some compiled code (the vector kernel's stages after an edit of the
scalar forms, say), proof that it did not, without timing anything.

    python benchmarks/compiled_diff.py CACHE_A CACHE_B [--only vector_]

CACHE_A and CACHE_B are two trees' ``QUADLAW_CACHE_DIR`` after the same flights (e.g. the
``.cache-ab`` of two ``ab_trees.py`` trees, after a flight that compiles what is compared).
Each numba cache entry (``*.nbc``) found in both, matched by module and function name (not
by the source line in its name), is disassembled (``objdump``, which must be on PATH) and its
instructions compared with addresses, symbol names and numeric operands masked: "same" means
the same instructions on the same registers in the same order (stack offsets and constants
may differ). Entries of one cache only are listed as such.
"""

from __future__ import annotations

import argparse
import pickle
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def _objects(obj, out: list[bytes]) -> list[bytes]:
    """Every ELF object inside an unpickled cache entry."""
    if isinstance(obj, bytes) and obj[:4] == b"\x7fELF":
        out.append(obj)
    elif isinstance(obj, (tuple, list)):
        for x in obj:
            _objects(x, out)
    elif isinstance(obj, dict):
        for x in obj.values():
            _objects(x, out)
    return out


def instructions(entry: Path) -> list[str]:
    """The entry's instructions, addresses, symbols and numbers masked."""
    import numba  # noqa: F401 - the entries unpickle numba's classes

    found = _objects(pickle.loads(entry.read_bytes()), [])
    if not found:
        return []
    with tempfile.NamedTemporaryFile(suffix=".o") as f:
        f.write(max(found, key=len))
        f.flush()
        text = subprocess.run(["objdump", "-d", "--no-show-raw-insn", f.name], capture_output=True, text=True,
                              check=True).stdout
    out = []
    for line in text.splitlines():
        m = re.match(r"\s*[0-9a-f]+:\s*(\S.*)", line)
        if m:
            ins = re.sub(r"<[^>]*>", "<>", m.group(1))
            out.append(re.sub(r"\b(0x)?[0-9a-f]+\b", "N", ins))
    return out


def entries(root: Path, only: str) -> dict[str, Path]:
    """Cache entries under root by 'module dir prefix / module.function' (line numbers dropped)."""
    found = {}
    for path in sorted(root.rglob("*.nbc")):
        module = path.parent.name.rsplit("_", 1)[0]
        key = f"{module}/{re.sub(r'-[0-9]+[.]py[0-9]+[.][0-9]+[.]nbc$', '', path.name)}"
        if only in key:
            found.setdefault(key, path)
    return found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cache_a", type=Path)
    ap.add_argument("cache_b", type=Path)
    ap.add_argument("--only", default="", help="compare only entries whose 'module/function' contains this")
    args = ap.parse_args(argv)
    if shutil.which("objdump") is None:
        raise SystemExit("objdump is not on PATH")
    a, b = entries(args.cache_a, args.only), entries(args.cache_b, args.only)
    different = 0
    for key in sorted(a.keys() | b.keys()):
        if key not in a or key not in b:
            print(f"{key:64s} only in {'A' if key in a else 'B'}")
            continue
        ia, ib = instructions(a[key]), instructions(b[key])
        same = ia == ib
        different += not same
        print(f"{key:64s} {len(ia):6d} {len(ib):6d}  {'same' if same else 'DIFFERENT'}")
    return 1 if different else 0


if __name__ == "__main__":
    sys.exit(main())
