"""A recorded run: :class:`Result`, its summary metrics and its CSV/NPZ export.

Arrays are time-first, ``(N, ..., 2)``. Plotting lives in
:mod:`twolink.plotting.sim`; :meth:`Result.plot` only hands off to it.
"""

from __future__ import annotations

import dataclasses
import operator

import numpy as np

from .arm import Arm

__all__ = ["Result", "settle_time", "kept_steps", "record_every", "record_rows", "record_bytes", "RECORD_CHOICES"]

RECORD_CHOICES = "'all', 'final' or a whole number of steps K >= 1"
#: Bytes a Result holds per recorded row and arm: q, qd, tau, ee, ee_vel, f_contact (float64 pairs)
#: and saturated (a bool pair).
BYTES_PER_SAMPLE = 6 * 2 * 8 + 2 * 1


def record_every(record) -> int:
    """The stride of a ``record`` option: 1 for ``"all"``, 0 for ``"final"``, ``K`` for a whole number ``K >= 1``.

    Raises
    ------
    ValueError
        For anything else (0, negative numbers, fractions, other strings, booleans), naming the
        parameter, its value and the allowed values.
    """
    if isinstance(record, str):
        if record == "all":
            return 1
        if record == "final":
            return 0
    elif not isinstance(record, (bool, np.bool_)):
        try:
            k = operator.index(record)
        except TypeError:
            k = None
        if k is not None and k >= 1:
            return int(k)
    raise ValueError(f"record must be {RECORD_CHOICES}, got {record!r}")


def kept_steps(n: int, every: int) -> np.ndarray:
    """The step indices a run of ``n`` steps records: every ``every``-th from 0, and always the last.

    ``every = 1`` keeps all ``n + 1`` rows, ``every = 0`` the last alone.
    """
    if every == 0:
        return np.array([n])
    k = np.arange(0, n + 1, every)
    return k if k[-1] == n else np.append(k, n)


def record_rows(n: int, every: int) -> int:
    """``len(kept_steps(n, every))``, without making the array."""
    if every == 0:
        return 1
    return n // every + 1 + (1 if n % every else 0)


def record_bytes(n: int, every: int, batch: int) -> int:
    """Bytes the arrays of a :class:`Result` of ``batch`` arms take when a run of ``n`` steps keeps ``every``."""
    return record_rows(n, every) * (8 + batch * BYTES_PER_SAMPLE)


