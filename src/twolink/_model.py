"""The 2R arm's equations in numpy, each written once.

Every kinematic and dynamic term of the arm lives here, as a plain function
of the lumped parameters :class:`Params` and arrays of shape ``(..., 2)``.
:class:`twolink.Arm`, the simulator, the environment, the controllers, the
trajectories and the workspace code all call these; none of them writes an
equation of its own. The compiled twins in :mod:`twolink._kernels.physics`
are the only other copy, held equal to these by the lockstep tests.

The functions trust their callers: float arrays of shape ``(..., 2)`` that
already broadcast together (validation happens at the public edge, in
:class:`twolink.Arm` and friends).

Lumped parameters (see docs/theory.md)::

    a  = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2)
    b  = m2 l1 lc2
    d  = I2 + m2 lc2^2
    g1 = (m1 lc1 + m2 l1) g
    g2 = m2 lc2 g

so that ``M = [[a + 2 b cos q2, d12 + b cos q2], [d12 + b cos q2, d]]``,
``C(q, qd) qd = b sin q2 [-(2 qd1 qd2 + qd2^2), qd1^2]`` and
``G = [g1 cos q1 + g2 cos(q1 + q2), g2 cos(q1 + q2)]``. A motor rotor of
inertia ``Ir`` behind a gear of ratio ``gr`` (the RealAIGym plant's model)
adds ``(gr^2 + 1) Ir`` to ``a``, ``gr^2 Ir`` to ``d`` and ``-gr Ir`` to the
off-diagonal ``d12 = I2 + m2 lc2^2 - gr Ir``. Joint friction is the torque
``F(qd) = b_i qd_i + cf_i atan(100 qd_i)`` per joint (viscous and smoothed
Coulomb), so that ``M qdd + C qd + G + F = tau + J^T f_ext``.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from .angles import wrap_angle

__all__ = [
    "Params", "lumped", "solve2", "elbow", "fk", "joint_positions", "jacobian", "jacobian_dot", "ee_velocity",
    "ee_state", "jt_force", "mass_terms", "mass_matrix", "mass_inverse", "coriolis_terms", "coriolis_matrix",
    "gravity_terms", "friction_terms", "friction_slopes", "COULOMB_SHARPNESS",
    "inverse_dynamics", "forward_dynamics", "linearize", "energy", "inverse_mass_cartesian", "mass_bounds",
    "elbow_cosines", "ik_terms", "ik_solution", "nearest_branch",
]


# The slope of the smoothed Coulomb law at zero rate, ``atan(COULOMB_SHARPNESS qd)`` (s/rad), as the
# RealAIGym benchmark's plant writes it.
COULOMB_SHARPNESS = 100.0


class Params(NamedTuple):
    """Flat float parameters of an arm: link lengths, lumped inertias, gravity terms, base, friction (SI)."""

    l1: float
    l2: float
    a: float
    b: float
    d: float
    g1: float  # (m1 lc1 + m2 l1) g
    g2: float  # m2 lc2 g
    bx: float
    by: float
    d12: float = 0.0       # the constant part of M12: I2 + m2 lc2^2 - gr Ir
    b1: float = 0.0        # viscous damping of joint 1 (N m s/rad)
    b2: float = 0.0
    cf1: float = 0.0       # Coulomb friction of joint 1 (N m)
    cf2: float = 0.0
    friction: float = 0.0  # 1.0 if any of b1, b2, cf1, cf2 is nonzero, else 0.0


def lumped(l1, l2, m1, m2, lc1, lc2, I1, I2, g, base, b1=0.0, b2=0.0, cf1=0.0, cf2=0.0, Ir=0.0,
           gr=1.0) -> Params:
    """The :class:`Params` of an arm from its physical parameters (SI units).

    ``Ir`` (kg m^2) and ``gr`` are a motor rotor's inertia and gear ratio; with ``Ir = 0`` the
    lumped inertias are the links' alone, bit for bit.
    """
    d = I2 + m2 * lc2 ** 2
    a = I1 + I2 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2)
    d12 = d
    if Ir != 0.0:
        a, d, d12 = a + (gr * gr + 1.0) * Ir, d + gr * gr * Ir, d - gr * Ir
    return Params(l1=l1, l2=l2, a=a,
                  b=m2 * l1 * lc2,
                  d=d,
                  g1=(m1 * lc1 + m2 * l1) * g,
                  g2=m2 * lc2 * g,
                  bx=base[0], by=base[1],
                  d12=d12, b1=b1, b2=b2, cf1=cf1, cf2=cf2,
                  friction=1.0 if (b1 or b2 or cf1 or cf2) else 0.0)


def solve2(A, b):
    """``A^-1 b`` for (..., 2, 2) ``A`` and (..., 2) ``b``, by Cramer's rule (no inverse formed)."""
    det = A[..., 0, 0] * A[..., 1, 1] - A[..., 0, 1] * A[..., 1, 0]
    x0 = (A[..., 1, 1] * b[..., 0] - A[..., 0, 1] * b[..., 1]) / det
    x1 = (A[..., 0, 0] * b[..., 1] - A[..., 1, 0] * b[..., 0]) / det
    return np.stack([x0, x1], axis=-1)


