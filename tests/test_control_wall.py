"""Pushing on a wall (Task 2): force regulation, direction, statics, geometry errors."""

import numpy as np
import pytest

import twolink as tl
from twolink.control import WallPush
from twolink.sim import Env, Simulator, Wall, simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
Q0 = np.radians([0.0, 90.0])


def _run(wall, point, force, duration=1.8, **kw):
    # A quick move and a short stand-off keep the runs short: contact at about 0.9 s.
    ctrl = WallPush(wall, point, force, tf=0.5, standoff=0.02, **kw)
    res = simulate(ARM, ctrl, Q0, duration=duration, env=Env([wall]))
    return ctrl, res


@pytest.mark.parametrize("friction", [0.0, 0.4])
def test_force_settles_perpendicular_and_torques_balance(friction):
    wall = Wall((1.6, -0.6), (0.9, 1.3), friction=friction)  # a slanted wall
    F = 12.0
    ctrl, res = _run(wall, (1.2, 0.3), F)
    n = wall.normal(ARM.base)
    assert [name for _, name in res.events] == ["approach", "push"]
    f = res.f_contact[-1]
    # Measured normal force within 1 % of F over the last 0.3 s.
    tail = res.t > res.t[-1] - 0.3
    fn = res.f_contact[tail] @ n
    assert np.max(np.abs(fn - F)) <= 0.01 * F
    # Perpendicular to the wall within 0.5 degree.
    angle = np.degrees(np.arctan2(abs(f @ wall.tangent), f @ n))
    assert angle <= 0.5
    # The reported (actual motor) torques equal J^T F + G at the final configuration.
    q = res.q[-1]
    np.testing.assert_allclose(res.tau[-1], ARM.static_torque(q, f) + ARM.gravity(q), rtol=1e-3, atol=1e-3)
    # The end effector sits on the projected contact point (penetration F / k along n).
    np.testing.assert_allclose(res.ee[-1], ctrl.contact + F / wall.stiffness * n, atol=2e-4)


def test_integral_action_beats_a_wrong_model():
    wall = Wall((1.2, -1.0), (1.2, 1.0))
    model = ARM.replace(m1=1.2, m2=0.8)
    ctrl, res = _run(wall, (1.2, 0.2), 10.0, model=model)
    assert abs(res.f_contact[-1, 0] - 10.0) < 0.1


def test_point_is_projected_onto_the_segment():
    wall = Wall((1.2, -0.5), (1.2, 0.5))
    ctrl = WallPush(wall, (0.3, 2.0), 5.0)
    ctrl.reset(ARM, 0.0, Q0, np.zeros(2))
    np.testing.assert_allclose(ctrl.contact, [1.2, 0.5])
    np.testing.assert_allclose(ctrl.normal, [1.0, 0.0])


def test_force_can_change_live():
    wall = Wall((1.2, -1.0), (1.2, 1.0))
    sim = Simulator(ARM, WallPush(wall, (1.2, 0.2), 5.0, tf=0.5, standoff=0.02), Q0, env=Env([wall]))
    sim.step(1400)
    assert sim.controller.phase == "push"
    sim.controller.set_force(15.0)
    sim.step(500)
    assert sim.f_contact[0] == pytest.approx(15.0, rel=0.01)


def test_unreachable_point_is_a_clear_error():
    wall = Wall((2.5, -1.0), (2.5, 1.0))
    with pytest.raises(ValueError, match=r"wall point \(2.5, 0\) is out of reach.*\[0.3, 1.7\] m"):
        simulate(ARM, WallPush(wall, (2.5, 0.0), 10.0), Q0, duration=0.1, env=Env([wall]))


@pytest.mark.parametrize("force", [0.0, -3.0])
def test_bad_force(force):
    with pytest.raises(ValueError, match=r"force must be in \(0, inf\)"):
        WallPush(((1.2, -1.0), (1.2, 1.0)), (1.2, 0.0), force)


def test_start_behind_the_wall_is_refused():
    wall = Wall((0.8, -1.0), (0.8, 1.5))  # the start pose's tip (1.0, 0.7) is behind it
    with pytest.raises(ValueError, match="starts behind the wall"):
        Simulator(ARM, WallPush(wall, (0.8, 0.2), 5.0), Q0, env=Env([wall]))


def test_zero_length_wall():
    with pytest.raises(ValueError, match="wall must have a nonzero length"):
        WallPush(((1.2, 0.0), (1.2, 0.0)), (1.2, 0.0), 5.0)
