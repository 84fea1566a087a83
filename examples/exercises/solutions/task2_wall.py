"""Worked solutions of the exercises in docs/tutorials/task2_wall.md (the test suite runs them there)."""

import math


def static_torque(q, F, arm):
    # J^T F, written as moments: tau1 about the base, tau2 about the elbow.
    q12 = q[0] + q[1]
    elbow = (arm.l1 * math.cos(q[0]), arm.l1 * math.sin(q[0]))
    tip = (elbow[0] + arm.l2 * math.cos(q12), elbow[1] + arm.l2 * math.sin(q12))
    cross = lambda a, f: a[0] * f[1] - a[1] * f[0]  # noqa: E731
    return cross(tip, F), cross((tip[0] - elbow[0], tip[1] - elbow[1]), F)


def gravity(q, arm):
    g1 = (arm.m1 * arm.lc1 + arm.m2 * arm.l1) * arm.g
    g2 = arm.m2 * arm.lc2 * arm.g
    c12 = math.cos(q[0] + q[1])
    return g1 * math.cos(q[0]) + g2 * c12, g2 * c12


def push_torque(t, q, qd, goal, arm):
    b = 20.0
    v = arm.ee_velocity(q, qd)
    return arm.static_torque(q, goal.force - b * v) + arm.gravity(q)
