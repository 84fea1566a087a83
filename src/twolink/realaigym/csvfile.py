"""The benchmark's trajectory CSV: reading one to score it, writing one to submit a run.

The RealAIGym leaderboards score a run from its ``sim_swingup.csv`` (or a
hardware run's ``trajectory.csv``): a header line of column names and one row
per step. The leaderboard reads, by name, the time ``time``, the measured
state ``pos_meas1, pos_meas2, vel_meas1, vel_meas2`` and the controller's
torque ``tau_con1, tau_con2``; the published files may carry more columns
(``pos_filt*``, ``vel_filt*``, ``pos_des*``, ``tau_fric*``, ``tau_meas*``,
``tau_des*``, ``tau_pert*``), which are ignored here as they are there. Every
number is in the benchmark's convention (:mod:`twolink.realaigym.convention`):
q1 from the downward vertical, rad, rad/s, N m.

Files whose name ends in ``.gz`` or ``.xz`` are read and written compressed.
"""

from __future__ import annotations

import csv
import gzip
import lzma
import math
import os

import numpy as np

__all__ = ["COLUMNS", "read_csv", "write_csv"]

#: The columns the benchmark's leaderboard reads, in the order :func:`write_csv` writes them.
COLUMNS = ("time", "pos_meas1", "pos_meas2", "vel_meas1", "vel_meas2", "tau_con1", "tau_con2")


def _open(path, mode):
    name = os.fspath(path)
    if name.endswith(".gz"):
        return gzip.open(name, mode + "t", encoding="utf-8", newline="")
    if name.endswith(".xz"):
        return lzma.open(name, mode + "t", encoding="utf-8", newline="")
    return open(name, mode, encoding="utf-8", newline="")


def read_csv(path):
    """Read a benchmark trajectory CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The file (``.csv``, or ``.csv.gz`` / ``.csv.xz`` compressed). Columns
        are found by name, in any order; other columns are ignored.

    Returns
    -------
    T : ndarray, shape (N,)
        Time (s), strictly increasing.
    X : ndarray, shape (N, 4)
        Measured states ``(q1, q2, qd1, qd2)`` in the benchmark's convention
        (rad, rad/s).
    U : ndarray, shape (N, 2)
        The controller's torques ``(tau1, tau2)`` (N m).

    Raises
    ------
    ValueError
        If the file is empty, lacks one of :data:`COLUMNS`, has a row of the
        wrong length, a value that is not a finite number, or a time that does
        not increase; the message names the file, and the column and row
        (row 1 is the first line after the header).
    OSError
        If the file cannot be read.
    """
    name = os.fspath(path)
    try:
        with _open(path, "r") as fh:
            rows = csv.reader(fh)
            header = next(rows, None)
            if header is None:
                raise ValueError(f"{name}: the file is empty; a benchmark CSV starts with the header "
                                 f"{','.join(COLUMNS)}")
            header = [h.strip() for h in header]
            missing = [c for c in COLUMNS if c not in header]
            if missing:
                shown = ", ".join(h[:40] for h in header[:12]) + (", ..." if len(header) > 12 else "")
                raise ValueError(f"{name}: column {missing[0]!r} is missing (the benchmark CSV needs "
                                 f"{', '.join(COLUMNS)}; the header has {shown or 'nothing'})")
            where = [header.index(c) for c in COLUMNS]
            data, lines = [], []
            for row in rows:
                if not row or (len(row) == 1 and not row[0].strip()):
                    continue   # a blank line, as at the end of a file
                r = len(data) + 1
                if len(row) != len(header):
                    raise ValueError(f"{name}: row {r} (line {rows.line_num}) has {len(row)} fields, "
                                     f"the header {len(header)}")
                values = []
                for col, i in zip(COLUMNS, where):
                    text = row[i]
                    try:
                        v = float(text)
                    except ValueError:
                        raise ValueError(f"{name}: column {col!r}, row {r} (line {rows.line_num}): "
                                         f"{text.strip()!r} is not a number") from None
                    if not math.isfinite(v):
                        raise ValueError(f"{name}: column {col!r}, row {r} (line {rows.line_num}): "
                                         f"{text.strip()!r} is not a finite number")
                    values.append(v)
                data.append(values)
                lines.append(rows.line_num)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{name}: not a text CSV file ({exc.reason} at byte {exc.start})") from None
    except (EOFError, lzma.LZMAError, gzip.BadGzipFile) as exc:
        raise ValueError(f"{name}: not a readable compressed file ({exc})") from None
    except csv.Error as exc:
        raise ValueError(f"{name}: not a CSV file ({exc})") from None
    if not data:
        raise ValueError(f"{name}: the file has a header but no data rows")
    arr = np.array(data, dtype=float)
    T = arr[:, 0]
    bad = np.flatnonzero(np.diff(T) <= 0.0)
    if bad.size:
        r = int(bad[0]) + 2
        raise ValueError(f"{name}: column 'time', row {r} (line {lines[r - 1]}): time must increase, got "
                         f"{float(T[r - 1])!r} s after {float(T[r - 2])!r} s")
    return T, arr[:, 1:5].copy(), arr[:, 5:7].copy()


