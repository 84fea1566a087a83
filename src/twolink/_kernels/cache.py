"""Where the kernels' machine code lives on disk, and whether a module's is there.

numba keeps each compiled kernel in a cache folder that its own locators
choose when a kernel is decorated: ``NUMBA_CACHE_DIR`` if the user set it,
else the package's ``__pycache__``, else the user's cache folder; each only
if writable. :func:`placement` makes the same choice without importing numba
and adds two cases numba does not know:

* a read-only package folder (a system-wide install) whose ``__pycache__``
  already holds the kernels (``twolink warmup`` ran at install time): they
  are read where they are; only a kernel missing there is compiled, into the
  user's cache folder;
* no writable cache folder at all: a private folder in the temp directory,
  else no cache (the kernels compile in every process).

:func:`place` gives the kernels of a freshly imported module a cache object
of our own (:func:`kernel_cache`), in every case: numba stamps an index with
the hash of the kernel's own source file, but a kernel module is built from
several (``sim.py`` inlines ``loop.py``, ``laws.py``, ``physics.py``, ...),
so an edit to one of those would load stale machine code. Ours stamps it
with :func:`source_stamp`, a hash of every file the module is built from
(:func:`sources`). Nothing here writes to
numba's configuration or to the environment, so a user's own numba code keeps
its cache, and the order in which numba and twolink are imported does not
matter.

:func:`is_cached` reads numba's index files (without importing numba) to tell
whether a module's machine code is on disk for its current sources.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import sys
import threading
from typing import NamedTuple

# ast, hashlib, inspect, pickle, re, stat and tempfile are imported where they are used: `import twolink` stays
# light.

__all__ = ["HERE", "Placement", "placement", "cache_dir", "read_dirs", "is_cached", "numba_version",
           "private_temp_dir", "place", "jit_cache", "sources", "source_stamp"]

HERE = os.path.dirname(os.path.abspath(__file__))
IN_TREE = os.path.join(HERE, "__pycache__")
_lock = threading.Lock()


class Placement(NamedTuple):
    """Where the kernels are read from and written to.

    Attributes
    ----------
    read : tuple of str
        Folders searched for machine code, in order.
    write : str or None
        The folder new machine code goes to; None when nothing can be written (uncached).
    numba : str or None
        The folder numba's own locators pick for our kernels at decoration; None if none.
    note : str or None
        Said once, with the first compile, when the placement is not numba's ordinary one.
    """

    read: tuple
    write: str | None
    numba: str | None
    note: str | None

    @property
    def numbas_own(self) -> bool:
        """Whether this is numba's ordinary placement (a missing kernel compiles without a word from us)."""
        return self.numba is not None and self.read == (self.numba,) and self.write == self.numba


def writable_dir(path: str) -> bool:
    """numba's own test of a cache folder: create it, then a temporary file in it."""
    import tempfile

    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def subpath() -> str:
    """The folder numba uses inside a user-provided or user-wide cache for this package's kernels."""
    import hashlib

    return "_".join([os.path.basename(HERE), hashlib.sha1(HERE.encode()).hexdigest()])


def user_setting() -> str:
    """The user's ``NUMBA_CACHE_DIR``, as numba sees it (its config once imported, else the environment)."""
    numba_config = sys.modules.get("numba.core.config")
    if numba_config is not None:
        return getattr(numba_config, "CACHE_DIR", "") or ""
    return os.environ.get("NUMBA_CACHE_DIR", "")


def _user_wide() -> str:
    home_cache = os.environ.get("XDG_CACHE_HOME") or os.path.expanduser(os.path.join("~", ".cache"))
    return os.path.join(home_cache, "numba", subpath())


_seen: dict = {}


def placement() -> Placement:
    """The cache placement for this process (found once per ``NUMBA_CACHE_DIR``: each look writes a test file)."""
    user = user_setting()
    with _lock:
        seen = _seen.get("placement")
        if seen is not None and seen[0] == user:
            return seen[1]
        got = _find(user)
        _seen["placement"] = (user, got)
        return got


