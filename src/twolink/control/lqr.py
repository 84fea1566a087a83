"""Linear-quadratic regulation about a rest point, from the arm's analytic linearisation."""

from __future__ import annotations

import numpy as np
import scipy.linalg

from .. import _model
from ..angles import wrap_angle
from .base import Controller

__all__ = ["LQR"]

_DETECTABLE = ("Q must weigh every mode of the arm there that does not decay by itself (the pair (Q, A) "
               "detectable), e.g. with positive weights on both angles")
# q2 samples over which rates() bounds the gains' rate (M(q) depends on q2 alone)
_Q2_GRID = np.linspace(-np.pi, np.pi, 73)


def _weight(name, value, n, definite):
    """A symmetric (semi-)definite ``n x n`` weight from an ``(n, n)`` matrix or ``n`` diagonal entries."""
    need = ("a symmetric positive definite" if definite else "a symmetric positive semi-definite") + \
        f" {n}x{n} matrix (or {n} diagonal entries {'> 0' if definite else '>= 0'})"
    try:
        W = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {need}, got {value!r}") from None
    if W.shape == (n,):
        W = np.diag(W)
    if W.shape != (n, n):
        raise ValueError(f"{name} must be {need}, got shape {W.shape}")
    if not np.all(np.isfinite(W)):
        raise ValueError(f"{name} must be {need} with finite entries, got {W.tolist()}")
    scale = float(np.max(np.abs(W), initial=0.0))
    if not np.allclose(W, W.T, rtol=0.0, atol=1e-12 * scale):
        raise ValueError(f"{name} must be {need}; it is not symmetric: {W.tolist()}")
    W = 0.5 * (W + W.T)
    lam = float(np.linalg.eigvalsh(W)[0])
    if (lam <= 0.0) if definite else (lam < -1e-12 * scale):
        raise ValueError(f"{name} must be {need}; its smallest eigenvalue is {lam:g}: {W.tolist()}")
    return W


