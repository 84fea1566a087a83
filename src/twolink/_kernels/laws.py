"""Controller laws for the compiled loops, one state at a time.

Each law is the ``torque`` method of its controller in :mod:`twolink.control`
(the numpy reference) written for one arm in scalars; :func:`control` picks
one by kind and is what :func:`twolink._kernels.sim.run` (whole runs) and
:func:`twolink._kernels.step.advance` (the lab's chunks) call at every
controller tick; :func:`spring` alone also feeds the sweep kernel.

The controller's numbers arrive as one row ``C[b]`` per arm of a float64
table, laid out per kind (column indices)::

    COMPUTED_TORQUE  kp1 kp2 kd1 kd2 ki1 ki2 any_ki t_end                     0-7
    PD_GRAVITY       kp1 kp2 kd1 kd2 has_plan qg1 qg2 t_end                   0-7
    IMPEDANCE        K(4) B(4) rest(2) dragK(4) dragB(4) drag_target(2) gc
                     kp1 kp2 kd1 kd2 release_at
                     (0-3, 4-7, 8-9, 10-13, 14-17, 18-19, 20, 21-22, 23-24, 25)
    WALL_PUSH        force kf ki bn kt bt threshold cx cy nx ny ux uy
                     kp1 kp2 kd1 kd2 approach_speed t_end                     0-18

(2x2 matrices row-major; ``any_ki``, ``has_plan`` and ``gc`` are 0/1 flags;
``t_end`` is the plan's end time and ``release_at`` the end of an impedance
move, s; for WALL_PUSH ``c`` is the contact point, ``n`` the wall normal and
``u`` its tangent.) PASSIVE has none (its table has one unused column).

Phase codes: ComputedTorque / PDGravity 0 move, 1 hold; Impedance 0 spring,
1 move, 2 drag; WallPush 0 move, 1 approach, 2 push.

Planned references come from :func:`reference`. Which functions are inlined
into their callers, and why ``reference`` is not, is explained in
:mod:`twolink._kernels.physics`.
"""

from __future__ import annotations

import numba as nb

from . import JIT_OPTIONS
from .physics import ee, gravity, inverse_dynamics, jt_f

_INLINE = dict(inline="always", **JIT_OPTIONS)

PASSIVE, COMPUTED_TORQUE, PD_GRAVITY, IMPEDANCE, WALL_PUSH = 0, 1, 2, 3, 4  # controller kinds
N_CONSTANTS = {PASSIVE: 1, COMPUTED_TORQUE: 8, PD_GRAVITY: 8, IMPEDANCE: 26, WALL_PUSH: 19}  # columns of C


@nb.njit(**JIT_OPTIONS)
def reference(REF, PL, i, b, t):
    """Planned ``(q1, q2, qd1, qd2, qdd1, qdd2)`` of arm ``b`` at tick ``i`` / time ``t`` (s).

    From the quintic's coefficients in ``PL`` if it has rows (row ``b``: c0..c5 of joint 1,
    c0..c5 of joint 2, T, t0, end1, end2, vend1, vend2, t_end; past the end the plan goes
    on at the end rate ``vend / T``), else from the table ``REF`` (ticks, arms, 6) sampled in numpy.
    """
    if PL.shape[0] == 0:
        return REF[i, b, 0], REF[i, b, 1], REF[i, b, 2], REF[i, b, 3], REF[i, b, 4], REF[i, b, 5]
    T = PL[b, 12]
    s_raw = (t - PL[b, 13]) / T
    s = min(max(s_raw, 0.0), 1.0)
    if s_raw > 1.0:
        extra = t - PL[b, 18]
        v1 = PL[b, 16] / T
        v2 = PL[b, 17] / T
        return PL[b, 14] + v1 * extra, PL[b, 15] + v2 * extra, v1, v2, 0.0, 0.0
    p1 = PL[b, 5]
    p2 = PL[b, 11]
    d1 = 0.0
    d2 = 0.0
    a1 = 0.0
    a2 = 0.0
    for k in range(4, -1, -1):  # Horner for the value and its first two derivatives
        a1 = a1 * s + 2.0 * d1
        a2 = a2 * s + 2.0 * d2
        d1 = d1 * s + p1
        d2 = d2 * s + p2
        p1 = p1 * s + PL[b, k]
        p2 = p2 * s + PL[b, 6 + k]
    return p1, p2, d1 / T, d2 / T, a1 / (T * T), a2 / (T * T)


