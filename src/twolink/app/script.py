"""The lab's event-script format (TOML).

A script drives the lab without a person: it names the starting scene and
lists timed events. Positions are world metres, times are seconds of
*simulated* time, angles in ``set`` are degrees (as on the command line)::

    scene = "wall"            # follow | wall | spring | workspace (default follow)
    [[events]]
    t = 0.5
    move = [1.2, 0.3]         # the cursor moves to this world point
    [[events]]
    t = 1.0
    click = [1.2, 0.3]        # left click there; right_click = [x, y] for the right button
    [[events]]
    t = 2.0
    key = "tab"               # a key name, as pygame spells it
    [[events]]
    t = 2.5
    set = { k = 1000, b = 30, mode = "drag", rest = [1.0, 0.2] }

Each event has ``t`` and exactly one of ``move``, ``click``, ``right_click``,
``key``, ``set``. An optional top-level ``size = [width, height]`` sets the
window size in pixels.
"""

from __future__ import annotations

import dataclasses
import math
import sys

from .keys import KEY_NAMES
from .settings import SCENES, check_value

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ACTIONS = ("move", "click", "right_click", "key", "set")


@dataclasses.dataclass(frozen=True)
class Event:
    """One scripted input.

    Attributes
    ----------
    t : float
        Simulated time at which it happens (s).
    action : str
        One of :data:`ACTIONS`.
    value
        ``(x, y)`` world point (m) for move/click/right_click, a key name, or
        a dict of parameter values for ``set``.
    index : int
        Position in the file (1-based), for messages.
    """

    t: float
    action: str
    value: object
    index: int = 0


@dataclasses.dataclass(frozen=True)
class Script:
    """A parsed script: starting scene, window size and time-ordered events."""

    scene: str = "follow"
    events: tuple = ()
    size: tuple | None = None


def load_script(path) -> Script:
    """Read and check a script file.

    Raises
    ------
    ValueError
        One line naming the file, the event (number and time) and the field
        that is wrong.
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except OSError as exc:
        raise ValueError(f"script {str(path)!r} cannot be read: {exc.strerror or exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"script {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ValueError(f"script {str(path)!r} is not valid TOML: not UTF-8 text") from None
    return parse_script(data, source=str(path))


def parse_script(data: dict, source: str = "<script>") -> Script:
    """Check a script already loaded as a dict (see the module docstring)."""
    where = f"script {source!r}"
    if not isinstance(data, dict):
        raise ValueError(f"{where}: must be a TOML table")
    unknown = set(data) - {"scene", "events", "size"}
    if unknown:
        raise ValueError(f"{where}: unknown top-level key {sorted(unknown)[0]!r}; expected scene, events, size")
    scene = data.get("scene", "follow")
    if scene not in SCENES:
        raise ValueError(f"{where}: scene must be one of {', '.join(SCENES)}, got {scene!r}")
    size = data.get("size")
    if size is not None:
        if (not isinstance(size, list) or len(size) != 2
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in size)
                or not (640 <= size[0] <= 8000 and 420 <= size[1] <= 8000)):
            raise ValueError(f"{where}: size must be [width, height] integers, width 640..8000 and "
                             f"height 420..8000 px, got {size!r}")
        size = (size[0], size[1])
    raw = data.get("events", [])
    if not isinstance(raw, list):
        raise ValueError(f"{where}: events must be an array of tables [[events]]")
    events = []
    for i, ev in enumerate(raw, start=1):
        events.append(_parse_event(where, i, ev))
    events.sort(key=lambda e: (e.t, e.index))
    return Script(scene=scene, events=tuple(events), size=size)


def _parse_event(where: str, i: int, ev) -> Event:
    if not isinstance(ev, dict):
        raise ValueError(f"{where}: event {i} must be a table, got {ev!r}")
    t = ev.get("t")
    label = f"{where}: event {i}"
    if "t" not in ev:
        raise ValueError(f"{label}: field 't' is missing (time in s)")
    if not _is_number(t) or t < 0:
        raise ValueError(f"{label}: field 't' must be a number >= 0 s, got {t!r}")
    label = f"{label} (t = {t:g} s)"
    actions = [k for k in ev if k in ACTIONS]
    extra = [k for k in ev if k not in ACTIONS and k != "t"]
    if extra:
        raise ValueError(f"{label}: unknown field {extra[0]!r}; expected t and one of {', '.join(ACTIONS)}")
    if len(actions) != 1:
        got = ", ".join(actions) if actions else "none"
        raise ValueError(f"{label}: needs exactly one of {', '.join(ACTIONS)}, got {got}")
    action = actions[0]
    value = ev[action]
    if action in ("move", "click", "right_click"):
        if (not isinstance(value, list) or len(value) != 2 or not all(_is_number(v) for v in value)):
            raise ValueError(f"{label}: field {action!r} must be [x, y] numbers in m, got {value!r}")
        value = (float(value[0]), float(value[1]))
    elif action == "key":
        if not isinstance(value, str) or value.lower() not in KEY_NAMES:
            raise ValueError(f"{label}: field 'key' must be one of {', '.join(map(repr, KEY_NAMES))}, got {value!r}")
        value = value.lower()
    else:
        if not isinstance(value, dict) or not value:
            raise ValueError(f"{label}: field 'set' must be a non-empty table of parameters, got {value!r}")
        checked = {}
        for name, v in value.items():
            try:
                checked[name] = check_value(name, v)
            except ValueError as exc:
                raise ValueError(f"{label}: field 'set.{name}': {exc}") from None
        value = checked
    return Event(t=float(t), action=action, value=value, index=i)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
