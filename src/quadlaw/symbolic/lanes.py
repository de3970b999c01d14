"""A CasADi SX function's recursion run in C over 8 vehicles at once (the CPU's vector lanes).

:func:`lane_loop` takes a step function ``f(state, *inputs) -> (state after the step, outputs)``
and compiles, with the system's C compiler, a loop of ``S`` steps over 8 lanes side by side:
every work variable of ``f``'s algorithm is a vector of 8 doubles (GCC's vector extension),
so that each arithmetic instruction of ``f`` is one vector instruction for 8 vehicles. The
loop keeps, per lane, each output row's sum, first and last values and, for chosen rows, the
maximum together with other rows' values at the sample that attains it (a sum, a trapezoid,
a peak and its derivative, without storing the samples).

Arithmetic is the IEEE operation CasADi's own evaluation performs (no fused multiply-add, no
fast-math); sin, cos, atan2, ... are the C library's, called lane by lane, as the simulator's
compiled code calls them. The library is cached on disk by a hash of its source, the
compiler's flags and version and the CPU (``-march=native``), in the compile cache
(``$QUADLAW_CACHE_DIR``), in a directory private to the user (it is loaded as code).
"""

from __future__ import annotations

import ctypes
import dataclasses
import functools
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import time
from collections.abc import Sequence
from typing import Any

import casadi as ca
import numpy as np

from .. import _compile, _jit
from ..errors import ParameterError

LANES = 8
"""Vehicles per vector (8 doubles: one AVX-512 register, two AVX2 ones)."""

FLAGS = ("-O3", "-march=native", "-ffp-contract=off", "-fno-math-errno", "-fPIC", "-shared")
"""The C compiler's flags: compiled for the machine that runs it; no fused multiply-adds (the
arithmetic of CasADi's evaluation and of the simulator, to rounding); sqrt as an instruction
(correctly rounded, as the library's)."""

_BINARY = {ca.OP_ADD: "{0} + {1}", ca.OP_SUB: "{0} - {1}", ca.OP_MUL: "{0} * {1}", ca.OP_DIV: "{0} / {1}"}
_UNARY = {ca.OP_ASSIGN: "{0}", ca.OP_NEG: "-{0}", ca.OP_TWICE: "{0} + {0}", ca.OP_SQ: "{0} * {0}",
          ca.OP_INV: "ONE / {0}", ca.OP_FABS: "(v8d)((v8l){0} & ABSM)"}
_COMPARE = {ca.OP_LT: "{0} < {1}", ca.OP_LE: "{0} <= {1}", ca.OP_EQ: "{0} == {1}", ca.OP_NE: "{0} != {1}"}
_LANEWISE1 = {ca.OP_SQRT: "sqrt", ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_ASIN: "asin",
              ca.OP_ACOS: "acos", ca.OP_ATAN: "atan", ca.OP_EXP: "exp", ca.OP_LOG: "log", ca.OP_FLOOR: "floor",
              ca.OP_CEIL: "ceil", ca.OP_SINH: "sinh", ca.OP_COSH: "cosh", ca.OP_TANH: "tanh",
              ca.OP_LOG1P: "log1p", ca.OP_EXPM1: "expm1", ca.OP_SIGN: "qsign"}
_LANEWISE2 = {ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_ATAN2: "atan2", ca.OP_FMIN: "fmin",
              ca.OP_FMAX: "fmax", ca.OP_FMOD: "fmod", ca.OP_COPYSIGN: "copysign", ca.OP_HYPOT: "hypot"}

