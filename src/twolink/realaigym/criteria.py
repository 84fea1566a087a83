"""The RealAIGym criteria and the RealAI Score (v2), as the benchmark's leaderboards compute them.

Each criterion is written here once, from the definitions in the benchmark's
``double_pendulum/analysis/leaderboard.py``; the weights and normalisations are
those of its v2 simulation leaderboards (``leaderboard/{acrobot,pendubot}/
simulation_v2/create_leaderboard.py``). States are in the benchmark's
convention (:mod:`twolink.realaigym.convention`). With ``N`` samples, every sum
runs over the first ``N - 1`` (the torque held over each step), and:

* ``swingup_time``: the time from which the tip stays above ``0.9 (l1 + l2)``,
  found by scanning backwards from the second-to-last sample and stopping at
  the first sample below the line. Quirks kept from the benchmark: the last
  sample is never looked at, the scan stops at sample 1 (so a run that is up
  throughout has ``T[1]``), a run whose last time is below ``0.99 t_final``
  has ``inf``, and a run that falls before the end has ``T[-1]``.
* ``success``: ``swingup_time < T[-1]``.
* ``energy``: ``sum |dq_i tau_i|`` over both joints (J), the work of the motors
  with its sign dropped.
* ``max_tau``: the largest ``|tau|`` of either joint (N m).
* ``integ_tau``: ``sum |tau_i| dt`` over both joints (N m s).
* ``tau_cost``: ``sum tau^T tau dt`` (N^2 m^2 s).
* ``tau_smoothness``: the standard deviation of the step-to-step torque
  changes, of each joint, summed (N m).
* ``velocity_cost``: ``sum qd^T qd dt`` (rad^2/s).
* ``score``: ``success (1 - (1/5) sum_i tanh(pi w_i c_i / n_i))`` over the
  criteria of :data:`CRITERIA` (the five with a non-zero weight count; max_tau
  and integ_tau have weight 0 in v2).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._validate import check_positive
from .csvfile import check_run
from .protocol import HEIGHT, T_FINAL

__all__ = ["Criterion", "CRITERIA", "L1", "L2", "score", "swingup_time", "up"]

#: Link lengths (m) of the benchmark's design C.1 arm, the ones its leaderboards score with.
L1, L2 = 0.2, 0.3


class Criterion(NamedTuple):
    """One criterion of the RealAI Score: its key, weight and normalisation in the v2 formula, and unit."""

    name: str
    weight: float
    normalisation: float
    unit: str


#: The v2 simulation leaderboards' criteria, in the order the benchmark sums them.
CRITERIA = (
    Criterion("swingup_time", 1.0, 20.0, "s"),
    Criterion("max_tau", 0.0, 1.0, "N m"),
    Criterion("energy", 1.0, 60.0, "J"),
    Criterion("integ_tau", 0.0, 1.0, "N m s"),
    Criterion("tau_cost", 1.0, 20.0, "N^2 m^2 s"),
    Criterion("tau_smoothness", 1.0, 0.1, "N m"),
    Criterion("velocity_cost", 1.0, 400.0, "rad^2/s"),
)


def up(X, l1: float = L1, l2: float = L2, height: float = HEIGHT):
    """Whether the tip is above the goal line ``height (l1 + l2)``, at each sample.

    Parameters
    ----------
    X : array_like, shape (N, 4) or (..., 4)
        Benchmark states ``(q1, q2, qd1, qd2)``, q1 from the downward vertical (rad).
    l1, l2 : float
        Link lengths (m); default the design C.1 arm's.
    height : float
        The line as a fraction of ``l1 + l2``; default 0.9.

    Returns
    -------
    up : ndarray of bool, shape (N,) or (...)
        ``-l1 cos q1 - l2 cos(q1 + q2) > height (l1 + l2)`` (strictly).
    """
    X = np.asarray(X, dtype=float)
    y = -l1 * np.cos(X[..., 0]) - l2 * np.cos(X[..., 0] + X[..., 1])
    return y > height * (l1 + l2)


def swingup_time(T, X, l1: float = L1, l2: float = L2, t_final: float = T_FINAL) -> float:
    """The benchmark's swing-up time (s): from when the tip stays above the line to the end.

    Parameters
    ----------
    T : array_like, shape (N,)
        Time (s).
    X : array_like, shape (N, 4)
        Benchmark states (rad, rad/s).
    l1, l2 : float
        Link lengths (m).
    t_final : float
        The protocol's run length (s): a run that ends before ``0.99 t_final`` has ``inf``.

    Returns
    -------
    float
        ``T[i]`` for the first ``i >= 1`` from which samples ``i .. N-2`` are all
        up (the backwards scan of the benchmark), ``T[-1]`` if sample ``N-2``
        is not up, ``inf`` for a short run.
    """
    T = np.asarray(T, dtype=float)
    if T[-1] < 0.99 * t_final:
        return math.inf
    is_up = up(X, l1, l2)
    i = len(T) - 1
    for j in range(len(T) - 2, 0, -1):
        if not is_up[j]:
            break
        i = j
    return float(T[i])


def score(T, X, U, *, l1: float = L1, l2: float = L2, t_final: float = T_FINAL) -> dict:
    """The RealAIGym criteria and RealAI Score (v2) of one run.

    Parameters
    ----------
    T : array_like, shape (N,)
        Time (s), strictly increasing, N >= 2.
    X : array_like, shape (N, 4)
        States ``(q1, q2, qd1, qd2)`` in the benchmark's convention: q1 from
        the downward vertical (rad), q2 relative (rad), rates (rad/s). Convert
        twolink's with :func:`twolink.realaigym.to_benchmark`.
    U : array_like, shape (N, 2)
        The controller's torques (N m); ``U[k]`` is held from ``T[k]`` to ``T[k+1]``.
    l1, l2 : float, optional
        Link lengths (m) for the goal line; default the benchmark arm's (0.2, 0.3).
    t_final : float, optional
        The protocol's run length (s), default 10.

    Returns
    -------
    dict
        ``success`` (bool), ``swingup_time`` (s, ``inf`` for a run that is too
        short), ``energy`` (J), ``max_tau`` (N m), ``integ_tau`` (N m s),
        ``tau_cost`` (N^2 m^2 s), ``tau_smoothness`` (N m), ``velocity_cost``
        (rad^2/s) and ``score`` (the RealAI Score, in [0, 1]); the module
        docstring defines each.

    Raises
    ------
    ValueError
        If a shape does not fit, a value is not finite, time does not
        increase, or a length or ``t_final`` is not positive.

    Examples
    --------
    A run that never leaves the bottom fails, and scores 0:

    >>> T = np.arange(5001) * 0.002
    >>> s = score(T, np.zeros((5001, 4)), np.zeros((5001, 2)))
    >>> s["success"], s["swingup_time"], s["score"]
    (False, 10.0, 0.0)
    """
    T, X, U = check_run(T, X, U)
    l1, l2, t_final = check_positive("l1", l1), check_positive("l2", l2), check_positive("t_final", t_final)
    dt = np.diff(T)
    c = {
        "swingup_time": swingup_time(T, X, l1, l2, t_final),
        "max_tau": float(np.max(np.abs(U))),
        "energy": float(np.sum(np.abs(np.diff(X[:, 0]) * U[:-1, 0])) + np.sum(np.abs(np.diff(X[:, 1]) * U[:-1, 1]))),
        "integ_tau": float(np.sum(np.abs(U[:-1, 0]) * dt) + np.sum(np.abs(U[:-1, 1]) * dt)),
        "tau_cost": float(np.sum(dt * np.sum(U[:-1] ** 2, axis=1))),
        "tau_smoothness": float(np.std(np.diff(U[:, 0])) + np.std(np.diff(U[:, 1]))),
        "velocity_cost": float(np.sum(dt * np.sum(X[:-1, 2:4] ** 2, axis=1))),
    }
    success = c["swingup_time"] < T[-1]
    counted = sum(1 for k in CRITERIA if k.weight != 0.0)
    penalty = sum(np.tanh(np.pi * k.weight * c[k.name] / k.normalisation) for k in CRITERIA)
    value = float(int(success) * (1.0 - 1.0 / counted * penalty))
    return {"success": bool(success), **{k: c[k] for k in ("swingup_time", "energy", "max_tau", "integ_tau",
                                                           "tau_cost", "tau_smoothness", "velocity_cost")},
            "score": value}
