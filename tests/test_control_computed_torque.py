"""Computed torque (Task 1 with dynamics) and the kinematic follower (Task 1 without)."""

import numpy as np
import pytest

import twolink as tl
from twolink.control import ComputedTorque, KinematicFollower
from twolink.sim import Simulator, simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
Q0 = np.radians([0.0, 90.0])
TARGET = (0.5, -1.0)


def _sampling_forcing(arm, plan, t):
    """max |M^-1 d(tau_d)/dt| along the reference, tau_d from the public inverse dynamics."""
    q, qd, qdd = plan.eval(t)
    tau = arm.inverse_dynamics(q, qd, qdd)
    tau_dot = np.gradient(tau, t, axis=0)
    return np.max(np.abs(np.linalg.solve(arm.mass_matrix(q), tau_dot[..., None])[..., 0]))


def test_exact_model_tracks_within_the_sampling_bound_and_ends_at_rest():
    ctrl = ComputedTorque(target=TARGET, tf=1.0)
    dt = 1e-3
    res = simulate(ARM, ctrl, Q0, duration=1.5, dt=dt)
    q_d = ctrl.plan.eval(res.t)[0]
    err = np.max(np.abs(res.q - q_d))
    # With an exact model the only error is the torque held over dt: the applied
    # acceleration lags the continuous law by (dt/2) M^-1 d(tau)/dt, a forcing on
    # e'' + kd e' + kp e whose critically damped impulse response integrates to 1/kp.
    bound = 0.5 * dt * _sampling_forcing(ARM, ctrl.plan, res.t) / float(ctrl.kp)
    assert err <= 1.1 * bound, (err, bound)
    assert err > 0.2 * bound  # the bound is tight, not vacuous
    assert np.linalg.norm(res.ee[-1] - ctrl.reached) < 1e-3
    assert np.linalg.norm(res.ee[-1] - TARGET) < 1e-6  # reachable target: the goal is the target
    assert np.max(np.abs(res.qd[-1])) < 1e-5
    assert res.settle_time(ctrl.reached, 1e-3) < 1.0


@pytest.mark.parametrize("scale", [0.8, 1.2])
def test_wrong_model_stays_within_stated_bounds(scale):
    model = ARM.replace(m1=ARM.m1 * scale, m2=ARM.m2 * scale)
    ctrl = ComputedTorque(target=TARGET, tf=1.0, model=model)
    res = simulate(ARM, ctrl, Q0, duration=2.0)
    q_d = ctrl.plan.eval(res.t)[0]
    # Documented bounds for +-20 % mass error with the default gains: 0.03 rad tracking, 1.5 cm at rest.
    assert np.max(np.abs(res.q - q_d)) < 0.03
    final = np.linalg.norm(res.ee[-1] - TARGET)
    assert 1e-3 < final < 0.015
    # The steady-state error is what the gravity mismatch predicts: M_model kp e = G - G_model.
    q = res.q[-1]
    e_pred = np.linalg.solve(model.mass_matrix(q), ARM.gravity(q) - model.gravity(q)) / 400.0
    np.testing.assert_allclose(ctrl.q_goal - q, e_pred, rtol=1e-3)


def test_integral_action_removes_the_model_error():
    model = ARM.replace(m1=1.2, m2=1.2)
    ctrl = ComputedTorque(target=TARGET, tf=1.0, model=model, ki=2000.0)
    res = simulate(ARM, ctrl, Q0, duration=3.0)
    assert np.linalg.norm(res.ee[-1] - TARGET) < 1e-3
    assert np.max(np.abs(res.qd[-1])) < 1e-2


def test_out_of_reach_target_goes_to_the_closest_point():
    ctrl = ComputedTorque(target=(3.0, 4.0), tf=0.5)
    res = simulate(ARM, ctrl, Q0, duration=1.0)
    expected = np.array([3.0, 4.0]) / 5.0 * 1.7  # onto the outer circle, along the ray
    np.testing.assert_allclose(ctrl.reached, expected, atol=1e-12)
    assert np.linalg.norm(res.ee[-1] - expected) < 1e-3


