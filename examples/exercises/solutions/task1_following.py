"""Worked solutions of the exercises in docs/tutorials/task1_following.md (the test suite runs them there).

``plan`` is the notebook's quintic, defined before the exercise.
"""

import math


def ik(p, arm):
    x, y = p[0] - arm.base[0], p[1] - arm.base[1]
    c2 = (x * x + y * y - arm.l1 ** 2 - arm.l2 ** 2) / (2 * arm.l1 * arm.l2)
    q2 = math.acos(max(-1.0, min(1.0, c2)))                       # elbow down: sin q2 >= 0
    q1 = math.atan2(y, x) - math.atan2(arm.l2 * math.sin(q2), arm.l1 + arm.l2 * math.cos(q2))
    return q1, q2


def follow_torque(t, q, qd, goal, arm):
    q_d, qd_d, qdd_d = plan.eval(t)  # noqa: F821  (the notebook's plan)
    kp, kd = 400.0, 40.0
    return arm.inverse_dynamics(q, qd, qdd_d + kd * (qd_d - qd) + kp * (q_d - q))


def retarget_torque(t, q, qd, goal, arm):
    # PD through the inverse dynamics towards the IK solution nearest the current angles:
    # goal.target is read at every call, so a moved target is followed from where the arm is.
    q_goal = arm.ik_near(goal.target, q)
    kp, kd = 400.0, 40.0
    return arm.inverse_dynamics(q, qd, kp * (q_goal - q) - kd * qd)
