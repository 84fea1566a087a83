"""Relative vs absolute angles, and the mini-project's Task-2 torques.

The mini-project measures both links from world +x (absolute angles th1, th2)
and writes its Jacobian (eq. 2) and Task-2 torques in those angles. The
checks here rebuild those formulas independently and map them through
twolink.angles to the relative-angle Arm.
"""

from __future__ import annotations

import zlib

import numpy as np
import pytest

from twolink import (
    Arm,
    deg_from_rad,
    rad_from_deg,
    to_absolute,
    to_relative,
    torque_to_absolute,
    torque_to_relative,
    wrap_angle,
)
from twolink.angles import jacobian_to_absolute, jacobian_to_relative, mass_to_absolute, mass_to_relative

A = np.array([[1.0, 0.0], [1.0, 1.0]])  # q_abs = A q


def mini_fk(arm, th):
    """Mini-project eq. (1): position from the absolute link angles (plus the base)."""
    return np.stack([arm.base[0] + arm.l1 * np.cos(th[..., 0]) + arm.l2 * np.cos(th[..., 1]),
                     arm.base[1] + arm.l1 * np.sin(th[..., 0]) + arm.l2 * np.sin(th[..., 1])], -1)


def mini_jacobian(arm, th):
    """Mini-project eq. (2): [[-l1 s1, -l2 s2], [l1 c1, l2 c2]] in absolute angles."""
    l1, l2 = arm.l1, arm.l2
    s1, c1, s2, c2 = np.sin(th[..., 0]), np.cos(th[..., 0]), np.sin(th[..., 1]), np.cos(th[..., 1])
    return np.stack([np.stack([-l1 * s1, -l2 * s2], -1), np.stack([l1 * c1, l2 * c2], -1)], -2)


def mini_task2_torques(arm, th, F):
    """Mini-project Task-2: tau_i = -Fx l_i sin th_i + Fy l_i cos th_i, as written."""
    Fx, Fy = F[..., 0], F[..., 1]
    return np.stack([-Fx * arm.l1 * np.sin(th[..., 0]) + Fy * arm.l1 * np.cos(th[..., 0]),
                     -Fx * arm.l2 * np.sin(th[..., 1]) + Fy * arm.l2 * np.cos(th[..., 1])], -1)


def cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


ARMS = [Arm(1.0, 0.7, 1.0, 1.0), Arm(0.5, 1.3, 2.0, 0.4, lc2=1.0, base=(-1.0, 2.0))]


def test_conversion_values_and_round_trip():
    np.testing.assert_array_equal(to_absolute([0.3, 0.5]), [0.3, 0.8])
    np.testing.assert_array_equal(to_relative([0.3, 0.8]), [0.3, 0.8 - 0.3])
    rng = np.random.default_rng(0)
    q = rng.uniform(-10, 10, (4, 5, 2))
    np.testing.assert_allclose(to_absolute(q), q @ A.T, atol=0)
    np.testing.assert_allclose(to_relative(to_absolute(q)), q, atol=1e-14)
    np.testing.assert_allclose(to_absolute(to_relative(q)), q, atol=1e-14)
    tau = rng.normal(size=(4, 5, 2))
    np.testing.assert_allclose(torque_to_relative(torque_to_absolute(tau)), tau, atol=1e-14)
    np.testing.assert_allclose(torque_to_absolute(torque_to_relative(tau)), tau, atol=1e-14)
    # tau = A^T tau_abs
    np.testing.assert_allclose(torque_to_relative(tau), tau @ A, atol=1e-15)


def test_power_is_the_same_in_both_coordinates():
    rng = np.random.default_rng(1)
    qd = rng.normal(size=(100, 2))
    tau = rng.normal(size=(100, 2))
    np.testing.assert_allclose(np.sum(tau * qd, -1), np.sum(torque_to_absolute(tau) * to_absolute(qd), -1),
                               rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("arm", ARMS, ids=["uniform", "offset"])
def test_mini_project_kinematics_in_absolute_angles(arm):
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (200, 2))
    th = to_absolute(q)
    np.testing.assert_allclose(mini_fk(arm, th), arm.fk(q), atol=1e-14)
    # eq. (2) is d(eq. 1)/d(th); chain rule: J_rel = J_abs A
    J_abs = mini_jacobian(arm, th)
    h = 1e-6
    J_fd = np.stack([(mini_fk(arm, th + h * e) - mini_fk(arm, th - h * e)) / (2 * h) for e in np.eye(2)], -1)
    np.testing.assert_allclose(J_abs, J_fd, atol=1e-8)
    np.testing.assert_allclose(J_abs @ A, arm.jacobian(q), atol=1e-14)


