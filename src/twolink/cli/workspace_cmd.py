"""``twolink workspace`` and ``twolink reach``: the arm's workspace under joint limits.

Angles on the command line are in degrees; JSON output is in SI units and radians.
"""

from __future__ import annotations

import math

from ._common import add_arm_args, add_file_output, arm_from_args, parse_span, plan_outputs, print_json, rad

# name -> (q1 deg, q2 deg, convention, dq1 deg, dq2 deg)
PRESETS = {"mini-project": ((35.0, 145.0), (35.0, 145.0), "absolute", 1.0, 1.0)}
_DEFAULT_STEP_DEG = 1.0


def register(subparsers) -> None:
    """Add the ``workspace`` and ``reach`` subcommands."""
    p = subparsers.add_parser(
        "workspace",
        description="Sample the end-effector workspace over a joint-limit box (the mini-project's Task 4), "
                    "and compute its exact boundary and area. Angles in degrees; ranges as MIN:MAX, "
                    "e.g. --q1 -30:30.")
    _add_limit_args(p)
    g = p.add_argument_group("sampling")
    g.add_argument("--dq1", type=float, metavar="DEG", help=f"step of q1 (deg, default {_DEFAULT_STEP_DEG:g})")
    g.add_argument("--dq2", type=float, metavar="DEG", help=f"step of q2 (deg, default {_DEFAULT_STEP_DEG:g})")
    add_arm_args(p, friction=False)
    o = p.add_argument_group("output (checked before the sampling)")
    add_file_output(o, "--out", "figure", "save a plot of the workspace")
    o.add_argument("--colour", "--color", dest="colour", choices=["manipulability"],
                   help="colour the points of the --out plot by manipulability |det J|")
    o.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    p.set_defaults(handler=run_workspace)

    r = subparsers.add_parser(
        "reach",
        description="Say whether the target (X, Y) in metres is reachable and give the exact closest "
                    "reachable point and its joint angles. Angles in degrees; ranges as MIN:MAX, "
                    "e.g. --q1 -30:30.")
    r.add_argument("x", type=float, metavar="X", help="target x (m)")
    r.add_argument("y", type=float, metavar="Y", help="target y (m)")
    _add_limit_args(r)
    add_arm_args(r, friction=False)
    r.add_argument("--json", action="store_true", help="print one JSON object (SI units, radians)")
    r.set_defaults(handler=run_reach)


def _add_limit_args(parser) -> None:
    g = parser.add_argument_group("joint limits (degrees; no range means free rotation)")
    g.add_argument("--preset", choices=sorted(PRESETS),
                   help="mini-project: 35..145 deg for both joints, absolute angles, 1 deg steps; "
                        "other options override it")
    g.add_argument("--q1", metavar="MIN:MAX", help="range of q1, link 1 from +x (deg)")
    g.add_argument("--q2", metavar="MIN:MAX", help="range of q2 (deg), see --angles")
    g.add_argument("--angles", choices=["relative", "absolute"],
                   help="q2 relative to link 1 (default) or link 2 from +x (the mini-project's)")


def _limits_from_args(args):
    """(JointLimits or None, q1 span deg, q2 span deg, preset steps) from the options."""
    from ..workspace import JointLimits

    q1 = q2 = None
    convention = "relative"
    steps = (None, None)
    if getattr(args, "preset", None):
        q1, q2, convention, d1, d2 = PRESETS[args.preset]
        steps = (d1, d2)
    if args.q1 is not None:
        q1 = parse_span("--q1", args.q1)
    if args.q2 is not None:
        q2 = parse_span("--q2", args.q2)
    if args.angles:
        convention = args.angles
    if q1 is None and q2 is None and convention == "relative":
        limits = None
    else:
        limits = JointLimits(None if q1 is None else tuple(float(v) for v in rad(q1)),
                             None if q2 is None else tuple(float(v) for v in rad(q2)),
                             convention)
    return limits, q1, q2, steps


def _step(name, value, span_deg):
    """A step in degrees, checked against its range; returned in radians."""
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be a finite step > 0 deg, got {value:g}")
    width = 360.0 if span_deg is None or span_deg[1] - span_deg[0] >= 360.0 else span_deg[1] - span_deg[0]
    if width > 0.0 and value > width:
        raise ValueError(f"{name} must be <= the range width {width:g} deg, got {value:g}")
    return float(rad(value))


