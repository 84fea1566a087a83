"""The lab's world/screen map and its fixed-step loop, including fps independence with fake clocks."""

import math

import numpy as np
import pytest

from twolink.app.loop import FixedStepLoop, RateMeter, SimulatedClock
from twolink.app.view import View


# ------------------------------------------------------------------ view
def test_view_flips_y_and_scales():
    v = View((0, 0, 800, 600), scale=100.0, centre=(1.0, 2.0))
    # The centre of the viewport shows the centre point.
    np.testing.assert_allclose(v.screen_from_world([1.0, 2.0]), [400.0, 300.0])
    # One metre up in the world is 100 px *up* on the screen (smaller y).
    np.testing.assert_allclose(v.screen_from_world([1.0, 3.0]), [400.0, 200.0])
    np.testing.assert_allclose(v.screen_from_world([2.5, 2.0]), [550.0, 300.0])


def test_view_round_trip_broadcasts():
    rng = np.random.default_rng(1)
    v = View((30, 10, 640, 480), scale=173.2, centre=(-0.3, 0.8))
    for shape in [(2,), (5, 2), (3, 4, 2)]:
        p = rng.normal(size=shape)
        back = v.world_from_screen(v.screen_from_world(p))
        assert back.shape == shape
        np.testing.assert_allclose(back, p, atol=1e-12)


def test_view_fit_shows_the_whole_disc():
    vp = (0, 0, 970, 780)
    v = View.fit(vp, centre=(0.2, -0.1), radius=1.9, margin=0.05)
    a = np.linspace(0, 2 * np.pi, 200)
    ring = np.stack([0.2 + 1.9 * np.cos(a), -0.1 + 1.9 * np.sin(a)], -1)
    px = v.screen_from_world(ring)
    assert px[:, 0].min() >= 0 and px[:, 0].max() <= 970
    assert px[:, 1].min() >= 0 and px[:, 1].max() <= 780
    # It is as large as the shorter side allows (minus the margins).
    assert px[:, 1].max() - px[:, 1].min() == pytest.approx(780 * 0.9, rel=1e-3)


def test_view_fit_keeps_a_left_strip_clear_when_there_is_room():
    vp = (0, 0, 1000, 600)
    v = View.fit(vp, centre=(0.0, 0.0), radius=1.0, margin=0.05, clear_left=300)
    px = v.screen_from_world(np.stack([np.cos(np.linspace(0, 6.3, 100)), np.sin(np.linspace(0, 6.3, 100))], -1))
    assert px[:, 0].min() >= 300 - 1e-9
    assert px[:, 0].max() <= 1000


def test_view_rejects_bad_scale():
    with pytest.raises(ValueError, match="scale"):
        View((0, 0, 10, 10), scale=0.0)


# ------------------------------------------------------------------ loop
def test_loop_accumulates_fractions_exactly():
    loop = FixedStepLoop(dt=1e-3, max_frame=0.25)
    steps = [loop.advance(1.0 / 60.0) for _ in range(600)]
    # 10 s of 60 fps frames: 16 or 17 steps each, 10 000 in all.
    assert set(steps) <= {16, 17}
    assert loop.steps == 10000
    assert loop.accumulator < loop.dt


def test_loop_give_back_returns_steps_to_the_accumulator():
    loop = FixedStepLoop(dt=1e-3, max_frame=0.25)
    assert loop.advance(0.0175) == 17
    loop.give_back(5)
    # 12 steps simulated; the 5 returned plus the half step left wait in the accumulator.
    assert loop.steps == 12
    assert loop.sim_time == pytest.approx(0.012, abs=1e-15)
    assert loop.accumulator == pytest.approx(0.0055, abs=1e-15)
    # Nothing is lost: the next frame grants the returned steps again.
    assert loop.advance(0.0) == 5
    assert loop.sim_time == pytest.approx(0.017, abs=1e-15)
    assert loop.accumulator == pytest.approx(0.0005, abs=1e-15)
    loop.give_back(0)
    assert loop.steps == 17
    for k in (-1, 18):
        with pytest.raises(ValueError, match=r"k must be an integer in \[0, 17\] \(the steps counted\), got"):
            loop.give_back(k)


def test_loop_hold_and_release_count_steps_as_they_run():
    loop = FixedStepLoop(dt=1e-3, max_frame=0.25)
    assert loop.advance(0.0102) == 10
    acc = loop.accumulator
    loop.hold(10)
    assert loop.steps == 0 and loop.held == 10 and loop.sim_time == 0.0
    loop.release(4)
    assert loop.steps == 4 and loop.held == 6
    assert loop.sim_time == pytest.approx(0.004, abs=1e-15)
    with pytest.raises(ValueError, match=r"k must be an integer in \[0, 6\] \(the steps held\), got 7"):
        loop.release(7)
    with pytest.raises(ValueError, match=r"k must be an integer in \[0, 4\] \(the steps counted\), got 5"):
        loop.hold(5)
    assert loop.accumulator == acc           # holding is bookkeeping of steps, not of time
    # Steps never released (a scripted pause ended the frame) are dropped by the next frame.
    assert loop.advance(0.0008) == 1
    assert loop.held == 0 and loop.steps == 5
    assert loop.accumulator == pytest.approx(0.0002 + 0.0008 - 0.001, abs=1e-15)


def test_loop_clamps_a_stall_and_reports_the_dropped_time():
    loop = FixedStepLoop(dt=1e-3, max_frame=0.25)
    assert loop.advance(5.0) == 250
    assert loop.dropped == pytest.approx(4.75)


