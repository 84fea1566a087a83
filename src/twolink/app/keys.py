"""The lab's key bindings: one table of callables for the handlers, the help overlay, the panel and scripts.

Each :class:`Key` of :data:`KEYS` names the keys it binds as pygame spells
them (``pygame.key.name()``), how the help overlay writes them, what the
overlay says they do, and the function that handles them,
``handler(lab, key, shift)``. A key that flips a display setting carries a
:class:`Toggle`, which also gives its checkbox in the panel.

:meth:`Lab.press <twolink.app.app.Lab.press>` dispatches through
:data:`KEY_BY_NAME`, the help overlay lists :data:`HELP_ROWS`, the panel's
"Show" list is made of the toggles and a script's ``key`` must be one of
:data:`KEY_NAMES`, so none of them can name a key the others do not know.
The scene keys (1, 2, ...) and the Tab help come from the scene registry.

Plain Python, no pygame: scripts are checked against the table without a display.
The handlers only call the lab's parts (its scene switcher, frame runner,
renderer and so on).
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from .messages import guarded, one_line
from .settings import SCENE_MODES, SCENES, USER_SCENES, scene_list


@dataclasses.dataclass(frozen=True)
class Toggle:
    """A display setting a key switches on and off."""

    attr: str        # the Settings attribute flipped
    panel: str       # its checkbox text in the panel's "Show" list
    message: str     # the name in the "<message>: on|off" message


@dataclasses.dataclass(frozen=True)
class Key:
    """One binding: keys that do the same thing, and how help shows them."""

    names: tuple     # pygame key names, all handled by the same function
    label: str       # how the help overlay (and the panel) writes them
    help: str        # what they do; consecutive keys with the same text share one help line
    handler: Callable  # handler(lab, key_name, shift)
    toggle: Toggle | None = None

    @property
    def action(self) -> str:
        """The handler's name without its leading underscore (``"pause"``, ``"toggle"`` ...)."""
        return self.handler.__name__.lstrip("_")


# ------------------------------------------------------------------ the handlers
def _scene(lab, key: str, shift: bool = False) -> None:
    """1 2 3 ...: switch to that scene."""
    lab.switch(SCENES[int(key) - 1])


def _mode(lab, key: str, shift: bool = False) -> None:
    """Tab: the scene's next mode."""
    guarded(lab.ctx, lab.scene.on_tab)


def _pause(lab, key: str, shift: bool = False) -> None:
    """Space: pause or resume."""
    lab.runner.toggle_pause()


def _reset(lab, key: str, shift: bool = False) -> None:
    """R: reset the scene."""
    guarded(lab.ctx, lab.scene.reset)
    lab.ctx.message(f"{lab.scene.name}: reset")


def _cancel(lab, key: str, shift: bool = False) -> None:
    """Esc: close the help, or else cancel the scene's current interaction."""
    if lab.help:
        lab.help = False
    else:
        guarded(lab.ctx, lab.scene.on_cancel)


def _screenshot(lab, key: str, shift: bool = False) -> None:
    """S: save a screenshot into the save directory."""
    try:
        path = lab.screenshot()
        lab.ctx.message(f"screenshot saved to {path}")
    except (ValueError, OSError) as exc:
        lab.ctx.message(f"no screenshot: {one_line(exc)}")


def _figure(lab, key: str, shift: bool = False) -> None:
    """P: save a figure of the last 10 s into the save directory."""
    try:
        path = lab.figure()
        lab.ctx.message(f"figure of the last 10 s saved to {path}")
    except (ValueError, OSError) as exc:
        lab.ctx.message(f"no figure: {one_line(exc)}")


def _help(lab, key: str, shift: bool = False) -> None:
    """H: show or hide the help overlay."""
    lab.help = not lab.help


def _quit(lab, key: str, shift: bool = False) -> None:
    """Q: quit."""
    lab.running = False


def _toggle(lab, key: str, shift: bool = False) -> None:
    """T E B L: flip the key's display setting."""
    from .switcher import ALL_NAMES

    toggle = KEY_BY_NAME[key].toggle
    s = lab.settings
    setattr(s, toggle.attr, not getattr(s, toggle.attr))
    if toggle.attr in ALL_NAMES:      # the scenes depend on it (use_limits)
        lab.switcher.changed({toggle.attr})
    lab.ctx.message(f"{toggle.message}: {'on' if getattr(s, toggle.attr) else 'off'}")


def _gravity(lab, key: str, shift: bool = False) -> None:
    """W: gravity on or off."""
    lab.apply_set({"gravity": not lab.settings.gravity})
    lab.ctx.message(f"gravity {'on' if lab.settings.gravity else 'off'}")


