"""``twolink simulate follow|wall|spring|custom``: the mini-project's Tasks 1-3, and your own controller, headless.

Angles on the command line are in degrees; everything else, and all JSON
output, is SI with angles in radians.
"""

from __future__ import annotations

import math

from ._common import (
    RUN_OUTPUTS,
    Progress,
    add_arm_args,
    add_controller_args,
    add_output_args,
    add_sim_args,
    arm_from_args,
    load_user_controller,
    plan_outputs,
    print_json,
    rad,
    reject_options,
    sim_settings,
)

SETTLE_TOL = 1e-3   # m: follow and wall settle when within 1 mm of the goal

# `simulate follow`: the options each mode alone uses (an option given for the other mode is an error), and
# the defaults of the mode's own options.
FOLLOW_ONLY = {
    "kinematic": ("--steps", "--step-time"),
    "dynamic": ("--tf", "--kp", "--kd", "--ki", "--path", "--model-error", "--integrator", "--control-dt",
                "--torque-limit", "--joint-damping", "--joint-friction"),
}
OTHER_MODE = {"kinematic": "dynamic", "dynamic": "kinematic"}
FOLLOW_DEFAULTS = {"steps": 50, "step_time": 0.02, "tf": 1.0, "kp": 400.0, "ki": 0.0, "path": "joint",
                   "model_error": 0.0}


