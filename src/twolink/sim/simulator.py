"""The numpy reference of a run: :class:`Simulator`, its state and its controller ticks.

* :func:`~twolink.integrators.step` is the pure physics transition:
  ``(q, qd)`` -> ``(q, qd)`` over ``dt`` with the motor torque held constant
  (zero-order hold) and the environment's contact forces evaluated inside the
  integrator.
* :class:`Simulator` adds a controller that runs at its own period
  (``control_dt``, a multiple of ``dt``), optional torque limits, the
  stiffness guard (:mod:`twolink.guard`) and the divergence check. It holds
  the state, advances by whole steps with :meth:`Simulator.step`, and hands
  out read-only snapshots; simulated time is ``t0 + k dt`` and never depends
  on the wall clock, so a real-time front end calls ``step`` from a frame
  accumulator.

The rules of the loop are written here once for numpy: a controller tick at
the steps ``k`` of :func:`~twolink.sim.ticks.is_tick` (the guard, then the law, the
torque latched and clipped to the limits), the step, the divergence check
before the new state is committed (:meth:`Simulator._reference_steps`), and
the rows a run records, its last row taking no step, and its phase events
(:meth:`Simulator.rows`, :meth:`Simulator.record`). The compiled loops
(through :mod:`twolink.sim.fast`) equal them.

Everything broadcasts over a leading batch axis: ``q0`` of shape ``(B, 2)``
and per-batch controller gains run ``B`` arms in lockstep.

Sign conventions: ``f_ext`` is the force the environment applies *to* the
end effector; ``f_contact`` is the force the arm applies *to* the
environment (``-f_ext``), which is what a force sensor at a wall reads.
"""

from __future__ import annotations

import operator
from typing import NamedTuple

import numpy as np

from .. import _model
from .._validate import as_vec2, check_int, check_nonnegative, check_number, check_positive, check_steps
from ..arm import Arm
from ..env import Env, contact_force
from ..errors import SimulationError
from ..guard import QD_LIMIT, check_control_rate, contact_substeps, control_rate
from ..integrators import STEPPERS, check_integrator
from ..result import kept_steps
from . import fast
from .perturb import Perturbations, PerturbState
from .ticks import is_tick, next_tick

__all__ = ["Simulator", "Snapshot", "MAX_STEPS"]

MAX_STEPS = 50_000_000   # simulate() refuses longer runs


class _Passive(NamedTuple):
    """The capabilities of no controller (the fields of :class:`twolink.control.base.Capabilities`)."""

    kinematic: bool = False
    held_torque: object = None
    sense: object = None
    kernel_spec: object = None
    kernel_update: object = None
    reason: str = ""
    contact_force_bound: object = None


_PASSIVE = _Passive()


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
    if lim.shape[-1:] != (2,) or not np.all(np.isfinite(lim)) or np.any(lim < 0):
        raise ValueError("torque_limits must be one or two finite numbers >= 0 (N m; 0 makes a joint passive), "
                         f"got {np.asarray(limits).tolist()}")
    if np.any(np.all(lim == 0.0, axis=-1)):
        raise ValueError("torque_limits: at least one joint must be actuated (a limit > 0 N m), "
                         f"got {np.asarray(limits).tolist()}")
    return lim


