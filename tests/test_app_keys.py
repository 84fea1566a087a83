"""The one key table (app/keys.py) against the handlers, the help overlay, the panel and scripts.

Checked two ways: from the table (every key has a handler, a help line and a
script name, and nothing else has), and by behaviour in a headless lab (every
key in the table does something observable; every other key does nothing).
"""

from __future__ import annotations

import json

import numpy as np
import pygame
import pytest

from twolink.app import hud, keys, script
from twolink.app.app import Lab
from twolink.app.input import ToggleBox
from twolink.app.script import parse_script
from twolink.app.settings import Settings


@pytest.fixture(scope="module", autouse=True)
def _video():
    # pygame.key.name and key_code want the video subsystem (the dummy driver in the tests).
    pygame.display.init()
    yield
    pygame.display.quit()


@pytest.fixture
def lab(tmp_path):
    lab = Lab(Settings(), headless=True, size=(900, 600), save_dir=tmp_path)
    lab.move((1.2, 0.3))
    for _ in range(3):
        lab.frame()
    return lab


def all_pygame_key_names() -> set[str]:
    return {pygame.key.name(getattr(pygame, n)) for n in dir(pygame) if n.startswith("K_")} - {""}


def observable(lab) -> str:
    """Everything a key could change that a user (or a report) can see."""
    state = {
        "settings": {k: repr(v) for k, v in vars(lab.settings).items()},
        "scene": lab.scene.name, "paused": lab.paused, "help": lab.help, "running": lab.running,
        "selected": lab.panel.selected, "messages": [m for _, m in lab.ctx.messages],
        "files": sorted(p.name for p in lab.save_dir.iterdir()) if lab.save_dir.exists() else [],
        "report": lab.scene.report(),
    }
    return json.dumps(state, sort_keys=True, default=lambda v: np.asarray(v).tolist())


# ------------------------------------------------------------------ from the table
def test_every_key_name_is_bound_once_and_spelled_as_pygame_spells_it():
    names = [n for key in keys.KEYS for n in key.names]
    assert len(names) == len(set(names)) == len(keys.KEY_NAMES)
    for name in names:
        assert pygame.key.name(pygame.key.key_code(name)) == name


def test_every_key_has_a_handler_and_every_handler_a_key(lab):
    assert set(lab.key_handlers) == set(keys.KEY_NAMES)
    assert all(lab.key_handlers[name] is keys.KEY_BY_NAME[name].handler for name in keys.KEY_NAMES)
    # The table holds the handlers themselves: every handler function of keys.py is in it, and the lab
    # has no key_* methods besides (nothing is bound by name).
    handlers = {v for n, v in vars(keys).items() if callable(v) and n.startswith("_") and not n.startswith("__")
                and getattr(v, "__module__", None) == keys.__name__ and n != "_help_rows"}
    assert handlers == {key.handler for key in keys.KEYS}
    assert not [m for m in dir(Lab) if m.startswith("key_") and m != "key_handlers"]


def test_scripts_accept_exactly_the_table_keys():
    assert script.KEY_NAMES == keys.KEY_NAMES
    events = [{"t": 0.0, "key": name} for name in keys.KEY_NAMES]
    assert [e.value for e in parse_script({"events": events}).events] == list(keys.KEY_NAMES)
    for name in sorted(all_pygame_key_names() - set(keys.KEY_NAMES))[:40]:
        with pytest.raises(ValueError, match="field 'key' must be one of"):
            parse_script({"events": [{"t": 0.0, "key": name}]})


# How help writes a pygame key name, where the label alone does not show it.
SPELLED = {"escape": "Esc", "page up": "PgUp", "page down": "PgDn", "1": "1 2 3 4", "2": "1 2 3 4",
           "3": "1 2 3 4", "4": "1 2 3 4"}


def test_help_lists_every_key_and_only_the_table_keys():
    key_rows = hud.HELP[:len(keys.HELP_ROWS)]
    assert key_rows == list(keys.HELP_ROWS)
    assert hud.HELP[len(keys.HELP_ROWS)] == ("", "")                  # then the scene hints
    assert [k for k, _ in hud.HELP[len(keys.HELP_ROWS) + 1:] if k] == ["follow", "wall", "spring", "workspace",
                                                                        "swingup"]
    labels = [key.label for key in keys.KEYS]
    for key in keys.KEYS:
        row = next(r for r in key_rows if key.label in r[0].split("  ") or r[0] == key.label)
        assert row[1] == key.help and key.help
        for name in key.names:
            shown = SPELLED.get(name, name.title() if len(name) > 1 else name.upper())
            assert shown in f"{row[0]} {row[1]}", (name, row)
    # Every row's key column is made of table labels, nothing written by hand.
    for label, _ in key_rows:
        assert all(part in labels for part in label.split("  ")), label
    assert ("T  E  B", "toggle trail, manipulability ellipse, workspace boundary") in key_rows


