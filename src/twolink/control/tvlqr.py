"""Time-varying LQR along a nominal swing-up, ending in the upright LQR, with an energy re-swing as fallback.

Along a nominal ``(x_k, u_k)`` of ``N`` steps of ``dt`` (a
:class:`~twolink.control.trajopt.Trajectory`, e.g. an iLQR swing-up), the arm
is linearised step by step with the exact RK4 Jacobians of the model
(:func:`~twolink.control.trajopt.rk4_jacobians`), ``dx_{k+1} = A_k dx_k + b_k
du_k`` with ``b_k`` the active joint's column alone (the passive joint gets no
torque), and the discrete Riccati recursion runs backwards from ``P_N = Qf``::

    K_k = (R + b_k^T P_{k+1} b_k)^-1 b_k^T P_{k+1} A_k
    P_k = Q + A_k^T P_{k+1} (A_k - b_k K_k)

The law at step ``k`` (``k = round((t - t0) / dt)`` after the reset at ``t0``)
is ``tau_a = clip(u_k - K_k dx_k, +-torque_limit)``, ``dx_k = (wrap(q - q_k),
qd - qd_k)``. By default ``Qf`` is the stationary solution of the discrete
Riccati equation at the trajectory's last node, so the gains run smoothly into
the discrete LQR of the upright.

Three phases, each arm its own:

* ``"track"``: the time-varying law, while ``k < N``;
* ``"balance"``: the upright LQR of :class:`~twolink.control.EnergySwingUp`
  (its ``K``, its cost-to-go ``S`` and region-of-attraction level ``rho``),
  entered when the trajectory ends, or earlier once ``dx^T S dx < rho``
  (``early_balance``);
* ``"swing"``: :class:`~twolink.control.EnergySwingUp`'s energy pumping,
  entered (``fallback=True``) when the arm is far off the nominal (an angle
  error above ``fallback_error[0]`` rad or a rate error above
  ``fallback_error[1]`` rad/s), when the trajectory ends outside
  ``dx^T S dx < fallback_level rho``, or from balance past that level; it
  hands back to balance inside ``rho``.

The law is compiled (:mod:`twolink._kernels.swingup`, kind ``TVLQR``): whole
runs and batches of it run in the compiled loops, each arm with its own phase.

A robustness battery (model errors, noise, delays, pushes) is what the
fallback is for: the nominal is only a plan, and a push that throws the arm
off it is answered by pumping energy again rather than by a gain designed for
a state it is no longer near.
"""

from __future__ import annotations

import numpy as np

from .._kernels import layout as L
from ..angles import wrap_angle
from .base import Controller, KernelSpec
from .swingup import SWINGUP_SYSTEMS, EnergySwingUp
from .trajopt import Trajectory, rk4_jacobians

__all__ = ["TVLQR", "tvlqr_gains", "PHASE_NAMES", "RECOVERY_GAINS"]

#: Phase codes of :class:`TVLQR` (index -> name).
PHASE_NAMES = L.PHASES[L.TVLQR]
_TRACK, _BALANCE, _SWING = 0, 1, 2

# defaults: the tracking weights per step (the discrete cost sum dx^T Q dx + R du^2)
_Q_TRACK = (10.0, 10.0, 0.5, 0.5)
_R_TRACK = 2.0
#: The fallback's energy-law gains (kp, kd, ke) per system: the best of a grid for catching the arm
#: from 64 seeded random states (angles anywhere, rates up to 6 rad/s) within 10 s, 39/64 for the
#: acrobot and 17/64 for the pendubot (EnergySwingUp's defaults, tuned for the nominal score, catch
#: 20/64 and 6/64).
RECOVERY_GAINS = {"acrobot": (5.0, 12.0, 30.0), "pendubot": (120.0, 6.0, 5.0)}


def _matrix(name, value, n):
    try:
        W = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a symmetric positive semi-definite {n}x{n} matrix or {n} diagonal "
                         f"entries >= 0, got {value!r}") from None
    if W.shape == (n,):
        W = np.diag(W)
    if W.shape != (n, n) or not np.all(np.isfinite(W)) or not np.allclose(W, W.T, rtol=0.0, atol=1e-12) \
            or np.linalg.eigvalsh(0.5 * (W + W.T))[0] < -1e-12:
        raise ValueError(f"{name} must be a symmetric positive semi-definite {n}x{n} matrix or {n} diagonal "
                         f"entries >= 0, got {np.asarray(value).tolist()}")
    return 0.5 * (W + W.T)