@nb.njit(**_INLINE)
def tracking(r1, r2, rd1, rd2, rdd1, rdd2, q1, q2, w1, w2, kp1, kp2, kd1, kd2):
    """Commanded joint acceleration ``qdd_d + kd (qd_d - qd) + kp (q_d - q)`` (rad/s^2)."""
    return rdd1 + kd1 * (rd1 - w1) + kp1 * (r1 - q1), rdd2 + kd2 * (rd2 - w2) + kp2 * (r2 - q2)


@nb.njit(**_INLINE)
def spring(PM, s1, c1, s2, c2, w1, w2, C, b, o, x0, y0, gc):
    """Cartesian spring-damper ``J^T (K (x0 - x) - B v)``, plus ``G(q)`` if ``gc``.

    ``K`` and ``B`` are ``C[b, o:o + 4]`` and ``C[b, o + 4:o + 8]`` (row-major), ``(x0, y0)`` the
    rest point (m); kinematics and gravity of the model ``PM``.
    """
    x, y, vx, vy = ee(PM, s1, c1, s2, c2, w1, w2)
    ex = x0 - x
    ey = y0 - y
    f1 = C[b, o] * ex + C[b, o + 1] * ey - (C[b, o + 4] * vx + C[b, o + 5] * vy)
    f2 = C[b, o + 2] * ex + C[b, o + 3] * ey - (C[b, o + 6] * vx + C[b, o + 7] * vy)
    t1, t2 = jt_f(PM, s1, c1, s2, c2, f1, f2)
    g1, g2 = gravity(PM, s1, c1, s2, c2)
    # Selects, not a branch: the sweep kernel runs this law in a SIMD loop over arms.
    return t1 + g1 if gc else t1, t2 + g2 if gc else t2


@nb.njit(**_INLINE)
def wall_force(PM, s1, c1, s2, c2, w1, w2, C, b, phase, fcx, fcy, i1, cdt):
    """WallPush in approach (1) or push (2); returns ``(t1, t2, phase, i1)``.

    Normal: approach at ``approach_speed`` until the sensed force ``fc . n`` passes the
    threshold (then push, integral reset), push to ``force`` with feedback ``kf``, integral
    ``ki`` (clamped to ``force / ki``) and damping ``bn``. Tangent: a spring ``kt, bt`` to the
    contact point. Gravity is compensated. ``cdt`` is the controller period (s).
    """
    nx, ny, ux, uy = C[b, 9], C[b, 10], C[b, 11], C[b, 12]
    x, y, vx, vy = ee(PM, s1, c1, s2, c2, w1, w2)
    f_meas = fcx * nx + fcy * ny
    vn = vx * nx + vy * ny
    vt = vx * ux + vy * uy
    f_t = C[b, 4] * ((C[b, 7] - x) * ux + (C[b, 8] - y) * uy) - C[b, 5] * vt
    f_n = 0.0
    if phase == 1:
        if f_meas > C[b, 6]:
            phase = 2
            i1 = 0.0
        else:
            f_n = C[b, 3] * (C[b, 17] - vn)
    if phase == 2:
        force = C[b, 0]
        err = force - f_meas
        f_n = force + C[b, 1] * err + C[b, 2] * i1 - C[b, 3] * vn
        lim_i = force / C[b, 2] if C[b, 2] > 0.0 else 0.0
        i1 = min(max(i1 + err * cdt, -lim_i), lim_i)
    t1, t2 = jt_f(PM, s1, c1, s2, c2, f_n * nx + f_t * ux, f_n * ny + f_t * uy)
    g1, g2 = gravity(PM, s1, c1, s2, c2)
    return t1 + g1, t2 + g2, phase, i1


