"""One-state arm physics shared by every kernel.

Each function works on one state in scalars, with the parameters packed in
one float64 array ``P`` (:attr:`twolink.Arm.packed`, columns ``P_*`` of
:mod:`twolink._kernels.layout`) and the joint angles passed as their sines
and cosines (``s1, c1, s2, c2``; ``cos(q1 + q2)`` and ``sin(q1 + q2)`` come
from the angle-sum identities). Walls arrive as the table ``W`` of
:meth:`twolink.Env.table`, one row per wall (columns ``W_*``); an empty
``(0, W_SIZE)`` table means no walls.

These are the compiled twins of :mod:`twolink._model` (and of the contact
model in :mod:`twolink.env`), held equal to them by the tests.

The integrator steps take the acceleration function as their first argument
(numba compiles one copy per function): :func:`accel` for the scalar loops
(any angle, walls), :func:`accel_free` and :func:`accel_rough` for the
vectorised loops (no walls, polynomial ``sincos`` only; without and with the
joint friction, chosen once per loop on ``P[P_FRICTION]``, since a branch on
it inside the loop keeps LLVM from vectorising).

Inlining (here and in :mod:`twolink._kernels.laws`): the helpers are
``inline="always"``, spliced into their callers by numba, except four that
the loops call as ordinary compiled functions: :func:`accel`, :func:`sensed`
and :func:`integrate` here and ``reference`` in the laws. They hold loops or
many inlined pieces and are called from several places; inlining them too
made ``run`` and ``advance`` take about five times longer to compile (numba
copies the callee's IR at every call site) and ran no faster. ``accel``,
``sensed`` and ``reference`` compile to call-free code, so the reference
counts numba keeps on their array arguments are pruned away; ``integrate``
keeps one atomic incref/decref pair per array argument and substep.
"""

from __future__ import annotations

import math

import numba as nb

from . import JIT_OPTIONS
from ._math import fma, sincos, sincos2
from .layout import (
    P_A,
    P_B,
    P_B1,
    P_B2,
    P_BX,
    P_BY,
    P_CF1,
    P_CF2,
    P_D,
    P_D12,
    P_FRICTION,
    P_G1,
    P_G2,
    P_L1,
    P_L2,
    RK4,
    W_AX,
    W_AY,
    W_DAMPING,
    W_FRICTION,
    W_LENGTH,
    W_NX,
    W_NY,
    W_STIFFNESS,
    W_THICKNESS,
    W_UX,
    W_UY,
    W_V_EPS,
)

_INLINE = dict(inline="always", **JIT_OPTIONS)
COULOMB_SHARPNESS = 100.0   # as _model.COULOMB_SHARPNESS (the tests hold them equal)


@nb.njit(**_INLINE)
def params_tuple(P):
    """The packed parameters ``P`` as a tuple, indexed by the same ``P_*`` constants.

    The batch loop hands the laws and the integrators a tuple: numba keeps no reference count
    on it, where an array read inside a branching law keeps the loop over arms from vectorising.
    """
    return (P[P_L1], P[P_L2], P[P_A], P[P_B], P[P_D], P[P_G1], P[P_G2], P[P_BX], P[P_BY],
            P[P_D12], P[P_B1], P[P_B2], P[P_CF1], P[P_CF2], P[P_FRICTION])


assert (P_L1, P_L2, P_A, P_B, P_D, P_G1, P_G2, P_BX, P_BY, P_D12, P_B1, P_B2, P_CF1, P_CF2,
        P_FRICTION) == tuple(range(15))


# --------------------------------------------------------------- kinematics
@nb.njit(**_INLINE)
def ee(P, s1, c1, s2, c2, w1, w2):
    """End-effector position and velocity ``(x, y, vx, vy)`` (m, m/s)."""
    l1, l2 = P[P_L1], P[P_L2]
    c12 = c1 * c2 - s1 * s2
    s12 = s1 * c2 + c1 * s2
    w12 = w1 + w2
    x = P[P_BX] + l1 * c1 + l2 * c12
    y = P[P_BY] + l1 * s1 + l2 * s12
    vx = -l1 * s1 * w1 - l2 * s12 * w12
    vy = l1 * c1 * w1 + l2 * c12 * w12
    return x, y, vx, vy


