"""Grid sweeps over the joint box (the mini-project's Task 4), manipulability and area estimates."""

from __future__ import annotations

import math

import numpy as np

from .._validate import as_vec2, check_int, check_number
from .limits import TWO_PI, as_limits

__all__ = ["sample", "manipulability_map", "estimate_area", "MAX_POINTS"]

MAX_POINTS = 50_000_000         # sample() refuses bigger grids (memory)


def _count(name, lo, hi, step, free, endpoint) -> int:
    """How many joint values lo, lo + step, ... the mini-project's loops produce (counted, not made)."""
    step = check_number(name, step, 0.0, lo_open=True)
    if free:
        # a free joint: one turn, the end left out so that no pose repeats
        return int(math.ceil(TWO_PI / step - 1e-9))
    span = hi - lo
    if span > 0.0 and step > span:
        raise ValueError(f"{name} must be <= the range {span:g} rad, got {step:g} rad")
    if endpoint:
        return int(math.floor(span / step + 1e-9)) + 1
    return max(1, int(math.ceil(span / step - 1e-9)))


def _grid(arm, limits, dq1, dq2, endpoint):
    lim = as_limits(limits)
    (a1, b1), (a2, b2) = lim.box()
    f1, f2 = lim.free
    n1 = _count("dq1", a1, b1, dq1, f1, endpoint)
    n2 = _count("dq2", a2, b2, dq2, f2, endpoint)
    # Checked on the counts, before any array is made: a step of 1e-12 rad must not allocate first.
    if n1 * n2 > MAX_POINTS:
        raise ValueError(f"dq1, dq2 give {n1} x {n2} = {n1 * n2:.3g} configurations, more than the cap of "
                         f"{MAX_POINTS:.0e}; use larger steps")
    return lim, a1 + float(dq1) * np.arange(n1), a2 + float(dq2) * np.arange(n2)


def sample(arm, limits=None, dq1: float = math.radians(1.0), dq2: float = math.radians(1.0), *,
           endpoint: bool = True, return_q: bool = False):
    """End-effector points of a grid sweep over the joint box (vectorised).

    The order is the mini-project's nested loops: the outer loop steps the
    first native angle, the inner loop the second, each from its minimum
    upwards by its step, so ``points[i * n2 + j]`` comes from
    ``(min1 + i dq1, min2 + j dq2)``. In the absolute convention the steps
    are in absolute angles, as in the mini-project.

    Parameters
    ----------
    arm : Arm
    limits : JointLimits, optional
        ``None`` is free rotation of both joints.
    dq1, dq2 : float
        Steps of the two native angles (rad), > 0 and at most the width of
        their range (a zero-width range takes any step). Default 1 deg.
    endpoint : bool
        ``True`` (default): each range is closed, ``min + k step`` for every
        ``k`` with ``min + k step <= max`` (with 1e-9 relative slack, so
        35..145 deg in 1 deg steps gives 111 values). ``False``: half-open,
        ``min + k step < max`` with the same slack, which is what
        ``np.arange(35, 145, 1)`` gives in degrees (110 values; ``np.arange``
        on the radian values can give 111 by rounding). A free joint always samples
        one turn ``[min, min + 2 pi)``, end excluded.
    return_q : bool
        Also return the joint angles.

    Returns
    -------
    points : ndarray, shape (N, 2)
        End-effector positions (m), ``N = n1 * n2``.
    q : ndarray, shape (N, 2)
        Relative joint angles (rad); only if ``return_q``.

    Raises
    ------
    ValueError
        For a step that is not a positive number or is wider than its range,
        or a grid of more than 5e7 configurations.

    Examples
    --------
    >>> from twolink import Arm
    >>> sample(Arm(1.0, 0.7, 1.0, 1.0), MINI_PROJECT).shape
    (12321, 2)
    """
    lim, u1, u2 = _grid(arm, limits, dq1, dq2, endpoint)
    n1, n2 = u1.size, u2.size
    l1, l2 = arm.l1, arm.l2
    bx, by = arm.base
    c1, s1 = np.cos(u1), np.sin(u1)
    c2, s2 = np.cos(u2), np.sin(u2)
    out = np.empty((n1, n2, 2))
    x, y = out[..., 0], out[..., 1]
    if lim.absolute:
        np.add((bx + l1 * c1)[:, None], (l2 * c2)[None, :], out=x)
        np.add((by + l1 * s1)[:, None], (l2 * s2)[None, :], out=y)
    else:
        # link 2 direction e(q1 + q2) = R(q1) e(q2): products instead of 1e6 cos/sin
        lc2, ls2 = l2 * c2, l2 * s2
        np.multiply.outer(c1, lc2, out=x)
        x -= np.multiply.outer(s1, ls2)
        x += (bx + l1 * c1)[:, None]
        np.multiply.outer(s1, lc2, out=y)
        y += np.multiply.outer(c1, ls2)
        y += (by + l1 * s1)[:, None]
    points = out.reshape(n1 * n2, 2)
    if not return_q:
        return points
    q = np.empty((n1, n2, 2))
    q[..., 0] = u1[:, None]
    q[..., 1] = u2[None, :] - u1[:, None] if lim.absolute else u2[None, :]
    return points, q.reshape(n1 * n2, 2)


