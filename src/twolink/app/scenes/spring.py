"""Task 3: a virtual spring and damper between the end effector and an equilibrium point.

Two modes, as in the mini-project:

* ``location``: click a target; the arm moves there with dynamics (a quintic
  of duration tf), then is let go and recoils to the equilibrium.
* ``drag``: click once and the end effector follows the cursor; click again
  to let go, and it springs back.

Right-click anywhere sets the equilibrium. The spring is drawn as a zigzag
from the equilibrium to the end effector. k and b are live.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Scene, Snapshot

INSTRUCTIONS = {
    ("location", "spring"): "Click a target: the arm goes there, then springs back.  Right-click: equilibrium.",
    ("location", "moving"): "Moving to the target...  Esc lets go at once.",
    ("drag", "spring"): "Click to grab the end effector.  Right-click: equilibrium.  Tab: location mode.",
    ("drag", "grabbed"): "The end effector follows the mouse.  Click again to let go.",
}


class SpringScene(Scene):
    """Impedance control to an equilibrium point, in location or drag mode."""

    name = "spring"
    modes = ("location", "drag")
    force_label = "spring force"

    def reset(self) -> None:
        from ...sim import Simulator
        from ...workspace import closest_reachable

        super().reset()
        arm = self.arm
        # Start at rest at the equilibrium (or the closest pose to it).
        q0 = closest_reachable(arm, np.asarray(self.settings.rest, float), None).q
        self.sim = Simulator(arm, None, q0=q0, dt=self.ctx.dt)
        self.phase = "spring"
        self.goal = None
        self._install()

    @property
    def rest(self) -> np.ndarray:
        return np.asarray(self.settings.rest, float)

    # ------------------------------------------------------------ controllers
    def _install(self) -> None:
        """The controller for the current phase, started from the current state."""
        from ...control import ComputedTorque, Impedance

        s, sim = self.settings, self.sim
        sim.arm = self.arm
        if self.phase == "moving":
            ctrl = ComputedTorque(target=self.goal, tf=s.tf, joint_limits=self.ctx.limits())
        elif self.phase == "grabbed":
            ctrl = Impedance(k=s.k, b=s.b, rest=self.rest)
            ctrl.grab(self.cursor if self.cursor is not None else sim.arm.fk(sim.q))
        else:
            ctrl = Impedance(k=s.k, b=s.b, rest=self.rest)
        sim.controller = ctrl
        ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)

    def _let_go(self, message: str | None = None) -> None:
        self.phase = "spring"
        self.goal = None
        self._install()
        if message:
            self.ctx.message(message)

    # ------------------------------------------------------------ input
    def on_move(self, p) -> None:
        super().on_move(p)
        if self.phase == "grabbed":
            self.sim.controller.move_grab(self.cursor)

    def on_click(self, p) -> None:
        super().on_click(p)
        if self.mode == "location":
            self.goal = self.cursor.copy()
            self.phase = "moving"
            self._install()
        elif self.phase == "grabbed":
            self._let_go()
        else:
            self.phase = "grabbed"
            self._install()

    def on_right_click(self, p) -> None:
        super().on_right_click(p)
        for msg in self.settings.set("rest", list(self.cursor)):
            self.ctx.message(msg)
        self._set_rest()
        self.ctx.message(f"spring: equilibrium at ({self.rest[0]:.3f}, {self.rest[1]:.3f}) m")

    def on_cancel(self) -> None:
        if self.phase in ("moving", "grabbed"):
            self._let_go("spring: let go")

    def on_settings_changed(self, names: set) -> None:
        if names & {"l1", "l2", "base", "gravity", "mode", "use_limits"}:
            if "mode" in names and self.phase in ("moving", "grabbed"):
                self.phase = "spring"
            self._install()
            return
        ctrl = self.sim.controller
        if names & {"k", "b"} and hasattr(ctrl, "set_gains"):
            ctrl.set_gains(k=self.settings.k, b=self.settings.b)
        if "rest" in names:
            self._set_rest()
        if "tf" in names and self.phase == "moving":
            ctrl.set_target(self.sim.arm, self.goal, self.sim.t, self.sim.q, self.sim.qd, tf=self.settings.tf)

    def _set_rest(self) -> None:
        ctrl = self.sim.controller
        if hasattr(ctrl, "set_rest"):
            ctrl.set_rest(self.rest)

    def _physics(self, k: int) -> None:
        self.sim.step(k)

    def _steps_to_event(self) -> int:
        if self.phase == "moving":
            left = (self.sim.controller.t_end - self.sim.t) / self.ctx.dt
            return max(1, int(math.ceil(left - 1e-6)))
        return 1 << 30

    def _after_physics(self) -> None:
        if self.phase == "moving" and self.sim.t >= self.sim.controller.t_end - 1e-9:
            self._let_go()

    # ------------------------------------------------------------ output
    def spring_force(self) -> np.ndarray:
        """Force of the virtual spring and damper on the end effector (N)."""
        sim = self.sim
        if self.phase == "moving":
            return np.zeros(2)
        ee = sim.arm.fk(sim.q)
        v = sim.arm.ee_velocity(sim.q, sim.qd)
        anchor = self.cursor if self.phase == "grabbed" and self.cursor is not None else self.rest
        ctrl = sim.controller
        k = getattr(ctrl, "k_now", self.settings.k)
        b = getattr(ctrl, "b_now", self.settings.b)
        return np.asarray(k * (anchor - ee) - b * v, float).reshape(2)

    def state(self) -> dict:
        sim = self.sim
        if self.phase == "moving":
            target = getattr(sim.controller, "reached", self.goal)
        elif self.phase == "grabbed":
            target = self.cursor
        else:
            target = self.rest
        return {"q": sim.q, "qd": sim.qd, "ee": sim.arm.fk(sim.q), "torques": sim.tau, "target": target,
                "force": self.spring_force()}

    def report(self) -> dict:
        rep = super().report()
        rep["rest"] = self.rest.tolist()
        rep["phase"] = self.phase
        rep["k"] = self.settings.k
        rep["b"] = self.settings.b
        rep["spring_force"] = self.spring_force().tolist()
        return rep

    def snapshot(self) -> Snapshot:
        sim = self.sim
        st = self.state()
        ee = st["ee"]
        readouts = [("k, b", f"{self.settings.k:g} N/m, {self.settings.b:g} N s/m   phase: {self.phase}")]
        zeta = getattr(sim.controller, "damping_ratio", None)
        if callable(zeta):
            try:
                readouts.append(("damping ratio", f"{float(np.max(zeta(sim.arm, sim.q))):.2f}"))
            except (TypeError, ValueError):
                pass
        return Snapshot(scene=self.name, mode=self.mode, t=self.t, arm=sim.arm, q=sim.q.copy(), qd=sim.qd.copy(),
                        ee=ee, torques=np.asarray(sim.tau), energy=sim.arm.energy(sim.q, sim.qd),
                        target=st["target"] if self.phase == "moving" else None, cursor=self.cursor,
                        force=st["force"], force_label="spring force", rest=self.rest,
                        spring=(self.rest, ee),
                        grabbed=self.phase == "grabbed", trail=self._trail_array(),
                        instruction=INSTRUCTIONS[(self.mode, "moving" if self.phase == "moving" else
                                                  ("grabbed" if self.phase == "grabbed" else "spring"))],
                        readouts=readouts)