@nb.njit(**_INLINE)
def jt_f(P, s1, c1, s2, c2, fx, fy):
    """``J(q)^T f``: joint torques (N m) of an end-effector force ``f`` (N)."""
    l1, l2 = P[P_L1], P[P_L2]
    jx2 = -l2 * (s1 * c2 + c1 * s2)
    jy2 = l2 * (c1 * c2 - s1 * s2)
    return (jx2 - l1 * s1) * fx + (jy2 + l1 * c1) * fy, jx2 * fx + jy2 * fy


# ----------------------------------------------------------------- dynamics
@nb.njit(**_INLINE)
def gravity(P, s1, c1, s2, c2):
    """Gravity torques ``G(q)`` (N m)."""
    gg2 = P[P_G2] * fma(c1, c2, -(s1 * s2))
    return fma(P[P_G1], c1, gg2), gg2


@nb.njit(**_INLINE)
def friction(P, w1, w2):
    """Joint friction ``F = b qd + cf atan(100 qd)`` (N m), the twin of ``_model.friction_terms``."""
    return (P[P_B1] * w1 + P[P_CF1] * math.atan(COULOMB_SHARPNESS * w1),
            P[P_B2] * w2 + P[P_CF2] * math.atan(COULOMB_SHARPNESS * w2))


@nb.njit(**_INLINE)
def mass_rhs_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """``M11, M12`` (``M22`` is ``P[P_D]``) and ``tau - C(q, qd) qd - G(q)``: friction left out."""
    bc = P[P_B] * c2
    h = P[P_B] * s2
    g1, g2 = gravity(P, s1, c1, s2, c2)
    r1 = fma(h, w2 * fma(2.0, w1, w2), t1) - g1
    r2 = fma(-h * w1, w1, t2) - g2
    return fma(2.0, bc, P[P_A]), P[P_D12] + bc, r1, r2


@nb.njit(**_INLINE)
def mass_rhs_rough(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """:func:`mass_rhs` with the friction always taken off."""
    m11, m12, r1, r2 = mass_rhs_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2)
    f1, f2 = friction(P, w1, w2)
    return m11, m12, r1 - f1, r2 - f2


@nb.njit(**_INLINE)
def mass_rhs(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """``M11, M12`` (``M22`` is ``P[P_D]``) and ``tau - C(q, qd) qd - G(q) - F(qd)``.

    The friction's ``atan`` only where the arm has friction (``P[P_FRICTION]``). The vectorised
    loops cannot take that branch (LLVM leaves the loop scalar): they test the flag once and run
    :func:`accel_free` or :func:`accel_rough`, which give the same bits as this.
    """
    if P[P_FRICTION] != 0.0:
        return mass_rhs_rough(P, s1, c1, s2, c2, w1, w2, t1, t2)
    return mass_rhs_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2)


@nb.njit(**_INLINE)
def solve(m11, m12, m22, r1, r2):
    """``M^{-1} r`` for symmetric 2x2 ``M`` by Cramer's rule, one division."""
    inv = 1.0 / fma(m11, m22, -(m12 * m12))
    return fma(m22, r1, -(m12 * r2)) * inv, fma(m11, r2, -(m12 * r1)) * inv


@nb.njit(**_INLINE)
def fd_core(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """Forward dynamics ``qdd`` (rad/s^2) without external force."""
    m11, m12, r1, r2 = mass_rhs(P, s1, c1, s2, c2, w1, w2, t1, t2)
    return solve(m11, m12, P[P_D], r1, r2)


@nb.njit(**_INLINE)
def fd_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """:func:`fd_core` of an arm without friction (``P[P_FRICTION] == 0``), branch-free."""
    m11, m12, r1, r2 = mass_rhs_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2)
    return solve(m11, m12, P[P_D], r1, r2)


