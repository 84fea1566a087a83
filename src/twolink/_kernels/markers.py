"""Warm-up markers: the files ``twolink warmup`` leaves beside the cache once a module's workloads ran.

A marker is named after the module and a hash of every kernel source (the
loader's own files aside), the numba version and the Python version, so an
edit or an upgrade makes it stale. It holds what the module's machine code
looked like when the workloads had run: the module's combined source stamp
(:func:`~twolink._kernels.cache.source_stamp`) and the name, size and
modification time of each of its files in the cache folders. A cache that
changed since (overwritten by a process compiled from other sources, or
partly deleted) no longer matches, and the module counts as not warm. It is
stricter than :func:`~twolink._kernels.cache.is_cached`: every signature the
workloads use was compiled.
"""

from __future__ import annotations

import json
import os
import sys

from . import cache

__all__ = ["warmed", "mark_warmed"]

# The loader's own modules: no kernel of theirs is compiled, so an edit to them leaves the markers standing.
# The package's __init__ is not one of them: it holds the jit options every kernel is compiled with (and
# cache.source_stamp counts it).
LOADER_FILES = ("cache.py", "loader.py", "markers.py", "registry.py")
MACHINE_CODE = (".nbi", ".nbc")   # numba's index and data files


def _name(module: str):
    """The marker's file name for ``module`` on the current sources, or None if they cannot be read."""
    digest = _digest()
    return None if digest is None else f"twolink-warm-{module}-{digest}"


_seen: dict = {}


def _digest():
    """A hash of the kernel sources, numba's version and Python's (found again only when a source changed)."""
    import hashlib

    try:
        files = sorted(f for f in os.listdir(cache.HERE) if f.endswith(".py") and f not in LOADER_FILES)
        stamp = tuple((f, os.stat(os.path.join(cache.HERE, f)).st_mtime_ns) for f in files)
        if _seen.get("stamp") == stamp:
            return _seen["digest"]
        h = hashlib.sha256()
        for f in files:
            h.update(f.encode())
            with open(os.path.join(cache.HERE, f), "rb") as fh:
                h.update(fh.read())
    except OSError:
        return None
    h.update(f"{cache.numba_version()} {sys.version}".encode())
    _seen.update(stamp=stamp, digest=h.hexdigest()[:16])
    return _seen["digest"]


def _folders() -> tuple:
    """Every folder the kernels are read from or written to, as the kernels' cache objects search them."""
    where = cache.placement()
    return tuple(dict.fromkeys(where.read + ((where.write,) if where.write else ())))


def _content(module: str):
    """What ``module``'s marker holds now (a JSON-ready dict), or None if its sources cannot be read.

    The files are listed by name across every folder (not by path), so a cache copied with its
    modification times (an install's shipped ``__pycache__``) keeps its markers.
    """
    try:
        stamp = cache.source_stamp(module).hex()
    except OSError:
        return None
    files = []
    for folder in _folders():
        try:
            names = os.listdir(folder)
        except OSError:
            continue
        for f in names:
            if f.startswith(module + ".") and f.endswith(MACHINE_CODE):
                try:
                    st = os.stat(os.path.join(folder, f))
                except OSError:
                    continue
                files.append([f, st.st_size, st.st_mtime_ns])
    return {"stamp": stamp, "files": sorted(files)}


def _read(path: str):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return None   # missing, unreadable, or an empty marker of an older twolink: not warm


def warmed(names) -> bool:
    """Whether :func:`twolink.warmup.warm` ran every one of ``names`` against the current kernels.

    A marker counts in any folder the kernels are read from (a read-only
    package's own cache included), as long as the module's machine code is
    still what it was when the marker was written.
    """
    folders = cache.read_dirs()
    for n in names:
        marker = _name(n)
        if marker is None:
            return False
        found = [m for m in (_read(os.path.join(f, marker)) for f in folders) if m is not None]
        if not found:
            return False
        now = _content(n)
        if now is None or now["files"] == [] or not any(m == now for m in found):
            return False
    return True


def mark_warmed(name: str) -> None:
    """Record that ``name``'s warm-up workloads ran (a missing record only costs a second warm-up)."""
    folder, marker, content = cache.cache_dir(), _name(name), _content(name)
    if not (folder and marker and content):
        return
    path = os.path.join(folder, marker)
    # A marker that already says this is left as it is: a second warm-up writes nothing to the cache folder (a
    # test that checks the folder does not change must not see another process's warm-up).
    if _read(path) == content:
        return
    tmp = f"{path}.{os.getpid()}.tmp"
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(content, f)
        os.replace(tmp, path)   # whole or not at all: a reader never sees half a marker
    except OSError:
        try:
            os.remove(tmp)
        except OSError:
            pass
