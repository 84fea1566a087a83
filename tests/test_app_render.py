"""Pictures the lab saves: the arm is drawn where forward kinematics puts it."""

import math

import numpy as np
import pygame
import pytest

from twolink import Arm
from twolink.app import draw
from twolink.app.app import Lab
from twolink.app.settings import Settings


def _pixels(path):
    img = pygame.image.load(str(path))
    return np.transpose(pygame.surfarray.array3d(img), (1, 0, 2))  # (H, W, 3)


@pytest.mark.parametrize("q_deg, size", [((-35.0, 80.0), (1280, 780)), ((200.0, 30.0), (900, 640)),
                                         ((10.0, 150.0), (700, 700))])
def test_screenshot_shows_the_links_at_their_fk_positions(tmp_path, q_deg, size):
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    q = np.radians(q_deg)
    lab = Lab(Settings(scene="follow", trail=False), headless=True, size=size)
    lab.scene.sim.reset(q)                      # put the arm in a known pose
    path = lab.screenshot(tmp_path / "arm.png")
    img = _pixels(path)
    joints = arm.joint_positions(q)            # shoulder, elbow, end effector (world, m)
    for (a, b), colour in (((joints[0], joints[1]), draw.LINK1), ((joints[1], joints[2]), draw.LINK2)):
        for s in (0.3, 0.5, 0.7):
            x, y = np.round(lab.view.screen_from_world(a + s * (b - a))).astype(int)
            assert tuple(img[y, x]) == colour, (s, x, y)
    # The y axis is flipped: the mirror image of the elbow (y -> -y) is not drawn as a link.
    mirror = joints[0] + 0.5 * (joints[1] - joints[0]) * np.array([1.0, -1.0])
    if abs(mirror[1] - 0.5 * joints[1][1]) > 0.1:
        x, y = np.round(lab.view.screen_from_world(mirror)).astype(int)
        assert tuple(img[y, x]) not in (draw.LINK1, draw.LINK2)
    # Scale check independent of the view's own maths: the shoulder-to-elbow pixel distance is l1 * scale.
    p0, p1 = lab.view.screen_from_world(joints[:2])
    assert math.hypot(*(p1 - p0)) == pytest.approx(1.0 * lab.view.scale, rel=1e-12)
    # Auto-fit: the reach disc (1.7 m radius) fills most of the shorter side of the view.
    _, _, vw, vh = lab.view.viewport
    assert 2 * 1.7 * lab.view.scale >= 0.7 * min(vw, vh)


def test_resize_refits_the_view():
    lab = Lab(Settings(scene="follow"), headless=True, size=(1280, 780))
    s0 = lab.view.scale
    lab.resize(800, 500)
    assert lab.surface.get_size() == (800, 500)
    assert lab.view.scale < s0
    # The whole reach disc fits in the smaller view.
    x0, y0, x1, y1 = lab.view.world_bounds()
    assert x0 < -1.7 and x1 > 1.7 and y0 < -1.7 and y1 > 1.7


def test_every_scene_and_the_help_overlay_render(tmp_path):
    lab = Lab(Settings(), headless=True, size=(960, 600), save_dir=tmp_path)
    for key in ("1", "2", "3", "4"):
        lab.press(key)
        lab.move((1.0, 0.4))
        lab.frame()
        path = lab.screenshot()
        assert path.exists() and path.parent == tmp_path
    lab.press("h")
    img = lab.image_array()
    assert img.shape == (600, 960, 3)
    lab.press("escape")
    assert not lab.help


def test_p_saves_a_figure_of_the_history(tmp_path):
    lab = Lab(Settings(scene="follow"), headless=True, size=(640, 420), save_dir=tmp_path)
    lab.move((0.5, 1.2))
    for _ in range(60):
        lab.frame()
    lab.press("p")
    files = sorted(tmp_path.glob("twolink-follow-history-*.png"))
    assert len(files) == 1 and files[0].stat().st_size > 10_000
    hist = lab.scene.history_arrays()
    assert hist["t"].size >= 95 and np.all(np.diff(hist["t"]) > 0)
