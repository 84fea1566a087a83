"""Joint friction from a config file and the command line.

The arm's viscous damping ``b1, b2`` and Coulomb friction ``cf1, cf2`` (and the rotor ``Ir, gr``) are
config ``[arm]`` keys and, for the commands that simulate an arm, the options ``--joint-damping B1 B2``
and ``--joint-friction CF1 CF2``. Checked: the CLI's run equals the library's on the same frictional
arm, and differs from the frictionless one; the sweep's compiled metrics on a frictional arm equal
``simulate spring``'s on that arm (two separate code paths); options that would do nothing are refused.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main
from twolink.config import arm_from_config, load_config

SPRING = ["simulate", "spring", "--k", "400", "--b", "15", "--rest", "0.9", "0.6", "--start", "1.3", "-0.4",
          "--duration", "1.0", "--json"]


def _json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_config_takes_the_friction_keys(tmp_path):
    path = tmp_path / "arm.toml"
    path.write_text("[arm]\nb1 = 0.2\nb2 = 0.1\ncf1 = 0.05\ncf2 = 0.03\nIr = 0.001\ngr = 6.0\n")
    arm = arm_from_config(load_config(path))
    assert (arm.b1, arm.b2, arm.cf1, arm.cf2, arm.Ir, arm.gr) == (0.2, 0.1, 0.05, 0.03, 0.001, 6.0)
    # the command-line options win over the file
    arm = arm_from_config(load_config(path), b1=0.4)
    assert (arm.b1, arm.b2) == (0.4, 0.1)


def test_simulate_spring_runs_the_frictional_arm(capsys):
    damped = _json(capsys, SPRING + ["--joint-damping", "0.5", "0.3", "--joint-friction", "0.2", "0.1"])
    plain = _json(capsys, SPRING)
    arm = tl.Arm(1.0, 0.7, 1.0, 1.0, b1=0.5, b2=0.3, cf1=0.2, cf2=0.1)
    ctrl = tl.control.Impedance(rest=(0.9, 0.6), k=400.0, b=15.0)
    q0 = arm.ik((1.3, -0.4))
    res = tl.simulate(arm, ctrl, q0=q0, duration=1.0, dt=0.001)
    np.testing.assert_allclose(damped["final_ee"], res.ee[-1], rtol=0, atol=1e-12)
    # joint friction changes the motion: the overshoot differs by more than rounding
    assert abs(damped["overshoot"] - plain["overshoot"]) > 1e-3


def test_the_sweep_on_a_frictional_arm_matches_simulate(capsys, tmp_path):
    csv = tmp_path / "s.csv"
    assert main(["sweep", "spring", "--k", "400:400:1", "--b", "15:15:1", "--start", "1.3", "-0.4",
                 "--rest", "0.9", "0.6", "--duration", "1.0", "--joint-damping", "0.5", "0.3",
                 "--joint-friction", "0.2", "0.1", "--out", str(tmp_path / "s.png"), "--csv", str(csv)]) == 0
    capsys.readouterr()
    row = np.genfromtxt(csv, delimiter=",", names=True)
    single = _json(capsys, SPRING + ["--joint-damping", "0.5", "0.3", "--joint-friction", "0.2", "0.1"])
    assert float(row["overshoot"]) == pytest.approx(single["overshoot"], rel=1e-9)
    assert float(row["final_error"]) == pytest.approx(single["final_error"], rel=1e-6, abs=1e-12)


@pytest.mark.parametrize("argv, message", [
    (["simulate", "follow", "--target", "0.5", "1.0", "--mode", "kinematic", "--joint-damping", "1", "1"],
     "--joint-damping does not apply to --mode kinematic"),
    (["simulate", "follow", "--target", "0.5", "1.0", "--joint-friction", "-1", "0"],
     "cf1 must be in [0, "),
])
def test_bad_friction_options_exit_2_with_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [["workspace", "--joint-damping", "1", "1"], ["lab", "--joint-friction", "1", "1"]])
def test_commands_without_dynamics_take_no_friction_option(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "unrecognized arguments: " + " ".join(argv[1:]) in err and err.count("\n") == 1