@nb.njit(**_INLINE)
def fd_rough(P, s1, c1, s2, c2, w1, w2, t1, t2):
    """:func:`fd_core` of an arm with friction (``P[P_FRICTION] != 0``), branch-free."""
    m11, m12, r1, r2 = mass_rhs_rough(P, s1, c1, s2, c2, w1, w2, t1, t2)
    return solve(m11, m12, P[P_D], r1, r2)


@nb.njit(**_INLINE)
def fd_fext_core(P, sc, w, u, f):
    """Forward dynamics ``qdd`` (rad/s^2) with an end-effector force ``f = (fx, fy)`` (N).

    ``sc = (s1, c1, s2, c2)`` the angles' sines and cosines, ``w = (w1, w2)`` the rates (rad/s), ``u = (t1, t2)``
    the joint torques (N m).
    """
    return fd_fext_with(mass_rhs, P, sc, w, u, f)


@nb.njit(**_INLINE)
def fd_fext_with(rhs, P, sc, w, u, f):
    """:func:`fd_fext_core` with the right-hand side ``rhs`` (:func:`mass_rhs`, :func:`mass_rhs_smooth` or
    :func:`mass_rhs_rough`)."""
    s1, c1, s2, c2 = sc
    w1, w2 = w
    t1, t2 = u
    fx, fy = f
    m11, m12, r1, r2 = rhs(P, s1, c1, s2, c2, w1, w2, t1, t2)
    j1, j2 = jt_f(P, s1, c1, s2, c2, fx, fy)
    return solve(m11, m12, P[P_D], r1 + j1, r2 + j2)


@nb.njit(**_INLINE)
def inverse_dynamics(P, s1, c1, s2, c2, w1, w2, v1, v2):
    """``M(q) v + C(q, qd) qd + G(q) + F(qd)`` (N m) for a joint acceleration ``v``.

    The friction's ``atan`` only where ``P[P_FRICTION]`` is set; the batch loop's computed-torque
    pass tests the flag once and runs :func:`inverse_dynamics_smooth` or :func:`inverse_dynamics_rough`.
    """
    if P[P_FRICTION] != 0.0:
        return inverse_dynamics_rough(P, s1, c1, s2, c2, w1, w2, v1, v2)
    return inverse_dynamics_smooth(P, s1, c1, s2, c2, w1, w2, v1, v2)


@nb.njit(**_INLINE)
def inverse_dynamics_rough(P, s1, c1, s2, c2, w1, w2, v1, v2):
    """:func:`inverse_dynamics` of an arm with friction, branch-free."""
    u1, u2 = inverse_dynamics_smooth(P, s1, c1, s2, c2, w1, w2, v1, v2)
    f1, f2 = friction(P, w1, w2)
    return u1 + f1, u2 + f2


@nb.njit(**_INLINE)
def inverse_dynamics_smooth(P, s1, c1, s2, c2, w1, w2, v1, v2):
    """``M(q) v + C(q, qd) qd + G(q)`` (N m): :func:`inverse_dynamics` with the friction left out."""
    d = P[P_D]
    bc = P[P_B] * c2
    h = P[P_B] * s2
    g1, g2 = gravity(P, s1, c1, s2, c2)
    m11 = P[P_A] + 2.0 * bc
    m12 = P[P_D12] + bc
    return (m11 * v1 + m12 * v2 - h * (2.0 * w1 * w2 + w2 * w2) + g1,
            m12 * v1 + d * v2 + h * w1 * w1 + g2)


