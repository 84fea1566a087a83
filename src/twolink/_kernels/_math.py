"""Scalar helpers inlined into the kernels.

``sincos`` is a branch-free sine/cosine that LLVM can vectorise: numba
has no SIMD ``sin``/``cos`` without Intel's SVML, and the llvmlite wheels on
PyPI are built without SVML support, so ``math.sin`` in a loop is a scalar
libm call (~20 ns here). The reduction is Cody-Waite with pi/2 split in three
parts (the products ``n * P1`` and ``n * P2`` are exact for ``|n| < 2**29``),
and the polynomials are the Cephes minimax ones on [-pi/4, pi/4]; the error is
within a couple of ulp of libm for ``|x| <= SINCOS_MAX``. Callers send larger
or non-finite arguments to ``math.sin``/``math.cos`` instead;
:func:`sincos2` does that choice for the two joint angles of one state.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba.core import types
from numba.extending import intrinsic

from . import JIT_OPTIONS

SINCOS_MAX = 1.0e5  # rad; beyond this (or for inf/nan) use libm

_TWO_OVER_PI = 0.63661977236758134308
_P1 = 1.57079625129699707031          # pi/2 = _P1 + _P2 + _P3 (Cephes DP1..DP3, doubled)
_P2 = 7.54978941586159635335e-08
_P3 = 5.39030285815811905290e-15
_S0, _S1, _S2 = 1.58962301576546568060e-10, -2.50507477628578072866e-08, 2.75573136213857245213e-06
_S3, _S4, _S5 = -1.98412698295895385996e-04, 8.33333333332211858878e-03, -1.66666666666666307295e-01
_C0, _C1, _C2 = -1.13585365213876817300e-11, 2.08757008419747316778e-09, -2.75573141792967388112e-07
_C3, _C4, _C5 = 2.48015872888517045348e-05, -1.38888888888730564116e-03, 4.16666666666665929218e-02


@nb.njit(inline="always", **JIT_OPTIONS)
def sincos(x):
    """``(sin x, cos x)`` for ``|x| <= SINCOS_MAX``; vectorisable."""
    n = math.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - n * _P1) - n * _P2) - n * _P3
    z = r * r
    s = r + r * z * (((((_S0 * z + _S1) * z + _S2) * z + _S3) * z + _S4) * z + _S5)
    c = 1.0 - 0.5 * z + z * z * (((((_C0 * z + _C1) * z + _C2) * z + _C3) * z + _C4) * z + _C5)
    k = np.int64(n)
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