@dataclasses.dataclass
class Result:
    """A recorded run; arrays are time-first.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time (s).
    q, qd : ndarray, shape (N, ..., 2)
        Joint angles (rad) and rates (rad/s).
    tau : ndarray, shape (N, ..., 2)
        Motor torques applied from ``t[i]`` on (N m); the last row is the
        controller's command at the final state.
    ee, ee_vel : ndarray, shape (N, ..., 2)
        End-effector position (m) and velocity (m/s).
    f_contact : ndarray, shape (N, ..., 2)
        Force the arm exerts on the environment (N).
    saturated : ndarray of bool, shape (N, ..., 2)
        Where a torque limit clipped the command.
    arm : Arm
    dt, control_dt : float
        Physics step and controller period (s).
    integrator : str
    substeps : int
        Largest number of substeps per ``dt`` the stiffness guard used.
    kinematic : bool
        True for kinematic controllers, which set the state directly; their
        torques are reported as zero because no dynamics were simulated.
    events : list of (float, str)
        Controller phase changes (time, new phase). Always at the step where they happened,
        whatever ``record`` kept.
    info : dict
        The controller's description (gains, targets, ...).
    record : str or int
        Which rows were kept: ``"all"`` (every step), ``"final"`` (the last state alone) or ``K``
        (every K-th step from the start, and the last). The arrays hold the kept rows only, each
        exactly what ``"all"`` would hold there; ``t`` gives their times.
    steps : int or None
        Physics steps the run took (None: ``len(t) - 1``, the recording of every step).
    path : {"compiled", "reference"}
        Which loop ran the whole run: ``"compiled"``, the whole-run kernels of
        :mod:`twolink._kernels.sim` (through :mod:`twolink.sim.fast`), or ``"reference"``, the
        numpy loop of :meth:`twolink.sim.Simulator.record` (whose steps may still go through the
        compiled chunk stepper where it covers the controller).
    path_reason : str
        Why the reference ran (e.g. ``"fast=False"``, ``"integrator 'dop853' has no compiled
        loop"``, ``"MyPD overrides PDGravity.torque; the compiled law is PDGravity's own"``), or
        which compiled loop ran (``"one arm: the time loop"``, ``"a batch: arms in SIMD lanes"``).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    ee: np.ndarray
    ee_vel: np.ndarray
    f_contact: np.ndarray
    saturated: np.ndarray
    arm: Arm
    dt: float
    control_dt: float
    integrator: str
    substeps: int = 1
    kinematic: bool = False
    events: list = dataclasses.field(default_factory=list)
    info: dict = dataclasses.field(default_factory=dict)
    record: str | int = "all"
    steps: int | None = None
    path: str = "reference"
    path_reason: str = ""

    def __len__(self):
        return len(self.t)

    @property
    def batch_shape(self) -> tuple:
        """Shape of the batch axes between time and the last axis."""
        return self.q.shape[1:-1]

    def energy(self) -> np.ndarray:
        """Total mechanical energy ``K + V`` at every sample (J), shape (N, ...)."""
        k, v = self.arm.energy(self.q, self.qd)
        return k + v

    def settle_time(self, goal, tol: float) -> np.ndarray:
        """First time after which ``|ee - goal| <= tol`` holds to the end (s).

        Parameters
        ----------
        goal : array_like, shape (..., 2)
            Goal point (m), broadcast against the batch.
        tol : float or array_like, shape (...)
            Radius of the band (m).

        Returns
        -------
        ndarray, shape (...)
            NaN where the end effector is outside the band at the end of the run.
        """
        err = np.linalg.norm(self.ee - np.asarray(goal, dtype=float), axis=-1)
        return settle_time(self.t, err, tol)

    def summary(self) -> dict:
        """Key numbers of the run as plain values (SI, radians).

        Maxima, fractions and the energy are over the recorded rows: with ``record=K`` they see every
        K-th step, with ``record="final"`` the last state alone (and no start energy). ``duration``
        is the simulated time in every case; ``record`` and ``steps`` are listed unless every step
        was recorded.
        """
        final_only = self.record == "final"
        out = {
            "duration": float(self.steps * self.dt) if final_only else float(self.t[-1] - self.t[0]),
            "samples": int(len(self.t)),
            "dt": self.dt,
            "control_dt": self.control_dt,
            "integrator": self.integrator,
            "substeps": int(self.substeps),
            "kinematic": bool(self.kinematic),
            "final_q": self.q[-1].tolist(),
            "final_qd": self.qd[-1].tolist(),
            "final_ee": self.ee[-1].tolist(),
            "max_abs_torque": None if self.kinematic else np.max(np.abs(self.tau), axis=0).tolist(),
            "saturated_fraction": float(np.mean(np.any(self.saturated, axis=-1))),
            "max_contact_force": float(np.max(np.linalg.norm(self.f_contact, axis=-1))),
        }
        if not self.kinematic:
            e = self.energy()
            if not final_only:
                out["energy_start"] = np.asarray(e[0]).tolist()
            out["energy_end"] = np.asarray(e[-1]).tolist()
        if self.record != "all":
            out["record"] = self.record
            out["steps"] = None if self.steps is None else int(self.steps)
        if self.events:
            out["events"] = [[float(t), str(name)] for t, name in self.events]
        if self.info:
            out["controller"] = self.info
        return out

    def _columns(self):
        names = ["t", "q1", "q2", "qd1", "qd2", "tau1", "tau2", "ee_x", "ee_y", "ee_vx", "ee_vy",
                 "f_contact_x", "f_contact_y", "saturated1", "saturated2"]
        n = len(self.t)
        batch = int(np.prod(self.batch_shape)) if self.batch_shape else 1
        t = np.repeat(self.t, batch)
        cols = [t]
        for arr in (self.q, self.qd, self.tau, self.ee, self.ee_vel, self.f_contact, self.saturated):
            a = np.asarray(arr, dtype=float).reshape(n * batch, 2)
            cols += [a[:, 0], a[:, 1]]
        if self.batch_shape:
            names.insert(1, "batch")
            cols.insert(1, np.tile(np.arange(batch), n).astype(float))
        return names, np.column_stack(cols)

    def to_csv(self, path) -> None:
        """Write the time series as CSV (SI units, radians), one row per sample (and batch member)."""
        from .output import atomic_write  # all at once: no partial file if the disk fills up

        names, data = self._columns()
        atomic_write(path, lambda tmp: np.savetxt(tmp, data, delimiter=",", header=",".join(names), comments="",
                                                  fmt="%.10g"))

    def to_npz(self, path) -> None:
        """Write the arrays (and the arm's parameters) as a NumPy ``.npz`` file, under exactly ``path``."""
        from .output import atomic_write

        arm = {f"arm_{k}": getattr(self.arm, k) for k in ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2", "g")}
        atomic_write(path, lambda tmp: self._savez(tmp, arm))

    def _savez(self, tmp, arm) -> None:
        with open(tmp, "wb") as fh:   # a file object: numpy would append ".npz" to a name without it
            np.savez(fh, t=self.t, q=self.q, qd=self.qd, tau=self.tau, ee=self.ee, ee_vel=self.ee_vel,
                     f_contact=self.f_contact, saturated=self.saturated, dt=self.dt, control_dt=self.control_dt,
                     arm_base=np.asarray(self.arm.base), **arm)

    def plot(self, path=None, **kwargs):
        """Plot the run with :func:`twolink.plotting.sim.plot_result`; returns the figure."""
        from .plotting.sim import plot_result

        return plot_result(self, path=path, **kwargs)

    def animate(self, **kwargs):
        """Animate the run with :func:`twolink.plotting.animate.animate`; returns an ``Animation``.

        In a notebook the animation plays inline (matplotlib's HTML/JavaScript player, no server).
        """
        from .plotting.animate import animate

        return animate(self, **kwargs)

    def _repr_html_(self):
        # A Result as the last value of a notebook cell shows as its animation.
        return self.animate()._repr_html_()


def settle_time(t, err, tol):
    """First time after which ``err <= tol`` holds to the end (s from ``t[0]``); NaN if not settled.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times (s).
    err : ndarray, shape (N, ...)
        Error at each sample.
    tol : float or array_like, shape (...)
        Band.
    """
    tol = np.asarray(tol, dtype=float)
    outside = err > tol
    # Index of the last sample outside the band; settled from the next sample on.
    n = len(t)
    rev = outside[::-1]
    any_out = rev.any(axis=0)
    last_out = n - 1 - np.argmax(rev, axis=0)
    idx = np.where(any_out, last_out + 1, 0)
    settled = idx < n
    return np.where(settled, t[np.minimum(idx, n - 1)] - t[0], np.nan)
