"""The package's layering, read from the source (docs/architecture.md explains it).

* An allow-list: :data:`ALLOWED` names every module of ``src/twolink`` and the
  twolink modules it may import (imports inside functions count). A module that
  is not listed, an import that is not allowed and an allowance that nothing uses
  all fail, so the list is the true dependency map and a new module is one new line.
* Dependencies point down: the rules of :data:`LAYERS` hold for the allow-list
  itself, so no line can grant, say, the controllers an import of the simulator.
* No module reaches into another's private names: no ``from x import _name``
  and no ``module._name`` on an imported module, except inside the compiled
  kernels (``twolink._kernels``), which share their internals.
* The kernel layouts never import numba; pygame is imported only by ``twolink.app``.
* docs/architecture.md's table of modules names every module and package.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "twolink"
MODULES = sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)

# Each module (named without "twolink."; "twolink" is the package's __init__) -> the twolink
# modules it may import, separated by spaces. Inside a subpackage ".name" is a module of the same
# package (".scenes.base" in app/ is app.scenes.base) and "." is the package itself.
ALLOWED = {
    "twolink": "_version angles arm",
    "__main__": "cli",
    "_kernels": ".cache .loader .markers .registry",
    "_kernels.cache": "",
    "_kernels.loader": ".cache .markers .registry",
    "_kernels.loop": ". ._math .laws .layout .physics",
    "_kernels.markers": ".cache",
    "_kernels.registry": "",
    "_kernels._math": ".",
    "_kernels.arm": ". ._math .layout .physics",
    "_kernels.envs": ". ._math .layout .physics",
    "_kernels.laws": ". ._math .layout .physics .swingup",
    "_kernels.swingup": ". .layout",
    "_kernels.layout": "",
    "_kernels.physics": ". ._math .layout",
    "_kernels.sim": ". ._math .laws .layout .loop .physics",
    "_kernels.step": ". .layout .loop",
    "_kernels.sweep": ". ._math .layout .physics .sim",
    "_model": "angles",
    "_validate": "",
    "_version": "",
    "angles": "_validate",
    "animation": "output plotting.sim",
    "app": "",
    "app.app": ".hud .input .kernels .keys .loop .messages .render .runner .scenes.base .settings .switcher "
               ".watcher .window",
    "app.demo": ".app .draw .hud .scenes .script .settings output",
    "app.hud": ".input .keys .scenes .settings angles",
    "app.input": ".keys .messages",
    "app.keys": ".messages .settings .switcher",
    "app.messages": "errors",
    "app.render": ".draw .figure .hud output",
    "app.runner": ".loop .messages errors",
    "app.scenes": ".base .follow .registry .spring .swingup .wall .workspace",
    "app.scenes.base": ".handoff app.settings arm workspace",
    "app.scenes.follow": ".base .registry app.demo app.script control sim workspace",
    "app.scenes.handoff": "sim",
    "app.scenes.registry": "",
    "app.scenes.spring": ".base .registry app.demo app.script control sim workspace",
    "app.scenes.swingup": ".base .registry app.demo app.script realaigym realaigym.evaluate sim",
    "app.scenes.wall": ".base .registry app.demo app.script control sim workspace",
    "app.scenes.workspace": ".base .registry app.demo app.script workspace",
    "app.settings": ".scenes angles",
    "app.switcher": ".messages .scenes .settings",
    "app.watcher": ".settings control.user",
    "app.window": ". .hud .view",
    "app.draw": ".view",
    "app.envrender": ". .draw .scenes.base .settings .view",
    "app.figure": "angles output",
    "app.kernels": "warmup",
    "app.loop": "_validate",
    "app.script": ".keys .settings",
    "app.view": "",
    "arm": "_kernels _model _validate export",
    "check": "_model angles arm usercode worker worker.protocol worker.record",
    "cli": "_version control.user errors output sim warmup",
    "cli._common": "_validate angles config control.user output sim",
    "cli.check_cmd": "._common check output taskcheck usercode",
    "cli.course_cmd": "course output",
    "cli.export_cmd": "._common workspace workspace.limits",
    "cli.realaigym_cmd": "._common realaigym realaigym.battery",
    "cli.lab_cmd": "._common app app.app app.demo app.loop app.script app.settings control.user course errors "
                   "output",
    "cli.simulate_cmd": "._common _validate animation control control.user errors plotting.sim sim spring workspace",
    "cli.sweep_cmd": "._common _kernels control parallel plotting plotting.sim spring sweep",
    "cli.warmup_cmd": "warmup",
    "cli.web_cmd": "",
    "cli.workspace_cmd": "._common angles plotting.workspace workspace",
    # The browser port's golden vectors, written from the public API and the model's equations.
    "web.golden": "twolink _model control realaigym realaigym.evaluate sim",
    "config": "arm",
    "course": "_version",
    "control": ".base .computed_torque .impedance .kinematic .lqr .pd .swingup .tvlqr .user .wall",
    "control.base": "_kernels.layout _model _validate arm workspace",
    "control.computed_torque": ".base _kernels.layout _model trajectory",
    "control.impedance": ".base _kernels.layout _model _validate trajectory",
    "control.kinematic": ".base _validate",
    "control.lqr": ".base _model angles",
    "control._designs": "",
    "control.swingup": "._designs .base _kernels.layout _model angles",
    "control.trajopt": "_model",
    "control.tvlqr": "._designs .base .swingup .trajopt _kernels.layout angles",
    "control.pd": ".base _kernels.layout _model trajectory",
    "control.user": ".base _model stability usercode worker worker.protocol",
    "control.wall": ".base _kernels.layout _model _validate arm env trajectory",
    "env": "_kernels.layout _model _validate arm",
    "envs": ".push .reach .swingup .tasks",
    "envs.core": ".tasks _kernels.layout app.envrender",
    "envs.push": ".core .tasks _kernels.layout",
    "envs.reach": ".core .tasks _kernels.layout",
    "envs.swingup": ".core .tasks",
    "envs.tasks": ("_kernels _kernels.layout _model _validate arm env guard integrators realaigym.convention "
                   "realaigym.criteria realaigym.presets realaigym.protocol"),
    "errors": "",
    "export": "_validate _version",
    "guard": "_model arm env",
    "integrators": "_model arm env errors",
    "lab": "app app.app app.loop app.script app.settings",
    "output": "",
    "parallel": "_validate errors",
    "plotting": "",
    "plotting.animate": ".sim",
    "plotting.sim": "output",
    "plotting.workspace": "angles workspace workspace.limits",
    "result": "arm output plotting.animate plotting.sim",
    "sim": ".perturb .run .simulator env errors guard integrators result",
    "spring": "arm control",
    "realaigym": ".battery .convention .criteria .csvfile .evaluate .presets .protocol .trajectories",
    "realaigym.convention": "_validate",
    "realaigym.criteria": ".csvfile .protocol _validate",
    "realaigym.csvfile": "",
    "realaigym.evaluate": ".convention .criteria .presets .protocol .trajectories control.tvlqr sim",
    "realaigym.presets": "arm",
    "realaigym.protocol": "",
    "realaigym.battery": ".convention .evaluate .presets .protocol _model control.base errors parallel sim sim.perturb",
    "realaigym.trajectories": ".convention .csvfile .presets .protocol control.trajopt",
    "stability": "arm",
    "sim.fast": ".perturb .ticks _kernels _kernels.layout env guard result",
    "sim.run": ".fast .simulator _kernels _model _validate arm env result",
    "sim.perturb": "_kernels.layout",
    "sim.simulator": ".fast .perturb .ticks _model _validate arm control.base env errors guard integrators result",
    "sim.ticks": "",
    "sweep": "_kernels _kernels.layout _model _validate control guard parallel sim spring",
    "trajectory": "_kernels.layout _model _validate",
    "usercode": "",
    "warmup": "_kernels arm control envs sim sweep workspace",
    "worker": ".protocol",
    "worker.child": ".protocol .record arm control.user usercode",
    "worker.record": "twolink",
    "taskcheck": "arm check control control.user env sim usercode workspace",
    "worker.protocol": "",
    "workspace": ".boundary .closest .limits .sampling",
    "workspace.boundary": ".closest .geometry .limits",
    "workspace.closest": ".geometry .limits _model _validate",
    "workspace.geometry": ".limits",
    "workspace.limits": "_validate",
    "workspace.sampling": ".limits _validate",
}

# layer -> what no module in it may import (a module or anything below it).
LAYERS = {
    "control": ("sim", "app", "cli", "sweep", "spring", "_kernels.sim", "_kernels.step"),
    "_kernels": ("sim", "control", "app", "cli", "sweep", "spring", "plotting", "envs"),
    # The Gymnasium environments sit on the physics (arm, env, integrators, guard, kernels), not on the
    # simulator or the controllers; they reach the lab only through app.envrender, when rendering.
    "envs": ("sim", "control", "cli", "sweep", "spring", "_kernels.sim", "_kernels.step", "app.app",
             "app.scenes"),
    "_model": ("arm", "sim", "control", "workspace", "_kernels"),
    "arm": ("sim", "control", "workspace", "env"),
    "export": ("arm", "sim", "control", "workspace", "env", "_kernels"),
    "env": ("sim", "control"),
    "guard": ("sim", "control"),
    "integrators": ("sim", "control"),
    "result": ("sim", "control"),
    "workspace": ("sim", "control", "app", "cli"),
    "trajectory": ("sim", "control"),
    "spring": ("sim", "sweep", "cli", "app"),
    "check": ("sim", "control", "cli", "app"),
    "angles": ("arm", "_model", "sim", "control"),
    "realaigym": ("app", "cli"),
    "worker": ("sim", "app", "cli", "sweep", "_kernels"),   # the child imports the user's file and little else
}


def _dotted(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


NAMES = {_dotted(p) for p in MODULES}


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


def _short(name: str) -> str:
    return name if name == "twolink" else name[len("twolink."):]


def _targets(path: Path) -> set:
    """The twolink modules a file imports, short names: ``from x import y`` counts as x.y when y is a module."""
    out = set()
    for mod, name, _alias in _imports(path):
        if mod.split(".")[0] != "twolink":
            continue
        full = f"{mod}.{name}" if name is not None else mod
        out.add(_short(full if full in NAMES else mod))
    out.discard(_short(_dotted(path)))
    return out


def _allowed(module: str) -> set:
    """ALLOWED[module] as short names, the relative ones resolved against the module's package."""
    parts = module.split(".")
    if module == "twolink" or SRC.joinpath(*parts, "__init__.py").exists():
        package = module
    else:
        package = ".".join(parts[:-1]) or "twolink"
    out = set()
    for entry in ALLOWED[module].split():
        if entry.startswith("."):
            assert package != "twolink", f"ALLOWED[{module!r}]: {entry!r} is relative, outside a subpackage"
            out.add(package + entry if entry != "." else package)
        else:
            out.add(entry)
    return out


