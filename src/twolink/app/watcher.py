"""Your controller in the lab: loading it, and reloading your file when you save it.

:class:`UserCodeWatcher` loads your controller into the scenes' context and,
every :data:`RELOAD_POLL` seconds of the lab's clock (wall time in a
window), looks at your file's modification time (a ``stat``, never a wait).
A saved file is reloaded; its new ``PARAMS`` become the panel's rows, and
each scene's hand-off restarts your controller from the arm's state. The
controller's own messages (load errors, slow calls) go to the lab's message
area.

Your law is called at every physics step (:data:`~twolink.control.user.LAB_PERIOD`,
1 kHz) and its torque held in between. In a window (``adapt``) a law too slow
for that gets a longer hold, chosen at each poll from its measured cost
(:func:`~twolink.control.user.choose_period`: its calls take at most a quarter
of real time), and back once it is fast again; a headless run keeps 1 kHz, so
that it stays deterministic.
"""

from __future__ import annotations

from .settings import USER_SCENES, scene_list

RELOAD_POLL = 0.25  # s of the lab's clock between checks of your controller's file (reloaded within 0.5 s)
MAX_HOLD = 0.1      # s: the longest hold a slow law is given in a window


class UserCodeWatcher:
    """Loads your controller and polls its file.

    Parameters
    ----------
    ctx : LabContext
        Holds the loaded controller (``ctx.user``), the settings and the messages.
    scenes : callable() -> iterable of Scene
        The scenes created so far (each learns of a reload).
    adapt : bool
        Choose the hold from your law's measured cost (a window); else it stays
        :data:`~twolink.control.user.LAB_PERIOD`.
    """

    def __init__(self, ctx, scenes, adapt: bool = False):
        self.ctx = ctx
        self.scenes = scenes
        self.adapt = bool(adapt)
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
            if self.adapt:
                self.pace()
        self.drain()

    def pace(self) -> float | None:
        """Set your law's hold from its measured cost (a window); returns the period (s), or None."""
        from ..control.user import LAB_PERIOD, choose_period

        user = self.ctx.user
        if user is None or user.cost is None or user.period is None:
            return None
        dt = max(self.ctx.dt, LAB_PERIOD)
        now = user.period
        # Longer at once; shorter only where twice the cost would fit, so that a cost near a step does not
        # flicker between two holds (a law whose cost wanders by 2x stays where it is).
        want = min(choose_period(user.cost, dt), MAX_HOLD)
        if want <= now + 1e-12:
            want = max(want, min(choose_period(2.0 * user.cost, dt), MAX_HOLD))
            want = min(want, now)
        if abs(want - now) > 1e-12:
            user.period = want
            rate = "every physics step" if want <= dt + 1e-12 else f"every {want * 1e3:.3g} ms"
            self.ctx.message(f"your law takes {user.cost * 1e3:.2g} ms a call: the lab calls it {rate} "
                             "and holds its torque in between")
        return user.period
