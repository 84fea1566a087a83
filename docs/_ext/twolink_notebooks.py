"""Each tutorial as an ``.ipynb`` download, written from its MyST source at every build.

At the start of a build the tutorials (``twolink.course.notebooks()``: docs/tutorials/*.md but
the index) are written as notebooks without outputs into ``_notebooks/`` (excluded from the
pages, ignored by git), with the same conversion as ``twolink course export``. Each tutorial
page gets a download link under its title, added to the source as it is read, so the ``.md``
that Jupyter opens carries no line meant for the site; ``tutorials/index.md`` links them too.
"""

from __future__ import annotations

from pathlib import Path

OUT = "_notebooks"
DOCS = "tutorials"


def line(name: str) -> str:
    """The MyST line that offers tutorial ``name`` as a download (relative to a page in tutorials/)."""
    return (f"{{download}}`Download this notebook ({name}.ipynb) <../{OUT}/{name}.ipynb>`: it runs on its own "
            "except where it reads an example file; `twolink course export DIR` writes all of them with those "
            "files ([Teaching](../teaching.md)).")


def generate(app) -> list[Path]:
    """Write ``_notebooks/NAME.ipynb`` for every tutorial; returns their paths."""
    import nbformat

    from twolink.course import notebook_from_markdown, notebooks

    out = Path(app.srcdir) / OUT
    out.mkdir(exist_ok=True)
    paths = []
    for name, md in notebooks().items():
        nb = notebook_from_markdown(md)
        nbformat.validate(nb)
        text = nbformat.writes(nb) + "\n"
        path = out / f"{name}.ipynb"
        if not path.exists() or path.read_text(encoding="utf-8") != text:   # unchanged ones keep their mtime
            path.write_text(text, encoding="utf-8")
        paths.append(path)
    for stale in set(out.glob("*.ipynb")) - set(paths):
        stale.unlink()
    return paths


def add_link(app, docname, source) -> None:
    """Put the download line under the title of a tutorial's page."""
    folder, _, name = docname.partition("/")
    if folder != DOCS or not (Path(app.srcdir) / OUT / f"{name}.ipynb").is_file():
        return
    lines = source[0].split("\n")
    for i, text in enumerate(lines):
        if text.startswith("# "):
            lines[i + 1:i + 1] = ["", line(name)]
            source[0] = "\n".join(lines)
            return


def setup(app):
    app.connect("builder-inited", generate)
    app.connect("source-read", add_link)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


__all__ = ["OUT", "line", "generate", "add_link", "setup"]
