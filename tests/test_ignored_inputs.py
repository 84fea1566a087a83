"""Inputs are never silently ignored, renamed or misread (issue 13, item 9).

Each case was accepted by the old code with exit 0 while the input did nothing (or something else): a lab
``--mode`` for another scene, kinematic ``simulate follow --path line``, dynamic ``--steps``, ``--config ""``,
``--k 50:2000:1`` (MAX dropped), ``l1 = true`` (taken as 1.0), ``--workers`` with ``--dask``, ``--colour``
without ``--out``. Odd output: ``(+nan %)``, ``got np.float64(nan)``, numpy RuntimeWarnings on stderr, and the
lab's P figure starting with a torque of 0 at t = 0. (Renamed and unchecked output paths are in
test_outputs.py.)
"""

import json
import warnings

import numpy as np
import pytest

import twolink as tl
from twolink.cli import main

FOLLOW = ["simulate", "follow", "--target", "0.5", "1.0", "--duration", "0.05"]


@pytest.mark.parametrize("argv, message", [
    (["lab", "--headless", "--mode", "drag", "--scene", "follow"],
     "--mode drag does not apply to the follow scene the lab starts in (its modes are kinematic and dynamic)"),
    (["lab", "--headless", "--mode", "kinematic", "--scene", "spring"],
     "--mode kinematic does not apply to the spring scene the lab starts in (its modes are location and drag)"),
    (["lab", "--headless", "--mode", "drag", "--scene", "wall"], "the wall scene the lab starts in (it has no modes)"),
    (["lab", "--headless", "--fallback-demo", "d"], "--fallback-demo does not apply with --headless"),
    (FOLLOW + ["--mode", "kinematic", "--path", "line"],
     "--path does not apply to --mode kinematic (it is for --mode dynamic)"),
    (FOLLOW + ["--mode", "kinematic", "--model-error", "0.2"], "--model-error does not apply to --mode kinematic"),
    (FOLLOW + ["--mode", "kinematic", "--torque-limit", "5", "5"], "--torque-limit does not apply to --mode kinem"),
    (FOLLOW + ["--mode", "kinematic", "--integrator", "dop853"], "--integrator does not apply to --mode kinematic"),
    (FOLLOW + ["--steps", "10"], "--steps does not apply to --mode dynamic (it is for --mode kinematic)"),
    (FOLLOW + ["--step-time", "0.1"], "--step-time does not apply to --mode dynamic"),
    (FOLLOW + ["--config", ""], "--config: the path is empty"),
    (["workspace", "--colour", "manipulability"], "--colour does not apply without --out"),
    (["sweep", "spring", "--k", "50:2000:1", "--b", "0:100:3", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
      "--out", "m.png"], "--k: N = 1 would keep MIN only and drop MAX"),
    (["sweep", "spring", "--k", "50:200:2", "--b", "0:100:3", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
      "--out", "m.png", "--workers", "2", "--dask", "tcp://127.0.0.1:1"], "--workers does not apply with --dask"),
    (FOLLOW + ["--kp", "nan"], "kp must be a finite number in (0, inf), got nan"),
    (FOLLOW + ["--base", "1e300", "0"], "base must have |x|, |y| <= 1e+06 m"),
])
def test_an_input_that_would_do_nothing_is_an_error(tmp_path, capsys, monkeypatch, argv, message):
    monkeypatch.chdir(tmp_path)
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert message in err and "np.float64" not in err


@pytest.mark.parametrize("extra, message", [
    (["--csv", ""], "--csv: the path is empty"),
    (["--plot", ""], "--plot: the path is empty"),
    (["--plot", "adir"], "--plot: 'adir' is a folder; give a file name ending in .png, .svg or .pdf"),
    (["--csv", "adir/"], "--csv: 'adir/' is a folder"),
    (["--npz", "x.txt"], "--npz must name a .npz file (NumPy archive), got 'x.txt'"),
    (["--gif", "x.png"], "--gif must name a .gif file (animated GIF), got 'x.png'"),
    (["--config", "adir"], "--config: 'adir' is a folder, not a file"),
])
def test_empty_paths_folders_and_other_formats_are_refused(tmp_path, capsys, monkeypatch, extra, message):
    # The old code did nothing for "" (exit 0), wrote adir.png, x.txt.npz, and a PNG named x.png for --gif.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "adir").mkdir()
    assert main(FOLLOW + extra) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"] and not list((tmp_path / "adir").iterdir())


