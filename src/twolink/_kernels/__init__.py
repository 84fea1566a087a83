"""Compiled (numba) fast paths, loaded on first use.

Importing this package is free: numba is imported only by :func:`load`, which
the public functions call the first time they have work for a kernel. The
numpy code in :mod:`twolink.arm` (and friends) stays the reference; every
kernel here is tested against it to 1e-12 relative.

Set the environment variable ``TWOLINK_JIT=0`` to switch the fast paths off
(everything then runs the numpy reference). If numba cannot be imported the
fast paths are off too.

numba compiles each kernel once per machine and source version and keeps the
machine code on disk (``cache=True``). The loader is in parts:

* :mod:`.registry`: one record per kernel module (its compile cost, the numpy
  reference's cost, its warm-up workload); every table derives from it;
* :mod:`.loader`: the :class:`~.loader.Loader` and its policies
  (``"eager"``, the library's default; ``"auto"``, the CLI's, by cost;
  ``"background"``, the lab's, never blocking);
* :mod:`.cache`: where the machine code lives (a read-only install's own
  cache included, with a fallback in the temp folder) and whether a module's
  is there, read without importing numba;
* :mod:`.markers`: what ``twolink warmup`` has run.

Nothing here writes to the environment or to numba's configuration: the order
in which numba and twolink are imported does not matter.
"""

from __future__ import annotations

from .cache import cache_dir, is_cached, jit_cache, private_temp_dir
from .loader import LOAD_SECONDS, LOADER, NUMPY_BUDGET, available, compile_estimate, enabled
from .markers import mark_warmed, warmed
from .registry import COMPILE_SECONDS, KERNELS, MODULES, NUMPY_SECONDS

__all__ = ["load", "wanted", "enabled", "available", "is_cached", "cache_dir", "policy", "policy_name", "publish",
           "eager_here", "with_fma", "jit_options", "MODULES", "KERNELS", "COMPILE_SECONDS", "NUMPY_SECONDS",
           "LOAD_SECONDS", "NUMPY_BUDGET", "compile_estimate", "prepare_cache", "warmed", "mark_warmed",
           "private_temp_dir", "LOADER", "JIT_OPTIONS"]

load = LOADER.load
wanted = LOADER.wanted
policy = LOADER.policy
policy_name = LOADER.policy_name
eager_here = LOADER.eager_here
publish = LOADER.publish


def jit_options() -> dict:
    """The options every kernel is compiled with, asked for by a kernel module when it is imported.

    error_model="numpy" lets divisions return inf/nan instead of raising, which
    keeps the loops vectorisable. No fast-math licence, not even contraction:
    LLVM fuses multiply-adds by the shape of the code around them, so the
    single-arm loop and the SIMD batch loop (and the lab's stepper) rounded the
    same law differently, 1 ulp apart; without it an arm's run has the same bits
    in any loop and any batch. The multiply-adds that matter for speed are
    written out with ``_math.fma`` instead, which rounds once in every loop.
    ``cache`` is off only when numba finds no folder for our kernels; the
    loader then gives them a cache of its own (:func:`.cache.place`).
    A new dict each time: nothing shared is mutated.
    """
    return dict(cache=jit_cache(), nogil=True, error_model="numpy")


def with_fma() -> dict:
    """:func:`jit_options` plus FMA contraction, for kernels no other loop has to match bit for bit.

    The batched forward dynamics (``arm``), the spring sweep (``sweep``) and the
    Gymnasium step (``envs``, one kernel for a single environment and a batch)
    are each the only loop computing their results, and are checked against the
    numpy reference to a tolerance. Fused multiply-adds make them 1.2-1.5x
    faster. Functions inlined into them (``inline="always"``) take these flags.
    """
    return dict(jit_options(), fastmath={"contract"})


def prepare_cache():
    """The cache placement (:func:`.cache.placement`), found now; kept for callers of the old loader."""
    from .cache import placement

    return placement()


def __getattr__(name):
    # `from . import JIT_OPTIONS` in a kernel module: the options as of its import (see jit_options).
    if name == "JIT_OPTIONS":
        return jit_options()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
