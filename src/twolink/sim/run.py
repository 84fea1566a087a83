"""A whole run for a fixed time: :func:`simulate`, and the memory a recording may take."""

from __future__ import annotations

import os

import numpy as np

from .. import _kernels, _model
from .._validate import check_positive, check_steps
from ..arm import Arm
from ..env import Env
from ..result import Result, kept_steps, record_bytes, record_every
from . import fast as _fast
from .simulator import MAX_STEPS, Simulator

__all__ = ["simulate", "record_memory_limit", "RECORD_MEMORY_FRACTION"]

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


def simulate(arm: Arm, controller=None, q0=(0.0, 0.0), qd0=None, duration: float = 1.0, dt: float = 1e-3,
             integrator: str = "rk4", env: Env | None = None, control_dt: float | None = None,
             torque_limits=None, substeps: int | None = None, t0: float = 0.0, callback=None,
             fast: bool | None = None, record="all", perturb=None, plant=None) -> Result:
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
        Per-joint |tau| limits (N m), each >= 0; a zero limit makes that joint passive
        (``(0, 6)``: the acrobot, ``(6, 0)``: the pendubot); at least one must be > 0.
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
        reference throughout. ``Result.path`` and ``Result.path_reason`` say
        which ran and why.
    record : {"all", "final"} or int
        Which rows the Result keeps: ``"all"`` every step (default);
        ``"final"`` the final state alone; ``K`` (an integer >= 1) every K-th
        step from the start, and the final one. Every step is simulated and
        watched (events, divergence) whatever is kept; see :class:`Result`.
    perturb : Perturbations, optional
        Sensor noise and its filter, measurement delay, the motor's response and noise, and an
        external torque profile, seeded (:class:`twolink.sim.Perturbations`, per arm for a batch).
        ``Result.tau`` is then the applied motor torque. Such runs are compiled where the
        controller's law is (each arm of a batch alone in the time loop, the noise drawn in
        numpy from the seed), else they run in numpy; ``Result.path_reason`` says which.
    plant : Arm, sequence of Arm or array_like (..., 15), optional
        The simulated arm(s), one per arm of the batch, when they differ from ``arm``, which the
        controller is still handed as its model (see :class:`Simulator`).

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
                    torque_limits=torque_limits, substeps=substeps, t0=t0, fast=fast, perturb=perturb,
                    plant=plant)
    duration = check_positive("duration", duration)
    sim.check()
    n = check_steps("duration", duration, sim.dt, MAX_STEPS)
    _check_record_memory(n, every, int(np.prod(sim.q.shape[:-1])), record)
    kept = kept_steps(n, every)
    t = sim.t0 + kept * sim.dt
    caps = sim.capabilities
    why = []
    rec = None
    if fast is False:
        why.append("fast=False")
    elif caps.kinematic:
        why.append(caps.reason)
    else:
        rec = _fast.run_simulator(sim, n, every, callback=callback, why=why)
    path = "compiled" if rec is not None else "reference"
    if rec is None:
        rec = sim.record(n, every, callback)
    Q, QD, TAU, FC, SAT = rec.q, rec.qd, rec.tau, rec.f_contact, rec.saturated
    fast_arm = None if fast is False else _kernels.load("arm", work=Q.size // 2)
    ee, ee_vel = fast_arm.ee_state(arm.packed, Q, QD) if fast_arm else _model.ee_state(arm.params, Q, QD)
    info = controller.describe() if controller is not None else {}
    return Result(t=t, q=Q, qd=QD, tau=TAU, ee=ee, ee_vel=ee_vel, f_contact=FC, saturated=SAT, arm=arm,
                  dt=sim.dt, control_dt=sim.control_dt, integrator=sim.integrator, substeps=rec.substeps,
                  kinematic=caps.kinematic, events=list(rec.events), info=info,
                  record={1: "all", 0: "final"}.get(every, every), steps=None if every == 1 else n,
                  path=path, path_reason=why[0] if why else "")