def _spin(q):
    """``(cos q1, sin q1, cos(q1 + q2), sin(q1 + q2))``: the link directions."""
    q12 = q[..., 0] + q[..., 1]
    return np.cos(q[..., 0]), np.sin(q[..., 0]), np.cos(q12), np.sin(q12)


# ---------------------------------------------------------------- kinematics
def _points(p: Params, c1, s1, c12, s12):
    """Elbow and end-effector coordinates ``(ex, ey, x, y)`` from the link directions."""
    ex = p.bx + p.l1 * c1
    ey = p.by + p.l1 * s1
    return ex, ey, ex + p.l2 * c12, ey + p.l2 * s12


def elbow(p: Params, q):
    """Elbow position (m), shape (..., 2)."""
    ex, ey, _, _ = _points(p, *_spin(q))
    return np.stack([ex, ey], axis=-1)


def fk(p: Params, q):
    """End-effector position (m), shape (..., 2)."""
    _, _, x, y = _points(p, *_spin(q))
    return np.stack([x, y], axis=-1)


def joint_positions(p: Params, q):
    """Base, elbow and end effector (m), shape (..., 3, 2)."""
    ex, ey, x, y = _points(p, *_spin(q))
    base = np.broadcast_to(np.array([p.bx, p.by]), np.shape(ex) + (2,))
    return np.stack([base, np.stack([ex, ey], -1), np.stack([x, y], -1)], axis=-2)


def _jacobian_from(p: Params, c1, s1, c12, s12):
    out = np.empty(np.shape(c1) + (2, 2))
    out[..., 0, 1] = -p.l2 * s12
    out[..., 0, 0] = -p.l1 * s1 + out[..., 0, 1]
    out[..., 1, 1] = p.l2 * c12
    out[..., 1, 0] = p.l1 * c1 + out[..., 1, 1]
    return out


def jacobian(p: Params, q):
    """``d ee / d q`` (m/rad), shape (..., 2, 2)."""
    return _jacobian_from(p, *_spin(q))


def jacobian_dot(p: Params, q, qd):
    """``dJ/dt`` (m/(rad s)), shape (..., 2, 2): ``ee_acc = J qdd + jacobian_dot(q, qd) qd``."""
    c1, s1, c12, s12 = _spin(q)
    w1 = qd[..., 0]
    w12 = qd[..., 0] + qd[..., 1]
    out = np.empty(np.broadcast_shapes(q.shape, qd.shape)[:-1] + (2, 2))
    out[..., 0, 1] = -p.l2 * c12 * w12
    out[..., 0, 0] = -p.l1 * c1 * w1 + out[..., 0, 1]
    out[..., 1, 1] = -p.l2 * s12 * w12
    out[..., 1, 0] = -p.l1 * s1 * w1 + out[..., 1, 1]
    return out


