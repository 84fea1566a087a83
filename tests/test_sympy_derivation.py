"""The equations of motion derived symbolically, inside this test, and compared with Arm.

Two rods with general centre-of-mass distances lc and inertias I are written
down twice, once in relative joint angles and once in the mini-project's
absolute link angles. SymPy forms L = K - V from the centre-of-mass
velocities and differentiates it (Euler-Lagrange); the results are compiled
with lambdify once per module and compared with the closed form in Arm at
random states. The mini-project's hand derivation (uniform rods, absolute
angles) is then checked line by line against the same symbolic result,
which shows which of its lines are right and which carry a slip.
"""

from __future__ import annotations

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from _arms import NARROW, random_arm  # noqa: E402
from twolink import Arm, to_absolute, torque_to_relative  # noqa: E402

PARAMS = sp.symbols("m1 m2 l1 l2 lc1 lc2 I1 I2 g", real=True)
m1, m2, l1, l2, lc1, lc2, I1, I2, g = PARAMS
t = sp.Symbol("t", real=True)
Q = sp.symbols("q1 q2", real=True)
QD = sp.symbols("qd1 qd2", real=True)
QDD = sp.symbols("qdd1 qdd2", real=True)
STATE = (*Q, *QD, *QDD)


def _lagrangian(absolute: bool):
    """L(q, qd) of the two rods, built from the centres of mass (not from a known M)."""
    f1, f2 = sp.Function("f1")(t), sp.Function("f2")(t)
    th1 = f1
    th2 = f2 if absolute else f1 + f2  # angle of link 2 from world +x
    c1 = sp.Matrix([lc1 * sp.cos(th1), lc1 * sp.sin(th1)])
    c2 = sp.Matrix([l1 * sp.cos(th1) + lc2 * sp.cos(th2), l1 * sp.sin(th1) + lc2 * sp.sin(th2)])
    v1, v2 = c1.diff(t), c2.diff(t)
    K = (m1 * v1.dot(v1) + m2 * v2.dot(v2) + I1 * th1.diff(t) ** 2 + I2 * th2.diff(t) ** 2) / 2
    V = g * (m1 * c1[1] + m2 * c2[1])
    return (f1, f2), K, V


def _to_symbols(expr, funcs):
    # second derivatives first, or they would be caught by the first-derivative rule
    expr = expr.subs({f.diff(t, 2): qdd for f, qdd in zip(funcs, QDD)})
    expr = expr.subs({f.diff(t): qd for f, qd in zip(funcs, QD)})
    return expr.subs({f: q for f, q in zip(funcs, Q)})


def derive(absolute: bool):
    """tau = M qdd + C qd + G by Euler-Lagrange, as SymPy expressions in (Q, QD, QDD)."""
    funcs, K, V = _lagrangian(absolute)
    L = K - V
    tau = [sp.expand(_to_symbols(sp.diff(L.diff(f.diff(t)), t) - L.diff(f), funcs)) for f in funcs]
    M = sp.Matrix(2, 2, lambda i, j: sp.expand(tau[i].diff(QDD[j])))
    G = [tau_i.subs({**dict.fromkeys(QD, 0), **dict.fromkeys(QDD, 0)}) for tau_i in tau]
    Cqd = [sp.expand(tau[i] - sum(M[i, j] * QDD[j] for j in range(2)) - G[i]) for i in range(2)]
    return {"tau": tau, "M": M, "G": G, "Cqd": Cqd,
            "K": sp.expand(_to_symbols(K, funcs)), "V": sp.expand(_to_symbols(V, funcs)),
            "L": sp.expand(_to_symbols(L, funcs))}


def is_zero(expr) -> bool:
    """Exact zero test for trigonometric polynomials: rewrite in exponentials and expand."""
    return sp.expand(sp.expand(expr).rewrite(sp.exp)) == 0


def lam(expr):
    """Compile an expression of (STATE, PARAMS) into a numpy function that broadcasts."""
    f = sp.lambdify((*STATE, *PARAMS), expr, "numpy")

    def call(state, arm):
        args = [state[..., k] for k in range(6)] + [arm.m1, arm.m2, arm.l1, arm.l2, arm.lc1, arm.lc2,
                                                     arm.I1, arm.I2, arm.g]
        return np.broadcast_to(np.asarray(f(*args), float), state.shape[:-1])
    return call


