"""Draws a scene's :class:`~twolink.app.scenes.base.Frame` onto a pygame surface.

Drawing only reads the frame; it never changes a scene. All world-to-pixel
conversion goes through the :class:`~twolink.app.view.View`.
"""

from __future__ import annotations

import math

import numpy as np
import pygame
import pygame.gfxdraw

from .view import View

# A dark theme that photographs well and keeps the arm the brightest thing.
BG = (20, 24, 32)
GRID_MINOR = (30, 35, 46)
GRID_MAJOR = (42, 49, 64)
AXIS = (70, 80, 100)
GRID_TEXT = (95, 106, 128)
LINK1 = (88, 166, 255)
LINK2 = (124, 200, 255)
JOINT = (230, 236, 245)
JOINT_CORE = (36, 42, 56)
BASE = (150, 160, 180)
EE = (255, 196, 80)
TARGET = (255, 140, 60)
CURSOR = (235, 235, 240)
REACH_LINE = (255, 110, 110)
WORKSPACE_PTS = (60, 150, 140)
BOUNDARY = (255, 214, 92)
ANNULUS = (90, 100, 120)
TRAIL = (255, 196, 80)
ELLIPSE = (214, 122, 255)
WALL = (196, 204, 218)
WALL_HATCH = (110, 118, 134)
PREVIEW = (160, 170, 190)
PROJECTED = (120, 230, 255)
ARROW_LINE = (70, 220, 110)
ARROW_HEAD = (240, 70, 70)
SPRING = (255, 170, 70)
REST = (255, 120, 180)
PASSIVE = (176, 186, 204)   # a passive joint: a bare bearing
MOTOR = (92, 100, 122)      # the housing of the motor of an underactuated arm's active joint
GOAL_LINE = (110, 230, 140)  # the swing-up's goal line and the upright energy

ARROW_PX_PER_N = 4.0      # force arrow length (px per newton) ...
ARROW_MAX_PX = 140.0      # ... but never longer than this


CLIP_MARGIN = 40.0         # px around the surface's clip rectangle that lines are kept to (wide lines, caps)
FAR_PX = 30000.0          # shapes centred farther out than this (px) are not drawn at all


def _pt(p):
    return (float(p[0]), float(p[1]))


def _clip_box(surface, margin: float = CLIP_MARGIN):
    """The surface's clip rectangle, grown by ``margin`` px: ``(xmin, ymin, xmax, ymax)``."""
    x, y, w, h = surface.get_clip()
    return (x - margin, y - margin, x + w + margin, y + h + margin)


def clip_segment(p0, p1, box):
    """The part of the segment ``p0 -> p1`` (px) inside ``box = (xmin, ymin, xmax, ymax)``, or None.

    Liang-Barsky clipping. Returns ``(q0, q1, t0, t1)``: the clipped end points
    and where they lie along the segment (0 at ``p0``, 1 at ``p1``). Works for
    any finite coordinates, so a line to a point 1e10 px away costs the same
    as one across the window (pygame would otherwise rasterise it whole);
    non-finite ones give None.
    """
    x0, y0, x1, y1 = float(p0[0]), float(p0[1]), float(p1[0]), float(p1[1])
    if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(x1) and math.isfinite(y1)):
        return None
    xmin, ymin, xmax, ymax = box
    dx, dy = x1 - x0, y1 - y0
    if not (math.isfinite(dx) and math.isfinite(dy)):
        return None
    t0, t1 = 0.0, 1.0
    for p, q in ((-dx, x0 - xmin), (dx, xmax - x0), (-dy, y0 - ymin), (dy, ymax - y0)):
        if p == 0.0:
            if q < 0.0:
                return None          # parallel to this edge and outside it
            continue
        t = q / p
        if p < 0.0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    q0 = (x0 + t0 * dx, y0 + t0 * dy) if t0 > 0.0 else (x0, y0)
    q1 = (x0 + t1 * dx, y0 + t1 * dy) if t1 < 1.0 else (x1, y1)
    return q0, q1, t0, t1


def _near(p, limit: float = FAR_PX) -> bool:
    """Whether a screen point is finite and within ``limit`` px of the origin (worth drawing a shape at)."""
    x, y = float(p[0]), float(p[1])
    return math.isfinite(x) and math.isfinite(y) and abs(x) <= limit and abs(y) <= limit