def _times(J, x):
    return np.einsum("...ij,...j->...i", J, x)


def ee_velocity(p: Params, q, qd):
    """End-effector velocity ``J(q) qd`` (m/s), shape (..., 2)."""
    return _times(jacobian(p, q), qd)


def ee_state(p: Params, q, qd):
    """End-effector position (m) and velocity ``J qd`` (m/s), each (..., 2), from one evaluation of the sines."""
    c1, s1, c12, s12 = _spin(q)
    _, _, x, y = _points(p, c1, s1, c12, s12)
    ee = np.stack([x, y], axis=-1)
    shape = np.broadcast_shapes(q.shape, qd.shape)
    if ee.shape != shape:
        ee = np.broadcast_to(ee, shape).copy()
    return ee, _times(_jacobian_from(p, c1, s1, c12, s12), qd)


def jt_force(p: Params, q, f):
    """``J(q)^T f``: joint torques (N m) of an end-effector force ``f`` (N), shape (..., 2)."""
    return np.einsum("...ji,...j->...i", jacobian(p, q), f)


# ------------------------------------------------------------------ dynamics
def mass_terms(p: Params, q):
    """``(M11, M12, M22)`` of the mass matrix (kg m^2), each shape (...)."""
    bc = p.b * np.cos(q[..., 1])
    m22 = np.full(q.shape[:-1], p.d)
    return p.a + 2.0 * bc, p.d12 + bc, m22


def mass_matrix(p: Params, q):
    """``M(q)`` (kg m^2), shape (..., 2, 2)."""
    m11, m12, m22 = mass_terms(p, q)
    return np.stack([np.stack([m11, m12], -1), np.stack([m12, m22], -1)], -2)


def _inverse_terms(p: Params, q):
    """``(W11, W12, W22)`` of ``M(q)^-1`` (1/(kg m^2)): the closed-form 2x2 inverse, adjugate over determinant."""
    m11, m12, m22 = mass_terms(p, q)
    det = m11 * m22 - m12 * m12
    return m22 / det, -m12 / det, m11 / det


def mass_inverse(p: Params, q):
    """``M(q)^-1`` (1/(kg m^2)), shape (..., 2, 2), in closed form (for the linearisation's ``B``; to solve
    ``M x = b`` use :func:`forward_dynamics` or :func:`solve2`)."""
    i11, i12, i22 = _inverse_terms(p, q)
    return np.stack([np.stack([i11, i12], -1), np.stack([i12, i22], -1)], -2)


def coriolis_terms(p: Params, q, qd):
    """The two components of ``C(q, qd) qd`` (N m)."""
    h = p.b * np.sin(q[..., 1])
    w1, w2 = qd[..., 0], qd[..., 1]
    return -h * (2.0 * w1 * w2 + w2 * w2), h * w1 * w1


def coriolis_matrix(p: Params, q, qd):
    """Christoffel-form ``C(q, qd)`` (kg m^2/s), shape (..., 2, 2): ``dM/dt - 2C`` is skew."""
    h = p.b * np.sin(q[..., 1])
    w1, w2 = qd[..., 0], qd[..., 1]
    zero = np.zeros_like(h)
    return np.stack([np.stack([-h * w2, -h * (w1 + w2)], -1), np.stack([h * w1, zero], -1)], -2)


def gravity_terms(p: Params, q):
    """The two components of ``G(q)`` (N m)."""
    c12 = p.g2 * np.cos(q[..., 0] + q[..., 1])
    return p.g1 * np.cos(q[..., 0]) + c12, c12


def friction_terms(p: Params, qd):
    """The two components of the joint friction ``F(qd) = b qd + cf atan(100 qd)`` (N m).

    The torque friction takes out of each joint (it opposes the rate); ``(0, 0)`` for an arm
    without friction.
    """
    w1, w2 = qd[..., 0], qd[..., 1]
    k = COULOMB_SHARPNESS
    return p.b1 * w1 + p.cf1 * np.arctan(k * w1), p.b2 * w2 + p.cf2 * np.arctan(k * w2)


