"""What the single and the vector environments of every task share.

:class:`TwolinkEnv` is a ``gymnasium.Env`` over a :class:`~twolink.envs.tasks.Batch`
of one environment; :class:`TwolinkVectorEnv` is a ``gymnasium.vector.VectorEnv``
over a batch of ``num_envs``, stepped in one compiled call. Both draw each
episode's randomness the same way (the task's ``draws`` uniform numbers from
the environment's own generator at each reset), so that the vector
environment gives the numbers of its environments run one by one.
"""

from __future__ import annotations

import numpy as np
from gymnasium import Env, error, logger, spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._kernels import layout as L
from .tasks import Batch

__all__ = ["TwolinkEnv", "TwolinkVectorEnv", "POOL"]

POOL = 64   # episodes' worth of draws a vector environment takes from each generator at once


def _action_array(action, shape) -> np.ndarray:
    """``action`` as a C-contiguous float64 array of ``shape``, or a ValueError naming what was given.

    Only real numbers are torques: complex values (numpy would drop the imaginary part), booleans,
    strings, ``None`` and other objects are refused by their type, and so is a wrong shape (a scalar
    is shape ``()``, not ``(1,)``).
    """
    if type(action) is np.ndarray and action.dtype == np.float64 and action.shape == shape and \
            action.flags.c_contiguous:
        return action   # the common case, at the cost of four attribute reads
    what = f"action must be an array of torques (N m) of shape {shape}"
    if action is None:
        raise ValueError(f"{what}, got None")
    try:
        a = np.asarray(action)
    except Exception as exc:   # an object whose __array__ or __len__ raises
        raise ValueError(f"{what}, got a {type(action).__name__} that numpy cannot convert ({exc})") from None
    if a.dtype.kind not in "iuf":
        kinds = {"c": "complex", "b": "boolean", "U": "string", "S": "bytes", "O": "object", "M": "datetime",
                 "m": "timedelta", "V": "structured"}
        raise ValueError(f"{what} with real entries, got {kinds.get(a.dtype.kind, a.dtype.name)} values "
                         f"({type(action).__name__} of dtype {a.dtype})")
    if a.shape != shape:
        raise ValueError(f"{what}, got shape {a.shape}")
    return np.ascontiguousarray(a, dtype=np.float64)   # one compiled signature for every caller


