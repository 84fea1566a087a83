"""Nobody waits on the compiler: the kernel cache, the CLI's choice by cost, ``twolink warmup``, the lab's switch.

A *cold* cache is a fresh ``NUMBA_CACHE_DIR``, used in a subprocess (numba
reads it at import). Tests that would compile a whole kernel module stop the
process once it has said what it is doing, or seed the folder with the
machine code this checkout already has, so that only one small module
compiles. No test asserts a time.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import twolink
from twolink import _kernels, _model, warmup
from twolink.cli import main

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "docs" / "scripts"
KERNELS_DIR = Path(_kernels.__file__).parent
SPRING = ["simulate", "spring", "--k", "400", "--b", "15", "--start", "1.3", "-0.4", "--rest", "0.9", "0.6",
          "--json"]
RTOL = 1e-12


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TWOLINK_JIT")}
    env.update({k: str(v) for k, v in extra.items()})
    env.setdefault("SDL_VIDEODRIVER", "dummy")
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    return env


def _run(args, timeout=900, **env):
    return subprocess.run([sys.executable, *args], capture_output=True, text=True, env=_env(**env),
                          timeout=timeout, cwd=str(ROOT))


def _compiled_files(folder: Path) -> dict:
    """numba's files under ``folder``: name -> (size, mtime)."""
    return {str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc")}


# ------------------------------------------------------------------ is it cached?
def test_is_cached_reads_numbas_own_index(tmp_path):
    """A cold folder is not cached, the checkout's warmed one is, and an index of another source is stale."""
    code = ("import json, sys; from twolink import _kernels as K; "
            "print(json.dumps({n: K.is_cached(n) for n in K.MODULES})); print('numba' in sys.modules)")
    cold = _run(["-c", code], NUMBA_CACHE_DIR=tmp_path / "cold")
    assert cold.returncode == 0, cold.stderr
    lines = cold.stdout.split("\n")
    assert json.loads(lines[0]) == {n: False for n in _kernels.MODULES}
    assert lines[1] == "False"      # looking does not import numba
    warmup.warm(["arm"])            # this process: the checkout's cache (compiles here only if it was cold)
    assert _kernels.is_cached("arm")
    # Editing a kernel's source makes its index stale, as numba sees it.
    seeded = tmp_path / "seeded"
    _seed(seeded)
    code = "from twolink import _kernels as K; print(K.is_cached('arm'))"
    assert _run(["-c", code], NUMBA_CACHE_DIR=seeded).stdout.strip() == "True"
    folder = Path(_run(["-c", "from twolink import warmup; print(warmup.cache_dir())"],
                       NUMBA_CACHE_DIR=seeded).stdout.strip())
    for index in folder.glob("arm.fd_flat-*.nbi"):
        index.write_bytes(index.read_bytes().replace(_kernels.cache.source_stamp("arm"), b"\0" * 32))
    assert _run(["-c", code], NUMBA_CACHE_DIR=seeded).stdout.strip() == "False"


def _seed(cache_root: Path, drop=()) -> Path:
    """A NUMBA_CACHE_DIR holding a copy of this checkout's compiled kernels, without the ``drop`` modules."""
    warmup.warm()   # the checkout's own cache is complete (cheap when `make install` ran `twolink warmup`)
    r = _run(["-c", "from twolink import warmup; print(warmup.cache_dir())"], NUMBA_CACHE_DIR=cache_root)
    folder = Path(r.stdout.strip())
    assert folder.is_relative_to(cache_root), r.stdout + r.stderr
    source = Path(_kernels.cache_dir())
    for f in source.iterdir():
        if f.suffix in (".nbi", ".nbc") and f.name.split(".")[0] not in drop:
            shutil.copy2(f, folder / f.name)
    return folder


# ------------------------------------------------------------------ the CLI by cost
def _quiet(stderr: str) -> bool:
    """Nothing on stderr but the progress lines a long run prints every few seconds (a loaded machine)."""
    return all(line.startswith("simulate: ") and " so far" in line for line in stderr.splitlines())


def test_cold_cache_small_command_runs_on_numpy_silently(tmp_path):
    """A 3 s spring run on a cold cache: no compile (nothing written), no line, the kernels' numbers."""
    cache = tmp_path / "cache"
    r = _run(["-m", "twolink", *SPRING], NUMBA_CACHE_DIR=cache)
    assert r.returncode == 0, r.stderr
    assert _quiet(r.stderr), r.stderr
    assert _compiled_files(cache) == {}           # numba compiled nothing
    cold = json.loads(r.stdout)
    # The same command in this process, whose kernels are compiled (eager policy inside main's auto one:
    # the checkout's cache is warm, so main loads them).
    warmup.warm(["sim"])
    from contextlib import redirect_stdout
    from io import StringIO

    buf = StringIO()
    with redirect_stdout(buf):
        assert main(SPRING) == 0
    warm = json.loads(buf.getvalue())
    for key in ("final_ee", "final_error", "overshoot", "peak_torque", "max_error"):
        np.testing.assert_allclose(cold[key], warm[key], rtol=1e-9, atol=1e-12, err_msg=key)
    assert cold["settle_time"] == pytest.approx(warm["settle_time"], abs=1e-3)


def _first_stderr_lines(args, env, n=1, timeout=300):
    """Start ``args``, return its first ``n`` stderr lines ('' past its exit), then stop it."""
    p = subprocess.Popen([sys.executable, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env=env, cwd=str(ROOT))
    got = []
    reader = threading.Thread(target=lambda: got.extend(p.stderr.readline() for _ in range(n)), daemon=True)
    reader.start()
    reader.join(timeout)
    p.kill()
    p.communicate()
    assert len(got) == n, f"fewer than {n} stderr lines within {timeout} s: {got}"
    return got


@pytest.mark.parametrize("args", [
    ["simulate", "spring", "--k", "400", "--b", "15", "--start", "1.3", "-0.4", "--rest", "0.9", "0.6",
     "--duration", "60", "--json"],
    ["sweep", "spring", "--k", "50:2000:40", "--b", "0:100:40", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
     "--duration", "5", "--out", "{tmp}/map.png"],
])
def test_cold_cache_big_command_says_it_compiles_first(tmp_path, args):
    args = [a.format(tmp=tmp_path) for a in args]
    (line,) = _first_stderr_lines(["-m", "twolink", *args], _env(NUMBA_CACHE_DIR=tmp_path / "cache"))
    assert re.fullmatch(r"twolink: compiling fast kernels, first run only \(~\d+ s\)\n", line), line


def test_the_library_compiles_on_first_use_without_a_word(tmp_path):
    """Outside the CLI the default policy stays eager: a 0.01 s simulate loads the compiled loop."""
    code = ("import sys, twolink; twolink.simulate(twolink.Arm(1, 1, 1, 1), None, q0=(0.3, 0.5), duration=0.01); "
            "print('twolink._kernels.sim' in sys.modules)")
    r = _run(["-c", code])
    assert r.returncode == 0 and r.stdout.strip() == "True" and r.stderr == "", r.stderr


def test_policy_is_scoped_to_the_command():
    """main() runs its handler under the auto policy and leaves the library's eager one behind."""
    assert _kernels.policy_name() == "eager"
    assert main(["warmup", "--quiet", "arm"]) == 0
    assert _kernels.policy_name() == "eager"
    with pytest.raises(ValueError, match="policy must be"):
        with _kernels.policy("sometimes"):
            pass


# ------------------------------------------------------------------ twolink warmup
def test_warmup_compiles_what_is_missing_and_covers_every_command(tmp_path):
    """Warm up a cache that lacks one module: it compiles just that one, with progress, and after it
    no command of the CLI or the lab compiles anything (the folder does not change)."""
    root = tmp_path / "cache"
    folder = _seed(root, drop=("arm",))
    r = _run(["-m", "twolink", "warmup"], NUMBA_CACHE_DIR=root)
    assert r.returncode == 0, r.stderr
    assert "compiled arm)" in r.stdout and str(folder) in r.stdout
    progress = [ln for ln in r.stderr.splitlines() if ln.startswith("fast kernels")]
    assert [re.search(r"\d/\d (\w+)", ln).group(1) for ln in progress] == list(_kernels.MODULES)
    assert "compiling" in progress[0] and all("cached" in ln for ln in progress[1:])
    assert {p.name.split("-")[2] for p in folder.glob("twolink-warm-*")} == set(_kernels.MODULES)
    again = _run(["-m", "twolink", "warmup"], NUMBA_CACHE_DIR=root)
    assert again.returncode == 0 and "already compiled" in again.stdout, again.stdout + again.stderr

    before = _compiled_files(folder)
    assert any(name.startswith("arm.fd_one") for name in before)
    commands = [
        SPRING,
        ["simulate", "follow", "--target", "1.2", "0.5", "--json"],
        ["simulate", "follow", "--target", "1.2", "0.5", "--path", "line", "--duration", "30", "--json"],
        ["simulate", "follow", "--target", "1.2", "0.5", "--model-error", "0.2", "--json"],
        ["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "10", "--json"],
        ["sweep", "spring", "--k", "50:2000:6", "--b", "0:100:6", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
         "--out", str(tmp_path / "m.png"), "--csv", str(tmp_path / "m.csv")],
    ] + [["lab", "--headless", "--script", str(SCRIPTS / f"{s}.toml"), "--until", "2.5"]
         for s in ("follow", "wall", "spring", "workspace")]
    code = ("import sys, json, contextlib, io, numpy as np\nfrom twolink.cli import main\nimport twolink\n"
            f"for argv in {commands!r}:\n"
            "    with contextlib.redirect_stdout(io.StringIO()):\n"
            "        assert main(argv) == 0, argv\n"
            "a = twolink.Arm(1.0, 0.8, 1.0, 0.8)\n"
            "a.forward_dynamics(np.array([0.1, 0.2]), np.zeros(2), np.zeros(2))\n"
            "a.forward_dynamics(np.ones((5, 2)), np.ones((5, 2)), np.ones((5, 2)))\n"
            "print('numba' in sys.modules)\n")
    r = _run(["-c", code], NUMBA_CACHE_DIR=root)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "True"      # the kernels were used
    assert "compiling" not in r.stderr, r.stderr
    assert _compiled_files(folder) == before


def test_warmup_says_so_when_the_kernels_are_off(monkeypatch, capsys):
    monkeypatch.setenv("TWOLINK_JIT", "0")
    assert main(["warmup"]) == 0
    assert "nothing to compile" in capsys.readouterr().out


def test_warmup_refuses_an_unknown_kernel(capsys):
    assert main(["warmup", "fastest"]) == 2
    err = capsys.readouterr().err
    assert f"KERNEL must be one of {', '.join(_kernels.MODULES)}" in err and err.count("\n") == 1


# ------------------------------------------------------------------ no writable cache folder
def _system_install(tmp_path) -> dict:
    """A copy of the package whose kernel folder cannot hold a ``__pycache__``, and a HOME without a cache.

    A file where numba wants a folder stops even root (who ignores permission bits), so this models a
    system install run by another user on any machine.
    """
    site = tmp_path / "site"
    shutil.copytree(Path(twolink.__file__).parent, site / "twolink",
                    ignore=shutil.ignore_patterns("__pycache__"))
    (site / "twolink" / "_kernels" / "__pycache__").write_text("not a folder")
    home = tmp_path / "home"
    home.mkdir()
    (home / ".cache").write_text("not a folder")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = _env(PYTHONPATH=site, HOME=home, TMPDIR=tmp)
    env.pop("XDG_CACHE_HOME", None)
    return env


def _arm_script(extra=""):
    return (f"{extra}import sys, numpy as np, twolink\n"
            "a = twolink.Arm(1.0, 0.8, 1.0, 0.8)\n"
            "q = np.array([0.3, 0.5]); qd = np.array([0.4, -0.2]); tau = np.array([1.0, 0.5])\n"
            "print(twolink.__file__)\n"
            "print(a.forward_dynamics(q, qd, tau).tolist())\n"
            "print('twolink._kernels.arm' in sys.modules)\n")


def _reference_qdd():
    a = twolink.Arm(1.0, 0.8, 1.0, 0.8)
    return _model.forward_dynamics(a.params, np.array([0.3, 0.5]), np.array([0.4, -0.2]), np.array([1.0, 0.5]))


def test_unwritable_package_and_home_cache_in_the_temp_folder(tmp_path):
    env = _system_install(tmp_path)
    r = subprocess.run([sys.executable, "-c", _arm_script()], capture_output=True, text=True, env=env,
                       timeout=900, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    path, qdd, used = r.stdout.splitlines()
    assert path.startswith(env["PYTHONPATH"])
    assert used == "True"
    np.testing.assert_allclose(json.loads(qdd), _reference_qdd(), rtol=RTOL)
    notices = [ln for ln in r.stderr.splitlines() if "cache" in ln]
    assert len(notices) == 1 and "caching them in" in notices[0] and env["TMPDIR"] in notices[0], r.stderr
    assert "Traceback" not in r.stderr
    private = Path(env["TMPDIR"]) / f"twolink-numba-cache-{os.getuid()}"
    assert oct(private.stat().st_mode & 0o777) == "0o700"
    assert any(p.name.startswith("arm.fd_one") for p in private.rglob("*.nbi"))
    # The next run loads them from there and says nothing (issue 21: it used to print both lines every time).
    again = subprocess.run([sys.executable, "-c", _arm_script()], capture_output=True, text=True, env=env,
                           timeout=900, cwd=str(tmp_path))
    assert again.returncode == 0 and again.stderr == "", again.stderr
    assert again.stdout.splitlines()[2] == "True"


def test_unwritable_everywhere_runs_uncached(tmp_path):
    env = _system_install(tmp_path)
    script = _arm_script("import tempfile; tempfile.tempdir = '/proc/no-such-folder'\n")
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=900,
                       cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    _path, qdd, used = r.stdout.splitlines()
    assert used == "True"
    np.testing.assert_allclose(json.loads(qdd), _reference_qdd(), rtol=RTOL)
    notices = [ln for ln in r.stderr.splitlines() if "cache" in ln]
    assert len(notices) == 1 and "running them uncached" in notices[0], r.stderr


def test_unwritable_cache_cli_says_it_on_one_line(tmp_path):
    """The CLI, on a system install: the small run on numpy, the big one says on one line, first, that it
    compiles and where its cache goes."""
    env = _system_install(tmp_path)
    small = subprocess.run([sys.executable, "-m", "twolink", *SPRING], capture_output=True, text=True, env=env,
                           timeout=900, cwd=str(tmp_path))
    assert small.returncode == 0 and _quiet(small.stderr), small.stderr
    assert json.loads(small.stdout)["final_error"] < 1e-3
    (line,) = _first_stderr_lines(["-m", "twolink", *SPRING[:-1], "--duration", "60"], env)
    assert line.startswith("twolink: compiling fast kernels, first run only (~"), line
    assert "cannot write the package folder or the user's cache folder: caching them in " in line, line
    assert env["TMPDIR"] in line


def test_a_foreign_temp_cache_folder_is_not_used(tmp_path, monkeypatch):
    """Someone else's (or a world-writable) folder under the predictable name could feed us pickles."""
    monkeypatch.setattr("tempfile.tempdir", str(tmp_path))
    planted = tmp_path / f"twolink-numba-cache-{os.getuid()}"
    planted.mkdir(mode=0o777)
    planted.chmod(0o777)
    got = _kernels.private_temp_dir()
    assert got is not None and Path(got) != planted and Path(got).parent == tmp_path
    assert Path(got).stat().st_mode & 0o077 == 0


# ------------------------------------------------------------------ the lab's switch-over
def _lab_states(script_name: str, until: float, switch_at=None):
    """Frame by frame (t, q, qd, tau, f_contact, phase) of a headless lab under the background policy;
    its kernels come in at ``switch_at`` (s), or never. Also returns the main thread's kernel calls that ran
    steps, per frame."""
    from twolink.app.app import Lab
    from twolink.app.kernels import LabKernels
    from twolink.app.script import load_script
    from twolink.app.settings import Settings
    from twolink.sim import fast as step_kernels  # the compiled stepper's adapter

    script = load_script(str(SCRIPTS / f"{script_name}.toml"))
    settings = Settings()
    settings.scene = script.scene
    calls = [0]
    inner = step_kernels.advance_simulator

    def counted(sim, n):
        done = inner(sim, n)   # (0 where the stepper is not there yet: the reference runs those steps)
        if done and threading.current_thread() is threading.main_thread():
            calls[0] += 1
        return done

    step_kernels.advance_simulator = counted
    lab = Lab(settings, headless=True, background_kernels=False)
    lab.kernels = LabKernels(lab.ctx.message, background=True, start=False)
    try:
        pending = list(script.events)
        rows, used = [], []
        while lab.script_time < until - 1e-9:
            if switch_at is not None and lab.script_time >= switch_at and lab.kernels.loader.state == "idle":
                lab.kernels.loader.start()
                assert lab.kernels.loader.wait(600) == "ready"   # loaded and published: the next frame uses it
            before = calls[0]
            lab.frame(pending)
            sim = lab.scene.sim
            rows.append((lab.time, sim.q.copy(), sim.qd.copy(), sim.tau.copy(), sim.f_contact.copy(),
                         getattr(sim.controller, "phase", None)))
            used.append(calls[0] - before)
    finally:
        step_kernels.advance_simulator = inner
        lab.close()
    return rows, used


@pytest.mark.parametrize("script_name, switch_at", [("wall", 1.7), ("spring", 0.5), ("follow", 1.3)])
def test_lab_switches_to_the_kernels_mid_run_without_a_jump(script_name, switch_at):
    warmup.warm(["step"])
    until = switch_at + 0.6
    ref, ref_used = _lab_states(script_name, until)
    got, used = _lab_states(script_name, until, switch_at)
    assert sum(ref_used) == 0                              # the reference ran on numpy throughout
    k = 1 + next(i for i, (t, *_rest) in enumerate(got) if t >= switch_at)   # the first frame after the switch
    assert sum(used[:k]) == 0 and all(n > 0 for n in used[k:])   # numpy, then compiled in every frame
    assert len(got) == len(ref)
    for (t, q, qd, tau, fc, phase), (tr, qr, qdr, taur, fcr, phaser) in zip(got, ref):
        assert t == tr and phase == phaser
        for name, a, b, scale in (("q", q, qr, 1.0), ("qd", qd, qdr, 1.0), ("tau", tau, taur, 1.0),
                                  ("f_contact", fc, fcr, 4e4)):   # contact: stiffness x reach
            err = float(np.max(np.abs(a - b)))
            assert err <= RTOL * max(scale, float(np.max(np.abs(b)))), f"{name} at t = {t}: {err:.3g}"
    # Continuity: the step across the switch is as small as its neighbours (no reset, no jump).
    steps = [float(np.max(np.abs(got[i + 1][1] - got[i][1]))) for i in range(k - 3, k + 3)]
    ref_steps = [float(np.max(np.abs(ref[i + 1][1] - ref[i][1]))) for i in range(k - 3, k + 3)]
    np.testing.assert_allclose(steps, ref_steps, rtol=1e-9, atol=1e-15)


def test_lab_on_a_cold_cache_runs_at_once_and_says_it_compiles(tmp_path):
    """A window's lab on a cold cache: frames run on numpy with numba not even imported, the HUD says
    "compiling fast kernels (first run only)", and closing stops the compiler process."""
    code = (
        "import sys\n"
        "from twolink.app import hud\n"
        "from twolink.app.app import Lab\n"
        "seen = []\n"
        "inner = hud.draw_bottom\n"
        "def spy(surface, rect, fonts, instruction, messages, now):\n"
        "    seen.extend(m for _t, m in messages)\n"
        "    return inner(surface, rect, fonts, instruction, messages, now)\n"
        "hud.draw_bottom = spy\n"
        "lab = Lab(headless=True, background_kernels=True, render=True)\n"
        "for _ in range(30):\n"
        "    lab.frame()\n"
        "proc = lab.kernels.loader._proc\n"
        "print(lab.kernels.loader.state, lab.time > 0.4, 'numba' in sys.modules)\n"
        "print('compiling fast kernels (first run only)' in seen)\n"
        "lab.close()\n"
        "print(proc.poll() is not None)\n")
    r = _run(["-c", code], NUMBA_CACHE_DIR=tmp_path / "cache")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["compiling", "True", "False", "True", "True"]


def test_lab_keeps_frames_short_while_the_kernels_come_in():
    """While compiling or loading, a frame feeds at most 1/30 s to the physics (the numpy path may fall
    behind real time then); the lab's own clamp comes back once the kernels are in, or failed."""
    from twolink.app.kernels import LOADING_MAX_FRAME, LabKernels
    from twolink.app.loop import FixedStepLoop

    class Loader:
        state, error, seconds, status = "idle", None, 3.0, None
        outcome = None

        def start(self):
            self.state = "compiling"

        def poll(self):
            return self.outcome

        def close(self):
            pass

    loop = FixedStepLoop(dt=1e-3, max_frame=0.25)
    messages = []
    kernels = LabKernels(messages.append, background=True, loop=loop)
    kernels.loader.close()
    kernels.loader = Loader()
    try:
        kernels.poll()                                  # the first frame: nothing starts yet ...
        assert kernels.loader.state == "idle" and loop.max_frame == LOADING_MAX_FRAME   # ... nor feeds start-up
        kernels.poll()                                  # the second: the compile starts
        assert kernels.loader.state == "compiling" and loop.max_frame == LOADING_MAX_FRAME
        assert loop.advance(1.0) == round(LOADING_MAX_FRAME / 1e-3)   # a 1 s stall feeds 33 steps
        kernels.loader.state = "loading"
        kernels.poll()
        assert loop.max_frame == LOADING_MAX_FRAME
        kernels.loader.state, kernels.loader.outcome = "ready", "ready"
        kernels.poll()
        assert loop.max_frame == 0.25 and messages == ["fast kernels ready"]
    finally:
        kernels.close()