def friction_slopes(p: Params, qd):
    """``dF_i/dqd_i = b_i + 100 cf_i / (1 + (100 qd_i)^2)`` (N m s/rad), each (...)."""
    k = COULOMB_SHARPNESS
    w1, w2 = k * qd[..., 0], k * qd[..., 1]
    return p.b1 + k * p.cf1 / (1.0 + w1 * w1), p.b2 + k * p.cf2 / (1.0 + w2 * w2)


def inverse_dynamics(p: Params, q, qd, qdd, f_ext=None):
    """``M qdd + C qd + G + F - J^T f_ext`` (N m), shape (..., 2)."""
    m11, m12, m22 = mass_terms(p, q)
    c1, c2 = coriolis_terms(p, q, qd)
    g1, g2 = gravity_terms(p, q)
    tau = np.stack([m11 * qdd[..., 0] + m12 * qdd[..., 1] + c1 + g1,
                    m12 * qdd[..., 0] + m22 * qdd[..., 1] + c2 + g2], axis=-1)
    if p.friction:
        tau = tau + np.stack(friction_terms(p, qd), axis=-1)
    if f_ext is not None:
        tau = tau - jt_force(p, q, f_ext)
    return tau


def forward_dynamics(p: Params, q, qd, tau, f_ext=None):
    """``qdd`` (rad/s^2) solving ``M qdd = tau + J^T f_ext - C qd - G - F`` in closed form, shape (..., 2)."""
    m11, m12, m22 = mass_terms(p, q)
    c1, c2 = coriolis_terms(p, q, qd)
    g1, g2 = gravity_terms(p, q)
    r1 = tau[..., 0] - c1 - g1
    r2 = tau[..., 1] - c2 - g2
    if p.friction:
        f1, f2 = friction_terms(p, qd)
        r1, r2 = r1 - f1, r2 - f2
    if f_ext is not None:
        jtf = jt_force(p, q, f_ext)
        r1 = r1 + jtf[..., 0]
        r2 = r2 + jtf[..., 1]
    det = m11 * m22 - m12 * m12
    return np.stack([(m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det], axis=-1)


def linearize(p: Params, q, qd, tau):
    """``(A, B)`` of ``xdot = f(x, u)`` at ``x = (q, qd)``, ``u = tau``: the Jacobians of the dynamics, closed form.

    ``A`` (..., 4, 4) is ``[[0, I], [d qdd/d q, d qdd/d qd]]`` and ``B`` (..., 4, 2) is ``[[0], [M^-1]]``.
    Differentiating ``M qdd + h(q, qd) = tau`` with ``h = C qd + G`` gives

        d qdd/d q_k  = -M^-1 (dM/dq_k qdd + dh/dq_k)
        d qdd/d qd_k = -M^-1 dh/dqd_k

    with ``qdd`` the forward dynamics at the point and ``h = C qd + G + F`` (friction included).
    ``M`` depends on ``q2`` alone, ``dM/dq2 = -b sin q2 [[2, 1], [1, 0]]`` (the rotor's terms are
    constant); the ``C qd`` terms and ``G`` are differentiated term by term below, and the friction
    ``F_i(qd_i)`` adds its slope ``b_i + 100 cf_i / (1 + (100 qd_i)^2)`` to ``dh_i/dqd_i``.
    ``M^-1`` is the closed-form 2x2 (adjugate over determinant).
    """
    shape = np.broadcast_shapes(q.shape, qd.shape, tau.shape)[:-1]
    i11, i12, i22 = _inverse_terms(p, q)                      # M^-1, symmetric
    c1, c2 = coriolis_terms(p, q, qd)
    g1, g2 = gravity_terms(p, q)
    r1, r2 = tau[..., 0] - c1 - g1, tau[..., 1] - c2 - g2
    if p.friction:
        f1, f2 = friction_terms(p, qd)
        r1, r2 = r1 - f1, r2 - f2
    a1, a2 = i11 * r1 + i12 * r2, i12 * r1 + i22 * r2        # qdd = M^-1 (tau - h), the forward dynamics
    w1, w2 = qd[..., 0], qd[..., 1]
    h, hc = p.b * np.sin(q[..., 1]), p.b * np.cos(q[..., 1])
    gs1 = p.g1 * np.sin(q[..., 0])
    gs12 = p.g2 * np.sin(q[..., 0] + q[..., 1])
    # r_k = dM/dq_k qdd + dh/dq_k, the derivative of the residual M qdd + h - tau; then d qdd/d. = -M^-1 r
    r_q1 = (-gs1 - gs12, -gs12)                                       # dM/dq1 = 0, d(C qd)/dq1 = 0
    r_q2 = (-h * (2.0 * a1 + a2) - hc * (2.0 * w1 * w2 + w2 * w2) - gs12,
            -h * a1 + hc * w1 * w1 - gs12)
    r_w1 = (-2.0 * h * w2, 2.0 * h * w1)
    r_w2 = (-2.0 * h * (w1 + w2), 0.0)
    if p.friction:
        k1, k2 = friction_slopes(p, qd)
        r_w1 = (r_w1[0] + k1, r_w1[1])
        r_w2 = (r_w2[0], r_w2[1] + k2)
    A = np.zeros(shape + (4, 4))
    A[..., 0, 2] = 1.0
    A[..., 1, 3] = 1.0
    for k, (r1, r2) in enumerate((r_q1, r_q2, r_w1, r_w2)):
        A[..., 2, k] = -(i11 * r1 + i12 * r2)
        A[..., 3, k] = -(i12 * r1 + i22 * r2)
    B = np.zeros(shape + (4, 2))
    B[..., 2, 0] = i11
    B[..., 2, 1] = B[..., 3, 0] = i12
    B[..., 3, 1] = i22
    return A, B


def energy(p: Params, q, qd):
    """Kinetic and potential energy (J), each (...); potential from the pose hanging straight down.

    The kinetic energy is ``qd^T M qd / 2`` with the rotor's inertia in ``M``. Friction takes energy
    out at the rate ``qd . F(qd)`` (W); the total is conserved only without friction and torque.
    """
    m11, m12, m22 = mass_terms(p, q)
    w1, w2 = qd[..., 0], qd[..., 1]
    kinetic = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)
    potential = p.g1 * (np.sin(q[..., 0]) + 1.0) + p.g2 * (np.sin(q[..., 0] + q[..., 1]) + 1.0)
    return kinetic, potential


