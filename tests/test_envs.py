"""The Gymnasium environments (twolink.envs): API, physics, determinism, vector env, rendering.

References: Gymnasium's own checker and SyncVectorEnv (the autoreset and
seeding conventions), the simulator's numpy physics (twolink.integrators.step,
twolink.env.contact_force), Arm.fk, the energy balance and statics (J^T f).
"""

from __future__ import annotations

import sys
import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from gymnasium.vector import AutoresetMode, SyncVectorEnv  # noqa: E402

import twolink.envs  # noqa: E402, F401  (registers the environments)
from twolink import Arm  # noqa: E402
from twolink._kernels import layout as L  # noqa: E402
from twolink.env import Env  # noqa: E402
from twolink.envs import PushEnv, PushVectorEnv, ReachEnv, ReachVectorEnv  # noqa: E402
from twolink.envs.tasks import DEFAULT_ARM, Batch, PushTask, ReachTask, speed_bound  # noqa: E402
from twolink.integrators import step as physics_step  # noqa: E402

IDS = ("twolink/Reach-v0", "twolink/Push-v0")
SINGLE = {"twolink/Reach-v0": ReachEnv, "twolink/Push-v0": PushEnv}
VECTOR = {"twolink/Reach-v0": ReachVectorEnv, "twolink/Push-v0": PushVectorEnv}


def _episode(env, seed, n, action_seed=0):
    """Observations, rewards, flags and infos of ``n`` steps of random (out-of-range too) actions."""
    rng = np.random.default_rng(action_seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, r, term, trunc, info = env.step(rng.uniform(-1.5, 1.5, 2))
        out += [obs, r, term, trunc, info["tau"]]
    return out


# ------------------------------------------------------------------ Gymnasium API
@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)        # also makes and renders a "human" copy (dummy SDL video driver)
    env.close()


@pytest.mark.parametrize("cls, vec", [(ReachEnv, ReachVectorEnv), (PushEnv, PushVectorEnv)])
def test_a_passive_joint_is_a_zero_width_action(cls, vec):
    # torque_limits=(0, 1): joint 1 is passive (the acrobot). Gymnasium accepts the zero-width Box and warns
    # once that its bounds are equal; check_env passes otherwise. Whatever the action asks of joint 1, the
    # environment applies 0 there, in numpy (the single env) and in the kernels (the vector env).
    env = cls(torque_limits=(0.0, 1.0))
    assert list(env.action_space.low) == [0.0, -1.0] and list(env.action_space.high) == [0.0, 1.0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert all("maximum and minimum values are equal" in str(w.message) for w in caught)
    ref = cls(torque_limits=(0.0, 1.0))
    env.reset(seed=3)
    ref.reset(seed=3)
    for a in (5.0, -7.0, 0.3):
        obs = env.step(np.array([a, 0.5]))[0]
        assert np.array_equal(obs, ref.step(np.array([0.0, 0.5]))[0])
    v, w = vec(3, torque_limits=(0.0, 1.0)), vec(3, torque_limits=(0.0, 1.0))
    v.reset(seed=4)
    w.reset(seed=4)
    act = np.array([[4.0, 0.2], [-3.0, -0.7], [0.0, 1.0]])
    assert np.array_equal(v.step(act)[0], w.step(act * [0.0, 1.0])[0])


@pytest.mark.parametrize("env_id", IDS)
def test_registration(env_id):
    spec = gym.spec(env_id)
    assert spec.max_episode_steps == {"twolink/Reach-v0": 50, "twolink/Push-v0": 100}[env_id]
    env = gym.make(env_id.replace("twolink/", "twolink.envs:twolink/"))
    assert isinstance(env.unwrapped, SINGLE[env_id])
    venv = gym.make_vec(env_id, num_envs=3)
    assert isinstance(venv.unwrapped, VECTOR[env_id])
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert venv.unwrapped.task.episode_steps == spec.max_episode_steps


def test_episode_lengths_and_truncation():
    env = gym.make("twolink/Reach-v0")
    env.reset(seed=0)
    flags = [env.step(np.zeros(2))[3] for _ in range(50)]
    assert flags == [False] * 49 + [True]
    # A TimeLimit from gym.make can shorten the episode; the environment's own length is episode_steps.
    env = gym.make("twolink/Reach-v0", max_episode_steps=10, episode_steps=20)
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(10)][-1] is True
    env = ReachEnv(episode_steps=7)
    env.reset(seed=0)
    assert [env.step(np.zeros(2))[3] for _ in range(7)] == [False] * 6 + [True]


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_episode_bit_for_bit(env_id):
    a = _episode(gym.make(env_id), seed=11, n=60)
    b = _episode(gym.make(env_id), seed=11, n=60)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    c = _episode(gym.make(env_id), seed=12, n=1)
    assert not np.array_equal(a[0], c[0])


