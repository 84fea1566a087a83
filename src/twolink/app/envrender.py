"""Pictures of the Gymnasium environments (:mod:`twolink.envs`), drawn by the lab's renderer.

An environment hands :meth:`EnvRenderer.draw` a plain description of what it
shows (its ``scene()`` dict: the arm, the state, the target or the wall, the
force, a few text lines); this module turns it into a scene
:class:`~twolink.app.scenes.base.Frame` and draws it with
:func:`twolink.app.draw.draw_frame`, the function that draws the lab. The
environments import this module only when they render, so pygame is loaded
only then.

``"rgb_array"`` draws on an off-screen surface and returns its pixels;
``"human"`` draws in a window and keeps it at the environment's frame rate.
Physics never waits for the window: the environment steps at its own fixed
``dt`` and the window only shows the state it is handed.
"""

from __future__ import annotations

import numpy as np

from . import require_pygame
from .draw import draw_frame
from .scenes.base import Frame
from .settings import Settings
from .view import View

pygame = require_pygame()

__all__ = ["EnvRenderer"]

TEXT = (222, 228, 238)


class EnvRenderer:
    """Draws environment scenes off-screen or in a window.

    Parameters
    ----------
    mode : {"rgb_array", "human"}
    size : (int, int)
        Width and height (px).
    fps : float
        Frame rate of the window in ``"human"`` mode (1/s).
    title : str
        Window caption and the name shown in the picture.
    """

    def __init__(self, mode: str, size=(480, 480), fps: float = 50.0, title: str = "twolink"):
        if mode not in ("rgb_array", "human"):
            raise ValueError(f"mode must be 'rgb_array' or 'human', got {mode!r}")
        self.mode = mode
        self.size = (int(size[0]), int(size[1]))
        self.fps = float(fps)
        self.settings = Settings(trail=False, ellipse=False, boundary=True)
        pygame.font.init()
        self.font = pygame.font.SysFont("dejavusansmono,freemono,monospace", max(11, self.size[1] // 36))
        self.small = pygame.font.SysFont("dejavusans,freesans,arial", max(9, self.size[1] // 44))
        self.window = None
        self.clock = None
        self.surface = pygame.Surface(self.size)
        if mode == "human":
            pygame.display.init()
            pygame.display.set_caption(title)
            self.window = pygame.display.set_mode(self.size)
            self.clock = pygame.time.Clock()
        self.view = None
        self._view_key = None

    def frame(self, scene: dict) -> Frame:
        """The lab :class:`Frame` of an environment's ``scene()`` description."""
        arm, q, qd = scene["arm"], np.asarray(scene["q"], float), np.asarray(scene["qd"], float)
        kinetic, potential = arm.energy(q, qd)
        force = scene.get("force")
        tip = arm.fk(q)
        arrow = None
        if force is not None and float(np.hypot(*force)) > 0.0:
            arrow = (tip, np.asarray(force, float))
        return Frame(scene=scene.get("title", ""), mode="", t=float(scene.get("t", 0.0)), arm=arm, q=q, qd=qd,
                     ee=tip, torques=np.asarray(scene.get("tau", (0.0, 0.0)), float),
                     energy=(float(kinetic), float(potential)), target=scene.get("target"), wall=scene.get("wall"),
                     arrow=arrow, force=None if force is None else np.asarray(force, float),
                     readouts=[("", line) for line in scene.get("lines", ())], passive=scene.get("passive"),
                     line_y=scene.get("line_y"))

    def _view(self, arm) -> View:
        key = (arm.base, arm.l1 + arm.l2)
        if key != self._view_key:
            self.view = View.fit((0, 0, *self.size), arm.base, (arm.l1 + arm.l2) * 1.05, margin=0.03)
            self._view_key = key
        return self.view

    def draw(self, scene: dict):
        """Draw ``scene``; the pixels, (H, W, 3) uint8, in ``"rgb_array"`` mode, else None."""
        snap = self.frame(scene)
        surface = self.surface
        draw_frame(surface, self._view(snap.arm), snap, self.settings, self.small)
        y = 6
        for line in [f"{snap.scene}   t = {snap.t:.2f} s"] + [text for _, text in snap.readouts]:
            surface.blit(self.font.render(line, True, TEXT), (8, y))
            y += self.font.get_linesize()
        if self.mode == "rgb_array":
            return np.ascontiguousarray(np.transpose(pygame.surfarray.array3d(surface), (1, 0, 2)))
        pygame.event.pump()
        self.window.blit(surface, (0, 0))
        pygame.display.flip()
        self.clock.tick(self.fps)
        return None

    def close(self) -> None:
        """Close the window (if any)."""
        if self.window is not None:
            pygame.display.quit()
            self.window = None
