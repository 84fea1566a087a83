"""The loader: hands out a kernel module, or None for the numpy path, by a policy.

One :class:`Loader` per process (:data:`LOADER`); :mod:`twolink._kernels`
re-exports its methods as functions. Importing this module imports neither
numba nor a kernel module.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys
import threading

from . import cache, markers
from .registry import COMPILE_SECONDS, NUMPY_SECONDS, record

__all__ = ["Loader", "LOADER", "POLICIES", "LOAD_SECONDS", "NUMBA_START_SECONDS", "NUMPY_BUDGET", "enabled",
           "available", "cached", "compile_estimate"]

POLICIES = ("eager", "auto", "background")
LOAD_SECONDS = 0.1   # s: loading one cached module once numba is in
NUMBA_START_SECONDS = 0.35   # s: numba's import and registry set-up, paid by a process's first kernel module
NUMPY_BUDGET = 2.0   # s: small work on a cold cache runs on numpy up to this estimate
PACKAGE = __name__.rpartition(".")[0]


def enabled() -> bool:
    """Whether compiled fast paths may be used (``TWOLINK_JIT`` is not ``0``)."""
    return os.environ.get("TWOLINK_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


_found: dict = {}


def available() -> bool:
    """Whether the fast paths are on and numba is installed (numba is not imported)."""
    if not enabled():
        return False
    if "numba" not in _found:
        _found["numba"] = "numba" in sys.modules or importlib.util.find_spec("numba") is not None
    return _found["numba"]


def cached(name: str) -> bool:
    """Whether ``name``'s machine code is on disk: its warm-up marker (a cheap look), else numba's index files."""
    return markers.warmed([name]) or cache.is_cached(name)


def compile_estimate(names) -> float:
    """Rough seconds to compile the listed modules that are not cached yet."""
    return sum(COMPILE_SECONDS[n] for n in names if not cached(n))


class Loader:
    """Imports kernel modules on demand, under a policy scoped by :meth:`policy`.

    ``"eager"`` (the library's default) compiles on first use; ``"auto"`` (the
    CLI) weighs the work against the compile; ``"background"`` (the lab) hands
    out only modules a loader thread has :meth:`publish`-ed.
    """

    def __init__(self):
        self._loaded: dict[str, object] = {}   # name -> module, or False when the fast paths are off
        self._ready: set[str] = set()
        self._policy = "eager"
        self._report = None
        self._announced = False
        self._local = threading.local()
        self._lock = threading.RLock()

    # ------------------------------------------------------------ policy
    @contextlib.contextmanager
    def policy(self, name: str, report=None):
        """Within the block, :meth:`load` decides by ``name``; ``report(line)`` gets the one-line notices.

        Without ``report`` the notices go to :func:`warnings.warn`.
        """
        if name not in POLICIES:
            raise ValueError(f"policy must be 'eager', 'auto' or 'background', got {name!r}")
        with self._lock:
            saved = self._policy, self._report, self._announced
            self._policy, self._report, self._announced = name, report, False
        try:
            yield
        finally:
            with self._lock:
                self._policy, self._report, self._announced = saved
                if name == "background":
                    self._ready.clear()

    def policy_name(self) -> str:
        """The policy :meth:`load` follows now (in this thread)."""
        return "eager" if getattr(self._local, "eager", False) else self._policy

    @contextlib.contextmanager
    def eager_here(self):
        """In this thread, :meth:`load` compiles on first use whatever the policy (a loader thread uses it)."""
        before = getattr(self._local, "eager", False)
        self._local.eager = True
        try:
            yield
        finally:
            self._local.eager = before

    def publish(self, names) -> None:
        """Let the ``"background"`` policy hand out these modules (their kernels are loaded)."""
        with self._lock:
            self._ready.update(names)

    # ------------------------------------------------------------ loading
    def load(self, name: str, work=None):
        """The kernel module ``twolink._kernels.<name>``, or ``None`` for the numpy path.

        The first call imports numba and the module, and places its kernels'
        cache (:func:`~twolink._kernels.cache.place`); they load from the cache
        at their first call (compiling once per machine and source version).
        ``None`` if the fast paths are off, and, depending on the policy:

        * ``"auto"``: ``work`` (in the unit of the module's record; None for
          unknown) says whether loading pays: see :mod:`~twolink._kernels.registry`;
        * ``"background"``: until a loader thread has published ``name``.
        """
        mod = self._loaded.get(name)
        if mod is False:
            return None
        mode = self.policy_name()
        if mode == "background":
            return mod if mod is not None and name in self._ready else None
        if mod is not None:
            return mod
        if not self._decide(name, work, mode):
            return None
        with self._lock:
            mod = self._loaded.get(name)
            if mod is None:
                mod = self._import(name)
                self._loaded[name] = mod
        return mod

    def _import(self, name: str):
        with _no_cyclic_gc():
            mod = importlib.import_module(f"{PACKAGE}.{name}")
            if "numba" in sys.modules:
                # What numba's first cached load does (its typing and lowering registries), done here with the
                # import: both only build objects, and the collector's passes over them were ~10% of a warm
                # command's start-up.
                from numba.core.registry import cpu_target

                cpu_target.target_context.refresh()
        cache.place([m for n, m in list(sys.modules.items()) if n.startswith(PACKAGE + ".") and m is not None],
                    on_miss=self._compiling)
        # Kernels typed at definition: compiled once their cache is in place, and nothing else (a wrong type
        # raises TypeError instead of compiling another version).
        for fname, sig in getattr(mod, "SIGNATURES", {}).items():
            disp = getattr(mod, fname)
            if not disp.signatures:
                disp.compile(sig)
                disp.disable_compile()
        return mod

    def wanted(self, name: str, work=None) -> bool:
        """Whether :meth:`load` would hand out ``name`` for ``work`` now, decided without importing it.

        For work split over processes (a sweep's chunks): decide once for the
        whole, as ``load`` would, announcing a compile the same way.
        """
        mod = self._loaded.get(name)
        if mod is False:
            return False
        mode = self.policy_name()
        if mode == "background":
            return mod is not None and name in self._ready
        return mod is not None or self._decide(name, work, mode)

    def _decide(self, name: str, work, mode: str) -> bool:
        """Load ``name`` (not loaded yet) under ``mode``? Says what needs saying, once per command."""
        record(name)   # a kernel module of the registry, not one of the loader's own
        if not available():
            self._loaded[name] = False
            return False
        verdict = self._worth_loading(name, work) if mode == "auto" else True
        if verdict is False:
            return False
        if isinstance(verdict, str):
            self._announce(verdict)
        return True

    def _announce(self, line: str) -> None:
        """Say ``line`` (and where the cache goes, if that is not the ordinary place), once per command."""
        note = cache.placement().note
        with self._lock:
            if not self._announced:
                self._announced = True   # one line per command, however many modules compile
                self._say(line if note is None else f"{line}; {note}")

    def _compiling(self) -> None:
        # A kernel missing from a cache placed by us (a read-only install, the temp folder): numba compiles it.
        self._announce("compiling fast kernels, first run only")

    def _worth_loading(self, name: str, work):
        """The "auto" policy: compile or load ``name`` for ``work`` units, or run them on numpy?

        Returns False (numpy), True (load), or the line announcing a compile.

        Cached kernels load unless the work costs numpy less than the load itself
        (the end-effector track of a short run; the first module in a process
        also pays numba's start-up); unknown work (None) loads. Cold
        kernels compile only when numpy would take longer than
        ``NUMPY_BUDGET``: the compile is paid once, and every later run gains.
        """
        if work is not None:
            numpy_s = float(work) * NUMPY_SECONDS.get(name, 0.0)
            load_s = LOAD_SECONDS + (0.0 if "numba" in sys.modules else NUMBA_START_SECONDS)
            if numpy_s < min(load_s, NUMPY_BUDGET):
                return False   # not worth even a look at the cache (a short numpy loop)
        is_cached = cached(name)
        if work is not None:
            if is_cached:
                return numpy_s >= load_s
            if numpy_s <= NUMPY_BUDGET:
                return False
        elif is_cached:
            return True
        return f"compiling fast kernels, first run only (~{COMPILE_SECONDS.get(name, 10.0):.0f} s)"

    def _say(self, line: str) -> None:
        if self._report is not None:
            self._report(line)
        else:
            import warnings

            warnings.warn(line, UserWarning, stacklevel=2)


@contextlib.contextmanager
def _no_cyclic_gc():
    """The cyclic garbage collector paused for the block (it makes no garbage), then as it was."""
    import gc

    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


LOADER = Loader()