@pytest.mark.parametrize("cls", [ReachEnv, PushEnv])
def test_bad_actions_are_refused_and_change_nothing(cls):
    env = cls()
    env.reset(seed=1)
    env.step(np.array([0.3, -0.2]))
    q, qd, obs = env.q, env.qd, env._obs.copy()
    for bad, match in ((np.array([np.nan, 0.0]), r"finite.*nan"), (np.array([0.0, np.inf]), r"finite.*inf"),
                       (np.zeros(3), r"shape \(2,\).*\(3,\)"), (np.zeros((1, 2)), r"shape \(2,\).*\(1, 2\)"),
                       ("left", r"action must")):
        with pytest.raises(ValueError, match=match):
            env.step(bad)
    assert np.array_equal(env.q, q) and np.array_equal(env.qd, qd) and np.array_equal(env._obs, obs)
    with pytest.raises(gym.error.ResetNeeded):
        cls().step(np.zeros(2))


class _Unconvertible:
    def __array__(self, dtype=None, copy=None):
        raise RuntimeError("no array here")


@pytest.mark.parametrize("cls", [ReachEnv, PushEnv])
def test_actions_that_are_not_real_numbers_are_refused_by_type(cls):
    env = cls()
    env.reset(seed=2)
    q, qd = env.q, env.qd
    cases = ((np.array([1.0 + 2.0j, 0.0]), r"real entries, got complex"), ([True, False], r"got boolean"),
             (["0.1", "0.2"], r"got string"), (None, r"shape \(2,\), got None"), (0.5, r"got shape \(\)"),
             (np.float64(0.5), r"got shape \(\)"), ([object(), 1.0], r"got object"),
             (_Unconvertible(), r"_Unconvertible that numpy cannot convert \(no array here\)"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # no ComplexWarning on the way to the refusal
        for bad, match in cases:
            with pytest.raises(ValueError, match=match):
                env.step(bad)
    assert np.array_equal(env.q, q) and np.array_equal(env.qd, qd)
    venv = VECTOR[env.env_id](num_envs=3)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(3, 2\).*complex"):
        venv.step(np.zeros((3, 2), dtype=complex))
    with pytest.raises(ValueError, match=r"shape \(3, 2\), got shape \(\)"):
        venv.step(0.0)


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("vector", [False, True])
def test_environments_pickle_and_deepcopy_and_go_on_alike(env_id, vector):
    import copy
    import pickle

    env = VECTOR[env_id](num_envs=4) if vector else SINGLE[env_id](render_mode=None)
    shape = (4, 2) if vector else (2,)
    rng = np.random.default_rng(5)
    env.reset(seed=9)
    for _ in range(7):
        env.step(rng.uniform(-1.0, 1.0, shape))
    copies = [pickle.loads(pickle.dumps(env)), copy.deepcopy(env)]
    actions = rng.uniform(-1.0, 1.0, (30,) + shape)
    want = [env.step(a) for a in actions]
    for other in copies:
        assert (other._batch.kernels is None) == (env._batch.kernels is None)   # the kernels came back
        got = [other.step(a) for a in actions]
        for (o1, r1, *_), (o2, r2, *_) in zip(want, got):
            assert np.array_equal(o1, o2) and np.array_equal(r1, r2)   # the same bits, the same next draws


@pytest.mark.parametrize("cls", [ReachEnv, PushEnv])
def test_out_of_range_actions_are_clipped_to_the_box(cls):
    a, b = cls(torque_limits=(1.0, 0.5)), cls(torque_limits=(1.0, 0.5))
    assert np.array_equal(a.action_space.low, [-1.0, -0.5]) and np.array_equal(a.action_space.high, [1.0, 0.5])
    a.reset(seed=4)
    b.reset(seed=4)
    rng = np.random.default_rng(2)
    for _ in range(20):
        act = rng.uniform(-3.0, 3.0, 2)
        ra = a.step(act)
        rb = b.step(np.clip(act, a.action_space.low, a.action_space.high))
        assert np.array_equal(ra[0], rb[0]) and ra[1] == rb[1]
        assert np.array_equal(ra[4]["tau"], np.clip(act, [-1.0, -0.5], [1.0, 0.5]))


def test_float32_actions_and_lists_are_accepted():
    a, b = ReachEnv(), ReachEnv()
    a.reset(seed=0)
    b.reset(seed=0)
    act = np.array([0.25, -0.75], dtype=np.float32)
    assert np.array_equal(a.step(act)[0], b.step([0.25, -0.75])[0])


@pytest.mark.parametrize("kwargs, match", [
    (dict(torque_limits=0.0), r"torque_limits: at least one joint must be actuated"),
    (dict(torque_limits=(-1.0, 1.0)), r"torque_limits\[0\] must be in \[0, inf\)"),
    (dict(torque_limits=(1.0, 2.0, 3.0)), r"torque_limits must be one or two"),
    (dict(substeps=0), r"substeps must be an integer in \[1, 64\]"),
    (dict(dt=-0.01), r"dt must be in \(0, 1\]"),
    (dict(episode_steps=0), r"episode_steps must be an integer"),
    (dict(ctrl_cost=-1.0), r"ctrl_cost must be in \[0, inf\)"),
    (dict(target_radius=(0.1, 0.7)), r"target_radius\[1\] must be in \[0.1, 0.6\]"),
    (dict(arm="arm"), r"arm must be a twolink.Arm"),
    (dict(render_mode="ascii"), r"render_mode must be None or one of"),
])
def test_bad_reach_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReachEnv(**kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(distance=(0.45, 1.2)), r"distance\[1\] must be in \[0.45, 1\)"),
    (dict(distance=(0.1, 0.5)), r"distance\[0\] must be in"),
    (dict(force=(0.0, 1.0)), r"force\[0\] must be in \(0, inf\)"),
    (dict(stiffness=-5.0), r"stiffness must be in \(0, inf\)"),
    (dict(stiffness=1e9), r"too stiff for dt = 0.02 s"),
])
def test_bad_push_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PushEnv(**kwargs)


