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
                    "required function passes (relative error <= 1e-9; by default all nine, or a --rubric's), 1 "
                    "when one does not (wrong, not written, an error, a timeout, or computed with twolink's own "
                    "model: forbidden), 2 for a bad invocation or a file that cannot be loaded. --task grades "
                    "the controller exercises of Tasks 1-3 and Task 4's membership test. See docs/grading.md.")
    p.add_argument("file", metavar="FILE.py", help="your Python file")
    p.add_argument("--angles", choices=("relative", "absolute"),
                   help="your angle convention: relative (q2 from link 1, twolink's) or absolute (both links "
                        "from +x, the mini-project's); default the file's ANGLES, else relative")
    p.add_argument("--states", type=int, default=300, metavar="N", help="random states in all (default 300)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print the results as one JSON object (--format json)")
    p.add_argument("--format", choices=("table", "json", "gradescope"), default=None,
                   help="table (default), json (the report, schema 2) or gradescope (Gradescope's results.json)")
    p.add_argument("--output", metavar="PATH", default=None,
                   help="write the json or gradescope report to PATH (e.g. /autograder/results/results.json) "
                        "instead of stdout")
    p.add_argument("--rubric", metavar="FILE.toml", default=None,
                   help="points, required functions and allowed twolink calls (docs/grading.md)")
    p.add_argument("--task", choices=("maths", "follow", "wall", "spring", "workspace"), default="maths",
                   help="what FILE.py answers: maths (Task 0's functions, the default), follow (Task 1's "
                        "controller), wall (Task 2's), spring (Task 3's) or workspace (Task 4's reachable)")
    p.set_defaults(handler=run_check)


def run_check(args) -> int:
    """Handler of ``twolink check``.

    The file runs in a worker process: what it prints goes to stderr as ``FILE.py: line``
    (with ``--json``, into the report's ``output`` instead), never into the table or the JSON.
    With ``--json`` a file that cannot be checked still gives a JSON object (``passed`` false,
    ``error``), and exit status 2.
    """
    from ..check import ARMS, FUNCTIONS, MAX_STATES, SCHEMA, Rubric, check
    from ..usercode import UserCodeError
    from ._common import echo_user_output

    # The options in the user's words: check()'s own message speaks of its parameters (states, arms).
    if args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {args.seed}")
    if not ARMS <= args.states <= MAX_STATES:
        raise ValueError(f"--states must be an integer in [{ARMS}, {MAX_STATES}] (the states are spread over {ARMS} "
                         "random arms), "
                         f"got {args.states}")
    fmt = args.format or ("json" if args.json else "table")
    if args.json and args.format not in (None, "json"):
        raise ValueError(f"--json and --format {args.format} disagree: give one of them")
    if args.output is not None and fmt == "table":
        raise ValueError("--output needs --format json or --format gradescope")
    if args.task == "maths":
        names = FUNCTIONS
    else:
        from ..taskcheck import TASKS

        names = TASKS[args.task].rows
    rubric = None if args.rubric is None else Rubric.load(args.rubric, names, args.task)
    echo = None if fmt != "table" else echo_user_output(args.file)
    try:
        if args.task == "maths":
            report = check(args.file, angles=args.angles, states=args.states, seed=args.seed, on_output=echo,
                           rubric=rubric)
        else:
            from ..taskcheck import check_task

            report = check_task(args.task, args.file, rubric=rubric, on_output=echo)
    except UserCodeError as exc:
        if fmt == "table":
            raise
        text = " ".join(str(exc).split())
        if fmt == "json":
            _emit({"schema": SCHEMA, "task": args.task, "source": args.file, "passed": False, "score": 0.0,
                   "error": text, "functions": {}, "output": list(getattr(exc, "output", []))}, args.output)
        else:
            _emit({"score": 0.0, "output": f"twolink check could not grade the file: {text}",
                   "stdout_visibility": "hidden", "tests": []}, args.output)
        print(f"twolink: error: {text}", file=sys.stderr)
        return 2
    if fmt == "json":
        _emit(report.to_dict(), args.output)
    elif fmt == "gradescope":
        _emit(report.to_gradescope(), args.output)
    else:
        print(report.table())
    return report.exit_code


def _emit(data, path):
    if path is None:
        print_json(data)
        return
    from ..output import atomic_write
    from ._common import write_json

    def writer(tmp):
        with open(tmp, "w") as f:
            write_json(data, f)
    atomic_write(path, writer)
