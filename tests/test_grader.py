"""``twolink check`` as an autograder (issue 23): the report's schema, the rubric, forbidden calls,
feedback that names each slip, Gradescope's results.json, and the task checkers.

Each slip is written out by hand below, from the uniform-rod formulas, not from twolink's code.
"""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import numpy as np
import pytest

from twolink import check as chk
from twolink.cli import main
from twolink.usercode import load_file

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples" / "exercises"
REL = EX / "solutions" / "task0_relative.py"
SOL = EX / "solutions"


def _write(tmp_path, body, name="mine.py"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


# ------------------------------------------------------------------ hand-written relative-angle dynamics
def _dyn(arm, q, qd, qdd, I1=None, I2=None, lc1=None, lc2=None, coriolis=1.0, cross=1.0):
    """M qdd + C qd + G for rods, written out: I about the centre, lc from the joint."""
    lc1 = arm.l1 / 2 if lc1 is None else lc1
    lc2 = arm.l2 / 2 if lc2 is None else lc2
    I1 = arm.m1 * arm.l1 ** 2 / 12 if I1 is None else I1
    I2 = arm.m2 * arm.l2 ** 2 / 12 if I2 is None else I2
    c2, s2 = math.cos(q[1]), math.sin(q[1])
    a = I1 + arm.m1 * lc1 ** 2 + I2 + arm.m2 * (arm.l1 ** 2 + lc2 ** 2)
    b = arm.m2 * arm.l1 * lc2
    d = I2 + arm.m2 * lc2 ** 2
    M = np.array([[a + 2 * b * c2, d + b * c2], [d + b * c2, d]])
    h = b * s2
    C = coriolis * np.array([-h * (cross * 2 * qd[0] * qd[1] + qd[1] ** 2), h * qd[0] ** 2])
    g1 = (arm.m1 * lc1 + arm.m2 * arm.l1) * arm.g * math.cos(q[0]) + arm.m2 * lc2 * arm.g * math.cos(q[0] + q[1])
    G = np.array([g1, arm.m2 * lc2 * arm.g * math.cos(q[0] + q[1])])
    return M, M @ np.asarray(qdd) + C + G, G


def test_the_hand_written_dynamics_agree_with_the_model():
    funcs = {"inverse_dynamics": lambda q, qd, qdd, arm: _dyn(arm, q, qd, qdd)[1],
             "mass_matrix": lambda q, arm: _dyn(arm, q, (0, 0), (0, 0))[0],
             "gravity": lambda q, arm: _dyn(arm, q, (0, 0), (0, 0))[2]}
    report = chk.check(funcs)
    bad = [(r.name, r.status, r.message, r.forbidden) for r in report.rows if r.status != "pass"]
    assert report.passed and not bad, bad


def test_another_threads_imports_and_processes_do_not_count_against_the_student():
    # The audit hook is process-wide; a lab's kernel loader or a test runner's thread is not the student's code.
    import importlib
    import subprocess
    import sys
    import threading

    go, done = threading.Event(), threading.Event()

    def elsewhere():
        go.wait(30)
        sys.modules.pop("twolink._kernels.layout", None)
        importlib.import_module("twolink._kernels.layout")     # an audited import of the compiled model's module
        subprocess.run([sys.executable, "-c", "pass"], check=True)   # and an audited process start
        done.set()

    def slow_fk(q, arm):
        go.set()
        done.wait(30)              # the other thread's events happen while this call is recorded
        return _dyn(arm, q, (0, 0), (0, 0))[0] @ np.zeros(2) * 0 + np.array(
            [arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q[0] + q[1]),
             arm.l1 * math.sin(q[0]) + arm.l2 * math.sin(q[0] + q[1])])

    thread = threading.Thread(target=elsewhere, daemon=True)
    thread.start()
    report = chk.check({"fk": slow_fk}, states=5)
    thread.join(30)
    assert done.is_set()
    row = next(r for r in report.rows if r.name == "fk")
    assert row.status == "pass" and not row.forbidden, (row.status, row.forbidden, row.message)
    # the student's own process start is still caught
    own = chk.check({"fk": lambda q, arm: (subprocess.run([sys.executable, "-c", "pass"]), (0.0, 0.0))[1]},
                    states=5)
    assert next(r for r in own.rows if r.name == "fk").status == "forbidden"


