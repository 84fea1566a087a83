"""Each scene's flow from the mini-project, scripted headless, with asserted outcomes.

Expected values come from the arm model (FK, J^T F + G), the workspace's
exact boundary, or the geometry of the clicks, never from the scene itself.
"""

import math

import numpy as np
import pytest

from twolink import Arm
from twolink.app.app import Lab
from twolink.app.script import parse_script
from twolink.app.settings import Settings

SIZE = (640, 420)


def run(scene, events, until, **settings):
    lab = Lab(Settings(scene=scene, **settings), headless=True, size=SIZE)
    rep = lab.run(until=until, script=parse_script({"scene": scene, "events": events}))
    return lab, rep


# ------------------------------------------------------------------ follow (Task 1)
@pytest.mark.parametrize("mode", ["dynamic", "kinematic"])
def test_follow_reaches_the_cursor_within_1_mm(mode):
    cursor = [0.35, 1.25]
    lab, rep = run("follow", [{"t": 0.1, "set": {"mode": mode, "tf": 0.8, "steps": 40}},
                              {"t": 0.2, "move": cursor}], until=1.6)
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    ee = arm.fk(rep["q"])  # independent of the scene's own ee
    assert np.hypot(*(ee - cursor)) < 1e-3
    assert rep["mode"] == mode
    np.testing.assert_allclose(rep["target"], cursor, atol=1e-12)


def test_follow_out_of_reach_goes_to_the_closest_point_and_draws_the_line():
    cursor = np.array([2.4, 1.0])
    lab, rep = run("follow", [{"t": 0.1, "move": cursor.tolist()}], until=2.0)
    closest = cursor / np.hypot(*cursor) * 1.7          # the outer circle, no joint limits
    np.testing.assert_allclose(rep["ee"], closest, atol=1e-3)
    snap = lab.scene.snapshot()
    assert snap.reach_line is not None
    np.testing.assert_allclose(snap.reach_line[0], cursor)
    np.testing.assert_allclose(snap.reach_line[1], closest, atol=1e-9)


def _ee_path(path, cursor, until=1.4):
    """End-effector samples every 20 ms of a dynamic follow to ``cursor`` with the given path."""
    lab, rep = run("follow", [{"t": 0.1, "set": {"mode": "dynamic", "tf": 0.8, "path": path}},
                              {"t": 0.2, "move": cursor}], until=0.2)
    arm, ee = Arm(1.0, 0.7, 1.0, 1.0), []
    for t in np.arange(0.22, until, 0.02):
        lab.run(until=float(t))
        ee.append(arm.fk(lab.report()["q"]))
    return lab, np.array(ee)


def test_follow_on_a_line_moves_the_end_effector_straight():
    cursor = np.array([0.35, 1.25])
    start = Arm(1.0, 0.7, 1.0, 1.0).fk(np.array([np.radians(30.0), np.radians(60.0)]))   # the scene's first pose
    seg = cursor - start
    for path, lo, hi in (("line", 0.0, 1e-3), ("joint", 0.01, np.inf)):
        lab, ee = _ee_path(path, cursor.tolist())
        u = np.clip((ee - start) @ seg / (seg @ seg), 0.0, 1.0)
        dev = np.linalg.norm(ee - start - u[:, None] * seg, axis=-1).max()
        assert lo <= dev < hi, (path, dev)
        assert np.hypot(*(ee[-1] - cursor)) < 1e-3
        assert dict(lab.scene.snapshot().readouts)["dynamic:"].startswith(
            "straight line" if path == "line" else "joint-space quintic")


def test_follow_on_a_line_falls_back_to_a_joint_path_where_no_line_fits():
    # Into the hole around the base: the closest reachable point is on the inner circle.
    lab, rep = run("follow", [{"t": 0.1, "set": {"mode": "dynamic", "tf": 0.8, "path": "line"}},
                              {"t": 0.2, "move": [0.02, 0.05]}], until=2.0)
    closest = np.array([0.02, 0.05]) / np.hypot(0.02, 0.05) * 0.3
    np.testing.assert_allclose(Arm(1.0, 0.7, 1.0, 1.0).fk(rep["q"]), closest, atol=1e-3)
    assert [m for _, m in lab.ctx.messages if "no straight line" in m] == [
        "no straight line: the target is out of reach; moving along a joint path instead"]
    assert "no straight line to this target" in dict(lab.scene.snapshot().readouts)["dynamic:"]
    assert lab.settings.path == "line" and lab.scene.sim.controller.path == "line"
    # From there (folded, a singular pose) no line can start either; once the arm is clear of the
    # boundary, the next target goes straight again.
    lab.run(until=3.2, script=parse_script({"events": [{"t": 2.1, "move": [0.6, 1.0]}]}))
    assert dict(lab.scene.snapshot().readouts)["dynamic:"].startswith("joint-space quintic (no straight")
    lab.run(until=3.4, script=parse_script({"events": [{"t": 3.3, "move": [1.0, 0.6]}]}))
    assert dict(lab.scene.snapshot().readouts)["dynamic:"].startswith("straight line")


