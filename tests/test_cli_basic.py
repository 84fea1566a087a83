"""The twolink command line: --help, --version, exit codes and the shared option helpers."""

from __future__ import annotations

import importlib
import json
import math
import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink import Arm, cli
from twolink.cli import _common
from twolink.sim import INTEGRATORS, SimulationError


def run(*args):
    return subprocess.run([sys.executable, "-m", "twolink", *args], capture_output=True, text=True, timeout=120)


def test_help():
    res = run("--help")
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("usage: twolink")
    assert "--version" in res.stdout and "degrees" in res.stdout
    assert res.stderr == ""


def test_version():
    res = run("--version")
    assert res.returncode == 0
    assert res.stdout.strip() == f"twolink {twolink.__version__}"
    assert re.fullmatch(r"\d+\.\d+\.\d+([.-]?\w+)?", twolink.__version__)


def test_console_script_installed():
    script = Path(sys.executable).with_name("twolink")
    if not script.exists():
        pytest.skip("console script not installed next to this interpreter")
    res = subprocess.run([str(script), "--version"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0 and res.stdout.strip() == f"twolink {twolink.__version__}"


@pytest.mark.parametrize("args, word", [(["frobnicate"], "frobnicate"), (["--frob"], "--frob")])
def test_usage_errors_exit_2_with_one_line(args, word):
    res = run(*args)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert word in lines[0] and lines[0].startswith("twolink")
    assert "Traceback" not in res.stderr and res.stdout == ""


def test_no_command_prints_help(capsys):
    assert cli.main([]) == 0
    assert capsys.readouterr().out.startswith("usage: twolink")


@pytest.fixture
def fake_cli(monkeypatch):
    """A stand-in subcommand module, so main()'s error mapping is tested on its own."""
    mod = types.ModuleType("twolink_test_fake_cmd")
    calls = {}

    def handler(args):
        calls["arm"] = _common.arm_from_args(args)
        calls["args"] = args
        if args.fail == "value":
            raise ValueError("bad thing:\n  on two lines")
        if args.fail == "os":
            raise FileNotFoundError(2, "No such file or directory", "out/x.csv")
        if args.fail == "key":
            raise KeyboardInterrupt
        if args.fail == "sim":
            raise SimulationError("the run diverged at t = 0.25 s\n  (joint rates not finite)", t=0.25)
        if args.fail == "runtime":
            raise RuntimeError("a bug, not a diverging run")
        return 0

    def register(sub):
        p = sub.add_parser("fake", help="a test command")
        _common.add_arm_args(p)
        _common.add_output_args(p)
        p.add_argument("--fail", choices=["value", "os", "key", "sim", "runtime"])
        p.add_argument("--count", type=int, default=1)
        p.set_defaults(handler=handler)

    mod.register = register
    monkeypatch.setitem(sys.modules, mod.__name__, mod)
    monkeypatch.setattr(cli, "COMMANDS", (mod.__name__,))
    return calls


def test_subcommand_gets_arm_from_options(fake_cli, tmp_path):
    cfg = tmp_path / "a.toml"
    cfg.write_text("[arm]\nl1 = 2.0\nm1 = 4.0\nbase = [1.0, 2.0]\n")
    assert cli.main(["fake", "--config", str(cfg), "--l2", "0.5", "--g", "0"]) == 0
    assert fake_cli["arm"] == Arm(2.0, 0.5, 4.0, 1.0, g=0.0, base=(1.0, 2.0))
    assert cli.main(["fake", "--base", "0.5", "-0.5", "--json", "--csv", "o.csv"]) == 0
    assert fake_cli["arm"] == Arm(1.0, 0.7, 1.0, 1.0, base=(0.5, -0.5))
    assert fake_cli["args"].json is True and fake_cli["args"].csv == "o.csv"


@pytest.mark.parametrize("argv, match", [
    (["fake", "--fail", "value"], r"^twolink: error: bad thing: on two lines$"),
    (["fake", "--fail", "os"], r"^twolink: error: \[Errno 2\] No such file or directory: 'out/x\.csv'$"),
    (["fake", "--l1", "-1"], r"^twolink: error: l1 must be in \[0\.001, 1000\] m, got -1$"),
    (["fake", "--count", "many"], r"^twolink fake: argument --count: invalid int value: 'many'$"),
    (["fake", "--config", "/nonexistent/c.toml"],
     r"^twolink: error: config file '/nonexistent/c\.toml' cannot be read"),
    (["fake", "--fail", "nope"], r"^twolink fake: argument --fail: invalid choice: 'nope'"),
    (["fake", "extra"], r"^twolink: unrecognized arguments: extra$"),
])
def test_errors_become_one_line_and_exit_2(fake_cli, capsys, argv, match):
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.search(match, err.strip()), err


def test_keyboard_interrupt_exits_130(fake_cli):
    assert cli.main(["fake", "--fail", "key"]) == 130


def test_simulation_error_becomes_one_line_and_exit_1(fake_cli, capsys):
    assert cli.main(["fake", "--fail", "sim"]) == 1
    err = capsys.readouterr().err
    assert err == "twolink: error: simulation failed: the run diverged at t = 0.25 s (joint rates not finite)\n"


def test_other_runtime_errors_are_not_taken_for_a_diverged_run(fake_cli):
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["fake", "--fail", "runtime"])


def test_every_listed_command_module_exists():
    for name in cli.COMMANDS:
        assert hasattr(importlib.import_module(name), "register"), name


def test_building_the_parser_imports_no_heavy_module():
    code = ("import sys; from twolink import cli; cli.build_parser(); "
            "print(sorted(m for m in ('numba', 'matplotlib', 'pygame', 'scipy') if m in sys.modules))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


def test_the_simulation_commands_import_no_scipy():
    """scipy.linalg costs a start-up ~0.3 s; only LQR's gain design needs it, and imports it there."""
    code = ("import sys; import twolink.control, twolink.sim, twolink.sweep, twolink.trajectory, twolink.workspace; "
            "from twolink.cli import simulate_cmd, sweep_cmd; "
            "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


@pytest.mark.parametrize("argv", [["simulate", "follow", "--target", "1", "1"],
                                  ["sweep", "spring", "--k", "0:1:2", "--b", "0:1:2", "--start", "1", "0",
                                   "--rest", "1", "0.2", "--out", "m.png"]])
def test_integrator_choices_are_the_simulators(argv, capsys):
    parser = cli.build_parser()
    for name in INTEGRATORS:
        assert parser.parse_args([*argv, "--integrator", name]).integrator == name
    assert cli.main([*argv, "--integrator", "euler"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'euler' (choose from " + ", ".join(map(repr, INTEGRATORS)) + ")" in err


def test_sim_settings_checks_the_configs_integrator(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[sim]\nintegrator = "euler"\n')
    args = cli.build_parser().parse_args(["simulate", "follow", "--target", "1", "1", "--config", str(cfg)])
    with pytest.raises(ValueError, match=r"^integrator must be one of rk4, semi-implicit-euler, dop853, got 'euler'$"):
        _common.sim_settings(args, 1.0)
    cfg.write_text('[sim]\nintegrator = "dop853"\ndt = 0.002\n')
    args = cli.build_parser().parse_args(["simulate", "follow", "--target", "1", "1", "--config", str(cfg)])
    assert _common.sim_settings(args, 1.5) == {"dt": 0.002, "integrator": "dop853", "control_dt": None,
                                                "duration": 1.5, "steps": 750, "torque_limits": None}


def test_parse_span_and_grid():
    assert _common.parse_span("--x", "-1:2.5") == (-1.0, 2.5)
    assert _common.parse_grid("--q1", "0:90:7") == (0.0, 90.0, 7)
    for text, match in [("1", r"--x must be MIN:MAX, got '1'"), ("a:2", r"--x: 'a' is not a number in 'a:2'"),
                        ("3:1", r"--x must have MIN <= MAX, got '3:1'"), ("0:inf", r"'inf' is not a finite number")]:
        with pytest.raises(ValueError, match=match):
            _common.parse_span("--x", text)
    for text, match in [("0:1", r"--g must be MIN:MAX:N, got '0:1'"), ("0:1:x", r"N must be an integer >= 1, got 'x'"),
                        ("0:1:0", r"N must be an integer >= 1, got 0 in '0:1:0'"), ("1:0:3", r"MIN <= MAX"),
                        ("0:nan:3", r"'nan' is not a finite number")]:
        with pytest.raises(ValueError, match=match):
            _common.parse_grid("--g", text)


def test_rad_and_print_json(capsys):
    np.testing.assert_allclose(_common.rad([180.0, 90.0]), [math.pi, math.pi / 2])
    _common.print_json({"a": np.arange(3), "b": np.float64(1.5), "c": [np.nan, np.inf, 1.0], "d": (np.int64(2),),
                        "e": {"f": -np.inf}})
    out = capsys.readouterr().out
    assert json.loads(out) == {"a": [0, 1, 2], "b": 1.5, "c": [None, None, 1.0], "d": [2], "e": {"f": None}}
