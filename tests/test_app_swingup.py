"""Lab scene 5, swing-up, headless: the protocol's run, the push, the passive joint, the picture.

References: twolink.realaigym.evaluate (the protocol run by simulate, outside the lab), the arm's
forward kinematics for the goal line, the numpy RK4 step (twolink.integrators.step) for the push,
and the impulse M^-1 J^T f T it should give.
"""

from __future__ import annotations

import numpy as np
import pytest

from twolink import realaigym
from twolink.app import draw
from twolink.app.app import Lab
from twolink.app.scenes.swingup import PUSH_FORCE, PUSH_SECONDS
from twolink.app.script import parse_script
from twolink.app.settings import Settings
from twolink.integrators import step as physics_step

SIZE = (960, 600)


def lab_for(system, **kw):
    s = Settings(scene="swingup")
    s.set("mode", system)
    return Lab(s, headless=True, size=SIZE, **kw)


@pytest.mark.parametrize("system", ["acrobot", "pendubot"])
def test_the_lab_runs_the_protocol_and_the_arm_stays_above_the_line(system):
    lab = lab_for(system)
    rep = lab.run(until=10.0)
    assert rep["system"] == system and rep["passive_joint"] == (1 if system == "acrobot" else 2)
    scene = lab.scene
    T, X, U = scene.run_arrays()
    assert len(T) == 5001 and T[-1] == pytest.approx(10.0)
    # the passive joint got nothing, the active one at most 6 N m
    assert np.all(U[:, scene.passive] == 0.0) and np.max(np.abs(U)) <= 6.0 + 1e-12
    # the lab's run is the protocol's run: the same criteria as realaigym.evaluate (simulate, outside the lab)
    want, res = realaigym.evaluate(realaigym.best_controller(system), system)
    got = rep["realaigym"]
    assert got["success"] and want["success"]
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
    # above the line from the swing-up time on, by the arm's own kinematics (not the criteria's)
    q, _ = realaigym.from_benchmark(X)
    y = realaigym.arm().fk(q)[:, 1]
    up_from = int(round(got["swingup_time"] / 0.002))
    assert up_from < 5000 and np.all(y[up_from:-1] > 0.45) and rep["up"]
    assert rep["tip_height"] == pytest.approx(0.5, abs=2e-3)            # balanced upright
    assert rep["energy"] == pytest.approx(rep["upright_energy"], rel=1e-3)


def test_a_click_pushes_as_the_integrated_torque_pulse_predicts():
    lab = lab_for("acrobot")
    lab.run(until=6.0)                                       # balancing upright
    scene = lab.scene
    sim = scene.sim
    arm = sim.arm
    click = np.array([-0.4, 0.45])
    lab.move(click.tolist())
    q0, qd0 = sim.q.copy(), sim.qd.copy()
    lab.click(click.tolist())
    f = PUSH_FORCE * (click - arm.fk(q0)) / np.hypot(*(click - arm.fk(q0)))
    push = arm.jacobian(q0).T @ f
    assert rep_force(scene) == pytest.approx(f.tolist())
    # the first 2 ms step: the controller's torque is the twin's (the same state at the tick), so the two
    # part by the push's impulse alone, M^-1 J^T f dt (to first order in dt)
    twin = lab_for("acrobot")
    twin.run(until=6.0)
    np.testing.assert_array_equal(twin.scene.sim.q, q0)
    lab.run(until=6.0 + sim.dt)
    twin.run(until=6.0 + sim.dt)
    np.testing.assert_array_equal(sim.tau, twin.scene.sim.tau)
    predicted = np.linalg.solve(arm.mass_matrix(q0), push) * sim.dt
    dqd = sim.qd - twin.scene.sim.qd
    np.testing.assert_allclose(dqd, predicted, rtol=0.02, atol=0.02 * np.abs(predicted).max())
    assert np.abs(predicted).max() > 0.01                  # (3 N at the tip: ~1 rad/s over the pulse)
    # every 2 ms step of the pulse is the numpy RK4 step with the controller's torque plus the push
    q, qd = physics_step(arm, q0, qd0, sim.tau + push, sim.dt)
    np.testing.assert_allclose(np.r_[sim.q, sim.qd], np.r_[q, qd], rtol=0, atol=1e-12)
    for _ in range(int(round(PUSH_SECONDS / sim.dt)) - 1):
        lab.run(until=round(lab.scene.t + sim.dt, 9))
        q, qd = physics_step(arm, q, qd, sim.tau + push, sim.dt)
        np.testing.assert_allclose(np.r_[sim.q, sim.qd], np.r_[q, qd], rtol=0, atol=1e-12)
    # after the pulse: the controller's torque alone
    lab.run(until=round(lab.scene.t + sim.dt, 9))
    q, qd = physics_step(arm, q, qd, sim.tau, sim.dt)
    np.testing.assert_allclose(np.r_[sim.q, sim.qd], np.r_[q, qd], rtol=0, atol=1e-12)
    assert rep_force_none(lab.scene)
    lab.run(until=12.0)
    assert lab.report()["up"]                             # twolink's controller catches it again


