"""``twolink warmup``: compile and cache every fast kernel now, with a progress bar.

numba compiles each kernel once per machine and source version; after this
command no later command or lab session waits for it. ``make run`` and the
Makefile's install step run it.
"""

from __future__ import annotations

import sys
import threading
import time


def register(subparsers) -> None:
    """Add ``warmup``."""
    from ..warmup import KERNELS

    p = subparsers.add_parser(
        "warmup",
        description="Compile every fast (numba) kernel and keep its machine code on disk, so that no later "
                    "command or lab session waits for the compiler. Kernels already cached load in about a "
                    "second. Nothing to do when TWOLINK_JIT=0 or numba is missing.")
    # (argparse rejects an empty list against choices: warm() checks the names instead)
    p.add_argument("kernels", nargs="*", metavar="KERNEL",
                   help=f"only these kernel modules ({', '.join(KERNELS)}; default all)")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(handler=run_warmup)


def run_warmup(args) -> int:
    from .. import warmup

    names = list(dict.fromkeys(args.kernels)) or list(warmup.KERNELS)
    for n in names:
        if n not in warmup.KERNELS:
            raise ValueError(f"KERNEL must be one of {', '.join(warmup.KERNELS)}, got {n!r}")
    if not warmup.available():
        if not args.quiet:
            print("fast kernels are off (TWOLINK_JIT=0, or numba is not installed): nothing to compile; "
                  "twolink runs on its numpy reference")
        return 0
    if not args.kernels and warmup.warmed(names):
        if not args.quiet:
            print(f"fast kernels already compiled and cached in {warmup.cache_dir()}")
        return 0
    bar = None if args.quiet else _Bar(names, warmup.compile_estimate(names))
    t0 = time.perf_counter()
    try:
        done = warmup.warm(names, progress=bar.step if bar else None)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        compiled = [n for n, (_s, was) in done.items() if not was]
        where = warmup.cache_dir() or "nowhere (no writable folder: the kernels compile in every process)"
        what = (f"compiled {', '.join(compiled)}" if compiled else "all were cached already")
        print(f"fast kernels ready ({what}) in {time.perf_counter() - t0:.1f} s; cache: {where}")
    return 0


class _Bar:
    """Progress over the kernel modules: a tqdm bar on a terminal (its clock ticks while numba
    compiles), one line per module elsewhere (a log, CI)."""

    def __init__(self, names, estimate: float):
        self.total = len(names)
        self.done = -1
        self.label = f"fast kernels (~{estimate:.0f} s to compile)" if estimate > 0 else "fast kernels"
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit="module", file=sys.stderr, desc=self.label, mininterval=0,
                            bar_format="{desc}: {n_fmt}/{total_fmt} |{bar}| {elapsed}")
            self._stop = threading.Event()
            self._ticker = threading.Thread(target=self._tick, daemon=True)
            self._ticker.start()

    def _tick(self) -> None:
        while not self._stop.wait(0.5):
            self.bar.refresh()

    def step(self, name, was_cached) -> None:
        self.done += 1
        if self.bar is not None:
            if self.done:
                self.bar.update(1)
            if name is not None:
                self.bar.set_description_str(f"{self.label}: {name} {'loading' if was_cached else 'compiling'}")
            else:
                self.bar.set_description_str(f"{self.label}: done")
        elif name is not None:
            print(f"{self.label}: {self.done + 1}/{self.total} {name} "
                  f"({'cached, loading' if was_cached else 'compiling'})", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self._stop.set()
            self._ticker.join()
            self.bar.close()
