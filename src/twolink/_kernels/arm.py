"""Compiled forward dynamics: batches on flat arrays, and one state.

The one-state dynamics, and the packed parameters ``P``, are those of
:mod:`twolink._kernels.physics`. A batch of ``n`` states arrives as
C-contiguous ``(n, 2)`` arrays viewed flat, ``x[2 i]`` and ``x[2 i + 1]``;
LLVM turns those stride-2 loads and stores into shuffles, and the loop body
runs structure-of-arrays in SIMD registers. Each state costs two ``sincos``
evaluations and about thirty flops. States with an angle beyond
``SINCOS_MAX`` (or inf/nan) are recomputed by a scalar pass that calls libm.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import with_fma
from ._math import in_range, prefer_wide_vectors, sincos, sincos2, sincos2_libm
from .layout import P_FRICTION
from .physics import ee, fd_core, fd_fext_core, fd_rough, fd_smooth

__all__ = ["forward_dynamics", "fd_flat", "fd_fext_flat", "fd_one", "ee_state", "ee_flat"]

_OPT = with_fma()   # the only loop of its kind: FMAs allowed (see with_fma)


@nb.njit(inline="always", **_OPT)
def _each_state(at, P, q, args):
    """``at(P, s1, c1, s2, c2, args, i)`` for every state ``i`` of the flat angles ``q``.

    A vectorised pass with the polynomial sincos, then libm for the states it cannot take.
    """
    prefer_wide_vectors()
    n = q.shape[0] // 2
    ok = True
    for i in range(n):
        q1 = q[2 * i]
        q2 = q[2 * i + 1]
        ok &= in_range(q1) & in_range(q2)
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
        at(P, s1, c1, s2, c2, args, i)
    if not ok:
        for i in range(n):
            if not (in_range(q[2 * i]) and in_range(q[2 * i + 1])):
                s1, c1, s2, c2 = sincos2_libm(q[2 * i], q[2 * i + 1])
                at(P, s1, c1, s2, c2, args, i)


@nb.njit(inline="always", **_OPT)
def _fd_at(P, s1, c1, s2, c2, args, i):
    """Forward dynamics of state ``i`` of an arm without friction; ``args = (qd, tau, out)``."""
    qd, tau, out = args
    out[2 * i], out[2 * i + 1] = fd_smooth(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1])


@nb.njit(inline="always", **_OPT)
def _fd_rough_at(P, s1, c1, s2, c2, args, i):
    """:func:`_fd_at` of an arm with friction (the flag is tested once, outside the vectorised loop)."""
    qd, tau, out = args
    out[2 * i], out[2 * i + 1] = fd_rough(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1], tau[2 * i], tau[2 * i + 1])


@nb.njit(inline="always", **_OPT)
def _fd_fext_at(P, s1, c1, s2, c2, args, i):
    """Forward dynamics of state ``i`` with an end-effector force; ``args = (qd, tau, f, out)``."""
    qd, tau, f, out = args
    out[2 * i], out[2 * i + 1] = fd_fext_core(P, (s1, c1, s2, c2), (qd[2 * i], qd[2 * i + 1]),
                                              (tau[2 * i], tau[2 * i + 1]), (f[2 * i], f[2 * i + 1]))


@nb.njit(**_OPT)
def fd_flat(P, q, qd, tau, out):
    """Forward dynamics without external force on flat ``(2 n,)`` arrays."""
    if P[P_FRICTION] != 0.0:
        _each_state(_fd_rough_at, P, q, (qd, tau, out))
    else:
        _each_state(_fd_at, P, q, (qd, tau, out))


@nb.njit(**_OPT)
def fd_fext_flat(P, q, qd, tau, f, out):
    """Forward dynamics with an end-effector force on flat ``(2 n,)`` arrays."""
    _each_state(_fd_fext_at, P, q, (qd, tau, f, out))


# Kernels with one explicit signature: the loader compiles it once their cache is placed (a signature in the
# decorator would compile at import, before that) and then no other, so a list, an int array or a 2-D array
# raises TypeError, and the caller falls back to the general path.
SIGNATURES = {"fd_one": "boolean(float64[::1], float64[:], float64[:], float64[:], float64[::1])"}


# One state on 1-D arrays.
@nb.njit(**_OPT)
def fd_one(P, q, qd, tau, out):
    """qdd of one state into ``out``; False (nothing written) unless all are shape (2,)."""
    if q.shape[0] != 2 or qd.shape[0] != 2 or tau.shape[0] != 2:
        return False
    s1, c1, s2, c2 = sincos2(q[0], q[1])
    out[0], out[1] = fd_core(P, s1, c1, s2, c2, qd[0], qd[1], tau[0], tau[1])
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
    P : ndarray, shape (P_SIZE,)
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



@nb.njit(inline="always", **_OPT)
def _ee_at(P, s1, c1, s2, c2, args, i):
    """End-effector position and velocity of state ``i``; ``args = (qd, pos, vel)``."""
    qd, pos, vel = args
    pos[2 * i], pos[2 * i + 1], vel[2 * i], vel[2 * i + 1] = ee(P, s1, c1, s2, c2, qd[2 * i], qd[2 * i + 1])


@nb.njit(**_OPT)
def ee_flat(P, q, qd, pos, vel):
    """End-effector position and velocity of ``n`` states on flat ``(2 n,)`` arrays."""
    _each_state(_ee_at, P, q, (qd, pos, vel))


def ee_state(P, q, qd):
    """End-effector position and velocity, each ``(..., 2)``, of float64 arrays of one shape (m, m/s)."""
    shape = q.shape
    pos, vel = np.empty(shape), np.empty(shape)
    ee_flat(P, _flat(q, shape), _flat(qd, shape), pos.reshape(-1), vel.reshape(-1))
    return pos, vel
