"""Compiled whole-simulation loops for :func:`twolink.simulate`: functions of arrays, returning status codes.

Two loops run a whole simulation inside numba, with no Python object touched
per step; the adapter :func:`twolink.sim.fast.run_simulator` packs their
arrays and picks one by batch size:

* :func:`run`, for one arm: time in the loop, the state in registers. It is
  :func:`twolink._kernels.loop.arm_loop`, the one-arm loop the lab's stepper
  runs too, over each arm in turn.
* :func:`run_perturbed`, :func:`run` with perturbations (sensor noise, filter,
  delay, the motor's response and noise, external torques) and a simulated arm
  per arm, each arm alone in ``arm_loop``;
* :func:`run_batch`, for a batch: time outside, arms inside. The state lives
  in structure-of-arrays rows (``X``, named in :mod:`twolink._kernels.layout`)
  and every pass over the arms is straight-line code (the branches on the
  controller tick, the integrator and the walls sit outside it), so LLVM runs
  several arms per SIMD instruction. With time outside, a phase switch that
  is global over the batch (a wall push starts pushing when every arm
  touches) happens where the reference makes it. Its rows and events use the
  rules of :mod:`twolink._kernels.loop` (``record_row``, ``note_events``).

Both take ``(P, PM, W, C, REF, PL, R, X, EV, rec)``: the arm, the controller's
model, the walls, the controller's tables, the settings ``R``, the state
``X``, the events and the record (layouts in :mod:`twolink._kernels.layout`).
Both reproduce the numpy reference loop of :class:`twolink.sim.Simulator`
step for step (zero-order-hold torque, controller period, substeps,
saturation, contact forces inside the integrator, the sensed contact force
after each step, phase events) and agree with it to rounding error;
tests/test_kernels.py checks that to 1e-12. They give the same bits as each
other: an arm's run does not depend on the batch it is in, nor on how the
batch is cut into calls. Each arm's step takes one of two paths, the same in
both loops: the polynomial ``sincos`` without walls while its angles are
within ``SINCOS_MAX`` (:func:`~twolink._kernels.physics.integrate_free`; in
the batch loop a SIMD pass over all arms when every arm qualifies), else libm
and the walls (:func:`~twolink._kernels.physics.integrate`).

Both loops record only the rows the caller keeps (``every``): every step,
every K-th step and the last, or the last alone. What they cover, and what
the adapter declines, is listed in :mod:`twolink.sim.fast`.

The controller laws are those of :mod:`twolink._kernels.laws` and the
physics that of :mod:`twolink._kernels.physics`, shared with the lab's
stepper (:mod:`twolink._kernels.step`) and the sweep.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import in_range, prefer_wide_vectors, sincos
from .laws import computed_torque_with, control, quintic_at, reference, saturate, spring_to, wall_touching
from .layout import (
    BLOCK,
    COMPUTED_TORQUE,
    DIVERGED,
    EV_FINAL_PHASE,
    IMPEDANCE,
    P_FRICTION,
    PASSIVE,
    PL_SIZE,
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
    RK4,
    SC_C1,
    SC_C2,
    SC_FX,
    SC_FY,
    SC_PHASE,
    SC_S1,
    SC_S2,
    SPRING,
    WALL_PUSH,
    WK_SIZE,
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
    X_SIZE,
    X_TAU1,
    X_TAU2,
)
from .loop import arm_loop, is_tick, no_perturbations, note_events, record_row
from .physics import (
    accel_at,
    accel_free,
    accel_rough,
    diverged,
    fd_rough,
    fd_smooth,
    integrate,
    integrate_free,
    inverse_dynamics_rough,
    inverse_dynamics_smooth,
    params_tuple,
    rk4,
    rk4_from,
    semi_implicit_euler,
    semi_implicit_euler_from,
    start,
)

_OPT = JIT_OPTIONS


@nb.njit(**_OPT)
def run(P, PM, W, C, REF, PL, R, X, EV, rec):
    """Simulate every arm of the batch, arm by arm, in :func:`~twolink._kernels.loop.arm_loop`; returns 0, or 1
    if a run diverged.

    Parameters (all trusted; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, W_SIZE) wall table.
    C : (B, nc) per-arm controller constants of the kind ``R[R_KIND]``.
    REF : (n_ticks, B, 6) reference q_d, qd_d, qdd_d per controller tick, used when ``PL`` has no rows;
        PL : (B, PL_SIZE) the quintic plans (see :func:`~twolink._kernels.laws.reference`).
    R : (R_SIZE,) the settings: kind, integrator, steps ``n``, period ``m`` in steps, substeps, the rows
        kept (``every``, see :func:`~twolink._kernels.loop.record_row`), ``R_K0 = 0``, ``R_K1 = n + 1``,
        step (s), start time (s), divergence limit, torque limits.
    X : (S_SIZE, B) the start state (q, qd, integral terms, phase), in; the final state, out.
    EV : (EV_SIZE,) int64 out: ``EV[p - 1]`` the step index of the switch into phase ``p`` = 1, 2 (-1 if
        none; as in the reference, a switch at the last row is not an event), ``EV[EV_FINAL_PHASE]`` the
        last arm's final phase.
    rec : (Q, QD, TAU, FC, SAT), each (rows, B, 2) (SAT bool): the record, out.
    """
    pt = no_perturbations(R)
    for b in range(X.shape[1]):
        status, _done = arm_loop((P, PM, W), (C, REF, PL), R, X, b, (EV, rec), False, pt, False)
        if status == DIVERGED:
            return 1
    return 0


@nb.njit(**_OPT)
def run_perturbed(P, PM, W, C, REF, PL, R, X, EV, rec, PT):
    """:func:`run` with perturbations and a simulated arm per arm; returns 0, or 1 if a run diverged.

    As :func:`run`, but ``P`` is (B, P_SIZE), one simulated arm per arm of the batch (or one row for all),
    and ``PT = (PR, ZM, ZT, EXT, H)`` the perturbations (see :func:`~twolink._kernels.loop.arm_loop`). Each arm
    runs alone in the time loop, so that an arm's bits do not depend on the batch.
    """
    for b in range(X.shape[1]):
        row = P[b] if P.shape[0] > 1 else P[0]
        status, _done = arm_loop((row, PM, W), (C, REF, PL), R, X, b, (EV, rec), False, PT, True)
        if status == DIVERGED:
            return 1
    return 0


@nb.njit(inline="always", **_OPT)
def latch(x, i, t1, t2, ph, lim1, lim2):
    """Arm ``i``'s command ``(t1, t2)`` (N m), saturated, and the phase ``ph`` its law reached into the block ``x``."""
    x[X_TAU1, i], x[X_TAU2, i], sat1, sat2 = saturate(t1, t2, lim1, lim2)
    x[X_SAT1, i] = 1.0 if sat1 else 0.0
    x[X_SAT2, i] = 1.0 if sat2 else 0.0
    x[SC_PHASE, i] = ph


