"""Controller laws for the compiled loops, one state at a time.

Each law is the ``torque`` method of its controller in :mod:`twolink.control`
(the numpy reference) written for one arm in scalars; :func:`control` picks
one by kind and is what :func:`twolink._kernels.sim.run` (whole runs of one
arm), :func:`twolink._kernels.batch.run_batch` (whole runs of a batch, arms
in SIMD lanes) and :func:`twolink._kernels.step.advance` (the lab's chunks)
call at every controller tick; :func:`spring` alone also feeds the sweep kernel.

The controller's numbers arrive as one row ``C[b]`` per arm of a float64
table, laid out per kind, and the plan as one row ``PL[b]``; both layouts,
the kind codes and the phase codes are named in :mod:`twolink._kernels.layout`
and packed by each controller's ``kernel_spec`` method.

Planned references come from :func:`reference_at`, which the batch loop
inlines, and :func:`reference`, the same code as an ordinary compiled
function for the scalar loops. Which functions are inlined into their
callers, and why ``reference`` is not, is explained in
:mod:`twolink._kernels.physics`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from ._math import select
from .layout import (
    APPROACH,
    COMPUTED_TORQUE,
    CT_ANY_KI,
    CT_KI1,
    CT_KI2,
    CT_KP1,
    CT_T_END,
    DRAG,
    ENERGY_SWINGUP,
    HOLD,
    IMP_DAMPING_OFFSET,
    IMP_DRAG_K,
    IMP_DRAG_TARGET,
    IMP_GC,
    IMP_K,
    IMP_KP,
    IMP_MOVE,
    IMP_RELEASE_AT,
    IMP_REST,
    IMPEDANCE,
    PD_GRAVITY,
    PD_HAS_PLAN,
    PD_KD1,
    PD_KD2,
    PD_KP1,
    PD_KP2,
    PD_QG1,
    PD_QG2,
    PD_T_END,
    PL_C1,
    PL_C2,
    PL_DEGREE,
    PL_DURATION,
    PL_END1,
    PL_END2,
    PL_T0,
    PL_T_END,
    PL_VEND1,
    PL_VEND2,
    PUSH,
    SPRING,
    TRACK_KD1,
    TRACK_KD2,
    TRACK_KP1,
    TRACK_KP2,
    TVLQR,
    WALL_PUSH,
    WP_APPROACH_SPEED,
    WP_BN,
    WP_BT,
    WP_CX,
    WP_CY,
    WP_FORCE,
    WP_KF,
    WP_KI,
    WP_KP1,
    WP_KT,
    WP_MOVE,
    WP_NX,
    WP_NY,
    WP_T_END,
    WP_THRESHOLD,
    WP_UX,
    WP_UY,
)
from .physics import ee, gravity, inverse_dynamics, jt_f
from .swingup import energy_swingup, tvlqr

_INLINE = dict(inline="always", **JIT_OPTIONS)
assert PL_DEGREE == 5  # quintic_at writes Horner's scheme out for degree 5


@nb.njit(**JIT_OPTIONS)
def reference(REF, PL, i, b, t):
    """:func:`reference_at` as an ordinary compiled function, for the scalar loops (see the module docstring)."""
    return reference_at(REF, PL, i, b, t)


@nb.njit(**_INLINE)
def reference_at(REF, PL, i, b, t):
    """Planned ``(q1, q2, qd1, qd2, qdd1, qdd2)`` of arm ``b`` at tick ``i`` / time ``t`` (s).

    From the quintic's row of ``PL`` if it has rows (:func:`quintic_at`), else from the table
    ``REF`` (ticks, arms, 6) sampled in numpy.
    """
    if PL.shape[0] == 0:
        return REF[i, b, 0], REF[i, b, 1], REF[i, b, 2], REF[i, b, 3], REF[i, b, 4], REF[i, b, 5]
    return quintic_at(REF, PL, i, b, t)


@nb.njit(**_INLINE)
def horner_step(p, d, a, s, c):
    """One step of Horner's scheme for a polynomial in ``s`` and its first two derivatives: ``(p, d, a)``
    times ``s`` plus the next coefficient ``c`` (and ``p``, ``2 d`` for the derivatives)."""
    return p * s + c, d * s + p, a * s + 2.0 * d


@nb.njit(**_INLINE)
def quintic_at(REF, PL, i, b, t):
    """:func:`reference_at` of a quintic plan (``REF`` and ``i`` unused): past its end it goes on at ``vend / T``.

    Written for the batch loop's SIMD passes: the row is read first, then straight-line code with
    selects (see :func:`~twolink._kernels._math.select`); the polynomial (at the clamped time) and
    the continuation are both computed.
    """
    T, t0, t_end = PL[b, PL_DURATION], PL[b, PL_T0], PL[b, PL_T_END]
    e1, e2, ve1, ve2 = PL[b, PL_END1], PL[b, PL_END2], PL[b, PL_VEND1], PL[b, PL_VEND2]
    c10, c11, c12, c13, c14, c15 = (PL[b, PL_C1], PL[b, PL_C1 + 1], PL[b, PL_C1 + 2], PL[b, PL_C1 + 3],
                                    PL[b, PL_C1 + 4], PL[b, PL_C1 + 5])
    c20, c21, c22, c23, c24, c25 = (PL[b, PL_C2], PL[b, PL_C2 + 1], PL[b, PL_C2 + 2], PL[b, PL_C2 + 3],
                                    PL[b, PL_C2 + 4], PL[b, PL_C2 + 5])
    s_raw = (t - t0) / T
    s = select(s_raw < 0.0, 0.0, s_raw)
    s = select(s > 1.0, 1.0, s)
    p1, d1, a1 = c15, 0.0, 0.0   # Horner from c5 down to c0, the value and its first two derivatives
    p1, d1, a1 = horner_step(p1, d1, a1, s, c14)
    p1, d1, a1 = horner_step(p1, d1, a1, s, c13)
    p1, d1, a1 = horner_step(p1, d1, a1, s, c12)
    p1, d1, a1 = horner_step(p1, d1, a1, s, c11)
    p1, d1, a1 = horner_step(p1, d1, a1, s, c10)
    p2, d2, a2 = c25, 0.0, 0.0
    p2, d2, a2 = horner_step(p2, d2, a2, s, c24)
    p2, d2, a2 = horner_step(p2, d2, a2, s, c23)
    p2, d2, a2 = horner_step(p2, d2, a2, s, c22)
    p2, d2, a2 = horner_step(p2, d2, a2, s, c21)
    p2, d2, a2 = horner_step(p2, d2, a2, s, c20)
    extra = t - t_end
    v1 = ve1 / T
    v2 = ve2 / T
    past = s_raw > 1.0
    return (select(past, e1 + v1 * extra, p1), select(past, e2 + v2 * extra, p2), select(past, v1, d1 / T),
            select(past, v2, d2 / T), select(past, 0.0, a1 / (T * T)), select(past, 0.0, a2 / (T * T)))


@nb.njit(**_INLINE)
def tracking(r, st, gains):
    """Commanded joint acceleration ``qdd_d + kd (qd_d - qd) + kp (q_d - q)`` (rad/s^2).

    ``r = (r1, r2, rd1, rd2, rdd1, rdd2)`` is the plan's point (as :func:`reference` returns it),
    ``st`` the arm's state tuple of :func:`control`, ``gains = (kp1, kp2, kd1, kd2)``.
    """
    r1, r2, rd1, rd2, rdd1, rdd2 = r
    q1, q2, w1, w2 = st[0], st[1], st[2], st[3]
    kp1, kp2, kd1, kd2 = gains
    return rdd1 + kd1 * (rd1 - w1) + kp1 * (r1 - q1), rdd2 + kd2 * (rd2 - w2) + kp2 * (r2 - q2)


@nb.njit(**_INLINE)
def spring(PM, st, C, b, o, rest, gc):
    """Cartesian spring-damper ``J^T (K (x0 - x) - B v)``, plus ``G(q)`` if ``gc``.

    ``st`` is the arm's state tuple of :func:`control`. ``K`` is ``C[b, o:o + 4]`` and ``B`` the
    four columns from ``o + IMP_DAMPING_OFFSET`` (both row-major), ``rest = (x0, y0)`` the rest
    point (m); kinematics and gravity of the model ``PM``.
    """
    _q1, _q2, w1, w2, s1, c1, s2, c2 = st
    x0, y0 = rest
    x, y, vx, vy = ee(PM, s1, c1, s2, c2, w1, w2)
    ex = x0 - x
    ey = y0 - y
    ob = o + IMP_DAMPING_OFFSET
    f1 = C[b, o] * ex + C[b, o + 1] * ey - (C[b, ob] * vx + C[b, ob + 1] * vy)
    f2 = C[b, o + 2] * ex + C[b, o + 3] * ey - (C[b, ob + 2] * vx + C[b, ob + 3] * vy)
    t1, t2 = jt_f(PM, s1, c1, s2, c2, f1, f2)
    g1, g2 = gravity(PM, s1, c1, s2, c2)
    # Selects, not a branch: the sweep kernel runs this law in a SIMD loop over arms.
    return t1 + g1 if gc else t1, t2 + g2 if gc else t2


@nb.njit(**_INLINE)
def wall_measured(C, b, fcx, fcy):
    """The sensed normal force ``fc . n`` on the wall (N) of arm ``b``, from its sensed contact force ``fc``."""
    return fcx * C[b, WP_NX] + fcy * C[b, WP_NY]


@nb.njit(**_INLINE)
def wall_touching(C, b, fcx, fcy):
    """Whether arm ``b``'s sensed normal force passes the contact threshold (approach -> push)."""
    return wall_measured(C, b, fcx, fcy) > C[b, WP_THRESHOLD]


