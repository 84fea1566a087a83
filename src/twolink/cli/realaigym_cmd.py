"""``twolink realaigym``: the RealAIGym benchmark's protocol.

``twolink realaigym score FILE.csv`` scores a trajectory file (a published
``sim_swingup.csv`` or a run written by :func:`twolink.realaigym.write_csv`)
with the leaderboards' criteria and RealAI Score (v2).

``twolink realaigym run --system acrobot|pendubot`` runs twolink's best
controller for the system in the benchmark's protocol
(:func:`twolink.realaigym.evaluate`), prints its scores and can write the run
as a benchmark CSV.

``twolink realaigym robustness --system acrobot|pendubot [--controller FILE.py[:NAME]]``
runs the v2 robustness battery (:func:`twolink.realaigym.robustness`) on
twolink's best controller or yours and prints the leaderboard's columns.
"""

from __future__ import annotations

import os

from ._common import print_json

MAX_WORKERS = 256   # local processes, as the sweep allows

# (key, label, unit, format) of each line of the text report, in the leaderboard tables' order.
_ROWS = (
    ("swingup_time", "swing-up time", "s", ".4g"),
    ("energy", "energy", "J", ".4g"),
    ("max_tau", "max torque", "N m", ".4g"),
    ("integ_tau", "integrated torque", "N m s", ".4g"),
    ("tau_cost", "torque cost", "N^2 m^2 s", ".4g"),
    ("tau_smoothness", "torque smoothness", "N m", ".3g"),
    ("velocity_cost", "velocity cost", "rad^2/s", ".5g"),
    ("score", "RealAI score (v2)", "", ".3f"),
)


def register(subparsers) -> None:
    """Add the ``realaigym`` command and its ``score`` subcommand."""
    p = subparsers.add_parser(
        "realaigym",
        description="The RealAIGym benchmark's protocol (DFKI's acrobot and pendubot leaderboards). "
                    "Angles in its files are the benchmark's: q1 from the downward vertical.")
    sub = p.add_subparsers(dest="realaigym_command", metavar="COMMAND", parser_class=type(p))
    sub.required = True
    s = sub.add_parser(
        "score", help="the leaderboard criteria and RealAI Score of a trajectory CSV",
        description="Score a trajectory CSV (time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2; "
                    "other columns are ignored; .csv.gz and .csv.xz are read compressed) with the "
                    "RealAIGym criteria and the RealAI Score as the v2 simulation leaderboards compute them.")
    s.add_argument("csv", metavar="FILE.csv", help="the trajectory file")
    s.add_argument("--l1", type=float, metavar="M", default=None,
                   help="length of link 1 for the goal line (m, default 0.2, the benchmark arm's)")
    s.add_argument("--l2", type=float, metavar="M", default=None,
                   help="length of link 2 for the goal line (m, default 0.3)")
    s.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    s.set_defaults(handler=run_score)
    r = sub.add_parser(
        "run", help="run twolink's best swing-up controller in the benchmark's protocol and score it",
        description="Swing the benchmark's arm up from hanging at rest and balance it for 10 s (RK4, dt = 2 ms, "
                    "|tau| <= 6 N m on the active joint, 0 on the passive one) with twolink's best controller "
                    "for the system, and score the run as the v2 simulation leaderboards do.")
    r.add_argument("--system", required=True, choices=("acrobot", "pendubot"),
                   help="acrobot: the shoulder is passive; pendubot: the elbow is passive")
    r.add_argument("--csv", metavar="OUT", default=None,
                   help="write the run as a benchmark trajectory CSV (benchmark angles; .gz/.xz compress)")
    r.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    r.set_defaults(handler=run_run)
    b = sub.add_parser(
        "robustness", help="the v2 robustness battery: model errors, noise, motor response, delay, pushes",
        description="Run the RealAIGym v2 robustness battery (722 runs of 10 s: each model parameter varied "
                    "alone, velocity and torque noise, the motor's step response, measurement delay, random "
                    "torque pulses) on twolink's best controller for the system or yours, and score it as the "
                    "v2 robustness leaderboards do. Seeded: the same --seed gives the same numbers.")
    b.add_argument("--system", required=True, choices=("acrobot", "pendubot"),
                   help="acrobot: the shoulder is passive; pendubot: the elbow is passive")
    b.add_argument("--controller", metavar="FILE.py[:NAME]", default=None,
                   help="your controller: a Python file with torque(t, q, qd, goal, arm) or a twolink.Controller "
                        "subclass (default: twolink's best for the system)")
    b.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the noise and the pulses (default 0)")
    b.add_argument("--levels", type=int, default=None, metavar="N",
                   help="levels per criterion (default 21, the leaderboard's; fewer for a quick look)")
    b.add_argument("--repetitions", type=int, default=None, metavar="N",
                   help="runs per noise level (default 10)")
    b.add_argument("--perturbation-runs", type=int, default=None, metavar="N",
                   help="runs with random torque pulses (default 50)")
    b.add_argument("--velocity-filter", type=float, default=None, metavar="ALPHA",
                   help="also run the velocity noise with the rates through a first-order low-pass of this alpha "
                        "in (0, 1] (reported beside, not in the score: the leaderboard runs it unfiltered)")
    b.add_argument("--workers", type=int, default=1, metavar="N",
                   help="local processes to spread the runs over (default 1; the same numbers whatever N)")
    b.add_argument("--json", action="store_true", help="print one JSON object (percentages, score, runs, seconds)")
    b.set_defaults(handler=run_robustness)


