"""Point-to-point trajectories: cubic, quintic, trapezoidal, Cartesian line,
and :class:`JointPath`, the joint reference of a Cartesian plan.

Every trajectory is an object with ``eval(t) -> (pos, vel, acc)``. The
position has shape ``(..., 2)`` (joint angles in rad, or a point in m), and
so do its first and second time derivatives. ``t`` is absolute time in
seconds; before the start the trajectory reports its initial state, after the
end it holds the final position (rest-to-rest plans end with zero velocity
and acceleration, so the hold is smooth).

Plans broadcast: start and goal may be ``(B, 2)`` arrays, the start time and
duration ``(B,)`` arrays, and ``eval`` accepts a scalar time or a ``(B,)``
array of times.

Replanning when the goal moves: :func:`replan` starts a new quintic at the
current time from a given position and velocity (the arm's measured state, or
the old plan's) with the old plan's acceleration, so position, velocity and
acceleration of the reference stay continuous.

Examples
--------
>>> import numpy as np
>>> plan = quintic([0.0, 0.0], [1.0, -0.5], tf=2.0)
>>> pos, vel, acc = plan.eval(1.0)
>>> pos.tolist(), vel.tolist()
([0.5, -0.25], [0.9375, -0.46875])
>>> plan.eval(5.0)[0].tolist()
[1.0, -0.5]
"""

from __future__ import annotations

import numpy as np

from ._kernels import layout as L
from ._model import elbow_cosines, solve2
from ._validate import as_vec2, broadcast_vec2, check_array

__all__ = ["Polynomial", "Trapezoid", "CartesianLine", "JointPath", "cubic", "quintic", "trapezoid", "line",
           "replan", "minimum_jerk", "kernel_table"]


def _positive_array(name, value):
    return check_array(name, value, 0.0, lo_open=True)


def _finite_array(name, value):
    return check_array(name, value)


class Polynomial:
    """A polynomial segment in normalised time ``s = (t - t0) / T``.

    ``pos(t) = sum_i c_i s^i`` for ``t0 <= t <= t0 + T``; the derivatives are
    with respect to ``t``. Build one with :func:`cubic` or :func:`quintic`.

    Parameters
    ----------
    coeffs : array_like, shape (..., n + 1, 2)
        Coefficients ``c_0 .. c_n`` of the degree-n polynomial in ``s``.
    t0 : float or array_like, shape (...)
        Start time (s).
    duration : float or array_like, shape (...)
        Duration ``T`` (s), > 0.

    Attributes
    ----------
    start, end : ndarray, shape (..., 2)
        Position at the start and at the end.
    """

    def __init__(self, coeffs, t0, duration):
        self.coeffs = np.asarray(coeffs, dtype=float)
        self.t0 = np.asarray(t0, dtype=float)
        self.duration = np.asarray(duration, dtype=float)
        self.start = self.coeffs[..., 0, :]
        self.end = self.coeffs.sum(axis=-2)
        n = self.coeffs.shape[-2]
        i = np.arange(n, dtype=float)[:, None]
        #: Velocity in normalised time at ``s = 1`` (units per unit ``s``): the plan goes on at
        #: ``end_rate / duration`` after its end.
        self.end_rate = (self.coeffs * i).sum(axis=-2)
        self._tables = {}

    @property
    def t_end(self):
        """Time at which the segment ends (s), shape (...)."""
        return self.t0 + self.duration

    def eval(self, t):
        """Position, velocity and acceleration at time ``t``.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Absolute time (s).

        Returns
        -------
        pos, vel, acc : ndarray, shape (..., 2)
            In the units of the plan per s^0, s^-1 and s^-2.
        """
        T = self.duration
        s_raw = (np.asarray(t, dtype=float) - self.t0) / T
        s = np.clip(s_raw, 0.0, 1.0)[..., None]
        c = self.coeffs
        n = c.shape[-2]
        # Horner's rule for p, p', p'' in s.
        pos = c[..., n - 1, :] * np.ones_like(s)
        vel = np.zeros_like(pos)
        acc = np.zeros_like(pos)
        for k in range(n - 2, -1, -1):
            acc = acc * s + 2.0 * vel
            vel = vel * s + pos
            pos = pos * s + c[..., k, :]
        Tb = T[..., None]
        vel = vel / Tb
        with np.errstate(over="ignore"):   # a duration past 1e154 s: T^2 is inf and the acceleration 0, as it is
            acc = acc / (Tb * Tb)
        after = (s_raw > 1.0)[..., None]
        if np.any(after):
            # Past the end: continue at the end velocity (zero for rest-to-rest plans).
            vend = self.end_rate / Tb
            extra = (np.asarray(t, dtype=float) - self.t_end)[..., None]
            pos = np.where(after, self.end + vend * np.where(after, extra, 0.0), pos)
            vel = np.where(after, vend, vel)
            acc = np.where(after, 0.0, acc)
        return pos, vel, acc

    def __call__(self, t):
        return self.eval(t)

    def kernel_table(self, batch_shape):
        """The plan as the compiled kernels take it: one row per arm, shape (B, PL_SIZE), or None.

        Columns are named ``PL_*`` in :mod:`twolink._kernels.layout`. None unless the plan is a
        quintic whose batch fits ``batch_shape``. The table is built once per batch shape.
        """
        batch_shape = tuple(batch_shape)
        table = self._tables.get(batch_shape, False)
        if table is False:
            table = self._tables[batch_shape] = self._table(batch_shape)
        return table

    def _table(self, batch_shape):
        if self.coeffs.shape[-2] != L.PL_DEGREE + 1:
            return None
        B = int(np.prod(batch_shape)) if batch_shape else 1
        out = np.empty(batch_shape + (L.PL_SIZE,))
        try:
            out[..., L.PL_C1:L.PL_C1 + L.PL_DEGREE + 1] = self.coeffs[..., 0]
            out[..., L.PL_C2:L.PL_C2 + L.PL_DEGREE + 1] = self.coeffs[..., 1]
            out[..., L.PL_DURATION] = self.duration
            out[..., L.PL_T0] = self.t0
            out[..., L.PL_END1:L.PL_END2 + 1] = self.end
            out[..., L.PL_VEND1:L.PL_VEND2 + 1] = self.end_rate
            out[..., L.PL_T_END] = self.t_end
        except ValueError:  # the plan's batch does not fit
            return None
        return out.reshape(B, L.PL_SIZE)


