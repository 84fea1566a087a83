"""``twolink simulate``: JSON reports against independent numbers, output files, bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)  # the CLI's default arm


def run_json(argv, capsys):
    rc = main(argv + ["--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    return json.loads(out)


def test_follow_dynamic_reaches_the_target(capsys):
    out = run_json(["simulate", "follow", "--target", "0.5", "-1.0", "--tf", "0.4", "--duration", "0.8"], capsys)
    for key in ("target", "reached", "final_ee", "final_q", "final_error", "settle_time", "max_abs_torque"):
        assert key in out
    assert out["reached"] == [0.5, -1.0]
    assert out["final_error"] < 1e-3
    assert 0.0 < out["settle_time"] < 0.8
    # SI and radians: the final angles put the tip on the target.
    np.testing.assert_allclose(ARM.fk(out["final_q"]), [0.5, -1.0], atol=1e-3)
    # The initial pose is --start-deg's default 0 90 degrees: the first torque holds it against gravity.
    assert len(out["max_abs_torque"]) == 2 and min(out["max_abs_torque"]) > 0


def test_follow_out_of_reach_goes_to_the_closest_point(capsys):
    out = run_json(["simulate", "follow", "--target", "0", "3", "--mode", "kinematic", "--steps", "5",
                    "--step-time", "0.01", "--duration", "0.1"], capsys)
    np.testing.assert_allclose(out["reached"], [0.0, 1.7], atol=1e-12)
    assert out["final_error"] < 1e-12  # kinematic: exact
    assert out["max_abs_torque"] is None
    assert out["target_clamped"] is True


def test_follow_start_is_in_degrees(tmp_path, capsys):
    npz = tmp_path / "run.npz"
    rc = main(["simulate", "follow", "--target", "1.0", "0.5", "--start-deg", "30", "-45", "--duration", "0.01",
               "--npz", str(npz)])
    capsys.readouterr()
    assert rc == 0
    np.testing.assert_allclose(np.load(npz)["q"][0], np.radians([30.0, -45.0]), atol=1e-15)


def test_follow_model_error_leaves_an_offset(capsys):
    out = run_json(["simulate", "follow", "--target", "0.5", "-1.0", "--tf", "0.4", "--duration", "1.0",
                    "--model-error", "0.2"], capsys)
    assert 1e-3 < out["final_error"] < 0.015


def test_wall_regulates_the_force(capsys):
    out = run_json(["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "10",
                    "--tf", "0.5", "--duration", "2.0"], capsys)
    for key in ("contact_point", "normal", "force", "normal_force", "final_q", "torques", "static_torques"):
        assert key in out
    np.testing.assert_allclose(out["normal"], [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(out["contact_point"], [1.2, 0.3])
    assert out["normal_force"] == pytest.approx(10.0, rel=0.01)
    q = np.array(out["final_q"])
    np.testing.assert_allclose(out["static_torques"], ARM.jacobian(q).T @ np.array(out["force"]), atol=1e-9)
    np.testing.assert_allclose(out["torques"], np.array(out["static_torques"]) + ARM.gravity(q), atol=1e-3)


def test_spring_reports_the_damping_ratio(capsys):
    out = run_json(["simulate", "spring", "--k", "400", "--b", "20", "--rest", "0.9", "0.4", "--start",
                    "1.1", "0.2", "--duration", "1.5"], capsys)
    for key in ("rest", "start", "final_ee", "final_error", "overshoot", "settle_time", "damping_ratio"):
        assert key in out
    # Independent effective mass at the rest pose: Lambda = J^-T M J^-1.
    q = ARM.ik([0.9, 0.4])
    Jinv = np.linalg.inv(ARM.jacobian(q))
    m_heavy = np.linalg.eigvalsh(Jinv.T @ ARM.mass_matrix(q) @ Jinv)[-1]
    assert out["damping_ratio"] == pytest.approx(20.0 / (2 * np.sqrt(400.0 * m_heavy)), rel=1e-9)
    assert out["overshoot"] > 0.0  # underdamped
    assert out["final_error"] < 0.01


def test_config_sim_section_and_override(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[arm]\nl1 = 1.0\nl2 = 1.0\n[sim]\ndt = 0.002\nintegrator = "semi-implicit-euler"\n'
                   "duration = 0.2\n")
    out = run_json(["simulate", "spring", "--k", "100", "--b", "10", "--rest", "1.0", "0.5", "--start", "1.2",
                    "0.3", "--config", str(cfg)], capsys)
    assert out["dt"] == 0.002 and out["integrator"] == "semi-implicit-euler"
    assert out["duration"] == pytest.approx(0.2)
    out = run_json(["simulate", "spring", "--k", "100", "--b", "10", "--rest", "1.0", "0.5", "--start", "1.2",
                    "0.3", "--config", str(cfg), "--dt", "0.001"], capsys)
    assert out["dt"] == 0.001


def test_output_files(tmp_path, capsys):
    files = {ext: tmp_path / f"run.{ext}" for ext in ("csv", "npz", "png", "gif")}
    rc = main(["simulate", "follow", "--target", "0.2", "1.2", "--tf", "0.3", "--duration", "0.5",
               "--csv", str(files["csv"]), "--npz", str(files["npz"]), "--plot", str(files["png"]),
               "--gif", str(files["gif"])])
    out, _ = capsys.readouterr()
    assert rc == 0 and "follow (dynamic)" in out
    data = np.genfromtxt(files["csv"], delimiter=",", names=True)
    assert len(data) == 501
    np.testing.assert_allclose(data["t"][-1], 0.5)
    from PIL import Image

    with Image.open(files["png"]) as im:
        assert im.size[0] > 500
    with Image.open(files["gif"]) as im:
        assert im.n_frames > 5


def test_console_script_exit_status_and_one_line():
    proc = subprocess.run([sys.executable, "-m", "twolink", "simulate", "spring", "--k", "-5", "--b", "1",
                           "--rest", "1", "0", "--start", "1.2", "0"], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    assert "k must be in [0, inf), got -5" in proc.stderr


BAD = [
    # missing arguments
    (["simulate", "follow"], "--target"),
    (["simulate", "wall", "--at", "1", "0", "--force", "5"], "--wall"),
    (["simulate", "spring", "--k", "1", "--b", "1", "--rest", "1", "0"], "--start"),
    (["simulate"], "SCENARIO"),
    # not a number
    (["simulate", "follow", "--target", "a", "1"], "invalid float value"),
    (["simulate", "spring", "--k", "ten", "--b", "1", "--rest", "1", "0", "--start", "1.2", "0"], "invalid float"),
    (["simulate", "follow", "--target", "1", "0", "--steps", "2.5", "--mode", "kinematic"], "invalid int value"),
    # negative k or b
    (["simulate", "spring", "--k", "-1", "--b", "1", "--rest", "1", "0", "--start", "1.2", "0"],
     r"k must be in [0, inf), got -1"),
    (["simulate", "spring", "--k", "1", "--b", "-2", "--rest", "1", "0", "--start", "1.2", "0"],
     r"b must be in [0, inf), got -2"),
    # dt <= 0
    (["simulate", "follow", "--target", "1", "0", "--dt", "0"], "dt must be in (0, inf), got 0"),
    (["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0", "--force", "5", "--dt", "-0.001"],
     "dt must be in (0, inf), got -0.001"),
    # zero-length wall
    (["simulate", "wall", "--wall", "1.2", "0", "1.2", "0", "--at", "1.2", "0", "--force", "5"],
     "wall must have a nonzero length"),
    # N <= 0 and tf <= 0
    (["simulate", "follow", "--target", "1", "0", "--mode", "kinematic", "--steps", "0"],
     "steps must be an integer in [1, inf), got 0"),
    (["simulate", "follow", "--target", "1", "0", "--mode", "kinematic", "--steps", "-3"],
     "steps must be an integer in [1, inf), got -3"),
    (["simulate", "follow", "--target", "1", "0", "--tf", "0"], "tf must be in (0, inf), got 0"),
    (["simulate", "follow", "--target", "1", "0", "--tf", "-1"], "tf must be in (0, inf), got -1"),
    (["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0", "--force", "5", "--tf", "0"],
     r"tf must be in (0, inf)"),
    # other bad values
    (["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0", "--force", "0"],
     "force must be in (0, inf), got 0"),
    (["simulate", "wall", "--wall", "2.5", "-1", "2.5", "1", "--at", "2.5", "0", "--force", "5"], "out of reach"),
    (["simulate", "spring", "--k", "1", "--b", "1", "--rest", "1", "0", "--start", "3", "0"], "start: point (3, 0)"),
    (["simulate", "follow", "--target", "1", "0", "--duration", "0"], "duration must be in (0, inf), got 0"),
    (["simulate", "follow", "--target", "1", "0", "--l1", "-1"], "l1 must be in [0.001, 1000] m, got -1"),
    (["simulate", "follow", "--target", "1", "0", "--torque-limit", "5", "-1"], "torque-limit T2"),
    (["simulate", "follow", "--target", "1", "0", "--torque-limit", "0", "0"], "at least one joint must be actuated"),
    (["simulate", "follow", "--target", "1", "0", "--integrator", "euler"], "invalid choice"),
]


@pytest.mark.parametrize("argv, match", BAD, ids=[" ".join(a[:3]) + f" [{i}]" for i, (a, _) in enumerate(BAD)])
def test_bad_input_exits_2_with_one_line(argv, match, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 2
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    assert match in err, err


@pytest.mark.parametrize("content, match", [
    ("[sim\ndt = ", "is not valid TOML"),
    ("[sim]\ndt = -1.0\n", "dt must be in (0, inf), got -1"),
    ("[sim]\nstep = 0.1\n", "unknown key 'step' in [sim]"),
    ('[sim]\nintegrator = "leapfrog"\n', "integrator must be one of"),
])
def test_bad_config_exits_2(tmp_path, content, match, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(content)
    rc = main(["simulate", "follow", "--target", "1", "0", "--duration", "0.01", "--config", str(cfg)])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and match in err, err


def test_unreadable_config_exits_2(tmp_path, capsys):
    rc = main(["simulate", "follow", "--target", "1", "0", "--config", str(tmp_path / "missing.toml")])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "cannot be read" in err


def test_diverging_run_exits_1_with_one_line(capsys):
    # An undamped spring sampled at 7 ms: allowed by the guard (rate * dt < 2) but a held
    # undamped spring gains energy every step, so the run diverges.
    rc = main(["simulate", "spring", "--k", "20000", "--b", "0", "--rest", "0.9", "0.4", "--start", "1.1", "0.2",
               "--dt", "0.007", "--duration", "5"])
    _, err = capsys.readouterr()
    assert rc == 1
    assert err.count("\n") == 1 and "simulation failed" in err and "diverged at t = " in err


def test_gains_too_stiff_for_dt_exit_2(capsys):
    rc = main(["simulate", "spring", "--k", "1e7", "--b", "0", "--rest", "0.9", "0.4", "--start", "1.1", "0.2"])
    _, err = capsys.readouterr()
    assert rc == 2 and err.count("\n") == 1 and "too stiff for a control period of 0.001 s" in err


def test_a_zero_torque_limit_makes_a_passive_joint(tmp_path, capsys):
    out = tmp_path / "run.csv"
    rc = main(["simulate", "follow", "--target", "1", "0.5", "--torque-limit", "0", "5", "--duration", "0.2",
               "--csv", str(out)])
    assert rc == 0, capsys.readouterr().err
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert np.all(data["tau1"] == 0.0) and np.max(np.abs(data["tau2"])) > 0.1