@pytest.mark.parametrize("arm", ARMS, ids=["uniform", "offset"])
def test_task2_torques_are_generalised_forces_of_the_absolute_angles(arm):
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (300, 2))
    F = rng.normal(0, 20, (300, 2))
    th = to_absolute(q)
    tau_abs = mini_task2_torques(arm, th, F)
    # They are J_abs^T F ...
    np.testing.assert_allclose(tau_abs, np.einsum("nji,nj->ni", mini_jacobian(arm, th), F), atol=1e-12)
    # ... so the motor torques are (tau_abs1 + tau_abs2, tau_abs2) = J^T F.
    tau = arm.static_torque(q, F)
    np.testing.assert_allclose(torque_to_relative(tau_abs), tau, atol=1e-12)
    np.testing.assert_allclose(torque_to_absolute(tau), tau_abs, atol=1e-12)
    # Virtual work holds in each coordinate with its own torques.
    dq = rng.normal(size=(300, 2))
    h = 1e-6
    dp = (arm.fk(q + h * dq) - arm.fk(q - h * dq)) / (2 * h)
    work = np.sum(F * dp, -1)
    np.testing.assert_allclose(np.sum(tau * dq, -1), work, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(np.sum(tau_abs * to_absolute(dq), -1), work, rtol=1e-7, atol=1e-7)
    # Physically: each motor balances the moment of F about its own joint.
    # The shoulder carries the whole arm (moment about the base); the elbow only link 2.
    base, elbow, tip = np.moveaxis(arm.joint_positions(q), -2, 0)
    np.testing.assert_allclose(tau[:, 0], cross(tip - base, F), atol=1e-12)
    np.testing.assert_allclose(tau[:, 1], cross(tip - elbow, F), atol=1e-12)
    # tau_abs1 alone is only the moment about the base of F carried to the elbow,
    # which is not what the shoulder motor must supply.
    np.testing.assert_allclose(tau_abs[:, 0], cross(elbow - base, F), atol=1e-12)
    assert np.max(np.abs(tau_abs[:, 0] - tau[:, 0])) > 1.0


def test_wrap_angle():
    a = np.array([-7.0, -np.pi, -1.0, 0.0, 1.0, np.pi, 3 * np.pi, 100.0])
    w = wrap_angle(a)
    assert np.all((w >= -np.pi) & (w < np.pi))
    k = (a - w) / (2 * np.pi)
    np.testing.assert_allclose(k, np.round(k), atol=1e-12)
    assert wrap_angle(np.pi) == pytest.approx(-np.pi)
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
    np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert wrap_angle(0.5) == 0.5


def test_degree_edge():
    assert rad_from_deg(180.0) == pytest.approx(np.pi)
    np.testing.assert_allclose(rad_from_deg([90, -45, 360]), [np.pi / 2, -np.pi / 4, 2 * np.pi])
    np.testing.assert_allclose(deg_from_rad(rad_from_deg(np.arange(-720, 720, 7.5))), np.arange(-720, 720, 7.5),
                               atol=1e-12)
    assert deg_from_rad(np.pi / 6) == pytest.approx(30.0)


FUNCS = {"to_absolute": (to_absolute, "q"), "to_relative": (to_relative, "q_abs"),
         "torque_to_absolute": (torque_to_absolute, "tau"), "torque_to_relative": (torque_to_relative, "tau_abs")}


@pytest.mark.parametrize("lead", [(), (7,), (2, 3, 4)], ids=["0d", "1d", "3d"])
@pytest.mark.parametrize("name", list(FUNCS))
def test_batch_equals_loop(name, lead):
    fn, _ = FUNCS[name]
    x = np.random.default_rng(zlib.crc32(name.encode())).normal(size=lead + (2,))
    out = fn(x)
    assert out.shape == lead + (2,)
    for idx in np.ndindex(*lead):
        np.testing.assert_array_equal(out[idx], fn(x[idx]))


@pytest.mark.parametrize("name", list(FUNCS))
@pytest.mark.parametrize("bad, shown", [(np.zeros(3), r"shape \(3,\)"), (1.0, r"shape \(\)"),
                                        (np.zeros((2, 3)), r"shape \(2, 3\)"), ("x", "'x'")])
def test_wrong_shapes_raise(name, bad, shown):
    fn, param = FUNCS[name]
    with pytest.raises(ValueError, match=rf"^{param} must .*\(\.\.\., 2\), got {shown}$"):
        fn(bad)


@pytest.mark.parametrize("arm", ARMS)
def test_jacobian_and_mass_matrix_in_absolute_angles(arm):
    # The Jacobian by the absolute angles against central differences of the mini-project's FK
    # (eq. 1) by those angles; the mass matrix by the kinetic energy, the same in both coordinates.
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (40, 2))
    th = to_absolute(q)
    h = 1e-6
    fd = np.stack([(mini_fk(arm, th + h * e) - mini_fk(arm, th - h * e)) / (2 * h) for e in np.eye(2)], -1)
    J_abs = jacobian_to_absolute(arm.jacobian(q))
    np.testing.assert_allclose(J_abs, fd, atol=1e-8)
    np.testing.assert_allclose(J_abs, mini_jacobian(arm, th), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(jacobian_to_relative(J_abs), arm.jacobian(q), rtol=1e-14, atol=1e-15)
    qd = rng.normal(0.0, 2.0, (40, 2))
    M = arm.mass_matrix(q)
    M_abs = mass_to_absolute(M)
    w = to_absolute(qd)
    kinetic = np.einsum("ni,nij,nj->n", qd, M, qd)
    np.testing.assert_allclose(np.einsum("ni,nij,nj->n", w, M_abs, w), kinetic, rtol=1e-13)
    np.testing.assert_allclose(M_abs, np.linalg.inv(A).T @ M @ np.linalg.inv(A), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(mass_to_relative(M_abs), M, rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("fn, param", [(jacobian_to_absolute, "J"), (mass_to_absolute, "M"),
                                       (mass_to_relative, "M_abs")])
def test_matrix_conversions_refuse_wrong_shapes(fn, param):
    with pytest.raises(ValueError, match=rf"^{param} must have shape \(\.\.\., 2"):
        fn(np.zeros((2, 3)))
    if fn is not jacobian_to_absolute:
        with pytest.raises(ValueError, match=rf"^{param} must have shape \(\.\.\., 2, 2\), got shape \(3, 2\)$"):
            fn(np.zeros((3, 2)))
