"""Swing-up trajectories of the underactuated arm by iterative LQR (iLQR) on twolink's exact model.

The problem is the RealAIGym protocol's: start hanging at rest, a torque held
over each step of ``dt`` (0.002 s) and integrated with RK4, ``|tau| <= 6`` N m
on the active joint ``a`` and exactly 0 on the passive one, and reach the
upright at rest at the horizon's end, where an upright LQR takes over.

The torque is part of the state, ``z = (q1, q2, qd1, qd2, u)`` with ``u`` the
active joint's torque (N m), and the decision is its rate ``w = du/dt``
(N m/s)::

    x[k+1] = rk4(x[k], tau = u[k] e_a, dt),   u[k+1] = u[k] + dt w[k]

so the benchmark's torque smoothness (the spread of the step-to-step torque
changes) is a cost on ``w``, and the torque starts and ends at 0. The cost is
shaped by the benchmark's criteria (:mod:`twolink.realaigym.criteria`), each
step weighted by ``dt``::

    l = dt (r_u u^2 + r_w w^2 + q_v |qd|^2 + q_e sabs(qd_a u) + q_lim max(0, |u| - u_lim)^2)

(tau cost, smoothness, velocity cost, the motor's work with a smooth
``sabs(s) = sqrt(s^2 + eps^2) - eps``, and a penalty that keeps the torque
inside its limit) and the terminal cost ``(x_N - x_up)^T Qf (x_N - x_up) +
qf_u u_N^2``. The swing-up time is the horizon, chosen by a sweep
(``scripts/swingup_trajectories.py``).

The derivatives of one RK4 step are exact: the chain rule through the four
stages, each stage's Jacobian from :func:`twolink._model.linearize`
(:func:`rk4_jacobians`). The backward pass is the usual one (Gauss-Newton
cost Hessians, a Levenberg-Marquardt term on ``Q_ww``), and the forward pass
tries all line-search step sizes at once as one batch.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import _model

__all__ = ["rk4_step", "rk4_jacobians", "Weights", "Trajectory", "ilqr_swingup", "rollout", "X_UP"]

#: The upright state in twolink's angles, ``(q1, q2, qd1, qd2)`` (rad, rad/s).
X_UP = np.array([math.pi / 2, 0.0, 0.0, 0.0])
_I4 = np.eye(4)


def _f(p, x, tau):
    """``xdot = (qd, qdd)``, shape (..., 4)."""
    return np.concatenate([x[..., 2:], _model.forward_dynamics(p, x[..., :2], x[..., 2:], tau)], axis=-1)


def rk4_step(p, x, tau, dt):
    """One classical RK4 step of the arm with the torque held, shape (..., 4).

    Parameters
    ----------
    p : Params
        The arm's parameters (``Arm.params``).
    x : ndarray, shape (..., 4)
        ``(q1, q2, qd1, qd2)`` (rad, rad/s).
    tau : ndarray, shape (..., 2)
        Torques held over the step (N m).
    dt : float
        Step (s).
    """
    k1 = _f(p, x, tau)
    k2 = _f(p, x + 0.5 * dt * k1, tau)
    k3 = _f(p, x + 0.5 * dt * k2, tau)
    k4 = _f(p, x + dt * k3, tau)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_jacobians(p, x, tau, dt):
    """The exact Jacobians of :func:`rk4_step`: ``(Fx, Fu)``, shapes (..., 4, 4) and (..., 4, 2).

    Each stage ``k_i = f(x_i, tau)`` with ``x_i = x + c_i dt k_{i-1}`` has
    ``dk_i/dx = A_i (I + c_i dt dk_{i-1}/dx)`` and ``dk_i/du = A_i c_i dt
    dk_{i-1}/du + B_i``, with ``(A_i, B_i)`` the model's analytic
    linearisation at the stage.
    """
    def jac(xs):
        return _model.linearize(p, xs[..., :2], xs[..., 2:], tau)

    k1 = _f(p, x, tau)
    A, B = jac(x)
    dx1, du1 = A, B
    x2 = x + 0.5 * dt * k1
    k2 = _f(p, x2, tau)
    A, B = jac(x2)
    dx2, du2 = A @ (_I4 + 0.5 * dt * dx1), A @ (0.5 * dt * du1) + B
    x3 = x + 0.5 * dt * k2
    k3 = _f(p, x3, tau)
    A, B = jac(x3)
    dx3, du3 = A @ (_I4 + 0.5 * dt * dx2), A @ (0.5 * dt * du2) + B
    A, B = jac(x + dt * k3)
    dx4, du4 = A @ (_I4 + dt * dx3), A @ (dt * du3) + B
    Fx = _I4 + dt / 6.0 * (dx1 + 2.0 * dx2 + 2.0 * dx3 + dx4)
    Fu = dt / 6.0 * (du1 + 2.0 * du2 + 2.0 * du3 + du4)
    return Fx, Fu


class Weights(NamedTuple):
    """The iLQR cost's weights (see the module docstring), per unit of time of each step.

    The defaults are the RealAI Score's sensitivities to each criterion near the leaderboards'
    best entries, times 10 (:data:`twolink.realaigym.trajectories.WEIGHTS`): the score falls by
    about 0.144 per N^2 m^2 s of torque cost, 0.044 per J of energy and 0.0045 per rad^2/s of
    velocity cost there, and its smoothness term is a cost on the torque rate.
    """

    r_u: float = 1.44            # torque cost, per (N m)^2
    r_w: float = 7.4e-3          # torque rate (smoothness), per (N m/s)^2
    q_v: float = 0.045           # velocity cost, per (rad/s)^2
    q_e: float = 0.44            # motor work, per W
    eps_e: float = 0.05          # smoothing of |qd_a u| (W)
    q_lim: float = 1e4           # the torque-limit penalty, per (N m)^2
    u_lim: float = 5.9           # where the penalty starts (N m), inside the protocol's 6
    qf: tuple = (1e3, 1e3, 1e2, 1e2)     # terminal weights on (q1, q2, qd1, qd2)
    qf_u: float = 10.0           # terminal weight on the torque (the upright needs none)


class Trajectory(NamedTuple):
    """A nominal swing-up: time, states and held torques, in twolink's angles.

    Attributes
    ----------
    t : ndarray, shape (N + 1,)
        Time (s), ``k dt``.
    x : ndarray, shape (N + 1, 4)
        ``(q1, q2, qd1, qd2)`` (rad, rad/s), q1 from world +x.
    u : ndarray, shape (N + 1, 2)
        Torques (N m); ``u[k]`` is held from ``t[k]`` to ``t[k+1]`` (``u[N]``
        is the torque the trajectory ends with).
    """

    t: np.ndarray
    x: np.ndarray
    u: np.ndarray


def rollout(p, x0, u, dt):
    """States of the open-loop run from ``x0`` under the held torques ``u`` (N, 2): shape (N + 1, 4)."""
    x = np.empty((len(u) + 1, 4))
    x[0] = x0
    for k in range(len(u)):
        x[k + 1] = rk4_step(p, x[k], u[k], dt)
    return x


def _sabs(s, eps):
    r = np.sqrt(s * s + eps * eps)
    return r - eps, s / r, eps * eps / r ** 3


def _cost_terms(W, z, w, dt, active):
    """Running cost per step and its Gauss-Newton derivatives: l (K,), lz (K, 5), lw (K,), lzz (K, 5, 5), lww (K,)."""
    u, qd = z[:, 4], z[:, 2:4]
    s = qd[:, active] * u
    e, de, d2e = _sabs(s, W.eps_e)
    over = np.maximum(np.abs(u) - W.u_lim, 0.0)
    lval = dt * (W.r_u * u * u + W.r_w * w * w + W.q_v * np.sum(qd * qd, axis=1) + W.q_e * e + W.q_lim * over * over)
    K = len(z)
    lz = np.zeros((K, 5))
    lzz = np.zeros((K, 5, 5))
    ia = 2 + active
    ds = np.zeros((K, 5))
    ds[:, ia], ds[:, 4] = u, qd[:, active]
    lz[:, 2:4] = 2.0 * W.q_v * qd
    lz[:, 4] = 2.0 * W.r_u * u + 2.0 * W.q_lim * over * np.sign(u)
    lz += W.q_e * de[:, None] * ds
    lzz[:, 2, 2] = lzz[:, 3, 3] = 2.0 * W.q_v
    lzz[:, 4, 4] = 2.0 * W.r_u + 2.0 * W.q_lim * (over > 0.0)
    lzz += W.q_e * d2e[:, None, None] * ds[:, :, None] * ds[:, None, :]
    return lval, dt * lz, dt * 2.0 * W.r_w * w, dt * lzz, np.full(K, dt * 2.0 * W.r_w)


def _terminal(W, z, x_goal):
    dx = z[..., :4] - x_goal
    qf = np.asarray(W.qf, dtype=float)
    return np.sum(qf * dx * dx, axis=-1) + W.qf_u * z[..., 4] ** 2


def _total_cost(W, Z, Wr, dt, active, x_goal):
    """Total cost of trajectories ``Z`` (A, N + 1, 5) under rates ``Wr`` (A, N): shape (A,)."""
    u, qd = Z[:, :-1, 4], Z[:, :-1, 2:4]
    e = _sabs(qd[..., active] * u, W.eps_e)[0]
    over = np.maximum(np.abs(u) - W.u_lim, 0.0)
    run = dt * np.sum(W.r_u * u * u + W.r_w * Wr * Wr + W.q_v * np.sum(qd * qd, axis=-1) + W.q_e * e
                      + W.q_lim * over * over, axis=-1)
    return run + _terminal(W, Z[:, -1], x_goal)


def _forward(p, Z, Wr, kff, Kfb, alphas, dt, active):
    """The rollouts for every step size at once: Z (A, N + 1, 5), Wr (A, N)."""
    A_n, N = len(alphas), Wr.shape[-1]
    Zn = np.empty((A_n, N + 1, 5))
    Wn = np.empty((A_n, N))
    Zn[:, 0] = Z[0]
    tau = np.zeros((A_n, 2))
    for k in range(N):
        w = Wr[k] + alphas * kff[k] + (Zn[:, k] - Z[k]) @ Kfb[k]
        Wn[:, k] = w
        tau[:, active] = Zn[:, k, 4]
        Zn[:, k + 1, :4] = rk4_step(p, Zn[:, k, :4], tau, dt)
        Zn[:, k + 1, 4] = Zn[:, k, 4] + dt * w
    return Zn, Wn


def _backward(Fz, Fw, lz, lw, lzz, lww, Vz, Vzz, mu):
    """The Riccati-like backward pass; returns ``(kff (N,), Kfb (N, 5), dV)`` or None if ``Q_ww`` is not positive."""
    N = len(lw)
    kff = np.empty(N)
    Kfb = np.empty((N, 5))
    dV = 0.0
    for k in range(N - 1, -1, -1):
        A, b = Fz[k], Fw[k]
        Qz = lz[k] + A.T @ Vz
        Qw = lw[k] + b @ Vz
        VA = Vzz @ A
        Qzz = lzz[k] + A.T @ VA
        Qwz = b @ VA
        Qww = lww[k] + b @ Vzz @ b + mu
        if Qww <= 0.0:
            return None
        kff[k] = -Qw / Qww
        Kfb[k] = -Qwz / Qww
        dV += kff[k] * Qw
        Vz = Qz + Kfb[k] * Qww * kff[k] + Kfb[k] * Qw + Qwz * kff[k]
        Vzz = Qzz + Qww * np.outer(Kfb[k], Kfb[k]) + np.outer(Kfb[k], Qwz) + np.outer(Qwz, Kfb[k])
        Vzz = 0.5 * (Vzz + Vzz.T)
    return kff, Kfb, dV


def _linearize_aug(p, Z, dt, active):
    """Jacobians of the augmented step at every node: Fz (N, 5, 5), Fw (N, 5)."""
    N = len(Z) - 1
    tau = np.zeros((N, 2))
    tau[:, active] = Z[:-1, 4]
    Fx, Fu = rk4_jacobians(p, Z[:-1, :4], tau, dt)
    Fz = np.zeros((N, 5, 5))
    Fz[:, :4, :4] = Fx
    Fz[:, :4, 4] = Fu[:, :, active]
    Fz[:, 4, 4] = 1.0
    Fw = np.zeros((N, 5))
    Fw[:, 4] = dt
    return Fz, Fw


def ilqr_swingup(arm, active, duration, *, weights=None, dt=0.002, x0=(-math.pi / 2, 0.0, 0.0, 0.0),
                 x_goal=X_UP, w_init=None, iterations=300, tol=1e-9, torque_limit=6.0):
    """Optimise a swing-up of the underactuated ``arm`` by iLQR.

    Parameters
    ----------
    arm : Arm
        The model (its parameters are used exactly).
    active : int
        Index of the driven joint (1: acrobot, 0: pendubot).
    duration : float
        Horizon (s); ``N = round(duration / dt)`` steps.
    weights : Weights, optional
        The cost (module docstring); default ``Weights()``.
    dt : float
        Step (s), the protocol's 0.002.
    x0, x_goal : array_like, shape (4,)
        Start and goal states, twolink's angles (rad, rad/s).
    w_init : array_like, shape (N,), optional
        Initial torque rates (N m/s); default ``30 cos(2 pi 1.2 t)`` growing linearly over the
        horizon (a torque of up to 4 N m near the hanging arm's swing frequency).
    iterations : int
        Most iLQR iterations.
    tol : float
        Stop when the relative cost decrease of an accepted step is below this.
    torque_limit : float
        The hard bound (N m): the result's torque is clipped to it and the
        states re-simulated, so that the trajectory is exactly dynamic.

    Returns
    -------
    traj : Trajectory
        The optimised nominal (torque 0 on the passive joint).
    info : dict
        ``cost``, ``iterations``, ``converged``, ``clipped`` (N m of the
        largest excess clipped off) and ``w``, the optimised torque rates
        (N m/s, shape (N,)), a warm start for another solve.
    """
    p = arm.params
    N = int(round(duration / dt))
    x0 = np.asarray(x0, dtype=float)
    x_goal = np.asarray(x_goal, dtype=float)
    W = Weights() if weights is None else weights
    if w_init is None:
        t = np.arange(N) * dt
        # a gentle start: an oscillation near the hanging arm's natural frequency, growing
        w_init = 30.0 * np.cos(2.0 * math.pi * 1.2 * t) * np.minimum(1.0, t / max(duration, dt))
    Wr = np.array(w_init, dtype=float).reshape(N)
    Z0 = np.concatenate([x0, [0.0]])
    alphas = 0.5 ** np.arange(10)
    Zs, Ws = _forward(p, np.tile(Z0, (N + 1, 1)), Wr, np.zeros(N), np.zeros((N, 5)), np.zeros(1), dt, active)
    Z, Wr = Zs[0], Ws[0]
    cost = float(_total_cost(W, Z[None], Wr[None], dt, active, x_goal)[0])
    mu, converged, done = 1e-6, False, 0
    qf = np.asarray(W.qf, dtype=float)
    for done in range(1, iterations + 1):  # noqa: B007 (the count is reported)
        Fz, Fw = _linearize_aug(p, Z, dt, active)
        _, lz, lw, lzz, lww = _cost_terms(W, Z[:-1], Wr, dt, active)
        Vz = np.concatenate([2.0 * qf * (Z[-1, :4] - x_goal), [2.0 * W.qf_u * Z[-1, 4]]])
        Vzz = np.diag(np.concatenate([2.0 * qf, [2.0 * W.qf_u]]))
        back = _backward(Fz, Fw, lz, lw, lzz, lww, Vz, Vzz, mu)
        if back is None:
            mu = max(mu * 10.0, 1e-6)
            continue
        kff, Kfb, dV = back
        Zs, Ws = _forward(p, Z, Wr, kff, Kfb, alphas, dt, active)
        costs = _total_cost(W, Zs, Ws, dt, active, x_goal)
        costs[~np.isfinite(costs)] = np.inf
        j = int(np.argmin(costs))
        if costs[j] < cost:
            rel = (cost - costs[j]) / max(cost, 1e-300)
            Z, Wr, cost = Zs[j], Ws[j], float(costs[j])
            mu = max(mu / 3.0, 1e-9)
            if rel < tol:
                converged = True
                break
        else:
            mu *= 10.0
            if mu > 1e8:
                converged = True
                break
    u = np.clip(Z[:, 4], -torque_limit, torque_limit)
    clipped = float(np.max(np.abs(Z[:, 4]) - np.abs(u)))
    U = np.zeros((N + 1, 2))
    U[:, active] = u
    X = rollout(p, x0, U[:-1], dt)
    return Trajectory(np.arange(N + 1) * dt, X, U), {"cost": cost, "iterations": done, "converged": converged,
                                                      "clipped": clipped, "w": Wr.copy()}
