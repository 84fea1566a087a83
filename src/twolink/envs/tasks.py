"""The tasks behind twolink's Gymnasium environments, and the batch that steps them.

Nothing here imports Gymnasium. A task (:class:`ReachTask`, :class:`PushTask`)
holds the validated numbers of one environment kind: the arm, the torque
limits, the time step and substeps, the episode length, the reward weights
and the distributions its episodes are drawn from. It packs them for the
compiled kernels (the task's ``constants`` array, columns ``RC_*`` / ``PC_*`` of
:mod:`twolink._kernels.layout`) and gives the bounds of the observation.

A :class:`Batch` holds the state of ``B`` environments of one task and steps
them all at once: through :mod:`twolink._kernels.envs` when the compiled fast
paths are on, else through the numpy reference written here, which uses the
simulator's own physics (:func:`twolink.integrators.step`,
:func:`twolink.env.contact_force`) and :mod:`twolink._model`'s kinematics.
The single environments are batches of one.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _kernels, _model, guard
from .._kernels import layout as L
from .._validate import check_int, check_nonnegative, check_number, check_positive, check_torque_pair
from ..arm import Arm
from ..env import V_EPS, Env, Wall
from ..integrators import step as physics_step

__all__ = ["DEFAULT_ARM", "DT", "ReachTask", "PushTask", "SwingUpTask", "Task", "Batch", "speed_bound"]

#: The arm of both tasks unless one is given: two 0.3 m, 0.5 kg uniform links moving in a horizontal
#: plane (no gravity), like Gymnasium's Reacher.
DEFAULT_ARM = Arm(l1=0.3, l2=0.3, m1=0.5, m2=0.5, g=0.0)
DT = 0.02            # s per environment step, as Reacher-v5 (timestep 0.01 s, frame_skip 2)
SPEED_MARGIN = 1.5   # the observation's joint-rate bound over the energy bound (room for the integrator's error)


def _limits(torque_limits) -> tuple[float, float]:
    try:
        lim = np.asarray(torque_limits, dtype=float)
    except (TypeError, ValueError):
        lim = None
    if lim is None or lim.shape not in ((), (2,)):
        raise ValueError(f"torque_limits must be one or two numbers >= 0 (N m), got {torque_limits!r}")
    return check_torque_pair("torque_limits", np.broadcast_to(lim, (2,)))


def speed_bound(arm: Arm, torque_limits, duration: float, start_rate: float = 0.0) -> float:
    """An upper bound on ``|qd|`` (rad/s) over ``duration`` (s) from a start with ``|qd_i| <= start_rate``.

    The energy balance ``dE/dt = tau . qd - (losses)`` with ``|tau . qd| <= |tau| |qd|`` and
    ``E - V_min >= K >= lambda_min |qd|^2 / 2`` gives
    ``d sqrt(E - V_min)/dt <= |tau| / sqrt(2 lambda_min)``, so
    ``|qd| <= sqrt(2 / lambda_min) (sqrt(K_0 + V_max - V_min) + duration |tau| / sqrt(2 lambda_min))``.
    It holds for the exact dynamics, with or without walls (contacts entered only
    through their front face and friction only take energy out); ``lambda_min``
    is the smallest eigenvalue of the mass matrix over all configurations.
    """
    p = arm.params
    lam_min = 1.0 / _model.mass_bounds(p)[0]
    lam_max = p.a + 2.0 * abs(p.b) + p.d          # the trace of M bounds its largest eigenvalue
    k0 = 0.5 * lam_max * 2.0 * start_rate ** 2
    v_range = 2.0 * (abs(p.g1) + abs(p.g2))
    root = math.sqrt(k0 + v_range) + duration * math.hypot(*torque_limits) / math.sqrt(2.0 * lam_min)
    return math.sqrt(2.0 / lam_min) * root


class Task:
    """What both tasks share: the arm, torques, time step, episode length, control cost.

    Parameters
    ----------
    arm : Arm, optional
        The arm (default :data:`DEFAULT_ARM`).
    torque_limits : float or (float, float)
        Per-joint torque limits (N m), > 0; the action space is the box they span.
    dt : float
        Environment step (s), > 0.
    substeps : int
        RK4 substeps per environment step, >= 1 (each ``dt / substeps`` long).
    episode_steps : int
        Steps per episode; the episode is truncated after them.
    ctrl_cost : float
        Weight ``c`` of the control cost ``c |tau|^2`` in the reward (1/(N m)^2), >= 0.
    """

    name = ""
    x_size = 0
    obs_size = 0
    draws = 0

    def __init__(self, arm=None, torque_limits=1.0, dt=DT, substeps=2, episode_steps=50, ctrl_cost=0.1):
        if arm is None:
            arm = DEFAULT_ARM
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be a twolink.Arm, got {type(arm).__name__}")
        self.arm = arm
        self.torque_limits = _limits(torque_limits)
        self.dt = check_number("dt", dt, 0.0, 1.0, lo_open=True, hint="(s)")
        self.substeps = check_int("substeps", substeps, 1, guard.MAX_SUBSTEPS)
        self.episode_steps = check_int("episode_steps", episode_steps, 1, 10**7)
        self.ctrl_cost = check_nonnegative("ctrl_cost", ctrl_cost)

    @property
    def h(self) -> float:
        """The substep ``dt / substeps`` (s)."""
        return self.dt / self.substeps

    @property
    def duration(self) -> float:
        """Length of an episode (s)."""
        return self.episode_steps * self.dt

    @property
    def reach(self) -> float:
        """``l1 + l2`` (m)."""
        return self.arm.l1 + self.arm.l2

    def max_speed(self) -> float:
        """Bound on the joint rates in an observation (rad/s): :func:`speed_bound` times 1.5."""
        return SPEED_MARGIN * speed_bound(self.arm, self.torque_limits, self.duration, self._start_rate())

    def _start_rate(self) -> float:
        return 0.0

    #: Entries of an action: the torques of both joints (a task with a passive joint takes fewer).
    action_size = 2

    def action_bounds(self):
        """``(low, high)`` of the action (N m), each (action_size,): the torque limits."""
        lim = np.array(self.torque_limits)
        return -lim, lim

    def blank(self, n: int):
        """Zeroed state of ``n`` environments: ``(X, walls)``; walls is None for a task without walls."""
        return np.zeros((self.x_size, n)), None


class ReachTask(Task):
    """``twolink/Reach-v0``: move the tip to a target drawn at random in the workspace.

    Parameters
    ----------
    target_radius : (float, float), optional
        Range of the target's distance from the base (m); the target is uniform
        over the area of that annulus, on any bearing. Default
        ``(|l1 - l2| + 0.05 R, 0.95 R)`` with ``R = l1 + l2``.
    start_rate : float
        Start joint rates are uniform in ``[-start_rate, start_rate]`` (rad/s), >= 0.
    **common
        See :class:`Task`.
    """

    name = "reach"
    x_size = L.RX_SIZE
    obs_size = L.RO_SIZE
    draws = L.RU_SIZE

    def __init__(self, arm=None, torque_limits=1.0, dt=DT, substeps=2, episode_steps=50, ctrl_cost=0.1,
                 target_radius=None, start_rate=0.1):
        super().__init__(arm, torque_limits, dt, substeps, episode_steps, ctrl_cost)
        lo, hi = abs(self.arm.l1 - self.arm.l2), self.reach
        if target_radius is None:
            target_radius = (lo + 0.05 * hi, 0.95 * hi)
        try:
            r0, r1 = target_radius
        except (TypeError, ValueError):
            raise ValueError(f"target_radius must be (r_min, r_max) in m, got {target_radius!r}") from None
        r0 = check_number("target_radius[0]", r0, lo, hi, hint=f"(m, the arm reaches {lo:g} to {hi:g} m)")
        r1 = check_number("target_radius[1]", r1, r0, hi, hint=f"(m, from target_radius[0] to the reach {hi:g} m)")
        self.target_radius = (r0, r1)
        self.start_rate = check_nonnegative("start_rate", start_rate)
        K = np.zeros(L.RC_SIZE)
        K[L.RC_LIM1], K[L.RC_LIM2] = self.torque_limits
        K[L.RC_CTRL] = self.ctrl_cost
        K[L.RC_R_MIN], K[L.RC_R_MAX] = self.target_radius
        K[L.RC_QD0] = self.start_rate
        K[L.RC_STEPS] = self.episode_steps
        K[L.RC_SUB], K[L.RC_H] = self.substeps, self.h
        self.constants = K

    def _start_rate(self) -> float:
        return self.start_rate

    def observation_bounds(self):
        """``(low, high)`` of the observation, each (RO_SIZE,) float64."""
        bx, by = self.arm.base
        R, w = self.reach, self.max_speed()
        hi = np.empty(L.RO_SIZE)
        lo = np.empty(L.RO_SIZE)
        lo[[L.RO_COS1, L.RO_COS2, L.RO_SIN1, L.RO_SIN2]], hi[[L.RO_COS1, L.RO_COS2, L.RO_SIN1, L.RO_SIN2]] = -1, 1
        lo[[L.RO_QD1, L.RO_QD2]], hi[[L.RO_QD1, L.RO_QD2]] = -w, w
        lo[L.RO_TX], hi[L.RO_TX] = bx - R, bx + R
        lo[L.RO_TY], hi[L.RO_TY] = by - R, by + R
        lo[[L.RO_DX, L.RO_DY]], hi[[L.RO_DX, L.RO_DY]] = -2.0 * R, 2.0 * R
        return lo, hi

    # ------------------------------------------------------------ numpy reference
    def numpy_reset(self, X, walls, which, U, obs):
        """The numpy reference of :func:`twolink._kernels.envs.reach_reset`."""
        i = np.flatnonzero(which)
        if not len(i):
            return
        u = U[i]
        r0, r1 = self.target_radius
        X[L.RX_Q1, i] = -np.pi + 2.0 * np.pi * u[:, L.RU_Q1]
        X[L.RX_Q2, i] = -np.pi + 2.0 * np.pi * u[:, L.RU_Q2]
        X[L.RX_QD1, i] = self.start_rate * (2.0 * u[:, L.RU_QD1] - 1.0)
        X[L.RX_QD2, i] = self.start_rate * (2.0 * u[:, L.RU_QD2] - 1.0)
        r = np.sqrt(r0 * r0 + u[:, L.RU_R] * (r1 * r1 - r0 * r0))
        th = -np.pi + 2.0 * np.pi * u[:, L.RU_ANGLE]
        X[L.RX_TX, i] = self.arm.base[0] + r * np.cos(th)
        X[L.RX_TY, i] = self.arm.base[1] + r * np.sin(th)
        X[L.RX_STEP, i] = 0.0
        self.numpy_observe(X, i, obs)

    def numpy_observe(self, X, i, obs):
        q = np.stack([X[L.RX_Q1, i], X[L.RX_Q2, i]], axis=-1)
        tip = _model.fk(self.arm.params, q)
        target = np.stack([X[L.RX_TX, i], X[L.RX_TY, i]], axis=-1)
        d = tip - target
        obs[i, L.RO_COS1:L.RO_COS2 + 1] = np.cos(q)
        obs[i, L.RO_SIN1:L.RO_SIN2 + 1] = np.sin(q)
        obs[i, L.RO_QD1] = X[L.RX_QD1, i]
        obs[i, L.RO_QD2] = X[L.RX_QD2, i]
        obs[i, L.RO_TX:L.RO_TY + 1] = target
        obs[i, L.RO_DX:L.RO_DY + 1] = d
        return np.hypot(d[:, 0], d[:, 1])

    def numpy_step(self, X, walls, A, reset, U, obs, rew, trunc, info, tau):
        """The numpy reference of :func:`twolink._kernels.envs.reach_step` (same arguments, no status)."""
        lim = np.array(self.torque_limits)
        t = np.clip(A, -lim, lim)
        q = np.stack([X[L.RX_Q1], X[L.RX_Q2]], axis=-1)
        qd = np.stack([X[L.RX_QD1], X[L.RX_QD2]], axis=-1)
        q, qd = physics_step(self.arm, q, qd, t, self.dt, substeps=self.substeps)
        q = _wrap(q)
        X[L.RX_Q1], X[L.RX_Q2] = q[:, 0], q[:, 1]
        X[L.RX_QD1], X[L.RX_QD2] = qd[:, 0], qd[:, 1]
        X[L.RX_STEP] += 1.0
        i = np.arange(X.shape[1])
        d = self.numpy_observe(X, i, obs)
        rew[:] = -d - self.ctrl_cost * np.sum(t * t, axis=-1)
        trunc[:] = X[L.RX_STEP] >= self.episode_steps
        info[:] = d
        tau[:] = t
        self.numpy_reset(X, walls, reset, U, obs)
        rew[reset], trunc[reset], info[reset], tau[reset] = 0.0, False, 0.0, 0.0

    def kernel_step(self, k, X, walls, A, reset, U, obs, rew, trunc, info, tau):
        return k.reach_step(self.arm.packed, self.constants, X, A, reset, U, obs, rew, trunc, info, tau)

    def kernel_reset(self, k, X, walls, which, U, obs):
        k.reach_reset(self.arm.packed, self.constants, X, which, U, obs)


class PushTask(Task):
    """``twolink/Push-v0``: press the tip on a wall with a set normal force.

    Each episode starts the arm at rest in a random pose with its tip between
    ``|l1 - l2| + 0.1 R`` and ``0.8 d_min`` from the base, then draws a wall
    facing the tip (its normal within 0.6 rad of the tip's bearing) at a
    random distance beyond it, and a set force. The wall is twolink's penalty contact (:class:`twolink.Wall`): a
    spring-damper acting on the tip while it is inside the slab behind the
    segment. The segment is ``2 R`` long and centred on its foot, and the slab
    ``R`` deep (``R = l1 + l2``), so its ends and its back lie out of reach
    and the tip can only enter it through its face.

    Parameters
    ----------
    distance : (float, float)
        Range of the wall's distance from the base, as fractions of ``R``; in (0, 1).
    force : (float, float)
        Range of the set normal force (N), > 0.
    stiffness, damping, friction : float
        The wall's contact stiffness (N/m), damping (N s/m) and friction coefficient.
        The default is a soft wall (1 mm of penetration per N).
    substeps : int, optional
        RK4 substeps per step; by default :func:`twolink.guard.choose_substeps` for twice
        the wall's contact rate (see docs/gym.md for what that buys).
    no_contact_penalty : float
        Reward taken off for each step without contact, >= 0.
    **common
        See :class:`Task`; the episode is 100 steps by default.
    """

    name = "push"
    x_size = L.PX_SIZE
    obs_size = L.PO_SIZE
    draws = L.PU_SIZE

    def __init__(self, arm=None, torque_limits=1.0, dt=DT, substeps=None, episode_steps=100, ctrl_cost=0.1,
                 distance=(0.45, 0.8), force=(0.5, 2.5), stiffness=1000.0, damping=10.0, friction=0.0,
                 no_contact_penalty=0.5):
        arm = DEFAULT_ARM if arm is None else arm
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be a twolink.Arm, got {type(arm).__name__}")
        R = arm.l1 + arm.l2
        r_in = abs(arm.l1 - arm.l2) + 0.1 * R
        try:
            d0, d1 = distance
            f0, f1 = force
        except (TypeError, ValueError):
            raise ValueError(f"distance and force must be (low, high) pairs, got {distance!r} and {force!r}") from None
        lo = r_in / (0.8 * R)
        d0 = check_number("distance[0]", d0, lo, 1.0, hi_open=True,
                          hint="(fraction of the reach; the start must fit in front of the wall)")
        d1 = check_number("distance[1]", d1, d0, 1.0, hi_open=True, hint="(fraction of the reach)")
        f0 = check_positive("force[0]", f0)
        f1 = check_number("force[1]", f1, f0, math.inf, hint="(N)")
        self.distance = (d0, d1)
        self.force = (f0, f1)
        self.wall_params = dict(stiffness=check_positive("stiffness", stiffness),
                                damping=check_nonnegative("damping", damping),
                                friction=check_nonnegative("friction", friction), thickness=R)
        self.no_contact_penalty = check_nonnegative("no_contact_penalty", no_contact_penalty)
        self.r_in = r_in
        if substeps is None:
            sample = Env(walls=[self.wall((0.0, 0.0), (1.0, 0.0), 0.5 * R)])
            rate = guard.contact_rate(arm, sample, f_contact=[[2.0 * f1, 0.0]])
            substeps = guard.choose_substeps(2.0 * rate, check_number("dt", dt, 0.0, 1.0, lo_open=True))
        super().__init__(arm, torque_limits, dt, substeps, episode_steps, ctrl_cost)
        K = np.zeros(L.PC_SIZE)
        K[L.PC_LIM1], K[L.PC_LIM2] = self.torque_limits
        K[L.PC_CTRL] = self.ctrl_cost
        K[L.PC_D_MIN], K[L.PC_D_MAX] = d0 * R, d1 * R
        K[L.PC_HALF] = R
        K[L.PC_THICKNESS] = self.wall_params["thickness"]
        K[L.PC_F_MIN], K[L.PC_F_MAX] = f0, f1
        K[L.PC_STIFFNESS] = self.wall_params["stiffness"]
        K[L.PC_DAMPING] = self.wall_params["damping"]
        K[L.PC_FRICTION] = self.wall_params["friction"]
        K[L.PC_V_EPS] = V_EPS
        K[L.PC_NO_CONTACT] = self.no_contact_penalty
        K[L.PC_F_SCALE] = f1
        K[L.PC_SPREAD] = 0.6
        # The start tip's radius range [r_in, 0.8 d_min] as a range of |q2| (the larger radius, the smaller |q2|).
        (c_hi, s_hi, _), (c_lo, s_lo, _) = (_model.ik_terms(arm.l1, arm.l2, r) for r in (0.8 * d0 * R, r_in))
        K[L.PC_Q2_MIN], K[L.PC_Q2_MAX] = math.atan2(s_hi, c_hi), math.atan2(s_lo, c_lo)
        K[L.PC_STEPS] = self.episode_steps
        K[L.PC_SUB], K[L.PC_H] = self.substeps, self.h
        self.constants = K

    def wall(self, foot, normal, half=None) -> Wall:
        """The :class:`twolink.Wall` with its foot at ``foot`` and unit normal ``normal`` (away from the base)."""
        half = self.reach if half is None else half
        n = np.asarray(normal, float)
        u = np.array([-n[1], n[0]])
        c = np.asarray(foot, float)
        return Wall(tuple(c - half * u), tuple(c + half * u), **self.wall_params)

    def max_force(self) -> float:
        """Bound on the measured normal force (N): stiffness times depth plus damping times the tip's top speed."""
        w = self.wall_params
        tip_speed = self.reach * math.sqrt(2.0) * self.max_speed()
        return w["stiffness"] * w["thickness"] + w["damping"] * tip_speed

    def observation_bounds(self):
        """``(low, high)`` of the observation, each (PO_SIZE,) float64."""
        bx, by = self.arm.base
        R, w = self.reach, self.max_speed()
        lo = np.full(L.PO_SIZE, -1.0)
        hi = np.full(L.PO_SIZE, 1.0)
        lo[[L.PO_QD1, L.PO_QD2]], hi[[L.PO_QD1, L.PO_QD2]] = -w, w
        lo[L.PO_CX], hi[L.PO_CX] = bx - R, bx + R
        lo[L.PO_CY], hi[L.PO_CY] = by - R, by + R
        lo[[L.PO_DX, L.PO_DY]], hi[[L.PO_DX, L.PO_DY]] = -2.0 * R, 2.0 * R
        lo[L.PO_FORCE], hi[L.PO_FORCE] = 0.0, self.max_force()
        lo[L.PO_FSET], hi[L.PO_FSET] = self.force
        return lo, hi

    def blank(self, n: int):
        return np.zeros((self.x_size, n)), np.zeros((n, 1, L.W_SIZE))

    # ------------------------------------------------------------ numpy reference
    def envs_of(self, X, i):
        """The :class:`twolink.Env` of each environment in ``i``, from its state."""
        return [Env(walls=[self.wall((X[L.PX_CX, j], X[L.PX_CY, j]), (X[L.PX_NX, j], X[L.PX_NY, j]))]) for j in i]

    def numpy_reset(self, X, walls, which, U, obs):
        """The numpy reference of :func:`twolink._kernels.envs.push_reset`."""
        i = np.flatnonzero(which)
        if not len(i):
            return
        u = U[i]
        arm, K = self.arm, self.constants
        q1 = -np.pi + 2.0 * np.pi * u[:, L.PU_Q1]
        q2 = K[L.PC_Q2_MIN] + u[:, L.PU_Q2] * (K[L.PC_Q2_MAX] - K[L.PC_Q2_MIN])
        q2 = np.where(u[:, L.PU_ELBOW] >= 0.5, -q2, q2)
        q = np.stack([q1, q2], axis=-1)
        tip = _model.fk(arm.params, q) - np.asarray(arm.base)
        phi = np.arctan2(tip[:, 1], tip[:, 0]) + (2.0 * u[:, L.PU_OFFSET] - 1.0) * K[L.PC_SPREAD]
        n = np.stack([np.cos(phi), np.sin(phi)], axis=-1)
        dist = K[L.PC_D_MIN] + u[:, L.PU_DIST] * (K[L.PC_D_MAX] - K[L.PC_D_MIN])
        c = np.asarray(arm.base) + dist[:, None] * n
        X[L.PX_Q1, i], X[L.PX_Q2, i] = q1, q2
        X[L.PX_QD1, i] = X[L.PX_QD2, i] = 0.0
        X[L.PX_STEP, i] = 0.0
        X[L.PX_FSET, i] = self.force[0] + u[:, L.PU_FORCE] * (self.force[1] - self.force[0])
        X[L.PX_CX, i], X[L.PX_CY, i] = c[:, 0], c[:, 1]
        X[L.PX_NX, i], X[L.PX_NY, i] = n[:, 0], n[:, 1]
        for k, j in enumerate(i):
            walls[j] = Env(walls=[self.wall(c[k], n[k])]).table(arm)
        self.numpy_observe(X, i, obs)

    def numpy_observe(self, X, i, obs):
        q = np.stack([X[L.PX_Q1, i], X[L.PX_Q2, i]], axis=-1)
        qd = np.stack([X[L.PX_QD1, i], X[L.PX_QD2, i]], axis=-1)
        tip = _model.fk(self.arm.params, q)
        c = np.stack([X[L.PX_CX, i], X[L.PX_CY, i]], axis=-1)
        n = np.stack([X[L.PX_NX, i], X[L.PX_NY, i]], axis=-1)
        f = np.array([env.contact_force(self.arm, q[k], qd[k]) for k, env in enumerate(self.envs_of(X, i))])
        fn = 0.0 - np.sum(f * n, axis=-1)
        obs[i, L.PO_COS1:L.PO_COS2 + 1] = np.cos(q)
        obs[i, L.PO_SIN1:L.PO_SIN2 + 1] = np.sin(q)
        obs[i, L.PO_QD1:L.PO_QD2 + 1] = qd
        obs[i, L.PO_CX:L.PO_CY + 1] = c
        obs[i, L.PO_NX:L.PO_NY + 1] = n
        obs[i, L.PO_DX:L.PO_DY + 1] = tip - c
        obs[i, L.PO_FORCE] = fn
        obs[i, L.PO_FSET] = X[L.PX_FSET, i]
        return fn

    def numpy_step(self, X, walls, A, reset, U, obs, rew, trunc, info, tau):
        """The numpy reference of :func:`twolink._kernels.envs.push_step` (same arguments, no status)."""
        lim = np.array(self.torque_limits)
        t = np.clip(A, -lim, lim)
        i = np.arange(X.shape[1])
        for j, env in zip(i, self.envs_of(X, i)):
            q = np.array([X[L.PX_Q1, j], X[L.PX_Q2, j]])
            qd = np.array([X[L.PX_QD1, j], X[L.PX_QD2, j]])
            q, qd = physics_step(self.arm, q, qd, t[j], self.dt, env=env, substeps=self.substeps)
            q = _wrap(q)
            X[L.PX_Q1, j], X[L.PX_Q2, j], X[L.PX_QD1, j], X[L.PX_QD2, j] = q[0], q[1], qd[0], qd[1]
        X[L.PX_STEP] += 1.0
        fn = self.numpy_observe(X, i, obs)
        miss = np.where(fn <= 0.0, self.no_contact_penalty, 0.0)
        rew[:] = -np.abs(fn - X[L.PX_FSET]) / self.force[1] - miss - self.ctrl_cost * np.sum(t * t, axis=-1)
        trunc[:] = X[L.PX_STEP] >= self.episode_steps
        info[:] = fn
        tau[:] = t
        self.numpy_reset(X, walls, reset, U, obs)
        rew[reset], trunc[reset], info[reset], tau[reset] = 0.0, False, 0.0, 0.0

    def kernel_step(self, k, X, walls, A, reset, U, obs, rew, trunc, info, tau):
        return k.push_step(self.arm.packed, self.constants, X, walls, A, reset, U, obs, rew, trunc, info, tau)

    def kernel_reset(self, k, X, walls, which, U, obs):
        k.push_reset(self.arm.packed, self.constants, X, walls, which, U, obs)


class SwingUpTask(Task):
    """``twolink/AcrobotSwingUp-v0`` and ``twolink/PendubotSwingUp-v0``: the RealAIGym swing-up and balance.

    The benchmark's arm (:func:`twolink.realaigym.arm`), started hanging at
    rest, integrated with RK4 at the protocol's 2 ms step; an action is the
    torque of the active joint (joint 2 for the acrobot, joint 1 for the
    pendubot), held for ``control_steps`` of those steps (one environment
    step); the passive joint's torque is 0. An episode lasts the protocol's
    10 s.

    Parameters
    ----------
    system : {"acrobot", "pendubot"}
    arm : Arm, optional
        Default :func:`twolink.realaigym.arm`.
    control_steps : int
        2 ms RK4 steps per environment step, default 10 (a 20 ms control period); it must
        divide the 5000 steps of 10 s.
    torque_limit : float
        Torque limit of the active joint (N m), > 0; default the protocol's 6.
    start_noise : float
        Each start angle (rad) and rate (rad/s) gets a uniform offset in
        ``[-start_noise, start_noise]``, from the environment's seeded generator; default 0.
    up_bonus : float
        Reward added for each step that ends with the tip above the goal line, >= 0; default 1.
    criteria : bool
        Record every 2 ms sample of the episode and put the RealAIGym criteria in the info of
        its last step (default True; False saves ``8 * 6 * 5001`` bytes per environment).
    episode_steps : int, optional
        Steps per episode; default the 10 s of the protocol.
    """

    name = "swingup"
    x_size = L.SX_SIZE
    obs_size = L.SO_SIZE
    draws = L.SU_SIZE
    action_size = 1

    def __init__(self, system="acrobot", arm=None, control_steps=10, torque_limit=None, start_noise=0.0,
                 up_bonus=1.0, criteria=True, episode_steps=None):
        from ..realaigym import criteria as rg_criteria
        from ..realaigym import presets, protocol

        if system not in protocol.SYSTEMS:
            raise ValueError(f"system must be one of {sorted(protocol.SYSTEMS)}, got {system!r}")
        self.system = system
        self.active = 1 if protocol.SYSTEMS[system][0] == 0.0 else 0
        total = int(round(protocol.T_FINAL / protocol.DT))
        control_steps = check_int("control_steps", control_steps, 1, total)
        if total % control_steps:
            divisors = [d for d in range(1, 51) if total % d == 0]
            raise ValueError(f"control_steps must divide the {total} steps of {protocol.T_FINAL:g} s, got "
                             f"{control_steps} (e.g. {', '.join(map(str, divisors))})")
        limit = protocol.TORQUE_LIMIT if torque_limit is None else check_positive("torque_limit", torque_limit)
        limits = [0.0, 0.0]
        limits[self.active] = limit
        if episode_steps is None:
            episode_steps = total // control_steps
        super().__init__(presets.arm() if arm is None else arm, tuple(limits), control_steps * protocol.DT,
                         control_steps, episode_steps, 0.0)
        self.start_noise = check_number("start_noise", start_noise, 0.0, 0.5, hint="(rad and rad/s)")
        self.up_bonus = check_nonnegative("up_bonus", up_bonus)
        self.criteria = bool(criteria)
        self.line = protocol.HEIGHT * self.reach
        self.t_final = protocol.T_FINAL
        K = np.zeros(L.SC_SIZE)
        K[L.SC_LIM] = limit
        K[L.SC_ACTIVE] = self.active
        K[L.SC_NOISE] = self.start_noise
        K[L.SC_STEPS] = self.episode_steps
        K[L.SC_SUB], K[L.SC_H] = self.substeps, self.h
        K[L.SC_LINE] = self.line
        K[L.SC_REACH] = self.reach
        K[L.SC_BONUS] = self.up_bonus
        K[L.SC_DT] = self.dt
        norm = {c.name: c.normalisation for c in rg_criteria.CRITERIA}
        self.tau_norm, self.vel_norm = norm["tau_cost"], norm["velocity_cost"]
        K[L.SC_TAU_NORM], K[L.SC_VEL_NORM] = self.tau_norm, self.vel_norm
        self.constants = K

    @property
    def samples(self) -> int:
        """2 ms samples of an episode's trace (steps times substeps, plus the start)."""
        return self.episode_steps * self.substeps + 1

    def _start_rate(self) -> float:
        return self.start_noise

    def action_bounds(self):
        lim = np.array([self.torque_limits[self.active]])
        return -lim, lim

    def observation_bounds(self):
        """``(low, high)`` of the observation, each (SO_SIZE,) float64."""
        w = self.max_speed()
        lo, hi = np.full(L.SO_SIZE, -1.0), np.full(L.SO_SIZE, 1.0)
        lo[[L.SO_QD1, L.SO_QD2]], hi[[L.SO_QD1, L.SO_QD2]] = -w, w
        return lo, hi

    def blank(self, n: int):
        """Zeroed state and trace of ``n`` environments (the trace has no rows without ``criteria``)."""
        return np.zeros((self.x_size, n)), np.zeros((n, self.samples if self.criteria else 0, L.TR_SIZE))

    def scores(self, trace) -> dict:
        """:func:`twolink.realaigym.score` of one episode's trace (samples, TR_SIZE), in the benchmark's angles."""
        from ..realaigym import convention, criteria

        T = np.arange(trace.shape[0]) * self.h
        X = convention.to_benchmark(trace[:, L.TR_Q1:L.TR_Q2 + 1], trace[:, L.TR_QD1:L.TR_QD2 + 1])
        return criteria.score(T, X, trace[:, L.TR_TAU1:L.TR_TAU2 + 1], l1=self.arm.l1, l2=self.arm.l2,
                              t_final=self.t_final)

    # ------------------------------------------------------------ numpy reference
    def numpy_reset(self, X, trace, which, U, obs):
        """The numpy reference of :func:`twolink._kernels.envs.swingup_reset`."""
        i = np.flatnonzero(which)
        if not len(i):
            return
        u, n = U[i], self.start_noise
        X[L.SX_Q1, i] = -0.5 * np.pi + n * (2.0 * u[:, L.SU_Q1] - 1.0)
        X[L.SX_Q2, i] = n * (2.0 * u[:, L.SU_Q2] - 1.0)
        X[L.SX_QD1, i] = n * (2.0 * u[:, L.SU_QD1] - 1.0)
        X[L.SX_QD2, i] = n * (2.0 * u[:, L.SU_QD2] - 1.0)
        X[L.SX_STEP, i] = 0.0
        if trace.shape[1]:
            trace[i, 0, :4] = X[:4, i].T
            trace[i, 0, 4:] = 0.0
        self.numpy_observe(X, i, obs)

    def numpy_observe(self, X, i, obs):
        q = np.stack([X[L.SX_Q1, i], X[L.SX_Q2, i]], axis=-1)
        tip = _model.fk(self.arm.params, q)
        obs[i, L.SO_COS1:L.SO_COS2 + 1] = np.cos(q)
        obs[i, L.SO_SIN1:L.SO_SIN2 + 1] = np.sin(q)
        obs[i, L.SO_QD1] = X[L.SX_QD1, i]
        obs[i, L.SO_QD2] = X[L.SX_QD2, i]
        return tip[:, 1] - self.arm.base[1]

    def numpy_step(self, X, trace, A, reset, U, obs, rew, trunc, info, tau):
        """The numpy reference of :func:`twolink._kernels.envs.swingup_step` (same arguments, no status)."""
        lim = self.torque_limits[self.active]
        t = np.zeros((X.shape[1], 2))
        t[:, self.active] = np.clip(A[:, 0], -lim, lim)
        q = np.stack([X[L.SX_Q1], X[L.SX_Q2]], axis=-1)
        qd = np.stack([X[L.SX_QD1], X[L.SX_QD2]], axis=-1)
        live = np.flatnonzero(~reset)
        for s in range(self.substeps):
            q, qd = physics_step(self.arm, q, qd, t, self.h)
            if trace.shape[1]:
                k = X[L.SX_STEP, live].astype(int) * self.substeps + s
                j, k = live[k + 1 < trace.shape[1]], k[k + 1 < trace.shape[1]]
                trace[j, k, 4:] = t[j]
                trace[j, k + 1, :2], trace[j, k + 1, 2:4], trace[j, k + 1, 4:] = q[j], qd[j], t[j]
        X[L.SX_Q1], X[L.SX_Q2] = q[:, 0], q[:, 1]
        X[L.SX_QD1], X[L.SX_QD2] = qd[:, 0], qd[:, 1]
        X[L.SX_STEP] += 1.0
        y = self.numpy_observe(X, np.arange(X.shape[1]), obs)
        u = t.sum(axis=1)
        rew[:] = (y / self.reach - self.dt / self.tau_norm * u * u - self.dt / self.vel_norm * np.sum(qd * qd, axis=1)
                  + np.where(y > self.line, self.up_bonus, 0.0))
        trunc[:] = X[L.SX_STEP] >= self.episode_steps
        info[:] = y
        tau[:] = t
        self.numpy_reset(X, trace, reset, U, obs)
        rew[reset], trunc[reset], info[reset], tau[reset] = 0.0, False, 0.0, 0.0

    def kernel_step(self, k, X, trace, A, reset, U, obs, rew, trunc, info, tau):
        return k.swingup_step(self.arm.packed, self.constants, X, trace, A, reset, U, obs, rew, trunc, info, tau)

    def kernel_reset(self, k, X, trace, which, U, obs):
        k.swingup_reset(self.arm.packed, self.constants, X, trace, which, U, obs)


def _wrap(q):
    """Angles in ``[-pi, pi)``; the kernels' ``wrap`` (exact for angles already there)."""
    return q - 2.0 * np.pi * np.floor((q + np.pi) / (2.0 * np.pi))


class Batch:
    """The state of ``n`` environments of one task, stepped together.

    Parameters
    ----------
    task : ReachTask or PushTask
    n : int
        Number of environments, >= 1.
    fast : bool, optional
        Use the compiled kernels (default: whenever they are available); False
        runs the numpy reference.

    Attributes
    ----------
    X : ndarray, shape (task.x_size, n)
        The state, one column per environment (rows named in :mod:`twolink._kernels.layout`).
    walls : ndarray, shape (n, 1, W_SIZE), or (n, samples, TR_SIZE), or None
        Each environment's wall as the contact model's table row (push task), or the episode's
        trace of 2 ms samples (swing-up task: the criteria are computed from it).
    """

    def __init__(self, task: Task, n: int, fast: bool | None = None):
        self.task = task
        self.n = check_int("num_envs", n, 1)
        self.X, self.walls = task.blank(self.n)
        k = _kernels.load("envs") if fast is not False else None
        if fast and k is None:
            raise ValueError("fast=True needs the compiled kernels (numba, and TWOLINK_JIT not 0)")
        self.kernels = k

    # The kernels are a module: a pickle or a deep copy (vector-env wrappers, multiprocessing, a saved
    # episode) carries whether they were in use and loads them again on the other side.
    def __getstate__(self):
        state = self.__dict__.copy()
        state["kernels"] = self.kernels is not None
        return state

    def __setstate__(self, state):
        state = dict(state)
        fast = state.pop("kernels")
        self.__dict__.update(state)
        self.kernels = _kernels.load("envs") if fast else None

    def reset(self, which, U) -> np.ndarray:
        """Reset the environments where ``which`` (n,) is True from their draws ``U`` (n, task.draws).

        Returns the observations (n, obs_size); rows of other environments are zero.
        """
        obs = np.zeros((self.n, self.task.obs_size))
        if self.kernels is not None:
            self.task.kernel_reset(self.kernels, self.X, self.walls, which, U, obs)
        else:
            self.task.numpy_reset(self.X, self.walls, which, U, obs)
        return obs

    def set_state(self, q, qd) -> np.ndarray:
        """Put every environment in the state ``(q, qd)``, each (n, 2) (rad, rad/s); returns its observation.

        The episode (target or wall, set force, step count) is kept. The observation is the numpy
        reference's (it equals the kernels' to rounding, ~1e-16).
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        for name, v in (("q", q), ("qd", qd)):
            if v.shape != (self.n, 2):
                raise ValueError(f"{name} must have shape ({self.n}, 2), got {v.shape}")
            if not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite (rad, rad/s), got {v.tolist()}")
        self.X[L.RX_Q1:L.RX_Q2 + 1] = _wrap(q).T
        self.X[L.RX_QD1:L.RX_QD2 + 1] = qd.T
        obs = np.zeros((self.n, self.task.obs_size))
        self.task.numpy_observe(self.X, np.arange(self.n), obs)
        return obs

    def step(self, A, reset, U):
        """Step every environment by ``A`` (n, task.action_size) (N m, finite), resetting those in ``reset`` instead.

        Returns
        -------
        obs : (n, obs_size), rew : (n,), trunc : (n,) bool, info : (n,), tau : (n, 2)
            ``info`` is the tip's distance to the target (reach), the measured normal force (push) or
            the tip's height above the shoulder (swing-up).

        Raises
        ------
        ValueError
            If an action is not finite (the state is left unchanged).
        """
        n = self.n
        obs = np.empty((n, self.task.obs_size))
        rew = np.empty(n)
        trunc = np.empty(n, dtype=np.bool_)
        info = np.empty(n)
        tau = np.empty((n, 2))
        if self.kernels is not None:
            bad = self.task.kernel_step(self.kernels, self.X, self.walls, A, reset, U, obs, rew, trunc, info, tau)
        else:
            ok = np.isfinite(A).all(axis=1)
            bad = -1 if ok.all() else int(np.argmin(ok))
            if bad < 0:
                self.task.numpy_step(self.X, self.walls, A, reset, U, obs, rew, trunc, info, tau)
        if bad >= 0:
            raise ValueError(f"action must be finite torques (N m), got {A[bad].tolist()}"
                             + (f" for environment {bad}" if n > 1 else ""))
        return obs, rew, trunc, info, tau
