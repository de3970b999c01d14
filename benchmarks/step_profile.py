"""Where the single flight's compiled step goes, function by function: ``perf`` sampling of
the compiled code with a symbol map written from numba's own object code.

    python benchmarks/step_profile.py [--flights 300] [--freq 20000] [--controller fl-pd] [--hot 0]

The flight is ``single_flight.py``'s (the paper preset, the 1 m step, 10 s at 1 kHz, the full
log). numba's machine code lives in anonymous memory, which ``perf`` cannot name; this script
keeps the object code of every library numba loads or compiles (a wrapper around
``CodeLibrary._set_compiled_object``, the call numba's disk cache makes), reads its symbols
with ``objdump -t`` (the functions LLVM did not inline keep their own symbol) and writes
``/tmp/perf-<pid>.map``, the file ``perf report`` reads for JIT code. Then it samples its own
process (``perf record -e cpu-clock -p <pid>``: a timer, so it works on a VM without hardware
counters) while it flies ``--flights`` flights, and prints each symbol's share of the samples
and its share of the compiled loop's ns per step (the loop's CPU time a flight, from the
flights' ``run()``, divided by the flight's 10 000 steps). ``--hot N`` adds the N hottest
instructions of the kernel and of the controller step (offsets into the function; read them
against ``objdump -d`` of the object, which ``--keep DIR`` writes).

Needs ``perf`` (``apt-get install linux-perf``) and ``objdump``; perf_event_paranoid must allow
sampling one's own process. The machine may be shared: the shares hold under load better than
the times, and a sampled profile says where the CPU's time went, not what a change would save
(a function's share includes the cost of reaching it; measure a change with ``ab_trees.py``).
"""

from __future__ import annotations

import argparse
import collections
import os
import re
import shutil
import signal
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numba.core.codegen as _codegen

_OBJECTS: list[tuple[object, bytes]] = []
_set_compiled = _codegen.CodeLibrary._set_compiled_object


def _keep_object(self, value):  # numba's cache hands each loaded library its object code here
    _OBJECTS.append((self, value))
    return _set_compiled(self, value)


_codegen.CodeLibrary._set_compiled_object = _keep_object

import quadlaw  # after the wrapper: the kernel's library is loaded on its first use
from quadlaw.references import Step
from quadlaw.sim.flight import Flight
from quadlaw.sim.stepping import Simulation

STEPS = 10_000  # a 10 s flight at 1 kHz


def short_name(mangled: str) -> str:
    """The dotted Python name in numba's mangled symbol (``_ZN7quadlaw3sim...``), its prefix
    ``cfunc.`` or ``cpython.`` kept as a tag."""
    tag = ""
    if mangled.startswith("cfunc."):
        tag, mangled = "cfunc ", mangled[len("cfunc."):]
    m = re.match(r"_ZN(.*)", mangled)
    if not m:
        return mangled[:60]
    rest, parts = m.group(1), []
    while rest and rest[0].isdigit():
        n = re.match(r"\d+", rest).group(0)
        rest = rest[len(n):]
        parts.append(rest[: int(n)])
        rest = rest[int(n):]
    if parts and parts[0] == "cpython":
        tag, parts = "cpython ", parts[1:]
    return tag + ".".join(p for p in parts if p != "quadlaw")