def _find(user: str) -> Placement:
    # numba's locators, in its order
    numba = None
    if user and writable_dir(os.path.join(user, subpath())):
        numba = os.path.join(user, subpath())
    elif writable_dir(IN_TREE):
        numba = IN_TREE
    elif writable_dir(_user_wide()):
        numba = _user_wide()
    if numba is not None and numba != _user_wide():
        return Placement((numba,), numba, numba, None)
    # The package folder is read-only: what was compiled into it at install time is read there.
    shipped = (IN_TREE,) if os.path.isdir(IN_TREE) and not user else ()
    write = numba if numba is not None else private_temp_dir()
    if write is not None and write != numba:
        write = os.path.join(write, subpath())
        if not writable_dir(write):
            write = None
    if write is None:
        note = (f"cannot write the fast kernels' cache to {IN_TREE}, the user's cache folder or a temporary "
                "folder: running them uncached (they compile in every process)")
    elif write == numba:
        note = f"the package folder is read-only: caching them in {write}"
    else:
        note = f"cannot write the package folder or the user's cache folder: caching them in {write}"
    return Placement(shipped + ((write,) if write else ()), write, numba, note)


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
    return path if writable_dir(path) else None


def cache_dir():
    """The folder new machine code goes to, or None if the kernels run uncached."""
    return placement().write


def read_dirs() -> tuple:
    """Every folder the kernels are read from, in order."""
    return placement().read


def jit_cache() -> bool:
    """The ``cache=`` flag for numba's decorator: whether numba's own locators find a folder for our kernels.

    False only when none is writable; :func:`place` then gives the kernels their cache (or none).
    """
    return placement().numba is not None


# ------------------------------------------------------------------ what a module is built from
@functools.lru_cache(maxsize=64)
def _file_facts(path: str, mtime_ns: int, size: int) -> tuple:
    """``(sha256 of the file, the package modules it imports from)``, found again when the file changes."""
    import hashlib
    import re

    with open(path, "rb") as f:
        data = f.read()
    deps = {m.group(1).decode() or "__init__" for m in re.finditer(rb"^from \.(\w*) import", data, re.M)}
    return hashlib.sha256(data).digest(), tuple(sorted(deps))


def _facts(module: str) -> tuple:
    path = os.path.join(HERE, f"{module}.py")
    st = os.stat(path)
    return _file_facts(path, st.st_mtime_ns, st.st_size)


def sources(name: str) -> tuple:
    """The modules of this package that ``twolink._kernels.<name>``'s machine code is built from, sorted.

    The module itself and every module it imports from (``from .physics import
    ...``), followed through their imports; the package's ``__init__`` (the
    jit options) counts, but not what it imports (the loader's own files).
    OSError if one cannot be read.
    """
    seen, todo = set(), [name]
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        if module != "__init__":
            todo.extend(_facts(module)[1])
    return tuple(sorted(seen))


def source_stamp(name: str) -> bytes:
    """The stamp our cache objects give the index of every kernel of module ``name``: a hash of its :func:`sources`.

    An edit to any of them (a constant in ``physics.py`` that ``sim.py``
    inlines) makes the module's machine code stale, where numba's own stamp
    (the hash of ``sim.py`` alone) would have loaded the old code.
    """
    import hashlib

    h = hashlib.sha256(b"twolink kernel sources\0")
    for module in sources(name):
        h.update(module.encode() + b"\0" + _facts(module)[0])
    return h.digest()