def write_csv(path, T, X, U) -> None:
    """Write a run as a benchmark trajectory CSV, so that it can be scored or submitted.

    The file has the header ``time,pos_meas1,pos_meas2,vel_meas1,vel_meas2,tau_con1,tau_con2``
    and every number as ``%.18e``, as the benchmark's own ``save_trajectory``
    writes it (so that reading and writing a published file gives it back
    byte for byte).

    Parameters
    ----------
    path : str or os.PathLike
        Where to write; ``.gz`` or ``.xz`` at the end compresses.
    T : array_like, shape (N,)
        Time (s), strictly increasing.
    X : array_like, shape (N, 4)
        States ``(q1, q2, qd1, qd2)`` in the benchmark's convention (rad,
        rad/s): convert twolink's with :func:`twolink.realaigym.to_benchmark`.
    U : array_like, shape (N, 2)
        Torques ``(tau1, tau2)`` (N m); 0 on a passive joint.

    Raises
    ------
    ValueError
        If a shape does not fit, a value is not finite, or time does not increase.
    """
    T, X, U = check_run(T, X, U, min_rows=1)
    data = np.column_stack([T, X, U])
    with _open(path, "w") as fh:
        fh.write(",".join(COLUMNS) + "\n")
        for row in data:
            fh.write(",".join("%.18e" % v for v in row) + "\n")


def check_run(T, X, U, min_rows: int = 2):
    """``(T, X, U)`` as float arrays after checking shapes, finiteness and increasing time.

    Parameters
    ----------
    T : array_like, shape (N,)
        Time (s).
    X : array_like, shape (N, 4)
        States.
    U : array_like, shape (N, 2)
        Torques.
    min_rows : int
        The smallest N allowed.

    Returns
    -------
    T, X, U : ndarray
        As float64 arrays of shapes (N,), (N, 4), (N, 2).

    Raises
    ------
    ValueError
        Naming the argument, its shape or the first bad row.
    """
    out = []
    for name, value, width in (("T", T, None), ("X", X, 4), ("U", U, 2)):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a numeric array") from None
        want = "(N,)" if width is None else f"(N, {width})"
        if (width is None and arr.ndim != 1) or (width is not None and (arr.ndim != 2 or arr.shape[1] != width)):
            raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
        out.append(arr)
    T, X, U = out
    n = T.shape[0]
    if X.shape[0] != n or U.shape[0] != n:
        raise ValueError(f"T, X and U must have the same number of rows, got {n}, {X.shape[0]} and {U.shape[0]}")
    if n < min_rows:
        raise ValueError(f"a run needs at least {min_rows} rows, got {n}")
    for name, arr in (("T", T), ("X", X), ("U", U)):
        bad = ~np.isfinite(arr)
        if bad.any():
            r = int(np.flatnonzero(bad.reshape(n, -1).any(axis=1))[0])
            raise ValueError(f"{name} must be finite, got {arr[r].tolist()!r} in row {r}")
    steps = np.flatnonzero(np.diff(T) <= 0.0)
    if steps.size:
        r = int(steps[0]) + 1
        raise ValueError(f"T must increase, got {float(T[r])!r} s after {float(T[r - 1])!r} s at row {r}")
    return T, X, U
