"""The mini-project's Task 0 formulas transcribed exactly as printed, in its absolute angles.

``twolink check examples/exercises/mini_project_as_written.py`` names every slip
(docs/theory.md, section 9 explains each). Where the print is only notation,
the comment says how it is read. The links are uniform rods, as there.

Both q1 and q2 are measured from the +x axis here (the mini-project's q1, q2),
so torques are the generalised forces of those angles.
"""

import math

ANGLES = "absolute"


def fk(q, arm):
    # (1): x = l1 cos q1 + l2 cos q2, y = l1 sin q1 + l2 sin q2
    return (arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q[1]),
            arm.l1 * math.sin(q[0]) + arm.l2 * math.sin(q[1]))


def jacobian(q, arm):
    # (2)
    return [[-arm.l1 * math.sin(q[0]), -arm.l2 * math.sin(q[1])],
            [arm.l1 * math.cos(q[0]), arm.l2 * math.cos(q[1])]]


def ik(p, arm):
    # (3): theta = cos^-1((x^2 + y^2 - l1^2 - l2^2) / (2 l1 l2)),
    #      alpha = tan^-1(y / x) - tan^-1(l2 sin theta / (l1 + l2 cos theta)), alpha2 = alpha1 + theta.
    # "alpha = alpha - beta" is read as: the shoulder angle alpha1 is alpha - beta.
    x, y = p
    l1, l2 = arm.l1, arm.l2
    theta = math.acos((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    alpha1 = math.atan(y / x) - math.atan(l2 * math.sin(theta) / (l1 + l2 * math.cos(theta)))
    return alpha1, alpha1 + theta


def static_torque(q, F, arm):
    # (4): tau1 = -Fx l1 sin q1 + Fy l1 cos q1, tau2 = -Fx l2 sin q2 + Fy l2 cos q2
    fx, fy = F
    return (-fx * arm.l1 * math.sin(q[0]) + fy * arm.l1 * math.cos(q[0]),
            -fx * arm.l2 * math.sin(q[1]) + fy * arm.l2 * math.cos(q[1]))


def lagrangian(q, qd, arm):
    # The line L = ..., as printed: 1/2 m2 (l1 qd1^2 + ...)
    l1, l2, m1, m2, g = arm.l1, arm.l2, arm.m1, arm.m2, arm.g
    c = math.cos(q[1] - q[0])
    return (0.5 * (m1 * l1 ** 2 / 3) * qd[0] ** 2 + 0.5 * (m2 * l2 ** 2 / 12) * qd[1] ** 2
            + 0.5 * m2 * (l1 * qd[0] ** 2 + (l2 / 2 * qd[1]) ** 2 + qd[0] * qd[1] * l1 * l2 * c)
            - m1 * g * l1 / 2 * math.sin(q[0]) - m2 * g * (l1 * math.sin(q[0]) + l2 / 2 * math.sin(q[1])))


def momentum(q, qd, arm):
    # dL/dqd1 and dL/dqd2 as printed
    l1, l2, m1, m2 = arm.l1, arm.l2, arm.m1, arm.m2
    c = math.cos(q[1] - q[0])
    p1 = m1 * l1 ** 2 / 3 * qd[0] + m2 * l1 ** 2 * qd[0] + m2 * qd[1] / 2 * l1 * l2 * c
    p2 = m2 * l2 ** 2 / 12 * qd[1] + m2 * l2 ** 2 / 4 * qd[1] + m2 * qd[0] * l1 * l2 * c
    return p1, p2


def inverse_dynamics(q, qd, qdd, arm):
    # (5) and (6) as printed ((6) is labelled L2 there)
    l1, l2, m1, m2, g = arm.l1, arm.l2, arm.m1, arm.m2, arm.g
    c, s = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
    tau1 = (m1 * l1 ** 2 / 3 * qdd[0] + m2 * l1 ** 2 * qdd[0]
            + m2 / 2 * qdd[1] * l1 * l2 * c
            - m2 / 2 * qd[1] * (qd[1] - qd[0]) * l1 * l2 * s
            - 0.5 * m2 * qd[0] * qd[1] * l1 * l2 * s
            + m1 * g * l1 / 2 * math.cos(q[0]) + m2 * g * l1 * math.cos(q[0]))
    tau2 = (0.5 * m2 * l2 ** 2 * qdd[1] + 0.25 * m2 * l2 ** 2 * qdd[1]
            + m2 * qd[0] / 2 * l1 * l2 * c
            - m2 * qd[0] / 2 * (qd[1] - qd[0]) * l1 * l2 * s
            + 0.5 * m2 * qd[0] * qd[1] * l1 * l2 * s
            + m2 * g * l2 / 2 * math.cos(q[1]))
    return tau1, tau2


def mass_matrix(q, arm):
    # Read off (5) and (6): the coefficients of qdd1 and qdd2 (eq. (6) has no qdd1 term as printed).
    l1, l2, m1, m2 = arm.l1, arm.l2, arm.m1, arm.m2
    c = math.cos(q[1] - q[0])
    return [[m1 * l1 ** 2 / 3 + m2 * l1 ** 2, m2 / 2 * l1 * l2 * c],
            [0.0, 0.5 * m2 * l2 ** 2 + 0.25 * m2 * l2 ** 2]]


def gravity(q, arm):
    # (5) and (6) at rest
    l1, l2, m1, m2, g = arm.l1, arm.l2, arm.m1, arm.m2, arm.g
    return (m1 * g * l1 / 2 * math.cos(q[0]) + m2 * g * l1 * math.cos(q[0]), m2 * g * l2 / 2 * math.cos(q[1]))
