"""sim.Perturbations, each against its definition: noise, filter, delay, the motor's response, profiles, batches."""

import math

import numpy as np
import pytest

from twolink import Arm, simulate
from twolink.control.base import Controller
from twolink.integrators import step
from twolink.sim import Perturbations, Simulator, gaussian_profile, random_gaussian_profile

ARM = Arm(1.0, 0.8, 1.2, 0.9)
DT = 1e-3


class Spy(Controller):
    """Records what it is shown and commands a fixed torque."""

    def __init__(self, tau=(0.0, 0.0)):
        super().__init__()
        self.tau = np.asarray(tau, float)
        self.seen = []
        self.arms = []

    def reset(self, arm, t, q, qd):
        self.seen = []
        self.arms = []

    def torque(self, arm, t, q, qd, f_contact, dt):
        self.seen.append(np.concatenate([q, qd], axis=-1).copy())
        self.arms.append(arm)
        return np.broadcast_to(self.tau, np.shape(q))


def run(pert, n=400, tau=(0.0, 0.0), q0=(0.3, -0.4), limits=None, **kw):
    spy = Spy(tau)
    res = simulate(ARM, spy, q0=q0, duration=n * DT, dt=DT, torque_limits=limits, perturb=pert, **kw)
    return res, np.array(spy.seen)


def test_measurement_noise_is_sigma_times_the_documented_normals():
    n = 3000
    pert = Perturbations(q_noise=(0.01, 0.02), qd_noise=(0.1, 0.3), seed=7)
    res, seen = run(pert, n)
    true = np.concatenate([res.q, res.qd], axis=-1)
    Z = pert.normals((), n + 1)
    sig = np.array([0.01, 0.02, 0.1, 0.3])
    np.testing.assert_allclose(seen - true, sig * Z[:, :4], rtol=0, atol=1e-12)   # ((x + e) - x: rounding)
    e = (seen - true) / sig
    assert np.all(np.abs(e.mean(axis=0)) < 4 / math.sqrt(n))
    assert np.all(np.abs(e.std(axis=0) - 1.0) < 0.05)
    assert abs(np.corrcoef(e[:-1, 2], e[1:, 2])[0, 1]) < 0.06   # white: no correlation step to step
    assert res.path == "reference"   # (Spy has no compiled law)


def test_torque_noise_adds_to_the_command_every_step_then_the_limits():
    n = 2000
    pert = Perturbations(torque_noise=(0.5, 0.2), seed=3)
    res, _ = run(pert, n, tau=(1.0, -2.0))
    Z = pert.normals((), n + 1)
    np.testing.assert_allclose(res.tau[:-1], np.array([1.0, -2.0]) + np.array([0.5, 0.2]) * Z[:n, 4:],
                               rtol=0, atol=1e-15)
    e = (res.tau[:-1] - (1.0, -2.0)) / (0.5, 0.2)
    assert np.all(np.abs(e.std(axis=0) - 1.0) < 0.06)
    # a passive joint's zero limit takes the noise away; the other is clipped at its limit
    res, _ = run(pert, 200, tau=(1.0, -2.0), limits=(0.0, 2.0))
    assert np.all(res.tau[:-1, 0] == 0.0) and np.all(np.abs(res.tau[:-1, 1]) <= 2.0)
    assert np.any(res.tau[:-1, 1] == -2.0)


@pytest.mark.parametrize("d", [1, 4, 17])
def test_the_delay_shows_the_state_exactly_d_steps_old(d):
    res, seen = run(Perturbations(delay=d * DT), 300, tau=(0.3, 0.1))
    true = np.concatenate([res.q, res.qd], axis=-1)
    np.testing.assert_array_equal(seen[d:], true[:-d])
    np.testing.assert_array_equal(seen[:d], np.repeat(true[:1], d, axis=0))   # the start state before the start


@pytest.mark.parametrize("k", [0.1, 0.5, 1.0, 1.5])
def test_the_motor_response_is_the_first_order_step_response(k):
    c = np.array([0.8, -0.5])
    res, _ = run(Perturbations(torque_response=k), 60, tau=c)
    j = np.arange(60)[:, None]
    np.testing.assert_allclose(res.tau[:-1], c * (1.0 - (1.0 - k) ** (j + 1)), rtol=1e-13, atol=1e-15)