@nb.njit(**_INLINE)
def wall_force(PM, C, b, st, sensed, phase, i1, cdt):
    """WallPush in the approach or push phase; returns ``(t1, t2, phase, i1)``.

    ``st`` and ``sensed`` are the tuples of :func:`control`.

    Normal: approach at ``approach_speed`` until the sensed force ``fc . n`` passes the
    threshold (then push, integral reset), push to ``force`` with feedback ``kf``, integral
    ``ki`` (clamped to ``force / ki``) and damping ``bn``. Tangent: a spring ``kt, bt`` to the
    contact point. Gravity is compensated. ``cdt`` is the controller period (s).

    ``touching`` says whether the threshold is passed: :func:`wall_touching` of this arm for a
    single arm, of every arm for a batch (the reference switches a batch when all arms touch).
    """
    _q1, _q2, w1, w2, s1, c1, s2, c2 = st
    fcx, fcy, touching = sensed
    nx, ny, ux, uy = C[b, WP_NX], C[b, WP_NY], C[b, WP_UX], C[b, WP_UY]
    x, y, vx, vy = ee(PM, s1, c1, s2, c2, w1, w2)
    f_meas = wall_measured(C, b, fcx, fcy)
    vn = vx * nx + vy * ny
    vt = vx * ux + vy * uy
    f_t = C[b, WP_KT] * ((C[b, WP_CX] - x) * ux + (C[b, WP_CY] - y) * uy) - C[b, WP_BT] * vt
    f_n = 0.0
    if phase == APPROACH:
        if touching:
            phase = PUSH
            i1 = 0.0
        else:
            f_n = C[b, WP_BN] * (C[b, WP_APPROACH_SPEED] - vn)
    if phase == PUSH:
        force = C[b, WP_FORCE]
        ki = C[b, WP_KI]
        err = force - f_meas
        f_n = force + C[b, WP_KF] * err + ki * i1 - C[b, WP_BN] * vn
        lim_i = force / ki if ki > 0.0 else 0.0
        i1 = min(max(i1 + err * cdt, -lim_i), lim_i)
    t1, t2 = jt_f(PM, s1, c1, s2, c2, f_n * nx + f_t * ux, f_n * ny + f_t * uy)
    g1, g2 = gravity(PM, s1, c1, s2, c2)
    return t1 + g1, t2 + g2, phase, i1