_PRELUDE = """\
#define _GNU_SOURCE
#include <math.h>
#include <string.h>
typedef double v8d __attribute__((vector_size(64)));
typedef long long v8l __attribute__((vector_size(64)));
typedef double v8du __attribute__((vector_size(64), aligned(8)));
#define LD(p) (*(const v8du *)(p))
#define ST(p, v) (*(v8du *)(p) = (v))
static const v8d ZERO = {0, 0, 0, 0, 0, 0, 0, 0};
static const v8d ONE = {1, 1, 1, 1, 1, 1, 1, 1};
static const v8l ONEB = {0x3FF0000000000000LL, 0x3FF0000000000000LL, 0x3FF0000000000000LL,
    0x3FF0000000000000LL, 0x3FF0000000000000LL, 0x3FF0000000000000LL, 0x3FF0000000000000LL,
    0x3FF0000000000000LL};
static const v8l ABSM = {0x7FFFFFFFFFFFFFFFLL, 0x7FFFFFFFFFFFFFFFLL, 0x7FFFFFFFFFFFFFFFLL,
    0x7FFFFFFFFFFFFFFFLL, 0x7FFFFFFFFFFFFFFFLL, 0x7FFFFFFFFFFFFFFFLL, 0x7FFFFFFFFFFFFFFFLL,
    0x7FFFFFFFFFFFFFFFLL};
/* CasADi's sign: -1, 1, or x itself (0, -0, NaN) */
static inline double qsign(double x) { return x < 0 ? -1.0 : (x > 0 ? 1.0 : x); }
#define LANE1(r, fn, a) do { v8d t_ = (a); for (int j_ = 0; j_ < 8; ++j_) t_[j_] = fn(t_[j_]); (r) = t_; } while (0)
/* sin and cos of one argument in one call (glibc's sincos: the same results as sin and cos) */
#define SINCOS(s, c, a) do { v8d t_ = (a); double s_[8], c_[8]; for (int j_ = 0; j_ < 8; ++j_) sincos(t_[j_], s_ + j_, c_ + j_); \\
  memcpy(&(s), s_, sizeof s_); memcpy(&(c), c_, sizeof c_); } while (0)
#define LANE2(r, fn, a, b) do { v8d t_ = (a), u_ = (b); for (int j_ = 0; j_ < 8; ++j_) t_[j_] = fn(t_[j_], u_[j_]); (r) = t_; } while (0)
"""


def _literal(c: float) -> str:
    if np.isnan(c):
        return "(ZERO + NAN)"
    if np.isinf(c):
        return "(ZERO + INFINITY)" if c > 0 else "(ZERO - INFINITY)"
    return f"(ZERO + {float(c).hex()})"


