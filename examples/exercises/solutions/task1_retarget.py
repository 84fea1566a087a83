"""A worked solution of Task 1's moving-target exercise (``twolink check --task follow``).

The law reads ``goal.target`` at every call, so a target moved mid-motion is followed:
a joint-space PD through the inverse dynamics, towards the inverse kinematics
solution nearest the current angles.
"""


def torque(t, q, qd, goal, arm):
    q_goal = arm.ik_near(goal.target, q)
    kp, kd = 400.0, 40.0
    return arm.inverse_dynamics(q, qd, kp * (q_goal - q) - kd * qd)