def register(subparsers) -> None:
    """Add ``simulate`` and its three scenarios."""
    p = subparsers.add_parser(
        "simulate",
        description="Simulate one of the mini-project's tasks without a window and report the result. "
                    "Angles on the command line are in degrees, everything else in SI units; "
                    "--json prints SI units with angles in radians.")
    sub = p.add_subparsers(dest="scenario", metavar="SCENARIO", parser_class=type(p))
    sub.required = True

    f = sub.add_parser("follow", help="Task 1: move the end effector to a target",
                       description="Task 1: move the end effector to a target, kinematically (N equal joint "
                                   "steps) or through the dynamics (computed torque on a quintic of tf seconds). "
                                   "Out-of-reach targets go to the closest reachable point.")
    f.add_argument("--target", type=float, nargs=2, metavar=("X", "Y"), required=True, help="target point (m)")
    f.add_argument("--mode", choices=("kinematic", "dynamic"), default="dynamic",
                   help="kinematic: N joint steps, no dynamics; dynamic (default): computed torque")
    f.add_argument("--steps", type=int, metavar="N", help="kinematic: number of joint steps (default 50)")
    f.add_argument("--step-time", type=float, metavar="S", help="kinematic: time per step (s, default 0.02)")
    f.add_argument("--tf", type=float, metavar="S",
                   help="dynamic: duration of the motion (s, default 1.0); larger is slower")
    f.add_argument("--kp", type=float, metavar="1/S2", help="dynamic: position gain (default 400)")
    f.add_argument("--kd", type=float, metavar="1/S", help="dynamic: rate gain (default 2 sqrt(kp), critical)")
    f.add_argument("--ki", type=float, metavar="1/S3", help="dynamic: integral gain (default 0)")
    f.add_argument("--path", choices=("joint", "line"),
                   help="dynamic: joint (default), a quintic in joint space; line, a straight line of the end "
                        "effector (through inverse kinematics; the target must lie inside the workspace)")
    f.add_argument("--model-error", type=float, metavar="FRAC",
                   help="dynamic: the controller's model has masses scaled by 1 + FRAC (e.g. 0.2), to test "
                        "robustness")
    _add_start(f)
    add_sim_args(f)
    add_arm_args(f)
    add_output_args(f)
    f.set_defaults(handler=run_follow)

    w = sub.add_parser("wall", help="Task 2: push on a wall with a given force",
                       description="Task 2: approach a wall along its normal and press on it with force F "
                                   "(force feedback on the measured contact force).")
    w.add_argument("--wall", type=float, nargs=4, metavar=("X1", "Y1", "X2", "Y2"), required=True,
                   help="wall end points (m)")
    w.add_argument("--at", type=float, nargs=2, metavar=("X", "Y"), required=True,
                   help="where to push (m); projected onto the wall")
    w.add_argument("--force", type=float, required=True, metavar="N", help="normal force to apply (N), > 0")
    w.add_argument("--tf", type=float, default=1.0, metavar="S", help="duration of the move to the wall (s)")
    w.add_argument("--stiffness", type=float, default=2e4, metavar="N/M", help="wall contact stiffness (N/m)")
    w.add_argument("--damping", type=float, default=50.0, metavar="NS/M", help="wall contact damping (N s/m)")
    w.add_argument("--mu", type=float, default=0.0, help="Coulomb friction coefficient of the wall")
    _add_start(w)
    add_sim_args(w)
    add_arm_args(w)
    add_output_args(w)
    w.set_defaults(handler=run_wall)

    s = sub.add_parser("spring", help="Task 3: release the arm on a virtual spring",
                       description="Task 3: the end effector hangs on a virtual spring-damper at REST "
                                   "(impedance control); it is released at rest from START.")
    s.add_argument("--k", type=float, required=True, metavar="N/M", help="spring stiffness (N/m), >= 0")
    s.add_argument("--b", type=float, required=True, metavar="NS/M", help="damping (N s/m), >= 0")
    s.add_argument("--rest", type=float, nargs=2, metavar=("X", "Y"), required=True, help="rest point (m)")
    s.add_argument("--start", type=float, nargs=2, metavar=("X", "Y"), required=True, help="release point (m)")
    s.add_argument("--elbow", choices=("down", "up"), default="down", help="IK branch at the start (default down)")
    s.add_argument("--no-gravity-compensation", action="store_true", help="let the spring carry the arm's weight")
    add_sim_args(s)
    add_arm_args(s)
    add_output_args(s)
    s.set_defaults(handler=run_spring)

    c = sub.add_parser("custom", help="run your own controller file (docs/your-code.md)",
                       description="Run your controller (a Python file with torque(t, q, qd, goal, arm) or a "
                                   "twolink.Controller subclass) to a target, optionally pushing on a wall, and "
                                   "report the final state, tip error, peak torque and energy. An error in your "
                                   "code stops the run with exit status 1, your own file's lines and the "
                                   "simulated time. The file runs with your own rights; nothing else is executed.")
    c.add_argument("--target", type=float, nargs=2, metavar=("X", "Y"), required=True,
                   help="goal.target (m); a point out of reach is replaced by the closest reachable one")
    c.add_argument("--wall", type=float, nargs=4, metavar=("AX", "AY", "BX", "BY"),
                   help="a wall between A and B (m); goal.force is then F along its normal, into the wall")
    c.add_argument("--force", type=float, metavar="F", help="with --wall: the push F (N), > 0")
    c.add_argument("--tf", type=float, default=None, metavar="S",
                   help="with --compare: motion time of twolink's own controller (s, default 1.0)")
    _add_start(c)
    add_sim_args(c)
    add_arm_args(c)
    add_output_args(c)
    # --controller is required here; the group's help says what it is.
    add_controller_args(c, "also run twolink's own controller (computed torque, or the wall push) from the same "
                           "start and report its metrics beside yours")
    c.set_defaults(handler=run_custom)


def _add_start(parser):
    parser.add_argument("--start-deg", type=float, nargs=2, default=(0.0, 90.0), metavar=("Q1", "Q2"),
                        help="initial joint angles (degrees; q2 relative to link 1), default 0 90")


# ------------------------------------------------------------------ helpers
def _run(arm, ctrl, q0, settings, env=None):
    from ..sim import simulate

    # A line on stderr every few seconds for long runs (the numpy path reports as it goes).
    bar = Progress(settings["steps"], "simulate", unit="steps")
    try:
        return simulate(arm, ctrl, q0, duration=settings["duration"], dt=settings["dt"],
                        integrator=settings["integrator"], env=env, control_dt=settings["control_dt"],
                        torque_limits=settings["torque_limits"], callback=lambda done, total: bar.set(done))
    finally:
        bar.close()


def _plan(args) -> None:
    """Check --csv/--npz/--plot/--gif before the run."""
    plan_outputs(args, [(option, kind) for option, kind, _ in RUN_OUTPUTS])


