"""No module of the CLI or the app imports another module's private (underscore) name.

A private name needed elsewhere belongs, public, in a shared lower module
(``cli/_common.py`` for the subcommands). Importing public names from a
private module (``from ._common import add_arm_args``) is fine.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import twolink

SRC = Path(twolink.__file__).parent
PACKAGES = ("app", "cli")


def private_imports(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            where = "." * node.level + (node.module or "")
            found += [f"{path.name}:{node.lineno}: from {where} import {a.name}" for a in node.names
                      if a.name.startswith("_") and not (a.name.startswith("__") and a.name.endswith("__"))]
    return found


def test_the_check_sees_multi_line_and_nested_imports(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("from .a import (\n    ok,\n    _hidden,\n)\n\ndef g():\n    from .. import _kernels\n"
                 "from ._common import add_arm_args\nfrom .._version import __version__\n")
    assert private_imports(f) == ["m.py:1: from .a import _hidden", "m.py:7: from .. import _kernels"]


@pytest.mark.parametrize("package", PACKAGES)
def test_no_private_names_imported(package):
    files = sorted((SRC / package).rglob("*.py"))
    assert files
    bad = [hit for f in files for hit in private_imports(f)]
    assert bad == []
