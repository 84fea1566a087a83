"""``twolink lab --headless`` and ``twolink demo`` through the command line."""

import json

import numpy as np
import pytest
from PIL import Image

from twolink.cli import main

WALL_SCRIPT = """
scene = "wall"
[[events]]
t = 0.0
set = { force = 15, tf = 0.7 }
[[events]]
t = 0.3
click = [1.0, 0.5]
[[events]]
t = 0.5
click = [1.3, -0.5]
[[events]]
t = 0.7
move = [1.3, 0.6]
[[events]]
t = 0.8
click = [1.3, 1.0]
[[events]]
t = 1.0
click = [1.25, 0.3]
"""


def _lab(tmp_path, script_text, until, name="run", extra=()):
    script = tmp_path / "s.toml"
    script.write_text(script_text)
    report = tmp_path / f"{name}.json"
    shot = tmp_path / f"{name}.png"
    code = main(["lab", "--headless", "--script", str(script), "--until", str(until), "--report", str(report),
                 "--screenshot", str(shot), "--size", "800", "500", *extra])
    return code, report, shot


def test_headless_wall_run_writes_the_report_and_the_screenshot(tmp_path):
    code, report, shot = _lab(tmp_path, WALL_SCRIPT, 4.0)
    assert code == 0
    rep = json.loads(report.read_text())
    for key in ("scene", "mode", "t", "q", "ee", "target", "torques", "contact_force", "wall", "contact_point",
                "frames", "events_handled"):
        assert key in rep, key
    assert rep["scene"] == "wall" and rep["events_handled"] == 6
    assert rep["t"] == pytest.approx(4.0)
    assert rep["frames"] == 240                       # 4 s at the default 60 fps cap, simulated clock
    assert rep["wall"] == [[1.3, -0.5], [1.3, 1.0]]
    np.testing.assert_allclose(rep["contact_point"], [1.3, 0.3])
    # Vertical wall, base on its left: the arm pushes along +x with F.
    np.testing.assert_allclose(rep["contact_force"], [15.0, 0.0], atol=0.3)
    with Image.open(shot) as img:
        assert img.size == (800, 500)


def test_headless_runs_are_deterministic(tmp_path):
    a = _lab(tmp_path, WALL_SCRIPT, 2.0, "a")[1].read_text()
    b = _lab(tmp_path, WALL_SCRIPT, 2.0, "b")[1].read_text()
    assert a == b


def test_spring_report_has_the_rest_point(tmp_path):
    text = 'scene = "spring"\n[[events]]\nt = 0.0\nset = { rest = [0.8, 0.9], mode = "drag" }\n'
    code, report, _ = _lab(tmp_path, text, 0.5)
    rep = json.loads(report.read_text())
    assert code == 0 and rep["rest"] == [0.8, 0.9] and rep["mode"] == "drag"


@pytest.mark.parametrize("text, match", [
    ('[[events]]\nt = 1.0\nclick = [1.0]\n', "event 1 (t = 1 s): field 'click'"),
    ('[[events]]\nt = 1.0\nmove = [0, 0]\n[[events]]\nt = 2\nset = { k = "x" }\n', "event 2 (t = 2 s): field 'set.k'"),
    ('[[events]\n', "is not valid TOML"),
])
def test_malformed_script_exits_2_with_one_line(tmp_path, capsys, text, match):
    code, report, _ = _lab(tmp_path, text, 1.0)
    err = capsys.readouterr().err
    assert code == 2
    assert match in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not report.exists()


def test_no_display_says_so(monkeypatch, capsys):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["lab"]) == 2
    err = capsys.readouterr().err
    assert "no display available" in err and err.count("\n") == 1


def test_no_display_falls_back_to_the_demo(monkeypatch, capsys, tmp_path):
    calls = []

    def fake_render_demo(out, tasks, size, gif_fps, option="out"):
        calls.append((out, tuple(tasks)))
        return []

    import twolink.app.demo

    monkeypatch.setattr(twolink.app.demo, "render_demo", fake_render_demo)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    assert main(["lab", "--fallback-demo", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    assert "no display available" in out and "demo files in" in out
    assert calls == [(str(tmp_path / "demo"), ("follow", "wall", "spring", "workspace", "swingup"))]


def test_demo_renders_a_gif_and_a_png(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--tasks", "workspace", "--size", "640", "420",
                 "--gif-fps", "5"]) == 0
    gif, png = tmp_path / "workspace.gif", tmp_path / "workspace.png"
    with Image.open(gif) as img:
        assert img.n_frames >= 30 and img.size == (640, 420)
    assert png.stat().st_size > 5000
    assert str(gif) in capsys.readouterr().out


@pytest.mark.parametrize("argv, match", [
    (["lab", "--headless", "--until", "-1"], "--until"),
    (["lab", "--headless", "--size", "10", "10"], "--size"),
    (["lab", "--headless", "--script", "/nonexistent/x.toml"], "cannot be read"),
    (["demo", "--tasks", "kitchen"], "--tasks"),
    (["lab", "--headless", "--k", "abc"], "invalid float value"),
])
def test_bad_cli_input_exits_2(capsys, argv, match):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert match in err and err.count("\n") == 1


def test_cli_parameters_reach_the_lab_and_are_clamped_with_a_warning(tmp_path, capsys):
    report = tmp_path / "r.json"
    code = main(["lab", "--headless", "--scene", "spring", "--until", "0.05", "--k", "99999", "--rest", "0.9",
                 "0.4", "--report", str(report), "--size", "640", "420"])
    assert code == 0
    assert "clamped" in capsys.readouterr().err
    rep = json.loads(report.read_text())
    assert rep["k"] == 10000.0 and rep["rest"] == [0.9, 0.4]


def test_lab_option_choices_are_the_settings_tables():
    """lab_cmd spells the lab's choices out (so --help needs no app import); they must match the settings."""
    from twolink.app import settings
    from twolink.cli import build_parser, lab_cmd

    lab = build_parser()._subparsers._group_actions[0].choices["lab"]
    choices = {a.dest: tuple(a.choices) for a in lab._actions if a.choices}
    assert lab_cmd.SCENE_CHOICES == settings.SCENES == choices["scene"]
    assert choices["mode"] == settings.FOLLOW_MODES + settings.SPRING_MODES + settings.SCENE_MODES["swingup"]
    assert choices["path"] == settings.FOLLOW_PATHS
    assert set(choices["angles"]) == set(settings.ANGLE_CONVENTIONS)
