"""Joint-space PD control with gravity compensation."""

from __future__ import annotations

import numpy as np

from .. import _model, trajectory
from .._kernels import layout as L
from .base import Controller, KernelSpec, check_duration, check_finite_point, check_gain, goal_from_target, per_arm

__all__ = ["PDGravity"]


class PDGravity(Controller):
    """``tau = Kp (q_d - q) + Kd (qd_d - qd) + G(q)``.

    The reference ``(q_d, qd_d)`` is the goal itself (a step), or a quintic
    of duration ``tf`` to it. Gravity comes from ``model``. With an exact
    gravity model the goal is an asymptotically stable rest point for any
    positive gains; there is no dynamic compensation, so a fast reference
    lags.

    Parameters
    ----------
    q_goal : array_like, shape (..., 2), optional
        Joint goal (rad).
    target : array_like, shape (..., 2), optional
        Cartesian target (m) instead, clamped into reach, nearest IK branch.
    kp : float or array_like, shape (2,) or (..., 2)
        Stiffness (N m/rad), > 0.
    kd : float or array_like, optional
        Damping (N m s/rad), >= 0. Default ``2 sqrt(kp_i M_ii)`` per joint
        with ``M`` at the goal: each joint critically damped on its own inertia.
    tf : float, optional
        Duration of a quintic reference (s); None steps to the goal.
    model : Arm, optional
        Model for the gravity torques.
    joint_limits : JointLimits, optional
        For the closest reachable point.
    """

    def __init__(self, q_goal=None, target=None, kp=50.0, kd=None, tf=None, model=None, joint_limits=None):
        super().__init__(model)
        if q_goal is not None and target is not None:
            raise ValueError("give either q_goal or target, not both")
        self.q_goal_given = None if q_goal is None else check_finite_point("q_goal", q_goal)
        self.target = None if target is None else check_finite_point("target", target)
        self.kp = check_gain("kp", kp, allow_zero=False)
        self.kd_given = None if kd is None else check_gain("kd", kd)
        self.kd = self.kd_given
        self.tf = None if tf is None else check_duration(tf)
        self.joint_limits = joint_limits
        self.plan = None
        self.phase = "hold"

    def reset(self, arm, t, q, qd):
        model = self._model(arm)
        q = np.asarray(q, dtype=float)
        if self.q_goal_given is not None:
            q_goal = np.broadcast_to(self.q_goal_given, q.shape)
        elif self.target is not None:
            _, q_goal = goal_from_target(model, self.target, q, self.joint_limits)
        else:
            q_goal = q
        self.q_goal = np.array(q_goal, dtype=float)
        if self.kd_given is None:
            M = model.mass_matrix(self.q_goal)
            self.kd = 2.0 * np.sqrt(self.kp * np.stack([M[..., 0, 0], M[..., 1, 1]], axis=-1))
        self.plan = None if self.tf is None else trajectory.quintic(q, self.q_goal, self.tf, t0=t, v0=qd)
        self.phase = "move" if self.plan is not None else "hold"

    def torque(self, arm, t, q, qd, f_contact, dt):
        p = self._model(arm).params
        if self.plan is None:
            q_d, qd_d = self.q_goal, 0.0
        else:
            q_d, qd_d, _ = self.plan.eval(t)
            if t >= float(np.max(self.plan.t_end)):
                self.phase = "hold"
        return self.kp * (q_d - q) + self.kd * (qd_d - qd) + np.stack(_model.gravity_terms(p, q), axis=-1)

    kernel_kind = L.PD_GRAVITY

    def kernel_spec(self, batch_shape):
        if not self._compiled(PDGravity) or self.phase not in L.PHASES[L.PD_GRAVITY] or self.kd is None:
            return None
        key = (batch_shape, self.kp, self.kd, self.plan, None if self.plan is not None else self.q_goal)
        tables = self._kernel_tables(key, lambda: self._tables(batch_shape))
        if tables is None:
            return None
        C, PL = tables
        return KernelSpec(L.PD_GRAVITY, C, PL, L.PHASES[L.PD_GRAVITY].index(self.phase), np.zeros((len(C), 2)))

    def _tables(self, batch_shape):
        kp, kd = per_arm(self.kp, batch_shape, 2), per_arm(self.kd, batch_shape, 2)
        if kp is None or kd is None:
            return None
        C = np.zeros((len(kp), L.PD_SIZE))
        C[:, L.PD_KP1:L.PD_KP2 + 1] = kp
        C[:, L.PD_KD1:L.PD_KD2 + 1] = kd
        if self.plan is None:
            PL = None
            q_goal = per_arm(self.q_goal, batch_shape, 2)
            if q_goal is None:
                return None
            C[:, L.PD_QG1:L.PD_QG2 + 1] = q_goal
            C[:, L.PD_T_END] = np.inf
        else:
            PL = trajectory.kernel_table(self.plan, batch_shape)
            if PL is None:
                return None
            C[:, L.PD_HAS_PLAN] = 1.0
            C[:, L.PD_T_END] = float(np.max(self.plan.t_end))
        return C, PL

    def rates(self, arm):
        inv_m = _model.mass_bounds(arm.params)[0]
        return float(np.max(self.kp)) * inv_m, float(np.max(self.kd)) * inv_m

    def describe(self):
        return {"type": "PDGravity", "kp": self.kp.tolist(),
                "kd": None if self.kd is None else np.asarray(self.kd).tolist(),
                "tf": None if self.tf is None else self.tf.tolist()}