def _outputs(args, res, **draw):
    """Write --csv/--npz/--plot/--gif, all or nothing."""
    out = args.outputs
    if "--csv" in out:
        out.write("--csv", res.to_csv)
    if "--npz" in out:
        out.write("--npz", res.to_npz)
    if "--plot" in out:
        from ..plotting.sim import plot_result

        out.write("--plot", lambda tmp: plot_result(res, path=tmp, **draw))
    if "--gif" in out:
        from ..animation import save_gif

        out.write("--gif", lambda tmp: save_gif(res, tmp, **draw))
    out.commit()


def _finite_or_none(x):
    x = float(x)
    return x if math.isfinite(x) else None


def _report(args, out: dict, lines: list[str]) -> int:
    if args.json:
        print_json(out)
    else:
        print("\n".join(lines))
    return 0


def _fmt(v, unit="", digits=4):
    if v is None:
        return "n/a"
    return f"{v:.{digits}g}{unit}"


def _vec(v, digits=4):
    return "(" + ", ".join(f"{x:.{digits}g}" for x in v) + ")"


# ------------------------------------------------------------------ follow
def run_follow(args) -> int:
    import numpy as np

    from .._validate import check_int, check_number, check_positive
    from ..control import ComputedTorque, KinematicFollower

    _plan(args)
    reject_options(args, FOLLOW_ONLY[OTHER_MODE[args.mode]],
                   f"--mode {args.mode} (it is for --mode {OTHER_MODE[args.mode]})")
    for name, default in FOLLOW_DEFAULTS.items():
        if getattr(args, name) is None:
            setattr(args, name, default)
    arm = arm_from_args(args)
    check_int("steps", args.steps, 1)
    check_positive("step-time", args.step_time)
    check_positive("tf", args.tf)
    q0 = np.array([rad(args.start_deg[0]), rad(args.start_deg[1])])
    target = np.array(args.target, dtype=float)
    if args.mode == "kinematic":
        ctrl = KinematicFollower(target=target, steps=args.steps, step_time=args.step_time)
        default_duration, default_from = ctrl.duration + 0.5, "--steps x --step-time + 0.5 s"
    else:
        err = check_number("model-error", args.model_error, -0.9, 10.0)
        model = None if err == 0.0 else arm.replace(m1=arm.m1 * (1 + err), m2=arm.m2 * (1 + err))
        ctrl = ComputedTorque(target=target, tf=args.tf, kp=args.kp, kd=args.kd, ki=args.ki, model=model,
                              path=args.path)
        default_duration, default_from = args.tf + 1.0, "--tf + 1 s"
    settings = sim_settings(args, default_duration, default_from)
    res = _run(arm, ctrl, q0, settings)
    reached = np.asarray(ctrl.reached, dtype=float)
    final_ee = res.ee[-1]
    final_error = float(np.linalg.norm(final_ee - reached))
    settle = _finite_or_none(res.settle_time(reached, SETTLE_TOL))
    max_tau = None if res.kinematic else np.max(np.abs(res.tau), axis=0)
    out = {
        "target": target, "reached": reached, "final_ee": final_ee, "final_q": res.q[-1],
        "final_error": final_error, "settle_time": settle,
        "max_abs_torque": max_tau,
        "mode": args.mode, "duration": float(res.t[-1] - res.t[0]), "dt": res.dt, "integrator": res.integrator,
        "substeps": res.substeps, "target_clamped": bool(np.max(np.abs(reached - target)) > 1e-12),
        "final_qd": res.qd[-1], "saturated_fraction": res.summary()["saturated_fraction"],
    }
    if args.mode == "kinematic":
        out.update(steps=ctrl.steps, step_time=ctrl.step_time)
    else:
        # Largest distance of the end effector from the straight segment start -> reached (m).
        start, seg = res.ee[0], reached - res.ee[0]
        rel = res.ee - start
        u = np.clip(rel @ seg / max(float(seg @ seg), 1e-300), 0.0, 1.0)
        out.update(tf=float(ctrl.tf), kp=ctrl.kp.tolist(), kd=ctrl.kd.tolist(), ki=ctrl.ki.tolist(),
                   model_error=args.model_error, path=args.path,
                   max_tracking_error=float(np.max(np.abs(res.q - ctrl.plan.eval(res.t)[0]))),
                   max_line_deviation=float(np.max(np.linalg.norm(rel - u[:, None] * seg, axis=-1))))
    lines = [
        f"follow ({args.mode}): target {_vec(target)} m, reached {_vec(reached)} m"
        + (" (clamped into reach)" if out["target_clamped"] else ""),
        f"final end effector {_vec(final_ee)} m, error {final_error:.3g} m, settle time {_fmt(settle, ' s')}",
        "max |torque| " + ("n/a (kinematic)" if max_tau is None else f"{_vec(max_tau)} N m"),
    ]
    _outputs(args, res, target=reached)
    return _report(args, out, lines)


