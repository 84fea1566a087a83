"""Your controller driving a scene's arm, and the compare ghost beside it: one component.

A scene that your controller can drive (``user_capable``: follow, wall,
spring) keeps one :class:`twolink.sim.Simulator`, ``scene.sim``, and its
own controller, ``scene.own``. :class:`Handoff` owns the rest:

* the hand-off itself: when your controller takes the arm, it becomes the
  simulator's controller (assigned once, here, with its ``reset()`` run from
  the arm's state); when the scene's own takes the arm back, that one is
  assigned again and replanned from the arm's state. In between the
  simulator keeps whichever drives; nothing is swapped around a step.
* the goal your controller is given (the scene's :meth:`Scene.user_goal
  <.base.Scene.user_goal>`), passed on when it changes;
* the compare ghost: a second Simulator running twolink's own controller
  for the same goal, from the arm's state at the hand-off, in the same
  physics;
* the readout lines, the lasting alert and the report fields about both.
"""

from __future__ import annotations

import numpy as np

SLOW_NOTE_SECONDS = 3.0  # s: how long the readout shows your last call over its budget
STABILITY_EVERY = 0.1    # s of simulated time between checks of your held loop at the arm's pose
PRINTED_WIDTH = 60            # characters of the last line your code printed, in the HUD
UNSTABLE_NOTE_SECONDS = 3.0  # s: how long the alert stays after the last check that found it unstable


def file_label(label: str) -> str:
    """The file name of a controller's label (``dir/file.py:NAME`` -> ``file.py:NAME``)."""
    return label.replace("\\", "/").rsplit("/", 1)[-1]


