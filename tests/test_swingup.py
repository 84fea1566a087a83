"""The acrobot's and pendubot's energy swing-up (twolink.control.EnergySwingUp) in the RealAIGym protocol.

The torque limit the simulator gets for the passive joint is one constant,
``realaigym.PASSIVE_LIMIT``: the controllers put exactly 0 there themselves, so
the runs and these tests are the same with 6 N m there (a simulator without
passive joints) and with 0 (the benchmark's passive joint).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from twolink import cli, realaigym, simulate
from twolink.control import Controller, EnergySwingUp
from twolink.control.swingup import Q_UP, estimate_rho

SYSTEMS = ("acrobot", "pendubot")
PASSIVE = {"acrobot": 0, "pendubot": 1}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for system in SYSTEMS:
        ctrl = EnergySwingUp(system)
        scores, res = realaigym.evaluate(ctrl, system)
        out[system] = (ctrl, scores, res)
    return out


@pytest.mark.parametrize("system", SYSTEMS)
def test_swings_up_and_stays_up(runs, system):
    ctrl, scores, res = runs[system]
    assert scores["success"]
    assert scores["swingup_time"] < 3.0
    # the protocol: 5001 samples at 2 ms from hanging at rest
    assert len(res.t) == 5001 and res.t[1] - res.t[0] == pytest.approx(0.002, abs=1e-15)
    assert np.array_equal(res.q[0], [-math.pi / 2, 0.0]) and np.array_equal(res.qd[0], [0.0, 0.0])
    # the last second is balanced at the upright (up to whole turns), with the LQR in charge
    X = realaigym.to_benchmark(res.q, res.qd)
    last = res.t > 9.0
    tip = -0.2 * np.cos(X[last, 0]) - 0.3 * np.cos(X[last, 0] + X[last, 1])
    assert np.all(tip > 0.499)
    assert ctrl.phase == "balance" and res.events[-1][1] == "balance"
    # scored again from the benchmark's arrays, independently of evaluate()
    assert realaigym.score(res.t, X, res.tau) == scores


@pytest.mark.parametrize("system", SYSTEMS)
def test_passive_torque_is_exactly_zero(runs, system):
    _, _, res = runs[system]
    assert np.all(res.tau[:, PASSIVE[system]] == 0.0)
    active = 1 - PASSIVE[system]
    assert np.max(np.abs(res.tau[:, active])) <= 6.0
    assert np.max(np.abs(res.tau[:, active])) > 1.0      # it does drive the other one
    # the law itself, called directly at random states, never drives the passive joint
    rng = np.random.default_rng(5)
    ctrl = EnergySwingUp(system, rho=1.0)
    ctrl.reset(realaigym.arm(), 0.0, [0.0, 0.0], [0.0, 0.0])
    for _ in range(50):
        tau = ctrl.torque(realaigym.arm(), 0.0, rng.uniform(-4, 4, 2), rng.uniform(-8, 8, 2), None, 0.002)
        assert tau[PASSIVE[system]] == 0.0 and abs(tau[active]) <= 6.0


def test_upright_energy_and_energy_pumping(runs):
    arm = realaigym.arm()
    g = arm.g
    # the potential energy at the top, from the hanging pose, from the masses alone: link 1's centre of mass
    # rises 2 lc1, link 2's 2 (l1 + lc2)
    E_up = g * (2 * arm.m1 * arm.lc1 + 2 * arm.m2 * (arm.l1 + arm.lc2))
    for system in SYSTEMS:
        ctrl, _, res = runs[system]
        assert ctrl.E_up == pytest.approx(E_up, rel=1e-12)
        kin, pot = arm.energy(res.q, res.qd)
        E = kin + pot
        t_bal = next(t for t, phase in res.events if phase == "balance")
        swing = res.t < t_bal
        err = np.abs(E - E_up)
        assert err[0] == pytest.approx(E_up, rel=1e-12)       # hanging at rest: all of E_up is missing
        # the error shrinks through the swing: each fifth of the phase is nearer E_up than the first
        fifths = np.array_split(err[swing], 5)
        assert all(f.mean() < fifths[0].mean() for f in fifths[1:])
        assert err[np.searchsorted(res.t, t_bal)] < 0.1 * E_up
        # and it got there by the motor's work: dE/dt = qd . tau (no friction), and the torque is held over
        # each step, so a step's work is tau . (q[i+1] - q[i]) exactly (up to the integrator's error)
        k = np.searchsorted(res.t, t_bal)
        work = np.sum(res.tau[:k - 1] * np.diff(res.q[:k], axis=0))
        assert work == pytest.approx(E[k - 1] - E[0], rel=1e-4)


class _Balance(Controller):
    """The saturated upright LQR of an EnergySwingUp alone (for the region-of-attraction check)."""

    def __init__(self, ctrl):
        super().__init__()
        self.ctrl = ctrl

    def torque(self, arm, t, q, qd, f_contact, dt):
        return self.ctrl.balance_torque(q, qd)


@pytest.mark.parametrize("system", SYSTEMS)
def test_region_of_attraction_is_sound(system):
    arm = realaigym.arm()
    ctrl = EnergySwingUp(system)
    K, S, rho = ctrl.design(arm)
    assert rho > 0.1
    # fresh samples inside the level set (another seed than the estimate's), through twolink's own simulator
    rng = np.random.default_rng(123)
    z = rng.standard_normal((40, 4))
    z *= rng.uniform(0.0, 1.0, (40, 1)) ** 0.25 / np.linalg.norm(z, axis=1, keepdims=True)
    z[:10] *= 0.999 / np.linalg.norm(z[:10], axis=1, keepdims=True)     # ten just inside the boundary
    x = math.sqrt(rho) * np.linalg.solve(np.linalg.cholesky(S).T, z.T).T
    assert np.all(np.einsum("bi,ij,bj->b", x, S, x) < rho)
    res = simulate(arm, _Balance(ctrl), q0=Q_UP + x[:, :2], qd0=x[:, 2:], duration=4.0, dt=0.002,
                   integrator="rk4", torque_limits=realaigym.run_limits(system, realaigym.PASSIVE_LIMIT),
                   substeps=1, record="final")
    v = ctrl.cost_to_go(res.q[-1], res.qd[-1])
    assert np.all(v < 1e-3 * rho)
    # and the estimate is not vacuous: far outside it, some samples are lost
    rho_big = estimate_rho(arm, ctrl.active, K, S, 6.0, samples=40, rho_max=200.0, iters=1)   # tries 100 only
    assert rho_big == 0.0


def test_bad_input():
    with pytest.raises(ValueError, match="system must be one of"):
        EnergySwingUp("cartpole")
    with pytest.raises(ValueError, match="kp must be"):
        EnergySwingUp("acrobot", kp=-1.0)
    with pytest.raises(ValueError, match="Q must be"):
        EnergySwingUp("acrobot", Q=[1.0, 2.0])
    with pytest.raises(ValueError, match="system must be one of"):
        realaigym.evaluate(EnergySwingUp("acrobot"), "cartpole")


def test_cli_run_bad_options(capsys):
    assert cli.main(["realaigym", "run", "--system", "cartpole"]) == 2
    err = capsys.readouterr().err
    assert "cartpole" in err and err.count("\n") == 1


def test_the_docs_rows_are_the_runs(runs):
    from _docs import performance_row

    for system in SYSTEMS:
        shown = performance_row(system, "twolink EnergySwingUp")
        scores = runs[system][1]
        assert shown == pytest.approx({k: scores[k] for k in shown}, rel=2e-3, abs=1e-3)
