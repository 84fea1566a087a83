"""Scene 5, swing-up: the underactuated arm (acrobot or pendubot) of the RealAIGym benchmark.

The arm is the benchmark's (:func:`twolink.realaigym.arm`), one joint passive
(a zero torque limit: joint 1 for the acrobot, joint 2 for the pendubot; Tab
switches), started hanging at rest and stepped as the protocol steps it: RK4
at 2 ms with the controller called every step, twolink's best swing-up
controller (:func:`twolink.realaigym.best_controller`) by default, yours with
C. The picture shows the goal line ``0.9 (l1 + l2)`` above the shoulder, the
passive joint as a bare bearing (no motor), and the energy against the
upright energy; the readouts give the RealAIGym criteria of the run since the
last reset (its first 10 s, the protocol's run; updated twice a second). A
click pushes the arm: a force of :data:`PUSH_FORCE` N on the tip towards the
click, held :data:`PUSH_SECONDS` s, as the joint torque ``J^T f``
(:meth:`twolink.sim.Simulator.push`).
"""

from __future__ import annotations

import numpy as np

from .base import Frame, Scene
from .registry import register

PUSH_FORCE = 3.0        # N on the tip, towards the click
PUSH_SECONDS = 0.1      # s the push lasts
CRITERIA_EVERY = 0.5    # s of simulated time between updates of the live criteria
RECORD_SECONDS = 10.0   # s of the run the criteria cover (the protocol's run)

INSTRUCTIONS = "Click: push the arm towards the click.  Tab: acrobot / pendubot.  R: start again, hanging."


