"""What every scene shares: the context, the frame handed to the drawer, the history, the base class.

The class attributes of :class:`Scene` (name, modes, hint, panel rows, demo
script) are what the scene registry (:mod:`.registry`) holds; the hand-off
to your controller is :class:`.handoff.Handoff`.

A scene holds state and handles input in *world* coordinates; it never draws
and never imports pygame. The app turns mouse and key events into calls of
``on_move``, ``on_click``, ``on_right_click``, ``on_cancel`` and ``on_tab``,
runs the physics with ``advance(n)`` (each frame's whole steps, in chunks
where scripted events fall between them), and hands the :class:`Frame` that
``snapshot()`` returns to :mod:`twolink.app.draw`.

:class:`Frame` is what the drawer reads; it is not :class:`twolink.sim.Snapshot`,
the simulator's own copy of its state.
"""

from __future__ import annotations

import collections
import dataclasses
import math

import numpy as np

from ...arm import Arm
from .handoff import Handoff

Q_START = (math.radians(30.0), math.radians(60.0))   # a comfortable first pose
HISTORY_PERIOD = 0.01    # s between samples kept for the P figure and the trail
HISTORY_SECONDS = 10.0
TRAIL_SECONDS = 2.0


class LabContext:
    """State shared by the scenes: settings, the arm built from them, messages.

    Parameters
    ----------
    settings : Settings
        The live parameters.
    masses : (float, float)
        Link masses (kg); not live, they come from the command line.
    dt : float
        Physics step (s).
    """

    def __init__(self, settings=None, masses=(1.0, 1.0), dt: float = 1e-3):
        if settings is None:
            from ..settings import Settings  # (the settings derive their scene tables from the scenes)

            settings = Settings()
        self.settings = settings
        self.masses = (float(masses[0]), float(masses[1]))
        self.dt = float(dt)
        self.messages: list[tuple[float, str]] = []  # (sim time, text)
        self.time = 0.0                              # sim time, kept by the app
        self._arm = None
        self._arm_key = None
        self._limits = None
        self._limits_key = None
        self.user = None          # your controller (a twolink.control.UserController), if one is loaded
        self.user_owner = None    # the scene that last started it (its reset ran from that scene's state)

    def message(self, text: str) -> None:
        """Show ``text`` to the user (the HUD fades it after a few seconds)."""
        self.messages.append((self.time, text))
        del self.messages[:-20]

    @property
    def arm(self) -> Arm:
        """The :class:`~twolink.Arm` for the current l1, l2, base and gravity."""
        s = self.settings
        key = (s.l1, s.l2, tuple(s.base), s.g, self.masses)
        if key != self._arm_key:
            self._arm = Arm(l1=s.l1, l2=s.l2, m1=self.masses[0], m2=self.masses[1], g=s.g, base=tuple(s.base))
            self._arm_key = key
        return self._arm

    def limits(self, force: bool = False):
        """The joint limits from the settings, or None for full rotation.

        Parameters
        ----------
        force : bool
            Return the limits even if ``use_limits`` is off (the workspace
            scene always applies them).
        """
        s = self.settings
        if not (force or s.use_limits):
            return None
        key = (tuple(s.q1), tuple(s.q2), s.angles)
        if key != self._limits_key:
            from ...workspace import JointLimits

            self._limits = JointLimits(q1=tuple(s.q1), q2=tuple(s.q2), convention=s.angles)
            self._limits_key = key
        return self._limits


@dataclasses.dataclass
class Frame:
    """Everything the drawer and the HUD need for one picture, in world units (m, rad, N, N m)."""

    scene: str
    mode: str
    t: float
    arm: Arm
    q: np.ndarray
    qd: np.ndarray
    ee: np.ndarray
    torques: np.ndarray
    energy: tuple
    target: np.ndarray | None = None
    draw_target: bool = True                  # False: show the target in the HUD only
    cursor: np.ndarray | None = None
    reach_line: tuple | None = None           # (cursor, closest reachable point)
    force: np.ndarray | None = None           # force shown in the HUD (N)
    force_label: str = "force"
    arrow: tuple | None = None                # (start point, force vector N)
    wall: tuple | None = None                 # (A, B)
    wall_preview: tuple | None = None         # (A, cursor) while placing the second end
    wall_points: tuple = ()                   # fixed wall ends placed so far
    projected: np.ndarray | None = None       # preview of the projected contact point
    contact_point: np.ndarray | None = None
    rest: np.ndarray | None = None
    spring: tuple | None = None               # (rest, ee) for the zigzag
    grabbed: bool = False
    points: np.ndarray | None = None          # workspace sweep (N, 2)
    boundary: list | None = None              # polylines (M, 2)
    trail: np.ndarray | None = None
    ghost_q: np.ndarray | None = None         # the compare ghost's joint angles (twolink's own controller)
    alert: tuple = ()                         # lines of a lasting warning (your controller failed)
    passive: int | None = None                # index of a passive joint (drawn without a motor)
    line_y: float | None = None               # world height of the swing-up goal line (m)
    energy_level: tuple | None = None         # (E, E_up): the energy and the upright energy (J), for the bar
    instruction: str = ""
    readouts: list = dataclasses.field(default_factory=list)  # extra (label, text) lines


