"""Scalar helpers inlined into the kernels.

``sincos`` is a branch-free sine/cosine that LLVM can vectorise: numba
has no SIMD ``sin``/``cos`` without Intel's SVML, and the llvmlite wheels on
PyPI are built without SVML support, so ``math.sin`` in a loop is a scalar
libm call (~20 ns here). The reduction is Cody-Waite with pi/2 split in three
parts (each ``x - n * P`` one fused multiply-add), and the polynomials are the
Cephes minimax ones on [-pi/4, pi/4]; the error is within a couple of ulp of
libm (2.2e-16 absolute) for ``|x| <= SINCOS_MAX``. Callers send larger
or non-finite arguments to ``math.sin``/``math.cos`` instead;
:func:`sincos2` does that choice for the two joint angles of one state.
"""

from __future__ import annotations

import math

import numba as nb
from llvmlite import ir
from numba.core import types
from numba.extending import intrinsic

from . import JIT_OPTIONS

SINCOS_MAX = 1.0e5  # rad; beyond this (or for inf/nan) use libm

_TWO_OVER_PI = 0.63661977236758134308
_SHIFTER = 6755399441055744.0          # 1.5 * 2**52
_P1 = 1.57079625129699707031          # pi/2 = _P1 + _P2 + _P3 (Cephes DP1..DP3, doubled)
_P2 = 7.54978941586159635335e-08
_P3 = 5.39030285815811905290e-15
_S0, _S1, _S2 = 1.58962301576546568060e-10, -2.50507477628578072866e-08, 2.75573136213857245213e-06
_S3, _S4, _S5 = -1.98412698295895385996e-04, 8.33333333332211858878e-03, -1.66666666666666307295e-01
_C0, _C1, _C2 = -1.13585365213876817300e-11, 2.08757008419747316778e-09, -2.75573141792967388112e-07
_C3, _C4, _C5 = 2.48015872888517045348e-05, -1.38888888888730564116e-03, 4.16666666666665929218e-02


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (IEEE fused multiply-add, ``llvm.fma.f64``).

    The kernels are compiled without FMA contraction, so that LLVM cannot fuse
    a multiply-add in one loop and not in another (the single-arm loop, the
    SIMD batch loop and the lab's stepper would then differ by an ulp). The
    multiply-adds that matter for speed are written with this instead: they
    round the same in every loop and at every vector width. Every x86-64 CPU
    since 2013 and every 64-bit ARM has the instruction; elsewhere LLVM calls
    libm's ``fma`` (slower, same bits).
    """
    if not all(isinstance(t, (types.Float, types.Integer)) for t in (a, b, c)):
        return None

    def codegen(context, builder, signature, args):
        vals = [context.cast(builder, v, t, types.float64) for v, t in zip(args, signature.args)]
        d = ir.DoubleType()
        fn = builder.module.declare_intrinsic("llvm.fma", [d], ir.FunctionType(d, [d, d, d]))
        return builder.call(fn, vals)

    return types.float64(a, b, c), codegen


@intrinsic
def float_bits(typingctx, x):
    """The bits of the float64 ``x`` as an int64 (a bit cast, no conversion)."""
    if x != types.float64:
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def prefer_wide_vectors(typingctx):
    """Let LLVM vectorise the calling kernel's loops at the CPU's full width (512 bits with AVX-512).

    LLVM's default for AVX-512 CPUs is to vectorise at 256 bits (``prefer-vector-width=256``) because
    wide instructions can lower the clock for the rest of the program; for the batch loops, hundreds
    of floating-point operations per arm over thousands of arms, 512 bits run ~1.8x faster here. The
    hint is a function attribute of the kernel that calls this (all of whose callees are inlined), so
    nothing else in the process is affected; on a CPU without AVX-512 it changes nothing. The value
    returned is nothing; call it as a statement.
    """
    def codegen(context, builder, signature, args):
        # llvmlite's FunctionAttributes takes only the LLVM enum attributes it knows; this is a
        # string attribute, which LLVM's IR parser reads in the same list, quoted.
        set.add(builder.function.attributes, '"prefer-vector-width"="512"')
        return context.get_dummy_value()

    return types.none(), codegen


@nb.njit(inline="always", **JIT_OPTIONS)
def sincos(x):
    """``(sin x, cos x)`` for ``|x| <= SINCOS_MAX``; vectorisable."""
    # n = x * 2/pi rounded to the nearest integer, by the shifter trick: adding 1.5 * 2**52 leaves no
    # fraction bits, so the sum's low mantissa bits hold n mod 4 (also for negative n). Faster than a
    # floor and an int conversion, which sit on the critical path of every RK4 stage.
    t = fma(x, _TWO_OVER_PI, _SHIFTER)
    n = t - _SHIFTER
    k = float_bits(t)
    r = fma(-n, _P3, fma(-n, _P2, fma(-n, _P1, x)))
    z = r * r
    # The polynomials in Estrin's form (three levels of FMAs instead of Horner's five), for latency.
    z2 = z * z
    ps = fma(fma(fma(_S0, z, _S1), z2, fma(_S2, z, _S3)), z2, fma(_S4, z, _S5))
    pc = fma(fma(fma(_C0, z, _C1), z2, fma(_C2, z, _C3)), z2, fma(_C4, z, _C5))
    s = fma(r * z, ps, r)
    c = fma(z2, pc, fma(-0.5, z, 1.0))
    if k & 1:
        s, c = c, -s
    if k & 2:
        s, c = -s, -c
    return s, c


@nb.njit(inline="always", **JIT_OPTIONS)
def in_range(x):
    """True where :func:`sincos` is accurate (False for inf and nan too)."""
    return abs(x) <= SINCOS_MAX


@nb.njit(inline="always", **JIT_OPTIONS)
def sincos2_libm(q1, q2):
    """``(sin q1, cos q1, sin q2, cos q2)`` from libm (any argument; scalar)."""
    return math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)


@nb.njit(inline="always", **JIT_OPTIONS)
def sincos2(q1, q2):
    """``(sin q1, cos q1, sin q2, cos q2)``: :func:`sincos` where both are in range, else libm."""
    if in_range(q1) and in_range(q2):
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
        return s1, c1, s2, c2
    return sincos2_libm(q1, q2)


@intrinsic
def select(typingctx, cond, a, b):
    """``a if cond else b`` as one LLVM ``select``, without the branch a conditional expression makes.

    For the batch loop's passes over arms: a branch inside a law splits it into blocks, numba then
    keeps reference counts on the arrays the law reads in the loop, and LLVM cannot vectorise it.
    ``a`` and ``b`` must have the same numba type.
    """
    if not isinstance(cond, types.Boolean) or a != b:
        return None

    def codegen(context, builder, signature, args):
        return builder.select(args[0], args[1], args[2])

    return a(cond, a, b), codegen