def thick_line(surface, colour, p0, p1, width: float) -> None:
    """An anti-aliased line ``width`` pixels wide with round caps, clipped to the surface's clip rectangle."""
    clipped = clip_segment(p0, p1, _clip_box(surface, CLIP_MARGIN + width))
    if clipped is None:
        return
    (x0, y0), (x1, y1), t0, t1 = clipped
    dx, dy = x1 - x0, y1 - y0
    length = math.hypot(dx, dy)
    if width <= 1.5:
        pygame.draw.aaline(surface, colour, (x0, y0), (x1, y1))
        return
    r = width / 2.0
    if length > 1e-9:
        nx, ny = -dy / length * r, dx / length * r
        quad = [(x0 + nx, y0 + ny), (x1 + nx, y1 + ny), (x1 - nx, y1 - ny), (x0 - nx, y0 - ny)]
        pygame.draw.polygon(surface, colour, quad)
        pygame.draw.aalines(surface, colour, True, quad)
    if t0 == 0.0:   # caps only at the ends that were not clipped away
        disc(surface, colour, (x0, y0), r)
    if t1 == 1.0:
        disc(surface, colour, (x1, y1), r)


def disc(surface, colour, centre, radius: float) -> None:
    """A filled anti-aliased circle."""
    if not (_near(centre) and math.isfinite(radius) and radius < FAR_PX):
        return
    x, y, r = int(round(centre[0])), int(round(centre[1])), int(round(radius))
    if r < 1:
        return
    pygame.gfxdraw.filled_circle(surface, x, y, r, colour)
    pygame.gfxdraw.aacircle(surface, x, y, r, colour)


def ring(surface, colour, centre, radius: float, width: int = 1) -> None:
    """An anti-aliased circle outline."""
    if not (_near(centre) and math.isfinite(radius) and radius < FAR_PX):
        return
    x, y, r = int(round(centre[0])), int(round(centre[1])), int(round(radius))
    if r < 1:
        return
    if width <= 1:
        pygame.gfxdraw.aacircle(surface, x, y, r, colour)
    else:
        pygame.draw.circle(surface, colour, (x, y), r, width)
        pygame.gfxdraw.aacircle(surface, x, y, r, colour)
        pygame.gfxdraw.aacircle(surface, x, y, max(r - width + 1, 1), colour)


def polyline(surface, colour, points, width: int = 1, closed: bool = False) -> None:
    """An anti-aliased polyline of screen points (N, 2), clipped to the surface's clip rectangle."""
    arr = np.asarray(points, float).reshape(-1, 2)
    arr = arr[np.all(np.isfinite(arr), axis=1)]
    if len(arr) < 2:
        return
    xmin, ymin, xmax, ymax = _clip_box(surface, CLIP_MARGIN + width)
    if not (arr[:, 0].min() >= xmin and arr[:, 0].max() <= xmax and arr[:, 1].min() >= ymin
            and arr[:, 1].max() <= ymax):
        # Some points lie outside: draw the visible part of each segment on its own.
        if closed:
            arr = np.vstack([arr, arr[:1]])
        for p0, p1 in zip(arr[:-1].tolist(), arr[1:].tolist()):
            clipped = clip_segment(p0, p1, (xmin, ymin, xmax, ymax))
            if clipped is not None:
                if width <= 1:
                    pygame.draw.aaline(surface, colour, clipped[0], clipped[1])
                else:
                    pygame.draw.line(surface, colour, clipped[0], clipped[1], width)
        return
    pts = arr.tolist()
    if width <= 1:
        pygame.draw.aalines(surface, colour, closed, pts)
    else:
        pygame.draw.lines(surface, colour, closed, pts, width)
        pygame.draw.aalines(surface, colour, closed, pts)