def test_the_response_overshoot_is_clipped_to_the_limits():
    res, _ = run(Perturbations(torque_response=1.9), 30, tau=(1.0, 1.0), limits=(1.2, 5.0))
    assert res.tau[0, 0] == pytest.approx(1.2) and res.tau[0, 1] == pytest.approx(1.9)
    assert np.max(res.tau[:, 0]) <= 1.2


def test_the_filter_is_the_first_order_lowpass_from_the_start_state():
    a_q, a_qd = 0.3, 0.05
    res, seen = run(Perturbations(q_filter=a_q, qd_filter=a_qd), 500, tau=(0.5, 0.2))
    true = np.concatenate([res.q, res.qd], axis=-1)
    alpha = np.array([a_q, a_q, a_qd, a_qd])
    y = true[0].copy()
    want = []
    for x in true:
        y = y + alpha * (x - y)
        want.append(y)
    np.testing.assert_allclose(seen, np.array(want), rtol=0, atol=1e-14)
    # its step response: alpha = 1 - exp(-T / tau_c) at the tick period T
    from twolink.sim.perturb import time_constant
    assert time_constant(a_qd, DT) == pytest.approx(-DT / math.log(1 - a_qd))


def test_a_profile_is_an_external_torque_past_the_limits():
    prof = np.zeros((50, 2))
    prof[10:20] = (3.0, -1.0)
    res, _ = run(Perturbations(profile=prof), 60, limits=(0.0, 0.1))
    q, qd = np.array([0.3, -0.4]), np.zeros(2)
    for k in range(60):
        q, qd = step(ARM, q, qd, prof[k] if k < 50 else np.zeros(2), DT)
        np.testing.assert_allclose(res.q[k + 1], q, rtol=0, atol=1e-14)
    assert np.all(res.tau == 0.0)   # tau is the motors' torque alone


def test_gaussian_profiles_as_the_benchmark_draws_them():
    prof = gaussian_profile(10.0, 0.002, [[2.0], []], [[0.05], []], [[4.0], []])
    assert prof.shape == (5000, 2) and prof[1000, 0] == pytest.approx(4.0) and np.all(prof[:, 1] == 0)
    rng = np.random.default_rng(1)
    p, mu, sigma, amp = random_gaussian_profile(rng, 10.0, 0.002)
    t = np.sort(mu.ravel())
    assert np.all(np.diff(t) >= 1.0) and t[0] >= 1.0 and t[-1] <= 10.0 - 1.0 + 1e-12
    assert np.all((sigma >= 0.05) & (sigma <= 0.1)) and np.all((np.abs(amp) >= 0.5) & (np.abs(amp) <= 5.0))
    np.testing.assert_allclose(p, gaussian_profile(10.0, 0.002, mu, sigma, amp))


def test_a_batch_equals_its_single_runs_bit_for_bit():
    q0 = np.array([[0.3, -0.4], [1.0, 0.2], [-0.5, 1.1]])
    prof = np.zeros((100, 3, 2))
    prof[20:30, 1] = (1.0, 2.0)
    batch = Perturbations(q_noise=[(0.01, 0.0), (0.0, 0.02), (0.03, 0.03)], qd_noise=0.1, qd_filter=[0.5, 0.6],
                          delay=[0.0, 0.003, 0.005], torque_response=[1.0, 0.4, 1.6], torque_noise=[0.1, 0.2],
                          profile=prof, seed=[11, 12, 13])
    spy = Spy((0.4, -0.2))
    rb = simulate(ARM, spy, q0=q0, duration=0.15, dt=DT, torque_limits=(2.0, 2.0), perturb=batch)
    for i in range(3):
        single = Perturbations(q_noise=batch.q_noise[i], qd_noise=0.1, qd_filter=[0.5, 0.6], delay=batch.delay[i],
                               torque_response=batch.torque_response[i], torque_noise=[0.1, 0.2],
                               profile=prof[:, i], seed=batch.seed[i])
        rs = simulate(ARM, Spy((0.4, -0.2)), q0=q0[i], duration=0.15, dt=DT, torque_limits=(2.0, 2.0), perturb=single)
        np.testing.assert_array_equal(rb.q[:, i], rs.q)
        np.testing.assert_array_equal(rb.qd[:, i], rs.qd)
        np.testing.assert_array_equal(rb.tau[:, i], rs.tau)


