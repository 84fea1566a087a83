"""The browser lab (src/twolink/web/index.html) in headless Chromium, driven by scripted pointer events.

Run by ``make docs-check`` (it sets ``TWOLINK_WEB=1``); skipped without that flag or without
Chromium and its driver, so ``make test`` stays fast. The page is served from the package's own
files on 127.0.0.1 by a thread of this process, at 1280 x 800. Each check reads the page's live
state through ``window.twolinkLab`` after real time has passed, so they also test the fixed-step
clock: a motion of tf seconds must be done tf seconds later.

With ``TWOLINK_WEB_SHOTS=DIR`` the scene tests also save a screenshot of each scene as
``DIR/web-<scene>.png`` (docs/img holds the ones the docs show).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import pytest

from _browser import CHROMEDRIVER, CHROMIUM, chromium, serve

WEB = Path(__file__).resolve().parents[1] / "src" / "twolink" / "web"

SHOTS = os.environ.get("TWOLINK_WEB_SHOTS")

pytestmark = [
    pytest.mark.skipif(not os.environ.get("TWOLINK_WEB"), reason="TWOLINK_WEB is not set: the browser lab's checks "
                                                                "run in `make docs-check`"),
    pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason="headless Chromium is missing: install Debian's "
                                                               "chromium and chromium-driver packages"),
]


@pytest.fixture(scope="module")
def server():
    with serve(WEB) as url:
        yield url


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    flags = ("--disable-background-timer-throttling", "--disable-renderer-backgrounding", "--window-size=1280,800")
    with chromium(tmp_path_factory.mktemp("chromium-profile"), flags) as driver:
        driver.set_script_timeout(60)
        # The page itself at 1280 x 800 (the window's size would count the browser's own frame).
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": 1280, "height": 800, "deviceScaleFactor": 1, "mobile": False})
        yield driver


def _open(browser, server, scene):
    browser.get("about:blank")   # a fresh page each time (a change of #scene alone would keep the old settings)
    browser.get(f"{server}index.html#{scene}")
    for _ in range(100):
        if browser.execute_script("return !!(window.twolinkLab && window.twolinkLab.view)"):
            break
        time.sleep(0.05)
    else:
        raise AssertionError(f"the lab did not start: {browser.get_log('browser')}")
    assert browser.execute_script("return twolinkLab.sceneName") == scene


def _pointer(browser, kind, p):
    """Dispatch a pointer event of ``kind`` at the world point ``p`` (m) on the canvas, as a mouse would."""
    browser.execute_script("""
        const [x, y] = twolinkLab.clientPoint(arguments[1]);
        const c = document.getElementById('canvas');
        c.dispatchEvent(new PointerEvent(arguments[0], {clientX: x, clientY: y, bubbles: true, pointerId: 1,
                                                         pointerType: 'mouse', isPrimary: true, button: 0,
                                                         buttons: arguments[0] === 'pointerup' ? 0 : 1}));
    """, kind, list(p))


def _state(browser):
    return browser.execute_script("""
        const s = twolinkLab.scene.sim;
        return {t: s.t, q: s.q, tip: s.arm.fk(s.q), f: s.fContact, phase: s.controller ? s.controller.phase : null,
                aim: twolinkLab.scene.aim ?? null, error: twolinkLab.scene.error};""")


def _wait_sim(browser, seconds):
    """Wait until the page's simulated time has advanced ``seconds`` (real time, at the page's pace)."""
    t0 = _state(browser)["t"]
    deadline = time.monotonic() + 10.0 * seconds + 10.0   # a loaded machine may drop frames; the clock test counts
    while _state(browser)["t"] - t0 < seconds:
        assert time.monotonic() < deadline, "the page's clock stopped"
        time.sleep(0.05)


def _errors(browser):
    return [e for e in browser.get_log("browser") if e["level"] == "SEVERE"]


def _shot(browser, name):
    if SHOTS:
        Path(SHOTS).mkdir(parents=True, exist_ok=True)
        browser.save_screenshot(str(Path(SHOTS) / f"web-{name}.png"))


@pytest.mark.parametrize("scene", ["follow", "wall", "spring", "workspace", "swingup"])
def test_each_scene_loads_with_no_console_error_and_no_outside_request(browser, server, scene):
    _open(browser, server, scene)
    time.sleep(0.3)
    assert not _errors(browser)
    resources = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name);")
    assert resources and all(r.startswith(server) for r in resources), resources
    assert browser.execute_script("return document.getElementById('notice').hidden")
    wide = browser.execute_script("return document.documentElement.scrollWidth - window.innerWidth")
    assert wide <= 0, f"the page scrolls sideways by {wide} px at 1280 px"


def test_file_url_says_to_run_twolink_web(browser):
    browser.get((WEB / "index.html").as_uri())
    browser.get_log("browser")   # (the refused module is a console error here, and expected)
    notice = browser.find_element("id", "notice")
    assert notice.is_displayed() and "twolink web" in notice.text and "file://" in notice.text


@pytest.mark.parametrize("mode", ["dynamic", "kinematic"])
def test_follow_puts_the_tip_within_a_millimetre_of_the_target_after_tf(browser, server, mode):
    _open(browser, server, "follow")
    browser.execute_script("twolinkLab.set('followMode', arguments[0]); twolinkLab.set('tf', 1.0);"
                           "twolinkLab.set('steps', 40);", mode)
    target = (0.3, 1.25)
    _pointer(browser, "pointermove", target)
    s0 = _state(browser)
    assert math.dist(s0["aim"], target) < 2e-3      # the event landed where it was aimed (pixel rounding)
    _wait_sim(browser, 1.0)                           # tf (or N steps of 20 ms = 0.8 s)
    s = _state(browser)
    err = math.dist(s["tip"], s0["aim"])
    assert err < 1e-3, f"{mode}: tip {s['tip']} is {err * 1e3:.3f} mm from the target {s0['aim']}"


def test_follow_out_of_reach_goes_to_the_closest_point(browser, server):
    _open(browser, server, "follow")
    _pointer(browser, "pointermove", (2.2, 1.2))
    aim = _state(browser)["aim"]
    _wait_sim(browser, 1.1)
    s = _state(browser)
    r = math.hypot(*aim)
    closest = (aim[0] * 1.7 / r, aim[1] * 1.7 / r)   # l1 + l2 = 1.7 m, base at the origin
    assert math.dist(s["tip"], closest) < 1e-3, (s["tip"], closest)
    _shot(browser, "follow")


def test_wall_contact_force_is_within_two_percent_of_F(browser, server):
    _open(browser, server, "wall")
    browser.execute_script("twolinkLab.set('force', 20);")
    for p in [(1.25, -0.6), (1.25, 1.0), (1.25, 0.3)]:      # the wall's two ends, then the point to push on
        _pointer(browser, "pointerdown", p)
        _pointer(browser, "pointerup", p)
    assert browser.execute_script("return twolinkLab.scene.stage") == 3
    _wait_sim(browser, 4.0)   # tf = 1 s to the stand-off point, about 1 s of approach at 5 cm/s, then the push
    forces = []
    for _ in range(10):
        s = _state(browser)
        assert s["phase"] == "push" and not s["error"], s
        forces.append(math.hypot(*s["f"]))
        time.sleep(0.05)
    mean = sum(forces) / len(forces)
    assert abs(mean - 20.0) < 0.02 * 20.0 and max(abs(f - 20.0) for f in forces) < 0.4, forces
    assert not _errors(browser)
    _shot(browser, "wall")


def test_spring_returns_to_rest_after_a_drag_and_release(browser, server):
    _open(browser, server, "spring")
    rest = browser.execute_script("return twolinkLab.scene.rest")
    tip = _state(browser)["tip"]
    _pointer(browser, "pointerdown", tip)
    for i in range(1, 11):
        _pointer(browser, "pointermove", (tip[0] - 0.05 * i, tip[1] + 0.02 * i))
        time.sleep(0.03)
    _wait_sim(browser, 0.4)
    dragged = _state(browser)
    assert dragged["phase"] == "drag" and math.dist(dragged["tip"], rest) > 0.3, dragged
    _shot(browser, "spring")
    _pointer(browser, "pointerup", (tip[0] - 0.5, tip[1] + 0.2))
    assert _state(browser)["phase"] == "spring"
    _wait_sim(browser, 2.5)
    s = _state(browser)
    assert math.dist(s["tip"], rest) < 1e-3, (s["tip"], rest)
    assert not _errors(browser)


def test_workspace_scene_reaches_inside_the_ranges_only(browser, server):
    _open(browser, server, "workspace")
    got = browser.execute_script("""
        const sc = twolinkLab.scene, arm = sc.sim.arm;
        return {curves: sc.curves.length, inside: arm.fk([Math.PI / 2, Math.PI / 2]), outside: [0.5, -1.0]};""")
    assert got["curves"] >= 4       # two arcs per joint limit at least
    _pointer(browser, "pointermove", got["inside"])
    assert browser.execute_script("return twolinkLab.scene.reachable") is True
    q = browser.execute_script("return twolinkLab.scene.sim.q")
    assert abs(q[0] - math.pi / 2) < 5e-3 and abs(q[1] - math.pi / 2) < 5e-3
    _pointer(browser, "pointermove", got["outside"])
    assert browser.execute_script("return twolinkLab.scene.reachable") is False
    _pointer(browser, "pointermove", got["inside"])
    _shot(browser, "workspace")


# An in-page watch of the swing-up, checked after every 1 ms physics step (not only at frames): the first time the tip
# is above the line, the last time it was below it after that, the largest distance from a reference point.
_WATCH = """
    const sc = twolinkLab.scene, w = {first: null, lastBelow: null, away: 0, right: 0, left: 0, ref: null, phases: []};
    const step = sc.step.bind(sc);
    sc.step = (n) => {
      for (let i = 0; i < n; i++) {
        step(1);
        const t = sc.sim.t, tip = sc.arm.fk(sc.sim.q), ph = sc.sim.controller.phase;
        if (sc.up && w.first === null) w.first = t;
        if (!sc.up && w.first !== null) w.lastBelow = t;
        if (w.ref) {
          w.away = Math.max(w.away, Math.hypot(tip[0] - w.ref[0], tip[1] - w.ref[1]));
          w.right = Math.max(w.right, tip[0] - w.ref[0]); w.left = Math.max(w.left, w.ref[0] - tip[0]);
        }
        if (w.phases.at(-1)?.[1] !== ph) w.phases.push([t, ph]);
      }
    };
    window.swingWatch = w;
