"""The kernel loader in parts: one record per module, no process-wide writes, a read-only install, nothing compiled
after ``twolink warmup``.

Each check that needs a fresh interpreter runs in a subprocess. "Nothing compiled" is read off the cache folders:
their files (names, sizes, modification times) are listed before and after.
"""

from __future__ import annotations

import json
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

import twolink
from twolink import _kernels, warmup

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "docs" / "scripts"
EXAMPLES = ROOT / "examples"
PACKAGE = Path(twolink.__file__).parent
SPRING = ["simulate", "spring", "--k", "400", "--b", "15", "--rest", "0.9", "0.6", "--start", "1.3", "-0.4",
          "--json"]


def _env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "TWOLINK_JIT", "XDG_CACHE_HOME")}
    env.update({k: str(v) for k, v in extra.items()})
    env.setdefault("SDL_VIDEODRIVER", "dummy")
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    env.setdefault("MPLBACKEND", "Agg")
    return env


def _python(code, cwd=ROOT, prefix=(), timeout=1200, **env):
    return subprocess.run([*prefix, sys.executable, "-c", code], capture_output=True, text=True, env=_env(**env),
                          timeout=timeout, cwd=str(cwd))


def _files(*folders) -> dict:
    """Every file under ``folders``: path -> (size, mtime)."""
    out = {}
    for folder in folders:
        for p in Path(folder).rglob("*"):
            if p.is_file():
                st = p.stat()
                out[str(p)] = (st.st_size, st.st_mtime_ns)
    return out


# ------------------------------------------------------------------ one record per kernel module
def test_every_table_derives_from_the_records():
    names = tuple(k.name for k in _kernels.KERNELS)
    assert _kernels.MODULES == warmup.KERNELS == names
    assert "envs" in names   # the Gymnasium kernels are warmed up too
    assert set(_kernels.COMPILE_SECONDS) == set(_kernels.NUMPY_SECONDS) == set(warmup.WORKLOADS) == set(names)
    for k in _kernels.KERNELS:
        assert (PACKAGE / "_kernels" / f"{k.name}.py").is_file(), k
        assert warmup.WORKLOADS[k.name] is getattr(warmup, k.workload), k
        assert k.compile_seconds > 0 and k.numpy_seconds > 0, k


def test_only_a_registered_module_loads():
    with pytest.raises(ValueError, match=r"kernel must be one of arm, sim, step, sweep, envs, got 'cache'"):
        _kernels.load("cache")


def test_the_jit_options_are_a_new_dict_each_time():
    a, b = _kernels.JIT_OPTIONS, _kernels.JIT_OPTIONS
    assert a == b and a is not b
    a["cache"] = "changed"
    assert _kernels.JIT_OPTIONS["cache"] in (True, False)
    assert _kernels.with_fma()["fastmath"] == {"contract"}


# ------------------------------------------------------------------ import order, the user's numba code
USER_CODE = '''
import numba

@numba.njit(cache=True)
def double(x):
    return 2.0 * x
'''

ORDER = '''
import json, os, sys
sys.path.insert(0, {user!r})
if {numba_first}:
    import numba
    import user_kernels
import numpy as np
import twolink
from twolink import _kernels
a = twolink.Arm(1.0, 0.8, 1.0, 0.8)
a.forward_dynamics(np.ones((3, 2)), np.ones((3, 2)), np.ones((3, 2)))
kern = _kernels.load("arm")
if not {numba_first}:
    import numba
    import user_kernels
user_kernels.double(1.5)
print(json.dumps({{
    "kernel_cache": kern.fd_flat._cache.cache_path,
    "cache_dir": _kernels.cache_dir(),
    "hits": sum(kern.fd_flat.stats.cache_hits.values()),
    "misses": sum(kern.fd_flat.stats.cache_misses.values()),
    "user_cache": user_kernels.double._cache.cache_path,
    "numba_cache_dir": numba.core.config.CACHE_DIR,
    "env": os.environ.get("NUMBA_CACHE_DIR"),
}}))
'''