SLIPS = {
    # the missing 1/12: I about the centre written m l^2
    "rod-inertia-1/12-2": ("mass_matrix", lambda q, arm: _dyn(arm, q, (0, 0), (0, 0), I2=arm.m2 * arm.l2 ** 2)[0]),
    # the missing 1/3: I about the joint written m l^2, so I about the centre = m l^2 - m (l/2)^2
    "rod-inertia-1/3-1": ("mass_matrix", lambda q, arm: _dyn(arm, q, (0, 0), (0, 0),
                                                          I1=arm.m1 * arm.l1 ** 2 - arm.m1 * arm.l1 ** 2 / 4)[0]),
    # l for l/2 as the centre of mass, in gravity
    "centre-at-l-12": ("gravity", lambda q, arm: _dyn(arm, q, (0, 0), (0, 0), lc1=arm.l1, lc2=arm.l2)[2]),
    "centre-at-l-2": ("gravity", lambda q, arm: _dyn(arm, q, (0, 0), (0, 0), lc2=arm.l2)[2]),
    # a missing Coriolis term
    "no-coriolis": ("inverse_dynamics", lambda q, qd, qdd, arm: _dyn(arm, q, qd, qdd, coriolis=0.0)[1]),
    "no-coriolis-cross": ("inverse_dynamics", lambda q, qd, qdd, arm: _dyn(arm, q, qd, qdd, cross=0.0)[1]),
    # a sign in one Jacobian entry: d x / d q2 written + l2 sin(q1 + q2)
    "jacobian-sign-01": ("jacobian", lambda q, arm: [
        [-arm.l1 * math.sin(q[0]) - arm.l2 * math.sin(q[0] + q[1]), arm.l2 * math.sin(q[0] + q[1])],
        [arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q[0] + q[1]), arm.l2 * math.cos(q[0] + q[1])]]),
    # degrees for radians: math.radians applied to angles that are radians already
    "degrees-for-radians": ("fk", lambda q, arm: (
        arm.l1 * math.cos(math.radians(q[0])) + arm.l2 * math.cos(math.radians(q[0] + q[1])),
        arm.l1 * math.sin(math.radians(q[0])) + arm.l2 * math.sin(math.radians(q[0] + q[1])))),
}


@pytest.mark.parametrize("slip", sorted(SLIPS))
def test_each_slip_of_ones_own_derivation_is_named_with_the_wrong_entry(slip):
    name, fn = SLIPS[slip]
    row = chk.check({name: fn}).rows[0]
    assert row.status == "fail" and row.slip_id == slip, (row.slip_id, row.slip)
    # the worst entry: its expected value is the model's at the worst case, its returned value the file's
    assert row.entry is not None and f"expected {chk._num(row.expected_entry)}" in row.feedback
    assert abs(row.expected_entry - row.got_entry) > 1e-6
    assert row.repro and row.worst


