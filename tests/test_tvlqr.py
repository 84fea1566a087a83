"""Time-varying LQR along the shipped swing-ups (twolink.control.TVLQR), twolink's best RealAIGym controller.

The gains are checked against Riccati equations solved by scipy from a
linearisation taken by finite differences (not the optimiser's Jacobians);
the nominal runs are scored by ``realaigym.score`` from the run's arrays and
must beat the published model-based entries of the v2 simulation leaderboards.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.linalg

from twolink import cli, realaigym
from twolink.control import TVLQR, EnergySwingUp
from twolink.control.trajopt import X_UP, Trajectory, rk4_step
from twolink.control.tvlqr import RECOVERY_GAINS, tvlqr_gains

SYSTEMS = ("acrobot", "pendubot")
ACTIVE = {"acrobot": 1, "pendubot": 0}
#: The best model-based entries of the v2 simulation leaderboards (performance): acrobot TVLQR,
#: pendubot iLQR Riccati (real_ai_gym_leaderboard, data/*/simulation_v2/*/scores.csv).
BAR = {"acrobot": 0.5042327646623914, "pendubot": 0.5360782661781311}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for system in SYSTEMS:
        ctrl = realaigym.best_controller(system)
        scores, res = realaigym.evaluate(ctrl, system)
        out[system] = (ctrl, scores, res)
    return out


def _fd_step(p, x, u, active, dt=0.002, h=1e-6):
    """``(A, b)`` of the RK4 step at ``(x, u)`` by central differences (independent of rk4_jacobians)."""
    tau = np.zeros(2)
    tau[active] = u
    A = np.stack([(rk4_step(p, x + h * e, tau, dt) - rk4_step(p, x - h * e, tau, dt)) / (2 * h)
                  for e in np.eye(4)], axis=-1)
    e = np.zeros(2)
    e[active] = h
    b = (rk4_step(p, x, tau + e, dt) - rk4_step(p, x, tau - e, dt)) / (2 * h)
    return A, b


@pytest.mark.parametrize("system", SYSTEMS)
def test_gains_at_the_upright_are_the_discrete_lqr(system):
    arm = realaigym.arm()
    active = ACTIVE[system]
    N = 50
    still = Trajectory(np.arange(N + 1) * 0.002, np.tile(X_UP, (N + 1, 1)), np.zeros((N + 1, 2)))
    Q, R = np.diag([10.0, 10.0, 0.5, 0.5]), 2.0
    A, b = _fd_step(arm.params, X_UP, 0.0, active)
    P = scipy.linalg.solve_discrete_are(A, b[:, None], Q, np.array([[R]]))
    K_dlqr = (b @ P @ A) / (R + b @ P @ b)
    # default Qf: the stationary solution, so every step has the discrete LQR's gain
    K, Ps = tvlqr_gains(arm, still, active, Q, R)
    assert K.shape == (N, 4) and Ps.shape == (N + 1, 4, 4)
    assert np.allclose(K, K_dlqr, rtol=1e-5, atol=1e-8)
    assert np.allclose(Ps[0], P, rtol=1e-5)
    # from Qf = 0 the recursion converges to it backwards in time
    K0, _ = tvlqr_gains(arm, still._replace(t=np.arange(4001) * 0.002, x=np.tile(X_UP, (4001, 1)),
                                            u=np.zeros((4001, 2))), active, Q, R, Qf=np.zeros((4, 4)))
    assert np.allclose(K0[0], K_dlqr, rtol=1e-4)
    assert np.allclose(K0[-1], 0.0)          # the last step weighs only its torque


def test_gains_along_the_trajectory_satisfy_the_riccati_step():
    arm = realaigym.arm()
    ctrl = realaigym.best_controller("acrobot")
    K, P = ctrl.design(arm)
    t, x, u = ctrl.trajectory
    rng = np.random.default_rng(4)
    for k in rng.integers(0, len(K), 5):
        A, b = _fd_step(arm.params, x[k], u[k, 1], 1)
        Kk = (b @ P[k + 1] @ A) / (ctrl.R + b @ P[k + 1] @ b)
        assert np.allclose(K[k], Kk, rtol=1e-5, atol=1e-8)
        Pk = ctrl.Q + A.T @ P[k + 1] @ A - np.outer(A.T @ P[k + 1] @ b, Kk)
        assert np.allclose(P[k], Pk, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("system", SYSTEMS)
def test_beats_the_best_published_model_based_entry(runs, system):
    ctrl, scores, res = runs[system]
    X = realaigym.to_benchmark(res.q, res.qd)
    again = realaigym.score(res.t, X, res.tau)
    assert again == scores
    assert again["success"] and again["score"] > BAR[system]
    assert np.all(res.tau[:, 1 - ACTIVE[system]] == 0.0)
    assert np.max(np.abs(res.tau[:, ACTIVE[system]])) <= 6.0
    # it balances to the end, with the upright LQR in charge after the trajectory
    tip = -0.2 * np.cos(X[res.t > 9.0, 0]) - 0.3 * np.cos(X[res.t > 9.0, 0] + X[res.t > 9.0, 1])
    assert np.all(tip > 0.499)
    assert [p for _, p in res.events] == ["balance"]          # (the run starts in "track")
    # (the simulator stamps a phase change with the sample after the call that made it)
    assert res.events[0][0] == pytest.approx((ctrl.steps + 1) * 0.002, abs=1e-9)
    # along the nominal the feedback has nothing to correct: the run is the trajectory
    n = ctrl.steps + 1
    assert np.max(np.abs(res.q[:n] - ctrl.trajectory.x[:, :2])) < 1e-8


@pytest.mark.parametrize("system", SYSTEMS)
def test_far_off_the_nominal_it_pumps_energy_and_balances_inside_the_region(system):
    from twolink import simulate

    arm = realaigym.arm()
    # (the numpy reference: its events list every phase change; the compiled loops' list the first entry
    # into each later phase, in the order of the codes, so a jump from track to swing shows there as both)
    kw = dict(dt=0.002, integrator="rk4", torque_limits=realaigym.run_limits(system), substeps=1, fast=False)
    # thrown off the nominal at the start (a wrong starting rate 7 rad/s off, past the default 6 rad/s):
    # the energy law takes over at once
    ctrl = TVLQR(realaigym.trajectory(system), system)
    res = simulate(arm, ctrl, q0=(-math.pi / 2, 0.0), qd0=(7.0, -7.0), duration=0.5, **kw)
    assert res.events[0] == (0.002, "swing")        # (stamped with the sample after the first call)
    up = ctrl.upright
    for k in (0, 10, 100):
        assert np.array_equal(res.tau[k], up.swing_torque(arm, res.q[k], res.qd[k]))
    # without the fallback it keeps tracking, whatever the error
    ctrl = TVLQR(realaigym.trajectory(system), system, fallback=False)
    res = simulate(arm, ctrl, q0=(-math.pi / 2, 0.0), qd0=(7.0, -7.0), duration=0.5, **kw)
    assert res.events == []
    # started inside the upright's region of attraction, it balances there from the first step
    ctrl = TVLQR(realaigym.trajectory(system), system, early_balance=True)
    res = simulate(arm, ctrl, q0=(math.pi / 2 + 0.02, -0.02), qd0=(0.0, 0.0), duration=3.0, **kw)
    assert res.events == [(0.002, "balance")]
    assert ctrl.upright.cost_to_go(res.q[-1], res.qd[-1]) < 1e-6


def test_a_batch_is_its_single_runs():
    from twolink import simulate

    arm = realaigym.arm()
    qd0 = np.array([[0.0, 0.0], [0.3, -0.2], [7.0, -7.0]])
    kw = dict(duration=3.0, dt=0.002, integrator="rk4", torque_limits=realaigym.run_limits("acrobot"), substeps=1)
    batch = simulate(arm, realaigym.best_controller("acrobot"), q0=np.tile([-math.pi / 2, 0.0], (3, 1)), qd0=qd0, **kw)
    for i in range(3):
        one = simulate(arm, realaigym.best_controller("acrobot"), q0=(-math.pi / 2, 0.0), qd0=qd0[i], **kw)
        assert np.array_equal(batch.q[:, i], one.q) and np.array_equal(batch.tau[:, i], one.tau)


def test_bad_input():
    traj = realaigym.trajectory("acrobot")
    with pytest.raises(ValueError, match="system must be one of"):
        TVLQR(traj, "cartpole")
    with pytest.raises(ValueError, match="passive joint 2"):
        TVLQR(traj, "pendubot")          # the acrobot's trajectory drives joint 2
    with pytest.raises(ValueError, match="trajectory must have"):
        TVLQR((traj.t, traj.x[:, :2], traj.u))
    with pytest.raises(ValueError, match="evenly spaced"):
        TVLQR((traj.t ** 2, traj.x, traj.u))
    with pytest.raises(ValueError, match="R must be"):
        TVLQR(traj, R=0.0)
    with pytest.raises(ValueError, match="Q must be"):
        TVLQR(traj, Q=[1.0, -1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="fallback_error"):
        TVLQR(traj, fallback_error=(0.0, 1.0))
    with pytest.raises(ValueError, match="system must be one of"):
        realaigym.trajectory("cartpole")
    with pytest.raises(ValueError, match="swing_gains must be"):
        TVLQR(traj, swing_gains=(1.0, 2.0))
    with pytest.raises(ValueError, match="kp must be"):
        TVLQR(traj, swing_gains=(-1.0, 2.0, 3.0))
    up = TVLQR(traj).upright
    assert isinstance(up, EnergySwingUp) and (up.kp, up.kd, up.ke) == RECOVERY_GAINS["acrobot"]


@pytest.mark.parametrize("system", SYSTEMS)
def test_cli_run_is_the_best_controller_and_rescores(runs, system, tmp_path, capsys):
    out = tmp_path / f"{system}.csv"
    assert cli.main(["realaigym", "run", "--system", system, "--csv", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["system"] == system and printed["controller"] == "TVLQR"
    T, X, U = realaigym.read_csv(out)
    rescored = realaigym.score(T, X, U)
    assert set(printed) == set(rescored) | {"system", "controller"}
    for key, value in rescored.items():
        assert printed[key] == value, key
    assert rescored == runs[system][1]


def test_the_docs_rows_are_the_runs(runs):
    from _docs import performance_row

    for system in SYSTEMS:
        shown = performance_row(system, "twolink TVLQR")
        scores = runs[system][1]
        assert shown == pytest.approx({k: scores[k] for k in shown}, rel=2e-3, abs=1e-3)
