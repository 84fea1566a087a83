"""Task 3: a virtual spring and damper between the end effector and an equilibrium point.

Two modes, as in the mini-project:

* ``location``: click a target; the arm moves there with dynamics (a quintic
  of duration tf), then is let go and recoils to the equilibrium.
* ``drag``: click once and the end effector follows the cursor; click again
  to let go, and it springs back.

Right-click anywhere sets the equilibrium. The spring is drawn as a zigzag
from the equilibrium to the end effector. k and b are live. All of it is one
:class:`twolink.control.Impedance` controller switching phases
("spring", "move", "drag").
"""

from __future__ import annotations

import numpy as np

from .base import Frame, Scene
from .registry import register

INSTRUCTIONS = {
    ("location", "spring"): "Click a target: the arm goes there, then springs back.  Right-click: equilibrium.",
    ("location", "move"): "Moving to the target, then letting go...  Esc lets go at once.",
    ("drag", "spring"): "Click to grab the end effector.  Right-click: equilibrium.  Tab: location mode.",
    ("drag", "drag"): "The end effector follows the mouse.  Click again to let go.",
}


@register
class SpringScene(Scene):
    """Impedance control to an equilibrium point, in location or drag mode."""

    name = "spring"
    modes = ("location", "drag")
    default_mode = "location"
    hint = ("location: click a target; drag: click to grab, click to release;", "right-click sets the equilibrium")
    panel_rows = (("mode", None), ("k", None), ("b", None), ("rest", 0), ("rest", 1), ("tf", None))
    force_label = "spring force"
    user_capable = True

    @classmethod
    def row_enabled(cls, settings, name: str) -> bool:
        return name != "tf" or settings.spring_mode == "location"

    @staticmethod
    def demo_script():
        """A location click and recoil, then drag and release, then a new equilibrium."""
        from ..demo import eased, make_script, move_along
        from ..script import Event

        ev = [Event(0.0, "set", {"k": 400.0, "b": 12.0, "rest": [0.9, 0.5], "tf": 0.8, "mode": "location"})]
        ev += [Event(0.5, "move", (0.3, 1.3)), Event(0.6, "click", (0.3, 1.3))]
        ev += [Event(3.6, "key", "tab")]                                  # drag mode
        ev += [Event(3.8, "move", (0.9, 0.5)), Event(3.9, "click", (0.9, 0.5))]
        ev += move_along(4.0, 5.6, eased((0.9, 0.5), (1.45, -0.35)), 40)
        ev += [Event(5.8, "click", (1.45, -0.35))]                        # let go
        ev += [Event(8.0, "right_click", (0.5, 0.9))]                     # new equilibrium
        return make_script("spring", ev), 10.5

    def reset(self) -> None:
        from ...sim import Simulator
        from ...workspace import closest_reachable

        super().reset()
        # Start at rest at the equilibrium (or the pose closest to it).
        q0 = closest_reachable(self.arm, self.rest, None).q
        self.sim = Simulator(self.arm, None, q0=q0, dt=self.ctx.dt)
        self._install()

    # ------------------------------------------------------------ your controller
    def user_goal(self):
        """The equilibrium point (its closest reachable point)."""
        from ...workspace import closest_reachable

        return np.asarray(closest_reachable(self.sim.arm, self.rest, self.ctx.limits()).point, float), np.zeros(2)

    def _reference(self, target, force):
        from ...control import Impedance

        s = self.settings
        return Impedance(k=s.k, b=s.b, rest=self.rest, tf=s.tf, joint_limits=self.ctx.limits())

    def _resume_builtin(self) -> None:
        self._install()

    @property
    def rest(self) -> np.ndarray:
        return np.asarray(self.settings.rest, float)

    @property
    def phase(self) -> str:
        return self.own.phase

    def _install(self) -> None:
        """A fresh Impedance controller in its spring phase, started from the current state."""
        from ...control import Impedance

        s, sim = self.settings, self.sim
        sim.arm = self.arm
        ctrl = Impedance(k=s.k, b=s.b, rest=self.rest, tf=s.tf, joint_limits=self.ctx.limits())
        self.install(ctrl)
        ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)

    # ------------------------------------------------------------ input
    def on_move(self, p) -> None:
        super().on_move(p)
        if self.phase == "drag" and not self.user_driving:
            self.own.drag(self.cursor)

    def on_click(self, p) -> None:
        super().on_click(p)
        if self.user_driving:
            self.ctx.message("spring: your controller drives the arm to the equilibrium; right-click moves it "
                             "(C: twolink's own)")
            return
        sim, ctrl = self.sim, self.own
        if self.mode == "location":
            ctrl.move_to(sim.arm, self.cursor, sim.t, sim.q, sim.qd, tf=self.settings.tf)
        elif self.phase == "drag":
            ctrl.release()
        else:
            ctrl.drag(self.cursor)

    def on_right_click(self, p) -> None:
        super().on_right_click(p)
        for msg in self.settings.set("rest", list(self.cursor)):
            self.ctx.message(msg)
        self.own.rest = self.rest.copy()
        self.ctx.message(f"spring: equilibrium at ({self.rest[0]:.3f}, {self.rest[1]:.3f}) m")

    def on_cancel(self) -> None:
        if self.phase in ("move", "drag"):
            self.own.release()
            self.ctx.message("spring: let go")

    def on_settings_changed(self, names: set) -> None:
        ctrl = self.own
        if names & {"l1", "l2", "base", "gravity", "mode", "use_limits", "q1", "q2", "angles"}:
            self._install()     # back to the spring phase with the new arm or mode
            return
        if names & {"k", "b"}:
            ctrl.set_gains(k=self.settings.k, b=self.settings.b)
            if self.ghost is not None:   # the ghost runs twolink's own for the same goal: the same gains
                self.ghost.controller.set_gains(k=self.settings.k, b=self.settings.b)
        if "rest" in names:
            ctrl.rest = self.rest.copy()
        if "tf" in names:
            ctrl.tf = np.asarray(self.settings.tf, float)

    def _physics(self, k: int) -> None:
        self.handoff.step(k)

    # ------------------------------------------------------------ output
    def spring_force(self) -> np.ndarray | None:
        """Force of the virtual spring (or, while dragging, of the drag coupling) on the end effector (N)."""
        sim, ctrl = self.sim, self.own
        if self.phase == "move":
            return None
        ee = sim.arm.fk(sim.q)
        v = sim.arm.ee_velocity(sim.q, sim.qd)
        if self.phase == "drag":
            K, B, x0 = ctrl.drag_K, ctrl.drag_B, ctrl.drag_target
        else:
            K, B, x0 = ctrl.K, ctrl.B, ctrl.rest
        return np.asarray(K @ (x0 - ee) - B @ v, float).reshape(2)

    def release_pull(self) -> np.ndarray | None:
        """While dragging: the spring's pull ``K (rest - ee)`` that takes over on release (N); else None."""
        if self.phase != "drag":
            return None
        ctrl = self.own
        return np.asarray(ctrl.K @ (self.rest - self.sim.arm.fk(self.sim.q)), float).reshape(2)

    def state(self) -> dict:
        sim, ctrl = self.sim, self.own
        if self.phase == "move":
            target = getattr(ctrl, "reached", ctrl.location)
        elif self.phase == "drag":
            target = ctrl.drag_target
        else:
            target = self.rest
        if self.user_driving:
            target = self.ctx.user.goal.target
        return {"q": sim.q, "qd": sim.qd, "ee": sim.arm.fk(sim.q), "torques": sim.tau, "target": target,
                "force": self.spring_force()}

    def report(self) -> dict:
        rep = super().report()
        f = self.spring_force()
        pull = self.release_pull()
        rep.update(rest=self.rest.tolist(), phase=self.phase, k=self.settings.k, b=self.settings.b,
                   spring_force=None if f is None else f.tolist(),
                   release_pull=None if pull is None else pull.tolist())
        rep.update(self.handoff.report())
        return rep

    def _damping_ratio(self):
        """The controller's damping-ratio estimate, recomputed only when k, b, rest or the arm change."""
        ctrl = self.own
        key = (self.sim.arm, ctrl.k.tobytes(), ctrl.b.tobytes(), np.asarray(ctrl.rest, float).tobytes())
        if getattr(self, "_zeta_key", None) != key:
            try:
                self._zeta = float(ctrl.damping_ratio(self.sim.arm))
            except (ValueError, np.linalg.LinAlgError):
                self._zeta = None
            self._zeta_key = key
        return self._zeta

    def snapshot(self) -> Frame:
        sim = self.sim
        st = self.state()
        ee = st["ee"]
        readouts = [("k, b", f"{self.settings.k:g} N/m, {self.settings.b:g} N s/m   phase: {self.phase}")]
        zeta = self._damping_ratio()
        if zeta is not None:
            readouts.append(("damping ratio", f"{zeta:.2f} (at the equilibrium)"))
        extra, alert = self.handoff.readouts(st)
        readouts += extra
        pull = self.release_pull()
        if pull is not None:
            readouts.append(("pull on release", f"{np.hypot(*pull):.2f} N (spring k times stretch)"))
        phase = self.phase if self.phase in ("move", "drag") else "spring"
        key = (self.mode, phase) if (self.mode, phase) in INSTRUCTIONS else (self.mode, "spring")
        label = "drag force" if phase == "drag" else "spring force"
        return Frame(scene=self.name, mode=self.mode, t=self.t, arm=sim.arm, q=sim.q.copy(), qd=sim.qd.copy(),
                     ee=ee, torques=np.asarray(sim.tau), energy=sim.arm.energy(sim.q, sim.qd),
                     target=st["target"], draw_target=phase == "move", cursor=self.cursor,
                     force=st["force"], force_label=label, rest=self.rest, spring=(self.rest, ee),
                     grabbed=phase == "drag", trail=self._trail_array(), readouts=readouts, alert=alert,
                     instruction=("Your controller drives the arm to the equilibrium.  Right-click moves it."
                                  if self.user_driving else INSTRUCTIONS[key]),
                     ghost_q=self.handoff.ghost_q())