def rep_force(scene):
    return list(scene.state()["force"])


def rep_force_none(scene):
    return scene.state()["force"] is None


def test_your_torque_on_the_passive_joint_is_clipped_to_zero_and_said_once():
    def both(t, q, qd, goal, arm):
        return np.array([2.0, -0.5])                   # asks joint 1 (passive in the acrobot) for 2 N m

    lab = lab_for("acrobot", controller=both)
    assert lab.settings.user                           # (a controller given at the start drives at once)
    lab.run(until=1.0)
    scene = lab.scene
    assert scene.user_driving
    np.testing.assert_array_equal(scene.sim.tau, [0.0, -0.5])
    T, X, U = scene.run_arrays()
    assert np.all(U[:, 0] == 0.0) and np.all(U[1:, 1] == -0.5)
    said = [m for _, m in lab.ctx.messages if "clipped to 0" in m]
    assert len(said) == 1 and "joint 1 is passive" in said[0]
    lab.run(until=2.0)
    assert len([m for _, m in lab.ctx.messages if "clipped to 0" in m]) == 1
    assert any("clipped to 0" in text for _, text in scene.snapshot().readouts)


def test_tab_switches_system_and_the_script_and_the_demo_cover_the_scene(tmp_path):
    script, until = type(lab_for("acrobot").scene).demo_script()
    lab = Lab(Settings(scene="swingup"), headless=True, size=SIZE)
    rep = lab.run(until=until, script=script)
    assert rep["system"] == "pendubot" and rep["up"]      # the demo ends on the pendubot, balanced
    lab = Lab(Settings(scene="swingup"), headless=True, size=SIZE)
    rep = lab.run(until=1.0, script=parse_script({"scene": "swingup", "events": [
        {"t": 0.2, "key": "tab"}, {"t": 0.5, "click": [0.3, 0.0]}]}))
    assert rep["mode"] == "pendubot" and rep["t"] == pytest.approx(1.0)
    assert rep["passive_joint"] == 2


def test_the_picture_has_the_line_the_passive_joint_and_the_energy_bar(tmp_path):
    lab = lab_for("acrobot")
    lab.run(until=4.0)
    path = lab.screenshot(str(tmp_path / "swingup.png"))
    import pygame

    img = pygame.image.load(str(path))
    view = lab.window.view
    snap = lab.scene.snapshot()
    # the goal line: green dashes (antialiased) along the row at 0.45 m, and nowhere near 0.35 m
    left, _, width, _ = view.viewport

    def greens(height):
        y = int(round(view.screen_from_world((0.0, height))[1]))
        px = [img.get_at((x, yy)) for x in range(left + width // 2, left + width - 60) for yy in (y - 1, y, y + 1)]
        return sum(c[1] > 90 and c[1] > c[0] + 40 and c[1] > c[2] + 20 for c in px)

    assert greens(0.45) > 100 and greens(0.35) == 0
    # the passive joint (the shoulder) is hollow: the background at its centre ring, no filled joint disc
    c = view.screen_from_world(snap.arm.base)
    assert tuple(img.get_at((int(c[0]) + 4, int(c[1])))[:3]) != draw.JOINT
    # the energy bar's upright mark
    assert snap.energy_level[1] == pytest.approx(lab.scene.energies()[1])
    assert any(tuple(img.get_at((x, yy))[:3]) == draw.GOAL_LINE
               for x in range(left + width - 40, left + width - 10) for yy in range(200, 560))
