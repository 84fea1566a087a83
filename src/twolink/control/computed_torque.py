"""Task 1 with dynamics: computed-torque tracking of a quintic."""

from __future__ import annotations

import numpy as np

from .. import trajectory
from .base import (Controller, _finite_point, _gain, _inverse_dynamics, _model_factor, _tf, goal_from_target)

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

    Notes
    -----
    Retargeting with :meth:`set_target` plans a fresh quintic of duration
    ``tf`` from the measured ``(q, qd)`` and the old plan's acceleration,
    so the reference stays continuous in position, velocity and
    acceleration.
    """

    def __init__(self, target=None, tf: float = 1.0, kp=400.0, kd=None, ki=0.0, model=None, q_goal=None,
                 joint_limits=None):
        super().__init__(model)
        self.tf = _tf(tf)
        self.kp = _gain("kp", kp, allow_zero=False)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else _gain("kd", kd)
        self.ki = _gain("ki", ki)
        self.target = None if target is None else _finite_point("target", target)
        self.q_goal_given = None if q_goal is None else _finite_point("q_goal", q_goal)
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
        self.target = _finite_point("target", target)
        self.q_goal_given = None
        if tf is not None:
            self.tf = _tf(tf)
        self._replan(arm, t, q, qd, self.plan)

    def set_goal(self, arm, q_goal, t, q, qd, tf=None):
        """Aim at joint angles ``q_goal`` (rad), replanning from the measured state."""
        self.q_goal_given = _finite_point("q_goal", q_goal)
        self.target = None
        if tf is not None:
            self.tf = _tf(tf)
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
        self.q_goal = np.broadcast_to(q_goal, q.shape).copy()
        a0 = 0.0 if old is None else old.eval(t)[2]
        self.plan = trajectory.quintic(q, self.q_goal, self.tf, t0=t, v0=qd, a0=a0)
        self.phase = "move"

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
        return _inverse_dynamics(p, q, qd, v)

    def rates(self, arm):
        f = _model_factor(arm, self.model)
        return float(np.max(self.kp)) * f, float(np.max(self.kd)) * f

    def describe(self):
        return {"type": "ComputedTorque", "tf": self.tf.tolist(), "kp": self.kp.tolist(), "kd": self.kd.tolist(),
                "ki": self.ki.tolist(),
                "target": None if self.target is None else self.target.tolist(),
                "reached": None if self.reached is None else np.asarray(self.reached).tolist(),
                "model_error": self.model is not None}

