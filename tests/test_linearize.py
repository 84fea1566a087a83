"""Arm.linearize against two independent references.

* A SymPy derivation inside this test: the Lagrangian of two rods built from
  their centre-of-mass velocities (not from a known M), Euler-Lagrange for
  tau(q, qd, qdd), solved for qdd symbolically, and the Jacobians
  d(qd, qdd)/d(q, qd) and d qdd/d tau taken by SymPy.
* Central finite differences of Arm.forward_dynamics.

The operating points are random states with random torques (not only
equilibria), for arms with general centres of mass and inertias.
"""

from __future__ import annotations

import numpy as np
import pytest

from _arms import NARROW, random_arm
from twolink import Arm

TOL = 1e-12


def random_arms(rng, n):
    arms = [Arm(1.0, 0.7, 1.0, 1.0), Arm(0.8, 0.8, 1.5, 0.5, g=0.0)]
    for _ in range(n - 2):
        arms.append(random_arm(rng, **NARROW))
    return arms


def random_points(rng, n):
    return rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-4, 4, (n, 2)), rng.normal(0, 10, (n, 2))


def rel_err(a, b):
    """Largest per-state Frobenius error relative to the reference's norm."""
    axes = tuple(range(1, np.ndim(b)))
    return float(np.max(np.sqrt(np.sum((a - b) ** 2, axis=axes)) / np.sqrt(np.sum(b * b, axis=axes))))


# ------------------------------------------------------------------ SymPy
@pytest.fixture(scope="module")
def symbolic():
    sp = pytest.importorskip("sympy")
    m1, m2, l1, l2, lc1, lc2, I1, I2, g = sp.symbols("m1 m2 l1 l2 lc1 lc2 I1 I2 g", real=True)
    t = sp.Symbol("t", real=True)
    f1, f2 = sp.Function("f1")(t), sp.Function("f2")(t)
    th2 = f1 + f2                                     # link 2 from +x; q2 is relative
    c1 = sp.Matrix([lc1 * sp.cos(f1), lc1 * sp.sin(f1)])
    c2 = sp.Matrix([l1 * sp.cos(f1) + lc2 * sp.cos(th2), l1 * sp.sin(f1) + lc2 * sp.sin(th2)])
    v1, v2 = c1.diff(t), c2.diff(t)
    K = (m1 * v1.dot(v1) + m2 * v2.dot(v2) + I1 * f1.diff(t) ** 2 + I2 * th2.diff(t) ** 2) / 2
    V = g * (m1 * c1[1] + m2 * c2[1])
    L = K - V
    q = sp.symbols("q1 q2", real=True)
    qd = sp.symbols("qd1 qd2", real=True)
    qdd = sp.symbols("qdd1 qdd2", real=True)
    tau = sp.symbols("tau1 tau2", real=True)

    def to_symbols(expr):
        expr = expr.subs({f.diff(t, 2): s for f, s in zip((f1, f2), qdd)})
        expr = expr.subs({f.diff(t): s for f, s in zip((f1, f2), qd)})
        return expr.subs({f: s for f, s in zip((f1, f2), q)})

    lhs = [sp.expand(to_symbols(sp.diff(L.diff(f.diff(t)), t) - L.diff(f))) for f in (f1, f2)]
    # lhs = M qdd + h: the coefficients of qdd and the rest, then qdd = M^-1 (tau - h) symbolically
    M = sp.Matrix(2, 2, lambda i, j: lhs[i].diff(qdd[j]))
    h = sp.Matrix([lhs[i].subs(dict.fromkeys(qdd, 0)) for i in range(2)])
    accel = M.LUsolve(sp.Matrix(tau) - h)
    f = sp.Matrix([qd[0], qd[1], accel[0], accel[1]])
    x = sp.Matrix([*q, *qd])
    A = f.jacobian(x)
    B = f.jacobian(sp.Matrix(tau))
    args = (*q, *qd, *tau, m1, m2, l1, l2, lc1, lc2, I1, I2, g)
    fA = sp.lambdify(args, A, "numpy", cse=True)
    fB = sp.lambdify(args, B, "numpy", cse=True)

    def evaluate(arm, q_, qd_, tau_):
        prm = (arm.m1, arm.m2, arm.l1, arm.l2, arm.lc1, arm.lc2, arm.I1, arm.I2, arm.g)
        As, Bs = [], []
        for i in range(len(q_)):
            vals = (*q_[i], *qd_[i], *tau_[i], *prm)
            As.append(np.array(fA(*vals), dtype=float))
            Bs.append(np.array(fB(*vals), dtype=float))
        return np.array(As), np.array(Bs)
    return evaluate


def test_linearize_matches_the_sympy_jacobian(symbolic):
    rng = np.random.default_rng(10)
    for arm in random_arms(rng, 6):
        q, qd, tau = random_points(rng, 60)
        A, B = arm.linearize(q, qd, tau)
        A_sym, B_sym = symbolic(arm, q, qd, tau)
        assert rel_err(A, A_sym) < TOL
        assert rel_err(B, B_sym) < TOL


