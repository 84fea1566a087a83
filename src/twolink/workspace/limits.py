"""Joint limits for the workspace: a box of native angles in one of two conventions."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._validate import as_vec2, check_number

__all__ = ["JointLimits", "MINI_PROJECT", "in_range", "rep", "as_limits", "NO_LIMITS", "TWO_PI", "FULL_TURN",
           "TOL_ANGLE", "TOL_LEN", "CONVENTIONS"]

TWO_PI = 2.0 * math.pi
ANGLE_MAX = 1e6                        # rad: joint-range bounds are within +-ANGLE_MAX
FULL_TURN = TWO_PI * (1.0 - 1e-12)   # spans at least this wide mean free rotation
TOL_ANGLE = 1e-9                     # rad: joint-limit slack for points on the boundary
TOL_LEN = 1e-9                       # times (l1 + l2): geometric slack
CONVENTIONS = ("relative", "absolute")


def _span(name, value):
    if value is None:
        return None
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (min, max) of angles in rad or None, got {value!r}") from None
    # Bounds farther out lose the angle itself to rounding (the spacing of floats near 1e306 is far more than
    # a turn): a range of +-1e308 deg sampled as garbage; 1e6 rad keeps 1e-10 rad.
    lo = check_number(f"{name} min", lo, -ANGLE_MAX, ANGLE_MAX, hint="rad")
    hi = check_number(f"{name} max", hi, -ANGLE_MAX, ANGLE_MAX, hint="rad")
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
        if self.convention not in CONVENTIONS:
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
        return tuple(s is None or s[1] - s[0] >= FULL_TURN for s in (self.q1, self.q2))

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

    def contains_q(self, q, tol: float = TOL_ANGLE):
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
        return in_range(u[..., 0], a1, b1 - a1, f1, tol) & in_range(u[..., 1], a2, b2 - a2, f2, tol)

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


def in_range(x, a, span, free, tol):
    """x in [a, a + span] modulo 2 pi (vectorised)."""
    if free:
        return np.ones(np.shape(x), dtype=bool)
    d = np.mod(x - a + tol, TWO_PI) - tol
    return d <= span + tol


def rep(x, a, span, free, tol):
    """The representative of x (mod 2 pi) in [a, a + span], clipped; vectorised.

    Angles already in the range come back unchanged (bit for bit), so a
    solution that needs no whole turns keeps its full accuracy.
    """
    x = np.asarray(x, dtype=float)
    if free:
        shifted = a + np.mod(x - a, TWO_PI)
        return np.where((x >= a) & (x < a + TWO_PI), x, shifted)
    d = np.mod(x - a + tol, TWO_PI) - tol
    return np.where((x >= a) & (x <= a + span), x, a + np.clip(d, 0.0, span))


def as_limits(limits) -> JointLimits:
    if limits is None:
        return NO_LIMITS
    if not isinstance(limits, JointLimits):
        raise ValueError(f"limits must be a JointLimits or None, got {type(limits).__name__}")
    return limits



NO_LIMITS = JointLimits()
