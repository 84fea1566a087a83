"""docs/gym.md's examples run as written.

Every ``>>>`` example of the page is executed with doctest, so the numbers it
quotes (returns, distances, forces, energy drift) are checked on each run.
"""

import doctest
import pathlib
import re

import pytest

pytest.importorskip("gymnasium")

PAGE = pathlib.Path(__file__).resolve().parents[1] / "docs" / "gym.md"


def test_gym_page_examples():
    # A closing code fence would otherwise be read as part of the expected output.
    text = re.sub(r"^```.*$", "", PAGE.read_text(encoding="utf-8"), flags=re.M)
    test = doctest.DocTestParser().get_doctest(text, {}, "gym.md", str(PAGE), 0)
    assert len(test.examples) > 20, "docs/gym.md lost its examples"
    runner = doctest.DocTestRunner(optionflags=doctest.NORMALIZE_WHITESPACE | doctest.ELLIPSIS)
    runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of docs/gym.md failed"
