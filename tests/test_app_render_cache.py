"""The lab's render caches never change the picture.

The background layer (grid, workspace points and boundary, annulus, wall),
the text and box caches of the HUD and the trail's skipping of hidden
segments must give exactly the pixels of drawing everything afresh, also
right after the things they cache have changed.
"""

import math

import numpy as np
import pygame
import pytest

from twolink.app import draw, hud
from twolink.app.app import Lab
from twolink.app.settings import Settings


def _image(lab):
    return np.transpose(pygame.surfarray.array3d(lab.surface), (1, 0, 2)).copy()


def _fresh_image(lab):
    """The same frame drawn without any cache: grid and walls drawn directly, text rendered anew."""
    background = lab.background
    for cache in (hud._TEXT, hud._SIZE, hud._WRAP, hud._BOXES):
        cache.clear()
    hud._LAST_LINES[:] = [None] * 4
    lab.panel._key = None
    lab.background = None
    try:
        lab.render()
        return _image(lab)
    finally:
        lab.background = background


def _check(lab, what):
    lab.render()
    cached = _image(lab)
    fresh = _fresh_image(lab)
    diff = np.any(cached != fresh, axis=-1)
    assert not diff.any(), f"{what}: {int(diff.sum())} pixels differ from a fresh drawing"


def _frames(lab, n, path=None):
    for i in range(n):
        if path is not None:
            lab.move(path(i))
        lab.frame()


def _circle(cx, cy, r):
    return lambda i: (cx + r * math.cos(0.07 * i), cy + r * math.sin(0.07 * i))


def test_cached_frames_equal_fresh_drawings_through_every_scene():
    lab = Lab(Settings(scene="follow"), headless=True, size=(1000, 640))
    _frames(lab, 40, _circle(1.0, 0.6, 0.3))
    _check(lab, "follow, moving")
    for key in ("e", "b"):        # ellipse, then the reach annulus enters the background
        lab.press(key)
        _check(lab, f"follow after {key!r}")
    lab.press("tab")
    lab.move((2.6, 1.4))           # out of reach, kinematic
    _frames(lab, 30)
    _check(lab, "follow, kinematic, out of reach")
    lab.press("b")
    _check(lab, "annulus off again")
    lab.press("2")
    for p in ((1.0, 0.5), (1.3, -0.5)):
        lab.click(p)
        _frames(lab, 5)
    lab.move((1.3, 0.8))
    _check(lab, "wall preview")
    lab.click((1.3, 1.0))
    _check(lab, "wall placed")     # the wall enters the background
    lab.click((1.3, 0.4))
    _frames(lab, 150)
    _check(lab, "pushing, arm at rest")
    lab.click((0.5, 0.5))          # click 5: the wall goes away
    _check(lab, "wall removed")
    lab.press("3")
    lab.click((0.6, 1.2))
    _frames(lab, 20)
    _check(lab, "spring, moving to a target")
    lab.press("tab")
    lab.click((1.0, 0.8))
    _frames(lab, 30, _circle(1.0, 0.6, 0.3))
    _check(lab, "spring, drag")
    lab.press("4")
    _frames(lab, 5, _circle(0.5, 0.9, 0.3))
    _check(lab, "workspace")
    lab.apply_set({"angles": "relative"})   # new points and boundary arrays
    _frames(lab, 2)
    _check(lab, "workspace, other convention")
    lab.apply_set({"l1": 1.2})
    _frames(lab, 2)
    _check(lab, "workspace, longer link")
    lab.resize(760, 520)
    _check(lab, "resized")
    lab.press("h")
    _check(lab, "help")
    lab.press("h")
    _check(lab, "help closed")


def _naive_trail(surface, pts):
    """The trail as first written: every segment, in order."""
    n = len(pts)
    for i in range(1, n):
        f = i / n
        colour = tuple(int(draw.BG[c] + (draw.TRAIL[c] - draw.BG[c]) * f * 0.8) for c in range(3))
        pygame.draw.aaline(surface, colour, (float(pts[i - 1][0]), float(pts[i - 1][1])),
                           (float(pts[i][0]), float(pts[i][1])))


@pytest.mark.parametrize("seed", range(6))
def test_trail_skips_only_segments_that_are_painted_over(seed):
    rng = np.random.default_rng(seed)
    # Runs of repeated points (an arm at rest), short moves and jumps, fractional pixel positions.
    pts = [rng.uniform(5.0, 75.0, 2)]
    while len(pts) < 200:
        kind = rng.integers(3)
        if kind == 0:
            pts += [pts[-1].copy() for _ in range(int(rng.integers(1, 30)))]
        elif kind == 1:
            pts.append(pts[-1] + rng.normal(0.0, 0.4, 2))
        else:
            pts.append(rng.uniform(5.0, 75.0, 2))
    pts = np.clip(np.array(pts[:200]), 1.0, 79.0)
    a = pygame.Surface((80, 80))
    b = pygame.Surface((80, 80))
    for s in (a, b):
        s.fill(draw.BG)
        pygame.draw.line(s, (90, 100, 120), (0, 40), (80, 40), 3)   # something under the trail
    draw._draw_trail(a, pts)
    _naive_trail(b, pts)
    np.testing.assert_array_equal(pygame.surfarray.array3d(a), pygame.surfarray.array3d(b))
