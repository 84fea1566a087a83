"""Controllers for the 2R arm, one small interface (see :mod:`twolink.control.base`).

=====================  ==========================================================
``KinematicFollower``  Task 1 without dynamics: N equal joint steps (kinematic)
``ComputedTorque``     Task 1 with dynamics: quintic tracking, full dynamics
``PDGravity``          joint-space PD with gravity compensation
``Impedance``          Task 3: virtual spring-damper at the end effector
``WallPush``           Task 2: approach a wall, regulate the contact force
``LQR``                linear-quadratic regulation about a rest point
``EnergySwingUp``      acrobot / pendubot: energy pumping, then an upright LQR
``TVLQR``              acrobot / pendubot: time-varying LQR along an iLQR swing-up
``UserController``     your own law from a Python file, with a safety net
=====================  ==========================================================
"""

from .base import Controller, goal_from_target, reachable_point
from .computed_torque import ComputedTorque
from .impedance import Impedance, effective_mass
from .kinematic import KinematicFollower
from .lqr import LQR
from .pd import PDGravity
from .swingup import EnergySwingUp
from .tvlqr import TVLQR
from .user import Goal, UserController, UserRuntimeError
from .wall import WallPush

__all__ = ["Controller", "KinematicFollower", "ComputedTorque", "PDGravity", "Impedance", "WallPush", "LQR",
           "EnergySwingUp", "TVLQR", "UserController", "Goal", "UserRuntimeError", "reachable_point",
           "goal_from_target", "effective_mass"]
