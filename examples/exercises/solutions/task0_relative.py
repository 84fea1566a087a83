"""A worked solution of Task 0 in relative angles (q2 measured from link 1), one state at a time.

Written out by hand with ``math``, for any links (centre of mass ``lc``, inertia ``I``
about it); ``twolink check examples/exercises/solutions/task0_relative.py`` passes.
"""

import math

ANGLES = "relative"


def fk(q, arm):
    q12 = q[0] + q[1]
    return (arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q12), arm.l1 * math.sin(q[0]) + arm.l2 * math.sin(q12))


def jacobian(q, arm):
    q12 = q[0] + q[1]
    s1, c1, s12, c12 = math.sin(q[0]), math.cos(q[0]), math.sin(q12), math.cos(q12)
    return [[-arm.l1 * s1 - arm.l2 * s12, -arm.l2 * s12],
            [arm.l1 * c1 + arm.l2 * c12, arm.l2 * c12]]


def ik(p, arm):
    x, y = p
    l1, l2 = arm.l1, arm.l2
    c2 = max(-1.0, min(1.0, (x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2)))
    q2 = math.acos(c2)                                          # elbow down: sin q2 >= 0
    q1 = math.atan2(y, x) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
    return q1, q2


def static_torque(q, F, arm):
    J = jacobian(q, arm)
    return (J[0][0] * F[0] + J[1][0] * F[1], J[0][1] * F[0] + J[1][1] * F[1])   # J^T F


def _lumped(arm):
    a = arm.I1 + arm.I2 + arm.m1 * arm.lc1 ** 2 + arm.m2 * (arm.l1 ** 2 + arm.lc2 ** 2)
    b = arm.m2 * arm.l1 * arm.lc2
    d = arm.I2 + arm.m2 * arm.lc2 ** 2
    return a, b, d


def mass_matrix(q, arm):
    a, b, d = _lumped(arm)
    c2 = math.cos(q[1])
    return [[a + 2 * b * c2, d + b * c2], [d + b * c2, d]]


def gravity(q, arm):
    g1 = (arm.m1 * arm.lc1 + arm.m2 * arm.l1) * arm.g
    g2 = arm.m2 * arm.lc2 * arm.g
    c12 = math.cos(q[0] + q[1])
    return (g1 * math.cos(q[0]) + g2 * c12, g2 * c12)


def inverse_dynamics(q, qd, qdd, arm):
    _, b, _ = _lumped(arm)
    M = mass_matrix(q, arm)
    G = gravity(q, arm)
    h = b * math.sin(q[1])
    c1 = -h * (2 * qd[0] * qd[1] + qd[1] ** 2)
    c2 = h * qd[0] ** 2
    return (M[0][0] * qdd[0] + M[0][1] * qdd[1] + c1 + G[0], M[1][0] * qdd[0] + M[1][1] * qdd[1] + c2 + G[1])


def lagrangian(q, qd, arm):
    M = mass_matrix(q, arm)
    kinetic = 0.5 * (M[0][0] * qd[0] ** 2 + 2 * M[0][1] * qd[0] * qd[1] + M[1][1] * qd[1] ** 2)
    potential = arm.g * ((arm.m1 * arm.lc1 + arm.m2 * arm.l1) * math.sin(q[0])
                         + arm.m2 * arm.lc2 * math.sin(q[0] + q[1]))
    return kinetic - potential


def momentum(q, qd, arm):
    M = mass_matrix(q, arm)
    return (M[0][0] * qd[0] + M[0][1] * qd[1], M[1][0] * qd[0] + M[1][1] * qd[1])
