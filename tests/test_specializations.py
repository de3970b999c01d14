"""Each compiled function is compiled for one set of argument types per flight: a constant
passed as an argument (``k = G_CHAN``, ``has_noise = False``) types as a numba literal and
compiles its callee a second time, for nothing (issue 8, first run)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

# Fly (the rotor plant: the most callees), then list every quadlaw dispatcher compiled twice for the same types up to literals.
CHILD = r"""
import sys
import quadlaw
from numba.core import types
from numba.core.registry import CPUDispatcher

quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0, actuators="rotors")
seen = set()
for name, mod in list(sys.modules.items()):
    if not name.startswith("quadlaw"):
        continue
    for value in list(vars(mod).values()):
        if isinstance(value, CPUDispatcher) and id(value) not in seen:
            seen.add(id(value))
            plain = [tuple(types.unliteral(a) for a in sig) for sig in value.signatures]
            if len(set(plain)) < len(plain):
                print(value.py_func.__qualname__, value.signatures)
print("compiled", len(seen))
"""

# What the child compiles anew (the callers, whose typing requests their callees' types);
# the leaves load from this session's cache.
RECOMPILED = ("_kernel.", "cascade.", "__init__.outer_law", "actuators._allocate")


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_a_flight_compiles_each_function_once(tmp_path):
    import quadlaw
    from quadlaw import _jit

    quadlaw.simulate(quadlaw.preset("paper"), "fl-pd", "hover", duration=0.01, save_every=0, actuators="rotors")
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith(RECOMPILED)])
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_QUIET="1")
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert lines[-1].startswith("compiled ") and int(lines[-1].split()[1]) > 10, out.stdout
    assert lines[:-1] == [], "compiled twice:\n" + "\n".join(lines[:-1])
