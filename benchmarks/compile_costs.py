"""The compile seconds behind ``quadlaw.sim.precompile._cost`` and ``SHARED_S``: each sequence of
``quadlaw paper``'s compile jobs compiled one after another in a fresh process on an empty
cache (CPU seconds of each) (``quadlaw.sim.precompile._compile_jobs``), so that a job after one of its kind shows what the shared
callees save.

    python benchmarks/compile_costs.py [SEQUENCE ...]

A sequence is jobs joined by ``+``: ``grouped`` (the kernel with disturbances or rotors, and
``rotor_group``'s mixer), ``plain`` (the plain kernel), ``fl`` (both variants),
``small-angle``, ``se3``, or the struct-of-arrays kernel of a batch of 8 with its control
sample (``vector-fl``: fl-pd, ``vector-small-angle``: pid, ``vector-se3``; crazyflie on the 1 m
circle, one process: ``VECTOR_S``). Default: the seven sequences of the closing note's table
and the three vector kernels alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

DEFAULT = ("grouped+plain", "plain+grouped", "small-angle+fl+se3", "fl+small-angle+se3",
           "grouped+small-angle+se3", "plain+fl", "se3", "vector-fl", "vector-small-angle", "vector-se3")

CHILD = r"""
import os, sys, time
os.environ["QUADLAW_QUIET"] = "1"
import quadlaw
from quadlaw.sim import precompile as C
from quadlaw.control.families import FAMILIES

flight = dict(vehicle=quadlaw.preset("paper"), controller="fl-pd", reference="hover", duration=0.01, save_every=0)
jobs = {
    "plain": ("kernel", flight, "the simulation kernel for controller steps"),
    "grouped": ("kernel", dict(flight, actuators="rotors"),
                "the simulation kernel for controller steps with disturbances or the rotor plant"),
    "fl": ("step", (FAMILIES.by_name("fl").code, ("", "ablated")), "fl"),
    "small-angle": ("step", (FAMILIES.by_name("small-angle").code, ("",)), "small-angle"),
    "se3": ("step", (FAMILIES.by_name("se3").code, ("",)), "se3"),
}
batch = dict(vehicle=quadlaw.preset("crazyflie"), reference=quadlaw.references.Circle(radius=1.0), duration=0.01,
             n_vehicles=16)
for family, controller in (("fl", "fl-pd"), ("small-angle", "pid"), ("se3", "se3")):
    jobs["vector-" + family] = ("vector", dict(batch, controller=controller), f"the vector simulation kernel ({family}: ...)")
out = []
for name in sys.argv[1].split("+"):
    t0 = time.process_time()  # CPU time: the machine may be shared (a worker of its own has a core)
    C._compile_jobs([jobs[name]])
    out.append(f"{name} {time.process_time() - t0:.2f} s")
print(", ".join(out))
"""


def main(argv: list[str] | None = None) -> int:
    for seq in (argv if argv is not None else sys.argv[1:]) or DEFAULT:
        with tempfile.TemporaryDirectory(prefix="quadlaw-costs-") as cache:
            env = {**os.environ, "QUADLAW_CACHE_DIR": cache, "QUADLAW_COMPILE_WORKERS": "1"}
            out = subprocess.run([sys.executable, "-c", CHILD, seq], env=env, capture_output=True, text=True)
            if out.returncode != 0:
                sys.stderr.write(out.stderr)
                return 1
            print(f"{seq:28s} {out.stdout.strip()}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