# The batch loop's passes over the ``nb`` arms of a block ``x`` (``WK`` rows by arm, the first arm
# ``b0``). Each is straight-line code for LLVM to run in SIMD lanes; the law passes call their law
# directly (through control() numba keeps reference counts in the loop, and the pass stays scalar).
@nb.njit(inline="always", **_OPT)
def all_in_range(x, nb):
    """Whether every arm's angles in the block ``x`` are within SINCOS_MAX."""
    ok = True
    for i in range(nb):
        ok &= in_range(x[X_Q1, i]) & in_range(x[X_Q2, i])
    return ok


@nb.njit(inline="always", **_OPT)
def sincos_pass(x, nb):
    for i in range(nb):
        x[SC_S1, i], x[SC_C1, i] = sincos(x[X_Q1, i])
        x[SC_S2, i], x[SC_C2, i] = sincos(x[X_Q2, i])


@nb.njit(inline="always", **_OPT)
def start_pass(P, W, x, nb):
    """Sines (libm where needed) and the walls' force, and the force the arm senses, of every arm."""
    for i in range(nb):
        s1, c1, s2, c2, fx, fy = start(P, W, x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i])
        x[SC_S1, i], x[SC_C1, i], x[SC_S2, i], x[SC_C2, i], x[SC_FX, i], x[SC_FY, i] = s1, c1, s2, c2, fx, fy
        x[X_FC1, i] = -fx
        x[X_FC2, i] = -fy


@nb.njit(inline="always", **_OPT)
def arm_state(x, i):
    """Arm ``i``'s ``st`` tuple of :func:`~twolink._kernels.laws.control` from the block ``x`` (its sines computed)."""
    return (x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i], x[SC_S1, i], x[SC_C1, i], x[SC_S2, i], x[SC_C2, i])


