"""Joint friction, rotor inertia and passive joints, against independent references.

* The equations of motion with viscous and smoothed Coulomb friction and a geared rotor, written
  here directly from the RealAIGym benchmark plant's formulas (``plant.py``: the inertias about the
  joint axes, ``F = b qd + cf atan(100 qd)``), against ``_model`` and ``Arm``.
* ``linearize`` against central differences of the forward dynamics with friction on.
* Friction dissipates: ``E(t) - E(0) = -int qd . F dt`` over a passive run.
* The compiled paths (one state, batched, whole runs of one arm and of a batch) against the numpy
  reference to 1e-12 with friction and a rotor on.
* A passive joint (a zero torque limit) applies exactly zero torque whatever the controller asks,
  compiled and in numpy; both joints passive, negative limits and negative friction are refused.
"""

from __future__ import annotations

import numpy as np
import pytest

from _lockstep import same_run
from twolink import Arm, _model
from twolink.control import ComputedTorque, PDGravity
from twolink.sim import Simulator, simulate

ARM = Arm(1.0, 0.7, 1.0, 1.0)
ROUGH = Arm(1.0, 0.7, 1.0, 1.0, lc1=0.45, lc2=0.3, I1=0.09, I2=0.05, b1=0.3, b2=0.15, cf1=0.2, cf2=0.1,
            Ir=0.004, gr=6.0)


def _states(n, seed=0, rate=3.0):
    rng = np.random.default_rng(seed)
    return (rng.uniform(-np.pi, np.pi, (n, 2)), rng.normal(0.0, rate, (n, 2)), rng.normal(0.0, 5.0, (n, 2)))


def _benchmark_plant(arm, q, qd, tau):
    """qdd of the benchmark plant's equations (its 'UnderactuatedLecture' formulas), one state.

    The benchmark's inertias are about the joint axes and its q1 is from the downward vertical; the
    dynamics in relative angles do not depend on where q1 is measured from except through gravity,
    which is rotated here by writing sin(q1 from down) = cos(q1 from +x) and so on.
    """
    m1, m2, l1, r1, r2 = arm.m1, arm.m2, arm.l1, arm.lc1, arm.lc2
    J1, J2 = arm.I1 + m1 * r1 ** 2, arm.I2 + m2 * r2 ** 2
    Ir, gr, g = arm.Ir, arm.gr, arm.g
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    M = np.array([[J1 + J2 + m2 * l1 ** 2 + 2 * m2 * l1 * r2 * c2 + gr ** 2 * Ir + Ir,
                   J2 + m2 * l1 * r2 * c2 - gr * Ir],
                  [J2 + m2 * l1 * r2 * c2 - gr * Ir, J2 + gr ** 2 * Ir]])
    C = np.array([[-2 * m2 * l1 * r2 * s2 * qd[1], -m2 * l1 * r2 * s2 * qd[1]],
                  [m2 * l1 * r2 * s2 * qd[0], 0.0]])
    # The benchmark's G with its q1 from down, qb1 = q1 + pi/2: -m g r sin(qb1) ... = +m g r cos(q1) in the torque
    # that holds the arm (its 'tau_g' is minus this).
    G = np.array([(m1 * r1 + m2 * l1) * g * np.cos(q[0]) + m2 * g * r2 * np.cos(q[0] + q[1]),
                  m2 * g * r2 * np.cos(q[0] + q[1])])
    F = np.array([arm.b1 * qd[0] + arm.cf1 * np.arctan(100 * qd[0]), arm.b2 * qd[1] + arm.cf2 * np.arctan(100 * qd[1])])
    return np.linalg.solve(M, tau - C @ qd - G - F), M


def test_defaults_carry_no_friction_and_no_rotor():
    p = ARM.params
    assert (p.b1, p.b2, p.cf1, p.cf2, p.friction) == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert p.d12 == p.d
    assert ARM.packed.shape == (15,)
    assert ROUGH.params.friction == 1.0


