"""The ``twolink`` command line.

Each subcommand lives in its own module exposing ``register(subparsers)``;
only the module of the command being run is imported (:data:`TABLE` lists the
commands and their help), and its heavy imports happen inside its handler, so
``twolink --help`` and a short run start fast. This is the only place that turns errors into exit codes: a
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

# The commands, in the order they appear in --help: (name, the module that adds it, its one-line help).
# Only the module of the command being run is imported (`twolink --help` imports none).
TABLE = (
    ("simulate", "twolink.cli.simulate_cmd", "simulate a task (follow, wall, spring) headless"),
    ("sweep", "twolink.cli.sweep_cmd", "parameter sweeps (gain maps)"),
    ("workspace", "twolink.cli.workspace_cmd", "sample the workspace, its exact boundary and area; plot it"),
    ("reach", "twolink.cli.workspace_cmd", "closest reachable point to a target under joint limits"),
    ("web", "twolink.cli.web_cmd", "serve the lab's browser version on 127.0.0.1 and open it"),
    ("lab", "twolink.cli.lab_cmd", "open the interactive lab (pygame-ce window), or run a script headless"),
    ("demo", "twolink.cli.lab_cmd", "render a scripted run of each task to DIR/<task>.gif and DIR/<task>.png"),
    ("export", "twolink.cli.export_cmd", "write the arm as an MJCF (MuJoCo) or URDF model file"),
    ("check", "twolink.cli.check_cmd",
     "check your own Task 0 maths (fk, jacobian, ik, dynamics, ...) against the model"),
    ("warmup", "twolink.cli.warmup_cmd", "compile and cache the fast kernels now (first run only)"),
    ("realaigym", "twolink.cli.realaigym_cmd", "the RealAIGym acrobot/pendubot benchmark: score a run"),
    ("course", "twolink.cli.course_cmd",
     "the course material: write a student release (notebooks, templates, scripts)"),
)
# Subcommand modules, each with a ``register(subparsers)`` function.
COMMANDS = tuple(dict.fromkeys(module for _name, module, _help in TABLE))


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


class _Subcommands:
    """The subparsers as a command module sees them: its commands get their help from :data:`TABLE`."""

    def __init__(self, sub):
        self._sub = sub
        self.added = set()

    def add_parser(self, name, **kwargs):
        kwargs.setdefault("help", _HELP.get(name))
        self.added.add(name)
        return self._sub.add_parser(name, **kwargs)


_HELP = {name: text for name, _module, text in TABLE}
_HELP_MODULES = {module for _name, module, _text in TABLE}


def build_parser(command=None) -> argparse.ArgumentParser:
    """The ``twolink`` parser: every command (``command=None``), or ``command`` alone in full.

    With a ``command`` named in :data:`TABLE` only its module is imported; the
    other commands are listed by name and help. ``""`` lists every command and
    imports none (``twolink --help``).
    """
    parser = _Parser(
        prog="twolink",
        description="Toolkit and interactive lab for the planar two-link (2R) arm. "
                    "Angles on the command line are in degrees, everything else in SI units.",
    )
    parser.add_argument("--version", action="version", version=f"twolink {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    modules = {module: None for name, module, _help in TABLE if name == command and module in COMMANDS}
    if command is None or (command and not modules):
        modules = dict.fromkeys(COMMANDS)   # everything (also a command the table does not name: a test's)
    commands = _Subcommands(sub)
    for name in [m for m in modules if m not in _HELP_MODULES]:   # none but a test's
        importlib.import_module(name).register(commands)
    for name, module, text in TABLE:   # in the order of --help; the rest listed by name and help
        if module in modules and modules[module] is None:
            modules[module] = importlib.import_module(module).register(commands) or True
        if name not in commands.added:
            sub.add_parser(name, help=text, add_help=False)
    return parser


def _command(argv) -> str:
    """The command named in ``argv`` (its first word that is not an option), or "" if none."""
    for tok in argv:
        if tok == "--":
            break
        if not tok.startswith("-"):
            return tok
    return ""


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
    argv = _attach_negative_ranges(list(sys.argv[1:] if argv is None else argv))
    parser = build_parser(_command(argv))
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
