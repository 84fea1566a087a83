"""Running the arm under a controller: :class:`Simulator` and :func:`simulate`.

* :func:`step` (from :mod:`twolink.integrators`) is the pure physics
  transition: ``(q, qd)`` -> ``(q, qd)`` over ``dt`` with the motor torque
  held constant (zero-order hold) and the environment's contact forces
  evaluated inside the integrator.
* :class:`Simulator` adds a controller that runs at its own period
  (``control_dt``, a multiple of ``dt``), optional torque limits, the
  stiffness guard (:mod:`twolink.guard`) and the divergence check. It holds
  the state, advances by whole steps with :meth:`Simulator.step`, and hands
  out read-only snapshots; simulated time is ``t0 + k dt`` and never depends
  on the wall clock, so a real-time front end calls ``step`` from a frame
  accumulator.
* :func:`simulate` runs a :class:`Simulator` for a fixed duration and
  returns a :class:`~twolink.result.Result` (arrays time-first).

Both hand their steps to the compiled kernels when those cover the case
(:mod:`twolink._kernels.sim` for whole runs, :mod:`twolink._kernels.step`
for chunks of steps); the numpy loop here is the reference they equal.

Everything broadcasts over a leading batch axis: ``q0`` of shape ``(B, 2)``
and per-batch controller gains run ``B`` arms in lockstep.

Sign conventions: ``f_ext`` is the force the environment applies *to* the
end effector; ``Result.f_contact`` is the force the arm applies *to* the
environment (``-f_ext``), which is what a force sensor at a wall reads.

This module also re-exports the pieces a run is made of, so that
``twolink.sim`` stays the one place to import them from: :class:`Env`,
:class:`Wall`, :class:`Result`, :class:`SimulationError`, the integrators
and the stiffness guard.
"""

from __future__ import annotations

import operator
import os
from typing import NamedTuple

import numpy as np

from . import _kernels, _model
from ._validate import as_vec2, check_int, check_number, check_positive, check_steps
from .arm import Arm
from .env import Env, Wall, contact_force
from .errors import SimulationError
from .guard import (
    MAX_SUBSTEPS,
    QD_LIMIT,
    check_control_rate,
    choose_substeps,
    contact_rate,
    contact_substeps,
    control_rate,
    mass_bounds,
    stiffness_rate,
)
from .integrators import INTEGRATORS, STEPPERS, check_integrator, step
from .result import Result, kept_steps, record_bytes, record_every

__all__ = ["simulate", "step", "Simulator", "Snapshot", "Result", "Env", "Wall", "SimulationError",
           "INTEGRATORS", "stiffness_rate", "contact_rate", "control_rate", "choose_substeps",
           "check_control_rate", "mass_bounds", "MAX_SUBSTEPS", "QD_LIMIT", "record_memory_limit"]

MAX_STEPS = 50_000_000   # simulate() refuses longer runs
RECORD_MEMORY_FRACTION = 0.5   # simulate() refuses to record more than this share of the machine's memory
_FALLBACK_MEMORY = 16 << 30    # bytes assumed where the OS does not tell


def record_memory_limit() -> int:
    """The most bytes :func:`simulate` may record: half of the machine's physical memory.

    From ``os.sysconf`` (``SC_PAGE_SIZE * SC_PHYS_PAGES``); 8 GiB where that is not available.
    """
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        total = _FALLBACK_MEMORY
    return int(total * RECORD_MEMORY_FRACTION)


