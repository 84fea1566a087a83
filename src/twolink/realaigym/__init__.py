"""The RealAIGym benchmark's protocol: its angle convention, trajectory files, criteria and arms.

The RealAIGym leaderboards of DFKI's underactuated lab score acrobot and
pendubot controllers on a 10 s swing-up and balance of one double pendulum.
This package speaks their language:

* :func:`to_benchmark` and :func:`from_benchmark` convert states between
  twolink's angles (q1 from world +x) and the benchmark's (q1 from the
  downward vertical, hanging = 0, upright = pi);
* :func:`read_csv` and :func:`write_csv` read and write the benchmark's
  trajectory CSV;
* :func:`score` computes the leaderboard criteria and the RealAI Score (v2),
  as the leaderboards do;
* :func:`arm` is the benchmark's double pendulum as a twolink
  :class:`~twolink.arm.Arm` (:func:`gymnasium_acrobot` and :func:`drake_acrobot`
  are the other named acrobots); :data:`SYSTEMS`, :data:`DT` and :data:`T_FINAL`
  are the protocol's torque limits, step and run length;
* :func:`evaluate` runs a controller in the protocol and scores it, and
  :func:`best_controller` is twolink's best swing-up controller for a system;
* :func:`robustness` runs the v2 robustness battery (model errors, noise,
  the motor's response, delay, random pushes) and scores it;
* :func:`trajectory` is twolink's shipped iLQR swing-up of a system
  (:mod:`twolink.realaigym.trajectories` has the recipe that makes it).

Everything this package reads, writes or scores is in the benchmark's
convention; docs/underactuated.md explains it.
"""

from __future__ import annotations

from .battery import CRITERIA_KEYS, battery_score, model_variations, robustness, succeeded
from .convention import from_benchmark, to_benchmark
from .criteria import CRITERIA, Criterion, score
from .csvfile import COLUMNS, read_csv, write_csv
from .evaluate import PASSIVE_LIMIT, best_controller, evaluate, run_limits
from .presets import PRESETS, arm, drake_acrobot, gymnasium_acrobot
from .protocol import DT, HEIGHT, SYSTEMS, T_FINAL, TORQUE_LIMIT
from .trajectories import trajectory

__all__ = [
    "to_benchmark", "from_benchmark",
    "read_csv", "write_csv", "COLUMNS",
    "score", "CRITERIA", "Criterion",
    "arm", "gymnasium_acrobot", "drake_acrobot", "PRESETS",
    "evaluate", "best_controller", "run_limits", "PASSIVE_LIMIT", "trajectory",
    "robustness", "battery_score", "model_variations", "succeeded", "CRITERIA_KEYS",
    "DT", "T_FINAL", "TORQUE_LIMIT", "SYSTEMS", "HEIGHT",
]