def run_score(args) -> int:
    from .. import realaigym

    lengths = {k: v for k, v in (("l1", args.l1), ("l2", args.l2)) if v is not None}
    for name, value in lengths.items():
        if not (value > 0.0 and value < float("inf")):
            raise ValueError(f"--{name} must be a length in (0, inf) m, got {value:g}")
    T, X, U = realaigym.read_csv(args.csv)
    try:
        result = realaigym.score(T, X, U, **lengths)
    except ValueError as exc:
        raise ValueError(f"{args.csv}: {exc}") from None
    if args.json:
        print_json({"file": os.fspath(args.csv), **result})
        return 0
    print(f"{args.csv}: {len(T)} samples, t = {T[0]:g} .. {T[-1]:g} s")
    print(f"  {'success':<19}{'yes' if result['success'] else 'no'}")
    for key, label, unit, fmt in _ROWS:
        print(f"  {label:<19}{format(result[key], fmt)}{' ' + unit if unit else ''}")
    return 0


def run_run(args) -> int:
    from .. import realaigym

    ctrl = realaigym.best_controller(args.system)
    result, res = realaigym.evaluate(ctrl, args.system)
    if args.csv is not None:
        try:
            realaigym.write_csv(args.csv, res.t, realaigym.to_benchmark(res.q, res.qd), res.tau)
        except OSError as exc:
            raise ValueError(f"--csv {args.csv}: cannot write ({exc.strerror or exc})") from None
    name = type(ctrl).__name__
    if args.json:
        print_json({"controller": name, "system": args.system, **result})
        return 0
    print(f"{args.system}, {name}: 10 s in the RealAIGym protocol"
          + (f", written to {args.csv}" if args.csv is not None else ""))
    print(f"  {'success':<19}{'yes' if result['success'] else 'no'}")
    for key, label, unit, fmt in _ROWS:
        print(f"  {label:<19}{format(result[key], fmt)}{' ' + unit if unit else ''}")
    return 0


# (key, label) of the battery's lines, in the leaderboard's column order.
_BATTERY = (("model", "model"), ("velocity_noise", "velocity noise"), ("torque_noise", "torque noise"),
            ("torque_response", "torque step response"), ("delay", "time delay"),
            ("perturbations", "perturbations"))


def run_robustness(args) -> int:
    from .. import realaigym
    from ..realaigym import battery
    from ._common import load_user_controller

    opts = {}
    for option, key, value, lo, hi in (
            ("--seed", "seed", args.seed, 0, 2 ** 63 - 1), ("--levels", "n_var", args.levels, 2, battery.MAX_LEVELS),
            ("--repetitions", "repetitions", args.repetitions, 1, battery.MAX_REPETITIONS),
            ("--perturbation-runs", "perturbation_runs", args.perturbation_runs, 1, battery.MAX_PERTURBATION_RUNS)):
        if value is not None:
            if not lo <= value <= hi:
                raise ValueError(f"{option} must be a whole number in {lo}..{hi}, got {value}")
            opts[key] = value
    if not 1 <= args.workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be a whole number in 1..{MAX_WORKERS}, got {args.workers}")
    opts["workers"] = args.workers
    if args.velocity_filter is not None:
        if not 0.0 < args.velocity_filter <= 1.0:
            raise ValueError(f"--velocity-filter must be an alpha in (0, 1], got {args.velocity_filter:g}")
        opts["velocity_filter"] = args.velocity_filter
    if args.controller is not None:
        ctrl = load_user_controller(args.controller, [], strict=False)
        name = str(args.controller)
    else:
        ctrl = realaigym.best_controller(args.system)
        name = type(ctrl).__name__
    result = realaigym.robustness(ctrl, args.system, **opts)
    if args.json:
        print_json({"controller": name, "system": args.system, **result})
        return 0
    print(f"{args.system}, {name}: the RealAIGym v2 robustness battery, {result['runs']} runs in "
          f"{result['seconds']:.1f} s")
    for key, label in _BATTERY:
        print(f"  {label:<22}{result[key]:5.1f} %")
        if key == "velocity_noise" and "velocity_noise_filtered" in result:
            print(f"  {'  filtered':<22}{result['velocity_noise_filtered']:5.1f} %")
    print(f"  {'robustness score':<22}{result['score']:.3f}")
    return 0
