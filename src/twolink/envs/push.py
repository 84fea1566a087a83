"""``twolink/Push-v0``: press the arm's tip on a random wall with a set normal force.

Observation (float64, shape (14,)), in order: ``cos q1, cos q2, sin q1, sin q2,
qd1, qd2, foot x, foot y, normal x, normal y, tip x - foot x, tip y - foot y,
measured force, set force`` (rad/s, m, N; columns ``PO_*`` of
:mod:`twolink._kernels.layout`). The wall is the line through its foot (the
point closest to the base) with the unit normal pointing away from the base;
the measured force is the normal force the tip applies to the wall, from
twolink's contact model at the same instant. Action: joint torques (N m), a Box
with the torque limits. Reward: ``-|f - f_set| / f_max - no_contact_penalty
[f = 0] - ctrl_cost |tau|^2``. The details are in docs/gym.md.
"""

from __future__ import annotations

import numpy as np

from .._kernels import layout as L
from .core import TwolinkEnv, TwolinkVectorEnv
from .tasks import PushTask

__all__ = ["PushEnv", "PushVectorEnv"]


class PushEnv(TwolinkEnv):
    """``twolink/Push-v0`` as a single ``gymnasium.Env``.

    Parameters
    ----------
    render_mode : {None, "rgb_array", "human"}
    render_size : (int, int)
        Frame size (px).
    arm, torque_limits, dt, ctrl_cost
        As in :class:`twolink.envs.ReachEnv`.
    substeps : int, optional
        RK4 substeps per step; default from :func:`twolink.guard.choose_substeps` for twice the
        wall's contact rate (4 for the default arm and wall).
    episode_steps : int
        Steps per episode (truncation), default 100.
    distance : (float, float)
        Range of the wall's distance from the base as fractions of the reach, default (0.45, 0.8).
    force : (float, float)
        Range of the set force (N), default (0.5, 2.5).
    stiffness, damping, friction : float
        The wall's contact parameters (N/m, N s/m, -), default 1000, 10, 0.
    no_contact_penalty : float
        Reward taken off per step without contact, default 0.5.

    Notes
    -----
    ``info`` of a step holds ``"force"``, the measured normal force (N),
    ``"contact"``, whether it is > 0, and ``"tau"``, the torque applied after
    clipping (N m).
    """

    task_class = PushTask
    env_id = "twolink/Push-v0"

    @property
    def wall(self):
        """The current wall as a :class:`twolink.Wall`."""
        X = self._batch.X[:, 0]
        return self.task.wall((X[L.PX_CX], X[L.PX_CY]), (X[L.PX_NX], X[L.PX_NY]))

    @property
    def set_force(self) -> float:
        """The set normal force of the episode (N)."""
        return float(self._batch.X[L.PX_FSET, 0])

    def _info(self, value, tau):
        return {"force": value, "contact": value > 0.0, "tau": tau}

    def scene(self):
        X = self._batch.X[:, 0]
        n = np.array([X[L.PX_NX], X[L.PX_NY]])
        f = float(self._obs[L.PO_FORCE])
        w = self.wall
        return dict(super().scene(), wall=(w.a, w.b), force=f * n,
                    lines=[f"force {f:.3f} N   set {self.set_force:.3f} N"])


class PushVectorEnv(TwolinkVectorEnv):
    """``twolink/Push-v0`` as a native ``gymnasium.vector.VectorEnv`` (see :class:`TwolinkVectorEnv`).

    Takes ``num_envs`` and the parameters of :class:`PushEnv` (no rendering).
    Infos: ``"force"``, ``"contact"`` and ``"tau"``, each with its mask.
    """

    task_class = PushTask

    def _infos(self, info, tau, stepped):
        return {"force": info, "_force": stepped, "contact": (info > 0.0) & stepped, "_contact": stepped.copy(),
                "tau": tau, "_tau": stepped.copy()}
