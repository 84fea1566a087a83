r"""The planar two-link arm: parameters, kinematics, statics and dynamics.

Conventions (see the README):

* SI units and radians throughout; the world is y-up with gravity ``(0, -g)``.
* ``q = (q1, q2)``: q1 is link 1 counter-clockwise from world +x, q2 is link 2
  relative to link 1. :func:`twolink.to_absolute` converts to link angles.
* Every method takes arrays of shape ``(..., 2)`` and broadcasts over the
  leading axes. Jacobians and mass matrices have shape ``(..., 2, 2)``.
* ``f_ext`` is the force the *environment* applies to the end effector (N).
  ``force`` in :meth:`Arm.static_torque` is the force the end effector applies
  *to* the environment, so the two differ in sign.

The dynamics are written with the usual lumped parameters of the 2R arm,

.. math::

    a = I_1 + I_2 + m_1 l_{c1}^2 + m_2 (l_1^2 + l_{c2}^2), \qquad b = m_2 l_1 l_{c2}, \qquad
    d = I_2 + m_2 l_{c2}^2,

.. math::

    M(q) = \begin{bmatrix} a + 2 b \cos q_2 & d + b \cos q_2 \\ d + b \cos q_2 & d \end{bmatrix}, \qquad
    C(q, \dot q)\, \dot q = b \sin q_2 \begin{bmatrix} -(2 \dot q_1 \dot q_2 + \dot q_2^2) \\ \dot q_1^2
    \end{bmatrix},

.. math::

    G(q) = \begin{bmatrix} (m_1 l_{c1} + m_2 l_1)\, g \cos q_1 + m_2 l_{c2}\, g \cos(q_1 + q_2) \\
    m_2 l_{c2}\, g \cos(q_1 + q_2) \end{bmatrix},

and :math:`M \ddot q + C \dot q + G = \tau + J^\mathsf{T} f_\text{ext}`. The derivation is in docs/theory.md.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _kernels, _model
from ._model import Params
from ._validate import as_vec2, broadcast_vec2, check_number, check_point

__all__ = ["Arm", "UnreachableError", "Params"]

_REACH_RTOL = 1e-9      # points this close (relative) outside the annulus snap onto it
_SINGULAR_TOL = 1e-9    # |sin q2| below this is treated as a singular configuration


# Allowed parameter ranges (SI): see the Arm docstring.
LENGTH_RANGE = (1e-3, 1e3)
MASS_RANGE = (1e-6, 1e6)
INERTIA_MAX = 1e12
G_MAX = 1e3
BASE_MAX = 1e6
FRICTION_MAX = 1e6
GEAR_MAX = 1e6


class UnreachableError(ValueError):
    """A Cartesian target lies outside the arm's reachable annulus.

    Attributes
    ----------
    mask : ndarray of bool, shape (...)
        True where the target is out of reach.
    """

    def __init__(self, message: str, mask=None):
        super().__init__(message)
        self.mask = mask


@dataclasses.dataclass(frozen=True)
class Arm:
    """A planar 2R arm of two rigid links on revolute joints.

    Parameters
    ----------
    l1, l2 : float
        Link lengths (m), in [1e-3, 1e3].
    m1, m2 : float
        Link masses (kg), in [1e-6, 1e6].
    lc1, lc2 : float, optional
        Distance from each link's proximal joint to its centre of mass along
        the link (m), |lc| <= 1e3. Defaults to ``l / 2`` (uniform rod).
    I1, I2 : float, optional
        Moment of inertia of each link about its own centre of mass
        (kg m^2), in [0, 1e12]. Defaults to ``m l^2 / 12`` (uniform rod).
    g : float
        Gravitational acceleration (m/s^2), in [0, 1e3], acting along world -y.
    base : (float, float)
        World position of the shoulder joint (m), ``|x|, |y| <= 1e6``.
    b1, b2 : float, optional
        Viscous damping of each joint (N m s/rad), in [0, 1e6]; 0 by default.
    cf1, cf2 : float, optional
        Coulomb friction of each joint (N m), in [0, 1e6], smoothed as the
        RealAIGym benchmark's plant does: the joints lose the torque
        ``F_i = b_i qd_i + cf_i atan(100 qd_i)``. 0 by default.
    Ir : float, optional
        Inertia of a motor rotor (kg m^2), in [0, 1e12]; 0 by default.
    gr : float, optional
        Its gear ratio, in [0, 1e6]; 1 by default. The rotor adds
        ``Ir [[gr^2 + 1, -gr], [-gr, gr^2]]`` to ``M`` (the benchmark plant's model).

    The ranges keep every term of the dynamics (``m l^2``, ``det M``, ...)
    far from overflow and underflow, from a millimetre robot to a crane.

    Raises
    ------
    ValueError
        If a value is not finite or out of its range; the message names it.

    Examples
    --------
    >>> arm = Arm(l1=1.0, l2=0.7, m1=1.0, m2=1.0)
    >>> arm.lc2, round(arm.I2, 6)
    (0.35, 0.040833)
    """

    l1: float
    l2: float
    m1: float
    m2: float
    lc1: float | None = None
    lc2: float | None = None
    I1: float | None = None
    I2: float | None = None
    g: float = 9.81
    base: tuple[float, float] = (0.0, 0.0)
    b1: float = 0.0
    b2: float = 0.0
    cf1: float = 0.0
    cf2: float = 0.0
    Ir: float = 0.0
    gr: float = 1.0
    # Which of lc1, lc2, I1, I2 were left to their uniform-rod defaults, so that
    # :meth:`replace` can re-derive them when a length or mass changes.
    _defaulted: frozenset = dataclasses.field(default=frozenset(), init=False, repr=False, compare=False)
    _p: Params = dataclasses.field(default=None, init=False, repr=False, compare=False)
    _pa: np.ndarray = dataclasses.field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = object.__setattr__
        (l_lo, l_hi), (m_lo, m_hi), i_hi, g_hi, base_hi = LENGTH_RANGE, MASS_RANGE, INERTIA_MAX, G_MAX, BASE_MAX
        set_(self, "l1", check_number("l1", self.l1, l_lo, l_hi, hint="m"))
        set_(self, "l2", check_number("l2", self.l2, l_lo, l_hi, hint="m"))
        set_(self, "m1", check_number("m1", self.m1, m_lo, m_hi, hint="kg"))
        set_(self, "m2", check_number("m2", self.m2, m_lo, m_hi, hint="kg"))
        defaulted = set()
        for name, default in (("lc1", self.l1 / 2), ("lc2", self.l2 / 2),
                              ("I1", self.m1 * self.l1 ** 2 / 12), ("I2", self.m2 * self.l2 ** 2 / 12)):
            value = getattr(self, name)
            if value is None:
                defaulted.add(name)
                value = default
            elif name.startswith("I"):
                value = check_number(name, value, 0.0, i_hi, hint="kg m^2")
            else:
                value = check_number(name, value, -l_hi, l_hi, hint="m")
            set_(self, name, float(value))
        set_(self, "g", check_number("g", self.g, 0.0, g_hi, hint="m/s^2"))
        base = check_point("base", self.base)
        if max(abs(base[0]), abs(base[1])) > base_hi:
            raise ValueError(f"base must have |x|, |y| <= {base_hi:g} m (farther out the arm's millimetres are lost "
                             f"to rounding), got ({base[0]:g}, {base[1]:g})")
        set_(self, "base", base)
        for name, hint in (("b1", "N m s/rad"), ("b2", "N m s/rad"), ("cf1", "N m"), ("cf2", "N m")):
            set_(self, name, check_number(name, getattr(self, name), 0.0, FRICTION_MAX, hint=hint))
        set_(self, "Ir", check_number("Ir", self.Ir, 0.0, i_hi, hint="kg m^2"))
        set_(self, "gr", check_number("gr", self.gr, 0.0, GEAR_MAX))
        if self.I1 + self.m1 * self.lc1 ** 2 <= 0.0:
            raise ValueError(f"link 1 has no rotational inertia about its joint: I1 + m1*lc1^2 must be > 0, "
                             f"got I1={self.I1:g}, lc1={self.lc1:g}")
        if self.I2 + self.m2 * self.lc2 ** 2 <= 0.0:
            raise ValueError(f"link 2 has no rotational inertia about its joint: I2 + m2*lc2^2 must be > 0, "
                             f"got I2={self.I2:g}, lc2={self.lc2:g}")
        set_(self, "_defaulted", frozenset(defaulted))
        set_(self, "_p", _model.lumped(self.l1, self.l2, self.m1, self.m2, self.lc1, self.lc2, self.I1, self.I2,
                                       self.g, self.base, self.b1, self.b2, self.cf1, self.cf2, self.Ir,
                                       self.gr))
        # The same numbers as one float64 array, the form the compiled kernels take.
        set_(self, "_pa", np.array(self._p, dtype=float))

    # ------------------------------------------------------------------ misc
    def replace(self, **changes) -> "Arm":
        """A copy with some parameters changed.

        Centre-of-mass distances and inertias that were left to their
        uniform-rod defaults are derived again from the new lengths and
        masses; values given explicitly are kept.

        Examples
        --------
        >>> Arm(1.0, 0.7, 1.0, 1.0).replace(l2=0.5).lc2
        0.25
        """
        kwargs = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        for name in self._defaulted:
            kwargs[name] = None
        kwargs.update(changes)
        return Arm(**kwargs)

    @property
    def params(self) -> Params:
        """The flat parameter tuple used by the compiled kernels."""
        return self._p

    @property
    def packed(self) -> np.ndarray:
        """:attr:`params` as one float64 array, shape (P_SIZE,) = (15,): the form the compiled kernels take.

        The same array every time; treat it as read-only.
        """
        return self._pa

    @property
    def reach(self) -> tuple[float, float]:
        """Inner and outer radius of the reachable annulus, ``(|l1 - l2|, l1 + l2)`` (m)."""
        return (abs(self.l1 - self.l2), self.l1 + self.l2)

    # ---------------------------------------------------------------- export
    def to_mjcf(self, joint_limits=None, *, timestep: float = 1e-3, name: str = "twolink") -> str:
        """The arm as an MJCF model for MuJoCo (XML text).

        Two bodies on hinge joints about z with this arm's masses, centres of
        mass and inertias, gravity ``(0, -g, 0)``, the base at :attr:`base`,
        RK4 at ``timestep``, no contact, the joints' viscous damping ``b1``, ``b2``,
        and a motor per joint (``ctrl`` = torque, N m). It cannot carry the smooth
        Coulomb friction or the coupled rotor inertia (an XML comment says so).
        :mod:`twolink.export` documents the choices (inertia about the link's own
        axis, the tendon that carries an absolute ``q2`` limit).

        Parameters
        ----------
        joint_limits : twolink.workspace.JointLimits, optional
            Joint ranges (rad) to write. Relative ranges become the joints'
            ranges; in the absolute convention the ``q2`` range limits
            ``q1 + q2`` and is written exactly as a fixed tendon.
        timestep : float
            Integration step (s), > 0.
        name : str
            The model's name.

        Returns
        -------
        str
            The ``<mujoco>`` document; ``mujoco.MjModel.from_xml_string`` loads it.

        Examples
        --------
        >>> Arm(1.0, 0.7, 1.0, 1.0).to_mjcf().startswith('<mujoco model="twolink">')
        True
        """
        from . import export

        return export.mjcf(self, joint_limits, timestep=timestep, name=name)

    def to_urdf(self, joint_limits=None, *, effort: float | None = None, velocity: float | None = None,
                z_up: bool = False, name: str = "twolink") -> str:
        """The arm as a URDF robot (XML text).

        The same two links as :meth:`to_mjcf` on ``continuous`` joints, or
        ``revolute`` ones where a range is given. URDF carries no gravity: by
        default the file is in twolink's y-up frame and its consumer must set
        gravity ``(0, -g, 0)``; ``z_up=True`` turns the arm's plane upright
        (twolink ``(x, y)`` is world ``(x, z)``) so that the usual
        ``(0, 0, -g)`` applies.

        Parameters
        ----------
        joint_limits : twolink.workspace.JointLimits, optional
            Joint ranges (rad). Absolute-convention limits on link 2's angle
            (``q1 + q2``) have no URDF form and raise ``ValueError``.
        effort, velocity : float, optional
            Torque (N m) and rate (rad/s) limits, > 0, for every joint; URDF
            requires them on a ``revolute`` joint, where 1e30 (unlimited) is
            written if they are not given.
        z_up : bool
            Turn the plane upright as described above.
        name : str
            The robot's name.

        Returns
        -------
        str
            The ``<robot>`` document.

        Raises
        ------
        ValueError
            For limits URDF cannot express, or a bad effort or velocity.
        """
        from . import export

        return export.urdf(self, joint_limits, effort=effort, velocity=velocity, z_up=z_up, name=name)

    # ------------------------------------------------------------ kinematics
    def fk(self, q):
        """End-effector position.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        ee : ndarray, shape (..., 2)
            End-effector position in the world (m).
        """
        return _model.fk(self._p, as_vec2("q", q))

    def joint_positions(self, q):
        """Base, elbow and end-effector positions.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        points : ndarray, shape (..., 3, 2)
            ``points[..., 0, :]`` is the base, ``1`` the elbow, ``2`` the end
            effector (m).
        """
        return _model.joint_positions(self._p, as_vec2("q", q))

    def jacobian(self, q):
        """Geometric Jacobian of the end-effector position, ``d ee / d q``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        J : ndarray, shape (..., 2, 2)
            ``J[..., i, j] = d ee_i / d q_j`` (m/rad).
        """
        return _model.jacobian(self._p, as_vec2("q", q))

    def jacobian_dot(self, q, qd):
        """Time derivative of the Jacobian, ``dJ/dt`` (a matrix, not ``dJ/dt @ qd``).

        The end-effector acceleration is ``J @ qdd + jacobian_dot(q, qd) @ qd``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).
        qd : array_like, shape (..., 2)
            Joint rates (rad/s).

        Returns
        -------
        Jdot : ndarray, shape (..., 2, 2)
            (m/(rad s)).
        """
        q, qd = broadcast_vec2(q=q, qd=qd)
        return _model.jacobian_dot(self._p, q, qd)

    def ee_velocity(self, q, qd):
        """End-effector velocity ``J(q) @ qd``.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        ee_vel : ndarray, shape (..., 2)
            (m/s).
        """
        q, qd = broadcast_vec2(q=q, qd=qd)
        return _model.ee_velocity(self._p, q, qd)

    def ik(self, p, elbow: str = "down"):
        """Joint angles that put the end effector at ``p`` (closed form).

        Parameters
        ----------
        p : array_like, shape (..., 2)
            Target position in the world (m).
        elbow : {"down", "up"}
            ``"down"`` gives ``sin q2 >= 0``, ``"up"`` gives ``sin q2 <= 0``.

        Returns
        -------
        q : ndarray, shape (..., 2)
            Joint angles (rad), ``q1`` in ``(-pi, pi]`` up to the subtraction,
            ``q2`` in ``[-pi, pi]``.

        Raises
        ------
        UnreachableError
            If a target is outside ``[|l1 - l2|, l1 + l2]`` from the base.
            Targets within a relative 1e-9 of the boundary snap onto it.

        Notes
        -----
        At the stretched (``q2 = 0``) and folded (``q2 = pi``) boundaries both
        branches coincide. A target exactly at the base with ``l1 == l2`` is
        reached by any ``q1``; ``q1 = 0`` is returned.
        """
        if elbow not in ("down", "up"):
            raise ValueError(f"elbow must be 'down' or 'up', got {elbow!r}")
        p = as_vec2("p", p)
        c2, s2, k1, dx, dy = self._elbow_terms(p)
        return self._ik_from(c2, -s2 if elbow == "up" else s2, k1, dx, dy)

    def ik_near(self, p, q_ref):
        """The inverse-kinematics branch closest to ``q_ref``, unwrapped next to it.

        Use this to follow a moving target: the result differs from ``q_ref``
        by at most ``pi`` in each joint, so the motion stays continuous.

        Parameters
        ----------
        p : array_like, shape (..., 2)
            Target position in the world (m).
        q_ref : array_like, shape (..., 2)
            Reference joint angles (rad), usually the current ones.

        Returns
        -------
        q : ndarray, shape (..., 2)
            Joint angles (rad), ``q_ref + wrap(q_branch - q_ref)``.

        Raises
        ------
        UnreachableError
            As :meth:`ik`.
        """
        p, q_ref = broadcast_vec2(p=p, q_ref=q_ref)
        c2, s2, k1, dx, dy = self._elbow_terms(p)
        branches = [self._ik_from(c2, sign * s2, k1, dx, dy) for sign in (1.0, -1.0)]
        return _model.nearest_branch(branches, q_ref)[0]

    def _elbow_terms(self, p):
        """``(cos q2, |sin q2|, l1 + l2 cos q2, dx, dy)`` for each target, after the reachability check.

        The terms are :func:`twolink._model.ik_terms`, accurate next to the folded and stretched poses.
        """
        prm = self._p
        dx = p[..., 0] - prm.bx
        dy = p[..., 1] - prm.by
        lo, hi = self.reach
        with np.errstate(over="ignore"):
            r = np.hypot(dx, dy)   # no squares: a target at 1e200 m is out of reach, not an overflow
        tol = _REACH_RTOL * hi
        bad = (r > hi + tol) | (r < lo - tol) | ~np.isfinite(r)
        if np.any(bad):
            idx = np.argwhere(np.atleast_1d(bad))[0]
            pt = np.atleast_2d(p)[tuple(idx)] if p.ndim > 1 else p
            n_bad = int(np.count_nonzero(bad))
            prefix = f"{n_bad} of {bad.size} points are out of reach; the first, " if bad.size > 1 else ""
            raise UnreachableError(
                f"{prefix}point ({pt[0]:g}, {pt[1]:g}) is out of reach: its distance "
                f"{math.hypot(pt[0] - prm.bx, pt[1] - prm.by):g} m from the base is outside the "
                f"reachable annulus [|l1-l2|, l1+l2] = [{lo:g}, {hi:g}] m",
                mask=bad,
            )
        c2, s2, k1 = _model.ik_terms(prm.l1, prm.l2, r)
        return c2, s2, k1, dx, dy

    def _ik_from(self, c2, s2, k1, dx, dy):
        """Joint angles from the elbow terms; ``k1 = l1 + l2 cos q2``."""
        return np.stack(_model.ik_solution(self._p.l2, c2, s2, k1, dx, dy), axis=-1)

    # ----------------------------------------------------------- statics
    def manipulability(self, q):
        """Yoshikawa manipulability ``|det J| = l1 l2 |sin q2|``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        w : ndarray, shape (...)
            (m^2/rad^2).
        """
        q = as_vec2("q", q)
        return self.l1 * self.l2 * np.abs(np.sin(q[..., 1]))

    def velocity_ellipse(self, q):
        """Semi-axes of the end-effector velocity ellipse for unit joint-rate norm.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        axes : ndarray, shape (..., 2)
            Semi-axis lengths, largest first (m/s per rad/s): the singular
            values of ``J``; the smaller one is exactly 0 where
            ``|sin q2| < 1e-9``.
        directions : ndarray, shape (..., 2, 2)
            ``directions[..., :, i]`` is the unit world direction of ``axes[..., i]``.
        """
        q = as_vec2("q", q)
        u, s, _ = np.linalg.svd(_model.jacobian(self._p, q))
        # The small singular value from the SVD has an absolute error of about
        # eps * s_max; |det J| / s_max is accurate to a relative eps, and a
        # configuration that tip_force calls singular gets exactly zero.
        s2 = np.sin(q[..., 1])
        s_min = np.where(np.abs(s2) < _SINGULAR_TOL, 0.0, self.l1 * self.l2 * np.abs(s2) / s[..., 0])
        s = np.stack([s[..., 0], s_min], axis=-1)
        return s, u

    def force_ellipse(self, q):
        """Semi-axes of the end-effector force ellipse for unit joint-torque norm.

        The force ellipse shares the velocity ellipse's directions with
        reciprocal lengths: the arm pushes hardest where it moves slowest.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        axes : ndarray, shape (..., 2)
            Semi-axis lengths, largest first (N per N m); ``inf`` at a
            singularity (``|sin q2| < 1e-9``, as in :meth:`tip_force`).
        directions : ndarray, shape (..., 2, 2)
            ``directions[..., :, i]`` is the unit world direction of ``axes[..., i]``.
        """
        s, u = self.velocity_ellipse(q)
        with np.errstate(divide="ignore"):
            inv = np.where(s > 0.0, 1.0 / np.where(s > 0.0, s, 1.0), np.inf)
        return inv[..., ::-1], u[..., ::-1]

    def static_torque(self, q, force):
        """Motor torques that make the end effector push on the environment with ``force``.

        Gravity is not included: add :meth:`gravity` for the total holding torque.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).
        force : array_like, shape (..., 2)
            Force the end effector exerts on the environment, world frame (N).

        Returns
        -------
        tau : ndarray, shape (..., 2)
            ``J(q)^T force`` (N m).
        """
        q, force = broadcast_vec2(q=q, force=force)
        return _model.jt_force(self._p, q, force)

    def tip_force(self, q, tau):
        """Force the end effector exerts on the environment for given motor torques.

        The inverse of :meth:`static_torque`: solves ``J^T F = tau``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).
        tau : array_like, shape (..., 2)
            Motor torques net of gravity (N m).

        Returns
        -------
        force : ndarray, shape (..., 2)
            (N).

        Raises
        ------
        ValueError
            At a singular configuration (``|sin q2| < 1e-9``: the arm is
            stretched or folded), where the force is not determined.
        """
        q, tau = broadcast_vec2(q=q, tau=tau)
        s2 = np.sin(q[..., 1])
        sing = np.abs(s2) < _SINGULAR_TOL
        if np.any(sing):
            first = np.atleast_2d(q)[tuple(np.argwhere(np.atleast_1d(sing))[0])] if q.ndim > 1 else q
            raise ValueError(f"tip_force is undefined at a singular configuration: q2 = {first[1]:g} rad "
                             f"(|sin q2| must be >= {_SINGULAR_TOL:g}); the arm is stretched or folded")
        # J^T F = tau, solved by Cramer's rule on the 2x2 transpose.
        return _model.solve2(np.swapaxes(_model.jacobian(self._p, q), -1, -2), tau)

    # ----------------------------------------------------------- dynamics
    def mass_matrix(self, q):
        """Joint-space inertia matrix ``M(q)``.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        M : ndarray, shape (..., 2, 2)
            Symmetric positive definite (kg m^2).
        """
        return _model.mass_matrix(self._p, as_vec2("q", q))

    def coriolis(self, q, qd):
        """Velocity-product torques ``C(q, qd) @ qd`` (Coriolis and centrifugal).

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        c : ndarray, shape (..., 2)
            (N m).
        """
        q, qd = broadcast_vec2(q=q, qd=qd)
        return np.stack(_model.coriolis_terms(self._p, q, qd), axis=-1)

    def coriolis_matrix(self, q, qd):
        """The Christoffel-form matrix ``C(q, qd)``, for which ``dM/dt - 2C`` is skew.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        C : ndarray, shape (..., 2, 2)
            (kg m^2/s); ``C @ qd`` equals :meth:`coriolis`.
        """
        q, qd = broadcast_vec2(q=q, qd=qd)
        return _model.coriolis_matrix(self._p, q, qd)

    def gravity(self, q):
        """Gravity torques ``G(q)``: the motor torques that hold the arm still.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles (rad).

        Returns
        -------
        G : ndarray, shape (..., 2)
            (N m).
        """
        return np.stack(_model.gravity_terms(self._p, as_vec2("q", q)), axis=-1)

    def inverse_dynamics(self, q, qd, qdd, f_ext=None):
        """Motor torques for a given motion: ``M qdd + C qd + G - J^T f_ext``.

        Parameters
        ----------
        q, qd, qdd : array_like, shape (..., 2)
            Joint angles (rad), rates (rad/s) and accelerations (rad/s^2).
        f_ext : array_like, shape (..., 2), optional
            Force the environment applies to the end effector, world frame (N).

        Returns
        -------
        tau : ndarray, shape (..., 2)
            (N m).
        """
        if f_ext is None:
            q, qd, qdd = broadcast_vec2(q=q, qd=qd, qdd=qdd)
        else:
            q, qd, qdd, f_ext = broadcast_vec2(q=q, qd=qd, qdd=qdd, f_ext=f_ext)
        return _model.inverse_dynamics(self._p, q, qd, qdd, f_ext)

    def forward_dynamics(self, q, qd, tau, f_ext=None):
        """Joint accelerations from torques: solves ``M qdd = tau + J^T f_ext - C qd - G``.

        The 2x2 system is solved in closed form (Cramer's rule); no matrix is
        inverted.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).
        tau : array_like, shape (..., 2)
            Motor torques (N m).
        f_ext : array_like, shape (..., 2), optional
            Force the environment applies to the end effector, world frame (N).

        Returns
        -------
        qdd : ndarray, shape (..., 2)
            (rad/s^2).
        """
        fast = _fast_arm or _load_fast()
        if f_ext is None and type(q) is _ndarray and q.ndim == 1 and fast:
            # One state on (2,) float arrays: straight into the compiled
            # kernel, whose typed signature does the checking.
            out = _empty(2)
            try:
                if _fd_one(self._pa, q, qd, tau, out):
                    return out
            except TypeError:  # qd or tau not 1-D float64 arrays
                pass
        if f_ext is None:
            q, qd, tau = broadcast_vec2(q=q, qd=qd, tau=tau)
        else:
            q, qd, tau, f_ext = broadcast_vec2(q=q, qd=qd, tau=tau, f_ext=f_ext)
        if fast:
            return fast.forward_dynamics(self._pa, q, qd, tau, f_ext)
        return _model.forward_dynamics(self._p, q, qd, tau, f_ext)

    def linearize(self, q, qd=(0.0, 0.0), tau=None):
        """The dynamics linearised about an operating point: ``(A, B)`` of ``xdot = f(x, u)``.

        The state is ``x = (q1, q2, qd1, qd2)`` and the input ``u = tau``, so that
        near the point ``dx/dt ~ f(x0, u0) + A (x - x0) + B (u - u0)``. The
        partial derivatives are analytic (closed form, no finite differences):
        ``A = [[0, I], [d qdd/d q, d qdd/d qd]]`` and ``B = [[0], [M(q)^-1]]``,
        with ``M^-1`` the closed-form 2x2 inverse.

        Parameters
        ----------
        q : array_like, shape (..., 2)
            Joint angles of the operating point (rad).
        qd : array_like, shape (..., 2)
            Joint rates of the operating point (rad/s), zero by default.
        tau : array_like, shape (..., 2), optional
            Motor torques of the operating point (N m). By default the torque
            that holds it, ``inverse_dynamics(q, qd, 0)`` (``= gravity(q)`` at
            rest), so that ``qdd = 0`` there; at rest that makes the point an
            equilibrium.

        Returns
        -------
        A : ndarray, shape (..., 4, 4)
            ``d f / d x``; rows and columns in the order ``(q1, q2, qd1, qd2)``
            (units 1/s and 1/s^2 as the entries relate rad, rad/s and rad/s^2).
        B : ndarray, shape (..., 4, 2)
            ``d f / d tau`` (rad/(s^2 N m) in the lower two rows, zero above).

        Examples
        --------
        >>> arm = Arm(1.0, 0.7, 1.0, 1.0)
        >>> A, B = arm.linearize([-1.5707963267948966, 0.0])   # hanging straight down
        >>> A.shape, B.shape
        ((4, 4), (4, 2))
        """
        if tau is None:
            q, qd = broadcast_vec2(q=q, qd=qd)
            tau = _model.inverse_dynamics(self._p, q, qd, np.zeros(q.shape))
        else:
            q, qd, tau = broadcast_vec2(q=q, qd=qd, tau=tau)
        return _model.linearize(self._p, q, qd, tau)

    def energy(self, q, qd):
        """Kinetic and potential energy.

        The potential energy is measured from the pose hanging straight down
        (``q = (-pi/2, 0)``), so for a usual arm it is >= 0 and zero at rest.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        kinetic, potential : ndarray, shape (...)
            (J).
        """
        q, qd = broadcast_vec2(q=q, qd=qd)
        return _model.energy(self._p, q, qd)


# ---------------------------------------------------------------- kernels
# The compiled fast paths (twolink._kernels.arm), looked up on first use so
# that importing twolink does not import numba; False when they are off.
_fast_arm = None
_fd_one = None
_ndarray = np.ndarray
_empty = np.empty


def _load_fast():
    global _fast_arm, _fd_one
    if _fast_arm is None:
        _fast_arm = _kernels.load("arm") or False
        if _fast_arm:
            _fd_one = _fast_arm.fd_one
    return _fast_arm
