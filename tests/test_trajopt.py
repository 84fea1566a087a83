"""iLQR swing-up trajectories (twolink.control.trajopt) and the shipped ones (twolink.realaigym.trajectories).

The derivatives are checked against central finite differences of the step
and of the cost; the shipped trajectories are replayed open loop through
twolink's own simulator (its RK4, not the optimiser's) and must follow their
states; a fresh run of the recipe must give the shipped file back.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink import realaigym, simulate
from twolink.control import Controller, trajopt
from twolink.realaigym import trajectories

SYSTEMS = ("acrobot", "pendubot")
ACTIVE = {"acrobot": 1, "pendubot": 0}


def _fd(f, x, h=1e-6):
    """Central differences of ``f`` (..., m) in the last axis of ``x`` (..., n): shape (..., m, n)."""
    cols = []
    for e in np.eye(x.shape[-1]):
        cols.append((f(x + h * e) - f(x - h * e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_rk4_jacobians_are_the_finite_differences_of_the_step():
    p = realaigym.arm().params
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-4, 4, (20, 2)), rng.uniform(-10, 10, (20, 2))], axis=1)
    tau = rng.uniform(-6, 6, (20, 2))
    for dt in (0.002, 0.05):
        Fx, Fu = trajopt.rk4_jacobians(p, x, tau, dt)
        assert Fx.shape == (20, 4, 4) and Fu.shape == (20, 4, 2)
        fdx = _fd(lambda z, dt=dt: trajopt.rk4_step(p, z, tau, dt), x)
        fdu = _fd(lambda z, dt=dt: trajopt.rk4_step(p, x, z, dt), tau)
        assert np.max(np.abs(Fx - fdx)) < 1e-7 * max(1.0, np.max(np.abs(Fx)))
        assert np.max(np.abs(Fu - fdu)) < 1e-7 * max(1.0, np.max(np.abs(Fu)))
    # and one step is the model's RK4: a zero step changes nothing, the first-order term is f
    assert np.array_equal(trajopt.rk4_step(p, x, tau, 0.0), x)


def test_rk4_jacobians_with_friction():
    from twolink import Arm

    arm = Arm(0.2, 0.3, 0.52, 0.63, b1=0.05, b2=0.02, cf1=0.1, cf2=0.08)
    p = arm.params
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, (10, 4))
    tau = rng.uniform(-3, 3, (10, 2))
    Fx, Fu = trajopt.rk4_jacobians(p, x, tau, 0.002)
    assert np.max(np.abs(Fx - _fd(lambda z: trajopt.rk4_step(p, z, tau, 0.002), x))) < 1e-7


@pytest.mark.parametrize("active", [0, 1])
def test_cost_derivatives_are_its_finite_differences(active):
    W = trajectories.WEIGHTS
    rng = np.random.default_rng(2)
    z = np.concatenate([rng.uniform(-3, 3, (30, 4)), rng.uniform(-6.5, 6.5, (30, 1))], axis=1)
    w = rng.uniform(-50, 50, 30)
    dt = 0.002
    _, lz, lw, lzz, lww = trajopt._cost_terms(W, z, w, dt, active)

    def cost(zz, ww):
        return trajopt._cost_terms(W, zz, ww, dt, active)[0]

    h = 1e-6
    for i in range(5):
        e = np.zeros(5)
        e[i] = h
        fd = (cost(z + e, w) - cost(z - e, w)) / (2 * h)
        assert np.allclose(lz[:, i], fd, rtol=1e-6, atol=1e-10), i
    hw = 1e-3     # the cost is quadratic in w: central differences are exact up to rounding
    assert np.allclose(lw, (cost(z, w + hw) - cost(z, w - hw)) / (2 * hw), rtol=1e-7, atol=1e-12)
    assert np.allclose(lww, dt * 2 * W.r_w)
    # the Gauss-Newton Hessian is symmetric positive semi-definite
    assert np.allclose(lzz, np.swapaxes(lzz, 1, 2))
    assert np.all(np.linalg.eigvalsh(lzz) > -1e-12)


class _Replay(Controller):
    """Plays a trajectory's torques back by step, open loop."""

    def __init__(self, u, dt):
        super().__init__()
        self.u, self.dt = u, dt

    def torque(self, arm, t, q, qd, f_contact, dt):
        return self.u[min(int(round(t / self.dt)), len(self.u) - 1)]


@pytest.mark.parametrize("system", SYSTEMS)
def test_the_shipped_trajectory_is_dynamic_and_within_the_limit(system):
    traj = realaigym.trajectory(system)
    t, x, u = traj
    n = len(t)
    assert x.shape == (n, 4) and u.shape == (n, 2) and t[1] - t[0] == pytest.approx(0.002, abs=1e-15)
    assert np.array_equal(x[0], [-math.pi / 2, 0.0, 0.0, 0.0])
    # the torque limit on the active joint, nothing on the passive one
    assert np.max(np.abs(u[:, ACTIVE[system]])) <= 6.0
    assert np.all(u[:, 1 - ACTIVE[system]] == 0.0)
    # it ends at the upright at rest, with no torque left to hold
    assert np.max(np.abs(x[-1] - trajopt.X_UP)) < 1e-3 and abs(u[-1, ACTIVE[system]]) < 1e-2
    # replayed open loop through twolink's simulator (RK4 at 2 ms, the torque held over each step)
    res = simulate(realaigym.arm(), _Replay(u, 0.002), q0=x[0, :2], qd0=x[0, 2:], duration=t[-1], dt=0.002,
                   integrator="rk4", torque_limits=realaigym.run_limits(system), substeps=1)
    assert len(res.t) == n
    assert np.max(np.abs(res.q - x[:, :2])) < 1e-9
    assert np.max(np.abs(res.qd - x[:, 2:])) < 1e-8
    assert np.array_equal(res.tau[:-1], u[:-1])


def test_the_shipped_file_is_a_fresh_run_of_the_recipe():
    # the acrobot's recipe is the cheaper one to run (about 80 iterations); the script's --check runs both
    traj, info = trajectories.optimise("acrobot")
    shipped = realaigym.trajectory("acrobot")
    assert traj.x.shape == shipped.x.shape
    assert np.max(np.abs(traj.x - shipped.x)) < 1e-9
    assert np.max(np.abs(traj.u - shipped.u)) < 1e-9
    assert info["clipped"] == 0.0


def test_ilqr_decreases_the_cost_from_its_guess():
    # a short solve from the recipe's guess: the cost falls, the torque stays in its limit
    arm = realaigym.arm()
    N = 200
    t = np.arange(N + 1) * 0.002
    u0 = 2.0 * np.sin(2 * math.pi * t / 0.4)
    W = trajectories.WEIGHTS
    traj0, info0 = trajopt.ilqr_swingup(arm, 1, 0.4, weights=W, w_init=np.diff(u0) / 0.002,
                                        x_goal=[-math.pi / 2 + 0.3, 0.0, 0.0, 0.0], iterations=0)
    traj, info = trajopt.ilqr_swingup(arm, 1, 0.4, weights=W, w_init=np.diff(u0) / 0.002,
                                      x_goal=[-math.pi / 2 + 0.3, 0.0, 0.0, 0.0], iterations=30)
    assert info["cost"] < 0.5 * info0["cost"]
    goal = np.array([-math.pi / 2 + 0.3, 0.0, 0.0, 0.0])
    assert np.linalg.norm(traj.x[-1] - goal) < 0.5 * np.linalg.norm(traj0.x[-1] - goal)
    assert np.max(np.abs(traj.u)) <= 6.0