@pytest.fixture(scope="module")
def sym():
    out = {}
    for name, absolute in (("rel", False), ("abs", True)):
        d = derive(absolute)
        d["f_tau"] = [lam(e) for e in d["tau"]]
        d["f_M"] = [[lam(d["M"][i, j]) for j in range(2)] for i in range(2)]
        d["f_G"] = [lam(e) for e in d["G"]]
        d["f_Cqd"] = [lam(e) for e in d["Cqd"]]
        out[name] = d
    return out


def random_arms(rng, n):
    arms = [Arm(1.0, 0.7, 1.0, 1.0)]
    for _ in range(n - 1):
        arms.append(random_arm(rng, **NARROW))
    return arms


def random_state(rng, n):
    return np.concatenate([rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-4, 4, (n, 2)),
                           rng.uniform(-10, 10, (n, 2))], axis=-1)


def rel_err(a, b, floor=1e-300):
    """Largest error relative to the size of the reference (vector- or matrix-wise).

    ``floor`` (per state) is the natural size of the term, for states where the
    reference itself nearly cancels (e.g. C qd near sin q2 = 0).
    """
    a, b = np.asarray(a), np.asarray(b)
    axes = tuple(range(1, b.ndim))
    scale = np.maximum(np.sqrt(np.sum(b * b, axis=axes)), floor)
    return float(np.max(np.sqrt(np.sum((a - b) ** 2, axis=axes)) / scale))


def eval_vec(fs, state, arm):
    return np.stack([f(state, arm) for f in fs], -1)


def eval_mat(fs, state, arm):
    return np.stack([np.stack([f(state, arm) for f in row], -1) for row in fs], -2)


TOL = 1e-12
N = 300


def test_relative_angles_match_arm(sym):
    d = sym["rel"]
    rng = np.random.default_rng(0)
    for arm in random_arms(rng, 6):
        s = random_state(rng, N)
        q, qd, qdd = s[:, 0:2], s[:, 2:4], s[:, 4:6]
        assert rel_err(arm.mass_matrix(q), eval_mat(d["f_M"], s, arm)) < TOL
        assert rel_err(arm.coriolis(q, qd), eval_vec(d["f_Cqd"], s, arm),
                       floor=abs(arm.params.b) * np.sum(qd * qd, -1)) < TOL
        assert rel_err(arm.gravity(q), eval_vec(d["f_G"], s, arm),
                       floor=abs(arm.params.g1) + abs(arm.params.g2) + 1e-300) < TOL
        assert rel_err(arm.inverse_dynamics(q, qd, qdd), eval_vec(d["f_tau"], s, arm)) < TOL
        K, V = arm.energy(q, qd)
        K_sym = lam(d["K"])(s, arm)
        V_sym = lam(d["V"])(s, arm)
        np.testing.assert_allclose(K, K_sym, rtol=TOL, atol=TOL)
        # same potential up to the constant that puts zero at the hanging pose
        np.testing.assert_allclose(V - V_sym, (arm.m1 * arm.lc1 + arm.m2 * (arm.l1 + arm.lc2)) * arm.g,
                                   rtol=TOL, atol=1e-12 * (1 + np.max(np.abs(V))))


def test_absolute_angles_map_onto_arm(sym):
    d = sym["abs"]
    rng = np.random.default_rng(1)
    A = np.array([[1.0, 0.0], [1.0, 1.0]])
    for arm in random_arms(rng, 6):
        s = random_state(rng, N)
        q, qd, qdd = s[:, 0:2], s[:, 2:4], s[:, 4:6]
        s_abs = np.concatenate([to_absolute(q), to_absolute(qd), to_absolute(qdd)], -1)
        tau_abs = eval_vec(d["f_tau"], s_abs, arm)
        # motor torques are tau = A^T tau_abs
        assert rel_err(torque_to_relative(tau_abs), arm.inverse_dynamics(q, qd, qdd)) < TOL
        # M_rel = A^T M_abs A
        M_abs = eval_mat(d["f_M"], s_abs, arm)
        assert rel_err(A.T @ M_abs @ A, arm.mass_matrix(q)) < TOL
        # energies are coordinate-free
        K, _ = arm.energy(q, qd)
        np.testing.assert_allclose(lam(d["K"])(s_abs, arm), K, rtol=TOL, atol=TOL)


