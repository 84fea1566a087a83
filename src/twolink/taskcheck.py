"""``twolink check --task``: the exercises of Tasks 1-4 graded by what they achieve.

A controller exercise is a function ``torque(t, q, qd, goal, arm)`` (the function
form of docs/your-code.md), run through :class:`~twolink.control.UserController`
(a file's law in a worker process) and simulated; Task 4's exercise is a
function ``reachable(p, arm, limits)``. Each check (a row of the same
:class:`~twolink.check.Report` as ``twolink check``) is a measured outcome:

=========  ============  ===================================================================
task       check         passes when
=========  ============  ===================================================================
follow     reach         from q0 = (0, pi/2) the tip ends within 5 mm of (1.2, 0.5) at 1.5 s,
                         joints slower than 0.05 rad/s
follow     retarget      the target moves to (0.4, 1.1) at 0.5 s, mid-motion: the tip ends
                         within 5 mm of it at 3 s, joints slower than 0.05 rad/s
wall       force         pushing on the wall x = 1.2 with goal.force = (15, 0) N from (1.2, 0.3):
                         the normal force at 1.5 s is within 2 % of 15 N
wall       still         and the joints are slower than 1e-3 rad/s, the tip within 1 cm of (1.2, 0.3)
spring     rest          released at (1.1, 0.45) with k = 600 N/m, b = 20 N s/m: the tip is within
                         1 mm of the rest point (0.9, 0.6) at 1.5 s, slower than 0.01 m/s
spring     spring        its path stays within 1 mm of twolink's Impedance with the same k, b
workspace  membership    agrees with twolink.workspace.contains on 3000 seeded random points
                         (the mini-project's limits)
workspace  limits        and on 1000 more for each of 3 other seeded joint boxes
=========  ============  ===================================================================

The scenes are the tutorials' (docs/tutorials/task1-4). A controller may use the
arm's model (``arm.inverse_dynamics``, ...); ``reachable`` may not call
``twolink.workspace`` (it is the answer) unless a rubric allows it.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from .arm import Arm
from .check import CallFailed as _Bad
from .check import CallTimeout as _Timeout
from .check import NotWritten as _Todo
from .check import Report, Row, Rubric
from .check import Session as _Session
from .env import Env, Wall
from .usercode import UserCodeError

__all__ = ["TASKS", "Task", "check_task"]

ARM = dict(l1=1.0, l2=0.7, m1=1.0, m2=1.0)


@dataclasses.dataclass(frozen=True)
class Task:
    name: str
    rows: tuple
    law: str          # the function the exercise writes
    criteria: str


TASKS = {
    "follow": Task("follow", ("reach", "retarget"), "torque",
                   "Task 1: reach (1.2, 0.5) from q0 = (0, pi/2) within 5 mm by 1.5 s, at rest; retarget to "
                   "(0.4, 1.1) at 0.5 s and be within 5 mm of it by 3 s, at rest (joints < 0.05 rad/s)."),
    "wall": Task("wall", ("force", "still"), "torque",
                 "Task 2: from (1.2, 0.3) on the wall x = 1.2, push with goal.force = (15, 0) N: the normal "
                 "force at 1.5 s within 2 % of 15 N; joints < 1e-3 rad/s and the tip within 1 cm of (1.2, 0.3)."),
    "spring": Task("spring", ("rest", "spring"), "torque",
                   "Task 3: released at (1.1, 0.45), k = 600 N/m, b = 20 N s/m, rest (0.9, 0.6): within 1 mm of "
                   "rest at 1.5 s, slower than 0.01 m/s; the path within 1 mm of twolink's Impedance."),
    "workspace": Task("workspace", ("membership", "limits"), "reachable",
                      "Task 4: reachable(p, arm, limits) agrees with twolink.workspace.contains on 3000 seeded "
                      "random points (the mini-project's limits) and on 1000 for each of 3 other joint boxes."),
}


def _row(name, ok, measured, feedback):
    return Row(name, "pass" if ok else "fail", measured, message=None if ok else feedback)


# ------------------------------------------------------------------ controllers
def _controller(source, params=None, on_output=None):
    from .control.user import UserController

    ctrl = UserController(source, on_output=on_output)
    for key, value in (params or {}).items():   # the task's values for the sliders the law declares
        if key in ctrl.specs:
            ctrl.set_param(key, value)
    return ctrl


def _failed(ctrl, name):
    if ctrl.failed or ctrl.error:
        status = "timeout" if "did not return within" in str(ctrl.error) else "error"
        if "NotImplementedError" in str(ctrl.error):
            return Row(name, "todo", message="not written yet (it raises NotImplementedError)")
        return Row(name, status, message=str(ctrl.error))
    return None


def _run(arm, ctrl, q0, until, env=None, events=()):
    """Simulate to ``until`` s; ``events`` are (time, callable(sim)) applied on the way."""
    from .sim import Simulator

    sim = Simulator(arm, ctrl, q0=q0, env=env)
    ctrl.reset(arm, 0.0, sim.q, sim.qd)
    for t_event, fn in list(events) + [(until, None)]:
        n = int(round((t_event - sim.t) / sim.dt))
        if n > 0:
            sim.step(n)
        if fn is not None:
            fn(sim)
    return sim


def _follow(source, on_output, wanted=("reach", "retarget")):
    arm = Arm(**ARM)
    q0, target, moved = np.array([0.0, math.pi / 2]), np.array([1.2, 0.5]), np.array([0.4, 1.1])
    rows = []
    for name, goal_end, until, events in (
            ("reach", target, 1.5, ()),
            ("retarget", moved, 3.0, ())):
        if name not in wanted:
            continue
        ctrl = _controller(source, on_output=on_output)
        ctrl.set_goal(target=target)
        if name == "retarget":
            events = ((0.5, lambda sim, ctrl=ctrl: ctrl.set_goal(target=moved, arm=arm, t=sim.t, q=sim.q,
                                                                 qd=sim.qd)),)
        sim = _run(arm, ctrl, q0, until, events=events)
        bad = _failed(ctrl, name)
        ctrl.close()
        if bad:
            rows.append(bad)
            continue
        tip = arm.fk(sim.q)
        dist, speed = float(np.linalg.norm(tip - goal_end)), float(np.max(np.abs(sim.qd)))
        ok = dist <= 5e-3 and speed <= 0.05 and np.all(np.isfinite(tip))
        row = _row(name, ok, dist, f"at t = {until:g} s the tip is at {np.round(tip, 4).tolist()}, "
                   f"{dist * 1000:.1f} mm from the target {goal_end.tolist()} (allowed 5 mm), joints at "
                   f"{speed:.3g} rad/s (allowed 0.05)" + (
                       "; the target moved at 0.5 s: does your law read goal.target at every call, and replan "
                       "from the current state when it changes?" if name == "retarget" else ""))
        rows.append(row)
    return rows


def _wall(source, on_output):
    arm = Arm(**ARM)
    point, F = np.array([1.2, 0.3]), 15.0
    ctrl = _controller(source, on_output=on_output)
    ctrl.set_goal(target=point, force=(F, 0.0))
    sim = _run(arm, ctrl, arm.ik(point), 1.5, env=Env([Wall((1.2, -1.0), (1.2, 1.0))]))
    bad = _failed(ctrl, "force")
    ctrl.close()
    if bad:
        return [bad, dataclasses.replace(bad, name="still")]
    f = np.asarray(sim.snapshot().f_contact, dtype=float)
    normal = abs(float(f[0]))
    speed = float(np.max(np.abs(sim.qd)))
    tip = arm.fk(sim.q)
    drift = float(np.linalg.norm(tip - point))
    return [_row("force", abs(normal - F) <= 0.02 * F, normal,
                 f"the normal force at 1.5 s is {normal:.3f} N, wanted {F:g} N within 2 % "
                 f"({100 * (normal - F) / F:+.1f} %): push with J^T goal.force, and add G(q)"),
            _row("still", speed <= 1e-3 and drift <= 0.01, speed,
                 f"at 1.5 s the joints move at {speed:.3g} rad/s (allowed 1e-3) and the tip is {drift * 1000:.1f} "
                 "mm from where it started (allowed 10): damp the tip's velocity (- b J qd)")]


def _spring(source, on_output):
    from .control import Impedance
    from .sim import simulate

    arm = Arm(**ARM)
    rest, start = np.array([0.9, 0.6]), np.array([1.1, 0.45])
    ctrl = _controller(source, params={"k": 600.0, "b": 20.0}, on_output=on_output)
    ctrl.set_goal(target=rest)
    mine = simulate(arm, ctrl, q0=arm.ik(start), duration=1.5)
    bad = _failed(ctrl, "rest")
    ctrl.close()
    if bad:
        return [bad, dataclasses.replace(bad, name="spring")]
    ref = simulate(arm, Impedance(k=600.0, b=20.0, rest=rest), q0=arm.ik(start), duration=1.5)
    dist = float(np.linalg.norm(mine.ee[-1] - rest))
    v = float(np.linalg.norm(arm.ee_velocity(mine.q[-1], mine.qd[-1])))
    gap = np.linalg.norm(mine.ee - ref.ee, axis=-1)
    k = int(np.argmax(gap))
    return [_row("rest", dist <= 1e-3 and v <= 0.01, dist,
                 f"at 1.5 s the tip is {dist * 1000:.2f} mm from rest (allowed 1 mm), moving at {v:.3g} m/s "
                 "(allowed 0.01): the spring pulls towards goal.target with goal.params['k']"),
            _row("spring", float(gap[k]) <= 1e-3, float(gap[k]),
                 f"at t = {mine.t[k]:.3f} s the tip is at {np.round(mine.ee[k], 4).tolist()}, Impedance's at "
                 f"{np.round(ref.ee[k], 4).tolist()} ({gap[k] * 1000:.1f} mm apart, allowed 1 mm): "
                 "tau = J^T (k (x0 - x) - b v) + G(q), with k and b from goal.params")]


# ------------------------------------------------------------------ workspace
def _workspace(source, rubric, on_output):
    from . import workspace
    from .check import Remote as _Remote
    from .check import call_function as _call

    arm = Arm(**ARM)
    session = None
    if isinstance(source, (str, Path)):
        session = _Session(source, None, on_output, functions=("reachable",))
        info = session.start()
        if "reachable" not in (info.get("functions") or ()):
            session.close()
            raise UserCodeError(f"{source} defines no function reachable(p, arm, limits)")
        fn = _Remote(session, "reachable", ())
    else:
        fn = source
    rng = np.random.default_rng(7)
    base = workspace.JointLimits.mini_project()
    boxes = [("membership", base, 3000)]
    for _ in range(3):
        lo = rng.uniform(-math.pi, math.pi, 2)
        span = rng.uniform(0.5, 2.5, 2)
        boxes.append(("limits", dataclasses.replace(base, q1=(float(lo[0]), float(lo[0] + span[0])),
                                                    q2=(float(lo[1]), float(lo[1] + span[1]))), 1000))
    rows = {}
    try:
        for name, limits, n in boxes:
            if name in rows and rows[name].status != "pass":
                continue
            (x_lo, x_hi), (y_lo, y_hi) = workspace.boundary(arm, limits).bounds
            pts = rng.uniform([x_lo - 0.2, y_lo - 0.2], [x_hi + 0.2, y_hi + 0.2], size=(n, 2))
            want = workspace.contains(arm, pts, limits)
            allowed = rubric.allows(name)
            wrong = None
            try:
                for i, p in enumerate(pts):
                    got, calls = _call(fn, "reachable", [np.array(p), arm, limits], (), None)
                    banned = [c for c in calls if not allowed(c)]
                    if banned:
                        raise _Forbidden(banned)
                    if bool(got) != bool(want[i]):
                        wrong = i
                        break
            except _Forbidden as exc:
                rows[name] = Row(name, "forbidden", forbidden=exc.calls, message=(
                    f"reachable calls twolink's own {', '.join(exc.calls)}: decide it yourself from the two "
                    "inverse kinematics solutions"))
                continue
            except _Todo:
                rows[name] = Row(name, "todo", message="not written yet (it raises NotImplementedError)")
                continue
            except _Bad as exc:
                rows[name] = Row(name, "timeout" if isinstance(exc, _Timeout) else "error", message=str(exc))
                continue
            if wrong is None:
                rows.setdefault(name, Row(name, "pass", 0.0))
            else:
                p = pts[wrong]
                rows[name] = Row(name, "fail", 1.0, worst={"p": p.tolist(), "q1": list(limits.q1),
                                                           "q2": list(limits.q2)},
                                 message=(f"reachable({np.round(p, 4).tolist()}) with q1 in "
                                          f"{np.round(limits.q1, 4).tolist()}, q2 in {np.round(limits.q2, 4).tolist()} "
                                          f"({limits.convention} angles) is {not want[wrong]}; it is "
                                          f"{'inside' if want[wrong] else 'outside'} the workspace (check both "
                                          "elbow branches, and angles modulo 2 pi)"))
    finally:
        if session is not None:
            session.close()
    return [rows[n] for n in ("membership", "limits")], (session.lines if session is not None else [])


class _Forbidden(Exception):
    def __init__(self, calls):
        super().__init__(calls)
        self.calls = calls


def check_task(task: str, source, *, rubric=None, on_output=None, checks=None) -> Report:
    """Grade the exercise of a task (``twolink check --task``).

    Parameters
    ----------
    task : {"follow", "wall", "spring", "workspace"}
    source : str, Path or callable
        A file (``FILE.py`` or ``FILE.py:NAME``; run in a worker process) or the function itself:
        ``torque(t, q, qd, goal, arm)``, or for ``workspace`` ``reachable(p, arm, limits)``.
    rubric : Rubric or path, optional
        Points, required checks and allowed twolink calls (default: a point a check, all required).
    on_output : callable, optional
        Called with each line the file prints.
    checks : sequence of str, optional
        Only these of the task's checks (a notebook's exercise that covers one of them).

    Returns
    -------
    twolink.check.Report
    """
    if task not in TASKS:
        raise ValueError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    spec = TASKS[task]
    if checks is not None:
        bad = [c for c in checks if c not in spec.rows]
        if bad or not checks:
            raise ValueError(f"checks must be some of {', '.join(spec.rows)} (task {task}), got {list(checks)!r}")
        spec = dataclasses.replace(spec, rows=tuple(c for c in spec.rows if c in checks))
    if rubric is None:
        rubric = Rubric.default(spec.rows)
    elif not isinstance(rubric, Rubric):
        rubric = Rubric.load(rubric, spec.rows, task)
    if isinstance(source, dict):
        source = source.get(spec.law) or next((v for v in source.values() if callable(v)), None)
    if not (isinstance(source, (str, Path)) or callable(source)):
        raise ValueError(f"source must be a file or a function, got {type(source).__name__}")
    output = []
    lines = []
    if on_output is None:
        on_output = lines.append
    if task == "workspace":
        rows, output = _workspace(source, rubric, on_output)
    else:
        run = {"follow": lambda: _follow(source, on_output, spec.rows), "wall": lambda: _wall(source, on_output),
               "spring": lambda: _spring(source, on_output)}[task]
        rows = run()
        output = lines
    rows = [r for r in rows if r.name in spec.rows]
    rubric.apply(rows)
    label = str(source) if isinstance(source, (str, Path)) else getattr(source, "__name__", "<function>")
    return Report(label, None, 0, 1, 0.0, rows, list(output)[-200:], task=task, rubric=rubric.path,
                  criteria=spec.criteria)