class Handoff:
    """The hand-off of a scene's arm to your controller, and the compare ghost.

    Parameters
    ----------
    scene : Scene
        The scene whose arm is handed off; it gives the goal
        (``user_goal()``), twolink's own controller for the ghost
        (``_reference(target, force)``) and takes the arm back
        (``_resume_builtin()``).
    """

    def __init__(self, scene):
        self.scene = scene
        self.on = False          # your controller is the scene simulator's controller now
        self.ghost = None        # Simulator of the compare ghost, or None
        self._goal_key = None
        self.loop = None         # twolink.stability.HeldLoop of your law at the last check, or None
        self._loop_t = None      # its simulated time (s)
        self.worst_loop = None   # (the least stable HeldLoop since the reset, flagged ones first; its time (s))
        self.last_unstable = None  # (the last HeldLoop found unstable, its time (s))

    def reset(self) -> None:
        """The scene was reset: it starts with its own controller, without a ghost."""
        self.on = False
        self.ghost = None
        self._goal_key = None
        self.loop = None
        self._loop_t = None
        self.worst_loop = None
        self.last_unstable = None

    @property
    def driving(self) -> bool:
        """Whether your controller drives the arm now."""
        return self.on and self.scene.ctx.user is not None

    def sync(self) -> None:
        """Hand the arm to your controller or back, and pass it the scene's goal (before each advance)."""
        scene = self.scene
        if not scene.user_capable:
            return
        ctx = scene.ctx
        user = ctx.user
        goal = scene.user_goal() if (user is not None and scene.settings.user) else None
        sim = scene.sim
        if goal is None:
            if self.on:
                self.on = False
                self.ghost = None
                sim.controller = scene.own   # the arm back to the scene's own, replanned from here
                scene._resume_builtin()
            return
        target, force = (np.asarray(v, dtype=float) for v in goal)
        key = (target.tobytes(), force.tobytes())
        if not self.on or ctx.user_owner is not scene:
            # Take over from the arm's state: your reset() runs there, the ghost starts there.
            self.on = True
            ctx.user_owner = scene
            sim.controller = user
            user.set_goal(target=target, force=force)
            user.reset(sim.arm, sim.t, sim.q, sim.qd)
            self._goal_key = key
            self._start_ghost(target, force)
        elif key != self._goal_key:
            self._goal_key = key
            user.set_goal(target=target, force=force, arm=sim.arm, t=sim.t, q=sim.q, qd=sim.qd)
            if self.ghost is not None:
                g = self.ghost
                g.controller = scene._reference(target, force)
                g.controller.reset(g.arm, g.t, g.q, g.qd)
        if scene.settings.compare and self.ghost is None:
            self._start_ghost(target, force)
        elif not scene.settings.compare:
            self.ghost = None

    def reloaded(self) -> None:
        """Your file was reloaded: its reset() runs from the arm's current state."""
        scene = self.scene
        if self.driving and scene.ctx.user_owner is scene:
            sim = scene.sim
            scene.ctx.user.reset(sim.arm, sim.t, sim.q, sim.qd)

    def _start_ghost(self, target, force) -> None:
        """The compare ghost: twolink's own controller from the arm's state now, in the same physics."""
        from ...sim import Simulator

        scene = self.scene
        if not scene.settings.compare:
            self.ghost = None
            return
        sim = scene.sim
        self.ghost = Simulator(sim.arm, scene._reference(target, force), q0=sim.q, qd0=sim.qd, dt=sim.dt,
                               env=sim.env, t0=sim.t)

    def step(self, k: int) -> None:
        """``k`` steps of the arm (under whichever controller drives it) and of the ghost."""
        sim = self.scene.sim
        sim.step(k)
        g = self.ghost
        if g is not None:
            g.arm, g.env = sim.arm, sim.env   # the same physics: a changed arm or wall applies to both
            g.step(k)
        self.check_loop()

    def check_loop(self, force: bool = False):
        """Every :data:`STABILITY_EVERY` s: is your law's held loop stable at the arm's pose? (:attr:`loop`)

        The discrete closed loop of the linearised arm with your law's torque held for its period
        (:meth:`twolink.control.UserController.stability`); its note goes to the HUD's alert.
        """
        user = self.scene.ctx.user
        if not self.driving or user.failed:
            self.loop = None
            return None
        sim = self.scene.sim
        if force or self._loop_t is None or not 0.0 <= sim.t - self._loop_t < STABILITY_EVERY - 1e-9:
            self._loop_t = sim.t
            self.loop = loop = user.stability(sim.arm, sim.t, sim.q, sim.qd, user.hold_period(sim.control_dt))
            if loop is not None and (self.worst_loop is None or (loop.unstable, loop.radius) >
                                     (self.worst_loop[0].unstable, self.worst_loop[0].radius)):
                self.worst_loop = (loop, float(sim.t))
            if loop is not None and loop.unstable:
                self.last_unstable = (loop, float(sim.t))
        return self.loop

    # ------------------------------------------------------------ output
    def ghost_q(self):
        """A copy of the ghost's joint angles (rad), or None."""
        return None if self.ghost is None else self.ghost.q.copy()

    def ghost_error(self, target) -> np.ndarray:
        """The ghost's tip minus ``target`` (m), NaN without a ghost or a target."""
        g = self.ghost
        if g is None or target is None:
            return np.full(2, np.nan)
        return np.asarray(g.arm.fk(g.q)) - np.asarray(target)

    def readouts(self, st) -> tuple[list, tuple]:
        """Readout lines and the lasting alert about your controller and the ghost."""
        scene = self.scene
        user = scene.ctx.user
        if not scene.user_capable or user is None:
            return [], ()
        lines, alert = [], ()
        if not self.driving:
            why = "C: yours" if not scene.settings.user else "this stage"
            lines.append(("controller:", f"twolink's  ({why})"))
            return lines, alert
        sim = scene.sim
        state = "HOLDING (safe hold)" if user.failed else "running"
        lines.append(("controller:", f"yours, {file_label(user.label)}  {state}"))
        if user.failed and user.error:
            alert = ("Your controller failed; the arm is in the safe hold (gravity compensation + damping).",
                     *user.error.splitlines(), "Save the file to reload it.")
        elif user.error:
            alert = ("Your last save did not load; the version before it still drives the arm.",
                     *user.error.splitlines())
        elif self.last_unstable is not None and 0.0 <= sim.t - self.last_unstable[1] < UNSTABLE_NOTE_SECONDS:
            # (it stays a while: a whirling arm passes in and out of the poses where the loop is unstable)
            loop = self.last_unstable[0]
            alert = ("Your controller's loop is unstable with its torque held between calls:",
                     loop.note(self._shorter(loop)))
        recent = user.slow_at is not None and abs(sim.t - user.slow_at) < SLOW_NOTE_SECONDS
        if user.slow and recent and not user.failed:
            lines.append(("slow:", user.slow))
        printed = list(user.output_lines)   # (empty for a Python object: its prints go to its own stdout)
        if printed:
            last = printed[-1] if len(printed[-1]) <= PRINTED_WIDTH else printed[-1][:PRINTED_WIDTH - 1] + "…"
            lines.append(("printed:", last))
        target = st.get("target")
        g = self.ghost
        if g is not None:
            ee, gee = sim.arm.fk(sim.q), g.arm.fk(g.q)
            lines.append(("ghost:", f"tips {np.hypot(*(ee - gee)) * 1e3:.1f} mm apart"))
            if target is not None:
                lines.append(("tracking error", f"yours {np.hypot(*(ee - target)) * 1e3:.1f} mm, "
                                                f"twolink's {np.hypot(*(gee - target)) * 1e3:.1f} mm"))
        return lines, alert

    def _shorter(self, loop):
        """How to shorten the hold in the lab: at the physics step it cannot be; a longer hold is a slow law's."""
        return "make your law faster (a shorter hold)" if loop.period > self.scene.sim.dt * (1 + 1e-9) else None

    def report(self) -> dict:
        """Your controller's part of the report (empty without one)."""
        scene = self.scene
        user = scene.ctx.user
        if not scene.user_capable or user is None:
            return {}
        out = {"controller": "yours" if self.driving else "twolink", "user_failed": bool(user.failed),
               "user_error": user.error, "user_params": dict(user.params), "user_reloads": user.reloads,
               "user_output": list(user.output_lines)[-10:]}
        loop = self.check_loop(force=True) if self.driving else None
        if loop is not None:
            out["user_loop"] = loop.describe(self._shorter(loop))
        if self.worst_loop is not None:
            worst, when = self.worst_loop
            out["user_loop_worst"] = {**worst.describe(self._shorter(worst)), "t": when}
        g = self.ghost
        if g is not None:
            out["ghost_q"] = np.asarray(g.q, float).tolist()
            out["ghost_qd"] = np.asarray(g.qd, float).tolist()
            out["ghost_ee"] = np.asarray(g.arm.fk(g.q), float).tolist()
            out["ghost_t"] = float(g.t)
        return out