def test_clamp_prevents_the_spiral_of_death():
    # Physics that costs 2 ms of wall time per 1 ms step cannot keep up. Without
    # the clamp every frame would have to run more steps than the last; with it
    # the steps per frame stay bounded and the simulation just runs slow.
    loop = FixedStepLoop(dt=1e-3, max_frame=0.1)
    cost = {"last": 0}
    clock = SimulatedClock(work=lambda: 0.005 + 2e-3 * cost["last"])
    per_frame = []
    for _ in range(200):
        n = loop.advance(clock.tick(60))
        cost["last"] = n
        per_frame.append(n)
    assert max(per_frame) <= 100
    assert loop.sim_time < clock.now  # slower than real time, by design, instead of freezing


def test_rate_meter_fps_and_real_time_factor():
    m = RateMeter(window=1.0)
    for _ in range(300):
        m.record(1 / 100, 1 / 200)
    assert m.fps == pytest.approx(100.0, rel=0.02)
    assert m.real_time_factor == pytest.approx(0.5, rel=1e-9)


def _frame_pattern(kind, rng):
    if kind == "steady":
        return lambda: 0.0
    if kind == "uneven":      # fast frames with random hiccups
        return lambda: rng.uniform(0.0, 0.045) if rng.random() < 0.5 else 0.0
    if kind == "slow":        # 5 to 12 fps
        return lambda: rng.uniform(0.08, 0.2)
    raise AssertionError(kind)


@pytest.mark.parametrize("cap", [30, 60, 144, 0])
@pytest.mark.parametrize("kind", ["steady", "uneven", "slow"])
def test_motion_of_tf_takes_tf_of_wall_time_at_any_frame_rate(cap, kind):
    """A ComputedTorque motion of tf = 1 s, driven by the lab's loop under a fake clock.

    At every frame the simulated time since the click equals the (fake) wall
    time since the click to within one physics step, whatever the cap and the
    frame pattern; so the motion ends after tf of wall time. The frame that
    shows the arrival comes at most one frame later.
    """
    from twolink.app.app import Lab
    from twolink.app.settings import Settings

    rng = np.random.default_rng(hash((cap, kind)) % 2**32)
    work = _frame_pattern(kind, rng)
    if cap == 0 and kind == "steady":
        work = lambda: 0.0007  # noqa: E731  an uncapped fast machine: 0.7 ms frames
    clock = SimulatedClock(work=work)
    lab = Lab(Settings(scene="follow", follow_mode="dynamic", tf=1.0, fps=cap), headless=True, clock=clock,
              size=(640, 420))
    for _ in range(3):
        lab.frame()
    wall0, sim0 = clock.now, lab.time
    lab.move((0.4, 1.3))
    ctrl = lab.scene.sim.controller
    t_end = ctrl.t_end
    assert t_end == pytest.approx(lab.scene.sim.t + 1.0)
    arrived_wall = None
    worst = 0.0
    while arrived_wall is None:
        lab.frame()
        worst = max(worst, abs((lab.time - sim0) - (clock.now - wall0)))
        if lab.scene.sim.t >= t_end - 1e-12:
            # Wall time at which the simulation crossed t_end inside this frame.
            arrived_wall = clock.now - (lab.scene.sim.t - t_end) - wall0
    assert worst <= lab.loop.dt + 1e-9
    assert arrived_wall == pytest.approx(1.0, rel=0.02)
    assert abs(arrived_wall - 1.0) <= lab.loop.dt + 1e-9
    np.testing.assert_allclose(lab.scene.sim.arm.fk(lab.scene.sim.q), [0.4, 1.3], atol=1e-3)


def test_scripted_runs_do_not_depend_on_the_frame_rate():
    """The same script gives the same physics at any fps: events land at their simulated times."""
    from twolink.app.app import Lab
    from twolink.app.script import parse_script
    from twolink.app.settings import Settings

    script = parse_script({"scene": "follow", "events": [
        {"t": 0.1, "move": [1.2, 0.3]}, {"t": 0.45, "move": [0.2, 1.4]}, {"t": 0.9, "key": "tab"},
        {"t": 0.95, "move": [-0.8, 0.9]}]})
    reports = {}
    for fps in (60, 30, 144, 0):
        lab = Lab(Settings(fps=fps), headless=True, size=(640, 420))
        reports[fps] = lab.run(until=1.5, script=script)
        assert reports[fps]["frames"] == math.ceil(1.5 * (fps or 500) - 1e-9)
    a = reports[60]
    for fps in (30, 144, 0):
        b = reports[fps]
        np.testing.assert_allclose(a["q"], b["q"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(a["torques"], b["torques"], rtol=0, atol=1e-9)
        assert b["t"] == pytest.approx(1.5)
        assert b["events_handled"] == 4


@pytest.mark.parametrize("scripted", [False, True])
def test_until_stops_on_the_step_and_keeps_the_rest_in_the_accumulator(scripted):
    """``run(until=...)`` ends exactly at ``until``; the surplus steps of the last frame go back to the loop."""
    from twolink.app.app import Lab
    from twolink.app.script import parse_script
    from twolink.app.settings import Settings

    clock = SimulatedClock()
    lab = Lab(Settings(fps=60), headless=True, size=(640, 420), clock=clock)
    script = parse_script({"events": [{"t": 0.05, "move": [1.2, 0.3]}]}) if scripted else None
    rep = lab.run(until=0.105, script=script)
    assert lab.loop.steps == 105 and rep["t"] == pytest.approx(0.105, abs=1e-12)
    assert rep["frames"] == 7                                  # 7 frames of 1/60 s cover 0.105 s
    assert lab.loop.held == 0
    # Wall time = simulated time + what waits in the accumulator.
    assert lab.loop.sim_time + lab.loop.accumulator == pytest.approx(clock.now, abs=1e-12)
    assert lab.loop.accumulator == pytest.approx(7 / 60 - 0.105, abs=1e-12)
