"""The exact boundary of a workspace as circular arcs, and its exact area."""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np

from .closest import ik_in_box
from .geometry import geom
from .limits import TWO_PI, as_limits

__all__ = ["Arc", "Boundary", "boundary", "area", "MIN_SPAN"]

MIN_SPAN = 1e-6                 # rad: narrower ranges are one value for boundary() (see there)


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
    r"""The exact boundary of the workspace, as circular arcs, and its area.

    Candidate arcs (images of the box edges and of the singular lines in the
    box, see the module notes) are merged where they lie on the same circle,
    split at all their mutual intersections, and each piece is kept if the
    points just either side of its midpoint differ in :func:`contains`. The
    kept pieces are oriented with the workspace on their left and chained
    into loops. The area follows from Green's theorem, which is closed form
    on each arc of centre :math:`(c_x, c_y)` and radius :math:`R` from angle :math:`t_0` to :math:`t_1`:

    .. math::

        A = \frac{1}{2} \sum_\text{arcs} \Big[ R^2 (t_1 - t_0)
            + R \big( c_x (\sin t_1 - \sin t_0) - c_y (\cos t_1 - \cos t_0) \big) \Big]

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
    return _boundary(arm, as_limits(limits))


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
    g = geom(arm, limits)
    L, tol = g.scale, g.tol
    if min(g.span) < MIN_SPAN:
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
    inner, _ = ik_in_box(g, mx - eps * nx, my - eps * ny, 0.0, 0.0)
    outer, _ = ik_in_box(g, mx + eps * nx, my + eps * ny, 0.0, 0.0)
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
        quarter = math.pi / 2
        ts = [lo, hi] + [k * quarter for k in range(math.ceil(lo / quarter), math.floor(hi / quarter) + 1)]
        pts = a.point(np.array(ts))
        xs.extend(pts[:, 0])
        ys.extend(pts[:, 1])
    return ((float(min(xs)), float(max(xs))), (float(min(ys)), float(max(ys))))