def arrow(surface, start, end, line_colour=ARROW_LINE, head_colour=ARROW_HEAD, width: float = 4.0) -> None:
    """A force arrow: a line from ``start`` to ``end`` and a triangular head at ``end`` (px)."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    if not (_near(start) and _near(end)):
        return
    d = end - start
    length = math.hypot(*d)
    if length < 2.0:
        return
    u = d / length
    n = np.array([-u[1], u[0]])
    head = min(18.0, 0.45 * length)
    base = end - u * head
    thick_line(surface, line_colour, start, base, width)
    tri = [_pt(end), _pt(base + n * head * 0.5), _pt(base - n * head * 0.5)]
    pygame.draw.polygon(surface, head_colour, tri)
    pygame.draw.aalines(surface, head_colour, True, tri)


def zigzag(p0, p1, coils: int = 10, width: float = 10.0, lead: float = 12.0):
    """Screen points of a zigzag spring from ``p0`` to ``p1`` (px).

    The spring has straight leads of ``lead`` px at both ends and ``coils``
    zigzags of half-width ``width`` px in between, compressed or stretched to
    fit the distance.
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    length = math.hypot(*d)
    if length < 1e-6:
        return np.array([p0, p1])
    u = d / length
    n = np.array([-u[1], u[0]])
    lead = min(lead, length / 4.0)
    body = length - 2.0 * lead
    k = 2 * coils
    s = lead + body * (np.arange(k) + 0.5) / k
    side = np.where(np.arange(k) % 2 == 0, 1.0, -1.0) * width
    zig = p0 + s[:, None] * u + side[:, None] * n
    return np.vstack([p0, p0 + lead * u, zig, p1 - lead * u, p1])


def _nice_spacing(scale: float, min_px: float = 45.0) -> float:
    for s in (0.01, 0.02, 0.05, 0.1, 0.2, 0.25, 0.5, 1.0, 2.0, 5.0, 10.0):
        if s * scale >= min_px:
            return s
    return 20.0


def draw_grid(surface, view: View, font=None) -> None:
    """Background, a metric grid and the world axes."""
    left, top, width, height = view.viewport
    surface.fill(BG, pygame.Rect(left, top, width, height))
    x0, y0, x1, y1 = view.world_bounds()
    minor = _nice_spacing(view.scale, 28.0)
    major = _nice_spacing(view.scale, 110.0)
    for spacing, colour in ((minor, GRID_MINOR), (major, GRID_MAJOR)):
        for gx in np.arange(math.floor(x0 / spacing) * spacing, x1 + spacing, spacing):
            sx = view.screen_from_world([gx, 0.0])[0]
            pygame.draw.line(surface, colour, (sx, top), (sx, top + height))
        for gy in np.arange(math.floor(y0 / spacing) * spacing, y1 + spacing, spacing):
            sy = view.screen_from_world([0.0, gy])[1]
            pygame.draw.line(surface, colour, (left, sy), (left + width, sy))
    ox, oy = view.screen_from_world([0.0, 0.0])
    if left <= ox < left + width:
        pygame.draw.line(surface, AXIS, (ox, top), (ox, top + height))
    if top <= oy < top + height:
        pygame.draw.line(surface, AXIS, (left, oy), (left + width, oy))
    if font is not None:
        for gx in np.arange(math.floor(x0 / major) * major, x1 + major, major):
            sx, _ = view.screen_from_world([gx, 0.0])
            if abs(gx) < 1e-9 or sx > left + width - 40:
                continue
            label = font.render(f"{gx + 0.0:g}", True, GRID_TEXT)
            ly = min(max(oy + 3, top + 2), top + height - label.get_height() - 2)
            surface.blit(label, (sx + 3, ly))
        for gy in np.arange(math.floor(y0 / major) * major, y1 + major, major):
            _, sy = view.screen_from_world([0.0, gy])
            if abs(gy) < 1e-9 or sy > top + height - 20:
                continue
            label = font.render(f"{gy + 0.0:g}", True, GRID_TEXT)
            lx = min(max(ox + 4, left + 2), left + width - label.get_width() - 2)
            surface.blit(label, (lx, sy + 2))
        unit = font.render("m", True, GRID_TEXT)
        surface.blit(unit, (left + width - unit.get_width() - 8, min(max(oy + 3, top + 2), top + height - 20)))


def draw_base(surface, view: View, base) -> None:
    """The shoulder mount: a plate with hatching under the base joint."""
    bx, by = view.screen_from_world(base)
    w = 26
    plate = pygame.Rect(int(bx - w), int(by + 9), 2 * w, 5)
    pygame.draw.rect(surface, BASE, plate, border_radius=2)
    for i in range(-w, w, 7):
        pygame.draw.aaline(surface, BASE, (bx + i, by + 14), (bx + i - 6, by + 21))
    tri = [(bx, by), (bx - 13, by + 10), (bx + 13, by + 10)]
    pygame.draw.polygon(surface, BASE, tri)
    pygame.draw.aalines(surface, BASE, True, tri)


