"""``twolink lab`` (the interactive pygame-ce lab, or a scripted headless run) and ``twolink demo``.

The lab (:mod:`twolink.app`, the only package that imports pygame) is
imported inside the handlers only, with an install hint if pygame-ce is
missing, so ``twolink --help`` never needs it.
"""

from __future__ import annotations

import os
import sys

from ..errors import one_line
from ._common import (
    Progress,
    add_arm_args,
    add_controller_args,
    add_file_output,
    check_input_path,
    load_args_config,
    load_user_controller,
    plan_outputs,
    reject_options,
    write_json,
)

LAB_ARM_KEYS = ("l1", "l2", "m1", "m2", "base", "g")   # what the lab's arm takes from a config's [arm]


def _scene_tables():
    """``(SCENE_CHOICES, SCENE_MODES)`` from the lab's scene registry (imported only when asked)."""
    from ..app.settings import SCENE_MODES, SCENES

    return SCENES, SCENE_MODES


def __getattr__(name):
    # SCENE_CHOICES (every scene) and SCENE_MODES ({scene: modes}) derive from the scene classes; they are
    # looked up on use, so that building the parser (every command does) does not import the lab.
    if name == "SCENE_CHOICES":
        return _scene_tables()[0]
    if name == "SCENE_MODES":
        return _scene_tables()[1]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _Choices:
    """An argparse ``choices`` container filled from the scene registry when first used."""

    def __init__(self, values):
        self._values = values   # callable() -> tuple

    def __contains__(self, item) -> bool:
        return item in self._values()

    def __iter__(self):
        return iter(self._values())

    def __len__(self) -> int:
        return len(self._values())


_SCENE_CHOICES = _Choices(lambda: _scene_tables()[0])
_MODE_CHOICES = _Choices(lambda: tuple(m for modes in _scene_tables()[1].values() for m in modes))


def _shipped_names() -> str:
    from ..course import shipped_scripts

    try:
        return ", ".join(shipped_scripts())
    except FileNotFoundError:
        return "none in this install"


