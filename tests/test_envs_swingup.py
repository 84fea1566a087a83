"""twolink/AcrobotSwingUp-v0 and twolink/PendubotSwingUp-v0: API, physics, seeding, vector env, criteria.

References: Gymnasium's checker; twolink.simulate (the simulator's own loop) replaying the same torques;
twolink.realaigym.score and realaigym.evaluate (the protocol run by the simulator); the numpy reference.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

import twolink.envs  # noqa: E402, F401  (registers the environments)
from twolink import realaigym, simulate  # noqa: E402
from twolink.control.base import Controller  # noqa: E402
from twolink.envs import AcrobotSwingUpEnv, PendubotSwingUpEnv  # noqa: E402
from twolink.envs.tasks import Batch, SwingUpTask  # noqa: E402

IDS = ("twolink/AcrobotSwingUp-v0", "twolink/PendubotSwingUp-v0")
SYSTEM = {"twolink/AcrobotSwingUp-v0": "acrobot", "twolink/PendubotSwingUp-v0": "pendubot"}


class Replay(Controller):
    """Plays back the torques ``A[k]`` (k = tick), on the active joint ``a``."""

    def __init__(self, A, active, period):
        self.A, self.active, self.period = np.asarray(A, float), active, period

    def torque(self, arm, t, q, qd, f_contact, dt):
        k = min(int(round(t / self.period)), len(self.A) - 1)
        tau = np.zeros(2)
        tau[self.active] = self.A[k]
        return tau


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # (Gymnasium recommends a [-1, 1] action Box; the action here is the torque in N m, as the benchmark's)
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_and_the_start_hanging_at_rest(env_id):
    env = gym.make(env_id)
    assert env.action_space.shape == (1,)
    np.testing.assert_array_equal(env.action_space.high, [6.0])
    obs, info = env.reset(seed=3)
    assert info == {}
    np.testing.assert_array_equal(env.unwrapped.q, [-np.pi / 2, 0.0])
    np.testing.assert_array_equal(env.unwrapped.qd, [0.0, 0.0])
    np.testing.assert_allclose(obs, [0.0, 1.0, -1.0, 0.0, 0.0, 0.0], atol=1e-15)
    assert env.unwrapped.task.episode_steps == 500 and env.unwrapped.task.dt == pytest.approx(0.02)


@pytest.mark.parametrize("env_id", IDS)
def test_dynamics_equal_simulate_with_the_same_torques(env_id):
    # 3 s of random torques (some beyond the limit) against twolink.simulate replaying them at a 20 ms period.
    system = SYSTEM[env_id]
    env = gym.make(env_id)
    task = env.unwrapped.task
    rng = np.random.default_rng(1)
    A = rng.uniform(-8.0, 8.0, 150)
    env.reset(seed=0)
    qs, taus = [], []
    for a in A:
        _, _, _, _, info = env.step(np.array([a]))
        qs.append(np.r_[env.unwrapped.q, env.unwrapped.qd])
        taus.append(info["tau"])
    lim = np.clip(A, -6.0, 6.0)
    res = simulate(realaigym.arm(), Replay(lim, task.active, 0.02), q0=(-np.pi / 2, 0.0), duration=3.0, dt=0.002,
                   control_dt=0.02, torque_limits=realaigym.SYSTEMS[system], substeps=1)
    ref = np.c_[res.q, res.qd][10::10]
    np.testing.assert_allclose(np.array(qs), ref, rtol=0, atol=1e-12)
    assert np.abs(ref).max() > 3.0                    # (it moved)
    taus = np.array(taus)
    assert np.all(taus[:, 1 - task.active] == 0.0)    # the passive joint gets nothing
    np.testing.assert_array_equal(taus[:, task.active], lim)
    # every 2 ms sample of the trace is the simulator's
    trace = env.unwrapped.trace
    np.testing.assert_allclose(trace[:, :4], np.c_[res.q, res.qd], rtol=0, atol=1e-12)


@pytest.mark.parametrize("env_id", IDS)
def test_the_criteria_at_the_end_are_the_protocols(env_id):
    # twolink's best controller run through the environment at a 2 ms control period is the protocol's run:
    # info["realaigym"] is realaigym.score of the episode's trace, exactly, and realaigym.evaluate's scores
    # (the simulator's run) to 0.2 %: the two runs start hanging at rest, where round-off of 1e-36 rad
    # (numba's RK4 against numpy's) decides how the swing starts, and they part by ~1e-4 in the torques.
    system = SYSTEM[env_id]
    env = gym.make(env_id, control_steps=1)
    arm = env.unwrapped.arm
    ctrl = realaigym.best_controller(system)
    env.reset(seed=0)
    u = env.unwrapped
    ctrl.reset(arm, 0.0, u.q, u.qd)
    info, n = {}, 0
    while "realaigym" not in info:
        tau = ctrl.torque(arm, n * 0.002, u.q, u.qd, np.zeros(2), 0.002)
        _, _, _, trunc, info = env.step(np.array([tau[u.task.active]]))
        n += 1
    assert n == 5000 and trunc and info["up"]
    got = info["realaigym"]
    trace = u.trace
    assert trace.shape == (5001, 6)
    own = realaigym.score(np.arange(5001) * 0.002, realaigym.to_benchmark(trace[:, :2], trace[:, 2:4]), trace[:, 4:])
    assert own == got
    want, res = realaigym.evaluate(realaigym.best_controller(system), system)
    assert got["success"] and want["success"]
    for key, value in want.items():
        assert got[key] == pytest.approx(value, rel=2e-3, abs=0.01), key
    assert 0.0 < got["score"] < 1.0


def test_seeding_and_start_noise():
    env = gym.make("twolink/AcrobotSwingUp-v0", start_noise=0.05)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    q, qd = env.unwrapped.q, env.unwrapped.qd
    assert np.all(np.abs(q - [-np.pi / 2, 0.0]) <= 0.05) and np.all(np.abs(qd) <= 0.05) and np.any(qd != 0)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_equals_single_envs_bit_for_bit(env_id):
    # 3 environments, 25-step episodes (two autoresets), start noise, random actions: the native vector env
    # gives what the single envs give one by one, infos and end-of-episode criteria included.
    kw = dict(start_noise=0.1, episode_steps=12)
    vec = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point", **kw)
    singles = [gym.make(env_id, **kw) for _ in range(3)]
    rng = np.random.default_rng(5)
    obs, _ = vec.reset(seed=10)
    ob1 = [s.reset(seed=10 + i)[0] for i, s in enumerate(singles)]
    np.testing.assert_array_equal(obs, ob1)
    pending = [False] * 3
    ends = 0
    for _ in range(27):
        A = rng.uniform(-7, 7, (3, 1))
        obs, rew, term, trunc, infos = vec.step(A)
        for i, s in enumerate(singles):
            if pending[i]:
                o, r, tr = s.reset()[0], 0.0, False
                pending[i] = False
                assert not infos.get("_height", np.zeros(3, bool))[i]
            else:
                o, r, _, tr, info = s.step(A[i])
                assert infos["height"][i] == info["height"] and infos["up"][i] == info["up"]
                np.testing.assert_array_equal(infos["tau"][i], info["tau"])
                if tr:
                    ends += 1
                    assert infos["_realaigym"][i]
                    for key, value in info["realaigym"].items():
                        assert infos["realaigym"][key][i] == value, key
                pending[i] = tr
            np.testing.assert_array_equal(obs[i], o)
            assert rew[i] == r and trunc[i] == tr and not term[i]
    assert ends == 6


@pytest.mark.parametrize("system", ["acrobot", "pendubot"])
def test_kernels_match_the_numpy_reference(system):
    task = SwingUpTask(system, start_noise=0.2, episode_steps=30)
    fast, ref = Batch(task, 4), Batch(task, 4, fast=False)
    rng = np.random.default_rng(2)
    U = rng.random((4, task.draws))
    everyone = np.ones(4, dtype=bool)
    np.testing.assert_allclose(fast.reset(everyone, U), ref.reset(everyone, U), rtol=0, atol=1e-15)
    none = np.zeros(4, dtype=bool)
    for k in range(30):
        A = rng.uniform(-7, 7, (4, 1))
        reset = none if k != 20 else np.array([False, True, False, False])
        out_f, out_r = fast.step(A, reset, U), ref.step(A, reset, U)
        for f, r in zip(out_f, out_r):
            np.testing.assert_allclose(f, r, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.walls, ref.walls, rtol=1e-12, atol=1e-12)
    assert fast.X[4].tolist() == [30.0, 9.0, 30.0, 30.0]    # step counts (env 1 was reset at step 20)


def test_rewards_follow_their_definition():
    env = AcrobotSwingUpEnv()
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([2.5]))
    arm = env.arm
    y = arm.fk(env.q)[1] - arm.base[1]
    want = y / 0.5 - 2.5 ** 2 * 0.02 / 20.0 - float(env.qd @ env.qd) * 0.02 / 400.0
    assert r == pytest.approx(want, rel=1e-12) and info["height"] == pytest.approx(y, rel=1e-12)
    # upright at rest: above the line, the bonus
    env.set_state([np.pi / 2, 0.0], [0.0, 0.0])
    _, r, _, _, info = env.step(np.array([0.0]))
    assert info["up"] and r == pytest.approx(1.0 + info["height"] / 0.5, rel=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(system="cartpole"), "system must be one of"),
    (dict(control_steps=3), "control_steps must divide the 5000 steps"),
    (dict(control_steps=0), "control_steps"),
    (dict(torque_limit=-1.0), "torque_limit"),
    (dict(start_noise=2.0), "start_noise"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SwingUpTask(**kwargs)


def test_bad_actions():
    env = PendubotSwingUpEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan]))


def test_control_period_option_and_no_criteria():
    env = AcrobotSwingUpEnv(control_steps=25, criteria=False)
    assert env.task.episode_steps == 200 and env.task.dt == pytest.approx(0.05)
    env.reset(seed=0)
    for _ in range(200):
        _, _, _, trunc, info = env.step(np.array([0.0]))
    assert trunc and "realaigym" not in info and env._batch.walls.shape == (1, 0, 6)