class TwolinkEnv(Env):
    """Base of the single environments; a subclass sets ``task_class`` and its info.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}
        ``"rgb_array"``: :meth:`render` returns an (H, W, 3) uint8 frame;
        ``"human"``: a window, redrawn at each reset and step.
    render_size : (int, int)
        Frame size (px), width and height.
    **task_kwargs
        The task's parameters (see the task class).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    task_class = None
    env_id = ""

    def __init__(self, render_mode=None, render_size=(480, 480), **task_kwargs):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, "
                             f"got {render_mode!r}")
        self.task = self.task_class(**task_kwargs)
        self.render_mode = render_mode
        self.render_size = _render_size(render_size)
        self.metadata = dict(self.metadata, render_fps=1.0 / self.task.dt)
        lo, hi = self.task.observation_bounds()
        self.observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self.action_space = spaces.Box(*self.task.action_bounds(), dtype=np.float64)
        self._batch = Batch(self.task, 1)
        self._all = np.ones(1, dtype=np.bool_)
        self._none = np.zeros(1, dtype=np.bool_)
        self._no_draws = np.zeros((1, self.task.draws))
        self._tau = np.zeros(2)
        self._obs = None
        self._renderer = None

    # ----------------------------------------------------------------- state
    @property
    def arm(self):
        """The :class:`twolink.Arm` being simulated."""
        return self.task.arm

    @property
    def q(self) -> np.ndarray:
        """Joint angles now (rad), in [-pi, pi); a copy."""
        return self._batch.X[L.RX_Q1:L.RX_Q2 + 1, 0].copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint rates now (rad/s); a copy."""
        return self._batch.X[L.RX_QD1:L.RX_QD2 + 1, 0].copy()

    @property
    def steps(self) -> int:
        """Steps taken in the current episode."""
        return int(self._batch.X[L.RX_STEP, 0])

    def set_state(self, q, qd) -> np.ndarray:
        """Move the arm to joint angles ``q`` (rad) and rates ``qd`` (rad/s), each (2,), keeping the episode.

        For experiments (energy drift, a chosen start); returns the observation of the new state.
        Angles are wrapped into [-pi, pi).
        """
        if self._obs is None:
            raise error.ResetNeeded("call reset() before set_state()")
        obs = self._batch.set_state(np.reshape(_state_array(q, "q"), (1, 2)), np.reshape(_state_array(qd, "qd"),
                                                                                            (1, 2)))[0]
        self._obs = obs
        return obs

    # ------------------------------------------------------------------- API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``seed`` seeds the environment's generator (Gymnasium's convention).

        ``options`` is accepted for the API and must be None or empty.
        """
        super().reset(seed=seed)
        if options:
            raise ValueError(f"options must be None or empty (this environment takes none), got {options!r}")
        u = self.np_random.random(self.task.draws)
        obs = self._batch.reset(self._all, u[None, :])[0]
        self._obs = obs
        self._tau = np.zeros(2)
        if self.render_mode == "human":
            self.render()
        return obs, {}

    def step(self, action):
        """Apply the torques ``action`` (N m, shape (2,), or (1,) for a task with a passive joint) for ``task.dt``.

        Each component is clipped to its torque limit, as ``np.clip(action,
        action_space.low, action_space.high)`` (Gymnasium's ``ClipAction``); the
        torque applied is ``info["tau"]``.

        Raises
        ------
        ValueError
            If the action does not have the action space's shape or is not finite.
        """
        if self._obs is None:
            raise error.ResetNeeded("call reset() before step()")
        a = _action_array(action, self.action_space.shape)
        obs, rew, trunc, info, tau = self._batch.step(a[None, :], self._none, self._no_draws)
        self._obs = obs[0]
        self._tau = tau[0]
        if self.render_mode == "human":
            self.render()
        return obs[0], float(rew[0]), False, bool(trunc[0]), self._info(float(info[0]), tau[0])

    def _info(self, value: float, tau) -> dict:
        raise NotImplementedError

    def render(self):
        """The frame (``"rgb_array"``), or draw the window (``"human"``; returns None)."""
        if self.render_mode is None:
            logger.warn("render() was called without a render_mode; pass render_mode='rgb_array' or 'human' "
                        f"to gymnasium.make({self.env_id!r}, ...)")
            return None
        if self._obs is None:
            raise error.ResetNeeded("call reset() before render()")
        if self._renderer is None:
            try:
                from ..app import envrender
            except ImportError as exc:   # pygame-ce missing
                raise error.DependencyNotInstalled("rendering needs pygame-ce: pip install 'pygame-ce>=2.4'") from exc
            self._renderer = envrender.EnvRenderer(self.render_mode, self.render_size, self.metadata["render_fps"],
                                                   title=self.env_id)
        return self._renderer.draw(self.scene())

    def scene(self) -> dict:
        """What a picture of the environment shows now, in world units (for the renderer)."""
        return dict(title=self.env_id, arm=self.arm, q=self.q, qd=self.qd, tau=self._tau,
                    t=self.steps * self.task.dt)

    def __getstate__(self):
        # A window or an off-screen surface does not travel: the copy opens its own at its first render().
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _state_array(v, name, shape=(2,)) -> np.ndarray:
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of shape {shape}, got {v!r}") from None
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    return a


def _render_size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"render_size must be (width, height) in px, got {size!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ValueError(f"render_size must be (width, height) with each in [16, 8192] px, got {size!r}")
    return w, h


class TwolinkVectorEnv(VectorEnv):
    """Base of the native vector environments: ``num_envs`` environments stepped in one compiled call.

    Autoreset follows Gymnasium's ``AutoresetMode.NEXT_STEP`` (the default of
    Gymnasium 1.x, in ``metadata["autoreset_mode"]``): the step after an
    environment's episode ends resets it, ignoring its action, and returns its
    first observation with reward 0 and ``terminated = truncated = False``.

    Seeding follows ``gymnasium.vector.SyncVectorEnv``: ``reset(seed=s)`` seeds
    environment ``i`` with ``s + i`` (a list seeds each), ``reset()`` without a
    seed carries on with each environment's generator. So the vector
    environment returns the observations, rewards, flags and infos of
    ``SyncVectorEnv`` over the single environments, to the bit.

    Parameters
    ----------
    num_envs : int
        Number of environments, >= 1.
    max_episode_steps : int, optional
        Passed by ``gymnasium.make_vec`` from the registration; the episode
        lasts ``min(episode_steps, max_episode_steps)`` steps, as a
        ``TimeLimit`` on the single environment would make it.
    render_mode : None
        The vector environments do not render; anything else is refused.
    **task_kwargs
        The task's parameters (see the task class).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    task_class = None
    info_keys = ()

    def __init__(self, num_envs: int, max_episode_steps: int | None = None, render_mode=None, **task_kwargs):
        if render_mode is not None:
            raise ValueError(f"render_mode must be None: the vector environments do not render (got {render_mode!r}); "
                             "render a single environment instead")
        if max_episode_steps is not None:
            task = self.task_class(**task_kwargs)
            task_kwargs["episode_steps"] = min(task.episode_steps, int(max_episode_steps))
        self.task = self.task_class(**task_kwargs)
        self._batch = Batch(self.task, num_envs)
        self.num_envs = self._batch.n
        self.metadata = dict(self.metadata, render_fps=1.0 / self.task.dt)
        lo, hi = self.task.observation_bounds()
        self.single_observation_space = spaces.Box(lo, hi, dtype=np.float64)
        self.single_action_space = spaces.Box(*self.task.action_bounds(), dtype=np.float64)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        n = self.num_envs
        self._gens = None
        self._pool = np.empty((n, POOL, self.task.draws))
        self._used = np.full(n, POOL, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=np.bool_)
        self._no_draws = np.zeros((n, self.task.draws))
        self._started = False

    @property
    def arm(self):
        """The :class:`twolink.Arm` being simulated."""
        return self.task.arm

    @property
    def q(self) -> np.ndarray:
        """Joint angles of every environment (rad), (num_envs, 2); a copy."""
        return self._batch.X[L.RX_Q1:L.RX_Q2 + 1].T.copy()

    @property
    def qd(self) -> np.ndarray:
        """Joint rates of every environment (rad/s), (num_envs, 2); a copy."""
        return self._batch.X[L.RX_QD1:L.RX_QD2 + 1].T.copy()

    def set_state(self, q, qd) -> np.ndarray:
        """Move every arm to ``q`` (rad) and ``qd`` (rad/s), each (num_envs, 2), keeping the episodes.

        Returns the observations of the new states (see :meth:`TwolinkEnv.set_state`).
        """
        if not self._started:
            raise error.ResetNeeded("call reset() before set_state()")
        shape = (self.num_envs, 2)
        return self._batch.set_state(_state_array(q, "q", shape), _state_array(qd, "qd", shape))

    def _seed(self, seed) -> None:
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be None, an int or a list of num_envs = {n} seeds, got {len(seeds)}")
        self._gens = [seeding.np_random(s)[0] for s in seeds]
        self._used[:] = POOL

    def _draws(self, which) -> np.ndarray:
        """The next draws of the environments in ``which`` (others zero), without using them up."""
        idx = np.flatnonzero(which)
        empty = idx[self._used[idx] >= POOL]
        for i in empty.tolist():
            self._pool[i] = self._gens[i].random((POOL, self.task.draws))
            self._used[i] = 0
        U = self._no_draws.copy() if len(idx) < self.num_envs else np.empty_like(self._no_draws)
        U[idx] = self._pool[idx, self._used[idx]]
        return U

    def reset(self, *, seed=None, options: dict | None = None):
        """Reset every environment; see the class docstring for ``seed``. ``options`` must be None or empty."""
        super().reset(seed=seed if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) else None)
        if options:
            raise ValueError(f"options must be None or empty (this environment takes none), got {options!r}")
        if seed is not None or self._gens is None:
            self._seed(seed)
        which = np.ones(self.num_envs, dtype=np.bool_)
        obs = self._batch.reset(which, self._draws(which))
        self._used += 1
        self._autoreset[:] = False
        self._started = True
        return obs, {}

    def step(self, actions):
        """Step every environment by its torques ``actions[i]`` (N m), shape (num_envs, task.action_size).

        Actions are clipped to the torque limits as in the single environment;
        an environment being autoreset ignores its action (it must still be finite).

        Raises
        ------
        ValueError
            If ``actions`` has the wrong shape or an entry is not finite (nothing is stepped then).
        """
        if not self._started:
            raise error.ResetNeeded("call reset() before step()")
        A = _action_array(actions, (self.num_envs, self.task.action_size))
        reset = self._autoreset
        any_reset = bool(reset.any())
        U = self._draws(reset) if any_reset else self._no_draws
        obs, rew, trunc, info, tau = self._batch.step(A, reset, U)
        if any_reset:
            self._used[reset] += 1
        terminated = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset = trunc | terminated
        stepped = ~reset
        infos = {} if not stepped.any() else self._infos(info, tau, stepped)
        return obs, rew, terminated, trunc, infos

    def _infos(self, info, tau, stepped) -> dict:
        raise NotImplementedError
