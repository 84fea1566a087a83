"""twolink's optimised swing-up trajectories of the benchmark's arm: the recipe, the shipped files, loading.

Each system's nominal swing-up is an iLQR solution
(:func:`twolink.control.trajopt.ilqr_swingup`) on the benchmark's arm
(:func:`twolink.realaigym.arm`) in the protocol's setting (hanging at rest,
RK4 at 2 ms, torque held over each step, at most 6 N m), with a cost whose
weights are the RealAI Score's sensitivities to each criterion near the
leaderboards' best entries (:data:`WEIGHTS`). It is solved twice: first with a
soft terminal weight from a fixed pumping guess, then from that solution with
a terminal weight 100 times larger, so the arm ends at the upright within
about 1e-4 rad and hands over to the balance without a jump.

The results ship as package data, ``data/{system}_swingup.csv``, in the
benchmark's trajectory CSV format and convention (:func:`read_csv`): q1 from
the downward vertical. ``scripts/swingup_trajectories.py`` regenerates them
(deterministic: the same numbers on the same numpy). :func:`trajectory`
loads one in twolink's angles for :class:`twolink.control.TVLQR`.
"""

from __future__ import annotations

import math
from importlib import resources
from typing import NamedTuple

import numpy as np

from ..control.trajopt import Trajectory, Weights, ilqr_swingup
from .convention import from_benchmark, to_benchmark
from .csvfile import read_csv, write_csv
from .presets import arm as benchmark_arm
from .protocol import DT, SYSTEMS, TORQUE_LIMIT

__all__ = ["Recipe", "RECIPES", "WEIGHTS", "trajectory", "optimise", "data_path"]

#: The iLQR cost's weights: d(score)/d(criterion) near the best entries (tau cost 0.144 per N^2 m^2 s,
#: energy 0.044 per J, velocity cost 0.0045 per rad^2/s, smoothness through the torque rate), times 10,
#: written out here so that a change of :class:`~twolink.control.trajopt.Weights`' defaults cannot move
#: the shipped trajectories.
WEIGHTS = Weights(r_u=1.44, q_e=0.44, q_v=0.045, r_w=7.4e-3, eps_e=0.05, q_lim=1e4, u_lim=5.9,
                  qf=(1e3, 1e3, 1e2, 1e2), qf_u=10.0)


class Recipe(NamedTuple):
    """How one system's trajectory is made.

    Attributes
    ----------
    duration : float
        Horizon (s).
    guess_amplitude, guess_period : float
        The initial guess, one period of ``A sin(2 pi t / P)`` (N m, s) on the active joint, then 0.
    terminal_scale : float
        The second solve's terminal weights, as a multiple of :data:`WEIGHTS`'.
    iterations : int
        Most iLQR iterations per solve.
    """

    duration: float
    guess_amplitude: float = 2.0
    guess_period: float = 0.9
    terminal_scale: float = 100.0
    iterations: int = 300


#: The recipes of the shipped trajectories (the horizons from a sweep of the RealAI Score).
RECIPES = {"acrobot": Recipe(1.5), "pendubot": Recipe(2.0, guess_amplitude=-1.5)}


def _active(system):
    if system not in SYSTEMS:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {system!r}")
    return 1 if system == "acrobot" else 0


def optimise(system: str, recipe: Recipe | None = None, *, arm=None):
    """Optimise ``system``'s swing-up by its recipe (what the shipped file holds).

    Parameters
    ----------
    system : {"acrobot", "pendubot"}
    recipe : Recipe, optional
        Default :data:`RECIPES`'s.
    arm : Arm, optional
        The model; default the benchmark's arm.

    Returns
    -------
    traj : Trajectory
        In twolink's angles.
    info : dict
        The second solve's :func:`~twolink.control.trajopt.ilqr_swingup` info.
    """
    active = _active(system)
    r = RECIPES[system] if recipe is None else recipe
    model = benchmark_arm() if arm is None else arm
    N = int(round(r.duration / DT))
    t = np.arange(N + 1) * DT
    u0 = r.guess_amplitude * np.sin(2.0 * math.pi * t / r.guess_period) * (t < r.guess_period)
    goal = np.array([math.pi / 2, 0.0, 0.0, 0.0])
    with np.errstate(over="ignore", invalid="ignore"):    # trial steps of the line search may blow up; they lose
        _, info = ilqr_swingup(model, active, r.duration, weights=WEIGHTS, dt=DT, w_init=np.diff(u0) / DT,
                               x_goal=goal, iterations=r.iterations, torque_limit=TORQUE_LIMIT)
        w2 = WEIGHTS._replace(qf=tuple(r.terminal_scale * np.asarray(WEIGHTS.qf)),
                              qf_u=r.terminal_scale * WEIGHTS.qf_u)
        return ilqr_swingup(model, active, r.duration, weights=w2, dt=DT, w_init=info["w"], x_goal=goal,
                            iterations=r.iterations, torque_limit=TORQUE_LIMIT)


def data_path(system: str):
    """The shipped file of ``system``'s trajectory (a ``Traversable`` in the package)."""
    _active(system)
    return resources.files(__package__).joinpath("data", f"{system}_swingup.csv")


def trajectory(system: str) -> Trajectory:
    """The shipped optimised swing-up of ``system``, in twolink's angles.

    Returns
    -------
    Trajectory
        ``t`` (N+1,) (s), ``x`` (N+1, 4) ``(q1, q2, qd1, qd2)`` with q1 from
        world +x (rad, rad/s), ``u`` (N+1, 2) held torques (N m).
    """
    with resources.as_file(data_path(system)) as path:
        T, X, U = read_csv(path)
    q, qd = from_benchmark(X)
    return Trajectory(T, np.concatenate([q, qd], axis=-1), U)


def write(path, traj: Trajectory) -> None:
    """Write ``traj`` (twolink's angles) as a benchmark trajectory CSV at ``path``."""
    write_csv(path, traj.t, to_benchmark(traj.x[:, :2], traj.x[:, 2:]), traj.u)
