"""Compiled arm dynamics: forward and inverse dynamics on flat batches.

Layout: a batch of ``n`` states arrives as C-contiguous ``(n, 2)`` arrays
viewed flat, ``x[2 i]`` and ``x[2 i + 1]``; LLVM turns those stride-2 loads
and stores into shuffles, and the loop body runs structure-of-arrays in SIMD
registers. The parameters come as one float64 array ``P`` laid out like
:class:`twolink.arm.Params`::

    P = [l1, l2, a, b, d, g1, g2, bx, by]

``cos(q1 + q2)`` and ``sin(q1 + q2)`` are formed from the two ``sincos`` pairs
by the angle-sum identities, so each state costs two sincos evaluations and
about thirty flops. States with an angle beyond ``SINCOS_MAX`` (or inf/nan)
are recomputed by a scalar pass that calls libm.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import in_range, sincos

__all__ = ["forward_dynamics", "fd_flat", "fd_fext_flat", "fd_one"]

_OPT = JIT_OPTIONS


@nb.njit(inline="always", **_OPT)
def _rhs(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """Mass-matrix entries and ``tau - C qd - G`` for one state."""
    a, b, d, g1, g2 = P[2], P[3], P[4], P[5], P[6]
    c12 = c1 * c2 - s1 * s2
    bc = b * c2
    h = b * s2
    gg2 = g2 * c12
    r1 = t1 + h * (2.0 * w1 * w2 + w2 * w2) - (g1 * c1 + gg2)
    r2 = t2 - h * w1 * w1 - gg2
    return a + 2.0 * bc, d + bc, r1, r2


@nb.njit(inline="always", **_OPT)
def _jt_f(P, s1, c1, s2, c2, fx, fy):
    """``J(q)^T f`` for one state."""
    l1, l2 = P[0], P[1]
    jx2 = -l2 * (s1 * c2 + c1 * s2)
    jy2 = l2 * (c1 * c2 - s1 * s2)
    return (jx2 - l1 * s1) * fx + (jy2 + l1 * c1) * fy, jx2 * fx + jy2 * fy


@nb.njit(inline="always", **_OPT)
def _solve(m11, m12, m22, r1, r2):
    """``M^{-1} r`` for symmetric 2x2 ``M`` by Cramer's rule."""
    inv = 1.0 / (m11 * m22 - m12 * m12)  # one division instead of two
    return (m22 * r1 - m12 * r2) * inv, (m11 * r2 - m12 * r1) * inv


@nb.njit(inline="always", **_OPT)
def _fd_core(P, s1, c1, s2, c2, w1, w2, t1, t2):
    m11, m12, r1, r2 = _rhs(P, s1, c1, s2, c2, w1, w2, t1, t2)
    return _solve(m11, m12, P[4], r1, r2)


@nb.njit(inline="always", **_OPT)
def _fd_fext_core(P, s1, c1, s2, c2, w1, w2, t1, t2, fx, fy):
    m11, m12, r1, r2 = _rhs(P, s1, c1, s2, c2, w1, w2, t1, t2)
    j1, j2 = _jt_f(P, s1, c1, s2, c2, fx, fy)
    return _solve(m11, m12, P[4], r1 + j1, r2 + j2)


@nb.njit(inline="always", **_OPT)
def _sincos2_libm(q1, q2):
    return math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)


@nb.njit(**_OPT)
def fd_flat(P, q, qd, tau, out):
    """Forward dynamics without external force on flat ``(2 n,)`` arrays."""
    n = q.shape[0] // 2
    ok = True
    for i in range(n):
        q1 = q[2 * i]
        q2 = q[2 * i + 1]
        ok &= in_range(q1) & in_range(q2)
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
        a1, a2 = _fd_core(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1])
        out[2 * i] = a1
        out[2 * i + 1] = a2
    if not ok:
        for i in range(n):
            if not (in_range(q[2 * i]) and in_range(q[2 * i + 1])):
                s1, c1, s2, c2 = _sincos2_libm(q[2 * i], q[2 * i + 1])
                a1, a2 = _fd_core(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1])
                out[2 * i] = a1
                out[2 * i + 1] = a2


@nb.njit(**_OPT)
def fd_fext_flat(P, q, qd, tau, f, out):
    """Forward dynamics with an end-effector force on flat ``(2 n,)`` arrays."""
    n = q.shape[0] // 2
    ok = True
    for i in range(n):
        q1 = q[2 * i]
        q2 = q[2 * i + 1]
        ok &= in_range(q1) & in_range(q2)
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
        a1, a2 = _fd_fext_core(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1],
                               f[2 * i], f[2 * i + 1])
        out[2 * i] = a1
        out[2 * i + 1] = a2
    if not ok:
        for i in range(n):
            if not (in_range(q[2 * i]) and in_range(q[2 * i + 1])):
                s1, c1, s2, c2 = _sincos2_libm(q[2 * i], q[2 * i + 1])
                a1, a2 = _fd_fext_core(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1],
                                       f[2 * i], f[2 * i + 1])
                out[2 * i] = a1
                out[2 * i + 1] = a2


# One state on 1-D arrays. The explicit signature means the dispatcher never
# compiles anything else: a list, an int array or a 2-D array raises
# TypeError, and the caller falls back to the general path.
@nb.njit("boolean(float64[::1], float64[:], float64[:], float64[:], float64[::1])", **_OPT)
def fd_one(P, q, qd, tau, out):
    """qdd of one state into ``out``; False (nothing written) unless all are shape (2,)."""
    if q.shape[0] != 2 or qd.shape[0] != 2 or tau.shape[0] != 2:
        return False
    q1 = q[0]
    q2 = q[1]
    if in_range(q1) and in_range(q2):
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
    else:
        s1, c1, s2, c2 = _sincos2_libm(q1, q2)
    out[0], out[1] = _fd_core(P, s1, c1, s2, c2, qd[0], qd[1], tau[0], tau[1])
    return True


def _flat(a, shape):
    """``a`` broadcast to ``shape`` as a flat C-contiguous float64 array."""
    if a.shape != shape or not a.flags.c_contiguous:
        a = np.ascontiguousarray(np.broadcast_to(a, shape))
    return a.reshape(-1)


def forward_dynamics(P, q, qd, tau, f_ext=None):
    """Batched forward dynamics on arrays already checked and broadcast.

    Parameters
    ----------
    P : ndarray, shape (9,)
        Packed parameters (see the module docstring).
    q, qd, tau, f_ext : ndarray, shape (..., 2)
        Float64 arrays of one common shape (``f_ext`` may be None).

    Returns
    -------
    qdd : ndarray, shape (..., 2)
    """
    shape = q.shape
    out = np.empty(shape)
    if f_ext is None:
        fd_flat(P, _flat(q, shape), _flat(qd, shape), _flat(tau, shape), out.reshape(-1))
    else:
        fd_fext_flat(P, _flat(q, shape), _flat(qd, shape), _flat(tau, shape), _flat(f_ext, shape),
                     out.reshape(-1))
    return out

