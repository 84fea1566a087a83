"""Comparisons of a compiled path with the numpy reference, shared by the lockstep tests.

Agreement is to RTOL of each quantity's own scale: rounding differs between the
two paths, and a run's errors accumulate over its steps.
"""

from __future__ import annotations

import numpy as np

RTOL = 1e-12


def close(a, b, what, scale=1.0):
    """``a`` agrees with ``b`` to RTOL of ``max(scale, max |b|)``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, what
    err = float(np.max(np.abs(a - b), initial=0.0))
    scale = max(scale, float(np.max(np.abs(b), initial=0.0)))
    assert err <= RTOL * scale, f"{what}: |compiled - reference| = {err:.3g} (scale {scale:.3g})"


def same_state(fast, ref, where=""):
    """Two single-arm Simulators are in the same state; returns the contact force's scale.

    A penetration is a difference of positions of about a metre, so its rounding is relative to the
    reach, not to the (small) depth: the contact force's scale is stiffness x reach.
    """
    for name in ("q", "qd"):
        close(getattr(fast, name), getattr(ref, name), f"{name} {where}")
    # A commanded torque is a sum of terms (gain times error, M times acceleration, gravity) that can be
    # far larger than their result, and a saturated command is as large as its limit; its rounding is
    # relative to the limits where the run has them (in the computed-torque retarget test, states 1e-14
    # apart after 1000 steps moved a 2 N m command, just out of saturation at 40 N m, by 2e-12).
    lim = ref.torque_limits
    tscale = 1.0 if lim is None else float(np.max(np.asarray(lim, dtype=float)))
    close(fast.tau, ref.tau, f"tau {where}", tscale)
    walls = () if ref.env is None else ref.env.walls
    fscale = max([1.0] + [w.stiffness * ref.arm.reach[1] for w in walls])
    close(fast.f_contact, ref.f_contact, f"f_contact {where}", fscale)
    np.testing.assert_array_equal(fast.saturated, ref.saturated, err_msg=f"saturated {where}")
    assert fast.saturated.dtype == bool and fast.tau.shape == (2,)
    assert fast.steps_taken == ref.steps_taken and fast.t == ref.t
    assert fast.substeps == ref.substeps, where
    return fscale


def same_run(fast, ref):
    """Two Results agree: every recorded array to RTOL of its own scale; saturation, time and substeps exactly."""
    for name in ("q", "qd", "tau", "f_contact", "ee", "ee_vel"):
        close(getattr(fast, name), getattr(ref, name), name)
    np.testing.assert_array_equal(fast.saturated, ref.saturated)
    np.testing.assert_array_equal(fast.t, ref.t)
    assert fast.substeps == ref.substeps


def drive(fast, ref, script, same):
    """Run ``script`` on two simulators: ints are ``step(k)`` calls, callables edit both (called with each).

    After every step call ``same(fast, ref, where)`` checks that they agree.
    """
    for i, item in enumerate(script):
        if callable(item):
            item(fast)
            item(ref)
        else:
            fast.step(item)
            ref.step(item)
            same(fast, ref, f"after item {i} (t = {ref.t:.4f} s)")