def test_retarget_mid_motion_is_continuous_and_reaches_the_new_target():
    sim = Simulator(ARM, ComputedTorque(target=TARGET, tf=1.0), Q0)
    sim.step(400)
    before = sim.controller.plan.eval(sim.t)
    q, qd = sim.q.copy(), sim.qd.copy()
    sim.retarget((-0.6, 1.0))
    after = sim.controller.plan.eval(sim.t)
    np.testing.assert_allclose(after[0], q, atol=1e-15)      # starts where the arm is
    np.testing.assert_allclose(after[1], qd, atol=1e-15)     # with its velocity
    np.testing.assert_allclose(after[2], before[2], atol=1e-12)  # and the old acceleration
    tau_before = sim.tau.copy()
    sim.step(1)
    assert np.max(np.abs(sim.tau - tau_before)) < 1.0  # no torque jump
    sim.step(1500)
    assert np.linalg.norm(sim.snapshot().ee - [-0.6, 1.0]) < 1e-3


def test_hold_without_target_keeps_the_pose():
    res = simulate(ARM, ComputedTorque(), Q0, duration=0.5)
    assert np.max(np.abs(res.q - Q0)) < 1e-9


def test_tf_scales_the_motion_time():
    fast = simulate(ARM, ComputedTorque(target=TARGET, tf=0.5), Q0, duration=1.5)
    slow = simulate(ARM, ComputedTorque(target=TARGET, tf=1.0), Q0, duration=1.5)
    assert fast.settle_time(TARGET, 1e-3) < slow.settle_time(TARGET, 1e-3)
    assert np.max(np.abs(fast.tau)) > np.max(np.abs(slow.tau)) - 1e-9


@pytest.mark.parametrize("kwargs, match", [
    (dict(tf=0.0), r"tf must be in \(0, inf\)"),
    (dict(tf=-1.0), r"tf must be in \(0, inf\)"),
    (dict(kp=-5.0), r"kp must be in \(0, inf\)"),
    (dict(kd=-1.0), r"kd must be in \[0, inf\)"),
    (dict(target=(np.nan, 0.0)), "target must be a finite point"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ComputedTorque(**{"target": TARGET, **kwargs})


# ---------------------------------------------------------------- kinematic
def test_kinematic_follower_takes_n_equal_steps_and_is_exact():
    n, step_time = 8, 0.02
    ctrl = KinematicFollower(target=(-0.3, 1.2), steps=n, step_time=step_time)
    res = simulate(ARM, ctrl, Q0, duration=0.3)
    assert res.kinematic
    q_goal = ARM.ik_near([-0.3, 1.2], Q0)
    # Exact at the end, no dynamics error.
    np.testing.assert_allclose(res.ee[-1], [-0.3, 1.2], atol=1e-12)
    np.testing.assert_allclose(res.q[-1], q_goal, atol=1e-12)
    # The distinct poses are the N + 1 equally spaced joint vectors.
    poses = np.unique(np.round(res.q, 12), axis=0)
    assert len(poses) == n + 1
    expected = Q0 + (q_goal - Q0) * np.arange(n + 1)[:, None] / n
    np.testing.assert_allclose(np.sort(poses, axis=0), np.sort(expected, axis=0), atol=1e-12)
    # Arrival at N * step_time.
    arrived = res.t[np.argmax(np.all(np.abs(res.q - q_goal) < 1e-12, axis=1))]
    assert arrived == pytest.approx(n * step_time, abs=1e-9)


def test_kinematic_follower_out_of_reach_and_retarget():
    sim = Simulator(ARM, KinematicFollower(target=(0.0, 5.0), steps=4, step_time=0.01), Q0)
    sim.step(100)
    np.testing.assert_allclose(sim.snapshot().ee, [0.0, 1.7], atol=1e-9)
    sim.retarget((1.0, 0.2))
    sim.step(100)
    np.testing.assert_allclose(sim.snapshot().ee, [1.0, 0.2], atol=1e-12)


@pytest.mark.parametrize("steps", [0, -3, 2.5])
def test_kinematic_follower_bad_steps(steps):
    with pytest.raises(ValueError, match=r"steps must be an integer in \[1, inf\)"):
        KinematicFollower(target=TARGET, steps=steps)
