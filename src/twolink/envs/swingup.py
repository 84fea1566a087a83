"""``twolink/AcrobotSwingUp-v0`` and ``twolink/PendubotSwingUp-v0``: the RealAIGym swing-up and balance.

The benchmark's double pendulum (:func:`twolink.realaigym.arm`) with one motor:
the acrobot drives joint 2, the pendubot joint 1, the other joint is passive.
It starts hanging at rest (optionally with a small seeded offset) and the
episode lasts the protocol's 10 s. The physics is the protocol's: RK4 at 2 ms;
an environment step holds the action for ``control_steps`` of them (10 by
default: a 20 ms control period, 500 steps an episode).

Observation (float64, shape (6,)): ``cos q1, cos q2, sin q1, sin q2, qd1, qd2``
in twolink's angles (q1 from world +x, so hanging is q1 = -pi/2, upright
q1 = pi/2; columns ``SO_*`` of :mod:`twolink._kernels.layout`). Action: the
active joint's torque (N m), shape (1,), within +-6 N m. Reward of a step, at its
end: ``y / (l1 + l2) + up_bonus [y > 0.9 (l1 + l2)] - tau^2 dt / 20 - |qd|^2 dt / 400``
with ``y`` the tip's height above the shoulder and ``dt`` the control period:
the height shaped by the RealAI Score's torque and velocity costs with their
normalisations. ``info["height"]`` is ``y`` (m), ``info["up"]`` whether it is
above the line and ``info["tau"]`` both joints' torques (N m); the last step of
an episode adds ``info["realaigym"]``, :func:`twolink.realaigym.score` of the
episode's 2 ms trajectory. docs/gym.md has the details.
"""

from __future__ import annotations

import numpy as np

from .core import TwolinkEnv, TwolinkVectorEnv
from .tasks import SwingUpTask

__all__ = ["AcrobotSwingUpEnv", "PendubotSwingUpEnv", "AcrobotSwingUpVectorEnv", "PendubotSwingUpVectorEnv"]


class _SwingUpEnv(TwolinkEnv):
    """The single swing-up environment of one system (a subclass names it)."""

    system = ""
    task_class = SwingUpTask

    def __init__(self, render_mode=None, render_size=(480, 480), **task_kwargs):
        super().__init__(render_mode, render_size, system=self.system, **task_kwargs)

    def _info(self, value, tau):
        return {"height": value, "up": value > self.task.line, "tau": tau}

    def step(self, action):
        """Apply the active joint's torque ``action`` (N m, shape (1,)) for one control period.

        As :meth:`TwolinkEnv.step`; the last step of an episode has the RealAIGym criteria of
        the episode in ``info["realaigym"]`` (with ``criteria=True``, the default).
        """
        obs, rew, term, trunc, info = super().step(action)
        if trunc and self.task.criteria:
            info["realaigym"] = self.task.scores(self._batch.walls[0])
        return obs, rew, term, trunc, info

    @property
    def trace(self) -> np.ndarray:
        """The episode's 2 ms samples so far (twolink's angles): ``(k, 6)`` rows of q, qd, tau; a copy."""
        n = self.steps * self.task.substeps + 1
        return self._batch.walls[0, :n].copy()

    def scene(self):
        y = float(self.arm.fk(self.q)[1] - self.arm.base[1])
        return dict(super().scene(), passive=1 - self.task.active, line_y=self.arm.base[1] + self.task.line,
                    lines=[f"{self.system}: tip {y:.3f} m above the shoulder, line {self.task.line:.3f} m"])


class _SwingUpVectorEnv(TwolinkVectorEnv):
    """The native vector swing-up environment of one system (a subclass names it)."""

    system = ""
    task_class = SwingUpTask

    def __init__(self, num_envs: int, max_episode_steps: int | None = None, render_mode=None, **task_kwargs):
        super().__init__(num_envs, max_episode_steps, render_mode, system=self.system, **task_kwargs)

    def _infos(self, info, tau, stepped):
        return {"height": info, "_height": stepped, "up": (info > self.task.line) & stepped, "_up": stepped.copy(),
                "tau": tau, "_tau": stepped.copy()}

    def step(self, actions):
        """As :meth:`TwolinkVectorEnv.step`; the environments whose episode ended have their RealAIGym criteria
        in ``infos["realaigym"]`` (a dict of arrays, each with its ``_`` mask; ``infos["_realaigym"]`` marks them)."""
        obs, rew, term, trunc, infos = super().step(actions)
        done = np.flatnonzero(trunc)
        if len(done) and self.task.criteria:
            rows = {int(i): self.task.scores(self._batch.walls[i]) for i in done}
            keys = next(iter(rows.values())).keys()
            mask = np.zeros(self.num_envs, dtype=np.bool_)
            mask[done] = True
            out = {}
            for key in keys:
                dtype = np.bool_ if key == "success" else np.float64
                col = np.zeros(self.num_envs, dtype=dtype)
                for i, row in rows.items():
                    col[i] = row[key]
                out[key], out["_" + key] = col, mask.copy()
            infos["realaigym"], infos["_realaigym"] = out, mask
        return obs, rew, term, trunc, infos


class AcrobotSwingUpEnv(_SwingUpEnv):
    """``twolink/AcrobotSwingUp-v0``: the acrobot (joint 1 passive), a single ``gymnasium.Env``.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}
    render_size : (int, int)
        Frame size (px).
    arm, control_steps, torque_limit, start_noise, up_bonus, criteria, episode_steps
        As :class:`twolink.envs.tasks.SwingUpTask`.
    """

    system = "acrobot"
    env_id = "twolink/AcrobotSwingUp-v0"


class PendubotSwingUpEnv(_SwingUpEnv):
    """``twolink/PendubotSwingUp-v0``: the pendubot (joint 2 passive); parameters as :class:`AcrobotSwingUpEnv`."""

    system = "pendubot"
    env_id = "twolink/PendubotSwingUp-v0"


class AcrobotSwingUpVectorEnv(_SwingUpVectorEnv):
    """``twolink/AcrobotSwingUp-v0`` as a native ``gymnasium.vector.VectorEnv`` (no rendering)."""

    system = "acrobot"


class PendubotSwingUpVectorEnv(_SwingUpVectorEnv):
    """``twolink/PendubotSwingUp-v0`` as a native ``gymnasium.vector.VectorEnv`` (no rendering)."""

    system = "pendubot"