def register(subparsers) -> None:
    """Add the ``lab`` and ``demo`` subcommands."""
    p = subparsers.add_parser(
        "lab",
        description="The mini-project's tasks as live scenes. Keys: 1, 2, ... scenes, Tab mode, Space pause, "
                    "R reset, H help, S screenshot, P figure, Esc cancel, Q quit, W gravity, C your controller, "
                    "G compare ghost. With --headless the lab runs off-screen on a simulated clock "
                    "(deterministic). --controller FILE.py puts your own law in the loop (docs/your-code.md).")
    # (A metavar, so that argparse does not list the choices, importing the scenes, while it builds the parser.)
    p.add_argument("--scene", choices=_SCENE_CHOICES, metavar="SCENE",
                   help="starting scene: %(choices)s (default: follow, or the script's)")
    p.add_argument("--headless", action="store_true", help="no window: SDL dummy driver and a simulated clock")
    p.add_argument("--script", metavar="FILE.toml", help="timed events to play (see docs/lab.md): a file, or the "
                   f"name of a shipped script ({_shipped_names()})")
    p.add_argument("--until", type=float, metavar="SECONDS", help="stop at this simulated time (s); "
                   "headless default: 1 s after the last scripted event")
    add_file_output(p, "--report", "json", "write the final state as JSON (SI units, radians); written even "
                    "when the screenshot fails", stem="OUT")
    add_file_output(p, "--screenshot", "png", "save the final frame", stem="OUT")
    p.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), help="window size in pixels (default 1280 780)")
    p.add_argument("--save-dir", metavar="DIR", default=".", help="where S and P save their files (default .)")
    p.add_argument("--fallback-demo", metavar="DIR",
                   help="if no display is available, say so, render the demo into DIR instead and exit 0")
    g = p.add_argument_group(
        "live parameters (also adjustable in the lab; angles in degrees)",
        "Each option sets the starting value of a live parameter. A parameter of a scene or mode other than the "
        "starting one (--force with --scene follow, say) takes effect when the lab switches to it; out-of-range "
        "values are clamped with a message.")
    g.add_argument("--mode", choices=_MODE_CHOICES, metavar="MODE",
                   help="mode of the starting scene: %(choices)s (each belongs to one scene; Tab in the lab)")
    g.add_argument("--steps", type=int, metavar="N", help="kinematic follow: number of joint steps")
    g.add_argument("--path", choices=("joint", "line"),
                   help="dynamic follow: joint-space quintic (joint) or straight end-effector line (line)")
    g.add_argument("--tf", type=float, metavar="S", help="duration of a dynamic motion (s)")
    g.add_argument("--fps", type=int, metavar="N", help="frame-rate cap (0 = uncapped)")
    g.add_argument("--force", type=float, metavar="N", help="wall push force F (N)")
    g.add_argument("--k", type=float, metavar="N/M", help="spring stiffness (N/m)")
    g.add_argument("--b", type=float, metavar="NS/M", help="spring damping (N s/m)")
    g.add_argument("--rest", type=float, nargs=2, metavar=("X", "Y"), help="spring equilibrium (m)")
    g.add_argument("--dq1", type=float, metavar="DEG", help="workspace sweep step of q1 (deg)")
    g.add_argument("--dq2", type=float, metavar="DEG", help="workspace sweep step of q2 (deg)")
    g.add_argument("--q1", metavar="MIN:MAX", help="joint 1 range (deg)")
    g.add_argument("--q2", metavar="MIN:MAX", help="joint 2 range (deg)")
    g.add_argument("--angles", choices=("absolute", "relative"), help="convention of the joint ranges")
    g.add_argument("--gravity", choices=("on", "off"), help="gravity on or off")
    add_arm_args(p, friction=False)
    add_controller_args(p, "show the ghost of twolink's own controller beside yours (key G)")
    p.set_defaults(handler=run_lab)

    d = subparsers.add_parser(
        "demo",
        description="Runs the four scenes headless from built-in scripts and saves an animated GIF and a "
                    "final PNG of each.")
    d.add_argument("--out", metavar="DIR", default="demo", help="output directory (default: demo)")
    d.add_argument("--tasks", metavar="LIST", default=None,
                   help="comma-separated subset of the lab's scenes (those of twolink lab --scene; default: all)")
    d.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), default=(960, 600),
                   help="frame size in pixels (default 960 600)")
    d.add_argument("--gif-fps", type=float, default=15.0, metavar="N", help="GIF frame rate (default 15)")
    d.set_defaults(handler=run_demo)


def _import_pygame():
    from ..app import require_pygame  # (also quiets pygame's import greeting)

    require_pygame()


def display_available() -> bool:
    """Whether a window can be opened: a display server on Linux/BSD, any desktop elsewhere."""
    if os.environ.get("SDL_VIDEODRIVER", "").lower() in ("dummy", "offscreen"):
        return False
    if sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd")):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def _settings_from_args(args):
    from ..app.settings import Settings

    settings = Settings()
    warnings = []
    config = load_args_config(args)
    if "sim" in config:
        raise ValueError("--config: the lab does not use a [sim] table (its physics step is 1 ms); remove it or "
                         "use a config without one")
    arm_cfg = config.get("arm", {})
    unused = sorted(set(arm_cfg) - set(LAB_ARM_KEYS))
    if unused:
        raise ValueError(f"--config: the lab builds its arm from {', '.join(LAB_ARM_KEYS)} only; "
                         f"[arm] {unused[0]} would be ignored")
    masses = (float(args.m1 if args.m1 is not None else arm_cfg.get("m1", 1.0)),
              float(args.m2 if args.m2 is not None else arm_cfg.get("m2", 1.0)))
    values = {}
    for key in ("l1", "l2", "base", "g"):
        v = getattr(args, key, None)
        if v is None:
            v = arm_cfg.get(key)
        if v is not None:
            values["gravity" if key == "g" else key] = list(v) if key == "base" else v
    for name in ("mode", "steps", "path", "tf", "fps", "force", "k", "b", "rest", "dq1", "dq2", "q1", "q2", "angles"):
        v = getattr(args, name, None)
        if v is not None:
            values[name] = list(v) if name == "rest" else v
    if args.gravity is not None:
        values["gravity"] = args.gravity == "on"
    for name, v in values.items():
        warnings += settings.set(name, v)
    for m, label in zip(masses, ("m1", "m2")):
        if not (m > 0 and m < 1e3):
            raise ValueError(f"{label} must be in (0, 1000) kg, got {m:g}")
    return settings, masses, warnings


