"""Simulator.push: an external joint torque for a while, in the dynamics, past the limits, unseen by tau."""

import numpy as np
import pytest

from twolink import Arm
from twolink.integrators import step
from twolink.sim import Simulator

ARM = Arm(1.0, 0.8, 1.2, 0.9)


def test_push_is_the_torque_added_in_the_dynamics_for_its_steps():
    sim = Simulator(ARM, None, q0=(0.3, -0.4), dt=1e-3, torque_limits=(0.0, 1.0), fast=False)
    sim.push((2.0, -3.0), 0.005)
    assert sim.pushing
    q, qd = np.array([0.3, -0.4]), np.zeros(2)
    for k in range(12):
        sim.step()
        ext = np.array([2.0, -3.0]) if k < 5 else np.zeros(2)
        q, qd = step(ARM, q, qd, ext, 1e-3)   # a passive arm: the push is the only torque, past the 0 limit
        np.testing.assert_array_equal(sim.q, q)
        np.testing.assert_array_equal(sim.qd, qd)
        np.testing.assert_array_equal(sim.tau, 0.0)   # tau records the motors' torque only
    assert not sim.pushing


def test_push_on_the_compiled_stepper_equals_the_reference():
    a = Simulator(ARM, None, q0=(0.3, -0.4))
    b = Simulator(ARM, None, q0=(0.3, -0.4), fast=False)
    for s in (a, b):
        s.step(7)
        s.push((0.5, 1.0), 0.0304)   # 30 steps
        s.step(100)
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.qd, b.qd, rtol=0, atol=1e-12)


def test_a_new_push_replaces_the_old_and_zero_ends_it():
    s = Simulator(ARM, None, q0=(0.3, -0.4))
    s.push((1.0, 0.0), 1.0)
    s.push((1.0, 0.0), 0.0)
    assert not s.pushing
    s.push((1.0, 0.0), 1e-9)   # a positive duration is at least one step
    assert s.pushing
    s.step()
    assert not s.pushing


@pytest.mark.parametrize("torque, duration, word", [((np.nan, 0.0), 1.0, "torque"), ((1.0, 2.0, 3.0), 1.0, "torque"),
                                                     ((1.0, 0.0), -1.0, "duration")])
def test_bad_push_names_the_parameter(torque, duration, word):
    s = Simulator(ARM, None, q0=(0.3, -0.4))
    with pytest.raises(ValueError, match=word):
        s.push(torque, duration)
