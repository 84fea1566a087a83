"""Compiled batch steps of the Gymnasium environments (:mod:`twolink.envs`).

One call steps ``B`` environments of one task by one environment step
(``sub`` RK4 substeps of ``h`` under a held, clipped torque), computes their
observations, rewards and truncation flags, and resets the environments
flagged in ``reset`` instead (Gymnasium's next-step autoreset: those
environments ignore their action and return their first observation).
The single environments call the same functions with ``B = 1``, so that a
vector environment and its environments run one by one give the same
numbers.

The physics is :mod:`twolink._kernels.physics` (:func:`~.physics.rk4` with
:func:`~.physics.accel_free` for the reaching task, :func:`~.physics.accel`
and :func:`~.physics.contact` for the wall task); nothing here restates an
equation of the arm. The numpy reference is :mod:`twolink.envs.tasks`, held
equal to these kernels by ``tests/test_envs.py``.

Layout: the state ``X[row, env]`` (rows ``RX_*`` / ``PX_*`` of
:mod:`twolink._kernels.layout`), arms in the inner loops, each loop
straight-line code so that LLVM runs several arms per SIMD instruction (as in
:mod:`twolink._kernels.sweep`). The joint angles are wrapped into
``[-pi, pi)`` after each environment step (an exact no-op for angles already
there), which keeps them inside the polynomial ``sincos``' range.

Why this is its own loop and not a use of the simulator's
(:mod:`twolink._kernels.loop`): an environment step follows other rules. The
action is the torque, clipped and held over the whole environment step (no
controller, no control period, no law latched at ticks); nothing is recorded
and there are no phase events; every step yields the observation, reward and
truncation and counts the episode's steps; the angles are wrapped; and resets
are interleaved with steps (next-step autoreset). What the two share is the
physics.

Resets run in scalar loops with libm (``math.sin``, ``math.atan2``...), from
the uniform draws ``U[env]`` that the Python side takes from each
environment's own random generator.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import with_fma
from ._math import prefer_wide_vectors, sincos
from .layout import (
    P_BX,
    P_BY,
    PC_CTRL,
    PC_D_MAX,
    PC_D_MIN,
    PC_DAMPING,
    PC_F_MAX,
    PC_F_MIN,
    PC_F_SCALE,
    PC_FRICTION,
    PC_H,
    PC_HALF,
    PC_LIM1,
    PC_LIM2,
    PC_NO_CONTACT,
    PC_Q2_MAX,
    PC_Q2_MIN,
    PC_SPREAD,
    PC_STEPS,
    PC_STIFFNESS,
    PC_SUB,
    PC_THICKNESS,
    PC_V_EPS,
    PO_COS1,
    PO_COS2,
    PO_CX,
    PO_CY,
    PO_DX,
    PO_DY,
    PO_FORCE,
    PO_FSET,
    PO_NX,
    PO_NY,
    PO_QD1,
    PO_QD2,
    PO_SIN1,
    PO_SIN2,
    PU_DIST,
    PU_ELBOW,
    PU_FORCE,
    PU_OFFSET,
    PU_Q1,
    PU_Q2,
    PX_CX,
    PX_CY,
    PX_FSET,
    PX_NX,
    PX_NY,
    PX_Q1,
    PX_Q2,
    PX_QD1,
    PX_QD2,
    PX_STEP,
    RC_CTRL,
    RC_H,
    RC_LIM1,
    RC_LIM2,
    RC_QD0,
    RC_R_MAX,
    RC_R_MIN,
    RC_STEPS,
    RC_SUB,
    RK4,
    RO_COS1,
    RO_COS2,
    RO_DX,
    RO_DY,
    RO_QD1,
    RO_QD2,
    RO_SIN1,
    RO_SIN2,
    RO_TX,
    RO_TY,
    RU_ANGLE,
    RU_Q1,
    RU_Q2,
    RU_QD1,
    RU_QD2,
    RU_R,
    RX_Q1,
    RX_Q2,
    RX_QD1,
    RX_QD2,
    RX_STEP,
    RX_TX,
    RX_TY,
    SC_ACTIVE,
    SC_BONUS,
    SC_DT,
    SC_H,
    SC_LIM,
    SC_LINE,
    SC_NOISE,
    SC_REACH,
    SC_STEPS,
    SC_SUB,
    SC_TAU_NORM,
    SC_VEL_NORM,
    SO_COS1,
    SO_COS2,
    SO_QD1,
    SO_QD2,
    SO_SIN1,
    SO_SIN2,
    SU_Q1,
    SU_Q2,
    SU_QD1,
    SU_QD2,
    SX_Q1,
    SX_Q2,
    SX_QD1,
    SX_QD2,
    SX_STEP,
    TR_Q1,
    TR_Q2,
    TR_QD1,
    TR_QD2,
    TR_TAU1,
    TR_TAU2,
    W_AX,
    W_AY,
    W_DAMPING,
    W_FRICTION,
    W_LENGTH,
    W_NX,
    W_NY,
    W_SIZE,
    W_STIFFNESS,
    W_THICKNESS,
    W_UX,
    W_UY,
    W_V_EPS,
)
from .physics import accel, contact, ee, free_lanes, rk4

__all__ = ["first_bad", "reach_step", "reach_reset", "push_step", "push_reset", "swingup_step", "swingup_reset"]

_OPT = with_fma()   # one kernel for a single env and a batch: FMAs allowed (see with_fma)
_INLINE = dict(inline="always", **_OPT)
_PI = math.pi
_TWO_PI = 2.0 * math.pi


@nb.njit(**_OPT)
def first_bad(A):
    """Index of the first row of ``A`` (B, k) with a non-finite entry, or -1."""
    for i in range(A.shape[0]):
        for j in range(A.shape[1]):
            if not abs(A[i, j]) < math.inf:
                return i
    return -1


@nb.njit(**_INLINE)
def wrap(q):
    """``q`` in ``[-pi, pi)`` (``q`` itself, bit for bit, when it is there already)."""
    return q - _TWO_PI * math.floor((q + _PI) / _TWO_PI)


@nb.njit(**_INLINE)
def clipped(A, i, j, lim):
    """Component ``j`` of action ``i`` clipped to ``[-lim, lim]`` (what ``np.clip`` gives)."""
    return min(max(A[i, j], -lim), lim)


@nb.njit(**_INLINE)
def clipped_torques(A, lim1, lim2):
    """The actions ``A`` (B, 2) clipped to the torque limits, as two arrays (N m)."""
    B = A.shape[0]
    t1 = np.empty(B)
    t2 = np.empty(B)
    for i in range(B):
        t1[i] = clipped(A, i, 0, lim1)
        t2[i] = clipped(A, i, 1, lim2)
    return t1, t2


@nb.njit(**_INLINE)
def zero_resets(reset, rew, trunc, info, tau):
    """Zero the outputs of the environments that were reset instead of stepped (every task's step)."""
    for i in range(reset.shape[0]):
        if reset[i]:
            rew[i] = 0.0
            trunc[i] = False
            info[i] = 0.0
            tau[i, 0] = 0.0
            tau[i, 1] = 0.0


# ------------------------------------------------------------------ reaching
@nb.njit(**_INLINE)
def reach_observe(P, X, i, obs):
    """Write the observation of environment ``i`` from its state; return the tip's distance to the target (m)."""
    q1 = X[RX_Q1, i]
    q2 = X[RX_Q2, i]
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    x, y, _vx, _vy = ee(P, s1, c1, s2, c2, 0.0, 0.0)
    tx = X[RX_TX, i]
    ty = X[RX_TY, i]
    dx = x - tx
    dy = y - ty
    obs[i, RO_COS1] = c1
    obs[i, RO_COS2] = c2
    obs[i, RO_SIN1] = s1
    obs[i, RO_SIN2] = s2
    obs[i, RO_QD1] = X[RX_QD1, i]
    obs[i, RO_QD2] = X[RX_QD2, i]
    obs[i, RO_TX] = tx
    obs[i, RO_TY] = ty
    obs[i, RO_DX] = dx
    obs[i, RO_DY] = dy
    return math.sqrt(dx * dx + dy * dy)


@nb.njit(**_OPT)
def reach_reset(P, K, X, which, U, obs):
    """Reset the environments ``i`` with ``which[i]`` from their draws ``U[i]`` and write their observations.

    Start angles uniform in ``[-pi, pi)``, start rates uniform in
    ``[-K[RC_QD0], K[RC_QD0]]``, the target uniform over the area of the
    annulus ``K[RC_R_MIN] <= r <= K[RC_R_MAX]`` around the base.
    """
    prefer_wide_vectors()
    rmin2 = K[RC_R_MIN] * K[RC_R_MIN]
    rmax2 = K[RC_R_MAX] * K[RC_R_MAX]
    qd0 = K[RC_QD0]
    for i in range(X.shape[1]):
        if not which[i]:
            continue
        X[RX_Q1, i] = -_PI + _TWO_PI * U[i, RU_Q1]
        X[RX_Q2, i] = -_PI + _TWO_PI * U[i, RU_Q2]
        X[RX_QD1, i] = qd0 * (2.0 * U[i, RU_QD1] - 1.0)
        X[RX_QD2, i] = qd0 * (2.0 * U[i, RU_QD2] - 1.0)
        r = math.sqrt(rmin2 + U[i, RU_R] * (rmax2 - rmin2))
        th = -_PI + _TWO_PI * U[i, RU_ANGLE]
        X[RX_TX, i] = P[P_BX] + r * math.cos(th)
        X[RX_TY, i] = P[P_BY] + r * math.sin(th)
        X[RX_STEP, i] = 0.0
        reach_observe(P, X, i, obs)


@nb.njit(**_OPT)
def reach_step(P, K, X, A, reset, U, obs, rew, trunc, dist, tau):
    """One environment step of the reaching task for every environment of the batch.

    Parameters (trusted, shapes checked by :class:`twolink.envs.tasks.Batch`)
    -------------------------------------------------------------------------
    P : (P_SIZE,) the arm.  K : (RC_SIZE,) task constants.
    X : (RX_SIZE, B) state, in and out.  A : (B, 2) actions (N m), clipped here to the torque limits.
    reset : (B,) bool, environments to reset instead of stepping; ``U`` (B, RU_SIZE) their draws.
    obs : (B, RO_SIZE), rew, trunc, dist : (B,), tau : (B, 2) out: observation, reward, truncation,
        distance of the tip to the target (m) and the torque applied (N m); zero for reset environments.

    The substeps per step and the substep (s) are ``K[RC_SUB]``, ``K[RC_H]``. (Eleven arrays, flat: as one
    tuple from Python the five outputs cost the dispatcher 0.11 us a call, 3 % of a step.)

    Returns
    -------
    -1, or the index of the first action that is not finite (nothing is changed then).
    """
    sub, h = np.int64(K[RC_SUB]), K[RC_H]
    prefer_wide_vectors()
    B = X.shape[1]
    bad = first_bad(A)
    if bad >= 0:
        return bad
    t1, t2 = clipped_torques(A, K[RC_LIM1], K[RC_LIM2])
    q1 = X[RX_Q1].copy()
    q2 = X[RX_Q2].copy()
    w1 = X[RX_QD1].copy()
    w2 = X[RX_QD2].copy()
    no_walls = np.empty((0, W_SIZE))
    free_lanes(P, no_walls, (RK4, sub, h), (q1, q2, w1, w2), (t1, t2))
    c = K[RC_CTRL]
    steps = K[RC_STEPS]
    # Two loops: the arithmetic on arrays local to this call (LLVM vectorises a loop over arrays that
    # cannot alias the caller's), then the results written out to the state and the outputs.
    tx = X[RX_TX].copy()
    ty = X[RX_TY].copy()
    c1a = np.empty(B)
    c2a = np.empty(B)
    s1a = np.empty(B)
    s2a = np.empty(B)
    dxa = np.empty(B)
    dya = np.empty(B)
    da = np.empty(B)
    for i in range(B):
        a = wrap(q1[i])
        b = wrap(q2[i])
        q1[i] = a
        q2[i] = b
        s1, c1 = sincos(a)
        s2, c2 = sincos(b)
        x, y, _vx, _vy = ee(P, s1, c1, s2, c2, 0.0, 0.0)
        dx = x - tx[i]
        dy = y - ty[i]
        da[i] = math.sqrt(dx * dx + dy * dy)
        c1a[i] = c1
        c2a[i] = c2
        s1a[i] = s1
        s2a[i] = s2
        dxa[i] = dx
        dya[i] = dy
    for i in range(B):
        n = X[RX_STEP, i] + 1.0
        X[RX_STEP, i] = n
        trunc[i] = n >= steps
        d = da[i]
        rew[i] = -d - c * (t1[i] * t1[i] + t2[i] * t2[i])
        dist[i] = d
        X[RX_Q1, i] = q1[i]
        X[RX_Q2, i] = q2[i]
        X[RX_QD1, i] = w1[i]
        X[RX_QD2, i] = w2[i]
        tau[i, 0] = t1[i]
        tau[i, 1] = t2[i]
        obs[i, RO_COS1] = c1a[i]
        obs[i, RO_COS2] = c2a[i]
        obs[i, RO_SIN1] = s1a[i]
        obs[i, RO_SIN2] = s2a[i]
        obs[i, RO_QD1] = w1[i]
        obs[i, RO_QD2] = w2[i]
        obs[i, RO_TX] = tx[i]
        obs[i, RO_TY] = ty[i]
        obs[i, RO_DX] = dxa[i]
        obs[i, RO_DY] = dya[i]
    reach_reset(P, K, X, reset, U, obs)
    zero_resets(reset, rew, trunc, dist, tau)
    return -1


# ---------------------------------------------------------------- wall push
@nb.njit(**_INLINE)
def push_observe(P, X, WT, i, obs):
    """Write the observation of environment ``i``; return the normal force (N) the arm applies to the wall."""
    q1 = X[PX_Q1, i]
    q2 = X[PX_Q2, i]
    w1 = X[PX_QD1, i]
    w2 = X[PX_QD2, i]
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    x, y, _vx, _vy = ee(P, s1, c1, s2, c2, w1, w2)
    fx, fy = contact(P, WT[i], s1, c1, s2, c2, w1, w2)
    nx = X[PX_NX, i]
    ny = X[PX_NY, i]
    fn = 0.0 - (fx * nx + fy * ny)   # +0.0 out of contact
    obs[i, PO_COS1] = c1
    obs[i, PO_COS2] = c2
    obs[i, PO_SIN1] = s1
    obs[i, PO_SIN2] = s2
    obs[i, PO_QD1] = w1
    obs[i, PO_QD2] = w2
    obs[i, PO_CX] = X[PX_CX, i]
    obs[i, PO_CY] = X[PX_CY, i]
    obs[i, PO_NX] = nx
    obs[i, PO_NY] = ny
    obs[i, PO_DX] = x - X[PX_CX, i]
    obs[i, PO_DY] = y - X[PX_CY, i]
    obs[i, PO_FORCE] = fn
    obs[i, PO_FSET] = X[PX_FSET, i]
    return fn


@nb.njit(**_OPT)
def push_reset(P, K, X, WT, which, U, obs):
    """Reset the environments ``i`` with ``which[i]`` from their draws ``U[i]``: a new start, wall and set force.

    The arm starts at rest with q1 uniform in ``[-pi, pi)`` and ``|q2|``
    uniform in ``[K[PC_Q2_MIN], K[PC_Q2_MAX]]`` on a random elbow branch. The
    wall's normal points within ``K[PC_SPREAD]`` (uniform) of the start tip's
    bearing from the base; its foot lies at a distance uniform in
    ``[K[PC_D_MIN], K[PC_D_MAX]]`` from the base, beyond the start tip (the
    caller picks the ranges so), and the segment is centred on its foot,
    ``2 K[PC_HALF]`` long. The set force is uniform in ``[K[PC_F_MIN], K[PC_F_MAX]]``.
    """
    prefer_wide_vectors()
    for i in range(X.shape[1]):
        if not which[i]:
            continue
        q1 = -_PI + _TWO_PI * U[i, PU_Q1]
        q2 = K[PC_Q2_MIN] + U[i, PU_Q2] * (K[PC_Q2_MAX] - K[PC_Q2_MIN])
        if U[i, PU_ELBOW] >= 0.5:
            q2 = -q2
        x, y, _vx, _vy = ee(P, math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2), 0.0, 0.0)
        phi = math.atan2(y - P[P_BY], x - P[P_BX]) + (2.0 * U[i, PU_OFFSET] - 1.0) * K[PC_SPREAD]
        nx = math.cos(phi)
        ny = math.sin(phi)
        ux = -ny
        uy = nx
        dist = K[PC_D_MIN] + U[i, PU_DIST] * (K[PC_D_MAX] - K[PC_D_MIN])
        cx = P[P_BX] + dist * nx
        cy = P[P_BY] + dist * ny
        half = K[PC_HALF]
        X[PX_Q1, i] = q1
        X[PX_Q2, i] = q2
        X[PX_QD1, i] = 0.0
        X[PX_QD2, i] = 0.0
        X[PX_STEP, i] = 0.0
        X[PX_FSET, i] = K[PC_F_MIN] + U[i, PU_FORCE] * (K[PC_F_MAX] - K[PC_F_MIN])
        X[PX_CX, i] = cx
        X[PX_CY, i] = cy
        X[PX_NX, i] = nx
        X[PX_NY, i] = ny
        W = WT[i]
        W[0, W_AX] = cx - half * ux
        W[0, W_AY] = cy - half * uy
        W[0, W_UX] = ux
        W[0, W_UY] = uy
        W[0, W_NX] = nx
        W[0, W_NY] = ny
        W[0, W_LENGTH] = 2.0 * half
        W[0, W_THICKNESS] = K[PC_THICKNESS]
        W[0, W_STIFFNESS] = K[PC_STIFFNESS]
        W[0, W_DAMPING] = K[PC_DAMPING]
        W[0, W_FRICTION] = K[PC_FRICTION]
        W[0, W_V_EPS] = K[PC_V_EPS]
        push_observe(P, X, WT, i, obs)


