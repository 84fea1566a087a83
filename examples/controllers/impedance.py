"""A virtual spring and damper pulling the end effector to the goal, in the function form.

    twolink lab --scene spring --controller examples/controllers/impedance.py

tau = J^T (k (x_goal - x) - b v) + G(q): Task 3's law, with k and b as live parameters.
"""

import numpy as np

PARAMS = {
    "k": (300.0, 0.0, 3000.0),   # N/m
    "b": (25.0, 0.0, 300.0),     # N s/m
}


def torque(t, q, qd, goal, arm):
    x = arm.fk(q)
    v = arm.ee_velocity(q, qd)
    f = goal.params["k"] * (np.asarray(goal.target) - x) - goal.params["b"] * v
    return arm.static_torque(q, f) + arm.gravity(q)
