"""A worked solution of Task 0 in absolute angles (both links from +x, the mini-project's way).

Torques here are the generalised forces of the two absolute angles (docs/theory.md,
section 6); ``twolink check examples/exercises/solutions/task0_absolute.py`` passes.
"""

import math

ANGLES = "absolute"


def fk(q, arm):
    return (arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q[1]), arm.l1 * math.sin(q[0]) + arm.l2 * math.sin(q[1]))


def jacobian(q, arm):
    return [[-arm.l1 * math.sin(q[0]), -arm.l2 * math.sin(q[1])],
            [arm.l1 * math.cos(q[0]), arm.l2 * math.cos(q[1])]]


def ik(p, arm):
    x, y = p
    l1, l2 = arm.l1, arm.l2
    c = max(-1.0, min(1.0, (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)))
    theta = math.acos(c)                      # the elbow's bend, q2 - q1
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(theta), l1 + l2 * math.cos(theta))
    return q1, q1 + theta


def static_torque(q, F, arm):
    return (arm.l1 * (-F[0] * math.sin(q[0]) + F[1] * math.cos(q[0])),
            arm.l2 * (-F[0] * math.sin(q[1]) + F[1] * math.cos(q[1])))


def _params(arm):
    p1 = arm.I1 + arm.m1 * arm.lc1 ** 2 + arm.m2 * arm.l1 ** 2
    b = arm.m2 * arm.l1 * arm.lc2
    d = arm.I2 + arm.m2 * arm.lc2 ** 2
    return p1, b, d


def mass_matrix(q, arm):
    p1, b, d = _params(arm)
    c = math.cos(q[1] - q[0])
    return [[p1, b * c], [b * c, d]]


def gravity(q, arm):
    return ((arm.m1 * arm.lc1 + arm.m2 * arm.l1) * arm.g * math.cos(q[0]), arm.m2 * arm.lc2 * arm.g * math.cos(q[1]))


def inverse_dynamics(q, qd, qdd, arm):
    p1, b, d = _params(arm)
    c, s = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    G = gravity(q, arm)
    return (p1 * qdd[0] + b * c * qdd[1] - b * s * qd[1] ** 2 + G[0],
            d * qdd[1] + b * c * qdd[0] + b * s * qd[0] ** 2 + G[1])


def lagrangian(q, qd, arm):
    p1, b, d = _params(arm)
    kinetic = 0.5 * p1 * qd[0] ** 2 + 0.5 * d * qd[1] ** 2 + b * math.cos(q[1] - q[0]) * qd[0] * qd[1]
    potential = arm.g * ((arm.m1 * arm.lc1 + arm.m2 * arm.l1) * math.sin(q[0]) + arm.m2 * arm.lc2 * math.sin(q[1]))
    return kinetic - potential


def momentum(q, qd, arm):
    p1, b, d = _params(arm)
    c = math.cos(q[1] - q[0])
    return (p1 * qd[0] + b * c * qd[1], d * qd[1] + b * c * qd[0])
