"""Notebook animations of a run (twolink.plotting.animate, Result.animate, a Result's HTML repr)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import twolink
from twolink.plotting.animate import animate, frame_times

ARM = twolink.Arm(1.0, 0.7, 1.0, 1.0)


@pytest.fixture(scope="module")
def run():
    return twolink.simulate(ARM, twolink.ComputedTorque(target=(1.2, 0.5), tf=0.5), q0=(0.0, 1.5), duration=0.8)


def test_frame_times_sample_simulated_time_and_speed_up_long_runs():
    t = np.arange(0, 2001) * 1e-3                       # 2 s at 1 ms
    idx, speed = frame_times(t, fps=10.0, max_frames=100)
    assert speed == 1.0 and len(idx) == 21
    np.testing.assert_allclose(t[idx], np.linspace(0.0, 2.0, 21), atol=1e-12)
    idx, speed = frame_times(t, fps=50.0, max_frames=20)   # 101 frames wanted, 20 allowed
    assert len(idx) == 20 and speed == pytest.approx(101 / 20)
    assert idx[0] == 0 and idx[-1] == 2000 and np.all(np.diff(idx) > 0)
    with pytest.raises(ValueError, match="fps must be > 0, got 0"):
        frame_times(t, fps=0.0, max_frames=10)
    with pytest.raises(ValueError, match="max_frames must be an integer >= 2, got 1"):
        frame_times(t, fps=10.0, max_frames=1)
    with pytest.raises(ValueError, match=r"frame must be in \[0, 8\], got 9"):
        animate(twolink.simulate(ARM, None, q0=(0.0, 0.0), duration=0.8), fps=10.0).draw_frame(9)


def test_each_frame_draws_the_arm_where_the_run_had_it(run):
    anim = animate(run, fps=10.0, max_frames=50)
    idx, _ = frame_times(run.t, 10.0, 50)
    assert anim.frames == len(idx) == 9
    links = next(line for line in anim.figure.axes[0].lines if line.get_marker() == "o" and line.get_linestyle() == "-")
    for f in (0, 4, anim.frames - 1):
        anim.draw_frame(f)
        x, y = links.get_data()
        np.testing.assert_allclose(np.stack([x, y], axis=-1), ARM.joint_positions(run.q[idx[f]]), atol=1e-12)
    # The goal comes from the controller's description.
    marks = [line for line in anim.figure.axes[0].lines if line.get_marker() == "x"]
    np.testing.assert_allclose(np.ravel(marks[0].get_data()), [1.2, 0.5])


def test_the_html_player_is_self_contained(run):
    html = run.animate(max_frames=6).to_jshtml()
    frames = re.findall(r"data:image/png;base64,", html)
    assert len(frames) == 6
    assert not re.search(r"https?://", html), "the player must not fetch anything (an icon font from a CDN)"
    assert "fa fa-" not in html and "&#x25B6;" in html          # play button drawn with a character
    assert run._repr_html_().count("data:image/png;base64,") == len(run.animate().to_jshtml().split(
        "data:image/png;base64,")) - 1


def test_a_wall_run_shows_the_wall_and_the_force_on_it():
    wall = twolink.Wall((1.2, -1.0), (1.2, 1.0))
    res = twolink.simulate(ARM, twolink.WallPush(wall, point=(1.2, 0.3), force=10.0), q0=(0.0, np.pi / 2),
                           duration=2.5, env=twolink.Env([wall]))
    anim = res.animate(max_frames=10)
    ax = anim.figure.axes[0]
    wall_line = next(line for line in ax.lines if line.get_linewidth() == 4)
    np.testing.assert_allclose(np.stack(wall_line.get_data(), axis=-1), [[1.2, -1.0], [1.2, 1.0]])
    anim.draw_frame(anim.frames - 1)
    force = next(line for line in ax.lines if line.get_color() == "tab:green" and line.get_linewidth() == 2.5)
    x, y = force.get_data()
    # From the tip along the force on the wall (+x, normal to it).
    np.testing.assert_allclose([x[0], y[0]], res.ee[-1], atol=1e-12)
    assert x[1] > x[0] and abs(y[1] - y[0]) < 1e-9
