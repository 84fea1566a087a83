"""The README's examples run as written.

Every ``>>>`` example in README.md is executed with doctest, so the printed
numbers in the library tour are checked on each test run.
"""

import doctest
import pathlib
import re

README = pathlib.Path(__file__).resolve().parents[1] / "README.md"


def test_readme_examples():
    # A closing code fence would otherwise be read as part of the expected output.
    text = re.sub(r"^```.*$", "", README.read_text(encoding="utf-8"), flags=re.M)
    parser = doctest.DocTestParser()
    test = parser.get_doctest(text, {}, "README.md", str(README), 0)
    assert test.examples, "the README has no runnable examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} README examples failed"


# ---------------------------------------------------------------- CLI examples
import json  # noqa: E402
import os  # noqa: E402
import shlex  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import pytest  # noqa: E402

_OUTPUT_FLAGS = ("--out", "--plot", "--csv", "--npz", "--gif", "--screenshot", "--report")


def _cli_examples():
    text = README.read_text(encoding="utf-8")
    blocks = re.findall(r"```console\n(.*?)```", text, re.S)
    return [line[2:].strip() for block in blocks for line in block.splitlines() if line.startswith("$ twolink ")]


def test_readme_has_cli_examples():
    assert len(_cli_examples()) >= 5


@pytest.mark.parametrize("command", _cli_examples())
def test_readme_cli_example_runs(command, tmp_path):
    """Each ``$ twolink ...`` line of the README exits 0 and writes the files it names."""
    shutil.copytree(README.parent / "docs" / "scripts", tmp_path / "docs" / "scripts")
    shutil.copytree(README.parent / "examples", tmp_path / "examples")
    argv = shlex.split(command)[1:]
    env = dict(os.environ, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy", MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, "-m", "twolink", *argv], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    for flag in _OUTPUT_FLAGS:
        if flag in argv:
            out = tmp_path / argv[argv.index(flag) + 1]
            assert out.exists(), f"{flag} {out.name} was not written"
            if out.is_file():
                assert out.stat().st_size > 0
    if "--json" in argv:
        data = json.loads(proc.stdout)
        assert isinstance(data, dict) and data