def draw_arm(surface, view: View, arm, q, passive: int | None = None) -> None:
    """The two links, the joints and the end effector at joint angles ``q``.

    With ``passive`` (a joint's index) that joint is drawn as a bare bearing (a hollow ring, no
    motor) and the other joint gets a motor housing (a square behind its disc).
    """
    pts = view.screen_from_world(arm.joint_positions(np.asarray(q, float)))
    w = max(6.0, min(16.0, view.scale * 0.045))
    if passive is not None:
        c = pts[1 - passive]
        h = w * (1.25 if passive == 1 else 1.05)
        pygame.draw.rect(surface, MOTOR, pygame.Rect(int(c[0] - h), int(c[1] - h), int(2 * h), int(2 * h)),
                         border_radius=3)
    thick_line(surface, LINK1, pts[0], pts[1], w)
    thick_line(surface, LINK2, pts[1], pts[2], w * 0.8)
    for i, (p, r) in enumerate(((pts[0], w * 0.75), (pts[1], w * 0.62))):
        if i == passive:
            disc(surface, BG, p, r * 1.1)
            ring(surface, PASSIVE, p, r * 1.1, 2)
            ring(surface, PASSIVE, p, r * 0.55, 1)
            disc(surface, PASSIVE, p, 2.0)
        else:
            disc(surface, JOINT, p, r)
            disc(surface, JOINT_CORE, p, r * 0.45)
    disc(surface, EE, pts[2], w * 0.5)


def draw_goal_line(surface, view: View, y: float, font=None) -> None:
    """The swing-up goal line: a dashed horizontal line at world height ``y`` (m) across the viewport."""
    left, _top, width, _h = view.viewport
    sy = float(view.screen_from_world((0.0, y))[1])
    draw_dashed(surface, GOAL_LINE, (left, sy), (left + width, sy), 10, 6)
    if font is not None:
        label = font.render("0.9 (l1 + l2)", True, GOAL_LINE)
        surface.blit(label, (left + width - label.get_width() - 8, sy - label.get_height() - 3))


def draw_energy_bar(surface, view: View, e: float, e_up: float, font=None) -> None:
    """A vertical bar of the energy ``e`` (J) against the upright energy ``e_up`` (J), at the viewport's right."""
    left, top, width, height = view.viewport
    bar_h = min(220.0, 0.45 * height)
    x, y1 = left + width - 34, top + height - 30          # bottom of the bar (e = 0)
    full = bar_h / 1.25                                  # e_up's height: the bar reaches 1.25 e_up
    pygame.draw.rect(surface, GRID_MAJOR, pygame.Rect(int(x), int(y1 - bar_h), 14, int(bar_h)), 1)
    frac = max(0.0, min(1.25, e / e_up if e_up > 0 else 0.0))
    colour = GOAL_LINE if abs(frac - 1.0) < 0.05 else EE
    fill = int(round(frac * full))
    if fill > 0:
        pygame.draw.rect(surface, colour, pygame.Rect(int(x) + 2, int(y1 - fill), 10, fill))
    ym = int(y1 - full)
    pygame.draw.line(surface, GOAL_LINE, (int(x) - 5, ym), (int(x) + 19, ym), 2)
    if font is not None:
        for text, yy in (("E", y1 + 4), ("E_up", ym - 16)):
            label = font.render(text, True, GRID_TEXT)
            surface.blit(label, (int(x) + 7 - label.get_width() // 2 if text == "E" else int(x) - label.get_width()
                                 + 10, int(yy)))


GHOST = (150, 200, 255, 110)   # the compare ghost: twolink's own controller, translucent
_GHOST_LAYER: dict = {}


def draw_ghost_arm(surface, view: View, arm, q) -> None:
    """A translucent arm at ``q`` (the compare ghost), drawn through a cached transparent layer."""
    size = surface.get_size()
    layer = _GHOST_LAYER.get(size)
    if layer is None:
        _GHOST_LAYER.clear()
        layer = _GHOST_LAYER[size] = pygame.Surface(size, pygame.SRCALPHA)
    pts = view.screen_from_world(arm.joint_positions(np.asarray(q, float)))
    w = max(6.0, min(16.0, view.scale * 0.045))
    box = pygame.Rect(np.min(pts[:, 0]) - 2 * w, np.min(pts[:, 1]) - 2 * w, np.ptp(pts[:, 0]) + 4 * w,
                      np.ptp(pts[:, 1]) + 4 * w).clip(layer.get_rect())
    layer.fill((0, 0, 0, 0), box)
    for a, b, width in ((pts[0], pts[1], w), (pts[1], pts[2], w * 0.8)):
        pygame.draw.line(layer, GHOST, a, b, max(int(width), 1))
    for p, r in ((pts[1], w * 0.6), (pts[2], w * 0.5)):
        pygame.draw.circle(layer, GHOST, p, max(r, 1.0))
    surface.blit(layer, box.topleft, box)


