"""Validation at the public edge.

Every check raises ``ValueError`` whose message names the parameter, the value
it got and the allowed range, so that the CLI can print it as a single line.
Inner kernels do not validate; their callers do.
"""

from __future__ import annotations

import math
import numbers

import numpy as np


def plain(value) -> str:
    """``value`` as an error message shows it: numbers plainly (``nan``, ``1e+300``), never a numpy repr."""
    if isinstance(value, (bool, np.bool_)):
        return repr(bool(value))
    if isinstance(value, numbers.Integral):
        return repr(int(value))
    if isinstance(value, numbers.Real):
        return repr(float(value))
    if isinstance(value, np.ndarray):
        return repr(value.tolist())
    if isinstance(value, (list, tuple)):
        inner = ", ".join(plain(v) for v in value)
        return f"[{inner}]" if isinstance(value, list) else f"({inner}{',' if len(value) == 1 else ''})"
    return repr(value)


_fmt = plain


def _bound(x: float) -> str:
    if x == math.inf:
        return "inf"
    if x == -math.inf:
        return "-inf"
    return f"{x:g}"


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    return (("(" if lo_open or lo == -math.inf else "[") + _bound(lo) + ", "
            + _bound(hi) + (")" if hi_open or hi == math.inf else "]"))


def check_number(name: str, value, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False, hi_open: bool = False, hint: str = "") -> float:
    """Return ``value`` as a float after checking it is finite and in range.

    Parameters
    ----------
    name : str
        Parameter name used in the error message.
    value : object
        Anything ``float()`` accepts.
    lo, hi : float
        Bounds of the allowed interval.
    lo_open, hi_open : bool
        Whether the bounds themselves are excluded.
    hint : str
        Optional words after the interval, e.g. ``"(the motion's duration in s)"``.

    Raises
    ------
    ValueError
        ``"<name> must be in <interval>, got <value>"``.
    """
    interval = _interval(lo, hi, lo_open, hi_open) + (f" {hint}" if hint else "")
    try:
        if isinstance(value, (bool, np.bool_)):
            raise TypeError   # float(True) is 1.0: a TOML `l1 = true` is a mistake, not a length
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number in {interval}, got {_fmt(value)}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number in {interval}, got {_fmt(value)}")
    if x < lo or x > hi or (lo_open and x == lo) or (hi_open and x == hi):
        raise ValueError(f"{name} must be in {interval}, got {x:g}")
    return x


def check_array(name: str, value, lo: float = -math.inf, hi: float = math.inf,
                lo_open: bool = False, hi_open: bool = False, hint: str = "") -> np.ndarray:
    """``value`` as a float array after checking every element as :func:`check_number` does.

    Use it for parameters that may be scalars or per-batch / per-joint arrays
    (gains, durations, limits). The message names the first offending element.

    Returns
    -------
    arr : ndarray
        ``np.asarray(value, dtype=float)``, any shape.
    """
    if type(value) is float or (type(value) is int and -2 ** 1023 < value < 2 ** 1023):
        # The common case, a plain number in range, without numpy's per-call overhead (the same result);
        # anything else, and every error, takes the general path below.
        x = float(value)
        if lo <= x <= hi and not ((lo_open and x == lo) or (hi_open and x == hi)) and math.isfinite(x):
            return np.array(x)
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "b":
            raise TypeError   # booleans are not numbers
        arr = raw.astype(float)
    except (TypeError, ValueError, OverflowError):  # (an int beyond float range: 2**1100)
        raise ValueError(f"{name} must be a number or an array of numbers in "
                         f"{_interval(lo, hi, lo_open, hi_open)}, got {_fmt(value)}") from None
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(arr) & (arr >= lo) & (arr <= hi)
        if lo_open:
            ok &= arr > lo
        if hi_open:
            ok &= arr < hi
    if not np.all(ok):
        check_number(name, arr[~ok].ravel()[0], lo, hi, lo_open, hi_open, hint)
    return arr


