"""The errors twolink raises besides ``ValueError``.

:class:`twolink.UnreachableError` (a ``ValueError``) lives with the arm in
:mod:`twolink.arm`.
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