class LQR(Controller):
    """Linear-quadratic regulator about the rest point ``(q_goal, 0)``.

    ``tau = tau_hold - K (x - x_goal)`` with ``x - x_goal = (wrap(q - q_goal), qd)``
    and ``tau_hold = G(q_goal)``, the torque that holds the goal. ``K`` (2x4)
    minimises ``integral of dx^T Q dx + du^T R du`` for the dynamics
    linearised at the goal (:meth:`twolink.Arm.linearize`, ``A``, ``B``):
    ``K = R^-1 B^T P`` with ``P`` from ``scipy.linalg.solve_continuous_are``.
    The angle error is wrapped to ``[-pi, pi)``: the arm looks the same a full
    turn of either joint away, so it regulates to the nearest copy of the goal
    instead of unwinding whole turns.

    The gain is designed at :meth:`reset` with ``model`` (or the simulated
    arm), and again whenever that arm's parameters change (the lab changes
    them live). It is a local design: from far away the linearisation no
    longer holds and convergence is not guaranteed. Any equilibrium can be
    chosen, including the unstable upright ones.

    Parameters
    ----------
    q_goal : array_like, shape (2,)
        Joint angles to hold (rad), finite.
    Q : array_like, shape (4, 4) or (4,)
        State weight, symmetric positive semi-definite, in the order
        ``(q1, q2, qd1, qd2)`` (1/rad^2 and s^2/rad^2 per unit cost); four
        numbers are its diagonal. It must weigh every mode of the arm at the
        goal that does not decay by itself (the pair ``(Q, A)`` detectable):
        velocity weights alone see the falling modes of an upright arm, but
        not the free drift of an arm without gravity.
    R : array_like, shape (2, 2) or (2,)
        Torque weight, symmetric positive definite (1/(N m)^2 per unit cost).
    model : Arm, optional
        The arm the gain is designed for (and whose gravity is held);
        default the simulated arm.

    Attributes
    ----------
    K : ndarray, shape (2, 4), or None
        The gain (N m/rad and N m s/rad), after :meth:`design` or :meth:`reset`.
    P : ndarray, shape (4, 4), or None
        The Riccati solution.
    A, B : ndarray
        The linearisation at the goal that the gain was designed for.
    tau_hold : ndarray, shape (2,), or None
        ``G(q_goal)`` of the model (N m).

    Examples
    --------
    >>> import numpy as np
    >>> from twolink import Arm, simulate
    >>> arm = Arm(1.0, 0.7, 1.0, 1.0)
    >>> up = np.array([np.pi / 2, 0.0])                 # balanced straight up
    >>> ctrl = LQR(up, Q=[100.0, 100.0, 1.0, 1.0], R=[1.0, 1.0])
    >>> res = simulate(arm, ctrl, q0=up + [0.1, -0.2], duration=5.0)
    >>> bool(np.abs(res.q[-1] - up).max() < 1e-6)
    True
    """

    phase = "hold"

    def __init__(self, q_goal, Q, R, model=None):
        super().__init__(model)
        try:
            goal = np.array(q_goal, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"q_goal must be a finite pair of joint angles (rad), shape (2,), got {q_goal!r}") \
                from None
        if goal.shape != (2,) or not np.all(np.isfinite(goal)):
            raise ValueError(f"q_goal must be a finite pair of joint angles (rad), shape (2,), got "
                             f"{goal.tolist()} (shape {goal.shape})")
        self.q_goal = goal
        self.Q = _weight("Q", Q, 4, definite=False)
        self.R = _weight("R", R, 2, definite=True)
        self.K = self.P = self.A = self.B = self.tau_hold = None
        self._for = None          # the parameters the gain was designed for
        self._rates_for = self._rates = None

    # -------------------------------------------------------------- design
    def design(self, arm):
        """Design the gain for ``arm`` (or for ``model`` when one was given) and return it.

        Parameters
        ----------
        arm : Arm
            The simulated arm; ignored when the controller has a ``model``.

        Returns
        -------
        K : ndarray, shape (2, 4)
            (N m/rad in the first two columns, N m s/rad in the last two.)

        Raises
        ------
        ValueError
            If no stabilising gain exists for these weights (``Q`` leaves a
            mode of the goal that does not decay by itself unweighted).
        """
        model = self._model(arm)
        if self._for == model.params:
            return self.K
        A, B = model.linearize(self.q_goal)
        try:
            P = scipy.linalg.solve_continuous_are(A, B, self.Q, self.R)
        except (np.linalg.LinAlgError, ValueError) as exc:
            raise ValueError(f"no LQR gain for Q={self.Q.tolist()} at q_goal={self.q_goal.tolist()}: the Riccati "
                             f"equation has no stabilising solution ({exc}); {_DETECTABLE}") from None
        K = scipy.linalg.solve(self.R, B.T @ P, assume_a="pos")
        if not np.all(np.linalg.eigvals(A - B @ K).real < 0.0):
            raise ValueError(f"no stabilising LQR gain for Q={self.Q.tolist()} at q_goal={self.q_goal.tolist()}: "
                             f"{_DETECTABLE}")
        self.A, self.B, self.P, self.K = A, B, P, K
        self.tau_hold = model.gravity(self.q_goal)
        self._for = model.params
        return K

    def closed_loop_poles(self, arm):
        """Eigenvalues of ``A - B K`` for ``arm``'s linearisation at the goal (1/s), shape (4,).

        With ``model`` given, ``K`` comes from the model and ``A``, ``B`` from
        ``arm``, so a wrong model shows in the poles.
        """
        K = self.design(arm)
        A, B = arm.linearize(self.q_goal)
        return np.linalg.eigvals(A - B @ K)

    # --------------------------------------------------------- interface
    def reset(self, arm, t, q, qd):
        self.design(arm)

    def torque(self, arm, t, q, qd, f_contact, dt):
        K = self.design(arm)
        dq = wrap_angle(np.asarray(q, dtype=float) - self.q_goal)
        qd = np.asarray(qd, dtype=float)
        return self.tau_hold - dq @ K[:, :2].T - qd @ K[:, 2:].T

    def rates(self, arm):
        """``(max |lambda|^2, max |Re lambda|)`` over the closed loop's eigenvalues (1/s^2, 1/s).

        Two sets count: the eigenvalues of ``A - B K`` at the goal for the
        simulated arm, and those of the gain alone acting through the inertia,
        ``[[0, I], [-M(q)^-1 K_q, -M(q)^-1 K_qd]]``, at every ``q2`` (the
        inertia ``M`` changes with ``q2``; away from the goal this is how fast
        the held torque acts).
        """
        K = self.design(arm)
        key = (arm.params, self._for)
        if self._rates_for == key:          # the guard asks at every tick
            return self._rates
        lam = [self.closed_loop_poles(arm)]
        q = np.stack([np.zeros_like(_Q2_GRID), _Q2_GRID], axis=-1)
        Mi = _model.mass_inverse(arm.params, q)
        S = np.zeros((len(q), 4, 4))
        S[:, 0, 2] = S[:, 1, 3] = 1.0
        S[:, 2:, :] = -Mi @ K
        lam.append(np.linalg.eigvals(S).ravel())
        lam = np.concatenate(lam)
        self._rates = (float(np.max(np.abs(lam)) ** 2), float(np.max(np.abs(lam.real))))
        self._rates_for = key
        return self._rates

    def describe(self):
        return {"type": "LQR", "q_goal": self.q_goal.tolist(), "Q": self.Q.tolist(), "R": self.R.tolist(),
                "K": None if self.K is None else self.K.tolist()}
