"""The lab's live parameters: values in SI units, specs for the panel and the script.

Every parameter the mini-project made you edit in its code is a field of
:class:`Settings`. Internally values are SI with radians; the panel and the
script's ``set`` table speak display units (degrees for angles), converted
here through :func:`twolink.angles.rad_from_deg` and ``deg_from_rad``.

Out-of-range values are clamped with a message, never refused; values of the
wrong type raise ``ValueError`` naming the parameter (that is what makes a
script malformed).

A user's controller file (``twolink lab --controller FILE.py``) brings its own
``PARAMS``; :meth:`Settings.set_user_params` turns each into a dynamic
:class:`Param` row named ``your.NAME`` (:data:`USER_PREFIX`), shown in the
follow, wall and spring panels and set, nudged and clamped like the fixed
rows. In a script's ``set`` table a user parameter may be written without the
prefix when its name is not one of the lab's own (:meth:`Settings.resolve`).
"""

from __future__ import annotations

import dataclasses
import math

from ..angles import deg_from_rad, rad_from_deg
from .scenes import SCENE_CLASSES

# The scene tables, all from the scene classes (the one registry, :mod:`.scenes.registry`).
SCENES = tuple(SCENE_CLASSES)                                             # in key order
USER_SCENES = tuple(n for n, c in SCENE_CLASSES.items() if c.user_capable)  # your controller can drive
SCENE_MODES = {n: tuple(c.modes) for n, c in SCENE_CLASSES.items() if c.modes}
MODE_SCENE = {m: n for n, modes in SCENE_MODES.items() for m in modes}     # each mode's scene
DEFAULT_MODES = {n: SCENE_CLASSES[n].default_mode for n in SCENE_MODES}
FOLLOW_MODES = SCENE_MODES["follow"]
SPRING_MODES = SCENE_MODES["spring"]
FOLLOW_PATHS = ("joint", "line")
ANGLE_CONVENTIONS = ("absolute", "relative")
FPS_CHOICES = (30, 60, 144, 0)  # 0 = uncapped
G_ON = 9.81


@dataclasses.dataclass(frozen=True)
class Param:
    """How one parameter is shown, adjusted and clamped (display units)."""

    name: str                 # name in a script's ``set`` table (same as the CLI option)
    label: str
    unit: str                 # display unit
    kind: str                 # float | int | choice | bool | vec2 | span
    lo: float = -math.inf
    hi: float = math.inf
    step: float = 1.0         # keyboard step (display units); x10 with Shift
    log: bool = False         # multiplicative steps (k, b, N)
    choices: tuple = ()
    degrees: bool = False     # stored in radians, shown in degrees

    @property
    def scenes(self) -> tuple:
        """The scenes whose panel shows it (from the scenes' ``panel_rows``, :data:`COMMON_ROWS`)."""
        if self.name.startswith(USER_PREFIX):
            return USER_SCENES
        if any(name == self.name for name, _ in COMMON_ROWS):
            return SCENES
        return tuple(n for n, c in SCENE_CLASSES.items() if any(name == self.name for name, _ in c.panel_rows))


PARAMS = (
    Param("mode", "mode", "", "choice", choices=tuple(MODE_SCENE)),
    Param("steps", "N (kinematic steps)", "", "int", 1, 2000, 10, log=True),
    Param("path", "path (dynamic)", "", "choice", choices=FOLLOW_PATHS),
    Param("tf", "tf (motion time)", "s", "float", 0.05, 30.0, 0.1),
    Param("force", "F (push force)", "N", "float", 0.5, 200.0, 1.0),
    Param("k", "k (stiffness)", "N/m", "float", 0.0, 10000.0, 50.0, log=True),
    Param("b", "b (damping)", "N s/m", "float", 0.0, 300.0, 1.0, log=True),
    Param("rest", "equilibrium", "m", "vec2", -5.0, 5.0, 0.05),
    Param("dq1", "dq1 (sweep step)", "deg", "float", 0.1, 45.0, 0.5, degrees=True),
    Param("dq2", "dq2 (sweep step)", "deg", "float", 0.1, 45.0, 0.5, degrees=True),
    Param("q1", "q1 range", "deg", "span", -360.0, 360.0, 5.0, degrees=True),
    Param("q2", "q2 range", "deg", "span", -360.0, 360.0, 5.0, degrees=True),
    Param("angles", "angle convention", "", "choice", choices=ANGLE_CONVENTIONS),
    Param("fps", "fps cap", "1/s", "int", 0, 1000, 1, choices=FPS_CHOICES),
    Param("l1", "l1 (link 1)", "m", "float", 0.1, 3.0, 0.05),
    Param("l2", "l2 (link 2)", "m", "float", 0.1, 3.0, 0.05),
    Param("base", "base", "m", "vec2", -3.0, 3.0, 0.05),
    Param("gravity", "gravity", "", "bool"),
)
PARAM_BY_NAME = {p.name: p for p in PARAMS}
SET_NAMES = tuple(PARAM_BY_NAME)
USER_PREFIX = "your."                        # panel rows and script names of a user controller's PARAMS
#: The panel rows every scene shows, below its own (``Scene.panel_rows``) and your controller's.
COMMON_ROWS = (("fps", None), ("l1", None), ("l2", None), ("base", 0), ("base", 1), ("gravity", None))


