"""The built documentation site, opened in a real browser (headless Chromium).

Run by ``make docs-check`` after ``make docs``: it sets ``TWOLINK_SITE`` to the built site
(docs/_build/html). Without it, or without Chromium and its driver, the tests skip and say
why; ``make test`` does not build the site, so there they always skip.

The site is served on 127.0.0.1 by a thread of this process. EVERY page of the site is
opened at 1280 x 900 and checked, in the browser, for

* images: every one loaded (``naturalWidth > 0``) and none blank (pixel variance);
* maths: no MathJax error, and no raw TeX left in the text (maths that did not typeset);
* links: every internal link resolves (the page exists, and so does the ``#anchor``);
* width: no code cell, output or table scrolls sideways (the content column holds it);
* the network and the console: nothing fetched from anywhere but 127.0.0.1, no script error.

For the index, the Task 3 tutorial and one API page it also counts the figures and the
typeset formulas, checks that the tutorial's animation plays, and saves a full-page
screenshot of each in docs/_build/screenshots/.
"""

from __future__ import annotations

import base64
import os
import re
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

from _browser import CHROMEDRIVER, CHROMIUM, chromium, serve

SITE = os.environ.get("TWOLINK_SITE")

pytestmark = [
    pytest.mark.skipif(not SITE, reason="TWOLINK_SITE is not set: run `make docs-check`, which builds and serves "
                                        "the site first"),
    pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason="headless Chromium is missing: install Debian's "
                                                               "chromium and chromium-driver packages"),
]

PAGES = {
    "index": "index.html",
    "task3": "tutorials/task3_spring.html",
    "api": "api/twolink.arm.html",
}
# The fewest non-blank images each page must show: the four lab pictures; the Task 3 figures and
# the first frame of its animation (its step-response figure and the player).
MIN_IMAGES = {"index": 4, "task3": 2, "api": 0}

# In the page: every <img>, loaded or not, its size and its pixel variance (on a canvas).
IMAGES_JS = """
const out = [];
for (const img of document.images) {
  const r = {src: img.currentSrc.slice(0, 80), complete: img.complete, w: img.naturalWidth, h: img.naturalHeight,
             variance: null};
  if (img.complete && img.naturalWidth > 0) {
    const c = document.createElement('canvas');
    const w = Math.min(img.naturalWidth, 400), h = Math.min(img.naturalHeight, 400);
    c.width = w; c.height = h;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0, w, h);
    const d = ctx.getImageData(0, 0, w, h).data;
    let s = 0, s2 = 0, n = 0;
    for (let i = 0; i < d.length; i += 4) {
      const y = 0.299 * d[i] + 0.587 * d[i + 1] + 0.114 * d[i + 2];
      s += y; s2 += y * y; n++;
    }
    r.variance = s2 / n - (s / n) ** 2;
  }
  out.push(r);
}
return out;
"""


@pytest.fixture(scope="module")
def server():
    root = Path(SITE)
    assert (root / "index.html").is_file(), f"no built site in {root}: run `make docs` first"
    with serve(root) as url:
        yield url


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    with chromium(tmp_path_factory.mktemp("chromium-profile"), ("--disable-quic", "--window-size=1280,900")) as driver:
        driver.set_page_load_timeout(120)
        driver.set_script_timeout(120)
        yield driver


def _open(browser, url):
    browser.get(url)
    browser.execute_async_script("""
      const done = arguments[arguments.length - 1];
      const settle = () => (window.MathJax && MathJax.startup && MathJax.startup.promise
                            ? MathJax.startup.promise : Promise.resolve());
      const imgs = Array.from(document.images).map(i => i.complete ? null
                     : new Promise(r => { i.onload = i.onerror = r; }));
      Promise.all([settle(), ...imgs.filter(Boolean)]).then(() => done(true));
    """)


def _screenshot(browser, name) -> Path:
    out = Path(SITE).parent / "screenshots"
    out.mkdir(exist_ok=True)
    metrics = browser.execute_cdp_cmd("Page.getLayoutMetrics", {})
    size = metrics["cssContentSize"]
    shot = browser.execute_cdp_cmd("Page.captureScreenshot", {
        "format": "png", "captureBeyondViewport": True,
        "clip": {"x": 0, "y": 0, "width": size["width"], "height": min(size["height"], 12000), "scale": 1}})
    path = out / f"{name}.png"
    path.write_bytes(base64.b64decode(shot["data"]))
    return path


