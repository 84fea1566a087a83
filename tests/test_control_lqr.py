"""The LQR controller: its gain against python-control and an independent Riccati solution, its
closed loop against the simulated response, and its validation.

python-control's ``lqr`` solves the same Riccati equation (through SciPy when
slycot is absent, as here), so the gain is also checked against a solution
computed in this file from the stable invariant subspace of the Hamiltonian
matrix (numpy's general eigensolver, no Riccati solver at all). The closed
loop's eigenvalues are estimated from the nonlinear simulation: from four
tiny offsets along the state axes, the states a short time later give the
transition matrix exp((A - BK) h), whose eigenvalues are exp(lambda h).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from twolink import Arm, simulate
from twolink.control import LQR
from twolink.sim import Simulator

UP = np.array([np.pi / 2, 0.0])          # straight up: unstable without control
Q = np.diag([100.0, 100.0, 1.0, 1.0])
R = np.eye(2)

ARMS = [
    Arm(1.0, 0.7, 1.0, 1.0),
    Arm(0.5, 1.3, 2.0, 0.4, lc1=-0.1, lc2=1.0, I1=0.02, I2=0.3, g=3.7, base=(-1.0, 2.0)),
    Arm(0.8, 0.8, 1.5, 0.5, g=0.0),
]
GOALS = [UP, np.array([-np.pi / 2, 0.0]), np.array([0.3, 1.1]), np.array([2.0, -2.5])]


def hamiltonian_care(A, B, Q, R):
    """P of A^T P + P A - P B R^-1 B^T P + Q = 0 from the stable eigenvectors of the Hamiltonian."""
    n = A.shape[0]
    G = B @ np.linalg.solve(R, B.T)
    H = np.block([[A, -G], [-Q, -A.T]])
    lam, V = np.linalg.eig(H)
    stable = V[:, lam.real < 0]
    assert stable.shape[1] == n
    U1, U2 = stable[:n], stable[n:]
    P = np.linalg.solve(U1.T, U2.T).T          # U2 U1^-1
    return np.real(0.5 * (P + P.T))


def static_gain_arms():
    for arm in ARMS:
        for goal in GOALS:
            yield arm, goal


@pytest.mark.parametrize("arm, goal", list(static_gain_arms()))
def test_gain_equals_python_control_and_the_hamiltonian_solution(arm, goal):
    control = pytest.importorskip("control")
    Qw = np.diag([50.0, 20.0, 2.0, 1.0])
    Rw = np.array([[1.0, 0.2], [0.2, 0.5]])
    ctrl = LQR(goal, Qw, Rw)
    K = ctrl.design(arm)
    A, B = arm.linearize(goal)
    K_pc, S_pc, E_pc = control.lqr(A, B, Qw, Rw)
    np.testing.assert_allclose(K, K_pc, rtol=1e-10, atol=1e-10 * np.abs(K).max())
    P = hamiltonian_care(A, B, Qw, Rw)
    np.testing.assert_allclose(ctrl.P, P, rtol=1e-8, atol=1e-8 * np.abs(P).max())
    np.testing.assert_allclose(K, np.linalg.solve(Rw, B.T @ P), rtol=1e-8, atol=1e-8 * np.abs(K).max())
    # the closed-loop poles python-control reports
    np.testing.assert_allclose(np.sort_complex(ctrl.closed_loop_poles(arm)), np.sort_complex(E_pc), rtol=1e-9)
    np.testing.assert_allclose(ctrl.tau_hold, arm.gravity(goal), rtol=0, atol=0)


@pytest.mark.parametrize("arm", ARMS, ids=["rods", "general", "no-gravity"])
def test_closed_loop_eigenvalues_match_the_simulated_response(arm):
    ctrl = LQR(UP, Q, R)
    lam = ctrl.closed_loop_poles(arm)
    assert np.all(lam.real < 0)
    h, dt, eps = 0.05, 1e-4, 1e-6
    x0 = eps * np.eye(4)                       # four runs, one per state axis
    res = simulate(arm, ctrl, q0=UP + x0[:, :2], qd0=x0[:, 2:], duration=h, dt=dt)
    x1 = np.concatenate([res.q[-1] - UP, res.qd[-1]], axis=-1)   # (4 runs, 4 states)
    Phi = x1.T / eps                           # column j: the response to offset j
    # The torque is held over each dt (zero-order hold): the exact sampled loop is
    # x_{k+1} = (Ad - Gd K) x_k with [[Ad, Gd], [0, I]] = expm([[A, B], [0, 0]] dt).
    A, B = arm.linearize(UP)
    E = scipy.linalg.expm(np.block([[A, B], [np.zeros((2, 6))]]) * dt)
    step = E[:4, :4] - E[:4, 4:] @ ctrl.K
    Phi_pred = np.linalg.matrix_power(step, round(h / dt))
    assert np.linalg.norm(Phi - Phi_pred) / np.linalg.norm(Phi_pred) < 1e-5      # nonlinearity ~ eps
    # the poles: estimated from the response, exp(lambda h) = eig(Phi)
    est = np.sort_complex(np.log(np.linalg.eigvals(Phi).astype(complex)) / h)
    pred = np.sort_complex(np.log(np.linalg.eigvals(Phi_pred).astype(complex)) / h)
    np.testing.assert_allclose(est, pred, rtol=1e-5)
    # ... and within O(lambda dt) of the continuous closed loop's eigenvalues
    lam = np.sort_complex(lam)
    assert np.max(np.abs(est - lam) / np.abs(lam)) < np.max(np.abs(lam)) * dt


# The controller runs in numpy, one state per tick: the long runs use dt = 5 ms (RK4, |lambda| dt <= 0.5).
DT = 5e-3
CASES = [(0, 0), (0, 3), (1, 1), (1, 2), (1, 0), (2, 2)]


@pytest.mark.parametrize("i_arm, i_goal", CASES, ids=[f"arm{a}-goal{g}" for a, g in CASES])
def test_converges_from_a_small_offset(i_arm, i_goal):
    arm, goal = ARMS[i_arm], GOALS[i_goal]
    ctrl = LQR(goal, Q, R)
    slowest = -np.max(ctrl.closed_loop_poles(arm).real)
    duration = 16.0 / slowest                  # e^-16 ~ 1e-7 of the offset
    res = simulate(arm, ctrl, q0=goal + [0.15, -0.1], qd0=(0.2, 0.3), duration=duration, dt=DT)
    assert np.abs(res.q[-1] - goal).max() < 1e-6
    assert np.abs(res.qd[-1]).max() < 1e-5
    # at rest on the goal the torque is the holding torque
    np.testing.assert_allclose(res.tau[-1], arm.gravity(goal), rtol=0, atol=1e-4)


def test_the_passive_upright_arm_falls():
    # the regulated equilibrium really is unstable without the controller
    res = simulate(ARMS[0], None, q0=UP + [0.01, 0.0], duration=2.0)
    assert np.abs(res.q[-1] - UP).max() > 0.5


def test_angle_error_is_wrapped():
    # a full turn away is the same pose: the arm settles there instead of unwinding
    arm = ARMS[0]
    q0 = UP + [2 * np.pi + 0.1, -2 * np.pi - 0.05]
    res = simulate(arm, LQR(UP, Q, R), q0=q0, duration=6.0, dt=DT)
    np.testing.assert_allclose(res.q[-1], UP + [2 * np.pi, -2 * np.pi], rtol=0, atol=1e-6)
    assert np.abs(res.q - q0).max() < 0.5


def test_a_wrong_model_still_stabilises_with_an_offset():
    # gain and holding torque from a model 20 % heavier: stable, settled beside the goal
    arm, goal = ARMS[0], GOALS[2]              # a bent pose, where gravity needs holding
    model = arm.replace(m1=1.2, m2=1.2)
    ctrl = LQR(goal, Q, R, model=model)
    np.testing.assert_allclose(ctrl.design(arm), LQR(goal, Q, R).design(model))
    assert np.all(ctrl.closed_loop_poles(arm).real < 0)
    res = simulate(arm, ctrl, q0=goal + [0.1, 0.0], duration=8.0, dt=DT)
    assert np.abs(res.qd[-1]).max() < 1e-6
    # at rest, tau_hold(model) - K_q e = G_arm(q): a small offset e, exactly this one
    e = res.q[-1] - goal
    assert 1e-3 < np.abs(e).max() < 0.5
    np.testing.assert_allclose(model.gravity(goal) - ctrl.K[:, :2] @ e, arm.gravity(res.q[-1]), rtol=1e-6,
                               atol=1e-6)


def test_batch_of_arms_in_lockstep():
    arm = ARMS[1]
    goal = GOALS[2]
    q0 = goal + np.array([[0.1, 0.0], [0.0, -0.1], [0.05, 0.05]])
    res = simulate(arm, LQR(goal, Q, R), q0=q0, duration=6.0, dt=DT)
    assert res.q.shape[1:] == (3, 2)
    np.testing.assert_allclose(res.q[-1], np.broadcast_to(goal, (3, 2)), rtol=0, atol=1e-4)
    one = simulate(arm, LQR(goal, Q, R), q0=q0[1], duration=6.0, dt=DT)
    np.testing.assert_allclose(res.q[:, 1], one.q, rtol=0, atol=1e-12)


def test_the_lab_stepper_runs_it_like_simulate():
    # the lab drives a Simulator step by step in chunks, with the arm changed live
    arm = ARMS[0]
    ref = simulate(arm, LQR(UP, Q, R), q0=UP + [0.1, -0.1], duration=0.5, dt=DT)
    ctrl = LQR(UP, Q, R)
    sim = Simulator(arm, ctrl, q0=UP + [0.1, -0.1], dt=DT)
    for _ in range(10):
        sim.step(10)
    np.testing.assert_allclose(sim.q, ref.q[-1], rtol=0, atol=1e-12)
    K_before = ctrl.K.copy()
    sim.arm = arm.replace(m2=1.5)              # a live parameter change redesigns the gain
    sim.step(1000)
    assert not np.allclose(ctrl.K, K_before)
    np.testing.assert_allclose(ctrl.K, LQR(UP, Q, R).design(arm.replace(m2=1.5)))
    np.testing.assert_allclose(sim.q, UP, rtol=0, atol=1e-4)


def test_rates_bound_the_closed_loop_and_the_guard_uses_them():
    arm = ARMS[0]
    ctrl = LQR(UP, Q, R)
    omega2, gamma = ctrl.rates(arm)
    lam = ctrl.closed_loop_poles(arm)
    assert omega2 >= np.max(np.abs(lam)) ** 2 and gamma >= np.max(np.abs(lam.real))
    stiff = LQR(UP, np.diag([1e8, 1e8, 1e2, 1e2]), 1e-4 * np.eye(2))
    rate = np.sqrt(stiff.rates(arm)[0])
    with pytest.raises(ValueError, match="too stiff for a control period"):
        simulate(arm, stiff, q0=UP, duration=0.1, dt=4.0 / rate)
    simulate(arm, stiff, q0=UP + [1e-3, 0.0], duration=200.0 / rate, dt=1.0 / rate)   # fine at a short period


def test_describe():
    ctrl = LQR(UP, [1, 2, 3, 4], [5, 6])
    d = ctrl.describe()
    assert d["type"] == "LQR" and d["K"] is None
    np.testing.assert_array_equal(d["Q"], np.diag([1.0, 2.0, 3.0, 4.0]))
    np.testing.assert_array_equal(d["R"], np.diag([5.0, 6.0]))
    ctrl.design(ARMS[0])
    assert np.array(ctrl.describe()["K"]).shape == (2, 4)


@pytest.mark.parametrize("kwargs, match", [
    (dict(q_goal=[0.1, np.nan]),
     r"q_goal must be a finite pair of joint angles \(rad\), shape \(2,\), got \[0.1, nan\]"),
    (dict(q_goal=[0.1, 0.2, 0.3]), r"q_goal must be .*shape \(3,\)"),
    (dict(q_goal="up"), "q_goal must be a finite pair"),
    (dict(Q=np.ones((3, 3))), r"Q must be a symmetric positive semi-definite 4x4 matrix .* got shape \(3, 3\)"),
    (dict(Q=np.triu(np.ones((4, 4)))), "Q must be .*; it is not symmetric"),
    (dict(Q=[1.0, 1.0, -1.0, 1.0]), "Q must be .*; its smallest eigenvalue is -1"),
    (dict(Q=[1.0, 1.0, np.inf, 1.0]), "Q must be .* with finite entries"),
    (dict(R=[1.0, 0.0]), "R must be a symmetric positive definite 2x2 matrix .*; its smallest eigenvalue is 0"),
    (dict(R=[[1.0, 2.0], [2.0, 1.0]]), "R must be .*; its smallest eigenvalue is -1"),
    (dict(R=np.eye(3)), r"R must be .* got shape \(3, 3\)"),
    (dict(model="arm"), "model must be a twolink.Arm or None, got str"),
])
def test_bad_parameters_name_themselves(kwargs, match):
    args = dict(q_goal=UP, Q=Q, R=R)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        LQR(**args)


def test_weights_that_miss_a_mode_are_refused():
    # Without gravity the arm drifts freely (A has only zero eigenvalues); with no weight on an
    # angle that drift costs nothing, and no gain can stabilise it.
    for Qw in (np.diag([0.0, 0.0, 1.0, 1.0]), np.diag([1.0, 0.0, 1.0, 1.0])):
        ctrl = LQR(UP, Qw, R)
        with pytest.raises(ValueError, match=r"Q must weigh every mode .* \(the pair \(Q, A\) detectable\)"):
            simulate(ARMS[2], ctrl, q0=UP, duration=0.1)
    # Velocity weights alone do see an upright arm's falling modes (their velocity is lambda times
    # their angle), so the same Q is fine with gravity.
    assert np.all(LQR(UP, np.diag([0.0, 0.0, 1.0, 1.0]), R).closed_loop_poles(ARMS[0]).real < 0)


def test_docstring_examples():
    import doctest

    import twolink.arm
    import twolink.control.lqr

    for mod in (twolink.control.lqr, twolink.arm):   # LQR's example; Arm's include linearize and to_mjcf
        result = doctest.testmod(mod)
        assert result.attempted > 0 and result.failed == 0, mod.__name__
