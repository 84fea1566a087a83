"""The spring task (the mini-project's Task 3): its setup and its metrics, defined once.

A *spring run* releases the arm at rest from a start point on the impedance
controller ``Impedance(k, b, rest)`` (spring phase, gravity compensated by
default); :func:`spring_setup` builds that controller and the start angles.
Its metrics are defined here once, by :class:`SpringMeter`:

* ``settle_time`` (s): the first sample time after which the end effector
  stays within the *settling band* of the rest point to the end of the run,
  NaN if it is outside at the end. The band is 2 % of the release distance
  ``|start - rest|``, at least 0.5 mm (:func:`settle_band`).
* ``overshoot`` (m): how far the end effector passes the rest point along
  the release direction ``u = (start - rest) / |start - rest|``, i.e.
  ``max(0, max_t -(ee - rest) . u)``; 0 when start == rest.
* ``peak_torque`` (N m): the largest ``|tau|`` component over every row
  (the applied, clipped motor torques, including the command at the final state).
* ``final_error`` (m): ``|ee - rest|`` at the end.
* ``max_error`` (m): the largest ``|ee - rest|`` after the start sample.

``twolink simulate spring`` applies :func:`spring_metrics` to a stored
:class:`~twolink.sim.Result`; :func:`twolink.sweep.spring_sweep` feeds a
:class:`SpringMeter` row by row (or runs its compiled twin,
``twolink._kernels.sweep``) for many (k, b) pairs without storing
trajectories. :func:`release_mass` is the mass the spring moves, for
critical damping.
"""

from __future__ import annotations

import numpy as np

__all__ = ["METRICS", "SPRING_BAND", "MIN_BAND", "SpringMeter", "settle_band", "release_direction",
           "spring_metrics", "spring_setup", "release_mass"]

SPRING_BAND = 0.02  # settling band: this fraction of the release distance ...
MIN_BAND = 5e-4     # ... but at least this many metres
METRICS = ("settle_time", "overshoot", "peak_torque", "final_error", "max_error")


def settle_band(rest, start) -> float:
    """Radius of the settling band of a spring run (m): 2 % of ``|start - rest|``, at least 0.5 mm.

    Parameters
    ----------
    rest, start : array_like, shape (2,)
        Rest and release points (m).
    """
    dist = float(np.linalg.norm(np.asarray(start, dtype=float) - np.asarray(rest, dtype=float)))
    return max(SPRING_BAND * dist, MIN_BAND)


def release_direction(rest, start) -> np.ndarray:
    """Unit vector from ``rest`` to ``start``, shape (2,); zeros if they coincide."""
    d0 = np.asarray(start, dtype=float) - np.asarray(rest, dtype=float)
    dist = float(np.linalg.norm(d0))
    return d0 / dist if dist > 0 else np.zeros(2)


class SpringMeter:
    """Streaming metrics of spring runs (see the module docstring for the definitions).

    Feed the rows of a run in time order with :meth:`update`, any number of
    rows per call; :meth:`result` gives the metrics. No trajectory is kept.

    Parameters
    ----------
    rest, start : array_like, shape (2,)
        Rest and release points (m).
    shape : tuple of int
        Batch shape of the runs (``()`` for one run).
    """

    def __init__(self, rest, start, shape=()):
        self.rest = np.asarray(rest, dtype=float).reshape(2)
        self.u = release_direction(rest, start)
        self.band = settle_band(rest, start)
        self.shape = tuple(shape)
        self.rows = 0
        self._last_out = np.full(self.shape, -1, dtype=np.int64)
        self._over = np.zeros(self.shape)
        self._peak = np.zeros(self.shape)
        self._max_err = np.zeros(self.shape)
        self._err = np.full(self.shape, np.nan)

    def update(self, ee, tau) -> None:
        """Add rows: ``ee`` and ``tau`` of shape ``(T, *shape, 2)`` (m, N m), row i = the state at its
        sample time and the torque applied from then on."""
        ee = np.asarray(ee, dtype=float)
        tau = np.asarray(tau, dtype=float)
        T = ee.shape[0]
        if T == 0:
            return
        rel = ee - self.rest
        err = np.linalg.norm(rel, axis=-1)
        outside = err > self.band
        rev = outside[::-1]
        self._last_out = np.where(rev.any(axis=0), self.rows + T - 1 - np.argmax(rev, axis=0), self._last_out)
        np.maximum(self._over, np.max(-(rel @ self.u), axis=0), out=self._over)
        np.maximum(self._peak, np.max(np.abs(tau), axis=(0, -1)), out=self._peak)
        after = err[1:] if self.rows == 0 else err
        if after.shape[0]:
            np.maximum(self._max_err, np.max(after, axis=0), out=self._max_err)
        self._err = err[-1]
        self.rows += T

    def result(self, t) -> dict:
        """The metrics, each of shape ``shape``, plus ``band`` (m).

        Parameters
        ----------
        t : ndarray, shape (rows,)
            Sample times of the rows fed so far (s).
        """
        t = np.asarray(t, dtype=float)
        if t.shape != (self.rows,):
            raise ValueError(f"t must have shape ({self.rows},), one time per row, got {t.shape}")
        idx = self._last_out + 1
        settle = np.where(idx < self.rows, t[np.minimum(idx, self.rows - 1)] - t[0], np.nan)
        return {"settle_time": settle, "overshoot": self._over.copy(), "peak_torque": self._peak.copy(),
                "final_error": np.array(self._err, dtype=float), "max_error": self._max_err.copy(),
                "band": self.band}


