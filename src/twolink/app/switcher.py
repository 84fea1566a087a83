"""The lab's scenes: which one is shown, switching between them, and parameter changes routed to them.

:class:`SceneSwitcher` creates each scene the first time it is shown, keeps
it afterwards, and tells a scene shown again what changed while it was
hidden. Parameter changes (a script's ``set``, the panel, the keys) go
through :meth:`SceneSwitcher.changed`, which hands your controller its
``your.NAME`` values and the scene the rest.
"""

from __future__ import annotations

from .messages import guarded
from .scenes import SCENE_CLASSES
from .settings import SCENES, SET_NAMES, USER_PREFIX

ARM_NAMES = {"l1", "l2", "base", "gravity"}
ALL_NAMES = set(SET_NAMES) | {"use_limits"}


class SceneSwitcher:
    """The scenes of one lab and the current one.

    Parameters
    ----------
    ctx : LabContext
        What the scenes share.
    refit : callable()
        Re-fits the view (after a switch, or a change that moves the scene's region).
    """

    def __init__(self, ctx, refit):
        self.ctx = ctx
        self.refit = refit
        self.scenes: dict = {}
        self.current = None
        self.cursor_world = None   # where the pointer is (m): a scene switched to learns it at once
        self._seen: dict = {}

    @property
    def settings(self):
        return self.ctx.settings

    def switch(self, name: str) -> None:
        """Make ``name`` the current scene (creating it the first time)."""
        if name not in SCENES:
            raise ValueError(f"scene must be one of {', '.join(SCENES)}, got {name!r}")
        if self.current is not None:
            self._seen[self.current.name] = self._values()
        self.settings.scene = name
        scene = self.scenes.get(name)
        if scene is None:
            scene = self.scenes[name] = SCENE_CLASSES[name](self.ctx)
            self.current = scene
        else:
            self.current = scene
            # Tell the scene what changed while it was not shown.
            before, now = self._seen.get(name, {}), self._values()
            changed = {k for k in now if before.get(k) != now[k]}
            if changed:
                guarded(self.ctx, scene.on_settings_changed, changed)
        self.refit()
        if self.cursor_world is not None:
            # The new scene learns where the mouse is without waiting for it to move.
            guarded(self.ctx, scene.on_move, self.cursor_world.copy())

    def _values(self) -> dict:
        s = self.settings
        out = {n: getattr(s, n) for n in ALL_NAMES if n != "mode"}
        out["mode"] = tuple(s.mode_of(n) for n in SCENES)
        return out

    def apply_set(self, values: dict) -> None:
        """Set parameters from display-unit values (a script's ``set`` table).

        Your controller's parameters (``your.NAME``, or ``NAME`` where the lab has no
        parameter of that name) that it does not have are reported, not refused.
        """
        changed = set()
        for name, value in values.items():
            name = self.settings.resolve(name)
            if name.startswith(USER_PREFIX) and name not in self.settings.names():
                what = f"{self.ctx.user.label} has no parameter {name[len(USER_PREFIX):]!r}" if self.ctx.user \
                    else "no controller of yours is loaded"
                self.ctx.message(f"set {name[len(USER_PREFIX):]}: {what}; ignored")
                continue
            for msg in self.settings.set(name, value):
                self.ctx.message(msg)
            changed.add(name)
        self.changed(changed)

    def nudge(self, name: str, index, direction: int, big: bool = False) -> None:
        """One step of a parameter up (+1) or down (-1), as a panel button or an arrow key gives it."""
        for msg in self.settings.nudge(name, direction, big, index):
            self.ctx.message(msg)
        self.changed({name})

    def changed(self, names: set) -> None:
        """Parameters ``names`` changed: your controller gets its own, the current scene the rest."""
        user = self.ctx.user
        if user is not None:
            values = self.settings.user_params()
            for name in names:
                if name.startswith(USER_PREFIX):
                    bare = name[len(USER_PREFIX):]
                    guarded(self.ctx, user.set_param, bare, values[bare])
        names = {n for n in names if not n.startswith(USER_PREFIX)}
        if not names:
            return
        guarded(self.ctx, self.current.on_settings_changed, names)
        if names & (ARM_NAMES | self.current.fit_names):
            self.refit()
