"""Arm: kinematics, statics and dynamics checked against independent references.

References used here: complex-number geometry, central finite differences,
virtual work, the eigen-decomposition of J J^T, the Christoffel symbols of a
finite-differenced M, the energy of the links computed from their centres of
mass, and a power balance along an RK4 integration written in this file.
The symbolic (SymPy) and MuJoCo checks live in their own test modules.
"""

from __future__ import annotations

import dataclasses
import math
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twolink import Arm, UnreachableError, to_relative

HYP = settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# A spread of arms: the mini-project's uniform rods, equal links (the annulus
# reaches the base), and a non-uniform one with an offset base.
ARMS = [
    Arm(1.0, 0.7, 1.0, 1.0),
    Arm(0.8, 0.8, 1.5, 0.5, base=(0.3, -0.2)),
    Arm(0.5, 1.3, 2.0, 0.4, lc1=0.1, lc2=1.0, I1=0.02, I2=0.3, g=3.7, base=(-1.0, 2.0)),
]
ARM_IDS = ["uniform", "equal-links", "nonuniform"]


def random_arm(rng) -> Arm:
    l1, l2 = rng.uniform(0.2, 2.0, 2)
    m1, m2 = rng.uniform(0.2, 3.0, 2)
    return Arm(l1, l2, m1, m2,
               lc1=rng.uniform(-0.2, 1.1) * l1, lc2=rng.uniform(-0.2, 1.1) * l2,
               I1=rng.uniform(0.01, 0.5), I2=rng.uniform(0.01, 0.5),
               g=rng.uniform(0.0, 15.0), base=tuple(rng.uniform(-1.0, 1.0, 2)))


def random_states(rng, n, speed=3.0):
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.uniform(-speed, speed, (n, 2))
    qdd = rng.uniform(-10.0, 10.0, (n, 2))
    return q, qd, qdd


def fd_jacobian(f, q, h=1e-6):
    """d f / d q by central differences; f: (..., 2) -> (..., k); returns (..., k, 2)."""
    cols = []
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        cols.append((f(q + e) - f(q - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def complex_fk(arm, q):
    """End effector from complex exponentials, independent of Arm.fk."""
    q = np.asarray(q, float)
    z = (arm.base[0] + 1j * arm.base[1] + arm.l1 * np.exp(1j * q[..., 0])
         + arm.l2 * np.exp(1j * (q[..., 0] + q[..., 1])))
    return np.stack([z.real, z.imag], axis=-1)


def com_positions(arm, q):
    """World positions of both links' centres of mass, (..., 2, 2)."""
    q = np.asarray(q, float)
    z0 = arm.base[0] + 1j * arm.base[1]
    e1 = np.exp(1j * q[..., 0])
    e12 = np.exp(1j * (q[..., 0] + q[..., 1]))
    c1 = z0 + arm.lc1 * e1
    c2 = z0 + arm.l1 * e1 + arm.lc2 * e12
    return np.stack([np.stack([c1.real, c1.imag], -1), np.stack([c2.real, c2.imag], -1)], -2)


# =================================================================== kinematics

@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_fk_and_joint_positions_match_complex_geometry(arm):
    rng = np.random.default_rng(1)
    q = rng.uniform(-4, 4, (500, 2))
    np.testing.assert_allclose(arm.fk(q), complex_fk(arm, q), rtol=0, atol=1e-14)
    pts = arm.joint_positions(q)
    assert pts.shape == (500, 3, 2)
    np.testing.assert_allclose(pts[:, 0], np.broadcast_to(arm.base, (500, 2)), atol=0)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 1] - pts[:, 0], axis=-1), arm.l1, rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(pts[:, 2] - pts[:, 1], axis=-1), arm.l2, rtol=1e-14)
    np.testing.assert_allclose(pts[:, 2], complex_fk(arm, q), atol=1e-14)
    # q1 is measured from world +x, counter-clockwise; q2 from link 1.
    np.testing.assert_allclose(arm.fk([0.0, 0.0]), np.add(arm.base, [arm.l1 + arm.l2, 0.0]), atol=1e-15)
    np.testing.assert_allclose(arm.fk([np.pi / 2, -np.pi / 2]), np.add(arm.base, [arm.l2, arm.l1]), atol=1e-15)


arm_strategy = st.builds(
    lambda l1, l2, bx, by: Arm(l1, l2, 1.0, 1.0, base=(bx, by)),
    st.floats(0.05, 3.0), st.floats(0.05, 3.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0))


@HYP
@given(arm=arm_strategy, frac=st.floats(0.0, 1.0), phi=st.floats(-np.pi, np.pi),
       elbow=st.sampled_from(["down", "up"]))