def _links(browser):
    return browser.execute_script("return Array.from(document.querySelectorAll('a[href]')).map(a => a.href);")


def _fetch(url):
    with urllib.request.urlopen(url, timeout=30) as r:   # the local server only
        return r.status, r.read().decode("utf-8", "replace")


def _site_pages() -> list[str]:
    """Every HTML page of the built site, relative to its root (empty without a site)."""
    if not SITE or not Path(SITE).is_dir():
        return []
    root = Path(SITE)
    skip = ("_static", "_sources", "_images", "_downloads", "_repo")   # (_repo: the sources, linked and fetched)
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*.html")
                  if p.relative_to(root).parts[0] not in skip)


# In the page: images that did not load or are blank, maths errors and raw TeX, and elements that
# scroll sideways (code cells, outputs, tables) at the window's width.
PAGE_JS = IMAGES_JS.replace("return out;", """
const errors = document.querySelectorAll('mjx-merror').length;
const clone = document.body.cloneNode(true);
clone.querySelectorAll('pre, code, script, style, textarea, .highlight').forEach(e => e.remove());
const text = clone.innerText || clone.textContent;
const raw = ['\\\\frac', '\\\\(', '\\\\[', '$$', '\\\\begin{', '\\\\mathbf'].filter(t => text.includes(t));
const wide = [];
for (const e of document.querySelectorAll('.bd-article pre, .bd-article table, .bd-article .cell_output, '
                                           + '.bd-article .highlight, .bd-article .table-wrapper')) {
  if (e.scrollWidth > e.clientWidth + 2 && e.clientWidth > 0) {
    wide.push({tag: e.tagName, cls: e.className.slice(0, 40), scroll: e.scrollWidth, client: e.clientWidth,
               text: (e.innerText || '').slice(0, 60)});
  }
}
return {images: out, mathErrors: errors, rawTex: raw, wide: wide,
        typeset: document.querySelectorAll('mjx-container').length};""")

ALL_PAGES = _site_pages()
# Pages whose equations must be typeset as maths (they were ASCII in code blocks once).
MATH_PAGES = {"control.html", "simulation.html", "theory.html", "workspace.html", "api/twolink.arm.html",
              "api/twolink.workspace.boundary.html", "tutorials/task0_maths.html", "tutorials/task3_spring.html"}


@pytest.mark.parametrize("page", ALL_PAGES or ["(no site)"])
def test_every_page_loads_its_images_maths_links_and_fits(server, browser, page):
    _open(browser, server + page)
    assert "twolink" in browser.title, page
    got = browser.execute_script(PAGE_JS)
    broken = [i for i in got["images"] if not (i["complete"] and i["w"] > 0)]
    assert not broken, f"{page}: images that did not load: {broken}"
    blank = [i for i in got["images"] if i["w"] >= 64 and i["h"] >= 64 and (i["variance"] is None
                                                                             or i["variance"] < 1.0)]
    assert not blank, f"{page}: blank images: {blank}"
    assert got["mathErrors"] == 0, f"{page}: {got['mathErrors']} formulas MathJax could not typeset"
    assert not got["rawTex"], f"{page}: raw TeX in the text (maths not typeset): {got['rawTex']}"
    if page in MATH_PAGES:
        assert got["typeset"] >= 3, f"{page}: only {got['typeset']} formulas typeset"
    assert not got["wide"], f"{page}: scrolls sideways at 1280 px: {got['wide']}"
    _check_links(browser, server, page, least=1)
    _check_network_and_console(browser, server, page)


def test_repository_paths_are_links_to_the_files(server, browser):
    _open(browser, server + "your-code.html")
    links = browser.execute_script("""return Array.from(document.querySelectorAll('a.repo-path')).map(
        a => [a.innerText, a.href]);""")
    named = {text: href for text, href in links}
    assert "examples/controllers/computed_torque.py" in named, sorted(named)
    status, html = _fetch(named["examples/controllers/computed_torque.py"])
    source = (Path(__file__).resolve().parents[1] / "examples/controllers/computed_torque.py").read_text()
    assert status == 200 and "def" in html and "torque" in html
    import html as html_lib
    text = html_lib.unescape(re.sub(r"<[^>]+>", "", html))
    assert all(line.strip() in text for line in source.splitlines() if line.strip()), "the page is not the file"