def write_perf_map(keep: Path | None) -> dict[str, tuple[int, int, Path]]:
    """Write /tmp/perf-<pid>.map for every kept library's functions; returns name -> (address,
    size, object file) of quadlaw's functions."""
    out: dict[str, tuple[int, int, Path]] = {}
    lines = []
    tmp = Path(tempfile.mkdtemp(prefix="step-profile-"))
    for n, (lib, buf) in enumerate(_OBJECTS):
        path = (keep or tmp) / f"lib{n}.o"
        path.write_bytes(buf)
        table = subprocess.run(["objdump", "-t", str(path)], capture_output=True, text=True, check=True).stdout
        funcs = []
        for row in table.splitlines():
            f = row.split()
            if len(f) >= 6 and f[-3] in (".ltext", ".text") and int(f[-2], 16) > 0 and "F" in f[1:-3]:
                funcs.append((int(f[0], 16), int(f[-2], 16), f[1], f[-1]))
        anchor = next(((v, name) for v, _, bind, name in funcs if bind == "g"), None)
        if anchor is None:
            continue
        try:
            base = lib.get_pointer_to_function(anchor[1]) - anchor[0]
        except Exception:  # noqa: BLE001, S112 - a library whose code is not finalized: left unnamed
            continue
        for value, size, _, name in funcs:
            short = short_name(name)
            lines.append(f"{base + value:x} {size:x} {short}")
            if short not in out:
                out[short] = (base + value, size, path)
    Path(f"/tmp/perf-{os.getpid()}.map").write_text("\n".join(lines) + "\n")
    if keep is None:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def fly(params, controller, reference, flights: int) -> list[int]:
    """``flights`` flights as simulate flies them; the CPU ns of each flight's run()."""
    ns = []
    for _ in range(flights):
        sim = Simulation(Flight(params, controller, reference, duration=STEPS / 1000.0))
        t0 = time.thread_time_ns()
        sim.run()
        ns.append(time.thread_time_ns() - t0)
        sim.result()
    return ns


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--flights", type=int, default=300)
    ap.add_argument("--freq", type=int, default=20000, help="samples per second (perf -F)")
    ap.add_argument("--controller", default="fl-pd")
    ap.add_argument("--hot", type=int, default=0, help="print the N hottest instructions of the top functions")
    ap.add_argument("--keep", type=Path, default=None, help="write the object files here (objdump -d them)")
    ap.add_argument("--top", type=int, default=25)
    args = ap.parse_args(argv)
    if shutil.which("perf") is None or shutil.which("objdump") is None:
        raise SystemExit("perf and objdump are needed (apt-get install linux-perf binutils)")
    if args.flights < 1 or args.freq < 1:
        raise SystemExit("--flights and --freq must be >= 1")
    if args.keep is not None:
        args.keep.mkdir(parents=True, exist_ok=True)
    params, reference = quadlaw.preset("paper"), Step(end=(1.0, 0.0, 0.0))
    controller = quadlaw.make_controller(args.controller)
    fly(params, controller, reference, 3)  # compile or load; warm the allocator
    symbols = write_perf_map(args.keep)
    data = Path(tempfile.mkdtemp(prefix="step-profile-data-")) / "perf.data"
    load0 = os.getloadavg()[0]
    rec = subprocess.Popen(["perf", "record", "-q", "-e", "cpu-clock", "-F", str(args.freq), "-p", str(os.getpid()),
                            "-o", str(data)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(0.5)  # perf attaches
    ns = fly(params, controller, reference, args.flights)
    rec.send_signal(signal.SIGINT)
    _, err = rec.communicate()
    load1 = os.getloadavg()[0]
    if rec.returncode not in (0, -signal.SIGINT) or not data.exists():
        raise SystemExit(f"perf record failed: {err.decode()[-500:]}")
    script = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,sym", "--tid", str(os.getpid())],
                            capture_output=True, text=True, check=True).stdout
    per_sym: collections.Counter[str] = collections.Counter()
    per_ip: dict[str, collections.Counter[int]] = collections.defaultdict(collections.Counter)
    for row in script.splitlines():
        f = row.split(None, 1)
        if not f:
            continue
        ip = int(f[0], 16)
        sym = f[1].strip() if len(f) > 1 else "[unknown]"
        per_sym[sym] += 1
        if sym in symbols:
            per_ip[sym][ip - symbols[sym][0]] += 1
    total = sum(per_sym.values())
    compiled = sum(c for s, c in per_sym.items() if s in symbols)
    run_ms = statistics.median(ns) / 1e6
    print(f"{args.controller}, paper preset, 1 m step, 10 s, full log: {args.flights} flights; run() median "
          f"{run_ms:.3f} ms CPU ({1e6 * run_ms / STEPS:.0f} ns a step); {total} samples, {compiled} in quadlaw's "
          f"compiled code; load {load0:.1f} -> {load1:.1f} (shared machine)")
    print(f"{'function':58s} {'% samples':>9s} {'% compiled':>10s} {'ns/step':>8s}")
    for sym, c in per_sym.most_common(args.top):
        share = c / compiled if sym in symbols else float("nan")
        print(f"{sym[:58]:58s} {100 * c / total:9.1f} {100 * share:10.1f} {share * 1e6 * run_ms / STEPS:8.1f}")
    for sym, _ in per_sym.most_common(4):
        if args.hot and sym in per_ip:
            print(f"hottest instructions of {sym} (offset: samples; {symbols[sym][2]})")
            for off, c in per_ip[sym].most_common(args.hot):
                print(f"  +0x{off:x}: {c}")
    os.unlink(f"/tmp/perf-{os.getpid()}.map")
    shutil.rmtree(data.parent, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