def test_follow_kinematic_motion_takes_n_steps_of_20_ms():
    lab, rep = run("follow", [{"t": 0.0, "set": {"mode": "kinematic", "steps": 50}},
                              {"t": 0.1, "move": [0.35, 1.25]}], until=0.1 + 50 * 0.02 - 0.05)
    assert np.hypot(*(np.asarray(rep["ee"]) - [0.35, 1.25])) > 1e-3   # not there yet at 0.95 s ...
    lab.run(until=1.2)
    assert np.hypot(*(np.asarray(lab.report()["ee"]) - [0.35, 1.25])) < 1e-12  # ... exact after N steps


# ------------------------------------------------------------------ wall (Task 2)
WALL_CLICKS = [
    {"t": 0.2, "move": [1.0, 0.6]},
    {"t": 0.6, "click": [1.0, 0.6]},     # 1: stop
    {"t": 0.8, "click": [1.25, -0.6]},   # 2: first end
    {"t": 1.0, "click": [0.95, 1.2]},    # 3: second end (a slanted wall)
    {"t": 1.2, "click": [1.3, 0.4]},     # 4: the point, projected onto the wall
]


def test_four_clicks_push_with_f_normal_to_the_wall_and_torques_match_statics():
    F = 25.0
    lab, rep = run("wall", [{"t": 0.0, "set": {"force": F, "tf": 0.8}}] + WALL_CLICKS, until=5.0)
    a, b = np.array([1.25, -0.6]), np.array([0.95, 1.2])
    u = (b - a) / np.hypot(*(b - a))
    n = np.array([u[1], -u[0]])
    n = n if np.dot(n, -a) < 0 else -n                 # into the wall, away from the base at the origin
    p = np.array([1.3, 0.4])
    contact = a + np.dot(p - a, u) * u                  # projection of click 4
    assert rep["stage"] == 4 and rep["phase"] == "push"
    np.testing.assert_allclose(rep["contact_point"], contact, atol=1e-12)
    f = np.asarray(rep["contact_force"])
    assert np.dot(f, n) == pytest.approx(F, rel=0.02)
    # Perpendicular to the wall: the tangential part is tiny.
    assert abs(np.dot(f, u)) < 0.01 * F
    # The motor torques hold the force: J^T F + G at the final q (arm model, not the scene).
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    q = np.asarray(rep["q"])
    expected = arm.static_torque(q, f) + arm.gravity(q)
    np.testing.assert_allclose(rep["torques"], expected, rtol=0.0, atol=0.02 * np.max(np.abs(expected)))
    # The end effector sits at the contact point, a little inside the compliant wall.
    assert np.hypot(*(np.asarray(rep["ee"]) - contact)) < 5e-3


def test_wall_two_clicks_on_one_spot_restart_the_wall_with_a_message():
    lab, rep = run("wall", WALL_CLICKS[:3] + [{"t": 1.0, "click": [1.25, -0.6]}], until=1.3)
    assert rep["stage"] == 1 and rep["wall"] is None
    assert any("closer than" in m for _, m in lab.ctx.messages)
    # ... and the wall can then be placed normally.
    for ev in ({"t": 1.4, "click": [1.25, -0.6]}, {"t": 1.5, "click": [0.95, 1.2]}):
        lab.run(until=ev["t"] + 0.01, script=parse_script({"events": [ev]}))
    assert lab.report()["stage"] == 3


def test_wall_unreachable_point_gives_a_message_and_waits_for_another():
    far = [{"t": 0.6, "click": [0, 0]}, {"t": 0.8, "click": [2.5, -1.0]}, {"t": 1.0, "click": [2.5, 1.0]},
           {"t": 1.2, "click": [2.5, 0.0]}]
    lab, rep = run("wall", far, until=1.5)
    assert rep["stage"] == 3 and rep["contact_point"] is None
    assert any("out of reach" in m for _, m in lab.ctx.messages)


def test_wall_click_5_starts_over():
    lab, rep = run("wall", WALL_CLICKS + [{"t": 3.0, "click": [0.5, 0.5]}], until=3.2)
    assert rep["stage"] == 1 and rep["wall"] is None
    np.testing.assert_allclose(rep["contact_force"], [0.0, 0.0])


