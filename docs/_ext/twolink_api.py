"""The API reference, generated from the package itself at the start of every build.

Every public module of ``twolink`` gets a page (``api/twolink.X.rst``): its docstring, a
table of the names in its ``__all__``, and the full documentation of each of those names
that it defines. A name re-exported from elsewhere links to the one place where it is
documented (its defining module, when that module is public). So adding a public module
or a name to an ``__all__`` needs no change here; a module is left out only by naming it
in ``api_exclude`` in conf.py (front ends with their own pages) or by a leading
underscore (private).

References to a re-exported name, such as ``twolink.Arm`` or ``twolink.sim.Result``, or an
unqualified ``Arm`` in a module that imports it, are resolved to that one place by the
``missing-reference`` handler below. A reference that still resolves to nothing stays a
warning, and the build (``-W``) fails on it.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import types
from pathlib import Path

from docutils import nodes

OUT = "api"
_CATALOGUE: dict = {}   # the one Catalogue of this build (modules cannot go into Sphinx's pickled env)


def public_modules(package: str, exclude) -> list[str]:
    """The package and its public submodules, in walk order, without the excluded subtrees."""
    pkg = importlib.import_module(package)
    names = [package]
    for info in pkgutil.walk_packages(pkg.__path__, package + ".", onerror=lambda name: None):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts[1:]):
            continue
        if any(info.name == e or info.name.startswith(e + ".") for e in exclude):
            continue
        names.append(info.name)
    return names


def exported(module) -> list[str]:
    """The module's public names: its ``__all__``, else what it defines without a leading underscore."""
    names = getattr(module, "__all__", None)
    if names is not None:
        return [n for n in names if not n.startswith("__")]
    return [n for n, v in vars(module).items() if not n.startswith("_")
            and getattr(v, "__module__", None) == module.__name__
            and (inspect.isclass(v) or inspect.isfunction(v))]


def _kind(obj) -> str:
    if isinstance(obj, types.ModuleType):
        return "module"
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if callable(obj) and not isinstance(obj, (int, float, str, tuple, list, dict)):
        return "function"
    return "data"


_ROLE = re.compile(r":(?:py:)?(\w+):`(~?)([^`<>]+?)`")


def _summary(obj, cat=None) -> str:
    """The first paragraph of a docstring, with its references made absolute (it is shown on another page)."""
    if _kind(obj) == "data":
        return ""
    doc = inspect.getdoc(obj) or ""
    line = doc.strip().split("\n\n")[0].replace("\n", " ").strip()
    context = obj.__name__ if isinstance(obj, types.ModuleType) else getattr(obj, "__module__", None)

    def absolute(m):
        role, tilde, target = m.groups()
        home = cat.resolve(target.lstrip("."), context) if cat is not None else None
        if home is None:
            return f"``{target.rsplit('.', 1)[-1] if tilde else target}``"
        shown = target.rsplit(".", 1)[-1] if tilde else target
        return f":{role}:`{shown} <{home}>`"

    return escape_pipes(_ROLE.sub(absolute, line))


_LITERAL = re.compile(r"(``.*?``|`[^`]*`)")


def escape_pipes(text: str) -> str:
    """``|x|`` outside literals and roles, escaped: docstrings write absolute values, not substitutions."""
    parts = _LITERAL.split(text)
    return "".join(p if i % 2 else p.replace("|", "\\|") for i, p in enumerate(parts))


def process_docstring(app, what, name, obj, options, lines):
    lines[:] = [escape_pipes(line) for line in lines]


