"""The lab's script format and its live-parameter settings (no display needed)."""

import math

import pytest

from twolink.app.script import load_script, parse_script
from twolink.app.settings import SET_NAMES, Settings


def test_issue_example_parses():
    text = """
scene = "wall"
[[events]]
t = 0.5
move = [1.2, 0.3]
[[events]]
t = 1.0
click = [1.2, 0.3]
[[events]]
t = 2.0
key = "tab"
[[events]]
t = 2.5
set = { k = 1000, b = 30, mode = "drag", rest = [1.0, 0.2] }
"""
    import tomllib

    s = parse_script(tomllib.loads(text))
    assert s.scene == "wall"
    assert [e.action for e in s.events] == ["move", "click", "key", "set"]
    assert s.events[0].value == (1.2, 0.3)
    assert s.events[3].value == {"k": 1000.0, "b": 30.0, "mode": "drag", "rest": [1.0, 0.2]}


def test_events_are_sorted_by_time_stably():
    s = parse_script({"events": [{"t": 2, "key": "r"}, {"t": 1, "key": "h"}, {"t": 1, "key": "t"}]})
    assert [(e.t, e.value) for e in s.events] == [(1, "h"), (1, "t"), (2, "r")]


def test_every_set_name_of_the_issue_is_accepted():
    values = {"mode": "kinematic", "steps": 40, "tf": 1.5, "fps": 144, "force": 12, "k": 500, "b": 20,
              "rest": [1.0, 0.2], "dq1": 2, "dq2": 3, "q1": [30, 150], "q2": [-90, 90], "angles": "relative",
              "l1": 1.2, "l2": 0.8, "base": [0.1, -0.2], "gravity": False,
              "path": "line"}                     # (path is twolink's own addition to the issue's list)
    assert set(values) == set(SET_NAMES)
    s = parse_script({"events": [{"t": 0, "set": values}]})
    settings = Settings()
    for name, v in s.events[0].value.items():
        assert settings.set(name, v) == []
    assert settings.follow_mode == "kinematic"
    assert settings.steps == 40 and settings.fps == 144 and settings.gravity is False
    assert settings.path == "line"
    # Angles arrive in degrees and are kept in radians.
    assert settings.dq2 == pytest.approx(math.radians(3))
    assert settings.q2 == pytest.approx((-math.pi / 2, math.pi / 2))
    assert settings.angles == "relative" and settings.base == (0.1, -0.2)


@pytest.mark.parametrize("data, match", [
    ({"events": [{"t": 1.0, "click": [1.0]}]}, r"event 1 \(t = 1 s\): field 'click' must be \[x, y\]"),
    ({"events": [{"t": 1.0, "move": [1.0, 2.0]}, {"t": 2, "move": "x"}]}, r"event 2 \(t = 2 s\): field 'move'"),
    ({"events": [{"move": [1.0, 2.0]}]}, r"event 1: field 't' is missing"),
    ({"events": [{"t": -1, "key": "r"}]}, r"event 1: field 't' must be a number >= 0"),
    ({"events": [{"t": 0, "key": "f13"}]}, r"event 1 \(t = 0 s\): field 'key' must be one of"),
    ({"events": [{"t": 0, "set": {"k": "stiff"}}]}, r"event 1 \(t = 0 s\): field 'set.k': k must be a number"),
    ({"events": [{"t": 0, "set": {"zeta": 1}}]}, r"field 'set.zeta': unknown parameter 'zeta'"),
    ({"events": [{"t": 0, "set": {"mode": "fast"}}]}, r"field 'set.mode': mode must be one of"),
    ({"events": [{"t": 0, "set": {"q1": [100, 10]}}]}, r"field 'set.q1': q1 must have min <= max"),
    ({"events": [{"t": 0, "key": "r", "click": [0, 0]}]}, r"event 1 \(t = 0 s\): needs exactly one of"),
    ({"events": [{"t": 0, "clik": [0, 0]}]}, r"event 1 \(t = 0 s\): unknown field 'clik'"),
    ({"scene": "kitchen"}, r"scene must be one of"),
    ({"scenes": "wall"}, r"unknown top-level key 'scenes'"),
])
def test_malformed_scripts_name_the_event_and_the_field(data, match):
    with pytest.raises(ValueError, match=match):
        parse_script(data)


def test_load_script_reports_bad_toml_and_missing_files(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[[events]\nt = 1\n")
    with pytest.raises(ValueError, match="is not valid TOML"):
        load_script(p)
    with pytest.raises(ValueError, match="cannot be read"):
        load_script(tmp_path / "missing.toml")


def test_out_of_range_values_are_clamped_with_a_message():
    s = Settings()
    msgs = s.set("k", 1e6)
    assert s.k == 10000.0 and "clamped to 10000" in msgs[0]
    msgs = s.set("l1", 0.0)
    assert s.l1 == 0.1 and "l1 = 0 m is outside the safe range [0.1, 3] m" in msgs[0]
    msgs = s.set("fps", 3)
    assert s.fps == 10 and msgs
    assert s.set("fps", 0) == [] and s.fps == 0         # uncapped is allowed
    msgs = s.set("q1", [20, 20.5])                       # a range narrower than 1 deg is widened
    assert math.degrees(s.q1[1] - s.q1[0]) == pytest.approx(1.0) and msgs


def test_nudges_step_in_display_units():
    s = Settings()
    s.nudge("tf", +1)
    assert s.tf == pytest.approx(1.1)
    s.nudge("dq1", -1)
    assert math.degrees(s.dq1) == pytest.approx(1.5)
    s.nudge("base", +1, index=1)
    assert s.base == pytest.approx((0.0, 0.05))
    s.nudge("fps", +1)
    assert s.fps == 144
    s.nudge("fps", +1)
    assert s.fps == 0
    k0 = s.k
    s.nudge("k", +1)
    assert s.k == pytest.approx(k0 * 1.25)
    s.scene = "spring"
    s.nudge("mode", +1)
    assert s.spring_mode == "drag"
    s.nudge("gravity", +1)
    assert s.gravity is False and s.g == 0.0
