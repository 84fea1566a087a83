"""``twolink simulate follow|wall|spring``: the mini-project's Tasks 1-3, headless.

Angles on the command line are in degrees; everything else, and all JSON
output, is SI with angles in radians.
"""

from __future__ import annotations

import math

from ._common import (
    RUN_OUTPUTS,
    Progress,
    add_arm_args,
    add_output_args,
    add_sim_args,
    arm_from_args,
    plan_outputs,
    print_json,
    rad,
    sim_settings,
)

SETTLE_TOL = 1e-3   # m: follow and wall settle when within 1 mm of the goal


def register(subparsers) -> None:
    """Add ``simulate`` and its three scenarios."""
    p = subparsers.add_parser(
        "simulate", help="simulate a task (follow, wall, spring) headless",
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
    f.add_argument("--steps", type=int, default=50, metavar="N", help="kinematic: number of joint steps (default 50)")
    f.add_argument("--step-time", type=float, default=0.02, metavar="S",
                   help="kinematic: time per step (s, default 0.02)")
    f.add_argument("--tf", type=float, default=1.0, metavar="S",
                   help="dynamic: duration of the motion (s, default 1.0); larger is slower")
    f.add_argument("--kp", type=float, default=400.0, metavar="1/S2", help="dynamic: position gain (default 400)")
    f.add_argument("--kd", type=float, metavar="1/S", help="dynamic: rate gain (default 2 sqrt(kp), critical)")
    f.add_argument("--ki", type=float, default=0.0, metavar="1/S3", help="dynamic: integral gain (default 0)")
    f.add_argument("--path", choices=("joint", "line"), default="joint",
                   help="dynamic: joint (default), a quintic in joint space; line, a straight line of the end "
                        "effector (through inverse kinematics; the target must lie inside the workspace)")
    f.add_argument("--model-error", type=float, default=0.0, metavar="FRAC",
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


def _add_start(parser):
    parser.add_argument("--start-deg", type=float, nargs=2, default=(0.0, 90.0), metavar=("Q1", "Q2"),
                        help="initial joint angles (degrees; q2 relative to link 1), default 0 90")


# ------------------------------------------------------------------ helpers
def _run(arm, ctrl, q0, settings, env=None):
    from ..sim import simulate

    # A line on stderr every few seconds for long runs (the numpy path reports as it goes).
    bar = Progress(max(1, round(settings["duration"] / settings["dt"])), "simulate", unit="steps")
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
    arm = arm_from_args(args)
    check_int("steps", args.steps, 1)
    check_positive("step-time", args.step_time)
    check_positive("tf", args.tf)
    q0 = np.array([rad(args.start_deg[0]), rad(args.start_deg[1])])
    target = np.array(args.target, dtype=float)
    if args.mode == "kinematic":
        ctrl = KinematicFollower(target=target, steps=args.steps, step_time=args.step_time)
        default_duration = ctrl.duration + 0.5
    else:
        err = check_number("model-error", args.model_error, -0.9, 10.0)
        model = None if err == 0.0 else arm.replace(m1=arm.m1 * (1 + err), m2=arm.m2 * (1 + err))
        ctrl = ComputedTorque(target=target, tf=args.tf, kp=args.kp, kd=args.kd, ki=args.ki, model=model,
                              path=args.path)
        default_duration = args.tf + 1.0
    settings = sim_settings(args, default_duration)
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
    settings = sim_settings(args, float(ctrl.tf) + ctrl.standoff / ctrl.approach_speed + 1.5)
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

    from ..sweep import spring_metrics, spring_setup  # the metrics `sweep spring` maps, defined once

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
