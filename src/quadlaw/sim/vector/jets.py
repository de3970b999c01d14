"""Second-order jets (value, first and second time derivative) for the vector stages: the
arithmetic of :mod:`quadlaw.control._jets` itself (the scalar controller's compiled functions:
the same operations; LLVM inlines these small leaves into the lane loops and vectorizes them,
``benchmarks/vector_asm.py``, and numba types each once instead of copying its IR into every
call site, about an eighth less compile of the fl stages), and its two piecewise functions,
``jsat`` and ``jabs``, as blends instead of branches."""

from __future__ import annotations

from ..._blend import blend
from ..._jit import njit_inline
from ...control._jets import jadd, jatan2_rates, jcos_sin, jdiv, jmul, jscale, jsqrt, jsub

__all__ = ["jabs", "jadd", "jatan2_rates", "jblend", "jcos_sin", "jdiv", "jmul", "jsat", "jscale", "jsqrt", "jsub"]


@njit_inline
def jblend(cond: bool, a, b):
    """The jet a where cond, else b (component by component, one select each)."""
    return blend(cond, a[0], b[0]), blend(cond, a[1], b[1]), blend(cond, a[2], b[2])


@njit_inline
def jsat(a):
    """``_jets.jsat``: clip(a, -1, 1), a inside the band, a constant outside."""
    hi, lo = a[0] > 1.0, a[0] < -1.0
    return (blend(hi, 1.0, blend(lo, -1.0, a[0])), blend(hi | lo, 0.0, a[1]), blend(hi | lo, 0.0, a[2]))


@njit_inline
def jabs(a):
    """``_jets.jabs``: |a|, the jet of +a or -a by the sign of the value."""
    neg = a[0] < 0.0
    return blend(neg, -a[0], a[0]), blend(neg, -a[1], a[1]), blend(neg, -a[2], a[2])
