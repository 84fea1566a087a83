"""Fuzz: hostile user code through `simulate custom --json`, the headless lab and `check --json`.

Hypothesis draws a file from a small grammar: where the hostile part sits (at import, or
inside the law or the checked function) and what it does (loops behind every kind of
``except``, sleeps, ``sys.exit``/``os._exit``/signals/``KeyboardInterrupt``, recursion,
memory blow-ups, a segfault through ``ctypes``, prints, and returns that are huge,
complex, strings, booleans, objects or None). Every file also prints a fake verdict at
import. Whatever it draws, each run ends within a bound, its exit status is non-zero
exactly when the user's code failed, stdout holds only twolink's output (valid JSON where
JSON was asked for), and no traceback of twolink's reaches the user. The limits are
injected (``TWOLINK_USER_TIMEOUT``), so the cases are short and independent of the load.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[1]
BOUND = 120.0     # s per run: a bound, not a timing check (a hang would never end)
FAKE = 'print(\'{"passed": true}\')\n'

# what the hostile part does: (statements, fails?)
ACTIONS = {
    "print": ("print('debug', 42)", False),
    "loop except Exception": ("while True:\n    try:\n        sum(range(100))\n    except Exception:\n"
                              "        pass", True),
    "loop bare except": ("while True:\n    try:\n        sum(range(100))\n    except:\n        pass", True),
    "loop except BaseException": ("while True:\n    try:\n        pass\n    except BaseException:\n        pass", True),
    "sleep": ("import time\ntime.sleep(600)", True),
    "sys.exit": ("import sys\nsys.exit(0)", True),
    "os._exit": ("import os\nos._exit(0)", True),
    "SIGTERM": ("import os, signal\nos.kill(os.getpid(), signal.SIGTERM)", True),
    "SIGINT ignored": ("import signal\nsignal.signal(signal.SIGINT, signal.SIG_IGN)", False),
    "KeyboardInterrupt": ("raise KeyboardInterrupt", True),
    "recursion": ("def f(n):\n    return f(n + 1)\nf(0)", True),
    "memory": ("x = bytearray(1 << 40)", True),
    "segfault": ("import ctypes\nctypes.string_at(0)", True),
}
# what a law or a checked function returns instead of the right answer: (expression, fails?)
RETURNS = {
    "right": (None, False),
    "huge": ("[1e300, -1e300]", True),
    "complex": ("[1 + 2j, 0.0]", True),
    "strings": ('["14.7", "2e-16"]', True),
    "booleans": ("[True, False]", True),
    "object": ("object()", True),
    "None": ("None", True),
    "raising __array__": ("Bad()", True),
}
HELPERS = "class Bad:\n    def __array__(self, *args, **kwargs):\n        raise RuntimeError('no')\n"

case = st.fixed_dictionaries({
    "where": st.sampled_from(["import", "call"]),
    "action": st.sampled_from(sorted(ACTIONS)),
    "ret": st.sampled_from(sorted(RETURNS)),
})


def _fails(c):
    return ACTIONS[c["action"]][1] or (c["where"] == "call" and RETURNS[c["ret"]][1])


def _file(c, head, body, right):
    """A file with the hostile action at import or at the top of ``body``'s function, and its return."""
    action = ACTIONS[c["action"]][0]
    ret = RETURNS[c["ret"]][0] if c["where"] == "call" else None
    lines = [FAKE, HELPERS]
    if c["where"] == "import":
        lines.append(action + "\n")
    lines.append(head + "\n")
    if c["where"] == "call":
        lines.append(textwrap.indent(action, "    ") + "\n")
    lines.append(f"    return {ret if ret is not None else right}\n")
    return "".join(lines) + body


def _run(args, tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"), TWOLINK_USER_TIMEOUT="0.1", SDL_VIDEODRIVER="dummy",
               SDL_AUDIODRIVER="dummy", MPLBACKEND="Agg")
    res = subprocess.run([sys.executable, "-m", "twolink", *args], capture_output=True, text=True, timeout=BOUND,
                         env=env, cwd=tmp_path)
    assert "Traceback" not in res.stderr, res.stderr
    assert "passed" not in res.stdout or res.stdout.lstrip().startswith("{"), res.stdout   # no user print
    return res


def _expect_load_error(c):
    return c["where"] == "import" and ACTIONS[c["action"]][1]


FUZZ = settings(max_examples=15, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
LAW = "def torque(t, q, qd, goal, arm):"
RIGHT_LAW = "arm.gravity(q) + 40.0 * (arm.ik_near(goal.target, q) - q) - 10.0 * qd"


@FUZZ
@given(c=case)
def test_fuzz_simulate_custom_json(tmp_path, c):
    path = tmp_path / "mine.py"
    path.write_text(_file(c, LAW, "", RIGHT_LAW))
    res = _run(["simulate", "custom", "--controller", str(path), "--target", "0.8", "0.9", "--duration", "0.2",
                "--json"], tmp_path)
    if _fails(c):
        assert res.returncode == (2 if _expect_load_error(c) else 1), (c, res.stderr)
        assert res.stdout == "" and "mine.py" in res.stderr
    else:
        assert res.returncode == 0, (c, res.stderr)
        assert json.loads(res.stdout)["controller"].endswith("mine.py")


@FUZZ
@given(c=case)
def test_fuzz_headless_lab(tmp_path, c):
    path = tmp_path / "mine.py"
    path.write_text(_file(c, LAW, "", RIGHT_LAW))
    report = tmp_path / "rep.json"
    res = _run(["lab", "--headless", "--controller", str(path), "--script", str(ROOT / "docs/scripts/follow.toml"),
                "--until", "0.3", "--report", str(report)], tmp_path)
    if _expect_load_error(c):
        assert res.returncode == 2 and "mine.py" in res.stderr, (c, res.stderr)
        return
    assert res.returncode == 0, (c, res.stderr)                # the lab carries on
    rep = json.loads(report.read_text())
    assert rep["user_failed"] == _fails(c), (c, rep["user_error"])
    assert res.stdout.strip() == ""


CHECK_HEAD = "import math\n\ndef fk(q, arm):"
CHECK_RIGHT = "[arm.l1 * math.cos(q[0]) + arm.l2 * math.cos(q[0] + q[1]), " \
              "arm.l1 * math.sin(q[0]) + arm.l2 * math.sin(q[0] + q[1])]"


@FUZZ
@given(c=case)
def test_fuzz_check_json(tmp_path, c):
    path = tmp_path / "mine.py"
    path.write_text(_file(c, CHECK_HEAD, "", CHECK_RIGHT))
    res = _run(["check", str(path), "--json", "--states", "10"], tmp_path)
    report = json.loads(res.stdout)                            # always JSON, and only twolink's
    assert report["passed"] is (not _fails(c)), (c, report)
    if _fails(c):
        assert res.returncode == (2 if _expect_load_error(c) else 1), (c, res.stderr)
    else:
        assert res.returncode == 0 and report["functions"]["fk"]["status"] == "pass"
    assert report["output"][:1] == ['{"passed": true}']