def user_param(name: str, default: float, lo: float, hi: float) -> Param:
    """The panel row of one of a user file's ``PARAMS`` entries: ``(default, low, high)``."""
    span = hi - lo
    if math.isfinite(span) and span > 0:
        step = 10.0 ** math.floor(math.log10(span / 50.0))
    else:
        step = 10.0 ** math.floor(math.log10(abs(default))) / 10.0 if default else 0.1
    return Param(USER_PREFIX + name, name, "", "float", lo, hi, step)


def is_user_name(name) -> bool:
    """Whether ``name`` is a user parameter in a script (``your.NAME``, or a bare name the lab does not use)."""
    if not isinstance(name, str):
        return False
    bare = name[len(USER_PREFIX):] if name.startswith(USER_PREFIX) else name
    return bare.isidentifier() and (name.startswith(USER_PREFIX) or name not in PARAM_BY_NAME)


@dataclasses.dataclass
class Settings:
    """Current values of every live parameter (SI units, radians)."""

    scene: str = SCENES[0]
    # The mode of each scene with modes is the attribute "<scene>_mode" (its class's default_mode until
    # set); these two are fields so that Settings(follow_mode=...) works.
    follow_mode: str = DEFAULT_MODES["follow"]
    spring_mode: str = DEFAULT_MODES["spring"]
    steps: int = 60
    path: str = "joint"       # dynamic follow: joint-space quintic or straight Cartesian line
    tf: float = 1.0
    fps: int = 60
    force: float = 20.0
    k: float = 1000.0
    b: float = 30.0
    rest: tuple = (1.0, 0.6)
    dq1: float = math.radians(2.0)
    dq2: float = math.radians(2.0)
    q1: tuple = (math.radians(35.0), math.radians(145.0))
    q2: tuple = (math.radians(35.0), math.radians(145.0))
    angles: str = "absolute"
    l1: float = 1.0
    l2: float = 0.7
    base: tuple = (0.0, 0.0)
    gravity: bool = True
    m1: float = 1.0
    m2: float = 1.0
    g_on: float = G_ON
    # Display toggles (keys T, E, B, L)
    trail: bool = True
    ellipse: bool = False
    boundary: bool = False
    use_limits: bool = False  # apply the joint ranges in follow / wall / spring too
    user: bool = False        # your controller drives the arm (key C), when one is loaded
    compare: bool = False     # the reference controller's ghost arm beside yours (key G)
    # Your controller's PARAMS: dynamic rows (Param named "your.NAME") and their values, both tuples so
    # that the panel's cache sees every change.
    user_rows: tuple = ()
    user_values: tuple = ()

    def param(self, name: str) -> Param:
        """The :class:`Param` of ``name``: a fixed row, or one of the user's (``your.NAME``)."""
        p = PARAM_BY_NAME.get(name)
        if p is None:
            for row in self.user_rows:
                if row.name == name:
                    return row
            raise ValueError(f"unknown parameter {name!r}; expected one of {', '.join(self.names())}")
        return p

    def names(self) -> tuple:
        """Every name :meth:`set` accepts now."""
        return SET_NAMES + tuple(row.name for row in self.user_rows)

    def resolve(self, name: str) -> str:
        """``name`` as a row name: a bare user parameter ``kp`` becomes ``your.kp`` (lab names win)."""
        if name in PARAM_BY_NAME or name.startswith(USER_PREFIX):
            return name
        return USER_PREFIX + name

    def set_user_params(self, specs: dict, values: dict) -> None:
        """Make the user's ``PARAMS`` (``{name: (default, lo, hi)}``) the dynamic rows, with ``values``."""
        self.user_rows = tuple(user_param(k, *spec) for k, spec in specs.items())
        self.user_values = tuple((USER_PREFIX + k, float(values.get(k, spec[0]))) for k, spec in specs.items())

    def user_params(self) -> dict:
        """The user's parameter values by their own names (without ``your.``)."""
        return {k[len(USER_PREFIX):]: v for k, v in self.user_values}

    @property
    def g(self) -> float:
        """Gravitational acceleration in use (m/s^2)."""
        return self.g_on if self.gravity else 0.0

    def mode_of(self, scene: str) -> str:
        """The mode of ``scene`` ("" for scenes without modes)."""
        if scene not in SCENE_MODES:
            return ""
        return getattr(self, f"{scene}_mode", DEFAULT_MODES[scene])

    # ------------------------------------------------------------ display values
    def display(self, name: str):
        """The value of ``name`` in display units (degrees for angles)."""
        p = self.param(name)
        if name == "mode":
            return self.mode_of(self.scene) or self.mode_of(next(iter(SCENE_MODES)))
        if name.startswith(USER_PREFIX):
            return dict(self.user_values)[name]
        v = getattr(self, name)
        if p.degrees:
            if p.kind == "span":
                return tuple(float(x) for x in deg_from_rad(v))
            return float(deg_from_rad(v))
        return v

    def format(self, name: str, index: int | None = None) -> str:
        """Text for the panel, with the unit."""
        p = self.param(name)
        if name.startswith(USER_PREFIX):
            return f"{self.display(name):.6g}"
        v = self.display(name)
        if p.kind == "bool":
            return ("on" if v else "off") + (f" ({self.g_on:g} m/s^2)" if name == "gravity" and v else "")
        if name == "fps":
            return "uncapped" if v == 0 else f"{v:d} {p.unit}"
        if p.kind in ("vec2", "span"):
            if index is not None:
                return f"{v[index]:.{_decimals(p)}f} {p.unit}".strip()
            return f"({v[0]:.{_decimals(p)}f}, {v[1]:.{_decimals(p)}f}) {p.unit}".strip()
        if p.kind == "int":
            return f"{v:d} {p.unit}".strip()
        if p.kind == "choice":
            return str(v)
        return f"{v:.{_decimals(p)}f} {p.unit}".strip()

    # -------------------------------------------------------------- setting
    def set(self, name: str, value) -> list[str]:
        """Set ``name`` from a display-unit value (as a script's ``set`` gives it).

        Parameters
        ----------
        name : str
            One of :data:`SET_NAMES`.
        value
            Number, string, bool or ``[x, y]`` list in display units.

        Returns
        -------
        messages : list of str
            One line per value that had to be clamped into its safe range.

        Raises
        ------
        ValueError
            If ``name`` is unknown or ``value`` has the wrong type or an
            unknown choice; the message names the parameter.
        """
        name = self.resolve(name)
        p = self.param(name)
        messages: list[str] = []
        if name.startswith(USER_PREFIX):
            if not _is_number(value):
                raise ValueError(f"{name} must be a number in [{p.lo:g}, {p.hi:g}], got {value!r}")
            v = self._clamp(p, name, float(value), p.lo, p.hi, messages)
            self.user_values = tuple((k, v if k == name else x) for k, x in self.user_values)
            return messages
        value = check_value(name, value)
        if name == "mode":
            setattr(self, f"{MODE_SCENE[value]}_mode", value)   # the mode of the scene it belongs to
            return messages
        if p.kind == "choice":
            setattr(self, name, value)
            return messages
        if p.kind == "bool":
            if isinstance(value, bool):
                self.gravity = value
            else:  # a number: g itself
                g = self._clamp(p, "gravity (g)", float(value), 0.0, 30.0, messages)
                self.gravity = g > 0.0
                if g > 0.0:
                    self.g_on = g
            return messages
        if name == "fps":
            v = int(round(value))
            if v != 0:
                v = int(self._clamp(p, "fps", v, 10, p.hi, messages))
            self.fps = v
            return messages
        if p.kind in ("vec2", "span"):
            lo, hi = p.lo, p.hi
            v0 = self._clamp(p, f"{name}[0]", float(value[0]), lo, hi, messages)
            v1 = self._clamp(p, f"{name}[1]", float(value[1]), lo, hi, messages)
            if p.kind == "span" and v1 - v0 < 1.0:
                messages.append(f"{name}: range {v0:g}..{v1:g} {p.unit} widened to at least 1 {p.unit}")
                v1 = min(v0 + 1.0, hi)
                v0 = v1 - 1.0
            if p.degrees:
                v0, v1 = float(rad_from_deg(v0)), float(rad_from_deg(v1))
            setattr(self, name, (v0, v1))
            return messages
        v = self._clamp(p, name, float(value), p.lo, p.hi, messages)
        if p.kind == "int":
            v = int(round(v))
        if p.degrees:
            v = float(rad_from_deg(v))
        setattr(self, name, v)
        return messages

    @staticmethod
    def _clamp(p: Param, label: str, v: float, lo: float, hi: float, messages: list) -> float:
        if v < lo or v > hi:
            c = min(max(v, lo), hi)
            messages.append(f"{label} = {v:g} {p.unit} is outside the safe range "
                            f"[{lo:g}, {hi:g}] {p.unit}; clamped to {c:g}".replace("  ", " "))
            return c
        return v

    def nudge(self, name: str, direction: int, big: bool = False, index: int | None = None) -> list[str]:
        """One keyboard/widget step of ``name`` up (+1) or down (-1); returns clamp messages."""
        p = self.param(name)
        direction = 1 if direction > 0 else -1
        if name == "mode":
            scene = self.scene if self.scene in SCENE_MODES else next(iter(SCENE_MODES))
            modes, cur = SCENE_MODES[scene], self.mode_of(scene)
            return self.set("mode", modes[(modes.index(cur) + direction) % len(modes)])
        if p.kind == "choice":
            cur = getattr(self, name)
            return self.set(name, p.choices[(p.choices.index(cur) + direction) % len(p.choices)])
        if p.kind == "bool":
            return self.set(name, not getattr(self, name))
        if name == "fps":
            cur = self.fps if self.fps in FPS_CHOICES else 60
            return self.set("fps", FPS_CHOICES[(FPS_CHOICES.index(cur) + direction) % len(FPS_CHOICES)])
        v = self.display(name)
        if p.kind in ("vec2", "span"):
            i = 0 if index is None else index
            parts = list(v)
            parts[i] = _stepped(p, parts[i], direction, big)
            if p.kind == "span" and parts[0] > parts[1] - 1.0:
                # A range end cannot pass the other: it stops 1 deg short of it.
                parts[i] = parts[1] - 1.0 if i == 0 else parts[0] + 1.0
            return self.set(name, parts)
        return self.set(name, _stepped(p, v, direction, big))


