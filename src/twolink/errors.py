"""The errors twolink raises besides ``ValueError``, and how a front end words one.

:class:`twolink.UnreachableError` (a ``ValueError``) lives with the arm in
:mod:`twolink.arm`. :func:`one_line` is the one way the CLI, the lab and the
parallel runner put an error's message on a single line.
"""

from __future__ import annotations

import math

__all__ = ["SimulationError"]


class SimulationError(RuntimeError):
    """A run diverged (non-finite or runaway state).

    Attributes
    ----------
    t : float
        Simulated time at which the divergence was detected (s).
    """

    def __init__(self, message: str, t: float = math.nan):
        super().__init__(message)
        self.t = t


def one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (runs of whitespace and newlines become one space).

    An exception without a message gives its type's name, so the line is never empty.
    """
    return " ".join(str(exc).split()) or type(exc).__name__