"""


def _swing_state(browser):
    return browser.execute_script("""
        const sc = twolinkLab.scene, w = window.swingWatch;
        return {t: sc.sim.t, up: sc.up, phase: sc.sim.controller.phase, tip: sc.arm.fk(sc.sim.q), q: sc.sim.q,
                system: twolinkLab.settings.swingSystem, passive: sc.limits.indexOf(0), tau: sc.sim.tau,
                first: w ? w.first : null, lastBelow: w ? w.lastBelow : null, away: w ? w.away : null,
                right: w ? w.right : null, left: w ? w.left : null,
                phases: w ? w.phases : null, error: sc.error};""")


@pytest.mark.parametrize("system", ["acrobot", "pendubot"])
def test_swingup_gets_above_the_line_within_10_s_and_stays_there(browser, server, system):
    _open(browser, server, "swingup")
    if system == "pendubot":      # the Tab key switches the system and starts it hanging again
        browser.find_element("tag name", "body").send_keys("\ue004")
        assert browser.execute_script("return twolinkLab.settings.swingSystem") == "pendubot"
        assert browser.execute_script("return document.getElementById('param-swingSystem').value") == "pendubot"
    # Restart it hanging and start watching in one task, so that no frame runs in between (a loaded machine
    # may take a while between the page's start and this line).
    browser.execute_script("twolinkLab.set('swingSystem', arguments[0]);" + _WATCH, system)
    s = _swing_state(browser)
    assert s["system"] == system and s["t"] < 0.5 and not s["up"], s
    assert s["passive"] == (0 if system == "acrobot" else 1)
    if system == "acrobot":
        _wait_sim(browser, 1.3 - s["t"])     # mid-swing, for the docs' picture
        _shot(browser, "swingup")
    _wait_sim(browser, 12.0 - _swing_state(browser)["t"])
    s = _swing_state(browser)
    assert s["first"] is not None and s["first"] < 10.0, s
    assert s["lastBelow"] is None, f"{system}: up at {s['first']:.3f} s, below the line again at {s['lastBelow']} s"
    assert s["phase"] == "balance" and s["up"] and not s["error"], s
    torques = browser.execute_script("return twolinkLab.scene.sim.tau")
    assert torques[s["passive"]] == 0.0
    assert not _errors(browser)
    print(f"\nswing-up {system}: above 0.9 (l1 + l2) from {s['first']:.3f} s on; phases {s['phases']}")


def test_swingup_push_knocks_the_arm_and_the_balance_catches_it(browser, server):
    _open(browser, server, "swingup")
    _wait_sim(browser, 3.0)
    s = _swing_state(browser)
    assert s["phase"] == "balance" and s["up"], s
    browser.execute_script(_WATCH + "window.swingWatch.ref = twolinkLab.scene.arm.fk(twolinkLab.scene.sim.q);")
    top = s["tip"]
    _pointer(browser, "pointerdown", (top[0] - 0.2, top[1]))       # left of the tip: pushed to the right
    _pointer(browser, "pointerup", (top[0] - 0.2, top[1]))
    _wait_sim(browser, 3.0)
    s = _swing_state(browser)
    assert s["right"] > 0.01 and s["left"] < 0.1 * s["right"], s   # away from the pointer (5 cm right, 0.2 mm left)
    assert s["away"] > 0.01, f"the push (0.5 N for 0.1 s) moved the tip only {s['away'] * 1e3:.1f} mm"
    assert s["phase"] == "balance" and all(ph == "balance" for _, ph in s["phases"]), s["phases"]
    assert math.dist(s["tip"], top) < 1e-3, (s["tip"], top)
    # A hard push knocks it out of the balance's region: the controller falls back to swinging.
    browser.execute_script("twolinkLab.set('push', 3);")
    tip = _swing_state(browser)["tip"]
    _pointer(browser, "pointerdown", (tip[0] + 0.2, tip[1]))
    _wait_sim(browser, 1.0)
    assert "swing" in [ph for _, ph in _swing_state(browser)["phases"]]
    assert not _errors(browser)


def test_simulated_time_keeps_pace_with_real_time(browser, server):
    _open(browser, server, "follow")
    ratio = browser.execute_async_script("""
        const done = arguments[0];
        const sim = () => twolinkLab.scene.sim.t;
        requestAnimationFrame((t0) => {
          const s0 = sim();
          const tick = (t) => {
            if (t - t0 < 2000) { requestAnimationFrame(tick); return; }
            done((sim() - s0) / ((t - t0) / 1000));
          };
          requestAnimationFrame(tick);
        });""")
    assert abs(ratio - 1.0) <= 0.02, ratio


@pytest.mark.parametrize("scene", ["follow", "swingup"])
def test_one_frame_of_physics_and_drawing_at_1280x800(browser, server, capsys, scene):
    _open(browser, server, scene)
    size = browser.execute_script("return [window.innerWidth, window.innerHeight]")
    assert size == [1280, 800]
    if scene == "follow":
        _pointer(browser, "pointermove", (0.3, 1.25))
    timing = browser.execute_script("return twolinkLab.benchFrame(600)")
    with capsys.disabled():
        print(f"\nweb lab frame, {scene} (1/60 s of 1 ms RK4 + drawing, page {size[0]}x{size[1]}, canvas "
              f"{timing['width']:.0f}x{timing['height']:.0f}): mean {timing['mean']:.3f} ms, "
              f"median {timing['median']:.2f} ms, p95 {timing['p95']:.2f} ms")
    assert timing["mean"] > 0