def test_import_order_does_not_matter_and_the_users_numba_code_is_untouched(tmp_path):
    warmup.warm(["arm"])
    user = tmp_path / "user"
    user.mkdir()
    (user / "user_kernels.py").write_text(USER_CODE)
    alone = _python(f"import sys; sys.path.insert(0, {str(user)!r}); import user_kernels; user_kernels.double(1.0); "
                    "print(user_kernels.double._cache.cache_path)")
    assert alone.returncode == 0, alone.stderr
    before = _files(_kernels.cache_dir())
    got = []
    for numba_first in (True, False):
        r = _python(ORDER.format(user=str(user), numba_first=numba_first))
        assert r.returncode == 0, r.stderr
        got.append(json.loads(r.stdout.splitlines()[-1]))
    assert got[0] == got[1]
    seen = got[0]
    assert seen["kernel_cache"] == seen["cache_dir"] == _kernels.cache_dir()
    assert seen["hits"] >= 1 and seen["misses"] == 0            # loaded from the cache, compiled nothing
    assert seen["user_cache"] == alone.stdout.strip() == str(user / "__pycache__")
    assert seen["numba_cache_dir"] == "" and seen["env"] is None   # numba's config and the environment as they were
    assert _files(_kernels.cache_dir()) == before


# ------------------------------------------------------------------ a read-only install (issue 21)
def _can_drop_privileges() -> bool:
    return hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("setpriv") is not None


