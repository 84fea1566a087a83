"""Heads-up display: readouts, the parameter panel with its widgets, help and messages.

The panel on the right lists the live parameters of the current scene with
their units. Each row can be selected with the arrow keys and changed with
Left/Right (Shift for bigger steps), its - and + buttons, or the mouse wheel.
"""

from __future__ import annotations

import math

import numpy as np
import pygame

from ..angles import deg_from_rad
from .input import NudgeButton, SceneTab, SelectRow, ToggleBox
from .keys import HELP_ROWS, TOGGLE_KEYS
from .scenes import SCENE_CLASSES
from .settings import COMMON_ROWS, PARAM_BY_NAME, SCENES, USER_PREFIX, USER_SCENES

PANEL_W = 310
READOUT_W = 330   # typical width of the readout box (px), kept clear by the view when possible
TEXT = (222, 228, 238)
DIM = (140, 150, 170)
ACCENT = (255, 196, 80)
GOOD = (110, 220, 140)
BAD = (255, 120, 110)
PANEL_BG = (28, 33, 44)
ROW_SEL = (46, 56, 76)
BUTTON = (58, 68, 90)
BUTTON_HI = (82, 96, 128)
BOX_BG = (14, 17, 24, 200)

# Each scene's own panel rows (its class's panel_rows), above your controller's and the common ones.
SCENE_ROWS = {name: list(cls.panel_rows) for name, cls in SCENE_CLASSES.items()}
# (Settings attribute, key label, checkbox text) of the panel's "Show" list
TOGGLES = [(key.toggle.attr, key.label, key.toggle.panel) for key in TOGGLE_KEYS]

# What the mouse does in each scene, listed under the keys in the help overlay.
SCENE_HINTS = [(name if i == 0 else "", line) for name, cls in SCENE_CLASSES.items()
               for i, line in enumerate(cls.hint)]
HELP = [*HELP_ROWS, ("", ""), *SCENE_HINTS]


# Rendered text by (font, text, colour): most lines on screen do not change from frame to frame. The
# key holds the font object itself, so a font freed after a resize cannot alias a new one.
_TEXT: dict = {}
_SIZE: dict = {}
_WRAP: dict = {}
_BOXES: dict = {}
_CACHE_MAX = 400


def render_text(font, string: str, colour):
    """``font.render(string, True, colour)``, cached; the surface is shared, only blit it."""
    key = (font, string, colour)
    surf = _TEXT.get(key)
    if surf is None:
        if len(_TEXT) >= _CACHE_MAX:
            _TEXT.clear()
        surf = _TEXT[key] = font.render(string, True, colour)
    return surf


def text_size(font, string: str) -> tuple[int, int]:
    """``font.size(string)``, cached."""
    key = (font, string)
    size = _SIZE.get(key)
    if size is None:
        if len(_SIZE) >= _CACHE_MAX:
            _SIZE.clear()
        size = _SIZE[key] = font.size(string)
    return size


def _box(width: int, height: int, colour) -> pygame.Surface:
    """A translucent filled rectangle (SRCALPHA), cached by size and colour; only blit it."""
    key = (width, height, colour)
    box = _BOXES.get(key)
    if box is None:
        if len(_BOXES) >= 64:
            _BOXES.clear()
        box = _BOXES[key] = pygame.Surface((width, height), pygame.SRCALPHA)
        box.fill(colour)
    return box


def row_label(name: str, index) -> str:
    if name.startswith(USER_PREFIX):
        return f"yours: {name[len(USER_PREFIX):]}"
    p = PARAM_BY_NAME[name]
    if index is None:
        return p.label
    suffix = ("min", "max") if p.kind == "span" else ("x", "y")
    return f"{p.label} {suffix[index]}"


