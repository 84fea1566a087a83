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

from ..env import wall_table
from ..guard import QD_LIMIT
from . import JIT_OPTIONS
from .laws import control, reference, saturate, wall_touching
from .layout import (
    DIVERGED,
    DONE,
    HELD_TORQUE,
    HT_SIZE,
    HT_TAU1,
    HT_TAU2,
    METHODS,
    PASSIVE,
    PHASE_CHANGED,
    PL_SIZE,
    S_FC1,
    S_FC2,
    S_I1,
    S_I2,
    S_PHASE,
    S_Q1,
    S_Q2,
    S_QD1,
    S_QD2,
    S_SAT1,
    S_SAT2,
    S_SIZE,
    S_STATUS,
    S_SUBSTEPS,
    S_TAU1,
    S_TAU2,
    S_TICK_FC1,
    S_TICK_FC2,
    S_TICKED,
    WALL_PUSH,
)
from .physics import accel_at, diverged, integrate, sensed, start

__all__ = ["advance", "advance_simulator", "advance_held"]

_OPT = JIT_OPTIONS
_NO_REF = np.zeros((1, 1, 6))


@nb.njit(**_OPT)
def advance(P, PM, W, kind, C, PL, REF, S, n, k0, m, dt, t0, sub_tick, method, lim, qd_limit):
    """Run up to ``n`` steps from step index ``k0``; returns the steps run, ``S`` updated in place.

    Parameters (all trusted)
    ------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, W_SIZE) wall table.
    kind : controller kind; C : (1, nc) its constants (HELD_TORQUE: the torque to apply at every tick).
    PL : (1, PL_SIZE) the quintic plan (see :func:`twolink._kernels.laws.reference`); REF : unused table.
    S : (S_SIZE,) state in and out (the ``S_`` indices of :mod:`twolink._kernels.layout`): q, qd, tau,
        f_contact (sensed, by the arm), saturated (0/1), phase code, integral (2), substeps in effect; out:
        whether a tick ran, the status (DONE, PHASE_CHANGED, DIVERGED), the sensed force of the last tick.
    n, k0, m : steps, index of the first one, controller period in steps.
    dt, t0 : step and the simulator's start time (s); tick time ``t0 + k dt`` as in the reference.
    sub_tick : substeps the guard chose for ticks in this call.
    method : RK4 or SEMI_IMPLICIT_EULER; lim : (2,) torque limits (inf for none).
    qd_limit : joint rate beyond which the run counts as diverged (rad/s).
    """
    q1, q2, w1, w2 = S[S_Q1], S[S_Q2], S[S_QD1], S[S_QD2]
    t1, t2 = S[S_TAU1], S[S_TAU2]
    fcx, fcy = S[S_FC1], S[S_FC2]
    sat1, sat2 = S[S_SAT1], S[S_SAT2]
    phase = np.int64(S[S_PHASE])
    i1, i2 = S[S_I1], S[S_I2]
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
            t1, t2, x1, x2 = saturate(t1, t2, lim[0], lim[1])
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
    S[S_Q1], S[S_Q2], S[S_QD1], S[S_QD2] = q1, q2, w1, w2
    S[S_TAU1], S[S_TAU2] = t1, t2
    S[S_FC1], S[S_FC2] = fcx, fcy
    S[S_SAT1], S[S_SAT2] = sat1, sat2
    S[S_PHASE] = phase
    S[S_I1], S[S_I2] = i1, i2
    S[S_SUBSTEPS] = sub
    S[S_TICKED] = ticked
    S[S_TICK_FC1], S[S_TICK_FC2] = tfx, tfy
    S[S_STATUS] = status
    return done


# -------------------------------------------------------------- adapter
_INF2 = np.full(2, np.inf)
_NO_PLAN = np.zeros((1, PL_SIZE))
_NO_CONSTANTS = np.zeros((1, 1))
_walls = [None, None, None]  # arm, env, table: both are frozen, kept alive here so their ids stay unique


def _walls_for(arm, env):
    """The wall table for ``(arm, env)``, or None when a wall has friction."""
    if _walls[0] is not arm or _walls[1] is not env:
        rough = env is not None and env.friction > 0.0
        _walls[:] = [arm, env, None if rough else wall_table(arm, env)]
    return _walls[2]


