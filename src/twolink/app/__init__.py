"""The interactive lab: the mini-project's four tasks as pygame-ce scenes.

This is the only package of twolink that imports pygame, and even here only
the modules that draw or open a window do (:mod:`.draw`, :mod:`.hud`, and
:mod:`.app` with its window and renderer). The world/screen conversion
(:mod:`.view`), the fixed-step loop (:mod:`.loop`), the scenes and their
registry (:mod:`.scenes`), the settings (:mod:`.settings`), the key bindings
(:mod:`.keys`) and the script format (:mod:`.script`) are plain Python, so
they can be tested without a display.

Physics and control come from :mod:`twolink.sim` and :mod:`twolink.control`;
the scenes only read their state and forward the user's input to them.
"""

import os

# pygame prints a greeting on import; the CLI's stdout is for results only.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

INSTALL_HINT = "the lab needs pygame-ce: pip install 'pygame-ce>=2.4'"


class WindowError(RuntimeError):
    """The lab's window could not be opened (no usable display)."""


def require_pygame():
    """Import pygame-ce, or raise ``ValueError`` with the install hint."""
    try:
        import pygame
    except ImportError:
        raise ValueError(INSTALL_HINT) from None
    return pygame