def test_ik_round_trip_random_reachable_targets(arm, frac, phi, elbow):
    lo, hi = abs(arm.l1 - arm.l2), arm.l1 + arm.l2
    r = lo + frac * (hi - lo)
    p = np.add(arm.base, [r * math.cos(phi), r * math.sin(phi)])
    q = arm.ik(p, elbow=elbow)
    assert q.shape == (2,) and np.all(np.isfinite(q))
    np.testing.assert_allclose(arm.fk(q), p, rtol=0, atol=2e-9 * hi)
    # Branch sign and range.
    if elbow == "down":
        assert 0.0 <= q[1] <= np.pi and np.sin(q[1]) >= 0.0
    else:
        assert -np.pi <= q[1] <= 0.0 and np.sin(q[1]) <= 0.0
    assert -2 * np.pi <= q[0] <= 2 * np.pi


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_ik_recovers_the_joint_angles_it_came_from(arm):
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (2000, 2))
    q = q[np.abs(np.sin(q[:, 1])) > 1e-3]  # away from the boundaries, where the branch is ambiguous
    p = arm.fk(q)
    down, up = arm.ik(p, "down"), arm.ik(p, "up")
    chosen = np.where((np.sin(q[:, 1]) > 0)[:, None], down, up)
    wrapped = (chosen - q + np.pi) % (2 * np.pi) - np.pi
    np.testing.assert_allclose(wrapped, 0.0, atol=1e-9)
    # The two branches are mirror images about the line base -> target.
    np.testing.assert_allclose(up[:, 1], -down[:, 1], atol=0)
    np.testing.assert_allclose(arm.fk(up), p, atol=1e-12)


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
@pytest.mark.parametrize("elbow", ["down", "up"])
def test_ik_boundaries_are_definite(arm, elbow):
    phi = np.linspace(-np.pi, np.pi, 37)
    # Outer boundary: fully stretched, q2 = 0 on both branches.
    p_out = arm.fk(np.stack([phi, np.zeros_like(phi)], -1))
    q = arm.ik(p_out, elbow)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(q[:, 1], 0.0, atol=1e-7)  # sqrt(eps): cos q2 ~ 1 loses half the digits
    np.testing.assert_allclose(arm.fk(q), p_out, atol=1e-12)
    # Inner boundary: folded, |q2| = pi.
    p_in = arm.fk(np.stack([phi, np.full_like(phi, np.pi)], -1))
    q = arm.ik(p_in, elbow)
    assert np.all(np.isfinite(q))
    np.testing.assert_allclose(np.abs(q[:, 1]), np.pi, atol=1e-7)
    np.testing.assert_allclose(arm.fk(q), p_in, atol=1e-12)


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_ik_target_at_the_base_with_equal_links(elbow):
    arm = Arm(0.8, 0.8, 1.0, 1.0, base=(0.3, -0.2))
    q = arm.ik(arm.base, elbow)
    assert np.all(np.isfinite(q))
    assert abs(q[1]) == pytest.approx(np.pi)
    np.testing.assert_allclose(arm.fk(q), arm.base, atol=1e-15)
    qs = arm.ik(np.broadcast_to(arm.base, (4, 2)), elbow)
    assert np.all(np.isfinite(qs))


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_ik_snaps_points_a_hair_outside_the_annulus(arm):
    lo, hi = arm.reach
    d = np.array([math.cos(0.4), math.sin(0.4)])
    p = np.add(arm.base, hi * (1 + 1e-11) * d)
    q = arm.ik(p)
    assert q[1] == 0.0
    np.testing.assert_allclose(arm.fk(q), p, atol=2e-11 * hi)
    if lo > 0:
        p = np.add(arm.base, lo * (1 - 1e-11) * d)
        q = arm.ik(p, "up")
        assert q[1] == pytest.approx(-np.pi, abs=1e-15)
        np.testing.assert_allclose(arm.fk(q), p, atol=2e-11 * hi)


def test_ik_unreachable_message_names_point_and_annulus():
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    with pytest.raises(UnreachableError,
                       match=r"point \(2, 0\.5\) is out of reach: its distance 2\.06155 m .*"
                             r"annulus \[\|l1-l2\|, l1\+l2\] = \[0\.3, 1\.7\] m"):
        arm.ik([2.0, 0.5])
    assert issubclass(UnreachableError, ValueError)
    with pytest.raises(ValueError, match=r"point \(0\.1, 0\) .*\[0\.3, 1\.7\]"):
        arm.ik([0.1, 0.0], "up")
    with pytest.raises(UnreachableError, match=r"point \(0, 0\)"):
        arm.ik([0.0, 0.0])
    with pytest.raises(UnreachableError, match=r"point \(nan, 0\)"):
        arm.ik([np.nan, 0.0])
    # Clearly outside (relative 1e-6) on both boundaries, with a base offset.
    arm = Arm(0.5, 1.3, 1.0, 1.0, base=(-1.0, 2.0))
    for r in (1.8 * (1 + 1e-6), 0.8 * (1 - 1e-6)):
        with pytest.raises(UnreachableError, match=r"\[0\.8, 1\.8\]"):
            arm.ik(np.add(arm.base, [0.0, r]))


def test_ik_unreachable_batch_mask_and_count():
    arm = Arm(1.0, 0.7, 1.0, 1.0, base=(1.0, 1.0))
    rng = np.random.default_rng(3)
    p = rng.uniform(-1.5, 3.5, (3, 4, 2))
    r = np.linalg.norm(p - np.array(arm.base), axis=-1)
    expected = (r > 1.7) | (r < 0.3)
    assert expected.any() and not expected.all()
    with pytest.raises(UnreachableError, match=rf"{expected.sum()} of 12 points are out of reach") as info:
        arm.ik(p)
    np.testing.assert_array_equal(info.value.mask, expected)


def test_ik_rejects_unknown_elbow():
    with pytest.raises(ValueError, match=r"elbow must be 'down' or 'up', got 'left'"):
        ARMS[0].ik([1.0, 0.5], elbow="left")


def mini_project_ik(arm, x, y):
    """The mini-project's Task-0 inverse kinematics, as written (base at the origin).

    theta = acos(...), alpha = atan(y/x) - atan(l2 sin theta / (l1 + l2 cos theta)),
    link angles (alpha, alpha + theta).
    """
    l1, l2 = arm.l1, arm.l2
    theta = math.acos((x * x + y * y - l1 * l1 - l2 * l2) / (2 * l1 * l2))
    alpha = math.atan(y / x) - math.atan(l2 * math.sin(theta) / (l1 + l2 * math.cos(theta)))
    return np.array([alpha, alpha + theta])


def test_atan2_fixes_the_quadrant_that_tan_inverse_gets_wrong():
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    targets = [(-1.2, 0.5), (-0.4, -1.1), (-1.5, -0.2), (-0.3, 0.9)]
    for x, y in targets:
        q_abs = mini_project_ik(arm, x, y)
        # tan^-1(y/x) is off by pi for x < 0: the arm points the wrong way.
        miss = np.linalg.norm(arm.fk(to_relative(q_abs)) - [x, y])
        assert miss > 0.5
        for elbow in ("down", "up"):
            np.testing.assert_allclose(arm.fk(arm.ik([x, y], elbow)), [x, y], atol=1e-12)


