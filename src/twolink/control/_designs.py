"""Controller designs kept for the process: a fresh controller with the same options reuses the last one's.

The designs of the swing-up controllers are pure functions of their inputs
(the model's parameters, the trajectory, the weights): the upright LQR's
Riccati solution, the estimate of its region of attraction, and the TVLQR's
backward pass. A fresh ``best_controller`` would redo them, about 0.1 s, and
the region of attraction's sampled estimate (:func:`twolink.control.swingup.
estimate_rho`) about 4 s more the first time in a process. :func:`memo` keeps
each result under a hash of everything it was computed from, and hands out
copies, so a result is the same bits as a fresh computation and no caller can
change another's.

:data:`SHIPPED_RHO` holds the estimates for the RealAIGym benchmark's arm with
the swing-up's default weights and best_controller's, so that even the first evaluation in a
process skips the sampling; tests/test_swingup_designs.py checks each against
a fresh estimate, bit for bit. An arm, a weight or an option of the estimate
that differs gives another key: the estimate is then computed (and kept).
"""

from __future__ import annotations

import hashlib
import threading

import numpy as np

__all__ = ["key_of", "memo", "clear", "SHIPPED_RHO"]

MAX_ENTRIES = 64   # designs kept; past this the memo starts again (a sweep over many models must not grow it)

_memo: dict = {}
_lock = threading.Lock()


def _feed(h, part) -> None:
    if isinstance(part, np.ndarray):
        a = np.ascontiguousarray(part)
        h.update(f"array {a.dtype.str} {a.shape}\0".encode())
        h.update(a.tobytes())
    elif isinstance(part, (tuple, list)):
        h.update(f"{type(part).__name__} {len(part)}(".encode())
        for p in part:
            _feed(h, p)
        h.update(b")")
    elif part is None or isinstance(part, (bool, int, float, str)):
        h.update(f"{type(part).__name__} {part!r}\0".encode())   # repr: a float's exact bits
    else:
        raise TypeError(f"cannot key a design on {type(part).__name__}")


def key_of(kind: str, *parts) -> str:
    """A hash of ``kind`` and ``parts`` (arrays, numbers, strings, None, tuples of them), exact to the bit."""
    h = hashlib.sha256(b"twolink design\0")
    _feed(h, (kind, *parts))
    return h.hexdigest()


def _copy(value):
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, tuple):
        return tuple(_copy(v) for v in value)
    return value


def memo(key: str, compute):
    """``compute()``'s value for ``key`` (from :func:`key_of`), computed once per process; a copy each call."""
    with _lock:
        hit = _memo.get(key)
    if hit is None:
        hit = _copy(compute())
        with _lock:
            if len(_memo) >= MAX_ENTRIES:
                _memo.clear()
            _memo[key] = hit
    return _copy(hit)


def clear() -> None:
    """Forget every kept design (the next controller designs from scratch)."""
    with _lock:
        _memo.clear()


#: ``rho`` of :func:`~twolink.control.swingup.estimate_rho` (its default options) for the RealAIGym arm
#: (:func:`twolink.realaigym.arm`), 6 N m, by the key ``key_of("rho", params, active, Q, R, limit, options)``
#: that EnergySwingUp.design uses: the default upright weights Q = diag(10, 10, 1, 1), R = 1, and the
#: acrobot's in ``realaigym.best_controller`` (Q = diag(10, 10, 3, 3), R = 20).
SHIPPED_RHO = {
    # acrobot (joint 2 active)
    "eecc317b01d555061a2966a207330434efffa14fd7208276b4ea03e679161dc8": 1.72119140625,
    # acrobot, best_controller's upright weights
    "39f2bdc49a05fc30f5ae1a1bacdccd73f83469e7bd14bd69223c176fe1bcd988": 4.28466796875,
    # pendubot (joint 1 active)
    "4afbc24b4ef620dfc2ebbb347ae93a8719d04d9a01082dd8ea0e18db0b04325f": 1.91650390625,
}
