"""The candidate boundary arcs of a workspace, precomputed per (arm, limits).

Every boundary point of the workspace lies on the image of a box edge or of
a singular configuration, and each of those images is a circular arc (see
:mod:`twolink.workspace`). :class:`Geom` holds them as arrays for the
vectorised kernels and as tuples for the scalar one.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .limits import TOL_LEN, TWO_PI, JointLimits

__all__ = ["Geom", "geom", "candidate_arcs", "radius_beta"]


class Geom:
    """Everything about (arm, limits) that the per-point kernels need, precomputed.

    All positions are in the base frame. The candidate arcs are stored as
    arrays: centre (cx, cy), radius R, start angle t0 and sweep (>= 0), and
    the affine map ``native = U + V t`` from the arc angle back to the box.
    """

    def __init__(self, arm, limits: JointLimits):
        self.l1, self.l2 = arm.l1, arm.l2
        self.bx, self.by = arm.base
        self.scale = arm.l1 + arm.l2
        self.tol = TOL_LEN * self.scale
        self.limits = limits
        self.absolute = limits.absolute
        (a1, b1), (a2, b2) = limits.box()
        self.free = limits.free
        self.a = (a1, a2)
        self.span = (TWO_PI if self.free[0] else b1 - a1, TWO_PI if self.free[1] else b2 - a2)
        self.equal_links = abs(arm.l1 - arm.l2) <= 1e-12 * self.scale
        arcs = candidate_arcs(self.l1, self.l2, self.a, self.span, self.free, self.absolute)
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
def geom(arm, limits) -> Geom:
    return Geom(arm, limits)


def radius_beta(l1, l2, c):
    """Distance base->tip and the tip's angle from link 1 at relative elbow angle c."""
    x = l1 + l2 * math.cos(c)
    y = l2 * math.sin(c)
    return math.hypot(x, y), math.atan2(y, x)


def candidate_arcs(l1, l2, a, span, free, absolute):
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
            r, beta = radius_beta(l1, l2, c)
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
