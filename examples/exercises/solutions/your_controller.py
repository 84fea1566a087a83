"""Worked solutions of the exercises in docs/tutorials/your_controller.md (the test suite runs them there)."""

import math

import numpy as np


def gravity(q, arm):
    g1 = (arm.m1 * arm.lc1 + arm.m2 * arm.l1) * arm.g
    g2 = arm.m2 * arm.lc2 * arm.g
    c12 = math.cos(q[0] + q[1])
    return g1 * math.cos(q[0]) + g2 * c12, g2 * c12


def my_torque(t, q, qd, goal, arm):
    # Joint-space PD towards the nearest inverse-kinematics solution, plus gravity compensation.
    q_goal = arm.ik_near(goal.target, q)
    return 150.0 * (q_goal - q) - 30.0 * np.asarray(qd) + np.asarray(gravity(q, arm))