@nb.njit(**_OPT)
def push_step(P, K, X, WT, A, reset, U, obs, rew, trunc, force, tau):
    """One environment step of the wall-push task for every environment of the batch.

    As :func:`reach_step`, with the walls ``WT`` (B, 1, W_SIZE) (one per
    environment, written by :func:`push_reset`) acting inside the integrator,
    and ``force`` (B,) out: the normal force (N) the arm applies to its wall,
    as in the observation.
    """
    sub, h = np.int64(K[PC_SUB]), K[PC_H]
    prefer_wide_vectors()
    B = X.shape[1]
    bad = first_bad(A)
    if bad >= 0:
        return bad
    t1, t2 = clipped_torques(A, K[PC_LIM1], K[PC_LIM2])
    for i in range(B):
        W = WT[i]
        q1 = X[PX_Q1, i]
        q2 = X[PX_Q2, i]
        w1 = X[PX_QD1, i]
        w2 = X[PX_QD2, i]
        for _ in range(sub):
            q1, q2, w1, w2 = rk4(accel, P, W, q1, q2, w1, w2, t1[i], t2[i], h)
        X[PX_Q1, i] = wrap(q1)
        X[PX_Q2, i] = wrap(q2)
        X[PX_QD1, i] = w1
        X[PX_QD2, i] = w2
    c = K[PC_CTRL]
    steps = K[PC_STEPS]
    scale = K[PC_F_SCALE]
    penalty = K[PC_NO_CONTACT]
    for i in range(B):
        n = X[PX_STEP, i] + 1.0
        X[PX_STEP, i] = n
        fn = push_observe(P, X, WT, i, obs)
        miss = penalty if fn <= 0.0 else 0.0
        rew[i] = -abs(fn - X[PX_FSET, i]) / scale - miss - c * (t1[i] * t1[i] + t2[i] * t2[i])
        trunc[i] = n >= steps
        force[i] = fn
        tau[i, 0] = t1[i]
        tau[i, 1] = t2[i]
    push_reset(P, K, X, WT, reset, U, obs)
    zero_resets(reset, rew, trunc, force, tau)
    return -1