def _plant_params(plant, bshape):
    """The simulated arms' parameters for a batch ``bshape``: a :class:`~twolink._model.Params` whose fields are
    arrays of ``bshape`` (the friction flag one float), and the packed rows ``(B, P_SIZE)``."""
    n = len(_model.Params._fields)
    if isinstance(plant, Arm):
        rows = plant.packed[None]
    elif isinstance(plant, np.ndarray) and plant.dtype.kind == "f":
        rows = plant
    else:
        try:
            items = list(plant)
        except TypeError:
            raise ValueError(f"plant must be an Arm, a sequence of Arms (one per arm of the batch) or an array of "
                             f"packed parameters (..., {n}), got {type(plant).__name__}") from None
        if not all(isinstance(a, Arm) for a in items):
            raise ValueError("plant must be an Arm, a sequence of Arms or an array of packed parameters; "
                             "a sequence held something else")
        rows = np.array([a.packed for a in items])
    rows = np.asarray(rows, dtype=float)
    B = int(np.prod(bshape)) if bshape else 1
    if rows.shape[-1:] != (n,) or not np.all(np.isfinite(rows)):
        raise ValueError(f"plant: packed parameters must be finite rows of {n} (Arm.packed), got shape {rows.shape}")
    rows = rows.reshape(-1, n)
    if rows.shape[0] == 1:
        rows = np.repeat(rows, B, axis=0)
    if rows.shape[0] != B:
        raise ValueError(f"plant has {rows.shape[0]} arm(s) for a batch of {B}")
    cols = [rows[:, i].reshape(bshape) if bshape else float(rows[0, i]) for i in range(n)]
    cols[-1] = float(np.max(rows[:, -1]))  # (the friction flag: one for the batch)
    return _model.Params(*cols), np.ascontiguousarray(rows)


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
        Per-joint |tau| limits (N m), each >= 0; commands are clipped to them. A zero
        limit makes that joint passive (``(0, 6)``: the acrobot; ``(6, 0)``: the
        pendubot); at least one must be > 0.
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
    perturb : Perturbations, optional
        Sensor noise and its filter, measurement delay, the motor's response and noise, and an
        external torque profile (:class:`twolink.sim.Perturbations`; per arm for a batch). The
        controller sees the measured state; ``tau`` is then the applied motor torque of the last
        step. Taking effect at :meth:`reset`.
    plant : Arm, sequence of Arm or array_like (..., 15), optional
        The simulated arm(s) when they differ from ``arm``: one, or one per arm of the batch
        (Arms, or packed parameters in the layout of :attr:`twolink.Arm.packed`, taken as given, for
        studies of model error such as negative friction). The controller is still handed
        ``arm``, its nominal model. Not with walls. Default: ``arm`` itself.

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
                 torque_limits=None, substeps: int | None = None, t0: float = 0.0, fast: bool | None = None,
                 perturb: Perturbations | None = None, plant=None):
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
        self._caps_seen = {}
        self.controller = controller
        self.torque_limits = torque_limits
        self.fast = fast
        self.perturb = perturb
        self._plant = plant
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
    def controller(self):
        """The controller (None: a passive arm). Its capabilities are resolved when it is assigned."""
        return self._controller

    @controller.setter
    def controller(self, ctrl):
        self._controller = ctrl
        if ctrl is None:
            self._caps = _PASSIVE
            return
        # The lab hands the arm back and forth between two controllers around every step: each one's
        # capabilities are resolved the first time it is assigned (the few last ones are kept).
        seen = self._caps_seen.get(id(ctrl))
        if seen is not None and seen[0] is ctrl:
            self._caps = seen[1]
            return
        from ..control.base import capabilities  # (here: a passive run need not import the controllers)

        if len(self._caps_seen) >= 8:
            self._caps_seen.clear()
        self._caps = capabilities(ctrl)
        self._caps_seen[id(ctrl)] = (ctrl, self._caps)

    @property
    def capabilities(self):
        """The controller's :class:`~twolink.control.base.Capabilities`, as resolved when it was assigned."""
        return self._caps

    @property
    def torque_limits(self):
        """Per-joint torque limits (N m), shape (2,), or None."""
        return self._limits

    @torque_limits.setter
    def torque_limits(self, value):
        self._limits = _torque_limits(value)

    @property
    def perturb(self):
        """The :class:`Perturbations` of the run (None: none); a new value takes effect at :meth:`reset`."""
        return self._perturb

    @perturb.setter
    def perturb(self, value):
        if value is not None and not isinstance(value, Perturbations):
            raise ValueError(f"perturb must be a twolink.sim.Perturbations or None, got {type(value).__name__}")
        self._perturb = value

    @property
    def perturbed(self) -> bool:
        """Whether the run has perturbations in effect (:meth:`step` then runs the numpy reference loop; a whole
        run of :func:`twolink.simulate` has them compiled where the controller's law is)."""
        return self._pstate is not None

    @property
    def plant(self):
        """The simulated arms' packed parameters, shape (B, 15), when they differ from ``arm``; else None."""
        return None if self._plant_rows is None else self._plant_rows

    @property
    def pushing(self) -> bool:
        """Whether a :meth:`push` is in effect at the next step."""
        return self._k < self._push_end

    def push(self, torque, duration: float) -> None:
        """Push the arm: an external joint torque for the next ``duration`` seconds.

        The torque acts in the dynamics, added to the motors' torque past the torque limits (a hand
        on the arm, not a command); the controller does not see it and ``tau`` does not record it.
        A new push replaces the one in effect; ``duration = 0`` ends it.

        Parameters
        ----------
        torque : array_like, shape (2,) or (..., 2)
            Joint torques (N m), finite.
        duration : float
            Seconds (>= 0), rounded to whole steps of ``dt`` (at least one step when > 0).
        """
        tau = np.asarray(torque, dtype=float)
        if tau.shape[-1:] != (2,) or not np.all(np.isfinite(tau)):
            raise ValueError(f"torque must be finite joint torques (N m) of shape (2,) or (..., 2), got "
                             f"{np.asarray(torque).tolist()}")
        try:
            tau = np.broadcast_to(tau, self.q.shape).copy()
        except ValueError:
            raise ValueError(f"torque of shape {tau.shape} does not fit the batch {self.q.shape}") from None
        duration = check_nonnegative("duration", duration)
        steps = int(round(duration / self.dt))
        if duration > 0.0:
            steps = max(steps, 1)
        self._push_tau = tau
        self._push_end = self._k + steps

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
        self._push_tau, self._push_end = None, 0
        bshape = self.q.shape[:-1]
        if self._plant is None:
            self._plant_p = self._plant_rows = None
        else:
            if self.env is not None and self.env.walls:
                raise ValueError("plant: a batch of simulated arms that differ from arm runs without walls")
            self._plant_p, self._plant_rows = _plant_params(self._plant, bshape)
        pert = self._perturb
        self._pstate = PerturbState(pert, self.dt, self.q, self.qd) if pert is not None and pert.active else None
        self.tau = np.zeros_like(self.q)
        self._cmd = self.tau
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
                        "passive" if self.controller is None else self.controller.phase)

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
        if ctrl is None or self._caps.kinematic:
            tau = np.zeros_like(self.q)
        else:
            q, qd = (self.q, self.qd) if self._pstate is None else self._pstate.measure(self._k, self.q, self.qd)
            tau = np.asarray(ctrl.torque(self.arm, self.t, q, qd, self.f_contact, self.control_dt), dtype=float)
            tau = np.broadcast_to(tau, self.q.shape)
        if self._limits is not None:
            self.saturated = np.abs(tau) > self._limits
            tau = np.clip(tau, -self._limits, self._limits)
        else:
            self.saturated = np.zeros(self.q.shape, dtype=bool)
        self.tau = np.array(tau)
        self._cmd = self.tau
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
        bound = self._caps.contact_force_bound
        return contact_substeps(self.arm, self.env, self.dt, self.integrator,
                                self.f_contact if f_contact is None else f_contact,
                                f_bound=0.0 if bound is None else float(bound()))

    def check(self):
        """Apply the stiffness guard now; returns the substeps it chooses.

        Raises
        ------
        ValueError
            If the gains are too stiff for the control period, or the contacts
            for ``dt`` even with substeps.
        """
        check_control_rate(control_rate(self.arm, self.controller, kinematic=self._caps.kinematic), self.control_dt)
        return self.contact_substeps()

    def adopt(self, q, qd, steps: int, *, tau=None, saturated=None, substeps=None, f_contact=None) -> None:
        """Take over a state that a compiled path advanced ``steps`` physics steps to.

        This is the one way in which code outside this class (the compiled
        paths' adapter, :mod:`twolink.sim.fast`) writes a simulator's state. The caller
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
            self.tau = self._cmd = _own(tau, float)
        if saturated is not None:
            self.saturated = _own(saturated, bool)
        if substeps is not None:
            self.substeps = int(substeps)
        self.f_contact = self._sense() if f_contact is None else _own(f_contact, float)

    def step(self, n: int = 1):
        """Advance ``n`` physics steps of ``dt``.

        For a single arm the compiled chunk stepper
        (:func:`twolink.sim.fast.advance_simulator`) runs as many of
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
        caps = self._caps
        if n > 0 and (self._pstate is not None or self._plant_rows is not None):
            n, left = 0, n   # perturbations and per-arm plants: the numpy reference loop
            self._reference_steps(left)
        elif n > 0 and self.pushing:
            m = min(n, self._push_end - self._k)
            self._reference_steps(m)
            n -= m
        if n > 0 and self.fast is not False and self.q.shape == (2,):
            if caps.kinematic:
                n -= self._skip_kinematic(n)
            elif caps.held_torque is not None:
                n -= self._step_held(n)
            else:
                n -= fast.advance_simulator(self, n)   # (0 where the stepper is not there or declines)
        self._reference_steps(n)
        return self

    def rows(self, n: int):
        """The ``n + 1`` rows of an ``n``-step run from here, as every run records them.

        Yields ``(q, qd, f_contact, tau, saturated)`` for the steps ``k = 0 .. n``: the state at
        step ``k`` and the torque latched at its tick (held from the last tick between ticks).
        Every row but the last is followed by its step (:meth:`step`); the last row takes no
        step, and its torque is the command at the final state when a tick falls there.
        """
        for _ in range(n):
            q, qd, fc = self.q, self.qd, self.f_contact
            self.step()
            yield q, qd, fc, self.tau, self.saturated
        if is_tick(self._k, self._m):
            self.command()
        yield self.q, self.qd, self.f_contact, self.tau, self.saturated

    def record(self, n: int, every: int = 1, callback=None) -> fast.Recorded:
        """Run ``n`` steps in :meth:`rows` and keep the rows :func:`twolink.result.kept_steps` keeps.

        The numpy reference of a whole recorded run (what :func:`twolink.simulate` returns): the kept
        rows, the most substeps the guard chose, and the phase events (the step after which the
        controller's ``phase`` changed; the final command at the last row is not an event).
        ``callback(steps_done, n)`` is called about every 1% of the run.
        """
        kept = kept_steps(n, every)
        shape = (len(kept),) + self.q.shape
        Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
        SAT = np.zeros(shape, dtype=bool)
        ctrl = self.controller
        phase = None if ctrl is None else ctrl.phase
        events, max_sub, report, row = [], 1, max(1, n // 100), 0
        for k, (q, qd, fc, tau, sat) in enumerate(self.rows(n)):
            if kept[row] == k:
                Q[row], QD[row], FC[row], TAU[row], SAT[row] = q, qd, fc, tau, sat
                row += 1
            if k == n:
                break
            max_sub = max(max_sub, self.substeps)
            new_phase = None if ctrl is None else ctrl.phase
            if new_phase != phase:
                events.append((float(self.t), str(new_phase)))
                phase = new_phase
            if callback is not None and (k + 1) % report == 0:
                callback(k + 1, n)
        return fast.Recorded(Q, QD, TAU, FC, SAT, max_sub, events)

    def _reference_steps(self, n: int, ticked: bool = False) -> None:
        """The numpy reference loop: ``n`` steps, the controller ticking every ``control_steps``.

        ``ticked``: the first step's tick has run already (its guard and torque are in effect).
        """
        ctrl = self.controller
        kin = self._caps.kinematic
        stepper = STEPPERS[self.integrator]
        p = self.arm.params if self._plant_p is None else self._plant_p
        ps = self._pstate
        for i in range(n):
            if is_tick(self._k, self._m) and not (ticked and i == 0):
                self.substeps = 1 if kin else self.check()
                self.command()
            if kin:
                q, qd = ctrl.advance(self.arm, self.t, self.q, self.qd, self.dt)
                q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
            else:
                tau = self._cmd
                if ps is not None:
                    # The motor's response and noise, then the external torque past the limits.
                    tau = self.tau = ps.motor(self._k, tau, self._limits)
                    ext = ps.external(self._k)
                    if ext is not None:
                        tau = tau + ext
                if self._k < self._push_end:
                    tau = tau + self._push_tau
                q, qd = self.q, self.qd
                h = self.dt / self.substeps
                for _ in range(self.substeps):
                    q, qd = stepper(p, self.arm, self.env, q, qd, tau, h)
            self._k += 1
            if not _finite_state(q, qd):
                raise SimulationError(
                    f"the simulation diverged at t = {self.t:.6g} s (joint rates beyond {QD_LIMIT:g} rad/s or "
                    f"not finite) with dt = {self.dt:g} s, {self.substeps} substep(s) and integrator "
                    f"{self.integrator!r}; lower dt, the gains or the stiffness", t=self.t)
            self.q, self.qd = q, qd
            if ps is not None:
                ps.commit(q, qd)
            self.f_contact = self._sense()

    def _step_held(self, n: int) -> int:
        """Steps for a controller with a held torque: its law's ticks as the reference runs them, the steps compiled.

        Returns the steps taken (fewer than ``n`` where the compiled stepper declined or stopped before
        a diverging step: the reference loop takes the rest and raises its error).
        """
        if not fast.stepper_ready(n):
            return 0
        held_torque, m, done = self._caps.held_torque, self._m, 0
        while done < n:
            k, left = self._k, n - done
            # The steps up to the first tick at which the controller would compute: the ticks' times as
            # the reference computes them.
            tick, tau = next_tick(k, m), self.tau
            while tick < k + left:
                held = held_torque(self.t0 + tick * self.dt)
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
                if held_torque(self.t) is None:
                    self._reference_steps(1, ticked=True)
                    done += 1
                continue
            ran = fast.advance_held(self, covered, tau)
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
        ticked = next_tick(k0, self._m) < k0 + n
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