@nb.njit(**_INLINE)
def control(kind, PM, C, REF, PL, i, b, t, q1, q2, w1, w2, s1, c1, s2, c2, fcx, fcy, phase, i1, i2, cdt):
    """The torque of controller ``kind`` for arm ``b`` at tick ``i``, time ``t`` (s).

    ``(s1, c1, s2, c2)`` are the sines and cosines of ``(q1, q2)``, which the caller has
    computed for the integrator too. ``PM`` is the controller's model, ``C`` its constants (module docstring), ``REF, PL`` its plan
    (:func:`reference`), ``(fcx, fcy)`` the sensed contact force (N), ``phase`` and ``(i1, i2)`` its
    phase code and integral term, ``cdt`` the controller period (s).

    Returns ``(t1, t2, phase, i1, i2)``: the torque before saturation (N m) and the updated state
    (PASSIVE: zero torque). Phase switches: move to hold at ``t >= t_end``; impedance move to spring
    at ``release_at``; wall push move to approach at ``t_end``, approach to push on contact.
    """
    t1 = 0.0
    t2 = 0.0
    if kind == PASSIVE:
        return t1, t2, phase, i1, i2
    if kind == COMPUTED_TORQUE:
        r1, r2, rd1, rd2, rdd1, rdd2 = reference(REF, PL, i, b, t)
        v1, v2 = tracking(r1, r2, rd1, rd2, rdd1, rdd2, q1, q2, w1, w2, C[b, 0], C[b, 1], C[b, 2], C[b, 3])
        if C[b, 6] != 0.0:
            v1 += C[b, 4] * i1
            v2 += C[b, 5] * i2
            i1 += (r1 - q1) * cdt
            i2 += (r2 - q2) * cdt
        if t >= C[b, 7]:
            phase = 1
        t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
    elif kind == PD_GRAVITY:
        if C[b, 4] != 0.0:
            r1, r2, rd1, rd2, _a1, _a2 = reference(REF, PL, i, b, t)
            if t >= C[b, 7]:
                phase = 1
        else:
            r1, r2, rd1, rd2 = C[b, 5], C[b, 6], 0.0, 0.0
        g1, g2 = gravity(PM, s1, c1, s2, c2)
        t1 = C[b, 0] * (r1 - q1) + C[b, 2] * (rd1 - w1) + g1
        t2 = C[b, 1] * (r2 - q2) + C[b, 3] * (rd2 - w2) + g2
    elif kind == IMPEDANCE:
        if phase == 1:
            r1, r2, rd1, rd2, rdd1, rdd2 = reference(REF, PL, i, b, t)
            v1, v2 = tracking(r1, r2, rd1, rd2, rdd1, rdd2, q1, q2, w1, w2, C[b, 21], C[b, 22], C[b, 23],
                              C[b, 24])
            t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
            if t >= C[b, 25]:
                phase = 0
        else:  # the spring to rest, or in drag (2) the drag coupling to the drag target
            o = 10 if phase == 2 else 0
            t1, t2 = spring(PM, s1, c1, s2, c2, w1, w2, C, b, o, C[b, 8 + o], C[b, 9 + o], C[b, 20] != 0.0)
    elif kind == WALL_PUSH:
        if phase == 0 and t < C[b, 18]:
            r1, r2, rd1, rd2, rdd1, rdd2 = reference(REF, PL, i, b, t)
            v1, v2 = tracking(r1, r2, rd1, rd2, rdd1, rdd2, q1, q2, w1, w2, C[b, 13], C[b, 14], C[b, 15],
                              C[b, 16])
            t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
        else:
            t1, t2, phase, i1 = wall_force(PM, s1, c1, s2, c2, w1, w2, C, b, max(phase, 1), fcx, fcy, i1, cdt)
    return t1, t2, phase, i1, i2


@nb.njit(**_INLINE)
def clip(t, lim):
    """Torque ``t`` clipped to ``[-lim, lim]`` (N m).

    Scalars in and out: the sweep kernel's SIMD loop over arms did not vectorise with a version
    that took the limits array and returned a pair.
    """
    return min(max(t, -lim), lim)


@nb.njit(**_INLINE)
def saturate(t1, t2, lim):
    """Torque clipped to ``[-lim, lim]`` (N m, ``lim`` shape (2,)) and whether each joint was clipped."""
    return clip(t1, lim[0]), clip(t2, lim[1]), abs(t1) > lim[0], abs(t2) > lim[1]
