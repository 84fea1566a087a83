"""Is a control law stable with its torque held for a period? The discrete closed loop at a pose.

A controller that is called every ``T`` seconds and whose torque is held in
between (a zero-order hold) is a sampled-data loop. Near a pose ``q`` the arm
is linear, ``dx/dt = A x + B u`` with ``x = (q, qd)`` (:meth:`Arm.linearize
<twolink.Arm.linearize>` at rest, where the holding torque is ``g(q)``), and
near the current state any law is affine, ``u = u0 + K x`` with ``K = d tau /
d x`` (2 x 4). Over one period the held input gives exactly

.. math::

    x_{k+1} = A_d x_k + B_d u_k, \\qquad
    \\begin{pmatrix} A_d & B_d \\\\ 0 & I \\end{pmatrix}
    = \\exp\\left(\\begin{pmatrix} A & B \\\\ 0 & 0 \\end{pmatrix} T\\right),

so the loop is :math:`x_{k+1} = (A_d + B_d K) x_k`: it is unstable at the pose
exactly when the spectral radius of :math:`\\Phi = A_d + B_d K` exceeds 1 (here: by more than a
growth of :data:`GROWTH_TOL` per second, which no one would see). :attr:`HeldLoop.unstable` is
that, for a law that is stable when applied continuously: the hold's own doing.

For a joint-space PD law (:math:`K = [-K_p + \\partial g/\\partial q, -K_d]`)
the damping alone sets a limit: a mass ``m`` under a damper ``d`` with the
force held is stable only while :math:`d T / m < 2`, and for the arm the
number that matters is :math:`k_d T \\lambda_{max}(M^{-1})`
(:attr:`HeldLoop.damping_number`), the figure the notes quote.

:func:`law_gains` estimates ``K`` of any law by central differences, so the
check works for a user's own function, not only for PD.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .arm import Arm

__all__ = ["HeldLoop", "law_gains", "held_transition", "held_loop", "DAMPING_LIMIT", "GROWTH_TOL"]

DAMPING_LIMIT = 2.0     # kd T lambda(M^-1) of a held damper beyond which it is unstable
FD_STEP = 1e-6          # rad, rad/s: the central-difference step of law_gains
# Growth slower than this (1/s, an e-folding time over 20 s) is marginal, not a note: a law with no stiffness
# leaves a double root at 1 whose computed radius the differences' rounding moves by ~1e-5 either way.
GROWTH_TOL = 0.05


def law_gains(torque, q, qd, step: float = FD_STEP):
    """A law's Jacobian ``d tau / d (q, qd)`` at a state, by central differences.

    Parameters
    ----------
    torque : callable(q, qd) -> array_like, shape (2,)
        The law at fixed time and goal (N m).
    q, qd : array_like, shape (2,)
        The state (rad, rad/s).
    step : float
        The difference step (rad and rad/s).

    Returns
    -------
    K : ndarray, shape (2, 4)
        Columns in the order ``(q1, q2, qd1, qd2)`` (N m/rad, N m s/rad).
    """
    x = np.concatenate([np.asarray(q, dtype=float).reshape(2), np.asarray(qd, dtype=float).reshape(2)])
    K = np.empty((2, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = step
        hi = np.asarray(torque((x + e)[:2], (x + e)[2:]), dtype=float).reshape(2)
        lo = np.asarray(torque((x - e)[:2], (x - e)[2:]), dtype=float).reshape(2)
        K[:, j] = (hi - lo) / (2.0 * step)
    return K


def held_transition(A, B, period: float):
    """``(A_d, B_d)``: the exact one-period map of ``dx/dt = A x + B u`` with ``u`` held (zero-order hold).

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m)
    period : float
        The hold ``T`` (s), > 0.

    Returns
    -------
    Ad : ndarray, shape (n, n)
        ``exp(A T)``.
    Bd : ndarray, shape (n, m)
        ``int_0^T exp(A s) ds B``.
    """
    from scipy.linalg import expm

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A
    aug[:n, n:] = B
    E = expm(aug * float(period))
    return E[:n, :n], E[:n, n:]


@dataclasses.dataclass(frozen=True)
class HeldLoop:
    """The discrete closed loop of a held law at one pose.

    Attributes
    ----------
    period : float
        The hold ``T`` (s).
    radius : float
        Spectral radius of the one-period map ``A_d + B_d K``; > 1 is unstable.
    continuous_stable : bool
        Whether the same law applied continuously (no hold) is stable at the pose.
    damping_number : float
        ``T`` times the largest eigenvalue of ``M^-1 D``, ``D`` the loop's damping
        matrix (``kd T lambda_max(M^-1)`` for a PD law); a held damper alone is unstable
        beyond :data:`DAMPING_LIMIT`.
    stiffness_number : float
        ``T^2`` times the largest eigenvalue of ``M^-1 S``, ``S`` the loop's stiffness
        (``kp T^2 lambda_max(M^-1)`` for PD).
    """

    period: float
    radius: float
    continuous_stable: bool
    damping_number: float
    stiffness_number: float

    @property
    def unstable(self) -> bool:
        """Whether the hold makes the loop diverge at this pose.

        The held loop's spectral radius is above 1 (growing faster than :data:`GROWTH_TOL`) while the
        same law applied continuously is stable. A law that does not hold the arm at all (no
        gravity compensation, a sign slip) is unstable without any hold: that is not this note's to tell.
        """
        if not self.continuous_stable or not self.radius > 0.0:
            return False
        return not math.log(self.radius) <= GROWTH_TOL * self.period

    def note(self, shorter: str | None = "shorten the period") -> str | None:
        """One line for the HUD and the command line when :attr:`unstable`, else None.

        Parameters
        ----------
        shorter : str or None
            How the reader can shorten the period (None where it cannot be: the lab's physics step).
        """
        if not self.unstable:
            return None
        ms = f"{self.period * 1e3:.3g} ms"
        kd = self.damping_number
        grows = f"the held loop grows {self.radius:.3g}x per period"
        if kd > DAMPING_LIMIT:
            return f"kd T \u03bb = {kd:.2g} > 2 at the {ms} hold: lower kd" + (f" or {shorter}" if shorter else "") \
                + f"; {grows}"
        return (f"kd T \u03bb = {kd:.2g}, kp T\u00b2 \u03bb = {self.stiffness_number:.2g} at the {ms} hold: {grows}: "
                "lower kp or change kd" + (f", or {shorter}" if shorter else ""))

    def describe(self, shorter: str | None = "shorten the period") -> dict:
        """JSON-ready fields (SI); ``shorter`` as for :meth:`note`."""
        return {"period": self.period, "spectral_radius": self.radius, "unstable": self.unstable,
                "continuous_stable": self.continuous_stable, "kd_T_lambda": self.damping_number,
                "kp_T2_lambda": self.stiffness_number, "note": self.note(shorter)}


def held_loop(arm: Arm, K, q, period: float) -> HeldLoop:
    """The discrete closed loop of the law ``u = u0 + K x`` held for ``period`` at the pose ``q``.

    Parameters
    ----------
    arm : Arm
    K : array_like, shape (2, 4)
        The law's Jacobian ``d tau / d (q, qd)`` (e.g. from :func:`law_gains`).
    q : array_like, shape (2,)
        The pose (rad); the arm is linearised there at rest, holding ``g(q)``.
    period : float
        The hold ``T`` (s), > 0.

    Returns
    -------
    HeldLoop
    """
    period = float(period)
    if not (math.isfinite(period) and period > 0.0):
        raise ValueError(f"period must be a time > 0 s, got {period!r}")
    K = np.asarray(K, dtype=float).reshape(2, 4)
    q = np.asarray(q, dtype=float).reshape(2)
    A, B = arm.linearize(q)
    Ad, Bd = held_transition(A, B, period)
    radius = float(np.max(np.abs(np.linalg.eigvals(Ad + Bd @ K))))
    cont = np.linalg.eigvals(A + B @ K)
    # The loop's stiffness and damping as M^-1 S and M^-1 D: qdd = -(M^-1 S) q - (M^-1 D) qd near the pose.
    Minv = B[2:, :]
    acl = A[2:, :] + Minv @ K
    lam_d = np.linalg.eigvals(-acl[:, 2:])
    lam_s = np.linalg.eigvals(-acl[:, :2])
    return HeldLoop(period=period, radius=radius if math.isfinite(radius) else math.inf,
                    continuous_stable=bool(np.all(cont.real <= GROWTH_TOL)),
                    damping_number=float(period * np.max(lam_d.real)),
                    stiffness_number=float(period ** 2 * np.max(lam_s.real)))
