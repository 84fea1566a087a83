"""Computed torque along a quintic to the goal, in the function form.

    twolink lab --controller examples/controllers/computed_torque.py --compare

reset() plans a fresh quintic of duration tf from the measured state whenever
the goal changes; torque() tracks it with M(q) (qdd_d + kd e' + kp e) + C qd + G.
"""

from twolink import trajectory

PARAMS = {"tf": (1.0, 0.1, 10.0), "wn": (20.0, 1.0, 60.0)}   # motion time (s), bandwidth (rad/s)
plan = None


def reset(t, q, qd, goal, arm):
    global plan
    q_goal = arm.ik_near(goal.target, q)
    plan = trajectory.quintic(q, q_goal, goal.params["tf"], t0=t, v0=qd)


def torque(t, q, qd, goal, arm):
    if plan is None:
        reset(t, q, qd, goal, arm)
    q_d, qd_d, qdd_d = plan.eval(t)
    wn = goal.params["wn"]
    v = qdd_d + 2.0 * wn * (qd_d - qd) + wn * wn * (q_d - q)
    return arm.inverse_dynamics(q, qd, v)
