"""The scalar step's calls inlined by LLVM (``_jit.njit_hot``): a function so marked is
inlined into its callers, its callees do not inherit the mark, and the single flight's
compiled code holds the fl step as one function and the kernel's per-step helpers inlined
(a change that brings a call back is seen here, not only as a slower flight)."""

from __future__ import annotations

import os
import pickle
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import quadlaw
from quadlaw import _jit
from quadlaw.references import Step

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from compiled_diff import _objects  # every ELF object of an unpickled cache entry

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
pytestmark = pytest.mark.skipif(JIT_OFF, reason="compiled code only")


@_jit.njit_borrow
def _inner(x):
    return x * 2.0 + 1.0


@_jit.njit_hot
def _hot(x):
    return _inner(x) * 3.0


@_jit.njit
def _caller(x):
    return _hot(x) - 1.0


def test_njit_hot_is_forceinline_and_its_callees_do_not_inherit_it():
    assert _caller(2.0) == (2.0 * 2.0 + 1.0) * 3.0 - 1.0
    # _inner compiles inside _hot's compile: without its own explicit forceinline=False it
    # would take _hot's (numba's inheritance of unset options)
    hot = next(iter(_hot.overloads.values()))
    inner = next(iter(_inner.overloads.values()))
    assert hot.fndesc.inline is True
    assert inner.fndesc.inline is False


def _functions(pattern: str) -> set[str]:
    """The names of the functions in the machine code of the disk-cache entries matching
    ``pattern`` (numba's mangled names, the Python names read back)."""
    names = set()
    for entry in Path(_jit.CACHE_DIR).rglob(pattern):
        for obj in _objects(pickle.loads(entry.read_bytes()), []):
            with tempfile.NamedTemporaryFile(suffix=".o") as f:
                f.write(obj)
                f.flush()
                table = subprocess.run(["objdump", "-t", f.name], capture_output=True, text=True, check=True).stdout
            for row in table.splitlines():
                parts = row.split()
                if len(parts) >= 6 and " F " in row and parts[-3].endswith("text"):
                    names.add(parts[-1])
    return names


@pytest.mark.skipif(not _jit.CACHE or shutil.which("objdump") is None, reason="needs the disk cache and objdump")
def test_the_single_flight_steps_without_calls_to_its_helpers():
    quadlaw.simulate(quadlaw.preset("paper"), quadlaw.make_controller("fl-pd"), Step(end=(1.0, 0.0, 0.0)),
                     duration=0.01)
    step = _functions("cascade.step_fl-*.nbc")
    assert step, "the fl step's cache entry is missing"
    # the step and its C wrapper (what the loop's pointer calls), nothing the step would call
    assert all("step_fl" in name for name in step), sorted(step)
    kernel = _functions("_kernel._run_range-*.nbc")
    assert kernel, "the kernel's cache entry is missing"
    for helper in ("_log", "_log_sample", "_divergence_reason", "_sample_metrics", "_position_error"):
        assert not any(f"{len(helper)}{helper}B" in name for name in kernel), (helper, sorted(kernel))
