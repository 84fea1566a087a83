"""The scene classes are the lab's one registry of scenes: every other table derives from them.

Two checks: each table equals what the registry gives, and a scene registered
from outside (a new module, as the next scene will be) shows up in the CLI's
choices, the keys, the help overlay, the panel, the scripts and the demo
without any other table being edited.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from twolink.app import demo, hud, keys, script, settings
from twolink.app.scenes import SCENE_CLASSES, FollowScene, Scene, register
from twolink.cli import lab_cmd


def test_every_scene_table_is_the_registry_s():
    names = tuple(SCENE_CLASSES)
    assert names == ("follow", "wall", "spring", "workspace", "swingup")
    assert settings.SCENES == lab_cmd.SCENE_CHOICES == names
    assert settings.USER_SCENES == ("follow", "wall", "spring", "swingup")
    assert settings.FOLLOW_MODES == ("kinematic", "dynamic") and settings.SPRING_MODES == ("location", "drag")
    assert lab_cmd.SCENE_MODES == settings.SCENE_MODES == {"follow": settings.FOLLOW_MODES,
                                                            "spring": settings.SPRING_MODES,
                                                            "swingup": ("acrobot", "pendubot")}
    assert settings.PARAM_BY_NAME["mode"].choices == settings.FOLLOW_MODES + settings.SPRING_MODES + (
        "acrobot", "pendubot")
    assert hud.SCENE_ROWS == {n: list(c.panel_rows) for n, c in SCENE_CLASSES.items()}
    assert [line for _, line in hud.SCENE_HINTS] == [line for c in SCENE_CLASSES.values() for line in c.hint]
    assert set(demo.SCRIPTS) == set(names)
    assert keys.KEY_BY_NAME["1"].names == ("1", "2", "3", "4", "5")
    # The defaults of Settings are the classes' default modes.
    s = settings.Settings()
    assert [s.mode_of(n) for n in names] == ["dynamic", "", "location", "", "acrobot"]
    assert settings.PARAM_BY_NAME["tf"].scenes == ("follow", "wall", "spring")
    assert settings.PARAM_BY_NAME["l1"].scenes == names


def test_the_panel_rows_name_real_parameters_and_the_demo_scripts_their_scene():
    for name, cls in SCENE_CLASSES.items():
        for row, index in cls.panel_rows:
            p = settings.PARAM_BY_NAME[row]
            assert (index is None) == (p.kind not in ("vec2", "span")), (name, row)
        sc, until = cls.demo_script()
        assert sc.scene == name and until > sc.events[-1].t
        script.parse_script({"scene": name, "events": []})   # a script may start there


def test_register_refuses_a_taken_name_or_mode():
    class Again(Scene):
        name = "follow"

    with pytest.raises(ValueError, match="new non-empty string"):
        register(Again)

    class Clash(Scene):
        name = "clash"
        modes = ("dynamic", "other")
        default_mode = "other"

    with pytest.raises(ValueError, match="'dynamic' is already a mode of 'follow'"):
        register(Clash)
    assert "clash" not in SCENE_CLASSES and SCENE_CLASSES["follow"] is FollowScene


# A new scene from outside: its module registers it before the lab's tables are built.
NEW_SCENE = textwrap.dedent('''
    import numpy as np
    from twolink.app.scenes import Frame, Scene, register

    @register
    class StillScene(Scene):
        name = "still"
        modes = ("calm", "busy")
        default_mode = "busy"
        hint = ("the arm hangs still; clicks are counted",)
        panel_rows = (("tf", None),)

        @staticmethod
        def demo_script():
            from twolink.app.demo import make_script
            from twolink.app.script import Event
            return make_script("still", [Event(0.1, "click", (0.5, 0.5)), Event(0.2, "key", "tab")]), 0.3

        def reset(self):
            super().reset()
            self.clicks = 0
            self.q = np.array([-1.0, 0.5])

        def on_click(self, p):
            super().on_click(p)
            self.clicks += 1

        def state(self):
            z = np.zeros(2)
            return {"q": self.q, "qd": z, "ee": self.arm.fk(self.q), "torques": z, "target": None, "force": None}

        def snapshot(self):
            st = self.state()
            return Frame(scene=self.name, mode=self.mode, t=self.t, arm=self.arm, q=self.q, qd=st["qd"],
                         ee=st["ee"], torques=st["torques"], energy=self.arm.energy(self.q, st["qd"]),
                         instruction=f"{self.clicks} clicks")

        def report(self):
            return {**super().report(), "clicks": self.clicks}
''')

CHECK = textwrap.dedent('''
    import json, sys
    sys.path.insert(0, sys.argv[1])
    import still_scene                     # the new module: one import is all the lab needs
    from twolink.app import demo, hud, keys, settings
    from twolink.app.app import Lab
    from twolink.app.script import parse_script
    from twolink.cli import build_parser, lab_cmd

    out = {}
    out["cli_scenes"] = list(lab_cmd.SCENE_CHOICES)
    lab_p = build_parser()._subparsers._group_actions[0].choices["lab"]
    choices = {a.dest: list(a.choices) for a in lab_p._actions if a.choices}
    out["cli_scene_choices"], out["cli_mode_choices"] = choices["scene"], choices["mode"]
    out["scene_key"] = keys.KEY_BY_NAME["6"].names
    out["help"] = [list(r) for r in hud.HELP]
    out["panel"] = [list(r) for r in hud.Panel.rows("still")]
    out["demo"] = sorted(demo.SCRIPTS)
    out["script_scene"] = parse_script({"scene": "still", "events": [{"t": 0.1, "set": {"mode": "calm"}}]}).scene
    lab = Lab(headless=True, size=(800, 500))
    lab.press("6")
    sc, until = demo.SCRIPTS["still"]()
    rep = lab.run(until=until, script=sc)
    out["report"] = {k: rep[k] for k in ("scene", "mode", "clicks")}
    lab.render()
    lab.press("3")
    lab.apply_set({"mode": "calm"})
    out["modes_after"] = [lab.settings.mode_of("still"), lab.settings.mode_of("spring")]
    print(json.dumps(out))
''')


def test_a_new_scene_is_one_module_and_one_import(tmp_path):
    (tmp_path / "still_scene.py").write_text(NEW_SCENE)
    (tmp_path / "check.py").write_text(CHECK)
    proc = subprocess.run([sys.executable, str(tmp_path / "check.py"), str(tmp_path)], capture_output=True,
                          text=True, timeout=300,
                          env={**__import__("os").environ, "SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"})
    assert proc.returncode == 0, proc.stderr
    import json

    out = json.loads(proc.stdout.strip().splitlines()[-1])
    scenes = ["follow", "wall", "spring", "workspace", "swingup", "still"]
    assert out["cli_scenes"] == out["cli_scene_choices"] == scenes
    assert out["cli_mode_choices"] == ["kinematic", "dynamic", "location", "drag", "acrobot", "pendubot", "calm",
                                       "busy"]
    assert out["scene_key"] == ["1", "2", "3", "4", "5", "6"]
    assert ["still", "the arm hangs still; clicks are counted"] in out["help"]
    assert ["1 2 3 4 5 6", "scenes: follow, wall, spring, workspace, swingup, still (or click the tabs)"] in out["help"]
    assert any("calm / busy (still)" in line for _, line in out["help"])
    assert out["panel"][0] == ["tf", None] and ["fps", None] in out["panel"]
    assert out["demo"] == sorted(scenes)
    assert out["script_scene"] == "still"
    # The scripted click was counted, Tab switched the new scene's mode from its default (busy) to calm.
    assert out["report"] == {"scene": "still", "mode": "calm", "clicks": 1}
    assert out["modes_after"] == ["calm", "location"]
