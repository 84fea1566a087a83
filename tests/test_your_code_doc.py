"""docs/your-code.md runs as written: its files are written out and each ``$ twolink ...`` line runs.

Lab commands that would open a window run headless (``--headless --until 1``
added), as a test machine has no display.
"""

import json
import pathlib
import re
import shlex
import shutil

import pytest

from twolink.cli import main

ROOT = pathlib.Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "your-code.md"
OUTPUT_FLAGS = ("--screenshot", "--report", "--csv", "--plot")


def _files():
    """The page's Python blocks that start with ``# NAME.py``: the files it asks you to save."""
    out = {}
    for block in re.findall(r"```python\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S):
        m = re.match(r"# (\w+\.py)", block)
        if m:
            out[m.group(1)] = block
    return out


def _commands():
    blocks = re.findall(r"```console\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S)
    # A command may go on over lines ending in a backslash, as a shell reads it.
    lines = [line for block in blocks for line in re.sub(r"\\\n\s*", "", block).splitlines()]
    return [line[2:].strip() for line in lines if line.startswith("$ twolink ")]


def test_the_page_has_its_files_and_commands():
    assert {"my_pd.py", "my_impedance.py"} <= set(_files())
    assert len(_commands()) >= 7
    assert "your own user rights" in PAGE.read_text(encoding="utf-8")
    assert "docs/your-code.md" in (ROOT / "README.md").read_text(encoding="utf-8")


@pytest.mark.parametrize("command", _commands())
def test_each_command_runs(command, tmp_path, monkeypatch, capsys):
    # In this process (the README's commands run as subprocesses; these share its imports to stay quick).
    shutil.copytree(ROOT / "docs" / "scripts", tmp_path / "docs" / "scripts")
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    for name, text in _files().items():
        (tmp_path / name).write_text(text)
    argv = shlex.split(command)[1:]
    if argv[0] == "lab" and "--headless" not in argv:
        argv += ["--headless", "--until", "1"]
    monkeypatch.chdir(tmp_path)
    rc = main(argv)
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert "Traceback" not in err
    for flag in OUTPUT_FLAGS:
        if flag in argv:
            assert (tmp_path / argv[argv.index(flag) + 1]).stat().st_size > 0
    if "--json" in argv:
        data = json.loads(out)
        if argv[:2] == ["simulate", "custom"]:
            assert data["final_error"] < 0.05          # each example law gets near its goal
            if "--compare" in argv:
                assert "reference" in data
    if "--report" in argv:
        rep = json.loads((tmp_path / argv[argv.index("--report") + 1]).read_text())
        assert rep["controller"] == "yours" and rep["user_params"]["kp"] == 300.0
