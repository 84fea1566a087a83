"""Every output of every command is checked before the work and written all or nothing (issue 13, items 2 and 6).

The old code ran the whole simulation or sweep and failed only when it came to
write (``[Errno 2] No such file or directory: '/proc/x.png'``), wrote the good
outputs before failing on a bad one, renamed files (``--npz x.txt`` became
``x.txt.npz``, ``--plot adir`` became ``adir.png``), wrote the wrong format
under a name (``--gif x.png``, a TGA for ``--screenshot x.txt``), ignored
empty paths, and crashed the lab on S with an unwritable save folder.
"""

import json
import os

import numpy as np
import pytest

import twolink
from twolink.cli import main
from twolink.output import FORMATS, OutputError, Outputs, atomic_write, check_dir, check_file

SPRING = ["simulate", "spring", "--k", "100", "--b", "10", "--rest", "0.9", "0.4", "--start", "1.3", "-0.2",
          "--duration", "0.2"]
WALL = ["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "10",
        "--duration", "0.2"]
FOLLOW = ["simulate", "follow", "--target", "0.5", "1.0", "--duration", "0.2"]
SWEEP = ["sweep", "spring", "--k", "50:200:2", "--b", "5:10:2", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
         "--duration", "0.2"]
WORKSPACE = ["workspace", "--dq1", "10", "--dq2", "10"]

# command, option, its extension, whatever else the command needs
CASES = [(cmd, opt, ext) for cmd in (SPRING, WALL, FOLLOW)
         for opt, ext in (("--csv", ".csv"), ("--npz", ".npz"), ("--plot", ".png"), ("--gif", ".gif"))]
CASES += [(SWEEP + ["--out", "{ok}/map.png"], "--csv", ".csv"), (SWEEP, "--out", ".png"),
          (WORKSPACE, "--out", ".svg"), (["lab", "--headless", "--until", "0.05"], "--report", ".json"),
          (["lab", "--headless", "--until", "0.05"], "--screenshot", ".png")]


class WorkStarted(Exception):
    pass


@pytest.fixture
def no_work(monkeypatch):
    """Make the commands' work raise: a bad output must be found before any of it starts."""
    import twolink.app.app
    import twolink.sim
    import twolink.sweep
    import twolink.workspace

    def refuse(*a, **k):
        raise WorkStarted("the work started before the outputs were checked")

    monkeypatch.setattr(twolink.sim, "simulate", refuse)
    monkeypatch.setattr(twolink.sweep, "spring_sweep", refuse)
    monkeypatch.setattr(twolink.workspace, "sample", refuse)
    monkeypatch.setattr(twolink.app.app.Lab, "run", refuse)


def _bad_paths(tmp, ext):
    (tmp / "adir").mkdir(exist_ok=True)
    wrong = ".txt" if ext != ".txt" else ".csv"
    return {
        "unwritable folder": (f"/proc/x{ext}", "cannot write in the folder '/proc'"),
        "missing folder": (str(tmp / "nodir" / f"x{ext}"), "does not exist"),
        "a folder": (str(tmp / "adir"), "is a folder"),
        "a folder with a slash": (str(tmp / "adir") + "/", "is a folder"),
        "wrong extension": (str(tmp / f"x{wrong}"), "must name a"),
        "empty": ("", "the path is empty"),
    }


def _files(tmp):
    return sorted(str(p.relative_to(tmp)) for p in tmp.rglob("*") if p.name != "adir" and "adir" not in p.parts)


@pytest.mark.parametrize("kind", ["unwritable folder", "missing folder", "a folder", "a folder with a slash",
                                  "wrong extension", "empty"])
