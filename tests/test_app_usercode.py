"""Your own controller in the lab: each form of file, the PARAMS rows, hot reload, failures, scripts.

Expected values come from the arm model (FK, J^T F + G) and from what the user's
file was written to do, never from the scene itself.
"""

import os
import textwrap
import time

import numpy as np
import pytest

from twolink import Arm
from twolink.app.app import Lab, finite
from twolink.app.script import load_script, parse_script
from twolink.app.settings import Settings

SIZE = (640, 420)
ARM = Arm(1.0, 0.7, 1.0, 1.0)
EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples", "controllers")

PD = """
import numpy as np
PARAMS = {"kp": (400.0, 0.0, 1000.0), "kd": (40.0, 0.0, 200.0)}
OFFSET = (0.0, 0.0)

def torque(t, q, qd, goal, arm):
    q_goal = arm.ik_near(np.asarray(goal.target) + OFFSET, q)
    return goal.params["kp"] * (q_goal - q) - goal.params["kd"] * qd + arm.gravity(q)
"""

CLASS_FORM = """
import numpy as np
import twolink

PARAMS = {"kp": (150.0, 0.0, 1000.0)}


class Spring(twolink.Controller):
    def __init__(self, kp=150.0):
        super().__init__()
        self.kp = kp

    def torque(self, arm, t, q, qd, f_contact, dt):
        q_goal = arm.ik_near(self.goal.target, q)
        return self.kp * (q_goal - q) - 30.0 * np.asarray(qd) + arm.gravity(q)
"""


def write(path, text):
    """Write a controller file so that its change on disk is always seen (size or mtime differ)."""
    path.write_text(textwrap.dedent(text))
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10_000_000))
    return path


def lab_with(tmp_path, text, scene="follow", wait=60.0, **kw):
    """A headless lab on ``text``; its reloads wait up to ``wait`` s for the new worker (0: the window's way)."""
    path = write(tmp_path / "mine.py", text)
    lab = Lab(Settings(scene=scene), headless=True, size=SIZE, controller=str(path), **kw)
    lab.user.reload_wait = wait     # a headless test at simulated time is faster than a worker's start
    return lab, path


def frames_for(lab, seconds):
    for _ in range(int(round(seconds * lab.settings.fps))):
        lab.frame()


def tip(lab):
    return ARM.fk(np.asarray(lab.scene.sim.q))


# ------------------------------------------------------------------ each form, each scene
def test_function_form_follows_the_cursors_closest_reachable_point():
    lab = Lab(Settings(scene="follow"), headless=True, size=SIZE,
              controller=os.path.join(EXAMPLES, "pd_gravity.py"))
    lab.move((3.0, 0.0))                           # out of reach: the goal is (1.7, 0) on the boundary
    lab.frame()
    np.testing.assert_allclose(lab.user.goal.target, [1.7, 0.0], atol=1e-9)
    lab.move((0.4, 1.2))
    lab.run(until=1.5)
    rep = lab.report()
    assert rep["controller"] == "yours" and not rep["user_failed"]
    np.testing.assert_allclose(rep["target"], [0.4, 1.2], atol=1e-12)
    assert np.hypot(*(tip(lab) - [0.4, 1.2])) < 2e-3


def test_class_form_drives_the_spring_scene_to_its_equilibrium(tmp_path):
    lab, _ = lab_with(tmp_path, CLASS_FORM, scene="spring")
    lab.apply_set({"rest": [0.9, 0.9]})
    lab.run(until=1.2)
    assert lab.report()["controller"] == "yours"
    assert np.hypot(*(tip(lab) - [0.9, 0.9])) < 2e-3
    assert lab.panel.rows("spring", lab.settings)[6] == ("your.kp", None)