def run_workspace(args) -> int:
    from .. import workspace as ws

    plan_outputs(args, [("--out", "figure")])
    if args.colour is not None and args.out is None:
        raise ValueError("--colour does not apply without --out (it colours the plot's points)")
    arm = arm_from_args(args)
    limits, q1, q2, preset_steps = _limits_from_args(args)
    d1 = args.dq1 if args.dq1 is not None else (preset_steps[0] or _DEFAULT_STEP_DEG)
    d2 = args.dq2 if args.dq2 is not None else (preset_steps[1] or _DEFAULT_STEP_DEG)
    dq1 = _step("--dq1", d1, q1)
    dq2 = _step("--dq2", d2, q2)

    points = ws.sample(arm, limits, dq1, dq2)
    bnd = ws.boundary(arm, limits)
    absolute = limits is not None and limits.absolute
    # largest gap between neighbouring sample points; cells of half of it, closed over two cells
    gap = max((arm.l1 if absolute else arm.l1 + arm.l2) * dq1, arm.l2 * dq2)
    area_sampled = ws.estimate_area(points, 0.5 * gap, close=2)

    if args.out:
        from ..plotting.workspace import plot_workspace

        fig = plot_workspace(arm, limits, dq1=dq1, dq2=dq2,
                             points=None if args.colour else points, colour=args.colour)
        args.outputs.write("--out", lambda tmp: fig.savefig(tmp, dpi=150))
        import matplotlib.pyplot as plt

        plt.close(fig)
    args.outputs.commit()

    (x0, x1), (y0, y1) = bnd.bounds
    if args.json:
        print_json({
            "points": int(points.shape[0]),
            "area": bnd.area,
            "area_sampled": area_sampled,
            "area_sampled_method": f"occupancy grid of the points, {0.5 * gap:.4g} m cells, closed over "
                                   f"2 cells, rim cells counted half",
            "bounds": {"x": [x0, x1], "y": [y0, y1]},
            "boundary": {"arcs": len(bnd.arcs), "loops": len(bnd.loops), "perimeter": bnd.perimeter},
            "limits": _limits_json(limits),
            "steps": {"dq1": dq1, "dq2": dq2},
            "arm": {"l1": arm.l1, "l2": arm.l2, "base": list(arm.base)},
            "out": args.out,
        })
        return 0
    from ..plotting.workspace import limits_label

    print(f"limits: {limits_label(limits)}")
    print(f"points: {points.shape[0]} (steps {d1:g} deg, {d2:g} deg)")
    print(f"area (exact): {bnd.area:.6f} m^2, from {len(bnd.arcs)} boundary arcs")
    rel = f"{100.0 * (area_sampled / bnd.area - 1.0):+.2f} %" if bnd.area > 0.0 else "the exact area is 0"
    print(f"area (sampled estimate): {area_sampled:.6f} m^2 ({rel})")
    print(f"bounds: x [{x0:.4f}, {x1:.4f}] m, y [{y0:.4f}, {y1:.4f}] m")
    if args.out:
        print(f"wrote {args.out}")
    return 0


def run_reach(args) -> int:
    from .. import workspace as ws
    from ..angles import deg_from_rad

    arm = arm_from_args(args)
    limits, _, _, _ = _limits_from_args(args)
    target = (args.x, args.y)
    if not all(math.isfinite(v) for v in target):
        raise ValueError(f"X and Y must be finite numbers (m), got ({args.x:g}, {args.y:g})")
    res = ws.closest_reachable(arm, target, limits)
    if args.json:
        print_json({
            "target": list(target),
            "reachable": bool(res.reachable),
            "closest": res.point,
            "distance": float(res.distance),
            "q": res.q,
            "limits": _limits_json(limits),
        })
        return 0
    qd = deg_from_rad(res.q)
    state = "reachable" if res.reachable else f"out of reach by {float(res.distance):.6g} m"
    print(f"target ({args.x:g}, {args.y:g}) m is {state}")
    print(f"closest reachable point: ({res.point[0]:.6f}, {res.point[1]:.6f}) m")
    print(f"q (relative): ({qd[0]:.4f}, {qd[1]:.4f}) deg")
    return 0


def _limits_json(limits):
    if limits is None:
        return {"q1": None, "q2": None, "convention": "relative"}
    return {"q1": list(limits.q1) if limits.q1 else None, "q2": list(limits.q2) if limits.q2 else None,
            "convention": limits.convention}
