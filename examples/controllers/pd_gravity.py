"""Joint-space PD with gravity compensation, in the function form.

    twolink lab --controller examples/controllers/pd_gravity.py

The arm goes to the joint angles that put the tip on the goal (the elbow branch
nearest where it is now); gravity is cancelled with the arm's own model.
"""

import numpy as np

PARAMS = {
    "kp": (120.0, 0.0, 1000.0),   # N m / rad
    "kd": (25.0, 0.0, 200.0),     # N m s / rad
}


def torque(t, q, qd, goal, arm):
    q_goal = arm.ik_near(goal.target, q)          # goal.target is always reachable
    kp, kd = goal.params["kp"], goal.params["kd"]
    push = arm.static_torque(q, goal.force)       # J^T F: zero except in the wall scene
    return kp * (q_goal - q) - kd * np.asarray(qd) + arm.gravity(q) + push
