"""User controllers from files: the example laws reach their goals, and broken code never breaks a run."""

from __future__ import annotations

import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink.control import ComputedTorque, Goal, UserController, UserRuntimeError
from twolink.sim import Simulator, simulate
from twolink.usercode import UserCodeError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "controllers"
ARM = twolink.Arm(1.0, 0.7, 1.0, 1.0)
Q0 = (0.0, 1.5)
TARGET = np.array([1.2, 0.5])


def _write(path: Path, body: str) -> Path:
    path.write_text(textwrap.dedent(body))
    return path


@pytest.mark.parametrize("name", ["pd_gravity", "computed_torque", "impedance"])
def test_example_controllers_reach_their_goal(name):
    src = EXAMPLES / f"{name}.py"
    assert len(src.read_text().splitlines()) < 40
    ctrl = UserController(src)
    ctrl.set_goal(target=TARGET)
    res = simulate(ARM, ctrl, q0=Q0, duration=4.0)
    assert ctrl.error is None and not ctrl.failed
    assert np.linalg.norm(res.ee[-1] - TARGET) < 1e-6
    assert np.max(np.abs(res.qd[-1])) < 1e-5


def test_the_computed_torque_example_equals_twolinks_own_to_rounding():
    # Same quintic, same gains (wn = 20: kp = 400, kd = 40), same model: the same run.
    ctrl = UserController(EXAMPLES / "computed_torque.py", params={"tf": 1.0, "wn": 20.0})
    ctrl.set_goal(target=TARGET)
    mine = simulate(ARM, ctrl, q0=Q0, duration=1.5)
    ref = simulate(ARM, ComputedTorque(target=TARGET, tf=1.0, kp=400.0, kd=40.0), q0=Q0, duration=1.5, fast=False)
    np.testing.assert_allclose(mine.q, ref.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(mine.tau, ref.tau, rtol=0, atol=1e-9)


def test_goal_is_read_only_and_carries_params_and_the_sensed_force():
    seen = []

    def torque(t, q, qd, goal, arm):
        seen.append(goal)
        return arm.gravity(q)

    torque.PARAMS = {"gain": (2.0, 0.0, 5.0)}
    ctrl = UserController(torque)
    ctrl.set_goal(target=(0.5, 0.5), force=(3.0, 0.0))
    ctrl.set_param("gain", 4.0)
    ctrl.reset(ARM, 0.0, np.zeros(2), np.zeros(2))
    ctrl.torque(ARM, 0.0, np.zeros(2), np.zeros(2), np.array([1.0, 2.0]), 1e-3)
    g = seen[-1]
    assert isinstance(g, Goal) and g.params["gain"] == 4.0
    np.testing.assert_array_equal(g.f_contact, [1.0, 2.0])
    np.testing.assert_array_equal(g.force, [3.0, 0.0])
    with pytest.raises(ValueError):
        g.target[0] = 1.0
    with pytest.raises(TypeError):
        g.params["gain"] = 1.0
    with pytest.raises(ValueError, match=r"gain must be in \[0, 5\], got 7"):
        ctrl.set_param("gain", 7.0)
    with pytest.raises(ValueError, match="unknown parameter 'kp'.*PARAMS are: gain"):
        ctrl.set_param("kp", 1.0)


@pytest.mark.parametrize("body, words", [
    ("def torque(t, q, qd, goal, arm):\n    return 1 / 0\n", "ZeroDivisionError: division by zero"),
    ("def torque(t, q, qd, goal, arm):\n    return [float('nan'), 0.0]\n", "not finite"),
    ("def torque(t, q, qd, goal, arm):\n    return [1.0, 2.0, 3.0]\n", "shape (3,), expected (2,)"),
    ("def torque(t, q, qd, goal, arm):\n    return 'up'\n", "not two numbers"),
    ("def torque(t, q, qd, goal, arm):\n    while True:\n        pass\n", "did not return within 0.05 s"),
    # a sleep: the wall-time limit (the CPU-time one + 1 s) ends the worker, however loaded the machine is
    ("import time\ndef torque(t, q, qd, goal, arm):\n    time.sleep(60)\n", "did not return within 1.05 s"),
])
def test_a_broken_law_falls_back_to_the_safe_hold_and_says_where(tmp_path, body, words):
    path = _write(tmp_path / "mine.py", body)
    ctrl = UserController(path, timeout=0.05)
    t0 = time.perf_counter()
    res = simulate(ARM, ctrl, q0=Q0, qd0=(1.0, -1.0), duration=2.0)
    assert time.perf_counter() - t0 < 30.0   # (a bound, not a timing check: an endless loop would never end)
    assert ctrl.failed and words in ctrl.error and "mine.py" in ctrl.error
    assert np.all(np.isfinite(res.q)) and np.all(np.isfinite(res.tau))
    # The hold is gravity compensation with damping: the arm comes to rest and stays (no sag).
    q_end = res.q[-1]
    assert np.max(np.abs(res.qd[-1])) < 1e-3
    np.testing.assert_allclose(res.tau[-1], ARM.gravity(q_end), atol=1e-2)


def test_errors_name_the_users_own_line(tmp_path):
    path = _write(tmp_path / "mine.py", """
        import numpy as np

        def torque(t, q, qd, goal, arm):
            gains = {"kp": 10.0}
            return gains["kd"] * q
        """)
    ctrl = UserController(path)
    ctrl.torque(ARM, 0.25, np.zeros(2), np.zeros(2), np.zeros(2), 1e-3)
    assert "KeyError: 'kd'" in ctrl.error
    assert "mine.py:6 in torque: return gains[\"kd\"] * q" in ctrl.error and "t = 0.25 s" in ctrl.error
    assert "twolink" not in ctrl.error.split("mine.py")[1]   # only the user's frames


def test_strict_mode_raises_with_the_time(tmp_path):
    path = _write(tmp_path / "mine.py", "def torque(t, q, qd, goal, arm):\n    return [0.0, 0.0] if t < 0.3 "
                                        "else [float('inf'), 0.0]\n")
    with pytest.raises(UserRuntimeError, match=r"not finite\) \(t = 0\.3 s\)") as info:
        simulate(ARM, UserController(path, strict=True), q0=Q0, duration=1.0)
    assert info.value.t == pytest.approx(0.3)


def test_hot_reload_takes_effect_with_the_state_continuous(tmp_path):
    path = _write(tmp_path / "mine.py", """
        PARAMS = {"kp": (50.0, 0.0, 500.0)}
        def torque(t, q, qd, goal, arm):
            return goal.params["kp"] * (arm.ik_near(goal.target, q) - q) - 10.0 * qd + arm.gravity(q)
        """)
    ctrl = UserController(path)
    ctrl.set_goal(target=TARGET)
    ctrl.set_param("kp", 80.0)
    sim = Simulator(ARM, ctrl, q0=Q0)
    sim.step(500)
    before = sim.q.copy(), sim.qd.copy()
    # Rewrite the law: a different damping. Same size and mtime could fool a stat check; force a new stamp.
    _write(path, """
        PARAMS = {"kp": (50.0, 0.0, 500.0), "kd": (40.0, 0.0, 100.0)}
        def torque(t, q, qd, goal, arm):
            return goal.params["kp"] * (arm.ik_near(goal.target, q) - q) - goal.params["kd"] * qd + arm.gravity(q)
        """)
    import os
    os.utime(path, ns=(time.time_ns() + 10**9, time.time_ns() + 10**9))
    assert ctrl.changed_on_disk() and ctrl.reload(wait=60) and not ctrl.changed_on_disk()
    assert ctrl.params == {"kp": 80.0, "kd": 40.0}           # the live value kept, the new one defaulted
    np.testing.assert_array_equal(sim.q, before[0])           # reloading does not touch the state
    tau = ctrl.torque(ARM, sim.t, sim.q, sim.qd, sim.f_contact, sim.dt)
    expected = 80.0 * (ARM.ik_near(TARGET, sim.q) - sim.q) - 40.0 * sim.qd + ARM.gravity(sim.q)
    np.testing.assert_allclose(tau, expected, rtol=1e-14)
    # A broken save keeps the last good law running and says why.
    _write(path, "def torque(t, q, qd, goal, arm)\n    return q\n")
    os.utime(path, ns=(time.time_ns() + 2 * 10**9, time.time_ns() + 2 * 10**9))
    assert ctrl.reload(wait=60) is False and "syntax error" in ctrl.error and not ctrl.failed
    np.testing.assert_allclose(ctrl.torque(ARM, sim.t, sim.q, sim.qd, sim.f_contact, sim.dt), expected, rtol=1e-14)


def test_a_failed_law_resumes_after_a_good_reload(tmp_path):
    path = _write(tmp_path / "mine.py", "def torque(t, q, qd, goal, arm):\n    raise RuntimeError('oops')\n")
    ctrl = UserController(path)
    ctrl.torque(ARM, 0.0, np.zeros(2), np.zeros(2), np.zeros(2), 1e-3)
    assert ctrl.failed and "RuntimeError: oops" in ctrl.error
    _write(path, "def torque(t, q, qd, goal, arm):\n    return arm.gravity(q) + 1.0\n")
    import os
    os.utime(path, ns=(time.time_ns() + 10**9,) * 2)
    assert ctrl.reload(wait=60) and not ctrl.failed and ctrl.error is None and "reloaded mine.py" in ctrl.messages[-1]
    np.testing.assert_allclose(ctrl.torque(ARM, 0.0, np.zeros(2), np.zeros(2), np.zeros(2), 1e-3),
                               ARM.gravity(np.zeros(2)) + 1.0)


def test_class_form_and_selection_by_name(tmp_path):
    path = _write(tmp_path / "mine.py", """
        import numpy as np
        from twolink import Controller

        PARAMS = {"gain": (3.0, 0.0, 10.0)}

        class Hold(Controller):
            def __init__(self, gain=1.0):
                super().__init__()
                self.gain = gain

            def torque(self, arm, t, q, qd, f_contact, dt):
                return arm.gravity(q) - self.gain * qd + 0.0 * self.goal.target

        def other(t, q, qd, goal, arm):
            return np.zeros(2)
        """)
    ctrl = UserController(str(path))
    res = simulate(ARM, ctrl, q0=Q0, qd0=(0.5, 0.0), duration=2.0)
    assert ctrl.error is None
    k = 700   # the law ran as written: G(q) - gain qd, with gain from PARAMS
    np.testing.assert_allclose(res.tau[k], ARM.gravity(res.q[k]) - 3.0 * res.qd[k], rtol=1e-12)
    kinetic = ARM.energy(res.q, res.qd)[0]     # with G cancelled, dK/dt = -gain |qd|^2
    assert np.all(np.diff(kinetic) <= 1e-12) and kinetic[-1] < 0.1 * kinetic[0]
    np.testing.assert_allclose(UserController(f"{path}:other").torque(ARM, 0.0, np.ones(2), np.ones(2),
                                                                        np.zeros(2), 1e-3), [0.0, 0.0])


@pytest.mark.parametrize("body, suffix, pattern", [
    ("X = 1\n", "", r"defines no torque\(t, q, qd, goal, arm\) function and no twolink.Controller subclass; "
                    r"it defines functions: none"),
    ("def f(t, q, qd, goal, arm):\n    return q\n", ":g", r"has no 'g'; it defines functions: f"),
    ("from twolink import Controller\nclass A(Controller):\n    pass\nclass B(Controller):\n    pass\n", "",
     r"several Controller subclasses \(A, B\); pick one"),
    ("def torque(q):\n    return q\n", "", r"torque\(q\) must take \(t, q, qd, goal, arm\)"),
    ("PARAMS = {'kp': (5.0, 10.0, 20.0)}\ndef torque(t, q, qd, goal, arm):\n    return q\n", "",
     r"PARAMS\['kp'\] = \(5.0, 10.0, 20.0\) needs low <= default <= high"),
    ("def torque(t, q, qd, goal, arm)\n    return q\n", "", r"mine.py:1: syntax error"),
])
def test_bad_controller_files_are_clear_errors(tmp_path, body, suffix, pattern):
    path = _write(tmp_path / "mine.py", body)
    with pytest.raises(UserCodeError, match=pattern):
        UserController(f"{path}{suffix}")
