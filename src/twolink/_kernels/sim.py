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
* :class:`~twolink.control.ComputedTorque`: the plan is evaluated at every
  controller tick in numpy first (it depends only on the start state), the
  loop then applies the law;
* :class:`~twolink.control.WallPush` on a single arm (its phase switches are
  global over a batch).

The batch loop runs arm by arm (state in registers, time inner), writing the
time-first arrays the Result wants.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import in_range, sincos

_OPT = JIT_OPTIONS

PASSIVE, IMPEDANCE, COMPUTED_TORQUE, WALL_PUSH = 0, 1, 2, 3
RK4, SEMI_IMPLICIT_EULER = 0, 1


# ------------------------------------------------------------------ physics
@nb.njit(inline="always", **_OPT)
def _sc(q1, q2):
    if in_range(q1) and in_range(q2):
        s1, c1 = sincos(q1)
        s2, c2 = sincos(q2)
        return s1, c1, s2, c2
    return math.sin(q1), math.cos(q1), math.sin(q2), math.cos(q2)


@nb.njit(inline="always", **_OPT)
def _ee(P, s1, c1, s2, c2, w1, w2):
    """End-effector position and velocity."""
    l1, l2 = P[0], P[1]
    c12 = c1 * c2 - s1 * s2
    s12 = s1 * c2 + c1 * s2
    w12 = w1 + w2
    x = P[7] + l1 * c1 + l2 * c12
    y = P[8] + l1 * s1 + l2 * s12
    vx = -l1 * s1 * w1 - l2 * s12 * w12
    vy = l1 * c1 * w1 + l2 * c12 * w12
    return x, y, vx, vy


@nb.njit(inline="always", **_OPT)
def _jt(P, s1, c1, s2, c2, fx, fy):
    """``J(q)^T f``."""
    l1, l2 = P[0], P[1]
    jx2 = -l2 * (s1 * c2 + c1 * s2)
    jy2 = l2 * (c1 * c2 - s1 * s2)
    return (jx2 - l1 * s1) * fx + (jy2 + l1 * c1) * fy, jx2 * fx + jy2 * fy


@nb.njit(inline="always", **_OPT)
def _gravity(P, s1, c1, s2, c2):
    gg2 = P[6] * (c1 * c2 - s1 * s2)
    return P[5] * c1 + gg2, gg2


@nb.njit(**_OPT)
def _contact(P, W, s1, c1, s2, c2, w1, w2):
    """Force the walls apply to the end effector. ``W`` rows: ax ay ux uy nx ny length thick k c mu v_eps."""
    fx = 0.0
    fy = 0.0
    if W.shape[0] == 0:
        return fx, fy
    x, y, vx, vy = _ee(P, s1, c1, s2, c2, w1, w2)
    for j in range(W.shape[0]):
        rx = x - W[j, 0]
        ry = y - W[j, 1]
        ux, uy, nx, ny = W[j, 2], W[j, 3], W[j, 4], W[j, 5]
        s = rx * ux + ry * uy
        d = rx * nx + ry * ny
        if s >= 0.0 and s <= W[j, 6] and d > 0.0 and d < W[j, 7]:
            vn = vx * nx + vy * ny
            fn = max(0.0, W[j, 8] * d + W[j, 9] * vn)
            fwx = -fn * nx
            fwy = -fn * ny
            if W[j, 10] > 0.0:
                vt = vx * ux + vy * uy
                ft = -W[j, 10] * fn * vt / math.sqrt(vt * vt + W[j, 11] * W[j, 11])
                fwx = fwx + ft * ux
                fwy = fwy + ft * uy
            fx += fwx
            fy += fwy
    return fx, fy


