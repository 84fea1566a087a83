"""The lab never crashes on bad input: errors become one-line messages."""

from __future__ import annotations

from ..errors import one_line  # the one wording of an error on one line

__all__ = ["one_line", "guarded"]


def guarded(ctx, fn, *args) -> None:
    """Run an input handler ``fn(*args)``; a ValueError or SimulationError becomes a message in ``ctx``."""
    from ..errors import SimulationError

    try:
        fn(*args)
    except (SimulationError, ValueError) as exc:
        ctx.message(one_line(exc))