def test_lumped_parameters_symbolically(sym):
    # M_rel = [[a + 2 b cos q2, d + b cos q2], [d + b cos q2, d]] with
    # a = I1 + I2 + m1 lc1^2 + m2 (l1^2 + lc2^2), b = m2 l1 lc2, d = I2 + m2 lc2^2.
    a = I1 + I2 + m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2)
    b = m2 * l1 * lc2
    d = I2 + m2 * lc2 ** 2
    c2 = sp.cos(Q[1])
    expected = sp.Matrix([[a + 2 * b * c2, d + b * c2], [d + b * c2, d]])
    M = sym["rel"]["M"]
    for i in range(2):
        for j in range(2):
            assert is_zero(M[i, j] - expected[i, j])
    # C qd = b sin q2 (-(2 qd1 qd2 + qd2^2), qd1^2);  G uses g1 = (m1 lc1 + m2 l1) g, g2 = m2 lc2 g
    h = b * sp.sin(Q[1])
    Cqd = sym["rel"]["Cqd"]
    assert is_zero(Cqd[0] + h * (2 * QD[0] * QD[1] + QD[1] ** 2))
    assert is_zero(Cqd[1] - h * QD[0] ** 2)
    G = sym["rel"]["G"]
    g12 = m2 * lc2 * g * sp.cos(Q[0] + Q[1])
    assert is_zero(G[0] - (m1 * lc1 + m2 * l1) * g * sp.cos(Q[0]) - g12)
    assert is_zero(G[1] - g12)
    # and Arm.params holds the same numbers
    arm = Arm(1.3, 0.6, 2.0, 0.7, lc1=0.4, lc2=0.5, I1=0.1, I2=0.05, g=9.0)
    vals = {m1: arm.m1, m2: arm.m2, l1: arm.l1, l2: arm.l2, lc1: arm.lc1, lc2: arm.lc2, I1: arm.I1, I2: arm.I2,
            g: arm.g}
    p = arm.params
    assert p.a == pytest.approx(float(a.subs(vals)), rel=1e-14)
    assert p.b == pytest.approx(float(b.subs(vals)), rel=1e-14)
    assert p.d == pytest.approx(float(d.subs(vals)), rel=1e-14)
    assert p.g1 == pytest.approx(float(((m1 * lc1 + m2 * l1) * g).subs(vals)), rel=1e-14)
    assert p.g2 == pytest.approx(float((m2 * lc2 * g).subs(vals)), rel=1e-14)


# ------------------------------------------------------------------------
# The mini-project's hand derivation: uniform rods (lc = l/2, I = m l^2/12),
# absolute angles q1, q2 (both from +x). Its formulas, transcribed as printed.

UNIFORM = {lc1: l1 / 2, lc2: l2 / 2, I1: m1 * l1 ** 2 / 12, I2: m2 * l2 ** 2 / 12}
q1, q2 = Q
qd1, qd2 = QD
qdd1, qdd2 = QDD
c21, s21 = sp.cos(q2 - q1), sp.sin(q2 - q1)
R = sp.Rational