def kernel_table(plan, batch_shape):
    """:meth:`Polynomial.kernel_table` of ``plan``, or None for any other kind of plan."""
    return plan.kernel_table(batch_shape) if type(plan) is Polynomial else None


def cubic(start, goal, tf, t0=0.0, v0=0.0, vf=0.0):
    """Cubic polynomial from ``(start, v0)`` to ``(goal, vf)`` in ``tf`` seconds.

    Parameters
    ----------
    start, goal : array_like, shape (..., 2)
        Initial and final positions.
    tf : float or array_like, shape (...)
        Duration (s), > 0.
    t0 : float or array_like, shape (...)
        Start time (s).
    v0, vf : float or array_like, shape (..., 2)
        Initial and final velocities (units per s); zero by default.

    Returns
    -------
    Polynomial
        The acceleration jumps at the ends; use :func:`quintic` when that matters.
    """
    start, goal = broadcast_vec2(start=start, goal=goal)
    T = _positive_array("tf", tf)
    Tb = T[..., None]
    V0 = _finite_array("v0", v0) * Tb
    VF = _finite_array("vf", vf) * Tb
    h = goal - start
    c = np.broadcast_arrays(start, V0, 3.0 * h - 2.0 * V0 - VF, -2.0 * h + V0 + VF)
    return Polynomial(np.stack(c, axis=-2), t0, T)


def quintic(start, goal, tf, t0=0.0, v0=0.0, a0=0.0, vf=0.0, af=0.0):
    """Quintic polynomial matching position, velocity and acceleration at both ends.

    With the default zero end conditions this is the minimum-jerk
    rest-to-rest motion ``s(t) = 10 u^3 - 15 u^4 + 6 u^5``, ``u = t / tf``.

    Parameters
    ----------
    start, goal : array_like, shape (..., 2)
        Initial and final positions.
    tf : float or array_like, shape (...)
        Duration (s), > 0.
    t0 : float or array_like, shape (...)
        Start time (s).
    v0, a0, vf, af : float or array_like, shape (..., 2)
        Velocities (per s) and accelerations (per s^2) at the ends.

    Returns
    -------
    Polynomial
    """
    start, goal = broadcast_vec2(start=start, goal=goal)
    T = _positive_array("tf", tf)
    Tb = T[..., None]
    V0 = _finite_array("v0", v0) * Tb
    VF = _finite_array("vf", vf) * Tb
    A0 = _finite_array("a0", a0) * Tb * Tb
    AF = _finite_array("af", af) * Tb * Tb
    h = goal - start
    c3 = 10.0 * h - 6.0 * V0 - 4.0 * VF - (3.0 * A0 - AF) / 2.0
    c4 = -15.0 * h + 8.0 * V0 + 7.0 * VF + (3.0 * A0 - 2.0 * AF) / 2.0
    c5 = 6.0 * h - 3.0 * V0 - 3.0 * VF - (A0 - AF) / 2.0
    c = np.broadcast_arrays(start, V0, A0 / 2.0, c3, c4, c5)
    return Polynomial(np.stack(c, axis=-2), t0, T)