@nb.njit(**_INLINE)
def tracked(ref, C, REF, PL, tick, st, g):
    """The plan at the tick's time and the tracking law's commanded acceleration, gains from column ``g`` on.

    Returns ``(r1, r2, v1, v2)``: the planned position (rad) and :func:`tracking` with
    ``kp1, kp2, kd1, kd2`` at ``C[b, g + TRACK_*]`` (rad/s^2).
    """
    i, b, t, _cdt = tick
    gains = C[b, g + TRACK_KP1], C[b, g + TRACK_KP2], C[b, g + TRACK_KD1], C[b, g + TRACK_KD2]
    r = ref(REF, PL, i, b, t)
    v1, v2 = tracking(r, st, gains)
    return r[0], r[1], v1, v2


@nb.njit(**_INLINE)
def computed_torque(ref, PM, C, REF, PL, tick, st, mem):
    """ComputedTorque: ``M (qdd_d + kd e' + kp e + ki int e) + C qd + G + F``; hold from ``t_end`` on.

    Takes the tuples of :func:`control`; returns ``(t1, t2, phase, i1, i2)`` as it does.
    """
    return computed_torque_with(inverse_dynamics, ref, PM, C, REF, PL, tick, st, mem)


@nb.njit(**_INLINE)
def computed_torque_with(inverse_dynamics, ref, PM, C, REF, PL, tick, st, mem):
    """:func:`computed_torque` with the model's inverse dynamics ``inverse_dynamics`` (the batch pass picks the
    branch-free one of its model once, see :func:`twolink._kernels.physics.inverse_dynamics`)."""
    _i, b, t, cdt = tick
    q1, q2, w1, w2, s1, c1, s2, c2 = st
    phase, i1, i2 = mem
    any_ki, ki1, ki2, t_end = C[b, CT_ANY_KI] != 0.0, C[b, CT_KI1], C[b, CT_KI2], C[b, CT_T_END]
    r1, r2, v1, v2 = tracked(ref, C, REF, PL, tick, st, CT_KP1)
    # Selects, not branches: the batch loop runs this law in a SIMD pass over arms.
    v1, v2 = select(any_ki, v1 + ki1 * i1, v1), select(any_ki, v2 + ki2 * i2, v2)
    i1, i2 = select(any_ki, i1 + (r1 - q1) * cdt, i1), select(any_ki, i2 + (r2 - q2) * cdt, i2)
    phase = select(t >= t_end, np.int64(HOLD), phase)
    t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
    return t1, t2, phase, i1, i2


