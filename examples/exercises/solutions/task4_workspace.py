"""Worked solutions of the exercises in docs/tutorials/task4_workspace.md (the test suite runs them there).

Angles are absolute: both links measured from +x, as in the mini-project.
"""

import math

ANGLES = "absolute"


def fk(phi, arm):
    return (arm.l1 * math.cos(phi[0]) + arm.l2 * math.cos(phi[1]),
            arm.l1 * math.sin(phi[0]) + arm.l2 * math.sin(phi[1]))


def _branches(p, arm):
    """Both inverse kinematics solutions in absolute angles, or none out of reach."""
    x, y = p
    c2 = (x * x + y * y - arm.l1 ** 2 - arm.l2 ** 2) / (2 * arm.l1 * arm.l2)
    if not -1.0 - 1e-12 <= c2 <= 1.0 + 1e-12:
        return []
    out = []
    for sign in (1.0, -1.0):
        q2 = sign * math.acos(max(-1.0, min(1.0, c2)))
        q1 = math.atan2(y, x) - math.atan2(arm.l2 * math.sin(q2), arm.l1 + arm.l2 * math.cos(q2))
        out.append((q1, q1 + q2))                          # phi2 = q1 + q2
    return out


def ik(p, arm):
    return _branches(p, arm)[0]


def reachable(p, arm, limits):
    def inside(angle, lo_hi):
        lo, hi = lo_hi
        return (angle - lo) % (2 * math.pi) <= hi - lo
    return any(inside(a, limits.q1) and inside(b, limits.q2) for a, b in _branches(p, arm))
