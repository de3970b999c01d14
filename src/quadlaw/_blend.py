"""``blend(cond, a, b)``: a where cond, else b, as one LLVM ``select``.

A Python conditional expression becomes basic blocks in numba's IR, and numba copies the
IR of an inlined function block by block (``inline="always"``), so that a stage full of
conditional expressions costs seconds of compile; LLVM turns the blocks back into selects
anyway. ``blend`` is one expression: no blocks, and a vector ``select`` (a masked blend on
AVX-512) in the vectorized lane loops. Under ``NUMBA_DISABLE_JIT`` it is the conditional
expression.

``keep(cond, new, old)`` is ``blend`` for a store that keeps a field's old value where cond is
false (``w[q] = keep(on, v, w[q])``): the old value passes through LLVM's ``freeze`` (a no-op
on a loaded value: the same bits) before the select. Without it, LLVM's instruction selection
folds ``store(select(m, x, load p), p)`` into a masked store, which on AVX2 is ``vmaskmovpd``:
on AMD's Zen 1-3 many times the cost of a blend and a plain store (the SO(3) plant's block
step, 60 masked stores a step, measured 50 against 41 ns a vehicle-step on Zen 3;
docs/simulator.md, "Masked stores on AVX2"). The frozen operand is not the load node, so the
fold does not apply.
"""

from __future__ import annotations

import numba
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic


def _select_type(typingctx, cond, a, b):
    """(signature, the common type) of a select of the numbers a and b under the bool cond, or
    None (numba then tries another overload and reports the types)."""
    if not isinstance(cond, types.Boolean):
        return None
    ty = typingctx.unify_pairs(a, b)
    if ty is None or not isinstance(ty, (types.Float, types.Integer)):
        return None
    return ty(cond, a, b), ty


def _select_codegen(ty, freeze_old: bool):
    """The select's code: both operands cast to ty; with freeze_old the false operand through
    ``freeze`` first (llvmlite's builder has no freeze: the instruction is inserted raw)."""

    def codegen(context, builder, signature, args):
        c, x, y = args
        x = context.cast(builder, x, signature.args[1], ty)
        y = context.cast(builder, y, signature.args[2], ty)
        if freeze_old:
            frozen = ir.instructions.Instruction(builder.block, y.type, "freeze", [y])
            builder._insert(frozen)
            y = frozen
        return builder.select(c, x, y)

    return codegen


@intrinsic
def _blend(typingctx, cond, a, b):
    typed = _select_type(typingctx, cond, a, b)
    return None if typed is None else (typed[0], _select_codegen(typed[1], freeze_old=False))


@intrinsic
def _keep(typingctx, cond, a, b):
    typed = _select_type(typingctx, cond, a, b)
    return None if typed is None else (typed[0], _select_codegen(typed[1], freeze_old=True))


def _blend_python(cond: bool, a, b):
    """a where cond, else b."""
    return a if cond else b


blend = _blend_python if numba.config.DISABLE_JIT else _blend
keep = _blend_python if numba.config.DISABLE_JIT else _keep