def step_source(f: ca.Function, name: str = "step") -> str:
    """C of ``f``'s algorithm over 8 lanes: ``static void name(const double *const *arg,
    double *const *res)``, input i's entry k for lane j at ``arg[i][8 k + j]`` (outputs alike).
    Raises ParameterError for an SX operation it does not write (the caller falls back)."""
    if not f.is_a("SXFunction"):
        raise ParameterError(f"f must be an SX function, got {f.class_name()}")
    lines = []
    top = -1
    partner = _sincos_pairs(f)
    for k in range(f.n_instructions()):
        op, i_in, i_out = f.instruction_id(k), f.instruction_input(k), f.instruction_output(k)
        w = [f"w{i}" for i in i_in]
        if k in partner:
            j = partner[k]
            if j > k:  # the first of the pair: both values now, the second's kept in p<k>
                s_, c_ = (f"w{i_out[0]}", f"p{k}") if op == ca.OP_SIN else (f"p{k}", f"w{i_out[0]}")
                lines.append(f"v8d p{k}; SINCOS({s_}, {c_}, {w[0]});")
            else:
                lines.append(f"w{i_out[0]} = p{j};")
            top = max(top, i_out[0])
            continue
        if op == ca.OP_INPUT:
            lines.append(f"w{i_out[0]} = LD(arg[{i_in[0]}] + {8 * i_in[1]});")
            top = max(top, i_out[0])
            continue
        if op == ca.OP_OUTPUT:
            lines.append(f"if (res[{i_out[0]}]) ST(res[{i_out[0]}] + {8 * i_out[1]}, w{i_in[0]});")
            continue
        r = f"w{i_out[0]}"
        top = max(top, i_out[0])
        if op == ca.OP_CONST:
            lines.append(f"{r} = {_literal(f.instruction_constant(k))};")
        elif op in _BINARY:
            lines.append(f"{r} = {_BINARY[op].format(*w)};")
        elif op in _UNARY:
            lines.append(f"{r} = {_UNARY[op].format(*w)};")
        elif op in _COMPARE:
            lines.append(f"{r} = (v8d)(({_COMPARE[op].format(*w)}) & ONEB);")
        elif op == ca.OP_NOT:
            lines.append(f"{r} = (v8d)(({w[0]} == ZERO) & ONEB);")
        elif op == ca.OP_AND:
            lines.append(f"{r} = (v8d)((({w[0]} != ZERO) & ({w[1]} != ZERO)) & ONEB);")
        elif op == ca.OP_OR:
            lines.append(f"{r} = (v8d)((({w[0]} != ZERO) | ({w[1]} != ZERO)) & ONEB);")
        elif op == ca.OP_IF_ELSE_ZERO:  # c ? x : 0, a NaN in the branch not taken stays out
            lines.append(f"{r} = (v8d)(({w[0]} != ZERO) & (v8l){w[1]});")
        elif op in _LANEWISE1:
            lines.append(f"LANE1({r}, {_LANEWISE1[op]}, {w[0]});")
        elif op in _LANEWISE2:
            lines.append(f"LANE2({r}, {_LANEWISE2[op]}, {w[0]}, {w[1]});")
        else:
            names = {getattr(ca, n): n for n in dir(ca) if n.startswith("OP_")}
            raise ParameterError(f"f: the SX operation {names.get(op, op)} has no vector form here")
    decl = f"v8d {', '.join(f'w{i}' for i in range(top + 1))};" if top >= 0 else ""
    body = "\n  ".join([decl, *lines])
    return f"static void {name}(const double *const *arg, double *const *res) {{\n  {body}\n}}\n"


def _sincos_pairs(f: ca.Function) -> dict[int, int]:
    """{k: j, j: k} for each sin at k and cos at j (or cos, then sin) of the same work variable,
    unchanged between them: computed together by one sincos."""
    pairs: dict[int, int] = {}
    n = f.n_instructions()
    other = {ca.OP_SIN: ca.OP_COS, ca.OP_COS: ca.OP_SIN}
    for k in range(n):
        op = f.instruction_id(k)
        if op not in other or k in pairs:
            continue
        a = f.instruction_input(k)[0]
        if f.instruction_output(k)[0] == a:
            continue
        for j in range(k + 1, n):
            op_j = f.instruction_id(j)
            if op_j == other[op] and f.instruction_input(j)[0] == a and j not in pairs:
                pairs[k], pairs[j] = j, k
                break
            if op_j != ca.OP_OUTPUT and f.instruction_output(j)[0] == a:
                break
    return pairs


@dataclasses.dataclass(frozen=True)
class Peak:
    """Track the maximum of output ``row`` over the samples and the values of ``with_rows`` at
    the first sample that attains it."""

    row: int
    with_rows: tuple[int, ...] = ()


@dataclasses.dataclass(frozen=True)
class LoopResult:
    """One lane loop's per-vehicle results, each with the vehicle first.

    state : (N, n_state) after the last step; total, first, last : (N, n_out) each output
    row's sum over the samples, its first and its last sample; peaks : one (N, 1 + len(with_rows))
    per :class:`Peak`: the maximum, then the other rows at the first sample that attains it.
    """

    state: np.ndarray
    total: np.ndarray
    first: np.ndarray
    last: np.ndarray
    peaks: tuple[np.ndarray, ...]


