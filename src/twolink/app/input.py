"""Input routing: pygame events, scripted events, keys and the panel's widgets, each to its handler.

Keys go through the one table of :mod:`.keys` (:data:`~.keys.KEY_BY_NAME`,
each key's ``handler(lab, key, shift)``). The panel's widgets are the
callable actions below: the panel (:class:`twolink.app.hud.Panel`) records
one per widget as it draws, and a click calls it. Pointer positions reach
the scenes in world coordinates, pulled back inside :data:`WORLD_LIMIT`.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .keys import KEY_BY_NAME, KEY_BY_TOGGLE
from .messages import guarded, one_line

WORLD_LIMIT = 1e9   # m: pointer positions beyond this (only a script can give them) are pulled back along their ray


# ------------------------------------------------------------------ the panel's widgets
@dataclasses.dataclass(frozen=True)
class SceneTab:
    """A scene's tab: shows that scene."""

    name: str

    def __call__(self, lab, shift: bool = False) -> None:
        lab.switch(self.name)


@dataclasses.dataclass(frozen=True)
class SelectRow:
    """A parameter row: selects it (the wheel over it then changes it)."""

    index: int

    def __call__(self, lab, shift: bool = False) -> None:
        lab.panel.selected = self.index

    def wheel(self, lab, direction: int, shift: bool = False) -> None:
        self(lab)
        _nudge_selected(lab, direction, shift)


@dataclasses.dataclass(frozen=True)
class NudgeButton:
    """A row's - or + button: one step of its parameter."""

    name: str
    index: int | None
    direction: int

    def __call__(self, lab, shift: bool = False) -> None:
        lab.nudge(self.name, self.index, self.direction, shift)

    def wheel(self, lab, direction: int, shift: bool = False) -> None:
        _nudge_selected(lab, direction, shift)


@dataclasses.dataclass(frozen=True)
class ToggleBox:
    """A checkbox of the "Show" list: does what its key does."""

    attr: str

    def __call__(self, lab, shift: bool = False) -> None:
        lab.press(KEY_BY_TOGGLE[self.attr].names[0])


def _nudge_selected(lab, direction: int, shift: bool) -> None:
    name, index = lab.panel.selected_row(lab.settings.scene, lab.settings)
    lab.nudge(name, index, 1 if direction > 0 else -1, shift)


# ------------------------------------------------------------------ the router
class InputRouter:
    """Turns the window's events, a script's events and key names into lab actions.

    Parameters
    ----------
    lab : Lab
        The lab whose parts the actions call.
    """

    def __init__(self, lab):
        self.lab = lab
        self.shift = False
        self.events_handled = 0

    # ------------------------------------------------------------ pointer and keys
    def world_point(self, p_world, what: str):
        """A pointer position as a (2,) array, pulled back inside :data:`WORLD_LIMIT` (with a message).

        None (with a message) if it is not finite.
        """
        ctx = self.lab.ctx
        p = np.array(p_world, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            ctx.message(f"{what}: the point must be finite, got ({p[0]:g}, {p[1]:g}); ignored")
            return None
        big = float(np.max(np.abs(p)))
        if big > WORLD_LIMIT:
            q = p * (WORLD_LIMIT / big)
            ctx.message(f"{what}: ({p[0]:g}, {p[1]:g}) m is beyond the lab's world (|x|, |y| <= "
                        f"{WORLD_LIMIT:g} m); taken as ({q[0]:g}, {q[1]:g}) m, in the same direction")
            p = q
        return p

    def move(self, p_world) -> None:
        """The cursor moved to a world point."""
        p = self.world_point(p_world, "move")
        if p is None:
            return
        lab = self.lab
        lab.switcher.cursor_world = p
        guarded(lab.ctx, lab.scene.on_move, p.copy())

    def click(self, p_world, button: int = 1) -> None:
        """A mouse click at a world point (button 1 left, 3 right)."""
        p = self.world_point(p_world, "right click" if button == 3 else "click")
        if p is None:
            return
        lab = self.lab
        lab.switcher.cursor_world = p
        guarded(lab.ctx, lab.scene.on_right_click if button == 3 else lab.scene.on_click, p.copy())

    def press(self, key: str, shift: bool = False) -> None:
        """A key by its pygame name: its handler in the key table, if it has one."""
        binding = KEY_BY_NAME.get(key)
        if binding is not None:
            binding.handler(self.lab, key, shift)

    def panel_click(self, pos, button: int = 1) -> bool:
        """A click inside the panel; returns whether it hit a widget."""
        action = self.lab.panel.hit(pos)
        if action is None:
            return False
        action(self.lab, self.shift)
        return True

    # ------------------------------------------------------------ event sources
    def handle_pygame_event(self, ev) -> None:
        """Translate one pygame event into lab actions."""
        lab = self.lab
        pg = lab.pygame
        window = lab.window
        if ev.type == pg.QUIT:
            lab.running = False
        elif ev.type == pg.VIDEORESIZE:
            window.adopt_size()
        elif ev.type == pg.MOUSEMOTION:
            if not window.in_panel(ev.pos):
                self.move(window.world_from_screen(ev.pos))
        elif ev.type == pg.MOUSEBUTTONDOWN and ev.button in (1, 3):
            if window.in_panel(ev.pos):
                self.panel_click(ev.pos, ev.button)
            elif not lab.help:
                self.click(window.world_from_screen(ev.pos), ev.button)
            else:
                lab.help = False
        elif ev.type == pg.MOUSEWHEEL:
            action = lab.panel.hit(pg.mouse.get_pos())
            wheel = getattr(action, "wheel", None)   # rows and their buttons take the wheel
            if wheel is not None:
                wheel(lab, 1 if ev.y > 0 else -1, self.shift)
        elif ev.type == pg.KEYDOWN:
            self.shift = bool(ev.mod & pg.KMOD_SHIFT)
            self.press(pg.key.name(ev.key), self.shift)
        elif ev.type == pg.KEYUP:
            self.shift = bool(ev.mod & pg.KMOD_SHIFT)
        else:
            return
        self.events_handled += 1

    def handle_script_event(self, ev) -> None:
        """Apply one :class:`~twolink.app.script.Event`."""
        lab = self.lab
        if ev.action == "move":
            self.move(ev.value)
        elif ev.action == "click":
            self.click(ev.value, 1)
        elif ev.action == "right_click":
            self.click(ev.value, 3)
        elif ev.action == "key":
            self.press(ev.value)
        elif ev.action == "set":
            lab.apply_set(ev.value)
        elif ev.action == "controller":
            try:
                lab.load_controller(ev.value)
            except ValueError as exc:
                lab.ctx.message(f"controller not loaded: {one_line(exc)}")
        self.events_handled += 1
