"""The one registry of the lab's scenes: every scene table of the lab derives from it.

A scene class states its ``name``, ``modes`` (and ``default_mode``), the
``hint`` lines of the help overlay, its own ``panel_rows``, whether your
controller can drive it (``user_capable``) and its ``demo_script``; the
decorator :func:`register` adds it here, in the order of the keys 1, 2, 3 ...
From :data:`SCENE_CLASSES` come the settings' scene and mode tables, the
panel's rows and tabs, the help overlay, the scene keys, the script's scene
names, the CLI's ``--scene``, ``--mode`` and ``--tasks`` and the demo's
scripts, so a new scene is one new module with ``@register`` plus its import
in :mod:`twolink.app.scenes`.

Plain Python: no pygame, no settings (the settings derive from this).
"""

from __future__ import annotations

#: Scene name -> scene class, in key order (1, 2, 3, ...).
SCENE_CLASSES: dict = {}


def register(cls):
    """Add a scene class to :data:`SCENE_CLASSES` (a class decorator).

    Raises
    ------
    ValueError
        If the name is empty or taken, the default mode is not one of the
        modes, or a mode is also another scene's (a script's ``mode`` names
        the scene it belongs to).
    """
    name = cls.name
    if not name or not isinstance(name, str) or name in SCENE_CLASSES:
        raise ValueError(f"scene name must be a new non-empty string, got {name!r}")
    modes = tuple(cls.modes)
    if modes and cls.default_mode not in modes:
        raise ValueError(f"{name}: default_mode must be one of {modes}, got {cls.default_mode!r}")
    taken = {m: other for other, c in SCENE_CLASSES.items() for m in c.modes}
    clash = [m for m in modes if m in taken]
    if clash:
        raise ValueError(f"{name}: mode {clash[0]!r} is already a mode of {taken[clash[0]]!r}")
    SCENE_CLASSES[name] = cls
    return cls
