"""The stand-ins quadlaw puts in numba's compiler to compile faster (``quadlaw._jit``): each
gives numba's own answer, and the compiled code computes what the source says.
``benchmarks/compiled_diff.py`` on two compile caches checks that the machine code of a
flight's functions is the same with and without them (docs/simulator.md)."""

from __future__ import annotations

import copy
import operator
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

from quadlaw import _jit

pytestmark = pytest.mark.skipif(numba.config.DISABLE_JIT, reason="numba's compiler is off")

COLOURED = hasattr(__import__("numba.core.errors", fromlist=["errors"]), "HighlightColorScheme")
"""Whether numba marks its messages up (it does with colorama installed; without, they are plain
and :func:`quadlaw._jit.plain_error_markup` has nothing to stand in for)."""

STAND_INS = (_jit.cached_inline_ir, _jit.plain_error_markup, _jit.shared_source_locations,
             _jit.scalar_operators_skip_ufuncs, _jit.memoized_call_types, _jit.collector_paused_while_compiling)


@pytest.mark.parametrize("install", STAND_INS, ids=lambda f: f.__name__)
def test_each_stand_in_is_installed_once(install):
    expected = COLOURED or install is not _jit.plain_error_markup
    assert install() is expected
    assert install() is expected  # idempotent: not wrapped twice
    _jit.load_registries()


def test_stand_ins_only_on_a_tested_numba_and_not_when_switched_off():
    major, minor = _jit.STAND_INS_TESTED[0]
    tested = f"{major}.{minor}.1"
    assert _jit.stand_ins_wanted(tested, {}) is True
    assert _jit.stand_ins_wanted(tested, {"QUADLAW_NUMBA_STAND_INS": "0"}) is False
    assert _jit.stand_ins_wanted(tested, {"QUADLAW_NUMBA_STAND_INS": "1"}) is True
    assert _jit.stand_ins_wanted("0.99.0", {}) is False  # an untested compiler is left as shipped
    assert _jit.stand_ins_wanted("1.0.0rc1", {}) is False
    assert _jit.stand_ins_wanted("dev", {}) is False


def test_switched_off_numba_compiles_as_shipped():
    code = ("import quadlaw, quadlaw._jit as j; j.load_registries();"
            "from numba.core import inline_closurecall as ic, ir;"
            "print(getattr(ic.InlineWorker.run_untyped_passes, '_quadlaw_cached', False),"
            " getattr(ir.Loc.__dict__.get('__deepcopy__'), '_quadlaw_shared', False))")
    env = dict(os.environ, QUADLAW_NUMBA_STAND_INS="0")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    env["QUADLAW_NUMBA_STAND_INS"] = "1"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.split() == [str(_jit.stand_ins_wanted(environ={}))] * 2  # on where tested


@pytest.mark.skipif(not _jit.stand_ins_wanted(), reason="numba release untested or stand-ins switched off")
def test_load_registries_installs_them():
    _jit.load_registries()
    from numba.core import errors, inline_closurecall, ir
    from numba.core.typing import npydecl

    assert getattr(inline_closurecall.InlineWorker.run_untyped_passes, "_quadlaw_cached", False)
    assert not COLOURED or getattr(errors.HighlightColorScheme._markup, "_quadlaw_plain", False)
    assert getattr(ir.Loc.__deepcopy__, "_quadlaw_shared", False)
    assert getattr(npydecl.NumpyRulesArrayOperator.generic, "_quadlaw_scalars", False)
    from numba.core.types import functions

    assert getattr(functions.BaseFunction.get_call_type, "_quadlaw_memo", False)


@numba.njit(inline="always")
def _scaled(x, k):
    y = x * k
    if y > 1.0:
        y = y - 1.0
    return y


@numba.njit
def _three_sites(a, b):
    return _scaled(a, 2.0) + 10.0 * _scaled(b, 3.0) + 100.0 * _scaled(a + b, 0.5)


@numba.njit
def _one_site(a):
    return _scaled(a, 4.0)


def test_an_inlined_function_is_prepared_once_and_each_site_keeps_its_own_variables():
    assert _jit.cached_inline_ir()
    for a, b in ((0.1, 0.2), (0.7, 0.05), (2.0, -1.0)):
        assert _three_sites(a, b) == _three_sites.py_func(a, b)
        assert _one_site(a) == _one_site.py_func(a)
    prepared = [k for k in _jit._UNTYPED_IR if k[0] is _scaled.py_func]
    assert len(prepared) == 1  # four sites in two callers, one untyped pipeline