def test_mini_project_ik_is_the_down_branch_where_it_works():
    # For x > 0 the mini-project's formulas are right, once "alpha = alpha - beta"
    # is read as q1 = alpha - beta and theta = acos(...) as the down branch.
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    rng = np.random.default_rng(4)
    r = rng.uniform(0.35, 1.65, 200)
    phi = rng.uniform(-1.4, 1.4, 200)
    for x, y in zip(r * np.cos(phi), r * np.sin(phi)):
        q = to_relative(mini_project_ik(arm, x, y))
        np.testing.assert_allclose(q, arm.ik([x, y], "down"), atol=1e-12)


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_ik_near_picks_nearest_branch_and_unwraps(arm):
    rng = np.random.default_rng(5)
    n = 400
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    q = q[np.abs(np.sin(q[:, 1])) > 0.2]
    n = len(q)
    turns = rng.integers(-3, 4, (n, 2)) * 2 * np.pi
    noise = rng.uniform(-0.1, 0.1, (n, 2))
    p = arm.fk(q)
    # Near the branch q came from, several turns away: returns q plus those turns.
    got = arm.ik_near(p, q + turns + noise)
    np.testing.assert_allclose(got, q + turns, atol=1e-9)
    # Near the other branch: returns the other branch, unwrapped next to q_ref.
    other = np.where((np.sin(q[:, 1]) > 0)[:, None], arm.ik(p, "up"), arm.ik(p, "down"))
    q_ref = other + turns + noise
    got = arm.ik_near(p, q_ref)
    np.testing.assert_allclose(arm.fk(got), p, atol=1e-12)
    np.testing.assert_allclose(got, other + turns, atol=1e-9)
    # For an arbitrary reference: within pi per joint and no farther than the other branch.
    q_ref = rng.uniform(-10, 10, (n, 2))
    got = arm.ik_near(p, q_ref)
    np.testing.assert_allclose(arm.fk(got), p, atol=1e-11)
    assert np.all(np.abs(got - q_ref) <= np.pi + 1e-12)

    def wrapped_cost(c):
        d = (c - q_ref + np.pi) % (2 * np.pi) - np.pi
        return np.sum(d * d, axis=-1)

    best = np.minimum(wrapped_cost(arm.ik(p, "down")), wrapped_cost(arm.ik(p, "up")))
    np.testing.assert_allclose(np.sum((got - q_ref) ** 2, axis=-1), best, rtol=1e-9, atol=1e-12)
    # Broadcasting a single reference against many targets.
    assert arm.ik_near(p, np.zeros(2)).shape == (n, 2)


def test_ik_near_follows_a_moving_target_continuously():
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    t = np.linspace(0, 4 * np.pi, 2000)
    # A circle around the base that winds twice: q1 must keep growing, not jump by 2 pi.
    path = np.stack([1.2 * np.cos(t), 1.2 * np.sin(t)], -1)
    q = np.array(arm.ik(path[0], "up"))
    qs = []
    for p in path:
        q = arm.ik_near(p, q)
        qs.append(q)
    qs = np.array(qs)
    assert np.max(np.abs(np.diff(qs, axis=0))) < 0.02
    assert qs[-1, 0] - qs[0, 0] == pytest.approx(4 * np.pi, abs=1e-9)
    assert np.all(qs[:, 1] < 0)  # stays on the branch it started on


# ===================================================================== Jacobian

