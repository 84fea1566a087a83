"""Far points and big numbers (issue 13, item 5): the closest-point and IK code takes any finite target, and
every line the lab draws is clipped to the view.

The old code squared the target's coordinates: ``twolink reach 1e200 0``, ``simulate follow --target 1e200 0``
and a lab ``move = [1e300, 1e300]`` ended in an OverflowError traceback, and ``Arm.ik`` warned of an overflow.
The lab drew the dashed out-of-reach line dash by dash without clipping it: 9 s for a cursor at (1e5, 1e5),
for ever at 1e10.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import twolink as tl
from twolink.cli import main
from twolink.workspace import JointLimits, closest_reachable, contains

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
MINI = JointLimits((math.radians(35), math.radians(145)), (math.radians(35), math.radians(145)), "absolute")
LIMITS = [None, MINI, JointLimits((-0.5, 2.0), (0.3, 2.5))]


def _dense_boundary(arm, limits):
    """Points of the workspace's boundary, sampled finely (an independent candidate set)."""
    from twolink.workspace import boundary

    return np.concatenate([np.asarray(a.points(max_step=math.radians(0.02)), float)
                           for a in boundary(arm, limits).arcs])


def _far_metric(p, x):
    """d^2 / r - r for target p and points x: orders candidates like the distance, without squaring p."""
    s = np.max(np.abs(p))
    u = (p / s) / np.hypot(*(p / s))
    r = s * np.hypot(*(p / s))
    return np.sum(x * x, axis=-1) / r - 2.0 * (x @ u)


@settings(max_examples=60, deadline=None)
@given(exp=st.floats(0.0, 308.0), angle=st.floats(-math.pi, math.pi), which=st.sampled_from([0, 1, 2]))
def test_closest_reachable_takes_any_finite_target(exp, angle, which):
    limits = LIMITS[which]
    r = 10.0 ** exp
    p = np.array([r * math.cos(angle), r * math.sin(angle)])
    if not np.all(np.isfinite(p)):
        return
    res = closest_reachable(ARM, p, limits)                        # no warning: warnings are errors here
    vec = closest_reachable(ARM, np.stack([p, p, np.zeros(2)]), limits)
    np.testing.assert_allclose(vec.point[0], res.point, atol=1e-12)
    assert np.all(np.isfinite(res.point)) and np.all(np.isfinite(res.q))
    assert bool(contains(ARM, res.point, limits))
    np.testing.assert_allclose(ARM.fk(res.q), res.point, atol=1e-12)
    if res.reachable:
        np.testing.assert_allclose(res.point, p, atol=1e-12)
        return
    # The answer is at least as close as every point of a dense sample of the boundary (to its spacing).
    cand = _dense_boundary(ARM, limits)
    if r > 1e3:
        best = _far_metric(p, cand).min()
        assert _far_metric(p, res.point[None, :])[0] <= best + 1e-6
    else:
        best = np.hypot(*(cand - p).T).min()
        assert res.distance <= best + 1e-6
        assert res.distance == pytest.approx(np.hypot(*(res.point - p)), rel=1e-12)
    assert res.distance >= 0.0


def test_a_far_target_goes_to_the_support_point_of_the_workspace():
    # Straight out along +x the closest point of the annulus is the stretched arm, at any distance.
    for x in (10.0, 1e8, 1e200, 1.7e308):
        res = closest_reachable(ARM, (x, 0.0))
        np.testing.assert_allclose(res.point, [1.7, 0.0], atol=1e-12)
        assert res.distance == pytest.approx(x - 1.7, rel=1e-15)
    # Beyond the float range the distance is inf, honestly, not an overflow.
    assert closest_reachable(ARM, (-1.7e308, 1.7e308)).distance == math.inf


def test_ik_of_a_far_target_is_out_of_reach_without_an_overflow():
    with pytest.raises(tl.UnreachableError, match=r"point \(1e\+200, 0\) is out of reach: its distance 1e\+200 m"):
        ARM.ik((1e200, 0.0))
    with pytest.raises(tl.UnreachableError):
        ARM.ik_near(np.array([[1e300, 1e300], [1.0, 0.0]]), np.zeros((2, 2)))


