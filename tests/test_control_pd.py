"""Joint-space PD with gravity compensation."""

import numpy as np
import pytest

import twolink as tl
from twolink.control import PDGravity
from twolink.sim import simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)


def test_pd_gravity_reaches_the_goal_exactly():
    q_goal = np.array([0.4, 1.1])
    res = simulate(ARM, PDGravity(q_goal=q_goal, kp=60.0), np.radians([-30.0, 20.0]), duration=3.0)
    np.testing.assert_allclose(res.q[-1], q_goal, atol=1e-6)


def test_wrong_gravity_model_leaves_the_predicted_offset():
    # At rest: Kp (q_goal - q) = G(q) - G_model(q).
    model = ARM.replace(m2=1.3)
    q_goal = np.array([0.2, 0.8])
    kp = 80.0
    res = simulate(ARM, PDGravity(q_goal=q_goal, kp=kp, model=model), q_goal, duration=2.5)
    q = res.q[-1]
    np.testing.assert_allclose(kp * (q_goal - q), ARM.gravity(q) - model.gravity(q), rtol=1e-4, atol=1e-6)


def test_pd_follows_a_quintic_and_targets():
    ctrl = PDGravity(target=(0.3, 1.2), kp=150.0, tf=0.5)
    res = simulate(ARM, ctrl, np.radians([0.0, 90.0]), duration=2.0)
    assert np.linalg.norm(res.ee[-1] - [0.3, 1.2]) < 1e-5
    assert res.events[-1][1] == "hold"


def test_hold_here_default():
    q0 = np.array([0.1, 0.7])
    res = simulate(ARM, PDGravity(), q0, duration=0.5)
    np.testing.assert_allclose(res.q[-1], q0, atol=1e-12)


def test_bad_gains():
    with pytest.raises(ValueError, match=r"kp must be in \(0, inf\)"):
        PDGravity(kp=0.0)
    with pytest.raises(ValueError, match="either q_goal or target"):
        PDGravity(q_goal=(0, 0), target=(1, 0))


def test_explicit_damping_is_used_as_given():
    # kd given explicitly (a NameError once slipped in here): the law is kp e - kd qd + G at a step goal.
    q_goal = np.array([0.4, 1.1])
    ctrl = PDGravity(q_goal=q_goal, kp=[60.0, 30.0], kd=[4.0, 2.5])
    q, qd = np.array([0.1, 0.7]), np.array([0.3, -0.2])
    ctrl.reset(ARM, 0.0, q, qd)
    tau = ctrl.torque(ARM, 0.0, q, qd, np.zeros(2), 1e-3)
    np.testing.assert_allclose(tau, [60.0, 30.0] * (q_goal - q) - [4.0, 2.5] * qd + ARM.gravity(q), rtol=1e-14)
    res = simulate(ARM, PDGravity(q_goal=q_goal, kp=60.0, kd=12.0), q, duration=4.0)
    np.testing.assert_allclose(res.q[-1], q_goal, atol=1e-6)