class Catalogue:
    """Where each public object is documented: ``home[id(obj)] = "module.Name"``."""

    def __init__(self, modules):
        self.modules = {name: importlib.import_module(name) for name in modules}
        self.home: dict[int, str] = {}
        self.objects: dict[int, object] = {}
        for name, mod in self.modules.items():
            self.home[id(mod)] = name
        # First pass: objects documented where they are defined, when that module is public.
        for name, mod in self.modules.items():
            for attr in exported(mod):
                obj = getattr(mod, attr)
                if _kind(obj) in ("class", "exception", "function") and getattr(obj, "__module__", None) == name:
                    self.home.setdefault(id(obj), f"{name}.{attr}")
                    self.objects[id(obj)] = obj
        # Second pass: anything else (constants, objects defined in private modules) where first exported.
        for name, mod in self.modules.items():
            for attr in exported(mod):
                obj = getattr(mod, attr)
                if id(obj) not in self.home:
                    self.home[id(obj)] = f"{name}.{attr}"
                    self.objects[id(obj)] = obj

    def documented_here(self, modname, attr, obj) -> bool:
        return self.home.get(id(obj)) == f"{modname}.{attr}"

    def resolve(self, target: str, context: str | None, klass: str | None = None):
        """The documented name of what ``target`` refers to (from module ``context``, class ``klass``), or None."""
        for cand in self._candidates(target, context, klass):
            obj = _lookup(cand)
            if obj is not None and id(obj) in self.home:
                return self.home[id(obj)]
            # A member of a documented class: Class.member
            head, _, tail = cand.rpartition(".")
            owner = _lookup(head) if head else None
            if owner is not None and id(owner) in self.home and inspect.isclass(owner) and hasattr(owner, tail):
                return f"{self.home[id(owner)]}.{tail}"
        # A name no module in scope imports: the one documented object of that name, if there is exactly one,
        # or a member of the one documented class of that name.
        matches = {h for h in self.home.values() if h.endswith("." + target)}
        if len(matches) == 1:
            return matches.pop()
        owner = self._unique_class(target)
        if owner is not None:
            return f"{self.home[id(owner)]}.{target.rpartition('.')[2]}"
        return None

    def _unique_class(self, target):
        """For ``Class.member``: the one documented class called ``Class`` that has ``member``, or None."""
        head, _, tail = target.rpartition(".")
        if not head or "." in head:
            return None
        owners = [o for i, o in self.objects.items() if inspect.isclass(o) and self.home[i].endswith("." + head)]
        if len(owners) == 1 and (hasattr(owners[0], tail) or tail in _attribute_names(owners[0])):
            return owners[0]
        return None

    @staticmethod
    def _candidates(target, context, klass):
        out = [target]
        if context:
            if klass:
                out.insert(0, f"{context}.{klass}.{target}")
            out.append(f"{context}.{target}")
        return out

    def exists(self, target: str, context: str | None, klass: str | None = None) -> bool:
        """Whether ``target`` names something real that has no entry of its own (an undocumented member,
        an instance attribute listed in its class's Attributes section)."""
        for cand in self._candidates(target, context, klass):
            if _lookup(cand) is not None:
                return True
            head, _, tail = cand.rpartition(".")
            owner = _lookup(head) if head else None
            if inspect.isclass(owner) and (hasattr(owner, tail) or tail in _attribute_names(owner)):
                return True
        return self._unique_class(target) is not None


def _attribute_names(cls) -> set:
    from numpydoc.docscrape import ClassDoc

    try:
        doc = ClassDoc(cls, config={"show_class_members": False})
    except Exception:  # a docstring numpydoc cannot read has no Attributes section for us
        return set()
    names = set()
    for item in doc["Attributes"]:
        names |= {n.strip() for n in item.name.split(",")}
    return names


