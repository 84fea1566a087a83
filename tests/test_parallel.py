"""Chunked sweeps: the map must not depend on how the work is split or where it runs."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from twolink import Arm
from twolink.parallel import SWEEP_METRICS, chunk_slices, run_chunks, spring_sweep

ARM = Arm(1.0, 0.8, 1.2, 0.9)
REST = (1.0, 0.6)


def _pairs(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(30.0, 400.0, n), rng.uniform(1.0, 40.0, n)


def _square(x, offset=0):
    return x * x + offset


def test_chunk_slices_cover_the_range_in_order():
    s = chunk_slices(10, 3)
    assert [(x.start, x.stop) for x in s] == [(0, 3), (3, 6), (6, 9), (9, 10)]
    assert chunk_slices(0, 5) == []
    with pytest.raises(ValueError, match=r"chunk size must be an integer in \[1, inf\), got 0"):
        chunk_slices(10, 0)


def test_run_chunks_keeps_chunk_order_and_reports_progress():
    seen = []
    out = run_chunks(functools.partial(_square, offset=1), [3, 1, 2], callback=lambda d, t, r: seen.append((d, t, r)))
    assert out == [10, 2, 5]
    assert seen == [(1, 3, 10), (2, 3, 2), (3, 3, 5)]
    with pytest.raises(ValueError, match=r"workers must be an integer in \[1, inf\), got 0"):
        run_chunks(_square, [1], workers=0)


def test_sweep_matches_the_numpy_simulation():
    # Independent of the compiled kernel: the numpy simulate() of the same runs.
    k, b = _pairs(5)
    fast = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.6, tol=0.02)
    ref = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.6, tol=0.02, fast=False)
    for name in SWEEP_METRICS:
        np.testing.assert_allclose(fast[name], ref[name], rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=name)
    assert np.any(np.isfinite(ref["settle_time"]))


def test_sweep_settle_time_of_a_spring_that_starts_at_rest_is_zero():
    # Started exactly at the rest point with gravity compensated, nothing moves.
    q_rest = ARM.ik(REST)
    out = spring_sweep(ARM, [100.0], [10.0], REST, q0=q_rest, duration=0.2, tol=1e-6)
    assert out["settle_time"][0] == 0.0
    assert out["max_error"][0] < 1e-9


def test_chunked_single_process_equals_one_batch():
    k, b = _pairs(37, seed=1)
    q0 = np.random.default_rng(2).uniform(-1.0, 1.0, (37, 2)) + (0.3, 0.5)
    whole = spring_sweep(ARM, k, b, REST, q0=q0, duration=0.3, chunk_size=37)
    for size in (1, 5, 16):
        part = spring_sweep(ARM, k, b, REST, q0=q0, duration=0.3, chunk_size=size)
        for name in SWEEP_METRICS:
            np.testing.assert_array_equal(part[name], whole[name], err_msg=f"{name}, chunk {size}")


def test_local_processes_equal_one_batch():
    k, b = _pairs(12, seed=3)
    whole = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.3)
    seen = []
    multi = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.3, workers=2, chunk_size=4,
                         callback=lambda d, t, r: seen.append((d, t)))
    assert sorted(seen) == [(1, 3), (2, 3), (3, 3)]
    for name in SWEEP_METRICS:
        np.testing.assert_array_equal(multi[name], whole[name], err_msg=name)


def test_dask_cluster_equals_one_batch():
    distributed = pytest.importorskip("distributed")
    k, b = _pairs(10, seed=4)
    whole = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.3)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        # Through the scheduler address, as `twolink sweep --dask ADDRESS` does.
        out = spring_sweep(ARM, k, b, REST, q0=(0.3, 0.5), duration=0.3, dask=cluster.scheduler_address,
                           chunk_size=3)
    for name in SWEEP_METRICS:
        np.testing.assert_array_equal(out[name], whole[name], err_msg=name)


def test_bad_sweep_input():
    with pytest.raises(ValueError, match="k and b must be 1-D arrays of the same length"):
        spring_sweep(ARM, [1.0, 2.0], [1.0], REST, q0=(0.3, 0.5))
    with pytest.raises(ValueError, match=r"tol must be in \(0, inf\), got 0"):
        spring_sweep(ARM, [1.0], [1.0], REST, q0=(0.3, 0.5), tol=0.0)
    with pytest.raises(ValueError, match="dask must be a scheduler address"):
        spring_sweep(ARM, [1.0], [1.0], REST, q0=(0.3, 0.5), duration=0.01, dask="")