@pytest.mark.parametrize("extra, message", [
    (["--screenshot", "x.txt"], "--screenshot must name a .png file (PNG image), got 'x.txt'"),
    (["--report", ""], "--report: the path is empty"),
    (["--script", ""], "--script: the path is empty"),
])
def test_the_labs_paths_are_checked_too(tmp_path, capsys, monkeypatch, extra, message):
    monkeypatch.chdir(tmp_path)
    assert main(["lab", "--headless", "--until", "0.01"] + extra) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("text, message", [
    ("[arm]\nl1 = true\n", "[arm] l1 must be a number, got True"),
    ("[sim]\ndt = false\n", "[sim] dt must be a number, got False"),
    ('[arm]\nbase = [true, 0]\n', "[arm] base must be [x, y], two numbers in m"),
    ('[sim]\nintegrator = 4\n', "[sim] integrator must be a string"),
])
def test_toml_values_of_the_wrong_type_are_refused(tmp_path, capsys, text, message):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    assert main(FOLLOW + ["--config", str(cfg)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("text, message", [
    ("[sim]\ndt = 0.002\n", "the lab does not use a [sim] table"),
    ("[arm]\nlc1 = 0.3\n", "[arm] lc1 would be ignored"),
])
def test_config_keys_the_lab_cannot_use_are_refused(tmp_path, capsys, text, message):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    assert main(["lab", "--headless", "--until", "0.01", "--config", str(cfg)]) == 2
    assert message in capsys.readouterr().err


def test_the_lab_takes_the_masses_from_its_config(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[arm]\nm1 = 2.0\nl1 = 0.9\n")
    rep = tmp_path / "r.json"
    assert main(["lab", "--headless", "--until", "0.01", "--config", str(cfg), "--report", str(rep)]) == 0
    report = json.loads(rep.read_text())
    # The follow scene holds its start pose: its torque is the gravity of the configured arm (m1 = 2 kg,
    # l1 = 0.9 m), 15.29 N m at the shoulder, against 12.74 N m for the lab's default arm.
    expected = tl.Arm(0.9, 0.7, 2.0, 1.0).gravity(report["q"])
    np.testing.assert_allclose(report["torques"], expected, rtol=1e-6, atol=1e-9)


def test_a_degenerate_workspace_prints_no_nan(capsys):
    assert main(["workspace", "--q1", "35:35"]) == 0
    out = capsys.readouterr().out
    assert "nan" not in out and "the exact area is 0" in out


SWEEP = ["sweep", "spring", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4", "--duration", "0.1"]


@pytest.mark.parametrize("grid", [["--k", "0:0:1", "--b", "0:0:1"], ["--k", "50:50:1", "--b", "0:10:2"]])
def test_a_degenerate_sweep_writes_its_map_without_a_warning(tmp_path, capsys, grid):
    # RuntimeWarnings are errors in this suite; other warnings would reach stderr, which must stay empty.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        code = main(SWEEP + grid + ["--out", str(tmp_path / "m.png"), "--csv", str(tmp_path / "m.csv")])
    assert code == 0 and capsys.readouterr().err == ""
    assert (tmp_path / "m.png").stat().st_size > 0


def test_a_grid_of_one_value_repeated_is_refused(tmp_path, capsys):
    # The old code ran 50 three times and drew the maps on identical limits (matplotlib warned on stderr).
    assert main(SWEEP + ["--k", "50:50:3", "--b", "0:10:2", "--out", str(tmp_path / "m.png")]) == 2
    assert "--k: N = 3 would run the same value 50 3 times in '50:50:3'" in capsys.readouterr().err


def test_the_sweep_maps_of_repeated_values_draw_without_a_warning():
    from twolink.plotting.sim import plot_spring_maps

    z = np.ones((2, 3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")      # the old code: "Attempting to set identical low and high xlims"
        fig = plot_spring_maps(np.array([50.0, 50.0, 50.0]), np.array([5.0, 5.0]), {"settle_time": z,
                               "overshoot": z, "peak_torque": z})
    lo, hi = fig.axes[0].get_xlim()
    assert lo < 50.0 < hi and hi - lo == pytest.approx(1.0)


def test_the_sweep_map_axes_start_at_zero():
    from twolink.plotting.sim import plot_spring_maps

    k, b = np.array([0.0, 1000.0, 2000.0]), np.array([0.0, 50.0, 100.0])
    z = np.ones((3, 3))
    fig = plot_spring_maps(k, b, {"settle_time": z, "overshoot": z, "peak_torque": z})
    for ax in fig.axes[::2][:3]:
        assert ax.get_xlim()[0] >= 0.0 and ax.get_ylim()[0] >= 0.0


def test_the_p_figure_starts_with_the_torque_applied_not_zero():
    from twolink.app.app import Lab
    from twolink.app.settings import Settings

    lab = Lab(Settings(scene="follow"), headless=True, size=(640, 420))
    for _ in range(12):
        lab.frame()
    hist = lab.scene.history_arrays()
    sim = lab.scene.sim
    # The arm holds its start pose against gravity: every sample, the first included, shows that torque.
    g = sim.arm.gravity(hist["q"][0])
    np.testing.assert_allclose(hist["tau"][0], g, rtol=1e-3, atol=1e-3)
    assert np.all(np.abs(hist["tau"][:, 0]) > 1.0)


def test_plain_numbers_in_messages():
    from twolink._validate import plain

    assert [plain(v) for v in (np.float64("nan"), np.float32(1.5), np.int64(3), True, [np.float64(2.0)])] == \
        ["nan", "1.5", "3", "True", "[2.0]"]
    with pytest.raises(ValueError, match=r"got nan$"):
        tl.ComputedTorque(target=(1.0, 0.0), kp=np.float64("nan"))


def test_joint_ranges_too_far_out_to_keep_their_angle_are_refused(capsys):
    # The old code took --q1 -1e308:1e308 (deg) and sampled garbage: an area 99.6 % below the exact one and
    # bounds x [-0.41, -0.07] m for an arm that reaches 1.7 m all round.
    assert main(["workspace", "--q1", "-1e308:1e308"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "q1 min must be in [-1e+06, 1e+06] rad, got -1.74533e+306" in err, err
    # A range of many turns inside the bounds is still free rotation, as before.
    assert main(["workspace", "--q1", "-1e7:1e7"]) == 0
    assert "limits: free rotation" in capsys.readouterr().out
