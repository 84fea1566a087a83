"""The loop over time of one arm, written once for the whole-run loop and the lab's chunks.

:func:`arm_loop` holds the rules of a run as the numpy reference
(:class:`twolink.sim.Simulator`) has them: a controller tick at the steps
``k`` of :func:`is_tick` (the guard's substeps take effect, the law runs or
the held torque applies, the command is latched and clipped to the limits),
the row recorded with the torque latched at its tick, the last row of a run
taking no step, the divergence check before a step is committed, and the
phase events. Two entry points inline it with a constant ``chunk`` flag, so
that LLVM compiles each one's own loop from this one source:

The batch loop (:func:`twolink._kernels.sim.run_batch`, arms in SIMD lanes)
keeps its own passes over the arms, but takes :func:`record_row` and
:func:`note_events` from here, and the laws and physics from the same modules.

* :func:`twolink._kernels.sim.run` (``chunk=False``): a whole recorded run of
  each arm in turn, the events in ``EV``;
* :func:`twolink._kernels.step.advance` (``chunk=True``): the lab's chunks of
  :meth:`Simulator.step <twolink.sim.Simulator.step>`, which stop after a tick
  that changed the phase (the adapter runs the guard for the new phase) and
  before a step that diverges, with the state from before that step's tick
  (the reference then redoes the step and raises). Its first step senses the
  contact force the caller hands in (the reference's), and it records nothing.

Each step takes one of two paths, the same as the batch loop
(:func:`twolink._kernels.sim.run_batch`) takes, so that an arm's bits do not
depend on the loop: the polynomial ``sincos`` without walls while its angles
are within ``SINCOS_MAX``, else libm and the walls.

No entry point of its own: the kernel modules that inline it (``sim``,
``step``, ``sweep``) recompile after an edit here, since the loader stamps
their cache with every source they are built from
(:func:`twolink._kernels.cache.source_stamp`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import in_range, sincos2
from .laws import clip, control, reference, saturate, wall_touching
from .layout import (
    DIVERGED,
    DONE,
    EV_FINAL_PHASE,
    HELD_TORQUE,
    HT_TAU1,
    HT_TAU2,
    PASSIVE,
    PHASE_CHANGED,
    PR_ALPHA,
    PR_DELAY,
    PR_RESP,
    PR_SIG,
    PR_SIZE,
    R_DT,
    R_EVERY,
    R_K0,
    R_K1,
    R_KIND,
    R_LIM1,
    R_LIM2,
    R_M,
    R_METHOD,
    R_N,
    R_QD_LIMIT,
    R_SUBSTEPS,
    R_T0,
    R_TICK0,
    S_PHASE,
    S_STATUS,
    S_SUBSTEPS,
    S_TICK_FC1,
    S_TICK_FC2,
    S_TICKED,
    WALL_PUSH,
    X_FC1,
    X_FC2,
    X_I1,
    X_I2,
    X_Q1,
    X_Q2,
    X_QD1,
    X_QD2,
    X_SAT1,
    X_SAT2,
    X_TAU1,
    X_TAU2,
)
from .physics import accel_at, diverged, integrate, integrate_free, sensed, start

__all__ = ["arm_loop", "is_tick", "no_perturbations", "note_events", "record_row"]


@nb.njit(inline="always", **JIT_OPTIONS)
def no_perturbations(R):
    """The ``PT`` of :func:`arm_loop` for a run without perturbations: empty views of ``R``, nothing allocated
    (the lab's stepper calls the loop every few steps)."""
    e = R[:0]
    return (e.reshape((0, PR_SIZE)), e.reshape((0, 0, 4)), e.reshape((0, 0, 2)), e.reshape((0, 0, 2)),
            e.reshape((0, 0, 4)))


@nb.njit(inline="always", **JIT_OPTIONS)
def is_tick(k, m):
    """Whether the controller (period ``m`` steps) ticks at step ``k``: :func:`twolink.sim.ticks.is_tick` in numba."""
    return k % m == 0


@nb.njit(inline="always", **JIT_OPTIONS)
def record_row(k, n, every, rows):
    """The row of step ``k`` in a record of ``rows`` rows that keeps every ``every``-th step and the last
    (``every = 0``: the last alone), or -1 if the step is not kept. :func:`twolink.result.kept_steps` in numba."""
    if every > 0 and k % every == 0:
        return k // every
    if k == n:
        return rows - 1
    return -1


@nb.njit(inline="always", **JIT_OPTIONS)
def note_events(EV, phase, new_phase, k, n):
    """A tick at step ``k`` of an ``n``-step run moved the phase from ``phase`` to ``new_phase``: each phase
    passed is entered at ``k`` (``EV[p - 1] = k``), except at the last row, which takes no step (the
    reference's final command is not an event)."""
    if k < n:
        for p in range(phase + 1, new_phase + 1):
            EV[p - 1] = k


@nb.njit(inline="always", **JIT_OPTIONS)
def arm_loop(arm, plan, R, X, b, out, chunk, PT, perturbed):
    """Rows ``R[R_K0] <= k < R[R_K1]`` of arm ``b``, each followed by its step unless ``k == R[R_N]``.

    Returns ``(status, steps)``: DONE, PHASE_CHANGED (``chunk``) or DIVERGED, and the steps taken.

    Parameters (all trusted; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------
    arm : ``(P, PM, W)`` the simulated arm's and the controller model's parameters, the wall table.
    plan : ``(C, REF, PL)`` the controller's constants (row ``b``), sampled plan and quintic plans.
    R : (R_SIZE,) the settings; a chunk sets ``R_N = R_K1`` (no last row).
    X : (S_SIZE, B) the state, column ``b`` in and out: the ``X_`` rows, the phase and the substeps in
        effect; out also whether a tick ran and the sensed force it ran with, and the status.
    out : ``(EV, rec)``, out (not ``chunk``): EV (EV_SIZE,) int64 events, ``EV[p - 1]`` the step of the switch
        into phase ``p``; rec ``(Q, QD, TAU, FC, SAT)`` the kept rows.
    chunk : a constant: the lab's chunk (True) or a whole run (False).
    PT : (PR, ZM, ZT, EXT, H) the perturbations (the ``PR_`` layouts of :mod:`~twolink._kernels.layout`), read
        when ``perturbed``: a constant, True only for a whole run (``chunk`` False) from its start. Their
        rules are those of :class:`twolink.sim.perturb.PerturbState`: at a tick the law sees the state
        ``PR_DELAY`` steps old (the start state before), plus noise, through the filter; every step the
        motor's response, noise and the limits make the applied torque (recorded as ``tau``), and the
        external torque is added in the dynamics.
    """
    P, PM, W = arm
    C, REF, PL = plan
    EV, rec = out
    Q, QD, TAU, FC, SAT = rec
    kind, method = np.int64(R[R_KIND]), np.int64(R[R_METHOD])
    n, m, every, sub_tick = np.int64(R[R_N]), np.int64(R[R_M]), np.int64(R[R_EVERY]), np.int64(R[R_SUBSTEPS])
    k0, k1, tick0 = np.int64(R[R_K0]), np.int64(R[R_K1]), np.int64(R[R_TICK0])
    dt, t0, qd_limit = R[R_DT], R[R_T0], R[R_QD_LIMIT]
    lim = R[R_LIM1:R_LIM2 + 1]   # (read as an array at each tick, as the sweep does: two scalars ran slower)
    rows = Q.shape[0]
    cdt = m * dt
    walls = W.shape[0] > 0
    q1, q2, w1, w2 = X[X_Q1, b], X[X_Q2, b], X[X_QD1, b], X[X_QD2, b]
    t1, t2 = X[X_TAU1, b], X[X_TAU2, b]
    fcx, fcy = X[X_FC1, b], X[X_FC2, b]
    sat1, sat2 = X[X_SAT1, b] != 0.0, X[X_SAT2, b] != 0.0
    i1, i2 = X[X_I1, b], X[X_I2, b]
    phase = np.int64(X[S_PHASE, b])
    h_tick = dt / sub_tick
    sub, h = sub_tick, h_tick   # (a whole run starts at a tick: its substeps never change)
    if chunk:
        sub = np.int64(X[S_SUBSTEPS, b])
        h = dt / sub
    ticked = X[S_TICKED, b]
    tfx, tfy = X[S_TICK_FC1, b], X[S_TICK_FC2, b]
    status = DONE
    k = k0
    # The perturbations' constants and state (not read unless ``perturbed``: a caller without them hands the
    # empty views of :func:`no_perturbations`).
    PR, ZM, ZT, EXT, H = PT
    pb = b if PR.shape[0] > 1 else 0
    nzm, nzt, n_ext = ZM.shape[1], ZT.shape[1], EXT.shape[0]
    d = np.int64(PR[pb, PR_DELAY]) if perturbed else np.int64(0)
    slots = d + 1
    slot = k0 % slots   # where the state of step k goes in the ring
    x01, x02, x03, x04 = q1, q2, w1, w2   # the start state, seen before the delay has passed
    y1, y2, y3, y4 = q1, q2, w1, w2       # the filter's state
    u1, u2 = 0.0, 0.0                     # the motor's torque
    r1, r2, a1q, a2q, a1w, a2w = 1.0, 1.0, 1.0, 1.0, 1.0, 1.0
    if perturbed:
        r1, r2 = PR[pb, PR_RESP], PR[pb, PR_RESP + 1]
        a1q, a2q, a1w, a2w = PR[pb, PR_ALPHA], PR[pb, PR_ALPHA + 1], PR[pb, PR_ALPHA + 2], PR[pb, PR_ALPHA + 3]
    while k < k1:
        # What a diverging step must leave untouched (the reference redoes its tick).
        b_t1, b_t2, b_s1, b_s2, b_ph, b_i1, b_i2, b_sub, b_h = t1, t2, sat1, sat2, phase, i1, i2, sub, h
        old_phase = phase
        tick = is_tick(k, m)
        # Sines, cosines and contact of this state once, for the sensed force, the law and RK4's first stage.
        s1, c1, s2, c2, fx, fy = start(P, W, q1, q2, w1, w2)
        if not chunk or (k > k0 and walls):
            # The force the arm senses at this state (a chunk's first step uses the caller's, which is the
            # reference's, even if the walls changed since).
            fcx = -fx
            fcy = -fy
        st = (q1, q2, w1, w2, s1, c1, s2, c2)
        if perturbed:
            m1, m2, m3, m4 = q1, q2, w1, w2
            if d > 0:
                H[b, slot, 0], H[b, slot, 1], H[b, slot, 2], H[b, slot, 3] = q1, q2, w1, w2
                old_slot = slot + 1 if slot + 1 < slots else 0   # the state of step k - d
                if k >= d:
                    m1, m2, m3, m4 = H[b, old_slot, 0], H[b, old_slot, 1], H[b, old_slot, 2], H[b, old_slot, 3]
                else:
                    m1, m2, m3, m4 = x01, x02, x03, x04
                slot = old_slot
            if tick and kind != PASSIVE:
                # What the law sees: the state d steps old (above), plus noise, through the filter.
                if nzm > 0:
                    m1 = m1 + PR[pb, PR_SIG] * ZM[b, k, 0]
                    m2 = m2 + PR[pb, PR_SIG + 1] * ZM[b, k, 1]
                    m3 = m3 + PR[pb, PR_SIG + 2] * ZM[b, k, 2]
                    m4 = m4 + PR[pb, PR_SIG + 3] * ZM[b, k, 3]
                if a1q < 1.0:
                    m1 = y1 + a1q * (m1 - y1)
                if a2q < 1.0:
                    m2 = y2 + a2q * (m2 - y2)
                if a1w < 1.0:
                    m3 = y3 + a1w * (m3 - y3)
                if a2w < 1.0:
                    m4 = y4 + a2w * (m4 - y4)
                y1, y2, y3, y4 = m1, m2, m3, m4
                ms1, mc1, ms2, mc2 = sincos2(m1, m2)
                st = (m1, m2, m3, m4, ms1, mc1, ms2, mc2)
        if tick:
            if chunk:
                sub = sub_tick
                h = h_tick
            if kind == PASSIVE:
                t1 = 0.0
                t2 = 0.0
            elif kind == HELD_TORQUE:
                t1 = C[0, HT_TAU1]
                t2 = C[0, HT_TAU2]
            else:  # (the check keeps the law's tables, and their refcounts, off the passive path)
                touching = kind == WALL_PUSH and wall_touching(C, b, fcx, fcy)
                j = 0 if chunk else k // m - tick0
                t1, t2, phase, i1, i2 = control(kind, reference, PM, C, REF, PL, (j, b, t0 + k * dt, cdt),
                                                st, (fcx, fcy, touching), (phase, i1, i2))
                if not chunk:
                    note_events(EV, old_phase, phase, k, n)
            t1, t2, sat1, sat2 = saturate(t1, t2, lim[0], lim[1])
        e1, e2 = t1, t2    # the torque in the dynamics
        rt1, rt2 = t1, t2  # and the recorded one
        if perturbed:
            if k < n:
                # The motor's response to the latched command, its noise, the limits; then the external torque.
                u1 = u1 + r1 * (t1 - u1)
                u2 = u2 + r2 * (t2 - u2)
                if nzt > 0:
                    u1 = u1 + PR[pb, PR_SIG + 4] * ZT[b, k, 0]
                    u2 = u2 + PR[pb, PR_SIG + 5] * ZT[b, k, 1]
                u1 = clip(u1, lim[0])
                u2 = clip(u2, lim[1])
                e1, e2 = u1, u2
                if k < n_ext:
                    e1 = u1 + EXT[k, b, 0]
                    e2 = u2 + EXT[k, b, 1]
            if k < n or not tick:   # (the last row takes no step: its torque is the command if a tick falls there)
                rt1, rt2 = u1, u2
        if not chunk:
            r = record_row(k, n, every, rows)
            if r >= 0:
                Q[r, b, 0] = q1
                Q[r, b, 1] = q2
                QD[r, b, 0] = w1
                QD[r, b, 1] = w2
                FC[r, b, 0] = fcx
                FC[r, b, 1] = fcy
                TAU[r, b, 0] = rt1
                TAU[r, b, 1] = rt2
                SAT[r, b, 0] = sat1
                SAT[r, b, 1] = sat2
            if k == n:
                break   # the last row takes no step
        a0 = accel_at(P, W, (s1, c1, s2, c2), (w1, w2), (e1, e2), (fx, fy))
        if not walls and in_range(q1) and in_range(q2):  # the batch loop's SIMD path, for the same bits
            n1, n2, v1, v2 = integrate_free(P, W, (method, sub, h), (q1, q2, w1, w2), (e1, e2), a0)
        else:
            n1, n2, v1, v2 = integrate(P, W, (method, sub, h), (q1, q2, w1, w2), (e1, e2), a0)
        if diverged(n1, n2, v1, v2, qd_limit):
            if chunk:  # (a whole run is abandoned: nothing to restore, nothing kept live across the step)
                t1, t2, sat1, sat2, phase, i1, i2, sub, h = b_t1, b_t2, b_s1, b_s2, b_ph, b_i1, b_i2, b_sub, b_h
            status = DIVERGED
            break
        if chunk and tick:
            ticked = 1.0
            tfx = fcx
            tfy = fcy
        q1, q2, w1, w2 = n1, n2, v1, v2
        k += 1
        if chunk and phase != old_phase:
            status = PHASE_CHANGED
            break
    done = k - k0
    if chunk and done > 0 and walls:
        fcx, fcy = sensed(P, W, q1, q2, w1, w2)
    X[X_Q1, b], X[X_Q2, b], X[X_QD1, b], X[X_QD2, b] = q1, q2, w1, w2
    X[X_TAU1, b], X[X_TAU2, b] = t1, t2
    X[X_FC1, b], X[X_FC2, b] = fcx, fcy
    X[X_SAT1, b] = 1.0 if sat1 else 0.0
    X[X_SAT2, b] = 1.0 if sat2 else 0.0
    X[X_I1, b], X[X_I2, b] = i1, i2
    X[S_PHASE, b] = phase
    X[S_SUBSTEPS, b] = sub
    X[S_TICKED, b] = ticked
    X[S_TICK_FC1, b], X[S_TICK_FC2, b] = tfx, tfy
    X[S_STATUS, b] = status
    if not chunk:
        EV[EV_FINAL_PHASE] = phase
    return status, done