# ------------------------------------------------------------- physics and observation
def _fk_check_reach(env, obs):
    q = env.q
    tip = env.arm.fk(q)
    target = obs[L.RO_TX:L.RO_TY + 1]
    assert np.array_equal(target, env.target)
    np.testing.assert_allclose(obs[L.RO_DX:L.RO_DY + 1] + target, tip, rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs[[L.RO_COS1, L.RO_COS2]], np.cos(q), rtol=0, atol=1e-15)
    np.testing.assert_allclose(obs[[L.RO_SIN1, L.RO_SIN2]], np.sin(q), rtol=0, atol=1e-15)
    assert np.array_equal(obs[[L.RO_QD1, L.RO_QD2]], env.qd)


def test_reach_observation_is_fk_at_the_same_instant():
    env = ReachEnv()
    obs, _ = env.reset(seed=5)
    _fk_check_reach(env, obs)
    rng = np.random.default_rng(5)
    for _ in range(50):
        obs, r, _, _, info = env.step(rng.uniform(-1, 1, 2))
        _fk_check_reach(env, obs)
        d = np.hypot(*(env.arm.fk(env.q) - env.target))
        assert abs(info["distance"] - d) <= 1e-15
        assert abs(r - (-d - 0.1 * np.sum(info["tau"] ** 2))) <= 1e-15


