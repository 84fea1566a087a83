"""Code from a user's file runs in a worker process: it cannot hang, end, crash or write into twolink.

Each case is a file a student might save (or a hostile one); the expected outcome is what
the file does, read from the child's exit status, the limits and the file itself. The CLI
cases run ``python -m twolink`` in a subprocess, so that a file which ends its process
cannot end the test run; the limits are injected (``TWOLINK_USER_TIMEOUT``), so nothing
here depends on the machine's load.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink.control import UserController, UserRuntimeError
from twolink.usercode import UserCodeError
from twolink.worker import Limits, Worker

ROOT = Path(__file__).resolve().parents[1]
ARM = twolink.Arm(1.0, 0.7, 1.0, 1.0)
Z = np.zeros(2)
BOUND = 120.0    # s: a bound on a whole CLI run, not a timing check (a hang would never end)


def _write(path: Path, body: str) -> Path:
    path.write_text(textwrap.dedent(body))
    return path


def _cli(*args, timeout_s="0.1"):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), TWOLINK_USER_TIMEOUT=timeout_s)
    return subprocess.run([sys.executable, "-m", "twolink", *args], capture_output=True, text=True,
                          timeout=BOUND, env=env)


def _law(body):
    return "import numpy as np\ndef torque(t, q, qd, goal, arm):\n" + textwrap.indent(textwrap.dedent(body), "    ")


def _custom(path, *extra):
    return _cli("simulate", "custom", "--controller", str(path), "--target", "0.8", "0.9", "--duration", "0.3",
                "--json", *extra)


# ------------------------------------------------------------------ the CLI: each way a file can end or hang
@pytest.mark.parametrize("body, words", [
    ("import os\nos._exit(0)", "exited with status 0"),
    ("import os\nif t > 0.05:\n    os._exit(0)\nreturn [0.0, 0.0]", "exited with status 0"),
    ("while True:\n    try:\n        sum(range(1000))\n    except Exception:\n        pass",
     "did not return within 0.1 s of computing"),
    ("while True:\n    try:\n        sum(range(1000))\n    except:\n        pass",
     "did not return within 0.1 s of computing"),
    ("import time\nwhile True:\n    try:\n        time.sleep(10)\n    except BaseException:\n        pass",
     "did not return within 1.1 s"),
    ("import ctypes\nctypes.string_at(0)", "crashed (segmentation fault)"),
    ("x = bytearray(64 << 30)\nreturn [0.0, 0.0]", "MemoryError"),
    ("import signal, os\nos.kill(os.getpid(), signal.SIGTERM)", "terminated (SIGTERM)"),
    ("raise KeyboardInterrupt", "raised KeyboardInterrupt"),
    ("import sys\nsys.exit(0)", "called sys.exit(0)"),
    ("def f(n):\n    return f(n + 1)\nreturn f(0)", "RecursionError"),
])
def test_a_file_that_ends_crashes_or_hangs_is_reported_in_its_own_terms(tmp_path, body, words):
    path = _write(tmp_path / "mine.py", _law(body))
    res = _custom(path)
    assert res.returncode == 1, res.stderr
    assert res.stdout == ""                                     # no report for a failed run
    assert "your controller failed" in res.stderr and words in res.stderr and "mine.py" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("body, words", [
    ("import time\ntime.sleep(600)\n", "did not finish importing within 3 s"),
    # 1 s of computing, or 3 s in all on a loaded machine: whichever comes first
    ("while True:\n    try:\n        pass\n    except:\n        pass\n", "within 1 s of computing|within 3 s"),
    ("import os\nos._exit(0)\n", "exited with status 0"),
])
def test_a_file_that_hangs_or_ends_at_import_is_a_load_error(tmp_path, body, words):
    path = _write(tmp_path / "mine.py", body + _law("return [0.0, 0.0]"))
    res = _custom(path)
    assert res.returncode == 2 and re.search(words, res.stderr) and res.stdout == "", res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr


def test_prints_go_to_stderr_with_the_file_name_and_the_json_stays_clean(tmp_path):
    path = _write(tmp_path / "mine.py", 'print("at import")\n' + _law(
        'print("t =", t)\nreturn arm.gravity(q) + 50.0 * (arm.ik_near(goal.target, q) - q) - 10.0 * qd'))
    res = _custom(path)
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)                             # no print of the user's reached stdout
    assert report["controller"].endswith("mine.py")
    lines = res.stderr.splitlines()
    assert "mine.py: at import" in lines and "mine.py: t = 0.0" in lines


@pytest.mark.parametrize("ret, kind", [
    ("[1 + 2j, 0.0]", "complex"), ('["14.7", "2e-16"]', "str"), ("[True, False]", "bool"), ("None", "NoneType"),
    ("object()", "object"), ("Bad()", "Bad"), ("Loop()", "did not return within"), ("[1e400, 0]", "not finite"),
    ("{'a': 1}", "dict"),
])
def test_torques_must_be_two_real_finite_numbers(tmp_path, ret, kind):
    path = _write(tmp_path / "mine.py", textwrap.dedent("""
        class Bad:
            def __array__(self, *args, **kwargs):
                raise RuntimeError("no")

        class Loop:
            def __array__(self, *args, **kwargs):
                while True:
                    pass
        """) + _law(f"return {ret}"))
    res = _custom(path)
    assert res.returncode == 1 and kind in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert "ComplexWarning" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_a_diverging_run_names_the_torque_and_prints_no_numpy_warnings(tmp_path):
    path = _write(tmp_path / "mine.py", _law("return [1e300, -1e300] if t > 0.01 else [0.0, 0.0]"))
    res = _custom(path)
    assert res.returncode == 1
    assert "your controller's torque reached 1e+300 N m at t = 0.011 s" in res.stderr, res.stderr
    assert "RuntimeWarning" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_params_beyond_float_range_are_refused_at_load(tmp_path):
    path = _write(tmp_path / "mine.py", 'PARAMS = {"kp": (1.0, 0.0, 10**400)}\n' + _law("return [0.0, 0.0]"))
    res = _custom(path)
    assert res.returncode == 2 and "beyond the float range" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------ UserController: reload, output, limits
def test_reload_returns_at_once_and_the_old_law_runs_until_the_new_one_has_loaded(tmp_path):
    path = _write(tmp_path / "mine.py", _law("return [1.0, 2.0]"))
    ctrl = UserController(path, timeout=0.05)          # import limits: 0.5 s of computing, 2.5 s in all
    _write(path, "import time\ntime.sleep(600)\n" + _law("return [3.0, 4.0]"))
    os.utime(path, ns=(time.time_ns() + 10**9,) * 2)
    assert ctrl.reload() is False                       # under way, not waited for
    np.testing.assert_array_equal(ctrl.torque(ARM, 0.0, Z, Z, Z, 1e-3), [1.0, 2.0])
    deadline = time.monotonic() + BOUND
    while ctrl.error is None and time.monotonic() < deadline:
        np.testing.assert_array_equal(ctrl.torque(ARM, 0.0, Z, Z, Z, 1e-3), [1.0, 2.0])
        time.sleep(0.01)
    assert "not reloaded" in ctrl.messages[-1] and "did not finish importing within 2.5 s" in ctrl.error
    assert not ctrl.failed and ctrl.reloads == 0
    # A good save takes over at a call once its worker has imported it; reload() then reports it.
    _write(path, _law("return [5.0, 6.0]"))
    os.utime(path, ns=(time.time_ns() + 2 * 10**9,) * 2)
    assert ctrl.changed_on_disk() and ctrl.reload() is False
    while ctrl.reloads == 0 and time.monotonic() < deadline:
        tau = ctrl.torque(ARM, 0.0, Z, Z, Z, 1e-3)
        time.sleep(0.01)
    np.testing.assert_array_equal(tau, [5.0, 6.0])
    assert ctrl.changed_on_disk() and ctrl.reload() is True and not ctrl.changed_on_disk()
    ctrl.close()


def test_a_dead_worker_gives_the_safe_hold_and_a_save_replaces_it(tmp_path):
    path = _write(tmp_path / "mine.py", _law("import os\nos._exit(3)"))
    ctrl = UserController(path, timeout=0.1)
    tau = ctrl.torque(ARM, 0.31, np.array([0.2, 0.4]), Z, Z, 1e-3)
    assert ctrl.failed and "exited with status 3" in ctrl.error and "t = 0.31 s" in ctrl.error
    np.testing.assert_allclose(tau, ARM.gravity([0.2, 0.4]))     # the hold, at rest: gravity compensation
    _write(path, _law("return [7.0, 8.0]"))
    os.utime(path, ns=(time.time_ns() + 10**9,) * 2)
    assert ctrl.reload(wait=BOUND) and not ctrl.failed
    np.testing.assert_array_equal(ctrl.torque(ARM, 0.4, Z, Z, Z, 1e-3), [7.0, 8.0])
    ctrl.close()


def test_output_lines_keep_what_the_law_printed(tmp_path):
    seen = []
    path = _write(tmp_path / "mine.py", _law('print("tick", t)\nreturn [0.0, 0.0]'))
    ctrl = UserController(path, on_output=seen.append)
    for i in range(3):
        ctrl.torque(ARM, 0.1 * i, Z, Z, Z, 1e-3)
    deadline = time.monotonic() + BOUND
    while len(ctrl.output_lines) < 3 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert list(ctrl.output_lines) == ["tick 0.0", "tick 0.1", "tick 0.2"] == seen
    ctrl.close()


def test_strict_mode_reports_the_exit_with_the_time(tmp_path):
    path = _write(tmp_path / "mine.py", _law("import os\nif t >= 0.3:\n    os._exit(0)\nreturn [0.0, 0.0]"))
    with pytest.raises(UserRuntimeError, match=r"exited with status 0.*\(t = 0\.3 s\)") as info:
        twolink.simulate(ARM, UserController(path, strict=True), q0=(0.0, 1.5), duration=1.0)
    assert info.value.t == pytest.approx(0.3)


@pytest.mark.parametrize("value", [-1, 0, float("nan"), "1", True])
def test_timeout_must_be_a_positive_time(tmp_path, value):
    with pytest.raises(ValueError, match="timeout must be a time > 0 s"):
        UserController(lambda t, q, qd, goal, arm: q, timeout=value)


def test_the_class_form_is_told_that_params_are_keyword_arguments(tmp_path):
    path = _write(tmp_path / "mine.py", """
        import twolink
        PARAMS = {"k": (1.0, 0.0, 2.0)}
        class C(twolink.Controller):
            def __init__(self):
                super().__init__()
            def torque(self, arm, t, q, qd, f_contact, dt):
                return arm.gravity(q)
        """)
    with pytest.raises(UserCodeError, match=r"building C failed: TypeError.*the PARAMS values are passed as "
                                            r"keyword arguments, so __init__ must take them"):
        UserController(path)


def test_a_class_without_torque_is_a_clear_load_error(tmp_path):
    path = _write(tmp_path / "mine.py", "import twolink\nclass C(twolink.Controller):\n    pass\n")
    with pytest.raises(UserCodeError, match=r"class C has no torque\(self, arm, t, q, qd, f_contact, dt\) method"):
        UserController(path)


def test_python_objects_run_in_process_with_re_armed_limits():
    def torque(t, q, qd, goal, arm):       # swallows the first time-out: the timer fires again and again
        while True:
            try:
                sum(range(1000))
            except Exception:
                pass

    ctrl = UserController(torque, timeout=0.05)
    ctrl.torque(ARM, 0.0, Z, Z, Z, 1e-3)
    assert ctrl.failed and "did not return within 0.05 s" in ctrl.error


def test_the_worker_limits_memory_and_keeps_its_output_apart(tmp_path):
    path = _write(tmp_path / "mine.py", 'import sys\nprint("out")\nprint("err", file=sys.stderr)\n'
                                        + _law("return [0.0, 0.0]"))
    w = Worker(path, "controller", Limits.from_timeout(0.5), label="mine.py")
    assert w.wait(BOUND) and w.info["kind"] == "function"
    w.close()
    assert sorted(w.output(drain=1.0)) == ["err", "out"]


def test_dropping_a_controller_ends_its_worker(tmp_path):
    import gc

    path = _write(tmp_path / "mine.py", _law('print("x")\nreturn [0.0, 0.0]'))
    ctrl = UserController(path, on_output=lambda line: None)
    ctrl.torque(ARM, 0.0, Z, Z, Z, 1e-3)
    proc = ctrl._worker.proc
    del ctrl
    gc.collect()
    assert proc.wait(timeout=BOUND) is not None      # the child ended: no process left behind


@pytest.mark.parametrize("extra, words", [
    (["--tf", "5"], "--tf is the motion time of twolink's own controller: it needs --compare"),
    (["--target", "nan", "0.9"], "--target must be two finite numbers X Y (m), got nan 0.9"),
    (["--wall", "1", "inf", "1", "1", "--force", "5"], "--wall must be four finite numbers"),
])
def test_simulate_custom_options_are_checked_by_name(tmp_path, extra, words):
    path = _write(tmp_path / "mine.py", _law("return [0.0, 0.0]"))
    res = _cli("simulate", "custom", "--controller", str(path), "--target", "0.8", "0.9", "--duration", "0.1",
               *extra)
    assert res.returncode == 2 and words in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_without_workers_a_file_runs_in_process_as_before(tmp_path, monkeypatch):
    import twolink.worker

    monkeypatch.setattr(twolink.worker, "available", lambda: False)     # as on a platform without them
    path = _write(tmp_path / "mine.py", 'PARAMS = {"k": (2.0, 0.0, 5.0)}\n' + _law("return [goal.params['k'], t]"))
    ctrl = UserController(path)
    assert ctrl._worker is None
    np.testing.assert_array_equal(ctrl.torque(ARM, 0.5, Z, Z, Z, 1e-3), [2.0, 0.5])
    _write(path, _law("return [3.0, 4.0]"))
    os.utime(path, ns=(time.time_ns() + 10**9,) * 2)
    assert ctrl.changed_on_disk() and ctrl.reload() and ctrl.reloads == 1 and ctrl.params == {}
    np.testing.assert_array_equal(ctrl.torque(ARM, 0.5, Z, Z, Z, 1e-3), [3.0, 4.0])
    from twolink.check import check

    report = check(ROOT / "examples" / "exercises" / "solutions" / "task0_relative.py", states=10)
    assert report.passed
