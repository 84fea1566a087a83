"""Plotting with matplotlib.

matplotlib is imported only inside these modules, never by ``import twolink``.
Every function takes the data to draw (a simulation result, a workspace) and
an optional ``ax``, returns the figure, and never calls ``plt.show()``.

Figures use fixed layouts rather than matplotlib's constrained layout, which
measures every text box again at save time and took as long as the drawing.
"""

from __future__ import annotations

import threading

__all__ = ["preload"]


def _import_matplotlib() -> None:
    try:
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.colors  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except ImportError:  # the figure's own import reports it
        pass


def preload() -> threading.Thread:
    """Import matplotlib in a background thread and return the thread.

    A command that computes first and draws afterwards (``twolink sweep``) calls
    this before computing: the compiled sweep releases the GIL, so the import
    runs on the other core instead of after the sweep. Importing the same
    modules later simply waits for the thread.
    """
    thread = threading.Thread(target=_import_matplotlib, name="twolink-matplotlib", daemon=True)
    thread.start()
    return thread
