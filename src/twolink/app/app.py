"""The lab application: :class:`Lab`, made of parts with one job each.

=========================  ==================================================================
part                       job
=========================  ==================================================================
:class:`.window.Window`    the surface (a window or off-screen), layout, fonts, the view's fit
:class:`.input.InputRouter`  pygame and scripted events, keys (:mod:`.keys`), panel widgets
:class:`.switcher.SceneSwitcher`  the scenes, the current one, parameter changes routed to them
:class:`.runner.FrameRunner`  the clock, pause, scripted events at their steps, divergence recovery
:class:`.watcher.UserCodeWatcher`  your controller: loading it, reloading your file when saved
:class:`.render.Renderer`  the frame and HUD on the surface, screenshots, the history figure
:class:`.kernels.LabKernels`  the compiled stepper, brought in without blocking a frame
=========================  ==================================================================

:class:`Lab` builds them and keeps the public surface (``press``, ``move``,
``click``, ``apply_set``, ``switch``, ``frame``, ``run``, ``render``,
``screenshot``, ``report`` ...) as one-line hand-offs to them.
"""

from __future__ import annotations

import math
import os

from .input import WORLD_LIMIT, InputRouter
from .keys import KEY_BY_NAME
from .loop import RealClock, SimulatedClock
from .messages import guarded
from .render import Renderer
from .runner import FrameRunner
from .scenes.base import LabContext
from .settings import Settings
from .switcher import ALL_NAMES, ARM_NAMES, SceneSwitcher
from .watcher import RELOAD_POLL, UserCodeWatcher
from .window import DEFAULT_SIZE, MIN_SIZE, Window

