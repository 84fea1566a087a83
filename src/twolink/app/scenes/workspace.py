"""Task 4: the workspace, as the mini-project's swept points and as its exact boundary.

The joint ranges, their convention (absolute as in the mini-project, or
relative), the sweep steps dq1 and dq2, the link lengths and the base are
live: points, boundary and area are recomputed as soon as one changes. The
arm reaches for the closest point of the workspace to the cursor.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Q_START, Frame, Scene
from .registry import register

MAX_POINTS = 250_000   # more would only slow the drawing; the sweep is thinned beyond this


@register
class WorkspaceScene(Scene):
    """Swept points and exact boundary for the current limits and angle convention."""

    name = "workspace"
    hint = ("swept points and exact boundary for the joint ranges; the arm follows the mouse",)
    panel_rows = (("dq1", None), ("dq2", None), ("q1", 0), ("q1", 1), ("q2", 0), ("q2", 1), ("angles", None))
    force_label = "force"

    @staticmethod
    def demo_script():
        """The mini-project's limits, then edits of the ranges, steps and convention."""
        from ..demo import eased, make_script, move_along
        from ..script import Event

        def circle(s):
            a = 2.0 * math.pi * s
            return (0.1 + 1.9 * math.cos(a), 0.6 + 1.2 * math.sin(a))

        ev = [Event(0.0, "set", {"q1": [35, 145], "q2": [35, 145], "angles": "absolute", "dq1": 2, "dq2": 2})]
        ev += move_along(0.1, 4.0, circle, 30)
        ev += [Event(2.0, "set", {"dq1": 5, "dq2": 5})]
        ev += [Event(3.0, "set", {"angles": "relative", "q2": [-150, 150], "q1": [0, 180]})]
        ev += [Event(4.5, "set", {"l2": 0.9})]
        ev += move_along(4.6, 6.5, eased((2.0, 0.6), (-1.2, 1.0)), 30)
        return make_script("workspace", ev), 7.5

    def reset(self) -> None:
        super().reset()
        self.q = np.array(Q_START, float)
        self.target = None
        self._key = None
        self.points = None
        self.loops = []
        self.area = math.nan
        self.bounds = None
        self.thinned = 1
        self._recompute()
        self._reach_to(self.arm.fk(self.q))

    def _limits(self):
        return self.ctx.limits(force=True)

    def _recompute(self) -> None:
        from ... import workspace as ws

        s = self.settings
        key = (s.l1, s.l2, tuple(s.base), tuple(s.q1), tuple(s.q2), s.angles, s.dq1, s.dq2)
        if key == self._key:
            return
        self._key = key
        arm, limits = self.arm, self._limits()
        self.points, self.thinned = _sweep(arm, limits, s.dq1, s.dq2)
        b = ws.boundary(arm, limits)
        self.loops = [np.asarray(loop, float) for loop in b.loops]
        self.area = float(b.area)
        self.bounds = b.bounds if b.arcs else None
        if self.thinned > 1:
            self.ctx.message(f"workspace: {self.thinned}x thinned to keep {len(self.points)} points on screen")

    def _reach_to(self, p) -> None:
        from ...workspace import closest_reachable

        r = closest_reachable(self.arm, np.asarray(p, float), self._limits())
        self.q = np.asarray(r.q, float)
        self.target = np.asarray(r.point, float)

    def on_move(self, p) -> None:
        super().on_move(p)
        self._reach_to(self.cursor)

    fit_names = frozenset({"q1", "q2", "angles"})

    def fit_box(self):
        """The workspace's exact bounds and the base, with a margin."""
        if self.bounds is None:
            return None
        (x0, x1), (y0, y1) = self.bounds
        bx, by = self.arm.base
        x0, x1, y0, y1 = min(x0, bx), max(x1, bx), min(y0, by), max(y1, by)
        pad = 0.15 * max(x1 - x0, y1 - y0, 0.2)
        return (x0 - pad, y0 - pad, x1 + pad, y1 + pad)

    def on_settings_changed(self, names: set) -> None:
        self._recompute()
        self._reach_to(self.cursor if self.cursor is not None else self.arm.fk(self.q))

    def state(self) -> dict:
        return {"q": self.q, "qd": np.zeros(2), "ee": self.arm.fk(self.q), "target": self.target,
                "torques": self.arm.gravity(self.q), "force": None}

    def report(self) -> dict:
        rep = super().report()
        rep["points"] = 0 if self.points is None else int(len(self.points) * self.thinned)
        rep["area"] = self.area
        rep["limits"] = {"q1": list(self.settings.q1), "q2": list(self.settings.q2),
                         "convention": self.settings.angles}
        return rep

    def snapshot(self) -> Frame:
        s = self.settings
        arm = self.arm
        reach_line = None
        if self.cursor is not None and np.hypot(*(self.cursor - self.target)) > 1e-6:
            reach_line = (self.cursor, self.target)
        q1d, q2d = np.degrees(s.q1), np.degrees(s.q2)
        n_pts = 0 if self.points is None else len(self.points) * self.thinned
        readouts = [
            ("limits", f"q1 {q1d[0]:.0f}..{q1d[1]:.0f} deg, q2 {q2d[0]:.0f}..{q2d[1]:.0f} deg ({s.angles})"),
            ("sweep", f"{n_pts} points, dq1 = {math.degrees(s.dq1):.2f}, dq2 = {math.degrees(s.dq2):.2f} deg"),
            ("area (exact)", f"{self.area:.4f} m^2"),
        ]
        return Frame(scene=self.name, mode="", t=self.t, arm=arm, q=self.q.copy(), qd=np.zeros(2),
                     ee=arm.fk(self.q), torques=arm.gravity(self.q), energy=arm.energy(self.q, np.zeros(2)),
                     target=self.target, cursor=self.cursor, reach_line=reach_line, points=self.points,
                     boundary=self.loops, readouts=readouts,
                     instruction="Move the mouse: the arm reaches the closest workspace point. "
                                 "Edit ranges, dq1, dq2, convention in the panel.")


def _sweep(arm, limits, dq1: float, dq2: float):
    """World points of the joint sweep and the thinning factor applied.

    Steps wider than their joint range are narrowed to the range (one step
    across it) so every edit gives a picture.
    """
    from ... import workspace as ws

    (a1, b1), (a2, b2) = limits.box()
    dq1 = min(dq1, max(b1 - a1, 1e-9))
    dq2 = min(dq2, max(b2 - a2, 1e-9))
    pts = np.asarray(ws.sample(arm, limits, dq1, dq2), float).reshape(-1, 2)
    thin = max(1, int(math.ceil(len(pts) / MAX_POINTS)))
    return pts[::thin], thin
