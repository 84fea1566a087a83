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
from .layout import FINAL_ERROR, IMP_GC, IMP_K, MAX_ERROR, OVERSHOOT, PEAK_TORQUE, RK4, SETTLE, W_SIZE
from .physics import accel_free, diverged, ee, rk4, semi_implicit_euler

_OPT = with_fma()   # the only loop of its kind: FMAs allowed (see with_fma)
__all__ = ["spring_metrics"]


@nb.njit(**_OPT)
def spring_metrics(P, PM, C, q0, qd0, n, dt, m, substeps, method, lim, rest, u, band, qd_limit, out, state):
    """Impedance spring runs of a block of arms, metrics accumulated row by row.

    Parameters (trusted, validated by :func:`twolink.sweep.spring_sweep`)
    ---------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    C : (B, IMP_SWEEP_SIZE) per arm: the first columns of the impedance row (K, B, gravity flag).
    q0, qd0 : (B, 2) start state (rad, rad/s).
    n, dt, m, substeps, method : steps, step (s), controller period in steps, physics substeps per
        step, integrator (RK4 or SEMI_IMPLICIT_EULER).
    lim : (2,) torque limits (inf for none).
    rest, u : (2,) rest point (m) and unit release direction (zero if start == rest).
    band : settling band radius (m).
    qd_limit : joint rate beyond which a run counts as diverged (rad/s).
    out : (B, N_METRICS) out (columns SETTLE ... MAX_ERROR): settle time (s, nan if not settled),
        overshoot (m), peak |tau| (N m), final and largest (after the start) distance to ``rest`` (m).
    state : (B, 4) out: final q1, q2, qd1, qd2.

    Returns
    -------
    (status, arm, step) : status 0 done, 1 ``arm`` diverged before row ``step``, 2 an angle left
        the polynomial sincos' range at row ``step`` (``out`` and ``state`` are then not filled).
    """
    prefer_wide_vectors()
    B = q0.shape[0]
    h = dt / substeps
    no_walls = np.empty((0, W_SIZE))
    q1 = q0[:, 0].copy()
    q2 = q0[:, 1].copy()
    w1 = qd0[:, 0].copy()
    w2 = qd0[:, 1].copy()
    t1 = np.zeros(B)
    t2 = np.zeros(B)
    err = np.zeros(B)
    over = np.zeros(B)
    peak = np.zeros(B)
    max_err = np.zeros(B)
    last_out = np.full(B, -1, dtype=np.int64)
    rx, ry, ux, uy = rest[0], rest[1], u[0], u[1]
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
        if k % m == 0:
            for i in range(B):
                s1, c1 = sincos(q1[i])
                s2, c2 = sincos(q2[i])
                # The controller sees the model's kinematics and gravity.
                a1, a2 = spring(PM, s1, c1, s2, c2, w1[i], w2[i], C, i, IMP_K, rx, ry, C[i, IMP_GC] != 0.0)
                t1[i] = clip(a1, lim[0])
                t2[i] = clip(a2, lim[1])
        for i in range(B):
            peak[i] = max(peak[i], abs(t1[i]), abs(t2[i]))
        if k == n:
            break
        for _ in range(substeps):
            if method == RK4:
                for i in range(B):
                    q1[i], q2[i], w1[i], w2[i] = rk4(accel_free, P, no_walls, q1[i], q2[i], w1[i], w2[i], t1[i],
                                                     t2[i], h)
            else:
                for i in range(B):
                    q1[i], q2[i], w1[i], w2[i] = semi_implicit_euler(accel_free, P, no_walls, q1[i], q2[i], w1[i],
                                                                     w2[i], t1[i], t2[i], h)
    for i in range(B):
        out[i, SETTLE] = (last_out[i] + 1) * dt if last_out[i] + 1 <= n else math.nan
        out[i, OVERSHOOT] = over[i]
        out[i, PEAK_TORQUE] = peak[i]
        out[i, FINAL_ERROR] = err[i]
        out[i, MAX_ERROR] = max_err[i]
        state[i, 0] = q1[i]
        state[i, 1] = q2[i]
        state[i, 2] = w1[i]
        state[i, 3] = w2[i]
    return 0, -1, n