def draw_ellipse(surface, view: View, arm, q) -> None:
    """The velocity (manipulability) ellipse at the end effector, for a unit joint-rate norm.

    Drawn at 0.25 s of motion, so its size in metres is a quarter of the
    speed (m/s) reachable with 1 rad/s of joint-rate norm.
    """
    axes, dirs = arm.velocity_ellipse(np.asarray(q, float))
    centre = arm.fk(np.asarray(q, float))
    a = np.linspace(0.0, 2.0 * np.pi, 73)
    local = 0.25 * (np.cos(a)[:, None] * axes[0] * dirs[:, 0] + np.sin(a)[:, None] * axes[1] * dirs[:, 1])
    polyline(surface, ELLIPSE, view.screen_from_world(centre + local), closed=True)


def draw_crosshair(surface, colour, p, r: float = 8.0) -> None:
    x, y = p
    ring(surface, colour, p, r * 0.7)
    pygame.draw.aaline(surface, colour, (x - r, y), (x - r * 0.35, y))
    pygame.draw.aaline(surface, colour, (x + r * 0.35, y), (x + r, y))
    pygame.draw.aaline(surface, colour, (x, y - r), (x, y - r * 0.35))
    pygame.draw.aaline(surface, colour, (x, y + r * 0.35), (x, y + r))


def draw_dashed(surface, colour, p0, p1, dash: float = 8.0, gap: float = 6.0) -> None:
    """A dashed line from ``p0`` (where a dash starts) to ``p1`` (px); only its visible part is drawn."""
    clipped = clip_segment(p0, p1, _clip_box(surface))
    if clipped is None:
        return
    (x0, y0), (x1, y1), t0, t1 = clipped
    full = math.hypot(float(p1[0]) - float(p0[0]), float(p1[1]) - float(p0[1]))
    length = math.hypot(x1 - x0, y1 - y0)
    if full < 1.0 or length <= 0.0 or not math.isfinite(full):
        return
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    # Keep the dash pattern where it would be on the whole line: the visible part starts t0 * full along it.
    s = -math.fmod(t0 * full, dash + gap)
    while s < length:
        a, e = max(s, 0.0), min(s + dash, length)
        if e > a:
            pygame.draw.aaline(surface, colour, (x0 + ux * a, y0 + uy * a), (x0 + ux * e, y0 + uy * e))
        s += dash + gap


def draw_wall(surface, view: View, a, b, base) -> None:
    """A wall segment with hatching on the side away from the arm's ``base``."""
    pa, pb = view.screen_from_world(a), view.screen_from_world(b)
    clipped = clip_segment(pa, pb, _clip_box(surface))
    if clipped is None:
        return
    (x0, y0), (x1, y1), t0, t1 = clipped
    full = math.hypot(*(pb - pa))
    length = math.hypot(x1 - x0, y1 - y0)
    if full < 1.0 or not math.isfinite(full):
        return
    u = (pb - pa) / full
    n = np.array([-u[1], u[0]])
    bs = view.screen_from_world(base)
    if (bs[0] - x0) * n[0] + (bs[1] - y0) * n[1] > 0:
        n = -n
    # Hatches every 10 px from 6 px after A, over the visible part only.
    first = (6.0 - t0 * full) % 10.0 if t0 > 0.0 else 6.0
    for s in np.arange(first, length, 10.0):
        p = np.array([x0, y0]) + u * s
        pygame.draw.aaline(surface, WALL_HATCH, _pt(p), _pt(p + 9 * n - 5 * u))
    thick_line(surface, WALL, pa, pb, 5)


class GridLayer:
    """Caches the background grid for a view (redrawn only when the view changes)."""

    def __init__(self):
        self._key = None
        self._surface = None

    def blit(self, surface, view: View, font=None) -> None:
        key = (view.viewport, view.scale, view.centre, surface.get_size())
        if key != self._key:
            layer = pygame.Surface(surface.get_size())
            draw_grid(layer, view, font)
            self._surface, self._key = layer, key
        left, top, width, height = view.viewport
        surface.blit(self._surface, (left, top), pygame.Rect(left, top, width, height))


