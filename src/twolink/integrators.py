"""Fixed-step integrators and :func:`step`, the pure physics transition.

Each stepper advances ``(q, qd)`` by ``h`` with the motor torque held
constant (zero-order hold) and the environment's contact forces evaluated at
every stage, through the numpy dynamics of :mod:`twolink._model`.
"""

from __future__ import annotations

import numpy as np

from . import _model
from ._model import Params
from .arm import Arm
from .env import Env, contact_force
from .errors import SimulationError

__all__ = ["INTEGRATORS", "STEPPERS", "step", "check_integrator"]

INTEGRATORS = ("rk4", "semi-implicit-euler", "dop853")


def _accel(p: Params, arm, env, q, qd, tau):
    return _model.forward_dynamics(p, q, qd, tau, contact_force(arm, env, q, qd))


def _rk4(p, arm, env, q, qd, tau, h):
    a1 = _accel(p, arm, env, q, qd, tau)
    q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
    a2 = _accel(p, arm, env, q2, v2, tau)
    q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
    a3 = _accel(p, arm, env, q3, v3, tau)
    q4, v4 = q + h * v3, qd + h * a3
    a4 = _accel(p, arm, env, q4, v4, tau)
    q_new = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
    qd_new = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, qd_new


def _semi_implicit_euler(p, arm, env, q, qd, tau, h):
    qd_new = qd + h * _accel(p, arm, env, q, qd, tau)
    return q + h * qd_new, qd_new


def _dop853(p, arm, env, q, qd, tau, h, rtol=1e-11, atol=1e-12):
    from scipy.integrate import solve_ivp

    shape = q.shape

    def rhs(_t, y):
        yy = y.reshape(shape[:-1] + (4,))
        qq, vv = yy[..., :2], yy[..., 2:]
        return np.concatenate([vv, _accel(p, arm, env, qq, vv, tau)], axis=-1).ravel()

    y0 = np.concatenate([q, qd], axis=-1).ravel()
    sol = solve_ivp(rhs, (0.0, h), y0, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover - scipy reports a failure
        raise SimulationError(f"dop853 failed: {sol.message}")
    y = sol.y[:, -1].reshape(shape[:-1] + (4,))
    return y[..., :2].copy(), y[..., 2:].copy()


STEPPERS = {"rk4": _rk4, "semi-implicit-euler": _semi_implicit_euler, "dop853": _dop853}


def check_integrator(integrator):
    """``integrator`` if it names one of :data:`INTEGRATORS`, else a ``ValueError`` listing them."""
    if integrator not in STEPPERS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    return integrator


def step(arm: Arm, q, qd, tau, dt: float, env: Env | None = None, integrator: str = "rk4", substeps: int = 1):
    """Advance the physics by ``dt`` with the motor torque held constant.

    This is the pure transition function: no controller, no state kept.

    Parameters
    ----------
    arm : Arm
    q, qd : array_like, shape (..., 2)
        Joint angles (rad) and rates (rad/s) at the start.
    tau : array_like, shape (..., 2)
        Motor torques held over the step (N m).
    dt : float
        Step (s), > 0.
    env : Env, optional
        Contacts, evaluated inside the integrator.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
    substeps : int
        Equal substeps per ``dt``, >= 1.

    Returns
    -------
    q, qd : ndarray, shape (..., 2)
        State after ``dt``.
    """
    stepper = STEPPERS[check_integrator(integrator)]
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    tau = np.broadcast_to(np.asarray(tau, dtype=float), np.broadcast_shapes(q.shape, qd.shape))
    q, qd = np.broadcast_arrays(q, qd)
    h = dt / substeps
    p = arm.params
    for _ in range(substeps):
        q, qd = stepper(p, arm, env, q, qd, tau, h)
    return q, qd
