"""Trajectories: boundary conditions, derivatives by finite differences, limits, replanning."""

import numpy as np
import pytest

from twolink import trajectory as tr


def _fd(plan, t, h=1e-6):
    p_plus, v_plus, _ = plan.eval(t + h)
    p_minus, v_minus, _ = plan.eval(t - h)
    return (p_plus - p_minus) / (2 * h), (v_plus - v_minus) / (2 * h)


def test_quintic_boundary_conditions_and_derivatives():
    start, goal = np.array([0.2, -1.0]), np.array([1.5, 0.3])
    v0, a0, vf, af = np.array([0.3, -0.2]), np.array([1.0, 2.0]), np.array([0.1, 0.0]), np.array([-0.5, 0.4])
    plan = tr.quintic(start, goal, 2.0, t0=1.0, v0=v0, a0=a0, vf=vf, af=af)
    p, v, a = plan.eval(1.0)
    np.testing.assert_allclose(p, start, atol=1e-14)
    np.testing.assert_allclose(v, v0, atol=1e-14)
    np.testing.assert_allclose(a, a0, atol=1e-13)
    p, v, a = plan.eval(3.0)
    np.testing.assert_allclose(p, goal, atol=1e-13)
    np.testing.assert_allclose(v, vf, atol=1e-13)
    np.testing.assert_allclose(a, af, atol=1e-12)
    for t in (1.3, 2.0, 2.9):
        dv, da = _fd(plan, t)
        np.testing.assert_allclose(plan.eval(t)[1], dv, atol=1e-7)
        np.testing.assert_allclose(plan.eval(t)[2], da, atol=1e-6)


def test_rest_to_rest_quintic_is_minimum_jerk_profile():
    # s(u) = 10u^3 - 15u^4 + 6u^5 written out independently.
    plan = tr.quintic([0.0, 1.0], [2.0, -1.0], 4.0)
    u = np.linspace(0, 1, 11)
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = plan.eval(4.0 * u)[0]
    np.testing.assert_allclose(p[:, 0], 2.0 * s, atol=1e-14)
    np.testing.assert_allclose(p[:, 1], 1.0 - 2.0 * s, atol=1e-14)
    # Peak speed of minimum jerk: 15/8 * distance / T.
    v = plan.eval(2.0)[1]
    np.testing.assert_allclose(v, [15 / 8 * 2 / 4, -15 / 8 * 2 / 4], rtol=1e-12)


def test_cubic_boundary_conditions():
    plan = tr.cubic([0.0, 0.0], [1.0, 2.0], 0.5, v0=[0.5, 0.0], vf=[0.0, -1.0])
    np.testing.assert_allclose(plan.eval(0.0)[1], [0.5, 0.0], atol=1e-14)
    np.testing.assert_allclose(plan.eval(0.5)[0], [1.0, 2.0], atol=1e-14)
    np.testing.assert_allclose(plan.eval(0.5)[1], [0.0, -1.0], atol=1e-13)
    dv, da = _fd(plan, 0.2)
    np.testing.assert_allclose(plan.eval(0.2)[1], dv, atol=1e-7)
    np.testing.assert_allclose(plan.eval(0.2)[2], da, atol=1e-6)


def test_hold_before_and_after():
    plan = tr.quintic([0.0, 0.0], [1.0, 1.0], 1.0, t0=2.0)
    p, v, a = plan.eval(10.0)
    np.testing.assert_array_equal(p, [1.0, 1.0])
    np.testing.assert_array_equal(v, [0.0, 0.0])
    p, v, a = plan.eval(0.0)
    np.testing.assert_array_equal(p, [0.0, 0.0])


@pytest.mark.parametrize("batch", [(), (3,), (2, 3)])
def test_batched_plans_equal_single_plans(batch):
    rng = np.random.default_rng(0)
    start = rng.normal(size=batch + (2,))
    goal = rng.normal(size=batch + (2,))
    tf = rng.uniform(0.5, 2.0, size=batch)
    t = rng.uniform(0.0, 2.0, size=batch)
    plan = tr.quintic(start, goal, tf)
    out = plan.eval(t)
    for idx in np.ndindex(*batch):
        single = tr.quintic(start[idx], goal[idx], float(tf[idx])).eval(float(t[idx]))
        for a, b in zip(out, single):
            np.testing.assert_allclose(a[idx], b, rtol=1e-14, atol=1e-15)