def test_panel_toggles_are_the_toggle_keys():
    toggles = [(k.toggle.attr, k.label, k.toggle.panel) for k in keys.KEYS if k.toggle is not None]
    assert hud.TOGGLES == toggles
    assert [attr for attr, _, _ in toggles] == ["trail", "ellipse", "boundary", "use_limits", "user", "compare"]
    for attr, _, _ in toggles:
        assert isinstance(getattr(Settings(), attr), bool)


# ------------------------------------------------------------------ by behaviour
def _prepare(lab, name):
    """A state in which ``name`` has something to do."""
    if name in ("1", "2", "3", "4"):
        lab.switch("spring" if name != "3" else "wall")
    elif name == "escape":
        lab.help = True
    elif name in ("left", "right", "page up", "page down"):
        lab.panel.selected = 3                      # follow: tf, in the middle of its range


@pytest.mark.parametrize("shift", [False, True])
def test_every_table_key_does_something_observable(lab, shift):
    for name in keys.KEY_NAMES:
        lab.running = True
        _prepare(lab, name)
        before = observable(lab)
        lab.press(name, shift=shift)
        lab.frame()
        assert observable(lab) != before, name


def test_keys_outside_the_table_do_nothing(lab):
    others = sorted(all_pygame_key_names() - set(keys.KEY_NAMES))
    assert len(others) > 100
    before = observable(lab)
    for name in others:
        for shift in (False, True):
            lab.press(name, shift=shift)
            assert observable(lab) == before, (name, shift)


def test_representative_keys_do_what_help_says(lab):
    s = lab.settings
    lab.press("3")
    assert lab.scene.name == "spring"
    lab.press("tab")
    assert s.spring_mode == "drag"
    lab.press("1")
    lab.press("space")
    assert lab.paused and lab.ctx.messages[-1][1] == "paused"
    lab.press("space")
    assert not lab.paused and lab.ctx.messages[-1][1] == "running"
    lab.press("h")
    assert lab.help
    lab.press("escape")
    assert not lab.help
    lab.press("l")
    assert s.use_limits and lab.ctx.messages[-1][1] == "joint ranges in every scene: on"
    lab.press("e")
    assert s.ellipse and lab.ctx.messages[-1][1] == "manipulability ellipse: on"
    lab.press("w")                                  # W (weight): G is the compare ghost
    assert not s.gravity and lab.ctx.arm.g == 0.0 and lab.ctx.messages[-1][1] == "gravity off"
    lab.press("g")
    assert s.compare and lab.ctx.messages[-1][1].startswith("compare ghost: on")
    lab.panel.selected = 3
    assert lab.panel.selected_row("follow") == ("tf", None)
    lab.press("right")
    assert s.tf == pytest.approx(1.1)
    lab.press("page down")                          # big step: 10 x 0.1 s
    assert s.tf == pytest.approx(0.1)
    lab.press("up")
    assert lab.panel.selected_row("follow") == ("path", None)
    lab.press("s")
    assert lab.ctx.messages[-1][1].startswith("screenshot saved to ") and list(lab.save_dir.glob("*.png"))
    lab.press("q")
    assert not lab.running


def test_escape_steps_back_in_the_wall_scene(lab):
    lab.press("2")
    lab.click((1.0, 0.8))                            # 1: stop
    lab.click((1.5, -0.6))                           # 2: first end
    assert lab.scene.report()["stage"] == 2
    lab.press("escape")
    assert lab.scene.report()["stage"] == 1


def _hold(t, q, qd, goal, arm):
    return arm.gravity(q)


def test_panel_toggle_clicks_press_the_toggle_keys(lab):
    lab.load_controller(_hold)      # C needs a controller of yours to switch to
    lab.render()
    for attr, _, _ in hud.TOGGLES:
        rect = next(r for r, action in lab.panel.regions if action == ToggleBox(attr))
        before = getattr(lab.settings, attr)
        assert lab.panel_click(rect.center)
        assert getattr(lab.settings, attr) is (not before)
        lab.render()