# ------------------------------------------------------------------ spring (Task 3)
def test_drag_and_release_returns_to_the_equilibrium_within_1_mm():
    rest = [1.0, 0.6]
    events = [{"t": 0.0, "set": {"mode": "drag", "k": 1000, "b": 30, "rest": rest}},
              {"t": 0.2, "click": rest},                       # grab
              {"t": 0.4, "move": [1.2, 0.2]}, {"t": 0.7, "move": [1.4, -0.2]},
              {"t": 1.2, "click": [1.4, -0.2]}]                # let go far away
    lab, rep = run("spring", events, until=1.19)
    assert rep["phase"] == "drag"
    assert np.hypot(*(np.asarray(rep["ee"]) - [1.4, -0.2])) < 0.02   # it followed the cursor
    # The spring's pull that takes over on release: k (rest - ee), isotropic k = 1000 N/m.
    np.testing.assert_allclose(rep["release_pull"], 1000.0 * (np.asarray(rest) - rep["ee"]), rtol=1e-12)
    assert np.hypot(*rep["release_pull"]) > 800.0     # about 0.84 m of stretch
    lab.run(until=3.5)
    rep = lab.report()
    assert rep["phase"] == "spring"
    assert rep["release_pull"] is None
    assert np.hypot(*(Arm(1.0, 0.7, 1.0, 1.0).fk(rep["q"]) - rest)) < 1e-3
    np.testing.assert_allclose(rep["rest"], rest)


def test_location_click_goes_there_then_recoils_and_right_click_moves_the_equilibrium():
    rest, target = [1.0, 0.6], [0.3, 1.3]
    events = [{"t": 0.0, "set": {"mode": "location", "k": 1000, "b": 40, "rest": rest, "tf": 0.6}},
              {"t": 0.1, "click": target}]
    lab, rep = run("spring", events, until=0.7)
    # At the end of the tf = 0.6 s move the arm is at the clicked target ...
    np.testing.assert_allclose(Arm(1.0, 0.7, 1.0, 1.0).fk(rep["q"]), target, atol=2e-3)
    lab.run(until=3.0)
    rep = lab.report()
    # ... then released, it comes back to the equilibrium.
    assert rep["phase"] == "spring"
    assert np.hypot(*(np.asarray(rep["ee"]) - rest)) < 1e-3
    lab.run(until=3.1, script=parse_script({"events": [{"t": 3.05, "right_click": [0.6, 1.0]}]}))
    lab.run(until=5.5)
    rep = lab.report()
    np.testing.assert_allclose(rep["rest"], [0.6, 1.0])
    assert np.hypot(*(np.asarray(rep["ee"]) - [0.6, 1.0])) < 1e-3


def test_spring_gains_change_live():
    lab, rep = run("spring", [{"t": 0.1, "set": {"k": 250, "b": 5}}], until=0.2)
    ctrl = lab.scene.sim.controller
    np.testing.assert_allclose(ctrl.K, 250 * np.eye(2))
    np.testing.assert_allclose(ctrl.B, 5 * np.eye(2))


# ------------------------------------------------------------------ workspace (Task 4)
def test_workspace_points_and_exact_area_follow_the_parameters():
    from twolink import workspace as ws

    lab, rep = run("workspace", [{"t": 0.0, "set": {"q1": [35, 145], "q2": [35, 145], "angles": "absolute",
                                                    "dq1": 1, "dq2": 1}}], until=0.1)
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    assert rep["points"] == 111 * 111           # 35..145 deg in 1 deg steps, both joints
    lim = ws.JointLimits(q1=(math.radians(35), math.radians(145)), q2=(math.radians(35), math.radians(145)),
                         convention="absolute")
    assert rep["area"] == pytest.approx(ws.area(arm, lim), rel=1e-12)
    # Full rotation: the annulus, 4 pi l1 l2, updated live with l2.
    lab.run(until=0.3, script=parse_script({"events": [
        {"t": 0.2, "set": {"q1": [-180, 180], "q2": [-180, 180], "angles": "relative", "l2": 0.5}}]}))
    assert lab.report()["area"] == pytest.approx(4 * math.pi * 1.0 * 0.5, rel=1e-9)


def test_workspace_arm_reaches_the_closest_point_under_the_limits():
    from twolink import workspace as ws

    cursor = [-1.5, -0.5]
    lab, rep = run("workspace", [{"t": 0.1, "move": cursor}], until=0.2)
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    lim = ws.JointLimits.mini_project()
    # Brute force over a fine joint grid: the scene's point is (at least nearly) the closest one.
    u = np.stack(np.meshgrid(*[np.linspace(math.radians(35), math.radians(145), 400)] * 2), -1).reshape(-1, 2)
    pts = arm.fk(lim.relative_from_native(u))
    best = np.min(np.hypot(*(pts - cursor).T))
    d = np.hypot(*(np.asarray(rep["ee"]) - cursor))
    assert d <= best + 1e-9 and d > best - 5e-3
    assert lim.contains_q(np.asarray(rep["q"]))