def _loop_source(f: ca.Function, sequence: Sequence[int], peaks: Sequence[Peak]) -> str:
    """The loop over samples around :func:`step_source` (see :func:`lane_loop`)."""
    n_in, n_out = f.n_in(), f.size1_out(1)
    nx = f.size1_in(0)
    seq = list(sequence)
    fixed = [i for i in range(1, n_in) if i not in seq]
    sizes = [f.size1_in(i) for i in range(n_in)]
    fixed_off, o = {}, 0
    for i in fixed:
        fixed_off[i] = o
        o += sizes[i]
    seq_buf, o = {}, 0
    for i in seq:
        seq_buf[i] = o
        o += sizes[i]
    n_seq = max(o, 1)
    peak_size = sum(1 + len(p.with_rows) for p in peaks)
    arg_lines = [f"arg[{i}] = fixed + {8 * fixed_off[i]};" for i in fixed]
    arg_lines += [f"arg[{i}] = sbuf + {8 * seq_buf[i]};" for i in seq]
    gather = []
    for q, i in enumerate(seq):
        gather.append(
            f"for (long e = 0; e < {sizes[i]}; ++e) for (int j = 0; j < 8; ++j) "
            f"sbuf[8 * ({seq_buf[i]} + e) + j] = seqp[{q} * 8 + j][k * {sizes[i]} + e];"
        )
    peak_lines = []
    base = 0
    for p in peaks:
        copies = " ".join(f"pk[8 * {base + 1 + c} + j] = o[8 * {r} + j];" for c, r in enumerate(p.with_rows))
        peak_lines.append(
            f"for (int j = 0; j < 8; ++j) if (k == 0 || o[8 * {p.row} + j] > pk[8 * {base} + j]) "
            f"{{ pk[8 * {base} + j] = o[8 * {p.row} + j]; {copies} }}"
        )
        base += 1 + len(p.with_rows)
    nl = "\n    "
    return f"""{_PRELUDE}
{step_source(f)}
/* S steps over 8 lanes: x0 (nx, 8) the start, fixed (the fixed inputs' entries, 8), seqp[q * 8 + j]
   lane j's row-major (S, size) array of sequence input q; out: xend (nx, 8), acc: the sums,
   first and last samples (3 n_out, 8), then the peaks (8 each). */
int lane_loop(long S, const double *x0, const double *fixed, const double *const *seqp,
              double *xend, double *acc) {{
  enum {{ NX = {nx}, NO = {n_out}, NSEQ = {n_seq}, NPK = {max(peak_size, 1)} }};
  static __thread double xa[2][8 * NX], o[8 * NO], sbuf[8 * NSEQ], pk[8 * NPK];
  const double *arg[{n_in}];
  double *res[2];
  memcpy(xa[0], x0, sizeof(xa[0]));
  double *sum = acc, *first = acc + 8 * NO, *last = acc + 16 * NO;
  memset(sum, 0, sizeof(double) * 8 * NO);
  {nl.join(arg_lines)}
  for (long k = 0; k < S; ++k) {{
    {nl.join(gather)}
    arg[0] = xa[k & 1];
    res[0] = xa[(k + 1) & 1];
    res[1] = o;
    step(arg, res);
    for (int e = 0; e < 8 * NO; ++e) sum[e] += o[e];
    if (k == 0) memcpy(first, o, sizeof(o));
    {nl.join(peak_lines)}
  }}
  memcpy(last, o, sizeof(o));
  memcpy(acc + 24 * NO, pk, sizeof(double) * 8 * {peak_size});
  memcpy(xend, xa[S & 1], sizeof(xa[0]));
  return 0;
}}
"""


