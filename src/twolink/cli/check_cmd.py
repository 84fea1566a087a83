"""``twolink check``: a student's own Task 0 functions against twolink's model."""

from __future__ import annotations

import sys

from ._common import print_json


def register(subparsers) -> None:
    """Add the ``check`` subcommand."""
    p = subparsers.add_parser(
        "check",
        description="Find the functions fk, jacobian, ik, static_torque, mass_matrix, gravity, "
                    "inverse_dynamics, lagrangian and momentum in FILE.py and compare each with twolink's "
                    "verified model on seeded random states of uniform-rod arms. Prints one row per "
                    "function with its worst relative error and the call that produced it; names the "
                    "mini-project's known slips where an answer matches one. Exit status 0 when every "
                    "function agrees (relative error <= 1e-9), 1 when one does not, 2 for a file that "
                    "cannot be loaded or defines none of them. See examples/exercises/task0_template.py.")
    p.add_argument("file", metavar="FILE.py", help="your Python file")
    p.add_argument("--angles", choices=("relative", "absolute"),
                   help="your angle convention: relative (q2 from link 1, twolink's) or absolute (both links "
                        "from +x, the mini-project's); default the file's ANGLES, else relative")
    p.add_argument("--states", type=int, default=300, metavar="N", help="random states in all (default 300)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object")
    p.set_defaults(handler=run_check)


def run_check(args) -> int:
    """Handler of ``twolink check``.

    The file runs in a worker process: what it prints goes to stderr as ``FILE.py: line``
    (with ``--json``, into the report's ``output`` instead), never into the table or the JSON.
    With ``--json`` a file that cannot be checked still gives a JSON object (``passed`` false,
    ``error``), and exit status 2.
    """
    from ..check import check
    from ..usercode import UserCodeError
    from ._common import echo_user_output

    echo = None if args.json else echo_user_output(args.file)
    try:
        report = check(args.file, angles=args.angles, states=args.states, seed=args.seed, on_output=echo)
    except UserCodeError as exc:
        if not args.json:
            raise
        print_json({"source": args.file, "passed": False, "error": " ".join(str(exc).split()),
                    "functions": {}, "output": list(getattr(exc, "output", []))})
        print(f"twolink: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if args.json:
        print_json(report.to_dict())
    else:
        print(report.table())
    return report.exit_code
