"""What the arm can touch: wall segments and the contact force they apply.

A :class:`Wall` is a unilateral penalty contact on a straight segment, an
:class:`Env` a set of them. :func:`contact_force` is the numpy reference of
the contact model that the simulator evaluates inside its integrator (the
compiled twin is :func:`twolink._kernels.physics.contact`).

Sign convention: ``f_ext`` is the force the environment applies *to* the end
effector; what a force sensor at the wall reads, the force the arm applies,
is ``-f_ext``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _model
from ._kernels import layout as L
from ._validate import as_vec2, check_nonnegative, check_point, check_positive
from .arm import Arm

__all__ = ["Wall", "Env", "contact_force", "wall_table", "V_EPS"]

V_EPS = 1e-2       # m/s, regularisation of Coulomb friction


@dataclasses.dataclass(frozen=True)
class Wall:
    """A straight wall segment the end effector can push against.

    The wall is a unilateral penalty contact: when the end effector is
    inside the slab behind the segment (within ``thickness`` of it, on the
    side away from the arm's base, and between the end points) the wall
    pushes back with ``max(0, k d + c d_dot)`` along its normal, ``d`` being
    the penetration. Optional Coulomb friction (regularised below 1 cm/s)
    opposes sliding along the wall. Only the end effector touches the wall;
    the links pass through it.

    Parameters
    ----------
    a, b : (float, float)
        End points (m); they must differ.
    stiffness : float
        Contact stiffness (N/m), > 0. The default 2e4 N/m gives 0.5 mm of
        penetration at 10 N.
    damping : float
        Contact damping (N s/m), >= 0.
    friction : float
        Coulomb friction coefficient, >= 0.
    thickness : float
        Depth of the slab behind the segment in which contact acts (m), > 0.
    """

    a: tuple
    b: tuple
    stiffness: float = 2e4
    damping: float = 50.0
    friction: float = 0.0
    thickness: float = 0.05
    _geom: tuple = dataclasses.field(default=None, init=False, repr=False, compare=False)
    _normals: dict = dataclasses.field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = object.__setattr__
        a = check_point("wall end A", self.a)
        b = check_point("wall end B", self.b)
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-9:
            raise ValueError(f"wall must have a nonzero length: its end points A = {a} and B = {b} coincide")
        set_(self, "a", a)
        set_(self, "b", b)
        set_(self, "stiffness", check_positive("wall stiffness", self.stiffness))
        set_(self, "damping", check_nonnegative("wall damping", self.damping))
        set_(self, "friction", check_nonnegative("wall friction", self.friction))
        set_(self, "thickness", check_positive("wall thickness", self.thickness))
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        set_(self, "_geom", (np.array(a), (np.array(b) - np.array(a)) / length, length))
        set_(self, "_normals", {})

    @classmethod
    def coerce(cls, wall, name: str = "wall") -> "Wall":
        """``wall`` if it is a :class:`Wall`, else a default wall between a pair of points.

        Raises
        ------
        ValueError
            If ``wall`` is neither a Wall nor ``((x1, y1), (x2, y2))``.
        """
        if isinstance(wall, cls):
            return wall
        try:
            a, b = wall
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a Wall or ((x1, y1), (x2, y2)), got {wall!r}") from None
        return cls(a, b)

    @property
    def length(self) -> float:
        """Length of the segment (m)."""
        return self._geom[2]

    @property
    def tangent(self) -> np.ndarray:
        """Unit vector from ``a`` to ``b``, shape (2,)."""
        return self._geom[1].copy()

    def normal(self, base) -> np.ndarray:
        """Unit normal pointing away from ``base``, into the wall.

        Parameters
        ----------
        base : (float, float)
            The arm's shoulder position (m).

        Returns
        -------
        n : ndarray, shape (2,)

        Raises
        ------
        ValueError
            If the base lies on the wall's line, where "into the wall" is undefined.
        """
        key = (float(base[0]), float(base[1]))
        n = self._normals.get(key)
        if n is None:
            a, u, _ = self._geom
            n = np.array([u[1], -u[0]])
            side = float(np.dot(np.asarray(key) - a, n))
            if abs(side) < 1e-9:
                raise ValueError(f"the arm's base {key} lies on the line of the wall from {self.a} to {self.b}; "
                                 "move the wall off the base")
            n = -n if side > 0 else n
            self._normals[key] = n
        return n.copy()

    def project(self, p) -> np.ndarray:
        """The point of the segment closest to ``p``.

        Parameters
        ----------
        p : array_like, shape (..., 2)
            Points (m).

        Returns
        -------
        ndarray, shape (..., 2)
        """
        p = as_vec2("p", p)
        a, u, length = self._geom
        s = np.clip(((p - a) @ u), 0.0, length)
        return a + s[..., None] * u

    def force_on(self, base, p, v) -> np.ndarray:
        """Force the wall applies to a point at ``p`` moving with ``v``.

        Parameters
        ----------
        base : (float, float)
            The arm's base, which fixes the free side of the wall (m).
        p, v : ndarray, shape (..., 2)
            Position (m) and velocity (m/s) of the end effector.

        Returns
        -------
        f : ndarray, shape (..., 2)
            (N); zero out of contact.
        """
        return _wall_force(self, self.normal(base), p, v)


def _wall_force(w: Wall, n, p, v):
    a, u, length = w._geom
    rel = p - a
    s = rel @ u
    d = rel @ n
    active = (s >= 0.0) & (s <= length) & (d > 0.0) & (d < w.thickness)
    if not np.any(active):
        return np.zeros(np.shape(p))
    vn = v @ n
    fn = np.where(active, np.maximum(0.0, w.stiffness * d + w.damping * vn), 0.0)
    f = -fn[..., None] * n
    if w.friction > 0.0:
        vt = v @ u
        ft = -w.friction * fn * vt / np.sqrt(vt * vt + V_EPS * V_EPS)
        f = f + ft[..., None] * u
    return f


@dataclasses.dataclass(frozen=True)
class Env:
    """What the arm can touch.

    Parameters
    ----------
    walls : sequence of Wall or ((x1, y1), (x2, y2))
        Wall segments; pairs of points become walls with default contact
        parameters.

    Examples
    --------
    >>> env = Env(walls=[((1.2, -1.0), (1.2, 1.0))])
    >>> env.walls[0].stiffness
    20000.0
    """

    walls: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "walls", tuple(Wall.coerce(w, "each of walls") for w in self.walls))

    def contact_force(self, arm: Arm, q, qd) -> np.ndarray:
        """Total force the environment applies to the end effector.

        Parameters
        ----------
        arm : Arm
        q, qd : ndarray, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        f_ext : ndarray, shape (..., 2)
            (N).
        """
        return contact_force(arm, self, q, qd)

    def rates(self, arm: Arm) -> tuple[float, float]:
        """Stiffness and damping rates of the contacts for the stiffness guard.

        Returns
        -------
        omega2 : float
            Upper bound on the squared contact frequency (1/s^2).
        gamma : float
            Upper bound on the contact damping rate (1/s).
        """
        inv_m = _model.mass_bounds(arm.params)[1]
        return (sum(w.stiffness for w in self.walls) * inv_m, sum(w.damping for w in self.walls) * inv_m)

    @property
    def friction(self) -> float:
        """Sum of the walls' friction coefficients (0 when every wall is smooth)."""
        return sum(w.friction for w in self.walls)

    def table(self, arm: Arm) -> np.ndarray:
        """The walls as the compiled kernels take them, shape (n_walls, W_SIZE).

        Columns are named in :mod:`twolink._kernels.layout`; the normals point away from
        ``arm``'s base.
        """
        out = np.zeros((len(self.walls), L.W_SIZE))
        for j, w in enumerate(self.walls):
            a, u, length = w._geom
            n = w.normal(arm.base)
            out[j, L.W_AX:L.W_AY + 1] = a
            out[j, L.W_UX:L.W_UY + 1] = u
            out[j, L.W_NX:L.W_NY + 1] = n
            out[j, L.W_LENGTH] = length
            out[j, L.W_THICKNESS] = w.thickness
            out[j, L.W_STIFFNESS] = w.stiffness
            out[j, L.W_DAMPING] = w.damping
            out[j, L.W_FRICTION] = w.friction
            out[j, L.W_V_EPS] = V_EPS
        return out


def wall_table(arm: Arm, env: Env | None) -> np.ndarray:
    """:meth:`Env.table`, or an empty ``(0, W_SIZE)`` table for no environment."""
    if env is None or not env.walls:
        return np.zeros((0, L.W_SIZE))
    return env.table(arm)


def contact_force(arm: Arm, env: Env | None, q, qd):
    """Total force (N) the walls of ``env`` apply to the end effector, (..., 2); None without walls.

    The numpy reference of the simulator's contact model; ``q`` and ``qd`` are float arrays of
    shape (..., 2) that broadcast together.
    """
    if env is None or not env.walls:
        return None
    ee, v = _model.ee_state(arm.params, q, qd)
    f = None
    for w in env.walls:
        fw = _wall_force(w, w.normal(arm.base), ee, v)
        f = fw if f is None else f + fw
    return f


