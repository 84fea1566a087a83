"""Compiled (numba) fast paths, loaded on first use.

Importing this package is free: numba is imported only by :func:`load`, which
the public functions call the first time they have work for a kernel. The
numpy code in :mod:`twolink.arm` (and friends) stays the reference; every
kernel here is tested against it to 1e-12 relative.

Set the environment variable ``TWOLINK_JIT=0`` to switch the fast paths off
(everything then runs the numpy reference). If numba cannot be imported the
fast paths are off too.

numba compiles each kernel once per machine and source version and keeps the
machine code on disk (``cache=True``). Three things here exist so that nobody
waits on that compiler without need:

* :func:`is_cached` tells, without importing numba, whether a kernel module's
  machine code is on disk for the current source;
* :func:`policy` lets a front end choose how :func:`load` decides:
  ``"eager"`` (the library's default: compile on first use), ``"auto"`` (the
  CLI: by cost, see :func:`load`), or ``"background"`` (the lab: never block;
  a module is used once a loader thread has :func:`publish`-ed it);
* the cache itself falls back to a private folder in the temp directory, or
  to no cache at all, when neither the package folder nor the user's cache
  folder can be written (a system install run by another user).
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import importlib.util
import os
import sys
import threading

# ast, hashlib, pickle, re, stat and tempfile are imported where they are used: `import twolink` stays light.

__all__ = ["load", "wanted", "enabled", "available", "is_cached", "cache_dir", "policy", "policy_name", "publish",
           "eager_here", "with_fma", "MODULES", "compile_estimate", "prepare_cache", "warmed", "mark_warmed",
           "private_temp_dir"]

# Options shared by every kernel. error_model="numpy" lets divisions return
# inf/nan instead of raising, which keeps the loops vectorisable. No fast-math
# licence, not even contraction: LLVM fuses multiply-adds by the shape of the
# code around them, so the single-arm loop and the SIMD batch loop (and the
# lab's stepper) rounded the same law differently, 1 ulp apart; without it an
# arm's run has the same bits in any loop and any batch. The multiply-adds that
# matter for speed are written out with ``_math.fma`` instead, which rounds
# once in every loop.
JIT_OPTIONS = dict(cache=True, nogil=True, error_model="numpy")


def with_fma() -> dict:
    """:data:`JIT_OPTIONS` plus FMA contraction, for kernels no other loop has to match bit for bit.

    The batched forward dynamics (``arm``), the spring sweep (``sweep``) and the
    Gymnasium step (``envs``, one kernel for a single environment and a batch)
    are each the only loop computing their results, and are checked against the
    numpy reference to a tolerance. Fused multiply-adds make them 1.2-1.5x
    faster. Functions inlined into them (``inline="always"``) take these flags.
    Called by those modules when imported, so a cache turned off first is honoured.
    """
    return dict(JIT_OPTIONS, fastmath={"contract"})

# The kernel modules a public path loads, in the order ``twolink warmup`` compiles them.
MODULES = ("arm", "sim", "step", "sweep")

# Rough costs (s) on the 2-core development VM, for the "auto" policy and the
# "compiling ... (~N s)" line: a cold compile of each module alone (measured
# with an empty NUMBA_CACHE_DIR; docs/performance.md), the numpy reference's
# time per unit of work (one arm-step, or one state for "arm"), and the cost
# of loading a cached module.
COMPILE_SECONDS = {"arm": 5.0, "sim": 20.0, "step": 15.0, "sweep": 12.0}
NUMPY_SECONDS = {"arm": 3e-7, "sim": 5e-4, "step": 5e-4, "sweep": 2e-5}
LOAD_SECONDS = 0.1
NUMPY_BUDGET = 2.0   # s: small work on a cold cache runs on numpy up to this estimate

_loaded: dict[str, object] = {}
_ready: set[str] = set()
_state = {"policy": "eager", "report": None, "announced": False, "cache": None}
_local = threading.local()
_lock = threading.RLock()
_HERE = os.path.dirname(os.path.abspath(__file__))


def enabled() -> bool:
    """Whether compiled fast paths may be used (``TWOLINK_JIT`` is not ``0``)."""
    return os.environ.get("TWOLINK_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


def available() -> bool:
    """Whether the fast paths are on and numba is installed (numba is not imported)."""
    if not enabled():
        return False
    if "numba_found" not in _state:
        _state["numba_found"] = "numba" in sys.modules or importlib.util.find_spec("numba") is not None
    return _state["numba_found"]


# ------------------------------------------------------------------ policy
@contextlib.contextmanager
def policy(name: str, report=None):
    """Within the block, :func:`load` decides by ``name``; ``report(line)`` gets the one-line notices.

    ``"eager"`` compiles on first use; ``"auto"`` weighs the work against the
    compile (see :func:`load`); ``"background"`` returns only modules already
    published by :func:`publish`, so the caller never blocks on numba.
    Without ``report`` the notices go to :func:`warnings.warn`.
    """
    if name not in ("eager", "auto", "background"):
        raise ValueError(f"policy must be 'eager', 'auto' or 'background', got {name!r}")
    with _lock:
        saved = dict(_state)
        _state["policy"] = name
        _state["report"] = report
        _state["announced"] = False
    try:
        yield
    finally:
        with _lock:
            _state["policy"], _state["report"], _state["announced"] = (
                saved["policy"], saved["report"], saved["announced"])
            if name == "background":
                _ready.clear()


def policy_name() -> str:
    """The policy :func:`load` follows now (in this thread)."""
    return "eager" if getattr(_local, "eager", False) else _state["policy"]


@contextlib.contextmanager
def eager_here():
    """In this thread, :func:`load` compiles on first use whatever the policy (a loader thread uses it)."""
    before = getattr(_local, "eager", False)
    _local.eager = True
    try:
        yield
    finally:
        _local.eager = before


def publish(names) -> None:
    """Let the ``"background"`` policy hand out these modules (their kernels are loaded)."""
    with _lock:
        _ready.update(names)


def _report(line: str) -> None:
    report = _state["report"]
    if report is not None:
        report(line)
    else:
        import warnings

        warnings.warn(line, UserWarning, stacklevel=4)


def compile_estimate(names) -> float:
    """Rough seconds to compile the listed modules that are not cached yet."""
    return sum(COMPILE_SECONDS[n] for n in names if not is_cached(n))


def _worth_loading(name: str, work):
    """The "auto" policy: compile or load ``name`` for ``work`` units, or run them on numpy?

    Returns False (numpy), True (load), or the line announcing a compile.

    Cached kernels load unless the work is tinier than the load itself (the
    end-effector track of a short run); unknown work (None) loads. Cold
    kernels compile only when numpy would take longer than
    ``NUMPY_BUDGET``: the compile is paid once, and every later run gains.
    That compile is announced once, on one line.
    """
    if work is not None:
        numpy_s = float(work) * NUMPY_SECONDS.get(name, 0.0)
        if numpy_s < min(LOAD_SECONDS, NUMPY_BUDGET):
            return False   # not worth even a look at the cache (one step of a numpy loop)
    cached = is_cached(name)
    if work is not None:
        if cached:
            return numpy_s >= LOAD_SECONDS
        if numpy_s <= NUMPY_BUDGET:
            return False
    elif cached:
        return True
    return f"compiling fast kernels, first run only (~{COMPILE_SECONDS.get(name, 10.0):.0f} s)"


# ------------------------------------------------------------------ loading
def load(name: str, work=None):
    """The kernel module ``twolink._kernels.<name>``, or ``None`` for the numpy path.

    The first call imports numba and the module; its kernels then load from
    numba's on-disk cache at their first call (compiling once per machine and
    source version). ``None`` if the fast paths are off, and, depending on
    the :func:`policy`:

    * ``"auto"``: ``work`` (arm-steps for ``sim``, ``step`` and ``sweep``;
      states for ``arm``; None for unknown) says whether loading pays: see
      :data:`COMPILE_SECONDS` and :data:`NUMPY_SECONDS`;
    * ``"background"``: until a loader thread has published ``name``.
    """
    mod = _loaded.get(name)
    if mod is False:
        return None
    mode = policy_name()
    if mode == "background":
        return mod if mod is not None and name in _ready else None
    if mod is not None:
        return mod
    if not _decide(name, work, mode):
        return None
    with _lock:
        mod = _loaded.get(name)
        if mod is None:
            mod = importlib.import_module(f"{__name__}.{name}")
            _loaded[name] = mod
    return mod


def wanted(name: str, work=None) -> bool:
    """Whether :func:`load` would hand out ``name`` for ``work`` now, decided without importing it.

    For work split over processes (a sweep's chunks): decide once for the
    whole, as ``load`` would, announcing a compile the same way.
    """
    mod = _loaded.get(name)
    if mod is False:
        return False
    mode = policy_name()
    if mode == "background":
        return mod is not None and name in _ready
    return mod is not None or _decide(name, work, mode)


def _decide(name: str, work, mode: str) -> bool:
    """Load ``name`` (not loaded yet) under ``mode``? Prepares the cache and says what needs saying."""
    if not available():
        _loaded[name] = False
        return False
    verdict = _worth_loading(name, work) if mode == "auto" else True
    if verdict is False:
        return False
    with _lock:
        prepare_cache()
        if isinstance(verdict, str) and not _state["announced"]:
            _state["announced"] = True   # one line per command, however many modules compile
            _report(verdict)
    return True


# ------------------------------------------------------------------ the cache on disk
def _writable_dir(path: str) -> bool:
    """numba's own test of a cache folder: create it, then a temporary file in it."""
    import tempfile

    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _subpath() -> str:
    """The folder numba uses inside a user-provided or user-wide cache for this package's kernels."""
    import hashlib

    return "_".join([os.path.basename(_HERE), hashlib.sha1(_HERE.encode()).hexdigest()])


def _numba_cache_dir_setting() -> str:
    if "numba" in sys.modules:
        from numba.core import config

        return config.CACHE_DIR or ""
    return os.environ.get("NUMBA_CACHE_DIR", "")


def _numba_choice():
    """Where numba itself would put the cache (its locators, in its order), or None if nowhere.

    Found once per process (and per NUMBA_CACHE_DIR): each look writes a test file.
    """
    user = _numba_cache_dir_setting()
    seen = _state.get("choice")
    if seen is not None and seen[0] == user:
        return seen[1]
    choice = _find_choice(user)
    _state["choice"] = (user, choice)
    return choice


def _find_choice(user: str):
    if user and _writable_dir(os.path.join(user, _subpath())):
        return os.path.join(user, _subpath())
    in_tree = os.path.join(_HERE, "__pycache__")
    if _writable_dir(in_tree):
        return in_tree
    home_cache = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser(os.path.join("~", ".cache"))
    user_wide = os.path.join(home_cache, "numba", _subpath())
    if _writable_dir(user_wide):
        return user_wide
    return None


def private_temp_dir():
    """A cache folder in the temp directory that only this user can write, or None."""
    import stat
    import tempfile

    uid = getattr(os, "getuid", lambda: None)()
    base = tempfile.gettempdir()
    path = os.path.join(base, f"twolink-numba-cache-{uid if uid is not None else 'user'}")
    try:
        os.mkdir(path, 0o700)
    except FileExistsError:
        pass
    except OSError:
        path = None
    if path is not None:
        # Someone else's folder (or a link) could feed us their pickles: only our own, private one will do.
        try:
            st = os.lstat(path)
            ok = stat.S_ISDIR(st.st_mode) and (uid is None or st.st_uid == uid) and not st.st_mode & 0o077
        except OSError:
            ok = False
        if not ok:
            path = None
    if path is None:
        try:
            path = tempfile.mkdtemp(prefix="twolink-numba-cache-")
        except OSError:
            return None
    return path if _writable_dir(path) else None


def prepare_cache() -> None:
    """Make sure numba finds a folder for its cache; say so on one line when it is a fallback."""
    if _state["cache"] is not None:
        return
    choice = _numba_choice()
    if choice is not None:
        _state["cache"] = choice
        return
    fallback = _fallback_dir()
    places = f"{os.path.join(_HERE, '__pycache__')} or the user's cache folder"
    if fallback is not None:
        os.environ["NUMBA_CACHE_DIR"] = fallback   # read by numba at import, and by our subprocesses
        if "numba" in sys.modules:
            from numba.core import config

            config.CACHE_DIR = fallback
        _state["cache"] = os.path.join(fallback, _subpath())
        _report(f"cannot write the fast kernels' cache to {places}; caching them in {fallback}")
    else:
        JIT_OPTIONS["cache"] = False   # read by the kernel modules when they are imported
        _state["cache"] = ""
        _report(f"cannot write the fast kernels' cache to {places} or a temporary folder; "
                "running them uncached (they compile in every process)")


def _fallback_dir():
    """The temp-folder fallback, found once per process (a refused folder means a fresh one each look)."""
    if "fallback" not in _state:
        _state["fallback"] = private_temp_dir()
    return _state["fallback"]


def cache_dir():
    """The folder holding the compiled kernels (numba's choice, or the fallback), or None if uncached."""
    if _state["cache"] is None:
        choice = _numba_choice()
        if choice is None:
            fallback = _fallback_dir()
            return None if fallback is None else os.path.join(fallback, _subpath())
        return choice
    return _state["cache"] or None


# ------------------------------------------------------------------ is it cached?
class _Opaque:
    """Stands in for every class an index file names, so reading one imports (and runs) nothing."""

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        pass


def _read_index(f):
    """numba's index after its version header: ``(stamp, overloads)``, read without importing a class."""
    import pickle

    class IndexReader(pickle.Unpickler):
        def find_class(self, module, name):
            return _Opaque

    return IndexReader(f).load()


def _numba_version():
    import re

    spec = importlib.util.find_spec("numba")
    if spec is None or not spec.origin:
        return None
    try:
        with open(os.path.join(os.path.dirname(spec.origin), "_version.py"), encoding="utf-8") as f:
            m = re.search(r'"version":\s*"([^"]+)"', f.read())
    except OSError:
        return None
    return m.group(1) if m else None


@functools.lru_cache(maxsize=16)
def _entries(source: str) -> list[str]:
    """Qualified names of the functions a module compiles on its own (njit, not inlined)."""
    import ast

    names = []
    for node in ast.parse(source).body:
        if not isinstance(node, ast.FunctionDef):
            continue
        for dec in node.decorator_list:
            call = dec if isinstance(dec, ast.Call) else None
            func = call.func if call is not None else dec
            if not (isinstance(func, ast.Attribute) and func.attr == "njit"):
                continue
            text = ast.unparse(dec)
            if "inline" not in text and "_INLINE" not in text:
                names.append(node.name)
    return names


def _fresh(index_path: str, stamps, version) -> bool:
    import pickle

    try:
        with open(index_path, "rb") as f:
            found_version = pickle.load(f)
            if version is not None and found_version != version:
                return False
            found_stamp, overloads = _read_index(f)
    except Exception:  # unreadable or foreign: numba would recompile too
        return False
    if found_stamp not in stamps:
        return False
    folder = os.path.dirname(index_path)
    return any(isinstance(v, str) and os.path.exists(os.path.join(folder, v)) for v in dict(overloads).values())


def is_cached(name: str) -> bool:
    """Whether every kernel of ``twolink._kernels.<name>`` has machine code on disk for its current source.

    Reads numba's index files (without importing numba); a kernel that is
    cached for another CPU or another argument type still counts, so this
    can be optimistic, never pessimistic for a warmed-up cache.
    """
    folder = cache_dir()
    if not folder:
        return False
    path = os.path.join(_HERE, f"{name}.py")
    try:
        st = os.stat(path)
        key = (name, folder, os.stat(folder).st_mtime_ns, st.st_mtime_ns, st.st_size)
    except OSError:
        return False
    seen = _cached_seen.get(name)
    if seen is not None and seen[0] == key:
        return seen[1]   # nothing was written to the folder since the last look
    answer = _is_cached(name, folder, path, st)
    _cached_seen[name] = (key, answer)
    return answer


_cached_seen: dict = {}


def _is_cached(name, folder, path, st) -> bool:
    import hashlib

    try:
        with open(path, "rb") as f:
            source = f.read()
    except OSError:
        return False
    # numba 0.68 stamps an index with the source's sha256; older releases used (mtime, size).
    stamps = (hashlib.sha256(source).digest(), (st.st_mtime, st.st_size))
    version = _numba_version()
    tag = f".py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}.nbi"
    try:
        files = os.listdir(folder)
    except OSError:
        return False
    for entry in _entries(source.decode("utf-8")):
        prefix = f"{name}.{entry}-"
        if not any(f.startswith(prefix) and f.endswith(tag)
                   and _fresh(os.path.join(folder, f), stamps, version)
                   for f in files):
            return False
    return True


# ------------------------------------------------------------------ warmed up?
def _marker(name: str):
    """The file ``twolink warmup`` leaves beside the cache once ``name``'s workloads ran on this source."""
    import hashlib

    folder = cache_dir()
    if not folder:
        return None
    h = hashlib.sha256()
    try:
        for f in sorted(os.listdir(_HERE)):
            if f.endswith(".py"):
                h.update(f.encode())
                with open(os.path.join(_HERE, f), "rb") as fh:
                    h.update(fh.read())
    except OSError:
        return None
    h.update(f"{_numba_version()} {sys.version}".encode())
    return os.path.join(folder, f"twolink-warm-{name}-{h.hexdigest()[:16]}")


def warmed(names) -> bool:
    """Whether :func:`twolink.warmup.warm` ran every one of ``names`` against the current kernels.

    Stricter than :func:`is_cached`: every signature its workloads use was
    compiled, for this numba and these sources.
    """
    for n in names:
        marker = _marker(n)
        if marker is None or not os.path.exists(marker):
            return False
    return True


def mark_warmed(name: str) -> None:
    """Record that ``name``'s warm-up workloads ran (a missing record only costs a second warm-up)."""
    marker = _marker(name)
    if marker is not None:
        try:
            with open(marker, "w"):
                pass
        except OSError:
            pass
