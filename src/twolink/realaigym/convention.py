"""The RealAIGym benchmark's angle convention and twolink's.

The benchmark (DFKI's ``double_pendulum`` package) measures ``q1`` from the
downward vertical: hanging at rest is ``q1 = 0``, upright is ``q1 = pi``. Its
forward kinematics, ``(x1, y1) = (l1 sin q1, -l1 cos q1)`` with y up, turn
the arm counter-clockwise for growing ``q1``, as twolink's do. ``q2`` is
relative to link 1 in both, with the same sense. So the two differ only by a
quarter turn of ``q1``::

    q1_benchmark = q1_twolink + pi / 2

and the rates are the same. Nothing is wrapped: a run that winds up keeps its
continuous angles in either convention. A benchmark state ``X`` is the row
``(q1, q2, qd1, qd2)``, the order of its CSV files.
"""

from __future__ import annotations

import math

import numpy as np

from .._validate import broadcast_vec2

__all__ = ["to_benchmark", "from_benchmark", "Q1_OFFSET"]

#: What the benchmark's ``q1`` adds to twolink's (rad).
Q1_OFFSET = math.pi / 2


def to_benchmark(q, qd):
    """Benchmark states from twolink joint angles and rates.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        twolink joint angles (rad): q1 counter-clockwise from world +x, q2
        relative to link 1.
    qd : array_like, shape (..., 2)
        Joint rates (rad/s). Broadcast against ``q``.

    Returns
    -------
    X : ndarray, shape (..., 4)
        ``(q1 + pi/2, q2, qd1, qd2)``: the benchmark's state, q1 from the
        downward vertical (rad), then the rates (rad/s).

    Examples
    --------
    >>> to_benchmark([-np.pi / 2, 0.0], [0.0, 0.0])   # hanging at rest
    array([0., 0., 0., 0.])
    """
    q, qd = broadcast_vec2(q=q, qd=qd)
    return np.stack([q[..., 0] + Q1_OFFSET, q[..., 1], qd[..., 0], qd[..., 1]], axis=-1)


def from_benchmark(X):
    """twolink joint angles and rates from benchmark states.

    Parameters
    ----------
    X : array_like, shape (..., 4)
        Benchmark states ``(q1, q2, qd1, qd2)``, q1 from the downward vertical
        (rad), rates in rad/s.

    Returns
    -------
    q : ndarray, shape (..., 2)
        twolink joint angles (rad), ``(q1 - pi/2, q2)``.
    qd : ndarray, shape (..., 2)
        Joint rates (rad/s), unchanged.

    Examples
    --------
    >>> q, qd = from_benchmark([np.pi, 0.0, 0.0, 0.0])   # upright
    >>> q.round(12).tolist(), qd.tolist()
    ([1.570796326795, 0.0], [0.0, 0.0])
    """
    try:
        X = np.asarray(X, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("X must be a numeric array of shape (..., 4), (q1, q2, qd1, qd2)") from None
    if X.ndim == 0 or X.shape[-1] != 4:
        raise ValueError(f"X must have shape (..., 4), (q1, q2, qd1, qd2), got shape {X.shape}")
    q = np.stack([X[..., 0] - Q1_OFFSET, X[..., 1]], axis=-1)
    return q, X[..., 2:4].copy()