def test_a_scalar_seed_gives_each_arm_its_own_stream_and_arm_0_the_single_one():
    pert = Perturbations(torque_noise=0.3, seed=5)
    rb = simulate(ARM, Spy(), q0=np.zeros((3, 2)), duration=0.05, dt=DT, perturb=pert)
    rs = simulate(ARM, Spy(), q0=(0.0, 0.0), duration=0.05, dt=DT, perturb=pert)
    np.testing.assert_array_equal(rb.tau[:, 0], rs.tau)
    assert not np.array_equal(rb.tau[:, 1], rb.tau[:, 2])
    again = simulate(ARM, Spy(), q0=np.zeros((3, 2)), duration=0.05, dt=DT, perturb=pert)
    np.testing.assert_array_equal(again.tau, rb.tau)   # seeded: deterministic


def test_per_arm_plants_run_as_single_arms_and_the_controller_keeps_arm():
    plants = [ARM.replace(m2=0.5), ARM.replace(b1=0.3, cf2=0.1), ARM]
    q0 = np.array([[0.3, -0.4]] * 3)
    spy = Spy((0.2, 0.1))
    rb = simulate(ARM, spy, q0=q0, duration=0.1, dt=DT, plant=plants)
    assert all(a is ARM for a in spy.arms)
    for i, p in enumerate(plants):
        rs = simulate(p, Spy((0.2, 0.1)), q0=q0[i], duration=0.1, dt=DT, fast=False)
        np.testing.assert_array_equal(rb.q[:, i], rs.q)
    # packed rows are taken as given: negative damping, which Arm refuses, pumps energy in
    row = ARM.packed.copy()
    from twolink._kernels import layout as L
    row[L.P_B1], row[L.P_FRICTION] = -0.5, 1.0
    neg = simulate(ARM, None, q0=(0.3, -0.4), qd0=(1.0, 0.0), duration=0.5, dt=DT, plant=row[None])
    pos = simulate(ARM, None, q0=(0.3, -0.4), qd0=(1.0, 0.0), duration=0.5, dt=DT)
    assert np.max(np.abs(neg.qd)) > np.max(np.abs(pos.qd))


def test_no_perturbations_are_the_unperturbed_run_bit_for_bit():
    a = simulate(ARM, None, q0=(0.3, -0.4), duration=0.2, dt=DT, perturb=Perturbations())
    b = simulate(ARM, None, q0=(0.3, -0.4), duration=0.2, dt=DT)
    np.testing.assert_array_equal(a.q, b.q)
    assert a.path == b.path == "compiled" or a.path == b.path


@pytest.mark.parametrize("kw, word", [
    ({"q_noise": -0.1}, "q_noise"), ({"qd_noise": math.nan}, "qd_noise"), ({"torque_noise": (0.1, -1)}, "torque_noise"),
    ({"q_filter": 0.0}, "q_filter"), ({"qd_filter": 1.5}, "qd_filter"), ({"delay": -0.01}, "delay"),
    ({"torque_response": 0.0}, "torque_response"), ({"torque_response": 2.5}, "torque_response"),
    ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"), ({"profile": [1.0, 2.0]}, "profile"),
    ({"q_noise": (0.1, 0.2, 0.3)}, "q_noise"), ({"qd_noise": "x"}, "qd_noise"),
])
def test_bad_perturbations_name_the_parameter(kw, word):
    with pytest.raises(ValueError, match=word):
        Perturbations(**kw)


def test_bad_uses_name_the_parameter():
    with pytest.raises(ValueError, match="delay must be a whole number of physics steps"):
        Simulator(ARM, None, q0=(0.0, 0.0), dt=DT, perturb=Perturbations(delay=0.0015))
    with pytest.raises(ValueError, match="perturb must be"):
        Simulator(ARM, None, perturb={"q_noise": 0.1})
    with pytest.raises(ValueError, match="seed has the per-arm shape"):
        Simulator(ARM, None, q0=np.zeros((3, 2)), perturb=Perturbations(torque_noise=0.1, seed=[1, 2]))
    with pytest.raises(ValueError, match="plant has 2 arm"):
        Simulator(ARM, None, q0=np.zeros((3, 2)), plant=[ARM, ARM])
    with pytest.raises(ValueError, match="plant must be"):
        Simulator(ARM, None, plant="arm")