@nb.njit(inline="always", **_OPT)
def passive_pass(x, nb, phase, lim1, lim2):
    for i in range(nb):
        latch(x, i, 0.0, 0.0, phase, lim1, lim2)


@nb.njit(inline="always", **_OPT)
def computed_torque_pass(PM, C, REF, PL, at, lims, x, nb):
    """(``C``, ``PL``: the block's rows; ``at = (j, t, phase, cdt, touching)``, ``lims = (lim1, lim2)``.)
    The model's friction flag picks its inverse dynamics once."""
    if PM[P_FRICTION] != 0.0:
        computed_torque_pass_with(inverse_dynamics_rough, PM, C, REF, PL, at, lims, x, nb)
    else:
        computed_torque_pass_with(inverse_dynamics_smooth, PM, C, REF, PL, at, lims, x, nb)


@nb.njit(inline="always", **_OPT)
def computed_torque_pass_with(idyn, PM, C, REF, PL, at, lims, x, nb):
    j, t, phase, cdt, _touching = at
    lim1, lim2 = lims
    for i in range(nb):
        a, b, ph, x[X_I1, i], x[X_I2, i] = computed_torque_with(
            idyn, quintic_at, PM, C, REF, PL, (j, i, t, cdt), arm_state(x, i), (phase, x[X_I1, i], x[X_I2, i]))
        latch(x, i, a, b, ph, lim1, lim2)


@nb.njit(inline="always", **_OPT)
def spring_pass(PM, C, lim1, lim2, x, nb):
    """(``C``: the block's rows.)"""
    for i in range(nb):
        a, b = spring_to(PM, arm_state(x, i), C, i, False)
        latch(x, i, a, b, SPRING, lim1, lim2)


@nb.njit(inline="always", **_OPT)
def law_pass(kind, PM, C, REF, PL, at, lims, x, nb, b0):
    """Any kind, in scalar code (wall pushes and PD control; a computed torque with a sampled plan).

    ``at = (j, t, phase, cdt, touching)``: the tick's index, time (s), the batch's phase, the controller
    period (s) and whether every arm touches; ``lims = (lim1, lim2)``; ``b0`` the block's first arm.
    """
    j, t, phase, cdt, touching = at
    lim1, lim2 = lims
    for i in range(nb):
        a, b, ph, x[X_I1, i], x[X_I2, i] = control(
            kind, reference, PM, C, REF, PL, (j, b0 + i, t, cdt), arm_state(x, i), (x[X_FC1, i], x[X_FC2, i], touching),
            (phase, x[X_I1, i], x[X_I2, i]))
        latch(x, i, a, b, ph, lim1, lim2)


@nb.njit(inline="always", **_OPT)
def free_pass(P, W, method, substeps, h, x, nb, sines):
    """Every arm's step without walls, polynomial sines: the SIMD path (the bits of :func:`integrate_free`).

    With ``sines`` (the tick's law pass computed them) the first stage takes the start's sines from ``x``.
    The arm's friction flag picks the branch-free physics once, outside the loops over arms.
    """
    if P[P_FRICTION] != 0.0:
        free_pass_with(accel_rough, fd_rough, P, W, method, substeps, h, x, nb, sines)
    else:
        free_pass_with(accel_free, fd_smooth, P, W, method, substeps, h, x, nb, sines)


@nb.njit(inline="always", **_OPT)
def free_pass_with(accel_free, fd_core, P, W, method, substeps, h, x, nb, sines):
    """:func:`free_pass` with the acceleration ``accel_free`` and its start-state form ``fd_core``."""
    first = 0
    if sines:
        first = 1
        if method == RK4:
            for i in range(nb):
                w1, w2, t1, t2 = x[X_QD1, i], x[X_QD2, i], x[X_TAU1, i], x[X_TAU2, i]
                a0 = fd_core(P, x[SC_S1, i], x[SC_C1, i], x[SC_S2, i], x[SC_C2, i], w1, w2, t1, t2)
                x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i] = rk4_from(accel_free, a0, P, W,
                                                                            (x[X_Q1, i], x[X_Q2, i], w1, w2),
                                                                            (t1, t2), h)
        else:
            for i in range(nb):
                w1, w2 = x[X_QD1, i], x[X_QD2, i]
                a, b = fd_core(P, x[SC_S1, i], x[SC_C1, i], x[SC_S2, i], x[SC_C2, i], w1, w2, x[X_TAU1, i],
                               x[X_TAU2, i])
                x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i] = semi_implicit_euler_from(a, b, x[X_Q1, i],
                                                                                            x[X_Q2, i], w1, w2, h)
    for _ in range(first, substeps):
        if method == RK4:
            for i in range(nb):
                x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i] = rk4(accel_free, P, W, x[X_Q1, i], x[X_Q2, i],
                                                                       x[X_QD1, i], x[X_QD2, i], x[X_TAU1, i],
                                                                       x[X_TAU2, i], h)
        else:
            for i in range(nb):
                x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i] = semi_implicit_euler(
                    accel_free, P, W, x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i], x[X_TAU1, i], x[X_TAU2, i], h)