# ------------------------------------------------------------------ wall
def run_wall(args) -> int:
    import numpy as np

    from ..control import WallPush
    from ..sim import Env, Wall

    _plan(args)
    arm = arm_from_args(args)
    wall = Wall(tuple(args.wall[:2]), tuple(args.wall[2:]), stiffness=args.stiffness, damping=args.damping,
                friction=args.mu)
    ctrl = WallPush(wall, tuple(args.at), args.force, tf=args.tf)
    q0 = np.array([rad(args.start_deg[0]), rad(args.start_deg[1])])
    settings = sim_settings(args, float(ctrl.tf) + ctrl.standoff / ctrl.approach_speed + 1.5,
                            "--tf + the approach + 1.5 s")
    res = _run(arm, ctrl, q0, settings, env=Env([wall]))
    n = ctrl.normal
    force = res.f_contact[-1]
    q = res.q[-1]
    contact_times = [t for t, name in res.events if name == "push"]
    normal_force = float(force @ n)
    out = {
        "contact_point": ctrl.contact, "normal": n, "force": force, "normal_force": normal_force,
        "final_q": q, "torques": res.tau[-1], "static_torques": arm.static_torque(q, force),
        "gravity_torques": arm.gravity(q), "target_force": float(args.force),
        "force_error": normal_force - float(args.force),
        "force_angle": float(math.atan2(abs(float(force @ ctrl.tangent)), normal_force)) if normal_force > 0 else None,
        "contact_time": contact_times[0] if contact_times else None, "phase": ctrl.phase,
        "final_ee": res.ee[-1], "duration": float(res.t[-1] - res.t[0]), "dt": res.dt,
        "integrator": res.integrator, "substeps": res.substeps,
    }
    lines = [
        f"wall: contact point {_vec(ctrl.contact)} m, normal {_vec(n)}, phase {ctrl.phase}"
        + (f" (contact at {contact_times[0]:.3f} s)" if contact_times else " (no contact)"),
        f"measured force on the wall {_vec(force)} N, normal {normal_force:.4g} N (target {args.force:g} N)",
        f"motor torques {_vec(res.tau[-1])} N m; J^T F {_vec(out['static_torques'])} N m, "
        f"gravity {_vec(out['gravity_torques'])} N m",
    ]
    _outputs(args, res, wall=(wall.a, wall.b), target=ctrl.contact)
    return _report(args, out, lines)


