"""JointPath (a Cartesian plan followed through IK) and ComputedTorque(path="line").

Checked against things the code does not compute itself: forward kinematics of the
reference against the Cartesian plan, central finite differences of the reference
in time, the distance of the simulated end effector from the straight segment,
and the numpy reference loop for the compiled one.
"""

from __future__ import annotations

import numpy as np
import pytest

import twolink
from twolink import Arm, trajectory
from twolink.cli import main
from twolink.control import ComputedTorque
from twolink.sim import Simulator
from twolink.trajectory import JointPath

ARM = Arm(1.0, 0.7, 1.0, 1.0)
Q0 = np.array([0.0, np.pi / 2])


def _line_ref(q0, goal, tf=1.0, t0=0.0, arm=ARM):
    q0 = np.asarray(q0, dtype=float)
    return JointPath(arm, trajectory.line(arm.fk(q0), goal, tf, t0), q0)


def _distance_to_segment(p, a, b):
    seg = b - a
    u = np.clip((p - a) @ seg / (seg @ seg), 0.0, 1.0)
    return np.linalg.norm(p - a - u[:, None] * seg, axis=-1)


@pytest.mark.parametrize("q0, goal", [((0.0, np.pi / 2), (0.3, 1.2)),
                                      ((0.4, -1.1), (1.2, -0.6)),          # elbow up
                                      ((2 * np.pi + 2.0, 0.9), (-0.9, 0.4))])  # a whole turn on q1
def test_reference_is_on_the_path_and_its_rates_are_its_time_derivatives(q0, goal):
    ref = _line_ref(q0, goal, tf=1.3, t0=0.2)
    t = np.linspace(0.25, 1.45, 97)
    q, qd, qdd = ref.eval(t)
    p, v, _ = ref.path.eval(t)
    np.testing.assert_allclose(ARM.fk(q), p, atol=1e-14)
    np.testing.assert_allclose(ARM.ee_velocity(q, qd), v, atol=1e-12)
    h = 1e-5
    qp, qdp, _ = ref.eval(t + h)
    qm, qdm, _ = ref.eval(t - h)
    np.testing.assert_allclose((qp - qm) / (2 * h), qd, atol=1e-6 * (1 + np.abs(qd).max()))
    np.testing.assert_allclose((qdp - qdm) / (2 * h), qdd, atol=1e-5 * (1 + np.abs(qdd).max()))
    # It starts exactly at q0 (branch and whole turns kept) and stays on the start's elbow branch.
    np.testing.assert_allclose(ref.eval(0.2)[0], q0, atol=1e-12)
    assert np.all(np.sign(np.sin(q[:, 1])) == np.sign(np.sin(q0[1])))
    assert np.all(np.abs(np.diff(q, axis=0)) < 0.2)                         # continuous, no 2 pi jumps
    # Before the start and after the end it holds still.
    for tt in (0.0, 2.0):
        np.testing.assert_allclose(ref.eval(tt)[1], 0.0, atol=1e-12)