def _in_kernels(name: str) -> bool:
    return name == "twolink._kernels" or name.startswith("twolink._kernels.")


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def test_every_module_is_in_the_allow_list():
    modules = {_short(n) for n in NAMES}
    missing = sorted(modules - set(ALLOWED))
    stale = sorted(set(ALLOWED) - modules)
    assert not missing, f"new modules: add a line to ALLOWED in tests/test_architecture.py for each of {missing}"
    assert not stale, f"ALLOWED lists modules that no longer exist: {stale}"


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _short(_dotted(p)))
def test_each_module_imports_only_what_the_allow_list_grants(path):
    me = _short(_dotted(path))
    if me not in ALLOWED:
        pytest.skip("not listed (test_every_module_is_in_the_allow_list fails)")
    allowed, used = _allowed(me), _targets(path)
    unknown = sorted(a for a in allowed if a != "twolink" and f"twolink.{a}" not in NAMES)
    assert not unknown, f"ALLOWED[{me!r}] names modules that do not exist: {unknown}"
    assert not used - allowed, f"{me} imports {sorted(used - allowed)}, which ALLOWED[{me!r}] does not grant"
    assert not allowed - used, f"ALLOWED[{me!r}] grants {sorted(allowed - used)}, which {me} no longer imports"


@pytest.mark.parametrize("layer", list(LAYERS))
def test_dependencies_point_down(layer):
    bad = set()
    for module in ALLOWED:
        if not (module == layer or module.startswith(layer + ".")):
            continue
        for target in _allowed(module):
            for f in LAYERS[layer]:
                if target == f or target.startswith(f + "."):
                    bad.add(f"{module} -> {target}")
    assert not bad, sorted(bad)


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


