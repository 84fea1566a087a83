"""Worked solutions of the exercises in docs/tutorials/task3_spring.md (the test suite runs them there)."""

import math

import numpy as np


def jacobian(q, arm):
    q12 = q[0] + q[1]
    s1, c1, s12, c12 = math.sin(q[0]), math.cos(q[0]), math.sin(q12), math.cos(q12)
    return [[-arm.l1 * s1 - arm.l2 * s12, -arm.l2 * s12],
            [arm.l1 * c1 + arm.l2 * c12, arm.l2 * c12]]


def spring_torque(t, q, qd, goal, arm):
    k, b = goal.params["k"], goal.params["b"]
    force = k * (np.asarray(goal.target) - arm.fk(q)) - b * arm.ee_velocity(q, qd)
    return arm.static_torque(q, force) + arm.gravity(q)


spring_torque.PARAMS = {"k": (400.0, 0.0, 3000.0), "b": (15.0, 0.0, 300.0)}
PARAMS = spring_torque.PARAMS    # a file's sliders (twolink check --task spring FILE.py:spring_torque)
