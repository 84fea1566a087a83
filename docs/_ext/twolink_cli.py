"""The command-line reference, one page per command, generated from the parser at every build.

``cli.md`` is the index: it lists the commands with their one-line help and holds the toctree
of the pages this extension writes into ``cli/`` (one per subcommand of
``twolink.cli.build_parser()``, each an ``argparse`` directive restricted to that command).
A new command therefore gets its page, its line in the index and its place in the site's
navigation with no edit here; a page per command keeps the right-hand section navigation of
each page short and working (one 28,000 px page had left it empty).
"""

from __future__ import annotations

import argparse
from pathlib import Path

OUT = "cli"


def commands() -> list[tuple[str, str, list[str]]]:
    """``(name, one-line help, sub-subcommand names)`` of every ``twolink`` command, in --help order."""
    from twolink.cli import build_parser

    out = []
    for action in build_parser()._actions:
        if not isinstance(action, argparse._SubParsersAction):
            continue
        helps = {a.dest: a.help or "" for a in action._choices_actions}
        for name, sub in action.choices.items():
            nested = [list(a.choices) for a in sub._actions if isinstance(a, argparse._SubParsersAction)]
            out.append((name, helps.get(name, ""), nested[0] if nested else []))
    return out


def page(name: str, help_text: str, nested: list[str]) -> str:
    """The Markdown source of one command's page."""
    intro = help_text[:1].upper() + help_text[1:]
    lines = [f"# twolink {name}", "", f"{intro}." if intro and not intro.endswith(".") else intro, ""]
    if nested:
        lines += ["Subcommands: " + ", ".join(f"`twolink {name} {n}`" for n in nested) + ".", ""]
    lines += ["```{eval-rst}", ".. argparse::", "   :module: twolink.cli", "   :func: build_parser",
              "   :prog: twolink", f"   :path: {name}", "```", ""]
    return "\n".join(lines)


def index_table(cmds) -> str:
    """The index's table of commands (Markdown), each linked to its page."""
    rows = ["| command | what it does |", "|---|---|"]
    for name, help_text, _ in cmds:
        rows.append(f"| [`twolink {name}`]({OUT}/{name}.md) | {help_text} |")
    return "\n".join(rows)


def generate(app) -> None:
    src = Path(app.srcdir)
    out = src / OUT
    out.mkdir(exist_ok=True)
    cmds = commands()
    wanted = {f"{name}.md" for name, _, _ in cmds}
    for stale in out.glob("*.md"):
        if stale.name not in wanted:
            stale.unlink()
    for name, help_text, nested in cmds:
        path = out / f"{name}.md"
        text = page(name, help_text, nested)
        if not path.exists() or path.read_text(encoding="utf-8") != text:   # unchanged pages keep their mtime
            path.write_text(text, encoding="utf-8")
    # Included by cli.md, so its links and toctree entries are relative to cli.md.
    table = out / "_commands.md"
    entries = "\n".join(f"{OUT}/{n}" for n, _, _ in cmds)
    text = index_table(cmds) + "\n\n```{toctree}\n:hidden:\n\n" + entries + "\n```\n"
    if not table.exists() or table.read_text(encoding="utf-8") != text:
        table.write_text(text, encoding="utf-8")


def setup(app):
    app.connect("builder-inited", generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


__all__ = ["commands", "page", "index_table", "setup"]