@pytest.mark.parametrize("seed", range(3))
def test_jacobian_matches_central_differences(seed):
    rng = np.random.default_rng(seed)
    arm = random_arm(rng)
    q = rng.uniform(-np.pi, np.pi, (300, 2))
    J = arm.jacobian(q)
    J_fd = fd_jacobian(arm.fk, q)
    np.testing.assert_allclose(J, J_fd, rtol=0, atol=1e-8 * (arm.l1 + arm.l2))
    np.testing.assert_allclose(np.abs(np.linalg.det(J)), arm.manipulability(q), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(np.abs(np.linalg.det(J_fd)), arm.manipulability(q), atol=1e-7)


def trajectory(t):
    """A smooth joint trajectory with its exact rates and accelerations."""
    q = np.stack([0.7 * np.sin(1.3 * t) + 0.2, 1.1 * np.cos(0.9 * t) - 0.4], -1)
    qd = np.stack([0.91 * np.cos(1.3 * t), -0.99 * np.sin(0.9 * t)], -1)
    qdd = np.stack([-1.183 * np.sin(1.3 * t), -0.891 * np.cos(0.9 * t)], -1)
    return q, qd, qdd


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_jacobian_dot_and_ee_velocity_along_a_trajectory(arm):
    t = np.linspace(0.0, 6.0, 301)
    h = 1e-5
    q, qd, qdd = trajectory(t)
    # dJ/dt by differencing J in time.
    Jd_fd = (arm.jacobian(trajectory(t + h)[0]) - arm.jacobian(trajectory(t - h)[0])) / (2 * h)
    np.testing.assert_allclose(arm.jacobian_dot(q, qd), Jd_fd, atol=1e-8)
    # Velocity and acceleration of the end effector by differencing fk in time.
    ee_m, ee_0, ee_p = arm.fk(trajectory(t - h)[0]), arm.fk(q), arm.fk(trajectory(t + h)[0])
    v_fd = (ee_p - ee_m) / (2 * h)
    a_fd = (ee_p - 2 * ee_0 + ee_m) / h ** 2
    v = arm.ee_velocity(q, qd)
    np.testing.assert_allclose(v, v_fd, atol=1e-8)
    np.testing.assert_allclose(v, np.einsum("nij,nj->ni", arm.jacobian(q), qd), atol=1e-15)
    a = np.einsum("nij,nj->ni", arm.jacobian(q), qdd) + np.einsum("nij,nj->ni", arm.jacobian_dot(q, qd), qd)
    np.testing.assert_allclose(a, a_fd, atol=1e-4)


# ====================================================================== statics

@pytest.mark.parametrize("seed", range(3))
def test_static_torque_obeys_virtual_work(seed):
    rng = np.random.default_rng(10 + seed)
    arm = random_arm(rng)
    q = rng.uniform(-np.pi, np.pi, (300, 2))
    F = rng.normal(0, 20, (300, 2))
    dq = rng.normal(0, 1, (300, 2))
    tau = arm.static_torque(q, F)
    h = 1e-6
    dp = (arm.fk(q + h * dq) - arm.fk(q - h * dq)) / (2 * h)
    np.testing.assert_allclose(np.sum(tau * dq, -1), np.sum(F * dp, -1), rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_static_torque_is_what_holds_the_arm_against_a_push(arm):
    # The end effector pushing on the environment with F feels -F back; to
    # stay still (no gravity), the motors must supply J^T F.
    arm0 = arm.replace(g=0.0)
    rng = np.random.default_rng(11)
    q = rng.uniform(-np.pi, np.pi, (100, 2))
    F = rng.normal(0, 5, (100, 2))
    zero = np.zeros(2)
    np.testing.assert_allclose(arm0.inverse_dynamics(q, zero, zero, f_ext=-F), arm.static_torque(q, F),
                               atol=1e-12)


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_tip_force_inverts_static_torque(arm):
    rng = np.random.default_rng(12)
    q = rng.uniform(-np.pi, np.pi, (500, 2))
    q = q[np.abs(np.sin(q[:, 1])) > 0.05]
    F = rng.normal(0, 10, (len(q), 2))
    np.testing.assert_allclose(arm.tip_force(q, arm.static_torque(q, F)), F, rtol=1e-9, atol=1e-9)
    tau = rng.normal(0, 10, (len(q), 2))
    np.testing.assert_allclose(arm.static_torque(q, arm.tip_force(q, tau)), tau, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("q2, shown", [(0.0, "0"), (np.pi, "3.14159"), (-np.pi, "-3.14159"), (1e-12, "1e-12")])
def test_tip_force_raises_at_a_singularity(q2, shown):
    arm = ARMS[0]
    with pytest.raises(ValueError, match=rf"singular configuration: q2 = {shown} rad.*stretched or folded"):
        arm.tip_force([0.4, q2], [1.0, 1.0])
    with pytest.raises(ValueError, match=rf"q2 = {shown} rad"):
        arm.tip_force([[0.4, 1.0], [0.4, q2]], [1.0, 1.0])


@pytest.mark.parametrize("seed", range(3))
def test_ellipses_match_eigen_decomposition_of_JJt(seed):
    rng = np.random.default_rng(20 + seed)
    arm = random_arm(rng)
    q = rng.uniform(-np.pi, np.pi, (300, 2))
    q = q[np.abs(np.sin(q[:, 1])) > 0.01]
    J = fd_jacobian(arm.fk, q)  # the finite-difference Jacobian: independent of Arm.jacobian
    lam, vec = np.linalg.eigh(np.einsum("nij,nkj->nik", J, J))  # ascending
    axes, dirs = arm.velocity_ellipse(q)
    np.testing.assert_allclose(axes, np.sqrt(lam[:, ::-1]), rtol=1e-7)
    keep = (lam[:, 1] - lam[:, 0]) > 1e-3 * lam[:, 1]  # directions are defined only for distinct axes
    dots = np.abs(np.einsum("nji,nji->ni", dirs, vec[:, :, ::-1]))
    np.testing.assert_allclose(dots[keep], 1.0, atol=1e-6)
    f_axes, f_dirs = arm.force_ellipse(q)
    np.testing.assert_allclose(f_axes, 1.0 / np.sqrt(lam), rtol=1e-7)
    # By definition a force-ellipse tip F needs unit joint-torque norm: |J^T F| = 1.
    for i in range(2):
        F = f_axes[:, i, None] * f_dirs[:, :, i]
        np.testing.assert_allclose(np.linalg.norm(arm.static_torque(q, F), axis=-1), 1.0, rtol=1e-9)
        v = axes[:, i, None] * dirs[:, :, i]
        # and the velocity tip is reached by a unit joint rate.
        qd = np.linalg.solve(arm.jacobian(q), v[..., None])[..., 0]
        np.testing.assert_allclose(np.linalg.norm(qd, axis=-1), 1.0, rtol=1e-9)


def test_ellipses_at_singularities():
    arm = ARMS[0]
    for q2 in (0.0, np.pi, -np.pi):
        axes, _ = arm.velocity_ellipse([0.3, q2])
        assert axes[1] == 0.0
        assert axes[0] == pytest.approx(np.linalg.norm(arm.jacobian([0.3, q2]), 2))
        f_axes, _ = arm.force_ellipse([0.3, q2])
        assert f_axes[0] == np.inf and np.isfinite(f_axes[1])
    assert arm.manipulability([0.3, 0.0]) == 0.0
    assert arm.manipulability([0.3, np.pi / 2]) == pytest.approx(0.7)


# ===================================================================== dynamics

@pytest.mark.parametrize("seed", range(4))
def test_mass_matrix_symmetric_positive_definite(seed):
    rng = np.random.default_rng(30 + seed)
    arm = random_arm(rng)
    q = rng.uniform(-np.pi, np.pi, (500, 2))
    M = arm.mass_matrix(q)
    np.testing.assert_array_equal(M, np.swapaxes(M, -1, -2))
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_mass_matrix_matches_rigid_body_inertias():
    # Uniform rods: link 2 alone about the elbow is m2 l2^2 / 3; the stretched arm
    # about the shoulder is m1 l1^2/3 + m2 l2^2/12 + m2 (l1 + l2/2)^2 (parallel axes).
    l1, l2, m1, m2 = 1.0, 0.7, 1.3, 0.9
    arm = Arm(l1, l2, m1, m2)
    M = arm.mass_matrix([0.2, 0.0])
    assert M[1, 1] == pytest.approx(m2 * l2 ** 2 / 3, rel=1e-14)
    assert M[0, 0] == pytest.approx(m1 * l1 ** 2 / 3 + m2 * l2 ** 2 / 12 + m2 * (l1 + l2 / 2) ** 2, rel=1e-14)
    # Folded: the centre of link 2 sits at l1 - l2/2 from the shoulder.
    M = arm.mass_matrix([0.2, np.pi])
    assert M[0, 0] == pytest.approx(m1 * l1 ** 2 / 3 + m2 * l2 ** 2 / 12 + m2 * (l1 - l2 / 2) ** 2, rel=1e-14)


def dM_dq(arm, q, h=1e-6):
    """(..., 2, 2, 2): dM[i, j] / dq[k] by central differences."""
    out = []
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        out.append((arm.mass_matrix(q + e) - arm.mass_matrix(q - e)) / (2 * h))
    return np.stack(out, axis=-1)


@pytest.mark.parametrize("seed", range(3))
def test_coriolis_matrix_christoffel_and_skew_symmetry(seed):
    rng = np.random.default_rng(40 + seed)
    arm = random_arm(rng)
    q, qd, _ = random_states(rng, 300)
    C = arm.coriolis_matrix(q, qd)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", C, qd), arm.coriolis(q, qd), rtol=1e-13, atol=1e-13)
    dM = dM_dq(arm, q)
    # Christoffel symbols of the first kind from the differenced M.
    # gamma[n, k, j, i] = 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k); C_kj = sum_i gamma qd_i
    gamma = 0.5 * (dM + np.einsum("nkij->nkji", dM) - np.einsum("nijk->nkji", dM))
    C_ref = np.einsum("nkji,ni->nkj", gamma, qd)
    np.testing.assert_allclose(C, C_ref, atol=1e-7)
    # dM/dt - 2C is skew.
    Mdot = np.einsum("nijk,nk->nij", dM, qd)
    N = Mdot - 2 * C
    np.testing.assert_allclose(N + np.swapaxes(N, -1, -2), 0.0, atol=1e-7)
    # and x^T N x = 0 for any x
    x = rng.normal(size=(300, 2))
    np.testing.assert_allclose(np.einsum("ni,nij,nj->n", x, N, x), 0.0, atol=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_coriolis_and_gravity_follow_from_the_energy(seed):
    # Euler-Lagrange with L = 1/2 qd^T M qd - V:  C qd = dM/dt qd - 1/2 d(qd^T M qd)/dq,
    # and G = dV/dq, all by finite differences of Arm.mass_matrix and Arm.energy.
    rng = np.random.default_rng(50 + seed)
    arm = random_arm(rng)
    q, qd, _ = random_states(rng, 300)
    dM = dM_dq(arm, q)
    Mdot_qd = np.einsum("nijk,nk,nj->ni", dM, qd, qd)
    dK_dq = 0.5 * np.einsum("ni,nijk,nj->nk", qd, dM, qd)
    np.testing.assert_allclose(arm.coriolis(q, qd), Mdot_qd - dK_dq, atol=1e-7)
    V = lambda qq: arm.energy(qq, np.zeros_like(qq))[1][..., None]
    G_fd = fd_jacobian(V, q)[:, 0, :]
    np.testing.assert_allclose(arm.gravity(q), G_fd, atol=1e-7 * max(1.0, arm.g))


@pytest.mark.parametrize("seed", range(3))
def test_inverse_forward_dynamics_round_trip(seed):
    rng = np.random.default_rng(60 + seed)
    arm = random_arm(rng)
    q, qd, qdd = random_states(rng, 500)
    f = rng.normal(0, 10, (500, 2))
    for f_ext in (None, f):
        tau = arm.inverse_dynamics(q, qd, qdd, f_ext=f_ext)
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau, f_ext=f_ext), qdd, rtol=1e-9, atol=1e-9)
        M = arm.mass_matrix(q)
        tau_ref = np.einsum("nij,nj->ni", M, qdd) + arm.coriolis(q, qd) + arm.gravity(q)
        if f_ext is not None:
            tau_ref = tau_ref - arm.static_torque(q, f_ext)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-12, atol=1e-12)
    # forward dynamics agrees with a generic linear solve of M qdd = rhs
    tau = rng.normal(0, 10, (500, 2))
    rhs = tau - arm.coriolis(q, qd) - arm.gravity(q)
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau),
                               np.linalg.solve(arm.mass_matrix(q), rhs[..., None])[..., 0], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_f_ext_is_the_generalised_force_of_a_tip_force(arm):
    # A constant force f on the tip does work f . fk(q); its generalised force is
    # d(f . fk)/dq, which must add to tau: M qdd + C + G = tau + J^T f_ext.
    rng = np.random.default_rng(70)
    q, qd, qdd = random_states(rng, 200)
    f = rng.normal(0, 10, (200, 2))
    Q = fd_jacobian(lambda qq: np.sum(f * arm.fk(qq), -1)[..., None], q)[:, 0, :]
    np.testing.assert_allclose(arm.inverse_dynamics(q, qd, qdd) - arm.inverse_dynamics(q, qd, qdd, f_ext=f), Q,
                               atol=1e-7)
    tau = rng.normal(0, 5, (200, 2))
    np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau, f_ext=f), arm.forward_dynamics(q, qd, tau + Q),
                               rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("seed", range(3))
