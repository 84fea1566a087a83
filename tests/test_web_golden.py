"""The browser port's golden vectors: fresh from the package, and the JavaScript checks against them.

``src/twolink/web/golden.json`` is written by ``src/twolink/web/golden.py``; the port is held to it by
``node --test src/twolink/web/``. The first test fails when the committed file no longer matches what
the package computes (the equations or a controller changed: run the script again and commit the
file). The second runs the JavaScript tests when Node is installed.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

WEB = Path(__file__).resolve().parents[1] / "src" / "twolink" / "web"


def _golden_module():
    spec = importlib.util.spec_from_file_location("twolink_web_golden", WEB / "golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _numeric(x):
    """A non-ragged nested list of numbers only."""
    try:
        a = np.asarray(x)
    except ValueError:       # ragged (e.g. the linearisation's A and B side by side)
        return False
    return a.dtype.kind in "if"


def _compare(path, fresh, committed):
    """Every number equal to 1e-13 relative (float formatting may differ), every other value equal."""
    if isinstance(fresh, dict):
        assert isinstance(committed, dict) and fresh.keys() == committed.keys(), f"{path}: keys differ"
        for k in fresh:
            _compare(f"{path}.{k}", fresh[k], committed[k])
    elif isinstance(fresh, list) and fresh and _numeric(fresh):
        a, b = np.asarray(fresh, dtype=float), np.asarray(committed, dtype=float)
        assert a.shape == b.shape, f"{path}: shape {a.shape} != {b.shape}"
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-13, err_msg=path)
    elif isinstance(fresh, list):
        assert isinstance(committed, list) and len(fresh) == len(committed), f"{path}: lengths differ"
        for i, (x, y) in enumerate(zip(fresh, committed)):
            _compare(f"{path}[{i}]", x, y)
    else:
        assert fresh == committed, f"{path}: {fresh!r} != {committed!r}"


def test_committed_golden_vectors_are_current():
    fresh = json.loads(json.dumps(_golden_module().build()))
    committed = json.loads((WEB / "golden.json").read_text())
    try:
        _compare("golden", fresh, committed)
    except AssertionError as exc:
        raise AssertionError(f"src/twolink/web/golden.json is stale: run `python src/twolink/web/golden.py` and "
                             f"commit it ({exc})") from None
    assert len(committed["runs"]) >= 8 and len(committed["model"]) >= 20
    assert {r["controller"] for r in committed["runs"]} >= {"EnergySwingUp", "LQR", "WallPush", "Impedance"}
    assert {s["scene"] for s in committed["scenes"]} == {"follow", "wall", "spring", "swingup"}
    assert (WEB / "golden.json").stat().st_size < 1_000_000


def test_committed_constants_js_is_current():
    """constants.js (the swing-up's defaults and the benchmark's numbers, for the port) is what golden.py writes."""
    mod = _golden_module()
    fresh = mod.constants_js()
    assert (WEB / "constants.js").read_text() == fresh, \
        "src/twolink/web/constants.js is stale: run `python src/twolink/web/golden.py` and commit it"
    from twolink import realaigym
    from twolink.control import EnergySwingUp

    c = mod.constants()
    assert c["BENCHMARK"]["arm"]["m1"] == realaigym.arm().m1 and c["BENCHMARK"]["systems"]["acrobot"] == [0.0, 6.0]
    assert c["SWINGUP"]["defaults"]["acrobot"]["kp"] == EnergySwingUp("acrobot").kp


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not on PATH: the JavaScript port's tests need it")
def test_node_port_tests_pass():
    out = subprocess.run(["node", "--test", str(WEB)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert "# fail 0" in out.stdout and "# pass " in out.stdout
    passed = int(out.stdout.split("# pass ")[1].split()[0])
    assert passed >= 10, out.stdout[-2000:]   # the golden-vector tests were found and ran


def test_twolink_web_serves_the_page_on_localhost():
    """`twolink web --no-browser` serves index.html and the modules (with a JavaScript type) on 127.0.0.1."""
    import os
    import sys
    import urllib.request

    env = {**os.environ, "PYTHONPATH": str(WEB.parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "twolink", "web", "--no-browser"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, line + proc.stderr.read()
        url = line.split("at ", 1)[1].split()[0]
        with urllib.request.urlopen(url + "index.html", timeout=10) as r:
            page = r.read().decode()
        assert '<script type="module" src="app.js">' in page and "twolink web" in page
        for name in ("app.js", "twolink.js", "model.js"):
            with urllib.request.urlopen(url + name, timeout=10) as r:
                assert r.headers["Content-Type"].startswith("text/javascript"), (name, r.headers["Content-Type"])
                body = r.read()
                assert b"\nexport " in body or b"\nimport " in body, name   # an ES module
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("port", ["70000", "-1"])
def test_twolink_web_refuses_a_bad_port_on_one_line(port):
    import os
    import sys

    env = {**os.environ, "PYTHONPATH": str(WEB.parents[1])}
    out = subprocess.run([sys.executable, "-m", "twolink", "web", "--no-browser", "--port", port],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and "--port must be an integer in 1..65535" in out.stderr, out.stderr