class Fonts:
    """The three fonts the HUD uses (DejaVu if present, pygame's default otherwise)."""

    def __init__(self, scale: float = 1.0):
        pygame.font.init()
        self.scale = scale
        self.small = pygame.font.SysFont("dejavusans,freesans,arial", max(int(12 * scale), 9))
        self.normal = pygame.font.SysFont("dejavusans,freesans,arial", max(int(14 * scale), 10))
        self.mono = pygame.font.SysFont("dejavusansmono,freemono,monospace", max(int(13 * scale), 9))
        self.title = pygame.font.SysFont("dejavusans,freesans,arial", max(int(17 * scale), 11), bold=True)


class Panel:
    """The parameter panel: rows, hit regions and drawing (cached until something changes)."""

    def __init__(self):
        self.selected = 0
        self.regions: list = []   # (pygame.Rect, action) of each widget drawn
        self._key = None
        self._surface = None

    @staticmethod
    def user_rows(scene: str, settings=None) -> list[tuple[str, None]]:
        """Rows of your controller's PARAMS (after the scene's own, in follow, wall and spring)."""
        if settings is None or scene not in USER_SCENES:
            return []
        return [(p.name, None) for p in settings.user_rows]

    @classmethod
    def rows(cls, scene: str, settings=None) -> list[tuple[str, int | None]]:
        return SCENE_ROWS[scene] + cls.user_rows(scene, settings) + list(COMMON_ROWS)

    def selected_row(self, scene: str, settings=None):
        rows = self.rows(scene, settings)
        self.selected %= len(rows)
        return rows[self.selected]

    def move_selection(self, scene: str, direction: int, settings=None) -> None:
        self.selected = (self.selected + direction) % len(self.rows(scene, settings))

    def hit(self, pos):
        """The widget's action under a position (a callable of :mod:`twolink.app.input`), or None."""
        for rect, action in self.regions:
            if rect.collidepoint(pos):
                return action
        return None

    def draw(self, surface, rect: pygame.Rect, fonts: Fonts, settings, scene: str, paused: bool) -> None:
        # The settings hold only immutable values, so a shallow tuple of them is a safe key.
        key = (tuple(rect), tuple(vars(settings).values()), scene, paused, self.selected, fonts,
               surface.get_size(), surface.get_bitsize())
        if key != self._key:
            layer = pygame.Surface(surface.get_size(), 0, surface)
            self._draw(layer, rect, fonts, settings, scene, paused)
            self._surface, self._key = layer, key
        surface.blit(self._surface, rect.topleft, rect)

    def _draw(self, surface, rect: pygame.Rect, fonts: Fonts, settings, scene: str, paused: bool) -> None:
        self.regions = []
        surface.fill(PANEL_BG, rect)
        pygame.draw.line(surface, (50, 58, 76), rect.topleft, rect.bottomleft)
        x0, y = rect.left + 12, rect.top + 10
        # Scene tabs
        per_row = len(SCENES) if len(SCENES) <= 4 else (len(SCENES) + 1) // 2   # (more than 4: two rows)
        tab_w = (rect.width - 24) // per_row
        for i, name in enumerate(SCENES):
            r = pygame.Rect(x0 + (i % per_row) * tab_w, y + (i // per_row) * 30, tab_w - 4, 26)
            active = name == scene
            pygame.draw.rect(surface, BUTTON_HI if active else BUTTON, r, border_radius=5)
            label = fonts.small.render(f"{i + 1} {name}", True, ACCENT if active else TEXT)
            surface.blit(label, label.get_rect(center=r.center))
            self.regions.append((r, SceneTab(name)))
        y += 36 + 30 * ((len(SCENES) - 1) // per_row)
        title = fonts.title.render("Parameters", True, TEXT)
        surface.blit(title, (x0, y))
        hint = fonts.small.render("arrow keys, - +, wheel", True, DIM)
        surface.blit(hint, (rect.right - hint.get_width() - 12, y + 5))
        y += 28
        rows = self.rows(scene, settings)
        self.selected %= len(rows)
        row_h = max(20, int(round(25 * fonts.scale)))
        breaks = {len(SCENE_ROWS[scene]), len(SCENE_ROWS[scene]) + len(self.user_rows(scene, settings))}
        for i, (name, index) in enumerate(rows):
            if i in breaks:
                y += 6
                pygame.draw.line(surface, (50, 58, 76), (x0, y - 3), (rect.right - 12, y - 3))
            r = pygame.Rect(rect.left + 6, y, rect.width - 12, row_h - 2)
            if i == self.selected:
                pygame.draw.rect(surface, ROW_SEL, r, border_radius=4)
            self.regions.append((pygame.Rect(r.left, r.top, r.width - 60, r.height), SelectRow(i)))
            enabled = _row_enabled(settings, scene, name)
            colour = TEXT if enabled else DIM
            surface.blit(fonts.normal.render(row_label(name, index), True, colour), (x0, y + 3))
            value = settings.format(name, index)
            vs = fonts.mono.render(value, True, ACCENT if i == self.selected else colour)
            surface.blit(vs, (r.right - 62 - vs.get_width(), y + 4))
            for j, (sym, direction) in enumerate((("-", -1), ("+", 1))):
                b = pygame.Rect(r.right - 54 + j * 27, y + 2, 24, row_h - 6)
                pygame.draw.rect(surface, BUTTON, b, border_radius=4)
                s = fonts.normal.render(sym, True, TEXT)
                surface.blit(s, s.get_rect(center=b.center))
                self.regions.append((b, NudgeButton(name, index, direction)))
            y += row_h
        y += 10
        surface.blit(fonts.title.render("Show", True, TEXT), (x0, y))
        y += 26
        for attr, key, label in TOGGLES:
            r = pygame.Rect(x0, y, rect.width - 24, 22)
            box = pygame.Rect(x0, y + 3, 15, 15)
            on = bool(getattr(settings, attr))
            pygame.draw.rect(surface, BUTTON, box, border_radius=3)
            if on:
                pygame.draw.rect(surface, GOOD, box.inflate(-6, -6), border_radius=2)
            surface.blit(fonts.normal.render(f"{label}", True, TEXT), (x0 + 24, y + 2))
            k = fonts.small.render(key, True, DIM)
            surface.blit(k, (r.right - k.get_width(), y + 4))
            self.regions.append((r, ToggleBox(attr)))
            y += 23
        y += 8
        if y < rect.bottom - 40:
            state = "PAUSED (Space)" if paused else "running"
            s = fonts.normal.render(state, True, BAD if paused else GOOD)
            surface.blit(s, (x0, rect.bottom - 50))
            h = fonts.small.render("H: help    S: screenshot    P: figure    Q: quit", True, DIM)
            surface.blit(h, (x0, rect.bottom - 26))


def _row_enabled(settings, scene: str, name: str) -> bool:
    if name.startswith(USER_PREFIX):
        return bool(settings.user)
    return SCENE_CLASSES[scene].row_enabled(settings, name)


def _vec(v, fmt="{:7.3f}") -> str:
    if v is None:
        return "    --"
    v = np.asarray(v, float)
    return "(" + ", ".join(fmt.format(x + 0.0) for x in np.round(v, 3)) + ")"


def readout_lines(snap, fps: float, rtf: float) -> list[tuple[str, tuple]]:
    """Text lines of the readout box, each with its colour."""
    last = _LAST_LINES
    if last[0] is snap and last[1] == fps and last[2] == rtf:
        return last[3]
    lines = _readout_lines(snap, fps, rtf)
    last[:] = [snap, fps, rtf, lines]   # the app asks twice per frame (box size, then drawing)
    return lines


_LAST_LINES: list = [None, None, None, None]


def _readout_lines(snap, fps: float, rtf: float) -> list[tuple[str, tuple]]:
    q_deg = np.round(deg_from_rad(snap.q), 2) + 0.0
    tau = np.round(np.asarray(snap.torques, float), 3) + 0.0
    k, v = (float(x) for x in snap.energy)
    lines = [
        (f"q1 {q_deg[0]:8.2f} deg    q2 {q_deg[1]:8.2f} deg", TEXT),
        (f"ee      {_vec(snap.ee)} m", TEXT),
        (f"target  {_vec(snap.target)} m", TEXT if snap.target is not None else DIM),
        (f"tau1 {tau[0]:8.3f} N m  tau2 {tau[1]:8.3f} N m", TEXT),
    ]
    if snap.force is not None:
        f = np.round(np.asarray(snap.force, float), 3) + 0.0
        lines.append((f"Fx {f[0]:8.3f} N   Fy {f[1]:8.3f} N", TEXT))
        lines.append((f"{snap.force_label} {math.hypot(*f):8.3f} N", TEXT))
    else:
        lines.append(("Fx       -- N   Fy       -- N", DIM))
    lines.append((f"energy  K {k:7.3f} + V {v:7.3f} = {k + v:7.3f} J", TEXT))
    for label, text in snap.readouts:
        lines.append((f"{label} {text}", TEXT))
    rtf_colour = GOOD if abs(rtf - 1.0) < 0.03 else BAD
    lines.append((f"{fps:5.1f} fps    real-time factor {rtf:5.3f}", rtf_colour))
    return lines


def readout_size(fonts: Fonts, snap, fps: float, rtf: float) -> tuple[int, int]:
    """Width and height (px) of the readout box for ``snap``."""
    lines = readout_lines(snap, fps, rtf)
    mode = f"  ·  {snap.mode}" if snap.mode else ""
    w_title = text_size(fonts.title, f"{snap.scene}{mode}")[0] + text_size(fonts.mono, f"t = {snap.t:.2f} s")[0] + 24
    width = max([w_title] + [text_size(fonts.mono, t)[0] for t, _ in lines]) + 20
    height = 14 + fonts.title.get_linesize() + 6 + len(lines) * (fonts.mono.get_linesize() + 2) + 8
    return width, height


def draw_readouts(surface, origin, fonts: Fonts, snap, fps: float, rtf: float, avoid=()) -> pygame.Rect:
    """The readout box with its top-left corner at ``origin``.

    ``avoid`` lists screen points (the arm's joints, the cursor); when one
    falls under the box it is drawn more transparent so the arm shows through.
    """
    lines = readout_lines(snap, fps, rtf)
    mode = f"  ·  {snap.mode}" if snap.mode else ""
    title = render_text(fonts.title, f"{snap.scene}{mode}", ACCENT)
    tline = render_text(fonts.mono, f"t = {snap.t:.2f} s", DIM)
    rendered = [render_text(fonts.mono, string, colour) for string, colour in lines]
    width = max([title.get_width() + tline.get_width() + 24] + [r.get_width() for r in rendered]) + 20
    height = 14 + title.get_height() + 6 + sum(r.get_height() + 2 for r in rendered) + 8
    rect = pygame.Rect(origin, (width, height))
    covered = any(rect.collidepoint(float(p[0]), float(p[1])) for p in avoid)
    surface.blit(_box(width, height, BOX_BG[:3] + ((110,) if covered else BOX_BG[3:])), origin)
    x, y = origin[0] + 10, origin[1] + 8
    surface.blit(title, (x, y))
    surface.blit(tline, (origin[0] + width - tline.get_width() - 10, y + 3))
    y += title.get_height() + 6
    for r in rendered:
        surface.blit(r, (x, y))
        y += r.get_height() + 2
    return pygame.Rect(origin, (width, height))


def draw_bottom(surface, view_rect: pygame.Rect, fonts: Fonts, instruction: str, messages, now: float) -> None:
    """Instruction bar and recent messages at the bottom of the world view."""
    y = view_rect.bottom - 8
    if instruction:
        lines = _wrap(instruction, fonts.normal, view_rect.width - 40)
        line_h = fonts.normal.get_linesize()
        rendered = [render_text(fonts.normal, t, TEXT) for t in lines]
        w = max(r.get_width() for r in rendered) + 24
        h = line_h * len(lines) + 10
        y -= h
        bar = _box(w, h, BOX_BG)
        x = view_rect.left + (view_rect.width - w) // 2
        surface.blit(bar, (x, y))
        for i, r in enumerate(rendered):
            surface.blit(r, (x + (w - r.get_width()) // 2, y + 5 + i * line_h))
    recent = [(t, m) for t, m in messages if now - t < 5.0][-3:]
    for t, m in reversed(recent):
        y -= 30
        age = now - t
        alpha = 255 if age < 4.0 else int(255 * (5.0 - age))
        lines = _wrap(m, fonts.normal, view_rect.width - 40)
        m = lines[0] + (" ..." if len(lines) > 1 else "")
        s = render_text(fonts.normal, m, ACCENT)
        bar = pygame.Surface((s.get_width() + 20, 25), pygame.SRCALPHA)
        bar.fill((60, 40, 10, min(alpha, 210)))
        bar.blit(s, (10, 4))
        bar.set_alpha(alpha)
        surface.blit(bar, (view_rect.left + (view_rect.width - bar.get_width()) // 2, y))


def _wrap(string: str, font, width: int) -> list[str]:
    """Greedy word wrap of ``string`` into lines at most ``width`` px wide (cached; do not modify)."""
    key = (string, font, width)
    out = _WRAP.get(key)
    if out is None:
        words = string.split()
        lines, cur = [], ""
        for w in words:
            trial = (cur + " " + w).strip()
            if cur and font.size(trial)[0] > width:
                lines.append(cur)
                cur = w
            else:
                cur = trial
        out = lines + [cur] if cur else (lines or [""])
        if len(_WRAP) >= _CACHE_MAX:
            _WRAP.clear()
        _WRAP[key] = out
    return out


def draw_alert(surface, view_rect: pygame.Rect, fonts: Fonts, lines) -> None:
    """A lasting red box at the top right of the world view (your controller failed: what and where)."""
    width = min(640, view_rect.width - 40)
    wrapped = [w for line in lines for w in _wrap(line, fonts.small, width - 20)][:12]
    line_h = fonts.small.get_linesize()
    h = line_h * len(wrapped) + 14
    w = max(text_size(fonts.small, t)[0] for t in wrapped) + 24
    x, y = view_rect.right - w - 12, view_rect.top + 12
    surface.blit(_box(w, h, (90, 20, 20, 225)), (x, y))
    for i, t in enumerate(wrapped):
        surface.blit(render_text(fonts.small, t, (255, 235, 230) if i else BAD), (x + 12, y + 7 + i * line_h))


def draw_help(surface, rect: pygame.Rect, fonts: Fonts) -> None:
    """The help overlay listing every key and control."""
    key_w = max(fonts.mono.size(k)[0] for k, _ in HELP) + 24
    text_w = max(fonts.normal.size(t)[0] for _, t in HELP)
    w = min(rect.width - 20, key_w + text_w + 48)
    h = min(rect.height - 20, 60 + 24 * len(HELP))
    box = pygame.Surface((w, h), pygame.SRCALPHA)
    box.fill((10, 12, 18, 235))
    x, y = rect.left + (rect.width - w) // 2, rect.top + (rect.height - h) // 2
    surface.blit(box, (x, y))
    pygame.draw.rect(surface, (70, 80, 105), pygame.Rect(x, y, w, h), 1, border_radius=6)
    surface.blit(render_text(fonts.title, "twolink lab: keys and controls", ACCENT), (x + 20, y + 14))
    yy = y + 48
    for key, line in HELP:
        surface.blit(render_text(fonts.mono, key, ACCENT), (x + 20, yy))
        surface.blit(render_text(fonts.normal, line, TEXT), (x + 20 + key_w, yy))
        yy += 24