@register
class SwingUpScene(Scene):
    """The acrobot's or the pendubot's swing-up and balance, scored live as the RealAIGym benchmark scores it."""

    name = "swingup"
    modes = ("acrobot", "pendubot")
    default_mode = "acrobot"
    hint = ("click: push the arm (a torque pulse J^T f, f towards the click);",
            "Tab: acrobot (joint 1 passive) / pendubot (joint 2 passive)")
    panel_rows = (("mode", None),)
    force_label = "push"
    user_capable = True

    @classmethod
    def row_enabled(cls, settings, name: str) -> bool:
        # the arm is the benchmark's: the lab's lengths, base and gravity do not apply here
        return name not in ("l1", "l2", "base", "gravity")

    @staticmethod
    def demo_script():
        """The acrobot swings up and balances, takes two pushes; then the pendubot."""
        from ..demo import make_script
        from ..script import Event

        ev = [Event(0.0, "set", {"mode": "acrobot"})]
        ev += [Event(4.0, "move", (-0.45, 0.45)), Event(4.05, "click", (-0.45, 0.45))]
        ev += [Event(6.0, "move", (0.5, 0.3)), Event(6.05, "click", (0.5, 0.3))]
        ev += [Event(8.0, "key", "tab")]
        return make_script("swingup", ev), 12.0

    # ------------------------------------------------------------ lifecycle
    @property
    def arm(self):
        """The benchmark's arm (not the lab's l1, l2, masses)."""
        from ...realaigym import arm

        if getattr(self, "_arm", None) is None:
            self._arm = arm()
        return self._arm

    @property
    def system(self) -> str:
        return self.mode

    @property
    def passive(self) -> int:
        """Index of the passive joint (0 for the acrobot, 1 for the pendubot)."""
        return 0 if self.system == "acrobot" else 1

    def reset(self) -> None:
        from ...realaigym import SYSTEMS, best_controller
        from ...realaigym.evaluate import Q0
        from ...sim import Simulator

        super().reset()
        # The protocol's 2 ms step, as a whole number of the lab's steps.
        self._ratio = max(1, int(round(0.002 / self.ctx.dt)))
        self._carry = 0
        self.sim = Simulator(self.arm, None, q0=Q0, dt=self._ratio * self.ctx.dt,
                             torque_limits=SYSTEMS[self.system], substeps=1)
        self.install(best_controller(self.system))
        self.own.reset(self.sim.arm, self.sim.t, self.sim.q, self.sim.qd)
        n = int(round(RECORD_SECONDS / self.sim.dt)) + 1
        self._rows = np.zeros((n, 6))                 # q, qd, tau per protocol step (twolink's angles)
        self._rows[0, :4] = np.r_[self.sim.q, self.sim.qd]
        self._n = 1
        self._scores = None
        self._scored_at = -1.0
        self._push = None                             # (tau (2,), end time (s), tip force (2,)) of the last push
        self._clip_told = False

    # ------------------------------------------------------------ your controller
    def user_goal(self):
        """Upright: the tip straight above the shoulder (m), no force."""
        a = self.arm
        return np.array([a.base[0], a.base[1] + a.l1 + a.l2]), np.zeros(2)

    def _reference(self, target, force):
        from ...realaigym import best_controller

        return best_controller(self.system)

    def _resume_builtin(self) -> None:
        from ...realaigym import best_controller

        ctrl = best_controller(self.system)
        self.install(ctrl)
        ctrl.reset(self.sim.arm, self.sim.t, self.sim.q, self.sim.qd)

    # ------------------------------------------------------------ input
    def on_click(self, p) -> None:
        super().on_click(p)
        self.push_towards(self.cursor)

    def push_towards(self, p) -> np.ndarray:
        """Push the arm: :data:`PUSH_FORCE` N on the tip towards ``p`` (m) for :data:`PUSH_SECONDS`; returns tau."""
        sim = self.sim
        ee = sim.arm.fk(sim.q)
        d = np.asarray(p, float) - ee
        dist = float(np.hypot(*d))
        if dist < 1e-9:
            return np.zeros(2)
        f = PUSH_FORCE * d / dist
        tau = sim.arm.jacobian(sim.q).T @ f
        sim.push(tau, PUSH_SECONDS)
        self._push = (tau, sim.t + PUSH_SECONDS, f)
        self.ctx.message(f"swingup: push of {PUSH_FORCE:g} N for {PUSH_SECONDS:g} s "
                         f"(tau {tau[0]:+.2f}, {tau[1]:+.2f} N m)")
        return tau

    def on_settings_changed(self, names: set) -> None:
        if "mode" in names:
            self.reset()

    def fit_box(self):
        a = self.arm
        r = 1.25 * (a.l1 + a.l2)
        return (a.base[0] - r, a.base[1] - r, a.base[0] + r, a.base[1] + r)

    # ------------------------------------------------------------ physics
    def _physics(self, k: int) -> None:
        self._carry += k
        m, self._carry = divmod(self._carry, self._ratio)
        sim = self.sim
        for _ in range(m):
            self.handoff.step(1)
            if self._n < len(self._rows):
                self._rows[self._n - 1, 4:] = sim.tau     # the torque held over the step just taken
                self._rows[self._n, :4] = np.r_[sim.q, sim.qd]
                self._rows[self._n, 4:] = sim.tau
                self._n += 1
        if self.user_driving and not self._clip_told and bool(np.asarray(self.sim.saturated)[self.passive]):
            self._clip_told = True
            self.ctx.message(f"swingup: joint {self.passive + 1} is passive in the {self.system}: your torque "
                             "there is clipped to 0")

    def _steps_to_event(self) -> int:
        # stop at the protocol's steps, so that every 2 ms sample is one of the run's rows
        return max(1, self._ratio - self._carry)

    # ------------------------------------------------------------ output
    def tip_height(self) -> float:
        """The tip's height above the shoulder (m)."""
        return float(self.sim.arm.fk(self.sim.q)[1] - self.sim.arm.base[1])

    @property
    def line(self) -> float:
        """The goal line's height above the shoulder (m): 0.9 (l1 + l2)."""
        from ...realaigym import HEIGHT

        return HEIGHT * (self.arm.l1 + self.arm.l2)

    def energies(self) -> tuple[float, float]:
        """``(E, E_up)``: the arm's energy and the upright energy (J), both from hanging at rest."""
        from ...realaigym.evaluate import Q0

        a = self.sim.arm
        k, v = a.energy(self.sim.q, self.sim.qd)
        v0 = a.energy(np.asarray(Q0), np.zeros(2))[1]
        up = a.energy(np.array([np.pi / 2, 0.0]), np.zeros(2))[1]
        return float(k + v - v0), float(up - v0)

    def run_arrays(self):
        """The run since the reset (at most its first 10 s): ``(T, X, U)`` in the benchmark's convention."""
        from ...realaigym import to_benchmark

        rows = self._rows[:self._n]
        T = np.arange(self._n) * self.sim.dt
        return T, to_benchmark(rows[:, :2], rows[:, 2:4]), rows[:, 4:].copy()

    def scores(self) -> dict | None:
        """:func:`twolink.realaigym.score` of the run so far (its length as ``t_final``), or None before 2 samples."""
        from ...realaigym import score

        if self._n < 3:
            return None
        T, X, U = self.run_arrays()
        return score(T, X, U, l1=self.arm.l1, l2=self.arm.l2, t_final=float(T[-1]))

    def _live_scores(self):
        """:meth:`scores`, recomputed every :data:`CRITERIA_EVERY` s while the run is recorded, then kept."""
        full = self._n == len(self._rows)
        stale = self._scored_at < 0.0 or (not full and self.t - self._scored_at >= CRITERIA_EVERY)
        if stale or (full and self._scored_at < RECORD_SECONDS):
            self._scores = self.scores()
            self._scored_at = RECORD_SECONDS if full else self.t
        return self._scores

    def state(self) -> dict:
        sim = self.sim
        force = None
        if self._push is not None and sim.t < self._push[1] - 1e-12:
            force = self._push[2]
        return {"q": sim.q, "qd": sim.qd, "ee": sim.arm.fk(sim.q), "torques": sim.tau, "target": None,
                "force": force}

    def report(self) -> dict:
        rep = super().report()
        e, e_up = self.energies()
        rep.update(system=self.system, passive_joint=self.passive + 1, tip_height=self.tip_height(),
                   line=self.line, up=self.tip_height() > self.line, energy=e, upright_energy=e_up,
                   realaigym=self.scores())
        rep.update(self.handoff.report())
        return rep

    def snapshot(self) -> Frame:
        sim = self.sim
        st = self.state()
        e, e_up = self.energies()
        y = self.tip_height()
        readouts = [(f"{self.system}:", f"joint {self.passive + 1} passive (no motor), |tau| <= 6 N m on the other"),
                    ("tip", f"{y:+.3f} m, line {self.line:.3f} m: {'UP' if y > self.line else 'below'}"),
                    ("energy", f"{e:.3f} J of {e_up:.3f} J upright ({100.0 * e / e_up:.0f} %)")]
        s = self._live_scores()
        if s is not None:
            T = self._n - 1
            span = f"first {T * sim.dt:.1f} s" if self._n < len(self._rows) else f"first {RECORD_SECONDS:g} s"
            up = f"{s['swingup_time']:.2f} s" if s["success"] else "not up yet"
            readouts += [("RealAIGym", f"({span}): swing-up {up}, score {s['score']:.3f}"),
                         ("", f"energy {s['energy']:.2f} J, max |tau| {s['max_tau']:.2f} N m, "
                              f"tau cost {s['tau_cost']:.2f}"),
                         ("", f"smoothness {s['tau_smoothness']:.3f} N m, velocity cost {s['velocity_cost']:.1f}")]
        if self.user_driving:
            readouts.append(("note:", f"your torque on joint {self.passive + 1} is clipped to 0"))
        extra, alert = self.handoff.readouts(st)
        readouts += extra
        return Frame(scene=self.name, mode=self.mode, t=self.t, arm=sim.arm, q=sim.q.copy(), qd=sim.qd.copy(),
                     ee=st["ee"], torques=np.asarray(sim.tau), energy=sim.arm.energy(sim.q, sim.qd),
                     cursor=self.cursor, force=st["force"], force_label="push",
                     arrow=None if st["force"] is None else (st["ee"], st["force"]),
                     trail=self._trail_array(), readouts=readouts, alert=alert, instruction=INSTRUCTIONS,
                     ghost_q=self.handoff.ghost_q(), passive=self.passive, line_y=sim.arm.base[1] + self.line,
                     energy_level=(e, e_up))
