"""``twolink simulate custom``: your controller headless; metrics against the model, every error case.

Bad files and parameters exit 2 with one line; failures inside your code during
the run exit 1 with your own frames and the simulated time.
"""

import json
import os
import textwrap

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)   # the CLI's default arm
EXAMPLES = os.path.join(os.path.dirname(__file__), "..", "examples", "controllers")
PD = os.path.join(EXAMPLES, "pd_gravity.py")


def controller(tmp_path, text, name="mine.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return str(path)


def run(argv, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_json_holds_the_final_state_error_peak_torque_and_energy(capsys):
    rc, out, err = run(["simulate", "custom", "--controller", PD, "--target", "0.8", "0.9", "--duration", "1.2",
                        "--set", "kp=300", "--json"], capsys)
    assert rc == 0, err
    out = json.loads(out)
    assert out["params"] == {"kp": 300.0, "kd": 25.0}
    ee = ARM.fk(out["final_q"])                                   # independent of the report's own ee
    assert np.hypot(*(ee - [0.8, 0.9])) == pytest.approx(out["final_error"], abs=1e-12)
    assert out["final_error"] < 1e-3
    k, v = ARM.energy(out["final_q"], out["final_qd"])
    assert out["energy"] == pytest.approx(k + v, rel=1e-12) and out["potential_energy"] == pytest.approx(v)
    # At 0 90 deg at rest the first torque is PD + gravity: the peak is at least the gravity torque there.
    assert out["peak_torque"] >= abs(ARM.gravity(np.radians([0.0, 90.0]))[0]) - 1e-9
    assert "reference" not in out


def test_compare_reports_the_reference_beside_yours(capsys, tmp_path):
    rc, out, err = run(["simulate", "custom", "--controller", PD, "--target", "0.8", "0.9", "--duration", "0.6",
                        "--compare", "--tf", "0.4", "--json", "--csv", str(tmp_path / "run.csv")], capsys)
    assert rc == 0, err
    out = json.loads(out)
    ref = out["reference"]
    assert ref["controller"] == "ComputedTorque"
    assert ref["final_error"] < 1e-3                             # computed torque with tf = 0.4 s, settled by 0.6 s
    for key in ("final_q", "final_error", "peak_torque", "energy"):
        assert key in ref
    assert (tmp_path / "run.csv").stat().st_size > 0


def test_wall_push_goal_force_is_F_along_the_normal(capsys, tmp_path):
    path = controller(tmp_path, """
        import numpy as np

        def torque(t, q, qd, goal, arm):
            q_goal = arm.ik_near(goal.target, q)
            return 300.0 * (q_goal - q) - 30.0 * np.asarray(qd) + arm.gravity(q) + arm.static_torque(q, goal.force)
        """)
    rc, out, err = run(["simulate", "custom", "--controller", path, "--target", "1.2", "0.3", "--wall", "1.2",
                        "-1", "1.2", "1", "--force", "10", "--duration", "0.7", "--start-deg", "10", "60",
                        "--json"], capsys)
    assert rc == 0, err
    out = json.loads(out)
    assert out["force"] == [10.0, 0.0]
    assert out["normal_force"] == pytest.approx(10.0, rel=0.1)


@pytest.mark.parametrize("text, argv, match", [
    (None, ["--controller", "/no/such/file.py"], r"/no/such/file.py: no such file"),
    ("def torque(t, q, qd, goal, arm)\n    return q\n", [], r"mine.py:1: syntax error: expected ':'"),
    ("def f(t, q, qd, goal, arm):\n    return q\n", [], r"defines no torque\(t, q, qd, goal, arm\) function.*"
                                                        r"it defines functions: f"),
    ("import twolink\nclass A(twolink.Controller):\n    pass\nclass B(twolink.Controller):\n    pass\n", [],
     r"several Controller subclasses \(A, B\)"),
    ("PARAMS = {'kp': (1.0, 0.0, 5.0)}\ndef torque(t, q, qd, goal, arm):\n    return q\n", ["--set", "kq=1"],
     r"unknown parameter 'kq'.*its PARAMS are: kp"),
    ("PARAMS = {'kp': (1.0, 0.0, 5.0)}\ndef torque(t, q, qd, goal, arm):\n    return q\n", ["--set", "kp=9"],
     r"kp must be in \[0, 5\], got 9"),
    ("def torque(t, q, qd, goal, arm):\n    return q\n", ["--set", "kp"], r"--set must be NAME=VALUE"),
    ("def torque(t, q, qd, goal, arm):\n    return q\n", ["--wall", "1", "0", "1", "1"],
     r"--wall AX AY BX BY and --force F go together"),
    ("x = 1 / 0\n", [], r"error while importing it: ZeroDivisionError: division by zero at .*mine.py:1"),
])
def test_bad_files_and_parameters_exit_2_with_one_line(capsys, tmp_path, text, argv, match):
    args = ["simulate", "custom", "--target", "0.8", "0.9", "--duration", "0.01"]
    if text is not None:
        args += ["--controller", controller(tmp_path, text)]
    rc, out, err = run(args + argv, capsys)
    assert rc == 2
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert __import__("re").search(match, err), err


@pytest.mark.parametrize("body, match", [
    ("    return np.full(2, np.inf) if t > 0.02 else arm.gravity(q)\n",
     [r"at t = 0.021 s", r"returned \[inf, inf\]", r"not finite"]),
    ("    if t > 0.02:\n        raise RuntimeError('gains too high')\n    return arm.gravity(q)\n",
     [r"at t = 0.021 s \(simulated\)", r"RuntimeError: gains too high",
      r"mine.py:5 in torque: raise RuntimeError\('gains too high'\)"]),
    ("    return [float('nan'), 0.0] if t > 0.02 else arm.gravity(q)\n",
     [r"at t = 0.021 s", r"returned \[nan, 0.0\]", r"not finite"]),
    ("    return [1.0, 2.0, 3.0] if t > 0.02 else arm.gravity(q)\n",
     [r"at t = 0.021 s", r"returned shape \(3,\), expected \(2,\)"]),
])
def test_errors_in_your_code_during_the_run_exit_1_with_your_frames_and_the_time(capsys, tmp_path, body, match):
    path = controller(tmp_path, "import numpy as np\n\ndef torque(t, q, qd, goal, arm):\n" + body)
    rc, out, err = run(["simulate", "custom", "--controller", path, "--target", "0.8", "0.9", "--duration", "0.1"],
                       capsys)
    assert rc == 1 and "Traceback" not in err
    assert "twolink/" not in err.replace("twolink/examples", "")       # only the user's own frames
    for m in match:
        assert __import__("re").search(m, err), err


def test_a_frame_chain_shows_every_user_frame(capsys, tmp_path):
    path = controller(tmp_path, "def torque(t, q, qd, goal, arm):\n    return helper(t)\n\n"
                                "def helper(t):\n    return 1 / 0\n")
    rc, out, err = run(["simulate", "custom", "--controller", path, "--target", "0.8", "0.9", "--duration", "0.1"],
                       capsys)
    assert rc == 1
    assert "ZeroDivisionError: division by zero" in err
    assert "mine.py:2 in torque: return helper(t)" in err and "mine.py:5 in helper: return 1 / 0" in err
    assert "at t = 0 s (simulated)" in err


@pytest.mark.parametrize("argv, match", [
    (["--controller", "/no/such/file.py"], r"/no/such/file.py: no such file"),
    (["--set", "kp=3"], r"--set gives values to your controller's PARAMS: it needs --controller FILE.py"),
    (["--controller", PD, "--set", "kp=5000"], r"kp must be in \[0, 1000\], got 5000"),
])
def test_lab_refuses_bad_controllers_before_it_opens(capsys, tmp_path, argv, match):
    rc, out, err = run(["lab", "--headless", "--until", "0.1", "--report", str(tmp_path / "r.json"), *argv], capsys)
    assert rc == 2 and len(err.strip().splitlines()) == 1
    assert __import__("re").search(match, err), err
    assert not (tmp_path / "r.json").exists()


def test_lab_headless_with_a_controller_reports_it(capsys, tmp_path):
    rc, out, err = run(["lab", "--headless", "--until", "0.3", "--controller", PD, "--set", "kd=30", "--compare",
                        "--report", str(tmp_path / "r.json")], capsys)
    assert rc == 0, err
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["controller"] == "yours" and rep["user_params"] == {"kp": 120.0, "kd": 30.0} and "ghost_q" in rep