def test_wall_push_goal_is_the_contact_point_and_F_along_the_normal():
    lab = Lab(Settings(scene="wall", force=15.0), headless=True, size=SIZE,
              controller=os.path.join(EXAMPLES, "pd_gravity.py"))
    a, b, point = (1.3, -0.5), (1.3, 1.0), (1.3, 0.4)
    for p in (a, a, b, point):                     # click 1 stops, 2 and 3 place the wall, 4 the point
        lab.click(p)
        lab.run(until=lab.script_time + 0.02)
    lab.run(until=lab.script_time + 1.2)
    rep = lab.report()
    assert rep["stage"] == 4 and rep["controller"] == "yours"
    goal = lab.user.goal
    np.testing.assert_allclose(goal.target, point, atol=1e-12)
    np.testing.assert_allclose(goal.force, [15.0, 0.0], atol=1e-12)      # F along the normal, into the wall
    # J^T F pushes; the PD's pull toward the surface point adds its own share, a few per cent of F here.
    assert rep["normal_force"] == pytest.approx(15.0, rel=0.1)
    # goal.f_contact is the force measured before the last step, the report's after it.
    np.testing.assert_allclose(lab.user.goal.f_contact, rep["contact_force"], rtol=1e-3)


def test_key_c_hands_the_arm_back_and_forth_without_a_jump(tmp_path):
    lab, _ = lab_with(tmp_path, PD)
    lab.apply_set({"tf": 0.5})
    lab.move((0.6, 1.1))
    frames_for(lab, 0.3)
    before = lab.scene.sim.q.copy()
    lab.press("c")
    assert lab.report()["controller"] == "twolink" and lab.ctx.messages[-1][1] == "controller: twolink's own"
    lab.frame()
    assert np.max(np.abs(lab.scene.sim.q - before)) < 0.05        # one frame of motion, no jump
    frames_for(lab, 0.8)
    assert np.hypot(*(tip(lab) - [0.6, 1.1])) < 1e-3             # twolink's computed torque got there
    lab.press("c")
    lab.move((0.2, 1.3))
    frames_for(lab, 1.0)
    assert lab.report()["controller"] == "yours"
    assert np.hypot(*(tip(lab) - [0.2, 1.3])) < 2e-3


def test_params_are_panel_rows_that_nudge_and_clamp(tmp_path):
    lab, _ = lab_with(tmp_path, PD)
    rows = lab.panel.rows("follow", lab.settings)
    i = rows.index(("your.kp", None))
    lab.panel.selected = i
    lab.press("right")
    assert lab.user.params["kp"] == pytest.approx(410.0)       # step: 10**floor(log10(1000 / 50))
    lab.apply_set({"kp": 5000})
    assert lab.user.params["kp"] == 1000.0 and "clamped to 1000" in lab.ctx.messages[-1][1]
    lab.apply_set({"zz": 1.0})
    assert "has no parameter 'zz'" in lab.ctx.messages[-1][1]
    assert ("your.kp", None) not in lab.panel.rows("workspace", lab.settings)


# ------------------------------------------------------------------ hot reload
def test_hot_reload_keeps_the_state_and_the_new_law_takes_over(tmp_path):
    lab, path = lab_with(tmp_path, PD, wait=0.0)
    lab.move((0.7, 1.0))
    frames_for(lab, 1.0)
    assert np.hypot(*(tip(lab) - [0.7, 1.0])) < 2e-3
    write(path, PD.replace("OFFSET = (0.0, 0.0)", "OFFSET = (0.2, -0.1)"))
    q_saved = lab.scene.sim.q.copy()
    t_saved = lab.scene.t
    # No frame waits for the new worker: the old law runs every frame's full steps until the new one has
    # imported the file, then takes over at a call (the lab's clock is simulated here, faster than real time).
    steps = []
    deadline = time.monotonic() + 60.0
    while not lab.user.reloads and time.monotonic() < deadline:
        steps.append(lab.frame())
        time.sleep(0.002)
    assert lab.user.reloads == 1 and any(m == "reloaded mine.py" for _, m in lab.ctx.messages)
    assert min(steps) >= 16                                      # every frame ran its full steps (1/60 s)
    assert not lab.user.failed and lab.user.error is None
    assert lab.scene.t > t_saved                                 # the scene was not restarted
    assert np.max(np.abs(lab.scene.sim.q - q_saved)) < 0.5       # and the arm did not jump
    frames_for(lab, 1.5)
    assert np.hypot(*(tip(lab) - [0.9, 0.9])) < 2e-3             # the new law's goal: target + offset