@pytest.mark.parametrize("name", sorted(PAGES))
def test_page_renders_with_its_figures_maths_and_links(server, browser, name):
    url = server + PAGES[name]
    _open(browser, url)
    assert "twolink" in browser.title
    images = browser.execute_script(IMAGES_JS)
    real = [i for i in images if i["w"] >= 64 and i["h"] >= 64]          # leave out icons
    assert len(real) >= MIN_IMAGES[name], f"{len(real)} figures on {name}, expected at least {MIN_IMAGES[name]}"
    if name == "task3":
        typeset = browser.execute_script("return document.querySelectorAll('mjx-container').length;")
        assert typeset > 0, f"maths not typeset on {name}"
    _check_links(browser, server, name)
    _check_network_and_console(browser, server, name)
    shot = _screenshot(browser, name)
    assert shot.stat().st_size > 20_000, f"{shot} looks empty"


_FETCHED: dict = {}   # url -> (status, html), across the tests of a run


def _check_links(browser, server, name, least=5):
    """Every internal link of the open page resolves, #anchors included."""
    pages = set()
    for href in _links(browser):
        parts = urllib.parse.urlsplit(href)
        if not href.startswith(server):
            assert parts.scheme in ("http", "https", "mailto"), href      # no file: or broken relative links
            continue
        page = urllib.parse.urlunsplit(parts._replace(fragment=""))
        pages.add(page)
        if page not in _FETCHED:
            try:
                _FETCHED[page] = _fetch(page)
            except urllib.error.HTTPError as exc:
                _FETCHED[page] = (exc.code, "")
        status, html = _FETCHED[page]
        assert status == 200, f"{name}: broken link {href} ({status})"
        if parts.fragment:
            frag = urllib.parse.unquote(parts.fragment)
            assert re.search(rf'id="{re.escape(frag)}"', html), f"{name}: {href}: no element with id {frag!r}"
    assert len(pages) >= least, f"only {len(pages)} internal pages linked from {name}"


def _check_network_and_console(browser, server, name):
    """Nothing fetched from outside the site, no script error."""
    resources = browser.execute_script("return performance.getEntriesByType('resource').map(e => e.name);")
    outside = [r for r in resources if not (r.startswith(server) or r.startswith("data:"))]
    assert not outside, f"{name} fetched from outside the site: {outside}"
    # Uncaught script errors and failed loads count; the browser's own favicon probe and messages that
    # the theme writes to the console (its first-visit "theme mode" notice) do not.
    errors = [e for e in browser.get_log("browser") if e["level"] == "SEVERE" and e.get("source") != "console-api"
              and "favicon.ico" not in e["message"]]
    assert not errors, f"{name}: {errors}"


def test_the_tutorial_animation_plays(server, browser):
    _open(browser, server + PAGES["task3"])
    players = browser.execute_script("""
      return Array.from(document.querySelectorAll('img[id^="_anim_img"]')).map(img => {
        const id = img.id.slice('_anim_img'.length);
        const slider = document.getElementById('_anim_slider' + id);
        return {id: id, width: img.naturalWidth, frames: slider ? Number(slider.max) + 1 : 0};
      });""")
    assert players, "no animation on the Task 3 page"
    first = players[0]
    assert first["width"] > 0 and first["frames"] >= 10, first
    before = browser.execute_script(f"return document.getElementById('_anim_img{first['id']}').src;")
    browser.execute_script(f"anim{first['id']}.play_animation();")
    browser.execute_async_script("const done = arguments[arguments.length - 1]; setTimeout(() => done(true), 1500);")
    frame = browser.execute_script(f"return Number(document.getElementById('_anim_slider{first['id']}').value);")
    after = browser.execute_script(f"return document.getElementById('_anim_img{first['id']}').src;")
    assert frame > 0 and after != before, f"the animation did not advance (frame {frame})"


TUTORIALS = ["task0_maths", "task1_following", "task2_wall", "task3_spring", "task4_workspace", "your_controller"]


def test_the_site_offers_each_tutorial_as_a_notebook():
    import nbformat

    site = Path(SITE)
    for page in ["index"] + TUTORIALS:
        html = (site / "tutorials" / f"{page}.html").read_text(encoding="utf-8")
        for name in TUTORIALS if page == "index" else [page]:
            hrefs = re.findall(rf'href="([^"]*/{name}\.ipynb)"', html)
            assert hrefs, f"tutorials/{page}.html offers no {name}.ipynb"
            for href in hrefs:
                nbformat.validate(nbformat.read(site / "tutorials" / href, as_version=4))