def test_push_observation_is_fk_and_the_contact_model_at_the_same_instant():
    env = PushEnv()
    obs, _ = env.reset(seed=2)
    rng = np.random.default_rng(2)
    in_contact = 0
    for k in range(100):
        q, qd = env.q, env.qd
        foot = obs[L.PO_CX:L.PO_CY + 1]
        n = obs[L.PO_NX:L.PO_NY + 1]
        np.testing.assert_allclose(obs[L.PO_DX:L.PO_DY + 1] + foot, env.arm.fk(q), rtol=0, atol=1e-15)
        np.testing.assert_allclose(obs[[L.PO_COS1, L.PO_COS2]], np.cos(q), rtol=0, atol=1e-15)
        assert np.array_equal(obs[[L.PO_QD1, L.PO_QD2]], qd)
        f = Env(walls=[env.wall]).contact_force(env.arm, q, qd)
        assert np.allclose(env.wall.normal(env.arm.base), n, rtol=0, atol=1e-15)
        assert abs(obs[L.PO_FORCE] - (-f @ n)) <= 1e-12 * max(1.0, abs(obs[L.PO_FORCE]))
        in_contact += obs[L.PO_FORCE] > 0
        # Push along the normal with the set force (J^T f), so that the tip goes to the wall and stays.
        act = env.arm.static_torque(q, 3.0 * n) + rng.normal(0.0, 0.02, 2) if k < 60 else rng.uniform(-1, 1, 2)
        obs, *_ = env.step(act)
    assert in_contact > 20


@pytest.mark.parametrize("task", [ReachTask(), PushTask()], ids=["reach", "push"])
def test_steps_match_the_simulators_numpy_physics(task):
    """The environment's trajectory is integrators.step (RK4, same substeps) under the clipped torque."""
    env = (ReachEnv if task.name == "reach" else PushEnv)()
    env.reset(seed=9)
    walls = None if task.name == "reach" else Env(walls=[env.wall])
    rng = np.random.default_rng(9)
    q, qd = env.q, env.qd
    lim = env.action_space.high
    for _ in range(30):
        act = rng.uniform(-1.5, 1.5, 2)
        env.step(act)
        q, qd = physics_step(env.arm, q, qd, np.clip(act, -lim, lim), env.task.dt, env=walls,
                             substeps=env.task.substeps)
        q = (q + np.pi) % (2 * np.pi) - np.pi
        assert np.allclose(env.q, q, rtol=0, atol=1e-12) and np.allclose(env.qd, qd, rtol=1e-12, atol=1e-12)


ROUGH_ARM = DEFAULT_ARM.replace(b1=0.02, b2=0.01, cf1=0.01, cf2=0.005, Ir=1e-4, gr=3.0)


@pytest.mark.parametrize("task", [ReachTask(), PushTask(), ReachTask(arm=ROUGH_ARM), PushTask(arm=ROUGH_ARM)],
                         ids=["reach", "push", "reach-friction", "push-friction"])
def test_kernel_equals_numpy_reference(task):
    """The compiled batch step against the numpy reference of the same batch (tasks.Batch(fast=False))."""
    n = 24 if task.name == "reach" else 8
    rng = np.random.default_rng(3)
    fast, ref = Batch(task, n), Batch(task, n, fast=False)
    assert fast.kernels is not None and ref.kernels is None
    U = rng.random((n, task.draws))
    everyone = np.ones(n, dtype=bool)
    np.testing.assert_allclose(fast.reset(everyone, U), ref.reset(everyone, U), rtol=1e-13, atol=1e-15)
    if fast.walls is not None:
        np.testing.assert_allclose(fast.walls, ref.walls, rtol=1e-13, atol=1e-15)
    for _ in range(40 if task.name == "reach" else 25):
        # Each step starts both from the same state, so that chaos does not amplify rounding.
        ref.X[:] = fast.X
        if fast.walls is not None:
            ref.walls[:] = fast.walls
        A = rng.uniform(-1.5, 1.5, (n, 2))
        reset = rng.random(n) < 0.1
        U = rng.random((n, task.draws))
        for a, b in zip(fast.step(A, reset, U), ref.step(A, reset, U)):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast.X, ref.X, rtol=1e-12, atol=1e-13)


