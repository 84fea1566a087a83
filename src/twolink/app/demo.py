"""``twolink demo``: a scripted, headless run of each task saved as GIF + PNG.

Each scene's script is its ``demo_script()`` (the scene classes are the
registry), built as a :class:`~twolink.app.script.Script` with the helpers
here, so the cursor can move smoothly (many small ``move`` events). They use
only what a TOML script can say.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .scenes import SCENE_CLASSES
from .script import Event, Script


def move_along(t0: float, t1: float, fn, rate: float = 60.0) -> list[Event]:
    """Cursor moves along ``fn(s)`` for s in [0, 1], from t0 to t1 at ``rate`` events per second."""
    n = max(2, int((t1 - t0) * rate))
    return [Event(t0 + (t1 - t0) * i / (n - 1), "move", tuple(float(v) for v in fn(i / (n - 1))))
            for i in range(n)]


def eased(p0, p1):
    """``fn(s)`` from ``p0`` to ``p1`` (m), easing in and out (half a cosine)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return lambda s: p0 + (p1 - p0) * (0.5 - 0.5 * math.cos(math.pi * s))


def make_script(scene: str, events: list[Event]) -> Script:
    """A :class:`Script` of ``events`` in ``scene``, numbered as written and sorted by time."""
    events = [Event(e.t, e.action, e.value, i + 1) for i, e in enumerate(events)]
    events.sort(key=lambda e: (e.t, e.index))
    return Script(scene=scene, events=tuple(events))


#: Scene name -> its ``demo_script()`` (each scene class holds its own).
SCRIPTS = {name: cls.demo_script for name, cls in SCENE_CLASSES.items()}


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
