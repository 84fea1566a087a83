"""The underactuated arm's swing-up laws for the compiled loops: energy pumping and TVLQR, one arm at a time.

Twins of :class:`twolink.control.EnergySwingUp` and :class:`twolink.control.TVLQR`
(the numpy references), written for one arm in scalars and inlined into
:func:`twolink._kernels.laws.control`. Their numbers arrive in one row ``C[b]``
per arm (the ``ES_`` and ``TV_`` columns of :mod:`twolink._kernels.layout`);
TVLQR's row carries an energy swing-up block at ``TV_ES`` (its balance and
fallback) and then its table, ``TV_ROW`` columns per step (gain, nominal
state, nominal torque).

Each arm keeps its own phase: these laws switch on the arm's state, not on
the time, so the phase lives in the arm's second integral slot (``i2``, a
code as a float; the loops keep it per arm), and the energy law's command
filter in the first (``i1``). The loop's phase (the one its events record)
follows the arm's only for a single arm (``ES_REPORT`` / ``TV_REPORT``);
a batch reports its starting phase throughout.
"""

from __future__ import annotations

import math

import numba as nb

from . import JIT_OPTIONS
from .layout import (
    ES_ACTIVE,
    ES_E_UP,
    ES_FALLBACK,
    ES_K,
    ES_KD,
    ES_KE,
    ES_KP,
    ES_LIMIT,
    ES_REPORT,
    ES_RHO,
    ES_S,
    ES_SMOOTHING,
    P_A,
    P_B,
    P_D,
    P_D12,
    P_G1,
    P_G2,
    TV_DT,
    TV_EARLY,
    TV_ERR_Q,
    TV_ERR_V,
    TV_ES,
    TV_FALLBACK,
    TV_LEVEL,
    TV_N,
    TV_REPORT,
    TV_ROW,
    TV_T0,
    TV_TABLE,
    TVP_BALANCE,
    TVP_SWING,
    TVP_TRACK,
)

_INLINE = dict(inline="always", **JIT_OPTIONS)
_PI = math.pi
_HALF_PI = 0.5 * math.pi


@nb.njit(**_INLINE)
def wrap(a):
    """``a`` wrapped to ``[-pi, pi)``, as :func:`twolink.angles.wrap_angle`."""
    return (a + _PI) % (2.0 * _PI) - _PI


@nb.njit(**_INLINE)
def cost_to_go(C, o, dq1, dq2, w1, w2):
    """``dx^T S dx`` with ``S`` at ``C[:, o + ES_S]`` row-major, summed in the numpy reference's order."""
    d0, d1, d2, d3 = dq1, dq2, w1, w2
    v = 0.0
    for i in range(4):
        di = d0 if i == 0 else (d1 if i == 1 else (d2 if i == 2 else d3))
        for j in range(4):
            dj = d0 if j == 0 else (d1 if j == 1 else (d2 if j == 2 else d3))
            v = v + di * C[o + ES_S + 4 * i + j] * dj
    return v


@nb.njit(**_INLINE)
def balance(C, o, dq1, dq2, w1, w2):
    """The saturated upright LQR's torque on the active joint (N m)."""
    u = -(dq1 * C[o + ES_K] + dq2 * C[o + ES_K + 1] + w1 * C[o + ES_K + 2] + w2 * C[o + ES_K + 3])
    lim = C[o + ES_LIMIT]
    return min(max(u, -lim), lim)


@nb.njit(**_INLINE)
def swing(PM, C, o, q1, q2, w1, w2):
    """The energy-pumping law's torque on the active joint (N m), clipped (the reference's ``swing_torque``)."""
    c2 = math.cos(q2)
    bc = PM[P_B] * c2
    m11 = PM[P_A] + 2.0 * bc
    m12 = PM[P_D12] + bc
    m22 = PM[P_D]
    h = PM[P_B] * math.sin(q2)
    cc1 = -h * (2.0 * w1 * w2 + w2 * w2)
    cc2 = h * w1 * w1
    g12 = PM[P_G2] * math.cos(q1 + q2)
    h1 = cc1 + (PM[P_G1] * math.cos(q1) + g12)
    h2 = cc2 + g12
    kin = 0.5 * (m11 * w1 * w1 + 2.0 * m12 * w1 * w2 + m22 * w2 * w2)
    pot = PM[P_G1] * (math.sin(q1) + 1.0) + PM[P_G2] * (math.sin(q1 + q2) + 1.0)
    et = kin + pot - C[o + ES_E_UP]
    kp, kd, ke = C[o + ES_KP], C[o + ES_KD], C[o + ES_KE]
    if C[o + ES_ACTIVE] == 1.0:     # acrobot: joint 1 passive
        v = -kp * wrap(q2) - kd * w2 + ke * et * w1
        u = (m22 - m12 * m12 / m11) * v + h2 - m12 * h1 / m11
    else:                           # pendubot: joint 2 passive
        v = -kp * wrap(q1 - _HALF_PI) - kd * w1 - ke * et * w1
        u = (m11 - m12 * m12 / m22) * v + h1 - m12 * h2 / m22
    lim = C[o + ES_LIMIT]
    return min(max(u, -lim), lim)


