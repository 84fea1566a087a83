"""``twolink export mjcf|urdf``: write the arm as a model file for another engine.

Angles on the command line are in degrees; the files are in SI units and radians.
"""

from __future__ import annotations

import math

from ._common import add_arm_args, arm_from_args, parse_span, rad

# format -> file name endings it accepts
EXTENSIONS = {"mjcf": (".xml",), "urdf": (".urdf", ".xml")}


def register(subparsers) -> None:
    """Add the ``export`` subcommand."""
    p = subparsers.add_parser(
        "export",
        description="Write the arm as an MJCF model (MuJoCo: gravity along -y, RK4) or a URDF robot "
                    "(gravity is the consumer's: set (0, -g, 0), or use --z-up for (0, 0, -g)). "
                    "Joint ranges in degrees as MIN:MAX, e.g. --q1 -30:30.")
    p.add_argument("format", choices=sorted(EXTENSIONS), help="mjcf (MuJoCo XML) or urdf")
    p.add_argument("--out", required=True, metavar="FILE",
                   help="where to write: FILE.xml for mjcf, FILE.urdf or FILE.xml for urdf")
    g = p.add_argument_group("joint limits (degrees; no range means free rotation)")
    g.add_argument("--q1", metavar="MIN:MAX", help="range of q1, link 1 from +x (deg)")
    g.add_argument("--q2", metavar="MIN:MAX", help="range of q2 (deg), see --angles")
    g.add_argument("--angles", choices=["relative", "absolute"], default="relative",
                   help="q2 relative to link 1 (default) or link 2 from +x; an absolute q2 range is a "
                        "tendon in MJCF and cannot be written in URDF")
    f = p.add_argument_group("format options")
    f.add_argument("--timestep", type=float, metavar="S", help="mjcf: integration step (s), default 0.001")
    f.add_argument("--z-up", action="store_true", help="urdf: turn the arm's plane upright so that gravity is "
                   "(0, 0, -g); twolink (x, y) becomes world (x, z)")
    f.add_argument("--effort", type=float, metavar="NM", help="urdf: joint torque limit (N m), default unlimited")
    f.add_argument("--velocity", type=float, metavar="RAD/S", help="urdf: joint rate limit (rad/s), "
                   "default unlimited")
    add_arm_args(p)
    p.set_defaults(handler=run_export)


def _span_rad(option: str, text: str | None, fmt: str):
    """A ``MIN:MAX`` range in degrees, checked in the user's unit, as radians (None if not given)."""
    if text is None:
        return None
    from ..workspace.limits import ANGLE_MAX

    lo, hi = parse_span(option, text)
    bound = math.degrees(ANGLE_MAX)
    for which, v in (("MIN", lo), ("MAX", hi)):
        if abs(v) > bound:
            raise ValueError(f"{option} {which} must be in [{-bound:.6g}, {bound:.6g}] deg, got {v:g} in {text!r}")
    if fmt == "mjcf" and lo == hi:
        raise ValueError(f"{option} {text} is an empty range: MJCF needs MIN < MAX (deg); leave the option out "
                         "for a free joint")
    return tuple(float(v) for v in rad((lo, hi)))


def _limits(args):
    from ..workspace import JointLimits

    q1 = _span_rad("--q1", args.q1, args.format)
    q2 = _span_rad("--q2", args.q2, args.format)
    if q1 is None and q2 is None:
        return None
    return JointLimits(q1, q2, args.angles)


def run_export(args) -> int:
    fmt = args.format
    if not args.out.lower().endswith(EXTENSIONS[fmt]):
        raise ValueError(f"--out for {fmt} must name a {' or '.join(EXTENSIONS[fmt])} file, got {args.out!r}")
    wrong = {"mjcf": [("--z-up", args.z_up), ("--effort", args.effort is not None),
                      ("--velocity", args.velocity is not None)],
             "urdf": [("--timestep", args.timestep is not None)]}[fmt]
    for opt, given in wrong:
        if given:
            raise ValueError(f"{opt} does not apply to {fmt}")
    arm = arm_from_args(args)
    limits = _limits(args)
    if fmt == "urdf" and limits is not None and limits.absolute and not limits.free[1]:
        raise ValueError(f"--q2 {args.q2} with --angles absolute limits link 2's angle q1 + q2, which URDF cannot "
                         "express (per-joint ranges only); give a relative --q2, or export mjcf, which writes it "
                         "as a tendon")
    if fmt == "mjcf":
        text = arm.to_mjcf(limits, timestep=1e-3 if args.timestep is None else args.timestep)
    else:
        text = arm.to_urdf(limits, effort=args.effort, velocity=args.velocity, z_up=args.z_up)
    try:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text)
    except OSError as exc:
        raise OSError(f"cannot write --out {args.out}: {exc.strerror or exc}") from None
    print(f"wrote {args.out} ({fmt}, {len(text.splitlines())} lines)")
    return 0