def run_lab(args) -> int:
    """Handler of ``twolink lab``."""
    from ..app.loop import check_until
    from ..output import check_dir

    if args.until is not None:
        check_until(args.until, name="--until")
    if args.size is not None and not (640 <= args.size[0] <= 8000 and 420 <= args.size[1] <= 8000):
        raise ValueError(f"--size must be W in 640..8000 and H in 420..8000 px, got {args.size[0]} {args.size[1]}")
    # Every output is checked before the lab opens: --report and --screenshot are reserved, the folders tried.
    plan_outputs(args, [("--report", "json"), ("--screenshot", "png")])
    check_dir("--save-dir", args.save_dir)
    if args.fallback_demo is not None:
        if args.headless:
            raise ValueError("--fallback-demo does not apply with --headless (it replaces a window that cannot "
                             "be opened, and --headless opens none)")
        check_dir("--fallback-demo", args.fallback_demo)
    from ..control.user import LAB_PERIOD

    user = None
    if args.controller is not None:
        user = load_user_controller(args.controller, args.set, strict=False, period=LAB_PERIOD)
    script = None
    if args.script is not None:
        from ..app.script import load_script
        from ..course import script_path

        script = load_script(script_path(check_input_path("--script", args.script)),
                             user_names=() if user is None else tuple(user.specs))
        if user is None and script.controller is not None:
            user = load_user_controller(script.controller, args.set, strict=False, period=LAB_PERIOD)
    if user is None and args.set:
        raise ValueError("--set gives values to your controller's PARAMS: it needs --controller FILE.py")
    headless = bool(args.headless)
    until = args.until
    if headless and until is None:
        until = (script.events[-1].t if script is not None and script.events else 0.0) + 1.0
        check_until(until, name="the default --until (1 s after the script's last event)")
    settings, masses, warnings = _settings_from_args(args)
    for w in warnings:
        print(f"twolink lab: {w}", file=sys.stderr)
    if script is not None:
        settings.scene = script.scene
    if args.scene:
        settings.scene = args.scene
    scene_modes = _scene_tables()[1]
    if args.mode is not None and args.mode not in scene_modes.get(settings.scene, ()):
        modes = scene_modes.get(settings.scene)
        raise ValueError(f"--mode {args.mode} does not apply to the {settings.scene} scene the lab starts in "
                         + (f"(its modes are {' and '.join(modes)})" if modes else "(it has no modes)"))
    if not headless and not display_available():
        if args.fallback_demo:
            _reject_for_the_demo(args)
            print("twolink lab: no display available (DISPLAY/WAYLAND_DISPLAY unset or SDL_VIDEODRIVER=dummy); "
                  "rendering the demo instead.")
            return _demo(args.fallback_demo, list(_scene_tables()[0]), (960, 600), 15.0, "--fallback-demo")
        raise ValueError("no display available (DISPLAY/WAYLAND_DISPLAY unset or SDL_VIDEODRIVER=dummy); "
                         "use --headless --script FILE.toml, or `twolink demo --out DIR`")
    _import_pygame()
    if headless:
        os.environ["SDL_VIDEODRIVER"] = "dummy"
        os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    size = tuple(args.size) if args.size else (script.size if script is not None and script.size else None)

    from ..app import WindowError
    from ..app.app import DEFAULT_SIZE, Lab

    try:
        lab = Lab(settings, size=size or DEFAULT_SIZE, headless=headless, masses=masses, save_dir=args.save_dir,
                  controller=user, compare=args.compare)
    except WindowError as exc:
        if args.fallback_demo:
            _reject_for_the_demo(args)
            print(f"twolink lab: cannot open a window ({exc}); rendering the demo instead.")
            return _demo(args.fallback_demo, list(_scene_tables()[0]), (960, 600), 15.0, "--fallback-demo")
        raise ValueError(f"cannot open a window: {exc}; use --headless or `twolink demo`") from None
    outputs = args.outputs
    shot_error = None
    bar = Progress(until, "lab run", unit="s of script time") if headless else None
    try:
        report = lab.run(until=until, script=script,
                         on_frame=None if bar is None else (lambda lab_: bar.set(lab_.script_time)))
        if "--screenshot" in outputs:
            try:
                outputs.write("--screenshot", lab.screenshot)
            except (ValueError, OSError) as exc:
                shot_error = exc            # the report is still written, and says so
                outputs.drop("--screenshot")
    finally:
        lab.close()
        if bar is not None:
            bar.close()
    if shot_error is not None:
        report["screenshot_error"] = one_line(shot_error)
    if "--report" in outputs:
        outputs.write("--report", lambda tmp: _write_report(tmp, report))
    outputs.commit()
    if shot_error is not None:
        raise shot_error
    return 0


