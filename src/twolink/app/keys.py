"""The lab's key bindings: one table for the handlers, the help overlay, the panel and scripts.

Each :class:`Key` of :data:`KEYS` names the keys it binds as pygame spells
them (``pygame.key.name()``), how the help overlay writes them, what the
overlay says they do, and which :class:`~twolink.app.app.Lab` method handles
them (``Lab.key_<action>(name, shift)``). A key that flips a display setting
carries a :class:`Toggle`, which also gives its checkbox in the panel.

:meth:`Lab.press <twolink.app.app.Lab.press>` dispatches through
:data:`KEY_BY_NAME`, the help overlay lists :data:`HELP_ROWS`, the panel's
"Show" list is made of the toggles and a script's ``key`` must be one of
:data:`KEY_NAMES`, so none of them can name a key the others do not know.

Plain Python, no pygame: scripts are checked against the table without a display.
"""

from __future__ import annotations

import dataclasses


@dataclasses.dataclass(frozen=True)
class Toggle:
    """A display setting a key switches on and off."""

    attr: str        # the Settings attribute flipped
    panel: str       # its checkbox text in the panel's "Show" list
    message: str     # the name in the "<message>: on|off" message


@dataclasses.dataclass(frozen=True)
class Key:
    """One binding: keys that do the same thing, and how help shows them."""

    names: tuple     # pygame key names, all handled by the same method
    label: str       # how the help overlay (and the panel) writes them
    help: str        # what they do; consecutive keys with the same text share one help line
    action: str      # handled by Lab.key_<action>(name, shift)
    toggle: Toggle | None = None


_SHOW = "toggle trail, manipulability ellipse, workspace boundary"

# In the order of the help overlay.
KEYS = (
    Key(("1", "2", "3", "4"), "1 2 3 4", "scenes: follow, wall, spring, workspace (or click the tabs)", "scene"),
    Key(("tab",), "Tab", "mode: kinematic / dynamic (follow), location / drag (spring)", "mode"),
    Key(("space",), "Space", "pause / resume", "pause"),
    Key(("r",), "R", "reset the scene", "reset"),
    Key(("escape",), "Esc", "cancel the current interaction", "cancel"),
    Key(("s",), "S", "save a screenshot (PNG)", "screenshot"),
    Key(("p",), "P", "save a figure of the last 10 s: q, qdot, tau, ee error, force", "figure"),
    Key(("h",), "H", "show / hide this help", "help"),
    Key(("q",), "Q", "quit", "quit"),
    Key(("t",), "T", _SHOW, "toggle", Toggle("trail", "trail", "trail")),
    Key(("e",), "E", _SHOW, "toggle", Toggle("ellipse", "manipulability ellipse", "manipulability ellipse")),
    Key(("b",), "B", _SHOW, "toggle", Toggle("boundary", "workspace boundary", "workspace boundary")),
    Key(("l",), "L", "apply the joint ranges (workspace panel) in every scene", "toggle",
        Toggle("use_limits", "joint ranges in all scenes", "joint ranges in every scene")),
    Key(("g",), "G", "gravity on / off", "gravity"),
    Key(("up", "down"), "Up Down", "select a parameter in the panel", "select"),
    Key(("left", "right", "page up", "page down"), "Left Right",
        "change it (Shift or PgUp / PgDn: big steps); or its - / + buttons, or the wheel", "nudge"),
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