@nb.njit(**_OPT)
def _accel(P, W, q1, q2, w1, w2, t1, t2):
    s1, c1, s2, c2 = _sc(q1, q2)
    a, b, d, g1, g2 = P[2], P[3], P[4], P[5], P[6]
    bc = b * c2
    h = b * s2
    gg2 = g2 * (c1 * c2 - s1 * s2)
    r1 = t1 + h * (2.0 * w1 * w2 + w2 * w2) - (g1 * c1 + gg2)
    r2 = t2 - h * w1 * w1 - gg2
    if W.shape[0] > 0:
        fx, fy = _contact(P, W, s1, c1, s2, c2, w1, w2)
        j1, j2 = _jt(P, s1, c1, s2, c2, fx, fy)
        r1 += j1
        r2 += j2
    m11 = a + 2.0 * bc
    m12 = d + bc
    det = m11 * d - m12 * m12
    return (d * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det


@nb.njit(**_OPT)
def _step(P, W, method, q1, q2, w1, w2, t1, t2, h):
    if method == RK4:
        a1, b1 = _accel(P, W, q1, q2, w1, w2, t1, t2)
        q1b, q2b = q1 + 0.5 * h * w1, q2 + 0.5 * h * w2
        w1b, w2b = w1 + 0.5 * h * a1, w2 + 0.5 * h * b1
        a2, b2 = _accel(P, W, q1b, q2b, w1b, w2b, t1, t2)
        q1c, q2c = q1 + 0.5 * h * w1b, q2 + 0.5 * h * w2b
        w1c, w2c = w1 + 0.5 * h * a2, w2 + 0.5 * h * b2
        a3, b3 = _accel(P, W, q1c, q2c, w1c, w2c, t1, t2)
        q1d, q2d = q1 + h * w1c, q2 + h * w2c
        w1d, w2d = w1 + h * a3, w2 + h * b3
        a4, b4 = _accel(P, W, q1d, q2d, w1d, w2d, t1, t2)
        h6 = h / 6.0
        return (q1 + h6 * (w1 + 2.0 * w1b + 2.0 * w1c + w1d), q2 + h6 * (w2 + 2.0 * w2b + 2.0 * w2c + w2d),
                w1 + h6 * (a1 + 2.0 * a2 + 2.0 * a3 + a4), w2 + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4))
    a1, b1 = _accel(P, W, q1, q2, w1, w2, t1, t2)
    w1n = w1 + h * a1
    w2n = w2 + h * b1
    return q1 + h * w1n, q2 + h * w2n, w1n, w2n


@nb.njit(**_OPT)
def _inverse_dynamics(P, s1, c1, s2, c2, w1, w2, v1, v2):
    a, b, d = P[2], P[3], P[4]
    bc = b * c2
    h = b * s2
    g1, g2 = _gravity(P, s1, c1, s2, c2)
    m11 = a + 2.0 * bc
    m12 = d + bc
    return (m11 * v1 + m12 * v2 - h * (2.0 * w1 * w2 + w2 * w2) + g1,
            m12 * v1 + d * v2 + h * w1 * w1 + g2)


@nb.njit(**_OPT)
def _reference(REF, PL, i, b, t):
    """Planned (q, qd, qdd) at tick ``i`` / time ``t``: from the quintic's coefficients in ``PL`` if
    given (rows: c0..c5 of joint 1, c0..c5 of joint 2, T, t0, end1, end2, vend1, vend2, t_end), else
    from the table ``REF`` sampled in numpy."""
    if PL.shape[0] == 0:
        return REF[i, b, 0], REF[i, b, 1], REF[i, b, 2], REF[i, b, 3], REF[i, b, 4], REF[i, b, 5]
    T = PL[b, 12]
    s_raw = (t - PL[b, 13]) / T
    s = min(max(s_raw, 0.0), 1.0)
    if s_raw > 1.0:
        extra = t - PL[b, 18]
        v1 = PL[b, 16] / T
        v2 = PL[b, 17] / T
        return PL[b, 14] + v1 * extra, PL[b, 15] + v2 * extra, v1, v2, 0.0, 0.0
    p1 = PL[b, 5]
    p2 = PL[b, 11]
    d1 = 0.0
    d2 = 0.0
    a1 = 0.0
    a2 = 0.0
    for k in range(4, -1, -1):
        a1 = a1 * s + 2.0 * d1
        a2 = a2 * s + 2.0 * d2
        d1 = d1 * s + p1
        d2 = d2 * s + p2
        p1 = p1 * s + PL[b, k]
        p2 = p2 * s + PL[b, 6 + k]
    return p1, p2, d1 / T, d2 / T, a1 / (T * T), a2 / (T * T)