def _user(lab, key: str, shift: bool = False) -> None:
    """C: your controller or twolink's own drives the arm (follow, wall, spring)."""
    user = lab.ctx.user
    if user is None:
        lab.ctx.message("no controller of yours is loaded: start the lab with --controller FILE.py")
        return
    lab.settings.user = not lab.settings.user
    who = f"yours ({user.label})" if lab.settings.user else "twolink's own"
    where = "" if lab.scene.name in USER_SCENES else f" (in {scene_list(USER_SCENES)})"
    lab.ctx.message(f"controller: {who}{where}")
    guarded(lab.ctx, lab.scene.handoff.sync)


def _compare(lab, key: str, shift: bool = False) -> None:
    """G: the ghost of twolink's own controller beside yours."""
    s = lab.settings
    s.compare = not s.compare
    extra = ""
    if s.compare and (lab.ctx.user is None or not s.user):
        extra = " (it runs while your controller drives: --controller FILE.py, then C)"
    lab.ctx.message(f"compare ghost: {'on' if s.compare else 'off'}{extra}")
    guarded(lab.ctx, lab.scene.handoff.sync)


def _select(lab, key: str, shift: bool = False) -> None:
    """Up, Down: select the previous or next panel row."""
    lab.panel.move_selection(lab.settings.scene, -1 if key == "up" else 1, lab.settings)


def _nudge(lab, key: str, shift: bool = False) -> None:
    """Left, Right (Shift: big steps), PgDn, PgUp (big steps): change the selected parameter."""
    name, index = lab.panel.selected_row(lab.settings.scene, lab.settings)
    direction = 1 if key in ("right", "page up") else -1
    lab.nudge(name, index, direction, shift or key.startswith("page"))


# ------------------------------------------------------------------ the table
_SHOW = "toggle trail, manipulability ellipse, workspace boundary"
_MODES = ", ".join(f"{' / '.join(modes)} ({name})" for name, modes in SCENE_MODES.items())

# In the order of the help overlay.
KEYS = (
    Key(tuple(str(i + 1) for i in range(len(SCENES))), " ".join(str(i + 1) for i in range(len(SCENES))),
        f"scenes: {', '.join(SCENES)} (or click the tabs)", _scene),
    Key(("tab",), "Tab", f"mode: {_MODES}", _mode),
    Key(("space",), "Space", "pause / resume", _pause),
    Key(("r",), "R", "reset the scene", _reset),
    Key(("escape",), "Esc", "cancel the current interaction", _cancel),
    Key(("s",), "S", "save a screenshot (PNG)", _screenshot),
    Key(("p",), "P", "save a figure of the last 10 s: q, qdot, tau, ee error, force", _figure),
    Key(("h",), "H", "show / hide this help", _help),
    Key(("q",), "Q", "quit", _quit),
    Key(("t",), "T", _SHOW, _toggle, Toggle("trail", "trail", "trail")),
    Key(("e",), "E", _SHOW, _toggle, Toggle("ellipse", "manipulability ellipse", "manipulability ellipse")),
    Key(("b",), "B", _SHOW, _toggle, Toggle("boundary", "workspace boundary", "workspace boundary")),
    Key(("l",), "L", "apply the joint ranges (workspace panel) in every scene", _toggle,
        Toggle("use_limits", "joint ranges in all scenes", "joint ranges in every scene")),
    Key(("w",), "W", "weight: gravity on / off", _gravity),
    Key(("c",), "C", f"your controller (--controller FILE.py) / twolink's own, in {', '.join(USER_SCENES)}", _user,
        Toggle("user", "your controller", "your controller")),
    Key(("g",), "G", "ghost: twolink's own controller beside yours, for the same goal", _compare,
        Toggle("compare", "compare ghost (twolink's)", "compare ghost")),
    Key(("up", "down"), "Up Down", "select a parameter in the panel", _select),
    Key(("left", "right", "page up", "page down"), "Left Right",
        "change it (Shift or PgUp / PgDn: big steps); or its - / + buttons, or the wheel", _nudge),
)

#: The binding of each pygame key name.
KEY_BY_NAME = {name: key for key in KEYS for name in key.names}
#: Every key name the lab responds to (what a script's ``key`` may be).
KEY_NAMES = tuple(KEY_BY_NAME)
#: The keys with a display toggle, in panel order, and the key of each toggled attribute.
TOGGLE_KEYS = tuple(key for key in KEYS if key.toggle is not None)
KEY_BY_TOGGLE = {key.toggle.attr: key for key in TOGGLE_KEYS}


def _help_rows() -> tuple:
    rows: list[tuple[str, str]] = []
    for key in KEYS:
        if rows and rows[-1][1] == key.help:
            rows[-1] = (f"{rows[-1][0]}  {key.label}", key.help)
        else:
            rows.append((key.label, key.help))
    return tuple(rows)


#: ``(keys, what they do)`` lines of the help overlay.
HELP_ROWS = _help_rows()
