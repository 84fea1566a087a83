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


# ------------------------------------------------------------ issue 13, item 3: every F starts the push
# The approach presses with bn * approach_speed = 5 N; with the old threshold max(0.1 N, 5 % F) every F above
# 100 N stayed in "approach" for ever, resting at 5 N (exit 0 from the CLI, "Pushing with F" in the lab).
WALLS = [((1.2, -1.0), (1.2, 1.0), (1.2, 0.3)),          # vertical
         ((1.6, -0.6), (0.9, 1.3), (1.2, 0.3)),          # slanted
         ((-0.5, 1.2), (1.0, 0.9), (0.3, 1.05))]         # above the arm, nearly level


@pytest.mark.parametrize("wall_ends", WALLS, ids=["vertical", "slanted", "above"])
@pytest.mark.parametrize("F", [0.5, 12.0, 99.0, 101.0, 110.0, 150.0, 200.0])
def test_the_push_starts_and_settles_for_every_force_the_lab_accepts(wall_ends, F):
    from twolink.app.settings import PARAM_BY_NAME

    assert PARAM_BY_NAME["force"].hi == 200.0          # the lab's largest F is tested here
    a, b, point = wall_ends
    wall = Wall(a, b)
    ctrl, res = _run(wall, point, F, duration=2.6)
    n = wall.normal(ARM.base)
    assert [name for _, name in res.events] == ["approach", "push"]
    assert ctrl.threshold < ctrl.bn * ctrl.approach_speed
    tail = res.t > res.t[-1] - 0.2
    np.testing.assert_allclose(res.f_contact[tail] @ n, F, rtol=0.01)


def test_the_compiled_run_and_the_reference_switch_to_the_push_together_at_200_newtons():
    # The compiled law reads the threshold from the controller's kernel row: one fix serves both paths.
    a, b, point = WALLS[1]
    wall = Wall(a, b)
    ctrl, res = _run(wall, point, 200.0, duration=1.3)
    ctrl_ref = WallPush(wall, point, 200.0, tf=0.5, standoff=0.02)
    ref = simulate(ARM, ctrl_ref, Q0, duration=1.3, env=Env([wall]), fast=False)
    assert [name for _, name in ref.events] == ["approach", "push"] and ref.events == res.events
    np.testing.assert_allclose(ref.f_contact, res.f_contact, rtol=1e-7, atol=1e-7)


def test_cli_pushes_with_110_newtons(capsys):
    import json

    from twolink.cli import main

    code = main(["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "110",
                 "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["phase"] == "push" and out["contact_time"] is not None
    assert out["normal_force"] == pytest.approx(110.0, rel=1e-3)


def test_thresholds_the_approach_cannot_reach_are_refused():
    wall = Wall((1.2, -1.0), (1.2, 1.0))
    with pytest.raises(ValueError, match=r"contact_threshold must be below the approach's pressing force "
                                         r"bn \* approach_speed = 5 N"):
        WallPush(wall, (1.2, 0.3), 50.0, contact_threshold=6.0)
    with pytest.raises(ValueError, match="bn must be in"):
        WallPush(wall, (1.2, 0.3), 50.0, bn=0.0)       # an approach that never presses
    assert WallPush(wall, (1.2, 0.3), 200.0, bn=20.0).threshold == pytest.approx(0.5)


def test_a_force_that_would_push_through_the_wall_is_refused():
    wall = Wall((1.2, -1.0), (1.2, 1.0), stiffness=2e3)   # 5 cm slab: 50 N at half its depth
    with pytest.raises(ValueError, match=r"force must be at most 50 N for this wall .* got 60 N"):
        WallPush(wall, (1.2, 0.3), 60.0)
    ctrl = WallPush(wall, (1.2, 0.3), 40.0)
    with pytest.raises(ValueError, match="at most 50 N"):
        ctrl.set_force(51.0)
