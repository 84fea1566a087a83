"""Compiled chunks of :meth:`twolink.sim.Simulator.step` for one arm.

:meth:`Simulator.step <twolink.sim.Simulator.step>` hands its steps to
:func:`advance_simulator`. The interactive lab calls ``Simulator.step(k)``
with ``k`` of a few steps many times per frame and edits the controller
between calls (new targets, gains, rest point, drag point), so the adapter
asks the controller for its numbers (``kernel_spec``) afresh at every call,
runs the steps in numba (:func:`advance`) and hands everything back: the
state, the latched torque and its saturation, the substeps and the sensed
contact force through :meth:`Simulator.adopt <twolink.sim.Simulator.adopt>`,
the phase and the integral term through the controller's ``kernel_update``.

The per-step law of every controller is the one of its ``torque`` method,
from :mod:`twolink._kernels.laws` (the same code as the whole-run loop of
:mod:`twolink._kernels.sim`); results equal the numpy reference loop to
rounding (tests/test_step_paths.py checks 1e-12).

A controller whose law cannot be compiled but which holds its torque between
calls (a user's law at its own period, ``UserController.held_torque``) gets
the steps between those calls from :func:`advance_held`: the same kernel with
the kind ``HELD_TORQUE``, whose tick applies the held torque.

The kernel stops early, and the reference loop takes the remaining steps,

* after a controller tick that changed the phase (the adapter then hands
  the new phase back and runs the stiffness guard for it before going on),
* before a step that diverges, with the controller's state from before that
  step's tick, so that the reference redoes the step and raises
  :class:`twolink.SimulationError` itself.

The adapter declines (returns 0) for what it does not cover: batches, the
dop853 integrator, walls with friction (the reference picks substeps per
tick from the measured force), controllers without a ``kernel_spec``, or a
guard that refuses the gains (the reference then raises its ValueError at
the right tick).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from .laws import control, reference, saturate, wall_touching
from .layout import (
    DIVERGED,
    DONE,
    HELD_TORQUE,
    HT_TAU1,
    HT_TAU2,
    PASSIVE,
    PHASE_CHANGED,
    R_DT,
    R_K0,
    R_KIND,
    R_LIM1,
    R_LIM2,
    R_M,
    R_METHOD,
    R_N,
    R_QD_LIMIT,
    R_SUBSTEPS,
    R_T0,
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
from .physics import accel_at, diverged, integrate, sensed, start

__all__ = ["advance"]

_OPT = JIT_OPTIONS


@nb.njit(**_OPT)
def advance(P, PM, W, C, REF, PL, R, S):
    """Run up to ``R[R_N]`` steps from step index ``R[R_K0]``; returns the steps run, ``S`` updated in place.

    Parameters (all trusted; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, W_SIZE) wall table.
    C : (1, nc) the constants of the kind ``R[R_KIND]`` (HELD_TORQUE: the torque to apply at every tick).
    REF : unused table; PL : (1, PL_SIZE) the quintic plan (see :func:`twolink._kernels.laws.reference`).
    R : (R_SIZE,) the settings: kind, integrator, steps, first step index, period in steps, the substeps
        the guard chose for ticks in this call, step and the simulator's start time (s; tick time
        ``t0 + k dt`` as in the reference), divergence limit, torque limits (inf for none).
    S : (S_SIZE,) one arm's state in and out: the ``X_`` rows (q, qd, tau, f_contact sensed by the arm,
        saturated 0/1, integral), the phase code and the substeps in effect; out: whether a tick ran,
        the status (DONE, PHASE_CHANGED, DIVERGED), the sensed force of the last tick.
    """
    kind, method = np.int64(R[R_KIND]), np.int64(R[R_METHOD])
    n, k0, m, sub_tick = np.int64(R[R_N]), np.int64(R[R_K0]), np.int64(R[R_M]), np.int64(R[R_SUBSTEPS])
    dt, t0, qd_limit, lim1, lim2 = R[R_DT], R[R_T0], R[R_QD_LIMIT], R[R_LIM1], R[R_LIM2]
    q1, q2, w1, w2 = S[X_Q1], S[X_Q2], S[X_QD1], S[X_QD2]
    t1, t2 = S[X_TAU1], S[X_TAU2]
    fcx, fcy = S[X_FC1], S[X_FC2]
    sat1, sat2 = S[X_SAT1], S[X_SAT2]
    phase = np.int64(S[S_PHASE])
    i1, i2 = S[X_I1], S[X_I2]
    sub = np.int64(S[S_SUBSTEPS])
    ticked = S[S_TICKED]
    tfx, tfy = S[S_TICK_FC1], S[S_TICK_FC2]
    status = DONE
    cdt = m * dt
    done = 0
    for j in range(n):
        k = k0 + j
        # What a diverging step must leave untouched (the reference redoes its tick).
        b_t1, b_t2, b_s1, b_s2, b_ph, b_i1, b_i2, b_sub = t1, t2, sat1, sat2, phase, i1, i2, sub
        old_phase = phase
        tick = k % m == 0
        s1, c1, s2, c2, fx, fy = start(P, W, q1, q2, w1, w2)
        if j > 0 and W.shape[0] > 0:
            # The force the arm senses at the state the last step reached (the first step uses the
            # caller's, which is the reference's, even if the walls changed since).
            fcx = -fx
            fcy = -fy
        if tick:
            sub = sub_tick
            if kind == PASSIVE:
                t1 = 0.0
                t2 = 0.0
            elif kind == HELD_TORQUE:
                t1 = C[0, HT_TAU1]
                t2 = C[0, HT_TAU2]
            else:  # (the check keeps the law's tables, and their refcounts, off the passive path)
                touching = kind == WALL_PUSH and wall_touching(C, 0, fcx, fcy)
                t1, t2, phase, i1, i2 = control(kind, reference, PM, C, REF, PL, 0, 0, t0 + k * dt, q1, q2, w1, w2,
                                                s1, c1, s2, c2, fcx, fcy, phase, i1, i2, cdt, touching)
            t1, t2, x1, x2 = saturate(t1, t2, lim1, lim2)
            sat1 = 1.0 if x1 else 0.0
            sat2 = 1.0 if x2 else 0.0
        a1, b1 = accel_at(P, W, s1, c1, s2, c2, w1, w2, t1, t2, fx, fy)
        n1, n2, u1, u2 = integrate(P, W, method, sub, dt / sub, q1, q2, w1, w2, t1, t2, a1, b1)
        if diverged(n1, n2, u1, u2, qd_limit):
            t1, t2, sat1, sat2, phase, i1, i2, sub = b_t1, b_t2, b_s1, b_s2, b_ph, b_i1, b_i2, b_sub
            status = DIVERGED
            break
        if tick:
            ticked = 1.0
            tfx = fcx
            tfy = fcy
        q1, q2, w1, w2 = n1, n2, u1, u2
        done += 1
        if phase != old_phase:
            status = PHASE_CHANGED
            break
    if done > 0 and W.shape[0] > 0:
        fcx, fcy = sensed(P, W, q1, q2, w1, w2)
    S[X_Q1], S[X_Q2], S[X_QD1], S[X_QD2] = q1, q2, w1, w2
    S[X_TAU1], S[X_TAU2] = t1, t2
    S[X_FC1], S[X_FC2] = fcx, fcy
    S[X_SAT1], S[X_SAT2] = sat1, sat2
    S[S_PHASE] = phase
    S[X_I1], S[X_I2] = i1, i2
    S[S_SUBSTEPS] = sub
    S[S_TICKED] = ticked
    S[S_TICK_FC1], S[S_TICK_FC2] = tfx, tfy
    S[S_STATUS] = status
    return done
