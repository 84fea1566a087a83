"""Impedance control (Task 3): analytic second-order response, modes, location and drag modes."""

import numpy as np
import pytest

import twolink as tl
from twolink.control import Impedance, effective_mass
from twolink.sim import Simulator, simulate

ARM = tl.Arm(1.0, 0.7, 1.0, 1.0)
REST = np.array([0.9, 0.4])


def _second_order(t, x0, wn, zeta):
    """Free response of x'' + 2 zeta wn x' + wn^2 x = 0 from (x0, 0)."""
    if zeta < 1:
        wd = wn * np.sqrt(1 - zeta**2)
        return x0 * np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    r = np.sqrt(zeta**2 - 1)
    s1, s2 = -wn * (zeta - r), -wn * (zeta + r)
    return x0 * (s2 * np.exp(s1 * t) - s1 * np.exp(s2 * t)) / (s2 - s1)


def test_effective_mass_matches_an_independent_formula():
    q = ARM.ik(REST)
    J, M = ARM.jacobian(q), ARM.mass_matrix(q)
    # Lambda = J^-T M J^-1, written with explicit inverses here on purpose (test only).
    Jinv = np.linalg.inv(J)
    lam = Jinv.T @ M @ Jinv
    masses, dirs = effective_mass(ARM, q)
    np.testing.assert_allclose(masses, np.sort(np.linalg.eigvalsh(lam)), rtol=1e-12)
    for i in range(2):
        np.testing.assert_allclose(lam @ dirs[:, i], masses[i] * dirs[:, i], atol=1e-12)


@pytest.mark.parametrize("k, b", [(1000.0, 15.0), (1000.0, 150.0)])
def test_small_displacement_matches_the_analytic_second_order_system(k, b):
    ctrl = Impedance(k, b, REST)
    q_rest = ARM.ik(REST)
    ctrl.reset(ARM, 0.0, q_rest, np.zeros(2))
    modes = ctrl.modes(ARM)
    masses, dirs = effective_mass(ARM, q_rest)
    for i in range(2):
        m, e = masses[i], dirs[:, i]
        wn, zeta = np.sqrt(k / m), b / (2 * np.sqrt(k * m))
        assert modes["natural_frequency"][i] == pytest.approx(wn, rel=1e-12)
        assert modes["damping_ratio"][i] == pytest.approx(zeta, rel=1e-12)
        x0 = 1e-3
        q0 = ARM.ik_near(REST + x0 * e, q_rest)
        # A short control period keeps the sampling lag (about wn dt / 2) small.
        res = simulate(ARM, Impedance(k, b, REST), q0, duration=0.25, dt=2e-4)
        along = (res.ee - REST) @ e
        across = (res.ee - REST) @ dirs[:, 1 - i]
        np.testing.assert_allclose(along, _second_order(res.t, x0, wn, zeta), atol=0.01 * x0)
        assert np.max(np.abs(across)) < 0.01 * x0  # an eigen-direction does not couple


def test_damping_ratio_estimate_is_the_least_damped_mode():
    ctrl = Impedance(1000.0, 30.0, REST)
    m = effective_mass(ARM, ARM.ik(REST))[0]
    assert ctrl.damping_ratio(ARM) == pytest.approx(30.0 / (2 * np.sqrt(1000.0 * m[1])), rel=1e-12)


def test_matrix_gains_modes_solve_the_generalised_problem():
    K = np.array([[800.0, 100.0], [100.0, 300.0]])
    B = 0.01 * K  # proportional damping: the modal estimate is exact (both modes underdamped)
    ctrl = Impedance(K, B, REST)
    q = ARM.ik(REST)
    modes = ctrl.modes(ARM, q)
    lam = np.linalg.inv(ARM.jacobian(q)).T @ ARM.mass_matrix(q) @ np.linalg.inv(ARM.jacobian(q))
    # Independent: eigenvalues of the 4x4 state matrix.
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-np.linalg.solve(lam, K), -np.linalg.solve(lam, B)]])
    s = np.linalg.eigvals(A)
    wn_ref = np.sort(np.unique(np.round(np.abs(s), 9)))
    np.testing.assert_allclose(np.sort(modes["natural_frequency"]), wn_ref, rtol=1e-8)
    zeta_ref = {round(abs(x), 6): -x.real / abs(x) for x in s}
    for wn, z in zip(modes["natural_frequency"], modes["damping_ratio"]):
        assert z == pytest.approx(zeta_ref[round(wn, 6)], rel=1e-8)