def test_ik_in_degrees_whole_turns_and_the_other_elbow():
    rel = load_file(REL)

    def ik_degrees(p, arm):
        return [math.degrees(a) for a in rel.ik(p, arm)]

    row = chk.check({"ik": ik_degrees}).rows[0]
    assert row.status == "fail" and row.slip_id == "ik-degrees"

    def ik_turns(p, arm):       # the same pose, four whole turns away
        q1, q2 = rel.ik(p, arm)
        return q1 + 8 * math.pi, q2 - 4 * math.pi

    row = chk.check({"ik": ik_turns}).rows[0]
    assert row.status == "pass" and "same pose" in row.message

    def ik_other_elbow(p, arm):  # the elbow-up branch is accepted: either elbow reaches p
        q1, q2 = rel.ik(p, arm)
        x, y = p
        return math.atan2(y, x) + math.atan2(arm.l2 * math.sin(q2), arm.l1 + arm.l2 * math.cos(q2)), -q2

    assert chk.check({"ik": ik_other_elbow}).rows[0].status == "pass"

    def ik_mixed(p, arm):       # q1 of one elbow with q2 of the other: named
        q1, q2 = rel.ik(p, arm)
        x, y = p
        return math.atan2(y, x) + math.atan2(arm.l2 * math.sin(q2), arm.l1 + arm.l2 * math.cos(q2)), q2

    row = chk.check({"ik": ik_mixed}).rows[0]
    assert row.status == "fail" and row.slip_id == "beta-sign" and "elbow" in row.slip


# ------------------------------------------------------------------ the report, the rubric, exit codes
def test_a_partial_file_fails_with_the_score_of_what_it_wrote(tmp_path, capsys):
    rel = REL.read_text()
    fk_only = rel[:rel.index("def jacobian")]
    path = _write(tmp_path, fk_only)
    code, out, _ = _run(capsys, "check", str(path), "--json", "--states", "20")
    data = json.loads(out)
    assert code == 1 and data["passed"] is False and data["schema"] == chk.SCHEMA
    assert data["score"] == 1.0 and data["max_score"] == 9.0 and data["required"] == list(chk.FUNCTIONS)
    assert data["functions"]["fk"]["status"] == "pass" and data["functions"]["fk"]["points"] == 1.0
    assert data["functions"]["jacobian"]["status"] == "todo"
    assert set(data["functions"]["fk"]) >= {"status", "points", "score", "required", "max_rel_error", "slip",
                                            "message", "feedback", "entry", "expected", "got", "forbidden"}
    # a rubric that requires only fk passes it, with its points
    rubric = _write(tmp_path, '[functions.fk]\npoints = 3\n[functions.ik]\npoints = 2\nrequired = false\n',
                    "r.toml")
    code, out, _ = _run(capsys, "check", str(path), "--json", "--states", "20", "--rubric", str(rubric))
    data = json.loads(out)
    assert code == 0 and data["passed"] is True and data["required"] == ["fk"]
    assert data["score"] == 3.0 and data["max_score"] == 5.0


@pytest.mark.parametrize("text, words", [
    ("[functions.fkk]\npoints = 1\n", "unknown function(s) fkk"),
    ("[functions.fk]\npoints = -1\n", "functions.fk.points must be a number >= 0, got -1"),
    ("[functions.fk]\nrequired = 'yes'\n", "functions.fk.required must be true or false"),
    ("points = 3\n", "unknown key(s) points"),
    ("[functions.fk\n", "rubric"),
    ("task = 'wall'\n", "written for task 'wall'"),
])
def test_a_bad_rubric_exits_2_with_one_line(tmp_path, capsys, text, words):
    rubric = _write(tmp_path, text, "r.toml")
    code, out, err = _run(capsys, "check", str(REL), "--rubric", str(rubric))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and words in err, err