def spring_metrics(t, ee, tau, rest, start) -> dict:
    """Metrics of stored spring runs (the module docstring defines them).

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    ee : ndarray, shape (N, ..., 2)
        End-effector positions (m).
    tau : ndarray, shape (N, ..., 2)
        Applied motor torques (N m).
    rest, start : array_like, shape (2,)
        Rest and release points (m).

    Returns
    -------
    dict
        ``settle_time`` (s, NaN if not settled), ``overshoot``, ``final_error``,
        ``max_error`` (m), ``peak_torque`` (N m), each of shape (...), and ``band`` (m).
    """
    ee = np.asarray(ee, dtype=float)
    meter = SpringMeter(rest, start, ee.shape[1:-1])
    meter.update(ee, tau)
    return meter.result(t)


def spring_setup(arm, k, b, rest, start, elbow: str = "down", gravity_compensation: bool = True, model=None):
    """The controller and start angles of spring runs.

    Parameters
    ----------
    arm : Arm
    k, b : float or array_like, shape (B,)
        Stiffness (N/m) and damping (N s/m), >= 0.
    rest, start : array_like, shape (2,)
        Rest and release points (m); both must be reachable.
    elbow : {"down", "up"}
        IK branch at the start.
    gravity_compensation : bool
    model : Arm, optional
        The controller's model of the arm (default: the arm itself).

    Returns
    -------
    ctrl : Impedance
    q0 : ndarray, shape (2,)
        Start angles (rad).

    Raises
    ------
    ValueError
        For an unreachable point (naming ``start`` or ``rest``) or bad gains.
    """
    from .arm import UnreachableError
    from .control import Impedance

    rest = np.array(rest, dtype=float)
    start = np.array(start, dtype=float)
    if elbow not in ("down", "up"):
        raise ValueError(f"elbow must be 'down' or 'up', got {elbow!r}")
    try:
        q0 = arm.ik(start, elbow=elbow)
    except UnreachableError as exc:
        raise ValueError(f"start: {exc}") from None
    try:
        arm.ik(rest)
    except UnreachableError as exc:
        raise ValueError(f"rest: {exc}") from None
    ctrl = Impedance(k, b, rest, gravity_compensation=gravity_compensation, model=model)
    return ctrl, q0


def release_mass(arm, rest, start, q_ref=None) -> float:
    """Effective mass the spring feels along the release direction at the rest pose (kg).

    ``1 / (u^T Lambda^-1 u)`` with ``Lambda`` the end-effector mass matrix at
    the rest pose nearest ``q_ref`` and ``u`` the release direction (Lambda's
    lightest axis if start == rest). Critical damping of that motion is
    ``b = 2 sqrt(k m)``.
    """
    from .control import effective_mass

    q_rest = arm.ik_near(np.asarray(rest, dtype=float), q_ref) if q_ref is not None else arm.ik(rest)
    masses, dirs = effective_mass(arm, q_rest)
    u = release_direction(rest, start)
    if not np.any(u):
        u = dirs[:, 0]
    lam_inv = dirs @ np.diag(1.0 / masses) @ dirs.T
    return float(1.0 / (u @ lam_inv @ u))
