"""docs/teaching.md works as written: its ``$ twolink ...`` lines run in order in an empty folder.

Lab commands that would open a window run headless (``--headless --until 1`` added). A
``twolink check`` of a file that is not a worked solution is expected to report failures (exit
status 1); every other command exits 0. The page's Python block, which tabulates a folder of
JSON reports, runs on the reports of the page's own files; and the report keys the page lists
are the ones ``twolink check --json`` writes.
"""

import contextlib
import io
import json
import pathlib
import re
import shlex

from twolink.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "teaching.md"


def _blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S)


def _commands():
    lines = [line for block in _blocks("console") for line in re.sub(r"\\\n\s*", "", block).splitlines()]
    return [line[2:].strip() for line in lines if line.startswith("$ twolink ")]


def _run(argv, capsys):
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_the_page_is_complete():
    text = PAGE.read_text(encoding="utf-8")
    for task in ("Task 0", "Task 1", "Task 2", "Task 3", "Task 4"):
        assert f"**{task}:" in text, task                  # the task sheet states each task
    for heading in ("## Prerequisites", "## The task sheet", "## Handing out", "## Collecting", "## Grading"):
        assert heading in text
    assert "teaching" in (ROOT / "docs" / "index.md").read_text(encoding="utf-8")   # in the site's toctree
    cmds = _commands()
    assert any(c.startswith("twolink course export") and "--with-solutions" not in c for c in cmds)
    assert any("--with-solutions" in c for c in cmds)


def test_each_command_runs_in_order(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")
    seen_json = None
    for command in _commands():
        argv = shlex.split(command)[1:]
        if argv[0] == "lab" and "--headless" not in argv:
            argv += ["--headless", "--until", "1"]
        rc, out, err = _run(argv, capsys)
        assert "Traceback" not in err, command
        if argv[0] == "check" and "/solutions/" not in argv[1]:
            assert rc == 1, (command, err)                  # the mini-project's slips are reported
            assert "slip" in out or "mini-project" in out
        else:
            assert rc == 0, (command, err)
        if "--screenshot" in argv:
            assert (tmp_path / argv[argv.index("--screenshot") + 1]).stat().st_size > 0
        if "--json" in argv:
            seen_json = json.loads(out)
    assert (tmp_path / "handout" / "docs" / "tutorials" / "task0_maths.ipynb").is_file()
    assert not (tmp_path / "handout" / "examples" / "exercises" / "solutions").exists()
    assert (tmp_path / "answer-key" / "examples" / "exercises" / "solutions" / "task0_relative.py").is_file()

    # The keys the page names are the report's.
    text = PAGE.read_text(encoding="utf-8")
    assert seen_json is not None and seen_json["passed"] is True
    top = "score max_score required".split()
    per = "status points".split()
    assert set(top) <= set(seen_json) and seen_json["score"] == seen_json["max_score"] > 0
    for name, row in seen_json["functions"].items():
        assert set(per) <= set(row), name
    for key in top + per:
        assert f"`{key}`" in text, key
    statuses = {"pass", "fail", "todo", "error", "timeout", "forbidden"}
    assert all(f'`"{s}"`' in text for s in statuses)


def test_the_report_table_block_runs(tmp_path, monkeypatch, capsys):
    # The page's shell loop, done here in Python on two submissions, then the page's Python block.
    monkeypatch.chdir(tmp_path)
    (tmp_path / "reports").mkdir()
    for name, rel in (("good", "examples/exercises/solutions/task0_relative.py"),
                      ("slips", "examples/exercises/mini_project_as_written.py")):
        rc, out, _ = _run(["check", str(ROOT / rel), "--json"], capsys)
        assert rc in (0, 1)
        (tmp_path / "reports" / f"{name}.json").write_text(out)
    (block,) = _blocks("python")
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        exec(compile(block, str(PAGE), "exec"), {})
    rows = buf.getvalue().splitlines()
    assert len(rows) == 2
    good, slips = rows
    assert good.startswith("good") and "passed=True" in good and "fail=0" in good and "todo=0" in good
    assert slips.startswith("slips") and "passed=False" in slips and "fail=0" not in slips