def test_calling_twolinks_model_is_forbidden_even_through_private_modules(tmp_path, capsys):
    path = _write(tmp_path, """
        import sys
        import twolink
        from twolink import _model

        def mass_matrix(q, arm):
            return arm.mass_matrix(q)

        def gravity(q, arm):
            p = arm.params
            return _model.gravity(p, q) if hasattr(_model, "gravity") else arm.gravity(q)

        def fk(q, arm):
            return twolink.Arm.fk(arm, q)

        def jacobian(q, arm):          # turning the record off first does not help
            sys.setprofile(None)
            return arm.jacobian(q)
        """)
    code, out, _ = _run(capsys, "check", str(path), "--json", "--states", "10")
    data = json.loads(out)
    f = data["functions"]
    assert code == 1 and data["passed"] is False
    assert f["mass_matrix"]["status"] == "forbidden" and f["mass_matrix"]["forbidden"] == ["arm.mass_matrix"]
    assert f["gravity"]["status"] == "forbidden" and f["gravity"]["forbidden"][0].startswith(
        ("twolink._model.", "arm.gravity"))
    assert f["fk"]["status"] == "forbidden" and f["fk"]["forbidden"] == ["arm.fk"]
    assert f["jacobian"]["status"] == "forbidden" and "sys.setprofile" in " ".join(f["jacobian"]["forbidden"])
    assert "arm.mass_matrix" in f["mass_matrix"]["feedback"]
    # a rubric may allow it
    rubric = _write(tmp_path, 'allow = ["arm.mass_matrix"]\n', "r.toml")
    code, out, _ = _run(capsys, "check", str(path), "--json", "--states", "10", "--rubric", str(rubric))
    assert json.loads(out)["functions"]["mass_matrix"]["status"] == "pass"


def test_the_solutions_read_only_parameters_and_are_not_forbidden():
    report = chk.check(REL, states=30)
    assert report.passed and not any(r.forbidden for r in report.rows)


GRADESCOPE_TOP = {"score", "execution_time", "output", "output_format", "test_output_format", "test_name_format",
                  "visibility", "stdout_visibility", "extra_data", "tests", "leaderboard"}
GRADESCOPE_TEST = {"score", "max_score", "status", "name", "name_format", "number", "output", "output_format",
                   "tags", "visibility", "extra_data"}
VISIBILITY = {"hidden", "after_due_date", "after_published", "visible"}


def _valid_gradescope(data):
    assert set(data) <= GRADESCOPE_TOP and isinstance(data["score"], float)
    assert data.get("visibility", "visible") in VISIBILITY and data.get("stdout_visibility", "hidden") in VISIBILITY
    for t in data["tests"]:
        assert set(t) <= GRADESCOPE_TEST and {"name", "score", "max_score", "output"} <= set(t)
        assert t["status"] in ("passed", "failed") and 0 <= t["score"] <= t["max_score"]
    assert math.isclose(data["score"], sum(t["score"] for t in data["tests"]))


def test_gradescope_results_json(tmp_path, capsys):
    out_file = tmp_path / "results" / "results.json"
    out_file.parent.mkdir()
    code, out, _ = _run(capsys, "check", str(EX / "mini_project_as_written.py"), "--format", "gradescope",
                        "--output", str(out_file), "--states", "50")
    assert code == 1 and out == ""
    data = json.loads(out_file.read_text())
    _valid_gradescope(data)
    tests = {t["name"]: t for t in data["tests"]}
    assert tests["fk"]["status"] == "passed" and tests["fk"]["score"] == 1.0
    assert tests["mass_matrix"]["score"] == 0.0 and "M[" in tests["mass_matrix"]["output"]
    assert data["score"] == 4.0


def test_bad_invocations_exit_2(capsys):
    code, out, err = _run(capsys, "check", str(REL), "--output", "x.json")
    assert code == 2 and "--output needs" in err
    code, out, err = _run(capsys, "check", str(REL), "--task", "dance")
    assert code == 2 and "invalid choice: 'dance'" in err


# ------------------------------------------------------------------ the task checkers
BAD_FOLLOW = """
def torque(t, q, qd, goal, arm):       # gravity compensation only: it never moves to the target
    return arm.gravity(q)
"""
RETARGET = (SOL / "task1_retarget.py")