MINI = {
    # K as first written, with (l1 qd1)^2
    "K": R(1, 2) * (R(1, 3) * m1 * l1 ** 2) * qd1 ** 2 + R(1, 2) * (R(1, 12) * m2 * l2 ** 2) * qd2 ** 2
    + R(1, 2) * m2 * ((l1 * qd1) ** 2 + (l2 / 2 * qd2) ** 2 + qd1 * qd2 * l1 * l2 * c21),
    "V": m1 * g * l1 / 2 * sp.sin(q1) + m2 * g * (l1 * sp.sin(q1) + l2 / 2 * sp.sin(q2)),
    # the script L, where (l1 qd1)^2 became l1 qd1^2
    "L_printed": R(1, 2) * (R(1, 3) * m1 * l1 ** 2) * qd1 ** 2 + R(1, 2) * (R(1, 12) * m2 * l2 ** 2) * qd2 ** 2
    + R(1, 2) * m2 * (l1 * qd1 ** 2 + (l2 / 2 * qd2) ** 2 + qd1 * qd2 * l1 * l2 * c21)
    - m1 * g * l1 / 2 * sp.sin(q1) - m2 * g * (l1 * sp.sin(q1) + l2 / 2 * sp.sin(q2)),
    "dL_dqd1": R(1, 3) * m1 * l1 ** 2 * qd1 + m2 * l1 ** 2 * qd1 + m2 * qd2 / 2 * l1 * l2 * c21,
    "dL_dqd2_printed": R(1, 12) * m2 * l2 ** 2 * qd2 + R(1, 4) * m2 * l2 ** 2 * qd2 + m2 * qd1 * l1 * l2 * c21,
    "dL_dqd2_fixed": R(1, 12) * m2 * l2 ** 2 * qd2 + R(1, 4) * m2 * l2 ** 2 * qd2 + m2 * qd1 / 2 * l1 * l2 * c21,
    "dL_dq1": R(1, 2) * m2 * qd1 * qd2 * l1 * l2 * s21 - m1 * g * l1 / 2 * sp.cos(q1) - m2 * g * l1 * sp.cos(q1),
    "dL_dq2": -R(1, 2) * m2 * qd1 * qd2 * l1 * l2 * s21 - m2 * g * l2 / 2 * sp.cos(q2),
    "eq5": R(1, 3) * m1 * l1 ** 2 * qdd1 + m2 * l1 ** 2 * qdd1 + m2 / 2 * qdd2 * l1 * l2 * c21
    - m2 / 2 * qd2 * (qd2 - qd1) * l1 * l2 * s21 - R(1, 2) * m2 * qd1 * qd2 * l1 * l2 * s21
    + m1 * g * l1 / 2 * sp.cos(q1) + m2 * g * l1 * sp.cos(q1),
}


def eq6(coef, cos_factor):
    """Equation (6) with a chosen q''2 coefficient and the factor multiplying the cos term."""
    return (coef * m2 * l2 ** 2 * qdd2 + m2 * cos_factor / 2 * l1 * l2 * c21
            - m2 * qd1 / 2 * (qd2 - qd1) * l1 * l2 * s21 + R(1, 2) * m2 * qd1 * qd2 * l1 * l2 * s21
            + m2 * g * l2 / 2 * sp.cos(q2))


EQ6 = {
    "printed": eq6(R(1, 2) + R(1, 4), qd1),          # as in the mini-project
    "coef_fixed_only": eq6(R(1, 12) + R(1, 4), qd1),
    "qdd1_fixed_only": eq6(R(1, 2) + R(1, 4), qdd1),
    "corrected": eq6(R(1, 12) + R(1, 4), qdd1),      # m2 l2^2 / 3 and q''1
}


@pytest.fixture(scope="module")
def mini(sym):
    d = sym["abs"]
    ref = {k: sp.expand(d[k].subs(UNIFORM)) for k in ("K", "V", "L")}
    L = ref["L"]
    ref["dL_dqd1"] = L.diff(qd1)
    ref["dL_dqd2"] = L.diff(qd2)
    ref["dL_dq1"] = L.diff(q1)
    ref["dL_dq2"] = L.diff(q2)
    ref["tau1"] = d["tau"][0].subs(UNIFORM)
    ref["tau2"] = d["tau"][1].subs(UNIFORM)
    f = {k: lam(v) for k, v in ref.items()}
    m = {k: lam(v) for k, v in {**MINI, **{"eq6_" + k: v for k, v in EQ6.items()}}.items()}
    # L by Euler-Lagrange from the *printed* Lagrangian, to show the slip matters if taken literally
    Lp = MINI["L_printed"]
    m["tau1_from_printed_L"] = lam(sp.diff(Lp, qd1).diff(qd1) * qdd1 + sp.diff(Lp, qd1).diff(qd2) * qdd2
                                   + sp.diff(Lp, qd1).diff(q1) * qd1 + sp.diff(Lp, qd1).diff(q2) * qd2
                                   - Lp.diff(q1))
    return f, m