@nb.njit(inline="always", **_OPT)
def scalar_pass(P, W, method, substeps, h, x, nb):
    """Every arm's step, each on its own path: with walls or an angle beyond SINCOS_MAX as :func:`run` takes it."""
    walls = W.shape[0] > 0
    for i in range(nb):
        q1, q2, w1, w2, t1, t2 = x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i], x[X_TAU1, i], x[X_TAU2, i]
        a0 = accel_at(P, W, (x[SC_S1, i], x[SC_C1, i], x[SC_S2, i], x[SC_C2, i]), (w1, w2), (t1, t2),
                      (x[SC_FX, i], x[SC_FY, i]))
        if not walls and in_range(q1) and in_range(q2):
            q1, q2, w1, w2 = integrate_free(P, W, (method, substeps, h), (q1, q2, w1, w2), (t1, t2), a0)
        else:
            q1, q2, w1, w2 = integrate(P, W, (method, substeps, h), (q1, q2, w1, w2), (t1, t2), a0)
        x[X_Q1, i], x[X_Q2, i], x[X_QD1, i], x[X_QD2, i] = q1, q2, w1, w2


@nb.njit(inline="always", **_OPT)
def any_law(kind, models, tables, blk, at, lims, x, nb, b0):
    """The tick's law pass of block ``blk`` for a controller of any compiled ``kind`` (but passive).

    ``models = (PM, PMt)`` the controller's model as an array and as a tuple; ``tables = (C, CB, REF, PL,
    PLB)`` its constants and plan, by arm and by block (see :func:`batch_loop`); ``at``, ``lims`` as in
    :func:`law_pass`; ``x`` the block's work rows, ``nb`` its arms, ``b0`` its first arm.
    """
    PM, PMt = models
    C, CB, REF, PL, PLB = tables
    phase = at[2]
    if kind == COMPUTED_TORQUE and PL.shape[0] > 0:
        computed_torque_pass(PMt, CB[blk].T, REF, PLB[blk].T, at, lims, x, nb)
    elif kind == IMPEDANCE and phase == SPRING:
        spring_pass(PMt, CB[blk].T, lims[0], lims[1], x, nb)
    else:
        law_pass(kind, PM, C, REF, PL, at, lims, x, nb, b0)


@nb.njit(inline="always", **_OPT)
def record_rows(OBS, k, n, WK, g_lo, g_hi, B):
    """The observer of :func:`run_batch`: row ``k`` of blocks ``g_lo .. g_hi - 1`` into the record, if kept.

    ``OBS = (rec, every)``: the record ``(Q, QD, TAU, FC, SAT)`` and the rows kept (see
    :func:`~twolink._kernels.loop.record_row`).
    """
    rec, every = OBS
    Q, QD, TAU, FC, SAT = rec
    r = record_row(k, n, every, Q.shape[0])
    if r >= 0:
        for blk in range(g_lo, g_hi):
            x = WK[blk]
            b0 = blk * BLOCK
            for i in range(min(BLOCK, B - b0)):
                Q[r, b0 + i, 0], Q[r, b0 + i, 1] = x[X_Q1, i], x[X_Q2, i]
                QD[r, b0 + i, 0], QD[r, b0 + i, 1] = x[X_QD1, i], x[X_QD2, i]
                FC[r, b0 + i, 0], FC[r, b0 + i, 1] = x[X_FC1, i], x[X_FC2, i]
                TAU[r, b0 + i, 0], TAU[r, b0 + i, 1] = x[X_TAU1, i], x[X_TAU2, i]
                SAT[r, b0 + i, 0], SAT[r, b0 + i, 1] = x[X_SAT1, i] != 0.0, x[X_SAT2, i] != 0.0


