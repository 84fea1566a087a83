"""The numbers of the RealAIGym v2 simulation protocol (the acrobot and pendubot leaderboards).

From the benchmark's ``leaderboard/{acrobot,pendubot}/simulation_v2/sim_parameters.py``:
the design C.1 / model 1.0 double pendulum with friction and motor inertia set
to zero, started hanging at rest, integrated with RK4 at ``DT`` for ``T_FINAL``,
and a torque limit of 6 N m on the active joint and 0 on the passive one.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["DT", "T_FINAL", "TORQUE_LIMIT", "SYSTEMS", "HEIGHT"]

#: Integration step of the protocol (s).
DT = 0.002
#: Length of a run (s).
T_FINAL = 10.0
#: Torque limit of the active joint (N m).
TORQUE_LIMIT = 6.0
#: Torque limits ``(joint 1, joint 2)`` (N m) of each system: a zero limit is a passive joint.
SYSTEMS = MappingProxyType({"acrobot": (0.0, TORQUE_LIMIT), "pendubot": (TORQUE_LIMIT, 0.0)})
#: The goal line, as a fraction of ``l1 + l2`` above the shoulder: the arm is up while its tip is above it.
HEIGHT = 0.9