@pytest.mark.parametrize("cmd, option, ext", CASES, ids=lambda v: v if isinstance(v, str) else " ".join(v[:2]))
def test_a_bad_output_is_refused_before_the_work_naming_the_option(tmp_path, capsys, no_work, cmd, option, ext,
                                                                  kind):
    path, message = _bad_paths(tmp_path, ext)[kind]
    ok = tmp_path / "ok"
    ok.mkdir()
    argv = [a.replace("{ok}", str(ok)) for a in cmd]
    if "sweep" in argv and "--out" not in argv:
        argv += ["--out", str(ok / "map.png")] if option != "--out" else []
    code = main(argv + [option, path])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert option in err and message in err, err
    assert not list(ok.iterdir())            # nothing written, not even the good outputs
    assert _files(tmp_path) == ["ok"]


def test_one_bad_output_among_good_ones_leaves_nothing(tmp_path, capsys):
    good = [str(tmp_path / n) for n in ("r.csv", "r.npz", "r.png")]
    code = main(SPRING + ["--csv", good[0], "--npz", good[1], "--plot", good[2], "--gif", "/proc/r.gif"])
    assert code == 2 and "--gif" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_a_failure_while_writing_leaves_no_output_and_no_temporary_file(tmp_path, capsys, monkeypatch):
    import twolink.animation

    def full_disk(result, path, **kw):
        with open(path, "wb") as fh:
            fh.write(b"GIF89a partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(twolink.animation, "save_gif", full_disk)
    code = main(SPRING + ["--csv", str(tmp_path / "r.csv"), "--gif", str(tmp_path / "r.gif")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("twolink: error: --gif: cannot write") and "No space left" in err
    assert list(tmp_path.iterdir()) == []


def test_all_outputs_are_written_under_their_own_names(tmp_path, capsys):
    names = {"--csv": "r.csv", "--npz": "r.npz", "--plot": "r.svg", "--gif": "r.gif"}
    code = main(SPRING + [a for o, n in names.items() for a in (o, str(tmp_path / n))])
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names.values())
    with np.load(tmp_path / "r.npz") as z:
        assert z["q"].shape == (201, 2)
    assert (tmp_path / "r.gif").read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    assert b"<svg" in (tmp_path / "r.svg").read_bytes()[:400]
    mode = (tmp_path / "r.csv").stat().st_mode & 0o777
    umask = os.umask(0)
    os.umask(umask)
    assert mode == 0o666 & ~umask            # as a plain open() would make it, not mkstemp's 0600


def test_two_options_cannot_name_the_same_file(tmp_path, capsys):
    code = main(SPRING + ["--plot", str(tmp_path / "a.png"), "--gif", str(tmp_path / "a.gif"),
                          "--csv", str(tmp_path / "a.csv"), "--npz", str(tmp_path / "a.npz")])
    assert code == 0
    with Outputs() as out:
        out.add("--a", tmp_path / "x.csv", "csv")
        with pytest.raises(OutputError, match="--b and --a name the same file"):
            out.add("--b", tmp_path / "x.csv", "csv")


def test_the_format_table_names_the_extensions_in_the_help(capsys):
    with pytest.raises(SystemExit):
        main(["simulate", "spring", "--help"])
    out = capsys.readouterr().out
    assert "FILE.png|svg|pdf" in out and "FILE.gif" in out
    assert set(FORMATS) >= {"csv", "npz", "figure", "gif", "png", "json"}


# ---------------------------------------------------------------- the library's writers
def _result():
    return twolink.simulate(twolink.Arm(1.0, 0.7, 1.0, 1.0), None, q0=(0.3, 0.5), duration=0.05)


def test_library_writers_write_exactly_the_path_they_are_given(tmp_path):
    from twolink.animation import save_gif

    res = _result()
    res.to_npz(tmp_path / "run")                 # numpy alone would write run.npz
    save_gif(res, tmp_path / "anim.png", max_frames=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.png", "run"]
    assert (tmp_path / "anim.png").read_bytes()[:3] == b"GIF"
    with np.load(tmp_path / "run") as z:
        assert z["t"].shape == (51,)


def test_atomic_write_leaves_nothing_when_the_writer_fails(tmp_path):
    target = tmp_path / "keep.csv"
    target.write_text("old\n")

    def fails(tmp):
        tmp.write_text("half")
        raise OSError(5, "I/O error")

    with pytest.raises(OSError, match="I/O error"):
        atomic_write(target, fails)
    assert target.read_text() == "old\n"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.csv"]
    with pytest.raises(OSError):
        atomic_write(tmp_path, lambda tmp: None)


def test_check_dir(tmp_path):
    assert check_dir("--out", tmp_path / "new") == tmp_path / "new"
    (tmp_path / "f").write_text("x")
    with pytest.raises(OutputError, match="--out: .* exists and is not a folder"):
        check_dir("--out", tmp_path / "f")
    with pytest.raises(OutputError, match="parent .* does not exist"):
        check_dir("--out", tmp_path / "a" / "b")
    with pytest.raises(OutputError, match="cannot write in the folder '/proc'"):
        check_dir("--out", "/proc/newdir")
    with pytest.raises(OutputError, match="is a folder"):
        check_file("--x", tmp_path, "csv")


# ---------------------------------------------------------------- the lab
def test_s_and_p_with_an_unwritable_save_folder_show_a_message_and_carry_on():
    from twolink.app.app import Lab
    from twolink.app.settings import Settings

    lab = Lab(Settings(), headless=True, size=(640, 420), save_dir="/proc/twolink-shots")
    lab.move((0.5, 1.2))
    for _ in range(30):
        lab.frame()
    lab.press("s")
    assert lab.ctx.messages[-1][1].startswith("no screenshot: ")
    lab.press("p")
    assert lab.ctx.messages[-1][1].startswith("no figure: ")
    lab.frame()
    assert lab.running


def test_a_script_pressing_s_in_an_unwritable_folder_is_refused_before_the_run(tmp_path, capsys):
    script = tmp_path / "s.toml"
    script.write_text('[[events]]\nt = 0.1\nkey = "s"\n')
    code = main(["lab", "--headless", "--script", str(script), "--save-dir", "/proc", "--report",
                 str(tmp_path / "r.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("twolink: error: --save-dir: cannot write in the folder '/proc'")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_the_report_is_written_when_the_screenshot_fails(tmp_path, capsys, monkeypatch):
    import pygame

    def broken(surface, path, *a):
        raise pygame.error("Couldn't write the PNG")

    monkeypatch.setattr(pygame.image, "save", broken)
    code = main(["lab", "--headless", "--until", "0.1", "--report", str(tmp_path / "r.json"), "--screenshot",
                 str(tmp_path / "s.png")])
    err = capsys.readouterr().err
    assert code == 2 and "--screenshot: cannot write" in err and "Couldn't write the PNG" in err
    assert "Traceback" not in err
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["t"] == pytest.approx(0.1) and "Couldn't write the PNG" in rep["screenshot_error"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_demo_writes_all_or_nothing(tmp_path, capsys, monkeypatch):
    import twolink.app.app

    calls = {"n": 0}
    real = twolink.app.app.Lab.screenshot

    def second_fails(self, path=None):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(28, "No space left on device")
        return real(self, path)

    monkeypatch.setattr(twolink.app.app.Lab, "screenshot", second_fails)
    monkeypatch.setattr("twolink.app.demo.SCRIPTS", {
        "follow": lambda: (twolink.app.script.parse_script({"scene": "follow"}), 0.1),
        "wall": lambda: (twolink.app.script.parse_script({"scene": "wall"}), 0.1)})
    code = main(["demo", "--out", str(tmp_path / "d"), "--tasks", "follow,wall"])
    err = capsys.readouterr().err
    assert code == 2 and "--out (wall.png): cannot write" in err
    assert list((tmp_path / "d").iterdir()) == []


import twolink.app.script  # noqa: E402  (for the demo test's scripts)
