"""Your controller in the lab: loading it, and reloading your file when you save it.

:class:`UserCodeWatcher` loads your controller into the scenes' context and,
every :data:`RELOAD_POLL` seconds of the lab's clock (wall time in a
window), looks at your file's modification time (a ``stat``, never a wait).
A saved file is reloaded; its new ``PARAMS`` become the panel's rows, and
each scene's hand-off restarts your controller from the arm's state. The
controller's own messages (load errors, slow calls) go to the lab's message
area.
"""

from __future__ import annotations

from .settings import USER_SCENES, scene_list

RELOAD_POLL = 0.25  # s of the lab's clock between checks of your controller's file (reloaded within 0.5 s)


class UserCodeWatcher:
    """Loads your controller and polls its file.

    Parameters
    ----------
    ctx : LabContext
        Holds the loaded controller (``ctx.user``), the settings and the messages.
    scenes : callable() -> iterable of Scene
        The scenes created so far (each learns of a reload).
    """

    def __init__(self, ctx, scenes):
        self.ctx = ctx
        self.scenes = scenes
        self._since_poll = 0.0

    @property
    def user(self):
        """Your controller (a :class:`twolink.control.UserController`), or None."""
        return self.ctx.user

    def load(self, source, params=None):
        """Load your controller (see :meth:`twolink.app.app.Lab.load_controller`); returns it.

        Raises
        ------
        ValueError
            If the file cannot be used or a parameter is unknown or out of its range.
        """
        from ..control.user import LAB_PERIOD, UserController

        if isinstance(source, UserController):
            user = source
        else:
            user = UserController(source, params=params, budget=1.0 / 60.0, period=LAB_PERIOD)
        if user.strict:
            raise ValueError("the lab runs your controller with its safety net: give it strict=False")
        ctx = self.ctx
        ctx.user = user
        ctx.user_owner = None
        ctx.settings.user = True
        ctx.settings.set_user_params(user.specs, user.params)
        ctx.message(f"your controller: {user.label} drives {scene_list(USER_SCENES)} (C: twolink's own)")
        self.drain()
        return user

    def drain(self) -> None:
        """Pass your controller's messages on to the lab's message area."""
        user = self.ctx.user
        if user is None:
            return
        while user.messages:
            self.ctx.message(user.messages.pop(0))

    def poll(self) -> bool:
        """Reload your file if it was saved since it was loaded; True if a new version took over."""
        user = self.ctx.user
        if user is None or not user.changed_on_disk():
            return False
        ok = user.reload()
        if ok:
            self.ctx.settings.set_user_params(user.specs, user.params)
            for scene in self.scenes():
                scene.handoff.reloaded()
        self.drain()
        return ok

    def tick(self, elapsed: float) -> None:
        """Once per frame, with the frame's clock time (s): poll every :data:`RELOAD_POLL` s."""
        if self.ctx.user is None:
            return
        self._since_poll += elapsed
        if self._since_poll >= RELOAD_POLL:
            self._since_poll = 0.0
            self.poll()
        self.drain()