def file_label(label: str) -> str:
    """The file name of a controller's label (``dir/file.py:NAME`` -> ``file.py:NAME``)."""
    return label.replace("\\", "/").rsplit("/", 1)[-1]


#: The columns of a history sample, in order, with their widths: ``t`` (s) is a scalar, the rest
#: (2,) vectors: q (rad), qd (rad/s), tau (N m), the tip's error from the target, the force shown
#: (N) and the compare ghost's tip error (m; NaN without a ghost).
HISTORY_COLUMNS = (("t", 1), ("q", 2), ("qd", 2), ("tau", 2), ("ee_error", 2), ("force", 2),
                   ("ghost_ee_error", 2))


def _slices(columns) -> dict:
    out, at = {}, 0
    for name, width in columns:
        out[name] = at if width == 1 else slice(at, at + width)
        at += width
    return out


HISTORY_SLICES = _slices(HISTORY_COLUMNS)   # name -> column (t) or slice of columns in a row
HISTORY_WIDTH = sum(width for _, width in HISTORY_COLUMNS)


class History:
    """The last :data:`HISTORY_SECONDS` of samples, one row of :data:`HISTORY_COLUMNS` each."""

    def __init__(self, seconds: float = HISTORY_SECONDS, period: float = HISTORY_PERIOD):
        self.rows = collections.deque(maxlen=int(round(seconds / period)) + 1)

    def __len__(self) -> int:
        return len(self.rows)

    def clear(self) -> None:
        self.rows.clear()

    def record(self, **values) -> None:
        """Append one sample; ``values`` has exactly the names of :data:`HISTORY_COLUMNS`."""
        row = np.empty(HISTORY_WIDTH)
        for name, _ in HISTORY_COLUMNS:
            row[HISTORY_SLICES[name]] = values.pop(name)
        if values:
            raise ValueError(f"history has no column {next(iter(values))!r}")
        self.rows.append(row)

    def arrays(self) -> dict:
        """Each column over the samples: ``t`` (N,), the others (N, 2)."""
        h = np.array(self.rows, dtype=float).reshape(-1, HISTORY_WIDTH)
        return {name: h[:, HISTORY_SLICES[name]] for name, _ in HISTORY_COLUMNS}


