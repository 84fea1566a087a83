"""The compiled paths' adapter: packs a :class:`~twolink.sim.Simulator` into arrays for the kernels, unpacks theirs.

The kernels of :mod:`twolink._kernels` are functions of arrays that return
arrays and status codes; no Simulator or Controller crosses into them. This
module is the one that reads a simulator and its controller for them and
writes the results back:

* :func:`run_simulator`, a whole recorded run in :func:`twolink._kernels.sim.run`
  (one arm, time in the loop) or :func:`~twolink._kernels.sim.run_batch` (a
  batch, arms in SIMD lanes), returned as a :class:`Recorded`;
* :func:`advance_simulator` and :func:`advance_held`, chunks of
  :meth:`Simulator.step` for one arm in :func:`twolink._kernels.step.advance`,
  handed back through :meth:`Simulator.adopt` and the controller's
  ``kernel_update`` (the lab's stepper).

Each declines what its kernel does not cover (returns None or 0, and the
numpy reference runs): the dop853 integrator; walls with friction on a batch
or with a sparse recording for whole runs, and always for the stepper (the
reference picks substeps per tick from the measured force); controllers
without a compiled law (kinematic ones, user controllers, LQR, subclasses of
the built-in ones: :attr:`Simulator.capabilities` says why); an impedance
controller's move phase in a whole run; and any run that diverges, so that
the reference raises its own :class:`twolink.SimulationError`.

Perturbations (:class:`twolink.sim.Perturbations`) and per-arm plants take
:func:`~twolink._kernels.sim.run_perturbed`, each arm alone in the time loop, with
the noise drawn here from the seed (``Perturbations.kernel_tables``); a push
(:meth:`Simulator.push <twolink.sim.Simulator.push>`) and the lab's stepper run
them in numpy.

A whole run's adapter covers: no controller (with or without walls);
:class:`~twolink.control.ComputedTorque` (a quintic plan evaluated inside the
loop, any other plan sampled at every controller tick in numpy first, a batch
a segment of the run at a time); :class:`~twolink.control.PDGravity`;
:class:`~twolink.control.Impedance` starting in its spring phase; and
:class:`~twolink.control.WallPush`, its phase switches global over a batch.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import _kernels
from .._kernels import layout as L
from ..env import wall_table
from ..guard import QD_LIMIT
from ..result import record_rows
from .perturb import Perturbations
from .ticks import next_tick

__all__ = ["Recorded", "run_simulator", "advance_simulator", "advance_held", "stepper_ready"]


class Recorded(NamedTuple):
    """The recorded rows of a whole run (time-first arrays, ``(rows, ..., 2)``), as :func:`twolink.simulate` keeps them.

    Attributes
    ----------
    q, qd, tau, f_contact : ndarray
        Joint angles (rad), rates (rad/s), the torque latched at each row (N m) and the sensed contact force (N).
    saturated : ndarray of bool
        Where the torque limits clipped the command.
    substeps : int
        The most physics substeps per step the guard chose.
    events : list of (float, str)
        Phase changes (time, new phase).
    """

    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    f_contact: np.ndarray
    saturated: np.ndarray
    substeps: int
    events: list


_NO_CONSTANTS = np.zeros((1, 1))
_NO_REF = np.zeros((1, 1, 6))
REF_BYTES = 1 << 25   # a batch samples a non-quintic plan in segments of at most this many bytes (32 MiB)
PERTURB_BYTES = 1 << 30   # the most bytes of noise a compiled run draws up front (1 GiB; numpy draws as it goes)
_NEUTRAL = Perturbations()


def _plan_samples(plan, k_lo, k_hi, m, dt, t0, bshape):
    """Plan position, rate and acceleration at the controller ticks of steps ``k_lo <= k < k_hi``,
    shape (n_ticks, B, 6)."""
    k = np.arange(-(-k_lo // m) * m, k_hi, m)
    t = t0 + k * dt
    pos, vel, acc = plan.eval(t.reshape((-1,) + (1,) * len(bshape)))
    full = (len(k),) + bshape + (2,)
    ref = np.concatenate([np.broadcast_to(pos, full), np.broadcast_to(vel, full), np.broadcast_to(acc, full)],
                         axis=-1)
    return np.ascontiguousarray(ref.reshape(len(k), -1, 6))


assert (L.R_KIND, L.R_METHOD, L.R_N, L.R_M, L.R_SUBSTEPS, L.R_EVERY, L.R_K0, L.R_K1, L.R_TICK0, L.R_DT, L.R_T0,
        L.R_QD_LIMIT, L.R_LIM1, L.R_LIM2) == tuple(range(L.R_SIZE))   # the order _settings packs them in


def _settings(kind, method, n, m, substeps, every, dt, t0, lim):
    """The loop settings ``R`` (the ``R_`` entries of :mod:`twolink._kernels.layout`; the call's steps left at 0)."""
    lim1, lim2 = (np.inf, np.inf) if lim is None else (float(lim[0]), float(lim[1]))
    return np.array((kind, method, n, m, substeps, every, 0, 0, 0, dt, t0, QD_LIMIT, lim1, lim2), dtype=float)


_SETTINGS_CACHE: dict = {}


def _stepper_settings(kind, method, m, dt, t0, lim):
    """A fresh copy of the stepper's settings ``R`` (the call's steps and substeps left for the caller), from a
    small cache: the lab asks for the same ones a few times a frame, and building them took 0.7 us."""
    key = (kind, method, m, dt, t0, None if lim is None else (float(lim[0]), float(lim[1])))
    R = _SETTINGS_CACHE.get(key)
    if R is None:
        if len(_SETTINGS_CACHE) >= 256:
            _SETTINGS_CACHE.clear()
        R = _SETTINGS_CACHE[key] = _settings(kind, method, 0, m, 1, 1, dt, t0, lim)
    return R.copy()


def _decline(why, reason):
    if why is not None:
        why.append(reason)
    return None


def run_simulator(sim, n: int, every: int = 1, callback=None, batch_loop=None, segment=None, why=None):
    """Run ``n`` steps of a freshly reset :class:`~twolink.sim.Simulator` in the whole-run kernels.

    Returns the :class:`Recorded` rows (``q, qd, tau, f_contact, saturated`` of shape
    ``(rows, ..., 2)`` for the steps :func:`twolink.result.kept_steps` keeps), or None to
    decline. The simulator itself is not advanced; the controller's phase is set to where the
    run ended.

    Parameters
    ----------
    every : int
        Keep every ``every``-th step and the last (1: all; 0: the last alone).
    callback : callable, optional
        ``callback(steps_done, n)`` after each segment of a batch run (about 1% of the run).
    batch_loop : bool, optional
        Force :func:`~twolink._kernels.sim.run_batch` (True) or :func:`~twolink._kernels.sim.run`
        (False); by default a batch of more than one arm takes the batch loop and a single arm the
        time loop (the same bits either way).
    segment : int, optional
        Steps per batch-loop call (default: the whole run, or less to sample a non-quintic plan or
        to report progress); the bits do not depend on it.
    why : list, optional
        Gets one string appended: why the kernels declined, or which loop ran.
    """
    method = L.METHODS.get(sim.integrator)
    if method is None:
        return _decline(why, f"integrator {sim.integrator!r} has no compiled loop")
    perturbed = sim.perturbed or sim.plant is not None
    if sim.pushing:
        return _decline(why, "a push runs in numpy")
    bshape = sim.q.shape[:-1]
    B = int(np.prod(bshape)) if bshape else 1
    if B == 0:
        return _decline(why, "no arms")
    caps = sim.capabilities
    ctrl = sim.controller
    if ctrl is None:
        kind, C, PL, phase, integ = L.PASSIVE, _NO_CONSTANTS, None, 0, np.zeros((B, 2))
        model = sim.arm
    else:
        spec = None if caps.kernel_spec is None else caps.kernel_spec(bshape)
        if spec is None:
            return _decline(why, caps.reason or f"{type(ctrl).__name__} in phase {ctrl.phase!r} has no compiled law "
                            "for this batch")
        kind, C, PL = spec.kind, spec.C, spec.PL
        if kind == L.IMPEDANCE and spec.phase != L.SPRING:
            return _decline(why, "the impedance move's release runs in numpy")
        phase = spec.phase
        integ = spec.integral
        model = sim.arm if ctrl.model is None else ctrl.model
    rough = sim.env is not None and bool(sim.env.walls) and sim.env.friction > 0.0
    plan = ctrl.plan if kind != L.PASSIVE else None
    sampled = PL is None and plan is not None
    ref_bytes = (n // sim.control_steps + 1) * B * 48 if sampled else 0
    if perturbed:
        if ref_bytes > REF_BYTES:
            return _decline(why, "perturbations with a long sampled plan run in numpy")
        if (n + 1) * B * 48 * (1 if sim.perturb is not None and sim.perturb.noisy else 0) > PERTURB_BYTES:
            return _decline(why, "the noise of this many steps and arms would take too much memory: numpy draws it "
                                 "as it goes")
        batch_loop = False   # (each arm alone in the time loop, with its own plant and perturbations)
    if batch_loop is None:
        batch_loop = B > 1 or ref_bytes > REF_BYTES
    if rough and (batch_loop or every != 1):
        # The check of the substeps below needs every step's force of one arm.
        return _decline(why, "walls with friction on a batch or a sparse recording run in numpy")
    kern = _kernels.load("sim", work=n * B)  # (numba on first use)
    if kern is None:
        return _decline(why, "the compiled kernels are off or not loaded yet")
    t0 = float(sim.t)
    dt, m = float(sim.dt), int(sim.control_steps)
    if PL is None:
        PL = np.zeros((0, L.PL_SIZE))
    lim = sim.torque_limits
    lim = None if lim is None else np.broadcast_to(np.asarray(lim, dtype=float), (2,))
    substeps = int(sim.contact_substeps())
    R = _settings(kind, method, n, m, substeps, every, dt, t0, lim)
    W = wall_table(sim.arm, sim.env)
    rows = record_rows(n, every)
    shape = (rows, B, 2)
    Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
    SAT = np.zeros(shape, dtype=np.bool_)
    rec = (Q, QD, TAU, FC, SAT)
    EV = np.full(L.EV_SIZE, -1, dtype=np.int64)
    EV[L.EV_FINAL_PHASE] = phase
    integ = np.broadcast_to(np.asarray(integ, dtype=float), (B, 2))
    X = np.zeros((L.S_SIZE, B))   # (the batch loop reads the X_ rows, the time loop the S_ entries too)
    X[L.S_PHASE], X[L.S_SUBSTEPS] = phase, substeps
    X[L.X_Q1:L.X_Q2 + 1] = sim.q.reshape(B, 2).T
    X[L.X_QD1:L.X_QD2 + 1] = sim.qd.reshape(B, 2).T
    X[L.X_FC1:L.X_FC2 + 1] = -0.0  # what the loops sense without walls; with walls each step senses afresh
    X[L.X_I1:L.X_I2 + 1] = integ.T
    if perturbed:
        REF = _plan_samples(plan, 0, n + 1, m, dt, t0, bshape) if sampled else _NO_REF
        R[L.R_K0], R[L.R_K1] = 0, n + 1
        pert = sim.perturb if sim.perturbed else _NEUTRAL
        P = sim.arm.packed[None] if sim.plant is None else sim.plant
        status = kern.run_perturbed(P, model.packed, W, C, REF, PL, R, X, EV, rec, pert.kernel_tables(bshape, n, dt))
        if callback is not None and status == 0:
            callback(n, n)
    elif not batch_loop:
        REF = _plan_samples(plan, 0, n + 1, m, dt, t0, bshape) if sampled else _NO_REF
        R[L.R_K0], R[L.R_K1] = 0, n + 1
        status = kern.run(sim.arm.packed, model.packed, W, C, REF, PL, R, X, EV, rec)
        if callback is not None and status == 0:
            callback(n, n)
    else:
        if segment is None:
            segment = n + 1
            if sampled:
                segment = max(m, REF_BYTES // (B * 48) * m)
            if callback is not None:
                segment = min(segment, max(1, n // 100))
        k0, status, done = 0, 0, 0
        while k0 <= n and status == 0:
            k1 = min(n + 1, k0 + int(segment))
            REF = _plan_samples(plan, k0, k1, m, dt, t0, bshape) if sampled else _NO_REF
            R[L.R_K0], R[L.R_K1], R[L.R_TICK0] = k0, k1, -(-k0 // m)
            status, _k = kern.run_batch(sim.arm.packed, model.packed, W, C, REF, PL, R, X, EV, rec)
            k0 = k1
            if callback is not None and status == 0 and min(k1, n) > done:
                done = min(k1, n)   # (the last row, k = n, takes no step: no second report of n)
                callback(done, n)
    if status != 0:
        return _decline(why, "the run diverged: the reference raises its error")
    if rough and n > 0:
        # The substeps were chosen at the start, from the controller's force bound; if the contact force went
        # past what they resolve, the reference run (which re-chooses them at every tick) decides instead.
        flat = FC.reshape(-1, 2)
        peak = flat[np.argmax(np.einsum("ij,ij->i", flat, flat))]
        try:   # (the guard counts twice the force it is given, a margin for the next tick: give it half the peak)
            outgrown = sim.contact_substeps(0.5 * peak) > substeps
        except ValueError:
            outgrown = True
        if outgrown:
            return _decline(why, "the contact force outgrew the substeps chosen at the start")
    out_shape = (rows,) + bshape + (2,)
    events = []
    if ctrl is not None:
        names = L.PHASES[kind]
        for p in range(1, len(names)):
            if EV[p - 1] >= 0:
                events.append((t0 + (EV[p - 1] + 1) * dt, names[p]))
        caps.kernel_update(int(EV[L.EV_FINAL_PHASE]), None, False)
    if why is not None:
        why.append("perturbations or per-arm plants: each arm in the time loop" if perturbed else
                   "a batch: arms in SIMD lanes" if batch_loop else "one arm: the time loop")
    return Recorded(Q.reshape(out_shape), QD.reshape(out_shape), TAU.reshape(out_shape), FC.reshape(out_shape),
                    SAT.reshape(out_shape), int(substeps), events)


# -------------------------------------------------------------- the lab's stepper
_walls = [None, None, None]  # arm, env, table: both are frozen, kept alive here so their ids stay unique


def _walls_for(arm, env):
    """The wall table for ``(arm, env)``, or None when a wall has friction."""
    if _walls[0] is not arm or _walls[1] is not env:
        rough = env is not None and env.friction > 0.0
        _walls[:] = [arm, env, None if rough else wall_table(arm, env)]
    return _walls[2]


def stepper_ready(n: int) -> bool:
    """Whether the compiled stepper is there for ``n`` steps (it loads, or compiles, by the kernel policy)."""
    return _kernels.load("step", work=n) is not None


def advance_simulator(sim, n: int) -> int:
    """Advance a single-arm :class:`~twolink.sim.Simulator` by up to ``n`` steps in the compiled stepper.

    Runs the steps in as many kernel calls as there are phase changes and
    returns how many it ran (0 to decline); the simulator and its controller
    are left exactly as the reference loop would leave them after those steps.
    """
    kern = _kernels.load("step", work=n)
    W = None if kern is None else _stepper_walls(sim)
    if W is None:
        return 0
    ctrl = sim.controller
    if ctrl is None:
        return _run(kern, sim, W, n, (L.PASSIVE, _NO_CONSTANTS, None, 0, (0.0, 0.0)), sim.arm, None)
    caps = sim.capabilities
    spec = None if caps.kernel_spec is None else caps.kernel_spec(())
    if spec is None:
        return 0
    return _run(kern, sim, W, n, (spec.kind, spec.C, spec.PL, spec.phase, spec.integral[0]),
                sim.arm if ctrl.model is None else ctrl.model, caps.kernel_update)


def advance_held(sim, n: int, tau) -> int:
    """Advance a single-arm :class:`~twolink.sim.Simulator` by up to ``n`` steps under a held torque.

    For a controller whose ``torque`` returns the same ``tau`` (N m, shape (2,), before the
    torque limits) at every controller tick of these steps without computing anything: a
    user's law between its calls (:meth:`twolink.control.UserController.held_torque`). Each tick
    still latches the clipped torque and runs the stiffness guard's substeps, as the reference
    does; the controller sees each tick's sensed contact force through its ``sense`` method,
    if it has one (once, with the last tick's). Returns the steps run (0 to decline).
    """
    kern = _kernels.load("step", work=n)
    W = None if kern is None else _stepper_walls(sim)
    if W is None:
        return 0
    C = np.empty((1, L.HT_SIZE))
    C[0, L.HT_TAU1:L.HT_TAU2 + 1] = tau
    return _run(kern, sim, W, n, (L.HELD_TORQUE, C, None, 0, (0.0, 0.0)), sim.arm, None, sim.capabilities.sense)


def _stepper_walls(sim):
    """The wall table the stepper runs the simulator with, or None where it does not cover the simulator's
    integrator, batch, limits, walls, perturbations or push."""
    limits = sim.torque_limits
    if sim.perturbed or sim.plant is not None or sim.pushing:
        return None
    if L.METHODS.get(sim.integrator) is None or sim.q.shape != (2,) or not (limits is None or limits.shape == (2,)):
        return None
    return _walls_for(sim.arm, sim.env)


def _run(kern, sim, W, n, law, model, update, sense=None) -> int:
    """``advance`` in as many calls as there are phase changes; the state handed back through ``sim.adopt``.

    ``W`` is the wall table, ``law = (kind, C, PL, phase, integral)`` the controller's kernel row, plan and
    state. ``update(phase, integral, ticked)`` (if given) takes the controller's state after each call,
    ``sense(f_contact)`` (if given) the contact force of the last tick of each call that ticked.
    """
    kind, C, PL, phase, integ = law
    arm = sim.arm
    k, m = sim.steps_taken, sim.control_steps
    R = _stepper_settings(kind, L.METHODS[sim.integrator], m, sim.dt, sim.t0, sim.torque_limits)
    if PL is None:
        PL = _NO_PLAN
    S = np.empty(L.S_SIZE)
    S[L.X_Q1:L.X_Q2 + 1] = sim.q
    S[L.X_QD1:L.X_QD2 + 1] = sim.qd
    S[L.X_TAU1:L.X_TAU2 + 1] = sim.tau
    S[L.X_FC1:L.X_FC2 + 1] = sim.f_contact
    S[L.X_SAT1:L.X_SAT2 + 1] = sim.saturated
    S[L.S_PHASE] = phase
    S[L.X_I1:L.X_I2 + 1] = integ
    S[L.S_SUBSTEPS] = sim.substeps
    S[L.S_TICK_FC1:L.S_TICK_FC2 + 1] = 0.0
    total = 0
    while total < n:
        k0 = k + total
        left = n - total
        if next_tick(k0, m) < k0 + left:  # a controller tick comes in this call: the reference's guard runs there
            try:
                sub_tick = sim.check()
            except ValueError:
                break  # the reference raises it at that tick
        else:
            sub_tick = sim.substeps
        S[L.S_TICKED] = 0.0
        R[L.R_K0], R[L.R_SUBSTEPS] = k0, sub_tick
        R[L.R_K1] = R[L.R_N] = k0 + left   # (a chunk has no last row)
        done = kern.advance(arm.packed, model.packed, W, C, _NO_REF, PL, R, S)
        if done:
            ticked = bool(S[L.S_TICKED])
            sim.adopt(S[L.X_Q1:L.X_Q2 + 1], S[L.X_QD1:L.X_QD2 + 1], done,
                      tau=S[L.X_TAU1:L.X_TAU2 + 1] if ticked else None,
                      saturated=S[L.X_SAT1:L.X_SAT2 + 1] != 0.0 if ticked else None,
                      substeps=int(S[L.S_SUBSTEPS]) if ticked else None,
                      f_contact=S[L.X_FC1:L.X_FC2 + 1] if W.shape[0] else np.zeros(2))
            total += done
            if update is not None:
                update(int(S[L.S_PHASE]), S[L.X_I1:L.X_I2 + 1], ticked)
            if sense is not None and ticked:
                sense(S[L.S_TICK_FC1:L.S_TICK_FC2 + 1].copy())
        if S[L.S_STATUS] != L.PHASE_CHANGED:
            break
    return total


_NO_PLAN = np.zeros((1, L.PL_SIZE))
