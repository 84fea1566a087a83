"""Compiled (numba) fast paths, loaded on first use.

Importing this package is free: numba is imported only by :func:`load`, which
the public functions call the first time they have work for a kernel. The
numpy code in :mod:`twolink.arm` (and friends) stays the reference; every
kernel here is tested against it to 1e-12 relative.

Set the environment variable ``TWOLINK_JIT=0`` to switch the fast paths off
(everything then runs the numpy reference). If numba cannot be imported the
fast paths are off too.
"""

from __future__ import annotations

import importlib
import os
import sys

__all__ = ["load", "enabled"]

# Options shared by every kernel. error_model="numpy" lets divisions return
# inf/nan instead of raising, which keeps the loops vectorisable. No fast-math
# licence, not even contraction: LLVM fuses multiply-adds by the shape of the
# code around them, so the single-arm loop and the SIMD batch loop (and the
# lab's stepper) rounded the same law differently, 1 ulp apart; without it an
# arm's run has the same bits in any loop and any batch.
JIT_OPTIONS = dict(cache=True, nogil=True, error_model="numpy")

_loaded: dict[str, object] = {}


def enabled() -> bool:
    """Whether compiled fast paths may be used (``TWOLINK_JIT`` is not ``0``)."""
    return os.environ.get("TWOLINK_JIT", "1").strip().lower() not in ("0", "false", "no", "off")


def _use_full_vector_width() -> None:
    """Let LLVM use 512-bit vectors on CPUs with AVX-512.

    LLVM's tuning for recent Intel cores prefers 256-bit vectors, which
    halves the throughput of the batch kernels (their loops are pure
    arithmetic on the vectorised ``sincos``): on an AVX-512 machine the
    forward-dynamics batch runs ~2.5x faster with full-width vectors, with
    bit-identical results. numba reads the feature string once, at import,
    so this must run before numba is imported; a user's own
    ``NUMBA_CPU_FEATURES`` is left alone.
    """
    if "numba" in sys.modules or "NUMBA_CPU_FEATURES" in os.environ:
        return
    try:
        import llvmlite.binding as llvm

        features = llvm.get_host_cpu_features().flatten()
    except Exception:  # no llvmlite, or a host it cannot describe: keep numba's defaults
        return
    if "+avx512f" in features.split(","):
        os.environ["NUMBA_CPU_FEATURES"] = features + ",-prefer-256-bit"


def load(name: str):
    """The kernel module ``twolink._kernels.<name>``, or ``None`` if fast paths are off.

    The first call imports numba and loads the kernels from numba's on-disk
    cache (compiling them once per machine and source version).
    """
    mod = _loaded.get(name)
    if mod is None:
        mod = False
        if enabled():
            _use_full_vector_width()
            try:
                import numba  # noqa: F401
            except ImportError:  # no numba: numpy reference only
                numba = None
            if numba is not None:
                mod = importlib.import_module(f"{__name__}.{name}")
        _loaded[name] = mod
    return mod or None