def test_kernel_layouts_do_not_import_numba():
    names = {mod for mod, _name, _alias in _imports(SRC / "_kernels" / "layout.py")}
    assert not any(n.split(".")[0] in ("numba", "llvmlite") for n in names), names


def test_only_the_app_imports_pygame():
    users = {_dotted(p) for p in MODULES
             if any(mod.split(".")[0] == "pygame" for mod, _n, _a in _imports(p))}
    assert users and all(u.startswith("twolink.app") for u in users), sorted(users)


def test_one_wording_of_an_error_on_one_line():
    # errors.one_line is the only one; the front ends had three copies of it.
    defs = sorted(f"{_dotted(p)}.{node.name}" for p in MODULES for node in ast.walk(ast.parse(p.read_text()))
                  if isinstance(node, ast.FunctionDef) and node.name.strip("_") == "one_line")
    assert defs == ["twolink.errors.one_line"], defs


def test_the_architecture_page_names_every_module_and_package():
    # The table of docs/architecture.md, "| `name.py` ... |" or "| `package/` ... |" rows.
    text = (SRC.parents[1] / "docs" / "architecture.md").read_text()
    table = " ".join(line for line in text.splitlines() if line.startswith("| `"))
    named = set(re.findall(r"`([A-Za-z_][\w/.]*)`", table))
    tops = {p.name if p.is_file() else p.name + "/" for p in SRC.iterdir()
            if (p.suffix == ".py" or (p / "__init__.py").exists()) and p.name not in ("__init__.py", "__main__.py",
                                                                                       "_version.py")}
    missing = sorted(t for t in tops if t not in named)
    assert not missing, f"docs/architecture.md's table of modules does not name {missing}"


def _current_line(path: Path) -> str:
    """The ALLOWED line that matches what a module imports today."""
    me = _short(_dotted(path))
    package = _short(_package(path))
    entries = []
    for t in _targets(path):
        if package != "twolink" and t == package:
            entries.append(".")
        elif package != "twolink" and t.startswith(package + "."):
            entries.append(t[len(package):])
        else:
            entries.append(t)
    entries.sort(key=lambda e: (not e.startswith("."), e))
    return f'    "{me}": "{" ".join(entries)}",'


if __name__ == "__main__":
    # `python tests/test_architecture.py` prints the lines of ALLOWED as the code stands, to review
    # and paste after adding or moving a module (the test, not this printout, is the rule).
    for p in MODULES:
        print(_current_line(p))