def test_trapezoid_limits_duration_and_synchronisation():
    start, goal = np.array([0.0, 0.0]), np.array([1.0, -3.0])
    vmax, amax = np.array([1.0, 2.0]), np.array([2.0, 2.0])
    plan = tr.trapezoid(start, goal, vmax, amax)
    # Joint 2 is the slowest: accel 1 s to 2 rad/s, cruise, decel; 3 rad -> 2.5 s.
    assert plan.duration == pytest.approx(2.5)
    assert plan.t_blend == pytest.approx(1.0)
    t = np.linspace(0, plan.duration, 5001)
    p, v, a = plan.eval(t)
    assert np.all(np.abs(v) <= vmax + 1e-12)
    assert np.all(np.abs(a) <= amax + 1e-12)
    np.testing.assert_allclose(p[-1], goal, atol=1e-12)
    # Straight line in joint space: both joints at the same fraction.
    frac = (p - start) / (goal - start)
    np.testing.assert_allclose(frac[:, 0], frac[:, 1], atol=1e-12)
    # Velocity is the derivative of position.
    np.testing.assert_allclose(np.gradient(p[:, 1], t), v[:, 1], atol=2e-3)


def test_trapezoid_triangle_when_cruise_not_reached():
    plan = tr.trapezoid([0.0, 0.0], [0.1, 0.0], vmax=10.0, amax=1.0)
    # Triangle: T = 2 sqrt(d / a).
    assert plan.duration == pytest.approx(2 * np.sqrt(0.1))
    assert np.max(np.abs(plan.eval(np.linspace(0, plan.duration, 1001))[1])) == pytest.approx(np.sqrt(0.1), rel=1e-3)


def test_trapezoid_zero_motion():
    plan = tr.trapezoid([1.0, 2.0], [1.0, 2.0], 1.0, 1.0)
    assert plan.duration == 0.0
    np.testing.assert_array_equal(plan.eval(0.5)[0], [1.0, 2.0])


def test_replan_keeps_position_velocity_acceleration_continuous():
    plan = tr.quintic([0.0, 0.0], [1.0, 1.0], 1.0)
    t_switch = 0.4
    new = tr.replan(plan, t_switch, [-0.5, 2.0], 1.5)
    for a, b in zip(plan.eval(t_switch), new.eval(t_switch)):
        np.testing.assert_allclose(a, b, atol=1e-13)
    np.testing.assert_allclose(new.eval(t_switch + 1.5)[0], [-0.5, 2.0], atol=1e-12)
    np.testing.assert_allclose(new.eval(t_switch + 1.5)[1], [0.0, 0.0], atol=1e-12)


def test_replan_from_measured_state():
    plan = tr.quintic([0.0, 0.0], [1.0, 1.0], 1.0)
    new = tr.replan(plan, 0.5, [2.0, 2.0], 1.0, pos=[0.45, 0.52], vel=[1.0, 0.9])
    p, v, _ = new.eval(0.5)
    np.testing.assert_allclose(p, [0.45, 0.52])
    np.testing.assert_allclose(v, [1.0, 0.9])


def test_cartesian_line_is_straight_and_ends_at_rest():
    path = tr.line([0.0, 1.0], [1.0, 0.0], 2.0)
    t = np.linspace(0, 2, 101)
    p, v, a = path.eval(t)
    # On the line x + y = 1.
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-14)
    np.testing.assert_allclose(p[-1], [1.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-14)


@pytest.mark.parametrize("tf", [0.0, -1.0, np.nan])
def test_bad_duration(tf):
    with pytest.raises(ValueError, match=r"tf must be (a finite number )?in \(0, inf\)"):
        tr.quintic([0, 0], [1, 1], tf)


def test_bad_limits():
    with pytest.raises(ValueError, match="vmax"):
        tr.trapezoid([0, 0], [1, 1], vmax=0.0, amax=1.0)