def test_dynamics_match_the_benchmark_plant():
    q, qd, tau = _states(50, seed=1)
    qdd = ROUGH.forward_dynamics(q, qd, tau)
    M = ROUGH.mass_matrix(q)
    for i in range(len(q)):
        want, Mb = _benchmark_plant(ROUGH, q[i], qd[i], tau[i])
        np.testing.assert_allclose(M[i], Mb, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(qdd[i], want, rtol=1e-11, atol=1e-11 * np.max(np.abs(want)))
    # inverse dynamics undoes the forward dynamics, friction included
    np.testing.assert_allclose(ROUGH.inverse_dynamics(q, qd, qdd), tau, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(_model.friction_terms(ROUGH.params, qd)[0],
                               0.3 * qd[:, 0] + 0.2 * np.arctan(100 * qd[:, 0]), rtol=1e-15)


@pytest.mark.parametrize("rate", [0.005, 2.0])  # inside and outside the Coulomb law's steep part
def test_linearize_matches_finite_differences_with_friction(rate):
    q, qd, tau = _states(8, seed=2, rate=rate)
    A, B = ROUGH.linearize(q, qd, tau)
    h = 1e-7 * max(rate, 1e-3)
    for k in range(4):
        dx = np.zeros(4)
        dx[k] = h if k >= 2 else 1e-6
        plus = ROUGH.forward_dynamics(q + dx[:2], qd + dx[2:], tau)
        minus = ROUGH.forward_dynamics(q - dx[:2], qd - dx[2:], tau)
        fd = (plus - minus) / (2 * dx[k])
        np.testing.assert_allclose(A[:, 2:, k], fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))
    for k in range(2):
        e = np.zeros(2)
        e[k] = 1e-4
        fd = (ROUGH.forward_dynamics(q, qd, tau + e) - ROUGH.forward_dynamics(q, qd, tau - e)) / 2e-4
        np.testing.assert_allclose(B[:, 2:, k], fd, rtol=1e-7)


def test_friction_dissipates_the_energy_it_takes():
    res = simulate(ROUGH, None, (0.4, 1.1), qd0=(2.0, -3.0), duration=3.0, dt=5e-4, fast=False)
    ke, pe = ROUGH.energy(res.q, res.qd)
    E = ke + pe
    F = np.stack(_model.friction_terms(ROUGH.params, res.qd), axis=-1)
    power = np.sum(res.qd * F, axis=-1)
    lost = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    assert lost[-1] > 0.3 * E[0]                  # a good part of the energy is gone
    np.testing.assert_allclose(E - E[0], -lost, atol=2e-5 * E[0])
    # without friction nothing is lost
    still = simulate(ROUGH.replace(b1=0.0, b2=0.0, cf1=0.0, cf2=0.0), None, (0.4, 1.1), qd0=(2.0, -3.0),
                     duration=3.0, dt=5e-4, fast=False)
    E2 = np.sum(ROUGH.energy(still.q, still.qd), axis=0)
    assert np.max(np.abs(E2 - E2[0])) < 1e-9 * E2[0]


def test_compiled_forward_dynamics_equal_numpy_with_friction():
    from twolink._kernels import arm as karm
    q, qd, tau = _states(300, seed=3)
    ref = _model.forward_dynamics(ROUGH.params, q, qd, tau)
    fast = karm.forward_dynamics(ROUGH.packed, q, qd, tau)
    scale = np.max(np.abs(ref))
    assert np.max(np.abs(fast - ref)) <= 1e-12 * scale
    one = ROUGH.forward_dynamics(q[0].copy(), qd[0].copy(), tau[0].copy())
    assert np.max(np.abs(one - ref[0])) <= 1e-12 * scale


@pytest.mark.parametrize("q0", [(0.4, 1.1), [[0.4, 1.1], [-0.3, 0.6], [1.2, -0.4]]])
def test_runs_with_friction_equal_the_reference(q0):
    kw = dict(qd0=np.full(np.shape(q0), 1.5), duration=0.6, dt=1e-3)
    for make in (lambda: None,
                 lambda: ComputedTorque(q_goal=(0.9, 0.4), tf=0.3, kp=200.0, model=ROUGH),
                 lambda: PDGravity(q_goal=(0.2, 0.8), kp=40.0, tf=0.3, model=ROUGH)):
        fast = simulate(ROUGH, make(), q0, fast=True, torque_limits=(30.0, 12.0), **kw)
        ref = simulate(ROUGH, make(), q0, fast=False, torque_limits=(30.0, 12.0), **kw)
        assert fast.path == "compiled"
        same_run(fast, ref)


def test_compiled_inverse_dynamics_with_friction_track_the_model():
    # Computed torque on the exact model with friction: the plan is followed to the integrator's accuracy.
    res = simulate(ROUGH, ComputedTorque(q_goal=(0.9, 0.4), tf=0.5, kp=400.0, kd=40.0, model=ROUGH), (0.4, 1.1),
                   duration=0.5, dt=1e-3, fast=True)
    plain = simulate(ROUGH, ComputedTorque(q_goal=(0.9, 0.4), tf=0.5, kp=400.0, kd=40.0,
                                           model=ROUGH.replace(b1=0.0, b2=0.0, cf1=0.0, cf2=0.0)),
                     (0.4, 1.1), duration=0.5, dt=1e-3, fast=True)
    err = np.max(np.abs(res.q[-1] - [0.9, 0.4]))
    assert err < 1e-4 < np.max(np.abs(plain.q[-1] - [0.9, 0.4]))


@pytest.mark.parametrize("limits, passive", [((0.0, 6.0), 0), ((6.0, 0.0), 1)])
@pytest.mark.parametrize("q0", [(0.3, 0.9), [[0.3, 0.9], [-1.0, 0.4]]])
def test_a_passive_joint_applies_no_torque(limits, passive, q0):
    make = lambda: PDGravity(q_goal=(1.2, -0.5), kp=80.0, kd=10.0)  # noqa: E731
    fast = simulate(ROUGH, make(), q0, duration=0.5, torque_limits=limits, fast=True)
    ref = simulate(ROUGH, make(), q0, duration=0.5, torque_limits=limits, fast=False)
    assert fast.path == "compiled"
    assert np.all(fast.tau[..., passive] == 0.0) and np.all(ref.tau[..., passive] == 0.0)
    assert np.all(fast.saturated[1:, ..., passive])           # the controller did ask for torque there
    assert np.max(np.abs(fast.tau[..., 1 - passive])) > 1.0
    same_run(fast, ref)
    sim = Simulator(ROUGH, make(), q0=(0.3, 0.9), torque_limits=limits)
    sim.step(10)
    assert sim.tau[passive] == 0.0


@pytest.mark.parametrize("limits, match", [
    ((0.0, 0.0), "at least one joint must be actuated"),
    (0.0, "at least one joint must be actuated"),
    ((-1.0, 6.0), r"torque_limits must be one or two finite numbers >= 0"),
])
def test_bad_torque_limits_are_refused(limits, match):
    with pytest.raises(ValueError, match=match):
        simulate(ARM, None, (0, 0), duration=0.01, torque_limits=limits)
    with pytest.raises(ValueError, match=match):
        Simulator(ARM, None, q0=(0, 0), torque_limits=limits)


@pytest.mark.parametrize("name, value, match", [
    ("b1", -0.1, r"b1 must be in \[0, 1e\+06\] N m s/rad, got -0.1"),
    ("cf2", -1.0, r"cf2 must be in \[0, 1e\+06\] N m, got -1"),
    ("Ir", -1e-3, r"Ir must be in \[0, 1e\+12\] kg m\^2"),
    ("gr", float("nan"), r"gr must be a finite number"),
])
def test_bad_friction_and_rotor_are_refused(name, value, match):
    with pytest.raises(ValueError, match=match):
        Arm(1.0, 0.7, 1.0, 1.0, **{name: value})


def test_replace_keeps_friction():
    arm = ROUGH.replace(l2=0.5)
    assert (arm.b1, arm.cf2, arm.Ir, arm.gr) == (0.3, 0.1, 0.004, 6.0)


@pytest.mark.parametrize("integrator", ["rk4", "semi-implicit-euler"])
def test_a_frictional_arm_in_a_batch_gives_the_bits_it_gives_alone(integrator):
    rng = np.random.default_rng(5)
    q0, qd0 = rng.uniform(-1.0, 1.0, (5, 2)), rng.normal(0.0, 2.0, (5, 2))
    kw = dict(duration=0.5, dt=1e-3, integrator=integrator, substeps=2, fast=True)
    batch = simulate(ROUGH, None, q0, qd0=qd0, **kw)
    for i in range(5):
        alone = simulate(ROUGH, None, q0[i], qd0=qd0[i], **kw)
        for name in ("q", "qd", "tau"):
            assert getattr(alone, name).tobytes() == np.ascontiguousarray(getattr(batch, name)[:, i]).tobytes()
