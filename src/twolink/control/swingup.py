"""Energy swing-up of the underactuated arm (acrobot, pendubot), handing over to an upright LQR.

The swing-up phase is collocated partial feedback linearisation (Spong 1994,
1995) of the *active* joint ``a`` (joint 2 for the acrobot, joint 1 for the
pendubot), with the passive joint ``p``::

    M_pp qdd_p + M_pa qdd_a + h_p = 0           (no torque on the passive joint)
    tau_a = (M_aa - M_ap M_pa / M_pp) v + h_a - M_ap h_p / M_pp

so that ``qdd_a = v`` exactly, ``h = C(q, qd) qd + G(q)``. The outer loop
``v`` shapes the energy ``E = T + V`` towards the upright energy ``E_up``
(``Et = E - E_up``):

* acrobot (Spong 1995, Tedrake's *Underactuated Robotics* ch. 3):
  ``v = -kp q2 - kd qd2 + ke Et qd1``; driving the elbow in phase with the
  shoulder's swing (the sign of ``Et`` flips it once the energy is too high)
  pumps energy into the passive shoulder;
* pendubot (the energy law of Fantoni, Lozano and Spong 2000, written through
  the collocated linearisation): ``v = -kp wrap(q1 - pi/2) - kd qd1 - ke Et qd1``:
  since ``dE/dt = qd1 tau1`` with the elbow passive, the ``-ke Et qd1`` term
  moves the energy towards ``E_up`` while the PD term keeps the shoulder
  near upright, so the elbow rides up on the homoclinic orbit.

The command is clipped to ``|tau_a| <= torque_limit``; the passive joint's
torque is exactly 0 at every call.

The balance phase is an LQR about the upright equilibrium ``q = (pi/2, 0)``
(twolink's angles) for the dynamics linearised with :meth:`twolink.Arm.linearize`
and only the active joint's column of ``B``. It takes over inside an estimated
region of attraction, the level set ``dx^T S dx < rho`` of the LQR's
cost-to-go ``S`` (the Riccati solution), ``dx = (wrap(q - q_up), qd)``.
``rho`` comes from :func:`estimate_rho`: the largest level for which every
sampled state of the set converges under the saturated nonlinear closed loop
(see its docstring). Once balancing, the controller goes back to swinging
only if ``dx^T S dx`` grows past ``fallback * rho``. In a batch each arm has
its own phase.

The law is compiled (:mod:`twolink._kernels.swingup`, kind ``ENERGY_SWINGUP``),
so whole runs and batches of it run in the compiled loops.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _model
from .._kernels import layout as L
from ..angles import wrap_angle
from .base import Controller, KernelSpec

__all__ = ["EnergySwingUp", "estimate_rho", "SWINGUP_SYSTEMS", "Q_UP"]

#: system -> index of the active joint.
SWINGUP_SYSTEMS = {"acrobot": 1, "pendubot": 0}
#: The upright equilibrium in twolink's angles (rad): q1 from world +x.
Q_UP = np.array([math.pi / 2, 0.0])

_DEFAULTS = {
    # outer-loop gains of the swing-up and the command filter's time constant (s), tuned for the RealAI
    # Score on the benchmark's arm by a seeded random search (docs/underactuated.md)
    "acrobot": {"kp": 16.39, "kd": 4.55, "ke": 54.66, "smoothing": 0.0024},
    "pendubot": {"kp": 67.75, "kd": 2.682, "ke": 4.555, "smoothing": 0.0},
}
_Q = (10.0, 10.0, 1.0, 1.0)
# (model parameters, active joint, Q, R, torque limit) -> the estimated rho
_RHO_CACHE: dict = {}
_R = 1.0


def _positive(name, value, allow_zero=False):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number {'>= 0' if allow_zero else '> 0'}, got {value!r}") from None
    if not math.isfinite(x) or x < 0.0 or (x == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {'>= 0' if allow_zero else '> 0'}, got {value!r}")
    return x


def _state_weight(value):
    """A symmetric positive semi-definite 4x4 state weight from a matrix or its four diagonal entries."""
    need = "a symmetric positive semi-definite 4x4 matrix or 4 diagonal entries >= 0"
    try:
        W = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"Q must be {need}, got {value!r}") from None
    if W.shape == (4,):
        W = np.diag(W)
    if W.shape != (4, 4) or not np.all(np.isfinite(W)) or not np.allclose(W, W.T, rtol=0.0, atol=1e-12) \
            or np.linalg.eigvalsh(0.5 * (W + W.T))[0] < -1e-12:
        raise ValueError(f"Q must be {need}, got {np.asarray(value).tolist()}")
    return 0.5 * (W + W.T)


def _upright_energy(p) -> float:
    """Potential energy of the upright pose (J), from the hanging pose: ``2 g1 + 2 g2``."""
    return float(_model.energy(p, Q_UP, np.zeros(2))[1])


def _lqr_design(arm, active, Q, R):
    """``(K, S)`` of the upright LQR with only the active joint's input: K shape (4,), S (4, 4)."""
    import scipy.linalg

    A, B = arm.linearize(Q_UP)
    b = B[:, [active]]
    S = scipy.linalg.solve_continuous_are(A, b, Q, np.array([[R]]))
    K = (b.T @ S / R).ravel()
    if not np.all(np.linalg.eigvals(A - b @ K[None, :]).real < 0.0):
        raise ValueError("the upright LQR does not stabilise the linearisation; check Q and R")
    return K, S