# Everything the lab takes except where its files go: none of it reaches the fallback demo.
_NOT_FOR_THE_DEMO = ("--scene", "--script", "--until", "--report", "--screenshot", "--size", "--mode", "--steps",
                     "--path", "--tf", "--fps", "--force", "--k", "--b", "--rest", "--dq1", "--dq2", "--q1", "--q2",
                     "--angles", "--gravity", "--l1", "--l2", "--m1", "--m2", "--base", "--g", "--config",
                     "--controller", "--set", "--compare")


def _reject_for_the_demo(args) -> None:
    reject_options(args, _NOT_FOR_THE_DEMO, "the fallback demo, which renders its own built-in scripts (no "
                                            "window could be opened); run with --headless to use it")


def _write_report(path, report) -> None:
    with open(path, "w") as fh:
        write_json(report, fh)


def run_demo(args) -> int:
    """Handler of ``twolink demo``."""
    scenes = _scene_tables()[0]
    if args.tasks is None:
        tasks = list(scenes)
    else:
        tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    bad = [t for t in tasks if t not in scenes]
    if bad or not tasks:
        raise ValueError(f"--tasks must be a comma-separated subset of {','.join(scenes)}, got {args.tasks!r}")
    if not (640 <= args.size[0] <= 4000 and 420 <= args.size[1] <= 4000):
        raise ValueError(f"--size must be W in 640..4000 and H in 420..4000 px, got {args.size[0]} {args.size[1]}")
    if not (1.0 <= args.gif_fps <= 50.0):
        raise ValueError(f"--gif-fps must be in 1..50, got {args.gif_fps:g}")
    return _demo(args.out, tasks, tuple(args.size), args.gif_fps, "--out")


def _demo(out, tasks, size, gif_fps, option) -> int:
    from ..output import check_dir

    check_dir(option, out)
    _import_pygame()
    os.environ["SDL_VIDEODRIVER"] = "dummy"
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    from ..app.demo import render_demo

    paths = render_demo(out, tasks, size=size, gif_fps=gif_fps, option=option)
    print(f"demo files in {os.path.abspath(out)}:")
    for p in paths:
        print(f"  {os.path.abspath(p)}")
    return 0
