"""Compiled whole-simulation loops for :func:`twolink.simulate`.

Importing this module registers the loops with
:func:`twolink.sim.register_fast_path`. Each loop runs the whole run inside
numba: no Python object is touched per step. They reproduce the numpy
reference loop of :func:`twolink.simulate` step for step (zero-order-hold
torque, controller period, substeps, saturation, contact forces inside the
integrator, the sensed contact force after each step) and agree with it to
rounding error; tests/test_kernels.py checks that to 1e-12.

A fast path declines (returns None, and the reference runs) for what it does
not cover: the dop853 integrator, kinematic controllers, controller phases
other than the ones below, and any run that diverges, so that the reference
raises its own :class:`twolink.SimulationError`.

Covered controllers:

* ``None`` (passive arm), with or without walls;
* :class:`~twolink.control.Impedance` in its spring phase (no location mode,
  no drag), scalar or matrix and per-batch gains;
* :class:`~twolink.control.ComputedTorque`: a quintic plan is evaluated
  inside the loop, any other plan at every controller tick in numpy first
  (it depends only on the start state);
* :class:`~twolink.control.WallPush` on a single arm (its phase switches are
  global over a batch).

The controller laws are those of :mod:`twolink._kernels.laws` and the
physics that of :mod:`twolink._kernels.physics`, shared with the lab's
stepper (:mod:`twolink._kernels.step`). The batch loop runs arm by arm
(state in registers, time inner), writing the time-first arrays the Result
wants.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from .laws import COMPUTED_TORQUE, IMPEDANCE, N_CONSTANTS, PASSIVE, WALL_PUSH, control, saturate
from .physics import RK4, SEMI_IMPLICIT_EULER, accel_at, contact, diverged, integrate, start

_OPT = JIT_OPTIONS
_contact = contact  # the name tests/test_kernels.py checks the contact law under


@nb.njit(**_OPT)
def run(P, PM, W, kind, C, REF, PL, n, dt, m, substeps, method, lim, t0, qd_limit, Q, QD, TAU, FC, SAT, EV):
    """Simulate every arm of the batch; returns 0, or 1 if a run diverged.

    Parameters (all trusted)
    ------------------------
    P, PM : (9,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, 12) wall table (see :mod:`twolink._kernels.physics`).
    kind : controller kind; C : (B, nc) per-arm controller constants (both in :mod:`twolink._kernels.laws`).
    REF : (n_ticks, B, 6) reference q_d, qd_d, qdd_d per controller tick (computed torque / wall push),
        used when ``PL`` has no rows; PL : (B, 19) the quintic plan (see :func:`~twolink._kernels.laws.reference`).
    n, dt, m, substeps, method : steps, step (s), controller period in steps, substeps, integrator.
    lim : (2,) torque limits (inf for none).
    t0 : start time (s).
    qd_limit : joint rate beyond which a run counts as diverged (rad/s).
    Q, QD, TAU, FC : (n + 1, B, 2) outputs; SAT (n + 1, B, 2) bool.
    EV : (4,) int64 out: step index of the switch into phase 1 and 2 (-1 if none; as in the reference,
        a switch at the last row is not an event), and in ``EV[3]`` the last arm's final phase.
    """
    B = Q.shape[1]
    h = dt / substeps
    cdt = m * dt
    for b in range(B):
        q1, q2 = Q[0, b, 0], Q[0, b, 1]
        w1, w2 = QD[0, b, 0], QD[0, b, 1]
        t1 = 0.0
        t2 = 0.0
        integ1 = 0.0
        integ2 = 0.0
        phase = 0
        for k in range(n + 1):
            # Sines, cosines and contact of this state once, for the sensed force, the law and RK4's first stage.
            s1, c1, s2, c2, fx, fy = start(P, W, q1, q2, w1, w2)
            fcx = -fx
            fcy = -fy
            Q[k, b, 0] = q1
            Q[k, b, 1] = q2
            QD[k, b, 0] = w1
            QD[k, b, 1] = w2
            FC[k, b, 0] = fcx
            FC[k, b, 1] = fcy
            if k % m == 0:
                if kind != PASSIVE:  # (the check keeps the law's tables, and their refcounts, off this path)
                    t1, t2, new_phase, integ1, integ2 = control(kind, PM, C, REF, PL, k // m, b, t0 + k * dt, q1,
                                                                q2, w1, w2, s1, c1, s2, c2, fcx, fcy, phase,
                                                                integ1, integ2, cdt)
                    if k < n:
                        for p in range(phase + 1, new_phase + 1):
                            EV[p - 1] = k
                    phase = new_phase
                t1, t2, SAT[k, b, 0], SAT[k, b, 1] = saturate(t1, t2, lim)
            else:
                SAT[k, b, 0] = SAT[k - 1, b, 0]
                SAT[k, b, 1] = SAT[k - 1, b, 1]
            TAU[k, b, 0] = t1
            TAU[k, b, 1] = t2
            if k == n:
                break
            a1, b1 = accel_at(P, W, s1, c1, s2, c2, w1, w2, t1, t2, fx, fy)
            q1, q2, w1, w2 = integrate(P, W, method, substeps, h, q1, q2, w1, w2, t1, t2, a1, b1)
            if diverged(q1, q2, w1, w2, qd_limit):
                return 1
        EV[3] = phase
    return 0


# -------------------------------------------------------------- wrappers
def _wall_table(arm, env):
    from .. import sim as _sim

    if env is None or not env.walls:
        return np.zeros((0, 12))
    rows = []
    for w in env.walls:
        a, u = np.asarray(w.a, dtype=float), w.tangent
        nrm = w.normal(arm.base)
        rows.append([a[0], a[1], u[0], u[1], nrm[0], nrm[1], w.length, w.thickness, w.stiffness, w.damping,
                     w.friction, _sim._V_EPS])
    return np.array(rows, dtype=float)


def _batch(a, shape):
    return np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), shape))


def _impedance_constants(ctrl, B, bshape):
    """Spring phase only: the drag and move columns stay zero (release_at inf)."""
    if ctrl.phase != "spring" or ctrl.location is not None:
        return None
    C = np.zeros((B, N_CONSTANTS[IMPEDANCE]))
    C[:, 0:4] = np.broadcast_to(ctrl.K, bshape + (2, 2)).reshape(B, 4)
    C[:, 4:8] = np.broadcast_to(ctrl.B, bshape + (2, 2)).reshape(B, 4)
    C[:, 8:10] = np.broadcast_to(ctrl.rest, bshape + (2,)).reshape(B, 2)
    C[:, 20] = 1.0 if ctrl.gravity_compensation else 0.0
    C[:, 25] = math.inf
    return C


def _plan_samples(plan, n, m, dt, t0, bshape):
    """Plan position, rate and acceleration at every controller tick, shape (n_ticks, B, 6)."""
    k = np.arange(0, n + 1, m)
    t = t0 + k * dt
    pos, vel, acc = plan.eval(t.reshape((-1,) + (1,) * len(bshape)))
    full = (len(k),) + bshape + (2,)
    ref = np.concatenate([np.broadcast_to(pos, full), np.broadcast_to(vel, full), np.broadcast_to(acc, full)],
                         axis=-1)
    return np.ascontiguousarray(ref.reshape(len(k), -1, 6))


def _plan_table(plan, B, bshape):
    """The quintic's numbers per arm for :func:`~twolink._kernels.laws.reference`, or None for other plans.

    Shape (B, 19): c0..c5 of joint 1, c0..c5 of joint 2, duration T, t0, end (2), end rate times T (2), t_end.
    (The lab builds one for every new plan, so this stays a handful of numpy calls.)
    """
    from ..trajectory import Polynomial

    if type(plan) is not Polynomial or plan.coeffs.shape[-2] != 6:
        return None
    out = np.empty(bshape + (19,))
    out[..., 0:6] = plan.coeffs[..., 0]
    out[..., 6:12] = plan.coeffs[..., 1]
    out[..., 12] = plan.duration
    out[..., 13] = plan.t0
    out[..., 14:16] = plan.end
    out[..., 16:18] = plan._vend
    out[..., 18] = plan.t_end
    return out.reshape(B, 19)


def _computed_torque_constants(ctrl, B, bshape):
    if ctrl.plan is None:
        return None
    cols = [np.broadcast_to(g, bshape + (2,)).reshape(B, 2) for g in (ctrl.kp, ctrl.kd, ctrl.ki)]
    any_ki = np.full((B, 1), 1.0 if np.any(ctrl.ki) else 0.0)
    t_end = np.full((B, 1), float(np.max(ctrl.plan.t_end)))  # the phase switch is global over a batch
    return np.ascontiguousarray(np.concatenate(cols + [any_ki, t_end], axis=1))


def _wall_push_constants(ctrl, B):
    if B != 1 or ctrl.phase != "move" or ctrl.plan is None:
        return None
    kp = np.broadcast_to(np.asarray(ctrl.kp, dtype=float), (2,))
    kd = np.broadcast_to(np.asarray(ctrl.kd, dtype=float), (2,))
    row = [ctrl.force, ctrl.kf, ctrl.ki, ctrl.bn, ctrl.kt, ctrl.bt, ctrl.threshold,
           ctrl.contact[0], ctrl.contact[1], ctrl.normal[0], ctrl.normal[1], ctrl.tangent[0], ctrl.tangent[1],
           kp[0], kp[1], kd[0], kd[1], ctrl.approach_speed, float(np.max(ctrl.plan.t_end))]
    return np.array([row], dtype=float)


def _fast_path(kind):
    def fn(arm, controller, q0, qd0, n_steps, dt, integrator, env, control_steps, torque_limits, substeps):
        from .. import sim as _sim

        if integrator == "rk4":
            method = RK4
        elif integrator == "semi-implicit-euler":
            method = SEMI_IMPLICIT_EULER
        else:
            return None
        q0 = np.asarray(q0, dtype=float)
        bshape = q0.shape[:-1]
        B = int(np.prod(bshape)) if bshape else 1
        model = arm if controller is None or controller.model is None else controller.model
        REF = np.zeros((1, 1, 6))
        if kind == PASSIVE:
            C = np.zeros((B, 1))
        elif kind == IMPEDANCE:
            C = _impedance_constants(controller, B, bshape)
        elif kind == COMPUTED_TORQUE:
            C = _computed_torque_constants(controller, B, bshape)
        else:
            C = _wall_push_constants(controller, B)
        if C is None:
            return None
        t0 = _start_time(controller)
        PL = np.zeros((0, 19))
        if kind in (COMPUTED_TORQUE, WALL_PUSH):
            PL = _plan_table(controller.plan, B, bshape)
            if PL is None:
                PL = np.zeros((0, 19))
                REF = _plan_samples(controller.plan, n_steps, control_steps, dt, t0, bshape)
        if substeps is None:
            # The reference's guard: only contact stiffness sets substeps (the torque is held over dt).
            substeps = _sim.Simulator(arm, None, q0, qd0, dt=dt, integrator=integrator, env=env)._auto_substeps()
        lim = np.full(2, np.inf) if torque_limits is None else np.broadcast_to(
            np.asarray(torque_limits, dtype=float), (2,)).copy()
        shape = (n_steps + 1, B, 2)
        Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
        SAT = np.zeros(shape, dtype=np.bool_)
        Q[0] = q0.reshape(B, 2)
        QD[0] = np.broadcast_to(np.asarray(qd0, dtype=float), q0.shape).reshape(B, 2)
        EV = np.full(4, -1, dtype=np.int64)
        status = run(arm._pa, model._pa, _wall_table(arm, env), kind, C, REF, PL, n_steps, float(dt),
                     int(control_steps), int(substeps), method, lim, float(t0), float(_sim._QD_LIMIT),
                     Q, QD, TAU, FC, SAT, EV)
        if status != 0:
            return None  # diverged: let the reference run raise SimulationError
        out_shape = (n_steps + 1,) + bshape + (2,)
        events = []
        if kind == COMPUTED_TORQUE:
            if EV[0] >= 0:
                events.append((float(t0 + (EV[0] + 1) * dt), "hold"))
            controller.phase = "hold" if EV[3] >= 1 else controller.phase
        elif kind == WALL_PUSH:
            for i, name in ((0, "approach"), (1, "push")):
                if EV[i] >= 0:
                    events.append((float(t0 + (EV[i] + 1) * dt), name))
            controller.phase = ("move", "approach", "push")[int(EV[3])]
        return {"q": Q.reshape(out_shape), "qd": QD.reshape(out_shape), "tau": TAU.reshape(out_shape),
                "f_contact": FC.reshape(out_shape), "saturated": SAT.reshape(out_shape),
                "substeps": int(substeps), "events": events}

    return fn


def _start_time(controller):
    """The run's start time: the fast-path signature has no t0, so take it from the controller's plan."""
    plan = getattr(controller, "plan", None)
    if plan is not None:
        return float(np.min(plan.t0))
    return 0.0


def _register():
    from .. import sim as _sim
    from ..control import ComputedTorque, Impedance, WallPush

    _sim.register_fast_path(None, _fast_path(PASSIVE))
    _sim.register_fast_path(Impedance, _fast_path(IMPEDANCE))
    _sim.register_fast_path(ComputedTorque, _fast_path(COMPUTED_TORQUE))
    _sim.register_fast_path(WallPush, _fast_path(WALL_PUSH))


_register()
