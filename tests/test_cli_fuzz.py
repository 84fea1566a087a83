"""CLI fuzz: argument lists built from each subcommand's own argparse options, with odd values (issue 13).

For every leaf command of ``twolink.cli.build_parser()`` hypothesis picks some of its options and gives each a
sensible value or an odd one: NaN, +-inf, 1e308, 0, negative numbers, empty strings, a folder where a file
goes, unwritable and missing paths, wrong extensions, huge grids, malformed files. Every case runs in-process
through ``twolink.cli.main(argv)`` under a wall-clock alarm, and must

* exit 0 or 2, or 1 only for a genuine simulation failure ("simulation failed: ..."),
* print no traceback and no warning (numpy's RuntimeWarnings are errors in this suite), and an error as one
  line on stderr,
* finish within the alarm: a hang fails the case instead of hanging the suite.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import signal
import tempfile
import time
from pathlib import Path
from unittest import mock

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from twolink.cli import build_parser, main

CASE_SECONDS = 30          # per case; the slowest valid cases (a GIF and a plot of one run) take about 10 s
FLOAT_ODD = ["nan", "inf", "-inf", "1e308", "-1e308", "0", "-1", "1e-300", "-0.5"]
INT_ODD = ["0", "-1", "1000000000", "-7"]
GRID_ODD = ["0:1:100000000", "nan:1:2", "1:0:2", "0:0:1", "50:2000:1", "-1:1:2", "0:1e308:2", "a:b:c", "", "1:2"]
SPAN_ODD = ["35:35", "-400:400", "nan:1", "1:0", "x", "", "0:1e308"]

# Sensible values per option, where the generic ones (1 for a number) would not do. Durations and sizes are
# kept small so that the accepted cases stay quick; the odd pools hold the big ones.
GOOD = {
    "--target": ["0.5", "1.0"], "--wall": ["1.2", "-1", "1.2", "1"], "--at": ["1.2", "0.3"], "--force": ["10"],
    "--rest": ["0.9", "0.4"], "--start": ["1.3", "-0.2"], "--start-deg": ["0", "90"], "--k": ["100"],
    "--b": ["10"], "--steps": ["3"], "--step-time": ["0.01"], "--tf": ["0.1"], "--kp": ["400"], "--kd": ["40"],
    "--ki": ["0"], "--model-error": ["0.2"], "--dt": ["0.002"], "--control-dt": ["0.002"], "--duration": ["0.06"],
    "--torque-limit": ["50", "50"], "--l1": ["1.0"], "--l2": ["0.7"], "--m1": ["1"], "--m2": ["1"],
    "--base": ["0", "0"], "--g": ["9.81"], "--stiffness": ["20000"], "--damping": ["50"], "--mu": ["0.2"],
    "--workers": ["1"], "--chunk-size": ["2"], "--dq1": ["10"], "--dq2": ["10"], "--q1": ["35:145"],
    "--q2": ["35:145"], "--until": ["0.05"], "--size": ["640", "420"], "--fps": ["60"], "--tasks": ["workspace"],
    "--gif-fps": ["5"], "x": ["0.5"], "y": ["1.0"],
}
GRID_GOOD = {"--k": "50:200:2", "--b": "5:10:2"}
NEVER = {"--fallback-demo", "--dask", "--help", "--version"}   # a whole demo render; a network connection
ALWAYS = {"--duration", "--dq1", "--dq2", "--until"}          # so that accepted cases are short ones


def _leaves(parser, path=()):
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        yield path, parser
        return
    for name, sub in subs[0].choices.items():
        yield from _leaves(sub, path + (name,))


LEAVES = dict(_leaves(build_parser()))
WORK = Path(tempfile.mkdtemp(prefix="twolink-fuzz-"))


def _files():
    """Input files for --script and --config: good ones and broken ones."""
    d = WORK / "inputs"
    d.mkdir(exist_ok=True)
    texts = {
        "good.toml": '[[events]]\nt = 0.02\nmove = [1.0, 0.5]\n[[events]]\nt = 0.03\nkey = "tab"\n',
        "arm.toml": "[arm]\nl1 = 1.0\nl2 = 0.7\n",
        "sim.toml": '[arm]\nl1 = 0.9\n[sim]\ndt = 0.002\nintegrator = "rk4"\n',
        "bool.toml": "[arm]\nl1 = true\n",
        "broken.py": "def fk(q1, q2, l1, l2:\n    return 0\n",
        "raises.py": "raise RuntimeError('at import')\n",
        "nan_law.py": "def torque(t, q, qd, goal, arm):\n    return [float('nan'), 1 / (t - t)]\n",
        "broken.toml": "[arm\nl1 = ",
        "late.toml": '[[events]]\nt = 1e12\nkey = "space"\n',
        "far.toml": '[[events]]\nt = 0.01\nmove = [1e300, -1e300]\n[[events]]\nt = 0.02\nclick = [1e10, 1e10]\n',
        "pause.toml": '[[events]]\nt = 0.0104\nkey = "space"\n[[events]]\nt = 0.0207\nkey = "space"\n',
    }
    for name, text in texts.items():
        (d / name).write_text(text)
    return {name: str(d / name) for name in texts}


FILES = _files()


def _ext(action) -> str:
    meta = action.metavar if isinstance(action.metavar, str) else ""
    if "." in meta:
        return "." + meta.split(".", 1)[1].split("|")[0]
    return ".png"


ROOT = Path(__file__).resolve().parents[1]
EXERCISES = ROOT / "examples" / "exercises"


def _path_values(action, draw):
    name = action.option_strings[0] if action.option_strings else action.dest
    ext = _ext(action)
    out = WORK / "out"
    out.mkdir(exist_ok=True)
    if name == "--controller":   # your controller: a good one, one with an error in its law, broken files
        good = [str(ROOT / "examples" / "controllers" / "pd_gravity.py")]
        odd = [FILES["broken.py"], FILES["raises.py"], FILES["nan_law.py"], FILES["arm.toml"], "", str(WORK),
               str(WORK / "missing.py"), str(ROOT / "examples" / "controllers" / "pd_gravity.py") + ":nope"]
    elif name == "--set":
        good = ["kp=100"]
        odd = ["kp", "=1", "kp=nan", "kp=1e308", "nope=1", "kp=x", ""]
    elif name == "file":    # twolink check FILE.py: a student's file, right, unfinished, wrong or broken
        good = [str(EXERCISES / "solutions" / "task0_relative.py")]
        odd = [str(EXERCISES / "task0_template.py"), str(EXERCISES / "mini_project_as_written.py"),
               FILES["broken.py"], FILES["raises.py"], FILES["arm.toml"], "", str(WORK), str(WORK / "missing.py")]
    elif name == "kernels":   # twolink warmup KERNEL ...
        good = ["sim"]
        odd = ["bogus", "", "sim,step", "_kernels"]
    elif name in ("--script", "--config"):
        good = [FILES["good.toml"] if name == "--script" else FILES["arm.toml"]]
        odd = list(FILES.values()) + ["", str(WORK), str(WORK / "missing.toml"), "/proc/x.toml"]
    elif "DIR" in str(action.metavar):
        good = [str(out / f"d{draw(st.integers(0, 3))}")]
        odd = ["", "/proc", "/proc/newdir", str(WORK / "nodir" / "sub"), FILES["arm.toml"]]
    else:
        good = [str(out / f"f{draw(st.integers(0, 5))}{ext}")]
        odd = ["", str(out), str(out) + "/", f"/proc/x{ext}", str(WORK / "nodir" / f"x{ext}"), str(out / "x.txt"),
               str(out / "noext")]
    return good, odd


@st.composite
def argv_for(draw, path):
    parser = LEAVES[path]
    argv = list(path)
    positional = []
    actions = [a for a in parser._actions if not isinstance(a, (argparse._HelpAction, argparse._VersionAction))
               and (a.option_strings[0] if a.option_strings else a.dest) not in NEVER]
    # Most cases have no odd value or one, so that the runs themselves are reached too; some have several.
    n_odd = draw(st.sampled_from([0, 0, 1, 1, 1, 2, 3])) if path not in ALWAYS_ODD else draw(st.integers(1, 3))
    odd_ones = set(draw(st.lists(st.sampled_from(range(len(actions))), min_size=n_odd, max_size=n_odd)))
    for i, action in enumerate(actions):
        name = action.option_strings[0] if action.option_strings else action.dest
        odd = i in odd_ones
        if not (action.required or odd or name in ALWAYS) and draw(st.integers(0, 9)) >= 2:
            continue   # a fifth of the other optional options appear, with sensible values
        nargs = action.nargs if isinstance(action.nargs, int) else 1
        if nargs == 0:   # a flag
            values = []
        elif action.choices is not None:
            values = [draw(st.sampled_from(["bogus", ""]) if odd else st.sampled_from(sorted(action.choices)))]
        elif str(action.metavar) == "MIN:MAX:N":
            values = [draw(st.sampled_from(GRID_ODD)) if odd else GRID_GOOD[name]]
        elif str(action.metavar) == "MIN:MAX":
            values = [draw(st.sampled_from(SPAN_ODD)) if odd else GOOD.get(name, ["35:145"])[0]]
        elif action.type in (float, int):
            pool = FLOAT_ODD if action.type is float else INT_ODD
            good = GOOD.get(name, ["1"] * nargs)
            values = [draw(st.sampled_from(pool)) if odd and (j == 0 or draw(st.booleans())) else good[j]
                      for j in range(nargs)]
        elif name == "--tasks":
            values = [draw(st.sampled_from(["", "bogus", ",", "workspace,bogus"])) if odd else "workspace"]
        else:
            good, bad = _path_values(action, draw)
            values = [draw(st.sampled_from(bad)) if odd else good[0]]
        if action.option_strings:
            argv.append(name)
            argv.extend(values)
        else:
            positional.extend(values)
    if "lab" in path and draw(st.integers(0, 9)) < 8 and "--headless" not in argv:
        argv.append("--headless")      # mostly headless: without a display the lab says so and exits 2
    # Negative positionals (reach -1 0) need "--" before them once an option could swallow them.
    return argv + (["--"] + positional if positional else [])


class Hang(Exception):
    pass


@contextlib.contextmanager
def alarm(seconds):
    def ring(signum, frame):
        raise Hang(f"the case ran for more than {seconds} s")

    old = signal.signal(signal.SIGALRM, ring)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def check_case(argv):
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    os.chdir(WORK)                  # the lab's default --save-dir "." and any relative path land here
    t0 = time.perf_counter()
    try:
        with contextlib.ExitStack() as stack:
            if argv[0] == "web":   # `twolink web` serves until Ctrl-C and opens a browser: here it only binds
                stack.enter_context(mock.patch("twolink.cli.web_cmd.serve", lambda httpd: httpd.server_close()))
                stack.enter_context(mock.patch("twolink.cli.web_cmd.open_browser", lambda url: True))
            stack.enter_context(alarm(CASE_SECONDS))
            stack.enter_context(contextlib.redirect_stdout(out))
            stack.enter_context(contextlib.redirect_stderr(err))
            code = main(argv)
    finally:
        os.chdir(cwd)
        TIMES.append((time.perf_counter() - t0, argv))
    text = err.getvalue()
    assert "Traceback" not in text and "Warning" not in text, (argv, text)
    assert code in (0, 1, 2), (argv, code, text)
    if code == 1 and argv[0] == "check":
        # `twolink check`: a function that disagrees with the model (the table says which) is exit 1
        assert "agree" in out.getvalue() or '"functions"' in out.getvalue(), (argv, out.getvalue(), text)
    elif code == 1 and text.startswith("twolink: error: your controller failed"):
        pass   # your law raised or returned NaN: exit 1 with your own frames and the time (test_simulate_custom)
    elif code == 1:
        assert text.startswith("twolink: error: simulation failed: ") and text.count("\n") == 1, (argv, text)
    if code == 2:
        last = text.splitlines()[-1]
        assert last.startswith("twolink"), (argv, text)
        # one line for the error (what came before it: clamp messages of the lab's live parameters)
        assert all(line.startswith("twolink lab: ") for line in text.splitlines()[:-1]), (argv, text)
    # Nothing half-written is left behind: no temporary output files.
    leftovers = [p for p in WORK.rglob("*.part*")]
    assert not leftovers, (argv, leftovers)
    CODES.setdefault(tuple(argv[:2]), []).append(code)
    return code


CODES: dict = {}
TIMES: list = []
COMMANDS = sorted(LEAVES)
EXAMPLES = {("demo",): 8, ("sweep", "spring"): 10, ("lab",): 16, ("realaigym", "run"): 8,
            ("realaigym", "robustness"): 8}
# TWOLINK_FUZZ_EXAMPLES=500 runs a deeper fuzz by hand; the suite's default keeps the file to well under a minute.
DEFAULT_EXAMPLES = int(os.environ.get("TWOLINK_FUZZ_EXAMPLES", "16"))
if "TWOLINK_FUZZ_EXAMPLES" in os.environ:
    EXAMPLES = {k: DEFAULT_EXAMPLES for k in EXAMPLES}
# A whole demo takes a minute: its cases always hold an odd value (the valid run is tested in test_app_cli).
ALWAYS_ODD = {("demo",)}


@pytest.mark.parametrize("path", COMMANDS, ids=" ".join)
def test_cli_fuzz(path):
    # No shrinking: a failing case is reported as it was drawn (shrinking a slow CLI case takes minutes).
    @settings(max_examples=EXAMPLES.get(path, DEFAULT_EXAMPLES), deadline=None, derandomize=True, database=None,
              phases=[Phase.explicit, Phase.generate], print_blob=False,
              suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
    @given(argv=argv_for(path))
    def run(argv):
        check_case(argv)

    run()
    codes = [c for k, v in CODES.items() if tuple(k[:len(path)]) == path for c in v]
    print(path, {c: codes.count(c) for c in sorted(set(codes))})
    slow = sorted(TIMES, key=lambda x: x[0])[-3:]
    print("slowest", [(round(t, 2), " ".join(a)) for t, a in slow], "total", round(sum(t for t, _ in TIMES), 1))
    TIMES.clear()


def test_the_fuzzer_builds_its_cases_from_the_parser():
    # Every leaf command, and each one's own options, are found in the parser itself.
    assert set(COMMANDS) == {("simulate", "follow"), ("simulate", "wall"), ("simulate", "spring"),
                             ("sweep", "spring"), ("workspace",), ("reach",), ("lab",), ("demo",),
                             ("export",), ("check",), ("warmup",), ("course", "export"),
                             ("simulate", "custom"), ("realaigym", "score"), ("realaigym", "run"),
                             ("realaigym", "robustness"),
                             ("web",)}
    options = {o for a in LEAVES[("simulate", "wall")]._actions for o in a.option_strings}
    assert {"--wall", "--mu", "--csv", "--gif", "--torque-limit", "--config"} <= options