def uniform_cases(rng, n_arms=5):
    arms = [Arm(1.0, 0.7, 1.0, 1.0)]
    for _ in range(n_arms - 1):
        arms.append(Arm(*rng.uniform(0.3, 2.0, 2), *rng.uniform(0.3, 3.0, 2), g=rng.uniform(1, 15)))
    return [(arm, random_state(rng, 200)) for arm in arms]


def agree(a, b):
    return np.max(np.abs(a - b)) <= 1e-12 * (1 + np.max(np.abs(b)))


def test_mini_project_kinetic_and_potential_energy_are_right(mini):
    f, m = mini
    for arm, s in uniform_cases(np.random.default_rng(2)):
        assert agree(m["K"](s, arm), f["K"](s, arm))
        assert agree(m["V"](s, arm), f["V"](s, arm))


def test_slip_l1_qd1_squared_in_the_lagrangian(mini):
    # L as printed has l1 qd1^2 where K had (l1 qd1)^2: the printed L differs from
    # K - V (and is not even dimensionally consistent) ...
    f, m = mini
    for arm, s in uniform_cases(np.random.default_rng(3)):
        L_ref = f["K"](s, arm) - f["V"](s, arm)
        assert agree(m["K"](s, arm) - m["V"](s, arm), L_ref)
        if arm.l1 != 1.0:
            assert not agree(m["L_printed"](s, arm), L_ref)
            # ... and taken literally it would change tau1; the derivation carries on
            # with m2 l1^2 qd1 in dL/dqd1, i.e. with the correct term.
            assert not agree(m["tau1_from_printed_L"](s, arm), f["tau1"](s, arm))
        assert agree(m["dL_dqd1"](s, arm), f["dL_dqd1"](s, arm))


def test_slip_half_missing_in_dL_dqd2(mini):
    f, m = mini
    for arm, s in uniform_cases(np.random.default_rng(4)):
        assert not agree(m["dL_dqd2_printed"](s, arm), f["dL_dqd2"](s, arm))
        assert agree(m["dL_dqd2_fixed"](s, arm), f["dL_dqd2"](s, arm))
        # the q-derivatives are right as printed
        assert agree(m["dL_dq1"](s, arm), f["dL_dq1"](s, arm))
        assert agree(m["dL_dq2"](s, arm), f["dL_dq2"](s, arm))


def test_equation_5_is_right(mini):
    f, m = mini
    for arm, s in uniform_cases(np.random.default_rng(5)):
        assert agree(m["eq5"](s, arm), f["tau1"](s, arm))


def test_equation_6_slips(mini):
    f, m = mini
    for arm, s in uniform_cases(np.random.default_rng(6)):
        ref = f["tau2"](s, arm)
        assert not agree(m["eq6_printed"](s, arm), ref)
        assert not agree(m["eq6_coef_fixed_only"](s, arm), ref)   # the cos term still needs q''1
        assert not agree(m["eq6_qdd1_fixed_only"](s, arm), ref)   # the coefficient still needs 1/12
        assert agree(m["eq6_corrected"](s, arm), ref)
    # The size of the printed slip in the coefficient alone: 1/2 + 1/4 vs 1/12 + 1/4 = 1/3
    assert R(1, 12) + R(1, 4) == R(1, 3)


def test_corrected_mini_project_equations_give_arm_torques(mini):
    # Equations (5) and corrected (6) are generalised forces of the absolute angles;
    # the motor torques are (tau_abs1 + tau_abs2, tau_abs2).
    _, m = mini
    for arm, s in uniform_cases(np.random.default_rng(7)):
        q = np.stack([s[:, 0], s[:, 1] - s[:, 0]], -1)      # to relative
        qd = np.stack([s[:, 2], s[:, 3] - s[:, 2]], -1)
        qdd = np.stack([s[:, 4], s[:, 5] - s[:, 4]], -1)
        tau_abs = np.stack([m["eq5"](s, arm), m["eq6_corrected"](s, arm)], -1)
        assert rel_err(torque_to_relative(tau_abs), arm.inverse_dynamics(q, qd, qdd)) < TOL