def minimum_jerk(tf, t0=0.0):
    """The scalar rest-to-rest time scaling ``s(t)`` from 0 to 1, as a quintic.

    Returns
    -------
    Polynomial
        Evaluates to arrays of shape (..., 2) whose two columns are equal.
    """
    return quintic([0.0, 0.0], [1.0, 1.0], tf, t0)


def replan(plan, t, goal, tf, pos=None, vel=None):
    """A new quintic to ``goal`` that starts at time ``t`` where ``plan`` is.

    Parameters
    ----------
    plan : object with ``eval(t) -> (pos, vel, acc)``
        The plan being followed.
    t : float
        Time of the switch (s).
    goal : array_like, shape (..., 2)
        New goal.
    tf : float or array_like, shape (...)
        Duration of the new plan (s), > 0.
    pos, vel : array_like, shape (..., 2), optional
        Start position and velocity; default: the old plan's at ``t``. Pass
        the arm's measured state to restart from where the arm really is.

    Returns
    -------
    Polynomial
        Starts at ``(pos, vel, a)`` with ``a`` the old plan's acceleration at
        ``t``, so position, velocity and acceleration stay continuous.
    """
    p_old, v_old, a_old = plan.eval(t)
    pos = p_old if pos is None else as_vec2("pos", pos)
    vel = v_old if vel is None else as_vec2("vel", vel)
    return quintic(pos, goal, tf, t0=t, v0=vel, a0=a_old)


class Trapezoid:
    """Synchronised trapezoidal velocity profile (rest to rest).

    Both coordinates follow one normalised profile ``s(t)`` from 0 to 1, so
    they start and stop together and the path is a straight line in their
    space. The profile is the fastest one that respects every coordinate's
    velocity and acceleration limit; it is triangular when the cruise speed
    is never reached.

    Parameters
    ----------
    start, goal : array_like, shape (..., 2)
        Initial and final positions.
    vmax, amax : float or array_like, shape (2,) or (..., 2)
        Per-coordinate limits of |velocity| (per s) and |acceleration|
        (per s^2), > 0.
    t0 : float or array_like, shape (...)
        Start time (s).

    Attributes
    ----------
    duration : ndarray, shape (...)
        Total time (s); zero when start equals goal.
    t_blend : ndarray, shape (...)
        Length of the acceleration phase (s).
    """

    def __init__(self, start, goal, vmax, amax, t0=0.0):
        start, goal = broadcast_vec2(start=start, goal=goal)
        vmax = np.broadcast_to(_positive_array("vmax", vmax), start.shape)
        amax = np.broadcast_to(_positive_array("amax", amax), start.shape)
        self.start, self.goal = start, goal
        self.t0 = np.asarray(t0, dtype=float)
        delta = np.abs(goal - start)
        with np.errstate(divide="ignore"):
            # Limits on the normalised profile s: every coordinate must stay inside its own.
            V = np.min(np.where(delta > 0, vmax / np.where(delta > 0, delta, 1.0), np.inf), axis=-1)
            A = np.min(np.where(delta > 0, amax / np.where(delta > 0, delta, 1.0), np.inf), axis=-1)
        moving = np.isfinite(V)
        V = np.where(moving, V, 1.0)
        A = np.where(moving, A, 1.0)
        triangle = V * V / A >= 1.0
        tb = np.where(triangle, np.sqrt(1.0 / A), V / A)
        T = np.where(triangle, 2.0 * tb, 1.0 / V + tb)
        self._peak = np.where(triangle, A * tb, V)  # peak ds/dt
        self._acc = A
        self.t_blend = np.where(moving, tb, 0.0)
        self.duration = np.where(moving, T, 0.0)
        self._moving = moving

    @property
    def t_end(self):
        """End time (s), shape (...)."""
        return self.t0 + self.duration

    def eval(self, t):
        """Position, velocity and acceleration at time ``t`` (see :class:`Polynomial`)."""
        tau = np.asarray(t, dtype=float) - self.t0
        T, tb, A, vp = self.duration, self.t_blend, self._acc, self._peak
        tau = np.clip(tau, 0.0, T)
        rise = tau < tb
        fall = tau > T - tb
        s = np.where(rise, 0.5 * A * tau * tau,
                     np.where(fall, 1.0 - 0.5 * A * (T - tau) ** 2, 0.5 * A * tb * tb + vp * (tau - tb)))
        sd = np.where(rise, A * tau, np.where(fall, A * (T - tau), vp))
        sdd = np.where(rise, A, np.where(fall, -A, 0.0))
        # An interior time exactly at the end of a triangle's rise has zero acceleration jump handled above.
        moving = self._moving
        s = np.where(moving, s, 1.0)
        sd = np.where(moving, sd, 0.0)
        sdd = np.where(moving & (np.asarray(t, dtype=float) - self.t0 < T), sdd, 0.0)
        h = self.goal - self.start
        return (self.start + h * s[..., None], h * sd[..., None], h * sdd[..., None])

    def __call__(self, t):
        return self.eval(t)