@nb.njit(**_INLINE)
def pd_gravity(ref, PM, C, REF, PL, tick, st, phase):
    """PDGravity: ``kp (q_d - q) + kd (qd_d - qd) + G(q)`` to a step goal or along a plan; ``(t1, t2, phase)``."""
    i, b, t, _cdt = tick
    q1, q2, w1, w2, s1, c1, s2, c2 = st
    if C[b, PD_HAS_PLAN] != 0.0:
        r1, r2, rd1, rd2, _a1, _a2 = ref(REF, PL, i, b, t)
        if t >= C[b, PD_T_END]:
            phase = HOLD
    else:
        r1, r2, rd1, rd2 = C[b, PD_QG1], C[b, PD_QG2], 0.0, 0.0
    g1, g2 = gravity(PM, s1, c1, s2, c2)
    t1 = C[b, PD_KP1] * (r1 - q1) + C[b, PD_KD1] * (rd1 - w1) + g1
    t2 = C[b, PD_KP2] * (r2 - q2) + C[b, PD_KD2] * (rd2 - w2) + g2
    return t1, t2, phase


@nb.njit(**_INLINE)
def impedance(ref, PM, C, REF, PL, tick, st, phase):
    """Impedance: the move of location mode (computed torque, released into the spring at ``release_at``), or
    :func:`spring` to rest, or in drag to the drag point; ``(t1, t2, phase)``."""
    _i, b, t, _cdt = tick
    _q1, _q2, w1, w2, s1, c1, s2, c2 = st
    if phase == IMP_MOVE:
        _r1, _r2, v1, v2 = tracked(ref, C, REF, PL, tick, st, IMP_KP)
        t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
        if t >= C[b, IMP_RELEASE_AT]:
            phase = SPRING
        return t1, t2, phase
    t1, t2 = spring_to(PM, st, C, b, phase == DRAG)
    return t1, t2, phase


@nb.njit(**_INLINE)
def spring_to(PM, st, C, b, drag):
    """Impedance in its spring phase (:func:`spring` to rest) or, if ``drag``, its drag coupling."""
    o = select(drag, np.int64(IMP_DRAG_K), np.int64(IMP_K))
    x0 = select(drag, np.int64(IMP_DRAG_TARGET), np.int64(IMP_REST))
    return spring(PM, st, C, b, o, (C[b, x0], C[b, x0 + 1]), C[b, IMP_GC] != 0.0)


