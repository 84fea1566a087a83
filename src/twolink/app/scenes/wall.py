"""Task 2: place a wall with the mouse and push on it with a force F along its normal.

The click sequence of the mini-project:

0. before click 1 the arm follows the cursor (with dynamics);
1. click 1 stops the arm, which then holds its pose;
2. click 2 fixes the wall's first end; a dashed preview line follows the cursor;
3. click 3 fixes the second end (two clicks on one spot: message, place it again);
4. click 4 picks the point, projected onto the wall; the arm moves there
   with dynamics and pushes with F perpendicular to the wall
   (:class:`twolink.control.WallPush` against a physical wall contact);
5. click 5 starts over (as click 1).

Esc steps back one stage.
"""

from __future__ import annotations

import numpy as np

from .base import Q_START, Frame, Scene
from .registry import register

MIN_WALL = 0.02   # m; shorter walls are treated as "two clicks on one spot"

INSTRUCTIONS = {
    0: "Click 1 stops the arm (it follows the mouse until then).",
    1: "Click 2: place the wall's first end.",
    2: "Click 3: place the wall's second end.",
    3: "Click 4: pick the point on the wall to push at.",
    4: "Pushing with F along the wall normal.  Click 5 starts over.",
}
# Stage 4 by the controller's phase: the push starts only once the approach touches the wall.
PUSH_INSTRUCTIONS = {
    "yours": "Your controller pushes: goal.target is the point, goal.force is F along the normal.",
    "move": "Moving to a point in front of the wall.  Click 5 starts over.",
    "approach": "Approaching the wall along its normal until it is touched.  Click 5 starts over.",
}


