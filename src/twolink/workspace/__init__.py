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

from .boundary import Arc, Boundary, area, boundary
from .closest import Reach, closest_reachable, contains
from .limits import MINI_PROJECT, JointLimits
from .sampling import estimate_area, manipulability_map, sample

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