@nb.njit(**_OPT)
def run_batch(P, PM, W, C, REF, PL, R, X, EV, rec):
    """Rows ``k0 <= k < k1`` of a batch run (``k1 <= n + 1``), each followed by its step if ``k < n``.

    :func:`batch_loop` with every compiled law (:func:`any_law`), each kept row recorded
    (:func:`record_rows`). The state ``X`` is in and out, so a run can be cut into calls (the caller
    does that to sample a plan or report progress segment by segment). Returns ``(status, k)``:
    status 0 and ``k1``, or 1 if an arm diverged in the step after row ``k``.

    Parameters (all trusted): as for :func:`run`, with
    -----------------------------------------------------
    R : also ``R[R_K0]``, ``R[R_K1]``: this call's rows, and ``R[R_TICK0]``: the controller tick
        of ``REF``'s first row (when ``PL`` has no rows, ``REF`` samples the plan from there on).
    X : (X_SIZE, B) the state, in and out (``X_`` rows: q, qd, latched torque, sensed contact force,
        saturation 0/1, integral terms).
    EV : (EV_SIZE,) int64, in and out: the events as in :func:`run`; ``EV[EV_FINAL_PHASE]`` the phase
        (the same for every arm: all of the reference's switches are global).
    """
    return batch_loop(any_law, record_rows, (rec, np.int64(R[R_EVERY])), (P, PM, W), (C, REF, PL), R, X, EV)