def _balance(K, active, limit, q, qd):
    """The saturated upright LQR (N m), shape (..., 2); the upright pose needs no holding torque."""
    dq = wrap_angle(q - Q_UP)
    # written out, not dx @ K: a batch then gives each arm the bits of its single run
    u = np.clip(-(dq[..., 0] * K[0] + dq[..., 1] * K[1] + qd[..., 0] * K[2] + qd[..., 1] * K[3]), -limit, limit)
    tau = np.zeros(q.shape)
    tau[..., active] = u
    return tau


def estimate_rho(arm, active, K, S, limit, *, samples: int = 200, duration: float = 4.0, dt: float = 0.002,
                 seed: int = 0, rho_max: float = 50.0, iters: int = 12, tol: float = 1e-3):
    """Estimate the region of attraction ``dx^T S dx < rho`` of the saturated upright LQR, by sampling.

    For a trial level ``rho``, ``samples`` states are drawn uniformly in the
    ellipsoid (with a seeded generator: the same draw for every level, scaled)
    and the nonlinear closed loop (the model's exact dynamics, the torque
    clipped to ``limit`` on the active joint and 0 on the passive one) is
    integrated from each with RK4 at ``dt`` for ``duration``. The level is
    accepted when every sample ends with ``dx^T S dx < tol rho`` and never
    left the ball ``dx^T S dx < 4 rho`` on the way (a generous but bounded
    transient). ``rho`` is the largest accepted level found by bisection on
    ``[0, rho_max]``; the sampling makes it an estimate (a sample-based inner
    check, not a certificate), which is why the controller also has a
    fallback to swinging.

    Parameters
    ----------
    arm : Arm
        The model.
    active : int
        Index of the active joint (0 or 1).
    K : ndarray, shape (4,)
        The LQR gain on ``(dq1, dq2, qd1, qd2)``.
    S : ndarray, shape (4, 4)
        The cost-to-go matrix.
    limit : float
        Torque limit (N m).

    Returns
    -------
    float
        ``rho`` (units of the cost-to-go, rad^2-weighted by ``S``).
    """
    p = arm.params
    rng = np.random.default_rng(seed)
    z = rng.standard_normal((samples, 4))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    z *= rng.uniform(0.0, 1.0, (samples, 1)) ** 0.25           # uniform in the unit 4-ball
    z[: samples // 4] /= np.linalg.norm(z[: samples // 4], axis=1, keepdims=True)   # and a quarter on its surface
    L = np.linalg.cholesky(S)                                      # S = L L^T; x = L^-T z has x^T S x = |z|^2
    unit = np.linalg.solve(L.T, z.T).T
    steps = int(round(duration / dt))

    def f(q, qd):
        return qd, _model.forward_dynamics(p, q, qd, _balance(K, active, limit, q, qd))

    def converges(rho):
        x = math.sqrt(rho) * unit
        q, qd = Q_UP + x[:, :2], x[:, 2:].copy()
        worst = 0.0
        for _ in range(steps):
            k1q, k1v = f(q, qd)
            k2q, k2v = f(q + 0.5 * dt * k1q, qd + 0.5 * dt * k1v)
            k3q, k3v = f(q + 0.5 * dt * k2q, qd + 0.5 * dt * k2v)
            k4q, k4v = f(q + dt * k3q, qd + dt * k3v)
            q = q + dt / 6.0 * (k1q + 2 * k2q + 2 * k3q + k4q)
            qd = qd + dt / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
            dx = np.concatenate([wrap_angle(q - Q_UP), qd], axis=-1)
            v = np.einsum("bi,ij,bj->b", dx, S, dx)
            worst = max(worst, float(np.max(v)))
            if not np.isfinite(worst) or worst > 4.0 * rho:
                return False
        return bool(np.all(v < tol * rho))

    lo, hi = 0.0, rho_max
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if converges(mid) else (lo, mid)
    return lo


class EnergySwingUp(Controller):
    """Energy-pumping swing-up of the acrobot or the pendubot, with an LQR balance at the top.

    See the module docstring for the laws. The gains and the region of
    attraction are computed at :meth:`reset` for ``model`` (or the simulated
    arm), and again when its parameters change.

    Parameters
    ----------
    system : {"acrobot", "pendubot"}
        ``"acrobot"``: joint 1 passive, joint 2 driven; ``"pendubot"``: the reverse.
    kp, kd : float, optional
        PD gains of the active joint's outer loop (1/s^2, 1/s); defaults per system.
    ke : float, optional
        Energy-shaping gain (1/(J s)... per the law; defaults per system).
    Q : array_like, shape (4,) or (4, 4)
        State weight of the upright LQR, order ``(q1, q2, qd1, qd2)``.
    R : float
        Torque weight of the upright LQR (1/(N m)^2).
    rho : float, optional
        Level of the LQR's region of attraction; default: :func:`estimate_rho`.
    smoothing : float
        Time constant (s) of a first-order filter on the command,
        ``tau <- tau + dt / (smoothing + dt) (tau_law - tau)``: the hand-off
        and the clipping would otherwise jump, which the benchmark's torque
        smoothness criterion punishes hard. 0: no filter; default per system.
    fallback : float
        Back to swinging when ``dx^T S dx > fallback * rho`` (>= 1).
    torque_limit : float
        ``|tau_a|`` bound (N m), default 6 (the benchmark's).
    model : Arm, optional
        The arm the laws compute with; default the simulated arm.

    Attributes
    ----------
    active : int
        Index of the driven joint.
    K : ndarray, shape (4,)
        The upright LQR's gain (N m/rad, N m s/rad).
    S : ndarray, shape (4, 4)
        Its cost-to-go matrix.
    rho : float
        The region-of-attraction level in use.
    E_up : float
        The upright energy (J), from the hanging pose.
    """

    phase = "swing"
    kernel_kind = L.ENERGY_SWINGUP

    def __init__(self, system: str = "acrobot", *, kp=None, kd=None, ke=None, Q=_Q, R=_R, rho=None,
                 smoothing=None, fallback: float = 3.0, torque_limit: float = 6.0, model=None):
        super().__init__(model)
        if system not in SWINGUP_SYSTEMS:
            raise ValueError(f"system must be one of {sorted(SWINGUP_SYSTEMS)}, got {system!r}")
        self.system = system
        self.active = SWINGUP_SYSTEMS[system]
        d = _DEFAULTS[system]
        self.kp = _positive("kp", d["kp"] if kp is None else kp, allow_zero=True)
        self.kd = _positive("kd", d["kd"] if kd is None else kd, allow_zero=True)
        self.ke = _positive("ke", d["ke"] if ke is None else ke, allow_zero=True)
        self.Q = _state_weight(Q)
        self.R = _positive("R", R)
        self._rho_given = None if rho is None else _positive("rho", rho)
        self.smoothing = _positive("smoothing", d["smoothing"] if smoothing is None else smoothing,
                                   allow_zero=True)
        self.fallback = _positive("fallback", fallback)
        if self.fallback < 1.0:
            raise ValueError(f"fallback must be >= 1, got {fallback!r}")
        self.torque_limit = _positive("torque_limit", torque_limit)
        self.K = self.S = None
        self.rho = self._rho_given
        self.E_up = None
        self._for = None
        self._tau = None          # the filtered command
        self._phase = None        # each arm's phase code (0 swing, 1 balance), None before the first call

    # -------------------------------------------------------------- design
    def design(self, arm):
        """Design the upright LQR and its region of attraction for ``arm`` (or ``model``); returns ``(K, S, rho)``."""
        model = self._model(arm)
        if self._for == model.params:
            return self.K, self.S, self.rho
        self.K, self.S = _lqr_design(model, self.active, self.Q, self.R)
        if self._rho_given is not None:
            self.rho = self._rho_given
        else:
            key = (model.params, self.active, self.Q.tobytes(), self.R, self.torque_limit)
            if key not in _RHO_CACHE:        # the estimate takes a few seconds; it depends on these alone
                _RHO_CACHE[key] = estimate_rho(model, self.active, self.K, self.S, self.torque_limit)
            self.rho = _RHO_CACHE[key]
        self.E_up = _upright_energy(model.params)
        self._for = model.params
        return self.K, self.S, self.rho

    def cost_to_go(self, q, qd):
        """``dx^T S dx`` at the state(s), shape (...) (after :meth:`design`)."""
        dx = np.concatenate([wrap_angle(np.asarray(q, float) - Q_UP), np.asarray(qd, float)], axis=-1)
        # summed in a fixed order, not einsum: a batch then gives each arm the bits of its single run
        return sum(dx[..., i] * self.S[i, j] * dx[..., j] for i in range(4) for j in range(4))

    def balance_torque(self, q, qd):
        """The saturated upright LQR's torque (N m), shape (..., 2), 0 on the passive joint (after :meth:`design`)."""
        return _balance(self.K, self.active, self.torque_limit, np.asarray(q, float), np.asarray(qd, float))

    def energy(self, arm, q, qd):
        """Total energy ``T + V`` (J) of the model at the state(s), from the hanging pose."""
        kin, pot = _model.energy(self._model(arm).params, np.asarray(q, float), np.asarray(qd, float))
        return kin + pot

    def swing_torque(self, arm, q, qd):
        """The energy-pumping law's torque (N m), shape (..., 2), clipped; 0 on the passive joint."""
        p = self._model(arm).params
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        m11, m12, m22 = _model.mass_terms(p, q)
        c1, c2 = _model.coriolis_terms(p, q, qd)
        g1, g2 = _model.gravity_terms(p, q)
        h1, h2 = c1 + g1, c2 + g2
        kin, pot = _model.energy(p, q, qd)
        Et = kin + pot - self.E_up
        tau = np.zeros(np.broadcast_shapes(q.shape, qd.shape))
        if self.active == 1:      # acrobot: joint 1 passive
            v = -self.kp * wrap_angle(q[..., 1]) - self.kd * qd[..., 1] + self.ke * Et * qd[..., 0]
            u = (m22 - m12 * m12 / m11) * v + h2 - m12 * h1 / m11
        else:                     # pendubot: joint 2 passive
            v = -self.kp * wrap_angle(q[..., 0] - Q_UP[0]) - self.kd * qd[..., 0] - self.ke * Et * qd[..., 0]
            u = (m11 - m12 * m12 / m22) * v + h1 - m12 * h2 / m22
        tau[..., self.active] = np.clip(u, -self.torque_limit, self.torque_limit)
        return tau

    # --------------------------------------------------------- interface
    def reset(self, arm, t, q, qd):
        self.design(arm)
        self.phase = "swing"
        self._tau = None
        self._phase = None

    def torque(self, arm, t, q, qd, f_contact, dt):
        tau = self._law(arm, q, qd)
        if self.smoothing > 0.0 and self._tau is not None and self._tau.shape == tau.shape:
            tau = self._tau + dt / (self.smoothing + dt) * (tau - self._tau)
        self._tau = tau
        return tau

    def _law(self, arm, q, qd):
        K, S, rho = self.design(arm)
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        v = self.cost_to_go(q, qd)
        ph = self._phase
        if ph is None or ph.shape != v.shape:
            ph = np.zeros(v.shape, dtype=np.int64)
        # each arm its own phase: swing -> balance inside rho, back past fallback * rho
        ph = np.where((ph == 0) & (v < rho), 1, np.where((ph == 1) & (v > self.fallback * rho), 0, ph))
        self._phase = ph
        if ph.ndim == 0:
            self.phase = L.PHASES[L.ENERGY_SWINGUP][int(ph)]
            if ph == 1:
                return _balance(K, self.active, self.torque_limit, q, qd)
            return self.swing_torque(arm, q, qd)
        return np.where((ph == 1)[..., None], _balance(K, self.active, self.torque_limit, q, qd),
                        self.swing_torque(arm, q, qd))

    # ------------------------------------------------------------ kernels
    def kernel_row(self, report: bool) -> np.ndarray:
        """The law's numbers in the ``ES_`` layout (after :meth:`design`), shape (ES_SIZE,)."""
        row = np.zeros(L.ES_SIZE)
        row[L.ES_ACTIVE] = self.active
        row[L.ES_KP], row[L.ES_KD], row[L.ES_KE], row[L.ES_E_UP] = self.kp, self.kd, self.ke, self.E_up
        row[L.ES_K:L.ES_K + 4] = self.K
        row[L.ES_S:L.ES_S + 16] = self.S.ravel()
        row[L.ES_RHO], row[L.ES_FALLBACK], row[L.ES_LIMIT] = self.rho, self.fallback, self.torque_limit
        row[L.ES_SMOOTHING], row[L.ES_REPORT] = self.smoothing, 1.0 if report else 0.0
        return row

    def kernel_spec(self, batch_shape):
        if not self._compiled(EnergySwingUp) or self.K is None:
            return None
        B = int(np.prod(batch_shape)) if batch_shape else 1
        if self._phase is not None and self._phase.shape != tuple(batch_shape):
            return None
        C = np.tile(self.kernel_row(not batch_shape), (B, 1))
        integ = np.zeros((B, 2))
        if self._phase is None:
            integ[:, 1] = -1.0                                  # fresh: no command to filter yet
        else:
            integ[:, 1] = self._phase.reshape(B)
            if self._tau is not None:
                integ[:, 0] = np.broadcast_to(self._tau, tuple(batch_shape) + (2,)).reshape(B, 2)[:, self.active]
        code = int(self._phase) if (self._phase is not None and not batch_shape) else 0
        return KernelSpec(L.ENERGY_SWINGUP, C, None, code, integ)

    def kernel_update(self, phase, integral, ticked):
        super().kernel_update(phase, integral, ticked)
        if integral is not None:              # one arm (the lab's stepper): the filter and the arm's phase
            i1, i2 = float(integral[0]), float(integral[1])
            if i2 >= 0.0:
                self._phase = np.array(int(i2))
                tau = np.zeros(2)
                tau[self.active] = i1
                self._tau = tau
        elif self._phase is not None and self._phase.ndim == 0:
            self._phase = np.array(phase)

    def describe(self):
        return {"type": "EnergySwingUp", "system": self.system, "active_joint": self.active + 1,
                "kp": self.kp, "kd": self.kd, "ke": self.ke, "Q": self.Q.tolist(), "R": self.R,
                "rho": self.rho, "smoothing": self.smoothing,
                "fallback": self.fallback, "torque_limit": self.torque_limit,
                "K": None if self.K is None else self.K.tolist()}
