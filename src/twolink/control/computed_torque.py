"""Task 1 with dynamics: computed-torque tracking of a quintic."""

from __future__ import annotations

import numpy as np

from .. import _model, trajectory
from .._kernels import layout as L
from .base import (
    Controller,
    KernelSpec,
    check_duration,
    check_finite_point,
    check_gain,
    goal_from_target,
    model_factor,
    per_arm,
)

__all__ = ["ComputedTorque"]


class ComputedTorque(Controller):
    """Track a quintic joint trajectory to the target with computed torque.

    ``tau = M(q) (qdd_d + kd (qd_d - qd) + kp (q_d - q) + ki int(q_d - q)) + C(q, qd) qd + G(q)``
    with ``M, C, G`` from ``model`` (default: the simulated arm). With an
    exact model the tracking error obeys ``e'' + kd e' + kp e = 0``.

    Parameters
    ----------
    target : array_like, shape (..., 2), optional
        Cartesian target (m); out-of-reach targets go to the closest reachable
        point. Without a target (and without ``q_goal``) the arm holds its
        initial angles.
    tf : float
        Duration of the motion in seconds, > 0: larger is slower. (The
        mini-project's ``tf`` grew with the speed; here it is simply the
        time the quintic takes from start to goal.)
    kp : float or array_like, shape (2,) or (..., 2)
        Position gain (1/s^2), > 0. An array's last axis is the joint; use
        shape (B, 1) or (B, 2) for per-batch gains.
    kd : float or array_like, optional
        Rate gain (1/s); default ``2 sqrt(kp)``, critical damping.
    ki : float or array_like
        Integral gain (1/s^3), >= 0; removes the steady-state error a wrong
        model leaves. 0 by default.
    model : Arm, optional
        The controller's model of the arm.
    q_goal : array_like, shape (..., 2), optional
        Joint goal (rad) instead of a Cartesian target.
    joint_limits : JointLimits, optional
        For the closest reachable point.
    path : {"joint", "line"}
        ``"joint"`` (default): a quintic in joint space, so the end effector
        moves on a curve. ``"line"``: a quintic in Cartesian space from the
        end effector to the goal, which is a straight line when the arm starts
        at rest. It is followed through inverse kinematics
        (:class:`~twolink.trajectory.JointPath`) on the elbow branch the arm
        starts on. The line must stay inside the workspace, clear of its
        boundaries, or planning raises ``ValueError``. A target out of
        reach, whose closest point lies on the boundary, is refused too.

    Notes
    -----
    Retargeting with :meth:`set_target` plans a fresh quintic of duration
    ``tf`` from the measured ``(q, qd)`` and the old plan's acceleration,
    so the reference stays continuous in position, velocity and
    acceleration (in joint space, or for ``path="line"`` in Cartesian space).
    """

    PATHS = ("joint", "line")
    kernel_kind = L.COMPUTED_TORQUE

    def __init__(self, target=None, tf: float = 1.0, kp=400.0, kd=None, ki=0.0, model=None, q_goal=None,
                 joint_limits=None, path: str = "joint"):
        if path not in self.PATHS:
            raise ValueError(f"path must be one of {', '.join(map(repr, self.PATHS))}, got {path!r}")
        self.path = path
        super().__init__(model)
        self.tf = check_duration(tf)
        self.kp = check_gain("kp", kp, allow_zero=False)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain("kd", kd)
        self.ki = check_gain("ki", ki)
        self.target = None if target is None else check_finite_point("target", target)
        self.q_goal_given = None if q_goal is None else check_finite_point("q_goal", q_goal)
        self.joint_limits = joint_limits
        self.reached = None
        self.plan = None
        self.integral = None
        self.phase = "hold"

    def reset(self, arm, t, q, qd):
        q = np.asarray(q, dtype=float)
        self.integral = np.zeros_like(q)
        self._replan(arm, t, q, qd, None)

    def set_target(self, arm, target, t, q, qd, tf=None):
        """Aim at a new Cartesian target, replanning from the measured state at time ``t``."""
        self.target = check_finite_point("target", target)
        self.q_goal_given = None
        if tf is not None:
            self.tf = check_duration(tf)
        self._replan(arm, t, q, qd, self.plan)

    def set_goal(self, arm, q_goal, t, q, qd, tf=None):
        """Aim at joint angles ``q_goal`` (rad), replanning from the measured state."""
        self.q_goal_given = check_finite_point("q_goal", q_goal)
        self.target = None
        if tf is not None:
            self.tf = check_duration(tf)
        self._replan(arm, t, q, qd, self.plan)

    def _replan(self, arm, t, q, qd, old):
        model = self._model(arm)
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        if self.q_goal_given is not None:
            q_goal = np.broadcast_to(self.q_goal_given, q.shape)
            self.reached = model.fk(q_goal)
        elif self.target is not None:
            self.reached, q_goal = goal_from_target(model, self.target, q, self.joint_limits)
        else:
            q_goal = q
            self.reached = model.fk(q)
        if self.path == "line" and (self.target is not None or self.q_goal_given is not None):
            self.plan = self._line_plan(model, t, q, qd, old)
            self.q_goal = self.plan.eval(self.plan.t_end)[0]
        else:
            self.q_goal = np.broadcast_to(q_goal, q.shape).copy()
            a0 = 0.0 if old is None else old.eval(t)[2]
            self.plan = trajectory.quintic(q, self.q_goal, self.tf, t0=t, v0=qd, a0=a0)
        self.phase = "move"

    def _line_plan(self, model, t, q, qd, old):
        """A Cartesian quintic from the end effector's (p, v, a) to ``reached``, as a JointPath."""
        if self.target is not None and np.any(np.abs(self.reached - self.target) > 1e-9):
            # Out of reach: the closest reachable point is on the boundary, where no line can end.
            raise ValueError(
                f"target {np.round(self.target, 4).tolist()} m is out of reach; its closest reachable point "
                f"{np.round(self.reached, 4).tolist()} m lies on the workspace boundary, where a straight-line "
                f"path cannot end (the joint rates would grow without bound); use path='joint' there")
        a0 = 0.0
        if old is not None:  # the old reference's end-effector acceleration, J qdd + Jdot qd
            qo, qdo, qddo = old.eval(t)
            a0 = (np.einsum("...ij,...j->...i", model.jacobian(qo), qddo)
                  + np.einsum("...ij,...j->...i", model.jacobian_dot(qo, qdo), qdo))
        start = model.fk(q)
        cart = trajectory.quintic(start, np.broadcast_to(self.reached, start.shape), self.tf, t0=t,
                                  v0=model.ee_velocity(q, qd), a0=a0)
        plan = trajectory.JointPath(model, cart, q)
        if self.joint_limits is not None:
            qs = plan.q_samples
            inside = self.joint_limits.contains_q(qs)
            if not np.all(inside):
                x, y = model.fk(qs[np.unravel_index(np.argmin(inside), inside.shape)])
                raise ValueError(f"the straight line leaves the joint ranges at ({x:.4g}, {y:.4g}) m; "
                                 f"use path='joint' there")
        return plan

    @property
    def t_end(self) -> float:
        """Time at which the current plan ends (s)."""
        return float(np.max(self.plan.t_end))

    def torque(self, arm, t, q, qd, f_contact, dt):
        p = self._model(arm).params
        q_d, qd_d, qdd_d = self.plan.eval(t)
        e = q_d - q
        kp, kd, ki = self.kp, self.kd, self.ki
        v = qdd_d + kd * (qd_d - qd) + kp * e
        if np.any(ki):
            v = v + ki * self.integral
            self.integral = self.integral + e * dt
        if t >= self.t_end:
            self.phase = "hold"
        return _model.inverse_dynamics(p, q, qd, v)

    def kernel_spec(self, batch_shape):
        if not self._compiled(ComputedTorque) or self.plan is None or self.phase not in L.PHASES[L.COMPUTED_TORQUE]:
            return None
        integral = per_arm(self.integral, batch_shape, 2)
        tables = self._kernel_tables((batch_shape, self.plan, self.kp, self.kd, self.ki),
                                     lambda: self._tables(batch_shape))
        if integral is None or tables is None:
            return None
        C, PL = tables
        return KernelSpec(L.COMPUTED_TORQUE, C, PL, L.PHASES[L.COMPUTED_TORQUE].index(self.phase), integral)

    def _tables(self, batch_shape):
        gains = [per_arm(g, batch_shape, 2) for g in (self.kp, self.kd, self.ki)]
        if any(g is None for g in gains):
            return None
        kp, kd, ki = gains
        C = np.empty((len(kp), L.CT_SIZE))
        C[:, L.CT_KP1:L.CT_KP2 + 1] = kp
        C[:, L.CT_KD1:L.CT_KD2 + 1] = kd
        C[:, L.CT_KI1:L.CT_KI2 + 1] = ki
        C[:, L.CT_ANY_KI] = 1.0 if np.any(ki) else 0.0
        C[:, L.CT_T_END] = self.t_end  # the phase switch is global over a batch
        return C, trajectory.kernel_table(self.plan, batch_shape)

    def kernel_update(self, phase, integral, ticked):
        super().kernel_update(phase, integral, ticked)
        # Without an integral gain the kernel leaves the integral as it was, so this writes the same zeros.
        if integral is not None and ticked:
            self.integral = np.array(integral, dtype=float)

    def rates(self, arm):
        f = model_factor(arm, self.model)
        return float(np.max(self.kp)) * f, float(np.max(self.kd)) * f

    def describe(self):
        return {"type": "ComputedTorque", "tf": self.tf.tolist(), "kp": self.kp.tolist(), "kd": self.kd.tolist(),
                "ki": self.ki.tolist(),
                "target": None if self.target is None else self.target.tolist(),
                "reached": None if self.reached is None else np.asarray(self.reached).tolist(),
                "model_error": self.model is not None, "path": self.path}

