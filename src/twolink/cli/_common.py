"""Options and helpers shared by the subcommands.

Degrees are converted to radians here and nowhere else in the CLI.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def add_arm_args(parser: argparse.ArgumentParser, friction: bool = True) -> None:
    """``--l1 --l2 --m1 --m2 --base X Y --g [--joint-damping B1 B2 --joint-friction CF1 CF2] --config FILE.toml``.

    ``friction=False`` leaves out the joint friction options (the lab's arms have none of their own).
    """
    g = parser.add_argument_group("arm (SI units; defaults l1=1.0 m, l2=0.7 m, m1=m2=1 kg, base (0, 0), g=9.81)")
    g.add_argument("--l1", type=float, metavar="M", help="link 1 length (m)")
    g.add_argument("--l2", type=float, metavar="M", help="link 2 length (m)")
    g.add_argument("--m1", type=float, metavar="KG", help="link 1 mass (kg)")
    g.add_argument("--m2", type=float, metavar="KG", help="link 2 mass (kg)")
    g.add_argument("--base", type=float, nargs=2, metavar=("X", "Y"), help="shoulder position (m)")
    g.add_argument("--g", type=float, metavar="M/S2", help="gravity (m/s^2), 0 turns it off")
    if friction:
        _add_friction_args(g)
    g.add_argument("--config", metavar="FILE.toml", help="read the arm and [sim] settings from a TOML file")


def _add_friction_args(g) -> None:
    g.add_argument("--joint-damping", type=float, nargs=2, metavar=("B1", "B2"),
                   help="viscous joint damping (N m s/rad), default 0 0")
    g.add_argument("--joint-friction", type=float, nargs=2, metavar=("CF1", "CF2"),
                   help="Coulomb joint friction (N m, the smooth law cf atan(100 qd)), default 0 0")


def load_args_config(args) -> dict:
    """The config file named by ``--config``, or an empty config.

    The file is read once per command line: the first call keeps what it read in
    ``args.config_table`` and later calls (the arm's options, the ``[sim]`` settings) reuse
    it, so every part of one command sees the same file, even if it changes meanwhile.
    """
    from ..config import load_config

    path = getattr(args, "config", None)
    if path is None:
        return {}
    table = getattr(args, "config_table", None)
    if table is None:
        check_input_path("--config", path)
        table = load_config(path)
        args.config_table = table
    return table


def check_input_path(option: str, path) -> str:
    """An input file option: not empty and not a folder (reading it reports the rest)."""
    import os

    if not str(path).strip():
        raise ValueError(f"{option}: the path is empty")
    if os.path.isdir(path):
        raise ValueError(f"{option}: {str(path)!r} is a folder, not a file")
    return path


def arm_from_args(args):
    """Build the :class:`~twolink.Arm` from the config file and the arm options."""
    from ..config import arm_from_config

    config = load_args_config(args)
    base = tuple(args.base) if getattr(args, "base", None) else None
    b1, b2 = getattr(args, "joint_damping", None) or (None, None)
    cf1, cf2 = getattr(args, "joint_friction", None) or (None, None)
    return arm_from_config(config, l1=args.l1, l2=args.l2, m1=args.m1, m2=args.m2, g=args.g, base=base,
                           b1=b1, b2=b2, cf1=cf1, cf2=cf2)


def add_sim_args(parser: argparse.ArgumentParser) -> None:
    """``--dt --integrator --control-dt --duration --torque-limit``."""
    from ..sim import INTEGRATORS  # light: twolink.sim imports numba only when it runs

    g = parser.add_argument_group("simulation")
    g.add_argument("--dt", type=float, metavar="S", help="physics step (s), default 0.001 or the config's [sim] dt")
    g.add_argument("--integrator", choices=INTEGRATORS,
                   help="integrator (default rk4; dop853 is an adaptive reference)")
    g.add_argument("--control-dt", type=float, metavar="S", help="controller period (s), a multiple of dt")
    g.add_argument("--duration", type=float, metavar="S", help="simulated time (s)")
    g.add_argument("--torque-limit", type=float, nargs=2, metavar=("T1", "T2"),
                   help="per-joint motor torque limits (N m); 0 makes a joint passive")


def sim_settings(args, default_duration: float, default_from: str = "") -> dict:
    """dt, integrator, control_dt and duration from the options, then the config's [sim], then defaults.

    Also ``steps``, the whole steps of dt in the duration, refused above :data:`twolink.sim.MAX_STEPS`.
    ``default_from`` says what the default duration is made of (``"--tf + 1 s"``) for that error.
    """
    from .._validate import check_positive, check_steps, check_torque_pair
    from ..sim import INTEGRATORS, MAX_STEPS

    cfg = load_args_config(args).get("sim", {})

    def pick(name, key, default):
        value = getattr(args, name, None)
        return cfg.get(key, default) if value is None else value

    dt = check_positive("dt", pick("dt", "dt", 1e-3))
    integrator = pick("integrator", "integrator", "rk4")
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    control_dt = pick("control_dt", "control_dt", None)
    if control_dt is not None:
        control_dt = check_positive("control-dt", control_dt)
    given_duration = getattr(args, "duration", None) is not None or "duration" in cfg
    name = "duration" if given_duration or not default_from else f"the default duration ({default_from})"
    duration = check_positive(name, pick("duration", "duration", default_duration))
    steps = check_steps(name, duration, dt, MAX_STEPS)   # before anything sizes an array or a bar by it
    limits = getattr(args, "torque_limit", None)
    if limits is not None:
        check_torque_pair("torque-limit", limits, names=("torque-limit T1", "torque-limit T2"))
    return {"dt": dt, "integrator": integrator, "control_dt": control_dt, "duration": duration,
            "steps": steps, "torque_limits": limits}


# The run outputs of `simulate`: option, format (a key of twolink.output.FORMATS), help.
RUN_OUTPUTS = (
    ("--csv", "csv", "write the time series as CSV"),
    ("--npz", "npz", "write the time series as NumPy .npz"),
    ("--plot", "figure", "save a plot of the run"),
    ("--gif", "gif", "save an animation of the run"),
)


def metavar(kind: str, stem: str = "FILE") -> str:
    """``FILE.png|svg|pdf`` for an output format of :data:`twolink.output.FORMATS`."""
    from ..output import FORMATS

    return stem + "." + "|".join(e.lstrip(".") for e in FORMATS[kind].extensions)


def add_file_output(group, option: str, kind: str, help: str, stem: str = "FILE", **kwargs) -> None:
    """An output-file option whose metavar and help name the extensions its format accepts."""
    from ..output import FORMATS

    group.add_argument(option, metavar=metavar(kind, stem),
                       help=f"{help} (a {FORMATS[kind].names()} file in an existing folder)", **kwargs)


def add_output_args(parser: argparse.ArgumentParser) -> None:
    """``--csv --npz --plot --gif --json``."""
    g = parser.add_argument_group("output (checked before the run; written all or nothing)")
    for option, kind, text in RUN_OUTPUTS:
        add_file_output(g, option, kind, text)
    g.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")


def plan_outputs(args, options) -> None:
    """Check each given output option before any work, reserving its file in ``args.outputs``.

    ``options`` are ``(option, kind)`` pairs; the value is ``args.<option without dashes>``.
    :func:`twolink.cli.main` gives every command an :class:`twolink.output.Outputs` as
    ``args.outputs`` and removes whatever was not committed when the command fails.
    """
    for option, kind in options:
        args.outputs.add(option, getattr(args, option.lstrip("-").replace("-", "_"), None), kind)


def parse_span(name: str, text: str) -> tuple[float, float]:
    """``"MIN:MAX"`` as two floats with MIN <= MAX."""
    parts = text.split(":")
    if len(parts) != 2:
        raise ValueError(f"{name} must be MIN:MAX, got {text!r}")
    lo, hi = (_number(name, p, text) for p in parts)
    if lo > hi:
        raise ValueError(f"{name} must have MIN <= MAX, got {text!r}")
    return lo, hi


def parse_grid(name: str, text: str) -> tuple[float, float, int]:
    """``"MIN:MAX:N"`` as (min, max, n) with MIN <= MAX and N >= 1."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"{name} must be MIN:MAX:N, got {text!r}")
    lo, hi = (_number(name, p, text) for p in parts[:2])
    try:
        n = int(parts[2])
    except ValueError:
        raise ValueError(f"{name}: N must be an integer >= 1, got {parts[2]!r} in {text!r}") from None
    if n < 1:
        raise ValueError(f"{name}: N must be an integer >= 1, got {n} in {text!r}")
    if lo > hi:
        raise ValueError(f"{name} must have MIN <= MAX, got {text!r}")
    if n > 1 and lo == hi:
        raise ValueError(f"{name}: N = {n} would run the same value {lo:g} {n} times in {text!r}; give MIN:MIN:1 "
                         "for one value, or MIN < MAX")
    if n == 1 and lo != hi:
        raise ValueError(f"{name}: N = 1 would keep MIN only and drop MAX in {text!r}; give N >= 2, or MIN:MIN:1 "
                         "for one value")
    return lo, hi, n


def _number(name: str, part: str, text: str) -> float:
    try:
        x = float(part)
    except ValueError:
        raise ValueError(f"{name}: {part!r} is not a number in {text!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name}: {part!r} is not a finite number in {text!r}")
    return x


def rad(deg):
    """Radians from degrees given on the command line."""
    from ..angles import rad_from_deg

    return rad_from_deg(deg)


def to_jsonable(obj):
    """numpy scalars and arrays to plain Python, refusing NaN silently slipping out."""
    import numpy as np

    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _finite_or_null(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _finite_or_null(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_finite_or_null(x) for x in v]
    return v


def write_json(obj, fh) -> None:
    """Write one JSON object (indented, newline-terminated) to ``fh``. Non-finite floats become ``null``."""
    json.dump(_finite_or_null(to_jsonable(obj)), fh, indent=2, allow_nan=False)
    fh.write("\n")


def print_json(obj) -> None:
    """Print one JSON object on stdout. Non-finite floats become ``null``."""
    write_json(obj, sys.stdout)


class Progress:
    """Progress of long work on stderr: a tqdm bar on a terminal, else a plain line every few seconds.

    Nothing is shown for work that ends within ``delay`` seconds. Off a
    terminal (a log, a pipe, a batch job) tqdm would print nothing useful,
    so a line such as ``sweep: 1200 of 90000 runs (1.3 %), 25 s so far`` is
    printed every ``every`` seconds instead.

    Parameters
    ----------
    total : float
        Amount of work (in ``unit``).
    desc : str
        What is being done, for the line.
    unit : str
        Unit of ``total``.
    every : float, optional
        Seconds between lines off a terminal (and the delay before the first);
        default :attr:`EVERY`.
    file : file, optional
        Default ``sys.stderr``.
    """

    EVERY = 5.0   # s between lines off a terminal, by default

    def __init__(self, total, desc: str, unit: str = "run", every: float | None = None, file=None):
        import time

        self.total = float(total)
        self.desc = desc
        self.unit = unit
        self.every = float(self.EVERY if every is None else every)
        self.file = file if file is not None else sys.stderr
        self.done = 0.0
        self._time = time.monotonic
        self._start = self._last = self._time()
        self._bar = None
        isatty = getattr(self.file, "isatty", None)
        if isatty is not None and isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, unit=unit, desc=desc, file=self.file, leave=False, delay=2.0)

    def update(self, n) -> None:
        """``n`` more units are done."""
        self.set(self.done + float(n))

    def set(self, done) -> None:
        """``done`` units are done in all."""
        done = float(done)
        if self._bar is not None:
            self._bar.update(done - self.done)
            self.done = done
            return
        self.done = done
        now = self._time()
        if now - self._last >= self.every:
            self._last = now
            pct = 100.0 * done / self.total if self.total > 0 else 100.0
            print(f"{self.desc}: {done:.6g} of {self.total:.6g} {self.unit} ({pct:.1f} %), "
                  f"{now - self._start:.0f} s so far", file=self.file, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def given(args, option: str) -> bool:
    """Whether ``option`` (``"--step-time"``) was given: its value is not None (such options default to None),
    False (a flag) or an empty list (a repeatable option such as ``--set``)."""
    value = getattr(args, option.lstrip("-").replace("-", "_"), None)
    return value is not None and value is not False and not (isinstance(value, list) and not value)


def reject_options(args, options, why: str) -> None:
    """Refuse options that do nothing here: ``ValueError`` naming the first one given and ``why`` it does not apply.

    Examples: ``--path does not apply to --mode kinematic (it is for --mode dynamic)``.
    """
    for option in options:
        if given(args, option):
            raise ValueError(f"{option} does not apply to {why}")


def add_controller_args(parser, compare_help: str) -> None:
    """``--controller FILE.py[:NAME] --set NAME=VALUE ... --compare`` (your own controller)."""
    g = parser.add_argument_group("your controller (docs/your-code.md)")
    g.add_argument("--controller", metavar="FILE.py[:NAME]",
                   help="a Python file with torque(t, q, qd, goal, arm) or a twolink.Controller subclass; "
                        "it runs with your own rights, and nothing but the file you name is executed")
    g.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a value for one of the file's PARAMS (repeatable)")
    g.add_argument("--compare", action="store_true", help=compare_help)


def parse_sets(items) -> dict:
    """``["kp=300", ...]`` from ``--set`` as ``{"kp": 300.0}``; the ranges are the controller's to check."""
    out = {}
    for item in items or ():
        name, sep, value = str(item).partition("=")
        name = name.strip()
        if not sep or not name:
            raise ValueError(f"--set must be NAME=VALUE, got {item!r}")
        try:
            x = float(value)
        except ValueError:
            raise ValueError(f"--set {name}: {value.strip()!r} is not a number") from None
        if not math.isfinite(x):
            raise ValueError(f"--set {name}: must be a finite number, got {value.strip()!r}")
        out[name] = x
    return out


def load_user_controller(source, sets, strict: bool, period=None):
    """Your controller from ``--controller`` with the ``--set`` values (errors are ValueErrors: exit 2).

    What your code prints goes to stderr, each line prefixed with your file's name, never into
    twolink's own output (which may be JSON).
    """
    from ..control.user import UserController

    return UserController(source, params=parse_sets(sets), strict=strict, period=period,
                          on_output=echo_user_output(source))


def echo_user_output(source):
    """A callback that writes a line the user's code printed to stderr as ``FILE.py: line``."""
    import os
    import sys

    name = os.path.basename(str(source).rsplit(":", 1)[0] if str(source).count(":") else str(source))

    def echo(line):
        print(f"{name}: {line}", file=sys.stderr, flush=True)

    return echo
