"""``twolink/Reach-v0``: move the arm's tip to a random target (single and vector environments).

Observation (float64, shape (10,)), in order: ``cos q1, cos q2, sin q1, sin q2,
qd1, qd2, target x, target y, tip x - target x, tip y - target y`` (rad/s, m;
columns ``RO_*`` of :mod:`twolink._kernels.layout`), all at the same instant,
after the step. Action: the joint torques (N m), a Box with the torque limits.
Reward: ``-|tip - target| - ctrl_cost |tau|^2`` with the applied torque. The
details and the measured numbers are in docs/gym.md.
"""

from __future__ import annotations

import numpy as np

from .._kernels import layout as L
from .core import TwolinkEnv, TwolinkVectorEnv
from .tasks import ReachTask

__all__ = ["ReachEnv", "ReachVectorEnv"]


class ReachEnv(TwolinkEnv):
    """``twolink/Reach-v0`` as a single ``gymnasium.Env``.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}
    render_size : (int, int)
        Frame size (px).
    arm : Arm, optional
        Default :data:`twolink.envs.tasks.DEFAULT_ARM` (0.3 m, 0.5 kg links, no gravity).
    torque_limits : float or (float, float)
        Per-joint torque limits (N m), default 1. A zero limit makes that joint
        passive: its action is a zero-width interval (Gymnasium's ``check_env``
        warns that its bounds are equal, and passes).
    dt : float
        Environment step (s), default 0.02.
    substeps : int
        RK4 substeps per step, default 2 (10 ms each).
    episode_steps : int
        Steps per episode (truncation), default 50.
    ctrl_cost : float
        Weight of ``|tau|^2`` in the reward (1/(N m)^2), default 0.1.
    target_radius : (float, float), optional
        Range of the target's distance from the base (m).
    start_rate : float
        Start joint rates uniform in ``[-start_rate, start_rate]`` (rad/s), default 0.1.

    Notes
    -----
    ``info`` of a step holds ``"distance"``, the tip's distance to the target
    (m), and ``"tau"``, the torque applied after clipping (N m).
    """

    task_class = ReachTask
    env_id = "twolink/Reach-v0"

    @property
    def target(self) -> np.ndarray:
        """The target (m), shape (2,); a copy."""
        return self._batch.X[L.RX_TX:L.RX_TY + 1, 0].copy()

    def _info(self, value, tau):
        return {"distance": value, "tau": tau}

    def scene(self):
        return dict(super().scene(), target=self.target,
                    lines=[f"distance {float(np.hypot(*self._obs[L.RO_DX:L.RO_DY + 1])):.3f} m"])


class ReachVectorEnv(TwolinkVectorEnv):
    """``twolink/Reach-v0`` as a native ``gymnasium.vector.VectorEnv`` (see :class:`TwolinkVectorEnv`).

    Takes ``num_envs`` and the parameters of :class:`ReachEnv` (no rendering).
    Infos: ``"distance"`` and ``"tau"``, each with its ``"_distance"``/``"_tau"``
    mask (False for the environments being reset), as ``SyncVectorEnv`` batches them.
    """

    task_class = ReachTask

    @property
    def target(self) -> np.ndarray:
        """The targets (m), (num_envs, 2); a copy."""
        return self._batch.X[L.RX_TX:L.RX_TY + 1].T.copy()

    def _infos(self, info, tau, stepped):
        return {"distance": info, "_distance": stepped, "tau": tau, "_tau": stepped.copy()}