def test_a_save_that_hangs_at_import_never_stops_a_frame_and_the_old_law_runs_on(tmp_path):
    lab, path = lab_with(tmp_path, PD, wait=0.0)
    lab.user.timeout = 0.05                  # import limits 0.5 s of computing, 2.5 s in all
    lab.move((0.7, 1.0))
    write(path, "import time\ntime.sleep(600)\n" + PD)
    deadline = time.monotonic() + 60.0
    while not any("not reloaded" in m for _, m in lab.ctx.messages) and time.monotonic() < deadline:
        assert lab.frame() >= 16                                 # the old law keeps the arm, frame after frame
        time.sleep(0.01)
    text = [m for _, m in lab.ctx.messages if "not reloaded" in m]
    assert text and "did not finish importing within 2.5 s" in text[0]
    assert not lab.user.failed and lab.user.reloads == 0
    frames_for(lab, 1.0)
    assert np.hypot(*(tip(lab) - [0.7, 1.0])) < 2e-3             # still the first law's goal


def test_broken_saves_hold_or_keep_the_last_version_and_a_fix_resumes(tmp_path):
    lab, path = lab_with(tmp_path, PD)
    lab.move((0.7, 1.0))
    frames_for(lab, 0.3)
    write(path, PD + "\ndef broken(:\n")                          # a syntax error: the old law keeps running
    frames_for(lab, 0.3)
    assert not lab.user.failed and lab.user.reloads == 0
    assert any("not reloaded" in m and "mine.py:10: syntax error" in m for _, m in lab.ctx.messages)
    assert "did not load" in lab.scene.snapshot().alert[0]
    write(path, PD.replace("    q_goal =", "    x = 1 / 0\n    q_goal ="))
    frames_for(lab, 0.3)
    assert lab.user.failed and lab.report()["user_failed"]
    alert = lab.scene.snapshot().alert
    assert "ZeroDivisionError" in " ".join(alert) and "mine.py:7 in torque: x = 1 / 0" in " ".join(alert)
    held = lab.scene.sim.q.copy()
    lab.scene.sim.qd[:] = 0.0                                    # the hold's damping has stopped it by now
    frames_for(lab, 0.5)                                         # the safe hold: gravity compensation + damping
    assert np.max(np.abs(lab.scene.sim.q - held)) < 1e-6
    lab.image_array()                                            # the alert draws
    write(path, PD)
    frames_for(lab, 1.0)
    assert not lab.user.failed and lab.user.reloads == 2
    assert np.hypot(*(tip(lab) - [0.7, 1.0])) < 2e-3


def test_an_endless_loop_is_interrupted_and_the_lab_goes_on(tmp_path):
    lab, _ = lab_with(tmp_path, PD.replace("    q_goal =", "    while True:\n        pass\n    q_goal ="))
    lab.user.timeout = 0.05
    frames_for(lab, 0.2)
    assert lab.user.failed and "did not return within 0.05 s" in lab.user.error
    assert lab.frames == 12 and finite(lab.report())


def test_a_slow_call_is_reported_with_its_time(tmp_path):
    lab, _ = lab_with(tmp_path, PD)
    lab.user.budget = 1e-9              # an injected budget every call exceeds: no sleep, no dependence on load
    lab.frame()
    text = dict(lab.scene.snapshot().readouts).get("slow:")
    assert text is not None and "more than the 0.0 ms budget" in text
    assert float(text.split("took ")[1].split(" ms")[0]) > 0.0 and f"at t = {lab.user.slow_at:.3f} s" in text


def test_what_your_code_prints_is_in_the_hud_and_the_report_not_on_stdout(tmp_path, capfd):
    talk = PD.replace("    q_goal =", "    print(f'tick {t:.3f} ' + 'x' * 80)\n    q_goal =")
    lab, _ = lab_with(tmp_path, talk)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and len(lab.user.output_lines) < 5:   # (the child's lines arrive by a pipe)
        lab.frame()
        time.sleep(0.01)
    lab.frame()
    last = dict(lab.scene.snapshot().readouts).get("printed:")
    assert last is not None and last.startswith("tick ") and last.endswith("…") and len(last) == 60
    report = lab.report()
    assert 1 <= len(report["user_output"]) <= 10 and all(x.startswith("tick ") for x in report["user_output"])
    assert "tick " not in capfd.readouterr().out      # never mixed into twolink's own output


