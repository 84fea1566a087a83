"""Workspace of the 2R arm under joint limits: sampling, exact boundary and area,
membership and the exact closest reachable point.

Joint limits are a box in one of two angle conventions (see :class:`JointLimits`):

* ``"relative"``: ``q1`` from world +x, ``q2`` relative to link 1 (twolink's own);
* ``"absolute"``: both link angles from world +x (the mini-project's, and how
  arms with the elbow motor at the base are limited).

The box's own coordinates are called *native* angles below. Both coordinates
are periodic (adding ``2 pi`` to either does not move the arm), so a range
that spans ``2 pi`` or more means free rotation of that joint, and a box may
sit anywhere on the real line.

Why the boundary is made of circular arcs: the end effector is
``F(q) = base + l1 e(q1) + l2 e(q1 + q2)`` with ``e(t) = (cos t, sin t)``. The
image of the box can only have boundary points where the map is not locally
open, that is on images of the box edges or of the singular configurations
(``q2 = 0`` or ``pi`` modulo ``2 pi``). Each of those is a circular arc:

* a ``q1`` edge (either convention): radius ``l2`` about the elbow;
* a relative ``q2`` edge, or a singular line: about the base, radius
  ``|l1 + l2 e(q2)|``;
* an absolute ``q2`` edge: radius ``l1`` about ``base + l2 e(q2)``.

:func:`boundary` splits these candidate arcs at their mutual intersections,
keeps the pieces that separate covered from uncovered points, orients them
and integrates Green's theorem over them in closed form, so :func:`area` is
exact (the area of the covered set, not the box integrated with multiplicity).
:func:`closest_reachable` uses the same candidates: the closest point of a
compact set to an outside point lies on its boundary, and every candidate arc
lies inside the workspace, so the nearest candidate point is the answer.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np

from ._validate import as_vec2, check_number

__all__ = [
    "JointLimits",
    "MINI_PROJECT",
    "Arc",
    "Boundary",
    "Reach",
    "sample",
    "manipulability_map",
    "boundary",
    "area",
    "contains",
    "closest_reachable",
    "estimate_area",
]

TWO_PI = 2.0 * math.pi
_FULL = TWO_PI * (1.0 - 1e-12)   # spans at least this wide mean free rotation
_TOL_ANGLE = 1e-9                # rad: joint-limit slack for points on the boundary
_TOL_LEN = 1e-9                  # times (l1 + l2): geometric slack
_MAX_POINTS = 50_000_000         # sample() refuses bigger grids (memory)
_MIN_SPAN = 1e-6                 # rad: narrower ranges are one value for boundary() (see there)
_CONVENTIONS = ("relative", "absolute")


# ---------------------------------------------------------------- limits
def _span(name, value):
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (min, max) of angles in rad or None, got {value!r}") from None
    lo = check_number(f"{name} min", lo)
    hi = check_number(f"{name} max", hi)
    if lo > hi:
        raise ValueError(f"{name} must have min <= max, got ({lo:g}, {hi:g}) rad")
    return (lo, hi)


@dataclasses.dataclass(frozen=True)
class JointLimits:
    """A box of allowed joint angles.

    Parameters
    ----------
    q1, q2 : (float, float) or None
        ``(min, max)`` of each native angle (rad), ``min <= max``. ``None``
        means free rotation. A range spanning ``2 pi`` or more is free
        rotation too; ranges are not wrapped, so ``(3, 4)`` is a valid
        range across ``pi``.
    convention : {"relative", "absolute"}
        What ``q2`` measures: the elbow angle relative to link 1
        (``"relative"``) or link 2's angle from world +x (``"absolute"``).
        ``q1`` is link 1 from world +x in both.

    Notes
    -----
    An absolute box ``[a1, b1] x [a2, b2]`` is, in relative angles, the
    parallelogram ``a1 <= q1 <= b1``, ``a2 <= q1 + q2 <= b2``;
    :meth:`relative_vertices` gives its corners and :meth:`q2_range` the
    relative ``q2`` interval at a given ``q1``. Everything in this module
    works on the box in its own convention, so nothing is approximated.

    Examples
    --------
    >>> import math
    >>> lim = JointLimits((0.0, math.pi / 2), (-1.0, 1.0))
    >>> bool(lim.contains_q([0.5, 0.2]))
    True
    >>> bool(lim.contains_q([0.5 + 2 * math.pi, 0.2]))  # angles wrap
    True
    """

    q1: tuple[float, float] | None = None
    q2: tuple[float, float] | None = None
    convention: str = "relative"

    def __post_init__(self):
        object.__setattr__(self, "q1", _span("q1", self.q1))
        object.__setattr__(self, "q2", _span("q2", self.q2))
        if self.convention not in _CONVENTIONS:
            raise ValueError(f"convention must be 'relative' or 'absolute', got {self.convention!r}")

    # -- convenience --------------------------------------------------------
    @classmethod
    def mini_project(cls) -> "JointLimits":
        """The mini-project's Task 4 box: 35 deg to 145 deg for both link angles, absolute."""
        return MINI_PROJECT

    @property
    def absolute(self) -> bool:
        """True for the absolute convention."""
        return self.convention == "absolute"

    @property
    def free(self) -> tuple[bool, bool]:
        """Whether each joint rotates freely (no range, or one spanning ``2 pi``)."""
        return tuple(s is None or s[1] - s[0] >= _FULL for s in (self.q1, self.q2))

    def box(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The native ranges, with ``(-pi, pi)`` for a joint that has none (rad)."""
        return tuple(s if s is not None else (-math.pi, math.pi) for s in (self.q1, self.q2))

    def native_from_relative(self, q):
        """Native angles of relative joint angles ``q`` (..., 2) (rad)."""
        q = as_vec2("q", q)
        if not self.absolute:
            return q
        return np.stack([q[..., 0], q[..., 0] + q[..., 1]], axis=-1)

    def relative_from_native(self, u):
        """Relative joint angles of native angles ``u`` (..., 2) (rad)."""
        u = as_vec2("u", u)
        if not self.absolute:
            return u
        return np.stack([u[..., 0], u[..., 1] - u[..., 0]], axis=-1)

    def contains_q(self, q, tol: float = _TOL_ANGLE):
        """Whether relative joint angles are inside the box, modulo ``2 pi``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Relative joint angles (rad).
        tol : float
            Slack on each native angle (rad).

        Returns
        -------
        inside : ndarray of bool, shape (...)
        """
        u = self.native_from_relative(q)
        (a1, b1), (a2, b2) = self.box()
        f1, f2 = self.free
        return _in_range(u[..., 0], a1, b1 - a1, f1, tol) & _in_range(u[..., 1], a2, b2 - a2, f2, tol)

    def relative_vertices(self):
        """Corners of the box in relative angles, counter-clockwise in the (q1, q2) plane.

        Returns
        -------
        vertices : ndarray, shape (4, 2)
            A rectangle for relative limits, a parallelogram for absolute
            ones (rad). Free joints use ``(-pi, pi)``.
        """
        (a1, b1), (a2, b2) = self.box()
        u = np.array([[a1, a2], [b1, a2], [b1, b2], [a1, b2]])
        return self.relative_from_native(u)

    def q2_range(self, q1):
        """The allowed relative ``q2`` interval at a given ``q1``.

        Parameters
        ----------
        q1 : array_like
            Shoulder angles (rad), taken literally (no wrapping).

        Returns
        -------
        lo, hi : ndarray
            Bounds of relative ``q2`` (rad); for absolute limits
            ``(a2 - q1, b2 - q1)``.
        """
        q1 = np.asarray(q1, dtype=float)
        _, (a2, b2) = self.box()
        if self.absolute:
            return a2 - q1, b2 - q1
        return np.full_like(q1, a2), np.full_like(q1, b2)


MINI_PROJECT = JointLimits((math.radians(35.0), math.radians(145.0)),
                           (math.radians(35.0), math.radians(145.0)), "absolute")
"""The mini-project's Task 4 limits: 35 deg to 145 deg for both link angles, absolute."""


def _in_range(x, a, span, free, tol):
    """x in [a, a + span] modulo 2 pi (vectorised)."""
    if free:
        return np.ones(np.shape(x), dtype=bool)
    d = np.mod(x - a + tol, TWO_PI) - tol
    return d <= span + tol


def _rep(x, a, span, free, tol):
    """The representative of x (mod 2 pi) in [a, a + span], clipped; vectorised."""
    d = np.mod(x - a + tol, TWO_PI) - tol
    if free:
        return a + np.mod(x - a, TWO_PI)
    return a + np.clip(d, 0.0, span)


def _as_limits(limits) -> JointLimits:
    if limits is None:
        return _NO_LIMITS
    if not isinstance(limits, JointLimits):
        raise ValueError(f"limits must be a JointLimits or None, got {type(limits).__name__}")
    return limits


_NO_LIMITS = JointLimits()


# ------------------------------------------------------------- geometry
class _Geom:
    """Everything about (arm, limits) that the per-point kernels need, precomputed.

    All positions are in the base frame. The candidate arcs are stored as
    arrays: centre (cx, cy), radius R, start angle t0 and sweep (>= 0), and
    the affine map ``native = U + V t`` from the arc angle back to the box.
    """

    def __init__(self, arm, limits: JointLimits):
        self.l1, self.l2 = arm.l1, arm.l2
        self.bx, self.by = arm.base
        self.scale = arm.l1 + arm.l2
        self.tol = _TOL_LEN * self.scale
        self.limits = limits
        self.absolute = limits.absolute
        (a1, b1), (a2, b2) = limits.box()
        self.free = limits.free
        self.a = (a1, a2)
        self.span = (TWO_PI if self.free[0] else b1 - a1, TWO_PI if self.free[1] else b2 - a2)
        self.equal_links = abs(arm.l1 - arm.l2) <= 1e-12 * self.scale
        arcs = _candidate_arcs(self.l1, self.l2, self.a, self.span, self.free, self.absolute)
        cols = list(zip(*arcs))
        (self.cx, self.cy, self.R, self.t0, self.sweep,
         self.U1, self.U2, self.V1, self.V2, self.kind) = (np.array(c) for c in cols)
        self.arcs = arcs  # plain tuples for the scalar kernel
        t1 = self.t0 + self.sweep
        self.e0x = self.cx + self.R * np.cos(self.t0)
        self.e0y = self.cy + self.R * np.sin(self.t0)
        self.e1x = self.cx + self.R * np.cos(t1)
        self.e1y = self.cy + self.R * np.sin(t1)
        self.arc_ends = [(float(self.e0x[k]), float(self.e0y[k]), float(self.e1x[k]), float(self.e1y[k]))
                         for k in range(len(arcs))]


@functools.lru_cache(maxsize=128)
def _geom(arm, limits) -> _Geom:
    return _Geom(arm, limits)


def _radius_beta(l1, l2, c):
    """Distance base->tip and the tip's angle from link 1 at relative elbow angle c."""
    x = l1 + l2 * math.cos(c)
    y = l2 * math.sin(c)
    return math.hypot(x, y), math.atan2(y, x)


def _candidate_arcs(l1, l2, a, span, free, absolute):
    """Images of the box edges and of the singular lines inside the box.

    Returns a list of ``(cx, cy, R, t0, sweep, U1, U2, V1, V2, kind)``; the
    arc is ``centre + R e(t)`` for ``t0 <= t <= t0 + sweep`` and the native
    angles reaching ``t`` are ``(U1 + V1 t, U2 + V2 t)``.
    """
    (a1, a2), (s1, s2) = a, span
    out = []
    # The folded and stretched arcs: radius |l1 - l2| and l1 + l2, and the
    # angle of the tip from link 1 (beta) is exactly 0 or pi there.
    r_fold = abs(l1 - l2)
    b_fold = math.pi if l2 > l1 else 0.0
    singular = ((0.0, l1 + l2, 0.0), (math.pi, r_fold, b_fold))
    if not absolute:
        if not free[0]:
            for c in (a1, a1 + s1):        # q1 edge: link 2 swings about the elbow
                out.append((l1 * math.cos(c), l1 * math.sin(c), l2, c + a2, s2, c, -c, 0.0, 1.0, "q1"))
        edges = [] if free[1] else [(a2, "q2"), (a2 + s2, "q2")]
        for sigma, r, beta in singular:   # q2 = sigma + 2 pi k inside the q2 range
            k_lo = math.ceil((a2 - sigma) / TWO_PI - 1e-12)
            k_hi = k_lo if free[1] else math.floor((a2 + s2 - sigma) / TWO_PI + 1e-12)
            for k in range(k_lo, k_hi + 1):
                c = sigma + TWO_PI * k
                if not free[1] and (abs(c - a2) < 1e-12 or abs(c - a2 - s2) < 1e-12):
                    continue              # already an edge
                out.append((0.0, 0.0, r, a1 + beta, s1, -beta, c, 1.0, 0.0, "singular"))
        for c, kind in edges:             # q2 fixed: a circle about the base
            r, beta = _radius_beta(l1, l2, c)
            out.append((0.0, 0.0, r, a1 + beta, s1, -beta, c, 1.0, 0.0, kind))
        return out
    # absolute convention: native (th1, th2)
    if not free[0]:
        for c in (a1, a1 + s1):            # th1 edge: link 2 swings about the elbow
            out.append((l1 * math.cos(c), l1 * math.sin(c), l2, a2, s2, c, 0.0, 0.0, 1.0, "q1"))
    if not free[1]:
        for c in (a2, a2 + s2):            # th2 edge: link 1 swings, the tip circles base + l2 e(c)
            out.append((l2 * math.cos(c), l2 * math.sin(c), l1, a1, s1, 0.0, c, 1.0, 0.0, "q2"))
    for sigma, r, beta in singular:        # th2 = th1 + sigma + 2 pi k
        pieces = []
        if free[0] and free[1]:
            pieces.append((a1, TWO_PI, 0))
        elif free[0]:
            pieces.append((a2 - sigma, s2, 0))
        elif free[1]:
            pieces.append((a1, s1, 0))
        else:
            k_lo = math.ceil((a2 - sigma - a1 - s1) / TWO_PI - 1e-12)
            k_hi = math.floor((a2 + s2 - sigma - a1) / TWO_PI + 1e-12)
            for k in range(k_lo, k_hi + 1):
                lo = max(a1, a2 - sigma - TWO_PI * k)
                hi = min(a1 + s1, a2 + s2 - sigma - TWO_PI * k)
                if hi >= lo:
                    pieces.append((lo, hi - lo, k))
        for lo, sweep, k in pieces:
            out.append((0.0, 0.0, r, lo + beta, sweep, -beta, -beta + sigma + TWO_PI * k, 1.0, 1.0, "singular"))
    return out


# --------------------------------------------------------- membership / IK
def _ik_in_box(g: _Geom, dx, dy, tol_ang, tol_len):
    """Vectorised: (inside mask, relative q) for base-frame targets.

    q is the first IK branch (elbow down, then up) inside the box, with its
    native angles moved to their in-box representatives; NaN where outside.
    """
    l1, l2 = g.l1, g.l2
    r = np.hypot(dx, dy)
    reach = (r <= l1 + l2 + tol_len) & (r >= abs(l1 - l2) - tol_len)
    c2 = np.clip((r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2), -1.0, 1.0)
    s2 = np.sqrt(1.0 - c2 * c2)
    q2 = np.arctan2(s2, c2)
    phi = np.arctan2(dy, dx)
    beta = np.arctan2(l2 * s2, l1 + l2 * c2)
    inside = np.zeros(r.shape, dtype=bool)
    q_out = np.full(r.shape + (2,), np.nan)
    (a1, a2), (s1, s2_), (f1, f2) = g.a, g.span, g.free
    for sign in (1.0, -1.0):
        q1b = phi - sign * beta
        q2b = sign * q2
        u2 = q1b + q2b if g.absolute else q2b
        ok = reach & ~inside & _in_range(q1b, a1, s1, f1, tol_ang) & _in_range(u2, a2, s2_, f2, tol_ang)
        if np.any(ok):
            r1 = _rep(q1b, a1, s1, f1, tol_ang)
            r2 = _rep(u2, a2, s2_, f2, tol_ang)
            q_out[..., 0] = np.where(ok, r1, q_out[..., 0])
            q_out[..., 1] = np.where(ok, r2 - r1 if g.absolute else r2, q_out[..., 1])
            inside |= ok
    if g.equal_links:
        at_base = r <= 1e-12 * g.scale
        if np.any(at_base):
            hit = _base_config(g)
            if hit is not None:
                inside |= at_base
                q_out[at_base] = hit
    return inside, q_out


def _base_config(g: _Geom):
    """A relative q in the box reaching the base when l1 == l2 (q2 = pi), or None."""
    (a1, a2), (s1, s2), (f1, f2) = g.a, g.span, g.free
    if not g.absolute:
        if bool(_in_range(math.pi, a2, s2, f2, _TOL_ANGLE)):
            return (a1, float(_rep(math.pi, a2, s2, f2, _TOL_ANGLE)))
        return None
    # th2 = th1 + pi: intersect [a1, a1+s1] with [a2 - pi, a2 - pi + s2] modulo 2 pi
    for th1 in (a1, a2 - math.pi):
        if bool(_in_range(th1, a1, s1, f1, _TOL_ANGLE)) and bool(_in_range(th1 + math.pi, a2, s2, f2, _TOL_ANGLE)):
            t1 = float(_rep(th1, a1, s1, f1, _TOL_ANGLE))
            return (t1, math.pi)
    return None


def contains(arm, p, limits=None, tol: float = _TOL_LEN):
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
    g = _geom(arm, _as_limits(limits))
    p = _check_points(p)
    tol = check_number("tol", tol, 0.0)
    inside, _ = _ik_in_box(g, p[..., 0] - g.bx, p[..., 1] - g.by, tol, tol * g.scale)
    return inside


def _check_points(p):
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
    g = _geom(arm, _as_limits(limits))
    p = _check_points(p)
    if p.shape == (2,):
        x, y = float(p[0]), float(p[1])
        px, py, q1, q2, dist, ok = _closest_scalar(g, x - g.bx, y - g.by)
        return Reach(np.array([px + g.bx, py + g.by]), np.array([q1, q2]), np.float64(dist), np.bool_(ok))
    dx = p[..., 0] - g.bx
    dy = p[..., 1] - g.by
    inside, q_in = _ik_in_box(g, dx, dy, _TOL_ANGLE, g.tol)
    cx, cy, q, dist = _closest_on_arcs(g, dx, dy)
    point = np.stack([np.where(inside, dx, cx) + g.bx, np.where(inside, dy, cy) + g.by], axis=-1)
    q = np.where(inside[..., None], q_in, q)
    dist = np.where(inside, 0.0, dist)
    return Reach(point, q, dist, inside)


def _closest_on_arcs(g: _Geom, dx, dy):
    """Vectorised nearest candidate-arc point: (x, y, q relative, distance), base frame."""
    px = np.asarray(dx)[..., None]
    py = np.asarray(dy)[..., None]
    ux = px - g.cx
    uy = py - g.cy
    rho = np.hypot(ux, uy)
    phi = np.arctan2(uy, ux)
    d = np.mod(phi - g.t0, TWO_PI)
    on = (d <= g.sweep) & (rho > 0.0)
    safe = np.where(rho > 0.0, rho, 1.0)
    # projection onto the circle, else the nearer end
    jx = g.cx + g.R * ux / safe
    jy = g.cy + g.R * uy / safe
    d0 = (px - g.e0x) ** 2 + (py - g.e0y) ** 2
    d1 = (px - g.e1x) ** 2 + (py - g.e1y) ** 2
    use1 = d1 < d0
    ex = np.where(use1, g.e1x, g.e0x)
    ey = np.where(use1, g.e1y, g.e0y)
    t = np.where(on, g.t0 + d, np.where(use1, g.t0 + g.sweep, g.t0))
    x = np.where(on, jx, ex)
    y = np.where(on, jy, ey)
    dist2 = (px - x) ** 2 + (py - y) ** 2
    k = np.argmin(dist2, axis=-1)[..., None]
    take = lambda a: np.take_along_axis(np.broadcast_to(a, dist2.shape), k, axis=-1)[..., 0]  # noqa: E731
    t_best = take(t)
    u1 = take(g.U1) + take(g.V1) * t_best
    u2 = take(g.U2) + take(g.V2) * t_best
    q = np.stack([u1, u2 - u1 if g.absolute else u2], axis=-1)
    return take(x), take(y), q, np.sqrt(take(dist2))


def _closest_scalar(g: _Geom, dx, dy):
    """Scalar version of closest_reachable in the base frame (math module only).

    Returns (x, y, q1, q2, distance, reachable).
    """
    l1, l2 = g.l1, g.l2
    (a1, a2), (s1, s2_), (f1, f2) = g.a, g.span, g.free
    r = math.hypot(dx, dy)
    if abs(l1 - l2) - g.tol <= r <= l1 + l2 + g.tol:
        if g.equal_links and r <= 1e-12 * g.scale:
            hit = _base_config(g)
            if hit is not None:
                return dx, dy, hit[0], hit[1], 0.0, True
        c2 = max(-1.0, min(1.0, (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)))
        sq = math.sqrt(1.0 - c2 * c2)
        q2 = math.atan2(sq, c2)
        phi = math.atan2(dy, dx)
        beta = math.atan2(l2 * sq, l1 + l2 * c2)
        for sign in (1.0, -1.0):
            q1b = phi - sign * beta
            q2b = sign * q2
            u2 = q1b + q2b if g.absolute else q2b
            r1 = _rep_scalar(q1b, a1, s1, f1)
            if r1 is None:
                continue
            r2 = _rep_scalar(u2, a2, s2_, f2)
            if r2 is None:
                continue
            return dx, dy, r1, (r2 - r1 if g.absolute else r2), 0.0, True
    best = None
    for k, (cx, cy, R, t0, sweep, U1, U2, V1, V2, _) in enumerate(g.arcs):
        ux, uy = dx - cx, dy - cy
        rho = math.hypot(ux, uy)
        d = (math.atan2(uy, ux) - t0) % TWO_PI if rho > 0.0 else math.inf
        if d <= sweep:
            t = t0 + d
            x, y = cx + R * ux / rho, cy + R * uy / rho
        else:
            e0x, e0y, e1x, e1y = g.arc_ends[k]
            if (dx - e1x) ** 2 + (dy - e1y) ** 2 < (dx - e0x) ** 2 + (dy - e0y) ** 2:
                t, x, y = t0 + sweep, e1x, e1y
            else:
                t, x, y = t0, e0x, e0y
        dist2 = (dx - x) ** 2 + (dy - y) ** 2
        if best is None or dist2 < best[0]:
            best = (dist2, x, y, U1 + V1 * t, U2 + V2 * t)
    dist2, x, y, u1, u2 = best
    return x, y, u1, (u2 - u1 if g.absolute else u2), math.sqrt(dist2), False


def _rep_scalar(x, a, span, free):
    if free:
        return a + (x - a) % TWO_PI
    d = (x - a + _TOL_ANGLE) % TWO_PI - _TOL_ANGLE
    if d > span + _TOL_ANGLE:
        return None
    return a + min(max(d, 0.0), span)


# ------------------------------------------------------------- boundary
class Arc(NamedTuple):
    """One oriented piece of the workspace boundary, ``centre + radius e(t)``.

    ``t`` runs from ``start`` to ``end`` (rad); ``end < start`` means
    clockwise. The workspace lies to the left of the direction of travel,
    so outer boundaries run counter-clockwise and holes clockwise.

    Attributes
    ----------
    centre : (float, float)
        World position of the circle's centre (m).
    radius : float
        (m), > 0.
    start, end : float
        Angles of the end points about the centre, from world +x (rad).
    kind : str
        Where the arc comes from: ``"q1"`` (a shoulder limit: link 2 swings
        about the elbow), ``"q2"`` (an elbow limit) or ``"singular"`` (the
        arm stretched or folded inside the limits).
    """

    centre: tuple
    radius: float
    start: float
    end: float
    kind: str

    @property
    def sweep(self) -> float:
        """Signed swept angle ``end - start`` (rad)."""
        return self.end - self.start

    def point(self, t):
        """Points of the circle at angles ``t`` (...) rad -> (..., 2) m."""
        t = np.asarray(t, dtype=float)
        return np.stack([self.centre[0] + self.radius * np.cos(t),
                         self.centre[1] + self.radius * np.sin(t)], axis=-1)

    @property
    def p_start(self):
        """Start point (2,) (m)."""
        return self.point(self.start)

    @property
    def p_end(self):
        """End point (2,) (m)."""
        return self.point(self.end)

    def points(self, max_step: float = math.radians(1.0)):
        """A polyline along the arc, end points included, ``(M, 2)`` (m)."""
        n = max(2, int(math.ceil(abs(self.sweep) / max_step)) + 1)
        return self.point(np.linspace(self.start, self.end, n))


@dataclasses.dataclass(frozen=True, eq=False)
class Boundary:
    """The exact boundary of a workspace; see :func:`boundary`.

    Attributes
    ----------
    arcs : tuple of Arc
        Oriented boundary arcs (workspace on the left), loop after loop,
        each loop in drawing order.
    arc_loops : tuple of tuple of Arc
        The same arcs split into loops; each arc ends where the next starts
        and the last ends where the first starts.
    loops : tuple of ndarray, each (M, 2)
        Closed polylines for drawing (m), one per boundary loop, first point
        repeated at the end. Outer loops run counter-clockwise, holes clockwise.
    area : float
        Exact area of the covered set (m^2), from Green's theorem over ``arcs``.
    bounds : ((float, float), (float, float))
        ``((x_min, x_max), (y_min, y_max))`` of the workspace (m), exact.
    closed : bool
        Whether every loop closed up (a numerical sanity flag; always True
        in testing).
    """

    arcs: tuple
    arc_loops: tuple
    loops: tuple
    area: float
    bounds: tuple
    closed: bool

    @property
    def perimeter(self) -> float:
        """Total boundary length (m)."""
        return float(sum(a.radius * abs(a.sweep) for a in self.arcs))


def boundary(arm, limits=None) -> Boundary:
    """The exact boundary of the workspace, as circular arcs, and its area.

    Candidate arcs (images of the box edges and of the singular lines in the
    box, see the module notes) are merged where they lie on the same circle,
    split at all their mutual intersections, and each piece is kept if the
    points just either side of its midpoint differ in :func:`contains`. The
    kept pieces are oriented with the workspace on their left and chained
    into loops. The area follows from Green's theorem, which is closed form
    on each arc::

        A = 1/2 sum over arcs of  R^2 (t1 - t0) + R (cx (sin t1 - sin t0) - cy (cos t1 - cos t0))

    It is the area of the covered set: where the arm reaches a point in two
    ways it is counted once.

    Parameters
    ----------
    arm : Arm
    limits : JointLimits, optional
        ``None`` gives the annulus ``|l1 - l2| <= r <= l1 + l2``.

    Returns
    -------
    Boundary
        Arcs, drawing polylines, area (m^2) and bounds (m). A box of zero
        width in a joint maps to a curve: no arcs and zero area. Ranges
        narrower than 1e-6 rad are treated the same way, since the boundary
        pieces are then closer together than double precision can separate;
        the area left out is below ``4 l1 l2`` times the width. Randomised
        checks against Monte Carlo pass for all widths from 1e-4 rad up;
        between 1e-6 and 1e-4 rad a box that grazes the folded
        configuration of nearly equal links can leave ``closed`` False.

    Examples
    --------
    >>> import math
    >>> from twolink import Arm
    >>> b = boundary(Arm(1.0, 0.7, 1.0, 1.0))
    >>> len(b.arcs), round(b.area / (4 * math.pi * 1.0 * 0.7), 12)
    (2, 1.0)
    """
    return _boundary(arm, _as_limits(limits))


def area(arm, limits=None) -> float:
    """Exact area of the workspace (m^2); ``boundary(arm, limits).area``.

    Parameters
    ----------
    arm : Arm
    limits : JointLimits, optional
        ``None`` is free rotation: ``4 pi l1 l2``.

    Examples
    --------
    >>> from twolink import Arm
    >>> round(area(Arm(1.0, 0.7, 1.0, 1.0)), 6)
    8.796459
    """
    return boundary(arm, limits).area


@functools.lru_cache(maxsize=64)
def _boundary(arm, limits) -> Boundary:
    g = _geom(arm, limits)
    L, tol = g.scale, g.tol
    if min(g.span) < _MIN_SPAN:
        # Thinner than the geometric tolerances can resolve: a curve, no area
        # (the area left out is below 4 l1 l2 * span).
        return _empty_boundary(g)
    # 1. candidate arcs grouped by circle
    circles = []   # [cx, cy, R, [(t0, sweep, kind), ...], [candidate indices]]
    owner = np.full(len(g.arcs), -1)
    for k, (cx, cy, R, t0, sweep, *_, kind) in enumerate(g.arcs):
        if R <= tol:
            continue          # the base point (l1 == l2, folded): no length
        for i, c in enumerate(circles):
            if abs(c[0] - cx) <= tol and abs(c[1] - cy) <= tol and abs(c[2] - R) <= tol:
                c[3].append((t0, sweep, kind))
                owner[k] = i
                break
        else:
            owner[k] = len(circles)
            circles.append([cx, cy, R, [(t0, sweep, kind)]])
    # 2. split angles: member end points and circle-circle intersections
    splits = [[t for t0, sw, _ in c[3] for t in (t0, t0 + sw)] for c in circles]
    for i in range(len(circles)):
        for j in range(i + 1, len(circles)):
            ci, cj = circles[i], circles[j]
            for x, y in _circle_intersections(ci[0], ci[1], ci[2], cj[0], cj[1], cj[2], tol, 1e-7 * L):
                splits[i].append(math.atan2(y - ci[1], x - ci[0]))
                splits[j].append(math.atan2(y - cj[1], x - cj[0]))
    # 3. elementary pieces covered by a member arc
    pieces = []    # (circle, ta, tb, kind), tb > ta
    for i, c in enumerate(circles):
        ang = np.sort(np.mod(splits[i], TWO_PI))
        atol = min(1e-6, 1e-9 * L / c[2])
        keep = np.concatenate([[True], np.diff(ang) > atol])
        ang = ang[keep]
        if len(ang) > 1 and ang[0] + TWO_PI - ang[-1] <= atol:
            ang = ang[:-1]
        ends = np.append(ang[1:], ang[0] + TWO_PI)
        for ta, tb in zip(ang, ends):
            tm = 0.5 * (ta + tb)
            for t0, sw, kind in c[3]:
                if (tm - t0) % TWO_PI <= sw:
                    pieces.append((i, float(ta), float(tb), kind))
                    break
    if not pieces:
        return _empty_boundary(g)
    # 4. side test just inside and outside each piece's midpoint
    ci = np.array([p[0] for p in pieces])
    tm = np.array([0.5 * (p[1] + p[2]) for p in pieces])
    cxs = np.array([c[0] for c in circles])[ci]
    cys = np.array([c[1] for c in circles])[ci]
    Rs = np.array([c[2] for c in circles])[ci]
    nx, ny = np.cos(tm), np.sin(tm)
    mx, my = cxs + Rs * nx, cys + Rs * ny
    eps = np.minimum(0.25 * _distance_to_other_arcs(g, mx, my, ci, owner), 1e-6 * L)
    eps = np.minimum(np.maximum(eps, 1e-13 * L), 0.5 * Rs)
    inner, _ = _ik_in_box(g, mx - eps * nx, my - eps * ny, 0.0, 0.0)
    outer, _ = _ik_in_box(g, mx + eps * nx, my + eps * ny, 0.0, 0.0)
    on_boundary = inner != outer
    # 5. orient (workspace on the left), merge neighbours on one circle
    kept = []      # (circle, ta, tb, ccw, kind)
    for n, (i, ta, tb, kind) in enumerate(pieces):
        if on_boundary[n]:
            kept.append([i, ta, tb, bool(inner[n]), kind])
    if not kept:
        return _empty_boundary(g)      # a box of zero width: the workspace is a curve
    merged = []
    for i in sorted({k[0] for k in kept}):
        run = [k for k in kept if k[0] == i]
        out = [run[0]]
        for k in run[1:]:
            last = out[-1]
            if abs(k[1] - last[2]) <= 1e-12 and k[3] == last[3] and k[4] == last[4]:
                last[2] = k[2]
            else:
                out.append(k)
        if len(out) > 1 and abs(out[0][1] + TWO_PI - out[-1][2]) <= 1e-12 and out[0][3] == out[-1][3] \
                and out[0][4] == out[-1][4]:
            out[-1][2] = out[0][2] + TWO_PI
            out.pop(0)
        merged.extend(out)
    # 6. area (base frame) and world-frame arcs
    area_sum = 0.0
    arcs = []
    for i, ta, tb, ccw, kind in merged:
        cx, cy, R = circles[i][:3]
        t0, t1 = (ta, tb) if ccw else (tb, ta)
        area_sum += R * R * (t1 - t0) + R * (cx * (math.sin(t1) - math.sin(t0)) - cy * (math.cos(t1) - math.cos(t0)))
        arcs.append(Arc((cx + g.bx, cy + g.by), R, t0, t1, kind))
    arc_loops, loops, closed = _chain(arcs, 1e-6 * L)
    arcs = tuple(a for loop in arc_loops for a in loop)
    return Boundary(arcs, arc_loops, loops, 0.5 * area_sum, _candidate_bounds(g), closed)


def _empty_boundary(g):
    return Boundary((), (), (), 0.0, _candidate_bounds(g), True)


def _candidate_bounds(g):
    # The candidate arcs lie in the workspace and contain its boundary, so
    # they have the same bounding box as the workspace itself.
    arcs = [Arc((cx + g.bx, cy + g.by), R, t0, t0 + sw, kind) for cx, cy, R, t0, sw, *_, kind in g.arcs]
    return _arc_bounds(arcs)


def _circle_intersections(x1, y1, r1, x2, y2, r2, tol, tangent_tol):
    """Intersection points of two circles; a single point when (nearly) tangent."""
    dx, dy = x2 - x1, y2 - y1
    d = math.hypot(dx, dy)
    if d <= tol or d > r1 + r2 + tol or d < abs(r1 - r2) - tol:
        return []
    a = (d * d + r1 * r1 - r2 * r2) / (2.0 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    ux, uy = dx / d, dy / d
    bx, by = x1 + a * ux, y1 + a * uy
    if h <= tangent_tol:
        return [(bx, by)]
    return [(bx - h * uy, by + h * ux), (bx + h * uy, by - h * ux)]


def _distance_to_other_arcs(g, mx, my, circle_of_point, owner):
    """Distance from each point to the nearest candidate arc on another circle."""
    px, py = mx[:, None], my[:, None]
    ux, uy = px - g.cx, py - g.cy
    rho = np.hypot(ux, uy)
    on = np.mod(np.arctan2(uy, ux) - g.t0, TWO_PI) <= g.sweep
    d_on = np.abs(rho - g.R)
    d_end = np.sqrt(np.minimum((px - g.e0x) ** 2 + (py - g.e0y) ** 2, (px - g.e1x) ** 2 + (py - g.e1y) ** 2))
    dist = np.where(on, d_on, d_end)
    same = owner[None, :] == circle_of_point[:, None]
    dist = np.where(same, np.inf, dist)
    return dist.min(axis=1) if dist.shape[1] else np.full(len(mx), np.inf)


def _chain(arcs, tol):
    """Order arcs into closed loops by matching end points to start points.

    The next arc is the one starting nearest the current end; a loop closes
    only when its own start is nearer still, so tiny features (shorter than
    ``tol``) next to a loop's start do not end it early.
    """
    todo = list(arcs)
    arc_loops, loops, closed = [], [], True
    while todo:
        loop = [todo.pop(0)]
        first = loop[0].p_start
        while True:
            end = loop[-1].p_end
            d_first = float(np.hypot(*(end - first)))
            if len(loop) == 1 and abs(loop[0].sweep) < math.pi:
                d_first = math.inf           # a single short arc cannot close on itself
            dists = [float(np.hypot(*(a.p_start - end))) for a in todo]
            k = int(np.argmin(dists)) if dists else -1
            if k >= 0 and dists[k] <= tol and dists[k] < d_first:
                loop.append(todo.pop(k))
                continue
            closed = closed and d_first <= tol
            break
        arc_loops.append(tuple(loop))
        pts = [loop[0].points()[:1]] + [a.points()[1:] for a in loop]
        poly = np.concatenate(pts)
        if np.hypot(*(poly[-1] - poly[0])) <= tol:
            poly[-1] = poly[0]
        poly.setflags(write=False)
        loops.append(poly)
    return tuple(arc_loops), tuple(loops), closed


def _arc_bounds(arcs):
    xs, ys = [], []
    for a in arcs:
        lo, hi = min(a.start, a.end), max(a.start, a.end)
        ts = [lo, hi] + [k * math.pi / 2 for k in range(math.ceil(lo / (math.pi / 2)), math.floor(hi / (math.pi / 2)) + 1)]
        pts = a.point(np.array(ts))
        xs.extend(pts[:, 0])
        ys.extend(pts[:, 1])
    return ((float(min(xs)), float(max(xs))), (float(min(ys)), float(max(ys))))


# ------------------------------------------------------------- sampling
def _steps(name, lo, hi, step, free, endpoint):
    """Joint values lo, lo + step, ... as the mini-project's loops produce them."""
    step = check_number(name, step, 0.0, lo_open=True)
    if free:
        # a free joint: one turn, the end left out so that no pose repeats
        n = int(math.ceil(TWO_PI / step - 1e-9))
    else:
        span = hi - lo
        if span > 0.0 and step > span:
            raise ValueError(f"{name} must be <= the range {span:g} rad, got {step:g} rad")
        if endpoint:
            n = int(math.floor(span / step + 1e-9)) + 1
        else:
            n = max(1, int(math.ceil(span / step - 1e-9)))
    return lo + step * np.arange(n)


def _grid(arm, limits, dq1, dq2, endpoint):
    lim = _as_limits(limits)
    (a1, b1), (a2, b2) = lim.box()
    f1, f2 = lim.free
    u1 = _steps("dq1", a1, b1, dq1, f1, endpoint)
    u2 = _steps("dq2", a2, b2, dq2, f2, endpoint)
    if u1.size * u2.size > _MAX_POINTS:
        raise ValueError(f"dq1, dq2 give {u1.size} x {u2.size} configurations, more than the limit of "
                         f"{_MAX_POINTS:.0e}; use larger steps")
    return lim, u1, u2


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
    from ._validate import check_int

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