def test_mini_project_lines_symbolically(sym):
    # The same verdicts as exact symbolic identities (uniform rods, absolute angles).
    abs_ = sym["abs"]
    L = sp.expand(abs_["L"].subs(UNIFORM))
    tau1 = sp.expand(abs_["tau"][0].subs(UNIFORM))
    tau2 = sp.expand(abs_["tau"][1].subs(UNIFORM))
    assert is_zero(MINI["K"] - MINI["V"] - L)
    assert not is_zero(MINI["L_printed"] - L)
    assert is_zero(MINI["dL_dqd1"] - L.diff(qd1))
    assert not is_zero(MINI["dL_dqd2_printed"] - L.diff(qd2))
    assert is_zero(MINI["dL_dqd2_fixed"] - L.diff(qd2))
    assert is_zero(MINI["eq5"] - tau1)
    assert is_zero(EQ6["corrected"] - tau2)
    for name in ("printed", "coef_fixed_only", "qdd1_fixed_only"):
        assert not is_zero(EQ6[name] - tau2), name
    # What exactly the printed eq. (6) gets wrong:
    assert is_zero(EQ6["printed"] - tau2
                   - (R(1, 2) - R(1, 12)) * m2 * l2 ** 2 * qdd2
                   - m2 / 2 * l1 * l2 * c21 * (qd1 - qdd1))


# ------------------------------------------------------------------------
# `twolink check` grades against the model and names the mini-project's slips from the model
# plus each slip's change. Here the student's functions come straight from the SymPy
# derivation (and the slipped lines above): the right ones must pass to rounding, each slip
# must be named.

def _euler_lagrange(L, p=None):
    """``tau = d/dt p - dL/dq`` along (q, qd, qdd), with ``p = dL/dqd`` unless a (slipped) momentum is given."""
    p = [L.diff(qd) for qd in QD] if p is None else p
    tau = [sum(p_i.diff(QD[j]) * QDD[j] + p_i.diff(Q[j]) * QD[j] for j in range(2)) - L.diff(Q[i])
           for i, p_i in enumerate(p)]
    return p, tau


def _student(L, p, tau):
    """The Task 0 functions a student would write from these expressions (one state at a time)."""
    fL, fp, ft = lam(L), [lam(e) for e in p], [lam(e) for e in tau]
    fM = [[lam(sp.expand(t_i.diff(QDD[j]))) for j in range(2)] for t_i in tau]

    def state(q, qd=(0.0, 0.0), qdd=(0.0, 0.0)):
        return np.array([*q, *qd, *qdd], dtype=float)

    return {"lagrangian": lambda q, qd, arm: float(fL(state(q, qd), arm)),
            "momentum": lambda q, qd, arm: [float(f(state(q, qd), arm)) for f in fp],
            "inverse_dynamics": lambda q, qd, qdd, arm: [float(f(state(q, qd, qdd), arm)) for f in ft],
            "mass_matrix": lambda q, arm: [[float(f(state(q), arm)) for f in row] for row in fM]}


def test_check_grades_against_the_symbolic_derivation_in_both_conventions(sym):
    from twolink.check import check

    for conv, angles in (("rel", "relative"), ("abs", "absolute")):
        L = sym[conv]["L"]
        p, tau = _euler_lagrange(L)
        report = check(_student(L, p, tau), angles=angles, states=60, arms=3, seed=1)
        assert report.passed, report.table()
        for row in report.rows:
            assert row.max_rel_error < 1e-12, (angles, row.name, row.max_rel_error)


def test_check_names_each_slip_derived_symbolically(sym):
    from twolink.check import check

    L = sp.expand(sym["abs"]["L"].subs(UNIFORM))
    p, tau = _euler_lagrange(L)
    cases = {
        "l1-qd1-squared": _student(MINI["L_printed"], *_euler_lagrange(MINI["L_printed"])),
        "half-missing-dL-dqd2": _student(L, *_euler_lagrange(L, [p[0], MINI["dL_dqd2_printed"]])),
        "eq6-coefficient-and-qd1": _student(L, p, [MINI["eq5"], EQ6["printed"]]),
        "eq6-coefficient": _student(L, p, [MINI["eq5"], EQ6["qdd1_fixed_only"]]),
        "eq6-qd1": _student(L, p, [MINI["eq5"], EQ6["coef_fixed_only"]]),
    }
    wrong = {"l1-qd1-squared": {"lagrangian", "momentum", "mass_matrix", "inverse_dynamics"},
             "half-missing-dL-dqd2": {"momentum", "mass_matrix", "inverse_dynamics"}}
    for slip, funcs in cases.items():
        rows = {r.name: r for r in check(funcs, angles="absolute", states=60, arms=3, seed=2).rows}
        expected = wrong.get(slip, {"mass_matrix", "inverse_dynamics"})
        for name, row in rows.items():
            if name in expected:
                assert row.status == "fail" and row.slip_id == slip, (slip, name, row.status, row.slip_id)
            else:
                assert row.status == "pass", (slip, name, row.max_rel_error)


