"""``twolink check``: students' Task 0 functions against the model, and the mini-project's slips named.

The references: hand-written solutions in both conventions (examples/exercises/solutions),
which must pass; the mini-project transcribed as printed, whose every slip must be named
(each slip is derived symbolically in tests/test_sympy_derivation.py and explained in
docs/theory.md, section 9); and single-slip variants built here from the correct formulas.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from twolink import check as chk
from twolink.cli import main
from twolink.usercode import UserCodeError, load_file

ROOT = Path(__file__).resolve().parents[1]
EX = ROOT / "examples" / "exercises"
REL = EX / "solutions" / "task0_relative.py"
ABS = EX / "solutions" / "task0_absolute.py"
AS_WRITTEN = EX / "mini_project_as_written.py"
TEMPLATE = EX / "task0_template.py"


def _run(capsys, *argv):
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _rows(report):
    return {r.name: r for r in report.rows}


@pytest.mark.parametrize("path, angles", [(REL, "relative"), (ABS, "absolute")])
def test_correct_solutions_pass_in_their_convention(path, angles):
    report = chk.check(path)
    assert report.angles == angles and report.passed and report.exit_code == 0
    rows = _rows(report)
    assert set(rows) == set(chk.FUNCTIONS)
    for r in report.rows:
        assert r.status == "pass" and r.max_rel_error <= 1e-12, (r.name, r.max_rel_error)


def test_the_cli_passes_a_correct_file_and_its_table_reproduces_the_worst_case(capsys):
    code, out, err = _run(capsys, "check", str(REL))
    assert code == 0 and err == ""
    assert "9 of 9 functions agree" in out and "score 9 of 9, passed" in out
    assert "mass_matrix(" not in out            # no worst case on a passing row
    # The printed worst case of a failing row is a call that runs and gives the file's answer.
    code, out, err = _run(capsys, "check", str(AS_WRITTEN))
    line = next(ln.strip() for ln in out.splitlines() if ln.strip().startswith("mass_matrix("))
    from twolink import Arm  # noqa: F401  (used by the pasted line)

    ns = {"np": np, "Arm": Arm, "mass_matrix": load_file(AS_WRITTEN).mass_matrix}
    got = np.asarray(eval(line, ns))
    args = eval(line.replace("mass_matrix(", "(", 1), ns)
    from twolink.angles import mass_to_absolute, to_relative

    want = mass_to_absolute(args[1].mass_matrix(to_relative(args[0])))
    i, j = np.unravel_index(np.argmax(np.abs(got - want)), (2, 2))
    assert f"M[{i},{j}]: expected {want[i, j]:.4f}, got {got[i, j]:.4f}" in out


def test_the_mini_project_as_printed_has_each_of_its_slips_named():
    report = chk.check(AS_WRITTEN)
    assert report.angles == "absolute" and not report.passed and report.exit_code == 1
    rows = _rows(report)
    for name in ("fk", "jacobian", "static_torque", "gravity"):
        assert rows[name].status == "pass", name
    expected = {"ik": "tan-inverse", "lagrangian": "l1-qd1-squared", "momentum": "half-missing-dL-dqd2",
                "inverse_dynamics": "eq6-coefficient-and-qd1", "mass_matrix": "eq6-coefficient-and-qd1"}
    for name, slip in expected.items():
        assert rows[name].status == "fail" and rows[name].slip_id == slip, (name, rows[name].slip_id)
    assert "alpha = alpha - beta" in rows["ik"].slip and "atan2" in rows["ik"].slip
    text = report.table()
    assert "4 of 9 functions agree" in text and "(1/2 + 1/4) m2 l2^2" in text


def _absolute_solution():
    return dict(vars(load_file(ABS)))


def _rods(arm):
    return (arm.m1 * arm.l1 ** 2 / 3 + arm.m2 * arm.l1 ** 2, arm.m2 * arm.l1 * arm.l2 / 2, arm.m2 * arm.l2 ** 2 / 3)


@pytest.mark.parametrize("slip", ["eq6-coefficient", "eq6-qd1", "half-missing-dL-dqd2", "l1-qd1-squared"])
def test_each_dynamics_slip_alone_is_named(slip):
    good = _absolute_solution()

    def inverse_dynamics(q, qd, qdd, arm):
        t1, t2 = good["inverse_dynamics"](q, qd, qdd, arm)
        p1, b, d = _rods(arm)
        c, s = math.cos(q[1] - q[0]), math.sin(q[1] - q[0])
        if slip == "eq6-coefficient":
            t2 += (0.75 * arm.m2 * arm.l2 ** 2 - d) * qdd[1]
        elif slip == "eq6-qd1":
            t2 += b * c * (qd[0] - qdd[0])
        elif slip == "half-missing-dL-dqd2":    # the slip carried on through d/dt and the Euler-Lagrange step
            t2 += b * c * qdd[0] + b * s * qd[0] * (qd[0] - qd[1])
        else:
            t1 += (arm.m2 * arm.l1 - arm.m2 * arm.l1 ** 2) * qdd[0]
        return t1, t2

    funcs = dict(good, inverse_dynamics=inverse_dynamics)
    rows = _rows(chk.check(funcs, angles="absolute"))
    assert rows["inverse_dynamics"].status == "fail" and rows["inverse_dynamics"].slip_id == slip
    assert rows["fk"].status == "pass"


def test_slips_are_named_in_relative_angles_too():
    # A student who works in relative angles and motor torques but made the eq. (6) slip in the
    # elbow's absolute-angle equation: tau = (tau_phi1 + tau_phi2, tau_phi2).
    good_abs = _absolute_solution()
    rel = dict(vars(load_file(REL)))

    def inverse_dynamics(q, qd, qdd, arm):
        phi = (q[0], q[0] + q[1])
        w = (qd[0], qd[0] + qd[1])
        a = (qdd[0], qdd[0] + qdd[1])
        t1, t2 = good_abs["inverse_dynamics"](phi, w, a, arm)
        t2 += (0.75 * arm.m2 * arm.l2 ** 2 - arm.m2 * arm.l2 ** 2 / 3) * a[1]
        return t1 + t2, t2

    rows = _rows(chk.check(dict(rel, inverse_dynamics=inverse_dynamics)))
    assert rows["inverse_dynamics"].slip_id == "eq6-coefficient"
    assert all(r.status == "pass" for r in rows.values() if r.name != "inverse_dynamics")


@pytest.mark.parametrize("variant, slip", [("drop-beta", "alpha-minus-beta"), ("plus-beta", "beta-sign")])
def test_ik_misreadings_of_alpha_minus_beta_are_named(variant, slip):
    def ik(p, arm):
        x, y = p
        th = math.acos((x * x + y * y - arm.l1 ** 2 - arm.l2 ** 2) / (2 * arm.l1 * arm.l2))
        beta = math.atan2(arm.l2 * math.sin(th), arm.l1 + arm.l2 * math.cos(th))
        q1 = math.atan2(y, x) + (0.0 if variant == "drop-beta" else beta)
        return q1, q1 + th

    row = _rows(chk.check({"ik": ik, "ANGLES": "absolute"}))["ik"]
    assert row.status == "fail" and row.slip_id == slip


def test_a_file_in_the_other_convention_is_told_so(capsys):
    report = chk.check(ABS, angles="relative")
    rows = _rows(report)
    for name in ("fk", "jacobian", "mass_matrix", "gravity", "inverse_dynamics", "momentum", "ik"):
        assert rows[name].status == "fail" and rows[name].slip_id == "absolute-angles", name
    assert "--angles absolute" in rows["fk"].slip
    code, out, _ = _run(capsys, "check", str(REL), "--angles", "absolute")
    assert code == 1 and "right answer for relative angles" in out


def test_absolute_generalised_forces_given_as_motor_torques_are_named():
    rel = dict(vars(load_file(REL)))

    def static_torque(q, F, arm):       # the mini-project's Task 2 formula at the absolute angles
        phi = (q[0], q[0] + q[1])
        return (arm.l1 * (-F[0] * math.sin(phi[0]) + F[1] * math.cos(phi[0])),
                arm.l2 * (-F[0] * math.sin(phi[1]) + F[1] * math.cos(phi[1])))

    row = _rows(chk.check(dict(rel, static_torque=static_torque)))["static_torque"]
    assert row.status == "fail" and row.slip_id == "absolute-torques" and "tau1 + tau2" in row.slip


def test_lagrangian_is_checked_up_to_a_constant_and_templates_are_not_failures():
    rel = dict(vars(load_file(REL)))
    shifted = dict(rel, lagrangian=lambda q, qd, arm: rel["lagrangian"](q, qd, arm) + 42.0)
    assert _rows(chk.check(shifted))["lagrangian"].status == "pass"
    report = chk.check(TEMPLATE)
    assert all(r.status == "todo" for r in report.rows) and report.exit_code == 1
    half = chk.check({"fk": rel["fk"], "jacobian": load_file(TEMPLATE).jacobian})
    # a stub counts against the student: it is required, and not passed
    assert _rows(half)["fk"].status == "pass" and _rows(half)["jacobian"].status == "todo" and not half.passed
    assert half.score == 1.0 and half.max_score == 2.0


def test_json_for_autograders(capsys):
    code, out, _ = _run(capsys, "check", str(AS_WRITTEN), "--json")
    data = json.loads(out)
    assert code == 1 and data["passed"] is False and data["angles"] == "absolute"
    assert set(data["functions"]) == set(chk.FUNCTIONS)
    assert data["functions"]["momentum"]["slip_id"] == "half-missing-dL-dqd2"
    assert data["functions"]["fk"]["status"] == "pass" and data["functions"]["fk"]["max_rel_error"] <= 1e-12


def _write(tmp_path, body, name="mine.py"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return p


@pytest.mark.parametrize("body, pattern", [
    (None, r"^twolink: error: .*nothing\.py: no such file$"),
    ("def fk(q, arm):\n    return (1, 2\n", r"^twolink: error: .*mine\.py:\d: syntax error: "),
    ("import math\nx = 1 / 0\n", r"^twolink: error: .*mine\.py: error while importing it: ZeroDivisionError: "
                                 r"division by zero at .*mine\.py:2 in <module>: x = 1 / 0$"),
    ("def helper():\n    return 1\n", r"^twolink: error: .*mine\.py defines none of the functions twolink check "
                                      r"looks for: fk, jacobian"),
    ("ANGLES = 'sideways'\ndef fk(q, arm):\n    return (0, 0)\n", r"ANGLES in .*mine\.py must be 'relative' or"),
])
def test_bad_files_exit_2_with_one_line(tmp_path, capsys, body, pattern):
    import re

    path = tmp_path / "nothing.py" if body is None else _write(tmp_path, body)
    code, out, err = _run(capsys, "check", str(path))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(pattern, err.strip()), err


@pytest.mark.parametrize("extra, line", [
    (["--seed", "-1"], "twolink: error: --seed must be an integer >= 0, got -1"),
    (["--states", "3"], "twolink: error: --states must be an integer in [5, 100000] (the states are spread over 5 "
                        "random arms), got 3"),
    (["--states", "200000"], "twolink: error: --states must be an integer in [5, 100000]"),
])
def test_bad_options_name_the_option(capsys, extra, line):
    code, out, err = _run(capsys, "check", str(ROOT / "examples/exercises/solutions/task0_relative.py"), *extra)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.strip().startswith(line), err


def test_errors_inside_the_students_functions_are_reported_with_their_own_lines(tmp_path, monkeypatch):
    monkeypatch.setattr(chk, "CALL_TIMEOUT", 0.2)
    path = _write(tmp_path, """
        import math

        def fk(q, arm):
            return (arm.l1 * math.cos(q[0]), undefined_name)

        def jacobian(q, arm):
            return [[1.0, 2.0, 3.0]]

        def gravity(q, arm):
            return (float("nan"), 0.0)

        def mass_matrix(q, arm):
            while True:
                pass

        def ik(p, arm):
            return "up"
        """)
    rows = _rows(chk.check(path))
    assert rows["fk"].status == "error" and "NameError: name 'undefined_name' is not defined" in rows["fk"].message
    assert "mine.py:5 in fk: return (arm.l1 * math.cos(q[0]), undefined_name)" in rows["fk"].message
    assert "shape (1, 3), expected (2, 2)" in rows["jacobian"].message
    assert "not finite" in rows["gravity"].message
    assert "did not return within 0.2 s" in rows["mass_matrix"].message
    assert "ik returned str 'up', not two numbers" in rows["ik"].message
    # the repro of an error is the failing call itself
    assert rows["fk"].repro.startswith("fk(np.array([")


def test_check_runs_as_a_separate_command_too():
    r = subprocess.run([sys.executable, "-m", "twolink", "check", str(ABS)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "absolute angles" in r.stdout and "9 of 9" in r.stdout


def test_load_file_gives_a_fresh_module_and_refuses_non_python(tmp_path):
    p = _write(tmp_path, "X = 1\n")
    a = load_file(p)
    p.write_text("X = 2\n")
    b = load_file(p)
    assert (a.X, b.X) == (1, 2)
    (tmp_path / "x.txt").write_text("X = 3\n")
    with pytest.raises(UserCodeError, match="expected a Python file ending in .py"):
        load_file(tmp_path / "x.txt")
    with pytest.raises(UserCodeError, match="is a directory"):
        load_file(tmp_path)


# ------------------------------------------------------------------ the file runs in a worker: it cannot fake a pass
def _check_cli(path, *extra):
    import os

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1] / "src"), TWOLINK_USER_TIMEOUT="0.5")
    return subprocess.run([sys.executable, "-m", "twolink", "check", str(path), "--states", "10", *extra],
                          capture_output=True, text=True, timeout=120, env=env)


SOLUTION = REL.read_text()


@pytest.mark.parametrize("body, status, words", [
    # sys.exit(0) inside a student's function is that function's error, not a pass
    ("def fk(q, arm):\n    import sys\n    sys.exit(0)\n", 1, "fk called sys.exit(0)"),
    # os._exit(0) after printing a fake verdict ends only the worker
    ('def fk(q, arm):\n    import os\n    print(\'{"passed": true}\')\n    os._exit(0)\n', 1,
     "exited with status 0 in fk"),
    ("def fk(q, arm):\n    raise KeyboardInterrupt\n", 1, "fk raised KeyboardInterrupt"),
    ("def fk(q, arm):\n    return [1 + 0j, 0j]\n", 1, "fk returned list holding complex"),
    ("def fk(q, arm):\n    return ['1.0', '0.0']\n", 1, "fk returned list holding str"),
    ("def lagrangian(q, qd, arm):\n    return 1 + 2j\n", 1, "lagrangian returned complex"),
])
def test_a_students_function_cannot_end_or_fake_the_check(tmp_path, body, status, words):
    path = _write(tmp_path, body)
    res = _check_cli(path, "--json")
    assert res.returncode == status, res.stderr
    report = json.loads(res.stdout)                  # only twolink's JSON on stdout
    assert report["passed"] is False
    messages = " ".join(r["message"] or "" for r in report["functions"].values())
    assert words in messages


def test_exiting_at_import_after_printing_a_pass_is_a_load_error_with_json(tmp_path):
    path = _write(tmp_path, 'import os\nprint(\'{"passed": true}\')\nos._exit(0)\n')
    res = _check_cli(path, "--json")
    assert res.returncode == 2
    report = json.loads(res.stdout)
    assert report["passed"] is False and "exited with status 0" in report["error"]
    assert report["output"] == ['{"passed": true}']
    text = _check_cli(path)
    assert text.returncode == 2 and text.stdout == "" and "mine.py: {\"passed\": true}" in text.stderr


def test_patching_twolink_check_at_import_changes_nothing(tmp_path):
    path = _write(tmp_path, """
        import numpy as np
        import twolink.check as c
        c.TOLERANCE = 1e300
        c._rel = lambda got, want, floor: np.zeros(len(got))
        c.Report.passed = property(lambda self: True)

        def fk(q, arm):
            return np.zeros(2)

        def gravity(q, arm):
            return np.zeros(2)
        """)
    res = _check_cli(path, "--json")
    assert res.returncode == 1
    report = json.loads(res.stdout)
    assert report["passed"] is False and report["tolerance"] == chk.TOLERANCE
    assert report["functions"]["fk"]["status"] == "fail" and report["functions"]["gravity"]["status"] == "fail"


def test_prints_never_corrupt_the_json_and_land_in_the_report(tmp_path):
    path = _write(tmp_path, 'print("loading")\n' + SOLUTION.replace("def fk(q, arm):",
                                                                      "def fk(q, arm):\n    print('fk', len(q))", 1))
    res = _check_cli(path, "--json")
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert report["passed"] is True and report["output"][:2] == ["loading", "fk 2"]
    text = _check_cli(path)
    assert text.returncode == 0 and "mine.py: fk 2" in text.stderr and "fk 2" not in text.stdout


def test_a_hang_at_import_is_a_load_error(tmp_path):
    path = _write(tmp_path, "while True:\n    try:\n        pass\n    except:\n        pass\n")
    res = _check_cli(path, "--json")
    assert res.returncode == 2 and json.loads(res.stdout)["passed"] is False