def test_energy_from_link_centres_of_mass(seed):
    rng = np.random.default_rng(80 + seed)
    arm = random_arm(rng)
    q, qd, _ = random_states(rng, 300)
    K, V = arm.energy(q, qd)
    h = 1e-6
    v_com = (com_positions(arm, q + h * qd) - com_positions(arm, q - h * qd)) / (2 * h)
    w1, w2 = qd[:, 0], qd[:, 0] + qd[:, 1]
    K_ref = (0.5 * arm.m1 * np.sum(v_com[:, 0] ** 2, -1) + 0.5 * arm.I1 * w1 ** 2
             + 0.5 * arm.m2 * np.sum(v_com[:, 1] ** 2, -1) + 0.5 * arm.I2 * w2 ** 2)
    np.testing.assert_allclose(K, K_ref, rtol=1e-8, atol=1e-10)
    M = arm.mass_matrix(q)
    np.testing.assert_allclose(K, 0.5 * np.einsum("ni,nij,nj->n", qd, M, qd), rtol=1e-13)
    y = com_positions(arm, q)[..., 1]
    offset = V - arm.g * (arm.m1 * y[:, 0] + arm.m2 * y[:, 1])
    np.testing.assert_allclose(offset, offset[0], atol=1e-12 * max(1.0, arm.g))
    # zero hanging straight down, and potential >= 0 for an arm whose masses sit on the links
    K0, V0 = arm.energy([-np.pi / 2, 0.0], [0.0, 0.0])
    assert K0 == 0.0 and abs(V0) < 1e-12
    up = Arm(1.0, 0.7, 1.0, 1.0)
    assert np.all(up.energy(q, qd)[1] >= -1e-12)