def test_the_holding_torque_is_the_default(symbolic):
    rng = np.random.default_rng(11)
    for arm in random_arms(rng, 4):
        q, qd, _ = random_points(rng, 30)
        hold = arm.inverse_dynamics(q, qd, np.zeros_like(q))
        A, B = arm.linearize(q, qd)
        A_sym, B_sym = symbolic(arm, q, qd, hold)
        assert rel_err(A, A_sym) < TOL and rel_err(B, B_sym) < TOL
        # at rest the default is gravity, and the point is an equilibrium
        A0, B0 = arm.linearize(q)
        np.testing.assert_array_equal(A0, arm.linearize(q, (0.0, 0.0), arm.gravity(q))[0])
        np.testing.assert_allclose(arm.forward_dynamics(q, np.zeros_like(q), arm.gravity(q)), 0.0, atol=1e-12)


# ------------------------------------------------------ finite differences
def f(arm, x, u):
    return np.concatenate([x[..., 2:], arm.forward_dynamics(x[..., :2], x[..., 2:], u)], axis=-1)


def central_differences(arm, q, qd, tau, h=1e-6):
    x = np.concatenate([q, qd], axis=-1)
    A = np.stack([(f(arm, x + h * e, tau) - f(arm, x - h * e, tau)) / (2 * h) for e in np.eye(4)], axis=-1)
    B = np.stack([(f(arm, x, tau + h * e) - f(arm, x, tau - h * e)) / (2 * h) for e in np.eye(2)], axis=-1)
    return A, B


def test_linearize_matches_central_differences():
    rng = np.random.default_rng(12)
    for arm in random_arms(rng, 6):
        q, qd, tau = random_points(rng, 200)
        A, B = arm.linearize(q, qd, tau)
        A_fd, B_fd = central_differences(arm, q, qd, tau)
        # truncation O(h^2 f''') and rounding O(eps f / h) leave about 1e-8 relative
        assert rel_err(A, A_fd) < 1e-7
        assert rel_err(B, B_fd) < 1e-7


def test_structure():
    arm = random_arms(np.random.default_rng(13), 3)[2]
    q, qd, tau = random_points(np.random.default_rng(14), 20)
    A, B = arm.linearize(q, qd, tau)
    np.testing.assert_array_equal(A[:, :2, :2], 0.0)
    np.testing.assert_array_equal(A[:, :2, 2:], np.broadcast_to(np.eye(2), (20, 2, 2)))
    np.testing.assert_array_equal(B[:, :2], 0.0)
    # the input block is M^-1: M B_lower = I
    np.testing.assert_allclose(arm.mass_matrix(q) @ B[:, 2:], np.broadcast_to(np.eye(2), (20, 2, 2)),
                               rtol=0, atol=1e-13)
    # q1 enters through gravity only: without gravity the dynamics do not depend on q1
    A0, _ = arm.replace(g=0.0).linearize(q, qd, tau)
    np.testing.assert_array_equal(A0[:, 2:, 0], 0.0)


@pytest.mark.parametrize("shape", [(), (5,), (3, 4)])
def test_batches_equal_a_loop_of_single_states(shape):
    rng = np.random.default_rng(15)
    arm = random_arms(rng, 3)[2]
    q = rng.uniform(-3, 3, shape + (2,))
    qd = rng.uniform(-3, 3, shape + (2,))
    tau = rng.normal(0, 3, shape + (2,))
    A, B = arm.linearize(q, qd, tau)
    assert A.shape == shape + (4, 4) and B.shape == shape + (4, 2)
    for idx in np.ndindex(*shape):
        A1, B1 = arm.linearize(q[idx], qd[idx], tau[idx])
        np.testing.assert_array_equal(A[idx], A1)
        np.testing.assert_array_equal(B[idx], B1)
    # one operating velocity broadcast over a batch of angles
    A2, _ = arm.linearize(q, qd.reshape(-1, 2)[0])
    assert A2.shape == shape + (4, 4)


def test_bad_shapes_are_refused():
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 2\), got shape \(3,\)"):
        arm.linearize([0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="shapes do not broadcast"):
        arm.linearize(np.zeros((3, 2)), np.zeros((4, 2)))


# ------------------------------------------------------------- Pinocchio
def test_linearize_matches_pinocchios_analytic_aba_derivatives():
    # A third reference: Pinocchio's analytic derivatives of its articulated-body algorithm,
    # on the model it reads from Arm.to_urdf() (continuous joints: q is (cos, sin) per joint,
    # the derivatives are taken along the joint angle).
    pin = pytest.importorskip("pinocchio")
    rng = np.random.default_rng(16)
    for arm in random_arms(rng, 4):
        model = pin.buildModelFromXML(arm.to_urdf())
        model.gravity.linear = np.array([0.0, -arm.g, 0.0])
        data = model.createData()
        q, qd, tau = random_points(rng, 40)
        A, B = arm.linearize(q, qd, tau)
        for i in range(len(q)):
            qp = np.array([np.cos(q[i, 0]), np.sin(q[i, 0]), np.cos(q[i, 1]), np.sin(q[i, 1])])
            dq, dv, minv = (np.array(x) for x in pin.computeABADerivatives(model, data, qp, qd[i], tau[i]))
            minv = np.triu(minv) + np.triu(minv, 1).T
            ref_A = np.block([[np.zeros((2, 2)), np.eye(2)], [dq, dv]])
            assert rel_err(A[i][None], ref_A[None]) < TOL
            assert rel_err(B[i][None, 2:], minv[None]) < TOL
