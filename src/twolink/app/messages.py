"""The lab never crashes on bad input: errors become one-line messages."""

from __future__ import annotations


def one_line(exc) -> str:
    """An exception's text on one line (its type's name if it has none)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def guarded(ctx, fn, *args) -> None:
    """Run an input handler ``fn(*args)``; a ValueError or SimulationError becomes a message in ``ctx``."""
    from ..errors import SimulationError

    try:
        fn(*args)
    except (SimulationError, ValueError) as exc:
        ctx.message(one_line(exc))