@pytest.mark.parametrize("seed", range(3))
def test_power_balance_along_the_flow(seed):
    # dE/dt along the motion equals the power of the motors and of the tip force:
    # dE/dt = qd . tau + f_ext . v_ee. dE/dt by a central difference along the flow.
    rng = np.random.default_rng(90 + seed)
    arm = random_arm(rng)
    q, qd, _ = random_states(rng, 300)
    tau = rng.normal(0, 10, (300, 2))
    f = rng.normal(0, 10, (300, 2))
    qdd = arm.forward_dynamics(q, qd, tau, f_ext=f)
    h = 1e-6
    E = lambda a, b: np.add(*arm.energy(a, b))
    dE = (E(q + h * qd, qd + h * qdd) - E(q - h * qd, qd - h * qdd)) / (2 * h)
    v_ee = (arm.fk(q + h * qd) - arm.fk(q - h * qd)) / (2 * h)
    power = np.sum(qd * tau, -1) + np.sum(f * v_ee, -1)
    np.testing.assert_allclose(dE, power, rtol=1e-6, atol=1e-6)


def rk4(arm, q, qd, tau, f, dt, steps):
    for _ in range(steps):
        def deriv(a, b):
            return b, arm.forward_dynamics(a, b, tau, f_ext=f)
        k1 = deriv(q, qd)
        k2 = deriv(q + 0.5 * dt * k1[0], qd + 0.5 * dt * k1[1])
        k3 = deriv(q + 0.5 * dt * k2[0], qd + 0.5 * dt * k2[1])
        k4 = deriv(q + dt * k3[0], qd + dt * k3[1])
        q = q + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd = qd + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    return q, qd


@pytest.mark.parametrize("arm", ARMS, ids=ARM_IDS)
def test_work_energy_over_an_integration(arm):
    # With constant tau and a constant tip force the work done is exactly
    # tau . (q_T - q_0) + f . (p_T - p_0), whatever the path.
    rng = np.random.default_rng(100)
    q0, qd0, _ = random_states(rng, 8, speed=1.0)
    tau = rng.normal(0, 2, (8, 2))
    f = rng.normal(0, 2, (8, 2))
    qT, qdT = rk4(arm, q0, qd0, tau, f, dt=1e-3, steps=500)
    E0 = np.add(*arm.energy(q0, qd0))
    ET = np.add(*arm.energy(qT, qdT))
    work = np.sum(tau * (qT - q0), -1) + np.sum(f * (arm.fk(qT) - arm.fk(q0)), -1)
    np.testing.assert_allclose(ET - E0, work, atol=1e-7 * np.max(np.abs(E0)))
    # Free motion (no torque, no force) conserves energy.
    zero = np.zeros((8, 2))
    qT, qdT = rk4(arm, q0, qd0, zero, zero, dt=1e-3, steps=500)
    np.testing.assert_allclose(np.add(*arm.energy(qT, qdT)), E0, rtol=1e-8)


# ======================================================== batches and shapes

def _q(rng, lead):
    return rng.uniform(-np.pi, np.pi, lead + (2,))


def _q_regular(rng, lead):
    q = rng.uniform(-np.pi, np.pi, lead + (2,))
    q[..., 1] = rng.choice([-1, 1], lead) * rng.uniform(0.3, 2.8, lead)
    return q


def _v(rng, lead):
    return rng.normal(0, 3, lead + (2,))


ARM_B = ARMS[2]


def _p(rng, lead):
    return ARM_B.fk(_q(rng, lead))


# method name -> generators of its positional arguments (and fixed keywords)
BATCH_METHODS = {
    "fk": ([_q], {}),
    "joint_positions": ([_q], {}),
    "jacobian": ([_q], {}),
    "jacobian_dot": ([_q, _v], {}),
    "ee_velocity": ([_q, _v], {}),
    "ik_down": ([_p], {"elbow": "down"}),
    "ik_up": ([_p], {"elbow": "up"}),
    "ik_near": ([_p, _q], {}),
    "manipulability": ([_q], {}),
    "velocity_ellipse": ([_q_regular], {}),
    "force_ellipse": ([_q_regular], {}),
    "static_torque": ([_q, _v], {}),
    "tip_force": ([_q_regular, _v], {}),
    "mass_matrix": ([_q], {}),
    "coriolis": ([_q, _v], {}),
    "coriolis_matrix": ([_q, _v], {}),
    "gravity": ([_q], {}),
    "inverse_dynamics": ([_q, _v, _v], {}),
    "inverse_dynamics_f": ([_q, _v, _v, _v], {}),
    "forward_dynamics": ([_q, _v, _v], {}),
    "forward_dynamics_f": ([_q, _v, _v, _v], {}),
    "energy": ([_q, _v], {}),
}