def test_spring_released_from_a_displacement_returns_to_rest():
    q0 = ARM.ik([1.3, 0.0])
    res = simulate(ARM, Impedance(1000.0, 30.0, REST), q0, duration=2.0)
    assert np.linalg.norm(res.ee[-1] - REST) < 1e-4


def test_without_gravity_compensation_the_spring_carries_the_weight():
    res = simulate(ARM, Impedance(500.0, 40.0, REST, gravity_compensation=False), ARM.ik(REST), duration=3.0)
    q, x = res.q[-1], res.ee[-1]
    assert x[1] < REST[1] - 1e-3  # it sags
    # Static balance: J^T K (rest - x) = G(q).
    np.testing.assert_allclose(ARM.static_torque(q, 500.0 * (REST - x)), ARM.gravity(q), rtol=1e-5, atol=1e-6)


def test_location_mode_moves_there_then_springs_back():
    point = np.array([1.2, -0.3])
    ctrl = Impedance(1000.0, 30.0, REST, location=point, tf=0.8, hold=0.2)
    res = simulate(ARM, ctrl, ARM.ik(REST), duration=2.5)
    i_release = np.searchsorted(res.t, 1.0) - 1
    assert np.linalg.norm(res.ee[i_release] - point) < 1e-3
    assert [name for _, name in res.events] == ["spring"]
    assert res.events[0][0] == pytest.approx(1.001, abs=2e-3)
    assert np.linalg.norm(res.ee[-1] - REST) < 1e-3


def test_drag_mode_follows_a_moving_point_until_released():
    sim = Simulator(ARM, Impedance(1000.0, 30.0, REST), ARM.ik(REST))
    path = [REST + 0.3 * np.array([np.cos(a) - 1, np.sin(a)]) for a in np.linspace(0, 1.5, 40)]
    for p in path:
        sim.controller.drag(p)  # as a cursor would, once a frame
        sim.step(15)
    sim.step(200)  # hold at the last point
    assert np.linalg.norm(sim.snapshot().ee - path[-1]) < 5e-3
    sim.controller.release()
    sim.step(1000)
    assert np.linalg.norm(sim.snapshot().ee - REST) < 5e-3


def test_batched_gains_equal_single_runs():
    k = np.array([100.0, 1000.0, 1000.0])
    b = np.array([3.0, 15.0, 30.0])
    q0 = np.broadcast_to(ARM.ik([1.2, 0.0]), (3, 2))
    batch = simulate(ARM, Impedance(k, b, REST), q0, duration=0.3)
    for i in range(3):
        single = simulate(ARM, Impedance(k[i], b[i], REST), q0[i], duration=0.3)
        np.testing.assert_allclose(batch.q[:, i], single.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.tau[:, i], single.tau, rtol=0, atol=1e-10)


@pytest.mark.parametrize("kwargs, match", [
    (dict(k=-1.0), r"k must be in \[0, inf\)"),
    (dict(b=-0.5), r"b must be in \[0, inf\)"),
    (dict(k=[[1.0, 2.0], [0.0, 1.0]]), "must be symmetric"),
    (dict(k=[[1.0, 0.0], [0.0, -1.0]]), "positive semi-definite"),
    (dict(rest=(np.inf, 0.0)), "rest must be a finite point"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Impedance(**{"k": 100.0, "b": 10.0, "rest": REST, **kwargs})
