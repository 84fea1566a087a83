"""The course material that ships with twolink, and the student release of it.

The material is the tutorial notebooks (MyST markdown in ``docs/tutorials/``), the lab's scripts
(``docs/scripts/*.toml``), the example controllers and the exercise templates (``examples/``) and
the worked solutions (``examples/exercises/solutions/``). Its one copy is the repository's; the
wheel carries it as package data under ``twolink/_course/``, in the same layout, put there by the
build hook in ``setup.py`` from the table :data:`MATERIAL` below. So :func:`material_root` is
``twolink/_course`` in an installed package and the repository in a source checkout, and every
path below is the same relative to either.

A release keeps that layout, so every path the documentation names (``examples/controllers/...``,
``docs/scripts/follow.toml``) works from the release's folder, and the notebooks in
``docs/tutorials/`` find the examples by the relative paths they use in the repository.

This module imports nothing from twolink at module level: ``setup.py`` reads :data:`MATERIAL`
from it before twolink's dependencies are installed.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path

# (folder, file pattern, kind) of each part of the material, relative to material_root(). The kinds:
# "notebook" (MyST markdown, written out as .ipynb), "file" (copied) and "solution" (copied only when asked).
MATERIAL = (
    ("docs/tutorials", "*.md", "notebook"),
    ("docs/scripts", "*.toml", "file"),
    ("examples/controllers", "*.py", "file"),
    ("examples/exercises", "*.py", "file"),
    ("examples/exercises/solutions", "*.py", "solution"),
)
NOT_NOTEBOOKS = ("index.md",)   # docs/tutorials/index.md is the site's page about the notebooks
SCRIPTS = "docs/scripts"        # where the shipped lab scripts are: `twolink lab --script follow`
SOLUTIONS = "examples/exercises/solutions"
PACKAGED = "_course"            # the material's folder inside the installed package
INSTALL_HINT = "pip install 'twolink[notebooks]'"


def material_root() -> Path:
    """The folder the material's paths are relative to.

    Returns
    -------
    Path
        ``twolink/_course`` of an installed package, else the source checkout the package runs from.

    Raises
    ------
    FileNotFoundError
        If neither is there (a package built without the material).
    """
    here = Path(__file__).resolve().parent
    packaged = here / PACKAGED
    if packaged.is_dir():
        return packaged
    checkout = here.parent.parent
    if (checkout / "docs" / "tutorials").is_dir() and (checkout / "examples").is_dir():
        return checkout
    raise FileNotFoundError(f"the course material is not in {packaged} nor in a source checkout at {checkout}: "
                            "reinstall twolink from a wheel or a clone of the repository")


def material(kinds=("notebook", "file", "solution"), root=None) -> list[Path]:
    """The material's files of the given kinds, as paths relative to the root, sorted.

    Parameters
    ----------
    kinds : iterable of str
        Any of ``"notebook"``, ``"file"``, ``"solution"`` (the kinds of :data:`MATERIAL`).
    root : path-like, optional
        The folder to look in (default :func:`material_root`).

    Returns
    -------
    list of Path
    """
    root = Path(material_root() if root is None else root)
    out = []
    for folder, pattern, kind in MATERIAL:
        if kind not in kinds:
            continue
        for path in sorted((root / folder).glob(pattern)):
            if path.is_file() and not (kind == "notebook" and path.name in NOT_NOTEBOOKS):
                out.append(path.relative_to(root))
    return out


def notebooks() -> dict[str, Path]:
    """The tutorial notebooks, ``{name: absolute path of its MyST markdown}``, in file-name order."""
    root = material_root()
    return {p.stem: root / p for p in material(("notebook",), root)}


def shipped_scripts() -> dict[str, Path]:
    """The lab scripts that ship with twolink, ``{name: path}``: ``follow``, ``spring``, ``wall``, ``workspace``."""
    root = material_root()
    return {p.stem: root / p for p in sorted((root / SCRIPTS).glob("*.toml"))}


def script_path(value: str, option: str = "--script") -> Path:
    """A script named on the command line: a path to a file, or the name of a shipped script.

    Parameters
    ----------
    value : str
        A path (an existing file, or anything with a folder or a ``.toml`` suffix: reading it reports
        what is wrong with it) or a shipped script's name (``follow``, ``wall``, ...).
    option : str
        The option's name, for the error message.

    Returns
    -------
    Path

    Raises
    ------
    ValueError
        If ``value`` is a name that is neither an existing file nor a shipped script (the message lists
        the shipped names).
    """
    path = Path(value)
    if path.is_file() or os.sep in value or "/" in value or value.endswith(".toml"):
        return path   # a path: reading it reports what is wrong with it
    try:
        shipped = shipped_scripts()
    except FileNotFoundError:
        shipped = {}
    if value in shipped:
        return shipped[value]
    names = ", ".join(shipped) or "none in this install"
    raise ValueError(f"{option} {value!r}: no such file nor a shipped script ({names})")


def _jupytext():
    try:
        import jupytext
    except ImportError:
        raise ValueError(f"writing the notebooks as .ipynb needs jupytext: {INSTALL_HINT}") from None
    return jupytext


def notebook_from_markdown(path):
    """A tutorial's MyST markdown as a notebook, without outputs, ready to write as ``.ipynb``.

    Parameters
    ----------
    path : path-like
        A ``.md`` notebook in jupytext's MyST format.

    Returns
    -------
    nbformat.NotebookNode

    Raises
    ------
    ValueError
        If jupytext is not installed (the message says how to install it).
    """
    jupytext = _jupytext()
    nb = jupytext.read(Path(path))
    nb.metadata.pop("jupytext", None)   # an .ipynb of its own, not one half of a jupytext pair
    for i, cell in enumerate(nb.cells):
        if "id" in cell:
            cell.id = f"cell-{i}"       # the same release from the same source (jupytext draws random ids)
    return nb


def write_notebook(nb, path) -> None:
    """Write a notebook as ``.ipynb`` (nbformat 4)."""
    _jupytext().write(nb, str(path), fmt="ipynb")


README = """\
# {title}