# ------------------------------------------------------------ swing-up (RealAIGym)
@nb.njit(**_INLINE)
def swingup_observe(P, K, X, i, obs):
    """Write the observation of environment ``i``; return the tip's height above the shoulder (m)."""
    s1, c1 = sincos(X[SX_Q1, i])
    s2, c2 = sincos(X[SX_Q2, i])
    _x, y, _vx, _vy = ee(P, s1, c1, s2, c2, 0.0, 0.0)
    obs[i, SO_COS1] = c1
    obs[i, SO_COS2] = c2
    obs[i, SO_SIN1] = s1
    obs[i, SO_SIN2] = s2
    obs[i, SO_QD1] = X[SX_QD1, i]
    obs[i, SO_QD2] = X[SX_QD2, i]
    return y - P[P_BY]


@nb.njit(**_OPT)
def swingup_reset(P, K, X, T, which, U, obs):
    """Reset the environments ``i`` with ``which[i]``: hanging at rest, plus the start noise from ``U[i]``.

    ``q = (-pi/2, 0) + n (2 u - 1)`` and ``qd = n (2 u - 1)`` with ``n = K[SC_NOISE]``
    (rad, rad/s; 0 by default: exactly hanging at rest). Row 0 of the trace ``T[i]``
    (if it has rows) gets the start, with zero torque.
    """
    noise = K[SC_NOISE]
    for i in range(X.shape[1]):
        if not which[i]:
            continue
        X[SX_Q1, i] = -0.5 * _PI + noise * (2.0 * U[i, SU_Q1] - 1.0)
        X[SX_Q2, i] = noise * (2.0 * U[i, SU_Q2] - 1.0)
        X[SX_QD1, i] = noise * (2.0 * U[i, SU_QD1] - 1.0)
        X[SX_QD2, i] = noise * (2.0 * U[i, SU_QD2] - 1.0)
        X[SX_STEP, i] = 0.0
        if T.shape[1] > 0:
            T[i, 0, TR_Q1] = X[SX_Q1, i]
            T[i, 0, TR_Q2] = X[SX_Q2, i]
            T[i, 0, TR_QD1] = X[SX_QD1, i]
            T[i, 0, TR_QD2] = X[SX_QD2, i]
            T[i, 0, TR_TAU1] = 0.0
            T[i, 0, TR_TAU2] = 0.0
        swingup_observe(P, K, X, i, obs)