def _lookup(dotted: str):
    """The object named by a dotted path, importing modules on the way; None if there is none."""
    parts = dotted.split(".")
    if parts[0] != "twolink":
        return None
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _page(cat: Catalogue, modname: str) -> str:
    mod = cat.modules[modname]
    title = f"``{modname}``"
    lines = [title, "=" * len(title), "", f".. automodule:: {modname}", "   :no-members:", ""]
    names = exported(mod)
    subs = [m for m in cat.modules if m.startswith(modname + ".") and m.count(".") == modname.count(".") + 1]
    if names:
        lines += [".. list-table::", "   :widths: 30 70", ""]
        for attr in names:
            obj = getattr(mod, attr)
            kind = _kind(obj)
            home = cat.home.get(id(obj), f"{modname}.{attr}")
            role = {"module": "mod", "class": "class", "exception": "exc", "function": "func"}.get(kind, "data")
            where = "" if cat.documented_here(modname, attr, obj) or kind == "module" else \
                f" (from :mod:`{home.rsplit('.', 1)[0]}`)"
            lines += [f"   * - :{role}:`{attr} <{home}>`", f"     - {_summary(obj, cat)}{where}"]
        lines.append("")
    if subs:
        lines += ["Modules", "-------", "", ".. list-table::", "   :widths: 30 70", ""]
        for sub in subs:
            lines += [f"   * - :mod:`{sub}`", f"     - {_summary(cat.modules[sub], cat)}"]
        lines.append("")
    here = [a for a in names if _kind(getattr(mod, a)) != "module" and cat.documented_here(modname, a, getattr(mod, a))]
    for attr in here:
        obj = getattr(mod, attr)
        kind = _kind(obj)
        full = f"{modname}.{attr}"
        if kind in ("class", "exception"):
            inherits = [] if obj.__bases__ == (object,) else ["   :show-inheritance:"]
            lines += [f".. autoclass:: {full}", "   :members:"] + inherits + [""]
        elif kind == "function":
            lines += [f".. autofunction:: {full}", ""]
        else:
            value = repr(obj)
            lines += [f".. py:data:: {full}"] + ([f"   :value: {value}"] if len(value) <= 120 else []) + [""]
            doc = _constant_doc(mod, attr)
            if doc:
                lines += ["   " + escape_pipes(doc), ""]
    return "\n".join(lines)


def _constant_doc(mod, attr) -> str:
    """A constant's trailing ``# comment`` in its module's source, as its description."""
    try:
        source = inspect.getsource(mod)
    except (OSError, TypeError):
        return ""
    for line in source.splitlines():
        if line.startswith(f"{attr} =") or line.startswith(f"{attr}:"):
            _, _, comment = line.partition("#")
            return comment.strip()
    return ""


def generate(app) -> None:
    src = Path(app.srcdir) / OUT
    src.mkdir(exist_ok=True)
    modules = public_modules(app.config.api_package, app.config.api_exclude)
    cat = _CATALOGUE["twolink"] = Catalogue(modules)
    written = set()
    for modname in modules:
        path = src / f"{modname}.rst"
        text = _page(cat, modname)
        if not path.exists() or path.read_text() != text:   # keep mtimes, so incremental builds stay quick
            path.write_text(text)
        written.add(path.name)
    for stale in src.glob("*.rst"):
        if stale.name not in written:
            stale.unlink()
    index = ["API reference", "=============", "",
             "Every public module of twolink, generated from the package: each page shows the module's "
             "notes, a table of its public names (``__all__``) and the documentation of each name it "
             "defines. Names re-exported elsewhere, such as ``twolink.Arm``, link to that one place.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    index += [f"   {m}" for m in modules]
    text = "\n".join(index) + "\n"
    path = src / "index.rst"
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    cat = _CATALOGUE.get("twolink")
    if cat is None:
        cat = _CATALOGUE["twolink"] = Catalogue(public_modules(app.config.api_package, app.config.api_exclude))
    target = node.get("reftarget", "").lstrip("~.")
    context, klass = node.get("py:module"), node.get("py:class")
    home = cat.resolve(target, context, klass)
    domain = env.get_domain("py")
    if home is None and "." not in target:
        # A method named in prose without its class ("subclasses override :meth:`advance`"): the one
        # documented object of that name, as Sphinx's own search does for ".name".
        found = [name for name in domain.objects if name.endswith("." + target)]
        home = found[0] if len(found) == 1 else None
    if home is not None and home != target:
        for role in (node.get("reftype"), "obj"):
            found = domain.resolve_xref(env, node.get("refdoc"), app.builder, role, home, node, contnode)
            if found is not None:
                return found
    if cat.exists(target, context, klass):
        # Real, but without an entry of its own (an undocumented method, an instance attribute
        # described in its class's Attributes section): shown as code, not as a broken link.
        return contnode if isinstance(contnode, nodes.Node) else None
    return None


def setup(app):
    app.add_config_value("api_package", "twolink", "env")
    app.add_config_value("api_exclude", [], "env")
    app.connect("builder-inited", generate)
    app.connect("missing-reference", missing_reference)
    app.connect("autodoc-process-docstring", process_docstring, priority=400)   # before numpydoc
    return {"parallel_read_safe": True, "parallel_write_safe": True}


__all__ = ["public_modules", "exported", "Catalogue", "setup"]
