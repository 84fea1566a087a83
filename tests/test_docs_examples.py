"""The examples in docs/control.md and docs/export.md run as written.

Their ``>>>`` examples are executed with doctest (python-control, MuJoCo and
Pinocchio are test dependencies), and each ``$ twolink ...`` line of their
console blocks runs and writes the file it names.
"""

from __future__ import annotations

import doctest
import pathlib
import re
import shlex
import subprocess
import sys

import pytest

DOCS = pathlib.Path(__file__).resolve().parents[1] / "docs"
PAGES = {"control.md": ("control",), "export.md": ("mujoco", "pinocchio")}


@pytest.mark.parametrize("page", sorted(PAGES))
def test_doc_examples(page):
    for module in PAGES[page]:
        pytest.importorskip(module)
    path = DOCS / page
    # A closing code fence would otherwise be read as part of the expected output.
    text = re.sub(r"^```.*$", "", path.read_text(encoding="utf-8"), flags=re.M)
    test = doctest.DocTestParser().get_doctest(text, {}, page, str(path), 0)
    assert len(test.examples) >= 10, f"{page} has too few runnable examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples in docs/{page} failed"


def _cli_lines():
    out = []
    for page in sorted(PAGES):
        text = (DOCS / page).read_text(encoding="utf-8")
        for block in re.findall(r"```console\n(.*?)```", text, re.S):
            out += [line[2:].strip() for line in block.splitlines() if line.startswith("$ twolink ")]
    return out


def test_the_export_page_has_cli_examples():
    assert len(_cli_lines()) >= 2


@pytest.mark.parametrize("command", _cli_lines())
def test_doc_cli_example_runs(command, tmp_path):
    argv = shlex.split(command)[1:]
    proc = subprocess.run([sys.executable, "-m", "twolink", *argv], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / argv[argv.index("--out") + 1]
    assert out.is_file() and out.stat().st_size > 0