# ------------------------------------------------------------------ contact
@nb.njit(**_INLINE)
def contact(P, W, s1, c1, s2, c2, w1, w2):
    """Force ``(fx, fy)`` (N) the walls of ``W`` apply to the end effector (a spring-damper per slab)."""
    fx = 0.0
    fy = 0.0
    if W.shape[0] == 0:
        return fx, fy
    x, y, vx, vy = ee(P, s1, c1, s2, c2, w1, w2)
    for j in range(W.shape[0]):
        rx = x - W[j, W_AX]
        ry = y - W[j, W_AY]
        ux, uy, nx, ny = W[j, W_UX], W[j, W_UY], W[j, W_NX], W[j, W_NY]
        s = rx * ux + ry * uy
        d = rx * nx + ry * ny
        if s >= 0.0 and s <= W[j, W_LENGTH] and d > 0.0 and d < W[j, W_THICKNESS]:
            vn = vx * nx + vy * ny
            fn = max(0.0, W[j, W_STIFFNESS] * d + W[j, W_DAMPING] * vn)
            fwx = -fn * nx
            fwy = -fn * ny
            if W[j, W_FRICTION] > 0.0:
                vt = vx * ux + vy * uy
                ft = -W[j, W_FRICTION] * fn * vt / math.sqrt(vt * vt + W[j, W_V_EPS] * W[j, W_V_EPS])
                fwx = fwx + ft * ux
                fwy = fwy + ft * uy
            fx += fwx
            fy += fwy
    return fx, fy


@nb.njit(**JIT_OPTIONS)
def sensed(P, W, q1, q2, w1, w2):
    """The contact force the arm senses, ``-contact`` (N), at the state ``(q, qd)``.

    Without walls ``(-0.0, -0.0)``, what ``-contact`` gives, without computing the sines.
    """
    if W.shape[0] == 0:
        return -0.0, -0.0
    s1, c1, s2, c2 = sincos2(q1, q2)
    fx, fy = contact(P, W, s1, c1, s2, c2, w1, w2)
    return -fx, -fy


# -------------------------------------------------------------- integrators
@nb.njit(**_INLINE)
def accel_at(P, W, sc, w, u, f):
    """:func:`accel` from the angles' sines and cosines ``sc`` and the walls' force ``f`` already known (the
    arguments of :func:`fd_fext_core`)."""
    if W.shape[0] > 0:
        return fd_fext_core(P, sc, w, u, f)
    s1, c1, s2, c2 = sc
    return fd_core(P, s1, c1, s2, c2, w[0], w[1], u[0], u[1])


@nb.njit(**JIT_OPTIONS)
def accel(P, W, q1, q2, w1, w2, t1, t2):
    """``qdd`` of one state under torque ``t`` and the walls' force; any angle (libm beyond SINCOS_MAX).

    The friction flag is tested once, here at the top, and each side is branch-free: with the test
    inside (in :func:`mass_rhs`), numba kept an atomic reference count on ``P`` and ``W`` per call
    (its pruner gave up on that flow), and the wall push ran 1.4x slower.
    """
    if P[P_FRICTION] != 0.0:
        return accel_with(mass_rhs_rough, fd_rough, P, W, q1, q2, w1, w2, t1, t2)
    return accel_with(mass_rhs_smooth, fd_smooth, P, W, q1, q2, w1, w2, t1, t2)


@nb.njit(**_INLINE)
def accel_with(rhs, fd, P, W, q1, q2, w1, w2, t1, t2):
    """:func:`accel` with the right-hand side ``rhs`` (walls) and the forward dynamics ``fd`` (no walls) of one
    friction branch."""
    s1, c1, s2, c2 = sincos2(q1, q2)
    # Written out rather than as contact() + accel_at(): that form ran the passive loop ~1.8x slower.
    if W.shape[0] > 0:
        fx, fy = contact(P, W, s1, c1, s2, c2, w1, w2)
        return fd_fext_with(rhs, P, (s1, c1, s2, c2), (w1, w2), (t1, t2), (fx, fy))
    return fd(P, s1, c1, s2, c2, w1, w2, t1, t2)


@nb.njit(**_INLINE)
def accel_free(P, W, q1, q2, w1, w2, t1, t2):
    """``qdd`` of one state of an arm without friction, ``W`` ignored; branch-free (the caller keeps angles
    within SINCOS_MAX and runs :func:`accel_rough` instead where ``P[P_FRICTION]`` is set)."""
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    return fd_smooth(P, s1, c1, s2, c2, w1, w2, t1, t2)


@nb.njit(**_INLINE)
def accel_rough(P, W, q1, q2, w1, w2, t1, t2):
    """:func:`accel_free` of an arm with friction: the same bits as :func:`accel` without walls."""
    s1, c1 = sincos(q1)
    s2, c2 = sincos(q2)
    return fd_rough(P, s1, c1, s2, c2, w1, w2, t1, t2)


