"""The vector instructions in the compiled stages of the struct-of-arrays kernel.

Each stage of ``quadlaw.sim.vector`` is compiled alone in a loop over one block's lanes
(``quadlaw.sim.vector.probes``) and its machine code (numba's ``inspect_asm``) is counted:
floating-point arithmetic on zmm (512-bit, 8 doubles), ymm (256-bit), packed xmm and scalar
(``...sd``) registers. A stage LLVM vectorized shows hundreds of zmm (or ymm) instructions and
next to no scalar ones; one that failed to vectorize shows the reverse (8x the scalar ones).
The last column counts masked stores (``probes.masked_stores``), which a stage that keeps a
field's old value by ``blend`` instead of ``quadlaw._blend.keep`` shows (slow on AVX2 on AMD).

    python benchmarks/vector_asm.py [--show STAGE]   (prints that stage's assembly)
"""

from __future__ import annotations

import argparse

import llvmlite
import numba

from quadlaw.sim.vector import probes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--show", help="print the assembly of the stage whose name starts with this")
    args = ap.parse_args()
    register, lanes = probes.vector_width()
    print(f"numba {numba.__version__}, llvmlite {llvmlite.__version__}, widest register {register} ({lanes} doubles)")
    print(f"{'stage':40} {'zmm':>6} {'ymm':>6} {'xmm':>6} {'scalar':>7} {'masked stores':>14}")
    for name in probes.PROBES:
        asm = probes.assembly(name)
        ops = probes.count_ops(asm)
        print(f"{name:40} {ops['zmm']:6d} {ops['ymm']:6d} {ops['xmm_packed']:6d} {ops['scalar']:7d} "
              f"{probes.masked_stores(asm):14d}")
        if args.show and name.startswith(args.show):
            print(asm)


if __name__ == "__main__":
    main()
