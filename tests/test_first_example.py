"""docs/your-code.md's first example (the PD law, kp 150, kd 25) works at its defaults, and the held loop is told.

* In the lab, which calls the law at every 1 ms physics step, the page's ``my_pd.py`` reaches the target
  in each scene it drives (the shipped scripts, the follow script's last target out of reach, so the
  arm ends stretched, where its inverse inertia is largest), and its held loop is never flagged.
* A kd that is too much for 1 ms near the stretched arm (kd T lambda > 2) is flagged in the lab's report,
  and the run whirls, so the note is no false alarm.
* ``simulate custom`` warns on stderr, and puts the check in --json, at a 4 ms hold (the issue's
  8248 N m run), and is silent and on target at its default period.
"""

import json
import pathlib
import re

import numpy as np
import pytest

import twolink.lab
from twolink.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "your-code.md"
UNTIL = {"follow": 5.0, "wall": 5.0, "spring": 3.0}


@pytest.fixture(scope="module")
def my_pd(tmp_path_factory):
    block = next(b for b in re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S)
                 if b.startswith("# my_pd.py"))
    assert '"kp": (150.0' in block and '"kd": (25.0' in block
    path = tmp_path_factory.mktemp("first") / "my_pd.py"
    path.write_text(block)
    return path


def _lab(path, scene, **params):
    return twolink.lab.run(str(path), headless=True, script=str(ROOT / "docs" / "scripts" / f"{scene}.toml"),
                           until=UNTIL[scene], params=params or None)


@pytest.mark.parametrize("scene", sorted(UNTIL))
def test_the_pd_example_reaches_the_target_in_every_scene(my_pd, scene):
    rep = _lab(my_pd, scene)
    assert rep["controller"] == "yours" and not rep["user_failed"]
    assert np.hypot(*np.subtract(rep["ee"], rep["target"])) < 1e-3
    assert max(abs(x) for x in rep["torques"]) < 100.0
    worst = rep["user_loop_worst"]
    assert worst["period"] == pytest.approx(1e-3) and not worst["unstable"] and worst["note"] is None
    assert worst["kd_T_lambda"] < 1.0


def test_a_kd_too_high_for_the_period_is_flagged_and_is_unstable(my_pd):
    rep = _lab(my_pd, "follow", kd=120.0)
    worst = rep["user_loop_worst"]
    assert worst["unstable"] and worst["kd_T_lambda"] > 2.0
    assert "> 2 at the 1 ms hold: lower kd; the held loop grows" in worst["note"]   # 1 ms: no shorter hold here
    assert np.hypot(*np.subtract(rep["ee"], rep["target"])) > 0.1   # it does not get there


def test_simulate_custom_warns_at_a_4ms_hold(my_pd, capsys):
    argv = ["simulate", "custom", "--controller", str(my_pd), "--target", "1.2", "1.2", "--json"]
    assert main(argv + ["--control-dt", "0.004"]) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert "kd T \u03bb = 2.4 > 2 at the 4 ms hold: lower kd or shorten the period" in err
    lines = PAGE.read_text(encoding="utf-8").splitlines()
    first = next(i for i, line in enumerate(lines) if line.startswith("twolink: warn"))
    folded = [lines[first]]
    for line in lines[first + 1:]:      # the page folds the line to fit its column; a shell shows one line
        if not line.startswith("    "):
            break
        folded.append(line.strip())
    assert err.strip() == " ".join(folded)                            # the page shows it as it is
    assert data["loop"]["unstable"] and data["loop"]["at"] == "target"
    assert data["peak_torque"] > 1000.0                               # and it is: the arm whirls
    assert main(argv) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert "warning" not in err and not data["loop"]["unstable"] and data["loop"]["period"] == 1e-3
    assert data["final_error"] < 1e-3 and data["peak_torque"] < 300.0


