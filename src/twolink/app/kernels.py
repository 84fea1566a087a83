"""The lab's compiled kernels: never a frame waits for them.

A window (:class:`LabKernels` with ``background=True``) opens on the numpy
reference while :class:`twolink.warmup.Background` compiles the stepper in a
subprocess (first run only) and loads it in a thread. The simulators pick it
up at their next :meth:`~twolink.sim.Simulator.step`: their state is theirs
whichever path runs it, so nothing jumps, and both paths agree to 1e-12.
The HUD shows :attr:`LabKernels.status` meanwhile.

A headless run stays deterministic instead: :meth:`LabKernels.prepare`
decides once, before the first step, from the length of the run (see
:func:`twolink._kernels.load`'s "auto" policy; the library's default loads
them).
"""

from __future__ import annotations

import contextlib

from .. import warmup

NAMES = ("step",)   # what the scenes' simulators use
# While the kernels load in a thread they share the GIL with the frames (and a compile shares the CPU
# on a machine with one free core), so the numpy physics can fall behind real time; frames that fed
# 0.25 s to the physics would then take ever longer (a few fps). Fed at most this much, frames stay
# short, and the motion runs slower than real time until the kernels are in. A machine that keeps up
# never notices: its frames feed less than this anyway.
LOADING_MAX_FRAME = 1.0 / 30.0


class LabKernels:
    """Where the lab's physics runs: numpy first, the compiled stepper once it is loaded.

    Parameters
    ----------
    message : callable(str)
        Shows a line to the user (the lab's message area).
    background : bool
        Load in the background (a window); otherwise :meth:`prepare` decides.
    start : bool
        Start the background load with the second frame, once the first is
        on the screen (tests start it themselves).
    loop : FixedStepLoop, optional
        The lab's clock: while the kernels compile or load, a frame feeds at
        most :data:`LOADING_MAX_FRAME` to the physics.
    """

    def __init__(self, message, background: bool, start: bool = True, loop=None):
        self.message = message
        self.loop = loop
        self._max_frame = None
        self.loader = None
        self._autostart = start
        self._polls = 0
        self._stack = contextlib.ExitStack()
        if background:
            self._stack.enter_context(warmup.background_policy(report=message))
            self.loader = warmup.Background(NAMES, start=False)

    @property
    def status(self):
        """"compiling fast kernels (first run only)" while that happens, else None."""
        return None if self.loader is None else self.loader.status

    def poll(self) -> None:
        """Once per frame: switch over when the kernels are ready, or say why they are not coming."""
        if self.loader is None:
            return
        self._polls += 1
        if self._autostart and self._polls == 2:
            self.loader.start()   # after the first frame: numba's import would only delay it
        done = self.loader.poll()
        # (also the first frame: its clock counted the whole start-up, which is no time the user saw move)
        self._clamp(self.loader.state in ("idle", "compiling", "loading"))
        if done == "ready" and self.loader.seconds is not None and self.loader.seconds > 2.0:
            self.message("fast kernels ready")
        elif done == "failed":
            self.message(f"fast kernels unavailable ({self.loader.error}); the lab carries on with numpy")

    def _clamp(self, on: bool) -> None:
        if self.loop is None:
            return
        if on and self._max_frame is None:
            self._max_frame = self.loop.max_frame
            self.loop.max_frame = max(min(self._max_frame, LOADING_MAX_FRAME), self.loop.dt)
        elif not on and self._max_frame is not None:
            self.loop.max_frame, self._max_frame = self._max_frame, None

    def prepare(self, steps) -> None:
        """A headless run of ``steps`` physics steps: load the stepper now if it pays (deterministic)."""
        if self.loader is None and steps is not None and 0 < steps < float("inf"):
            warmup.load_for(NAMES, steps)

    def close(self) -> None:
        self._clamp(False)
        if self.loader is not None:
            self.loader.close()
        self._stack.close()