def _call(name, args, kwargs):
    method = getattr(ARM_B, name.rsplit("_", 1)[0] if name.endswith(("_down", "_up", "_f")) else name)
    if name.endswith("_f"):
        *args, f = args
        return method(*args, f_ext=f)
    return method(*args, **kwargs)


def _as_tuple(out):
    return out if isinstance(out, tuple) else (out,)


@pytest.mark.parametrize("lead", [(), (5,), (2, 3, 4)], ids=["0d", "1d", "3d"])
@pytest.mark.parametrize("name", list(BATCH_METHODS))
def test_batch_equals_loop_of_single_calls(name, lead):
    rng = np.random.default_rng(zlib.crc32(f"{name}{lead}".encode()))
    gens, kwargs = BATCH_METHODS[name]
    args = [g(rng, lead) for g in gens]
    batch = _as_tuple(_call(name, args, kwargs))
    for idx in np.ndindex(*lead):
        single = _as_tuple(_call(name, [a[idx] for a in args], kwargs))
        assert len(single) == len(batch)
        for b, s in zip(batch, single):
            assert isinstance(b, (np.ndarray, np.floating))  # a numpy scalar for 0-d input
            assert b[idx].shape == np.shape(s)
            np.testing.assert_allclose(b[idx], s, rtol=1e-14, atol=1e-14)
    for b in batch:
        assert b.shape[:len(lead)] == lead


TWO_ARG = ["jacobian_dot", "ee_velocity", "ik_near", "static_torque", "tip_force", "coriolis",
           "coriolis_matrix", "inverse_dynamics", "forward_dynamics", "energy"]


@pytest.mark.parametrize("name", TWO_ARG)
def test_single_vector_broadcasts_against_a_batch(name):
    rng = np.random.default_rng(7)
    gens, kwargs = BATCH_METHODS[name]
    batch_args = [g(rng, (6,)) for g in gens]
    for k in range(len(gens)):  # one argument at a time is a single (2,) vector
        args = list(batch_args)
        args[k] = gens[k](rng, ())
        out = _as_tuple(_call(name, args, kwargs))
        for i in range(6):
            single = _as_tuple(_call(name, [a if j == k else a[i] for j, a in enumerate(args)], kwargs))
            for b, s in zip(out, single):
                np.testing.assert_allclose(b[i], s, rtol=1e-14, atol=1e-14)
    # (3, 1, 2) against (4, 2) gives a (3, 4) grid
    args = [gens[0](rng, (3, 1))] + [g(rng, (4,)) for g in gens[1:]]
    out = _as_tuple(_call(name, args, kwargs))
    assert out[0].shape[:2] == (3, 4)


SHAPE_CASES = [
    ("fk", ([1.0, 2.0, 3.0],), "q", r"shape \(3,\)"),
    ("fk", (1.0,), "q", r"shape \(\)"),
    ("jacobian", (np.zeros((2, 3)),), "q", r"shape \(2, 3\)"),
    ("mass_matrix", (np.zeros((4, 1)),), "q", r"shape \(4, 1\)"),
    ("gravity", ([[1.0, 2.0], [3.0]],), "q", r"\[\[1\.0, 2\.0\], \[3\.0\]\]"),
    ("ik", (np.zeros(3),), "p", r"shape \(3,\)"),
    ("manipulability", (np.zeros(1),), "q", r"shape \(1,\)"),
    ("velocity_ellipse", (np.zeros(3),), "q", r"shape \(3,\)"),
    ("static_torque", (np.zeros(2), np.zeros(3)), "force", r"shape \(3,\)"),
    ("tip_force", (np.ones(2), np.zeros(4)), "tau", r"shape \(4,\)"),
    ("coriolis", (np.zeros(2), np.zeros(5)), "qd", r"shape \(5,\)"),
    ("inverse_dynamics", (np.zeros(2), np.zeros(2), np.zeros(3)), "qdd", r"shape \(3,\)"),
    ("forward_dynamics", (np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(1)), "f_ext", r"shape \(1,\)"),
    ("energy", (np.zeros((3, 2, 1)), np.zeros(2)), "q", r"shape \(3, 2, 1\)"),
]


@pytest.mark.parametrize("name, args, param, shape", SHAPE_CASES)
def test_wrong_shapes_raise_value_error_naming_the_argument(name, args, param, shape):
    with pytest.raises(ValueError, match=rf"^{param} must .*shape \(\.\.\., 2\), got {shape}$"):
        getattr(ARMS[0], name)(*args)


@pytest.mark.parametrize("name, nargs", [("jacobian_dot", 2), ("ee_velocity", 2), ("static_torque", 2),
                                         ("coriolis", 2), ("inverse_dynamics", 3), ("forward_dynamics", 3),
                                         ("energy", 2), ("ik_near", 2), ("tip_force", 2)])
def test_non_broadcasting_shapes_raise(name, nargs):
    args = [np.ones((3, 2))] + [np.ones((4, 2))] * (nargs - 1)
    with pytest.raises(ValueError, match=r"shapes do not broadcast: \w+ \(3, 2\), \w+ \(4, 2\)"):
        getattr(ARMS[0], name)(*args)


# ================================================================ constructor

GOOD = dict(l1=1.0, l2=0.7, m1=1.0, m2=1.0)