def compiler() -> str | None:
    """The C compiler the lane loops use ($CC, gcc or cc on the PATH), None if there is none."""
    for name in (os.environ.get("CC"), "gcc", "cc"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


@functools.cache
def _compiler_id(cc: str) -> str:
    out = subprocess.run([cc, "--version"], capture_output=True, text=True, check=False)
    return out.stdout.splitlines()[0] if out.stdout else cc


@functools.lru_cache(maxsize=1)
def _cpu_id() -> str:
    """The CPU's model and feature flags (``-march=native`` compiles for them)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    except OSError:
        return platform.processor() or platform.machine()
    keep = [ln for ln in text.splitlines() if ln.startswith(("model name", "flags"))][:2]
    return "\n".join(keep) or platform.machine()


def _cache_root() -> str:
    path = os.path.join(os.path.dirname(_jit._cache_dir()), "lanes")
    try:
        found = _jit.checked_cache_dir(path)
    except OSError:
        found = _jit.fallback_cache_dir("lanes")
    return found if found is not None else tempfile.mkdtemp(prefix="quadlaw-lanes-")


_LOADED: dict[str, Any] = {}


def _load(source: str, what: str = "a lane loop") -> Any:
    """The compiled library of ``source`` (from the disk cache, or compiled now, with the
    compile notice naming ``what``)."""
    cc = compiler()
    if cc is None:
        raise ParameterError("a C compiler (gcc or cc on the PATH, or $CC) is needed for the lane loop")
    key = hashlib.sha256("\n".join([source, " ".join(FLAGS), _compiler_id(cc), _cpu_id()]).encode()).hexdigest()[:24]
    if key in _LOADED:
        return _LOADED[key]
    root = _cache_root()
    lib = os.path.join(root, f"lanes_{key}.so")
    if not os.path.exists(lib):
        _compile.say(f"compiling {what} in C (once per machine; cached in {_compile._home(root)})")
        start = time.perf_counter()
        with tempfile.TemporaryDirectory(dir=root) as tmp:
            src = os.path.join(tmp, "loop.c")
            with open(src, "w", encoding="utf-8") as fh:
                fh.write(source)
            built = os.path.join(tmp, "loop.so")
            run = subprocess.run([cc, *FLAGS, "-o", built, src, "-lm"], capture_output=True, text=True, check=False)
            if run.returncode != 0:
                raise RuntimeError(f"the C compiler failed on the lane loop: {run.stderr.strip()[:2000]}")
            os.replace(built, lib)
        _compile.say(f"compiled in {time.perf_counter() - start:.1f} s")
    handle = ctypes.CDLL(lib)
    fn = handle.lane_loop
    fn.restype = ctypes.c_int
    fn.argtypes = [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
    _LOADED[key] = fn
    return fn


@dataclasses.dataclass(frozen=True)
class LaneLoop:
    """A compiled loop of ``f`` (see :func:`lane_loop`); call :meth:`run`."""

    f: ca.Function
    sequence: tuple[int, ...]
    peaks: tuple[Peak, ...]
    fn: Any

    def run(self, x0: np.ndarray, fixed: Sequence[np.ndarray], sequences: Sequence[Sequence[np.ndarray]],
            threads: int = 1) -> LoopResult:
        """Fly N lanes: x0 (N, n_state); fixed: per fixed input (in input order), (N, size);
        sequences: per sequence input, N arrays (S, size) (each lane's own, C-contiguous, may
        be shared between lanes); ``threads`` groups of 8 at once."""
        x0 = np.atleast_2d(np.asarray(x0, dtype=float))
        n = x0.shape[0]
        f = self.f
        fixed_inputs = [i for i in range(1, f.n_in()) if i not in self.sequence]
        if x0.ndim != 2 or x0.shape[1] != f.size1_in(0) or n < 1:
            raise ParameterError(f"x0 must be (N >= 1, {f.size1_in(0)}), got {x0.shape}")
        if len(fixed) != len(fixed_inputs) or len(sequences) != len(self.sequence):
            raise ParameterError(f"fixed and sequences must hold {len(fixed_inputs)} and {len(self.sequence)} inputs, "
                                 f"got {len(fixed)} and {len(sequences)}")
        fixed = [np.asarray(a, dtype=float) for a in fixed]
        for a, i in zip(fixed, fixed_inputs):
            if a.shape != (n, f.size1_in(i)):
                raise ParameterError(f"fixed: input {i} must be ({n}, {f.size1_in(i)}), got {a.shape}")
        S = int(np.asarray(sequences[0][0]).shape[0]) if sequences else 1
        seqs = [[np.ascontiguousarray(a, dtype=float) for a in q] for q in sequences]
        for q, i in zip(seqs, self.sequence):
            if len(q) != n or any(a.shape != (S, f.size1_in(i)) for a in q):
                raise ParameterError(f"sequences: input {i} needs {n} arrays of ({S}, {f.size1_in(i)}), one per lane")
        if S < 1:
            raise ParameterError("sequences: at least one sample is needed")
        n_out = f.size1_out(1)
        peak_size = sum(1 + len(p.with_rows) for p in self.peaks)
        groups = [list(range(s, min(s + LANES, n))) for s in range(0, n, LANES)]
        state = np.empty((n, x0.shape[1]))
        acc = np.empty((n, 3 * n_out + peak_size))

        def lanes(idx: list[int]) -> np.ndarray:
            return np.array(idx + [idx[0]] * (LANES - len(idx)))  # pad with the group's first vehicle

        def one(idx: list[int]) -> None:
            sel = lanes(idx)
            xg = np.ascontiguousarray(x0[sel].T)
            fx = np.ascontiguousarray(np.vstack([a[sel].T for a in fixed])) if fixed else np.zeros((1, LANES))
            ptrs = (ctypes.c_void_p * max(LANES * len(seqs), 1))(*[seqs[q][i].ctypes.data for q in range(len(seqs)) for i in sel])
            xe = np.empty_like(xg)
            ac = np.empty((3 * n_out + peak_size, LANES))
            self.fn(S, xg.ctypes.data, fx.ctypes.data, ctypes.cast(ptrs, ctypes.c_void_p), xe.ctypes.data, ac.ctypes.data)
            state[idx] = xe.T[: len(idx)]
            acc[idx] = ac.T[: len(idx)]

        if threads > 1 and len(groups) > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(min(threads, len(groups))) as pool:
                list(pool.map(one, groups))  # ctypes releases the GIL during each call
        else:
            for g in groups:
                one(g)
        peaks, b = [], 3 * n_out
        for p in self.peaks:
            peaks.append(acc[:, b : b + 1 + len(p.with_rows)])
            b += 1 + len(p.with_rows)
        return LoopResult(state=state, total=acc[:, :n_out], first=acc[:, n_out : 2 * n_out],
                          last=acc[:, 2 * n_out : 3 * n_out], peaks=tuple(peaks))


def lane_loop(f: ca.Function, sequence: Sequence[int], peaks: Sequence[Peak] = ()) -> LaneLoop:
    """Compile the loop x_{k+1}, o_k = f(x_k, inputs_k) over 8 lanes (cached on disk).

    f : an SX function whose input 0 is the state and output 0 the next state (same size),
        output 1 the sample's outputs (column); sequence : the inputs read anew each step (one
        row per step, each lane its own array); the others are fixed per lane; peaks : the
        rows whose maximum is tracked (:class:`Peak`).
    Raises ParameterError when there is no C compiler or ``f`` holds an operation without a
    vector form, RuntimeError when the compiler fails.
    """
    if f.n_out() != 2 or f.size1_out(0) != f.size1_in(0):
        raise ParameterError("f must return (the next state, the sample's outputs) with the state's size first")
    for i in sequence:
        if not 1 <= i < f.n_in():
            raise ParameterError(f"sequence: input {i} is not an input of f after the state (1..{f.n_in() - 1})")
    for p in peaks:
        if not all(0 <= r < f.size1_out(1) for r in (p.row, *p.with_rows)):
            raise ParameterError(f"peaks: a row of {p} is not an output row (0..{f.size1_out(1) - 1})")
    source = _loop_source(f, sequence, peaks)
    what = f"the lane loop of {f.name()} ({f.n_instructions()} instructions a step)"
    return LaneLoop(f=f, sequence=tuple(sequence), peaks=tuple(peaks), fn=_load(source, what))


__all__ = ["FLAGS", "LANES", "LaneLoop", "LoopResult", "Peak", "compiler", "lane_loop", "step_source"]
