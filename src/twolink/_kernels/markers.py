"""Warm-up markers: the files ``twolink warmup`` leaves beside the cache once a module's workloads ran.

A marker is named after the module and a hash of every kernel source (the
loader's own files aside), the
numba version and the Python version, so an edit or an upgrade makes it stale.
It is stricter than :func:`~twolink._kernels.cache.is_cached`: every signature
the workloads use was compiled.
"""

from __future__ import annotations

import os
import sys

from . import cache

__all__ = ["warmed", "mark_warmed"]

# The loader's own modules: no kernel of theirs is compiled, so an edit to them leaves the markers standing.
# The package's __init__ is not one of them: it holds the jit options every kernel is compiled with (and
# cache.source_stamp counts it).
LOADER_FILES = ("cache.py", "loader.py", "markers.py", "registry.py")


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


def warmed(names) -> bool:
    """Whether :func:`twolink.warmup.warm` ran every one of ``names`` against the current kernels.

    A marker counts in any folder the kernels are read from (a read-only
    package's own cache included).
    """
    folders = cache.read_dirs()
    for n in names:
        marker = _name(n)
        if marker is None or not any(os.path.exists(os.path.join(f, marker)) for f in folders):
            return False
    return True


def mark_warmed(name: str) -> None:
    """Record that ``name``'s warm-up workloads ran (a missing record only costs a second warm-up)."""
    folder, marker = cache.cache_dir(), _name(name)
    # An existing marker is left as it is: a second warm-up writes nothing to the cache folder (a test that
    # checks the folder does not change must not see another process's warm-up).
    if folder and marker and not os.path.exists(os.path.join(folder, marker)):
        try:
            with open(os.path.join(folder, marker), "w"):
                pass
        except OSError:
            pass
