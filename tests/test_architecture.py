"""The package's layering, read from the source (docs/architecture.md explains it).

* No module reaches into another's private names: no ``from x import _name``
  and no ``module._name`` on an imported module, except inside the compiled
  kernels (``twolink._kernels``), which share their internals.
* Dependencies point down: the controllers never import the simulator, the
  kernels never import the simulator, the controllers or the front ends, and
  the kernel layouts never import numba.
* pygame is imported only by ``twolink.app``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "twolink"
MODULES = sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)


def _dotted(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _package(path: Path) -> str:
    name = _dotted(path)
    return name if path.name == "__init__.py" else name.rsplit(".", 1)[0]


def _resolve(path: Path, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = _package(path).split(".")
    if node.level > 1:
        base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(path: Path):
    """(imported module, imported name or None, bound alias) for every import in the file."""
    tree = ast.parse(path.read_text(), str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, None, a.asname or a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            mod = _resolve(path, node)
            for a in node.names:
                yield mod, a.name, a.asname or a.name


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _in_kernels(name: str) -> bool:
    return name == "twolink._kernels" or name.startswith("twolink._kernels.")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _dotted(p))
def test_no_module_imports_another_modules_private_names(path):
    me = _dotted(path)
    bad = []
    for mod, name, _alias in _imports(path):
        if name is None or not _private(name) or not mod.startswith("twolink"):
            continue
        if name in ("_kernels", "_model"):   # the two private modules meant to be shared
            continue
        if _in_kernels(me) and _in_kernels(mod):
            continue
        bad.append(f"from {mod} import {name}")
    assert not bad, f"{me} imports private names: {bad}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _dotted(p))
def test_no_module_reads_another_modules_private_attributes(path):
    me = _dotted(path)
    modules = {}
    for mod, name, alias in _imports(path):
        target = mod if name is None else f"{mod}.{name}"
        if target.startswith("twolink"):
            modules[alias] = target
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and _private(node.attr):
            target = modules.get(node.value.id)
            if target is None or (_in_kernels(me) and _in_kernels(target)):
                continue
            bad.append(f"{node.value.id}.{node.attr} (line {node.lineno})")
    assert not bad, f"{me} reads private attributes of other modules: {bad}"


def _module_deps(prefix: str):
    for path in MODULES:
        me = _dotted(path)
        if me == prefix or me.startswith(prefix + "."):
            for mod, name, _alias in _imports(path):
                yield me, mod if name is None else mod, name


@pytest.mark.parametrize("layer, forbidden", [
    ("twolink.control", ("twolink.sim", "twolink.app", "twolink.cli", "twolink.sweep", "twolink._kernels.sim",
                         "twolink._kernels.step")),
    ("twolink._kernels", ("twolink.sim", "twolink.control", "twolink.app", "twolink.cli", "twolink.sweep",
                          "twolink.plotting", "twolink.envs")),
    # The Gymnasium environments sit on the physics (arm, env, integrators, guard, kernels), not on the
    # simulator or the controllers; they reach the lab only through app.envrender, when rendering.
    ("twolink.envs", ("twolink.sim", "twolink.control", "twolink.cli", "twolink.sweep", "twolink._kernels.sim",
                      "twolink._kernels.step", "twolink.app.app", "twolink.app.scenes")),
    ("twolink._model", ("twolink.arm", "twolink.sim", "twolink.control", "twolink.workspace", "twolink._kernels")),
    ("twolink.arm", ("twolink.sim", "twolink.control", "twolink.workspace", "twolink.env")),
    ("twolink.export", ("twolink.arm", "twolink.sim", "twolink.control", "twolink.workspace", "twolink.env",
                        "twolink._kernels")),
    ("twolink.env", ("twolink.sim", "twolink.control")),
    ("twolink.guard", ("twolink.sim", "twolink.control")),
    ("twolink.integrators", ("twolink.sim", "twolink.control")),
    ("twolink.result", ("twolink.sim", "twolink.control")),
    ("twolink.workspace", ("twolink.sim", "twolink.control", "twolink.app", "twolink.cli")),
    ("twolink.trajectory", ("twolink.sim", "twolink.control")),
    ("twolink.realaigym", ("twolink.app", "twolink.cli")),
])
def test_dependencies_point_down(layer, forbidden):
    bad = set()
    for me, mod, name in _module_deps(layer):
        full = f"{mod}.{name}" if name else mod
        for f in forbidden:
            if mod == f or mod.startswith(f + ".") or full == f:
                bad.add(f"{me} -> {full}")
    assert not bad, sorted(bad)


def test_kernel_layouts_do_not_import_numba():
    names = {mod for mod, _name, _alias in _imports(SRC / "_kernels" / "layout.py")}
    assert not any(n.split(".")[0] in ("numba", "llvmlite") for n in names), names


def test_only_the_app_imports_pygame():
    users = {_dotted(p) for p in MODULES
             if any(mod.split(".")[0] == "pygame" for mod, _n, _a in _imports(p))}
    assert users and all(u.startswith("twolink.app") for u in users), sorted(users)
