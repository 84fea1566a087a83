"""Compiled chunks of :meth:`twolink.sim.Simulator.step` for one arm.

Importing this module registers chunk steppers with
:func:`twolink.sim.register_step_path`. The interactive lab calls
``Simulator.step(k)`` with ``k`` of a few steps many times per frame and edits
the controller between calls (new targets, gains, rest point, drag point), so
a stepper reads the simulator and its controller afresh at every call, runs
the steps in numba and writes everything back: the state, the latched torque
and its saturation, the substeps, the sensed contact force, the controller's
phase and its integral term. Nothing is cached except by object identity of
immutable things (the quintic plans, the arm and the environment).

The per-step law of every controller is the one of its ``torque`` method,
from :mod:`twolink._kernels.laws` (the same code as the whole-run loops of
:mod:`twolink._kernels.sim`); results equal the numpy reference loop to
rounding (tests/test_step_paths.py checks 1e-12).

The kernel stops early, and the reference loop takes the remaining steps,

* after a controller tick that changed the phase (the wrapper then writes
  the new phase back and runs the stiffness guard for it before going on),
* before a step that diverges, with the controller's state from before that
  step's tick, so that the reference redoes the step and raises
  :class:`twolink.SimulationError` itself.

A stepper declines (returns 0) for what it does not cover: batches, the
dop853 integrator, walls with friction (the reference picks substeps per
tick from the measured force), plans other than quintics, gains that do not
broadcast to one arm, or a guard that refuses the gains (the reference then
raises its ValueError at the right tick).

Covered: passive (``None``), :class:`~twolink.control.ComputedTorque` (move
and hold), :class:`~twolink.control.PDGravity` (step or quintic reference),
:class:`~twolink.control.Impedance` (spring, move, drag),
:class:`~twolink.control.WallPush` (move, approach, push; the walls of the
Env as contacts) and :class:`~twolink.control.KinematicFollower` (plain
Python: its state depends only on time, so a chunk needs one evaluation).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from .laws import COMPUTED_TORQUE, IMPEDANCE, PASSIVE, PD_GRAVITY, WALL_PUSH, control, saturate
from .physics import RK4, SEMI_IMPLICIT_EULER, accel_at, diverged, integrate, sensed, start
from .sim import _plan_table, _wall_table

_OPT = JIT_OPTIONS

# Layout of the state vector S (float64) shared with the wrappers.
_Q, _QD, _TAU, _FC, _SAT = 0, 2, 4, 6, 8
_PHASE, _INTEG, _SUB, _TICKED, _STATUS = 10, 11, 13, 14, 15
S_SIZE = 16
DONE, PHASE_CHANGED, DIVERGED = 0, 1, 2

_NO_REF = np.zeros((1, 1, 6))


@nb.njit(**_OPT)
def advance(P, PM, W, kind, C, PL, REF, S, n, k0, m, dt, t0, sub_tick, method, lim, qd_limit):
    """Run up to ``n`` steps from step index ``k0``; returns the steps run, ``S`` updated in place.

    Parameters (all trusted)
    ------------------------
    P, PM : (9,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, 12) wall table (see :mod:`twolink._kernels.physics`).
    kind : controller kind; C : (1, nc) its constants (both in :mod:`twolink._kernels.laws`).
    PL : (1, 19) the quintic plan (see :func:`twolink._kernels.laws.reference`); REF : unused table.
    S : (16,) state in and out: q, qd, tau, f_contact (sensed, by the arm), saturated (0/1), phase code,
        integral (2), substeps in effect, out: whether a tick ran, the status (DONE, PHASE_CHANGED, DIVERGED).
    n, k0, m : steps, index of the first one, controller period in steps.
    dt, t0 : step and the simulator's start time (s); tick time ``t0 + k dt`` as in the reference.
    sub_tick : substeps the guard chose for ticks in this call.
    method : RK4 or SEMI_IMPLICIT_EULER; lim : (2,) torque limits (inf for none).
    qd_limit : joint rate beyond which the run counts as diverged (rad/s).
    """
    q1, q2, w1, w2 = S[0], S[1], S[2], S[3]
    t1, t2 = S[4], S[5]
    fcx, fcy = S[6], S[7]
    sat1, sat2 = S[8], S[9]
    phase = np.int64(S[10])
    i1, i2 = S[11], S[12]
    sub = np.int64(S[13])
    ticked = S[14]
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
            else:  # (the check keeps the law's tables, and their refcounts, off the passive path)
                t1, t2, phase, i1, i2 = control(kind, PM, C, REF, PL, 0, 0, t0 + k * dt, q1, q2, w1, w2, s1, c1,
                                                s2, c2, fcx, fcy, phase, i1, i2, cdt)
            t1, t2, x1, x2 = saturate(t1, t2, lim)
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
        q1, q2, w1, w2 = n1, n2, u1, u2
        done += 1
        if phase != old_phase:
            status = PHASE_CHANGED
            break
    if done > 0 and W.shape[0] > 0:
        fcx, fcy = sensed(P, W, q1, q2, w1, w2)
    S[0], S[1], S[2], S[3] = q1, q2, w1, w2
    S[4], S[5] = t1, t2
    S[6], S[7] = fcx, fcy
    S[8], S[9] = sat1, sat2
    S[10] = phase
    S[11], S[12] = i1, i2
    S[13] = sub
    S[14] = ticked
    S[15] = status
    return done


# -------------------------------------------------------------- wrappers
_METHODS = {"rk4": RK4, "semi-implicit-euler": SEMI_IMPLICIT_EULER}
_INF2 = np.full(2, np.inf)


class _Identity:
    """A one-entry cache keyed by object identity (it keeps the object alive, so its id cannot be reused)."""

    __slots__ = ("obj", "value")

    def __init__(self):
        self.obj = self.value = None

    def get(self, obj, make):
        if obj is not self.obj:
            self.value = make(obj)
            self.obj = obj
        return self.value


_plans = _Identity()
_walls = [None, None, None]  # arm, env, table: both are frozen, kept alive here so their ids stay unique


def _walls_for(arm, env):
    """The wall table for ``(arm, env)``, or None when a wall has friction."""
    if _walls[0] is not arm or _walls[1] is not env:
        rough = env is not None and any(w.friction > 0.0 for w in env.walls)
        _walls[:] = [arm, env, None if rough else _wall_table(arm, env)]
    return _walls[2]


def _plan_row(plan):
    """The quintic of one arm for :func:`twolink._kernels.laws.reference`, shape (1, 19), or None."""
    if getattr(plan, "coeffs", None) is None or plan.coeffs.shape != (6, 2) or plan.t0.shape or plan.duration.shape:
        return None
    return _plan_table(plan, 1, ())


def _pair(x):
    """A gain as two floats (per joint), or None if it is not one scalar or one per joint."""
    a = np.asarray(x, dtype=float)
    if a.shape == () or a.shape == (1,):
        v = float(a.reshape(()))
        return v, v
    if a.shape == (2,):
        return float(a[0]), float(a[1])
    return None


def _mat(x):
    a = np.asarray(x, dtype=float)
    return None if a.shape != (2, 2) else a.ravel().tolist()


def _point(x):
    a = None if x is None else np.asarray(x, dtype=float)
    return None if a is None or a.shape != (2,) else a.tolist()


def _chunks(sim, n, kind, C, PL, phase, integ, phases, on_phase):
    """Run ``advance`` over ``n`` steps in as many calls as there are phase changes; returns the steps run.

    ``phase`` (code) and ``integ`` (two floats) are the controller's state;
    ``phases`` maps codes to names; ``on_phase(code, S)`` writes the
    controller's state back after each call.
    """
    from .. import sim as _sim

    method = _METHODS.get(sim.integrator)
    if method is None or (sim._limits is not None and sim._limits.shape != (2,)):
        return 0
    arm = sim.arm
    W = _walls_for(arm, sim.env)
    if W is None:
        return 0
    ctrl = sim.controller
    model = arm if ctrl is None or ctrl.model is None else ctrl.model
    lim = _INF2 if sim._limits is None else sim._limits
    S = np.empty(S_SIZE)
    S[0:2] = sim.q
    S[2:4] = sim.qd
    S[4:6] = sim.tau
    S[6:8] = sim.f_contact
    S[8:10] = sim.saturated
    S[10] = phase
    S[11], S[12] = integ
    S[13] = sim.substeps
    m = sim._m
    total = 0
    while total < n:
        k0 = sim._k
        left = n - total
        if -k0 % m < left:  # a controller tick comes in this call: the reference's guard runs there
            try:
                _sim.check_control_rate(_sim.control_rate(arm, ctrl), sim.control_dt)
                sub_tick = sim._auto_substeps()
            except ValueError:
                break  # the reference raises it at that tick
        else:
            sub_tick = sim.substeps
        S[14] = 0.0
        done = advance(arm._pa, model._pa, W, kind, C, PL, _NO_REF, S, left, k0, m, sim.dt, sim.t0, sub_tick,
                       method, lim, _sim._QD_LIMIT)
        if done:
            sim.q = S[0:2].copy()
            sim.qd = S[2:4].copy()
            if S[14]:
                sim.tau = S[4:6].copy()
                sim.saturated = S[8:10] != 0.0
                sim.substeps = int(S[13])
            sim.f_contact = S[6:8].copy() if W.shape[0] else np.zeros(2)
            sim._k = k0 + done
            total += done
            if on_phase is not None:
                on_phase(int(S[10]), S)
            if ctrl is not None:
                ctrl.phase = phases[int(S[10])]
        if S[15] != PHASE_CHANGED:
            break
    return total


# Each stepper reads the controller as its torque() method would, at every call.
def _passive(sim, n):
    return _chunks(sim, n, PASSIVE, _NO_CONSTANTS, _NO_PLAN, 0, (0.0, 0.0), None, None)


_NO_PLAN = np.zeros((1, 19))
_NO_CONSTANTS = np.zeros((1, 1))


def _row(values):
    """Controller constants as the (1, nc) table the kernel takes."""
    return np.array([values], dtype=float)
_HOLD_PHASES = ("move", "hold")


def _computed_torque(sim, n):
    ctrl = sim.controller
    if ctrl.plan is None or ctrl.phase not in _HOLD_PHASES:
        return 0
    PL = _plans.get(ctrl.plan, _plan_row)
    kp, kd, ki = _pair(ctrl.kp), _pair(ctrl.kd), _pair(ctrl.ki)
    integ = _pair(ctrl.integral)
    if PL is None or kp is None or kd is None or ki is None or integ is None:
        return 0
    any_ki = ki[0] != 0.0 or ki[1] != 0.0  # np.any(ki) for one arm
    C = _row([kp[0], kp[1], kd[0], kd[1], ki[0], ki[1], 1.0 if any_ki else 0.0, float(PL[0, 18])])

    def write(code, S):
        if any_ki and S[14]:
            ctrl.integral = S[11:13].copy()

    return _chunks(sim, n, COMPUTED_TORQUE, C, PL, _HOLD_PHASES.index(ctrl.phase), integ, _HOLD_PHASES, write)


def _pd_gravity(sim, n):
    ctrl = sim.controller
    if ctrl.phase not in _HOLD_PHASES or ctrl.kd is None:
        return 0
    kp, kd = _pair(ctrl.kp), _pair(ctrl.kd)
    if kp is None or kd is None:
        return 0
    if ctrl.plan is None:
        PL, qg = _NO_PLAN, _point(ctrl.q_goal)
        if qg is None:
            return 0
        C = _row([kp[0], kp[1], kd[0], kd[1], 0.0, qg[0], qg[1], math.inf])
    else:
        PL = _plans.get(ctrl.plan, _plan_row)
        if PL is None:
            return 0
        C = _row([kp[0], kp[1], kd[0], kd[1], 1.0, 0.0, 0.0, float(PL[0, 18])])
    return _chunks(sim, n, PD_GRAVITY, C, PL, _HOLD_PHASES.index(ctrl.phase), (0.0, 0.0), _HOLD_PHASES, None)


_IMPEDANCE_PHASES = ("spring", "move", "drag")


def _impedance(sim, n):
    ctrl = sim.controller
    if ctrl.phase not in _IMPEDANCE_PHASES:
        return 0
    K, B, rest = _mat(ctrl.K), _mat(ctrl.B), _point(ctrl.rest)
    dK, dB = _mat(ctrl.drag_K), _mat(ctrl.drag_B)
    if K is None or B is None or rest is None or dK is None or dB is None:
        return 0
    target = (0.0, 0.0)
    if ctrl.phase == "drag":
        target = _point(ctrl.drag_target)
        if target is None:
            return 0
    PL, kp, kd, release = _NO_PLAN, (0.0, 0.0), (0.0, 0.0), math.inf
    if ctrl.phase == "move":
        PL = None if ctrl.plan is None else _plans.get(ctrl.plan, _plan_row)
        kp, kd = _pair(ctrl.kp), _pair(ctrl.kd)
        if PL is None or kp is None or kd is None or ctrl.release_at is None:
            return 0
        release = float(ctrl.release_at)
    C = _row(K + B + rest + dK + dB + list(target)
             + [1.0 if ctrl.gravity_compensation else 0.0, kp[0], kp[1], kd[0], kd[1], release])
    return _chunks(sim, n, IMPEDANCE, C, PL, _IMPEDANCE_PHASES.index(ctrl.phase), (0.0, 0.0), _IMPEDANCE_PHASES,
                   None)


_WALL_PHASES = ("move", "approach", "push")


def _wall_push(sim, n):
    ctrl = sim.controller
    if ctrl.phase not in _WALL_PHASES or getattr(ctrl, "contact", None) is None or ctrl.plan is None:
        return 0
    PL = _plans.get(ctrl.plan, _plan_row)
    integ = np.asarray(ctrl.integral, dtype=float)
    if PL is None or integ.shape != () or np.shape(ctrl.kp) or np.shape(ctrl.kd):
        return 0
    c, nrm, u = ctrl.contact, ctrl.normal, ctrl.tangent
    kp, kd = float(ctrl.kp), float(ctrl.kd)
    C = _row([ctrl.force, ctrl.kf, ctrl.ki, ctrl.bn, ctrl.kt, ctrl.bt, ctrl.threshold, c[0], c[1], nrm[0], nrm[1],
              u[0], u[1], kp, kp, kd, kd, ctrl.approach_speed, float(PL[0, 18])])
    start = _WALL_PHASES.index(ctrl.phase)

    def write(code, S):
        # The reference keeps the integral as a numpy scalar; it starts (at zero) on entering the push.
        if code == 2 and S[14]:
            ctrl.integral = np.float64(S[11])

    return _chunks(sim, n, WALL_PUSH, C, PL, start, (float(integ), 0.0), _WALL_PHASES, write)


def _kinematic(sim, n):
    """KinematicFollower: the state after a step depends only on the time, so run the chunk's last step."""
    ctrl, arm, dt = sim.controller, sim.arm, sim.dt
    k0 = sim._k
    first = ctrl.advance(arm, sim.t0 + k0 * dt, sim.q, sim.qd, dt)
    if not _ok(first):
        return 0  # the reference redoes this step and raises (advance changed nothing while moving)
    q, qd = first if n == 1 else ctrl.advance(arm, sim.t0 + (k0 + n - 1) * dt, sim.q, sim.qd, dt)
    # While moving the rate is the same at every step, and q lies between q_start and q_goal: checking the
    # chunk's first and last steps covers the ones in between.
    if not _ok((q, qd)):
        return 0
    if -k0 % sim._m < n:
        sim.substeps = 1
        sim.tau = np.zeros(2)
        sim.saturated = np.zeros(2, dtype=bool)
    sim.q, sim.qd = np.array(q, dtype=float), np.array(qd, dtype=float)
    sim._k = k0 + n
    sim.f_contact = sim._sense()
    return n


def _ok(state):
    from .. import sim as _sim

    q, qd = (np.asarray(x, dtype=float) for x in state)
    return q.shape == (2,) and qd.shape == (2,) and bool(np.all(np.isfinite(q)) and np.all(np.isfinite(qd))
                                                         and np.max(np.abs(qd)) <= _sim._QD_LIMIT)


def _register():
    from .. import sim as _sim
    from ..control import ComputedTorque, Impedance, KinematicFollower, PDGravity, WallPush

    _sim.register_step_path(None, _passive)
    _sim.register_step_path(ComputedTorque, _computed_torque)
    _sim.register_step_path(PDGravity, _pd_gravity)
    _sim.register_step_path(Impedance, _impedance)
    _sim.register_step_path(WallPush, _wall_push)
    _sim.register_step_path(KinematicFollower, _kinematic)


_register()