# ------------------------------------------------------------------ spring
def run_spring(args) -> int:
    import numpy as np

    from ..spring import spring_metrics, spring_setup  # the task `sweep spring` maps, defined once

    _plan(args)
    arm = arm_from_args(args)
    ctrl, q0 = spring_setup(arm, args.k, args.b, args.rest, args.start, args.elbow,
                            not args.no_gravity_compensation)
    settings = sim_settings(args, 3.0)
    res = _run(arm, ctrl, q0, settings)
    rest = np.asarray(args.rest, dtype=float)
    m = spring_metrics(res.t, res.ee, res.tau, rest, args.start)
    modes = ctrl.modes(arm, arm.ik_near(rest, q0))
    zeta = float(np.min(modes["damping_ratio"]))
    settle = _finite_or_none(m["settle_time"])
    out = {
        "rest": rest, "start": np.asarray(args.start, dtype=float), "final_ee": res.ee[-1],
        "final_error": float(m["final_error"]), "overshoot": float(m["overshoot"]), "settle_time": settle,
        "damping_ratio": zeta if math.isfinite(zeta) else None,
        "damping_ratios": modes["damping_ratio"], "natural_frequencies": modes["natural_frequency"],
        "effective_mass": modes["effective_mass"], "mode_directions": np.swapaxes(modes["directions"], -1, -2),
        "settle_band": m["band"], "peak_torque": float(m["peak_torque"]),
        "max_error": float(m["max_error"]), "k": args.k, "b": args.b,
        "duration": float(res.t[-1] - res.t[0]), "dt": res.dt, "integrator": res.integrator,
        "substeps": res.substeps,
    }
    lines = [
        f"spring k={args.k:g} N/m, b={args.b:g} N s/m: released at {_vec(out['start'])} m, rest {_vec(rest)} m",
        f"final end effector {_vec(res.ee[-1])} m, error {m['final_error']:.3g} m, overshoot "
        f"{m['overshoot']:.3g} m, settle time {_fmt(settle, ' s')} (band {m['band']:.3g} m)",
        f"damping ratio {_fmt(zeta)} (modes {_vec(modes['damping_ratio'])}, effective masses "
        f"{_vec(modes['effective_mass'])} kg)",
    ]
    _outputs(args, res, rest=rest)
    return _report(args, out, lines)


# ------------------------------------------------------------------ custom
def _metrics(arm, res, target, wall_normal=None) -> dict:
    import numpy as np

    k, v = (float(x) for x in arm.energy(res.q[-1], res.qd[-1]))
    out = {
        "final_q": res.q[-1], "final_qd": res.qd[-1], "final_ee": res.ee[-1],
        "final_error": float(np.linalg.norm(res.ee[-1] - target)),
        "peak_torque": float(np.max(np.abs(res.tau))), "max_abs_torque": np.max(np.abs(res.tau), axis=0),
        "final_torque": res.tau[-1], "energy": k + v, "kinetic_energy": k, "potential_energy": v,
        "settle_time": _finite_or_none(res.settle_time(target, SETTLE_TOL)),
    }
    if wall_normal is not None:
        out["contact_force"] = res.f_contact[-1]
        out["normal_force"] = float(res.f_contact[-1] @ wall_normal)
    return out


def _run_user(arm, user, q0, settings, env):
    """The run under your controller; a divergence it caused is reported as yours, without numpy's warnings."""
    import warnings

    import numpy as np

    from ..control.user import UserRuntimeError
    from ..errors import SimulationError

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        try:
            return _run(arm, user, q0, settings, env=env)
        except SimulationError as exc:
            peak, when = user.peak_torque
            text = " ".join(str(exc).split())
            if peak > 0.0:
                raise UserRuntimeError(f"{user.label}: your controller's torque reached {peak:.3g} N m at t = "
                                       f"{when:.4g} s, and the simulation diverged: {text}", t=when) from None
            raise


def _held_loop_check(arm, user, q0, target, settings) -> dict | None:
    """Your law's held loop at the start and at the target's pose (the less stable one); a warning on stderr.

    The torque is held for the controller period (``--control-dt``, default ``dt``); the check is
    :func:`twolink.stability.held_loop` with your law's Jacobian by finite differences
    (:meth:`twolink.control.UserController.stability`). None where your law cannot be probed (a class).
    """
    import sys

    import numpy as np

    period = user.hold_period(settings["control_dt"] or settings["dt"])
    zero = np.zeros(2)
    user.reset(arm, 0.0, q0, zero)
    worst = None
    for where, q in (("start", q0), ("target", arm.ik_near(target, q0))):
        loop = user.stability(arm, 0.0, q, zero, period)
        if loop is not None and (worst is None or (loop.unstable, loop.radius) > (worst[1].unstable, worst[1].radius)):
            worst = (where, loop)
    if worst is None:
        return None
    where, loop = worst
    # The hold is --control-dt, a whole number of --dt steps: at one step only a smaller --dt shortens it.
    given = settings["control_dt"] is not None
    how = "--control-dt" if period > settings["dt"] * (1 + 1e-9) else "--dt" + (" and --control-dt" if given else "")
    shorter = f"shorten the period ({how})"
    if loop.unstable:
        print(f"twolink: warning: your controller's loop is unstable at the {where} pose: {loop.note(shorter)}",
              file=sys.stderr, flush=True)
    return {"at": where, **loop.describe(shorter)}