# ------------------------------------------------------------------ scripts
def test_script_loads_the_controller_and_sets_its_params(tmp_path):
    write(tmp_path / "mine.py", PD)
    script = tmp_path / "run.toml"
    script.write_text('controller = "mine.py"\nscene = "follow"\n'
                      '[[events]]\nt = 0.1\nmove = [0.5, 1.0]\n'
                      '[[events]]\nt = 0.2\nset.kp = 400\n'
                      '[[events]]\nt = 0.3\nset = { "your.kd" = 40 }\n')
    s = load_script(script)
    assert s.controller == str(tmp_path / "mine.py")
    lab = Lab(Settings(scene=s.scene), headless=True, size=SIZE, controller=s.controller)
    rep = lab.run(until=1.0, script=s)
    assert rep["user_params"] == {"kp": 400.0, "kd": 40.0}
    assert np.hypot(*(ARM.fk(rep["q"]) - [0.5, 1.0])) < 2e-3


def test_a_controller_event_switches_to_your_code_mid_run(tmp_path):
    write(tmp_path / "mine.py", PD.replace("OFFSET = (0.0, 0.0)", "OFFSET = (0.1, 0.0)"))
    s = parse_script({"events": [{"t": 0.05, "move": [0.5, 1.0]}, {"t": 1.5, "controller": "mine.py"}]},
                     folder=tmp_path)
    lab = Lab(Settings(), headless=True, size=SIZE)
    lab.run(until=1.4, script=s)
    assert np.hypot(*(tip(lab) - [0.5, 1.0])) < 1e-3              # twolink's own
    lab.run(until=2.6)
    assert lab.report()["controller"] == "yours"
    assert np.hypot(*(tip(lab) - [0.6, 1.0])) < 2e-3              # yours, with its offset


def test_script_refuses_unknown_names_unless_a_controller_may_have_them():
    with pytest.raises(ValueError, match=r"field 'set.zeta': unknown parameter 'zeta'"):
        parse_script({"events": [{"t": 0, "set": {"zeta": 1}}]})
    assert parse_script({"events": [{"t": 0, "set": {"zeta": 1}}]}, user_names=("zeta",)).events[0].value == \
        {"your.zeta": 1.0}
    with pytest.raises(ValueError, match=r"your controller's parameters are numbers"):
        parse_script({"events": [{"t": 0, "set": {"your.kp": "big"}}]})
    with pytest.raises(ValueError, match=r"field 'controller' must be a file name"):
        parse_script({"events": [{"t": 0, "controller": 3}]})


# ------------------------------------------------------------------ fuzz: broken saves never crash the lab
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

BODY = "def torque(t, q, qd, goal, arm):\n    {}\n"
BROKEN = {
    "syntax": "def torque(t, q, qd, goal, arm)\n    return q\n",
    "indent": "def torque(t, q, qd, goal, arm):\nreturn q\n",
    "import": "import no_such_module_for_twolink\n" + BODY.format("return q"),
    "at import": "x = [][1]\n" + BODY.format("return q"),
    "params": 'PARAMS = {"k": (5.0, 10.0, 0.0)}\n' + BODY.format("return q"),
    "signature": "def torque(t, q):\n    return q\n",
    "nothing": "def other(t, q, qd, goal, arm):\n    return q\n",
    "raises": BODY.format("raise RuntimeError('boom at ' + str(t))"),
    "nan": BODY.format("return [float('nan'), 0.0]"),
    "inf": BODY.format("return [0.0, float('inf')]"),
    "shape 3": BODY.format("return [1.0, 2.0, 3.0]"),
    "scalar": BODY.format("return 1.0"),
    "string": BODY.format("return 'ab'"),
    "none": BODY.format("pass"),
    "matrix": BODY.format("return [[1.0, 2.0]]"),
    "huge": BODY.format("return [1e12, -1e12]"),
    "wild": "import numpy as np\n" + BODY.format("return np.random.default_rng(0).normal(0, 1e4, 2)"),
    "slow": BODY.format("return arm.gravity(q)"),        # with an injected budget of 1 ns: every call is slow
    "reset raises": "def reset(t, q, qd, goal, arm):\n    raise ValueError('no')\n" + BODY.format("return q"),
    "exit": BODY.format("raise SystemExit(3)"),
    "good": BODY.format("return arm.gravity(q) - 5.0 * qd"),
}


