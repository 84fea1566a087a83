"""``twolink export mjcf|urdf``: the files it writes, loaded back, and its exit codes."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from twolink import Arm, cli
from twolink.workspace import JointLimits


def run(capsys, *argv):
    code = cli.main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_mjcf_is_the_arms_file_with_limits_in_radians(capsys, tmp_path):
    out = tmp_path / "arm.xml"
    code, stdout, err = run(capsys, "export", "mjcf", "--l1", "0.9", "--m2", "0.5", "--base", "0.1", "-0.2",
                            "--g", "3.5", "--q1", "-30:30", "--q2", "10:150", "--timestep", "0.0005", "--out",
                            str(out))
    assert code == 0, err
    assert stdout.startswith(f"wrote {out}")
    arm = Arm(0.9, 0.7, 1.0, 0.5, g=3.5, base=(0.1, -0.2))
    lim = JointLimits((math.radians(-30.0), math.radians(30.0)), (math.radians(10.0), math.radians(150.0)))
    assert out.read_text() == arm.to_mjcf(lim, timestep=5e-4)
    mujoco = pytest.importorskip("mujoco")
    model = mujoco.MjModel.from_xml_string(out.read_text())
    np.testing.assert_allclose(model.jnt_range, np.radians([[-30.0, 30.0], [10.0, 150.0]]), rtol=1e-15)
    assert model.opt.timestep == 5e-4


def test_mjcf_absolute_limits_and_config_file(capsys, tmp_path):
    cfg = tmp_path / "arm.toml"
    cfg.write_text("[arm]\nl1 = 0.6\nl2 = 0.4\nm1 = 2.0\nm2 = 1.0\nlc2 = 0.3\nI2 = 0.02\n")
    out = tmp_path / "arm.xml"
    code, _, err = run(capsys, "export", "mjcf", "--config", str(cfg), "--q1", "35:145", "--q2", "35:145",
                       "--angles", "absolute", "--out", str(out))
    assert code == 0, err
    arm = Arm(0.6, 0.4, 2.0, 1.0, lc2=0.3, I2=0.02)
    assert out.read_text() == arm.to_mjcf(JointLimits.mini_project())


def test_urdf_z_up_loads_in_pinocchio(capsys, tmp_path):
    pin = pytest.importorskip("pinocchio")
    out = tmp_path / "arm.urdf"
    code, _, err = run(capsys, "export", "urdf", "--z-up", "--effort", "30", "--q2", "-90:90", "--out", str(out))
    assert code == 0, err
    model = pin.buildModelFromXML(out.read_text())
    assert [j.shortname() for j in model.joints[1:]] == ["JointModelRUBZ", "JointModelRZ"]
    np.testing.assert_allclose([model.lowerPositionLimit[-1], model.upperPositionLimit[-1]],
                               [-math.pi / 2, math.pi / 2], rtol=1e-15)
    assert model.effortLimit[-1] == 30.0
    # the default arm, gravity along world -z
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    data = model.createData()
    q = np.array([0.3, -0.4])
    qp = np.array([math.cos(q[0]), math.sin(q[0]), q[1]])
    np.testing.assert_allclose(pin.rnea(model, data, qp, np.zeros(2), np.zeros(2)), arm.gravity(q),
                               rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("argv, words", [
    (["export", "mjcf", "--out", "arm.urdf"], "--out for mjcf must name a .xml file"),
    (["export", "urdf", "--out", "arm.txt"], "--out for urdf must name a .urdf or .xml file"),
    (["export", "urdf", "--q2", "35:145", "--angles", "absolute", "--out", "a.urdf"], "URDF cannot express"),
    (["export", "mjcf", "--z-up", "--out", "a.xml"], "--z-up does not apply to mjcf"),
    (["export", "urdf", "--timestep", "0.01", "--out", "a.urdf"], "--timestep does not apply to urdf"),
    (["export", "mjcf", "--timestep", "0", "--out", "a.xml"], "timestep must be in (0, inf), got 0"),
    (["export", "urdf", "--effort", "-1", "--out", "a.urdf"], "effort must be in (0, inf), got -1"),
    (["export", "mjcf", "--q1", "30:-30", "--out", "a.xml"], "--q1 must have MIN <= MAX"),
    (["export", "mjcf", "--q1", "a:b", "--out", "a.xml"], "--q1: 'a' is not a number"),
    # MuJoCo refuses a range of zero width: refused here, before a file is written
    (["export", "mjcf", "--l1", "-1", "--out", "a.xml"], "l1 must be in [0.001, 1000] m, got -1"),
    (["export", "stl", "--out", "a.stl"], "invalid choice: 'stl'"),
    (["export", "mjcf"], "--out"),
    (["export", "mjcf", "--out", "no/such/dir/a.xml"], "cannot write --out no/such/dir/a.xml: No such file"),
    (["export", "mjcf", "--q1", "0:0", "--out", "a.xml"], "--q1 0:0 is an empty range: MJCF needs MIN < MAX (deg)"),
    (["export", "mjcf", "--q2", "10:10", "--angles", "absolute", "--out", "a.xml"], "--q2 10:10 is an empty range"),
    (["export", "mjcf", "--q1=-1e9:1e9", "--out", "a.xml"],
     "--q1 MIN must be in [-5.72958e+07, 5.72958e+07] deg, got -1e+09"),
    (["export", "urdf", "--q2", "0:2e8", "--out", "a.urdf"], "--q2 MAX must be in [-5.72958e+07, 5.72958e+07] deg"),
])
def test_bad_input_exits_2_with_one_line(capsys, tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    code, stdout, err = run(capsys, *argv)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], err
    assert "Traceback" not in err and stdout == ""
    assert not any(tmp_path.iterdir())                 # nothing half-written


def test_negative_range_from_a_real_shell(tmp_path):
    # `--q1 -30:30` (a value that starts with "-") through the installed entry point
    out = tmp_path / "a.xml"
    res = subprocess.run([sys.executable, "-m", "twolink", "export", "mjcf", "--q1", "-30:30", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert f'range="{math.radians(-30.0)!r} {math.radians(30.0)!r}"' in out.read_text()


def test_an_empty_mjcf_range_is_refused_by_the_library_and_urdf_still_loads(capsys, tmp_path):
    # MuJoCo refuses min = max ("range[0] should be smaller than range[1]"): the library says so first.
    mujoco = pytest.importorskip("mujoco")
    arm = Arm(1.0, 0.8, 1.0, 1.0)
    for lim, what in ((JointLimits((0.0, 0.0), None), "q1 range"), (JointLimits(None, (0.3, 0.3)), "q2 range"),
                      (JointLimits(None, (0.2, 0.2), "absolute"), r"q1 + q2")):
        with pytest.raises(ValueError, match=r"joint_limits: the " + what.replace("+", r"\+") + r".* is empty"):
            arm.to_mjcf(lim)
    mujoco.MjModel.from_xml_string(arm.to_mjcf(JointLimits((0.0, 1e-9), None)))   # a narrow range still loads
    # URDF accepts a joint held still (lower = upper): Pinocchio loads it
    pin = pytest.importorskip("pinocchio")
    out = tmp_path / "a.urdf"
    code, _, err = run(capsys, "export", "urdf", "--q1", "20:20", "--out", str(out))
    assert code == 0, err
    model = pin.buildModelFromXML(out.read_text())
    assert model.lowerPositionLimit[0] == model.upperPositionLimit[0] == math.radians(20.0)