# ------------------------------------------------- the benchmark plant: friction and a geared rotor
def derive_plant():
    """tau of the RealAIGym plant by Euler-Lagrange: the two rods, a rotor of inertia Ir per joint and friction.

    The rotor of joint 1 sits on the base and turns at ``gr qd1``; the rotor of joint 2 rides on link 1 and turns
    at ``qd1 - gr qd2`` (the sense the benchmark's plant.py gives it: its ``M12`` carries ``-gr Ir``). Friction is
    a generalised force ``-F_i`` with ``F_i = b_i qd_i + cf_i atan(100 qd_i)``, so it adds ``+F`` to the torque.
    """
    Ir, gr, b1, b2, cf1, cf2 = EXTRA
    funcs, K, V = _lagrangian(False)
    f1, f2 = funcs
    K = K + Ir * (gr * f1.diff(t)) ** 2 / 2 + Ir * (f1.diff(t) - gr * f2.diff(t)) ** 2 / 2
    L = K - V
    tau = [_to_symbols(sp.diff(L.diff(f.diff(t)), t) - L.diff(f), funcs) for f in funcs]
    tau[0] += b1 * QD[0] + cf1 * sp.atan(100 * QD[0])
    tau[1] += b2 * QD[1] + cf2 * sp.atan(100 * QD[1])
    M = sp.Matrix(2, 2, lambda i, j: sp.expand(tau[i].diff(QDD[j])))
    return [sp.expand(x) for x in tau], M


EXTRA = sp.symbols("Ir gr b1 b2 cf1 cf2", real=True)


@pytest.fixture(scope="module")
def plant():
    return derive_plant()


def test_the_rotor_enters_m_as_the_benchmark_plant_writes_it(plant):
    _, M = plant
    rods = derive(False)["M"]
    Ir, gr = EXTRA[:2]
    rotor = sp.Matrix([[gr ** 2 * Ir + Ir, -gr * Ir], [-gr * Ir, gr ** 2 * Ir]])
    assert all(is_zero(e) for e in (M - rods - rotor))


def test_friction_and_rotor_match_arm(plant):
    tau, _ = plant
    f = sp.lambdify((*STATE, *PARAMS, *EXTRA), tau, "numpy")
    rng = np.random.default_rng(22)
    for k in range(6):
        base = random_arm(rng, **NARROW)
        extra = dict(Ir=rng.uniform(0.0, 0.05), gr=rng.uniform(0.0, 10.0), b1=rng.uniform(0.0, 1.0),
                     b2=rng.uniform(0.0, 1.0), cf1=rng.uniform(0.0, 0.5), cf2=rng.uniform(0.0, 0.5))
        arm = base.replace(**extra)
        state = np.concatenate([rng.uniform(-np.pi, np.pi, (40, 2)), rng.normal(0.0, 0.05 if k % 2 else 3.0, (40, 2)),
                                rng.normal(0.0, 5.0, (40, 2))], axis=-1)
        args = [state[:, j] for j in range(6)] + [arm.m1, arm.m2, arm.l1, arm.l2, arm.lc1, arm.lc2, arm.I1, arm.I2,
                                                  arm.g] + [extra[n] for n in ("Ir", "gr", "b1", "b2", "cf1", "cf2")]
        want = np.stack([np.broadcast_to(np.asarray(x, float), (40,)) for x in f(*args)], axis=-1)
        got = arm.inverse_dynamics(state[:, :2], state[:, 2:4], state[:, 4:])
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.max(np.abs(want)))
        qdd = arm.forward_dynamics(state[:, :2], state[:, 2:4], want)
        np.testing.assert_allclose(qdd, state[:, 4:], rtol=1e-8, atol=1e-9 * np.max(np.abs(state[:, 4:])))
