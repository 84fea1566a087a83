"""The lab application: window, event translation, the frame loop, screenshots.

:class:`Lab` owns a pygame surface (a real window, or an off-screen surface
when headless), the four scenes and the fixed-step loop. Each frame it

1. asks the clock how much time passed (real or simulated),
2. turns pygame events into scene calls in world coordinates,
3. runs the whole physics steps the accumulator allows (scripted events are
   delivered between steps, at their exact simulated times),
4. draws the scene's :class:`~twolink.app.scenes.base.Frame` and the HUD,
5. every :data:`RELOAD_POLL` seconds of its clock, checks whether your
   controller's file was saved, and reloads it (a ``stat``, never a wait).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import one_line as _one_line  # the one wording of an error on one line
from ..output import atomic_write
from .keys import KEY_BY_NAME, KEY_BY_TOGGLE
from .loop import FixedStepLoop, RateMeter, RealClock, SimulatedClock, check_until, steps_from_time
from .scenes import SCENE_CLASSES
from .scenes.base import LabContext
from .settings import SCENES, SET_NAMES, USER_PREFIX, USER_SCENES, Settings
from .view import View

DEFAULT_SIZE = (1280, 780)
MIN_SIZE = (640, 420)
ARM_NAMES = {"l1", "l2", "base", "gravity"}
ALL_NAMES = set(SET_NAMES) | {"use_limits"}
WORLD_LIMIT = 1e9   # m: pointer positions beyond this (only a script can give them) are pulled back along their ray
RELOAD_POLL = 0.25  # s of the lab's clock between checks of your controller's file (reloaded within 0.5 s)


class Lab:
    """The interactive lab.

    Parameters
    ----------
    settings : Settings, optional
        Initial parameters (scene included).
    size : (int, int)
        Window size (px).
    headless : bool
        Draw off-screen with a simulated clock (deterministic); no window.
    masses : (float, float)
        Link masses (kg).
    save_dir : str or Path
        Where S and P save their files.
    clock : optional
        A clock with ``tick(fps_cap) -> seconds``; default real when
        windowed, simulated when headless.
    render : bool
        Draw every frame (a window always does; headless runs draw only
        when a picture is needed unless this is True).
    background_kernels : bool, optional
        Run on numpy while the compiled kernels load in the background
        (default: with a window); see :mod:`twolink.app.kernels`.
    controller : str, Path, callable or Controller, optional
        Your controller (``"FILE.py[:NAME]"``, a function ``torque(t, q, qd, goal, arm)``
        or a :class:`twolink.Controller`); it drives follow, wall and spring
        until C gives the arm back to twolink's own.
    params : dict, optional
        Values for its ``PARAMS``.
    compare : bool
        Show the ghost of twolink's own controller beside yours (key G).
    """

    def __init__(self, settings: Settings | None = None, size=DEFAULT_SIZE, headless: bool = False,
                 masses=(1.0, 1.0), save_dir=".", clock=None, render: bool | None = None,
                 max_frame: float = 0.25, background_kernels: bool | None = None, controller=None,
                 params=None, compare: bool = False):
        import pygame

        self.pygame = pygame
        self.headless = headless
        if headless:
            os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
            os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
        pygame.font.init()
        self.ctx = LabContext(settings or Settings(), masses=masses)
        self.settings = self.ctx.settings
        self.save_dir = Path(save_dir)
        self.loop = FixedStepLoop(dt=self.ctx.dt, max_frame=max_frame)
        self.clock = clock or (SimulatedClock() if headless else RealClock())
        self.meter = RateMeter(1.0)
        self.render_every_frame = (not headless) if render is None else render
        self.paused = False
        self.recoveries = 0       # scenes reset after a diverging simulation
        self._until_steps = None  # stop step of the script clock during run(until=...)
        self.pending: list = []
        self.paused_steps = 0     # steps of the script clock spent paused
        self.help = False
        self.running = True
        self.frames = 0
        self.events_handled = 0
        self.shift = False
        self.cursor_world = None
        self._shot_count = 0
        self._fig_count = 0
        self._window = None
        self.surface = None
        self.fonts = None
        self._open(size)
        from .draw import BackgroundLayer
        from .hud import Panel

        # pygame key name -> bound method, from the one key table (a missing handler fails here)
        self.key_handlers = {name: getattr(self, f"key_{key.action}") for name, key in KEY_BY_NAME.items()}
        self.panel = Panel()
        self.background = BackgroundLayer()   # grid, workspace points and boundary, wall: redrawn on change only
        self.scenes: dict = {}
        self._seen: dict = {}
        self.scene = None
        self._since_poll = 0.0
        if controller is not None:
            self.load_controller(controller, params)
        if compare:
            self.settings.compare = True
        self.switch(self.settings.scene)
        from .kernels import LabKernels

        background = (not headless) if background_kernels is None else background_kernels
        self.kernels = LabKernels(self.ctx.message, background, loop=self.loop)   # numpy until compiled is in

    # ------------------------------------------------------------ your controller
    @property
    def user(self):
        """Your controller (a :class:`twolink.control.UserController`), or None."""
        return self.ctx.user

    def load_controller(self, source, params=None) -> None:
        """Load your controller and let it drive (follow, wall, spring).

        Raises
        ------
        ValueError
            If the file cannot be used (:class:`twolink.usercode.UserCodeError`) or a
            parameter is unknown or out of its range.
        """
        from ..control.user import LAB_PERIOD, UserController

        if isinstance(source, UserController):
            user = source
        else:
            user = UserController(source, params=params, budget=1.0 / 60.0, period=LAB_PERIOD)
        if user.strict:
            raise ValueError("the lab runs your controller with its safety net: give it strict=False")
        self.ctx.user = user
        self.ctx.user_owner = None
        self.settings.user = True
        self.settings.set_user_params(user.specs, user.params)
        self.panel.selected = 0
        self.ctx.message(f"your controller: {user.label} drives follow, wall and spring (C: twolink's own)")
        self._drain_user()
        if self.scene is not None:
            self._guarded(self.scene.sync_user)

    def _drain_user(self) -> None:
        user = self.ctx.user
        if user is None:
            return
        while user.messages:
            self.ctx.message(user.messages.pop(0))

    def poll_user(self) -> bool:
        """Reload your file if it was saved since it was loaded; True if a new version took over."""
        user = self.ctx.user
        if user is None or not user.changed_on_disk():
            return False
        ok = user.reload()
        if ok:
            self.settings.set_user_params(user.specs, user.params)
            for scene in self.scenes.values():
                scene.user_reloaded()
        self._drain_user()
        return ok

    # ------------------------------------------------------------ window
    def _open(self, size) -> None:
        pg = self.pygame
        w, h = max(int(size[0]), MIN_SIZE[0]), max(int(size[1]), MIN_SIZE[1])
        if self.headless:
            self.surface = pg.Surface((w, h))
        else:
            from . import WindowError

            try:
                if self._window is None:
                    pg.display.init()
                    pg.display.set_caption("twolink lab")
                self._window = pg.display.set_mode((w, h), pg.RESIZABLE)
            except pg.error as exc:
                raise WindowError(str(exc)) from None
            try:  # pygame-ce >= 2.5: let the window manager enforce the minimum size
                pg.Window.from_display_module().minimum_size = MIN_SIZE
            except (AttributeError, pg.error):
                pass
            self.surface = self._window
        self.size = (w, h)
        self._layout()

    def _adopt_window_size(self) -> None:
        """The user resized the window: pygame already resized the display surface."""
        surface = self.pygame.display.get_surface()
        if surface is None:
            return
        self._window = self.surface = surface
        self.size = surface.get_size()
        self._layout()

    def _layout(self) -> None:
        from .hud import PANEL_W, Fonts

        w, h = max(self.size[0], 2), max(self.size[1], 1)
        scale = round(min(max(min(w / 1280.0, h / 780.0), 0.8), 1.3), 2)
        if getattr(self, "fonts", None) is None or self.fonts.scale != scale:
            self.fonts = Fonts(scale)
        panel_w = int(PANEL_W * scale) if w >= 900 else min(max(240, w // 3), w // 2)
        self.view_rect = (0, 0, w - panel_w, h)
        self.panel_rect = (w - panel_w, 0, panel_w, h)
        self.refit()

    def refit(self) -> None:
        """Auto-fit the view to the arm's reach around its base (or to the scene's own region)."""
        from .hud import READOUT_W

        arm = self.ctx.arm
        scene = getattr(self, "scene", None)
        box = scene.fit_box() if scene is not None else None
        if box is None:  # the reach disc, with room around it for out-of-reach targets
            r = arm.reach[1] * 1.2
            box = (arm.base[0] - r, arm.base[1] - r, arm.base[0] + r, arm.base[1] + r)
        # Keep the picture clear of the readout box when the window is wide enough.
        self.view = View.fit_box(self.view_rect, box, clear_left=READOUT_W * self.fonts.scale)

    def resize(self, w: int, h: int) -> None:
        """Handle a window resize (also used by tests and the fuzzer)."""
        self._open((w, h))

    # ------------------------------------------------------------ scenes
    def switch(self, name: str) -> None:
        """Make ``name`` the current scene (creating it the first time)."""
        if name not in SCENES:
            raise ValueError(f"scene must be one of {', '.join(SCENES)}, got {name!r}")
        if self.scene is not None:
            self._seen[self.scene.name] = self._values()
        self.settings.scene = name
        if name not in self.scenes:
            self.scenes[name] = SCENE_CLASSES[name](self.ctx)
            self.scene = self.scenes[name]
        else:
            self.scene = self.scenes[name]
            # Tell the scene what changed while it was not shown.
            before, now = self._seen.get(name, {}), self._values()
            changed = {k for k in now if before.get(k) != now[k]}
            if changed:
                self._guarded(self.scene.on_settings_changed, changed)
        self.refit()
        if self.cursor_world is not None:
            # The new scene learns where the mouse is without waiting for it to move.
            self._guarded(self.scene.on_move, self.cursor_world.copy())

    def _values(self) -> dict:
        s = self.settings
        out = {n: getattr(s, n) for n in ALL_NAMES if n != "mode"}
        out["mode"] = (s.follow_mode, s.spring_mode)
        return out

    # ------------------------------------------------------------ input
    def world_from_screen(self, pos):
        return self.view.world_from_screen(np.asarray(pos, float))

    def _world_point(self, p_world, what: str):
        """A pointer position as a (2,) array, pulled back inside :data:`WORLD_LIMIT` (with a message).

        None (with a message) if it is not finite.
        """
        p = np.array(p_world, dtype=float).reshape(2)
        if not np.all(np.isfinite(p)):
            self.ctx.message(f"{what}: the point must be finite, got ({p[0]:g}, {p[1]:g}); ignored")
            return None
        big = float(np.max(np.abs(p)))
        if big > WORLD_LIMIT:
            q = p * (WORLD_LIMIT / big)
            self.ctx.message(f"{what}: ({p[0]:g}, {p[1]:g}) m is beyond the lab's world (|x|, |y| <= "
                             f"{WORLD_LIMIT:g} m); taken as ({q[0]:g}, {q[1]:g}) m, in the same direction")
            p = q
        return p

    def move(self, p_world) -> None:
        """The cursor moved to a world point."""
        p = self._world_point(p_world, "move")
        if p is None:
            return
        self.cursor_world = p
        self._guarded(self.scene.on_move, p.copy())

    def click(self, p_world, button: int = 1) -> None:
        """A mouse click at a world point (button 1 left, 3 right)."""
        p = self._world_point(p_world, "right click" if button == 3 else "click")
        if p is None:
            return
        self.cursor_world = p
        if button == 3:
            self._guarded(self.scene.on_right_click, p.copy())
        else:
            self._guarded(self.scene.on_click, p.copy())

    def apply_set(self, values: dict) -> None:
        """Set parameters from display-unit values (a script's ``set`` table).

        Your controller's parameters (``your.NAME``, or ``NAME`` where the lab has no
        parameter of that name) that it does not have are reported, not refused.
        """
        changed = set()
        for name, value in values.items():
            name = self.settings.resolve(name)
            if name.startswith(USER_PREFIX) and name not in self.settings.names():
                what = f"{self.ctx.user.label} has no parameter {name[len(USER_PREFIX):]!r}" if self.ctx.user \
                    else "no controller of yours is loaded"
                self.ctx.message(f"set {name[len(USER_PREFIX):]}: {what}; ignored")
                continue
            for msg in self.settings.set(name, value):
                self.ctx.message(msg)
            changed.add(name)
        self._changed(changed)

    def _changed(self, names: set) -> None:
        user = self.ctx.user
        if user is not None:
            values = self.settings.user_params()
            for name in names:
                if name.startswith(USER_PREFIX):
                    bare = name[len(USER_PREFIX):]
                    self._guarded(user.set_param, bare, values[bare])
        names = {n for n in names if not n.startswith(USER_PREFIX)}
        if not names:
            return
        self._guarded(self.scene.on_settings_changed, names)
        if names & (ARM_NAMES | self.scene.fit_names):
            self.refit()

    def press(self, key: str, shift: bool = False) -> None:
        """Handle a key by its pygame name; :data:`twolink.app.keys.KEYS` says what each does."""
        handler = self.key_handlers.get(key)
        if handler is not None:
            handler(key, shift)

    # ------------------------------------------------------------ key handlers (bound in keys.KEYS)
    def key_scene(self, key: str, shift: bool = False) -> None:
        """1 2 3 4: switch to that scene."""
        self.switch(SCENES[int(key) - 1])

    def key_mode(self, key: str, shift: bool = False) -> None:
        """Tab: the scene's next mode."""
        self._guarded(self.scene.on_tab)

    def key_pause(self, key: str, shift: bool = False) -> None:
        """Space: pause or resume."""
        self.paused = not self.paused
        self.ctx.message("paused" if self.paused else "running")

    def key_reset(self, key: str, shift: bool = False) -> None:
        """R: reset the scene."""
        self._guarded(self.scene.reset)
        self.ctx.message(f"{self.scene.name}: reset")

    def key_cancel(self, key: str, shift: bool = False) -> None:
        """Esc: close the help, or else cancel the scene's current interaction."""
        if self.help:
            self.help = False
        else:
            self._guarded(self.scene.on_cancel)

    def key_screenshot(self, key: str, shift: bool = False) -> None:
        """S: save a screenshot into the save directory."""
        try:
            path = self.screenshot()
            self.ctx.message(f"screenshot saved to {path}")
        except (ValueError, OSError) as exc:
            self.ctx.message(f"no screenshot: {_one_line(exc)}")

    def key_figure(self, key: str, shift: bool = False) -> None:
        """P: save a figure of the last 10 s into the save directory."""
        try:
            path = self.figure()
            self.ctx.message(f"figure of the last 10 s saved to {path}")
        except (ValueError, OSError) as exc:
            self.ctx.message(f"no figure: {_one_line(exc)}")

    def key_help(self, key: str, shift: bool = False) -> None:
        """H: show or hide the help overlay."""
        self.help = not self.help

    def key_quit(self, key: str, shift: bool = False) -> None:
        """Q: quit."""
        self.running = False

    def key_toggle(self, key: str, shift: bool = False) -> None:
        """T E B L: flip the key's display setting."""
        toggle = KEY_BY_NAME[key].toggle
        s = self.settings
        setattr(s, toggle.attr, not getattr(s, toggle.attr))
        if toggle.attr in ALL_NAMES:      # the scenes depend on it (use_limits)
            self._changed({toggle.attr})
        self.ctx.message(f"{toggle.message}: {'on' if getattr(s, toggle.attr) else 'off'}")

    def key_gravity(self, key: str, shift: bool = False) -> None:
        """G: gravity on or off."""
        self.apply_set({"gravity": not self.settings.gravity})
        self.ctx.message(f"gravity {'on' if self.settings.gravity else 'off'}")

    def key_user(self, key: str, shift: bool = False) -> None:
        """C: your controller or twolink's own drives the arm (follow, wall, spring)."""
        if self.ctx.user is None:
            self.ctx.message("no controller of yours is loaded: start the lab with --controller FILE.py")
            return
        self.settings.user = not self.settings.user
        who = f"yours ({self.ctx.user.label})" if self.settings.user else "twolink's own"
        where = "" if self.scene.name in USER_SCENES else " (in follow, wall and spring)"
        self.ctx.message(f"controller: {who}{where}")
        self._guarded(self.scene.sync_user)

    def key_compare(self, key: str, shift: bool = False) -> None:
        """G: the ghost of twolink's own controller beside yours."""
        self.settings.compare = not self.settings.compare
        extra = ""
        if self.settings.compare and (self.ctx.user is None or not self.settings.user):
            extra = " (it runs while your controller drives: --controller FILE.py, then C)"
        self.ctx.message(f"compare ghost: {'on' if self.settings.compare else 'off'}{extra}")
        self._guarded(self.scene.sync_user)

    def key_select(self, key: str, shift: bool = False) -> None:
        """Up, Down: select the previous or next panel row."""
        self.panel.move_selection(self.settings.scene, -1 if key == "up" else 1, self.settings)

    def key_nudge(self, key: str, shift: bool = False) -> None:
        """Left, Right (Shift: big steps), PgDn, PgUp (big steps): change the selected parameter."""
        name, index = self.panel.selected_row(self.settings.scene, self.settings)
        direction = 1 if key in ("right", "page up") else -1
        self.nudge(name, index, direction, shift or key.startswith("page"))

    def nudge(self, name: str, index, direction: int, big: bool = False) -> None:
        for msg in self.settings.nudge(name, direction, big, index):
            self.ctx.message(msg)
        self._changed({name})

    def panel_click(self, pos, button: int = 1) -> bool:
        """A click inside the panel; returns whether it hit a widget."""
        action = self.panel.hit(pos)
        if action is None:
            return False
        kind = action[0]
        if kind == "scene":
            self.switch(action[1])
        elif kind == "select":
            self.panel.selected = action[1]
        elif kind == "nudge":
            _, name, index, direction = action
            self.nudge(name, index, direction, self.shift)
        elif kind == "toggle":
            self.press(KEY_BY_TOGGLE[action[1]].names[0])
        return True

    def in_panel(self, pos) -> bool:
        x, y, w, h = self.panel_rect
        return x <= pos[0] < x + w and y <= pos[1] < y + h

    def handle_pygame_event(self, ev) -> None:
        """Translate one pygame event into lab actions."""
        pg = self.pygame
        if ev.type == pg.QUIT:
            self.running = False
        elif ev.type == pg.VIDEORESIZE:
            self._adopt_window_size()
        elif ev.type == pg.MOUSEMOTION:
            if not self.in_panel(ev.pos):
                self.move(self.world_from_screen(ev.pos))
        elif ev.type == pg.MOUSEBUTTONDOWN and ev.button in (1, 3):
            if self.in_panel(ev.pos):
                self.panel_click(ev.pos, ev.button)
            elif not self.help:
                self.click(self.world_from_screen(ev.pos), ev.button)
            else:
                self.help = False
        elif ev.type == pg.MOUSEWHEEL:
            pos = pg.mouse.get_pos()
            action = self.panel.hit(pos)
            if action is not None and action[0] in ("select", "nudge"):
                if action[0] == "select":
                    self.panel.selected = action[1]
                name, index = self.panel.selected_row(self.settings.scene, self.settings)
                self.nudge(name, index, 1 if ev.y > 0 else -1, self.shift)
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
        if ev.action == "move":
            self.move(ev.value)
        elif ev.action == "click":
            self.click(ev.value, 1)
        elif ev.action == "right_click":
            self.click(ev.value, 3)
        elif ev.action == "key":
            self.press(ev.value)
        elif ev.action == "set":
            self.apply_set(ev.value)
        elif ev.action == "controller":
            try:
                self.load_controller(ev.value)
            except ValueError as exc:
                self.ctx.message(f"controller not loaded: {_one_line(exc)}")
        self.events_handled += 1

    # ------------------------------------------------------------ frame
    @property
    def time(self) -> float:
        """Simulated time (s): the physics steps run so far."""
        return (self.loop.steps - self.paused_steps) * self.loop.dt

    @property
    def script_steps(self) -> int:
        """Clock of scripted events and of ``until``, in whole steps: physics steps plus paused ones."""
        return self.loop.steps

    @property
    def script_time(self) -> float:
        """Clock of scripted events: simulated time, which also runs on while paused (s)."""
        return self.loop.steps * self.loop.dt

    @property
    def paused_time(self) -> float:
        """Time spent paused (s), in whole steps."""
        return self.paused_steps * self.loop.dt

    def event_step(self, ev) -> int:
        """The step of the script clock at which event ``ev`` happens (:func:`~.loop.steps_from_time`)."""
        return steps_from_time(ev.t, self.loop.dt)

    def frame(self, pending=None) -> int:
        """Run one frame; returns the physics steps taken.

        The clock's whole steps for this frame (:meth:`FixedStepLoop.advance`)
        are run as physics steps, or counted as paused ones while paused. A
        stop time set by :meth:`run` caps them; the surplus waits in the
        loop's accumulator.

        Parameters
        ----------
        pending : list of Event, optional
            Scripted events still to come, sorted by time; those due are
            popped and applied between physics steps, at their steps.
        """
        elapsed = self.clock.tick(self.settings.fps)
        self.kernels.poll()
        if not self.headless:
            for ev in self.pygame.event.get():
                self.handle_pygame_event(ev)
                if not self.running:
                    return 0
        n = self.loop.advance(elapsed)
        if self._until_steps is not None:
            left = max(self._until_steps - (self.loop.steps - n), 0)
            if n > left:
                self.loop.give_back(n - left)
                n = left
        ran = self._run_steps(n, pending)
        self.ctx.time = self.script_time
        if self.ctx.user is not None:
            # Your file: a cheap stat every RELOAD_POLL s of the lab's clock (wall time in a window).
            self._since_poll += elapsed
            if self._since_poll >= RELOAD_POLL:
                self._since_poll = 0.0
                self.poll_user()
            self._drain_user()
        self.meter.record(elapsed, ran * self.loop.dt)
        self.frames += 1
        if self.render_every_frame:
            self.render()
            if self._window is not None:
                self.pygame.display.flip()
        return ran

    def _run_steps(self, n: int, pending) -> int:
        """Run the frame's ``n`` clock steps, applying scripted events at their steps; returns the physics steps.

        The steps are held back from the loop's count and released chunk by
        chunk, so an event sees the time of the steps run before it. While
        paused they pass as paused steps. After a scripted quit the rest of
        the frame is dropped.
        """
        self.loop.hold(n)
        done = ran = 0
        while True:
            if pending:
                self._deliver(pending)
            if not self.running or done >= n:
                break
            k = n - done
            if pending:
                k = min(k, max(1, self.event_step(pending[0]) - self.loop.steps))
            if self.paused:
                self.paused_steps += k
            else:
                self._safe_advance(k)
                ran += k
            self.loop.release(k)
            done += k
            self.ctx.time = self.script_time
        return ran

    def _safe_advance(self, n: int) -> None:
        """Advance the scene; a diverging or refused simulation resets the scene with a message."""
        from ..sim import SimulationError

        try:
            self.scene.advance(n)
        except (SimulationError, ValueError) as exc:
            self.recoveries += 1
            scene = self.scene
            if getattr(scene, "user_driving", False):
                # Your law made the run diverge: the scene restarts and the safe hold drives until a reload.
                self.ctx.user.fail(f"the simulation failed under your controller: {_one_line(exc)}",
                                   getattr(scene.sim, "t", None))
                self._drain_user()
            self.ctx.message(f"{scene.name}: {_one_line(exc)}; the scene was reset")
            scene.reset()

    def _guarded(self, fn, *args) -> None:
        """Run an input handler; bad input becomes a message, never a crash."""
        from ..sim import SimulationError

        try:
            fn(*args)
        except (SimulationError, ValueError) as exc:
            self.ctx.message(_one_line(exc))

    def _deliver(self, pending) -> None:
        while pending and self.running and self.event_step(pending[0]) <= self.loop.steps:
            self.handle_script_event(pending.pop(0))

    def run(self, until: float | None = None, script=None, on_frame=None) -> dict:
        """Run frames until quit (or until the script clock reaches ``until``); returns the report.

        Parameters
        ----------
        until : float, optional
            Stop once the script clock (simulated time plus time paused)
            reaches this (s): at step :func:`~.loop.steps_from_time`
            ``(until, dt)``, within half a step of it. At most
            :data:`MAX_RUN_STEPS` steps.
        script : Script, optional
            Events to apply at their times. Without one, the events left
            over from the previous call's script carry on.
        on_frame : callable(lab), optional
            Called after every frame (the demo recorder uses it).

        Raises
        ------
        ValueError
            If ``until`` is not a finite time >= 0, or asks for more than
            :data:`MAX_RUN_STEPS` steps from now.
        """
        until_steps = None
        if until is not None:
            until_steps = steps_from_time(check_until(until, self.loop.dt, self.loop.steps), self.loop.dt)
        if script is not None:
            self.pending = list(script.events)
        pending = self.pending
        self._until_steps = until_steps
        if until_steps is not None:
            self.kernels.prepare(until_steps - self.loop.steps)
        try:
            while self.running:
                if until_steps is not None and self.loop.steps >= until_steps:
                    self._deliver(pending)   # events at the stop step happen (as they do at a frame's end)
                    break
                self.frame(pending)
                if on_frame is not None:
                    on_frame(self)
        finally:
            self._until_steps = None
        return self.report()

    # ------------------------------------------------------------ output
    def render(self) -> None:
        """Draw the current scene and the HUD onto the surface."""
        from .draw import draw_frame
        from .hud import draw_bottom, draw_help, draw_readouts

        pg = self.pygame
        snap = self.scene.snapshot()
        draw_frame(self.surface, self.view, snap, self.settings, self.fonts.small, background=self.background)
        vx, vy, vw, vh = self.view_rect
        joints = snap.arm.joint_positions(snap.q)
        along = np.concatenate([joints[:-1] + f * (joints[1:] - joints[:-1]) for f in (0.25, 0.5, 0.75)])
        avoid = list(self.view.screen_from_world(np.concatenate([joints, along])))
        if snap.cursor is not None:
            avoid.append(self.view.screen_from_world(snap.cursor))
        origin = self._readout_origin(snap)
        draw_readouts(self.surface, origin, self.fonts, snap, self.meter.fps, self.meter.real_time_factor, avoid)
        status = self.kernels.status    # shown for as long as it lasts
        draw_bottom(self.surface, pg.Rect(self.view_rect), self.fonts, snap.instruction,
                    self.ctx.messages + ([(self.script_time, status)] if status else []), self.script_time)
        if snap.alert:
            from .hud import draw_alert

            draw_alert(self.surface, pg.Rect(self.view_rect), self.fonts, snap.alert)
        self.panel.draw(self.surface, pg.Rect(self.panel_rect), self.fonts, self.settings, self.settings.scene,
                        self.paused)
        if self.help:
            draw_help(self.surface, pg.Rect(0, 0, *self.size), self.fonts)

    def _readout_origin(self, snap):
        """Top-left or bottom-left corner for the readouts, whichever hides less of the scene's fixed content."""
        from .hud import readout_size

        vx, vy, vw, vh = self.view_rect
        w, h = readout_size(self.fonts, snap, self.meter.fps, self.meter.real_time_factor)
        top = (vx + 12, vy + 12)
        bottom = (vx + 12, vy + vh - h - 12 - 2 * self.fonts.normal.get_linesize() - 20)
        if bottom[1] <= top[1] + h:
            return top
        pts = [np.asarray(line, float)[::4] for line in (snap.boundary or [])]
        if snap.points is not None and len(snap.points):
            pts.append(np.asarray(snap.points, float)[:: max(1, len(snap.points) // 400)])
        for p in (snap.wall or ()) + ((snap.rest,) if snap.rest is not None else ()):
            pts.append(np.asarray(p, float)[None, :])
        if not pts:
            return top
        px = self.view.screen_from_world(np.concatenate(pts, axis=0))

        def covered(o):
            return int(np.count_nonzero((px[:, 0] >= o[0]) & (px[:, 0] <= o[0] + w)
                                        & (px[:, 1] >= o[1]) & (px[:, 1] <= o[1] + h)))

        return bottom if covered(bottom) < covered(top) else top

    def _next_path(self, stem: str, ext: str, count: int) -> Path:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        while True:
            count += 1
            path = self.save_dir / f"twolink-{stem}-{count:03d}.{ext}"
            if not path.exists():
                return path

    def screenshot(self, path=None) -> Path:
        """Draw the current frame and save it as PNG (default: save_dir/twolink-<scene>-NNN.png).

        The file is written whole or not at all (:func:`twolink.output.atomic_write`).

        Raises
        ------
        ValueError
            If ``path`` does not end in ``.png``.
        OSError
            If the file cannot be written (pygame's own errors are turned into one).
        """
        if path is None:
            path = self._next_path(self.scene.name, "png", self._shot_count)
            self._shot_count += 1
        path = Path(path)
        if path.suffix.lower() != ".png":
            raise ValueError(f"a screenshot is a PNG file: its name must end in .png, got {str(path)!r}")
        self.render()
        atomic_write(path, self._save_png)
        return path

    def _save_png(self, path) -> None:
        try:
            self.pygame.image.save(self.surface, str(path))
        except self.pygame.error as exc:   # pygame reports a full disk or a vanished folder this way
            raise OSError(f"cannot save the image: {exc}") from None

    def figure(self, path=None) -> Path:
        """Save a matplotlib figure of the last 10 s of the current scene."""
        from .figure import save_history_figure

        if path is None:
            path = self._next_path(self.scene.name + "-history", "png", self._fig_count)
            self._fig_count += 1
        hist = self.scene.history_arrays()
        save_history_figure(hist, path, title=f"twolink lab: {self.scene.name}"
                            + (f" ({self.scene.mode})" if self.scene.mode else ""))
        return Path(path)

    def report(self) -> dict:
        """The scene's final state plus frame and event counts (SI units, radians)."""
        rep = self.scene.report()
        rep["t"] = self.time
        rep["frames"] = self.frames
        rep["events_handled"] = self.events_handled
        return rep

    def image_array(self):
        """The surface's pixels as an (H, W, 3) uint8 array (drawn first)."""
        self.render()
        return np.transpose(self.pygame.surfarray.array3d(self.surface), (1, 0, 2))

    def close(self) -> None:
        self.kernels.close()
        if self._window is not None:
            self.pygame.display.quit()
            self._window = None


def finite(obj) -> bool:
    """Whether every float in a nested report is finite."""
    if isinstance(obj, dict):
        return all(finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(finite(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True
