"""Compiled whole-simulation loops for :func:`twolink.simulate`.

:func:`run` runs the whole simulation inside numba: no Python object is
touched per step. It reproduces the numpy reference loop of
:func:`twolink.simulate` step for step (zero-order-hold torque, controller
period, substeps, saturation, contact forces inside the integrator, the
sensed contact force after each step) and agrees with it to rounding error;
tests/test_kernels.py checks that to 1e-12. :func:`run_simulator` is its
adapter: :func:`twolink.simulate` calls it with the
:class:`~twolink.sim.Simulator` it has set up.

The adapter declines (returns None, and the reference runs) for what the
loop does not cover: the dop853 integrator, controllers without a
``kernel_spec`` (kinematic ones, user controllers), and any run that
diverges, so that the reference raises its own
:class:`twolink.SimulationError`. Covered:

* no controller (passive arm), with or without walls;
* :class:`~twolink.control.ComputedTorque`: a quintic plan is evaluated
  inside the loop, any other plan at every controller tick in numpy first
  (it depends only on the start state);
* :class:`~twolink.control.PDGravity` (step or quintic reference);
* :class:`~twolink.control.Impedance` starting in its spring phase, scalar
  or matrix and per-batch gains;
* :class:`~twolink.control.WallPush` on a single arm (its phase switches are
  global over a batch).

The controller laws are those of :mod:`twolink._kernels.laws` and the
physics that of :mod:`twolink._kernels.physics`, shared with the lab's
stepper (:mod:`twolink._kernels.step`). The batch loop runs arm by arm
(state in registers, time inner), writing the time-first arrays the Result
wants.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from ..env import wall_table
from ..guard import QD_LIMIT
from . import JIT_OPTIONS
from .laws import control, saturate
from .layout import EV_FINAL_PHASE, EV_SIZE, IMPEDANCE, METHODS, PASSIVE, PHASES, PL_SIZE, SPRING, WALL_PUSH
from .physics import accel_at, diverged, integrate, start

_OPT = JIT_OPTIONS


@nb.njit(**_OPT)
def run(P, PM, W, kind, C, REF, PL, PH0, I0, n, dt, m, substeps, method, lim, t0, qd_limit, Q, QD, TAU, FC, SAT,
        EV):
    """Simulate every arm of the batch; returns 0, or 1 if a run diverged.

    Parameters (all trusted)
    ------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, W_SIZE) wall table.
    kind : controller kind; C : (B, nc) per-arm controller constants (layouts in :mod:`twolink._kernels.layout`).
    REF : (n_ticks, B, 6) reference q_d, qd_d, qdd_d per controller tick, used when ``PL`` has no rows;
        PL : (B, PL_SIZE) the quintic plans (see :func:`~twolink._kernels.laws.reference`).
    PH0 : (B,) int64 start phase code; I0 : (B, 2) start integral terms.
    n, dt, m, substeps, method : steps, step (s), controller period in steps, substeps, integrator.
    lim : (2,) torque limits (inf for none).
    t0 : start time (s).
    qd_limit : joint rate beyond which a run counts as diverged (rad/s).
    Q, QD, TAU, FC : (n + 1, B, 2) outputs; SAT (n + 1, B, 2) bool.
    EV : (EV_SIZE,) int64 out: ``EV[p - 1]`` the step index of the switch into phase ``p`` = 1, 2 (-1 if
        none; as in the reference, a switch at the last row is not an event), ``EV[EV_FINAL_PHASE]`` the
        last arm's final phase.
    """
    B = Q.shape[1]
    h = dt / substeps
    cdt = m * dt
    for b in range(B):
        q1, q2 = Q[0, b, 0], Q[0, b, 1]
        w1, w2 = QD[0, b, 0], QD[0, b, 1]
        t1 = 0.0
        t2 = 0.0
        integ1 = I0[b, 0]
        integ2 = I0[b, 1]
        phase = PH0[b]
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
        EV[EV_FINAL_PHASE] = phase
    return 0


# -------------------------------------------------------------- adapter
_NO_CONSTANTS = np.zeros((1, 1))
_NO_REF = np.zeros((1, 1, 6))


def _plan_samples(plan, n, m, dt, t0, bshape):
    """Plan position, rate and acceleration at every controller tick, shape (n_ticks, B, 6)."""
    k = np.arange(0, n + 1, m)
    t = t0 + k * dt
    pos, vel, acc = plan.eval(t.reshape((-1,) + (1,) * len(bshape)))
    full = (len(k),) + bshape + (2,)
    ref = np.concatenate([np.broadcast_to(pos, full), np.broadcast_to(vel, full), np.broadcast_to(acc, full)],
                         axis=-1)
    return np.ascontiguousarray(ref.reshape(len(k), -1, 6))


def run_simulator(sim, n: int):
    """Run ``n`` steps of a freshly reset :class:`~twolink.sim.Simulator` in :func:`run`.

    Returns the dict of time-first arrays :func:`twolink.simulate` records
    (``q, qd, tau, f_contact, saturated`` of shape ``(n + 1, ..., 2)``, and
    ``substeps`` and ``events``), or None to decline. The simulator itself is
    not advanced; the controller's phase is set to where the run ended.
    """
    method = METHODS.get(sim.integrator)
    if method is None:
        return None
    ctrl = sim.controller
    bshape = sim.q.shape[:-1]
    B = int(np.prod(bshape)) if bshape else 1
    if ctrl is None:
        kind, C, PL, phase, integ = PASSIVE, _NO_CONSTANTS, None, np.zeros(B, dtype=np.int64), np.zeros((B, 2))
        model = sim.arm
    else:
        spec = getattr(ctrl, "kernel_spec", lambda _shape: None)(bshape)
        if spec is None:
            return None
        kind, C, PL = spec.kind, spec.C, spec.PL
        if (kind == WALL_PUSH and B != 1) or (kind == IMPEDANCE and spec.phase != SPRING):
            return None  # phase switches over a batch, and the impedance move's release, stay in numpy
        phase = np.full(B, spec.phase, dtype=np.int64)
        integ = spec.integral
        model = sim.arm if ctrl.model is None else ctrl.model
    t0 = float(sim.t)
    REF = _NO_REF
    if PL is None:
        PL = np.zeros((0, PL_SIZE))
        if kind != PASSIVE and getattr(ctrl, "plan", None) is not None:
            REF = _plan_samples(ctrl.plan, n, sim.control_steps, sim.dt, t0, bshape)
    lim = sim.torque_limits
    lim = np.full(2, np.inf) if lim is None else np.broadcast_to(np.asarray(lim, dtype=float), (2,)).copy()
    substeps = sim.contact_substeps()
    shape = (n + 1, B, 2)
    Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
    SAT = np.zeros(shape, dtype=np.bool_)
    Q[0] = sim.q.reshape(B, 2)
    QD[0] = sim.qd.reshape(B, 2)
    EV = np.full(EV_SIZE, -1, dtype=np.int64)
    status = run(sim.arm.packed, model.packed, wall_table(sim.arm, sim.env), kind, C, REF, PL, phase,
                 np.ascontiguousarray(integ, dtype=float), n, float(sim.dt), int(sim.control_steps), int(substeps),
                 method, lim, t0, float(QD_LIMIT), Q, QD, TAU, FC, SAT, EV)
    if status != 0:
        return None  # diverged: let the reference run raise SimulationError
    if sim.env is not None and sim.env.friction > 0.0 and n > 0:
        # The substeps were chosen at the start, from the controller's force bound; if the contact force went
        # past what they resolve, the reference run (which re-chooses them at every tick) decides instead.
        flat = FC.reshape(-1, 2)
        peak = flat[np.argmax(np.einsum("ij,ij->i", flat, flat))]
        try:   # (the guard counts twice the force it is given, a margin for the next tick: give it half the peak)
            if sim.contact_substeps(0.5 * peak) > substeps:
                return None
        except ValueError:
            return None
    out_shape = (n + 1,) + bshape + (2,)
    events = []
    if ctrl is not None:
        names = PHASES[kind]
        for p in range(1, len(names)):
            if EV[p - 1] >= 0:
                events.append((t0 + (EV[p - 1] + 1) * float(sim.dt), names[p]))
        ctrl.kernel_update(int(EV[EV_FINAL_PHASE]), None, False)
    return {"q": Q.reshape(out_shape), "qd": QD.reshape(out_shape), "tau": TAU.reshape(out_shape),
            "f_contact": FC.reshape(out_shape), "saturated": SAT.reshape(out_shape),
            "substeps": int(substeps), "events": events}