def run_custom(args) -> int:
    from .._validate import check_positive

    _plan(args)
    if args.controller is None:
        raise ValueError("--controller FILE.py[:NAME] is required: the file with your torque() or Controller")
    arm = arm_from_args(args)
    if (args.wall is None) != (args.force is None):
        raise ValueError("--wall AX AY BX BY and --force F go together (the push is F along the wall's normal)")
    if args.tf is not None and not args.compare:
        raise ValueError("--tf is the motion time of twolink's own controller: it needs --compare")
    args.tf = 1.0 if args.tf is None else args.tf
    check_positive("tf", args.tf)
    if not all(math.isfinite(v) for v in args.target):
        raise ValueError(f"--target must be two finite numbers X Y (m), got {' '.join(f'{v:g}' for v in args.target)}")
    if args.wall is not None and not all(math.isfinite(v) for v in args.wall):
        raise ValueError(f"--wall must be four finite numbers AX AY BX BY (m), got "
                         f"{' '.join(f'{v:g}' for v in args.wall)}")
    user = load_user_controller(args.controller, args.set, strict=True)
    try:
        return _run_custom(args, arm, user)
    finally:
        user.close()


def _run_custom(args, arm, user) -> int:
    import numpy as np

    from .._validate import check_positive
    from ..control import ComputedTorque, WallPush
    from ..sim import Env, Wall
    from ..workspace import closest_reachable

    wanted = np.array(args.target, dtype=float)
    env = wall = normal = None
    force = np.zeros(2)
    if args.wall is not None:
        check_positive("force", args.force)
        wall = Wall(tuple(args.wall[:2]), tuple(args.wall[2:]))
        env = Env([wall])
        normal = wall.normal(arm.base)
        force = float(args.force) * normal
    target = np.asarray(closest_reachable(arm, wanted).point, dtype=float)
    user.set_goal(target=target, force=force)
    q0 = np.array([rad(args.start_deg[0]), rad(args.start_deg[1])])
    settings = sim_settings(args, 3.0)
    loop = _held_loop_check(arm, user, q0, target, settings)
    res = _run_user(arm, user, q0, settings, env)
    out = {"controller": user.label, "params": dict(user.params), "target": target,
           "target_clamped": bool(np.max(np.abs(target - wanted)) > 1e-12), "force": force,
           **_metrics(arm, res, target, normal),
           "duration": float(res.t[-1] - res.t[0]), "dt": res.dt, "integrator": res.integrator,
           "substeps": res.substeps, "loop": loop}
    lines = [
        f"your controller {user.label}: target {_vec(target)} m"
        + (f" (clamped from {_vec(wanted)})" if out["target_clamped"] else "")
        + (f", push {args.force:g} N along {_vec(normal)}" if normal is not None else ""),
        f"final end effector {_vec(res.ee[-1])} m, error {out['final_error']:.3g} m, settle time "
        f"{_fmt(out['settle_time'], ' s')}",
        f"peak |torque| {out['peak_torque']:.4g} N m, final energy {out['energy']:.4g} J"
        + (f", normal force {out['normal_force']:.4g} N" if normal is not None else ""),
    ]
    if args.compare:
        if wall is not None:
            ref = WallPush(wall, tuple(target), float(args.force), tf=args.tf)
        else:
            ref = ComputedTorque(target=target, tf=args.tf)
        ref_res = _run(arm, ref, q0, settings, env=env)
        out["reference"] = {"controller": type(ref).__name__, **_metrics(arm, ref_res, target, normal)}
        r = out["reference"]
        lines.append(f"twolink's {type(ref).__name__}: error {r['final_error']:.3g} m, peak |torque| "
                     f"{r['peak_torque']:.4g} N m, final energy {r['energy']:.4g} J")
    draw = {"target": target}
    if wall is not None:
        draw["wall"] = (wall.a, wall.b)
    _outputs(args, res, **draw)
    return _report(args, out, lines)