@nb.njit(**_INLINE)
def torques(C, o, u):
    """``(t1, t2)`` with ``u`` on the active joint and exactly 0 on the passive one."""
    if C[o + ES_ACTIVE] == 1.0:
        return 0.0, u
    return u, 0.0


@nb.njit(**_INLINE)
def energy_swingup(PM, Cb, st, cdt, mem):
    """:class:`~twolink.control.EnergySwingUp` for one arm: ``(t1, t2, phase, i1, i2)``.

    ``Cb`` is the arm's row; ``mem = (phase, i1, i2)`` with ``i1`` the filtered command and ``i2``
    the arm's phase code (-1: fresh, no command to filter yet; 0 swing; 1 balance).
    """
    q1, q2, w1, w2, _s1, _c1, _s2, _c2 = st
    phase, prev, code = mem
    dq1, dq2 = wrap(q1 - _HALF_PI), wrap(q2)
    v = cost_to_go(Cb, 0, dq1, dq2, w1, w2)
    rho = Cb[ES_RHO]
    fresh = code < 0.0
    ph = 0.0 if fresh else code
    if ph == 0.0 and v < rho:
        ph = 1.0
    elif ph == 1.0 and v > Cb[ES_FALLBACK] * rho:
        ph = 0.0
    if ph == 1.0:
        u = balance(Cb, 0, dq1, dq2, w1, w2)
    else:
        u = swing(PM, Cb, 0, q1, q2, w1, w2)
    sm = Cb[ES_SMOOTHING]
    if sm > 0.0 and not fresh:
        u = prev + cdt / (sm + cdt) * (u - prev)
    t1, t2 = torques(Cb, 0, u)
    if Cb[ES_REPORT] != 0.0:
        phase = int(ph)
    return t1, t2, phase, u, ph


@nb.njit(**_INLINE)
def tvlqr(PM, Cb, st, t, mem):
    """:class:`~twolink.control.TVLQR` for one arm at time ``t`` (s): ``(t1, t2, phase, i1, i2)``.

    ``mem = (phase, i1, i2)`` with ``i2`` the arm's phase code (track, balance, swing).
    """
    q1, q2, w1, w2, _s1, _c1, _s2, _c2 = st
    phase, i1, code = mem
    o = TV_ES
    n = int(Cb[TV_N])
    k = int(math.floor((t - Cb[TV_T0]) / Cb[TV_DT] + 0.5))
    kk = min(max(k, 0), n - 1)
    r = TV_TABLE + TV_ROW * kk
    dq1 = wrap(q1 - Cb[r + 4])
    dq2 = wrap(q2 - Cb[r + 5])
    dv1 = w1 - Cb[r + 6]
    dv2 = w2 - Cb[r + 7]
    uq1, uq2 = wrap(q1 - _HALF_PI), wrap(q2)
    v = cost_to_go(Cb, o, uq1, uq2, w1, w2)
    rho = Cb[o + ES_RHO]
    level = Cb[TV_LEVEL]
    fallback = Cb[TV_FALLBACK] != 0.0
    far = max(abs(dq1), abs(dq2)) > Cb[TV_ERR_Q] or max(abs(dv1), abs(dv2)) > Cb[TV_ERR_V]
    ph = code
    if ph == TVP_TRACK and Cb[TV_EARLY] != 0.0 and v < rho:
        ph = TVP_BALANCE
    if fallback and ph == TVP_TRACK and far:
        ph = TVP_SWING
    if k >= n and ph == TVP_TRACK:
        if v < level * rho or not fallback:
            ph = TVP_BALANCE
        else:
            ph = TVP_SWING
    if fallback and ph == TVP_BALANCE and v > level * rho:
        ph = TVP_SWING
    if ph == TVP_SWING and v < rho:
        ph = TVP_BALANCE
    if ph == TVP_BALANCE:
        u = balance(Cb, o, uq1, uq2, w1, w2)
    elif ph == TVP_SWING:
        u = swing(PM, Cb, o, q1, q2, w1, w2)
    else:
        u = Cb[r + 8] - (dq1 * Cb[r] + dq2 * Cb[r + 1] + dv1 * Cb[r + 2] + dv2 * Cb[r + 3])
        lim = Cb[o + ES_LIMIT]
        u = min(max(u, -lim), lim)
    t1, t2 = torques(Cb, o, u)
    if Cb[TV_REPORT] != 0.0:
        phase = int(ph)
    return t1, t2, phase, i1, ph