class BackgroundLayer:
    """Caches everything drawn under the moving parts of a frame, as one surface.

    That is the grid, the workspace points and boundary, the reach annulus
    and the wall: all of it comes before the first moving part in the
    drawing order, so the cached picture is the same as drawing it afresh.
    It is redrawn only when the view, the window, the wall, the base or the
    scene's point and boundary arrays (compared by identity) change.
    """

    def __init__(self):
        self._key = None
        self._objs = (None, None)
        self._surface = None
        self.points_layer = PointLayer()

    def blit(self, surface, view: View, snap, settings, font=None) -> None:
        arm = snap.arm
        wall = None if snap.wall is None else tuple(float(v) for p in snap.wall for v in p)
        annulus = arm.reach if settings.boundary and not snap.boundary else None
        key = (view.viewport, view.scale, view.centre, surface.get_size(), surface.get_bitsize(), font, wall,
               tuple(arm.base), annulus)
        points, boundary = snap.points, snap.boundary
        if (self._surface is None or key != self._key or points is not self._objs[0]
                or boundary is not self._objs[1]):
            layer = pygame.Surface(surface.get_size(), 0, surface)
            layer.set_clip(pygame.Rect(view.viewport))
            draw_grid(layer, view, font)
            _draw_static(layer, view, snap, settings, self.points_layer)
            self._surface, self._key, self._objs = layer, key, (points, boundary)
        left, top, width, height = view.viewport
        surface.blit(self._surface, (left, top), pygame.Rect(left, top, width, height))


class PointLayer:
    """Caches the workspace scatter on its own surface (thousands of dots), cropped to the dots."""

    def __init__(self):
        self._key = None
        self._surface = None
        self._offset = (0, 0)

    def blit(self, surface, view: View, points) -> None:
        key = (id(points), len(points), view.viewport, view.scale, view.centre, surface.get_size())
        if key != self._key:
            self._key = key
            self._surface = None
            px = np.round(view.screen_from_world(points)).astype(int)
            w, h = surface.get_size()
            ok = (px[:, 0] >= 0) & (px[:, 0] < w - 1) & (px[:, 1] >= 0) & (px[:, 1] < h - 1)
            px = px[ok]
            if len(px):
                x0, y0 = px.min(axis=0)
                x1, y1 = px.max(axis=0) + 2
                layer = pygame.Surface((int(x1 - x0), int(y1 - y0)), pygame.SRCALPHA)
                local = px - (x0, y0)
                arr = pygame.surfarray.pixels3d(layer)
                alpha = pygame.surfarray.pixels_alpha(layer)
                for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
                    arr[local[:, 0] + dx, local[:, 1] + dy] = WORKSPACE_PTS
                    alpha[local[:, 0] + dx, local[:, 1] + dy] = 200
                del arr, alpha
                self._surface, self._offset = layer, (int(x0), int(y0))
        if self._surface is not None:
            surface.blit(self._surface, self._offset)


def _draw_static(surface, view: View, snap, settings, points_layer: PointLayer | None = None) -> None:
    """The parts of a frame under every moving part: workspace points and boundary, annulus, wall."""
    arm = snap.arm
    if snap.points is not None and len(snap.points):
        (points_layer or PointLayer()).blit(surface, view, snap.points)
    if snap.boundary:
        for line in snap.boundary:
            polyline(surface, BOUNDARY, view.screen_from_world(line), width=2)
    elif settings.boundary:
        lo, hi = arm.reach
        c = view.screen_from_world(arm.base)
        for r in (lo, hi):
            if r > 0:
                ring(surface, ANNULUS, c, view.px_from_m(r))
    if snap.wall is not None:
        draw_wall(surface, view, *snap.wall, arm.base)


