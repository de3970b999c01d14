"""A first vector batch compiles its kernel's blocks in two processes: a worker compiles some of
them (``sim.vector.kernel.split_blocks``) and then the control sample into the disk cache, this
process the others and ``_run_chunk``, which loads the worker's."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from quadlaw import _compile
from quadlaw.sim.vector import kernel as VK

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

FLIGHT = {"controller": "se3", "duration": 0.01, "n_vehicles": 8, "plant": "so3"}

CHILD = r"""
import json
import quadlaw
from numba.core import event
from quadlaw.disturbances import StateSineDelta
from quadlaw.sim.vector import kernel as VK

compiled = []

class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"])

    def on_end(self, ev):
        pass

seen = {}
real = VK.block_calls

def spy(call):
    out = real(call)
    seen["blocks"] = out
    seen["split"] = VK.split_blocks(out, VK.SAMPLE_S["se3"])
    return out

VK.block_calls = spy
event.register("numba:compile", Compiles())
quadlaw.simulate(quadlaw.preset("crazyflie"), "se3", quadlaw.references.Circle(radius=1.0), StateSineDelta(),
                 duration=0.01, n_vehicles=8, plant="so3")
mine, theirs = seen["split"]
print(json.dumps({
    "blocks": [bc.name for bc in seen["blocks"]],
    "theirs": [bc.name for bc in theirs],
    "compiled_here": sorted({bc.name for bc in seen["blocks"] if bc.dispatcher in compiled}),
    "chunk_compiled_here": VK._run_chunk in compiled,
    "signatures": {bc.module + "." + bc.name: [str(s) for s in bc.dispatcher.overloads] == [str(bc.signature)]
                   for bc in seen["blocks"]},
}))
"""


@pytest.mark.skipif(JIT_OFF, reason="nothing is compiled with NUMBA_DISABLE_JIT=1")
def test_a_worker_compiles_some_blocks_and_this_process_loads_them(tmp_path):
    """An empty cache for the kernel, its blocks and the sample (the rest copied from this
    session's cache), a second process forced: every block the kernel calls is one that
    block_calls predicts, with the very argument types numba compiles it for (no second
    signature compiled here); the worker's blocks are loaded here, not compiled."""
    import quadlaw
    from quadlaw import _jit
    from quadlaw.disturbances import StateSineDelta

    quadlaw.simulate(quadlaw.preset("crazyflie"), reference=quadlaw.references.Circle(radius=1.0),
                     disturbance=StateSineDelta(), **FLIGHT)
    missing = ("kernel._", "so3_plant.", "pipeline.control_sample__se3")
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith(missing)])
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_COMPILE_WORKERS="2", QUADLAW_QUIET="1")
    out = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert {"_step_block"} & set(got["blocks"]) == set()  # SO(3): numba prunes the Euler step
    assert {"step_block", "load_block", "store_block", "log_block", "_control_block"} <= set(got["blocks"])
    assert got["theirs"], "the split gave the worker nothing"
    assert all(got["signatures"].values()), got["signatures"]
    assert not set(got["theirs"]) & set(got["compiled_here"]), got
    assert set(got["compiled_here"]) == set(got["blocks"]) - set(got["theirs"])
    assert got["chunk_compiled_here"]


def test_the_split_ends_soonest_by_its_costs():
    blocks = [VK.BlockCall("m", name, ()) for name in VK.BLOCK_S if name.startswith("_")]
    total = sum(VK.BLOCK_S[bc.name] for bc in blocks)

    def end(theirs: list) -> float:
        t = sum(VK.BLOCK_S[bc.name] for bc in theirs)
        ready = VK.WORKER_START_S + t
        return max(max(total - t, ready if theirs else 0.0) + VK.CHUNK_S, ready + sample)

    for sample in (0.0, 0.9, 3.2, 50.0):
        mine, theirs = VK.split_blocks(blocks, sample)
        assert sorted(mine + theirs, key=blocks.index) == blocks
        assert end(theirs) <= min(end([]), *(end([bc]) for bc in blocks)) + 1e-9
    assert VK.split_blocks(blocks, 50.0)[1] == []  # a sample longer than the kernel: the worker has enough
    assert VK.split_blocks([], 1.0) == ([], [])


@pytest.mark.skipif(JIT_OFF, reason="a compile worker runs compiled jobs")
def test_a_reporting_worker_says_each_job_done():
    worker = _compile.Worker([("call", "quadlaw.sim.vector.block:new_block", "a block")], report=True)
    try:
        assert worker.wait_for(1)
        assert not worker.wait_for(2)  # it ended after its one job
    finally:
        assert worker.wait()