def inverse_mass_cartesian(p: Params, q):
    """``W = J M^-1 J^T`` (1/kg), shape (..., 2, 2): the inverse of the end effector's effective mass.

    ``M^-1 J^T`` comes from the closed-form 2x2 solve; the result is symmetrised.
    """
    m11, m12, m22 = mass_terms(p, q)
    J = jacobian(p, q)
    det = m11 * m22 - m12 * m12
    # X = M^-1 J^T column by column (Cramer's rule); W = J X.
    X = np.empty(J.shape)
    for j in range(2):
        b1, b2 = J[..., j, 0], J[..., j, 1]
        X[..., 0, j] = (m22 * b1 - m12 * b2) / det
        X[..., 1, j] = (m11 * b2 - m12 * b1) / det
    W = J @ X
    return 0.5 * (W + np.swapaxes(W, -1, -2))


@functools.lru_cache(maxsize=64)
def mass_bounds(p: Params) -> tuple[float, float]:
    """Bounds on the arm's inverse inertias over every configuration.

    Returns ``(inv_joint, inv_cartesian)``: the largest eigenvalue of ``M(q)^-1``
    (1/(kg m^2)) and of ``J M^-1 J^T`` (1/kg) over ``q2`` (``q1`` does not enter).
    """
    q2 = np.linspace(-np.pi, np.pi, 721)
    q = np.stack([np.zeros_like(q2), q2], axis=-1)
    m11, m12, m22 = mass_terms(p, q)
    # Largest eigenvalue of M^-1 is 1 / smallest eigenvalue of M (closed form for 2x2).
    tr, det = m11 + m22, m11 * m22 - m12 * m12
    lam_min_m = 0.5 * (tr - np.sqrt(np.maximum(tr * tr - 4.0 * det, 0.0)))
    lam_max_w = np.linalg.eigvalsh(inverse_mass_cartesian(p, q))[..., -1]
    return float(np.max(1.0 / lam_min_m)), float(np.max(lam_max_w))