def test_reach_energy_drift_at_the_default_substep_is_what_the_docs_say():
    """Passive arm, zero torque: RK4 at 2 x 10 ms keeps E to the documented 2e-5 over an episode, 4th order."""
    rng = np.random.default_rng(0)
    n = 64
    q0 = rng.uniform(-np.pi, np.pi, (n, 2))
    qd0 = rng.uniform(-5.0, 5.0, (n, 2))
    drift = {}
    for sub in (2, 4):
        task = ReachTask(substeps=sub)
        b = Batch(task, n)
        b.reset(np.ones(n, dtype=bool), rng.random((n, task.draws)))
        b.X[L.RX_Q1:L.RX_Q2 + 1], b.X[L.RX_QD1:L.RX_QD2 + 1] = q0.T, qd0.T
        e0 = sum(DEFAULT_ARM.energy(q0, qd0))
        worst = np.zeros(n)
        for _ in range(task.episode_steps):
            b.step(np.zeros((n, 2)), np.zeros(n, dtype=bool), np.zeros((n, task.draws)))
            e = sum(DEFAULT_ARM.energy(b.X[:2].T, b.X[2:4].T))
            worst = np.maximum(worst, np.abs(e - e0) / e0)
        drift[sub] = worst.max()
    assert 1e-9 < drift[2] <= 2e-5
    assert drift[2] / drift[4] > 8.0       # halving the substep: ~16x for RK4


def test_push_contact_is_resolved_energy_and_statics():
    task = PushTask(damping=0.0)
    assert task.substeps == 4
    env = PushEnv(damping=0.0)
    env.reset(seed=3)
    # Undamped bounce: from rest, thrown at the wall along its normal with no torque after.
    n = env._obs[L.PO_NX:L.PO_NY + 1]
    foot = env._obs[L.PO_CX:L.PO_CY + 1]
    arm = env.arm
    tip = foot - 0.02 * n
    q = arm.ik_near(tip, env.q)
    qd = np.linalg.solve(arm.jacobian(q), 0.5 * n)
    env._batch.X[L.PX_Q1:L.PX_Q2 + 1, 0], env._batch.X[L.PX_QD1:L.PX_QD2 + 1, 0] = q, qd
    k_wall = env.task.wall_params["stiffness"]

    def energy():
        d = max(0.0, (arm.fk(env.q) - foot) @ n)
        return sum(arm.energy(env.q, env.qd)) + 0.5 * k_wall * d * d

    e0, worst, touched = energy(), 0.0, False
    for _ in range(25):
        _, _, _, _, info = env.step(np.zeros(2))
        touched |= info["contact"]
        worst = max(worst, abs(energy() - e0) / e0)
    assert touched and worst < 0.01
    # Statics: pushing with tau = J^T (f n) settles at a measured force f (damped wall).
    env = PushEnv()
    env.reset(seed=8)
    arm, n, foot = env.arm, env._obs[L.PO_NX:L.PO_NY + 1], env._obs[L.PO_CX:L.PO_CY + 1]
    q = arm.ik_near(foot, env.q)
    env._batch.X[L.PX_Q1:L.PX_Q2 + 1, 0] = q
    env._batch.X[L.PX_QD1:L.PX_QD2 + 1, 0] = 0.0
    for _ in range(100):
        _, _, _, _, info = env.step(arm.static_torque(env.q, 1.5 * n))
    assert abs(info["force"] - 1.5) < 0.01 * 1.5