def test_batches_evaluate_like_single_plans():
    q0 = np.array([[0.0, np.pi / 2], [0.4, -1.1], [1.0, 1.0]])
    goal = np.array([[0.3, 1.2], [1.2, -0.6], [0.2, 1.0]])
    tf = np.array([1.0, 0.7, 1.5])
    ref = JointPath(ARM, trajectory.line(ARM.fk(q0), goal, tf), q0)
    t = np.array([0.3, 0.5, 1.1])
    q, qd, qdd = ref.eval(t)                        # one time per arm
    many = ref.eval(np.linspace(0.0, 1.0, 5)[:, None])   # times x arms
    assert many[0].shape == (5, 3, 2)
    for b in range(3):
        one = _line_ref(q0[b], goal[b], tf=tf[b])
        for x, y in zip((q, qd, qdd), one.eval(t[b])):
            np.testing.assert_allclose(x[b], y, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(many[0][:, b], one.eval(np.linspace(0.0, 1.0, 5))[0], atol=1e-12)


def test_paths_that_leave_the_workspace_or_graze_its_boundary_are_refused():
    with pytest.raises(ValueError, match=r"leaves the workspace at .*annulus \[0.3, 1.7\]"):
        _line_ref(Q0, (-0.5, 0.05))                 # through the hole around the base
    # Ending 1 mm inside the outer boundary: |sin q2| ~ 0.04 there ... allowed; 0.01 mm is not.
    r_ok, r_bad = 1.7 - 1e-3, 1.7 - 1e-5
    _line_ref(Q0, (r_ok * np.cos(0.8), r_ok * np.sin(0.8)))
    with pytest.raises(ValueError, match=r"too near the workspace boundary .*\|sin q2\|"):
        _line_ref(Q0, (r_bad * np.cos(0.8), r_bad * np.sin(0.8)))
    with pytest.raises(ValueError, match="q_start puts the end effector"):
        JointPath(ARM, trajectory.line((1.0, 0.7), (0.3, 1.2), 1.0), (0.3, 0.3))


def test_computed_torque_on_a_line_moves_the_end_effector_straight():
    goal = np.array([0.3, 1.2])
    res = twolink.simulate(ARM, ComputedTorque(target=goal, tf=1.0, path="line"), q0=Q0, duration=1.5)
    start = ARM.fk(Q0)
    assert _distance_to_segment(res.ee, start, goal).max() < 1e-4      # 1 ms torque hold: ~2e-5 m
    assert np.linalg.norm(res.ee[-1] - goal) < 1e-6
    joint = twolink.simulate(ARM, ComputedTorque(target=goal, tf=1.0), q0=Q0, duration=1.5)
    assert _distance_to_segment(joint.ee, start, goal).max() > 0.05   # the joint quintic bows out
    # The compiled loop (plan sampled per tick) equals the numpy reference loop.
    ref = twolink.simulate(ARM, ComputedTorque(target=goal, tf=1.0, path="line"), q0=Q0, duration=1.5,
                           fast=False)
    np.testing.assert_allclose(res.q, ref.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.tau, ref.tau, rtol=0, atol=1e-9)


def test_retargeting_a_line_keeps_the_reference_continuous():
    ctrl = ComputedTorque(target=(0.3, 1.2), tf=1.0, path="line")
    sim = Simulator(ARM, ctrl, Q0)
    sim.step(400)
    t = sim.t
    old = ctrl.plan
    ctrl.set_target(ARM, (1.1, 0.9), t, sim.q, sim.qd)
    new = ctrl.plan
    assert new is not old and isinstance(new, JointPath)
    for a, b in zip(old.eval(t)[:2], new.eval(t)[:2]):
        np.testing.assert_allclose(a, b, atol=2e-4)     # the measured state, within the tracking error
    sim.step(1500)
    np.testing.assert_allclose(ARM.fk(sim.q), (1.1, 0.9), atol=1e-6)


def test_bad_path_name_and_out_of_reach_targets_say_so():
    with pytest.raises(ValueError, match="path must be one of 'joint', 'line', got 'curve'"):
        ComputedTorque(target=(0.3, 1.2), path="curve")
    with pytest.raises(ValueError, match=r"out of reach; its closest reachable point \[1.7, 0.0\]"):
        twolink.simulate(ARM, ComputedTorque(target=(3.0, 0.0), path="line"), q0=Q0, duration=0.1)
    # Without a target the arm holds still in either mode.
    res = twolink.simulate(ARM, ComputedTorque(path="line"), q0=Q0, duration=0.2)
    np.testing.assert_allclose(res.q[-1], Q0, atol=1e-9)


def test_a_line_that_leaves_the_joint_ranges_is_refused():
    from twolink.workspace import JointLimits

    # From (0, 90) deg to the point of (80, 90) deg the straight line passes nearer the base, so the
    # elbow bends to ~116 deg on the way (a joint quintic would keep q2 at 90 deg).
    ok = JointLimits(np.radians([-10.0, 100.0]), np.radians([30.0, 150.0]), convention="relative")
    goal = ARM.fk(np.radians([80.0, 90.0]))
    ctrl = ComputedTorque(target=goal, tf=1.0, path="line", joint_limits=ok)
    res = twolink.simulate(ARM, ctrl, q0=Q0, duration=1.5)
    assert np.all(ok.contains_q(res.q, tol=1e-3))
    qs = ctrl.plan.q_samples
    assert qs.shape == (JointPath.SAMPLES, 2) and 115.0 < np.degrees(qs[:, 1].max()) < 117.0
    tight = JointLimits(np.radians([-10.0, 100.0]), np.radians([60.0, 110.0]), convention="relative")
    with pytest.raises(ValueError, match="the straight line leaves the joint ranges at"):
        twolink.simulate(ARM, ComputedTorque(target=goal, tf=1.0, path="line", joint_limits=tight), q0=Q0,
                         duration=0.1)
    res = twolink.simulate(ARM, ComputedTorque(target=goal, tf=1.0, joint_limits=tight), q0=Q0, duration=1.5)
    assert np.all(tight.contains_q(res.q, tol=1e-3))     # the joint path stays inside


def test_cli_follow_on_a_line(capsys):
    import json

    assert main(["simulate", "follow", "--target", "0.3", "1.2", "--path", "line", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["path"] == "line" and out["max_line_deviation"] < 1e-4 and out["final_error"] < 1e-6
    assert main(["simulate", "follow", "--target", "0.3", "1.2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["max_line_deviation"] > 0.05
    assert main(["simulate", "follow", "--target", "3", "0", "--path", "line"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "out of reach" in err and "Traceback" not in err
