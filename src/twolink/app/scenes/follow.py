"""Task 1: the arm follows the cursor, kinematically (N steps) or with dynamics (tf).

A small circle marks the cursor. The target is the closest reachable point
to it (:func:`twolink.workspace.closest_reachable`, under the joint ranges
when they are switched on); when the cursor is out of reach a dashed line
joins it to that point.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Q_START, Frame, Scene
from .registry import register

RETARGET_TOL = 1e-5   # m; smaller cursor moves do not replan


@register
class FollowScene(Scene):
    """Follow the cursor. Modes: ``kinematic`` (KinematicFollower) and ``dynamic`` (ComputedTorque)."""

    name = "follow"
    modes = ("kinematic", "dynamic")
    default_mode = "dynamic"
    hint = ("move the mouse: the arm follows; out of reach it goes to the closest point",)
    panel_rows = (("mode", None), ("steps", None), ("path", None), ("tf", None))
    force_label = "force"
    user_capable = True

    @classmethod
    def row_enabled(cls, settings, name: str) -> bool:
        if name == "steps":
            return settings.follow_mode == "kinematic"
        if name in ("tf", "path"):
            return settings.follow_mode == "dynamic"
        return True

    @staticmethod
    def demo_script():
        """A loop that leaves the workspace, first with dynamics, then kinematic."""
        from ..demo import eased, make_script, move_along
        from ..script import Event

        def loop(s):
            a = 2.0 * math.pi * s
            return (0.2 + 1.5 * math.cos(a), 0.5 + 1.1 * math.sin(2.0 * a) * 0.9)

        ev = [Event(0.0, "set", {"mode": "dynamic", "tf": 0.6})]
        ev += move_along(0.2, 5.0, loop, 40)
        ev += [Event(5.2, "key", "tab"), Event(5.2, "set", {"steps": 25})]
        ev += move_along(5.4, 7.8, eased((0.2 + 1.5, 0.5), (-0.6, 1.3)), 30)
        ev += move_along(8.0, 9.0, eased((-0.6, 1.3), (1.3, 1.55)), 30)  # out of reach: the dashed line
        return make_script("follow", ev), 10.5

    def __init__(self, ctx):
        self._line_blocked = False   # the last plan wanted a straight line and moved along a joint path
        super().__init__(ctx)

    def reset(self) -> None:
        from ...sim import Simulator

        super().reset()
        self.sim = Simulator(self.arm, None, q0=Q_START, dt=self.ctx.dt)
        self.aim = None          # the cursor position the controller aims at
        self._goal_cache = (None, None)
        self._install_controller()

    # ------------------------------------------------------------ your controller
    def user_goal(self):
        """The cursor's closest reachable point (before the cursor moves: where the tip started)."""
        from ...workspace import closest_reachable

        p = self.aim if self.aim is not None else self.sim.arm.fk(np.asarray(Q_START))
        key = (np.asarray(p, float).tobytes(), self.sim.arm, self.ctx.limits())
        if self._goal_cache[0] != key:
            point = np.asarray(closest_reachable(self.sim.arm, p, self.ctx.limits()).point, float)
            self._goal_cache = (key, point)
        return self._goal_cache[1], np.zeros(2)

    def _reference(self, target, force):
        from ...control import ComputedTorque

        # The ghost moves along a joint-space quintic (a straight line may not exist from its state).
        return ComputedTorque(target=target, tf=self.settings.tf, joint_limits=self.ctx.limits())

    def _resume_builtin(self) -> None:
        self._install_controller()

    # ------------------------------------------------------------ control
    def _make_controller(self):
        from ...control import ComputedTorque, KinematicFollower

        s = self.settings
        limits = self.ctx.limits()
        if self.mode == "kinematic":
            return KinematicFollower(target=self.aim, steps=s.steps, joint_limits=limits)
        return ComputedTorque(target=self.aim, tf=s.tf, joint_limits=limits, path=s.path)

    def _install_controller(self) -> None:
        sim = self.sim
        sim.arm = self.arm
        ctrl = self._make_controller()
        self.install(ctrl)
        self._plan(lambda: ctrl.reset(sim.arm, sim.t, sim.q, sim.qd))

    def _retarget(self) -> None:
        sim, ctrl = self.sim, self.own
        if self.mode == "kinematic":
            ctrl.set_target(sim.arm, self.aim, sim.t, sim.q, sim.qd)
            return
        self._plan(lambda: ctrl.set_target(sim.arm, self.aim, sim.t, sim.q, sim.qd, tf=self.settings.tf))

    def _plan(self, plan) -> None:
        """Run ``plan()``; where a straight line cannot get there, plan a joint path instead and say so."""
        ctrl = self.own
        try:
            plan()
            self._line_blocked = False
            return
        except ValueError as exc:
            if getattr(ctrl, "path", "joint") != "line":
                raise
            reason = exc
        ctrl.path = "joint"
        try:
            plan()
        finally:
            ctrl.path = self.settings.path
        if not self._line_blocked:
            text = str(reason)
            why = ("the target is out of reach" if "out of reach" in text else
                   "the line would leave the workspace" if "leaves the workspace" in text else
                   "the line would leave the joint ranges" if "joint ranges" in text else
                   "the line would pass too near the workspace boundary")
            self.ctx.message(f"no straight line: {why}; moving along a joint path instead")
        self._line_blocked = True

    def on_move(self, p) -> None:
        super().on_move(p)
        if self.aim is None or np.hypot(*(self.cursor - self.aim)) > RETARGET_TOL:
            self.aim = self.cursor.copy()
            self._retarget()

    def on_cancel(self) -> None:
        """Esc: stop where the arm is and stop following until the cursor moves again."""
        sim = self.sim
        self.aim = np.asarray(sim.arm.fk(sim.q), float)
        self._retarget()
        self.ctx.message("follow: stopped; move the mouse to follow again")

    def on_settings_changed(self, names: set) -> None:
        if names & {"mode", "path", "l1", "l2", "base", "gravity", "use_limits", "q1", "q2", "angles"}:
            self._install_controller()
        elif names & {"tf", "steps"}:
            ctrl = self.own
            if self.mode == "kinematic":
                ctrl.steps = int(self.settings.steps)
            if self.aim is not None:
                self._retarget()

    def _physics(self, k: int) -> None:
        self.handoff.step(k)

    # ------------------------------------------------------------ output
    def _torques(self):
        sim = self.sim
        if self.mode == "kinematic" and not self.user_driving:
            # No dynamics are simulated: show the static torque that would hold the pose.
            return sim.arm.gravity(sim.q)
        return sim.tau

    def state(self) -> dict:
        sim = self.sim
        reached = getattr(self.own, "reached", None)
        if self.user_driving:
            reached = self.ctx.user.goal.target
        return {"q": sim.q, "qd": sim.qd, "ee": sim.arm.fk(sim.q), "torques": self._torques(),
                "target": None if self.aim is None else reached, "force": None}

    def _own_readout(self) -> tuple[str, str]:
        """The readout line of the scene's own controller."""
        if self.mode == "kinematic":
            return ("kinematic:", f"N = {self.settings.steps} steps of 20 ms; tau = static G(q)")
        path = "straight line" if self.settings.path == "line" else "joint-space quintic"
        if self.settings.path == "line" and self._line_blocked:
            path = "joint-space quintic (no straight line to this target)"
        return ("dynamic:", f"{path}, tf = {self.settings.tf:g} s, computed torque")

    def snapshot(self) -> Frame:
        sim = self.sim
        st = self.state()
        reach_line = None
        if self.cursor is not None and st["target"] is not None:
            if np.hypot(*(np.asarray(st["target"]) - self.cursor)) > 1e-6:
                reach_line = (self.cursor, np.asarray(st["target"]))
        readouts, alert = self.handoff.readouts(st)
        if not self.user_driving:   # (while yours drives, the hand-off's controller line says it)
            readouts.append(self._own_readout())
        if reach_line is not None:
            readouts.append(("out of reach by", f"{np.hypot(*(reach_line[0] - reach_line[1])):.3f} m"))
        instruction = ("Move the mouse: the arm follows the small circle.  Tab: kinematic / dynamic.")
        return Frame(scene=self.name, mode=self.mode, t=self.t, arm=sim.arm, q=sim.q.copy(), qd=sim.qd.copy(),
                     ee=st["ee"], torques=np.asarray(st["torques"]), energy=sim.arm.energy(sim.q, sim.qd),
                     target=st["target"], cursor=self.cursor, reach_line=reach_line,
                     trail=self._trail_array(), instruction=instruction, readouts=readouts, alert=alert,
                     ghost_q=self.handoff.ghost_q())

    def report(self) -> dict:
        rep = super().report()
        rep.update(self.handoff.report())
        return rep
