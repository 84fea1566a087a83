"""``twolink course export DIR``: the student release of the course (docs/teaching.md)."""

from __future__ import annotations


def register(subparsers) -> None:
    """Add ``course`` and its subcommand ``export``."""
    p = subparsers.add_parser(
        "course",
        description="The course that ships with twolink (docs/teaching.md).")
    sub = p.add_subparsers(dest="course_command", metavar="SUBCOMMAND", parser_class=type(p))
    e = sub.add_parser(
        "export", help="write the tutorials as .ipynb notebooks, the exercise templates, the example "
                       "controllers and the lab scripts into DIR",
        description="Write a release of the course into DIR, in the repository's layout: docs/tutorials/*.ipynb "
                    "(the tutorials without outputs), examples/exercises/ (the templates), examples/controllers/, "
                    "docs/scripts/ and a README.md. The worked solutions are left out unless --with-solutions. "
                    "Needs jupytext (pip install 'twolink[notebooks]').")
    e.add_argument("dir", metavar="DIR", help="the folder to write (new or empty, unless --force)")
    e.add_argument("--with-solutions", action="store_true",
                   help="include examples/exercises/solutions/ (the teacher's copy)")
    e.add_argument("--force", action="store_true",
                   help="write into a non-empty DIR: the release's files are replaced, and a solutions folder "
                        "from an earlier export is removed unless --with-solutions")
    e.set_defaults(handler=run_export)
    p.set_defaults(handler=lambda args: p.print_help() or 0)


def run_export(args) -> int:
    """Handler of ``twolink course export``."""
    import os

    from ..course import export
    from ..output import check_dir

    check_dir("DIR", args.dir)   # an existing folder, or one whose parent exists; before any work
    written = export(args.dir, with_solutions=args.with_solutions, force=args.force)
    n_nb = sum(1 for p in written if p.suffix == ".ipynb")
    n_sol = sum(1 for p in written if p.parts[:3] == ("examples", "exercises", "solutions"))
    what = f"{n_nb} notebooks, {len(written) - n_nb - n_sol - 1} files"
    what += f", {n_sol} solutions" if n_sol else ", no solutions"
    print(f"wrote {os.path.abspath(args.dir)}: {what} (see its README.md)")
    return 0
