"""Task 0 in your own code: fill in the bodies, then run

    twolink check examples/exercises/task0_template.py

(or copy this file first). twolink calls each function you have written on a
few hundred random states of uniform-rod arms and tells you, function by
function, whether it agrees with its verified model, where it is worst, and,
if your mistake is one of the well-known ones, which.

Conventions: SI units and radians. ``q = (q1, q2)`` are the joint angles:
with ANGLES = "relative" (below), q1 is link 1 from the +x axis and q2 is link
2 measured from link 1; with ANGLES = "absolute" (the mini-project's way),
q2 is link 2 measured from the +x axis too, and torques are then the
generalised forces of those two angles. The world is y-up and gravity points
along -y. ``arm`` is a ``twolink.Arm``: use ``arm.l1, arm.l2`` (link lengths,
m), ``arm.m1, arm.m2`` (masses, kg), ``arm.lc1, arm.lc2`` (distance from each
joint to its link's centre of mass, m), ``arm.I1, arm.I2`` (each link's
moment of inertia about its centre of mass, kg m^2) and ``arm.g`` (m/s^2).
The checks use uniform rods (lc = l / 2, I = m l^2 / 12) with the base at the
origin.

A function that still raises NotImplementedError is reported as "not written
yet" and does not count against you. Each function gets one state at a time:
numpy arrays of shape (2,) and plain ``math`` both work.
"""

import math  # noqa: F401  (you will want it)

import numpy as np  # noqa: F401

ANGLES = "relative"   # or "absolute"


def fk(q, arm):
    """End-effector position (x, y) in m for joint angles q (rad)."""
    raise NotImplementedError


def jacobian(q, arm):
    """The 2x2 Jacobian d(x, y)/d(q1, q2), in m/rad: row i is coordinate i, column j is joint j."""
    raise NotImplementedError


def ik(p, arm):
    """Joint angles (rad) that put the end effector at p = (x, y) m; either elbow will do."""
    raise NotImplementedError


def static_torque(q, F, arm):
    """Joint torques (N m) that make the end effector push on its surroundings with the force F = (Fx, Fy) N.

    Gravity is not included.
    """
    raise NotImplementedError


def mass_matrix(q, arm):
    """The 2x2 mass matrix M(q) in kg m^2: the kinetic energy is qd^T M qd / 2."""
    raise NotImplementedError


def gravity(q, arm):
    """The joint torques (N m) that hold the arm still against gravity at q."""
    raise NotImplementedError


def inverse_dynamics(q, qd, qdd, arm):
    """The joint torques (N m) for accelerations qdd (rad/s^2) at angles q and rates qd (rad/s): M qdd + C qd + G."""
    raise NotImplementedError


def lagrangian(q, qd, arm):
    """L = K - V in J (any constant in V is fine)."""
    raise NotImplementedError


def momentum(q, qd, arm):
    """The generalised momenta dL/dqd (kg m^2/s), one per joint."""
    raise NotImplementedError
