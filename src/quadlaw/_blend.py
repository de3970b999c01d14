"""``blend(cond, a, b)``: a where cond, else b, as one LLVM ``select``.

A Python conditional expression becomes basic blocks in numba's IR, and numba copies the
IR of an inlined function block by block (``inline="always"``), so that a stage full of
conditional expressions costs seconds of compile; LLVM turns the blocks back into selects
anyway. ``blend`` is one expression: no blocks, and a vector ``select`` (a masked blend on
AVX-512) in the vectorized lane loops. Under ``NUMBA_DISABLE_JIT`` it is the conditional
expression.
"""

from __future__ import annotations

import numba
from numba.core import types
from numba.extending import intrinsic


@intrinsic
def _blend(typingctx, cond, a, b):
    if not isinstance(cond, types.Boolean):
        return None
    ty = typingctx.unify_pairs(a, b)
    if ty is None or not isinstance(ty, (types.Float, types.Integer)):
        return None
    sig = ty(cond, a, b)

    def codegen(context, builder, signature, args):
        c, x, y = args
        x = context.cast(builder, x, signature.args[1], ty)
        y = context.cast(builder, y, signature.args[2], ty)
        return builder.select(c, x, y)

    return sig, codegen


def _blend_python(cond: bool, a, b):
    """a where cond, else b."""
    return a if cond else b


blend = _blend_python if numba.config.DISABLE_JIT else _blend