# ------------------------------------------------------------------------------ the compiled loop
PD_PERT = [
    Perturbations(q_noise=0.01, qd_noise=(0.1, 0.2), seed=4),
    Perturbations(q_filter=(0.4, 1.0), qd_filter=0.3),
    Perturbations(delay=0.004),
    Perturbations(torque_response=0.6),
    Perturbations(torque_response=1.7),
    Perturbations(torque_noise=(0.3, 0.2), seed=9),
    Perturbations(profile=np.r_[np.zeros((50, 2)), np.full((30, 2), 2.0)]),
    Perturbations(q_noise=0.01, qd_noise=0.1, qd_filter=0.5, delay=0.003, torque_response=0.8, torque_noise=0.2,
                  profile=np.full((100, 2), -0.5), seed=2),
]


def _pd():
    from twolink.control import PDGravity

    return PDGravity(q_goal=(0.5, 0.5))


@pytest.mark.parametrize("i", range(len(PD_PERT)))
@pytest.mark.parametrize("ctrl", [None, "pd"])
def test_the_compiled_loop_equals_the_reference(i, ctrl):
    pert = PD_PERT[i]
    make = (lambda: None) if ctrl is None else _pd
    kw = dict(q0=(0.3, -0.4), duration=0.3, dt=DT, perturb=pert, torque_limits=(3.0, 2.5))
    a = simulate(ARM, make(), **kw)
    b = simulate(ARM, make(), fast=False, **kw)
    assert a.path == "compiled" and "perturbations" in a.path_reason, a.path_reason
    assert b.path == "reference"
    for x, y in ((a.q, b.q), (a.qd, b.qd), (a.tau, b.tau)):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(a.saturated, b.saturated)


def test_a_compiled_batch_equals_its_compiled_single_runs_bit_for_bit():
    q0 = np.array([[0.3, -0.4], [1.0, 0.2], [-0.5, 1.1]])
    prof = np.zeros((100, 3, 2))
    prof[20:30, 2] = (1.0, 2.0)
    batch = Perturbations(qd_noise=[(0.1, 0.1), (0.0, 0.2), (0.3, 0.0)], qd_filter=[0.5, 0.6],
                          delay=[0.0, 0.003, 0.005],
                          torque_response=[1.0, 0.4, 1.6], torque_noise=0.1, profile=prof, seed=[11, 12, 13])
    plants = [ARM.replace(m2=0.7), ARM, ARM.replace(b2=0.2)]
    kw = dict(duration=0.2, dt=DT, torque_limits=(2.0, 2.0))
    rb = simulate(ARM, _pd(), q0=q0, perturb=batch, plant=plants, **kw)
    assert rb.path == "compiled"
    for i in range(3):
        single = Perturbations(qd_noise=batch.qd_noise[i], qd_filter=[0.5, 0.6], delay=batch.delay[i],
                               torque_response=batch.torque_response[i], torque_noise=0.1, profile=prof[:, i],
                               seed=batch.seed[i])
        rs = simulate(ARM, _pd(), q0=q0[i], perturb=single, plant=plants[i], **kw)
        assert rs.path == "compiled"
        np.testing.assert_array_equal(rb.q[:, i], rs.q)
        np.testing.assert_array_equal(rb.tau[:, i], rs.tau)
        ref = simulate(ARM, _pd(), q0=q0[i], perturb=single, plant=plants[i], fast=False, **kw)
        np.testing.assert_allclose(rs.q, ref.q, rtol=0, atol=1e-12)


def test_per_arm_plants_alone_run_compiled():
    plants = np.array([ARM.replace(m1=m).packed for m in (0.8, 1.2, 1.6)])
    a = simulate(ARM, _pd(), q0=np.zeros((3, 2)), duration=0.2, dt=DT, plant=plants)
    b = simulate(ARM, _pd(), q0=np.zeros((3, 2)), duration=0.2, dt=DT, plant=plants, fast=False)
    assert a.path == "compiled"
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-12)
