"""When the controller ticks: the one rule of the numpy side (the compiled loops' is ``_kernels.loop.is_tick``).

A controller with a period of ``m`` physics steps ticks at the steps ``k``
with ``k % m == 0`` (step 0 included): its guard runs, its law computes and
the torque is latched there.
"""

from __future__ import annotations

__all__ = ["is_tick", "next_tick"]


def is_tick(k: int, m: int) -> bool:
    """Whether the controller ticks at step ``k`` (period ``m`` steps)."""
    return k % m == 0


def next_tick(k: int, m: int) -> int:
    """The first tick at or after step ``k`` (``k`` itself when it is one)."""
    return k + (-k % m)
