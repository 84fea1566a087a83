"""Fixed-step timing: physics at a fixed dt, rendering at whatever rate it gets.

Each frame the caller measures how much time has passed (:class:`RealClock`
in a window, :class:`SimulatedClock` headless) and asks
:meth:`FixedStepLoop.advance` how many physics steps of ``dt`` to run. Unused
time carries over to the next frame in an accumulator, so simulated time
tracks the clock exactly whatever the frame rate. A single frame's elapsed
time is clamped (``max_frame``): after a long stall (a dragged window, a
debugger) the simulation skips ahead of real time instead of trying to
catch up with thousands of steps, which would make the next frame slower
still (the "spiral of death").

A caller that must stop at an exact simulated time returns the surplus steps
with :meth:`FixedStepLoop.give_back`; one that runs a frame's steps in chunks,
with events in between that must see the time of the steps run so far, holds
them back from the count and releases them chunk by chunk
(:meth:`~FixedStepLoop.hold`, :meth:`~FixedStepLoop.release`).

Time is counted in whole steps. A requested time (a stop time, a scripted
event) becomes a step count through :func:`steps_from_time`, the one rounding
rule: the nearest whole step, a time exactly half-way rounding up. Comparing
integers, a run can neither miss its stop by a rounding error nor wait for a
remainder that no whole step can reach.
"""

from __future__ import annotations

import collections
import math
import time

from .._validate import plain


def steps_from_time(t: float, dt: float) -> int:
    """The whole number of steps of ``dt`` nearest to the time ``t`` (a half step rounds up).

    The lab's clock, its stop time and its scripted events all go through
    this one rule, so an event at ``t`` happens at step ``steps_from_time(t, dt)``,
    that is at most half a step from ``t``.

    Parameters
    ----------
    t : float
        Time (s), finite and >= 0.
    dt : float
        Step (s), > 0.

    Returns
    -------
    int
    """
    if not (math.isfinite(t) and t >= 0.0):
        raise ValueError(f"time must be a finite number >= 0 s, got {float(t)!r}")
    # The 1e-9 keeps a time written half-way between steps (0.0035 / 0.001 = 3.4999999999999996) on the step
    # above, as the rule says, whatever the rounding of the division.
    return int(math.floor(t / dt + 0.5 + 1e-9))


MAX_RUN_STEPS = 10_000_000   # longest run(until=...): about 2.8 h of simulated time at the lab's 1 ms step


def check_until(until, dt: float = 1e-3, start_steps: int = 0, name: str = "until") -> float:
    """``until`` as a float after checking it is a finite time >= 0 within :data:`MAX_RUN_STEPS` steps.

    Raises
    ------
    ValueError
        Naming ``name``, the value and the allowed range.
    """
    try:
        t = float(until)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a time in s, got {until!r}") from None
    if isinstance(until, bool) or not math.isfinite(t) or t < 0.0:
        raise ValueError(f"{name} must be a finite time >= 0 s, got {plain(until)}")
    limit = (start_steps + MAX_RUN_STEPS) * dt
    if steps_from_time(t, dt) - start_steps > MAX_RUN_STEPS:
        raise ValueError(f"{name} = {t:g} s is {steps_from_time(t, dt) - start_steps} steps of {dt:g} s from now, "
                         f"more than the cap of {MAX_RUN_STEPS} (until <= {limit:g} s)")
    return t