@nb.njit(**_OPT)
def swingup_step(P, K, X, T, A, reset, U, obs, rew, trunc, height, tau):
    """One control period of the swing-up task (``sub`` RK4 steps of ``h``) for every environment.

    As :func:`reach_step`, with ``A`` (B, 1): the torque of the active joint
    ``K[SC_ACTIVE]`` (N m), clipped to ``K[SC_LIM]``; the passive joint gets 0.
    Each RK4 step's state and torque go to the episode's trace ``T`` (B, N, TR_SIZE)
    when it has rows (row ``step * sub + s + 1`` after step ``s``; ``sub = K[SC_SUB]`` steps of
    ``h = K[SC_H]``). ``height`` (B,) out: the tip's height above the shoulder (m). The reward is
    ``height / (l1 + l2) + bonus [height > line] - tau^2 dt / n_tau - |qd|^2 dt / n_vel``.
    The angles are not wrapped.
    """
    sub, h = np.int64(K[SC_SUB]), K[SC_H]
    prefer_wide_vectors()
    B = X.shape[1]
    bad = first_bad(A)
    if bad >= 0:
        return bad
    lim = K[SC_LIM]
    act = int(K[SC_ACTIVE])
    t1 = np.zeros(B)
    t2 = np.zeros(B)
    for i in range(B):
        if act == 0:
            t1[i] = clipped(A, i, 0, lim)
        else:
            t2[i] = clipped(A, i, 0, lim)
    q1 = X[SX_Q1].copy()
    q2 = X[SX_Q2].copy()
    w1 = X[SX_QD1].copy()
    w2 = X[SX_QD2].copy()
    no_walls = np.empty((0, W_SIZE))
    rec = T.shape[1] > 0
    for s in range(sub):
        free_lanes(P, no_walls, (RK4, 1, h), (q1, q2, w1, w2), (t1, t2))
        if rec:
            for i in range(B):
                k = int(X[SX_STEP, i]) * sub + s
                if reset[i] or k + 1 >= T.shape[1]:   # (stepping on past the episode's end records nothing)
                    continue
                T[i, k, TR_TAU1] = t1[i]
                T[i, k, TR_TAU2] = t2[i]
                T[i, k + 1, TR_Q1] = q1[i]
                T[i, k + 1, TR_Q2] = q2[i]
                T[i, k + 1, TR_QD1] = w1[i]
                T[i, k + 1, TR_QD2] = w2[i]
                T[i, k + 1, TR_TAU1] = t1[i]
                T[i, k + 1, TR_TAU2] = t2[i]
    steps = K[SC_STEPS]
    line = K[SC_LINE]
    reach = K[SC_REACH]
    bonus = K[SC_BONUS]
    ctau = K[SC_DT] / K[SC_TAU_NORM]
    cvel = K[SC_DT] / K[SC_VEL_NORM]
    for i in range(B):
        n = X[SX_STEP, i] + 1.0
        X[SX_STEP, i] = n
        X[SX_Q1, i] = q1[i]
        X[SX_Q2, i] = q2[i]
        X[SX_QD1, i] = w1[i]
        X[SX_QD2, i] = w2[i]
        y = swingup_observe(P, K, X, i, obs)
        u = t1[i] + t2[i]
        r = y / reach - ctau * u * u - cvel * (w1[i] * w1[i] + w2[i] * w2[i])
        if y > line:
            r += bonus
        rew[i] = r
        trunc[i] = n >= steps
        height[i] = y
        tau[i, 0] = t1[i]
        tau[i, 1] = t2[i]
    swingup_reset(P, K, X, T, reset, U, obs)
    zero_resets(reset, rew, trunc, height, tau)
    return -1