def trapezoid(start, goal, vmax, amax, t0=0.0):
    """Synchronised trapezoidal velocity profile; see :class:`Trapezoid`."""
    return Trapezoid(start, goal, vmax, amax, t0)


class CartesianLine:
    """A straight line between two points with a minimum-jerk time scaling.

    Parameters
    ----------
    start, goal : array_like, shape (..., 2)
        End points (m).
    tf : float or array_like, shape (...)
        Duration (s), > 0.
    t0 : float or array_like, shape (...)
        Start time (s).
    """

    def __init__(self, start, goal, tf, t0=0.0):
        self.start, self.goal = broadcast_vec2(start=start, goal=goal)
        self.duration = _positive_array("tf", tf)
        self.t0 = np.asarray(t0, dtype=float)
        self._s = quintic(np.zeros(2), np.ones(2), self.duration, self.t0)

    @property
    def t_end(self):
        """End time (s)."""
        return self.t0 + self.duration

    def eval(self, t):
        """Point (m), velocity (m/s) and acceleration (m/s^2) at ``t``, each (..., 2)."""
        s, sd, sdd = self._s.eval(t)
        h = self.goal - self.start
        return self.start + h * s[..., :1], h * sd[..., :1], h * sdd[..., :1]

    def __call__(self, t):
        return self.eval(t)


def line(start, goal, tf, t0=0.0):
    """Straight line from ``start`` to ``goal`` in ``tf`` seconds; see :class:`CartesianLine`."""
    return CartesianLine(start, goal, tf, t0)