@nb.njit(**_INLINE)
def rk4(acc, P, W, q1, q2, w1, w2, t1, t2, h):
    """One classical Runge-Kutta step of ``h`` (s) under a held torque ``t`` (N m).

    ``acc`` is :func:`accel` or :func:`accel_free`.
    """
    return rk4_from(acc, acc(P, W, q1, q2, w1, w2, t1, t2), P, W, (q1, q2, w1, w2), (t1, t2), h)


@nb.njit(**_INLINE)
def rk4_from(acc, a0, P, W, x, u, h):
    """:func:`rk4` of the state ``x = (q1, q2, w1, w2)`` under ``u = (t1, t2)``, given its first stage, the
    acceleration ``a0 = (a1, b1)`` at the start state."""
    a1, b1 = a0
    q1, q2, w1, w2 = x
    t1, t2 = u
    hh = 0.5 * h
    q1b, q2b = fma(hh, w1, q1), fma(hh, w2, q2)
    w1b, w2b = fma(hh, a1, w1), fma(hh, b1, w2)
    a2, b2 = acc(P, W, q1b, q2b, w1b, w2b, t1, t2)
    q1c, q2c = fma(hh, w1b, q1), fma(hh, w2b, q2)
    w1c, w2c = fma(hh, a2, w1), fma(hh, b2, w2)
    a3, b3 = acc(P, W, q1c, q2c, w1c, w2c, t1, t2)
    q1d, q2d = fma(h, w1c, q1), fma(h, w2c, q2)
    w1d, w2d = fma(h, a3, w1), fma(h, b3, w2)
    a4, b4 = acc(P, W, q1d, q2d, w1d, w2d, t1, t2)
    h6 = h / 6.0
    return (fma(h6, fma(2.0, w1b + w1c, w1 + w1d), q1), fma(h6, fma(2.0, w2b + w2c, w2 + w2d), q2),
            fma(h6, fma(2.0, a2 + a3, a1 + a4), w1), fma(h6, fma(2.0, b2 + b3, b1 + b4), w2))


@nb.njit(**_INLINE)
def semi_implicit_euler(acc, P, W, q1, q2, w1, w2, t1, t2, h):
    """One semi-implicit (symplectic) Euler step of ``h`` (s): the rate first, then the angle with it."""
    a1, b1 = acc(P, W, q1, q2, w1, w2, t1, t2)
    return semi_implicit_euler_from(a1, b1, q1, q2, w1, w2, h)


@nb.njit(**_INLINE)
def semi_implicit_euler_from(a1, b1, q1, q2, w1, w2, h):
    """:func:`semi_implicit_euler` given the acceleration ``(a1, b1)`` at the start state."""
    w1n = w1 + h * a1
    w2n = w2 + h * b1
    return q1 + h * w1n, q2 + h * w2n, w1n, w2n


@nb.njit(**JIT_OPTIONS)
def integrate(P, W, how, x, u, a0):
    """``sub`` steps of ``h`` (s) with :func:`accel` and the integrator ``method`` (RK4, SEMI_IMPLICIT_EULER),
    ``how = (method, sub, h)``, from the state ``x = (q1, q2, w1, w2)`` under the torque ``u = (t1, t2)``.

    ``a0 = (a1, b1)`` is the acceleration at the start state, which the caller has
    (see :func:`start`): the first stage of the first substep uses it.
    """
    method, sub, h = how
    a1, b1 = a0
    q1, q2, w1, w2 = x
    t1, t2 = u
    for i in range(sub):
        if i > 0:
            a1, b1 = accel(P, W, q1, q2, w1, w2, t1, t2)
        if method == RK4:
            q1, q2, w1, w2 = rk4_from(accel, (a1, b1), P, W, (q1, q2, w1, w2), u, h)
        else:
            q1, q2, w1, w2 = semi_implicit_euler_from(a1, b1, q1, q2, w1, w2, h)
    return q1, q2, w1, w2


