"""Virtual-spring gain sweeps: many spring runs in chunks, summarised per run.

:func:`spring_sweep` runs the spring task (:mod:`twolink.spring`: its setup
and the metrics of :class:`~twolink.spring.SpringMeter`) for many (k, b)
pairs without storing trajectories: the pairs are split into chunks, each
chunk runs the compiled kernel (``twolink._kernels.sweep``, the compiled twin
of the meter) or, as the reference and fallback, a lockstep numpy
:class:`~twolink.sim.Simulator` batch feeding a :class:`SpringMeter`, and
:func:`twolink.parallel.run_chunks` decides where the chunks run (this
process, local processes or a Dask cluster). The result does not depend on
the split. The spring task's names (``SpringMeter``, ``spring_metrics``,
``spring_setup``, ...) are importable from here too.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .spring import (
    METRICS,
    MIN_BAND,
    SPRING_BAND,
    SpringMeter,
    release_direction,
    release_mass,
    settle_band,
    spring_metrics,
    spring_setup,
)

__all__ = ["MAX_RUNS", "MAX_ARM_STEPS", "check_sweep_size",
           "METRICS", "SPRING_BAND", "MIN_BAND", "SpringMeter", "settle_band", "release_direction",
           "spring_metrics", "spring_setup", "spring_sweep", "release_mass"]

_BLOCK = 256        # arms per compiled call inside a chunk: their state stays in L1/L2 over the run
_MAX_STEPS = 50_000_000
MAX_RUNS = 1_000_000              # spring_sweep() refuses more (k, b) pairs (about 200 bytes of results each) ...
MAX_ARM_STEPS = 20_000_000_000    # ... or more simulated arm-steps in all (about an hour on one core compiled)


def check_sweep_size(runs: int, duration: float, dt: float) -> None:
    """Refuse a sweep of more than :data:`MAX_RUNS` pairs or :data:`MAX_ARM_STEPS` arm-steps, before any work.

    Raises
    ------
    ValueError
        Saying the size and the cap.
    """
    if runs > MAX_RUNS:
        raise ValueError(f"the sweep has {runs:.4g} (k, b) pairs, more than the cap of {MAX_RUNS:.0e}; "
                         "use fewer grid points")
    try:
        ratio = float(duration) / float(dt)
    except (TypeError, ValueError, ZeroDivisionError):
        return   # duration and dt are checked (with their own messages) next
    if not (math.isfinite(ratio) and ratio <= _MAX_STEPS):
        return   # refused (saying the steps and their cap) next
    steps = max(1, int(round(ratio)))
    if runs * steps > MAX_ARM_STEPS:
        raise ValueError(f"the sweep is {runs} runs x {steps} steps = {runs * steps:.3g} arm-steps, more than the "
                         f"cap of {MAX_ARM_STEPS:.0e}; use fewer grid points or a shorter duration")


def spring_sweep(arm, k, b, rest, start, *, duration: float = 3.0, dt: float = 1e-3, integrator: str = "rk4",
                 control_dt: float | None = None, torque_limits=None, elbow: str = "down",
                 gravity_compensation: bool = True, model=None, workers: int = 1, dask=None,
                 chunk_size: int | None = None, callback=None, fast: bool | None = None) -> dict:
    """Spring runs for many (k, b) pairs, summarised per run, in chunks.

    Each run is ``simulate(arm, Impedance(k, b, rest), q0)`` with ``q0`` the IK
    of ``start`` (as ``twolink simulate spring`` runs it), but only the
    metrics of :class:`SpringMeter` are kept. The pairs are split into
    chunks of ``chunk_size`` runs and handed to
    :func:`twolink.parallel.run_chunks`; each chunk runs the compiled kernel
    in blocks of 256 arms, or the numpy lockstep reference (``fast=False``,
    numba missing, ``TWOLINK_JIT=0``, or ``integrator="dop853"``). The
    result does not depend on the split or on where the chunks run.

    Parameters
    ----------
    arm : Arm
    k, b : array_like
        Stiffness (N/m) and damping (N s/m), >= 0. They broadcast against
        each other: equal shapes give pairs, ``k[np.newaxis, :]`` and
        ``b[:, np.newaxis]`` a (Nb, Nk) grid.
    rest, start : array_like, shape (2,)
        Rest and release points (m).
    duration, dt : float
        Simulated time per run and physics step (s), > 0.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
    control_dt : float, optional
        Controller period (s), a multiple of ``dt``; default ``dt``.
    torque_limits : array_like, shape (2,), optional
        Per-joint motor torque limits (N m).
    elbow : {"down", "up"}
        IK branch at the start.
    gravity_compensation : bool
    model : Arm, optional
        The controller's model of the arm.
    workers : int
        Local worker processes, >= 1 (see :func:`twolink.parallel.run_chunks`).
    dask : str or distributed.Client, optional
        Scheduler address or client; the chunks then run on that cluster.
    chunk_size : int, optional
        Runs per chunk, >= 1; default :func:`twolink.parallel.default_chunk_size`.
    callback : callable, optional
        ``callback(done, total, runs)`` as each chunk finishes (``runs``: its
        number of runs), in completion order; feed a progress bar from it.
    fast : bool, optional
        ``False`` forces the numpy reference.

    Returns
    -------
    dict
        ``settle_time``, ``overshoot``, ``peak_torque``, ``final_error``,
        ``max_error`` (see the module docstring), each of the broadcast shape
        S of ``k`` and ``b``; ``final_q``, ``final_qd`` (S + (2,), rad,
        rad/s); ``k``, ``b`` (S); ``band`` (m), ``q0`` (2,), ``steps``,
        ``dt``, ``duration`` (s), ``substeps``, ``chunks``.

    Raises
    ------
    ValueError
        For bad parameters, checked once for the whole sweep before any
        chunk runs (including the stiffness guard for the stiffest pair).
    SimulationError
        If a run diverges; the message names its (k, b).

    Examples
    --------
    >>> import numpy as np
    >>> from twolink import Arm
    >>> from twolink.sweep import spring_sweep
    >>> res = spring_sweep(Arm(1.0, 0.7, 1.0, 1.0), k=np.array([[100.0, 400.0]]),
    ...                    b=np.array([[5.0], [20.0]]), rest=(0.9, 0.4), start=(1.2, 0.0), duration=0.5)
    >>> res["overshoot"].shape
    (2, 2)
    """
    from . import _kernels, sim
    from ._validate import check_int, check_positive, check_steps
    from .parallel import chunk_slices, default_chunk_size, run_chunks

    k = np.asarray(k, dtype=float)
    b = np.asarray(b, dtype=float)
    try:
        shape = np.broadcast_shapes(k.shape, b.shape)
    except ValueError:
        raise ValueError(f"k and b must broadcast against each other, got shapes {k.shape} and {b.shape}") from None
    check_sweep_size(math.prod(shape), duration, dt)   # before the pairs are made
    kb, bb = np.broadcast_arrays(k, b)
    k_flat = np.ascontiguousarray(kb.ravel())
    b_flat = np.ascontiguousarray(bb.ravel())
    n_runs = k_flat.size
    if n_runs == 0:
        raise ValueError(f"k and b must hold at least one (k, b) pair, got shape {shape}")
    workers = check_int("workers", workers, 1)
    if chunk_size is not None:
        chunk_size = check_int("chunk_size", chunk_size, 1)
    # Validate everything once on the whole sweep, as simulate() would, so that
    # every chunk runs with settings already accepted.
    ctrl, q0 = spring_setup(arm, k_flat, b_flat, rest, start, elbow, gravity_compensation, model)
    whole = sim.Simulator(arm, ctrl, np.broadcast_to(q0, (n_runs, 2)), dt=dt, integrator=integrator,
                          control_dt=control_dt, torque_limits=torque_limits)
    substeps = whole.check()
    steps = check_steps("duration", check_positive("duration", duration), whole.dt, _MAX_STEPS)
    if fast is None and whole.integrator in ("rk4", "semi-implicit-euler") and not _kernels.wanted(
            "sweep", n_runs * steps):
        fast = False   # decided once for the whole sweep: one chunk is too small to judge
    settings = dict(arm=arm, rest=tuple(np.asarray(rest, dtype=float)), start=tuple(np.asarray(start, dtype=float)),
                    q0=tuple(q0), steps=steps, dt=whole.dt, control_steps=int(round(whole.control_dt / whole.dt)),
                    integrator=whole.integrator, substeps=int(substeps),
                    torque_limits=None if whole.torque_limits is None else tuple(np.broadcast_to(
                        np.asarray(whole.torque_limits, dtype=float), (2,))),
                    gravity_compensation=bool(gravity_compensation), model=model, fast=fast)
    if chunk_size is None:
        chunk_size = default_chunk_size(n_runs, 1 if dask is not None else workers)
    slices = chunk_slices(n_runs, chunk_size)
    chunks = [(k_flat[s], b_flat[s]) for s in slices]
    def user_cb(done, total, part):
        callback(done, total, len(part[0]))

    parts = run_chunks(functools.partial(_spring_chunk, **settings), chunks, workers=workers, dask=dask,
                       callback=None if callback is None else user_cb)
    metrics = np.concatenate([p[0] for p in parts], axis=0)
    state = np.concatenate([p[1] for p in parts], axis=0)
    for s, (_m, _s, failure) in zip(slices, parts):
        if failure is not None:
            i, t_fail = failure
            if i >= 0:
                which = f"k = {k_flat[s][i]:g} N/m, b = {b_flat[s][i]:g} N s/m"
            else:
                which = (f"one of k in [{k_flat[s].min():g}, {k_flat[s].max():g}] N/m, b in "
                         f"[{b_flat[s].min():g}, {b_flat[s].max():g}] N s/m")
            raise sim.SimulationError(
                f"the spring run with {which} diverged at t = {t_fail:.6g} s (joint rates beyond "
                f"{sim.QD_LIMIT:g} rad/s or not finite) with dt = {whole.dt:g} s and integrator "
                f"{whole.integrator!r}; lower dt or the gains", t=t_fail)
    out = {name: metrics[:, i].reshape(shape) for i, name in enumerate(METRICS)}
    out.update(final_q=state[:, :2].reshape(shape + (2,)), final_qd=state[:, 2:].reshape(shape + (2,)),
               k=kb.copy(), b=bb.copy(), band=settle_band(rest, start), q0=np.asarray(q0, dtype=float),
               steps=steps, dt=whole.dt, duration=steps * whole.dt, substeps=int(substeps), chunks=len(slices))
    return out


def _spring_chunk(chunk, arm, rest, start, q0, steps, dt, control_steps, integrator, substeps, torque_limits,
                  gravity_compensation, model, fast):
    """One chunk of :func:`spring_sweep` (module level, so that it pickles).

    Returns ``(metrics (m, 5), state (m, 4), failure)`` with ``failure`` None
    or ``(index in the chunk or -1, time in s)`` of the first diverged run.
    """
    from . import _kernels
    from .control import Impedance
    from .parallel import chunk_slices

    k, b = chunk
    m = len(k)
    ctrl = Impedance(k, b, rest, gravity_compensation=gravity_compensation, model=model)
    metrics = np.empty((m, len(METRICS)))
    state = np.empty((m, 4))
    kern = None
    if fast is not False and integrator in ("rk4", "semi-implicit-euler"):
        kern = _kernels.load("sweep")   # (spring_sweep decided for the whole sweep)
    if kern is None:
        metrics, state, failure = _numpy_block(arm, ctrl, m, q0, rest, start, steps, dt, control_steps,
                                               integrator, substeps, torque_limits)
        if failure is not None:
            failure = _first_diverged(arm, k, b, gravity_compensation, model, q0, rest, start, dt, control_steps,
                                      integrator, substeps, torque_limits, failure[1])
        return metrics, state, failure
    from ._kernels import layout as L
    from .guard import QD_LIMIT

    # The controller's own kernel rows (the kernel's ticks run its spring pass).
    C = np.ascontiguousarray(ctrl.kernel_spec((m,)).C)
    # Fresh writable arrays: a read-only input would compile (and cache) a second signature.
    P = np.array(arm.packed, dtype=float)
    PM = np.array((model if model is not None else arm).packed, dtype=float)
    lim = (np.inf, np.inf) if torque_limits is None else np.broadcast_to(np.asarray(torque_limits, dtype=float), (2,))
    R = np.zeros(L.R_SIZE)
    R[L.R_METHOD], R[L.R_N], R[L.R_M], R[L.R_SUBSTEPS] = L.METHODS[integrator], steps, control_steps, substeps
    R[L.R_DT], R[L.R_QD_LIMIT], R[L.R_LIM1], R[L.R_LIM2] = dt, QD_LIMIT, lim[0], lim[1]
    G = np.zeros(L.SG_SIZE)
    G[L.SG_RX:L.SG_RY + 1] = rest
    G[L.SG_UX:L.SG_UY + 1] = release_direction(rest, start)
    G[L.SG_BAND] = settle_band(rest, start)
    q0s = np.broadcast_to(np.asarray(q0, dtype=float), (m, 2))
    for s in chunk_slices(m, _BLOCK):
        X = np.zeros((L.X_SIZE, s.stop - s.start))   # (the start rate is zero)
        X[L.X_Q1:L.X_Q2 + 1] = q0s[s].T
        status, i, row = kern.spring_metrics(P, PM, C[s], R, G, X, metrics[s])
        state[s] = X[L.X_Q1:L.X_QD2 + 1].T
        if status == 1:
            return metrics, state, (s.start + i, row * dt)
    return metrics, state, None


def _first_diverged(arm, k, b, gravity_compensation, model, q0, rest, start, dt, control_steps, integrator,
                    substeps, torque_limits, t_fail):
    """Index of the first run of ``k, b`` that diverges at ``t_fail`` in the numpy reference, by bisection.

    The lockstep batch only says that some run diverged; the halves are rerun
    up to ``t_fail`` (the earlier half first, as the kernel reports the lowest
    index), so this costs about twice the failed run. Returns ``(index, t)``.
    """
    from .control import Impedance

    steps = max(1, int(round(t_fail / dt)))
    lo, hi = 0, len(k)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        ctrl = Impedance(k[lo:mid], b[lo:mid], rest, gravity_compensation=gravity_compensation, model=model)
        failure = _numpy_block(arm, ctrl, mid - lo, q0, rest, start, steps, dt, control_steps, integrator,
                               substeps, torque_limits)[2]
        if failure is not None:
            hi, t_fail = mid, failure[1]
        else:
            lo = mid
    return lo, t_fail


def _numpy_block(arm, ctrl, m, q0, rest, start, steps, dt, control_steps, integrator, substeps, torque_limits):
    """The reference: one lockstep :class:`~twolink.sim.Simulator` batch feeding a :class:`SpringMeter`.

    Its rows are those of :meth:`twolink.sim.Simulator.rows`, the ones :func:`twolink.simulate`
    records (the last one taking no step), buffered a few hundred at a time between meter updates.
    """
    from . import _model, sim

    q0s = np.broadcast_to(np.asarray(q0, dtype=float), (m, 2))
    stepper = sim.Simulator(arm, ctrl, q0s, dt=dt, integrator=integrator, control_dt=control_steps * dt,
                            torque_limits=torque_limits, substeps=substeps)
    meter = SpringMeter(rest, start, (m,))
    p = arm.params
    rows = max(1, min(256, (1 << 20) // (4 * m)))
    ee_buf = np.empty((rows, m, 2))
    tau_buf = np.empty((rows, m, 2))
    j = 0
    try:
        for q, _qd, _fc, tau, _sat in stepper.rows(steps):   # the rows simulate() records, one at a time
            ee_buf[j] = _model.fk(p, q)
            tau_buf[j] = tau
            j += 1
            if j == rows:
                meter.update(ee_buf, tau_buf)
                j = 0
    except sim.SimulationError as exc:
        return np.full((m, len(METRICS)), np.nan), np.full((m, 4), np.nan), (-1, float(exc.t))
    meter.update(ee_buf[:j], tau_buf[:j])
    res = meter.result(np.arange(steps + 1) * dt)
    metrics = np.stack([res[name] for name in METRICS], axis=-1)
    return metrics, np.concatenate([stepper.q, stepper.qd], axis=-1), None
