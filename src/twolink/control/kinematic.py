"""Task 1 without dynamics: step the joints straight to the goal."""

from __future__ import annotations

import math

import numpy as np

from .._validate import check_int, check_positive
from .base import Controller, check_finite_point, goal_from_target

__all__ = ["KinematicFollower"]


class KinematicFollower(Controller):
    """Move the joints to the target in N equal steps, ignoring dynamics.

    This controller is *kinematic*: it sets the joint angles directly (no
    torques, no inertia, no gravity), like the mini-project's "without
    dynamics" version. The target is clamped into reach, solved on the IK
    branch nearest the current angles, and approached in ``steps`` equal
    joint increments, one every ``step_time`` seconds. The last step lands
    exactly on the goal angles.

    Parameters
    ----------
    target : array_like, shape (..., 2), optional
        Cartesian target (m). Out-of-reach targets go to the closest
        reachable point.
    steps : int
        Number of equal joint steps N, >= 1. More steps means a slower motion
        (it takes ``steps * step_time`` seconds).
    step_time : float
        Time between steps (s), > 0. The default 0.02 s is one frame at 50 Hz.
    q_goal : array_like, shape (..., 2), optional
        Joint goal (rad) instead of a Cartesian target.
    joint_limits : JointLimits, optional
        Passed to the closest-reachable-point search.

    Notes
    -----
    The reported joint rate is the average rate of the current step,
    ``(q_goal - q_start) / (steps * step_time)``, and zero once arrived.
    Simulation results of this controller have zero torques.
    """

    kinematic = True

    def __init__(self, target=None, steps: int = 50, step_time: float = 0.02, q_goal=None, joint_limits=None):
        super().__init__(None)
        self.steps = check_int("steps", steps, 1)
        self.step_time = check_positive("step_time", step_time)
        self.target = None if target is None else check_finite_point("target", target)
        self.q_goal_given = None if q_goal is None else check_finite_point("q_goal", q_goal)
        self.joint_limits = joint_limits
        self.reached = None
        self.phase = "hold"

    def reset(self, arm, t, q, qd):
        self._plan(arm, t, q)

    def set_target(self, arm, target, t, q, qd=None):
        """Aim at a new Cartesian target from the current angles ``q`` at time ``t``."""
        self.target = check_finite_point("target", target)
        self.q_goal_given = None
        self._plan(arm, t, q)

    def _plan(self, arm, t, q):
        q = np.asarray(q, dtype=float)
        if self.q_goal_given is not None:
            self.q_goal = np.broadcast_to(self.q_goal_given, q.shape).copy()
            self.reached = arm.fk(self.q_goal)
        elif self.target is not None:
            self.reached, self.q_goal = goal_from_target(arm, self.target, q, self.joint_limits)
            self.q_goal = np.broadcast_to(self.q_goal, q.shape).copy()
        else:
            self.q_goal = q.copy()
            self.reached = arm.fk(q)
        self.q_start = q.copy()
        self.t_start = float(t)
        self.phase = "move" if np.any(self.q_goal != self.q_start) else "hold"

    def advance(self, arm, t, q, qd, dt):
        """Joint angles and rates at ``t + dt``."""
        k = math.floor((t + dt - self.t_start) / self.step_time + 1e-9)
        k = min(max(k, 0), self.steps)
        delta = self.q_goal - self.q_start
        if k >= self.steps:
            self.phase = "hold"
            return self.q_goal.copy(), np.zeros_like(self.q_goal)
        q_new = self.q_start + delta * (k / self.steps)
        return q_new, delta / (self.steps * self.step_time)

    @property
    def duration(self) -> float:
        """Time the whole motion takes (s)."""
        return self.steps * self.step_time

    def describe(self):
        return {"type": "KinematicFollower", "steps": self.steps, "step_time": self.step_time,
                "target": None if self.target is None else self.target.tolist(),
                "reached": None if self.reached is None else np.asarray(self.reached).tolist()}
