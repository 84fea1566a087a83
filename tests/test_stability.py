"""The held loop's stability check (twolink.stability) against computations that share none of its code.

* The one-period map is rebuilt by integrating the linearised arm with fine RK4 steps (no expm),
  the law's Jacobian from the PD gains and the gravity stiffness read off ``Arm.linearize``.
* A pure damper with gravity compensation has nearly the closed form ``rho = max(1, |1 - kd T mu|)``
  over the eigenvalues ``mu`` of ``M^-1``: the note shows exactly when ``kd T lambda_max > 2``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from twolink import Arm
from twolink.stability import GROWTH_TOL, held_loop, held_transition, law_gains

ARM = Arm(1.0, 0.7, 1.0, 1.0)


def pd_law(arm, kp, kd, q_goal):
    def law(q, qd):
        return kp * (q_goal - q) - kd * np.asarray(qd) + arm.gravity(q)
    return law


def rk4_period_map(A, B, K, T, n=400):
    """The one-period map of x' = A x + B (K x_k), input held, by RK4 on the augmented state."""
    Phi = np.empty((4, 4))
    h = T / n
    for j in range(4):
        x = np.zeros(4)
        x[j] = 1.0
        u = K @ x

        def f(y, u=u):
            return A @ y + B @ u
        y = x.copy()
        for _ in range(n):
            k1 = f(y)
            k2 = f(y + h / 2 * k1)
            k3 = f(y + h / 2 * k2)
            k4 = f(y + h * k3)
            y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        Phi[:, j] = y
    return Phi


def analytic_pd_gains(arm, kp, kd, q):
    A, _ = arm.linearize(q)
    M = arm.mass_matrix(q)
    dg_dq = -M @ A[2:, :2]          # A's lower left block is -M^-1 dg/dq at rest
    return np.hstack([-kp * np.eye(2) + dg_dq, -kd * np.eye(2)])


def test_law_gains_of_pd_match_the_analytic_jacobian():
    q = np.array([0.4, 0.9])
    K = law_gains(pd_law(ARM, 150.0, 25.0, np.array([0.2, 0.3])), q, np.array([0.3, -0.2]))
    np.testing.assert_allclose(K, analytic_pd_gains(ARM, 150.0, 25.0, q), atol=1e-6)


def test_held_transition_matches_rk4():
    q = np.array([0.7, 0.2])
    A, B = ARM.linearize(q)
    K = analytic_pd_gains(ARM, 300.0, 40.0, q)
    Ad, Bd = held_transition(A, B, 0.004)
    np.testing.assert_allclose(Ad + Bd @ K, rk4_period_map(A, B, K, 0.004), atol=1e-9)


def test_the_issue_numbers():
    """kp 150, kd 25 near the stretched arm (the 1.2 1.2 target): kd T lambda = 2.4 at 4 ms, stable at 1 ms."""
    q = ARM.ik_near([1.2, 1.2], [0.0, np.pi / 2])
    K = law_gains(pd_law(ARM, 150.0, 25.0, q), q, np.zeros(2))
    at4 = held_loop(ARM, K, q, 0.004)
    lam = np.linalg.eigvalsh(np.linalg.inv(ARM.mass_matrix(q))).max()
    assert at4.damping_number == pytest.approx(25 * 0.004 * lam, rel=1e-6)
    assert at4.damping_number == pytest.approx(2.38, abs=0.01)
    assert at4.unstable and at4.note().startswith("kd T \u03bb = 2.4 > 2 at the 4 ms hold: lower kd or shorten")
    at1 = held_loop(ARM, K, q, 0.001)
    assert not at1.unstable and at1.note() is None


@settings(max_examples=60, deadline=None)
@given(kp=st.floats(0.0, 2000.0), kd=st.floats(0.0, 300.0), steps=st.integers(1, 10),
       q1=st.floats(-3.0, 3.0), q2=st.floats(-3.0, 3.0))
def test_note_shows_exactly_when_the_held_loop_is_unstable(kp, kd, steps, q1, q2):
    T = steps * 1e-3
    q = np.array([q1, q2])
    law = pd_law(ARM, kp, kd, q + np.array([0.3, -0.2]))
    loop = held_loop(ARM, law_gains(law, q, np.zeros(2)), q, T)
    A, B = ARM.linearize(q)
    rho = np.max(np.abs(np.linalg.eigvals(rk4_period_map(A, B, analytic_pd_gains(ARM, kp, kd, q), T))))
    if abs(np.log(rho)) / T < 2 * GROWTH_TOL:
        return   # marginal: growth slower than 1/(10 s) either way
    assert loop.radius == pytest.approx(rho, abs=1e-4)
    assert (loop.note() is not None) == (rho > 1.0) == loop.unstable


@settings(max_examples=40, deadline=None)
@given(kd=st.floats(1.0, 400.0), steps=st.integers(1, 8), q2=st.floats(-3.1, 3.1))
def test_a_held_damper_is_unstable_exactly_past_kd_T_lambda_2(kd, steps, q2):
    """kp = 0: rho = max(1, |1 - kd T mu|) but for the gravity compensation's own lag over the hold (< 1e-3)."""
    T = steps * 1e-3
    q = np.array([0.3, q2])
    mu = np.linalg.eigvalsh(np.linalg.inv(ARM.mass_matrix(q)))
    x = kd * T * mu.max()
    loop = held_loop(ARM, law_gains(pd_law(ARM, 0.0, kd, q), q, np.zeros(2)), q, T)
    assert loop.damping_number == pytest.approx(x, rel=1e-6, abs=1e-9)
    assert loop.radius == pytest.approx(max(1.0, *np.abs(1.0 - kd * T * mu)), rel=1e-3, abs=1e-3)
    if abs(x - 2.0) < 0.01:
        return
    assert loop.unstable == (x > 2.0)
    if x > 2.0:
        assert "lower kd or shorten the period" in loop.note()


def test_period_is_checked():
    with pytest.raises(ValueError, match="period must be a time > 0 s, got 0.0"):
        held_loop(ARM, np.zeros((2, 4)), [0.0, 1.0], 0.0)


def test_a_law_that_does_not_hold_the_arm_is_not_the_holds_fault():
    """Zero torque at (0, 90 deg): the arm falls whatever the period, so no note (the note is about the hold)."""
    q = np.array([0.0, np.pi / 2])
    loop = held_loop(ARM, law_gains(lambda q, qd: np.zeros(2), q, np.zeros(2)), q, 0.004)
    A, _ = ARM.linearize(q)
    assert np.max(np.linalg.eigvals(A).real) > 1.0 and not loop.continuous_stable
    assert loop.radius > 1.0 and not loop.unstable and loop.note() is None
