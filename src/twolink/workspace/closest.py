"""Membership and the exact closest reachable point of a workspace."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _model
from .._validate import as_vec2, check_number
from .geometry import Geom, geom
from .limits import TOL_ANGLE, TOL_LEN, TWO_PI, as_limits, in_range, rep

__all__ = ["contains", "Reach", "closest_reachable", "ik_in_box", "base_config", "check_points"]


def ik_in_box(g: Geom, dx, dy, tol_ang, tol_len):
    """Vectorised: (inside mask, relative q) for base-frame targets.

    q is the first IK branch (elbow down, then up) inside the box, with its
    native angles moved to their in-box representatives; NaN where outside.
    """
    l1, l2 = g.l1, g.l2
    with np.errstate(over="ignore"):
        r = np.hypot(dx, dy)
    reach = (r <= l1 + l2 + tol_len) & (r >= abs(l1 - l2) - tol_len)
    # (the elbow terms are used only where reachable; clamping keeps far targets from overflowing them)
    c2, s2, k1 = _model.ik_terms(l1, l2, np.minimum(r, 2.0 * (l1 + l2)))
    inside = np.zeros(r.shape, dtype=bool)
    q_out = np.full(r.shape + (2,), np.nan)
    (a1, a2), (s1, s2_), (f1, f2) = g.a, g.span, g.free
    for sign in (1.0, -1.0):
        q1b, q2b = _model.ik_solution(l2, c2, sign * s2, k1, dx, dy)
        u2 = q1b + q2b if g.absolute else q2b
        ok = reach & ~inside & in_range(q1b, a1, s1, f1, tol_ang) & in_range(u2, a2, s2_, f2, tol_ang)
        if np.any(ok):
            r1 = rep(q1b, a1, s1, f1, tol_ang)
            r2 = rep(u2, a2, s2_, f2, tol_ang)
            q_out[..., 0] = np.where(ok, r1, q_out[..., 0])
            q_out[..., 1] = np.where(ok, r2 - r1 if g.absolute else r2, q_out[..., 1])
            inside |= ok
    if g.equal_links:
        # At (or within rounding of) the base every q1 reaches it with q2 = pi; take one in the box
        # where neither IK branch is in it.
        at_base = (r <= 1e-12 * g.scale) & ~inside
        if np.any(at_base):
            hit = base_config(g)
            if hit is not None:
                inside |= at_base
                q_out[at_base] = hit
    return inside, q_out


def base_config(g: Geom):
    """A relative q in the box reaching the base when l1 == l2 (q2 = pi), or None."""
    (a1, a2), (s1, s2), (f1, f2) = g.a, g.span, g.free
    if not g.absolute:
        if bool(in_range(math.pi, a2, s2, f2, TOL_ANGLE)):
            return (a1, float(rep(math.pi, a2, s2, f2, TOL_ANGLE)))
        return None
    # th2 = th1 + pi: intersect [a1, a1+s1] with [a2 - pi, a2 - pi + s2] modulo 2 pi
    for th1 in (a1, a2 - math.pi):
        if bool(in_range(th1, a1, s1, f1, TOL_ANGLE)) and bool(in_range(th1 + math.pi, a2, s2, f2, TOL_ANGLE)):
            t1 = float(rep(th1, a1, s1, f1, TOL_ANGLE))
            return (t1, math.pi)
    return None


def contains(arm, p, limits=None, tol: float = TOL_LEN):
    """Whether points are in the workspace.

    Exact up to ``tol``: ``p`` is inside when one of its two inverse
    kinematics solutions has native angles inside the box modulo ``2 pi``.

    Parameters
    ----------
    arm : Arm
    p : array_like, shape (..., 2)
        Points in the world (m).
    limits : JointLimits, optional
        Joint limits; ``None`` is free rotation of both joints.
    tol : float
        Slack, relative to ``l1 + l2`` for distances and in rad for the
        joint limits; points this close outside still count. Default 1e-9.

    Returns
    -------
    inside : ndarray of bool, shape (...)

    Examples
    --------
    >>> from twolink import Arm
    >>> arm = Arm(1.0, 0.7, 1.0, 1.0)
    >>> contains(arm, [[1.0, 0.0], [2.0, 0.0]]).tolist()
    [True, False]
    """
    g = geom(arm, as_limits(limits))
    p = check_points(p)
    tol = check_number("tol", tol, 0.0)
    inside, _ = ik_in_box(g, p[..., 0] - g.bx, p[..., 1] - g.by, tol, tol * g.scale)
    return inside


def check_points(p):
    p = as_vec2("p", p)
    if not np.all(np.isfinite(p)):
        raise ValueError("p must contain finite coordinates (m), got non-finite values")
    return p


# ------------------------------------------------------ closest reachable
@dataclasses.dataclass(frozen=True, eq=False)
class Reach:
    """Result of :func:`closest_reachable`; unpacks as ``point, q = result``.

    Attributes
    ----------
    point : ndarray, shape (..., 2)
        The closest point of the workspace (m); the target itself when reachable.
    q : ndarray, shape (..., 2)
        Relative joint angles reaching ``point`` (rad), with native angles
        inside the given ranges.
    distance : ndarray, shape (...)
        Distance from the target to ``point`` (m); 0 when reachable.
    reachable : ndarray of bool, shape (...)
        Whether the target is in the workspace (within the tolerance).
    """

    point: np.ndarray
    q: np.ndarray
    distance: np.ndarray
    reachable: np.ndarray

    def __iter__(self):
        return iter((self.point, self.q))


def closest_reachable(arm, p, limits=None) -> Reach:
    """The exact closest point of the workspace to ``p`` and joint angles reaching it.

    If ``p`` is reachable it is returned with an inverse kinematics solution
    inside the limits. Otherwise the candidates are the closest points of
    every candidate boundary arc (box edges and singular arcs), each in
    closed form: the projection onto the circle when it falls inside the
    arc, else the nearer end. The nearest candidate wins. No sampling.

    Parameters
    ----------
    arm : Arm
    p : array_like, shape (..., 2)
        Targets in the world (m).
    limits : JointLimits, optional
        Joint limits; ``None`` gives the projection onto the annulus
        ``|l1 - l2| <= r <= l1 + l2``.

    Returns
    -------
    Reach
        ``point`` (..., 2) m, ``q`` (..., 2) rad (relative), ``distance``
        (...) m, ``reachable`` (...) bool. Unpacks as ``point, q``.

    Notes
    -----
    A single point (shape ``(2,)``) takes a scalar path that costs a few tens
    of microseconds, so it can run every frame. Where several points of the
    workspace are equally close (a target at the base, say) one of them is
    returned. Points within ``1e-9 (l1 + l2)`` outside count as reachable.

    Examples
    --------
    >>> from twolink import Arm
    >>> arm = Arm(1.0, 0.7, 1.0, 1.0)
    >>> point, q = closest_reachable(arm, [3.0, 0.0])
    >>> point.round(12).tolist(), q.round(12).tolist()
    ([1.7, 0.0], [0.0, 0.0])
    """
    g = geom(arm, as_limits(limits))
    p = check_points(p)
    if p.shape == (2,):
        x, y = float(p[0]), float(p[1])
        px, py, q1, q2, dist, ok = _closest_scalar(g, x - g.bx, y - g.by)
        return Reach(np.array([px + g.bx, py + g.by]), np.array([q1, q2]), np.float64(dist), np.bool_(ok))
    dx = p[..., 0] - g.bx
    dy = p[..., 1] - g.by
    inside, q_in = ik_in_box(g, dx, dy, TOL_ANGLE, g.tol)
    cx, cy, q, dist = _closest_on_arcs(g, dx, dy)
    point = np.stack([np.where(inside, dx, cx) + g.bx, np.where(inside, dy, cy) + g.by], axis=-1)
    q = np.where(inside[..., None], q_in, q)
    dist = np.where(inside, 0.0, dist)
    return Reach(point, q, dist, inside)


# Beyond this many arm lengths from the base, candidate points are compared by d^2 / r - r = |x|^2 / r - 2 u.x
# (r the target's distance, u its direction) instead of by their distance d itself: the distances of a far
# target to different candidates differ by less than their rounding, while this difference stays exact.
FAR = 1e3


def _unit(dx, dy):
    """``(r, ux, uy)``: length and direction of ``(dx, dy)``, for any finite numbers (r may be inf)."""
    s = max(abs(dx), abs(dy))
    if s == 0.0:
        return 0.0, 1.0, 0.0
    a, b = dx / s, dy / s
    h = math.hypot(a, b)
    return s * h, a / h, b / h


def _unit_array(dx, dy):
    """:func:`_unit` on arrays."""
    s = np.maximum(np.abs(dx), np.abs(dy))
    safe = np.where(s > 0.0, s, 1.0)
    a, b = np.where(s > 0.0, dx / safe, 1.0), dy / safe
    h = np.hypot(a, b)
    with np.errstate(over="ignore"):
        r = s * h
    return r, a / h, b / h


def _closest_on_arcs(g: Geom, dx, dy):
    """Vectorised nearest candidate-arc point: (x, y, q relative, distance), base frame."""
    px = np.asarray(dx)[..., None]
    py = np.asarray(dy)[..., None]
    r, ux, uy = _unit_array(px, py)
    far = r > FAR * g.scale
    inv_r = np.where(far, 1.0 / np.where(far, r, 1.0), 0.0)

    def metric(x, y):
        """What the nearest candidate minimises: the distance, or d^2 / r - r for far targets."""
        with np.errstate(over="ignore", invalid="ignore"):
            return np.where(far, (x * x + y * y) * inv_r - 2.0 * (ux * x + uy * y), np.hypot(px - x, py - y))

    rho, ex, ey = _unit_array(px - g.cx, py - g.cy)
    phi = np.arctan2(ey, ex)
    d = np.mod(phi - g.t0, TWO_PI)
    on = (d <= g.sweep) & (rho > 0.0)
    # projection onto the circle, else the nearer end
    jx = g.cx + g.R * ex
    jy = g.cy + g.R * ey
    use1 = metric(g.e1x, g.e1y) < metric(g.e0x, g.e0y)
    ex_ = np.where(use1, g.e1x, g.e0x)
    ey_ = np.where(use1, g.e1y, g.e0y)
    t = np.where(on, g.t0 + d, np.where(use1, g.t0 + g.sweep, g.t0))
    x = np.where(on, jx, ex_)
    y = np.where(on, jy, ey_)
    k = np.argmin(metric(x, y), axis=-1)[..., None]
    take = lambda a: np.take_along_axis(np.broadcast_to(a, x.shape), k, axis=-1)[..., 0]  # noqa: E731
    t_best = take(t)
    u1 = take(g.U1) + take(g.V1) * t_best
    u2 = take(g.U2) + take(g.V2) * t_best
    q = np.stack([u1, u2 - u1 if g.absolute else u2], axis=-1)
    bx, by = take(x), take(y)
    with np.errstate(over="ignore"):
        dist = np.hypot(np.asarray(dx) - bx, np.asarray(dy) - by)
    return bx, by, q, dist


def _closest_scalar(g: Geom, dx, dy):
    """Scalar version of closest_reachable in the base frame (Python floats).

    Returns (x, y, q1, q2, distance, reachable). Safe for any finite target: no
    squares of its coordinates are formed.
    """
    l1, l2 = g.l1, g.l2
    (a1, a2), (s1, s2_), (f1, f2) = g.a, g.span, g.free
    r, ux, uy = _unit(dx, dy)
    if abs(l1 - l2) - g.tol <= r <= l1 + l2 + g.tol:
        c2, sq, k1 = _model.ik_terms(l1, l2, r)
        for sign in (1.0, -1.0):
            q1b, q2b = _model.ik_solution(l2, c2, sign * sq, k1, dx, dy)
            u2 = q1b + q2b if g.absolute else q2b
            r1 = _rep_scalar(q1b, a1, s1, f1)
            if r1 is None:
                continue
            r2 = _rep_scalar(u2, a2, s2_, f2)
            if r2 is None:
                continue
            return dx, dy, r1, (r2 - r1 if g.absolute else r2), 0.0, True
        if g.equal_links and r <= 1e-12 * g.scale:
            hit = base_config(g)
            if hit is not None:
                return dx, dy, hit[0], hit[1], 0.0, True
    if r > FAR * g.scale:
        inv_r = 1.0 / r

        def metric(x, y):
            return (x * x + y * y) * inv_r - 2.0 * (ux * x + uy * y)
    else:
        def metric(x, y):
            return math.hypot(dx - x, dy - y)
    best = None
    for k, (cx, cy, R, t0, sweep, U1, U2, V1, V2, _) in enumerate(g.arcs):
        rho, ex, ey = _unit(dx - cx, dy - cy)
        d = (math.atan2(ey, ex) - t0) % TWO_PI if rho > 0.0 else math.inf
        if d <= sweep:
            t = t0 + d
            x, y = cx + R * ex, cy + R * ey
        else:
            e0x, e0y, e1x, e1y = g.arc_ends[k]
            if metric(e1x, e1y) < metric(e0x, e0y):
                t, x, y = t0 + sweep, e1x, e1y
            else:
                t, x, y = t0, e0x, e0y
        m = metric(x, y)
        if best is None or m < best[0]:
            best = (m, x, y, U1 + V1 * t, U2 + V2 * t)
    _, x, y, u1, u2 = best
    return x, y, u1, (u2 - u1 if g.absolute else u2), math.hypot(dx - x, dy - y), False


def _rep_scalar(x, a, span, free):
    """:func:`rep` for one angle; None where it is outside the range (with the slack)."""
    if free:
        return x if a <= x < a + TWO_PI else a + (x - a) % TWO_PI
    if a <= x <= a + span:
        return x
    d = (x - a + TOL_ANGLE) % TWO_PI - TOL_ANGLE
    if d > span + TOL_ANGLE:
        return None
    return a + min(max(d, 0.0), span)
