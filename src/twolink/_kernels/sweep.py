"""Compiled spring-sweep kernel: many impedance runs, summary metrics only.

:func:`spring_metrics` is the compiled twin of :class:`twolink.sweep.SpringMeter`
fed by a lockstep :class:`twolink.sim.Simulator` batch (the numpy reference in
:func:`twolink.sweep.spring_sweep`): the same controller law, zero-order hold,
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

from . import JIT_OPTIONS
from ._math import in_range, sincos
from .arm import _fd_core

_OPT = JIT_OPTIONS

RK4, SEMI_IMPLICIT_EULER = 0, 1
# Columns of ``out``; twolink.sweep.METRICS lists the same names in the same order.
SETTLE, OVERSHOOT, PEAK_TORQUE, FINAL_ERROR, MAX_ERROR = range(5)


@nb.njit(inline="always", **_OPT)
def _accel(P, q1, q2, w1, w2, t1, t2):
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    return _fd_core(P, s1, c1, s2, c2, w1, w2, t1, t2)


@nb.njit(**_OPT)
def spring_metrics(P, PM, C, q0, qd0, n, dt, m, substeps, method, lim, rest, u, band, qd_limit, out, state):
    """Impedance spring runs of a block of arms, metrics accumulated row by row.

    Parameters (trusted, validated by :func:`twolink.sweep.spring_sweep`)
    ---------------------------------------------------------------------
    P, PM : (9,) packed parameters of the simulated arm and of the controller's model.
    C : (B, 9) per arm: K row-major (4), B row-major (4), gravity compensation flag.
    q0, qd0 : (B, 2) start state (rad, rad/s).
    n, dt, m, substeps, method : steps, step (s), controller period in steps, physics substeps per
        step, integrator (RK4 or SEMI_IMPLICIT_EULER).
    lim : (2,) torque limits (inf for none).
    rest, u : (2,) rest point (m) and unit release direction (zero if start == rest).
    band : settling band radius (m).
    qd_limit : joint rate beyond which a run counts as diverged (rad/s).
    out : (B, 5) out: settle time (s, nan if not settled), overshoot (m), peak |tau| (N m),
        final and largest (after the start) distance to ``rest`` (m).
    state : (B, 4) out: final q1, q2, qd1, qd2.

    Returns
    -------
    (status, arm, step) : status 0 done, 1 ``arm`` diverged before row ``step``, 2 an angle left
        the polynomial sincos' range at row ``step`` (``out`` and ``state`` are then not filled).
    """
    B = q0.shape[0]
    h = dt / substeps
    h2 = 0.5 * h
    h6 = h / 6.0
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
    l1, l2 = P[0], P[1]
    ml1, ml2 = PM[0], PM[1]
    for k in range(n + 1):
        bad = False
        for i in range(B):
            bad |= not (in_range(q1[i]) & in_range(q2[i]) & (abs(w1[i]) <= qd_limit) & (abs(w2[i]) <= qd_limit))
        if bad:
            for i in range(B):
                if not (abs(w1[i]) <= qd_limit and abs(w2[i]) <= qd_limit and abs(q1[i]) < math.inf
                        and abs(q2[i]) < math.inf):
                    return 1, i, k
            return 2, -1, k
        # Row k: the state at t_k is observed, then (at a controller tick) the torque applied from t_k on.
        for i in range(B):
            s1, c1 = sincos(q1[i])
            s2, c2 = sincos(q2[i])
            c12 = c1 * c2 - s1 * s2
            s12 = s1 * c2 + c1 * s2
            # Metrics see the simulated arm's end effector (Result.ee), not the model's.
            ex = P[7] + l1 * c1 + l2 * c12 - rx
            ey = P[8] + l1 * s1 + l2 * s12 - ry
            e = math.sqrt(ex * ex + ey * ey)
            err[i] = e
            last_out[i] = k if e > band else last_out[i]
            over[i] = max(over[i], -(ex * ux + ey * uy))
            max_err[i] = max(max_err[i], e) if k > 0 else max_err[i]
        if k % m == 0:
            for i in range(B):
                s1, c1 = sincos(q1[i])
                s2, c2 = sincos(q2[i])
                c12 = c1 * c2 - s1 * s2
                s12 = s1 * c2 + c1 * s2
                # The controller sees the model's kinematics and gravity.
                wa = w1[i]
                w12 = wa + w2[i]
                fx = rx - (PM[7] + ml1 * c1 + ml2 * c12)
                fy = ry - (PM[8] + ml1 * s1 + ml2 * s12)
                vx = -ml1 * s1 * wa - ml2 * s12 * w12
                vy = ml1 * c1 * wa + ml2 * c12 * w12
                f1 = C[i, 0] * fx + C[i, 1] * fy - (C[i, 4] * vx + C[i, 5] * vy)
                f2 = C[i, 2] * fx + C[i, 3] * fy - (C[i, 6] * vx + C[i, 7] * vy)
                jx2 = -ml2 * s12
                jy2 = ml2 * c12
                a1 = (jx2 - ml1 * s1) * f1 + (jy2 + ml1 * c1) * f2
                a2 = jx2 * f1 + jy2 * f2
                gg2 = PM[6] * c12
                gc = C[i, 8] != 0.0
                a1 = a1 + (PM[5] * c1 + gg2) if gc else a1
                a2 = a2 + gg2 if gc else a2
                t1[i] = min(max(a1, -lim[0]), lim[0])
                t2[i] = min(max(a2, -lim[1]), lim[1])
        for i in range(B):
            peak[i] = max(peak[i], abs(t1[i]), abs(t2[i]))
        if k == n:
            break
        for _ in range(substeps):
            if method == RK4:
                for i in range(B):
                    qa, qb, wa, wb, ta, tb = q1[i], q2[i], w1[i], w2[i], t1[i], t2[i]
                    a1, b1 = _accel(P, qa, qb, wa, wb, ta, tb)
                    wa2, wb2 = wa + h2 * a1, wb + h2 * b1
                    a2, b2 = _accel(P, qa + h2 * wa, qb + h2 * wb, wa2, wb2, ta, tb)
                    wa3, wb3 = wa + h2 * a2, wb + h2 * b2
                    a3, b3 = _accel(P, qa + h2 * wa2, qb + h2 * wb2, wa3, wb3, ta, tb)
                    wa4, wb4 = wa + h * a3, wb + h * b3
                    a4, b4 = _accel(P, qa + h * wa3, qb + h * wb3, wa4, wb4, ta, tb)
                    q1[i] = qa + h6 * (wa + 2.0 * wa2 + 2.0 * wa3 + wa4)
                    q2[i] = qb + h6 * (wb + 2.0 * wb2 + 2.0 * wb3 + wb4)
                    w1[i] = wa + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
                    w2[i] = wb + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
            else:
                for i in range(B):
                    a1, b1 = _accel(P, q1[i], q2[i], w1[i], w2[i], t1[i], t2[i])
                    w1[i] = w1[i] + h * a1
                    w2[i] = w2[i] + h * b1
                    q1[i] = q1[i] + h * w1[i]
                    q2[i] = q2[i] + h * w2[i]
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