class FixedStepLoop:
    """Turns elapsed real time into a whole number of fixed physics steps.

    Parameters
    ----------
    dt : float
        Physics step (s), > 0. The lab uses 1 ms.
    max_frame : float
        Most real time one frame may feed to the simulation (s). Frames down
        to ``1 / max_frame`` fps keep exact real time; longer stalls are cut.
    """

    def __init__(self, dt: float = 1e-3, max_frame: float = 0.25):
        if not dt > 0.0:
            raise ValueError(f"dt must be > 0 s, got {dt!r}")
        if not max_frame >= dt:
            raise ValueError(f"max_frame must be >= dt = {dt:g} s, got {max_frame!r}")
        self.dt = float(dt)
        self.max_frame = float(max_frame)
        self.steps = 0          # physics steps counted since the start
        self.accumulator = 0.0  # real time not yet simulated (s), in [0, dt) unless steps were given back
        self.dropped = 0.0      # real time cut by the clamp (s)
        self.held = 0           # steps granted but held back from ``steps`` until released

    @property
    def sim_time(self) -> float:
        """Simulated time advanced so far (s), ``steps * dt``."""
        return self.steps * self.dt

    def advance(self, elapsed: float) -> int:
        """Account for ``elapsed`` seconds of real time.

        Parameters
        ----------
        elapsed : float
            Real time since the previous frame (s), >= 0.

        Returns
        -------
        n : int
            Physics steps to run this frame, at most ``max_frame / dt``
            (rounded up).
        """
        elapsed = max(float(elapsed), 0.0)
        if elapsed > self.max_frame:
            self.dropped += elapsed - self.max_frame
            elapsed = self.max_frame
        self.accumulator += elapsed
        # The small tolerance keeps 0.001 + 0.001 + ... from losing a step to rounding.
        n = int((self.accumulator + 1e-9 * self.dt) / self.dt)
        self.accumulator = max(self.accumulator - n * self.dt, 0.0)
        self.steps += n
        self.held = 0
        return n

    def give_back(self, k: int) -> None:
        """Return the last ``k`` steps granted by :meth:`advance`: they run next frame instead.

        ``steps`` drops by ``k`` (so ``sim_time`` by ``k * dt``) and the
        accumulator grows by ``k * dt``, which the next :meth:`advance` grants
        again. The app uses it to stop a frame exactly at a requested time.

        Parameters
        ----------
        k : int
            Steps to return, ``0 <= k <= steps``.
        """
        if not 0 <= k <= self.steps:
            raise ValueError(f"k must be an integer in [0, {self.steps}] (the steps counted), got {k!r}")
        self.steps -= k
        self.accumulator += k * self.dt

    def hold(self, k: int) -> None:
        """Hold ``k`` granted steps back from ``steps`` until :meth:`release` counts them.

        For a frame that runs its steps in chunks, with something in between
        that must see the simulated time of the steps run so far (the app's
        scripted events). Steps still held at the next :meth:`advance` are
        dropped: their time is not simulated (a scripted pause or quit ends
        the frame early).

        Parameters
        ----------
        k : int
            Steps to hold, ``0 <= k <= steps``.
        """
        if not 0 <= k <= self.steps:
            raise ValueError(f"k must be an integer in [0, {self.steps}] (the steps counted), got {k!r}")
        self.steps -= k
        self.held += k

    def release(self, k: int) -> None:
        """Count ``k`` held steps again (they have run).

        Parameters
        ----------
        k : int
            Steps to release, ``0 <= k <= held``.
        """
        if not 0 <= k <= self.held:
            raise ValueError(f"k must be an integer in [0, {self.held}] (the steps held), got {k!r}")
        self.held -= k
        self.steps += k

    def discard(self) -> None:
        """Forget the pending fraction of a step (used when pausing)."""
        self.accumulator = 0.0


class RealClock:
    """Wall-clock frame timer with an optional frame-rate cap.

    The cap only decides how long :meth:`tick` waits; the value returned is
    always the measured time, so a missed cap slows the frame rate, never the
    simulation.
    """

    def __init__(self):
        self._last = time.perf_counter()

    def tick(self, fps_cap: float = 0.0) -> float:
        """Wait for the next frame and return the real time since the last one (s).

        Parameters
        ----------
        fps_cap : float
            Frames per second to wait for; 0 means uncapped.
        """
        if fps_cap and fps_cap > 0:
            deadline = self._last + 1.0 / fps_cap
            while True:
                left = deadline - time.perf_counter()
                if left <= 0.0:
                    break
                # Sleep most of the way, then yield in short naps for precision.
                time.sleep(left - 0.002 if left > 0.003 else 0.0002)
        now = time.perf_counter()
        elapsed, self._last = now - self._last, now
        return elapsed


class SimulatedClock:
    """A clock for headless runs and tests: frames take the time it is told.

    Each frame lasts ``max(1 / fps_cap, work())`` seconds, where ``work``
    returns how long the frame's own computation "took". With the default
    (no work) a capped run gets exactly ``1 / fps_cap`` per frame, which
    makes headless runs deterministic. Uncapped frames last ``uncapped_dt``
    unless the work says otherwise.

    Parameters
    ----------
    work : callable() -> float, optional
        Cost of each frame (s); lets tests model slow and uneven frames.
    uncapped_dt : float
        Frame length when uncapped and ``work`` gives nothing (s).
    """

    def __init__(self, work=None, uncapped_dt: float = 1.0 / 500.0):
        self.work = work
        self.uncapped_dt = float(uncapped_dt)
        self.now = 0.0
        self.frames = 0

    def tick(self, fps_cap: float = 0.0) -> float:
        """Advance the fake wall clock by one frame; returns its length (s)."""
        cost = float(self.work()) if self.work is not None else 0.0
        floor = 1.0 / fps_cap if fps_cap and fps_cap > 0 else (0.0 if self.work is not None else self.uncapped_dt)
        elapsed = max(floor, cost)
        self.now += elapsed
        self.frames += 1
        return elapsed


class RateMeter:
    """Frame rate and real-time factor over a sliding window of wall time.

    Parameters
    ----------
    window : float
        Length of the averaging window (s of wall time).
    """

    def __init__(self, window: float = 1.0):
        self.window = float(window)
        self._frames = collections.deque()
        self._wall = 0.0
        self._sim = 0.0

    def record(self, wall_elapsed: float, sim_elapsed: float) -> None:
        """Record one frame: its wall time and the simulated time it advanced (s)."""
        self._frames.append((wall_elapsed, sim_elapsed))
        self._wall += wall_elapsed
        self._sim += sim_elapsed
        while len(self._frames) > 1 and self._wall - self._frames[0][0] >= self.window:
            w, s = self._frames.popleft()
            self._wall -= w
            self._sim -= s

    @property
    def fps(self) -> float:
        """Frames per second over the window (0 before the first frame)."""
        return len(self._frames) / self._wall if self._wall > 0 else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall second over the window (1 means real time)."""
        return self._sim / self._wall if self._wall > 0 else 0.0
