"""Your controller under a period: the steps between its calls run compiled, equal to the numpy reference.

A :class:`~twolink.control.UserController` with a ``period`` (the lab's 4 ms) holds its law's
torque between calls. ``Simulator.step`` then makes each call in Python and hands the steps in
between to the compiled stepper (``advance_held``). Each test drives a compiled and a reference
(``fast=False``) simulator through the same ``step(k)`` calls and live edits and compares
everything a caller can read after every call, counts the law's calls on both sides, and checks
that the compiled side really ran most of the steps. Speed is never tested here (benchmarks/ and
docs/performance.md).
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np
import pytest

import twolink
import twolink.control.user as user_module
from _lockstep import close, drive, same_state
from twolink import Arm
from twolink.control import UserController
from twolink.sim import Env, SimulationError, Simulator, Wall, simulate

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
PD_EXAMPLE = ROOT / "examples" / "controllers" / "pd_gravity.py"
ARM = Arm(1.0, 0.7, 1.0, 1.0)
Q0 = (0.5, 0.9)
PERIOD = 0.004                                       # a 4 ms hold (a window gives one to a slow law)
ARM_DT = 1e-3                                        # the simulators' dt (the default)
WALL = Wall((1.3, -0.5), (1.3, 1.0))                 # the wall scene's kind of wall: smooth, default stiffness
BEYOND = (1.45, 0.3)                                 # a target behind the wall: the tip presses on it
CHUNKS = [1, 10, 7, 10, 3, 10, 10, 2, 10, 10, 4, 5, 250, 1, 1, 1, 37]

# A student's law with force feedback: it reads the measured contact force from the goal.
FORCE_LAW = """
    import numpy as np

    PARAMS = {"kp": (150.0, 0.0, 1000.0), "kf": (0.5, 0.0, 2.0)}

    def torque(t, q, qd, goal, arm):
        q_goal = arm.ik_near(goal.target, q)
        push = goal.force + goal.params["kf"] * (goal.force - goal.f_contact)
        return (goal.params["kp"] * (q_goal - q) - 20.0 * np.asarray(qd) + arm.gravity(q)
                + arm.static_torque(q, push))
"""


def _write(path: Path, body: str) -> Path:
    path.write_text(textwrap.dedent(body))
    return path


@pytest.fixture
def calls(monkeypatch):
    """The times at which the user's ``torque`` of each file was called, by file name."""
    seen: dict = {}
    real = user_module.UserController._torque_worker    # a file's law runs in its worker process

    def counting(self, arm, t, *args):
        seen.setdefault(Path(self.path).name, []).append(float(t))
        return real(self, arm, t, *args)

    monkeypatch.setattr(user_module.UserController, "_torque_worker", counting)
    return seen


@pytest.fixture
def held_steps(monkeypatch):
    """Counts the steps the compiled held-torque stepper ran."""
    assert twolink._kernels.load("step") is not None
    kern = twolink.sim.fast
    count = [0]
    fn = kern.advance_held

    def wrapped(s, n, tau):
        done = fn(s, n, tau)
        count[0] += done
        return done

    monkeypatch.setattr(kern, "advance_held", wrapped)
    return count


def _pair(body, tmp_path, goal, period=PERIOD, **kwargs):
    """A compiled and a reference simulator, each with a UserController of its own copy of ``body``.

    The copies are ``fast.py`` and ``ref.py`` (so that the ``calls`` fixture tells them apart).
    """
    sims = []
    for name, fast in (("fast", None), ("ref", False)):
        ctrl = UserController(_write(tmp_path / f"{name}.py", body), period=period)
        ctrl.set_goal(**goal)
        sims.append(Simulator(ARM, ctrl, q0=Q0, fast=fast, **kwargs))
    return sims


def _same(fast, ref, where=""):
    fscale = same_state(fast, ref, where)
    cf, cr = fast.controller, ref.controller
    # The goal the law sees next carries the force of the last tick, as the reference's does.
    close(cf.goal.f_contact, cr.goal.f_contact, f"goal.f_contact {where}", fscale)
    error = None if cf.error is None else cf.error.replace("fast.py", "ref.py")
    assert (cf.failed, error, cf.phase) == (cr.failed, cr.error, cr.phase), where