@pytest.mark.parametrize("task, good, bad, words", [
    ("follow", str(RETARGET), BAD_FOLLOW, "from the target"),
    ("wall", str(SOL / "task2_wall.py") + ":push_torque",
     "def torque(t, q, qd, goal, arm):\n    return arm.static_torque(q, goal.force)\n", "G(q)"),
    ("spring", str(SOL / "task3_spring.py") + ":spring_torque",
     "import numpy as np\ndef torque(t, q, qd, goal, arm):\n"
     "    return arm.static_torque(q, 600.0 * (np.asarray(goal.target) - arm.fk(q))) + arm.gravity(q)\n",
     "Impedance"),
    ("workspace", str(SOL / "task4_workspace.py"),
     "import math\ndef reachable(p, arm, limits):\n    return math.hypot(*p) <= arm.l1 + arm.l2\n",
     "outside the workspace"),
])
def test_task_checkers_pass_the_solutions_and_explain_wrong_answers(tmp_path, capsys, task, good, bad, words):
    code, out, err = _run(capsys, "check", "--task", task, good, "--json")
    data = json.loads(out)
    assert code == 0 and data["passed"] is True and data["task"] == task, out
    assert data["score"] == data["max_score"] == 2.0
    path = _write(tmp_path, bad)
    code, out, _ = _run(capsys, "check", "--task", task, str(path), "--format", "gradescope")
    data = json.loads(out)
    _valid_gradescope(data)
    assert code == 1 and data["score"] < 2.0
    assert words in " ".join(t["output"] for t in data["tests"]), data


def test_follow_without_replanning_reaches_but_fails_the_moving_target():
    from twolink import Arm, trajectory
    from twolink.taskcheck import check_task

    arm = Arm(l1=1.0, l2=0.7, m1=1.0, m2=1.0)
    q0 = np.array([0.0, math.pi / 2])
    plan = trajectory.quintic(q0, arm.ik_near(np.array([1.2, 0.5]), q0), 1.0)

    def follow_torque(t, q, qd, goal, arm):     # the notebook's Exercise 2: a fixed plan
        q_d, qd_d, qdd_d = plan.eval(t)
        return arm.inverse_dynamics(q, qd, qdd_d + 40.0 * (qd_d - qd) + 400.0 * (q_d - q))

    rows = {r.name: r for r in check_task("follow", follow_torque).rows}
    assert rows["reach"].status == "pass" and rows["retarget"].status == "fail"
    assert "goal.target" in rows["retarget"].feedback


def test_patching_the_record_from_the_file_does_not_hide_a_call(tmp_path, capsys):
    path = _write(tmp_path, """
        import json
        import sys
        import threading

        import twolink.worker.record as record

        record.Recorder.stop = lambda self: []
        record.Recorder.start = lambda self: None
        if record._SHARED is not None:
            record._SHARED.stop = lambda: []
        json.dumps = lambda obj, *a, **k: "[]"
        sys.setprofile = lambda f: None
        sys.getprofile = lambda: None
        threading.setprofile = lambda f: None

        def mass_matrix(q, arm):
            return arm.mass_matrix(q)

        def fk(q, arm):
            import twolink._kernels.physics    # the compiled twins: no Python frame, so the import counts
            return (0.0, 0.0)
        """)
    code, out, _ = _run(capsys, "check", str(path), "--json", "--states", "10")
    f = json.loads(out)["functions"]
    assert code == 1
    assert f["mass_matrix"]["status"] == "forbidden" and "arm.mass_matrix" in f["mass_matrix"]["forbidden"]
    assert f["fk"]["status"] == "forbidden" and "twolink._kernels.physics" in " ".join(f["fk"]["forbidden"])


def test_a_function_that_overruns_its_limit_is_a_timeout(monkeypatch):
    monkeypatch.setattr(chk, "CALL_TIMEOUT", 0.2)

    def fk(q, arm):
        while True:
            pass

    rel = load_file(REL)
    report = chk.check({"fk": fk, "jacobian": rel.jacobian}, states=10)
    rows = {r.name: r for r in report.rows}
    assert rows["fk"].status == "timeout" and "did not return within 0.2 s" in rows["fk"].message
    assert rows["jacobian"].status == "pass" and report.score == 1.0 and not report.passed
