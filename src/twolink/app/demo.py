"""``twolink demo``: a scripted, headless run of each task saved as GIF + PNG.

The scripts are built here as :class:`~twolink.app.script.Script` objects, so
the cursor can move smoothly (many small ``move`` events). They use only what
a TOML script can say.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .script import Event, Script


def _path(t0: float, t1: float, fn, rate: float = 60.0) -> list[Event]:
    """Cursor moves along ``fn(s)`` for s in [0, 1], from t0 to t1 at ``rate`` events per second."""
    n = max(2, int((t1 - t0) * rate))
    return [Event(t0 + (t1 - t0) * i / (n - 1), "move", tuple(float(v) for v in fn(i / (n - 1))))
            for i in range(n)]


def _line(p0, p1):
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return lambda s: p0 + (p1 - p0) * (0.5 - 0.5 * math.cos(math.pi * s))


def _script(scene: str, events: list[Event]) -> Script:
    events = [Event(e.t, e.action, e.value, i + 1) for i, e in enumerate(events)]
    events.sort(key=lambda e: (e.t, e.index))
    return Script(scene=scene, events=tuple(events))


def follow_script() -> tuple[Script, float]:
    """Follow: a loop that leaves the workspace, first with dynamics, then kinematic."""
    def loop(s):
        a = 2.0 * math.pi * s
        return (0.2 + 1.5 * math.cos(a), 0.5 + 1.1 * math.sin(2.0 * a) * 0.9)

    ev = [Event(0.0, "set", {"mode": "dynamic", "tf": 0.6})]
    ev += _path(0.2, 5.0, loop, 40)
    ev += [Event(5.2, "key", "tab"), Event(5.2, "set", {"steps": 25})]
    ev += _path(5.4, 7.8, _line((0.2 + 1.5, 0.5), (-0.6, 1.3)), 30)
    ev += _path(8.0, 9.0, _line((-0.6, 1.3), (1.3, 1.55)), 30)  # out of reach: the dashed line
    return _script("follow", ev), 10.5


def wall_script() -> tuple[Script, float]:
    """Wall: stop the arm, place a slanted wall, pick a point, push; then raise F."""
    ev = _path(0.0, 1.2, _line((0.9, 1.0), (1.1, 0.4)), 30)
    ev += [Event(1.4, "click", (1.1, 0.4))]                         # click 1: stop
    ev += _path(1.5, 2.2, _line((1.1, 0.4), (1.45, -0.5)), 30)
    ev += [Event(2.3, "click", (1.45, -0.5))]                       # click 2: first end
    ev += _path(2.4, 3.4, _line((1.45, -0.5), (0.85, 1.25)), 30)   # live preview
    ev += [Event(3.5, "click", (0.85, 1.25))]                       # click 3: second end
    ev += _path(3.6, 4.3, _line((0.85, 1.25), (1.05, 0.55)), 30)   # projected point preview
    ev += [Event(4.4, "click", (1.05, 0.55))]                       # click 4: push
    ev += [Event(7.5, "set", {"force": 40.0})]
    return _script("wall", ev), 10.0


def spring_script() -> tuple[Script, float]:
    """Spring: a location click and recoil, then drag and release, then a new equilibrium."""
    ev = [Event(0.0, "set", {"k": 400.0, "b": 12.0, "rest": [0.9, 0.5], "tf": 0.8, "mode": "location"})]
    ev += [Event(0.5, "move", (0.3, 1.3)), Event(0.6, "click", (0.3, 1.3))]
    ev += [Event(3.6, "key", "tab")]                                  # drag mode
    ev += [Event(3.8, "move", (0.9, 0.5)), Event(3.9, "click", (0.9, 0.5))]
    ev += _path(4.0, 5.6, _line((0.9, 0.5), (1.45, -0.35)), 40)
    ev += [Event(5.8, "click", (1.45, -0.35))]                        # let go
    ev += [Event(8.0, "right_click", (0.5, 0.9))]                     # new equilibrium
    return _script("spring", ev), 10.5


def workspace_script() -> tuple[Script, float]:
    """Workspace: the mini-project's limits, then edits of the ranges, steps and convention."""
    def circle(s):
        a = 2.0 * math.pi * s
        return (0.1 + 1.9 * math.cos(a), 0.6 + 1.2 * math.sin(a))

    ev = [Event(0.0, "set", {"q1": [35, 145], "q2": [35, 145], "angles": "absolute", "dq1": 2, "dq2": 2})]
    ev += _path(0.1, 4.0, circle, 30)
    ev += [Event(2.0, "set", {"dq1": 5, "dq2": 5})]
    ev += [Event(3.0, "set", {"angles": "relative", "q2": [-150, 150], "q1": [0, 180]})]
    ev += [Event(4.5, "set", {"l2": 0.9})]
    ev += _path(4.6, 6.5, _line((2.0, 0.6), (-1.2, 1.0)), 30)
    return _script("workspace", ev), 7.5


