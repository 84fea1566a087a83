"""Fuzz: 10,000+ random events through every scene, headless. No exception, always a finite state."""

import numpy as np

from twolink.app.app import Lab, finite
from twolink.app.script import KEY_NAMES
from twolink.app.settings import PARAMS, Settings, check_value

EVENTS_PER_SCENE = 2600
SCENES = ("follow", "wall", "spring", "workspace")


class FuzzClock:
    """Frames of 0 to 4 ms, so a few physics steps run between events."""

    def __init__(self, rng):
        self.rng = rng

    def tick(self, fps_cap=0.0):
        return float(self.rng.uniform(0.0, 0.004))


def random_value(rng, p):
    """A well-typed value for parameter ``p`` (display units), often outside its safe range."""
    if p.kind == "choice":
        return str(rng.choice(p.choices))
    if p.kind == "bool":
        return bool(rng.random() < 0.5) if rng.random() < 0.8 else float(rng.uniform(-5, 40))
    if p.kind in ("vec2", "span"):
        v = sorted(rng.uniform(-400, 400, 2)) if p.kind == "span" else rng.uniform(-6, 6, 2)
        return [float(x) for x in v]
    if p.kind == "int":
        return int(rng.integers(-10, 3000))
    lo = -10.0 if not np.isfinite(p.lo) else p.lo - 0.5 * (p.hi - p.lo)
    hi = 10.0 if not np.isfinite(p.hi) else p.hi * 1.5
    return float(rng.uniform(lo, hi))


def random_point(rng):
    if rng.random() < 0.02:
        return rng.uniform(-60, 60, 2)            # far away (a script can say anything)
    if rng.random() < 0.02:
        return np.zeros(2)                        # exactly at the base
    return rng.uniform(-2.6, 2.6, 2)


def test_fuzz_every_scene(tmp_path):
    rng = np.random.default_rng(20240605)
    lab = Lab(Settings(), headless=True, size=(640, 420), save_dir=tmp_path, clock=FuzzClock(rng))
    keys = [k for k in KEY_NAMES if k not in ("q", "s", "p")]  # quit and file output are tested elsewhere
    kinds = ["move", "click", "right_click", "key", "set", "resize", "frame"]
    weights = np.array([40, 12, 4, 16, 14, 2, 12], float)
    counts = dict.fromkeys(kinds, 0)
    n_events = 0
    for scene in SCENES:
        lab.switch(scene)
        for i in range(EVENTS_PER_SCENE):
            kind = kinds[rng.choice(len(kinds), p=weights / weights.sum())]
            counts[kind] += 1
            if kind == "move":
                lab.move(random_point(rng))
            elif kind == "click":
                lab.click(random_point(rng), 1)
            elif kind == "right_click":
                lab.click(random_point(rng), 3)
            elif kind == "key":
                key = str(rng.choice(keys))
                if key in ("1", "2", "3", "4") and rng.random() < 0.7:
                    key = "tab"                   # mostly stay in this block's scene
                lab.press(key, shift=bool(rng.random() < 0.3))
            elif kind == "set":
                p = PARAMS[rng.integers(len(PARAMS))]
                value = check_value(p.name, random_value(rng, p))   # what a valid script could send
                lab.apply_set({p.name: value})
            elif kind == "resize":
                lab.resize(int(rng.integers(200, 1100)), int(rng.integers(200, 800)))
            lab.frame()
            n_events += 1
            if lab.paused and rng.random() < 0.3:
                lab.press("space")
            assert lab.scene.is_finite(), (scene, i, kind)
            if i % 700 == 0:
                lab.render()                      # rarely: drawing is the slow part
                assert np.all(np.isfinite(lab.view.screen_from_world(lab.scene.snapshot().ee)))
        lab.switch(scene)
        assert finite(lab.report())
    assert n_events >= 10_000
    assert min(counts.values()) > 100
    assert lab.running
    lab.render()