def manipulability_map(arm, limits=None, dq1: float = math.radians(1.0), dq2: float = math.radians(1.0), *,
                       endpoint: bool = True):
    """Yoshikawa manipulability ``|det J| = l1 l2 |sin q2|`` over the sampled workspace.

    Parameters
    ----------
    arm, limits, dq1, dq2, endpoint
        As :func:`sample`.

    Returns
    -------
    points : ndarray, shape (N, 2)
        End-effector positions (m), in :func:`sample`'s order.
    w : ndarray, shape (N,)
        ``|det J|`` at each point's configuration (m^2/rad^2).
    """
    points, q = sample(arm, limits, dq1, dq2, endpoint=endpoint, return_q=True)
    return points, arm.l1 * arm.l2 * np.abs(np.sin(q[:, 1]))


def estimate_area(points, cell: float, close: int = 0) -> float:
    """Area covered by a point cloud, from an occupancy grid (an estimate).

    The points are binned into square cells of side ``cell``. With
    ``close > 0`` the occupied set is then morphologically closed with a
    ``(2 close + 1)``-cell square, which fills the gaps between points when
    the cells are finer than the point spacing. Occupied cells with all four
    edge neighbours occupied count fully; those on the rim count half, since
    the boundary crosses them about halfway on average. Expect an error of a
    fraction of ``perimeter * cell``; this is for comparison with the exact
    :func:`area`, not a substitute.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        Points (m).
    cell : float
        Cell side (m), > 0.
    close : int
        Closing radius in cells, >= 0. Choose ``close * cell`` about the
        largest gap between neighbouring points.

    Returns
    -------
    area : float
        (m^2).
    """
    points = as_vec2("points", points).reshape(-1, 2)
    cell = check_number("cell", cell, 0.0, lo_open=True)
    close = check_int("close", close, 0)
    if points.shape[0] == 0:
        return 0.0
    pad = close + 1
    idx = np.floor((points - points.min(axis=0)) / cell).astype(np.int64) + pad
    nx, ny = idx.max(axis=0) + pad + 1
    if nx * ny > 2e8:
        raise ValueError(f"cell must be larger: {cell:g} m gives a {nx} x {ny} grid (limit 2e8 cells)")
    occ = np.zeros((nx, ny), dtype=bool)
    occ[idx[:, 0], idx[:, 1]] = True
    if close:
        from scipy import ndimage

        occ = ndimage.binary_closing(occ, structure=np.ones((2 * close + 1,) * 2, dtype=bool))
    inner = occ[1:-1, 1:-1] & occ[:-2, 1:-1] & occ[2:, 1:-1] & occ[1:-1, :-2] & occ[1:-1, 2:]
    n_occ = int(occ.sum())
    n_inner = int(inner.sum())
    return (n_inner + 0.5 * (n_occ - n_inner)) * cell * cell