@register
class WallScene(Scene):
    """Wall placement and force control."""

    name = "wall"
    hint = ("click 1 stops the arm, 2 and 3 place the wall, 4 picks the point, 5 starts over",)
    panel_rows = (("tf", None), ("force", None))
    force_label = "contact force"
    user_capable = True

    @staticmethod
    def demo_script():
        """Stop the arm, place a slanted wall, pick a point, push; then raise F."""
        from ..demo import eased, make_script, move_along
        from ..script import Event

        ev = move_along(0.0, 1.2, eased((0.9, 1.0), (1.1, 0.4)), 30)
        ev += [Event(1.4, "click", (1.1, 0.4))]                         # click 1: stop
        ev += move_along(1.5, 2.2, eased((1.1, 0.4), (1.45, -0.5)), 30)
        ev += [Event(2.3, "click", (1.45, -0.5))]                       # click 2: first end
        ev += move_along(2.4, 3.4, eased((1.45, -0.5), (0.85, 1.25)), 30)     # live preview
        ev += [Event(3.5, "click", (0.85, 1.25))]                       # click 3: second end
        ev += move_along(3.6, 4.3, eased((0.85, 1.25), (1.05, 0.55)), 30)     # projected point preview
        ev += [Event(4.4, "click", (1.05, 0.55))]                       # click 4: push
        ev += [Event(7.5, "set", {"force": 40.0})]
        return make_script("wall", ev), 10.0

    def reset(self) -> None:
        from ...sim import Simulator

        super().reset()
        self.stage = 0
        self.a = None
        self.b = None
        self.point = None
        self.push = None
        self._point_clicked = None   # click 4 before its projection onto the wall
        self.sim = Simulator(self.arm, None, q0=Q_START, dt=self.ctx.dt)
        self._hold()

    # ------------------------------------------------------------ your controller
    def user_goal(self):
        """Stage 4: the contact point and F along the wall's normal (into the wall); stage 0: the cursor."""
        from ...sim import Wall
        from ...workspace import closest_reachable

        if self.stage == 4 and self.push is not None:
            n = Wall(tuple(self.a), tuple(self.b)).normal(self.sim.arm.base)
            return np.asarray(self.point, float), float(self.settings.force) * n
        if self.stage == 0 and self.cursor is not None:
            return np.asarray(closest_reachable(self.sim.arm, self.cursor, self.ctx.limits()).point, float), \
                np.zeros(2)
        return None

    def _reference(self, target, force):
        from ...control import ComputedTorque, WallPush
        from ...sim import Wall

        if self.stage == 4:
            return WallPush(wall=Wall(tuple(self.a), tuple(self.b)), point=tuple(self.point),
                            force=self.settings.force, tf=self.settings.tf)
        return ComputedTorque(target=target, tf=self.settings.tf, joint_limits=self.ctx.limits())

    def _resume_builtin(self) -> None:
        sim = self.sim
        if self.stage == 0:
            self._follow_or_hold(self.cursor)
        elif self.stage == 4 and self.push is not None:
            self.push.reset(sim.arm, sim.t, sim.q, sim.qd)
        else:
            self._hold()

    # ------------------------------------------------------------ controllers
    def _follow_or_hold(self, target=None):
        from ...control import ComputedTorque

        sim = self.sim
        sim.arm = self.arm
        ctrl = ComputedTorque(target=target, tf=self.settings.tf, joint_limits=self.ctx.limits())
        self.install(ctrl)
        ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)

    def _hold(self) -> None:
        """Hold the current pose (computed torque to the current angles)."""
        from ...control import ComputedTorque

        sim = self.sim
        sim.arm = self.arm
        ctrl = ComputedTorque(q_goal=sim.q.copy(), tf=0.2)
        self.install(ctrl)
        ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)

    def _start_push(self) -> bool:
        from ...control import WallPush
        from ...sim import Env, Wall

        sim = self.sim
        try:
            wall = Wall(tuple(self.a), tuple(self.b))
            ctrl = WallPush(wall=wall, point=tuple(self.point), force=self.settings.force, tf=self.settings.tf)
            env = Env(walls=[wall])
            ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)
        except ValueError as exc:
            self.ctx.message(f"wall: {exc}")
            return False
        sim.env = env
        self.install(ctrl)
        self.push = ctrl
        return True

    # ------------------------------------------------------------ input
    def on_move(self, p) -> None:
        super().on_move(p)
        if self.stage == 0:
            ctrl = self.own
            if getattr(ctrl, "q_goal_given", None) is not None:
                self._follow_or_hold(self.cursor)
            else:
                ctrl.set_target(self.sim.arm, self.cursor, self.sim.t, self.sim.q, self.sim.qd,
                                tf=self.settings.tf)

    def on_click(self, p) -> None:
        super().on_click(p)
        p = self.cursor
        if self.stage in (0, 4):        # click 1 (or 5): stop, remove the wall
            self._clear_wall()
            self._hold()
            self.stage = 1
        elif self.stage == 1:           # click 2: first end
            self.a = p.copy()
            self.stage = 2
        elif self.stage == 2:           # click 3: second end
            if np.hypot(*(p - self.a)) < MIN_WALL:
                self.ctx.message(f"wall: the two ends are closer than {MIN_WALL * 1000:.0f} mm; "
                                 "place the first end again")
                self.a = None
                self.stage = 1
                return
            self.b = p.copy()
            if self._base_on_line():
                self.ctx.message("wall: the wall's line passes through the arm's base; place it again")
                self.a = self.b = None
                self.stage = 1
                return
            self.stage = 3
        elif self.stage == 3:           # click 4: the point
            self._point_clicked = p.copy()
            self.point = self._project(p)
            if self._start_push():
                self.stage = 4
            else:
                self.point = None

    def on_cancel(self) -> None:
        if self.stage == 4:
            self._stop_push()
            self._hold()
            self.stage = 3
            self.ctx.message("wall: push cancelled; click 4 picks a point again")
        elif self.stage == 3:
            self.b = None
            self.stage = 2
        elif self.stage == 2:
            self.a = None
            self.stage = 1
        elif self.stage == 1:
            self.stage = 0
            self._follow_or_hold(self.cursor)

    def on_settings_changed(self, names: set) -> None:
        if names & {"l1", "l2", "base", "gravity"}:
            self.sim.arm = self.arm
            if self.stage == 4:
                self._stop_push()
                self.point = self._project(self._point_clicked)
                if self._start_push():
                    return
                self._hold()
                self.stage = 3
            elif self.stage == 0:
                self._follow_or_hold(self.cursor)
            else:
                self._hold()
        elif names & {"force", "tf"} and self.stage == 4:
            self._set_force()

    def _set_force(self) -> None:
        self.push.set_force(self.settings.force)

    def _stop_push(self) -> None:
        """Remove the contact and the push; the wall's ends stay."""
        self.sim.env = None
        self.push = None
        self.point = None

    def _clear_wall(self) -> None:
        self._stop_push()
        self.a = self.b = None

    def _project(self, p):
        a, b = np.asarray(self.a), np.asarray(self.b)
        u = b - a
        s = np.clip(np.dot(p - a, u) / np.dot(u, u), 0.0, 1.0)
        return a + s * u

    def _base_on_line(self) -> bool:
        a, b = np.asarray(self.a), np.asarray(self.b)
        u = (b - a) / np.hypot(*(b - a))
        rel = np.asarray(self.arm.base) - a
        return abs(rel[0] * u[1] - rel[1] * u[0]) < 1e-6

    def _physics(self, k: int) -> None:
        self.handoff.step(k)

    # ------------------------------------------------------------ output
    def state(self) -> dict:
        sim = self.sim
        target = None
        if self.stage == 4:
            target = self.point
        elif self.stage == 0 and self.cursor is not None:
            target = getattr(self.own, "reached", None)
            if self.user_driving:
                target = self.ctx.user.goal.target
        return {"q": sim.q, "qd": sim.qd, "ee": sim.arm.fk(sim.q), "torques": sim.tau, "target": target,
                "force": sim.f_contact}

    def report(self) -> dict:
        rep = super().report()
        sim = self.sim
        rep["stage"] = self.stage
        rep["contact_force"] = np.asarray(sim.f_contact, float).tolist()
        rep["wall"] = None if self.b is None else [np.asarray(self.a).tolist(), np.asarray(self.b).tolist()]
        rep["contact_point"] = None if self.point is None else np.asarray(self.point).tolist()
        if self.b is not None:
            from ...sim import Wall

            n = Wall(tuple(self.a), tuple(self.b)).normal(sim.arm.base)
            rep["normal"] = n.tolist()
            rep["normal_force"] = float(np.dot(sim.f_contact, n))
        rep["force_setpoint"] = self.settings.force
        rep["phase"] = getattr(self.driver(), "phase", "")
        rep.update(self.handoff.report())
        return rep

    def snapshot(self) -> Frame:
        sim = self.sim
        st = self.state()
        wall = (self.a, self.b) if self.b is not None else None
        preview = (self.a, self.cursor) if self.stage == 2 and self.cursor is not None else None
        projected = None
        if self.stage == 3 and self.cursor is not None:
            projected = self._project(self.cursor)
        arrow = None
        f = np.asarray(sim.f_contact, float)
        phase = getattr(self.own, "phase", "")
        readouts = [("clicks", f"{self.stage} of 4  (controller: {phase})")]
        extra, alert = self.handoff.readouts(st)
        if self.user_driving:
            phase = "yours"
            readouts = [("clicks", f"{self.stage} of 4")]
        readouts += extra
        if self.stage == 4:
            start = self.point
            if np.hypot(*f) > 1e-6:
                arrow = (start, f)
            from ...sim import Wall

            n = Wall(tuple(self.a), tuple(self.b)).normal(sim.arm.base)
            readouts.append(("normal force", f"{float(np.dot(f, n)):8.3f} N  (set F = {self.settings.force:g} N)"))
        return Frame(scene=self.name, mode="", t=self.t, arm=sim.arm, q=sim.q.copy(), qd=sim.qd.copy(),
                     ee=st["ee"], torques=np.asarray(sim.tau), energy=sim.arm.energy(sim.q, sim.qd),
                     target=st["target"], cursor=self.cursor, force=f, force_label="contact force",
                     arrow=arrow, wall=wall, wall_preview=preview,
                     wall_points=tuple(p for p in (self.a,) if p is not None and self.b is None),
                     projected=projected, contact_point=self.point if self.stage == 4 else None,
                     trail=self._trail_array(), readouts=readouts, alert=alert,
                     ghost_q=self.handoff.ghost_q(),
                     instruction=PUSH_INSTRUCTIONS.get(phase, INSTRUCTIONS[4]) if self.stage == 4
                     else INSTRUCTIONS[self.stage])
