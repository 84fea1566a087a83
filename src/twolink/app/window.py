"""The lab's window and layout: the surface, the view and panel rectangles, the fonts, the view's fit.

:class:`Window` owns a pygame surface: a resizable window, or an off-screen
surface when headless. It splits it into the world view (left) and the
parameter panel (right), picks the font scale for the size, and fits the
:class:`~twolink.app.view.View` to the world rectangle it is given.
"""

from __future__ import annotations

import numpy as np

from .view import View

DEFAULT_SIZE = (1280, 780)
MIN_SIZE = (640, 420)


class Window:
    """The surface the lab draws on and its layout.

    Parameters
    ----------
    pygame : module
        pygame (imported by the lab).
    headless : bool
        An off-screen surface instead of a window.
    size : (int, int)
        Size (px); at least :data:`MIN_SIZE`.
    fit : callable() -> (xmin, ymin, xmax, ymax)
        The world rectangle the view should show now (m).
    """

    def __init__(self, pygame, headless: bool, size, fit):
        self.pygame = pygame
        self.headless = headless
        self.fit = fit
        self.display = None      # the pygame display surface, when there is a window
        self.surface = None
        self.fonts = None
        self.open(size)

    def open(self, size) -> None:
        """(Re)create the surface at ``size`` (px) and lay it out."""
        pg = self.pygame
        w, h = max(int(size[0]), MIN_SIZE[0]), max(int(size[1]), MIN_SIZE[1])
        if self.headless:
            self.surface = pg.Surface((w, h))
        else:
            from . import WindowError

            try:
                if self.display is None:
                    pg.display.init()
                    pg.display.set_caption("twolink lab")
                self.display = pg.display.set_mode((w, h), pg.RESIZABLE)
            except pg.error as exc:
                raise WindowError(str(exc)) from None
            try:  # pygame-ce >= 2.5: let the window manager enforce the minimum size
                pg.Window.from_display_module().minimum_size = MIN_SIZE
            except (AttributeError, pg.error):
                pass
            self.surface = self.display
        self.size = (w, h)
        self.layout()

    def adopt_size(self) -> None:
        """The user resized the window: pygame already resized the display surface."""
        surface = self.pygame.display.get_surface()
        if surface is None:
            return
        self.display = self.surface = surface
        self.size = surface.get_size()
        self.layout()

    def layout(self) -> None:
        """Fonts for the size, the view and panel rectangles, and the view fitted."""
        from .hud import PANEL_W, Fonts

        w, h = max(self.size[0], 2), max(self.size[1], 1)
        scale = round(min(max(min(w / 1280.0, h / 780.0), 0.8), 1.3), 2)
        if self.fonts is None or self.fonts.scale != scale:
            self.fonts = Fonts(scale)
        panel_w = int(PANEL_W * scale) if w >= 900 else min(max(240, w // 3), w // 2)
        self.view_rect = (0, 0, w - panel_w, h)
        self.panel_rect = (w - panel_w, 0, panel_w, h)
        self.refit()

    def refit(self) -> None:
        """Fit the view to :attr:`fit`'s rectangle, clear of the readout box when the window is wide enough."""
        from .hud import READOUT_W

        self.view = View.fit_box(self.view_rect, self.fit(), clear_left=READOUT_W * self.fonts.scale)

    def in_panel(self, pos) -> bool:
        """Whether a pixel position lies in the panel."""
        x, y, w, h = self.panel_rect
        return x <= pos[0] < x + w and y <= pos[1] < y + h

    def world_from_screen(self, pos):
        """The world point (m) under a pixel position."""
        return self.view.world_from_screen(np.asarray(pos, float))

    def flip(self) -> None:
        """Show the frame drawn (a window only)."""
        if self.display is not None:
            self.pygame.display.flip()

    def close(self) -> None:
        if self.display is not None:
            self.pygame.display.quit()
            self.display = None