def _check_record_memory(n: int, every: int, batch: int, record) -> None:
    """Refuse a recording that would not fit, naming the memory it needs and the option that fits."""
    need, limit = record_bytes(n, every, batch), record_memory_limit()
    if need <= limit:
        return
    gb = 1e9
    what = {1: "every step", 0: "the final state"}.get(every, f"a row every {every} steps")
    msg = (f"record={record!r} ({what} of {batch} arm(s) over {n} steps) would need {need / gb:.3g} GB, more than "
           f"the {limit / gb:.3g} GB a run may record here (half of this machine's memory); ")
    final = record_bytes(n, 0, batch)
    if final > limit:
        raise ValueError(msg + f"even record='final' needs {final / gb:.3g} GB: simulate fewer arms per call")
    rows = limit // record_bytes(0, 0, batch)  # the most rows that fit
    alone = f"record='final' for the final state alone ({final / gb:.3g} GB)"
    if rows < 2:
        raise ValueError(msg + "pass " + alone)
    k = -(-n // (rows - 1))  # the smallest stride that fits: ceil(n / k) + 1 rows
    raise ValueError(msg + f"pass record={k} or more (a row every {k} steps: {record_bytes(n, k, batch) / gb:.3g} "
                     f"GB), or {alone}")


class Snapshot(NamedTuple):
    """Read-only copy of a simulator's state for rendering or logging.

    All arrays have shape (..., 2) except ``points`` (..., 3, 2).
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    f_contact: np.ndarray
    ee: np.ndarray
    points: np.ndarray
    saturated: np.ndarray
    phase: str


def _torque_limits(limits):
    if limits is None:
        return None
    lim = np.asarray(limits, dtype=float)
    if lim.ndim == 0:
        lim = np.full(2, float(lim))
    if lim.shape[-1:] != (2,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
        raise ValueError("torque_limits must be one or two finite numbers > 0 (N m), "
                         f"got {np.asarray(limits).tolist()}")
    return lim


class Simulator:
    """A stepping simulation: arm, controller, environment and state.

    Parameters
    ----------
    arm : Arm
        The simulated (true) arm.
    controller : Controller or None
        ``None`` applies zero torque (passive arm).
    q0 : array_like, shape (..., 2)
        Initial joint angles (rad); a leading batch axis runs several arms.
    qd0 : array_like, shape (..., 2), optional
        Initial joint rates (rad/s), zero by default.
    dt : float
        Physics step (s), > 0.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
    env : Env, optional
    control_dt : float, optional
        Controller period (s), a whole multiple of ``dt`` (default ``dt``).
        The torque is held between controller updates.
    torque_limits : float or (float, float), optional
        Per-joint |tau| limits (N m); commands are clipped to them.
    substeps : int, optional
        Physics substeps per ``dt``. By default the stiffness guard picks
        them from the contact stiffness and damping and the arm's smallest
        effective mass.
    t0 : float
        Initial time (s).
    fast : bool, optional
        Let :meth:`step` hand whole chunks of steps to the compiled stepper
        where it covers the controller (default). ``False`` always runs the
        numpy reference loop; may be changed between steps.

    Notes
    -----
    The stiffness guard runs at every controller tick: contacts too stiff for
    ``dt`` get physics substeps (recorded in ``substeps``); gains too stiff
    for the control period raise ``ValueError`` (substeps cannot help a
    held torque). A diverging state raises :class:`SimulationError`.

    The attributes ``arm``, ``env``, ``controller`` and ``torque_limits`` may
    be changed between steps (the lab does so live). The automatic substep
    count follows them. After a change to the arm, call
    :meth:`Controller.reset` or the controller's own retarget method if its
    plan depends on the geometry.
    """

    def __init__(self, arm: Arm, controller=None, q0=(0.0, 0.0), qd0=None, dt: float = 1e-3,
                 integrator: str = "rk4", env: Env | None = None, control_dt: float | None = None,
                 torque_limits=None, substeps: int | None = None, t0: float = 0.0, fast: bool | None = None):
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be a twolink.Arm, got {type(arm).__name__}")
        self.dt = check_positive("dt", dt)
        self.integrator = check_integrator(integrator)
        if control_dt is None:
            self._m = 1
        else:
            control_dt = check_positive("control_dt", control_dt)
            m = check_steps("control_dt", control_dt, self.dt, MAX_STEPS)
            if m < 1 or abs(m * self.dt - control_dt) > 1e-9 * control_dt:
                raise ValueError(f"control_dt must be a whole multiple of dt = {self.dt:g} s, got {control_dt:g} s")
            self._m = m
        self._fixed_substeps = None if substeps is None else check_int("substeps", substeps, 1)
        if env is not None and not isinstance(env, Env):
            raise ValueError(f"env must be a twolink.Env or None, got {type(env).__name__}")
        self.arm = arm
        self.env = env
        self.controller = controller
        self.torque_limits = torque_limits
        self.fast = fast
        self.reset(q0, qd0, t0)

    # ---------------------------------------------------------------- state
    @property
    def control_dt(self) -> float:
        """Controller period (s)."""
        return self._m * self.dt

    @property
    def control_steps(self) -> int:
        """Controller period in physics steps: the controller ticks at steps ``k`` with ``k % control_steps == 0``."""
        return self._m

    @property
    def torque_limits(self):
        """Per-joint torque limits (N m), shape (2,), or None."""
        return self._limits

    @torque_limits.setter
    def torque_limits(self, value):
        self._limits = _torque_limits(value)

    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return self.t0 + self._k * self.dt

    @property
    def steps_taken(self) -> int:
        """Physics steps since the last reset."""
        return self._k

    def reset(self, q0, qd0=None, t0: float = 0.0):
        """Put the arm at ``(q0, qd0)`` at time ``t0`` and restart the controller there."""
        q = np.array(as_vec2("q0", q0), dtype=float)
        qd = np.zeros_like(q) if qd0 is None else np.array(as_vec2("qd0", qd0), dtype=float)
        q, qd = np.broadcast_arrays(q, qd)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise ValueError("q0 and qd0 must be finite")
        self.q, self.qd = q.copy(), qd.copy()
        self.t0 = check_number("t0", t0)
        self._k = 0
        self.tau = np.zeros_like(self.q)
        self.saturated = np.zeros(self.q.shape, dtype=bool)
        self.substeps = 1
        self.f_contact = self._sense()
        if self.controller is not None:
            self.controller.reset(self.arm, self.t, self.q, self.qd)

    def _sense(self):
        f = contact_force(self.arm, self.env, self.q, self.qd)
        return np.zeros_like(self.q) if f is None else -f

    def snapshot(self) -> Snapshot:
        """A copy of the current state, safe to keep while the simulation goes on."""
        pts = self.arm.joint_positions(self.q)
        return Snapshot(self.t, self.q.copy(), self.qd.copy(), self.tau.copy(), self.f_contact.copy(),
                        pts[..., 2, :].copy(), pts, self.saturated.copy(),
                        getattr(self.controller, "phase", "passive" if self.controller is None else ""))

    def retarget(self, target, **kwargs):
        """Give the controller a new Cartesian target, replanned from the current state.

        Calls ``controller.set_target(arm, target, t, q, qd, **kwargs)``.
        """
        self.controller.set_target(self.arm, target, self.t, self.q, self.qd, **kwargs)

    # ---------------------------------------------------------------- stepping
    def command(self):
        """Ask the controller for a torque at the current state and latch it.

        Called by :meth:`step` at every controller tick. Returns the applied
        (clipped) torque, shape (..., 2).
        """
        ctrl = self.controller
        if ctrl is None or getattr(ctrl, "kinematic", False):
            tau = np.zeros_like(self.q)
        else:
            tau = np.asarray(ctrl.torque(self.arm, self.t, self.q, self.qd, self.f_contact, self.control_dt),
                             dtype=float)
            tau = np.broadcast_to(tau, self.q.shape)
        if self._limits is not None:
            self.saturated = np.abs(tau) > self._limits
            tau = np.clip(tau, -self._limits, self._limits)
        else:
            self.saturated = np.zeros(self.q.shape, dtype=bool)
        self.tau = np.array(tau)
        return self.tau

    def contact_substeps(self, f_contact=None) -> int:
        """Physics substeps per ``dt`` for the contacts at the current state.

        The fixed ``substeps`` if they were given, else the stiffness guard's
        choice (:func:`twolink.guard.contact_substeps`) from the contact
        stiffness, damping and, with friction, the larger of twice the
        contact force and the controller's ``contact_force_bound()``.

        Parameters
        ----------
        f_contact : array_like, shape (..., 2), optional
            Count this contact force (N) instead of the current one.

        Raises
        ------
        ValueError
            If the contacts would need more than ``MAX_SUBSTEPS``.
        """
        if self._fixed_substeps is not None:
            return self._fixed_substeps
        return contact_substeps(self.arm, self.env, self.dt, self.integrator,
                                self.f_contact if f_contact is None else f_contact, self.controller)

    def check(self):
        """Apply the stiffness guard now; returns the substeps it chooses.

        Raises
        ------
        ValueError
            If the gains are too stiff for the control period, or the contacts
            for ``dt`` even with substeps.
        """
        check_control_rate(control_rate(self.arm, self.controller), self.control_dt)
        return self.contact_substeps()

    def adopt(self, q, qd, steps: int, *, tau=None, saturated=None, substeps=None, f_contact=None) -> None:
        """Take over a state that a compiled path advanced ``steps`` physics steps to.

        This is the one way in which code outside this class (the kernels of
        :mod:`twolink._kernels`) writes a simulator's state. The caller
        guarantees that the new state is what :meth:`step` would have
        reached; the controller's own state (phase, integral) is the
        controller's business.

        Parameters
        ----------
        q, qd : array_like, shape (..., 2)
            Joint angles (rad) and rates (rad/s) after the steps.
        steps : int
            Physics steps the state advanced (>= 0).
        tau, saturated : array_like, shape (..., 2), optional
            The torque latched at the last controller tick (N m) and where it was clipped;
            unchanged if None (no tick ran).
        substeps : int, optional
            Substeps in effect after the last tick; unchanged if None.
        f_contact : array_like, shape (..., 2), optional
            The sensed contact force at the new state (N); computed here if None.
        """
        self.q = _own(q, float)
        self.qd = _own(qd, float)
        self._k += operator.index(steps)
        if tau is not None:
            self.tau = _own(tau, float)
        if saturated is not None:
            self.saturated = _own(saturated, bool)
        if substeps is not None:
            self.substeps = int(substeps)
        self.f_contact = self._sense() if f_contact is None else _own(f_contact, float)

    def step(self, n: int = 1):
        """Advance ``n`` physics steps of ``dt``.

        For a single arm the compiled chunk stepper
        (:func:`twolink._kernels.step.advance_simulator`) runs as many of
        the steps as it covers, and a kinematic controller skips straight
        to the chunk's last step; the numpy reference loop runs the rest.
        A controller that holds a torque between calls of a law the stepper
        cannot compile (``held_torque``, as :class:`~twolink.control.UserController`
        under a ``period``) gets its law's calls in the reference loop and
        the steps in between compiled. All give the same states, torques,
        phases and errors (to rounding).

        Raises
        ------
        SimulationError
            If the state becomes non-finite or runs away (|qd| > 1e4 rad/s).
        ValueError
            From the stiffness guard, at the controller tick where it trips.
        """
        n = operator.index(n)  # as range(n) would insist, before a compiled path sees it
        ctrl = self.controller
        kin = ctrl is not None and getattr(ctrl, "kinematic", False)
        if n > 0 and self.fast is not False and self.q.shape == (2,):
            if kin:
                n -= self._skip_kinematic(n)
            elif getattr(ctrl, "held_torque", None) is not None:
                n -= self._step_held(n)
            else:
                kern = _kernels.load("step", work=n)
                if kern is not None:
                    n -= kern.advance_simulator(self, n)
        self._reference_steps(n)
        return self

    def _reference_steps(self, n: int, ticked: bool = False) -> None:
        """The numpy reference loop: ``n`` steps, the controller ticking every ``control_steps``.

        ``ticked``: the first step's tick has run already (its guard and torque are in effect).
        """
        ctrl = self.controller
        kin = ctrl is not None and getattr(ctrl, "kinematic", False)
        stepper = STEPPERS[self.integrator]
        p = self.arm.params
        for i in range(n):
            if self._k % self._m == 0 and not (ticked and i == 0):
                self.substeps = 1 if kin else self.check()
                self.command()
            if kin:
                q, qd = ctrl.advance(self.arm, self.t, self.q, self.qd, self.dt)
                q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
            else:
                q, qd = self.q, self.qd
                h = self.dt / self.substeps
                for _ in range(self.substeps):
                    q, qd = stepper(p, self.arm, self.env, q, qd, self.tau, h)
            self._k += 1
            if not _finite_state(q, qd):
                raise SimulationError(
                    f"the simulation diverged at t = {self.t:.6g} s (joint rates beyond {QD_LIMIT:g} rad/s or "
                    f"not finite) with dt = {self.dt:g} s, {self.substeps} substep(s) and integrator "
                    f"{self.integrator!r}; lower dt, the gains or the stiffness", t=self.t)
            self.q, self.qd = q, qd
            self.f_contact = self._sense()

    def _step_held(self, n: int) -> int:
        """Steps for a controller with a held torque: its law's ticks as the reference runs them, the steps compiled.

        Returns the steps taken (fewer than ``n`` where the compiled stepper declined or stopped before
        a diverging step: the reference loop takes the rest and raises its error).
        """
        kern = _kernels.load("step", work=n)
        if kern is None:
            return 0
        ctrl, m, done = self.controller, self._m, 0
        while done < n:
            k, left = self._k, n - done
            # The steps up to the first tick at which the controller would compute: the ticks' times as
            # the reference computes them.
            tick, tau = k + (-k % m), self.tau
            while tick < k + left:
                held = ctrl.held_torque(self.t0 + tick * self.dt)
                if held is None:
                    break
                tau, tick = held, tick + m
            covered = min(tick, k + left) - k
            if covered == 0:
                # The tick that calls the law, as the reference loop runs it. From then on the controller holds
                # that torque (the next round hands this step to the compiled stepper, whose tick latches the
                # same torque again) unless it does not (no period, the safe hold): then the reference steps.
                self.substeps = self.check()
                self.command()
                if ctrl.held_torque(self.t) is None:
                    self._reference_steps(1, ticked=True)
                    done += 1
                continue
            ran = kern.advance_held(self, covered, tau)
            done += ran
            if ran < covered:
                break
        return done

    def _skip_kinematic(self, n: int) -> int:
        """A kinematic controller's state after a step depends only on the time: run the chunk's last step.

        Returns the steps taken (0 where the reference loop must run them, to raise its error).
        """
        ctrl, dt, k0 = self.controller, self.dt, self._k
        first = ctrl.advance(self.arm, self.t0 + k0 * dt, self.q, self.qd, dt)
        if not _finite_state(*first, shape=(2,)):
            return 0  # the reference redoes this step and raises (advance changed nothing while moving)
        last = first if n == 1 else ctrl.advance(self.arm, self.t0 + (k0 + n - 1) * dt, self.q, self.qd, dt)
        # While moving the rate is the same at every step, and q lies between q_start and q_goal: checking the
        # chunk's first and last steps covers the ones in between.
        if not _finite_state(*last, shape=(2,)):
            return 0
        ticked = -k0 % self._m < n
        zero = np.zeros(2)
        self.adopt(last[0], last[1], n, tau=zero if ticked else None,
                   saturated=zero.astype(bool) if ticked else None, substeps=1 if ticked else None)
        return n


def _own(x, dtype):
    """A fresh array of ``x`` (a copy even when ``x`` is already an array of that type)."""
    if type(x) is np.ndarray and x.dtype == dtype:
        return x.copy()
    return np.array(x, dtype=dtype)


def _finite_state(q, qd, shape=None) -> bool:
    """Whether ``(q, qd)`` is finite with joint rates within ``QD_LIMIT`` (and of ``shape``, if given)."""
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    if shape is not None and (q.shape != shape or qd.shape != shape):
        return False
    return bool(np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.max(np.abs(qd)) <= QD_LIMIT)


def simulate(arm: Arm, controller=None, q0=(0.0, 0.0), qd0=None, duration: float = 1.0, dt: float = 1e-3,
             integrator: str = "rk4", env: Env | None = None, control_dt: float | None = None,
             torque_limits=None, substeps: int | None = None, t0: float = 0.0, callback=None,
             fast: bool | None = None, record="all") -> Result:
    """Simulate the arm under a controller for a fixed time.

    Parameters
    ----------
    arm : Arm
        The simulated (true) arm.
    controller : Controller or None
        ``None``: zero torque. It is reset at ``(t0, q0, qd0)`` first.
    q0 : array_like, shape (..., 2)
        Initial joint angles (rad); ``(B, 2)`` runs B arms in lockstep.
    qd0 : array_like, shape (..., 2), optional
        Initial joint rates (rad/s); zero by default.
    duration : float
        Simulated time (s), > 0; rounded to a whole number of steps.
    dt : float
        Physics step and sampling interval (s), > 0.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
        ``"dop853"`` (scipy, adaptive, tight tolerance) is for reference runs.
    env : Env, optional
        Walls to touch.
    control_dt : float, optional
        Controller period (s), a whole multiple of ``dt``; default ``dt``.
    torque_limits : float or (float, float), optional
        Per-joint |tau| limits (N m).
    substeps : int, optional
        Fixed physics substeps per ``dt``; default: the stiffness guard's choice.
    t0 : float
        Start time (s).
    callback : callable, optional
        ``callback(steps_done, steps_total)``, called about every 1% of the
        run (for progress bars).
    fast : bool, optional
        Run the whole simulation in the compiled loops of
        :mod:`twolink._kernels.sim` where they cover the controller (default):
        a single arm in a loop over time, a batch in a loop over time with the
        arms inside in SIMD lanes (the same bits for an arm either way).
        Where they do not, the per-step loop still uses the compiled chunk
        stepper of :meth:`Simulator.step`. ``False`` forces the numpy
        reference throughout.
    record : {"all", "final"} or int
        Which rows the Result keeps: ``"all"`` every step (default);
        ``"final"`` the final state alone; ``K`` (an integer >= 1) every K-th
        step from the start, and the final one. Every step is simulated and
        watched (events, divergence) whatever is kept; see :class:`Result`.

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        For bad parameters, a run too stiff for ``dt`` even with substeps, or
        a recording that would take more than :func:`record_memory_limit`
        (half of the machine's memory; the message names the ``record`` that fits).
    SimulationError
        If the run diverges.

    Examples
    --------
    >>> from twolink import Arm
    >>> res = simulate(Arm(1.0, 1.0, 1.0, 1.0), None, q0=(0.3, 0.5), duration=0.1)
    >>> res.q.shape, float(res.t[-1])
    ((101, 2), 0.1)
    """
    every = record_every(record)
    sim = Simulator(arm, controller, q0, qd0, dt=dt, integrator=integrator, env=env, control_dt=control_dt,
                    torque_limits=torque_limits, substeps=substeps, t0=t0, fast=fast)
    duration = check_positive("duration", duration)
    sim.check()
    n = check_steps("duration", duration, sim.dt, MAX_STEPS)
    _check_record_memory(n, every, int(np.prod(sim.q.shape[:-1])), record)
    kept = kept_steps(n, every)
    t = sim.t0 + kept * sim.dt
    kin = controller is not None and getattr(controller, "kinematic", False)

    arrays = None
    kern = None if fast is False or kin else _kernels.load("sim", work=n * (sim.q.size // 2))  # (numba on first use)
    if kern is not None:
        arrays = kern.run_simulator(sim, n, every, callback=callback)
    events = []
    max_sub = 1
    if arrays is None:
        shape = (len(kept),) + sim.q.shape
        Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
        SAT = np.zeros(shape, dtype=bool)
        phase = getattr(controller, "phase", None)
        report = max(1, n // 100)
        row = 0
        for k in range(n):
            keep = kept[row] == k
            if keep:
                Q[row], QD[row], FC[row] = sim.q, sim.qd, sim.f_contact
            sim.step()
            if keep:
                TAU[row], SAT[row] = sim.tau, sim.saturated
                row += 1
            max_sub = max(max_sub, sim.substeps)
            new_phase = getattr(controller, "phase", None)
            if new_phase != phase:
                events.append((float(sim.t), str(new_phase)))
                phase = new_phase
            if callback is not None and (k + 1) % report == 0:
                callback(k + 1, n)
        Q[row], QD[row], FC[row] = sim.q, sim.qd, sim.f_contact
        if n % sim.control_steps == 0:
            sim.command()
        TAU[row], SAT[row] = sim.tau, sim.saturated
    else:
        Q, QD, TAU, FC, SAT = (arrays[k] for k in ("q", "qd", "tau", "f_contact", "saturated"))
        max_sub = int(arrays["substeps"])
        events = list(arrays.get("events", []))
    fast_arm = None if fast is False else _kernels.load("arm", work=Q.size // 2)
    ee, ee_vel = fast_arm.ee_state(arm.packed, Q, QD) if fast_arm else _model.ee_state(arm.params, Q, QD)
    info = controller.describe() if controller is not None and hasattr(controller, "describe") else {}
    return Result(t=t, q=Q, qd=QD, tau=TAU, ee=ee, ee_vel=ee_vel, f_contact=FC, saturated=SAT, arm=arm,
                  dt=sim.dt, control_dt=sim.control_dt, integrator=sim.integrator, substeps=max_sub,
                  kinematic=kin, events=events, info=info,
                  record={1: "all", 0: "final"}.get(every, every), steps=None if every == 1 else n)