def test_the_class_form_is_not_probed(tmp_path, capsys):
    """A class may keep state between calls, so no extra calls probe it: no verdict (None)."""
    (tmp_path / "cls.py").write_text(
        "import twolink\n\n"
        "class Pd(twolink.Controller):\n"
        "    def torque(self, arm, t, q, qd, f_contact, dt):\n"
        "        return 150 * (arm.ik_near(self.goal.target, q) - q) - 25 * qd + arm.gravity(q)\n")
    assert main(["simulate", "custom", "--controller", str(tmp_path / "cls.py"), "--target", "0.8", "0.9",
                 "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["loop"] is None and data["final_error"] < 1e-3


def test_choose_period_keeps_the_calls_within_a_quarter_of_real_time():
    from twolink.control.user import choose_period

    assert choose_period(84e-6) == pytest.approx(1e-3)        # the PD law through the worker: every step
    assert choose_period(250e-6) == pytest.approx(1e-3)
    assert choose_period(251e-6) == pytest.approx(2e-3)
    assert choose_period(1e-3) == pytest.approx(4e-3)
    for cost in (3e-5, 7e-4, 2.2e-3, 0.013):
        period = choose_period(cost)
        assert cost / period <= 0.25 + 1e-12                  # within its share...
        assert period == pytest.approx(1e-3) or cost / (period - 1e-3) > 0.25   # ...and no step longer
    with pytest.raises(ValueError, match="cost must be a time >= 0 s, got -1"):
        choose_period(-1.0)


def test_a_window_lengthens_the_hold_of_a_slow_law_and_checks_the_loop_there(my_pd):
    """The window's pacing (headless keeps 1 kHz): the cost is set by hand, no clock is read here."""
    from twolink.app.app import Lab

    lab = Lab(headless=True, controller=str(my_pd))
    try:
        user = lab.ctx.user
        assert user.period == pytest.approx(1e-3)
        lab.watcher.adapt = True
        user.cost = 1.2e-3
        assert lab.watcher.pace() == pytest.approx(5e-3)
        assert any("calls it every 5 ms" in text for _, text in lab.ctx.messages)
        user.cost = 1.0e-3                                   # a little faster: no flicker back to 4 ms
        assert lab.watcher.pace() == pytest.approx(5e-3)
        user.cost = 2.6e-4                                   # fits 2 ms, but twice it would not fit 1 ms
        assert lab.watcher.pace() == pytest.approx(3e-3)     # shortened only as far as twice the cost allows
        seen = []
        for cost in (2.1e-4, 2.6e-4, 1.6e-4, 2.6e-4, 2.4e-4):  # a cost wandering across 0.25 ms: no flicker
            user.cost = cost
            seen.append(round(lab.watcher.pace() * 1e3, 9))
        assert seen == [2.0, 2.0, 2.0, 2.0, 2.0]              # 2 ms throughout, where 1-2-1-2-1 flickered
        user.cost = 80e-6
        assert lab.watcher.pace() == pytest.approx(1e-3)
        assert user.hold_period(1e-3) == pytest.approx(1e-3)
    finally:
        lab.close()


def test_the_pages_advice_on_kd_is_true():
    """The page's numbers on kd, beside the ghost (computed torque on a 1 s quintic), for 0.8 0.9 from 0 90."""
    from twolink import Arm, simulate
    from twolink.control import ComputedTorque, UserController

    arm, q0, target = Arm(1.0, 0.7, 1.0, 1.0), np.array([0.0, np.pi / 2]), np.array([0.8, 0.9])
    ghost = simulate(arm, ComputedTorque(target=target, tf=1.0), q0, duration=1.5, dt=1e-3)
    apart, at1 = {}, {}
    for kd in (5.0, 25.0, 60.0):
        def torque(t, q, qd, goal, arm, kd=kd):
            return 150.0 * (arm.ik_near(goal.target, q) - q) - kd * np.asarray(qd) + arm.gravity(q)
        user = UserController(torque, period=1e-3)
        user.set_goal(target=target)
        res = simulate(arm, user, q0, duration=1.5, dt=1e-3)
        d = np.hypot(*(res.ee - ghost.ee).T)
        apart[kd] = d.max()
        i = int(round(1.0 / 1e-3))
        at1[kd] = np.hypot(*(res.ee[i] - target))
        ahead = np.hypot(*(res.ee[:500] - target).T) < np.hypot(*(ghost.ee[:500] - target).T)
        assert ahead[50:].all()                         # ahead of the ghost over 0.05-0.5 s
    assert [round(apart[k], 2) for k in (5.0, 25.0, 60.0)] == [0.40, 0.20, 0.10]
    assert at1[25.0] < 2e-3 and 0.015 < at1[60.0] < 0.03
    assert np.hypot(*(ghost.ee[1000] - target)) < 1e-3


def test_the_hud_shows_the_note_while_the_arm_whirls(my_pd):
    from twolink.app.app import Lab
    from twolink.app.script import load_script

    lab = Lab(headless=True, controller=str(my_pd), params={"kd": 120.0})
    try:
        lab.run(until=2.2, script=load_script(ROOT / "docs" / "scripts" / "follow.toml", ("kp", "kd")))
        alert = lab.scene.snapshot().alert
        assert alert[0].startswith("Your controller's loop is unstable")
        assert "> 2 at the 1 ms hold: lower kd; the held loop grows" in alert[1]
    finally:
        lab.close()
    lab = Lab(headless=True, controller=str(my_pd))
    try:
        lab.run(until=2.2, script=load_script(ROOT / "docs" / "scripts" / "follow.toml", ("kp", "kd")))
        assert lab.scene.snapshot().alert == ()
    finally:
        lab.close()
