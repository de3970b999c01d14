"""Which ``inline="always"`` functions numba copies into a first flight's compiled functions, how
often, and how large each copy is (IR statements), in a fresh process on an empty compile cache
(every compile in that process). Each copy is typed and lowered again at its site, so the
copies' statements are what the front end's typing and lowering scale with.

    python benchmarks/inline_copies.py [FLIGHT] [--top N]

FLIGHT as ``benchmarks/compile_phases.py`` (``fl-pd``, ``se3``, ``so3``, ``lone``; default fl-pd).
Per inlined function: its copies, the statements of one copy (its own IR, before the
functions inlined into it are expanded), and the callers that hold the copies; a copy inside
a copy counts once per site it ends up in (numba inlines from the innermost function out).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from compile_phases import FLIGHTS

CHILD = r"""
import json
from numba.core import event, inline_closurecall

copies = {}   # inlined function -> [copies, statements of one copy, {caller: copies}]
caller = ["(outside)"]

class Compiles(event.Listener):
    def on_start(self, ev):
        d = ev.data["dispatcher"]
        caller.append(f"{d.py_func.__module__.replace('quadlaw.', '')}.{d.py_func.__qualname__}")

    def on_end(self, ev):
        caller.pop()

real = inline_closurecall.InlineWorker.inline_ir

def inline_ir(self, caller_ir, block, i, callee_ir, callee_freevars, arg_typs=None):
    fid = callee_ir.func_id
    name = f"{fid.modname.replace('quadlaw.', '')}.{fid.func_qualname}"
    entry = copies.setdefault(name, [0, sum(len(b.body) for b in callee_ir.blocks.values()), {}])
    entry[0] += 1
    entry[2][caller[-1]] = entry[2].get(caller[-1], 0) + 1
    return real(self, caller_ir, block, i, callee_ir, callee_freevars, arg_typs)

inline_closurecall.InlineWorker.inline_ir = inline_ir
event.register("numba:compile", Compiles())
import quadlaw
from quadlaw.references import Circle
FLIGHT
print(json.dumps(copies))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("flight", nargs="?", default="fl-pd", choices=sorted(FLIGHTS))
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="quadlaw-inline-") as cache:
        env = dict(os.environ, QUADLAW_CACHE_DIR=cache, QUADLAW_COMPILE_WORKERS="1", QUADLAW_QUIET="1")
        out = subprocess.run([sys.executable, "-c", CHILD.replace("FLIGHT", FLIGHTS[args.flight])], env=env,
                             capture_output=True, text=True, check=False)
    if out.returncode != 0:
        sys.stderr.write(out.stderr[-3000:])
        raise SystemExit(f"{args.flight}: failed")
    copies = json.loads(out.stdout.strip().splitlines()[-1])
    rows = sorted(copies.items(), key=lambda kv: -kv[1][0] * kv[1][1])
    total = sum(n * size for n, size, _ in copies.values())
    print(f"{args.flight}: {sum(n for n, _, _ in copies.values())} inlined copies of {len(copies)} functions, "
          f"{total} IR statements copied in all")
    print(f"  {'copies':>6s} {'stmts':>6s} {'copied':>7s}  function  (callers: copies)")
    for name, (n, size, callers) in rows[:args.top]:
        where = ", ".join(f"{c.split('.')[-1]} {k}" for c, k in sorted(callers.items(), key=lambda kv: -kv[1]))
        print(f"  {n:6d} {size:6d} {n * size:7d}  {name}  ({where})")


if __name__ == "__main__":
    main()