@pytest.mark.parametrize("task", [ReachTask(), PushTask()], ids=["reach", "push"])
def test_speed_bound_holds_for_an_energy_pumping_policy(task):
    """tau = limit * sign(qd) feeds energy as fast as the limits allow; |qd| stays under the analytic bound."""
    n = 32
    b = Batch(task, n)
    rng = np.random.default_rng(1)
    b.reset(np.ones(n, dtype=bool), rng.random((n, task.draws)))
    lim = np.array(task.torque_limits)
    top = 0.0
    for _ in range(task.episode_steps):
        qd = b.X[L.RX_QD1:L.RX_QD2 + 1].T
        A = lim * np.where(qd >= 0, 1.0, -1.0)
        b.step(A, np.zeros(n, dtype=bool), np.zeros((n, task.draws)))
        top = max(top, np.abs(b.X[L.RX_QD1:L.RX_QD2 + 1]).max())
    bound = speed_bound(task.arm, task.torque_limits, task.duration, getattr(task, "start_rate", 0.0))
    assert 1.0 < top < bound < task.max_speed()


# ------------------------------------------------------------------------ vector env
def _compare_with_sync(env_id, n, steps, seed):
    ours = gym.make_vec(env_id, num_envs=n)
    ref = SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)], autoreset_mode=AutoresetMode.NEXT_STEP)
    o1, i1 = ours.reset(seed=seed)
    o2, i2 = ref.reset(seed=seed)
    assert np.array_equal(o1, o2) and i1 == i2 == {}
    rng = np.random.default_rng(seed)
    resets = 0
    for k in range(steps):
        A = rng.uniform(-1.5, 1.5, (n, 2))
        if k == steps // 2:
            o1, _ = ours.reset()          # no seed: every environment carries on with its own generator
            o2, _ = ref.reset()
            assert np.array_equal(o1, o2)
        r1, r2 = ours.step(A), ref.step(A)
        for a, b in zip(r1[:4], r2[:4]):
            assert a.dtype == b.dtype and np.array_equal(a, b), k
        assert r1[4].keys() == r2[4].keys(), k
        for key in r1[4]:
            assert r1[4][key].dtype == r2[4][key].dtype and np.array_equal(r1[4][key], r2[4][key]), (k, key)
        resets += int(r1[3].sum())
    assert resets >= n
    assert ours.observation_space == ref.observation_space and ours.action_space == ref.action_space


def test_reach_vector_env_equals_sync_vector_env_bit_for_bit():
    _compare_with_sync("twolink/Reach-v0", n=5, steps=160, seed=21)


def test_push_vector_env_equals_sync_vector_env_bit_for_bit():
    _compare_with_sync("twolink/Push-v0", n=3, steps=230, seed=4)


def test_vector_env_is_the_same_whatever_the_batch_size():
    big = ReachVectorEnv(64)
    big.reset(seed=[100 + i for i in range(64)])
    small = ReachVectorEnv(1)
    small.reset(seed=[100 + 37])
    rng = np.random.default_rng(0)
    for _ in range(120):
        A = rng.uniform(-1, 1, (64, 2))
        a, b = big.step(A), small.step(A[37:38])
        for x, y in zip(a[:4], b[:4]):
            assert np.array_equal(x[37:38], y)


def test_vector_env_bad_actions_and_seeds():
    env = ReachVectorEnv(4)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros((4, 2)))
    env.reset(seed=0)
    X = env._batch.X.copy()
    A = np.zeros((4, 2))
    A[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"finite torques.*environment 2"):
        env.step(A)
    with pytest.raises(ValueError, match=r"shape \(4, 2\).*\(2,\)"):
        env.step(np.zeros(2))
    assert np.array_equal(env._batch.X, X)
    with pytest.raises(ValueError, match="list of num_envs = 4 seeds"):
        env.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="render_mode must be None"):
        gym.make_vec("twolink/Reach-v0", num_envs=2, render_mode="rgb_array")
    with pytest.raises(ValueError, match=r"num_envs must be an integer in \[1, inf\)"):
        ReachVectorEnv(0)
    with pytest.raises(ValueError, match=r"q must have shape \(4, 2\)"):
        env.set_state(np.zeros(2), np.zeros((4, 2)))


