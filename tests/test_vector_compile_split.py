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
from quadlaw.sim.vector import routing

JIT_OFF = os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")

FLIGHT = {"controller": "se3", "duration": 0.01, "n_vehicles": routing.MIN_VEHICLES}  # the fewest the vector kernel flies

CHILD = r"""
import json
import quadlaw
from numba.core import event
from quadlaw.disturbances import StateSineDelta
from quadlaw.sim.vector import kernel as VK
from quadlaw.sim.vector import routing

compiled = []

class Compiles(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"])

    def on_end(self, ev):
        pass

seen = {}
real = VK.split_blocks
FORCED = THEIRS

def spy(blocks, sample_s):
    seen["blocks"] = blocks
    if FORCED:  # the worker's share named by the test (the blocks _step_block calls among them)
        mask = sum(1 << k for k, bc in enumerate(blocks) if bc.name in FORCED)
        seen["split"] = VK.plan_split(blocks, mask, sample_s)
    else:
        seen["split"] = real(blocks, sample_s)
    return seen["split"]

VK.split_blocks = spy
event.register("numba:compile", Compiles())
quadlaw.simulate(quadlaw.preset("crazyflie"), "se3", quadlaw.references.Circle(radius=1.0), StateSineDelta(),
                 duration=0.01, n_vehicles=routing.MIN_VEHICLES, plant=PLANT)
mine, theirs = seen["split"].mine, seen["split"].theirs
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
@pytest.mark.parametrize(("plant", "theirs"), [("so3", ()), ("euler", ("_trig_block", "_stage_trig_block", "_log_block"))])
def test_a_worker_compiles_some_blocks_and_this_process_loads_them(tmp_path, plant, theirs):
    """An empty cache for the kernel, its blocks and the sample (the rest copied from this
    session's cache), a second process forced: every block the kernel calls is one that
    block_calls predicts, with the very argument types numba compiles it for (no second
    signature compiled here); the worker's blocks are loaded here, not compiled, also when
    this process's _step_block calls them (the split the costs choose on SO(3); on the Euler
    plant one that gives the worker both trig blocks)."""
    import quadlaw
    from quadlaw import _jit
    from quadlaw.disturbances import StateSineDelta

    quadlaw.simulate(quadlaw.preset("crazyflie"), reference=quadlaw.references.Circle(radius=1.0),
                     disturbance=StateSineDelta(), plant=plant, **FLIGHT)
    missing = ("kernel._", "so3_plant.", "pipeline.control_sample__se3")
    src = Path(_jit.CACHE_DIR)
    shutil.copytree(src, tmp_path / src.name, ignore=lambda d, names: [n for n in names if n.startswith(missing)])
    env = dict(os.environ, QUADLAW_CACHE_DIR=str(tmp_path), QUADLAW_COMPILE_WORKERS="2", QUADLAW_QUIET="1")
    child = CHILD.replace("THEIRS", repr(theirs)).replace("PLANT", repr(plant))
    out = subprocess.run([sys.executable, "-c", child], env=env, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr[-3000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    if plant == "so3":
        assert {"_step_block", "_stage_trig_block"} & set(got["blocks"]) == set()  # numba prunes the Euler step
        assert {"step_block", "load_block", "store_block", "log_block", "_control_block"} <= set(got["blocks"])
    else:
        assert {"_step_block", "_stage_trig_block", "_trig_block"} <= set(got["blocks"])
        assert set(got["theirs"]) == set(theirs)
    assert got["theirs"], "the split gave the worker nothing"
    assert all(got["signatures"].values()), got["signatures"]
    assert not set(got["theirs"]) & set(got["compiled_here"]), got
    assert set(got["compiled_here"]) == set(got["blocks"]) - set(got["theirs"])
    assert got["chunk_compiled_here"]


def test_the_split_ends_soonest_by_its_costs():
    """Blocks that call no other block and share nothing: the end is the old closed form,
    max(this process's blocks, the worker's) + _run_chunk against the worker's blocks + the
    sample, and the split is no later than giving the worker nothing or any one block."""
    blocks = [VK.BlockCall("m", name, ()) for name in VK.BLOCK_S if name.startswith("_")]
    total = sum(VK.BLOCK_S[bc.name] for bc in blocks)

    def end(theirs: list) -> float:
        t = sum(VK.BLOCK_S[bc.name] for bc in theirs)
        ready = VK.WORKER_START_S + t
        return max(max(total - t, ready if theirs else 0.0) + VK.CHUNK_S, ready + sample)

    for sample in (0.0, 0.9, 3.2, 50.0):
        split = VK.split_blocks(blocks, sample)
        assert sorted(split.mine + split.theirs, key=blocks.index) == blocks
        assert split.end == pytest.approx(end(split.theirs))
        assert end(split.theirs) <= min(end([]), *(end([bc]) for bc in blocks)) + 1e-9
    assert VK.split_blocks(blocks, 50.0).theirs == []  # a sample longer than the kernel: the worker has enough
    assert VK.split_blocks([], 1.0)[:2] == ([], [])


def test_a_block_waits_for_the_worker_block_it_calls(monkeypatch):
    """A block of this process that calls a worker's block, directly or through another of its
    blocks, starts once the worker has it (the worker compiles the blocks this process calls
    first, this process its others before the waiting ones); a worker's block that calls one
    of this process's compiles that one in the worker too."""
    monkeypatch.setattr(VK, "BLOCK_S", {"a": 1.0, "b": 2.0, "c": 0.5, "d": 0.25, "e": 0.125})
    monkeypatch.setattr(VK, "WORKER_START_S", 1.0)
    monkeypatch.setattr(VK, "CHUNK_S", 0.75)
    a, b, c, d, e = (VK.BlockCall("m", "a", ()), VK.BlockCall("m", "b", (), ("e",)), VK.BlockCall("m", "c", ()),
                     VK.BlockCall("m", "d", ()), VK.BlockCall("m", "e", (), ("a",)))
    blocks = [d, a, e, b, c]  # as block_calls lists them: a block after the blocks it calls
    assert VK.calls_of(blocks) == {"a": set(), "b": {"a", "e"}, "c": set(), "d": set(), "e": {"a"}}
    split = VK.plan_split(blocks, 0b00011, 0.0)  # the worker: d and a, a (which e and b call) first
    assert [bc.name for bc in split.theirs] == ["a", "d"]
    assert [bc.name for bc in split.mine] == ["c", "e", "b"]
    # worker: a ready at 1 + 1 = 2, d at 2.25; here: c 0.5, then e from 2 to 2.125, b to 4.125; chunk 4.875
    assert split.end == pytest.approx(4.875)
    split = VK.plan_split(blocks, 0b00001, 0.0)  # d alone in the worker; a, e, b, c here
    assert split.end == pytest.approx(max(1.0 + 0.25, 1.0 + 0.125 + 2.0 + 0.5) + 0.75)
    assert VK.plan_split(blocks, 0b00000, 0.0).end == pytest.approx(0.25 + 1.0 + 0.125 + 2.0 + 0.5 + 0.75)
    split = VK.plan_split(blocks, 0b01000, 0.0)  # b in the worker: it compiles a and e there too
    assert [bc.name for bc in split.theirs] == ["b"]
    assert split.end == pytest.approx(max(0.25 + 1.0 + 0.125 + 0.5, 1.0 + 1.0 + 0.125 + 2.0) + 0.75)


@pytest.mark.skipif(JIT_OFF, reason="a compile worker runs compiled jobs")
def test_a_reporting_worker_says_each_job_done():
    worker = _compile.Worker([("call", "quadlaw.sim.vector.block:new_block", "a block")], report=True)
    try:
        assert worker.wait_for(1)
        assert not worker.wait_for(2)  # it ended after its one job
    finally:
        assert worker.wait()