def _trajectory(value):
    if not isinstance(value, Trajectory):
        try:
            value = Trajectory(*value)
        except TypeError:
            raise ValueError("trajectory must be a Trajectory (t, x, u) or a (t, x, u) tuple") from None
    t, x, u = (np.array(a, dtype=float) for a in value)
    n = len(t)
    if n < 2 or t.shape != (n,) or x.shape != (n, 4) or u.shape != (n, 2):
        raise ValueError(f"trajectory must have t (N,), x (N, 4), u (N, 2) with N >= 2, got shapes "
                         f"{t.shape}, {x.shape}, {u.shape}")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        raise ValueError("trajectory must be finite")
    dt = float(t[1] - t[0])
    if dt <= 0.0 or not np.allclose(np.diff(t), dt, rtol=1e-9, atol=1e-12):
        raise ValueError(f"trajectory's time must be evenly spaced and increasing, got steps from "
                         f"{np.min(np.diff(t)):g} to {np.max(np.diff(t)):g} s")
    for a in (t, x, u):
        a.flags.writeable = False
    return Trajectory(t, x, u), dt


def tvlqr_gains(arm, trajectory, active, Q, R, Qf=None):
    """The time-varying LQR gains along ``trajectory`` (see the module docstring).

    Parameters
    ----------
    arm : Arm
        The model.
    trajectory : Trajectory
        ``N + 1`` nodes, evenly spaced by ``dt``.
    active : int
        Index of the driven joint.
    Q : ndarray, shape (4, 4)
        State weight per step.
    R : float
        Torque weight per step (1/(N m)^2).
    Qf : ndarray, shape (4, 4), optional
        Terminal weight; default the discrete algebraic Riccati solution at the last node.

    Returns
    -------
    K : ndarray, shape (N, 4)
        Gains (N m/rad, N m s/rad) of steps ``0 .. N-1``.
    P : ndarray, shape (N + 1, 4, 4)
        The cost-to-go matrices.
    """
    t, x, u = trajectory
    dt = float(t[1] - t[0])
    Fx, Fu = rk4_jacobians(arm.params, x, u, dt)            # every node, the last for the default Qf
    b = Fu[:, :, active]
    if Qf is None:
        import scipy.linalg

        Qf = scipy.linalg.solve_discrete_are(Fx[-1], b[-1][:, None], Q, np.array([[R]]))
    N = len(t) - 1
    K = np.empty((N, 4))
    P = np.empty((N + 1, 4, 4))
    P[N] = Qf
    for k in range(N - 1, -1, -1):
        A, bk, Pn = Fx[k], b[k], P[k + 1]
        Pb = Pn @ bk
        K[k] = (Pb @ A) / (R + bk @ Pb)
        Pk = Q + A.T @ Pn @ (A - np.outer(bk, K[k]))
        P[k] = 0.5 * (Pk + Pk.T)
    return K, P