@pytest.mark.parametrize("argv", [
    ["reach", "1e200", "0"],
    ["reach", "1e300", "1e300", "--preset", "mini-project"],
    ["reach", "-1.7e308", "1.7e308", "--json"],
    ["simulate", "follow", "--target", "1e200", "0", "--duration", "0.2"],
    ["simulate", "follow", "--target", "1e200", "0", "--mode", "kinematic", "--steps", "3"],
])
def test_cli_far_targets(capsys, argv):
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err == ""


# ---------------------------------------------------------------- drawing
class Count:
    """Counts the pygame drawing calls made while it is active; fails (instead of hanging) past ``budget``."""

    def __init__(self, monkeypatch, budget=100_000):
        import pygame

        self.calls = 0
        self.budget = budget
        for mod, names in ((pygame.draw, ("aaline", "line", "lines", "aalines", "polygon", "circle")),
                           (pygame.gfxdraw, ("filled_circle", "aacircle"))):
            for name in names:
                real = getattr(mod, name)
                monkeypatch.setattr(mod, name, self._wrap(real))

    def _wrap(self, real):
        def call(*a, **k):
            self.calls += 1
            if self.calls > self.budget:
                raise AssertionError(f"more than {self.budget} drawing calls: a line is drawn without clipping")
            return real(*a, **k)
        return call


@pytest.mark.parametrize("far", [1e5, 1e10, 1e300])
def test_drawing_lines_to_far_points_is_clipped(monkeypatch, far):
    import pygame

    from twolink.app import draw

    surface = pygame.Surface((640, 420))
    count = Count(monkeypatch)
    draw.draw_dashed(surface, (255, 0, 0), (100.0, 100.0), (far, far * 0.7), 6, 4)
    assert 5 < count.calls < 200                  # the dashes across the window, not 1e9 of them
    for fn in (lambda: draw.thick_line(surface, (255, 0, 0), (100.0, 100.0), (far, -far), 8.0),
               lambda: draw.polyline(surface, (255, 0, 0), [(0.0, 0.0), (far, 10.0), (300.0, 300.0)], width=2),
               lambda: draw.arrow(surface, (far, far), (far + 50.0, far)),
               lambda: draw.ring(surface, (255, 0, 0), (far, 0.0), 5.0),
               lambda: draw.disc(surface, (255, 0, 0), (100.0, 100.0), far)):
        count.calls = 0
        fn()
        assert count.calls < 20


def test_a_clipped_dashed_line_looks_like_the_whole_one():
    import pygame

    from twolink.app import draw

    def old_dashed(surface, colour, p0, p1, dash, gap):     # the old dash-by-dash loop, for the picture
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        length = math.hypot(*(p1 - p0))
        u = (p1 - p0) / length
        s = 0.0
        while s < length:
            e = min(s + dash, length)
            pygame.draw.aaline(surface, colour, tuple(p0 + u * s), tuple(p0 + u * e))
            s = e + gap

    for p0, p1 in (((-300.0, -50.0), (900.0, 500.0)), ((50.0, 60.0), (600.0, 400.0)),
                   ((320.0, -700.0), (320.0, 900.0))):
        a, b = pygame.Surface((640, 420)), pygame.Surface((640, 420))
        draw.draw_dashed(a, (255, 200, 0), p0, p1, 6, 4)
        old_dashed(b, (255, 200, 0), p0, p1, 6, 4)
        pa, pb = pygame.surfarray.array3d(a).astype(int), pygame.surfarray.array3d(b).astype(int)
        differ = np.any(np.abs(pa - pb) > 40, axis=-1)
        assert differ.sum() <= 0.02 * np.any(pb > 0, axis=-1).sum() + 4


def test_a_lab_frame_with_a_far_cursor_draws_a_bounded_number_of_shapes(monkeypatch):
    from twolink.app.app import Lab
    from twolink.app.settings import Settings

    for scene in ("follow", "wall", "spring", "workspace"):
        lab = Lab(Settings(scene=scene), headless=True, size=(640, 420))
        lab.render()
        count = Count(monkeypatch)
        lab.render()
        base = count.calls
        for p in ((1e5, 1e5), (1e10, 1e10), (1e300, -1e300)):
            lab.move(p)
            lab.click(p)
            lab.frame()
            count.calls = 0
            lab.render()
            assert count.calls < base + 2000, (scene, p, count.calls)
            assert lab.scene.is_finite()
        monkeypatch.undo()
