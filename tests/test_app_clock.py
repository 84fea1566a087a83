"""The headless lab's clock counts whole steps: every run ends, at its stop time, whatever the times asked for.

Regression for issue 13, item 1: ``--until 1.0004``, a script whose last event
is at 0.0004 s, or a pause at 0.1 s resumed at 0.21 s used to hang for ever,
because a stop time a fraction of a step away was rounded to "no steps left"
while the clock never reached it. Each case here runs under a frame budget,
so a hang fails the test instead of hanging the suite.
"""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twolink.app.app import Lab
from twolink.app.loop import MAX_RUN_STEPS, check_until, steps_from_time
from twolink.app.script import parse_script
from twolink.app.settings import Settings

DT = 1e-3


class FrameBudget(Exception):
    pass


def _run(events, until, fps=60, scene="follow"):
    """Run a script under a budget of frames; returns (lab, report)."""
    script = parse_script({"scene": scene, "events": events})
    lab = Lab(Settings(scene=scene, fps=fps), headless=True, size=(640, 420))
    stop = until if until is not None else (script.events[-1].t if script.events else 0.0) + 1.0
    # A frame of the simulated clock is 1/fps s (1/500 s uncapped): this many cover the run, with room.
    budget = math.ceil(stop * (fps or 500)) + 5

    def watch(lab_):
        if lab_.frames > budget:
            raise FrameBudget(f"still running after {lab_.frames} frames (t = {lab_.script_time} s, until {stop})")

    rep = lab.run(until=stop, script=script, on_frame=watch)
    return lab, rep, stop


@pytest.mark.parametrize("until", [1.0004, 0.0002, 1.0006, 0.0005, 0.0015, 0.105, 0.0])
def test_until_a_fraction_of_a_step_off_ends_on_the_nearest_step(until):
    lab, rep, stop = _run([], until)
    assert lab.script_steps == steps_from_time(until, DT)
    assert abs(lab.script_time - until) <= DT / 2 + 1e-12
    assert rep["t"] == pytest.approx(lab.script_steps * DT, abs=1e-12)


def test_a_last_event_a_fraction_of_a_step_off_ends_the_default_run():
    lab, rep, stop = _run([{"t": 0.0004, "move": [1.2, 0.3]}], None)
    assert stop == pytest.approx(1.0004)
    assert lab.script_steps == 1000 and rep["events_handled"] == 1


def test_a_pause_between_steps_ends_and_is_counted_in_whole_steps():
    lab, rep, stop = _run([{"t": 0.1, "key": "space"}, {"t": 0.21, "key": "space"}], 0.5)
    assert lab.script_steps == 500
    assert lab.paused_steps == 110                 # from step 100 to step 210
    assert rep["t"] == pytest.approx(0.39, abs=1e-12)
    assert not lab.paused


def test_rounding_rule():
    assert [steps_from_time(t, DT) for t in (0.0, 0.0004, 0.0005, 0.0006, 0.003, 0.0035, 1.0004)] == \
        [0, 0, 1, 1, 3, 4, 1000]
    for bad in (math.inf, -1.0, math.nan):
        with pytest.raises(ValueError, match="finite number >= 0"):
            steps_from_time(bad, DT)


@pytest.mark.parametrize("until, match", [
    (math.inf, "finite time >= 0 s, got inf"), (math.nan, "got nan"), (-0.5, "got -0.5"),
    (1e9, f"more than the cap of {MAX_RUN_STEPS}"), (True, "got True"),
])
def test_bad_stop_times_are_refused(until, match):
    with pytest.raises(ValueError, match=match):
        check_until(until)


_time = st.one_of(
    st.floats(0.0, 0.6, allow_nan=False),
    # whole steps and a fraction of a step off them
    st.builds(lambda k, f: (k + f) * DT, st.integers(0, 600), st.sampled_from([0.0, 0.2, 0.4999, 0.5, 0.5001, 0.8])),
)
_action = st.one_of(
    st.just({"key": "space"}),
    st.just({"key": "tab"}),
    st.builds(lambda x, y: {"move": [x, y]}, st.floats(-2, 2), st.floats(-2, 2)),
    st.builds(lambda x, y: {"click": [x, y]}, st.floats(-2, 2), st.floats(-2, 2)),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(events=st.lists(st.tuples(_time, _action), max_size=6),
       until=st.one_of(st.none(), _time),
       fps=st.sampled_from([60, 30, 144, 0]),
       scene=st.sampled_from(["follow", "wall", "spring", "workspace"]))
def test_every_scripted_run_ends_within_a_step_of_until(events, until, fps, scene):
    evs = [dict(t=t, **a) for t, a in events]
    lab, rep, stop = _run(evs, until, fps=fps, scene=scene)
    # The run ends on the step nearest the stop time, within half a step of it.
    assert lab.script_steps == steps_from_time(stop, DT)
    assert abs(lab.script_time - stop) <= DT / 2 + 1e-12
    # Every event up to the stop ran, at its own step; the simulated time never runs ahead of the script clock.
    due = sum(1 for t, _ in events if steps_from_time(t, DT) <= lab.script_steps)
    assert rep["events_handled"] == due
    assert 0.0 <= rep["t"] <= lab.script_time + 1e-12
    assert lab.paused_steps + round(rep["t"] / DT) == lab.script_steps
