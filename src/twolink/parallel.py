"""Run a sweep in chunks: in this process, in local processes, or on a Dask cluster.

A sweep (every (k, b) pair times every arm, load and start point) is split
into chunks; each chunk is one call of a module-level function that runs the
compiled kernel on its slice of the batch. The executor only decides where
the calls run. Results come back in chunk order, so the assembled map does
not depend on how the work was split or scheduled.

Dask is optional (``pip install twolink[dask]``) and imported only when an
address is given.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from ._validate import check_int

__all__ = ["chunk_slices", "run_chunks"]


def chunk_slices(n: int, size: int) -> list[slice]:
    """Split ``range(n)`` into consecutive slices of at most ``size`` items.

    Parameters
    ----------
    n : int
        Number of items, >= 0.
    size : int
        Items per chunk, >= 1.

    Returns
    -------
    list of slice
        ``ceil(n / size)`` slices covering ``0 .. n`` in order.

    Examples
    --------
    >>> chunk_slices(5, 2)
    [slice(0, 2, None), slice(2, 4, None), slice(4, 5, None)]
    """
    n = check_int("n", n, 0)
    size = check_int("chunk size", size, 1)
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def default_chunk_size(n: int, workers: int, per_worker: int = 4) -> int:
    """A chunk size that gives each worker about ``per_worker`` chunks (for load balance and progress)."""
    return max(1, math.ceil(n / max(1, workers * per_worker)))


def run_chunks(func: Callable[[Any], Any], chunks: Sequence, workers: int = 1, dask=None,
               callback: Callable[[int, int, Any], None] | None = None) -> list:
    """Call ``func(chunk)`` for every chunk and return the results in chunk order.

    Parameters
    ----------
    func : callable
        Picklable (a module-level function or a ``functools.partial`` of
        one) when ``workers > 1`` or ``dask`` is given.
    chunks : sequence
        One argument per call (e.g. a tuple of arrays).
    workers : int
        Local worker processes, >= 1; 1 runs in this process.
    dask : str or distributed.Client, optional
        Address of a Dask scheduler (``"tcp://host:8786"``) or a connected
        client; the chunks are then submitted to the cluster and ``workers``
        is ignored.
    callback : callable, optional
        ``callback(done, total, result)`` after each chunk finishes, in
        completion order (feed a progress bar from it).

    Returns
    -------
    list
        ``[func(c) for c in chunks]``, in the order of ``chunks``.

    Raises
    ------
    ValueError
        For ``workers < 1``, or a Dask address when Dask is not installed
        (the message gives the install command).
    """
    workers = check_int("workers", workers, 1)
    chunks = list(chunks)
    total = len(chunks)
    results: list = [None] * total
    if dask is not None:
        return _run_dask(func, chunks, dask, callback)
    if workers == 1 or total <= 1:
        for i, c in enumerate(chunks):
            results[i] = func(c)
            if callback is not None:
                callback(i + 1, total, results[i])
        return results
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # "spawn" avoids forking a process that may hold numba/LLVM or threads;
    # the compiled kernels load from numba's on-disk cache in each worker.
    with ProcessPoolExecutor(max_workers=min(workers, total), mp_context=mp.get_context("spawn")) as pool:
        futures = {pool.submit(func, c): i for i, c in enumerate(chunks)}
        for done, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            results[i] = fut.result()
            if callback is not None:
                callback(done, total, results[i])
    return results


def _run_dask(func, chunks, dask, callback):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ValueError("--dask needs Dask distributed: pip install 'twolink[dask]'") from None
    own = not isinstance(dask, Client)
    if own:
        if not isinstance(dask, str) or not dask.strip():
            raise ValueError(f"dask must be a scheduler address such as 'tcp://127.0.0.1:8786', got {dask!r}")
        try:
            client = Client(dask, timeout="10s")
        except OSError as exc:
            raise ValueError(f"cannot connect to the Dask scheduler at {dask!r}: {exc}") from None
    else:
        client = dask
    try:
        total = len(chunks)
        results: list = [None] * total
        # pure=False: chunks are independent tasks even if two happen to be equal.
        futures = client.map(func, chunks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for done, fut in enumerate(as_completed(futures), 1):
            i = index[fut.key]
            results[i] = fut.result()
            if callback is not None:
                callback(done, total, results[i])
        return results
    finally:
        if own:
            client.close()


# ------------------------------------------------------------ spring sweep
SWEEP_METRICS = ("settle_time", "final_error", "max_error", "max_torque")
_BLOCK = 256  # arms per compiled call inside a chunk (cache blocking)


def spring_sweep(arm, k, b, rest, q0, qd0=None, duration: float = 5.0, dt: float = 1e-3, tol: float = 0.01,
                 model=None, gravity_compensation: bool = True, torque_limits=None, *, workers: int = 1,
                 dask=None, chunk_size: int | None = None, callback=None, fast: bool | None = None) -> dict:
    """Impedance (virtual spring) runs for many ``(k, b)`` pairs, summarised per run.

    Each run is :func:`twolink.simulate` with ``Impedance(k, b, rest)`` from
    ``q0`` for ``duration`` (RK4, one controller update per ``dt``), but only
    the summary numbers are kept, so a sweep of 1e4 runs needs no
    trajectory memory. The runs are split into chunks and handed to
    :func:`run_chunks`; the result does not depend on the split.

    Parameters
    ----------
    arm : Arm
    k, b : array_like, shape (N,)
        Stiffness (N/m) and damping (N s/m) of each run, >= 0.
    rest : array_like, shape (2,)
        Spring rest point (m).
    q0, qd0 : array_like, shape (2,) or (N, 2)
        Start state (rad, rad/s); ``qd0`` defaults to rest.
    duration, dt : float
        Simulated time and step (s).
    tol : float
        Radius of the settling band around ``rest`` (m), > 0.
    model, gravity_compensation, torque_limits
        As for :class:`~twolink.control.Impedance` and :func:`twolink.simulate`.
    workers, dask, callback
        See :func:`run_chunks`; ``callback(done, total, result)`` per chunk.
    chunk_size : int, optional
        Runs per chunk; default about four chunks per worker.
    fast : bool, optional
        ``False`` runs the numpy reference (:func:`twolink.simulate`) per chunk.

    Returns
    -------
    dict of ndarray, shape (N,)
        ``settle_time`` (s from the start, nan if the end effector has not
        stayed within ``tol`` of ``rest`` by the end), ``final_error`` and
        ``max_error`` (m, distance to ``rest``), ``max_torque`` (N m, largest
        joint torque component).

    Raises
    ------
    ValueError
        For bad parameters (checked once, before any chunk runs) or a
        diverged run.
    """
    import functools

    import numpy as np

    from . import sim
    from ._validate import check_positive
    from .control import Impedance

    k = np.atleast_1d(np.asarray(k, dtype=float))
    b = np.atleast_1d(np.asarray(b, dtype=float))
    if k.ndim != 1 or b.shape != k.shape:
        raise ValueError(f"k and b must be 1-D arrays of the same length, got shapes {k.shape} and {b.shape}")
    n = k.size
    tol = check_positive("tol", tol)
    q0 = np.broadcast_to(np.asarray(q0, dtype=float), (n, 2)) if np.ndim(q0) == 1 else np.asarray(q0, float)
    qd0 = np.zeros((n, 2)) if qd0 is None else np.broadcast_to(np.asarray(qd0, dtype=float), (n, 2))
    if q0.shape != (n, 2):
        raise ValueError(f"q0 must have shape (2,) or ({n}, 2), got {q0.shape}")
    # Validate everything once on the whole sweep, exactly as simulate() would,
    # so that every chunk runs with the same (already accepted) settings.
    ctrl = Impedance(k=k, b=b, rest=rest, model=model, gravity_compensation=gravity_compensation)
    whole = sim.Simulator(arm, ctrl, q0, qd0, dt=dt, torque_limits=torque_limits)
    substeps = whole.check()
    steps = max(1, int(round(check_positive("duration", duration) / whole.dt)))
    settings = dict(arm=arm, rest=tuple(np.asarray(rest, dtype=float)), n_steps=steps, dt=whole.dt, tol=tol,
                    model=model, gravity_compensation=bool(gravity_compensation),
                    torque_limits=None if whole.torque_limits is None else tuple(whole.torque_limits),
                    substeps=substeps, fast=fast)
    if chunk_size is None:
        chunk_size = default_chunk_size(n, 1 if dask is not None else workers)
    slices = chunk_slices(n, chunk_size)
    chunks = [(k[s], b[s], np.ascontiguousarray(q0[s]), np.ascontiguousarray(qd0[s])) for s in slices]
    parts = run_chunks(functools.partial(_spring_chunk, **settings), chunks, workers=workers, dask=dask,
                       callback=callback)
    out = np.concatenate(parts, axis=0) if parts else np.zeros((0, 4))
    if np.any(np.isnan(out[:, 1])):
        first = int(np.argmax(np.isnan(out[:, 1])))
        raise ValueError(f"the spring run with k = {k[first]:g} N/m, b = {b[first]:g} N s/m diverged; "
                         "lower the gains or dt")
    return {name: out[:, i].copy() for i, name in enumerate(SWEEP_METRICS)}


def _spring_chunk(chunk, arm, rest, n_steps, dt, tol, model, gravity_compensation, torque_limits, substeps,
                  fast):
    """One chunk of :func:`spring_sweep`: an (m, 4) array of metrics (module level, so it pickles)."""
    import numpy as np

    from . import _kernels
    from .control import Impedance

    k, b, q0, qd0 = chunk
    kern = None if fast is False else _kernels.load("sim")
    ctrl = Impedance(k=k, b=b, rest=rest, model=model, gravity_compensation=gravity_compensation)
    if kern is not None:
        C = kern._impedance_constants(ctrl, len(k), (len(k),))
        lim = np.full(2, np.inf) if torque_limits is None else np.array(torque_limits, dtype=float)
        out = np.empty((len(k), 4))
        pm = (model if model is not None else arm)._pa
        from . import sim

        status = 0
        # Blocks of arms small enough that their state stays in L1/L2 over the whole run.
        for s in chunk_slices(len(k), _BLOCK):
            status = max(status, kern.impedance_metrics_simd(arm._pa, pm, C[s], q0[s], qd0[s], n_steps, dt, 1,
                                                             substeps, lim, tol, float(sim._QD_LIMIT), out[s]))
        if status == 2:  # an angle beyond the polynomial sincos' range: the scalar kernel handles it
            status = kern.impedance_metrics(arm._pa, pm, C, q0, qd0, n_steps, dt, 1, substeps, kern.RK4, lim,
                                            tol, float(sim._QD_LIMIT), out)
        if status != 0:
            if status == 1:
                # Which run diverged: rerun one by one so the others still report.
                for i in range(len(k)):
                    one = np.empty((1, 4))
                    kern.impedance_metrics(arm._pa, pm, C[i:i + 1], q0[i:i + 1], qd0[i:i + 1], n_steps, dt, 1,
                                           substeps, kern.RK4, lim, tol, float(sim._QD_LIMIT), one)
                    out[i] = one[0]
        return out
    from . import sim

    try:
        res = sim.simulate(arm, ctrl, q0=q0, qd0=qd0, duration=n_steps * dt, dt=dt, torque_limits=torque_limits,
                           substeps=substeps, fast=False)
    except sim.SimulationError:
        return np.full((len(k), 4), np.nan)
    err = np.linalg.norm(res.ee - np.asarray(rest), axis=-1)
    return np.stack([res.settle_time(rest, tol), err[-1], np.max(err[1:], axis=0),
                     np.max(np.abs(res.tau), axis=(0, 2))], axis=-1)
