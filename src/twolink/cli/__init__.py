"""The ``twolink`` command line.

Each subcommand lives in its own module exposing ``register(subparsers)``;
the module's heavy imports happen inside its handler, so ``twolink --help``
stays fast. This is the only place that turns errors into exit codes: a
``ValueError`` (bad input) or ``OSError`` (a file) becomes one line on stderr
and exit status 2; a :class:`twolink.sim.SimulationError` (a run diverged)
one line saying so and exit status 1, as does a
:class:`twolink.control.user.UserRuntimeError` (your controller failed in a run),
with the frames of your own file and the simulated time.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys

from .._version import __version__
from ..errors import one_line

# Subcommand modules, in the order they appear in --help.
COMMANDS = (
    "twolink.cli.simulate_cmd",
    "twolink.cli.sweep_cmd",
    "twolink.cli.workspace_cmd",
    "twolink.cli.lab_cmd",
    "twolink.cli.export_cmd",
    "twolink.cli.check_cmd",
    "twolink.cli.warmup_cmd",
    "twolink.cli.realaigym_cmd",
    "twolink.cli.course_cmd",
)


class CliError(Exception):
    """A usage error the CLI reports on one line with exit status 2."""


# What counts as a negative number rather than an option: argparse before Python 3.13 misses exponents and
# infinities, so `reach -1e3 0` and `--base -inf 0` stopped at "expected 2 arguments".
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*(e[+-]?\d+)?|\.\d+(e[+-]?\d+)?|inf|infinity|nan)$", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # argparse prints usage + message; we want one line
        raise CliError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="twolink",
        description="Toolkit and interactive lab for the planar two-link (2R) arm. "
                    "Angles on the command line are in degrees, everything else in SI units.",
    )
    parser.add_argument("--version", action="version", version=f"twolink {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


# Options that take a MIN:MAX range in degrees. argparse reads a value such as
# "-30:30" as an option of its own, so `--q1 -30:30` is rewritten to `--q1=-30:30`.
RANGE_OPTIONS = ("--q1", "--q2")
_NEGATIVE_RANGE = re.compile(r"^-(\d|\.\d)[^:]*:")


def _attach_negative_ranges(argv: list[str]) -> list[str]:
    """``argv`` with ``OPT -MIN:MAX`` joined into ``OPT=-MIN:MAX`` for the range options."""
    out, i = [], 0
    while i < len(argv):
        tok = argv[i]
        if tok == "--":
            out.extend(argv[i:])
            break
        if tok in RANGE_OPTIONS and i + 1 < len(argv) and _NEGATIVE_RANGE.match(argv[i + 1]):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv=None) -> int:
    """Entry point of the ``twolink`` console script; returns the exit status."""
    parser = build_parser()
    argv = _attach_negative_ranges(list(sys.argv[1:] if argv is None else argv))
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "handler", None):
            parser.print_help()
            return 0
        from ..output import Outputs
        from ..warmup import by_cost  # kernels by cost: small work on a cold cache runs on numpy

        # The command's output files: checked and reserved before its work, renamed into place when it
        # commits them; whatever was not committed (an error, a refused run) is removed here.
        with Outputs() as args.outputs, by_cost(lambda line: print(f"twolink: {line}", file=sys.stderr)):
            return int(args.handler(args) or 0)
    except CliError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (e.g. `twolink ... --json | head`): not an input error.
        # Point stdout at devnull so the interpreter's final flush stays quiet.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except (ValueError, OSError) as exc:
        print(f"twolink: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except RuntimeError as exc:
        from ..control.user import UserRuntimeError
        from ..sim import SimulationError  # already imported if a run raised it

        if isinstance(exc, UserRuntimeError):
            # Your controller failed in the run: its own frames (file:line, function, code) and the time; exit 1.
            when = f" at t = {exc.t:.4g} s (simulated)" if exc.t == exc.t else ""
            print(f"twolink: error: your controller failed{when}: {exc}", file=sys.stderr)
            return 1
        if not isinstance(exc, SimulationError):
            raise
        # A diverged run says at which simulated time and what to change; exit 1, not 2: the input was valid.
        print(f"twolink: error: simulation failed: {one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
