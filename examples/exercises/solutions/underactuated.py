"""Worked solutions of the exercises in docs/tutorials/underactuated.md (the test suite runs them there)."""

import numpy as np


def energy(q, qd, arm):
    kinetic, potential = arm.energy(q, qd)
    hanging = arm.energy(np.array([-np.pi / 2, 0.0]), np.zeros(2))[1]
    return kinetic + potential - hanging


def pfl_torque(q, qd, v, arm):
    M = arm.mass_matrix(q)
    h = arm.coriolis(q, qd) + arm.gravity(q)
    return (M[1, 1] - M[1, 0] * M[0, 1] / M[0, 0]) * v + h[1] - M[1, 0] / M[0, 0] * h[0]