@pytest.mark.parametrize("changes, match", [
    ({"l1": 0.0}, r"l1 must be in \[0\.001, 1000\] m, got 0$"),
    ({"l1": -1.0}, r"l1 must be in \[0\.001, 1000\] m, got -1$"),
    ({"l2": float("nan")}, r"l2 must be a finite number in \[0\.001, 1000\] m, got nan"),
    ({"l2": float("inf")}, r"l2 must be a finite number in \[0\.001, 1000\] m, got inf"),
    ({"l2": 1e308}, r"l2 must be in \[0\.001, 1000\] m, got 1e\+308"),     # m l^2 would overflow
    ({"l1": "long"}, r"l1 must be a number in \[0\.001, 1000\] m, got 'long'"),
    ({"l1": True}, r"l1 must be a number in \[0\.001, 1000\] m, got True"),  # TOML `l1 = true`
    ({"m1": 0.0}, r"m1 must be in \[1e-06, 1e\+06\] kg, got 0$"),
    ({"m2": -2.5}, r"m2 must be in \[1e-06, 1e\+06\] kg, got -2\.5"),
    ({"m2": float("nan")}, r"m2 must be a finite number"),
    ({"I1": -0.1}, r"I1 must be in \[0, 1e\+12\] kg m\^2, got -0\.1"),
    ({"I2": float("inf")}, r"I2 must be a finite number in \[0, 1e\+12\] kg m\^2, got inf"),
    ({"lc1": float("nan")}, r"lc1 must be a finite number"),
    ({"lc2": None, "I2": -1e-3}, r"I2 must be in \[0, 1e\+12\] kg m\^2, got -0\.001"),
    ({"g": -9.81}, r"g must be in \[0, 1000\] m/s\^2, got -9\.81"),
    ({"g": float("nan")}, r"g must be a finite number in \[0, 1000\] m/s\^2, got nan"),
    ({"base": (1e300, 0.0)}, r"base must have \|x\|, \|y\| <= 1e\+06 m .* got \(1e\+300, 0\)"),
    ({"base": (0.0, float("nan"))}, r"base must be a point \(x, y\) of two finite numbers, got \(0\.0, nan\)"),
    ({"base": (1.0, 2.0, 3.0)}, r"base must be a point \(x, y\) .*got shape \(3,\)"),
    ({"base": "origin"}, r"base must be a point \(x, y\) .*got 'origin'"),
    ({"I1": 0.0, "lc1": 0.0}, r"link 1 has no rotational inertia .* got I1=0, lc1=0"),
    ({"I2": 0.0, "lc2": 0.0}, r"link 2 has no rotational inertia"),
])
def test_constructor_rejects_bad_values(changes, match):
    with pytest.raises(ValueError, match=match):
        Arm(**{**GOOD, **changes})


def test_constructor_defaults_are_uniform_rods_and_accepts_edge_values():
    arm = Arm(1.2, 0.7, 2.0, 3.0)
    assert (arm.lc1, arm.lc2) == (0.6, 0.35)
    assert arm.I1 == pytest.approx(2.0 * 1.44 / 12) and arm.I2 == pytest.approx(3.0 * 0.49 / 12)
    assert arm.g == 9.81 and arm.base == (0.0, 0.0)
    assert arm.reach == (pytest.approx(0.5), 1.9)
    # zero gravity, point masses (I = 0) and integer/numpy inputs are fine
    arm = Arm(1, 2, 3, 4, I1=0, I2=0, g=0, base=np.array([1, 2]))
    assert arm.I1 == 0.0 and arm.g == 0.0 and arm.base == (1.0, 2.0)
    assert all(isinstance(getattr(arm, k), float) for k in ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2", "g"))
    with pytest.raises(dataclasses.FrozenInstanceError):
        arm.l1 = 2.0


def test_replace_rederives_defaults_and_keeps_explicit_values():
    arm = Arm(1.0, 0.7, 1.0, 1.0)
    new = arm.replace(l2=0.5, m2=2.0)
    assert new.lc2 == 0.25 and new.I2 == pytest.approx(2.0 * 0.25 / 12)
    assert new.lc1 == 0.5 and new.I1 == pytest.approx(1.0 / 12)
    assert arm.l2 == 0.7  # the original is untouched
    custom = Arm(1.0, 0.7, 1.0, 1.0, lc2=0.3, I2=0.05, g=3.0, base=(1.0, 2.0))
    new = custom.replace(l2=0.5, l1=2.0)
    assert (new.lc2, new.I2) == (0.3, 0.05)               # explicit: kept
    assert new.lc1 == 1.0 and new.I1 == pytest.approx(4.0 / 12)  # defaulted: re-derived
    assert (new.g, new.base) == (3.0, (1.0, 2.0))
    # passing None goes back to the default; replace validates like the constructor
    assert custom.replace(lc2=None).lc2 == 0.35
    with pytest.raises(ValueError, match=r"m1 must be in \[1e-06, 1e\+06\] kg, got -1"):
        arm.replace(m1=-1.0)
    with pytest.raises(TypeError):
        arm.replace(length=2.0)
    # replace keeps the model: same dynamics when nothing changes
    q, qd = np.array([0.3, -1.2]), np.array([0.5, 2.0])
    np.testing.assert_array_equal(custom.replace().inverse_dynamics(q, qd, qd), custom.inverse_dynamics(q, qd, qd))


@pytest.mark.parametrize("elbow", ["down", "up"])
def test_ik_keeps_full_accuracy_next_to_the_folded_and_stretched_poses(elbow):
    # Found by hypothesis: with cos q2 formed directly, a target 9.2e-9 m from the base of an arm
    # with equal links came back as the base itself (error 9.2e-9 m).
    equal, uneven = Arm(1.0, 1.0, 1.0, 1.0), Arm(1.0, 0.7, 1.0, 1.0, base=(0.3, -0.2))
    for arm, radii in ((equal, [9.17583037770867e-09, 1e-12, 1e-7, 1e-4, 2.0 - 1e-12, 2.0 - 1e-7]),
                       (uneven, [0.3 + 1e-13, 0.3 + 1e-8, 1.7 - 1e-13, 1.7 - 1e-8])):
        for phi in (0.0, 1.0, -2.5):
            for r in radii:
                p = np.add(arm.base, [r * math.cos(phi), r * math.sin(phi)])
                q = arm.ik(p, elbow=elbow)
                np.testing.assert_allclose(arm.fk(q), p, rtol=0, atol=4 * np.finfo(float).eps * 2.0)
                np.testing.assert_allclose(arm.fk(arm.ik_near(p, q + 0.1)), p, rtol=0, atol=8e-16)
