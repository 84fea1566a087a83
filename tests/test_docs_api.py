"""The API reference's catalogue (docs/_ext/twolink_api.py), checked without building the site.

It must cover every public module and every name in every ``__all__``, document each object
exactly once, and never document a private module.
"""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil
import sys
from pathlib import Path

import pytest

import twolink

ROOT = Path(__file__).resolve().parents[1]
EXCLUDE = ["twolink.app", "twolink.cli", "twolink.__main__"]


@pytest.fixture(scope="module")
def api():
    spec = importlib.util.spec_from_file_location("twolink_api", ROOT / "docs" / "_ext" / "twolink_api.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules.setdefault("twolink_api", module)
    spec.loader.exec_module(module)
    return module


def test_conf_excludes_what_the_test_assumes():
    assert f"api_exclude = {EXCLUDE!r}" in (ROOT / "docs" / "conf.py").read_text().replace('"', "'")


def test_every_public_module_has_a_page_and_no_private_one(api):
    modules = api.public_modules("twolink", EXCLUDE)
    expected = {"twolink"}
    for info in pkgutil.walk_packages(twolink.__path__, "twolink."):
        parts = info.name.split(".")
        if not any(p.startswith("_") for p in parts[1:]) and not any(
                info.name == e or info.name.startswith(e + ".") for e in EXCLUDE):
            expected.add(info.name)
    assert set(modules) == expected
    assert {"twolink.sim", "twolink.control", "twolink.workspace", "twolink.trajectory", "twolink.sweep",
            "twolink.plotting", "twolink.plotting.animate", "twolink.check"} <= set(modules)
    assert not [m for m in modules if "._" in m or m.startswith(("twolink.app", "twolink.cli"))]


def test_every_exported_name_is_documented_exactly_once(api):
    cat = api.Catalogue(api.public_modules("twolink", EXCLUDE))
    homes = {}
    for modname, mod in cat.modules.items():
        for name in api.exported(mod):
            obj = getattr(mod, name)                     # every name in __all__ exists
            home = cat.home[id(obj)]
            homes.setdefault(home, set()).add(f"{modname}.{name}")
    # One page per object: the top-level names live where they are defined.
    assert cat.home[id(twolink.Arm)] == "twolink.arm.Arm"
    assert cat.home[id(twolink.simulate)] == "twolink.sim.run.simulate"   # (defined in the sim package's run.py)
    assert cat.home[id(twolink.Controller)] == "twolink.control.base.Controller"
    assert cat.home[id(twolink.control)] == "twolink.control"
    # The generated pages hold one entry per object, at its home, and a link everywhere else.
    import re

    pages = "\n".join(api._page(cat, m) for m in cat.modules)
    entries = re.findall(r"^\.\. (?:autoclass|autofunction|py:data):: (\S+)$", pages, flags=re.M)
    assert len(entries) == len(set(entries))
    objects = {home for home in homes if "." in home and home not in cat.modules}
    assert set(entries) == objects
    # Every name of twolink.__all__ resolves to its one place, as references to it do.
    for name in twolink.__all__:
        if name != "__version__":
            assert cat.resolve(f"twolink.{name}", None) == cat.home[id(getattr(twolink, name))], name


def test_references_resolve_the_way_the_docstrings_write_them(api):
    cat = api.Catalogue(api.public_modules("twolink", EXCLUDE))
    assert cat.resolve("Arm", "twolink.result") == "twolink.arm.Arm"              # imported there
    assert cat.resolve("twolink.sim.Result", None) == "twolink.result.Result"     # re-exported
    assert cat.resolve("Result.plot", "twolink.sim") == "twolink.result.Result.plot"
    assert cat.resolve("no_such_thing", "twolink.sim") is None
    assert not cat.exists("no_such_thing", "twolink.sim")
    assert cat.exists("slow", "twolink.control.user", "UserController")            # an instance attribute


def test_pipes_are_escaped_outside_literals(api):
    assert api.escape_pipes("the area |det J| of ``|x|`` and :math:`|y|`") == \
        "the area \\|det J\\| of ``|x|`` and :math:`|y|`"


def test_every_code_block_of_the_docs_names_its_language():
    # Maths belongs in $...$ or $$...$$, where MathJax typesets it; a bare fence is where ASCII maths
    # used to hide. Output, usage lines and diagrams are fenced as ``text``.
    import pathlib
    import re

    docs = pathlib.Path(__file__).resolve().parents[1] / "docs"
    bare = []
    for page in sorted([*docs.glob("*.md"), *docs.glob("tutorials/*.md")]):
        inside = False
        for n, line in enumerate(page.read_text(encoding="utf-8").splitlines(), 1):
            if re.match(r"^\s*```", line):
                if not inside and line.strip() == "```":
                    bare.append(f"{page.relative_to(docs)}:{n}")
                inside = not inside
    assert not bare, f"code blocks without a language: {bare}"