@settings(max_examples=10, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(scene=st.sampled_from(["follow", "spring", "wall"]),
       saves=st.lists(st.sampled_from(sorted(BROKEN)), min_size=1, max_size=2))
def test_fuzz_broken_saves_never_crash_and_the_state_stays_finite(tmp_path, scene, saves):
    lab, path = lab_with(tmp_path, BROKEN["good"], scene=scene)
    lab.move((0.5, 1.0))
    for name in saves:
        write(path, BROKEN[name])
        lab.user.budget = 1e-9 if name == "slow" else 1.0
        for _ in range(20):                          # > RELOAD_POLL of frames: the save is seen, then runs
            lab.frame()
            assert lab.scene.is_finite()
        rep = lab.report()
        assert finite(rep) and rep["t"] > 0
        if name == "slow":
            assert "ms budget" in lab.user.slow
        elif name not in ("good", "wild"):
            # Either the save did not load (the last good law runs on) or it failed in the run (the hold).
            assert lab.user.error is not None
    lab.image_array()                                # and the HUD draws whatever it says


# ------------------------------------------------------------------ compare: the ghost is a plain run of twolink's own
def test_the_ghost_equals_a_plain_run_of_the_reference_controller(tmp_path):
    from twolink.app.scenes.base import Q_START
    from twolink.control import ComputedTorque
    from twolink.sim import Simulator

    lab, _ = lab_with(tmp_path, PD, compare=True)
    lab.move((0.6, 1.1))
    lab.run(until=0.4)
    lab.move((0.2, 1.3))                      # the ghost replans from its own state, as set_target would
    lab.run(until=0.9)
    ghost = lab.scene.ghost
    first = ghost.steps_taken - int(round(0.5 / ghost.dt))
    plain = Simulator(ARM, ComputedTorque(target=(0.6, 1.1), tf=lab.settings.tf), q0=Q_START, dt=ghost.dt)
    plain.step(first)
    plain.controller = ComputedTorque(target=(0.2, 1.3), tf=lab.settings.tf)
    plain.controller.reset(plain.arm, plain.t, plain.q, plain.qd)
    plain.step(ghost.steps_taken - first)
    assert plain.t == pytest.approx(ghost.t, abs=1e-12)
    np.testing.assert_allclose(ghost.q, plain.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ghost.qd, plain.qd, rtol=0, atol=1e-12)
    # What the HUD and the report say about it.
    rep = lab.report()
    np.testing.assert_allclose(rep["ghost_ee"], ARM.fk(plain.q), atol=1e-12)
    lines = dict(lab.scene.snapshot().readouts)
    d = np.hypot(*(ARM.fk(lab.scene.sim.q) - ARM.fk(plain.q))) * 1e3
    assert lines["ghost:"] == f"tips {d:.1f} mm apart"
    assert lines["tracking error"].startswith("yours ")
    hist = lab.scene.history_arrays()
    g = hist["ghost_ee_error"]
    assert np.all(np.isfinite(g)) and np.hypot(*g[-1]) == pytest.approx(np.hypot(*(ARM.fk(ghost.q) - [0.2, 1.3])),
                                                                         abs=0.05)
    lab.figure(tmp_path / "both.png")          # the P figure plots both
    assert (tmp_path / "both.png").stat().st_size > 0
    lab.press("g")
    lab.frame()
    assert lab.scene.ghost is None and "ghost_q" not in lab.report()


def test_python_entry_runs_a_function_headless_and_returns_the_report():
    import twolink.lab

    def torque(t, q, qd, goal, arm):
        return goal.params["kp"] * (arm.ik_near(goal.target, q) - q) - 40.0 * qd + arm.gravity(q)

    torque.PARAMS = {"kp": (400.0, 0.0, 1000.0)}
    rep = twolink.lab.run(torque, scene="spring", compare=True, headless=True, until=1.2, k=800,
                          script={"events": [{"t": 0.0, "set": {"kp": 500}}, {"t": 0.1, "right_click": [0.8, 1.0]}]})
    assert rep["k"] == 800 and rep["rest"] == [0.8, 1.0]     # the scene started at (1.0, 0.6), then moved
    assert rep["controller"] == "yours" and rep["user_params"] == {"kp": 500.0}
    assert np.hypot(*(ARM.fk(rep["q"]) - [0.8, 1.0])) < 2e-3
    assert "ghost_q" in rep and finite(rep)
    with pytest.raises(ValueError, match="unknown parameter 'kq'"):
        twolink.lab.run(torque, headless=True, until=0.1, params={"kq": 1.0})
