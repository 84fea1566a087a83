"""Compiled spring-sweep kernel: many impedance runs, summary metrics only.

:func:`spring_metrics` is the compiled twin of :class:`twolink.sweep.SpringMeter`
fed by a lockstep :class:`twolink.sim.Simulator` batch (the numpy reference in
:func:`twolink.sweep.spring_sweep`): the same controller law
(:func:`twolink._kernels.laws.spring`, as in the whole-run loops), zero-order hold,
controller period, substeps, torque limits and row-by-row metric updates, to
rounding error (tests/test_sweep.py checks 1e-12).

Layout: time in the outer loop, arms in the inner loops, states in
structure-of-arrays buffers. Every inner loop is straight-line code (the
branches on the controller tick and the integrator sit outside it), so LLVM
runs several arms per SIMD instruction. The caller hands over cache-sized
blocks of arms.

Only the polynomial ``sincos`` is used, so an angle beyond its range makes
the kernel stop with status 2 (the caller reruns that block in numpy).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import with_fma
from ._math import in_range, prefer_wide_vectors, sincos
from .laws import clip, spring
from .layout import (
    FINAL_ERROR,
    IMP_GC,
    IMP_K,
    MAX_ERROR,
    OVERSHOOT,
    PEAK_TORQUE,
    R_DT,
    R_LIM1,
    R_LIM2,
    R_M,
    R_METHOD,
    R_N,
    R_QD_LIMIT,
    R_SUBSTEPS,
    SETTLE,
    SG_BAND,
    SG_RX,
    SG_RY,
    SG_UX,
    SG_UY,
    W_SIZE,
    X_Q1,
    X_Q2,
    X_QD1,
    X_QD2,
)
from .loop import is_tick
from .physics import diverged, ee, free_lanes

_OPT = with_fma()   # the only loop of its kind: FMAs allowed (see with_fma)
__all__ = ["spring_metrics"]


@nb.njit(**_OPT)
def spring_metrics(P, PM, C, R, G, X, out):
    """Impedance spring runs of a block of arms, metrics accumulated row by row.

    Parameters (trusted, validated by :func:`twolink.sweep.spring_sweep`; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    C : (B, IMP_SWEEP_SIZE) per arm: the first columns of the impedance row (K, B, gravity flag).
    R : (R_SIZE,) the settings: integrator (RK4 or SEMI_IMPLICIT_EULER), steps ``n``, controller period
        in steps, physics substeps per step, step (s), divergence limit (rad/s), torque limits (inf for none).
    G : (SG_SIZE,) the spring's goal: rest point (m), unit release direction, settling band radius (m).
    X : (X_SIZE, B) the start state (the q, qd rows), in; the final q, qd, out.
    out : (B, N_METRICS) out (columns SETTLE ... MAX_ERROR): settle time (s, nan if not settled),
        overshoot (m), peak |tau| (N m), final and largest (after the start) distance to the rest point (m).

    Returns
    -------
    (status, arm, step) : status 0 done, 1 ``arm`` diverged before row ``step``, 2 an angle left
        the polynomial sincos' range at row ``step`` (``out`` and ``X`` are then not filled).
    """
    method, n, m, substeps = np.int64(R[R_METHOD]), np.int64(R[R_N]), np.int64(R[R_M]), np.int64(R[R_SUBSTEPS])
    dt, qd_limit = R[R_DT], R[R_QD_LIMIT]
    lim = R[R_LIM1:R_LIM2 + 1]   # (read as an array in the tick's loop: as two scalars it ran 7% slower)
    band = G[SG_BAND]
    prefer_wide_vectors()
    B = X.shape[1]
    h = dt / substeps
    no_walls = np.empty((0, W_SIZE))
    q1 = X[X_Q1].copy()
    q2 = X[X_Q2].copy()
    w1 = X[X_QD1].copy()
    w2 = X[X_QD2].copy()
    t1 = np.zeros(B)
    t2 = np.zeros(B)
    err = np.zeros(B)
    over = np.zeros(B)
    peak = np.zeros(B)
    max_err = np.zeros(B)
    last_out = np.full(B, -1, dtype=np.int64)
    rx, ry, ux, uy = G[SG_RX], G[SG_RY], G[SG_UX], G[SG_UY]
    for k in range(n + 1):
        bad = False
        for i in range(B):
            bad |= not (in_range(q1[i]) & in_range(q2[i]) & (abs(w1[i]) <= qd_limit) & (abs(w2[i]) <= qd_limit))
        if bad:
            for i in range(B):
                if diverged(q1[i], q2[i], w1[i], w2[i], qd_limit):
                    return 1, i, k
            return 2, -1, k
        # Row k: the state at t_k is observed, then (at a controller tick) the torque applied from t_k on.
        for i in range(B):
            s1, c1 = sincos(q1[i])
            s2, c2 = sincos(q2[i])
            # Metrics see the simulated arm's end effector (Result.ee), not the model's.
            x, y, _vx, _vy = ee(P, s1, c1, s2, c2, 0.0, 0.0)
            ex = x - rx
            ey = y - ry
            e = math.sqrt(ex * ex + ey * ey)
            err[i] = e
            last_out[i] = k if e > band else last_out[i]
            over[i] = max(over[i], -(ex * ux + ey * uy))
            max_err[i] = max(max_err[i], e) if k > 0 else max_err[i]
        if is_tick(k, m):
            for i in range(B):
                s1, c1 = sincos(q1[i])
                s2, c2 = sincos(q2[i])
                # The controller sees the model's kinematics and gravity.
                a1, a2 = spring(PM, (q1[i], q2[i], w1[i], w2[i], s1, c1, s2, c2), C, i, IMP_K, (rx, ry),
                                C[i, IMP_GC] != 0.0)
                t1[i] = clip(a1, lim[0])
                t2[i] = clip(a2, lim[1])
        for i in range(B):
            peak[i] = max(peak[i], abs(t1[i]), abs(t2[i]))
        if k == n:
            break
        free_lanes(P, no_walls, method, substeps, h, q1, q2, w1, w2, t1, t2)
    for i in range(B):
        out[i, SETTLE] = (last_out[i] + 1) * dt if last_out[i] + 1 <= n else math.nan
        out[i, OVERSHOOT] = over[i]
        out[i, PEAK_TORQUE] = peak[i]
        out[i, FINAL_ERROR] = err[i]
        out[i, MAX_ERROR] = max_err[i]
        X[X_Q1, i] = q1[i]
        X[X_Q2, i] = q2[i]
        X[X_QD1, i] = w1[i]
        X[X_QD2, i] = w2[i]
    return 0, -1, n
