"""Run a sweep in chunks: in this process, in local processes, or on a Dask cluster.

A sweep (every (k, b) pair times every arm, load and start point) is split
into chunks; each chunk is one call of a module-level function that runs the
compiled kernel on its slice of the batch. The executor only decides where
the calls run. Results come back in chunk order, so the assembled map does
not depend on how the work was split or scheduled. The spring gain sweep,
:func:`twolink.sweep.spring_sweep`, is built on :func:`run_chunks`.

Dask is optional (``pip install twolink[dask]``) and imported only when an
address is given.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Sequence

from ._validate import check_int
from .errors import one_line

__all__ = ["chunk_slices", "default_chunk_size", "run_chunks"]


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
    """Items per chunk so that each worker gets about ``per_worker`` chunks (load balance, progress).

    Parameters
    ----------
    n : int
        Number of items.
    workers : int
        Number of workers (1 for this process or a Dask cluster of unknown size).
    per_worker : int
        Chunks per worker.
    """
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
        For ``workers < 1``; for ``dask`` when Dask is not installed (the
        message gives the install command), the address is malformed, or
        the scheduler cannot be reached within 10 s.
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


def _run_dask(func, chunks, dask, callback, timeout=10.0):
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ValueError("dask needs the Dask distributed package: pip install 'twolink[dask]'") from None
    own = not isinstance(dask, Client)
    if own:
        if not isinstance(dask, str) or not dask.strip():
            raise ValueError(f"dask must be a scheduler address such as 'tcp://127.0.0.1:8786', got {dask!r}")
        try:
            client = Client(dask, timeout=f"{timeout:g}s")
        except (OSError, ValueError, TypeError) as exc:  # refused / timed out, or a malformed address
            raise ValueError(f"cannot connect to the Dask scheduler at {dask!r}: {one_line(exc)}") from None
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