# ------------------------------------------------------- inverse kinematics
def elbow_cosines(l1, l2, r):
    """``(1 + cos q2, 1 - cos q2)`` for a tip at distance ``r`` (m) from the base; not clipped.

    Both come from factored differences of squares, ``(r - |l1 - l2|)(r + |l1 - l2|) / (2 l1 l2)``
    and ``(l1 + l2 - r)(l1 + l2 + r) / (2 l1 l2)``, so that ``sin q2`` and ``l1 + l2 cos q2``
    keep full relative accuracy next to the folded and stretched poses (``cos q2`` formed
    directly from ``r^2 - l1^2 - l2^2`` rounds a target 1e-8 m from the base of an arm with equal
    links onto the base). Outside the reachable annulus one of them is negative.
    """
    lo = abs(l1 - l2)
    hi = l1 + l2
    two_l1l2 = 2.0 * l1 * l2
    return (r - lo) * (r + lo) / two_l1l2, (hi - r) * (hi + r) / two_l1l2


def ik_terms(l1, l2, r):
    """``(cos q2, |sin q2|, l1 + l2 cos q2)`` for a tip at distance ``r`` (m), clamped onto the annulus.

    Works on arrays, and on Python floats without numpy (the workspace's one-point path runs
    every frame of the lab).
    """
    a, b = elbow_cosines(l1, l2, r)
    if isinstance(a, float):
        a, b = min(max(a, 0.0), 2.0), min(max(b, 0.0), 2.0)
        return min(max(0.5 * (a - b), -1.0), 1.0), math.sqrt(a * b), (l1 - l2) + l2 * a
    a = np.clip(a, 0.0, 2.0)
    b = np.clip(b, 0.0, 2.0)
    return np.clip(0.5 * (a - b), -1.0, 1.0), np.sqrt(a * b), (l1 - l2) + l2 * a


def ik_solution(l2, c2, s2, k1, dx, dy):
    """Joint angles ``(q1, q2)`` (rad) from the elbow terms of :func:`ik_terms`, ``s2`` signed by the branch.

    ``(dx, dy)`` is the target relative to the base (m). Returns a pair of floats or arrays.
    """
    atan2 = math.atan2 if isinstance(s2, float) and isinstance(dx, float) else np.arctan2
    return atan2(dy, dx) - atan2(l2 * s2, k1), atan2(s2, c2)


def nearest_branch(branches, q_ref, allowed=None):
    """The solution nearest ``q_ref``, each joint unwrapped to within half a turn of it.

    Parameters
    ----------
    branches : sequence of ndarray, shape (..., 2)
        Candidate joint angles (rad), in order of preference for ties.
    q_ref : ndarray, shape (..., 2)
        Reference joint angles (rad).
    allowed : callable(q) -> bool array, optional
        Candidates for which it is False are never taken.

    Returns
    -------
    q : ndarray, shape (..., 2)
        ``q_ref + wrap(q_branch - q_ref)`` for the nearest candidate (rad).
    cost : ndarray, shape (...)
        Its squared joint distance from ``q_ref`` (rad^2); ``inf`` where no candidate is allowed.
    """
    best = best_cost = None
    for q in branches:
        delta = wrap_angle(q - q_ref)
        cost = np.sum(delta * delta, axis=-1)
        q = q_ref + delta
        if allowed is not None:
            cost = np.where(allowed(q), cost, np.inf)
        if best is None:
            best, best_cost = q, cost
        else:
            take = cost < best_cost
            best = np.where(take[..., None], q, best)
            best_cost = np.minimum(cost, best_cost)
    return best, best_cost