class Scene:
    """Base class: time keeping, history, trail and the default input handlers.

    The class attributes make the scene registry (:mod:`.registry`): every
    table of scenes in the lab derives from them.
    """

    name = ""                   #: the scene's name (tabs, scripts, ``--scene``, reports)
    modes: tuple = ()           #: its modes, switched with Tab (each mode belongs to one scene)
    default_mode = ""           #: the mode it starts in
    hint: tuple = ()            #: help overlay lines: what the mouse does here
    panel_rows: tuple = ()      #: its own panel rows ``(parameter, index or None)``, above the common ones
    user_capable = False        #: your controller can drive its arm (:class:`.handoff.Handoff`)
    force_label = "force"

    @classmethod
    def row_enabled(cls, settings, name: str) -> bool:
        """Whether the panel row ``name`` matters in the scene's current mode (else it is dimmed)."""
        return True

    @staticmethod
    def demo_script():
        """``(Script, until)`` of ``twolink demo`` for this scene."""
        raise NotImplementedError

    def __init__(self, ctx: LabContext):
        self.ctx = ctx
        self.cursor = None
        self.history = History()
        self.trail = collections.deque(maxlen=int(round(TRAIL_SECONDS / HISTORY_PERIOD)))
        self._k = 0
        self._next_sample = 0
        self.handoff = Handoff(self)
        self.reset()

    # ----------------------------------------------------------- lifecycle
    @property
    def settings(self):
        return self.ctx.settings

    @property
    def arm(self) -> Arm:
        return self.ctx.arm

    @property
    def mode(self) -> str:
        return self.settings.mode_of(self.name)

    def reset(self) -> None:
        """Back to the scene's starting state (key R)."""
        self._k = 0
        self._next_sample = self._period()
        self.history.clear()
        self.trail.clear()
        self.handoff.reset()

    def _period(self) -> int:
        """Steps between history samples."""
        return max(int(round(HISTORY_PERIOD / self.ctx.dt)), 1)

    @property
    def t(self) -> float:
        """Time since the scene's last reset (s)."""
        return self._k * self.ctx.dt

    def advance(self, n: int) -> None:
        """Advance ``n`` physics steps of ``ctx.dt``.

        The steps go to :meth:`_physics` in chunks, so a compiled stepper can
        run many at once; a chunk ends where a history sample is due or where
        the scene asked for control back (:meth:`_steps_to_event`).

        A history sample is taken after the step that reaches its time, so its
        torque is one the controller applied (the one latched for the last
        step), never the zero a simulator holds before its first tick.
        """
        period = self._period()
        self.handoff.sync()
        while n > 0:
            k = max(1, min(n, self._next_sample - self._k, self._steps_to_event()))
            self._physics(k)
            self._k += k
            n -= k
            self._after_physics()
            if self._k >= self._next_sample:
                self._record()
                self._next_sample = self._k + period

    def step(self) -> None:
        """Advance one physics step."""
        self.advance(1)

    def _physics(self, k: int) -> None:
        """Run ``k`` physics steps (scenes with dynamics override this)."""

    # ----------------------------------------------------------- your controller and the ghost
    # Scenes your controller can drive (follow, wall, spring) keep a Simulator ``self.sim`` and their own
    # controller ``self.own``; :class:`Handoff` gives the arm to yours and back, and runs the ghost.
    own = None

    def install(self, ctrl) -> None:
        """Make ``ctrl`` the scene's own controller; it drives the arm unless yours has it."""
        self.own = ctrl
        if not self.handoff.on:
            self.sim.controller = ctrl

    def user_goal(self):
        """``(target, force)`` for your controller now (m, N), or None where the scene's own drives."""
        return None

    def _reference(self, target, force):
        """A fresh instance of twolink's own controller for this goal (the compare ghost's)."""
        raise NotImplementedError

    def _resume_builtin(self) -> None:
        """The scene's own controller takes over again: replan it from the arm's current state."""

    @property
    def user_driving(self) -> bool:
        """Whether your controller drives the arm now."""
        return self.handoff.driving

    @property
    def ghost(self):
        """The compare ghost's Simulator (twolink's own controller), or None."""
        return self.handoff.ghost

    def driver(self):
        """The controller that drives the arm now (yours or the scene's own)."""
        return self.ctx.user if self.user_driving else self.own

    def _steps_to_event(self) -> int:
        """Most steps to run before the scene needs control back (e.g. a phase change)."""
        return 1 << 30

    def _after_physics(self) -> None:
        """Hook run after each chunk of steps."""

    def _record(self) -> None:
        st = self.state()
        target = st["target"]
        err = np.asarray(st["ee"]) - np.asarray(target) if target is not None else np.full(2, np.nan)
        force = st.get("force")
        self.history.record(t=self.t, q=st["q"], qd=st["qd"], tau=st["torques"], ee_error=err,
                            force=0.0 if force is None else force,
                            ghost_ee_error=self.handoff.ghost_error(target))
        self.trail.append(np.asarray(st["ee"], dtype=float).copy())

    def history_arrays(self) -> dict:
        """The last 10 s as arrays: t (N,), q, qd, tau, ee_error, force, ghost_ee_error (N, 2).

        ``ghost_ee_error`` is the compare ghost's tip error (NaN where there was no ghost).
        """
        return {**self.history.arrays(), "force_label": self.force_label}

    # ----------------------------------------------------------- input (world coordinates)
    def on_move(self, p) -> None:
        self.cursor = np.asarray(p, dtype=float)

    def on_click(self, p) -> None:
        self.on_move(p)

    def on_right_click(self, p) -> None:
        self.on_move(p)

    def on_cancel(self) -> None:
        """Esc: abandon the interaction in progress."""

    def on_tab(self) -> None:
        """Tab: next mode of the scene (if it has modes)."""
        if self.modes:
            cur = self.mode
            self.settings.set("mode", self.modes[(self.modes.index(cur) + 1) % len(self.modes)])
            self.on_settings_changed({"mode"})
            self.ctx.message(f"{self.name}: {self.mode} mode")

    def on_settings_changed(self, names: set) -> None:
        """Parameters in ``names`` changed; rebuild what depends on them."""

    #: Parameters whose change moves what :meth:`fit_box` returns.
    fit_names: frozenset = frozenset()

    def fit_box(self):
        """World rectangle ``(xmin, ymin, xmax, ymax)`` the view should show, or None for the reach disc."""
        return None

    # ----------------------------------------------------------- output
    def state(self) -> dict:
        """Minimal state: q, qd, ee, target, torques, force (SI)."""
        raise NotImplementedError

    def snapshot(self) -> Frame:
        """What the drawer and the HUD show of the scene now."""
        raise NotImplementedError

    def report(self) -> dict:
        """The final state for the headless JSON report (SI units, radians)."""
        st = self.state()
        return {
            "scene": self.name,
            "mode": self.mode,
            "t": self.t,
            "q": np.asarray(st["q"], dtype=float).tolist(),
            "ee": np.asarray(st["ee"], dtype=float).tolist(),
            "target": None if st["target"] is None else np.asarray(st["target"], dtype=float).tolist(),
            "torques": np.asarray(st["torques"], dtype=float).tolist(),
        }

    def is_finite(self) -> bool:
        """Whether the scene's state holds only finite numbers."""
        st = self.state()
        vals = [st["q"], st["qd"], st["ee"], st["torques"]]
        return all(np.all(np.isfinite(np.asarray(v, dtype=float))) for v in vals)

    def _trail_array(self):
        if not self.settings.trail or len(self.trail) < 2:
            return None
        return np.array(self.trail)
