"""Where the first compile goes: the tree of numba compilations (total and own seconds) of
one flight, in a fresh process with an empty compile cache.

    python benchmarks/compile_profile.py [CONTROLLER] [--actuators MODE] [--threshold SECONDS]

Uses numba's compile events (``numba.core.event``); each node is one function compiled for
one signature, its children the functions it needed first. Timing overhead is small, but the
numbers vary by about 10 % from run to run on a shared machine.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

CHILD = r"""
import sys, time
t0 = time.perf_counter()
from numba.core import event

class Node:
    def __init__(self, name):
        self.name, self.kids, self.dt = name, [], 0.0

class Recorder(event.Listener):
    def __init__(self):
        self.root = Node("flight")
        self.stack = [(self.root, 0.0)]

    def on_start(self, ev):
        node = Node(ev.data["dispatcher"].py_func.__qualname__.replace("<locals>.", ""))
        self.stack[-1][0].kids.append(node)
        self.stack.append((node, time.perf_counter()))

    def on_end(self, ev):
        node, t = self.stack.pop()
        node.dt = time.perf_counter() - t

rec = Recorder()
event.register("numba:compile", rec)
import quadlaw
t1 = time.perf_counter()
quadlaw.simulate(quadlaw.preset("paper"), sys.argv[1], "hover", duration=0.01, save_every=0, actuators=sys.argv[3])
t2 = time.perf_counter()
print(f"import {t1 - t0:.2f} s, first flight {t2 - t1:.2f} s (total, own seconds per compiled function)")
threshold = float(sys.argv[2])

def show(node, depth):
    for kid in sorted(node.kids, key=lambda k: -k.dt):
        if kid.dt >= threshold:
            own = kid.dt - sum(c.dt for c in kid.kids)
            print(f"{'  ' * depth}{kid.dt:6.2f} {own:6.2f}  {kid.name}")
            show(kid, depth + 1)

show(rec.root, 0)
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("controller", nargs="?", default="fl-pd")
    ap.add_argument("--actuators", default="ideal", help="simulate's actuators (ideal, rotors, ...)")
    ap.add_argument("--threshold", type=float, default=0.1, help="hide functions below this many seconds")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, QUADLAW_CACHE_DIR=cache)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", CHILD, args.controller, str(args.threshold), args.actuators], env=env, check=True)
        print(f"process wall time {time.perf_counter() - t0:.2f} s")


if __name__ == "__main__":
    main()