def advance_simulator(sim, n: int) -> int:
    """Advance a single-arm :class:`~twolink.sim.Simulator` by up to ``n`` steps in :func:`advance`.

    Runs the steps in as many kernel calls as there are phase changes and
    returns how many it ran (0 to decline); the simulator and its controller
    are left exactly as the reference loop would leave them after those steps.
    """
    if not _covered(sim):
        return 0
    ctrl = sim.controller
    if ctrl is None:
        return _run(sim, n, PASSIVE, _NO_CONSTANTS, _NO_PLAN, 0, (0.0, 0.0), sim.arm, None)
    spec = getattr(ctrl, "kernel_spec", lambda _shape: None)(())
    if spec is None:
        return 0
    return _run(sim, n, spec.kind, spec.C, _NO_PLAN if spec.PL is None else spec.PL, spec.phase, spec.integral[0],
                sim.arm if ctrl.model is None else ctrl.model, ctrl.kernel_update)


def advance_held(sim, n: int, tau) -> int:
    """Advance a single-arm :class:`~twolink.sim.Simulator` by up to ``n`` steps under a held torque.

    For a controller whose ``torque`` returns the same ``tau`` (N m, shape (2,), before the
    torque limits) at every controller tick of these steps without computing anything: a
    user's law between its calls (:meth:`twolink.control.UserController.held_torque`). Each tick
    still latches the clipped torque and runs the stiffness guard's substeps, as the reference
    does; the controller sees each tick's sensed contact force through its ``sense`` method,
    if it has one (once, with the last tick's). Returns the steps run (0 to decline).
    """
    if not _covered(sim):
        return 0
    C = np.empty((1, HT_SIZE))
    C[0, HT_TAU1:HT_TAU2 + 1] = tau
    sense = getattr(sim.controller, "sense", None)
    return _run(sim, n, HELD_TORQUE, C, _NO_PLAN, 0, (0.0, 0.0), sim.arm, None, sense)


def _covered(sim) -> bool:
    """Whether :func:`advance` covers the simulator's integrator, batch, limits and walls."""
    limits = sim.torque_limits
    return (METHODS.get(sim.integrator) is not None and sim.q.shape == (2,)
            and (limits is None or limits.shape == (2,)) and _walls_for(sim.arm, sim.env) is not None)


def _run(sim, n, kind, C, PL, phase, integ, model, update, sense=None) -> int:
    """:func:`advance` in as many calls as there are phase changes; the state handed back through ``sim.adopt``.

    ``update(phase, integral, ticked)`` (if given) takes the controller's state after each call,
    ``sense(f_contact)`` (if given) the contact force of the last tick of each call that ticked.
    """
    arm, W, lim = sim.arm, _walls_for(sim.arm, sim.env), sim.torque_limits
    method = METHODS[sim.integrator]
    dt, t0, k = sim.dt, sim.t0, sim.steps_taken
    lim = _INF2 if lim is None else lim
    m = sim.control_steps
    S = np.empty(S_SIZE)
    S[S_Q1:S_Q2 + 1] = sim.q
    S[S_QD1:S_QD2 + 1] = sim.qd
    S[S_TAU1:S_TAU2 + 1] = sim.tau
    S[S_FC1:S_FC2 + 1] = sim.f_contact
    S[S_SAT1:S_SAT2 + 1] = sim.saturated
    S[S_PHASE] = phase
    S[S_I1:S_I2 + 1] = integ
    S[S_SUBSTEPS] = sim.substeps
    S[S_TICK_FC1:S_TICK_FC2 + 1] = 0.0
    total = 0
    while total < n:
        k0 = k + total
        left = n - total
        if -k0 % m < left:  # a controller tick comes in this call: the reference's guard runs there
            try:
                sub_tick = sim.check()
            except ValueError:
                break  # the reference raises it at that tick
        else:
            sub_tick = sim.substeps
        S[S_TICKED] = 0.0
        done = advance(arm.packed, model.packed, W, kind, C, PL, _NO_REF, S, left, k0, m, dt, t0, sub_tick,
                       method, lim, QD_LIMIT)
        if done:
            ticked = bool(S[S_TICKED])
            sim.adopt(S[S_Q1:S_Q2 + 1], S[S_QD1:S_QD2 + 1], done,
                      tau=S[S_TAU1:S_TAU2 + 1] if ticked else None,
                      saturated=S[S_SAT1:S_SAT2 + 1] != 0.0 if ticked else None,
                      substeps=int(S[S_SUBSTEPS]) if ticked else None,
                      f_contact=S[S_FC1:S_FC2 + 1] if W.shape[0] else np.zeros(2))
            total += done
            if update is not None:
                update(int(S[S_PHASE]), S[S_I1:S_I2 + 1], ticked)
            if sense is not None and ticked:
                sense(S[S_TICK_FC1:S_TICK_FC2 + 1].copy())
        if S[S_STATUS] != PHASE_CHANGED:
            break
    return total