class JointPath:
    """The joint reference that moves the end effector along a Cartesian plan.

    At time ``t`` the plan gives the point ``p``, velocity ``v`` and acceleration
    ``a`` (m, m/s, m/s^2). The reference is ``q = IK(p)`` on the elbow branch of
    ``q_start``, with its whole turns kept continuous from ``q_start``, and
    ``qd = J(q)^-1 v``, ``qdd = J(q)^-1 (a - Jdot(q, qd) qd)``. So
    ``fk(q(t)) = p(t)`` exactly, and a joint-space tracker that follows it (e.g.
    :class:`~twolink.control.ComputedTorque` with ``path="line"``) moves the end
    effector along the plan.

    The Jacobian is singular on the workspace's boundaries (``sin q2 = 0``),
    where finite joint rates cannot give every end-effector velocity. A plan
    must therefore stay where ``|sin q2| >= MIN_SIN`` on the start's branch.
    This is checked at construction over ``SAMPLES`` instants.

    Parameters
    ----------
    arm : Arm
        The kinematics to use.
    path : trajectory
        A Cartesian plan with ``eval(t) -> (p, v, a)``, ``t0``, ``duration`` and
        ``t_end``, such as :func:`line` or a :func:`quintic` between points.
    q_start : array_like, shape (..., 2)
        Joint angles at the plan's start (rad); ``fk(q_start)`` must be the
        plan's first point.

    Raises
    ------
    ValueError
        If ``fk(q_start)`` is not the plan's start, or the plan leaves the
        workspace or comes within ``MIN_SIN`` of its boundary.

    Examples
    --------
    >>> from twolink import Arm
    >>> arm = Arm(1.0, 0.7, 1.0, 1.0)
    >>> q0 = np.array([0.0, np.pi / 2])
    >>> ref = JointPath(arm, line(arm.fk(q0), [0.3, 1.2], tf=1.0), q0)
    >>> q, qd, qdd = ref.eval(0.5)
    >>> np.allclose(arm.fk(q), ref.path.eval(0.5)[0])
    True
    """

    MIN_SIN = 0.02     # smallest |sin q2| allowed along the plan (about 1.1 deg from a boundary)
    SAMPLES = 1025     # instants at which the plan is checked and its branch recorded

    def __init__(self, arm, path, q_start):
        self.arm, self.path = arm, path
        q_start = as_vec2("q_start", q_start)
        self.t0 = np.asarray(path.t0, dtype=float)
        self.duration = np.asarray(path.duration, dtype=float)
        start = path.eval(self.t0)[0]
        self.batch_shape = np.broadcast_shapes(q_start.shape[:-1], start.shape[:-1])
        q_start = np.broadcast_to(q_start, self.batch_shape + (2,))
        miss = np.max(np.abs(arm.fk(q_start) - start))
        if not miss <= 1e-6 * max(arm.l1 + arm.l2, 1.0):
            raise ValueError(f"q_start puts the end effector {miss:.3g} m away from the start of the path")
        self._up = np.sin(q_start[..., 1]) < 0.0            # the start's elbow branch, per arm
        u = np.linspace(0.0, 1.0, self.SAMPLES).reshape((-1,) + (1,) * len(self.batch_shape))
        t = self.t0 + u * self.duration
        p = np.broadcast_to(path.eval(t)[0], (self.SAMPLES,) + self.batch_shape + (2,))
        r = np.hypot(*np.moveaxis(p - np.asarray(arm.base, dtype=float), -1, 0))
        lo, hi = arm.reach
        # |sin q2| from the distance alone, so that points out of reach show up too (as 0).
        one_plus, one_minus = elbow_cosines(arm.l1, arm.l2, r)
        sin_q2 = np.sqrt(np.clip(one_plus * one_minus, 0.0, 1.0))
        worst = np.unravel_index(np.argmin(sin_q2), sin_q2.shape)
        if sin_q2[worst] < self.MIN_SIN:
            x, y = p[worst]
            if not lo <= r[worst] <= hi:
                raise ValueError(
                    f"the path leaves the workspace at ({x:.4g}, {y:.4g}) m: {r[worst]:.4g} m from the base, "
                    f"outside the reachable annulus [{lo:g}, {hi:g}] m; choose a target inside, or a joint-space path")
            raise ValueError(
                f"the path passes too near the workspace boundary at ({x:.4g}, {y:.4g}) m: |sin q2| = "
                f"{sin_q2[worst]:.3g} there, below {self.MIN_SIN:g}, so the joint rates would grow without bound; "
                f"choose a target further inside, or a joint-space path")
        q = self._ik(p)
        q = np.unwrap(q, axis=0)
        q = q + 2.0 * np.pi * np.round((q_start - q[0]) / (2.0 * np.pi))
        self._table = q.reshape(self.SAMPLES, -1, 2)         # (SAMPLES, B, 2): continuous branch per arm

    @property
    def t_end(self):
        """End time (s)."""
        return self.t0 + self.duration

    @property
    def q_samples(self):
        """The reference at ``SAMPLES`` instants evenly spread over the plan, shape (SAMPLES, ..., 2) (rad)."""
        return self._table.reshape((self.SAMPLES,) + self.batch_shape + (2,))

    def _ik(self, p):
        """IK of ``p`` on each arm's start branch (one IK call where all arms share a branch)."""
        if not np.any(self._up):
            return self.arm.ik(p, elbow="down")
        if np.all(self._up):
            return self.arm.ik(p, elbow="up")
        return np.where(self._up[..., None], self.arm.ik(p, elbow="up"), self.arm.ik(p, elbow="down"))

    def eval(self, t):
        """Joint angles (rad), rates (rad/s) and accelerations (rad/s^2) at ``t``, each (..., 2)."""
        t = np.asarray(t, dtype=float)
        p, v, a = self.path.eval(t)
        shape = np.broadcast_shapes(p.shape[:-1], self.batch_shape)
        p, v, a = (np.broadcast_to(x, shape + (2,)) for x in (p, v, a))
        q = self._ik(p)
        # Whole turns from the nearest recorded instant of the start's branch.
        u = np.clip((t - self.t0) / self.duration, 0.0, 1.0)
        j = np.rint(np.broadcast_to(u, shape) * (self.SAMPLES - 1)).astype(np.intp)
        B = self._table.shape[1]
        ref = self._table[j.reshape(-1, B), np.arange(B)].reshape(shape + (2,))
        q = q + 2.0 * np.pi * np.round((ref - q) / (2.0 * np.pi))
        J = self.arm.jacobian(q)
        qd = solve2(J, v)
        Jd = self.arm.jacobian_dot(q, qd)
        qdd = solve2(J, a - np.einsum("...ij,...j->...i", Jd, qd))
        return q, qd, qdd

    def __call__(self, t):
        return self.eval(t)