__all__ = ["Lab", "finite", "DEFAULT_SIZE", "MIN_SIZE", "RELOAD_POLL", "WORLD_LIMIT", "ARM_NAMES", "ALL_NAMES"]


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
    max_frame : float
        Most clock time one frame feeds to the physics (s).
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
        from .hud import Panel

        self.ctx = LabContext(settings or Settings(), masses=masses)
        self.settings = self.ctx.settings
        self.render_every_frame = (not headless) if render is None else render
        self.help = False
        self.panel = Panel()
        self.switcher = SceneSwitcher(self.ctx, self.refit)
        self.window = Window(pygame, headless, size, self._fit_box)
        self.input = InputRouter(self)
        self.runner = FrameRunner(self, clock or (SimulatedClock() if headless else RealClock()),
                                  self.ctx.dt, max_frame)
        self.watcher = UserCodeWatcher(self.ctx, lambda: self.scenes.values(), adapt=not headless)
        self.renderer = Renderer(self, save_dir)
        if controller is not None:
            self.load_controller(controller, params)
        if compare:
            self.settings.compare = True
        self.switch(self.settings.scene)
        from .kernels import LabKernels

        background = (not headless) if background_kernels is None else background_kernels
        self.kernels = LabKernels(self.ctx.message, background, loop=self.loop)   # numpy until compiled is in

    # ------------------------------------------------------------ the parts' state, as the lab's
    scene = property(lambda self: self.switcher.current, doc="The current scene.")
    scenes = property(lambda self: self.switcher.scenes, doc="The scenes created so far, by name.")
    loop = property(lambda self: self.runner.loop, doc="The fixed-step loop (:class:`~.loop.FixedStepLoop`).")
    clock = property(lambda self: self.runner.clock)
    meter = property(lambda self: self.runner.meter)
    frames = property(lambda self: self.runner.frames, doc="Frames run so far.")
    recoveries = property(lambda self: self.runner.recoveries, doc="Scenes reset after a diverging simulation.")
    paused_steps = property(lambda self: self.runner.paused_steps, doc="Steps of the script clock spent paused.")
    time = property(lambda self: self.runner.time, doc="Simulated time (s): the physics steps run so far.")
    script_time = property(lambda self: self.runner.script_time,
                           doc="Clock of scripted events (s): simulated time, also running while paused.")
    script_steps = property(lambda self: self.runner.script_steps,
                            doc="Clock of scripted events and of ``until``, in whole steps.")
    events_handled = property(lambda self: self.input.events_handled)
    surface = property(lambda self: self.window.surface)
    view = property(lambda self: self.window.view, doc="World <-> screen (:class:`~.view.View`).")
    fonts = property(lambda self: self.window.fonts)
    size = property(lambda self: self.window.size)
    view_rect = property(lambda self: self.window.view_rect)
    panel_rect = property(lambda self: self.window.panel_rect)
    save_dir = property(lambda self: self.renderer.save_dir)
    user = property(lambda self: self.ctx.user,
                    doc="Your controller (a :class:`twolink.control.UserController`), or None.")

    @property
    def paused(self) -> bool:
        return self.runner.paused

    @paused.setter
    def paused(self, value: bool) -> None:
        self.runner.paused = bool(value)

    @property
    def running(self) -> bool:
        return self.runner.running

    @running.setter
    def running(self, value: bool) -> None:
        self.runner.running = bool(value)

    @property
    def pending(self) -> list:
        """Scripted events still to come (carried from one :meth:`run` to the next)."""
        return self.runner.pending

    @pending.setter
    def pending(self, events) -> None:
        self.runner.pending = events

    @property
    def background(self):
        """The cached background layer of the drawing (None draws it from scratch every frame)."""
        return self.renderer.background

    @background.setter
    def background(self, layer) -> None:
        self.renderer.background = layer

    @property
    def cursor_world(self):
        """Where the pointer last was (m), or None."""
        return self.switcher.cursor_world

    @property
    def key_handlers(self) -> dict:
        """pygame key name -> ``handler(lab, key, shift)``, from the one key table (:mod:`.keys`)."""
        return {name: key.handler for name, key in KEY_BY_NAME.items()}

    # ------------------------------------------------------------ your controller
    def load_controller(self, source, params=None) -> None:
        """Load your controller and let it drive (follow, wall, spring).

        Raises
        ------
        ValueError
            If the file cannot be used (:class:`twolink.usercode.UserCodeError`) or a
            parameter is unknown or out of its range.
        """
        self.watcher.load(source, params)
        self.panel.selected = 0
        if self.scene is not None:
            guarded(self.ctx, self.scene.handoff.sync)

    def poll_user(self) -> bool:
        """Reload your file if it was saved since it was loaded; True if a new version took over."""
        return self.watcher.poll()

    # ------------------------------------------------------------ window
    def _fit_box(self):
        """The world rectangle to show: the scene's own, or the arm's reach disc with room around it."""
        scene = self.scene
        box = scene.fit_box() if scene is not None else None
        if box is None:   # room around the reach for out-of-reach targets
            arm = self.ctx.arm
            r = arm.reach[1] * 1.2
            box = (arm.base[0] - r, arm.base[1] - r, arm.base[0] + r, arm.base[1] + r)
        return box

    def refit(self) -> None:
        """Auto-fit the view to the arm's reach around its base (or to the scene's own region)."""
        if getattr(self, "window", None) is not None:
            self.window.refit()

    def resize(self, w: int, h: int) -> None:
        """Handle a window resize (also used by tests and the fuzzer)."""
        self.window.open((w, h))

    def world_from_screen(self, pos):
        return self.window.world_from_screen(pos)

    def in_panel(self, pos) -> bool:
        return self.window.in_panel(pos)

    # ------------------------------------------------------------ scenes and input
    def switch(self, name: str) -> None:
        """Make ``name`` the current scene (creating it the first time)."""
        self.switcher.switch(name)

    def apply_set(self, values: dict) -> None:
        """Set parameters from display-unit values (a script's ``set`` table); see :meth:`.SceneSwitcher.apply_set`."""
        self.switcher.apply_set(values)

    def nudge(self, name: str, index, direction: int, big: bool = False) -> None:
        """One step of a parameter up (+1) or down (-1)."""
        self.switcher.nudge(name, index, direction, big)

    def move(self, p_world) -> None:
        """The cursor moved to a world point."""
        self.input.move(p_world)

    def click(self, p_world, button: int = 1) -> None:
        """A mouse click at a world point (button 1 left, 3 right)."""
        self.input.click(p_world, button)

    def press(self, key: str, shift: bool = False) -> None:
        """Handle a key by its pygame name; :data:`twolink.app.keys.KEYS` says what each does."""
        self.input.press(key, shift)

    def panel_click(self, pos, button: int = 1) -> bool:
        """A click inside the panel; returns whether it hit a widget."""
        return self.input.panel_click(pos, button)

    def handle_pygame_event(self, ev) -> None:
        """Translate one pygame event into lab actions."""
        self.input.handle_pygame_event(ev)

    def handle_script_event(self, ev) -> None:
        """Apply one :class:`~twolink.app.script.Event`."""
        self.input.handle_script_event(ev)

    # ------------------------------------------------------------ frames
    def event_step(self, ev) -> int:
        """The step of the script clock at which event ``ev`` happens (:func:`~.loop.steps_from_time`)."""
        return self.runner.event_step(ev)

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
        return self.runner.frame(pending)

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
        return self.runner.run(until, script, on_frame)

    # ------------------------------------------------------------ output
    def render(self) -> None:
        """Draw the current scene and the HUD onto the surface."""
        self.renderer.render()

    def screenshot(self, path=None):
        """Draw the current frame and save it as PNG (default: save_dir/twolink-<scene>-NNN.png).

        The file is written whole or not at all (:func:`twolink.output.atomic_write`).

        Raises
        ------
        ValueError
            If ``path`` does not end in ``.png``.
        OSError
            If the file cannot be written (pygame's own errors are turned into one).
        """
        return self.renderer.screenshot(path)

    def figure(self, path=None):
        """Save a matplotlib figure of the last 10 s of the current scene."""
        return self.renderer.figure(path)

    def image_array(self):
        """The surface's pixels as an (H, W, 3) uint8 array (drawn first)."""
        return self.renderer.image_array()

    def report(self) -> dict:
        """The scene's final state plus frame and event counts (SI units, radians)."""
        rep = self.scene.report()
        rep["t"] = self.time
        rep["frames"] = self.frames
        rep["events_handled"] = self.events_handled
        return rep

    def close(self) -> None:
        self.kernels.close()
        self.window.close()


def finite(obj) -> bool:
    """Whether every float in a nested report is finite."""
    if isinstance(obj, dict):
        return all(finite(v) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return all(finite(v) for v in obj)
    if isinstance(obj, float):
        return math.isfinite(obj)
    return True



