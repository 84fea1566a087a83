"""World <-> screen conversion, the only place that knows about pixels.

The world is y-up and measured in metres; the screen is y-down and measured in
pixels. A :class:`View` is a scale (pixels per metre) plus the world point
shown at the centre of a viewport rectangle.
"""

from __future__ import annotations

import math

import numpy as np


class View:
    """A y-flipping scale-and-offset map between world metres and screen pixels.

    Parameters
    ----------
    viewport : (int, int, int, int)
        ``(left, top, width, height)`` of the drawing area on the screen (px).
    scale : float
        Pixels per metre, > 0.
    centre : (float, float)
        World point drawn at the centre of the viewport (m).
    """

    def __init__(self, viewport, scale: float, centre=(0.0, 0.0)):
        left, top, width, height = (int(v) for v in viewport)
        if width <= 0 or height <= 0:
            raise ValueError(f"viewport must have a positive size, got {width}x{height} px")
        if not (math.isfinite(scale) and scale > 0.0):
            raise ValueError(f"scale must be a finite number > 0 px/m, got {scale!r}")
        self.viewport = (left, top, width, height)
        self.scale = float(scale)
        self.centre = (float(centre[0]), float(centre[1]))

    @classmethod
    def fit(cls, viewport, centre, radius: float, margin: float = 0.06, clear_left: float = 0.0) -> "View":
        """The view that shows a disc of ``radius`` around ``centre`` as large as fits.

        Parameters
        ----------
        viewport : (int, int, int, int)
            ``(left, top, width, height)`` of the drawing area (px).
        centre : (float, float)
            World centre of the disc (m), e.g. the arm's base.
        radius : float
            Radius to fit (m), e.g. the arm's reach ``l1 + l2``; > 0.
        margin : float
            Fraction of the shorter side kept free on each side.
        clear_left : float
            Width (px) of a strip at the left of the viewport to keep clear
            if there is room: the disc moves right (up to the viewport's
            edge) instead of shrinking.
        """
        r = max(float(radius), 1e-6)
        cx, cy = float(centre[0]), float(centre[1])
        return cls.fit_box(viewport, (cx - r, cy - r, cx + r, cy + r), margin, clear_left)

    @classmethod
    def fit_box(cls, viewport, box, margin: float = 0.06, clear_left: float = 0.0) -> "View":
        """The view that shows the world rectangle ``box`` as large as fits.

        Parameters
        ----------
        viewport : (int, int, int, int)
            ``(left, top, width, height)`` of the drawing area (px).
        box : (float, float, float, float)
            ``(xmin, ymin, xmax, ymax)`` to show (m).
        margin : float
            Fraction of the shorter side kept free on each side.
        clear_left : float
            Width (px) of a strip at the left to keep clear when there is room.
        """
        _, _, width, height = viewport
        x0, y0, x1, y1 = (float(v) for v in box)
        bw, bh = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
        pad = margin * min(width, height)
        scale = max(min((width - 2 * pad) / bw, (height - 2 * pad) / bh), 1e-6)
        # Horizontal room either side of the centred box, and how far right it may move.
        room = (width - bw * scale) / 2.0
        shift = min(max(clear_left - room, 0.0), max(room - pad, 0.0))
        centre = ((x0 + x1) / 2.0 - shift / scale, (y0 + y1) / 2.0)
        return cls(viewport, scale, centre)

    @property
    def screen_centre(self) -> tuple[float, float]:
        """Pixel position of the viewport centre."""
        left, top, width, height = self.viewport
        return (left + width / 2.0, top + height / 2.0)

    def screen_from_world(self, p_world):
        """Pixel coordinates of world points.

        Parameters
        ----------
        p_world : array_like, shape (..., 2)
            World positions (m).

        Returns
        -------
        p_screen : ndarray, shape (..., 2)
            Screen positions (px, float; x right, y down).
        """
        p = np.asarray(p_world, dtype=float)
        sx, sy = self.screen_centre
        out = np.empty(p.shape)
        out[..., 0] = sx + (p[..., 0] - self.centre[0]) * self.scale
        out[..., 1] = sy - (p[..., 1] - self.centre[1]) * self.scale
        return out

    def world_from_screen(self, p_screen):
        """World coordinates of pixel positions, the inverse of :meth:`screen_from_world`.

        Parameters
        ----------
        p_screen : array_like, shape (..., 2)
            Screen positions (px).

        Returns
        -------
        p_world : ndarray, shape (..., 2)
            World positions (m).
        """
        p = np.asarray(p_screen, dtype=float)
        sx, sy = self.screen_centre
        out = np.empty(p.shape)
        out[..., 0] = self.centre[0] + (p[..., 0] - sx) / self.scale
        out[..., 1] = self.centre[1] - (p[..., 1] - sy) / self.scale
        return out

    def px_from_m(self, length):
        """Screen length (px) of a world length (m)."""
        return np.asarray(length, dtype=float) * self.scale

    def world_bounds(self):
        """World rectangle shown by the viewport: ``(xmin, ymin, xmax, ymax)`` (m)."""
        left, top, width, height = self.viewport
        (x0, y1), (x1, y0) = self.world_from_screen([[left, top], [left + width, top + height]])
        return (x0, y0, x1, y1)
