"""The first flight's compile: the vector kernel's against the scalar kernel's (its step and
its kernel), each in a fresh process on an empty compile cache, alternating, medians.

    python benchmarks/vector_compile.py [--repeats N] [--controller se3]

Wall time and CPU time (the process and its children) from ``import quadlaw`` to the result
of a 10 ms flight of 16 vehicles (crazyflie, circle; one block, above every CPU's routing
threshold, ``sim.vector.routing``: one vehicle alone flies on the scalar kernel); ``QUADLAW_VECTOR=0`` flies it on the scalar kernel. On an idle core the scalar path compiles
its step in a second process beside the kernel (``compile_first``), and the vector path its
control sample beside its kernel (``sim.vector.kernel.ensure_kernel``). The machine may be
shared: compare the pair, not the times.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

SCRIPT = (
    "import os, time; t0 = time.perf_counter(); c0 = os.times(); import quadlaw; "
    "quadlaw.simulate(quadlaw.preset('crazyflie'), {controller!r}, quadlaw.references.Circle(radius=1.0), "
    "duration=0.01, n_vehicles=16); "
    "c1 = os.times(); "
    "print(time.perf_counter() - t0, c1.user + c1.system + c1.children_user + c1.children_system "
    "- c0.user - c0.system - c0.children_user - c0.children_system)"
)


def first_flight(vector: bool, controller: str) -> tuple[float, float]:
    """(wall s, CPU s) of a first flight on an empty cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, QUADLAW_CACHE_DIR=cache, QUADLAW_VECTOR="1" if vector else "0", QUADLAW_QUIET="1")
        out = subprocess.run([sys.executable, "-c", SCRIPT.format(controller=controller)], env=env,
                             capture_output=True, text=True, check=True)
        wall, cpu = out.stdout.strip().splitlines()[-1].split()
        return float(wall), float(cpu)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--controller", default="se3")
    args = ap.parse_args()
    runs: dict[str, list[tuple[float, float]]] = {"scalar kernel": [], "vector kernel": []}
    for _ in range(args.repeats):
        runs["scalar kernel"].append(first_flight(False, args.controller))
        runs["vector kernel"].append(first_flight(True, args.controller))
    print(f"{args.controller}, first flight of 16 vehicles on an empty cache")
    for label, times in runs.items():
        wall = statistics.median(t[0] for t in times)
        cpu = statistics.median(t[1] for t in times)
        print(f"{label:14} wall median {wall:6.1f} s, CPU median {cpu:6.1f} s  "
              f"runs {' '.join(f'{t[0]:.1f}/{t[1]:.1f}' for t in times)}")
    for k, what in ((0, "wall"), (1, "CPU")):
        ratio = statistics.median(t[k] for t in runs["vector kernel"]) / statistics.median(t[k] for t in runs["scalar kernel"])
        print(f"vector / scalar ({what}): {ratio:.2f}")


if __name__ == "__main__":
    main()