@nb.njit(**_INLINE)
def wall_push(ref, PM, C, REF, PL, tick, st, sensed, phase, i1):
    """WallPush: computed torque along the plan until ``t_end``, then :func:`wall_force`; ``(t1, t2, phase, i1)``."""
    _i, b, t, cdt = tick
    _q1, _q2, w1, w2, s1, c1, s2, c2 = st
    if phase == WP_MOVE and t < C[b, WP_T_END]:
        _r1, _r2, v1, v2 = tracked(ref, C, REF, PL, tick, st, WP_KP1)
        t1, t2 = inverse_dynamics(PM, s1, c1, s2, c2, w1, w2, v1, v2)
        return t1, t2, phase, i1
    return wall_force(PM, C, b, st, sensed, max(phase, APPROACH), i1, cdt)


@nb.njit(**_INLINE)
def control(kind, ref, PM, C, REF, PL, tick, st, sensed, mem):
    """The torque of controller ``kind`` for one arm at one tick: the law of its kind.

    ``ref`` is :func:`reference` (the scalar loops) or an inlined :func:`reference_at` or
    :func:`quintic_at` (the batch loop); they compute the same numbers. ``PM`` is the
    controller's model, ``C`` its constants, ``REF, PL`` its plan. The per-tick quantities come
    in tuples, unpacked by name in each law (numba refuses a tuple of the wrong length, where it
    would take two swapped floats):

    * ``tick = (i, b, t, cdt)``: the tick's index, the arm's row ``b``, the time (s) and the
      controller period (s);
    * ``st = (q1, q2, w1, w2, s1, c1, s2, c2)``: the state and the sines and cosines of ``(q1, q2)``,
      which the caller has computed for the integrator too;
    * ``sensed = (fcx, fcy, touching)``: the sensed contact force (N) and whether a wall push may
      switch from approach to push (see :func:`wall_force`);
    * ``mem = (phase, i1, i2)``: the controller's phase code and integral term.

    Returns ``(t1, t2, phase, i1, i2)``: the torque before saturation (N m) and the updated state
    (PASSIVE: zero torque). Phase switches: move to hold at ``t >= t_end``; impedance move to spring
    at ``release_at``; wall push move to approach at ``t_end``, approach to push on contact.
    Every switch is global over a batch: it depends on the time and ``touching`` alone; the swing-up
    laws' are the exception, per arm (:mod:`twolink._kernels.swingup` keeps the arm's phase in ``i2``).
    """
    # Each law's branch returns its own tuple. Written as one set of variables reassigned in the branches
    # and returned once at the end, the one-arm loop's closed-loop runs took 1.1x longer (12 ns a tick).
    phase, i1, i2 = mem
    if kind == COMPUTED_TORQUE:
        return computed_torque(ref, PM, C, REF, PL, tick, st, mem)
    if kind == PD_GRAVITY:
        t1, t2, new_phase = pd_gravity(ref, PM, C, REF, PL, tick, st, phase)
        return t1, t2, new_phase, i1, i2
    if kind == IMPEDANCE:
        t1, t2, new_phase = impedance(ref, PM, C, REF, PL, tick, st, phase)
        return t1, t2, new_phase, i1, i2
    if kind == WALL_PUSH:
        t1, t2, new_phase, new_i1 = wall_push(ref, PM, C, REF, PL, tick, st, sensed, phase, i1)
        return t1, t2, new_phase, new_i1, i2
    if kind == ENERGY_SWINGUP:
        return energy_swingup(PM, C[tick[1]], st, tick[3], mem)
    if kind == TVLQR:
        return tvlqr(PM, C[tick[1]], st, tick[2], mem)
    return 0.0, 0.0, phase, i1, i2


@nb.njit(**_INLINE)
def clip(t, lim):
    """Torque ``t`` clipped to ``[-lim, lim]`` (N m).

    Scalars in and out: the sweep kernel's SIMD loop over arms did not vectorise with a version
    that took the limits array and returned a pair. Selects, ``min(max(t, -lim), lim)`` written
    out: numba's ``min`` and ``max`` stay calls until after LLVM's vectoriser has given up on the loop.
    """
    lo = select(-lim > t, -lim, t)
    return select(lim < lo, lim, lo)


@nb.njit(**_INLINE)
def saturate(t1, t2, lim1, lim2):
    """Torque clipped to ``[-lim1, lim1]`` and ``[-lim2, lim2]`` (N m) and whether each joint was clipped.

    Scalars, for the reason :func:`clip` gives: with the limits as an array the batch loop's law
    pass did not vectorise (measured 5x slower).
    """
    return clip(t1, lim1), clip(t2, lim2), abs(t1) > lim1, abs(t2) > lim2
