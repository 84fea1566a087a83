"""Compiled spring-sweep kernel: many impedance runs, summary metrics only.

:func:`spring_metrics` is the batch loop of :func:`twolink.simulate`
(:func:`twolink._kernels.sim.batch_loop`, inlined from its one source) with
the impedance law's spring pass for its ticks and a metrics pass, the meter
:func:`spring_meter`, for its rows: the compiled twin of
:class:`twolink.sweep.SpringMeter` fed by a lockstep
:class:`twolink.sim.Simulator` batch (the numpy reference in
:func:`twolink.sweep.spring_sweep`). Nothing is recorded, and an arm's steps
have the bits of the same run through :func:`twolink.simulate`
(tests/test_sweep.py checks both).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import sincos, sincos2
from .layout import (
    BLOCK,
    EV_FINAL_PHASE,
    EV_SIZE,
    FINAL_ERROR,
    IMPEDANCE,
    MAX_ERROR,
    OVERSHOOT,
    PEAK_TORQUE,
    PL_SIZE,
    R_DT,
    R_K0,
    R_K1,
    R_KIND,
    R_N,
    R_QD_LIMIT,
    SETTLE,
    SG_BAND,
    SG_RX,
    SG_RY,
    SG_UX,
    SG_UY,
    SPRING,
    W_SIZE,
    X_Q1,
    X_Q2,
    X_QD1,
    X_QD2,
    X_TAU1,
    X_TAU2,
)
from .physics import diverged, ee
from .sim import all_in_range, batch_loop, spring_pass

_OPT = JIT_OPTIONS
__all__ = ["spring_metrics"]

# The meter's accumulators, rows of M (one column per arm): the last distance to the rest point (m), the
# overshoot past it along the release direction (m), the peak |tau| (N m), the largest distance after the
# start (m) and the last row outside the settling band (-1: none).
M_ERR, M_OVER, M_PEAK, M_MAX_ERR, M_LAST_OUT = range(5)
M_SIZE = 5


@nb.njit(inline="always", **_OPT)
def spring_law(kind, models, tables, blk, at, lims, x, nb, b0):
    """The sweep's tick: the impedance law's spring pass (the arms of a sweep never leave its spring phase)."""
    spring_pass(models[1], tables[1][blk].T, lims[0], lims[1], x, nb)


@nb.njit(inline="always", **_OPT)
def meter_arm(M, b, k, G, P, sc, tau):
    """Row ``k`` of arm ``b`` into the accumulators ``M``: its end effector (the simulated arm's, as
    ``Result.ee``) from the sines ``sc``, and its latched torque ``tau``."""
    s1, c1, s2, c2 = sc
    x, y, _vx, _vy = ee(P, s1, c1, s2, c2, 0.0, 0.0)
    ex = x - G[SG_RX]
    ey = y - G[SG_RY]
    e = math.sqrt(ex * ex + ey * ey)
    M[M_ERR, b] = e
    M[M_LAST_OUT, b] = k if e > G[SG_BAND] else M[M_LAST_OUT, b]
    M[M_OVER, b] = max(M[M_OVER, b], -(ex * G[SG_UX] + ey * G[SG_UY]))
    M[M_MAX_ERR, b] = max(M[M_MAX_ERR, b], e) if k > 0 else M[M_MAX_ERR, b]
    M[M_PEAK, b] = max(M[M_PEAK, b], abs(tau[0]), abs(tau[1]))


@nb.njit(inline="always", **_OPT)
def spring_meter(OBS, k, n, WK, g_lo, g_hi, B):
    """The sweep's observer of :func:`~twolink._kernels.sim.batch_loop`: row ``k`` of every arm into the meter.

    ``OBS = (P, G, M)``: the simulated arm, the goal (``SG_`` layout) and the accumulators (``M_`` rows).
    A block whose angles are all within the polynomial ``sincos``' range takes it in SIMD lanes, else libm.
    """
    P, G, M = OBS
    for blk in range(g_lo, g_hi):
        x = WK[blk]
        b0 = blk * BLOCK
        nb = min(BLOCK, B - b0)
        if all_in_range(x, nb):
            for i in range(nb):
                s1, c1 = sincos(x[X_Q1, i])
                s2, c2 = sincos(x[X_Q2, i])
                meter_arm(M, b0 + i, k, G, P, (s1, c1, s2, c2), (x[X_TAU1, i], x[X_TAU2, i]))
        else:
            for i in range(nb):
                meter_arm(M, b0 + i, k, G, P, sincos2(x[X_Q1, i], x[X_Q2, i]), (x[X_TAU1, i], x[X_TAU2, i]))


@nb.njit(**_OPT)
def spring_metrics(P, PM, C, R, G, X, out):
    """Impedance spring runs of a block of arms, metrics accumulated row by row.

    Parameters (trusted, validated by :func:`twolink.sweep.spring_sweep`; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    C : (B, IMP_SIZE) per arm: the impedance controller's row (its spring: K, B, gravity flag, rest point).
    R : (R_SIZE,) the settings of :func:`~twolink._kernels.sim.run_batch` (the kind and the rows are set here):
        integrator, steps ``n``, controller period in steps, physics substeps per step, step (s), divergence
        limit (rad/s), torque limits (inf for none).
    G : (SG_SIZE,) the spring's goal: rest point (m), unit release direction, settling band radius (m).
    X : (X_SIZE, B) the start state, in; the final state, out.
    out : (B, N_METRICS) out (columns SETTLE ... MAX_ERROR): settle time (s, nan if not settled),
        overshoot (m), peak |tau| (N m), final and largest (after the start) distance to the rest point (m).

    Returns
    -------
    (status, arm, step) : status 0 done, or 1: ``arm`` (the first of those) diverged in the step into row
        ``step`` (``out`` is then not filled).
    """
    B = X.shape[1]
    n = np.int64(R[R_N])
    R[R_KIND], R[R_K0], R[R_K1] = IMPEDANCE, 0, n + 1
    M = np.zeros((M_SIZE, B))
    M[M_LAST_OUT] = -1.0
    EV = np.full(EV_SIZE, -1, dtype=np.int64)
    EV[EV_FINAL_PHASE] = SPRING
    arm = (P, PM, np.empty((0, W_SIZE)))
    plan = (C, np.empty((0, 1, 6)), np.empty((0, PL_SIZE)))
    status, k = batch_loop(spring_law, spring_meter, (P, G, M), arm, plan, R, X, EV)
    if status != 0:
        for i in range(B):
            if diverged(X[X_Q1, i], X[X_Q2, i], X[X_QD1, i], X[X_QD2, i], R[R_QD_LIMIT]):
                return 1, i, k + 1
        return 1, -1, k + 1
    dt = R[R_DT]
    for i in range(B):
        last = np.int64(M[M_LAST_OUT, i])
        out[i, SETTLE] = (last + 1) * dt if last + 1 <= n else math.nan
        out[i, OVERSHOOT] = M[M_OVER, i]
        out[i, PEAK_TORQUE] = M[M_PEAK, i]
        out[i, FINAL_ERROR] = M[M_ERR, i]
        out[i, MAX_ERROR] = M[M_MAX_ERR, i]
    return 0, -1, n