# ------------------------------------------------------------------ our own cache objects
@functools.lru_cache(maxsize=1)
def kernel_cache():
    """numba's per-function cache, reading several folders in turn and writing to one (built on first use)."""
    import inspect

    from numba.core import caching

    class FolderLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        def __init__(self, py_func, py_file, folder):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = folder

        def get_cache_path(self):
            return self._cache_path

        def get_source_stamp(self):
            return source_stamp(os.path.splitext(os.path.basename(self._py_file))[0])

    class FolderImpl(caching.CompileResultCacheImpl):
        # numba's file names (CacheImpl.__init__), in a folder we choose instead of its locators'
        def __init__(self, py_func, folder):
            source = inspect.getfile(py_func)
            self._lineno = py_func.__code__.co_firstlineno
            self._locator = FolderLocator(py_func, source, folder)
            modname = os.path.splitext(os.path.basename(source))[0]
            self._filename_base = self.get_filename_base(f"{modname}.{py_func.__qualname__}",
                                                         getattr(sys, "abiflags", ""))

    class KernelCache(caching.FunctionCache):
        def __init__(self, py_func, where: Placement, on_miss=None):
            self._on_miss = on_miss
            self._name = repr(py_func)
            self._py_func = py_func
            self._layers = []
            for folder in dict.fromkeys(where.read + ((where.write,) if where.write else ())):
                impl = FolderImpl(py_func, folder)
                self._layers.append((folder, impl, caching.IndexDataCacheFile(
                    cache_path=folder, filename_base=impl.filename_base,
                    source_stamp=impl.locator.get_source_stamp())))
            writer = [layer for layer in self._layers if layer[0] == where.write]
            self._writes = bool(writer)
            self._cache_path, self._impl, self._cache_file = (writer or self._layers or [(None, None, None)])[0]
            self.enable()

        def _load_overload(self, sig, target_context):
            if not self._enabled:
                return None
            key = self._index_key(sig, target_context.codegen())
            for _folder, impl, file in self._layers:
                data = file.load(key)
                if data is not None:
                    return impl.rebuild(target_context, data)
            if self._on_miss is not None:
                self._on_miss()   # numba compiles it now
            return None

        def _save_overload(self, sig, data):
            if self._writes:
                super()._save_overload(sig, data)

    return KernelCache


def place(modules, on_miss=None) -> None:
    """Give the kernels of these freshly imported modules the cache of :func:`placement`.

    Always, even where numba's own cache objects would use the same folder:
    ours stamp the index with :func:`source_stamp`. A kernel already placed
    keeps its cache. Outside numba's ordinary placement, ``on_miss()`` is
    called when a kernel is not found in the cache, just before numba compiles it.
    """
    where = placement()
    if where.numbas_own:
        on_miss = None   # the loader has already said whatever needs saying about a compile
    from numba.core.dispatcher import Dispatcher

    cls = kernel_cache()
    for mod in modules:
        for value in list(vars(mod).values()):
            if (isinstance(value, Dispatcher) and getattr(value.py_func, "__module__", None) == mod.__name__
                    and not isinstance(value._cache, cls)):
                value._cache = cls(value.py_func, where, on_miss)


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


@functools.lru_cache(maxsize=1)
def numba_version():
    """The installed numba's version, read from its files (numba is not imported), or None."""
    import re

    numba = sys.modules.get("numba")
    if numba is not None:
        return numba.__version__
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


_cached_seen: dict = {}


def is_cached(name: str) -> bool:
    """Whether every kernel of ``twolink._kernels.<name>`` has machine code on disk for its current sources.

    Reads numba's index files (without importing numba) in every folder of
    :func:`read_dirs`; a kernel that is cached for another CPU or another
    argument type still counts, so this can be optimistic, never pessimistic
    for a warmed-up cache.
    """
    folders = read_dirs()
    if not folders:
        return False
    path = os.path.join(HERE, f"{name}.py")
    try:
        stamp = source_stamp(name)
        key = (folders, tuple(_mtime(f) for f in folders), stamp)
    except OSError:
        return False
    seen = _cached_seen.get(name)
    if seen is not None and seen[0] == key:
        return seen[1]   # nothing was written to the folders and no source changed since the last look
    answer = _is_cached(name, folders, path, stamp)
    _cached_seen[name] = (key, answer)
    return answer


def _mtime(folder):
    try:
        return os.stat(folder).st_mtime_ns
    except OSError:
        return None


def _is_cached(name, folders, path, stamp) -> bool:
    try:
        with open(path, "rb") as f:
            source = f.read()
    except OSError:
        return False
    stamps = (stamp,)   # what our cache objects write (place); numba's own stamp (one file's hash) is stale
    version = numba_version()
    tag = f".py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}.nbi"
    listings = []
    for folder in folders:
        try:
            listings.append((folder, os.listdir(folder)))
        except OSError:
            pass
    for entry in _entries(source.decode("utf-8")):
        prefix = f"{name}.{entry}-"
        if not any(f.startswith(prefix) and f.endswith(tag) and _fresh(os.path.join(folder, f), stamps, version)
                   for folder, files in listings for f in files):
            return False
    return True