@nb.njit(inline="always", **_OPT)
def batch_loop(laws, observe, OBS, arm, plan, R, X, EV):
    """The batch loop: rows ``k0 <= k < k1`` of every arm, each followed by its step if ``k < n``.

    Time is the outer loop; inside it the passes run over blocks of ``BLOCK`` arms held in a work
    array of the loop's own (``WK``). Its rules are those of :func:`~twolink._kernels.loop.arm_loop`
    (the ticks of :func:`~twolink._kernels.loop.is_tick`, the latch and saturation, the events of
    :func:`~twolink._kernels.loop.note_events`, the last row taking no step, the divergence check on
    every new state), and each arm takes the same path through the physics. Two functions make a
    kernel of it, inlined with the loop from this one source: ``laws(kind, models, tables, blk, at,
    lims, x, nb, b0)`` is a controller tick's pass over a block (:func:`any_law`), and ``observe(OBS,
    k, n, WK, g_lo, g_hi, B)`` sees row ``k`` of the blocks ``g_lo .. g_hi - 1`` after the tick and
    before the step (:func:`record_rows` keeps rows; the sweep's meter accumulates metrics).

    ``arm = (P, PM, W)``, ``plan = (C, REF, PL)``, ``R``, ``X``, ``EV`` as in :func:`run_batch`.
    Returns ``(status, k)``: status 0 and ``k1``, or 1 if an arm diverged in the step after row ``k``
    (``X`` then holds the diverged state).
    """
    P, PM, W = arm
    C, REF, PL = plan
    kind, method = np.int64(R[R_KIND]), np.int64(R[R_METHOD])
    n, m, substeps = np.int64(R[R_N]), np.int64(R[R_M]), np.int64(R[R_SUBSTEPS])
    k0, k1, tick0 = np.int64(R[R_K0]), np.int64(R[R_K1]), np.int64(R[R_TICK0])
    dt, t0, qd_limit = R[R_DT], R[R_T0], R[R_QD_LIMIT]
    prefer_wide_vectors()
    B = X.shape[1]
    nblk = (B + BLOCK - 1) // BLOCK
    WK = np.zeros((nblk, WK_SIZE, BLOCK))
    for blk in range(nblk):
        b0 = blk * BLOCK
        nb = min(BLOCK, B - b0)
        for r in range(X_SIZE):
            WK[blk, r, :nb] = X[r, b0:b0 + nb]
    # The per-arm tables in blocks too, for the SIMD law passes (cb = CB[blk].T is C's block, column-major
    # with a constant column stride: LLVM then needs no runtime checks of each column against the state).
    nc = C.shape[1]
    CB = np.zeros((nblk, nc, BLOCK))
    PLB = np.zeros((nblk if PL.shape[0] > 0 else 1, PL_SIZE, BLOCK))
    for blk in range(nblk):
        b0 = blk * BLOCK
        nb = min(BLOCK, B - b0)
        if C.shape[0] == B:  # (no rows for the passive arm)
            for col in range(nc):
                CB[blk, col, :nb] = C[b0:b0 + nb, col]
        if PL.shape[0] == B:
            for col in range(PL_SIZE):
                PLB[blk, col, :nb] = PL[b0:b0 + nb, col]
    free = np.zeros(nblk, dtype=np.bool_)
    Pt, PMt = params_tuple(P), params_tuple(PM)  # (tuples: no reference counts in the passes)
    models, tables = (PM, PMt), (C, CB, REF, PL, PLB)
    lim1, lim2 = R[R_LIM1], R[R_LIM2]
    lims = (lim1, lim2)
    h = dt / substeps
    cdt = m * dt
    walls = W.shape[0] > 0
    # Arms are independent but for a wall push's switch to pushing, which waits for every arm: a wall push
    # steps all blocks in lockstep, anything else one block at a time through the run, in cache.
    coupled = kind == WALL_PUSH
    phase0 = EV[EV_FINAL_PHASE]
    phase = phase0
    status = 0
    k = k0
    for g in range(1 if coupled else nblk):
        g_lo, g_hi = (0, nblk) if coupled else (g, g + 1)
        phase = phase0
        k = k0
        latched = False   # a passive arm's zero torque is latched at its first tick, once per call
        for blk in range(g_lo, g_hi):
            free[blk] = not walls and all_in_range(WK[blk], min(BLOCK, B - blk * BLOCK))
        while k < k1:
            tick = is_tick(k, m)
            t = t0 + k * dt
            j = k // m - tick0
            sines = tick and kind != PASSIVE
            # The start of the step: the sines, and with walls the contact force, of every arm. ``free[blk]``:
            # the block takes the SIMD path (no walls, every angle within SINCOS_MAX), from the last scan.
            for blk in range(g_lo, g_hi):
                x = WK[blk]
                nb = min(BLOCK, B - blk * BLOCK)
                if not free[blk]:
                    start_pass(P, W, x, nb)
                elif sines:
                    sincos_pass(x, nb)
            if tick:
                touching = kind == WALL_PUSH
                if touching:  # the reference pushes when every arm touches
                    for blk in range(g_lo, g_hi):
                        for i in range(min(BLOCK, B - blk * BLOCK)):
                            touching &= wall_touching(C, blk * BLOCK + i, WK[blk, X_FC1, i], WK[blk, X_FC2, i])
                at = (j, t, phase, cdt, touching)
                for blk in range(g_lo, g_hi):
                    x = WK[blk]
                    b0 = blk * BLOCK
                    nb = min(BLOCK, B - b0)
                    if kind == PASSIVE:
                        if not latched:
                            passive_pass(x, nb, phase, lim1, lim2)
                    else:
                        laws(kind, models, tables, blk, at, lims, x, nb, b0)
                latched = kind == PASSIVE
                new_phase = np.int64(WK[g_lo, SC_PHASE, 0])
                note_events(EV, phase, new_phase, k, n)
                phase = new_phase
            observe(OBS, k, n, WK, g_lo, g_hi, B)
            if k == n:
                k += 1
                break   # the last row takes no step
            bad = False
            for blk in range(g_lo, g_hi):
                x = WK[blk]
                nb = min(BLOCK, B - blk * BLOCK)
                if free[blk]:
                    free_pass(Pt, W, method, substeps, h, x, nb, sines)
                else:
                    scalar_pass(P, W, method, substeps, h, x, nb)
                # One scan of the new states: divergence, and the next step's path.
                ok = True
                for i in range(nb):
                    q1, q2 = x[X_Q1, i], x[X_Q2, i]
                    bad |= diverged(q1, q2, x[X_QD1, i], x[X_QD2, i], qd_limit)
                    ok &= in_range(q1) & in_range(q2)
                free[blk] = ok and not walls
            if bad:
                status = 1
                break
            k += 1
        if status != 0:
            break
    for blk in range(nblk):
        b0 = blk * BLOCK
        nb = min(BLOCK, B - b0)
        for r in range(X_SIZE):
            X[r, b0:b0 + nb] = WK[blk, r, :nb]
    EV[EV_FINAL_PHASE] = phase
    return status, k
