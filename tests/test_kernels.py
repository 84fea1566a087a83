"""Compiled fast paths against the numpy reference kernels.

The reference is the numpy code in twolink.arm (and twolink.sim); the
kernels must agree with it to 1e-12 relative. "Relative" is taken per state
against the size of the terms that make up the answer, so that a result that
is small only because large terms cancel is not held to an impossible
standard: for forward dynamics the scale is ``(|tau| + |C qd| + |G| +
|J^T f|) / lambda_min(M)``. Speed is never tested here (see benchmarks/).
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import twolink
from _lockstep import RTOL, same_run
from twolink import Arm
from twolink import arm as arm_mod
from twolink._model import coriolis_terms, forward_dynamics, gravity_terms, jacobian

kernels = pytest.importorskip("twolink._kernels.arm")
from twolink._kernels._math import SINCOS_MAX, sincos  # noqa: E402

ARMS = [
    Arm(1.0, 1.0, 1.0, 1.0),
    Arm(0.7, 0.3, 2.5, 0.4, lc1=0.2, lc2=0.25, I1=0.03, I2=0.0, g=3.7, base=(0.4, -1.2)),
    Arm(2.0, 1.5, 10.0, 0.1, g=0.0),
]


def _random_states(rng, n, qscale=np.pi):
    q = rng.uniform(-qscale, qscale, (n, 2))
    qd = rng.normal(0.0, 3.0, (n, 2))
    tau = rng.normal(0.0, 5.0, (n, 2))
    f = rng.normal(0.0, 5.0, (n, 2))
    return q, qd, tau, f


def _fd_scale(arm, q, qd, tau, f=None):
    """Per-state magnitude of M^-1 applied to the absolute terms of the right-hand side."""
    p = arm.params
    c = np.abs(np.stack(coriolis_terms(p, q, qd), -1))
    g = np.abs(np.stack(gravity_terms(p, q), -1))
    terms = np.abs(tau) + c + g
    if f is not None:
        terms = terms + np.abs(np.einsum("...ji,...j->...i", jacobian(p, q), f))
    lam_min = np.linalg.eigvalsh(arm.mass_matrix(q))[..., 0]
    return np.linalg.norm(terms, axis=-1, keepdims=True) / lam_min[..., None]


def _assert_close(fast, ref, scale, angle_err=0.0):
    """|fast - ref| <= 1e-12 (|ref| + scale) + angle_err * scale, elementwise.

    ``angle_err`` (rad) covers an input-rounding difference between the two
    sides, e.g. the reference forming ``q1 + q2`` where the kernel uses the
    angle-sum identity.
    """
    fast, ref = np.asarray(fast), np.asarray(ref)
    assert fast.shape == ref.shape
    err = np.abs(fast - ref)
    tol = RTOL * (np.abs(ref) + scale) + angle_err * scale
    worst = np.unravel_index(np.argmax(err / tol), err.shape)
    assert np.all(err <= tol), f"fast {fast[worst]} vs reference {ref[worst]} at {worst}"


# ------------------------------------------------------------------ sincos
def _sincos_array(x):
    import numba

    @numba.njit
    def run(x, s, c):
        for i in range(x.size):
            s[i], c[i] = sincos(x[i])

    s, c = np.empty_like(x), np.empty_like(x)
    run(x, s, c)
    return s, c


def test_sincos_matches_libm_to_a_few_ulp():
    rng = np.random.default_rng(1)
    # Random arguments, exact multiples of pi/4 (octant edges, where the
    # reduction and the quadrant switch meet) and their float neighbours.
    k = np.arange(-400, 401) * (np.pi / 4)
    x = np.concatenate([rng.uniform(-10, 10, 20000), rng.uniform(-SINCOS_MAX, SINCOS_MAX, 20000),
                        k, np.nextafter(k, np.inf), np.nextafter(k, -np.inf), [0.0, -0.0, 1e-300, 5e-324]])
    s, c = _sincos_array(x)
    # Absolute error relative to the unit circle; libm itself is within 1 ulp.
    assert np.max(np.abs(s - np.sin(x))) <= 4 * np.finfo(float).eps
    assert np.max(np.abs(c - np.cos(x))) <= 4 * np.finfo(float).eps
    # Near the zeros of sin, relative accuracy matters too (it feeds C qd).
    small = np.abs(np.sin(x)) > 1e-300
    rel = np.abs(s[small] - np.sin(x[small])) / np.abs(np.sin(x[small]))
    assert np.max(rel) < 1e-10


def test_fma_rounds_once_in_scalar_and_vector_loops():
    """The kernels' multiply-adds are IEEE fused ones, in a scalar call and in a SIMD loop alike.

    (1 + 2^-30)(1 - 2^-30) - 1 is exactly -2^-60; a separate multiply rounds the
    product to 1 and gives 0. Python's exact rationals are the reference.
    """
    from fractions import Fraction

    import numba

    from twolink._kernels._math import fma, prefer_wide_vectors

    @numba.njit
    def one(a, b, c):
        return fma(a, b, c)

    @numba.njit
    def many(a, b, c, out):
        prefer_wide_vectors()
        for i in range(a.size):
            out[i] = fma(a[i], b[i], c[i])

    a, b = 1.0 + 2.0 ** -30, 1.0 - 2.0 ** -30
    assert a * b - 1.0 == 0.0
    assert one(a, b, -1.0) == -(2.0 ** -60)
    rng = np.random.default_rng(5)
    x, y, z = (rng.normal(size=1001) for _ in range(3))
    out = np.empty(1001)
    many(x, y, z, out)
    exact = np.array([float(Fraction(p) * Fraction(q) + Fraction(r)) for p, q, r in zip(x, y, z)])
    assert np.array_equal(out, exact)
    assert np.array_equal(out, [one(p, q, r) for p, q, r in zip(x, y, z)])
    # The width hint is an attribute of the calling kernel only.
    assert '"prefer-vector-width"="512"' in many.inspect_llvm(many.signatures[0])
    assert "prefer-vector-width" not in one.inspect_llvm(one.signatures[0])


# --------------------------------------------------------- forward dynamics
@pytest.mark.parametrize("arm", ARMS, ids=["unit", "odd", "heavy"])
@pytest.mark.parametrize("with_f", [False, True])
def test_batch_forward_dynamics_equals_reference(arm, with_f):
    rng = np.random.default_rng(2)
    q, qd, tau, f = _random_states(rng, 5000)
    f = f if with_f else None
    fast = arm.forward_dynamics(q, qd, tau, f_ext=f)
    ref = forward_dynamics(arm.params, q, qd, tau, f)
    _assert_close(fast, ref, _fd_scale(arm, q, qd, tau, f))


def test_batch_kernels_called_directly_equal_reference():
    # Bypass Arm's dispatch so the test still exercises the kernels if the
    # dispatch rules change.
    arm = ARMS[1]
    rng = np.random.default_rng(3)
    q, qd, tau, f = _random_states(rng, 1001)
    out = np.empty(q.size)
    kernels.fd_flat(arm.packed, q.ravel(), qd.ravel(), tau.ravel(), out)
    _assert_close(out.reshape(q.shape), forward_dynamics(arm.params, q, qd, tau), _fd_scale(arm, q, qd, tau))
    kernels.fd_fext_flat(arm.packed, q.ravel(), qd.ravel(), tau.ravel(), f.ravel(), out)
    _assert_close(out.reshape(q.shape), forward_dynamics(arm.params, q, qd, tau, f),
                  _fd_scale(arm, q, qd, tau, f))


def test_large_and_nonfinite_angles_take_the_libm_path():
    arm = ARMS[1]
    rng = np.random.default_rng(4)
    q, qd, tau, f = _random_states(rng, 64)
    q[3] = (1e7, 0.2)            # beyond SINCOS_MAX: libm
    q[10] = (0.1, -3e6)
    q[20] = (SINCOS_MAX, -SINCOS_MAX)  # the edge of the fast range
    q[30] = (np.inf, 0.0)        # non-finite: nan out, like the reference
    q[31] = (0.5, np.nan)
    with np.errstate(invalid="ignore"):
        ref = forward_dynamics(arm.params, q, qd, tau, f)
        fast = arm.forward_dynamics(q, qd, tau, f_ext=f)
    np.testing.assert_array_equal(np.isnan(fast), np.isnan(ref))
    ok = np.all(np.isfinite(ref), axis=-1)
    # The reference rounds q1 + q2 before its cosine: at 1e7 rad that alone
    # moves the angle by up to half an ulp of 1e7, about 1e-9 rad.
    angle_err = np.finfo(float).eps * np.abs(q[ok]).sum(axis=-1, keepdims=True)
    _assert_close(fast[ok], ref[ok], _fd_scale(arm, q[ok], qd[ok], tau[ok], f[ok]), angle_err)


def test_end_effector_kernel_equals_reference_including_the_libm_path():
    # The kernel behind Result.ee / ee_vel of the compiled simulation loops.
    from twolink._model import ee_state

    arm = ARMS[1]
    rng = np.random.default_rng(5)
    q, qd, _, _ = _random_states(rng, 3001)
    q[7] = (1e7, 0.2)
    q[8] = (SINCOS_MAX, -SINCOS_MAX)
    q[9] = (np.nan, 0.1)
    with np.errstate(invalid="ignore"):
        pos_ref, vel_ref = ee_state(arm.params, q, qd)
    pos, vel = kernels.ee_state(arm.packed, q, qd)
    assert pos.shape == vel.shape == q.shape
    np.testing.assert_array_equal(np.isnan(pos), np.isnan(pos_ref))
    ok = np.all(np.isfinite(pos_ref), axis=-1)
    angle_err = np.finfo(float).eps * np.abs(q[ok]).sum(axis=-1, keepdims=True)   # as for the dynamics above
    _assert_close(pos[ok], pos_ref[ok], 1.0, angle_err)
    _assert_close(vel[ok], vel_ref[ok], np.abs(qd[ok]).sum(axis=-1, keepdims=True) + 1.0, angle_err)
    # A strided, time-first view (as simulate passes it) gives the same numbers.
    Q = np.stack([q, q[::-1]], axis=1)[:, 0]
    np.testing.assert_array_equal(kernels.ee_state(arm.packed, Q, qd)[0], pos)


def test_broadcasting_and_layouts():
    arm = ARMS[0]
    rng = np.random.default_rng(5)
    q = rng.uniform(-3, 3, (4, 3, 2))
    qd = rng.normal(size=(3, 2))            # broadcast along the first axis
    tau = np.array([0.5, -1.0])             # one torque for all
    ref = forward_dynamics(arm.params, *np.broadcast_arrays(q, qd, tau))
    fast = arm.forward_dynamics(q, qd, tau)
    assert fast.shape == (4, 3, 2)
    _assert_close(fast, ref, _fd_scale(arm, *np.broadcast_arrays(q, qd, tau)))
    # Non-contiguous views and Fortran order give the same numbers.
    qT = np.asfortranarray(q)
    np.testing.assert_array_equal(arm.forward_dynamics(qT, qd, tau), fast)
    big = rng.uniform(-3, 3, (10, 4))
    np.testing.assert_array_equal(arm.forward_dynamics(big[:, ::2], big[:, 1::2], tau),
                                  arm.forward_dynamics(big[:, ::2].copy(), big[:, 1::2].copy(), tau))


def test_one_state_fast_path_equals_reference_and_returns_a_fresh_array():
    arm = ARMS[1]
    rng = np.random.default_rng(6)
    for _ in range(50):
        q, qd, tau, _f = (a[0] for a in _random_states(rng, 1))
        fast = arm.forward_dynamics(q, qd, tau)
        assert fast.shape == (2,) and fast.dtype == np.float64
        _assert_close(fast, forward_dynamics(arm.params, q, qd, tau), _fd_scale(arm, q, qd, tau)[0])
    a = arm.forward_dynamics(q, qd, tau)
    b = arm.forward_dynamics(q, qd, tau)
    assert a is not b and not np.shares_memory(a, b)


@pytest.mark.parametrize("args", [
    ([0.3, 0.5], [0.1, -0.2], [0.5, 0.1]),                          # lists
    (np.array([0, 1]), np.array([1, 0]), np.array([2, 3])),         # int arrays
    (np.array([0.3, 0.5]), [0.1, -0.2], (0.5, 0.1)),                # mixed
    (np.array([0.3, 0.5], dtype=np.float32), np.zeros(2), np.ones(2)),
    (np.array([0.3, 0.5]), np.zeros((1, 2)), np.ones(2)),           # broadcasts to (1, 2)
    (np.arange(4.0)[::2], np.zeros(2), np.ones(2)),                  # strided view
])
def test_one_state_inputs_of_other_types(args):
    arm = ARMS[0]
    conv = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in args))
    ref = forward_dynamics(arm.params, *conv)
    _assert_close(arm.forward_dynamics(*args), ref, _fd_scale(arm, *conv))


def test_bad_shapes_still_raise_the_public_errors():
    arm = ARMS[0]
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 2\), got shape \(3,\)"):
        arm.forward_dynamics(np.zeros(3), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match=r"tau must have shape \(\.\.\., 2\), got shape \(3,\)"):
        arm.forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="shapes do not broadcast"):
        arm.forward_dynamics(np.zeros((3, 2)), np.zeros((4, 2)), np.zeros(2))


def test_fast_path_obeys_the_power_balance():
    # An identity the Cramer solve does not use: along the motion the
    # mechanical energy changes at the rate of the applied power,
    # dE/dt = qd . (tau + J^T f). Central differences of Arm.energy along
    # (q + h qd, qd + h qdd) must reproduce it.
    arm = ARMS[1]
    rng = np.random.default_rng(7)
    q, qd, tau, f = _random_states(rng, 200)
    qdd = arm.forward_dynamics(q, qd, tau, f_ext=f)
    h = 1e-5
    e_plus = sum(arm.energy(q + h * qd, qd + h * qdd))
    e_minus = sum(arm.energy(q - h * qd, qd - h * qdd))
    power = np.sum(qd * (tau + arm.static_torque(q, f)), axis=-1)
    scale = np.sum(np.abs(qd) * (np.abs(tau) + np.abs(arm.static_torque(q, f)) + 50.0), axis=-1)
    np.testing.assert_allclose((e_plus - e_minus) / (2 * h), power, atol=1e-6 * np.max(scale))


# ------------------------------------------------------------- lazy import
def _run(code, **env):
    e = dict(os.environ, **env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=120)


def test_import_twolink_does_not_import_numba():
    r = _run("import sys, twolink; twolink.Arm(1, 1, 1, 1); import twolink.cli; twolink.cli.build_parser(); "
             "print('numba' in sys.modules)")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_jit_off_switch_uses_the_reference_and_never_imports_numba():
    code = ("import sys, numpy as np, twolink; a = twolink.Arm(1, 1, 1, 1); "
            "x = a.forward_dynamics(np.array([0.3, 0.5]), np.zeros(2), np.zeros(2)); "
            "from twolink._model import forward_dynamics as ref; "
            "y = ref(a.params, np.array([0.3, 0.5]), np.zeros(2), np.zeros(2)); "
            "print('numba' in sys.modules, bool((x == y).all()))")
    r = _run(code, TWOLINK_JIT="0")
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "True"]


def test_kernels_are_on_in_this_process():
    # Guards the tests above: they compare the compiled path only if Arm
    # really dispatched to it.
    Arm(1, 1, 1, 1).forward_dynamics(np.zeros(2), np.zeros(2), np.zeros(2))
    assert arm_mod._fast_arm is kernels
    assert twolink._kernels.enabled()


# ------------------------------------------------------- simulation loops
sim = pytest.importorskip("twolink.sim")
from twolink._kernels import physics  # noqa: E402
from twolink.control import ComputedTorque, Impedance, PDGravity, WallPush  # noqa: E402
from twolink.env import contact_force  # noqa: E402
from twolink.sim import Env, Wall  # noqa: E402

sim_kernels = twolink.sim.fast   # the whole-run kernels' adapter
assert twolink._kernels.load("sim") is not None


def _both(*args, **kwargs):
    """The same run through the compiled loop and the numpy reference (controllers built fresh each time)."""
    make = kwargs.pop("make", lambda: None)
    fast = sim.simulate(*args, controller=make(), fast=True, **kwargs)
    ref = sim.simulate(*args, controller=make(), fast=False, **kwargs)
    return fast, ref


@pytest.fixture
def whole_runs(monkeypatch):
    """Records what the compiled whole-run loop returned, call by call (None: it declined)."""
    ran = []
    fn = sim_kernels.run_simulator

    def counted(s, n, *args, **kwargs):
        out = fn(s, n, *args, **kwargs)
        ran.append(out)
        return out

    monkeypatch.setattr(sim_kernels, "run_simulator", counted)
    return ran


def test_the_compiled_loop_covers_every_built_in_dynamic_controller(whole_runs):
    arm = ARMS[0]
    env = Env(walls=[((1.8, -1.0), (1.8, 1.5))])
    makes = [lambda: None, lambda: Impedance(k=100.0, b=10.0, rest=(1.0, 0.5)),
             lambda: ComputedTorque(target=(0.5, 1.2), tf=0.1), lambda: PDGravity(q_goal=(0.2, 0.4), tf=0.1),
             lambda: WallPush(wall=env.walls[0], point=(1.8, 0.3), force=10.0, tf=0.1)]
    for make in makes:
        sim.simulate(arm, make(), q0=(0.3, 0.5), duration=0.05, env=env)
    assert len(whole_runs) == len(makes) and all(r is not None for r in whole_runs)


def test_passive_run_equals_reference():
    arm = ARMS[1]
    fast, ref = _both(arm, q0=[[0.3, 0.5], [2.0, -1.0], [-0.5, 3.0]], qd0=(0.5, -1.0), duration=0.5, dt=1e-3)
    same_run(fast, ref)
    # semi-implicit Euler and a coarser step with substeps
    fast, ref = _both(arm, q0=(0.3, 0.5), duration=0.3, dt=2e-3, integrator="semi-implicit-euler", substeps=3)
    same_run(fast, ref)


def test_passive_run_conserves_energy_like_rk4_should():
    # The passive benchmark run; independent of the reference loop.
    arm = Arm(1.0, 1.0, 1.0, 1.0)
    res = sim.simulate(arm, None, q0=(0.3, 0.5), duration=10.0, dt=1e-3)
    e = res.energy()
    assert np.max(np.abs(e - e[0])) <= 2e-8 * e[0]


def test_passive_run_into_a_wall_equals_reference():
    arm = Arm(1.0, 1.0, 1.0, 1.0)
    env = Env(walls=[Wall((1.2, -2.0), (1.2, 2.0), damping=20.0), ((-2.0, -1.5), (2.0, -1.5))])
    fast, ref = _both(arm, q0=(0.2, 0.3), qd0=(-1.0, 0.0), duration=1.0, env=env, dt=1e-3)
    assert np.max(np.linalg.norm(ref.f_contact, axis=-1)) > 1.0  # it did touch
    same_run(fast, ref)


def test_contact_force_kernel_equals_reference_with_friction():
    # Whole runs with friction are not compared: regularised Coulomb friction
    # makes sticking contact stiff enough (mu fn / 1e-3 m/s) that any
    # rounding difference grows. The force law itself must agree.
    arm = ARMS[1]
    env = Env(walls=[Wall((0.2, -2.0), (0.9, 1.0), friction=0.4, damping=30.0),
                     Wall((-1.0, -1.0), (1.5, -1.1), friction=0.1)])
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (4000, 2))
    qd = rng.normal(0.0, 0.5, (4000, 2))
    ref = contact_force(arm, env, q, qd)
    W = env.table(arm)
    fast = np.array([physics.contact(arm.packed, W, np.sin(a[0]), np.cos(a[0]), np.sin(a[1]), np.cos(a[1]),
                                          v[0], v[1]) for a, v in zip(q, qd)])
    touching = np.linalg.norm(ref, axis=-1) > 0
    assert touching.sum() > 20
    scale = np.max(np.abs(ref))
    # Points exactly at a slab edge may fall either side; there are none in a random sample.
    np.testing.assert_allclose(fast, ref, rtol=1e-10, atol=1e-10 * scale)


def test_impedance_batch_equals_reference():
    arm = ARMS[0]
    k = np.array([50.0, 200.0, 400.0, 100.0])
    b = np.array([5.0, 20.0, 1.0, 10.0])
    model = arm.replace(m2=1.2)
    fast, ref = _both(arm, q0=np.array([[0.3, 0.5], [1.0, 1.0], [-1.0, 2.0], [0.0, 1.5]]), duration=0.5,
                      make=lambda: Impedance(k=k, b=b, rest=(1.0, 0.5), model=model), torque_limits=(30.0, 20.0),
                      control_dt=2e-3)
    assert np.any(ref.saturated)
    same_run(fast, ref)
    # Matrix gains, no gravity compensation.
    K = np.array([[300.0, 50.0], [50.0, 100.0]])
    fast, ref = _both(arm, q0=(0.3, 0.5), duration=0.3,
                      make=lambda: Impedance(k=K, b=np.eye(2) * 10.0, rest=(0.5, 1.0), gravity_compensation=False))
    same_run(fast, ref)


def test_computed_torque_equals_reference_and_records_the_same_events():
    arm = ARMS[0]
    model = arm.replace(m1=1.3)
    fast, ref = _both(arm, q0=(0.3, 0.5), duration=0.8, dt=1e-3,
                      make=lambda: ComputedTorque(target=(0.5, 1.2), tf=0.5, kp=300.0, ki=50.0, model=model))
    same_run(fast, ref)
    assert ref.events and [e[1] for e in ref.events] == ["hold"]
    assert fast.events == ref.events
    fast, ref = _both(arm, q0=[[0.3, 0.5], [1.0, -0.5]], duration=0.4,
                      make=lambda: ComputedTorque(target=[[0.5, 1.2], [1.5, 0.0]], tf=0.3, kp=[[200.0], [400.0]]))
    same_run(fast, ref)


def test_pd_gravity_equals_reference_and_records_the_same_events(whole_runs):
    arm = ARMS[0]
    model = arm.replace(m1=2.0)
    fast, ref = _both(arm, q0=[[0.3, 0.5], [1.0, -0.5]], duration=0.6, control_dt=2e-3, torque_limits=(8.0, 3.0),
                      make=lambda: PDGravity(q_goal=[[0.8, -0.4], [0.0, 1.0]], kp=[[30.0], [60.0]], tf=0.3,
                                             model=model))
    assert whole_runs[0] is not None and [e[1] for e in ref.events] == ["hold"]
    assert fast.events == ref.events and np.any(ref.saturated)
    same_run(fast, ref)
    fast, ref = _both(arm, q0=(0.3, 0.5), duration=0.3, make=lambda: PDGravity(target=(0.6, -0.2), kp=40.0))
    assert whole_runs[1] is not None and ref.events == fast.events == []
    same_run(fast, ref)


def test_controller_phase_after_a_run_ending_on_the_plan_end(monkeypatch):
    # The run's last row is a controller tick at t = t_end: the reference's final command switches
    # the controller to hold without an event (no step follows); the compiled loop must agree.
    ran = []
    fn = sim_kernels.run_simulator
    monkeypatch.setattr(sim_kernels, "run_simulator", lambda *a, **k: ran.append(fn(*a, **k)) or ran[-1])
    out = []
    for fast in (True, False):
        ctrl = ComputedTorque(target=(0.5, 1.2), tf=0.25)
        res = sim.simulate(ARMS[0], ctrl, q0=(0.3, 0.5), duration=0.25, fast=fast)
        out.append((ctrl.phase, res.events))
    assert ran and ran[0] is not None  # the compiled loop did run
    assert out[0] == out[1] == ("hold", [])


def test_wall_push_equals_reference():
    arm = ARMS[0]
    env = Env(walls=[((1.8, -1.0), (1.8, 1.5))])
    make = lambda: WallPush(wall=env.walls[0], point=(1.8, 0.3), force=10.0, tf=0.5)  # noqa: E731
    fast, ref = _both(arm, q0=(0.3, 0.5), duration=3.0, env=env, make=make)
    assert [e[1] for e in ref.events] == ["approach", "push"]
    assert fast.events == ref.events
    same_run(fast, ref)


def test_unsupported_runs_fall_back_to_the_reference():
    arm = ARMS[0]
    # dop853 is declined, and so is a diverging run, whose error must come from the reference.
    fn = sim_kernels.run_simulator
    assert fn(sim.Simulator(arm, None, q0=(0.3, 0.5), integrator="dop853"), 10) is None
    assert fn(sim.Simulator(arm, None, q0=(0.3, 0.5), qd0=(2e4, 0.0)), 10) is None
    with pytest.raises(sim.SimulationError, match="diverged"):
        sim.simulate(arm, None, q0=(0.3, 0.5), qd0=(2e4, 0.0), duration=0.5)


def test_simulate_loads_the_compiled_loops_itself():
    # In a fresh process simulate() alone must register the fast paths.
    code = ("import sys, twolink; twolink.simulate(twolink.Arm(1, 1, 1, 1), None, q0=(0.3, 0.5), "
            "duration=0.01); print('twolink._kernels.sim' in sys.modules)")
    r = _run(code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "True"
