"""The hand-off of a scene's arm to your controller, and the history columns, in a headless lab.

The hand-off assigns the simulator's controller once when it starts and once
when it ends; between those, frames step whichever controller drives, with no
assignment around the steps. Checked with a Simulator whose ``controller``
attribute counts its assignments.
"""

from __future__ import annotations

import numpy as np
import pytest

from twolink import Arm
from twolink.app.app import Lab
from twolink.app.scenes.base import HISTORY_COLUMNS, HISTORY_WIDTH, History
from twolink.app.settings import Settings
from twolink.sim import Simulator

ARM = Arm(1.0, 0.7, 1.0, 1.0)


def pd(t, q, qd, goal, arm):
    q_goal = arm.ik_near(goal.target, q)
    return 400.0 * (q_goal - q) - 40.0 * np.asarray(qd) + arm.gravity(q)


class CountingSimulator(Simulator):
    """A Simulator that records every assignment of its controller (``None`` when outside a step)."""

    log: list = []
    stepping = False

    def __setattr__(self, name, value):
        if name == "controller":
            CountingSimulator.log.append(("in step" if CountingSimulator.stepping else "between", value))
        super().__setattr__(name, value)

    def step(self, n=1):
        CountingSimulator.stepping = True
        try:
            return super().step(n)
        finally:
            CountingSimulator.stepping = False


@pytest.mark.parametrize("scene", ["follow", "wall", "spring"])
def test_the_controller_is_assigned_when_the_hand_off_starts_and_ends_never_around_steps(monkeypatch, scene):
    monkeypatch.setattr("twolink.sim.Simulator", CountingSimulator)
    CountingSimulator.log = []
    lab = Lab(Settings(scene=scene), headless=True, size=(640, 420), controller=pd, compare=True)
    lab.move((0.8, 0.9))
    if scene == "wall":
        lab.click((0.8, 0.9))                       # stage 1: nothing for yours to do; then back to stage 0
        lab.press("escape")
    sim = lab.scene.sim
    lab.run(until=0.3)
    assert lab.scene.user_driving and sim.controller is lab.user
    assert lab.scene.ghost is not None and lab.scene.ghost.controller is not lab.user
    before = len(CountingSimulator.log)
    lab.run(until=0.6)                              # 18 frames of yours driving: no assignment at all
    assert CountingSimulator.log[before:] == []
    lab.press("c")                                  # back to twolink's own: assigned once, outside a step
    lab.run(until=0.7)
    assert not lab.scene.user_driving and sim.controller is lab.scene.own
    new = [entry for entry in CountingSimulator.log[before:] if entry[1] is not None]
    assert [where for where, _ in new if where == "in step"] == []
    assert sum(1 for _, c in new if c is lab.scene.own) >= 1 and lab.user not in [c for _, c in new]
    lab.press("c")
    lab.run(until=0.8)
    assert sim.controller is lab.user


def test_history_rows_have_the_named_columns_and_match_the_state_at_each_sample():
    lab = Lab(Settings(scene="follow"), headless=True, size=(640, 420))
    lab.move((0.3, 1.2))
    lab.run(until=0.5)                              # samples every 10 ms: the last one at the last step
    hist = lab.scene.history_arrays()
    assert HISTORY_WIDTH == 13 and [n for n, _ in HISTORY_COLUMNS] == [k for k in hist if k != "force_label"]
    assert hist["t"].shape == (50,) and all(hist[n].shape == (50, 2) for n, _ in HISTORY_COLUMNS[1:])
    sim = lab.scene.sim
    assert hist["t"][-1] == pytest.approx(lab.scene.t, abs=1e-12)
    np.testing.assert_array_equal(hist["q"][-1], sim.q)
    np.testing.assert_array_equal(hist["qd"][-1], sim.qd)
    np.testing.assert_array_equal(hist["tau"][-1], sim.tau)
    target = lab.scene.state()["target"]
    np.testing.assert_allclose(hist["ee_error"][-1], ARM.fk(sim.q) - target, atol=1e-12)
    assert np.all(np.isnan(hist["ghost_ee_error"])) and np.all(hist["force"] == 0.0)


def test_history_refuses_a_column_it_does_not_have():
    h = History()
    with pytest.raises(ValueError, match="no column 'speed'"):
        h.record(t=0.0, q=0, qd=0, tau=0, ee_error=0, force=0, ghost_ee_error=0, speed=1.0)
    with pytest.raises(KeyError):
        h.record(t=0.0, q=0)