@nb.njit(**JIT_OPTIONS)
def integrate_free(P, W, how, x, u, a0):
    """:func:`integrate` without walls (``W`` is ignored), with :func:`accel_free`: branch-free, angles within
    SINCOS_MAX.

    One arm's share of the batch loop's SIMD passes, in the same order of operations, so that a
    run of one arm and the same arm in a batch give the same bits: the caller checks the angles
    at the start of the step (as the batch loop does) and otherwise calls :func:`integrate`.
    """
    # Both sides inlined: a call to a compiled function for the frictional one (as it was) made numba keep
    # atomic reference counts on P and W at every call, and the passive run 1.15x slower.
    if P[P_FRICTION] != 0.0:
        return integrate_with(accel_rough, P, W, how, x, u, a0)
    return integrate_with(accel_free, P, W, how, x, u, a0)


@nb.njit(**_INLINE)
def integrate_with(acc, P, W, how, x, u, a0):
    """:func:`integrate_free`'s substeps with the acceleration ``acc`` (:func:`accel_free` or :func:`accel_rough`)."""
    method, sub, h = how
    a1, b1 = a0
    q1, q2, w1, w2 = x
    t1, t2 = u
    for i in range(sub):
        if i > 0:
            a1, b1 = acc(P, W, q1, q2, w1, w2, t1, t2)
        if method == RK4:
            q1, q2, w1, w2 = rk4_from(acc, (a1, b1), P, W, (q1, q2, w1, w2), u, h)
        else:
            q1, q2, w1, w2 = semi_implicit_euler_from(a1, b1, q1, q2, w1, w2, h)
    return q1, q2, w1, w2


@nb.njit(**_INLINE)
def free_lanes(P, W, how, lanes, u):
    """``sub`` steps of ``h`` (s), ``how = (method, sub, h)``, of every arm ``i`` of the arrays ``lanes = (q1, q2,
    w1, w2)`` under ``u = (t1, t2)`` (``q1[i] .. t2[i]``), in place, without walls.

    The vectorised loop of the sweep and the environments: :func:`accel_free` or, for an arm with
    friction, :func:`accel_rough`, chosen once here.
    """
    if P[P_FRICTION] != 0.0:
        lanes_with(accel_rough, P, W, how, lanes, u)
    else:
        lanes_with(accel_free, P, W, how, lanes, u)


@nb.njit(**_INLINE)
def lanes_with(acc, P, W, how, lanes, u):
    """:func:`free_lanes` with the acceleration ``acc``."""
    method, sub, h = how
    q1, q2, w1, w2 = lanes
    t1, t2 = u
    for _ in range(sub):
        if method == RK4:
            for i in range(q1.shape[0]):
                q1[i], q2[i], w1[i], w2[i] = rk4(acc, P, W, q1[i], q2[i], w1[i], w2[i], t1[i], t2[i], h)
        else:
            for i in range(q1.shape[0]):
                q1[i], q2[i], w1[i], w2[i] = semi_implicit_euler(acc, P, W, q1[i], q2[i], w1[i], w2[i], t1[i],
                                                                 t2[i], h)


@nb.njit(**_INLINE)
def start(P, W, q1, q2, w1, w2):
    """What a step needs of its start state once: ``(s1, c1, s2, c2, fx, fy)``.

    The sines and cosines of the joint angles (for the controller law and the
    first integrator stage) and the walls' force on the end effector (N);
    the arm senses ``-f``. Without walls ``f = (0, 0)`` and no contact is computed.
    """
    s1, c1, s2, c2 = sincos2(q1, q2)
    fx, fy = contact(P, W, s1, c1, s2, c2, w1, w2)
    return s1, c1, s2, c2, fx, fy


@nb.njit(**_INLINE)
def diverged(q1, q2, w1, w2, qd_limit):
    """True if a rate exceeds ``qd_limit`` (rad/s) or a value is not finite."""
    return not (abs(w1) <= qd_limit and abs(w2) <= qd_limit and abs(q1) < math.inf and abs(q2) < math.inf)