class TVLQR(Controller):
    """Time-varying LQR along a nominal swing-up, then the upright LQR; energy re-swing as the fallback.

    Parameters
    ----------
    trajectory : Trajectory or (t, x, u)
        The nominal in twolink's angles: ``t`` (N+1,) evenly spaced (s),
        ``x`` (N+1, 4) ``(q1, q2, qd1, qd2)`` (rad, rad/s), ``u`` (N+1, 2)
        held torques (N m), 0 on the passive joint.
        :func:`twolink.realaigym.trajectory` gives the shipped ones.
    system : {"acrobot", "pendubot"}
        Which joint is driven.
    Q : array_like, shape (4,) or (4, 4)
        Tracking state weight per step, order ``(q1, q2, qd1, qd2)``.
    R : float
        Tracking torque weight per step (1/(N m)^2).
    Qf : array_like, shape (4,) or (4, 4), optional
        Terminal weight of the Riccati recursion; default the discrete
        algebraic Riccati solution at the last node.
    Q_up, R_up : optional
        Weights of the upright LQR (as :class:`EnergySwingUp`'s ``Q``, ``R``).
    rho : float, optional
        Region-of-attraction level of the upright LQR; default estimated
        (:func:`~twolink.control.swingup.estimate_rho`).
    early_balance : bool
        Hand over to the upright LQR as soon as ``dx^T S dx < rho``.
    fallback : bool
        Re-swing with energy pumping when off the nominal or outside the
        upright's region (module docstring); False: track, then balance, whatever happens.
    fallback_error : (float, float)
        Angle (rad) and rate (rad/s) errors off the nominal that start the re-swing.
    fallback_level : float
        Balance gives way to swinging past ``dx^T S dx > fallback_level rho`` (>= 1).
    swing_gains : (float, float, float), optional
        The fallback energy law's ``(kp, kd, ke)``; default :data:`RECOVERY_GAINS`
        (tuned for catching the arm from anywhere, not for the nominal score).
    torque_limit : float
        ``|tau_a|`` bound (N m), default 6.
    model : Arm, optional
        The arm the gains are designed for; default the simulated arm.

    Attributes
    ----------
    K : ndarray, shape (N, 4)
        The time-varying gains (after :meth:`design`).
    P : ndarray, shape (N + 1, 4, 4)
        The cost-to-go matrices.
    upright : EnergySwingUp
        The balance and the fallback.
    """

    phase = "track"
    kernel_kind = L.TVLQR

    def __init__(self, trajectory, system: str = "acrobot", *, Q=_Q_TRACK, R=_R_TRACK, Qf=None, Q_up=None,
                 R_up=None, rho=None, early_balance: bool = False, fallback: bool = True,
                 fallback_error=(1.0, 6.0), fallback_level: float = 3.0, swing_gains=None,
                 torque_limit: float = 6.0, model=None):
        super().__init__(model)
        if system not in SWINGUP_SYSTEMS:
            raise ValueError(f"system must be one of {sorted(SWINGUP_SYSTEMS)}, got {system!r}")
        self.system = system
        self.active = SWINGUP_SYSTEMS[system]
        self.trajectory, self.dt = _trajectory(trajectory)
        passive = 1 - self.active
        if np.any(self.trajectory.u[:, passive] != 0.0):
            raise ValueError(f"trajectory drives the passive joint {passive + 1} of the {system}; its torque must be 0")
        self.Q = _matrix("Q", Q, 4)
        try:
            self.R = float(R)
        except (TypeError, ValueError):
            raise ValueError(f"R must be a number > 0, got {R!r}") from None
        if not np.isfinite(self.R) or self.R <= 0.0:
            raise ValueError(f"R must be a finite number > 0, got {R!r}")
        self.Qf = None if Qf is None else _matrix("Qf", Qf, 4)
        kw = {} if Q_up is None else {"Q": Q_up}
        if R_up is not None:
            kw["R"] = R_up
        gains = RECOVERY_GAINS[system] if swing_gains is None else swing_gains
        try:
            kp, kd, ke = gains
        except (TypeError, ValueError):
            raise ValueError(f"swing_gains must be (kp, kd, ke), got {swing_gains!r}") from None
        self.upright = EnergySwingUp(system, kp=kp, kd=kd, ke=ke, smoothing=0.0, rho=rho, fallback=fallback_level,
                                     torque_limit=torque_limit, model=model, **kw)
        self.torque_limit = self.upright.torque_limit
        self.fallback_level = self.upright.fallback
        self.early_balance = bool(early_balance)
        self.fallback = bool(fallback)
        err = np.array(fallback_error, dtype=float)
        if err.shape != (2,) or not np.all(err > 0.0):
            raise ValueError(f"fallback_error must be (angle rad, rate rad/s), both > 0, got {fallback_error!r}")
        self.fallback_error = err
        self.K = self.P = None
        self._for = None
        self._t0 = 0.0
        self._phase = None

    # -------------------------------------------------------------- design
    def design(self, arm):
        """The gains for ``arm`` (or ``model``): ``(K, P)``; also designs the upright LQR."""
        model = self._model(arm)
        self.upright.design(arm)
        if self._for != model.params:
            self.K, self.P = tvlqr_gains(model, self.trajectory, self.active, self.Q, self.R, self.Qf)
            self.K.flags.writeable = False
            self._for = model.params
        return self.K, self.P

    @property
    def steps(self) -> int:
        """Number of tracked steps ``N``."""
        return len(self.trajectory.t) - 1

    def index(self, t: float) -> int:
        """The trajectory step of time ``t`` (s) after the reset: ``round((t - t0) / dt)``."""
        return int(round((t - self._t0) / self.dt))

    # --------------------------------------------------------- interface
    def reset(self, arm, t, q, qd):
        self.design(arm)
        self._t0 = float(t)
        self._phase = np.full(np.shape(q)[:-1], _TRACK, dtype=np.int64)
        self.phase = "track"

    def torque(self, arm, t, q, qd, f_contact, dt):
        K, _ = self.design(arm)
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        shape = q.shape[:-1]
        if self._phase is None or self._phase.shape != shape:
            self._phase = np.full(shape, _TRACK, dtype=np.int64)
        ph = self._phase
        up = self.upright
        v = up.cost_to_go(q, qd)
        k = self.index(t)
        tracking = k < self.steps
        tr = self.trajectory
        kk = min(max(k, 0), self.steps - 1)
        dq = wrap_angle(q - tr.x[kk, :2])
        dv = qd - tr.x[kk, 2:]
        far = (np.max(np.abs(dq), axis=-1) > self.fallback_error[0]) | \
            (np.max(np.abs(dv), axis=-1) > self.fallback_error[1])
        # phase changes, every arm its own
        ph = np.where((ph == _TRACK) & self.early_balance & (v < up.rho), _BALANCE, ph)
        if self.fallback:
            ph = np.where((ph == _TRACK) & far, _SWING, ph)
        if not tracking:
            end = _SWING if self.fallback else _BALANCE
            near = v < self.fallback_level * up.rho
            ph = np.where((ph == _TRACK) & near, _BALANCE, np.where(ph == _TRACK, end, ph))
        if self.fallback:
            ph = np.where((ph == _BALANCE) & (v > self.fallback_level * up.rho), _SWING, ph)
        ph = np.where((ph == _SWING) & (v < up.rho), _BALANCE, ph)
        self._phase = ph
        g = K[kk]      # written out, not a matmul: a batch gives each arm the bits of its single run
        u_track = np.clip(tr.u[kk, self.active] - (dq[..., 0] * g[0] + dq[..., 1] * g[1] + dv[..., 0] * g[2]
                                                   + dv[..., 1] * g[3]), -self.torque_limit, self.torque_limit)
        tau = np.zeros(np.broadcast_shapes(q.shape, qd.shape))
        tau[..., self.active] = u_track
        tau = np.where((ph == _BALANCE)[..., None], up.balance_torque(q, qd), tau)
        if np.any(ph == _SWING):
            tau = np.where((ph == _SWING)[..., None], up.swing_torque(arm, q, qd), tau)
        if ph.ndim == 0:
            self.phase = PHASE_NAMES[int(ph)]
        return tau

    # ------------------------------------------------------------ kernels
    def _table(self):
        """The per-step table, TV_ROW columns a step (gain, nominal state, nominal torque), flattened."""
        tr = self.trajectory
        T = np.zeros((self.steps, L.TV_ROW))
        T[:, 0:4] = self.K
        T[:, 4:8] = tr.x[:-1]
        T[:, 8] = tr.u[:-1, self.active]
        return T.ravel()

    def kernel_spec(self, batch_shape):
        if not self._compiled(TVLQR) or self.K is None or self.upright.K is None:
            return None
        B = int(np.prod(batch_shape)) if batch_shape else 1
        if self._phase is not None and self._phase.shape != tuple(batch_shape):
            return None
        key = (self.K, self.upright.K, self._t0, bool(batch_shape))

        def build():
            row = np.zeros(L.TV_TABLE + L.TV_ROW * self.steps)
            row[L.TV_T0], row[L.TV_DT], row[L.TV_N] = self._t0, self.dt, self.steps
            row[L.TV_EARLY], row[L.TV_FALLBACK] = float(self.early_balance), float(self.fallback)
            row[L.TV_ERR_Q], row[L.TV_ERR_V] = self.fallback_error
            row[L.TV_LEVEL], row[L.TV_REPORT] = self.fallback_level, 0.0 if batch_shape else 1.0
            row[L.TV_ES:L.TV_ES + L.ES_SIZE] = self.upright.kernel_row(False)
            row[L.TV_TABLE:] = self._table()
            return row

        row = self._kernel_tables(key, build)
        C = np.broadcast_to(row, (B, len(row)))
        integ = np.zeros((B, 2))
        if self._phase is not None:
            integ[:, 1] = self._phase.reshape(B)
        code = int(self._phase) if (self._phase is not None and not batch_shape) else 0
        return KernelSpec(L.TVLQR, np.ascontiguousarray(C), None, code, integ)

    def kernel_update(self, phase, integral, ticked):
        super().kernel_update(phase, integral, ticked)
        if integral is not None:
            self._phase = np.array(int(integral[1]))
        elif self._phase is not None and self._phase.ndim == 0:
            self._phase = np.array(phase)

    def describe(self):
        return {"type": "TVLQR", "system": self.system, "active_joint": self.active + 1, "steps": self.steps,
                "dt": self.dt, "duration": self.steps * self.dt, "Q": self.Q.tolist(), "R": self.R,
                "Qf": None if self.Qf is None else self.Qf.tolist(), "early_balance": self.early_balance,
                "fallback": self.fallback, "fallback_error": self.fallback_error.tolist(),
                "fallback_level": self.fallback_level, "torque_limit": self.torque_limit,
                "upright": self.upright.describe()}
