"""Chunked sweeps: the map must not depend on how the work is split or where it runs."""

from __future__ import annotations

import functools
import json
import sys

import numpy as np
import pytest

from twolink import Arm
from twolink.cli import main
from twolink.parallel import chunk_slices, default_chunk_size, run_chunks
from twolink.sweep import METRICS, spring_sweep

ARM = Arm(1.0, 0.8, 1.2, 0.9)
REST, START = (1.0, 0.6), (1.4, 0.1)
FIELDS = METRICS + ("final_q", "final_qd")


def _pairs(n, seed=0):
    rng = np.random.default_rng(seed)
    k, b = rng.uniform(30.0, 400.0, n), rng.uniform(1.0, 40.0, n)
    b[::5] = 0.0  # undamped runs are the most sensitive to any difference in rounding
    return k, b


def _square(x, offset=0):
    return x * x + offset


def _assert_same_map(a, b, label, names=FIELDS):
    from twolink import _kernels

    for name in names:
        if _kernels.load("sweep") is not None:
            # The compiled kernel computes every arm the same way whatever its block: bit for bit.
            np.testing.assert_array_equal(a[name], b[name], err_msg=f"{name}, {label}")
        else:
            # The numpy reference (TWOLINK_JIT=0) rounds a little differently for other batch sizes.
            np.testing.assert_allclose(a[name], b[name], rtol=1e-12, atol=1e-15, equal_nan=True,
                                       err_msg=f"{name}, {label}")


def test_chunk_slices_cover_the_range_in_order():
    s = chunk_slices(10, 3)
    assert [(x.start, x.stop) for x in s] == [(0, 3), (3, 6), (6, 9), (9, 10)]
    assert chunk_slices(0, 5) == []
    with pytest.raises(ValueError, match=r"chunk size must be an integer in \[1, inf\), got 0"):
        chunk_slices(10, 0)
    assert default_chunk_size(100, 2) == 13 and default_chunk_size(3, 4) == 1


def test_run_chunks_keeps_chunk_order_and_reports_progress():
    seen = []
    out = run_chunks(functools.partial(_square, offset=1), [3, 1, 2], callback=lambda d, t, r: seen.append((d, t, r)))
    assert out == [10, 2, 5]
    assert seen == [(1, 3, 10), (2, 3, 2), (3, 3, 5)]
    with pytest.raises(ValueError, match=r"workers must be an integer in \[1, inf\), got 0"):
        run_chunks(_square, [1], workers=0)


def test_run_chunks_dask_errors_are_one_line_value_errors(monkeypatch):
    pytest.importorskip("distributed")
    with pytest.raises(ValueError, match="dask must be a scheduler address"):
        run_chunks(_square, [1], dask="")
    with pytest.raises(ValueError, match="cannot connect to the Dask scheduler at 'no-port-here': missing port"):
        run_chunks(_square, [1], dask="no-port-here")
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(ValueError, match=r"pip install 'twolink\[dask\]'"):
        run_chunks(_square, [1], dask="tcp://127.0.0.1:8786")


def test_chunked_single_process_equals_one_batch():
    k, b = _pairs(37, seed=1)
    whole = spring_sweep(ARM, k, b, REST, START, duration=0.3, chunk_size=37)
    assert whole["chunks"] == 1
    for size in (1, 5, 16):
        seen = []
        part = spring_sweep(ARM, k, b, REST, START, duration=0.3, chunk_size=size,
                            callback=lambda d, t, n, seen=seen: seen.append(n))
        assert part["chunks"] == len(seen) == -(-37 // size) and sum(seen) == 37
        _assert_same_map(part, whole, f"chunks of {size}")


def test_grid_equals_its_flat_pairs():
    k = np.array([40.0, 200.0, 390.0])
    b = np.array([0.0, 3.0, 25.0, 38.0])
    grid = spring_sweep(ARM, k[np.newaxis, :], b[:, np.newaxis], REST, START, duration=0.3, chunk_size=5)
    kk, bb = np.meshgrid(k, b)
    flat = spring_sweep(ARM, kk.ravel(), bb.ravel(), REST, START, duration=0.3)
    assert grid["settle_time"].shape == (4, 3) and grid["final_q"].shape == (4, 3, 2)
    _assert_same_map({name: grid[name].reshape(flat[name].shape) for name in FIELDS}, flat, "grid")
    np.testing.assert_array_equal(grid["k"], kk)


def test_local_processes_equal_one_batch():
    k, b = _pairs(12, seed=3)
    whole = spring_sweep(ARM, k, b, REST, START, duration=0.3)
    seen = []
    multi = spring_sweep(ARM, k, b, REST, START, duration=0.3, workers=2, chunk_size=4,
                         callback=lambda d, t, n: seen.append((d, t, n)))
    assert sorted(seen) == [(1, 3, 4), (2, 3, 4), (3, 3, 4)]
    _assert_same_map(multi, whole, "2 processes")


def test_dask_cluster_equals_one_batch_library_and_cli(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    k, b = _pairs(10, seed=4)
    whole = spring_sweep(ARM, k, b, REST, START, duration=0.3)
    kg, bg = np.linspace(50.0, 300.0, 3), np.linspace(0.0, 20.0, 2)
    grid = spring_sweep(ARM, kg[np.newaxis, :], bg[:, np.newaxis], REST, START, duration=0.2)
    seen = []
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        # Through the scheduler address, as `twolink sweep --dask ADDRESS` does.
        out = spring_sweep(ARM, k, b, REST, START, duration=0.3, dask=cluster.scheduler_address, chunk_size=3,
                           callback=lambda d, t, n: seen.append(n))
        rc = main(["sweep", "spring", "--k", "50:300:3", "--b", "0:20:2", "--start", *map(str, START), "--rest",
                   *map(str, REST), "--out", str(tmp_path / "m.png"), "--duration", "0.2", "--l2", "0.8", "--m1",
                   "1.2", "--m2", "0.9", "--json", "--dask", cluster.scheduler_address, "--chunk-size", "2"])
    _assert_same_map(out, whole, "Dask")
    assert sorted(seen) == [1, 3, 3, 3]
    cli_out, err = capsys.readouterr()
    assert rc == 0, err
    data = json.loads(cli_out)
    assert data["chunks"] == 3 and data["dask"] == address and data["workers"] is None
    _assert_same_map({name: np.array(data[name], dtype=float) for name in METRICS}, grid, "CLI on Dask", METRICS)