Made by `twolink course export` (twolink {version}). The folders keep the layout of twolink's
repository, so every path in twolink's documentation works from here.

| folder | what is in it |
|---|---|
| `docs/tutorials/` | the tutorial notebooks, one per task, with exercises at the end |
| `examples/exercises/` | the exercise templates: copy one, fill in the functions, check it |
| `examples/controllers/` | example controllers for the lab and `twolink simulate custom` |
| `docs/scripts/` | the lab's scripts (`twolink lab --script follow` runs the shipped copy) |
{solutions_row}
Start (in the environment where twolink is installed, with the notebooks extra):

    pip install 'twolink[notebooks]'
    jupyter lab --notebook-dir=docs/tutorials

Run the notebooks from `docs/tutorials/`, as Jupyter does when you open them there. Check the
Task 0 maths from this folder with

    twolink check my_task0.py

after copying `examples/exercises/task0_template.py` to `my_task0.py` and filling it in.
"""


def export(directory, with_solutions: bool = False, force: bool = False) -> list[Path]:
    """Write the course material into ``directory``: the student release (or the teacher's, with solutions).

    The tutorials become ``.ipynb`` notebooks without outputs; the scripts, example controllers
    and exercise templates are copied; the worked solutions only with ``with_solutions``. A
    ``README.md`` says what is where.

    Parameters
    ----------
    directory : path-like
        The release's folder. It must not exist or be empty, unless ``force``.
    with_solutions : bool
        Include ``examples/exercises/solutions/``.
    force : bool
        Write into a non-empty folder: the release's files are replaced, and a solutions folder
        left there by an earlier export is removed unless ``with_solutions`` (so that a student
        release never carries the solutions). Other files are left alone.

    Returns
    -------
    list of Path
        The files written, relative to ``directory``.

    Raises
    ------
    ValueError
        If the folder is not empty and ``force`` is false, if it is a file, or if jupytext is missing.
    """
    dest = Path(directory)
    if dest.exists() and not dest.is_dir():
        raise ValueError(f"course export: {str(dest)!r} is a file, not a folder")
    if dest.is_dir() and any(dest.iterdir()) and not force:
        raise ValueError(f"course export: {str(dest)!r} is not empty; choose a new folder or add --force")
    _jupytext()   # before anything is written
    from ._version import __version__

    root = material_root()
    kinds = ("notebook", "file", "solution") if with_solutions else ("notebook", "file")
    files = material(kinds, root)
    dest.parent.mkdir(parents=True, exist_ok=True)
    # Everything is written into a temporary folder beside the release first, then moved in.
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}-", dir=dest.parent))
    written = []
    try:
        for rel in files:
            out = tmp / rel
            out.parent.mkdir(parents=True, exist_ok=True)
            if rel.suffix == ".md" and rel.parent.as_posix() == "docs/tutorials":
                out = out.with_suffix(".ipynb")
                write_notebook(notebook_from_markdown(root / rel), out)
            else:
                shutil.copyfile(root / rel, out)
            written.append(out.relative_to(tmp))
        title = "twolink course: teacher's copy, with solutions" if with_solutions else "twolink course"
        row = ("| `examples/exercises/solutions/` | the worked solutions (the teacher's copy only) |\n"
               if with_solutions else "")
        (tmp / "README.md").write_text(README.format(title=title, version=__version__, solutions_row=row),
                                       encoding="utf-8")
        written.append(Path("README.md"))
        dest.mkdir(exist_ok=True)
        if not with_solutions and (dest / SOLUTIONS).exists():
            shutil.rmtree(dest / SOLUTIONS)
        for rel in written:
            target = dest / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(tmp / rel, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return sorted(written)


__all__ = ["MATERIAL", "material_root", "material", "notebooks", "shipped_scripts", "script_path",
           "notebook_from_markdown", "write_notebook", "export"]