# --------------------------------------------------------------- the loop
@nb.njit(**_OPT)
def run(P, PM, W, kind, C, REF, PL, n, dt, m, substeps, method, lim, t0, t_end, qd_limit,
        Q, QD, TAU, FC, SAT, EV):
    """Simulate every arm of the batch; returns 0, or 1 if a run diverged.

    Parameters (all trusted)
    ------------------------
    P, PM : (9,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, 12) wall table.
    kind : controller kind (PASSIVE, IMPEDANCE, COMPUTED_TORQUE, WALL_PUSH).
    C : (B, nc) per-arm controller constants (see the Python wrappers).
    REF : (n_ticks, B, 6) reference q_d, qd_d, qdd_d per controller tick (computed torque / wall push),
        used when ``PL`` has no rows; PL : (B, 19) the quintic plan (see :func:`_reference`).
    n, dt, m, substeps, method : steps, step (s), controller period in steps, substeps, integrator.
    lim : (2,) torque limits (inf for none).
    t0, t_end : start time and the plan's end time (s).
    qd_limit : joint rate beyond which a run counts as diverged (rad/s).
    Q, QD, TAU, FC : (n + 1, B, 2) outputs; SAT (n + 1, B, 2) bool.
    EV : (4,) int64 out: step index of each phase change (-1 if none).
    """
    B = Q.shape[1]
    h = dt / substeps
    for b in range(B):
        q1, q2 = Q[0, b, 0], Q[0, b, 1]
        w1, w2 = QD[0, b, 0], QD[0, b, 1]
        t1 = 0.0
        t2 = 0.0
        s1, c1, s2, c2 = _sc(q1, q2)
        fx, fy = _contact(P, W, s1, c1, s2, c2, w1, w2)
        fcx, fcy = -fx, -fy
        integ1 = 0.0
        integ2 = 0.0
        phase = 0
        for k in range(n + 1):
            Q[k, b, 0] = q1
            Q[k, b, 1] = q2
            QD[k, b, 0] = w1
            QD[k, b, 1] = w2
            FC[k, b, 0] = fcx
            FC[k, b, 1] = fcy
            if k % m == 0:
                t = t0 + k * dt
                if kind == IMPEDANCE:
                    sm1, cm1, sm2, cm2 = _sc(q1, q2)
                    x, y, vx, vy = _ee(PM, sm1, cm1, sm2, cm2, w1, w2)
                    ex = C[b, 8] - x
                    ey = C[b, 9] - y
                    f1 = C[b, 0] * ex + C[b, 1] * ey - (C[b, 4] * vx + C[b, 5] * vy)
                    f2 = C[b, 2] * ex + C[b, 3] * ey - (C[b, 6] * vx + C[b, 7] * vy)
                    t1, t2 = _jt(PM, sm1, cm1, sm2, cm2, f1, f2)
                    if C[b, 10] != 0.0:
                        g1, g2 = _gravity(PM, sm1, cm1, sm2, cm2)
                        t1 += g1
                        t2 += g2
                elif kind == COMPUTED_TORQUE:
                    r1, r2, rd1, rd2, rdd1, rdd2 = _reference(REF, PL, k // m, b, t)
                    e1 = r1 - q1
                    e2 = r2 - q2
                    v1 = rdd1 + C[b, 2] * (rd1 - w1) + C[b, 0] * e1
                    v2 = rdd2 + C[b, 3] * (rd2 - w2) + C[b, 1] * e2
                    if C[b, 6] != 0.0:
                        v1 += C[b, 4] * integ1
                        v2 += C[b, 5] * integ2
                        integ1 += e1 * (m * dt)
                        integ2 += e2 * (m * dt)
                    if phase == 0 and t >= t_end and k < n:
                        phase = 1
                        EV[0] = k
                    sm1, cm1, sm2, cm2 = _sc(q1, q2)
                    t1, t2 = _inverse_dynamics(PM, sm1, cm1, sm2, cm2, w1, w2, v1, v2)
                elif kind == WALL_PUSH:
                    # C[0]: force kf ki bn kt bt threshold cx cy nx ny ux uy kp1 kp2 kd1 kd2
                    sm1, cm1, sm2, cm2 = _sc(q1, q2)
                    if phase == 0:
                        if t < t_end:
                            r1, r2, rd1, rd2, rdd1, rdd2 = _reference(REF, PL, k // m, b, t)
                            v1 = rdd1 + C[b, 15] * (rd1 - w1) + C[b, 13] * (r1 - q1)
                            v2 = rdd2 + C[b, 16] * (rd2 - w2) + C[b, 14] * (r2 - q2)
                            t1, t2 = _inverse_dynamics(PM, sm1, cm1, sm2, cm2, w1, w2, v1, v2)
                        else:
                            phase = 1
                            if k < n:
                                EV[0] = k
                    if phase >= 1:
                        nx, ny, ux, uy = C[b, 9], C[b, 10], C[b, 11], C[b, 12]
                        x, y, vx, vy = _ee(PM, sm1, cm1, sm2, cm2, w1, w2)
                        f_meas = fcx * nx + fcy * ny
                        vn = vx * nx + vy * ny
                        vt = vx * ux + vy * uy
                        f_t = C[b, 4] * ((C[b, 7] - x) * ux + (C[b, 8] - y) * uy) - C[b, 5] * vt
                        f_n = 0.0
                        if phase == 1:
                            if f_meas > C[b, 6]:
                                phase = 2
                                integ1 = 0.0
                                if k < n:
                                    EV[1] = k
                            else:
                                f_n = C[b, 3] * (C[b, 17] - vn)
                        if phase == 2:
                            force = C[b, 0]
                            err = force - f_meas
                            f_n = force + C[b, 1] * err + C[b, 2] * integ1 - C[b, 3] * vn
                            lim_i = force / C[b, 2] if C[b, 2] > 0.0 else 0.0
                            integ1 = min(max(integ1 + err * (m * dt), -lim_i), lim_i)
                        f1 = f_n * nx + f_t * ux
                        f2 = f_n * ny + f_t * uy
                        t1, t2 = _jt(PM, sm1, cm1, sm2, cm2, f1, f2)
                        g1, g2 = _gravity(PM, sm1, cm1, sm2, cm2)
                        t1 += g1
                        t2 += g2
                else:
                    t1 = 0.0
                    t2 = 0.0
                SAT[k, b, 0] = abs(t1) > lim[0]
                SAT[k, b, 1] = abs(t2) > lim[1]
                t1 = min(max(t1, -lim[0]), lim[0])
                t2 = min(max(t2, -lim[1]), lim[1])
            else:
                SAT[k, b, 0] = SAT[k - 1, b, 0]
                SAT[k, b, 1] = SAT[k - 1, b, 1]
            TAU[k, b, 0] = t1
            TAU[k, b, 1] = t2
            if k == n:
                break
            for _ in range(substeps):
                q1, q2, w1, w2 = _step(P, W, method, q1, q2, w1, w2, t1, t2, h)
            if not (abs(w1) <= qd_limit and abs(w2) <= qd_limit and abs(q1) < math.inf
                    and abs(q2) < math.inf):
                return 1
            s1, c1, s2, c2 = _sc(q1, q2)
            fx, fy = _contact(P, W, s1, c1, s2, c2, w1, w2)
            fcx, fcy = -fx, -fy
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
    if ctrl.phase != "spring" or ctrl.location is not None:
        return None
    K = np.broadcast_to(ctrl.K, bshape + (2, 2)).reshape(B, 4)
    Bm = np.broadcast_to(ctrl.B, bshape + (2, 2)).reshape(B, 4)
    rest = np.broadcast_to(ctrl.rest, bshape + (2,)).reshape(B, 2)
    gc = np.full((B, 1), 1.0 if ctrl.gravity_compensation else 0.0)
    return np.ascontiguousarray(np.concatenate([K, Bm, rest, gc], axis=1))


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
    """The quintic's numbers per arm for :func:`_reference`, or None for other plans."""
    from ..trajectory import Polynomial

    if type(plan) is not Polynomial or plan.coeffs.shape[-2] != 6:
        return None
    c = np.broadcast_to(plan.coeffs, bshape + (6, 2)).reshape(B, 6, 2)
    cols = [c[:, :, 0], c[:, :, 1]]
    for a in (plan.duration, plan.t0):
        cols.append(np.broadcast_to(a, bshape).reshape(B, 1))
    for a in (plan.end, plan._vend):
        cols.append(np.broadcast_to(a, bshape + (2,)).reshape(B, 2))
    cols.append(np.broadcast_to(plan.t_end, bshape).reshape(B, 1))
    return np.ascontiguousarray(np.concatenate(cols, axis=1), dtype=float)


def _computed_torque_constants(ctrl, B, bshape):
    if ctrl.plan is None:
        return None
    cols = [np.broadcast_to(g, bshape + (2,)).reshape(B, 2) for g in (ctrl.kp, ctrl.kd, ctrl.ki)]
    any_ki = np.full((B, 1), 1.0 if np.any(ctrl.ki) else 0.0)
    return np.ascontiguousarray(np.concatenate(cols + [any_ki], axis=1))


def _wall_push_constants(ctrl, B):
    if B != 1 or ctrl.phase != "move" or ctrl.plan is None:
        return None
    kp = np.broadcast_to(np.asarray(ctrl.kp, dtype=float), (2,))
    kd = np.broadcast_to(np.asarray(ctrl.kd, dtype=float), (2,))
    row = [ctrl.force, ctrl.kf, ctrl.ki, ctrl.bn, ctrl.kt, ctrl.bt, ctrl.threshold,
           ctrl.contact[0], ctrl.contact[1], ctrl.normal[0], ctrl.normal[1], ctrl.tangent[0], ctrl.tangent[1],
           kp[0], kp[1], kd[0], kd[1], ctrl.approach_speed]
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
        t_end = math.inf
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
            t_end = float(np.max(controller.plan.t_end))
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
                     int(control_steps), int(substeps), method, lim, float(t0), t_end, float(_sim._QD_LIMIT),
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
