"""What a simulation will allocate, checked against what the machine can give before anything
is allocated (a run that would not fit is refused with what to change, not killed)."""

from __future__ import annotations

import os
import resource
import time
from typing import TYPE_CHECKING

from ..control.layout import AUX_SIZE, C_SIZE
from ..errors import ParameterError
from . import _kernel as K

if TYPE_CHECKING:
    from .plan import Plan

MEMORY_FRACTION = 0.8  # of MemAvailable a run may plan to use
LOG_FLOATS = 12 + 4 + 4 + 4 + AUX_SIZE  # state, commanded and applied wrench, rotor speeds, aux


def estimate_bytes(plan: Plan, cstate_size: int = C_SIZE) -> dict[str, int]:
    """Bytes per part of what ``Simulation`` allocates for ``plan`` (and ``result()`` adds)."""
    n, f = plan.n, 8
    n_refs = len(plan.references)
    rows = plan.n_samples + 1
    parts = {
        "logs": (n if plan.n_save else 0) * plan.n_save * LOG_FLOATS * f,
        "reference table": n_refs * rows * 20 * f * 2,  # the evaluation and its stacked copy
        "delay buffer": n * (plan.measurement.delay_steps(plan.dt) + 1) * 12 * f,
        "per-vehicle state": n * (12 * 3 + 4 * 5 + cstate_size + AUX_SIZE + K.M_SIZE + 8) * f,
    }
    if plan.n_save and not (plan.save_every == plan.ctrl_every and plan.n_steps % plan.ctrl_every == 0):
        parts["logged reference"] = n_refs * plan.n_save * 20 * f * 2  # evaluated at the log times
    if plan.n_save:
        parts["result copies"] = (n * plan.n_save * (AUX_SIZE + 1)) * f  # flags and commanded attitude
    return parts


def _mem_available() -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _cgroup_headroom() -> int | None:
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"),
    ):
        try:
            with open(limit_file) as fh:
                text = fh.read().strip()
            if text == "max":
                return None
            limit = int(text)
            if limit >= 2**60:  # "no limit" on cgroup v1
                return None
            with open(usage_file) as fh:
                used = int(fh.read().strip())
            return max(0, limit - used)
        except (OSError, ValueError):
            continue
    return None


def _address_space_headroom() -> int | None:
    try:
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError, AttributeError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    try:
        with open("/proc/self/statm") as fh:
            used = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):
        return None
    return max(0, soft - used)


def memory_limit() -> tuple[int | None, str]:
    """(bytes a run may plan to allocate, where that comes from); None when nothing is known.

    ``$QUADLAW_MEMORY_LIMIT`` (bytes, or with a K/M/G suffix) overrides; otherwise the smallest
    of MEMORY_FRACTION x MemAvailable, the RLIMIT_AS headroom and the cgroup's headroom, read
    again when the last reading is more than SYSTEM_LIMIT_TTL seconds old.
    """
    text = os.environ.get("QUADLAW_MEMORY_LIMIT", "").strip()
    if text:
        scale = {"K": 2**10, "M": 2**20, "G": 2**30}.get(text[-1].upper(), 1)
        try:
            value = float(text[:-1] if scale > 1 else text) * scale
        except ValueError:
            raise ParameterError(f"QUADLAW_MEMORY_LIMIT must be bytes or a number with K/M/G, got {text!r}") from None
        if not value > 0:
            raise ParameterError(f"QUADLAW_MEMORY_LIMIT must be > 0, got {text!r}")
        return int(value), "QUADLAW_MEMORY_LIMIT"
    now = time.monotonic()
    if _SYSTEM_LIMIT and now - _SYSTEM_LIMIT[0] < SYSTEM_LIMIT_TTL:
        return _SYSTEM_LIMIT[1]
    _SYSTEM_LIMIT[:] = [now, _system_limit()]
    return _SYSTEM_LIMIT[1]


SYSTEM_LIMIT_TTL = 1.0  # s the system's reading is reused (reading it costs about 0.1 ms a run)
_SYSTEM_LIMIT: list = []  # [time.monotonic() of the reading, (bytes, where)]


def _system_limit() -> tuple[int | None, str]:
    """The smallest of MEMORY_FRACTION x MemAvailable, the RLIMIT_AS and the cgroup headroom."""
    candidates = []
    avail = _mem_available()
    if avail is not None:
        candidates.append((int(MEMORY_FRACTION * avail), f"{MEMORY_FRACTION:.0%} of the available memory"))
    for value, where in ((_address_space_headroom(), "the address-space limit (ulimit -v)"),
                         (_cgroup_headroom(), "the memory cgroup's limit")):
        if value is not None:
            candidates.append((value, where))
    if not candidates:
        return None, "unknown"
    return min(candidates)


def _gib(b: float) -> str:
    return f"{b / 2**30:.2f} GiB" if b >= 2**28 else f"{b / 2**20:.1f} MiB"


def check_memory(plan: Plan, cstate_size: int = C_SIZE) -> None:
    """Refuse a plan whose allocations would not fit, naming the largest parts and what to change."""
    parts = estimate_bytes(plan, cstate_size)
    total = sum(parts.values())
    limit, where = memory_limit()
    if limit is None or total <= limit:
        return
    biggest = ", ".join(f"{k} {_gib(v)}" for k, v in sorted(parts.items(), key=lambda kv: -kv[1])[:3])
    advice = []
    if parts["logs"] > total / 4:
        advice.append(f"save_every=0 (final state and metrics only) or a larger save_every (e.g. {plan.save_every * 10})")
    advice.append("a shorter duration")
    if plan.n > 1:
        advice.append("fewer vehicles per call")
    if parts["delay buffer"] > total / 4:
        advice.append("a shorter measurement delay")
    raise ParameterError(
        f"this run would allocate about {_gib(total)} ({biggest}) but {where} allows {_gib(limit)}; "
        f"use {', '.join(advice)}"
    )