SCRIPTS = {"follow": follow_script, "wall": wall_script, "spring": spring_script, "workspace": workspace_script}


def render_demo(out, tasks=tuple(SCRIPTS), size=(960, 600), gif_fps: float = 15.0, option: str = "out") -> list[Path]:
    """Run each task's demo script headless and save ``<task>.gif`` and ``<task>.png`` in ``out``.

    The files are written all or nothing (:class:`twolink.output.Outputs`):
    if one cannot be written, none is left in ``out``.

    Parameters
    ----------
    option : str
        Name of ``out`` in error messages (the CLI passes its option).

    Returns
    -------
    paths : list of Path
        The files written.

    Raises
    ------
    ValueError
        If ``out`` is not a folder that exists or can be created, or a file cannot be written.
    """
    import pygame
    from PIL import Image

    from ..output import Outputs, check_dir
    from .app import Lab
    from .settings import Settings

    out = check_dir(option, out)
    with Outputs() as files:
        for task in tasks:
            gif = files.add_in(option, out, f"{task}.gif", "gif")
            png = files.add_in(option, out, f"{task}.png", "png")
            script, until = SCRIPTS[task]()
            settings = Settings(scene=script.scene, fps=60)
            lab = Lab(settings, size=size, headless=True, save_dir=out)
            frames = []
            period = 1.0 / gif_fps
            next_t = [0.0]
            palette = []

            def grab(lab_, next_t=next_t, period=period, palette=palette, frames=frames):
                if lab_.script_time + 1e-9 >= next_t[0]:
                    next_t[0] += period
                    lab_.render()
                    raw = pygame.image.tobytes(lab_.surface, "RGB")
                    img = Image.frombytes("RGB", lab_.surface.get_size(), raw)
                    if not palette:
                        palette.append(_palette(img))
                    # Mapping onto one fixed palette is fast and keeps colours steady between frames.
                    frames.append(img.quantize(palette=palette[0], dither=Image.Dither.NONE))

            lab.run(until=until, script=script, on_frame=grab)
            files.write(f"{option} ({gif.name})", lambda tmp, frames=frames, period=period: frames[0].save(
                tmp, format="GIF", save_all=True, append_images=frames[1:], duration=int(round(1000 * period)),
                loop=0, optimize=True, disposal=1))
            files.write(f"{option} ({png.name})", lambda tmp, lab=lab: lab.screenshot(tmp))
            lab.close()
        return files.commit()


def _palette(first):
    """A 256-colour palette image: the theme's colours (with shades) plus those of the first frame."""
    from PIL import Image

    from . import draw, hud

    def colours(mod):
        return [tuple(v[:3]) for k, v in vars(mod).items() if k.isupper() and isinstance(v, tuple)
                and len(v) in (3, 4) and all(isinstance(x, int) for x in v)]

    theme = colours(draw) + colours(hud)
    shades = []
    for c in theme:  # anti-aliased edges blend each colour into the background
        for f in (0.25, 0.5, 0.75, 1.0):
            shades.append(tuple(int(draw.BG[i] + (c[i] - draw.BG[i]) * f) for i in range(3)))
    strip = Image.new("RGB", (len(shades), 8))
    for i, c in enumerate(shades):
        strip.paste(c, (i, 0, i + 1, 8))
    w, h = first.size
    both = Image.new("RGB", (w, h + 8))
    both.paste(first, (0, 0))
    both.paste(strip.resize((w, 8)), (0, h))
    return both.quantize(colors=256, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