def test_vector_observations_stay_in_the_observation_space():
    for cls in (ReachVectorEnv, PushVectorEnv):
        env = cls(128)
        obs, _ = env.reset(seed=0)
        rng = np.random.default_rng(0)
        for _ in range(2 * env.task.episode_steps + 3):
            assert obs in env.observation_space
            obs, *_ = env.step(rng.choice([-1.0, 1.0], (128, 2)) * env.single_action_space.high)


# ------------------------------------------------------------------------ rendering
def test_rgb_array_frame_shows_the_arm_where_fk_puts_it():
    from twolink.app import draw

    env = gym.make("twolink/Reach-v0", render_mode="rgb_array", render_size=(400, 300))
    env.reset(seed=6)
    frame = env.render()
    assert frame.shape == (300, 400, 3) and frame.dtype == np.uint8
    u = env.unwrapped
    view = u._renderer.view
    link = np.all(frame == draw.LINK1, axis=-1)
    assert link.sum() > 200
    for p, colour in ((u.arm.fk(u.q), draw.EE), (u.arm.joint_positions(u.q)[1], draw.JOINT_CORE)):
        x, y = np.round(view.screen_from_world(p)).astype(int)
        patch = frame[y - 1:y + 2, x - 1:x + 2].reshape(-1, 3)
        assert np.any(np.all(patch == colour, axis=-1)), (p, colour)
    x, y = np.round(view.screen_from_world(u.target)).astype(int)
    assert np.any(np.all(frame[y - 8:y + 9, x - 8:x + 9] == draw.TARGET, axis=-1))
    for _ in range(10):
        env.step(np.array([1.0, -1.0]))
    assert not np.array_equal(env.render(), frame)
    env.close()


def test_push_frame_shows_the_wall():
    from twolink.app import draw

    env = PushEnv(render_mode="rgb_array")
    env.reset(seed=1)
    frame = env.render()
    assert np.all(frame == draw.WALL, axis=-1).sum() > 300
    assert np.all(frame == draw.LINK1, axis=-1).sum() > 200


def test_human_mode_draws_a_window_and_returns_none():
    import pygame

    env = ReachEnv(render_mode="human", render_size=(200, 200))
    env.reset(seed=0)
    assert pygame.display.get_surface() is not None and pygame.display.get_surface().get_size() == (200, 200)
    assert env.step(np.zeros(2))[0].shape == (10,) and env.render() is None
    env.close()
    env.close()


def test_rendering_without_pygame_says_how_to_install_it(monkeypatch):
    import twolink.app

    for attr in ("envrender", "draw"):
        monkeypatch.delattr(twolink.app, attr, raising=False)
    for name in [m for m in sys.modules if m == "pygame" or m.startswith("pygame.")
                 or m in ("twolink.app.envrender", "twolink.app.draw")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pygame", None)
    env = ReachEnv(render_mode="rgb_array")
    env.reset(seed=0)
    with pytest.raises(gym.error.DependencyNotInstalled, match="pip install 'pygame-ce"):
        env.render()


def test_render_without_a_mode_warns_and_returns_none():
    env = ReachEnv()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="without a render_mode"):
        assert env.render() is None


def test_a_custom_arm_changes_the_box_and_the_physics():
    arm = Arm(0.5, 0.4, 1.0, 0.8, g=9.81, base=(0.1, -0.2))
    env = ReachEnv(arm=arm, torque_limits=(0.8, 0.6), substeps=4)
    assert np.array_equal(env.action_space.high, [0.8, 0.6])
    obs, _ = env.reset(seed=0)
    _fk_check_reach(env, obs)
    d = np.hypot(*(obs[L.RO_TX:L.RO_TY + 1] - arm.base))
    assert env.task.target_radius[0] <= d <= env.task.target_radius[1]
