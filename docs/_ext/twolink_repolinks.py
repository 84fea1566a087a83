"""Repository paths on the site are links to the files themselves.

An inline literal that names a file or folder of the repository (``examples/controllers/pd_gravity.py``,
``tests/test_batch.py``, ``twolink/_model.py: linearize``, ``_kernels/laws.py``) becomes a link to a
page of the site that shows it: a file as highlighted source, a folder as a list of its files. The
pages are written into ``_repo/`` of the built site, so they work offline and from any static
host, and always show the sources the site was built from. Paths inside code blocks are left as
they are (a command is not a link), and so is anything that is not a tracked file of the repository.

A path is looked up as written, then under ``src/`` and ``src/twolink/`` (the docs often write
``twolink/sim.py`` or ``_kernels/sim.py``).
"""

from __future__ import annotations

import html
import os
import posixpath
import re
import subprocess
from pathlib import Path

from docutils import nodes

OUT = "_repo"
_PATH = re.compile(r"^[A-Za-z0-9_.][A-Za-z0-9_./-]*(/[A-Za-z0-9_.-]*)+$|^[A-Za-z0-9_.-]+\.(py|md|toml|txt|cfg)$")
_PREFIXES = ("", "src/", "src/twolink/")


def tracked_files(root: Path) -> set[str]:
    """The repository's files (``git ls-files``), or every file under it where git is not there."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=root, capture_output=True, check=True, timeout=60).stdout
        return {p for p in out.decode("utf-8", "replace").split("\0") if p}
    except (OSError, subprocess.SubprocessError):
        skip = {".git", ".venv", "_build", "__pycache__", "node_modules"}
        found = set()
        for dirpath, dirnames, filenames in os.walk(root):
            dirnames[:] = [d for d in dirnames if d not in skip]
            for f in filenames:
                found.add(Path(dirpath, f).relative_to(root).as_posix())
        return found


class Repository:
    """The tracked files and folders, and the lookup of a path written in the docs."""

    def __init__(self, root: Path):
        self.root = root
        self.files = tracked_files(root)
        self.dirs = {posixpath.dirname(f) for f in self.files}
        for d in list(self.dirs):
            while d:
                d = posixpath.dirname(d)
                self.dirs.add(d)
        self.dirs.discard("")
        self.texts = {f for f in self.files if _is_text(root / f)}   # the files that get a page

    def shown(self, path: str) -> bool:
        """Whether ``path`` gets a page: a text file, or a folder."""
        return path in self.texts or path in self.dirs

    def resolve(self, text: str) -> str | None:
        """The repository path that ``text`` names (``"path"`` or ``"path: symbol"``), or None."""
        path = text.split(":", 1)[0].strip()
        if not path or path.startswith(("/", "..")) or not _PATH.match(path):
            return None
        for prefix in _PREFIXES:
            cand = (prefix + path).rstrip("/")
            if self.shown(cand):
                return cand
        return None


def _is_text(path: Path, limit: int = 400_000) -> bool:
    try:
        if not path.is_file() or path.stat().st_size > limit:
            return False
        path.read_bytes().decode("utf-8")
        return True
    except (OSError, UnicodeDecodeError):
        return False


_REPO: dict = {}


def _repository(app) -> Repository:
    if "repo" not in _REPO:
        _REPO["repo"] = Repository(Path(app.confdir).parent)
    return _REPO["repo"]


def page_of(path: str, repo: Repository) -> str:
    """The site-relative page that shows ``path``."""
    return f"{OUT}/{path}/index.html" if path in repo.dirs else f"{OUT}/{path}.html"


def link_paths(app, doctree, docname) -> None:
    """Wrap every inline literal that names a repository path in a link to its page."""
    repo = _repository(app)
    for literal in list(doctree.findall(nodes.literal)):
        if isinstance(literal.parent, (nodes.reference, nodes.literal_block)):
            continue
        path = repo.resolve(literal.astext())
        if path is None:
            continue
        target = page_of(path, repo)
        here = posixpath.dirname(app.builder.get_target_uri(docname))
        ref = nodes.reference("", "", internal=True, refuri=posixpath.relpath(target, here or "."),
                              classes=["repo-path"])
        literal.replace_self(ref)
        ref.append(literal)


_STYLE = ("body{font-family:system-ui,sans-serif;margin:2rem;max-width:80rem} "
          "pre{font-size:0.8rem;line-height:1.4;overflow-x:auto}")


def _shell(title: str, body: str, depth: int) -> str:
    up = "../" * depth
    name = html.escape(title)
    return (f'<!DOCTYPE html>\n<html lang="en" data-theme="light"><head><meta charset="utf-8">'
            f'<title>{name} - twolink</title><link rel="stylesheet" href="{up}_static/pygments.css">'
            f'<style>{_STYLE}</style></head><body><p><a href="{up}index.html">twolink</a> / repository: '
            f'<code>{name}</code></p>{body}</body></html>\n')


def write_pages(app, exc) -> None:
    """A page for every tracked text file and folder (after an HTML build)."""
    if exc is not None or app.builder.format != "html":
        return
    from pygments import highlight
    from pygments.formatters import HtmlFormatter
    from pygments.lexers import TextLexer, get_lexer_for_filename
    from pygments.util import ClassNotFound

    repo = _repository(app)
    out = Path(app.outdir) / OUT
    for f in sorted(repo.texts):
        text = (repo.root / f).read_text(encoding="utf-8")
        try:
            lexer = get_lexer_for_filename(f, stripnl=False)
        except ClassNotFound:
            lexer = TextLexer(stripnl=False)
        body = highlight(text, lexer, HtmlFormatter(cssclass="highlight"))
        dest = out / f"{f}.html"
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(_shell(f, body, f.count("/") + 1), encoding="utf-8")
    for d in sorted(repo.dirs):
        entries = sorted({p[len(d) + 1:].split("/", 1)[0] for p in repo.texts | repo.dirs if p.startswith(d + "/")})
        items = "".join(
            f'<li><a href="{html.escape(e)}/index.html">{html.escape(e)}/</a></li>' if f"{d}/{e}" in repo.dirs
            else f'<li><a href="{html.escape(e)}.html">{html.escape(e)}</a></li>' for e in entries)
        dest = out / d / "index.html"
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_text(_shell(d + "/", f"<ul>{items}</ul>", d.count("/") + 2), encoding="utf-8")


def setup(app):
    app.connect("doctree-resolved", link_paths)
    app.connect("build-finished", write_pages)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


__all__ = ["Repository", "tracked_files", "page_of", "link_paths", "write_pages", "setup"]