@pytest.mark.skipif(not COLOURED, reason="numba's messages are plain without colorama")
def test_the_markup_is_numbas_text():
    assert _jit.plain_error_markup()
    from numba.core import errors

    plain = errors.HighlightColorScheme._markup
    original = plain.__wrapped__
    for theme in errors.themes.values():
        scheme = errors.HighlightColorScheme(theme)
        for msg in ("", "No implementation of function", "a\nb \u00e9"):
            for args in ((), (theme["errmsg"],), (theme["code"], None), (None, "")):
                assert plain(scheme, msg, *args) == original(scheme, msg, *args)
        assert scheme.errmsg("x") == original(scheme, "x", theme["errmsg"])


def test_a_copied_ir_shares_its_locations_and_keeps_its_statements():
    assert _jit.shared_source_locations()
    from numba.core import ir
    from numba.core.compiler import run_frontend

    loc = ir.Loc("f.py", 3, 4)
    assert copy.deepcopy(loc) is loc
    fir = run_frontend(_scaled.py_func)
    for block in fir.blocks.values():
        twin = copy.deepcopy(block)
        assert twin is not block and twin.body is not block.body
        assert [str(s) for s in twin.body] == [str(s) for s in block.body]
        assert [s.loc for s in twin.body] == [s.loc for s in block.body]


@pytest.mark.parametrize("op", [operator.add, operator.mul, operator.lt, operator.truediv, operator.pow])
def test_the_binary_operator_template_types_as_numba_does(op):
    assert _jit.scalar_operators_skip_ufuncs()
    from numba.core import types
    from numba.core.registry import cpu_target
    from numba.core.typing import npydecl

    ctx = cpu_target.typing_context
    ctx.refresh()
    template = type("Probe", (npydecl.NumpyRulesArrayOperator,), {"key": op})(ctx)
    generic = npydecl.NumpyRulesArrayOperator.generic
    arr = types.float64[::1]
    for args in ((types.float64, types.float64), (types.int64, types.float64), (types.boolean, types.int64),
                 (types.complex128, types.float64), (arr, types.float64), (types.float64, arr), (arr, arr),
                 (types.int32[:, :], types.int64)):
        assert generic(template, args, {}) == generic.__wrapped__(template, args, {}), args


def test_scalars_and_arrays_still_compute():
    @numba.njit
    def mixed(x, a):
        return x * 2.0 + 1, a * x + a, x < 2.0

    a = np.arange(3.0)
    s, arr, flag = mixed(1.5, a)
    assert s == 4.0 and flag and np.array_equal(arr, a * 1.5 + a)


def test_a_remembered_call_type_is_numbas_resolution_and_records_its_key():
    import math

    assert _jit.memoized_call_types()
    from numba.core import types
    from numba.core.registry import cpu_target
    from numba.core.types import functions

    ctx = cpu_target.typing_context
    ctx.refresh()
    resolve = functions.BaseFunction.get_call_type
    arr = types.float64[::1]
    calls = [(operator.add, (types.float64, types.float64)), (operator.add, (types.int64, types.float64)),
             (operator.mul, (types.IntegerLiteral(3), types.int64)), (operator.getitem, (arr, types.intp)),
             (operator.lt, (types.float64, types.float64)), (math.sqrt, (types.float64,)), (abs, (types.int32,)),
             (min, (types.float64, types.float64))]
    for fn, args in calls:
        fnty = ctx.resolve_value_type(fn)
        first = resolve(fnty, ctx, args, {})
        fnty._impl_keys.clear()
        again = resolve(fnty, ctx, args, {})  # from the memo: the key recorded again
        assert again == first and again.args in fnty._impl_keys
        assert again == resolve.__wrapped__(fnty, ctx, args, {}), (fn, args)
        assert any(k[0] is fnty and k[3] == args for k in _jit._CALL_TYPES)
    with pytest.raises(numba.core.errors.TypingError):
        resolve(ctx.resolve_value_type(math.sqrt), ctx, (arr, arr), {})  # a failure is raised, not kept


def _collector_during_a_compile() -> list[bool]:
    """gc.isenabled() inside a fresh function's compile (seen by a listener registered after
    quadlaw's) and after it."""
    import gc

    from numba.core import event

    seen = []

    class Probe(event.Listener):
        def on_start(self, ev):
            seen.append(gc.isenabled())

        def on_end(self, ev):
            pass

    probe = Probe()
    event.register("numba:compile", probe)
    try:
        fn = numba.njit(lambda x: x + 1.0)
        assert fn(1.0) == 2.0
    finally:
        event.unregister("numba:compile", probe)
    return seen + [gc.isenabled()]


def test_the_collector_pauses_while_numba_compiles_and_resumes():
    import gc

    assert _jit.collector_paused_while_compiling()
    assert gc.isenabled()
    assert _collector_during_a_compile() == [False, True]
    gc.disable()  # the program's own choice stays
    try:
        assert _collector_during_a_compile() == [False, False]
    finally:
        gc.enable()