def _drive(fast, ref, script):
    drive(fast, ref, script, _same)


def _goal(target=None, force=None):
    return lambda s: s.controller.set_goal(target=target, force=force, arm=s.arm, t=s.t, q=s.q, qd=s.qd)


def _body(source):
    return PD_EXAMPLE.read_text() if source == "example" else FORCE_LAW


# ------------------------------------------------------------------ free space
@pytest.mark.parametrize("source", ["example", "function"])
def test_free_space_equals_the_reference_and_the_law_runs_once_per_period(source, tmp_path, calls, held_steps):
    fast, ref = _pair(_body(source), tmp_path, dict(target=(1.2, 0.5)))
    _drive(fast, ref, CHUNKS * 4)
    n = ref.steps_taken
    assert n >= 1000                                 # >= 1 s at dt = 1 ms
    assert calls["fast.py"] == calls["ref.py"]       # the same calls, at the same times
    # Once per 4 ms (4 ticks of dt = 1 ms), at t = 0, 4, 8, ... ms: no tick called it twice, none was skipped.
    np.testing.assert_allclose(calls["ref.py"], 4 * ARM_DT * np.arange(-(-n // 4)), rtol=0, atol=1e-12)
    # The law really acted (the tip got there), and the compiled stepper ran nearly all the steps.
    assert np.linalg.norm(ref.arm.fk(ref.q) - np.array([1.2, 0.5])) < 1e-3
    assert held_steps[0] >= 0.99 * n


# ------------------------------------------------------------------ the wall scene's env
@pytest.mark.parametrize("source", ["example", "function"])
def test_wall_contact_equals_the_reference(source, tmp_path, calls, held_steps):
    fast, ref = _pair(_body(source), tmp_path, dict(target=BEYOND, force=(4.0, 0.0)), env=Env(walls=[WALL]))
    peak = [0.0]

    def note(s):
        if s is ref:
            peak[0] = max(peak[0], float(np.linalg.norm(s.f_contact)))

    script = [x for k in CHUNKS * 3 for x in (k, note)]
    script += [_goal(force=(10.0, 0.0))] + CHUNKS + [note]
    script += [_goal(target=(0.9, 0.4))] + CHUNKS + [_goal(target=BEYOND)] + CHUNKS * 2 + [note]
    _drive(fast, ref, script)
    assert ref.steps_taken >= 1000
    assert peak[0] > 1.0                             # it did press on the wall (N)
    assert calls["fast.py"] == calls["ref.py"]
    assert held_steps[0] >= 0.95 * ref.steps_taken


def test_saturation_live_limits_and_a_slower_control_period(tmp_path, calls, held_steps):
    # control_dt = 2 dt with a 4 ms period: the law at every other tick; limits that clip and change live.
    fast, ref = _pair(FORCE_LAW, tmp_path, dict(target=(-0.4, 1.1)), control_dt=2e-3, torque_limits=(12.0, 4.0),
                      integrator="semi-implicit-euler")
    sat = [False]

    def note(s):
        sat[0] |= s is ref and bool(np.any(s.saturated))

    def limits(value):
        return lambda s: setattr(s, "torque_limits", value)

    script = [x for k in CHUNKS * 2 for x in (k, note)]
    script += [limits((30.0, 6.0))] + CHUNKS + [limits(None)] + CHUNKS + [limits(5.0)] + CHUNKS * 2 + [note]
    _drive(fast, ref, script)
    assert sat[0]                                    # the limits did clip
    assert calls["fast.py"] == calls["ref.py"]
    assert held_steps[0] >= 0.9 * ref.steps_taken


def test_a_period_off_the_step_grid_and_parameter_edits(tmp_path, calls):
    fast, ref = _pair(FORCE_LAW, tmp_path, dict(target=(1.0, 0.8)), period=0.0035)

    def kp(value):
        return lambda s: s.controller.set_param("kp", value)

    _drive(fast, ref, CHUNKS * 2 + [kp(400.0)] + CHUNKS + [kp(60.0), 1, 1] + CHUNKS)
    assert calls["fast.py"] == calls["ref.py"]
    # 3.5 ms held on a 1 ms grid: the law is due at every 4th tick, and right after a parameter edit.
    gaps = np.round(np.diff(calls["ref.py"]) / ARM_DT).astype(int)
    assert set(gaps.tolist()) <= {1, 2, 3, 4} and np.mean(gaps == 4) > 0.95


# ------------------------------------------------------------------ failures, reload, divergence
def test_a_failing_law_falls_back_to_the_safe_hold_as_before(tmp_path, held_steps):
    body = FORCE_LAW + """
    def torque(t, q, qd, goal, arm, _inner=torque):
        if t > 0.3:
            raise RuntimeError("lost the plot")
        return _inner(t, q, qd, goal, arm)
    """
    fast, ref = _pair(body, tmp_path, dict(target=(1.2, 0.5)))
    _drive(fast, ref, CHUNKS * 2)
    for s in (fast, ref):
        assert s.controller.failed and "lost the plot" in s.controller.error
        assert f"{'fast' if s is fast else 'ref'}.py" in s.controller.error
    before = held_steps[0]
    _drive(fast, ref, CHUNKS * 2)
    # The safe hold computes at every tick, in the reference loop; it damps the arm to rest.
    assert held_steps[0] == before
    assert np.max(np.abs(ref.qd)) < 0.05


def test_a_nan_torque_and_a_reload_that_fixes_it(tmp_path):
    fast, ref = _pair(FORCE_LAW, tmp_path, dict(target=(1.2, 0.5)))
    _drive(fast, ref, CHUNKS)

    def save(body):
        def edit(s):
            _write(tmp_path / f"{'fast' if s is fast else 'ref'}.py", body)
            assert s.controller.reload(wait=60) is True
        return edit

    _drive(fast, ref, [save(FORCE_LAW.replace("return (", "return float('nan') * ("))] + CHUNKS)
    assert fast.controller.failed and "not finite" in fast.controller.error
    _drive(fast, ref, [save(FORCE_LAW.replace("150.0", "300.0"))] + CHUNKS * 2)
    assert not fast.controller.failed and fast.controller.reloads == 2


def test_a_diverging_law_raises_at_the_same_step(tmp_path):
    body = """
        def torque(t, q, qd, goal, arm):
            return (0.0, 0.0) if t < 0.05 else (1e9, -1e9)
    """
    fast, ref = _pair(body, tmp_path, dict(target=(1.2, 0.5)))
    errors = []
    for s in (fast, ref):
        with pytest.raises(SimulationError) as info:
            for _ in range(20):
                s.step(10)
        errors.append((info.value.t, str(info.value)))
    assert errors[0] == errors[1]
    _same(fast, ref, "after the divergence")


def test_simulate_with_your_controller_equals_the_reference(tmp_path):
    res = []
    for name, fast in (("fast", None), ("ref", False)):
        ctrl = UserController(_write(tmp_path / f"{name}.py", FORCE_LAW), period=PERIOD)
        ctrl.set_goal(target=BEYOND, force=(3.0, 0.0))
        res.append(simulate(ARM, ctrl, q0=Q0, duration=1.0, env=Env(walls=[WALL]), fast=fast))
    a, b = res
    for name in ("q", "qd", "tau"):
        close(getattr(a, name), getattr(b, name), name)
    close(a.f_contact, b.f_contact, "f_contact", WALL.stiffness * ARM.reach[1])
    np.testing.assert_array_equal(a.saturated, b.saturated)
    assert np.max(np.linalg.norm(b.f_contact, axis=-1)) > 1.0


def test_no_period_and_friction_walls_stay_on_the_reference_loop(tmp_path, held_steps):
    fast, ref = _pair(FORCE_LAW, tmp_path, dict(target=(1.2, 0.5)), period=None)
    _drive(fast, ref, CHUNKS)
    assert held_steps[0] == 0                        # no torque is ever held: every tick calls the law
    rough = Env(walls=[Wall((1.3, -0.5), (1.3, 1.0), friction=0.3)])
    fast, ref = _pair(FORCE_LAW, tmp_path, dict(target=BEYOND), env=rough)
    _drive(fast, ref, CHUNKS)
    assert held_steps[0] == 0                        # declined: with friction the reference picks the substeps