@pytest.fixture
def read_only_install():
    """A copy of the package, with this checkout's compiled kernels in it, that the user running it cannot write.

    Run as root, the copy stays root's and the runs drop to user ``nobody`` (root ignores permission bits, so a
    read-only folder would not stop it); otherwise the copy is made read-only for the user running the tests.
    """
    if not _can_drop_privileges() and hasattr(os, "geteuid") and os.geteuid() == 0:
        pytest.skip("root without setpriv: cannot run as a user who lacks write permission")
    warmup.warm()   # the checkout's own cache is complete (cheap when `make install` ran `twolink warmup`)
    source_cache = Path(_kernels.cache_dir())
    assert source_cache == PACKAGE / "_kernels" / "__pycache__", "the checkout's cache must be in the package"
    base = Path(tempfile.mkdtemp(prefix="twolink-readonly-"))
    try:
        site = base / "site"
        shutil.copytree(PACKAGE, site / "twolink", ignore=shutil.ignore_patterns("__pycache__"))
        shutil.copytree(source_cache, site / "twolink" / "_kernels" / "__pycache__",
                        ignore=shutil.ignore_patterns("*.pyc", "*.tmp.*"))
        home, tmp = base / "home", base / "tmp"
        home.mkdir()
        tmp.mkdir()
        prefix = ()
        if _can_drop_privileges():
            for p in (home, tmp):
                os.chown(p, 65534, 65534)
            for p in [base, *site.rglob("*"), site]:
                p.chmod(0o755 if p.is_dir() else 0o644)   # readable by nobody, writable only by root
            prefix = ("setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "--")
        else:
            for p in [*site.rglob("*"), site]:
                p.chmod(0o555 if p.is_dir() else 0o444)
        yield {"site": site, "home": home, "tmp": tmp, "prefix": prefix}
    finally:
        for p in [base, *base.rglob("*")]:
            try:
                p.chmod(0o755 if p.is_dir() else 0o644)
            except OSError:
                pass
        shutil.rmtree(base, ignore_errors=True)


RUN = '''
import contextlib, io, json, sys
import numpy as np
import twolink
from twolink.cli import main
assert twolink.__file__.startswith({site!r}), twolink.__file__
with contextlib.redirect_stdout(io.StringIO()) as out:
    code = main({argv!r})
a = twolink.Arm(1.0, 0.8, 1.0, 0.8)
a.forward_dynamics(np.array([0.3, 0.5]), np.zeros(2), np.zeros(2))
a.forward_dynamics(np.ones((4, 2)), np.ones((4, 2)), np.ones((4, 2)))
from twolink import _kernels
print(json.dumps({{"code": code, "final_error": json.loads(out.getvalue())["final_error"],
                  "used": sorted(m for m in sys.modules if m in ("twolink._kernels.sim", "twolink._kernels.arm")),
                  "read": list(_kernels.cache.read_dirs()), "write": _kernels.cache_dir()}}))
'''


def _run_installed(inst, argv=SPRING):
    code = RUN.format(site=str(inst["site"]), argv=list(argv))
    return _python(code, cwd=inst["tmp"], prefix=inst["prefix"], PYTHONPATH=inst["site"], HOME=inst["home"],
                   TMPDIR=inst["tmp"])


def test_a_read_only_install_reads_its_own_kernels_and_says_nothing(read_only_install):
    inst = read_only_install
    shipped = inst["site"] / "twolink" / "_kernels" / "__pycache__"
    before = _files(shipped, inst["home"], inst["tmp"])
    r = _run_installed(inst)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""                                         # no "cannot write", no "compiling"
    seen = json.loads(r.stdout.splitlines()[-1])
    assert seen["code"] == 0 and seen["final_error"] < 1e-3
    assert seen["used"] == ["twolink._kernels.arm", "twolink._kernels.sim"]
    assert seen["read"][0] == str(shipped)
    assert _files(shipped, inst["home"], inst["tmp"]) == before    # read where they are: nothing compiled or copied


def test_a_read_only_install_compiles_only_what_it_lacks_and_says_it_once(read_only_install):
    inst = read_only_install
    shipped = inst["site"] / "twolink" / "_kernels" / "__pycache__"
    shipped.chmod(0o755)
    for f in shipped.glob("arm.*"):
        f.chmod(0o644)
        f.unlink()
    if not inst["prefix"]:
        shipped.chmod(0o555)
    r = _run_installed(inst)
    assert r.returncode == 0, r.stderr
    notices = [ln for ln in r.stderr.splitlines() if "kernels" in ln]
    assert len(notices) == 1, r.stderr
    assert "compiling fast kernels, first run only" in notices[0] and "read-only" in notices[0], notices
    seen = json.loads(r.stdout.splitlines()[-1])
    assert seen["write"].startswith(str(inst["home"])) and seen["write"] in notices[0]
    written = _files(seen["write"])
    assert written and all(Path(p).name.startswith(("arm.", "twolink-warm")) for p in written)   # arm alone
    again = _run_installed(inst)
    assert again.returncode == 0 and again.stderr == "", again.stderr
    assert _files(seen["write"]) == written


# ------------------------------------------------------------------ after `twolink warmup`, nothing compiles
def _commands(out: Path) -> list:
    user_controller = EXAMPLES / "controllers" / "pd_gravity.py"
    return [
        SPRING,
        ["simulate", "follow", "--target", "1.2", "0.5", "--json"],
        ["simulate", "follow", "--target", "1.2", "0.5", "--mode", "kinematic", "--json"],
        ["simulate", "follow", "--target", "1.2", "0.5", "--path", "line", "--duration", "30", "--json"],
        ["simulate", "follow", "--target", "1.2", "0.5", "--model-error", "0.2", "--json"],
        ["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "10", "--json"],
        ["simulate", "custom", "--controller", str(user_controller), "--target", "1.0", "0.5", "--json"],
        ["sweep", "spring", "--k", "50:2000:6", "--b", "0:100:6", "--start", "1.3", "-0.2", "--rest", "0.9", "0.4",
         "--out", str(out / "m.png"), "--csv", str(out / "m.csv")],
        ["workspace", "--dq1", "10", "--dq2", "10", "--out", str(out / "w.png")],
        ["reach", "1.0", "0.5", "--json"],
        ["export", "mjcf", "--out", str(out / "arm.xml")],
        ["export", "urdf", "--out", str(out / "arm.urdf")],
        ["check", str(EXAMPLES / "exercises" / "solutions" / "task0_relative.py"), "--json"],
        ["demo", "--out", str(out / "demo"), "--tasks", "follow"],
        ["realaigym", "run", "--system", "acrobot", "--json"],
        ["realaigym", "robustness", "--system", "pendubot", "--json"],
        ["warmup"],
    ] + [["lab", "--headless", "--script", str(SCRIPTS / f"{s}.toml"), "--until", "2.5"]
         for s in ("follow", "wall", "spring", "workspace", "swingup")]


EVERYTHING = '''
import contextlib, io, sys
import numpy as np
from twolink.cli import main
for argv in {commands!r}:
    with contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    assert code == 0, (argv, code)
import twolink
a = twolink.Arm(1.0, 0.8, 1.0, 0.8)
a.forward_dynamics(np.array([0.1, 0.2]), np.zeros(2), np.zeros(2))
a.forward_dynamics(np.ones((5, 2)), np.ones((5, 2)), np.ones((5, 2)))
a.forward_dynamics(np.ones((5, 2)), np.ones((5, 2)), np.ones((5, 2)), f_ext=np.ones((5, 2)))
import gymnasium as gym
import twolink.envs
for env_id in twolink.envs.ENV_IDS:
    env = gym.make(env_id)
    env.reset(seed=1)
    env.step(env.action_space.sample())
    env.close()
    for mode in ("vector_entry_point", "sync"):
        vec = gym.make_vec(env_id, num_envs=3, vectorization_mode=mode)
        vec.reset(seed=1)
        vec.step(vec.action_space.sample())
        vec.close()
print(sorted(m for m in sys.modules if m.startswith("twolink._kernels.")))
'''


def test_after_warmup_no_command_scene_or_environment_compiles(tmp_path):
    """``twolink warmup``, then every command, a lab script in every scene, and a reset and step of every
    registered environment (single, native vector, and Gymnasium's sync vector of singles): the cache
    folder's files do not change.

    The cache is a folder of its own (``NUMBA_CACHE_DIR``), seeded with this checkout's machine code, so
    that tests running beside this one cannot touch it."""
    pytest.importorskip("gymnasium")
    pytest.importorskip("pygame")
    warmup.warm()   # the checkout's own cache is complete (cheap when `make install` ran `twolink warmup`)
    root = tmp_path / "cache"
    where = _python("from twolink import warmup; print(warmup.cache_dir())", NUMBA_CACHE_DIR=root)
    folder = Path(where.stdout.strip())
    assert folder.is_relative_to(root), where.stdout + where.stderr
    for f in Path(_kernels.cache_dir()).iterdir():
        if f.suffix in (".nbi", ".nbc"):
            shutil.copy2(f, folder / f.name)
    r = subprocess.run([sys.executable, "-m", "twolink", "warmup"], capture_output=True, text=True,
                       env=_env(NUMBA_CACHE_DIR=root), timeout=1800, cwd=str(ROOT))
    assert r.returncode == 0, r.stderr
    before = _files(folder)
    assert any(Path(p).name.startswith("envs.") for p in before)    # the Gymnasium kernels were compiled
    assert {Path(p).name.split("-")[2] for p in before if Path(p).name.startswith("twolink-warm-")} == set(
        _kernels.MODULES)
    # A command at a time in its own interpreter would be slow; commands in one interpreter could hide a compile
    # behind one another's: everything runs in the first, and each lab script also alone.
    runs = [_python(EVERYTHING.format(commands=_commands(tmp_path)), cwd=tmp_path, NUMBA_CACHE_DIR=root)]
    runs += [subprocess.run([sys.executable, "-m", "twolink", *argv], capture_output=True, text=True,
                            env=_env(NUMBA_CACHE_DIR=root), timeout=600, cwd=str(tmp_path))
             for argv in _commands(tmp_path)[-4:]]
    for run in runs:
        assert run.returncode == 0, run.stderr
        assert "compiling" not in run.stderr, run.stderr
    used = set(json.loads(runs[0].stdout.splitlines()[-1].replace("'", '"')))
    assert {f"twolink._kernels.{n}" for n in _kernels.MODULES} <= used   # every kernel module did its work
    assert _files(folder) == before


# ------------------------------------------------------------------ an edit to an inlined source recompiles
EE = '''
import json, sys
import numpy as np
import twolink
from twolink import _kernels
assert twolink.__file__.startswith({site!r}), twolink.__file__
kern = _kernels.load("arm")
arm = twolink.Arm(1.0, 0.8, 1.0, 0.8)
pos, _vel = kern.ee_state(arm.packed, np.array([[0.3, 0.5]]), np.zeros((1, 2)))
stats = kern.ee_flat.stats
print(json.dumps({{"x": float(pos[0, 0]), "x_numpy": float(arm.fk(np.array([0.3, 0.5]))[0]),
                  "hits": sum(stats.cache_hits.values()), "misses": sum(stats.cache_misses.values()),
                  "cache": kern.ee_flat._cache.cache_path}}))
'''
EE_LINE = "    x = P[P_BX] + l1 * c1 + l2 * c12\n"


def test_an_edit_to_an_inlined_source_recompiles_the_modules_built_from_it(tmp_path):
    """numba stamps a kernel's cache with its own file's hash: arm.py inlines physics.ee, and an edit there
    alone must not load the machine code compiled before it."""
    site = tmp_path / "site"
    shutil.copytree(PACKAGE, site / "twolink", ignore=shutil.ignore_patterns("__pycache__"))
    kernels = site / "twolink" / "_kernels"
    assert "physics" in _kernels.cache.sources("arm") and "_math" in _kernels.cache.sources("arm")
    assert {"loop", "laws", "physics", "_math", "layout"} <= set(_kernels.cache.sources("sim"))
    code = EE.format(site=str(site))
    env = {"PYTHONPATH": site, "XDG_CACHE_HOME": tmp_path / "home", "TMPDIR": tmp_path}

    def run():
        r = _python(code, cwd=tmp_path, **env)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout.splitlines()[-1])

    first = run()
    assert first["cache"] == str(kernels / "__pycache__")
    assert first["misses"] == 1 and abs(first["x"] - first["x_numpy"]) < 1e-12   # compiled, the reference's x
    assert run()["hits"] == 1                                                     # then read from the cache
    physics = kernels / "physics.py"
    text = physics.read_text()
    assert text.count(EE_LINE) == 1, "physics.ee changed: update EE_LINE"
    physics.write_text(text.replace(EE_LINE, EE_LINE.rstrip("\n") + " + 0.25\n"))
    edited = run()
    assert edited["misses"] == 1 and edited["hits"] == 0                          # not the first run's code
    assert edited["x"] == pytest.approx(first["x"] + 0.25, abs=1e-12)             # the edit's
    assert run()["hits"] == 1 and run()["x"] == edited["x"]


# ------------------------------------------------------------------ a marker is only as good as the cache under it
WARMED = "from twolink import warmup; print(warmup.warmed(['arm']))"


def _restamp(index: Path, stamp: bytes) -> None:
    """Rewrite a numba index as a process compiled from other sources would leave it: another source stamp."""
    with open(index, "rb") as f:
        version = pickle.load(f)
        _stamp, overloads = pickle.loads(f.read())
    with open(index, "wb") as f:
        pickle.dump(version, f, protocol=-1)
        f.write(pickle.dumps((stamp, overloads), protocol=-1))


def test_a_marker_does_not_outlive_an_overwritten_or_deleted_cache(tmp_path):
    """The warm-up marker of a module holds its combined source stamp and its cache files' names, sizes and times:
    a cache overwritten since (by a process compiled from other sources) or partly deleted is not warm, and
    ``twolink warmup`` compiles again. No clock is read: a modification time is set explicitly."""
    warmup.warm(["arm"])   # the checkout's own cache (cheap after `twolink warmup`)
    root = tmp_path / "cache"
    where = _python("from twolink import warmup; print(warmup.cache_dir())", NUMBA_CACHE_DIR=root)
    folder = Path(where.stdout.strip())
    assert folder.is_relative_to(root), where.stdout + where.stderr
    for f in Path(_kernels.cache_dir()).glob("arm.*"):
        if f.suffix in (".nbi", ".nbc"):
            shutil.copy2(f, folder / f.name)

    def cli():
        r = subprocess.run([sys.executable, "-m", "twolink", "warmup", "arm"], capture_output=True, text=True,
                           env=_env(NUMBA_CACHE_DIR=root), timeout=1800, cwd=str(ROOT))
        assert r.returncode == 0, r.stderr
        return r.stdout

    def warm_now():
        r = _python(WARMED, NUMBA_CACHE_DIR=root)
        assert r.returncode == 0, r.stderr
        return r.stdout.strip()

    assert warm_now() == "False"                        # the machine code is there, but no warm-up ran here
    assert "all were cached already" in cli()
    assert warm_now() == "True"
    (marker_path,) = folder.glob("twolink-warm-arm-*")
    marker = json.loads(marker_path.read_text())
    assert marker["stamp"] == _kernels.cache.source_stamp("arm").hex()
    assert {f for f, _size, _mtime in marker["files"]} == {p.name for p in folder.glob("arm.*")}
    index = sorted(folder.glob("arm.*.nbi"))
    assert len(index) >= 2, sorted(p.name for p in folder.iterdir())

    # Touched (same bytes, another time): not warm; a warm-up finds it cached and writes the marker again.
    st = index[0].stat()
    os.utime(index[0], ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000_000))
    assert warm_now() == "False"
    assert "all were cached already" in cli()
    assert warm_now() == "True"
    # Overwritten by a process compiled from other sources: not warm, and the warm-up compiles it again.
    _restamp(index[0], b"other sources")
    assert warm_now() == "False"
    assert "compiled arm" in cli()
    assert warm_now() == "True"
    with open(index[0], "rb") as f:
        pickle.load(f)
        assert _kernels.cache._read_index(f)[0] == _kernels.cache.source_stamp("arm")   # recompiled, restamped
    # Partly deleted: one index file gone.
    index[-1].unlink()
    assert warm_now() == "False"
    assert "compiled arm" in cli() and index[-1].exists()
    assert warm_now() == "True"
    assert marker_path.exists() and json.loads(marker_path.read_text()) != marker