def _stepped(p: Param, v: float, direction: int, big: bool) -> float:
    if p.log:
        factor = 2.0 if big else 1.25
        if v <= 0.0:
            return p.step if direction > 0 else 0.0
        out = v * factor if direction > 0 else v / factor
        if p.kind == "int":
            out = max(round(out), v + direction) if direction > 0 else min(round(out), v - 1)
        return 0.0 if (direction < 0 and p.lo == 0.0 and out < p.step / 4) else out
    step = p.step * (10.0 if big else 1.0)
    return round((v + direction * step) / p.step) * p.step


def _decimals(p: Param) -> int:
    if p.kind == "int":
        return 0
    if p.step >= 1.0 and p.name not in ("force",):
        return 1 if p.log else 0
    if p.step >= 0.1:
        return 1 if p.name not in ("tf", "dq1", "dq2") else 2
    return 2


def check_value(name: str, value):
    """Check the type of a ``set`` value (display units) and return it normalised.

    Raises
    ------
    ValueError
        Naming the parameter, the value and what was expected.
    """
    p = PARAM_BY_NAME.get(name)
    if p is None:
        raise ValueError(f"unknown parameter {name!r}; expected one of {', '.join(SET_NAMES)}")
    if p.kind == "choice":
        if not isinstance(value, str) or value not in p.choices:
            raise ValueError(f"{name} must be one of {', '.join(map(repr, p.choices))}, got {value!r}")
        return value
    if p.kind == "bool":
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("on", "off", "true", "false"):
            return value.lower() in ("on", "true")
        if _is_number(value):
            return float(value)
        raise ValueError(f"{name} must be true/false (or g in m/s^2), got {value!r}")
    if p.kind in ("vec2", "span"):
        if isinstance(value, str) and p.kind == "span" and ":" in value:
            value = value.split(":")
            try:
                value = [float(x) for x in value]
            except ValueError:
                raise ValueError(f"{name} must be [min, max] in {p.unit}, got {':'.join(value)!r}") from None
        if (not isinstance(value, (list, tuple)) or len(value) != 2
                or not all(_is_number(x) for x in value)):
            what = "[min, max]" if p.kind == "span" else "[x, y]"
            raise ValueError(f"{name} must be {what} numbers in {p.unit}, got {value!r}")
        if p.kind == "span" and value[0] > value[1]:
            raise ValueError(f"{name} must have min <= max, got {list(value)!r}")
        return [float(value[0]), float(value[1])]
    if not _is_number(value):
        raise ValueError(f"{name} must be a number in {p.unit or 'units'}, got {value!r}".replace(" in units", ""))
    if p.kind == "int" and float(value) != int(value):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    return float(value)


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def scene_list(names) -> str:
    """``"follow, wall and spring"``: scene names for a message."""
    names = tuple(names)
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"