def check_positive(name: str, value) -> float:
    """Finite and strictly positive."""
    return check_number(name, value, 0.0, math.inf, lo_open=True)


def check_nonnegative(name: str, value) -> float:
    """Finite and >= 0."""
    return check_number(name, value, 0.0, math.inf)


def check_torque_pair(name: str, limits, names=None) -> tuple[float, float]:
    """Two per-joint torque limits (N m), each finite and >= 0, at least one > 0.

    A zero limit makes that joint passive (joint 1: the acrobot; joint 2: the pendubot); ``name``
    is the option's name as the caller's user knows it, each limit is named ``names`` (by default
    ``name[0]``, ``name[1]``).
    """
    n1, n2 = names or (f"{name}[0]", f"{name}[1]")
    pair = (check_nonnegative(n1, limits[0]), check_nonnegative(n2, limits[1]))
    if pair[0] == 0.0 and pair[1] == 0.0:
        raise ValueError(f"{name}: at least one joint must be actuated (a limit > 0 N m; 0 makes a joint "
                         f"passive), got ({pair[0]:g}, {pair[1]:g})")
    return pair


def check_int(name: str, value, lo: int = 1, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]``."""
    rng = f"[{lo}, {hi if hi is not None else 'inf'}" + ("]" if hi is not None else ")")
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name} must be an integer in {rng}, got {_fmt(value)}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        raise ValueError(f"{name} must be an integer in {rng}, got {value}")
    return value


def check_steps(name: str, duration: float, dt: float, cap: int, dt_name: str = "dt") -> int:
    """Whole steps of ``dt`` in ``duration`` (nearest, at least 1), refused above ``cap``.

    The ratio is checked as a float before it becomes an integer, so that a
    huge ``duration`` or a tiny ``dt`` (``1e308 / 1e-3`` is inf) is a
    ``ValueError`` naming both values and the cap, never an ``OverflowError``.
    Both values must already be finite and > 0.
    """
    ratio = float(duration) / float(dt)
    if not (math.isfinite(ratio) and ratio <= cap):
        steps = f"{ratio:.3g}" if math.isfinite(ratio) else "over 1e+308"
        raise ValueError(f"{name} = {_bound(float(duration))} s is {steps} steps of {dt_name} = {_bound(float(dt))} s, "
                         f"more than the cap of {cap:.0e} steps")
    return max(1, int(round(ratio)))


def check_point(name: str, value) -> tuple[float, float]:
    """A finite 2-vector, returned as a tuple of floats."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "b" or (raw.dtype.kind == "O" and any(isinstance(v, bool) for v in raw.ravel())):
            raise TypeError   # (True, 1) is not a point
        arr = raw.astype(float)
    except (TypeError, ValueError, OverflowError):  # (an int beyond float range: 2**1100)
        raise ValueError(f"{name} must be a point (x, y) of two finite numbers, got {_fmt(value)}") from None
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a point (x, y) of two finite numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a point (x, y) of two finite numbers, got {tuple(arr.tolist())}")
    return (float(arr[0]), float(arr[1]))


def as_vec2(name: str, value) -> np.ndarray:
    """``value`` as a float array of shape ``(..., 2)``.

    Raises
    ------
    ValueError
        If the last axis is not of length 2.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric array of shape (..., 2), got {_fmt(value)}") from None
    if arr.ndim == 0 or arr.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2), got shape {arr.shape}")
    return arr


def broadcast_vec2(**arrays) -> tuple[np.ndarray, ...]:
    """Check each ``(..., 2)`` argument and broadcast their leading axes together."""
    arrs = [as_vec2(k, v) for k, v in arrays.items()]
    try:
        shape = np.broadcast_shapes(*(a.shape for a in arrs))
    except ValueError:
        desc = ", ".join(f"{k} {a.shape}" for k, a in zip(arrays, arrs))
        raise ValueError(f"shapes do not broadcast: {desc}") from None
    return tuple(np.broadcast_to(a, shape) for a in arrs)