def draw_frame(surface, view: View, snap, settings, font=None, points_layer: PointLayer | None = None,
               grid_layer: GridLayer | None = None, background: BackgroundLayer | None = None) -> None:
    """Draw one frame of a scene (everything inside the view's viewport).

    Parameters
    ----------
    surface : pygame.Surface
        Target surface.
    view : View
        World/screen map.
    snap : Frame
        What the scene shows now (:meth:`Scene.snapshot`).
    settings : Settings
        For the display toggles (trail, ellipse, boundary).
    font : pygame.font.Font, optional
        Small font for grid labels.
    points_layer : PointLayer, optional
        Cache for the workspace scatter.
    grid_layer : GridLayer, optional
        Cache for the background grid.
    background : BackgroundLayer, optional
        Cache for grid, points, boundary, annulus and wall together (used
        instead of ``points_layer`` and ``grid_layer`` when given).
    """
    left, top, width, height = view.viewport
    clip = surface.get_clip()
    surface.set_clip(pygame.Rect(left, top, width, height))
    try:
        if background is not None:
            background.blit(surface, view, snap, settings, font)
        else:
            if grid_layer is not None:
                grid_layer.blit(surface, view, font)
            else:
                draw_grid(surface, view, font)
            _draw_static(surface, view, snap, settings, points_layer)
        arm = snap.arm
        for p in snap.wall_points:
            disc(surface, WALL, view.screen_from_world(p), 4)
        if snap.wall_preview is not None:
            a, c = (view.screen_from_world(p) for p in snap.wall_preview)
            draw_dashed(surface, PREVIEW, a, c)
        if snap.trail is not None and len(snap.trail) > 1:
            _draw_trail(surface, view.screen_from_world(snap.trail))
        if snap.spring is not None:
            rest, ee = (view.screen_from_world(p) for p in snap.spring)
            polyline(surface, SPRING, zigzag(rest, ee), width=2)
        if snap.rest is not None:
            r = view.screen_from_world(snap.rest)
            disc(surface, REST, r, 5)
            ring(surface, REST, r, 10)
        if snap.line_y is not None:
            draw_goal_line(surface, view, snap.line_y, font)
        draw_base(surface, view, arm.base)
        if snap.ghost_q is not None:
            draw_ghost_arm(surface, view, arm, snap.ghost_q)
        draw_arm(surface, view, arm, snap.q, snap.passive)
        if snap.energy_level is not None:
            draw_energy_bar(surface, view, *snap.energy_level, font)
        if settings.ellipse:
            draw_ellipse(surface, view, arm, snap.q)
        if snap.target is not None and snap.draw_target:
            draw_crosshair(surface, TARGET, view.screen_from_world(snap.target), 9)
        if snap.projected is not None:
            pp = view.screen_from_world(snap.projected)
            ring(surface, PROJECTED, pp, 6)
        if snap.contact_point is not None:
            disc(surface, PROJECTED, view.screen_from_world(snap.contact_point), 4)
        if snap.arrow is not None:
            start, force = snap.arrow
            fn = float(np.hypot(*force))
            if fn > 1e-9:
                length = min(ARROW_MAX_PX, ARROW_PX_PER_N * fn) if fn > 0 else 0.0
                s = view.screen_from_world(start)
                d = np.array([force[0], -force[1]]) / fn  # world y-up -> screen y-down
                arrow(surface, s, s + d * max(length, 24.0))
        if snap.reach_line is not None:
            c, r = (view.screen_from_world(p) for p in snap.reach_line)
            draw_dashed(surface, REACH_LINE, c, r, 6, 4)
            disc(surface, REACH_LINE, r, 3)
        if snap.cursor is not None:
            ring(surface, CURSOR, view.screen_from_world(snap.cursor), 7 if not snap.grabbed else 10)
    finally:
        surface.set_clip(clip)


def _trail_colours(n: int) -> list:
    """Colour of each trail segment, fading from the background (oldest) to 80 % of TRAIL."""
    cols = _TRAIL_COLOURS.get(n)
    if cols is None:
        cols = [tuple(int(BG[c] + (TRAIL[c] - BG[c]) * (i / n) * 0.8) for c in range(3)) for i in range(n)]
        _TRAIL_COLOURS[n] = cols
    return cols


_TRAIL_COLOURS: dict = {}


def _draw_trail(surface, pts) -> None:
    pts = np.asarray(pts, float)
    n = len(pts)
    cols = _trail_colours(n)
    # A zero-length aaline sets one pixel to its colour outright, so in a run of segments that are all
    # the same single point (an arm at rest) only the last one shows: the others are skipped.
    point = np.all(pts[1:] == pts[:-1], axis=1)
    hidden = np.zeros(n - 1, dtype=bool)
    hidden[:-1] = point[:-1] & point[1:]
    pts = pts.tolist()
    aaline = pygame.draw.aaline
    for i in np.flatnonzero(~hidden).tolist():
        aaline(surface, cols[i + 1], pts[i], pts[i + 1])
