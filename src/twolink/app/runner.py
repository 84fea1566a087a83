"""The lab's frame runner: the clock, pause, scripted events at their steps, divergence recovery.

Each :meth:`FrameRunner.frame`

1. asks the clock how much time passed (real or simulated),
2. lets the input router turn the window's events into lab actions,
3. runs the whole physics steps the accumulator allows, delivering scripted
   events between them at their exact steps (or counts them as paused),
4. gives the user-code watcher its tick,
5. draws the frame if the lab draws every frame.

A simulation that diverges (or that the stiffness guard refuses) resets
the scene with a message instead of stopping the lab.
"""

from __future__ import annotations

from .loop import FixedStepLoop, RateMeter, check_until, steps_from_time
from .messages import one_line


class FrameRunner:
    """Runs the lab's frames on its clock.

    Parameters
    ----------
    lab : Lab
        The lab whose scene, input, watcher, kernels and renderer it drives.
    clock
        ``tick(fps_cap) -> seconds`` (:class:`~.loop.RealClock` or :class:`~.loop.SimulatedClock`).
    dt : float
        Physics step (s).
    max_frame : float
        Most clock time one frame feeds to the physics (s).
    """

    def __init__(self, lab, clock, dt: float, max_frame: float):
        self.lab = lab
        self.clock = clock
        self.loop = FixedStepLoop(dt=dt, max_frame=max_frame)
        self.meter = RateMeter(1.0)
        self.paused = False
        self.paused_steps = 0     # steps of the script clock spent paused
        self.recoveries = 0       # scenes reset after a diverging simulation
        self.running = True
        self.frames = 0
        self.pending: list = []   # scripted events still to come, sorted by time
        self._until_steps = None  # stop step of the script clock during run(until=...)

    # ------------------------------------------------------------ clocks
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

    def event_step(self, ev) -> int:
        """The step of the script clock at which event ``ev`` happens (:func:`~.loop.steps_from_time`)."""
        return steps_from_time(ev.t, self.loop.dt)

    def toggle_pause(self) -> None:
        self.paused = not self.paused
        self.lab.ctx.message("paused" if self.paused else "running")

    # ------------------------------------------------------------ frames
    def frame(self, pending=None) -> int:
        """Run one frame; returns the physics steps taken (see :meth:`twolink.app.app.Lab.frame`)."""
        lab = self.lab
        elapsed = self.clock.tick(lab.settings.fps)
        lab.kernels.poll()
        if not lab.headless:
            for ev in lab.pygame.event.get():
                lab.input.handle_pygame_event(ev)
                if not self.running:
                    return 0
        n = self.loop.advance(elapsed)
        if self._until_steps is not None:
            left = max(self._until_steps - (self.loop.steps - n), 0)
            if n > left:
                self.loop.give_back(n - left)
                n = left
        ran = self._run_steps(n, pending)
        lab.ctx.time = self.script_time
        lab.watcher.tick(elapsed)
        self.meter.record(elapsed, ran * self.loop.dt)
        self.frames += 1
        if lab.render_every_frame:
            lab.render()
            lab.window.flip()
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
        ctx = self.lab.ctx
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
            ctx.time = self.script_time
        return ran

    def _safe_advance(self, n: int) -> None:
        """Advance the scene; a diverging or refused simulation resets the scene with a message."""
        from ..errors import SimulationError

        lab = self.lab
        scene = lab.scene
        try:
            scene.advance(n)
        except (SimulationError, ValueError) as exc:
            self.recoveries += 1
            if scene.user_driving:
                # Your law made the run diverge: the scene restarts and the safe hold drives until a reload.
                lab.ctx.user.fail(f"the simulation failed under your controller: {one_line(exc)}",
                                  getattr(scene.sim, "t", None))
                lab.watcher.drain()
            lab.ctx.message(f"{scene.name}: {one_line(exc)}; the scene was reset")
            scene.reset()

    def _deliver(self, pending) -> None:
        while pending and self.running and self.event_step(pending[0]) <= self.loop.steps:
            self.lab.input.handle_script_event(pending.pop(0))

    def run(self, until: float | None = None, script=None, on_frame=None) -> dict:
        """Run frames until quit or ``until``; returns the report (see :meth:`twolink.app.app.Lab.run`)."""
        lab = self.lab
        until_steps = None
        if until is not None:
            until_steps = steps_from_time(check_until(until, self.loop.dt, self.loop.steps), self.loop.dt)
        if script is not None:
            self.pending = list(script.events)
        pending = self.pending
        self._until_steps = until_steps
        if until_steps is not None:
            lab.kernels.prepare(until_steps - self.loop.steps)
        try:
            while self.running:
                if until_steps is not None and self.loop.steps >= until_steps:
                    self._deliver(pending)   # events at the stop step happen (as they do at a frame's end)
                    break
                lab.frame(pending)
                if on_frame is not None:
                    on_frame(lab)
        finally:
            self._until_steps = None
        return lab.report()
