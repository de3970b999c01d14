"""Which flights may go to the vector kernel, decided before :mod:`.kernel` is imported: a
flight of fewer than :data:`MIN_VEHICLES` vehicles never imports it (its modules cost 50-80 ms
of a warm start), and ``QUADLAW_VECTOR=0`` sends every flight to the scalar kernel.

The rest of the test (which families, plants, disturbances) is :func:`.kernel.covers`'s.
Where a call goes changes its speed only: both kernels fly a vehicle to the same bits.
"""

from __future__ import annotations

import os

ENABLED = os.environ.get("QUADLAW_VECTOR", "1") != "0"
"""Whether run_batch sends the flights the vector kernel covers there (``QUADLAW_VECTOR=0``:
never; the tests switch it to fly the scalar reference)."""


def _host_features() -> str:
    from llvmlite import binding as ll

    return ll.get_host_cpu_features().flatten()


def vector_width() -> tuple[str, int]:
    """The widest vector register this CPU's numba target uses: ("zmm", 8), ("ymm", 4) or
    ("xmm", 2) doubles."""
    features = _host_features()
    if "+avx512f" in features:
        return "zmm", 8
    if "+avx" in features:
        return "ymm", 4
    return "xmm", 2


MIN_VEHICLES_BY_WIDTH = {"zmm": 3, "ymm": 10, "xmm": 20}
"""Fewest vehicles a call must fly for the vector kernel to take it, by the CPU's vector width.
A block costs what its 16 lanes cost, whatever they fly: with 512-bit registers (two a field)
the vector kernel is about as fast as the scalar one from 3 vehicles on, with 256-bit ones
(four a field; measured on a Zen 3 CPU) from about 10 for fl-pd and 6-8 for se3
(``benchmarks/vector_crossover.py``, docs/simulator.md). The 128-bit value is not measured:
twice the 256-bit one, for a block that takes twice the instructions."""

MIN_VEHICLES = MIN_VEHICLES_BY_WIDTH[vector_width()[0]]
"""This CPU's entry of :data:`MIN_VEHICLES_BY_WIDTH` (fewer vehicles: the scalar kernel)."""


def may_fly(n_vehicles: int) -> bool:
    """Whether a call of ``n_vehicles`` may go to the vector kernel (then :func:`.kernel.covers`
    decides); False without importing it."""
    return ENABLED and n_vehicles >= MIN_VEHICLES
