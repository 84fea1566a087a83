"""Task 2: push on a wall with a given force, perpendicular to it."""

from __future__ import annotations

import math

import numpy as np

from .. import _model, trajectory
from .._kernels import layout as L
from .._validate import check_nonnegative, check_positive
from ..arm import UnreachableError
from ..env import Wall
from .base import Controller, KernelSpec, check_duration, check_finite_point, model_factor, per_arm

__all__ = ["WallPush"]


class WallPush(Controller):
    """Approach a wall along its normal and press on it with a regulated force.

    Phases:

    1. ``"move"``: computed torque along a joint quintic of ``tf`` seconds to
       a stand-off point ``standoff`` in front of the contact point, on the
       base's side of the wall.
    2. ``"approach"``: Cartesian control that holds the tangential position
       and moves along the normal at ``approach_speed`` until the *measured*
       normal force exceeds ``contact_threshold``. Against the wall this
       command settles at ``bn * approach_speed`` (5 N by default), so the
       threshold must stay below that force, whatever ``F`` is.
    3. ``"push"``: explicit force control along the normal,
       ``f_n = F + kf (F - f_meas) + ki int(F - f_meas) dt - bn xd_n``, with a
       spring-damper (``kt``, ``bt``) that holds the contact point along the
       wall. The integral term removes the steady-state error that a wrong
       model, friction or contact damping would leave.

    The commanded end-effector force ``f`` becomes ``tau = J^T f + G(q)``.

    Parameters
    ----------
    wall : Wall or ((x1, y1), (x2, y2))
        The controller's idea of the wall (the physical one lives in the Env).
    point : (float, float)
        Where to push (m); projected onto the segment.
    force : float
        Normal force to apply (N), > 0.
    tf : float
        Duration of the move to the stand-off point (s), > 0; larger is slower.
    standoff : float
        Distance in front of the wall where the approach starts (m), > 0.
        Shortened when that point is out of reach.
    approach_speed : float
        Normal speed of the approach (m/s), > 0.
    kf, ki : float
        Proportional (dimensionless, >= 0) and integral (1/s, >= 0) force gains.
    bn : float
        Normal damping (N s/m), > 0; it also sets the approach's pressing
        force ``bn * approach_speed``.
    kt, bt : float
        Tangential stiffness (N/m) and damping (N s/m); ``bt`` defaults to
        ``2 sqrt(kt * 1 kg)``.
    kp, kd : float
        Gains of the computed-torque move (1/s^2, 1/s).
    contact_threshold : float, optional
        Measured normal force that starts the push phase (N), below the
        approach force ``bn * approach_speed``; default ``max(0.1, 0.05 F)``,
        at most half the approach force.
    model : Arm, optional
        The controller's model of the arm.

    Raises
    ------
    UnreachableError
        At reset, if the contact point is out of the arm's reach.
    ValueError
        At reset, if the end effector starts behind the wall.
    """

    def __init__(self, wall, point, force, tf: float = 1.0, standoff: float = 0.05, approach_speed: float = 0.05,
                 kf: float = 0.0, ki: float = 20.0, bn: float = 100.0, kt: float = 2000.0, bt=None,
                 kp: float = 400.0, kd=None, contact_threshold=None, model=None):
        super().__init__(model)
        self.set_wall(wall)
        self.point = np.array(check_finite_point("point", point), dtype=float)
        if self.point.shape != (2,):
            raise ValueError(f"point must be one point (x, y), got shape {self.point.shape}")
        self.force = self._check_force(force)
        self.tf = check_duration(tf)
        self.standoff = check_positive("standoff", standoff)
        self.approach_speed = check_positive("approach_speed", approach_speed)
        self.kf = check_nonnegative("kf", kf)
        self.ki = check_nonnegative("ki", ki)
        self.bn = check_positive("bn", bn)
        self.kt = check_nonnegative("kt", kt)
        self.bt = 2.0 * math.sqrt(self.kt) if bt is None else check_nonnegative("bt", bt)
        self.kp = check_positive("kp", kp)
        self.kd = 2.0 * math.sqrt(self.kp) if kd is None else check_nonnegative("kd", kd)
        self.contact_threshold = (None if contact_threshold is None
                                  else check_positive("contact_threshold", contact_threshold))
        if self.contact_threshold is not None and self.contact_threshold >= self.approach_force:
            raise ValueError(f"contact_threshold must be below the approach's pressing force bn * approach_speed = "
                             f"{self.approach_force:g} N (or the push never starts), got {self.contact_threshold:g} N")
        self.phase = "move"
        self.integral = None

    def set_wall(self, wall):
        """Use a new wall (a Wall or a pair of points); takes effect at the next reset."""
        self.wall = Wall.coerce(wall)
        if getattr(self, "force", None) is not None:
            self._check_force(self.force)

    def set_force(self, force):
        """Change the force to apply (N), > 0, live."""
        self.force = self._check_force(force)

    def _check_force(self, force) -> float:
        """F > 0, and small enough that the wall holds it within half of its contact slab."""
        force = check_positive("force", force)
        w = self.wall
        limit = 0.5 * w.stiffness * w.thickness
        if force > limit:
            raise ValueError(f"force must be at most {limit:g} N for this wall (half its stiffness {w.stiffness:g} N/m "
                             f"times its contact depth {w.thickness:g} m), got {force:g} N, which would press the end "
                             f"effector {force / w.stiffness:.3g} m in, through the wall")
        return force

    @property
    def approach_force(self) -> float:
        """Normal force (N) at which the approach settles against the wall, ``bn * approach_speed``."""
        return self.bn * self.approach_speed

    @property
    def threshold(self) -> float:
        """Normal force that counts as contact (N): ``max(0.1, 0.05 F)``, at most half the approach force.

        The approach presses with :attr:`approach_force` at most; a threshold
        above it (5 % of any F above 100 N, by default) would never be reached.
        """
        if self.contact_threshold is not None:
            return self.contact_threshold
        return min(max(0.1, 0.05 * self.force), 0.5 * self.approach_force)

    def contact_force_bound(self) -> float:
        """Twice F plus the approach force (N): the push's command stays below it (the integral adds at most F)."""
        return 2.0 * self.force + self.approach_force

    def geometry(self, arm):
        """Contact point, inward normal and tangent for ``arm``'s base.

        Returns
        -------
        contact : ndarray, shape (2,)
            The push point projected onto the wall (m).
        normal : ndarray, shape (2,)
            Unit normal into the wall (away from the base).
        tangent : ndarray, shape (2,)
            Unit vector along the wall.
        """
        return self.wall.project(self.point), self.wall.normal(arm.base), self.wall.tangent

    def reset(self, arm, t, q, qd):
        model = self._model(arm)
        c, n, u = self.geometry(model)
        base = np.asarray(model.base)
        lo, hi = model.reach
        r = math.hypot(*(c - base))   # (no squares: a wall 1e200 m away is out of reach, not an overflow)
        tol = 1e-9 * hi
        if r > hi + tol or r < lo - tol:
            raise UnreachableError(
                f"the wall point ({c[0]:g}, {c[1]:g}) is out of reach: its distance {r:g} m from the base is "
                f"outside [|l1-l2|, l1+l2] = [{lo:g}, {hi:g}] m")
        d = self.standoff
        for _ in range(12):
            s = c - d * n
            rs = math.hypot(*(s - base))
            if lo + tol < rs < hi - tol:
                break
            d *= 0.5
        else:
            raise UnreachableError(f"no reachable stand-off point in front of the wall point ({c[0]:g}, {c[1]:g})")
        self.contact, self.normal, self.tangent = c, n, u
        self.start_point = s
        q = np.asarray(q, dtype=float)
        ee = model.fk(q)
        a = np.asarray(self.wall.a)
        along, depth = (ee - a) @ u, (ee - a) @ n
        behind = (along >= 0.0) & (along <= self.wall.length) & (depth > 0.0)
        if np.any(behind):
            raise ValueError("the end effector starts behind the wall (on the side away from the base); only the "
                             "end effector touches the wall, so start the arm on the base's side of it")
        q_goal = model.ik_near(s, q)
        self.plan = trajectory.quintic(q, q_goal, self.tf, t0=t, v0=qd)
        self.integral = np.zeros(q.shape[:-1])
        self.phase = "move"

    def torque(self, arm, t, q, qd, f_contact, dt):
        p = self._model(arm).params
        if self.phase == "move":
            if t < float(np.max(self.plan.t_end)):
                q_d, qd_d, qdd_d = self.plan.eval(t)
                return _model.inverse_dynamics(p, q, qd, qdd_d + self.kd * (qd_d - qd) + self.kp * (q_d - q))
            self.phase = "approach"
        n, u, c = self.normal, self.tangent, self.contact
        ee, v = _model.ee_state(p, q, qd)
        f_meas = np.asarray(f_contact, dtype=float) @ n
        vn, vt = v @ n, v @ u
        f_t = self.kt * ((c - ee) @ u) - self.bt * vt
        if self.phase == "approach":
            if np.all(f_meas > self.threshold):
                self.phase = "push"
                self.integral = np.zeros_like(f_meas)
            else:
                f_n = self.bn * (self.approach_speed - vn)
        if self.phase == "push":
            err = self.force - f_meas
            f_n = self.force + self.kf * err + self.ki * self.integral - self.bn * vn
            # Anti-windup: the integral may add at most the set force again.
            lim = self.force / self.ki if self.ki > 0 else 0.0
            self.integral = np.clip(self.integral + err * dt, -lim, lim)
        f = f_n[..., None] * n + f_t[..., None] * u
        return _model.jt_force(p, q, f) + np.stack(_model.gravity_terms(p, q), axis=-1)

    kernel_kind = L.WALL_PUSH

    def kernel_spec(self, batch_shape):
        if (not self._compiled(WallPush) or self.phase not in L.PHASES[L.WALL_PUSH]
                or getattr(self, "contact", None) is None or self.plan is None):
            return None
        integral = per_arm(np.asarray(self.integral, dtype=float)[..., None], batch_shape, 1)
        if integral is None:
            return None
        key = (batch_shape, self.plan, self.force, self.kf, self.ki, self.bn, self.kt, self.bt,
               self.contact_threshold, self.contact, self.normal, self.tangent, self.kp, self.kd, self.approach_speed)
        tables = self._kernel_tables(key, lambda: self._tables(batch_shape))
        if tables is None:
            return None
        C, PL = tables
        return KernelSpec(L.WALL_PUSH, C, PL, L.PHASES[L.WALL_PUSH].index(self.phase),
                          np.concatenate([integral, np.zeros_like(integral)], axis=1))

    def _tables(self, batch_shape):
        PL = trajectory.kernel_table(self.plan, batch_shape)
        if PL is None:
            return None
        # One wall and one contact point for the batch; its phase switches are global (a batch pushes when
        # every arm touches), which the compiled loops take from the constants and the sensed forces.
        row = np.empty(L.WP_SIZE)
        row[L.WP_FORCE], row[L.WP_KF], row[L.WP_KI], row[L.WP_BN] = self.force, self.kf, self.ki, self.bn
        row[L.WP_KT], row[L.WP_BT], row[L.WP_THRESHOLD] = self.kt, self.bt, self.threshold
        row[L.WP_CX:L.WP_CY + 1] = self.contact
        row[L.WP_NX:L.WP_NY + 1] = self.normal
        row[L.WP_UX:L.WP_UY + 1] = self.tangent
        row[L.WP_KP1] = row[L.WP_KP2] = self.kp
        row[L.WP_KD1] = row[L.WP_KD2] = self.kd
        row[L.WP_APPROACH_SPEED] = self.approach_speed
        row[L.WP_T_END] = float(np.max(self.plan.t_end))
        C = np.ascontiguousarray(np.broadcast_to(row, (len(PL), L.WP_SIZE)))
        return C, PL

    def kernel_update(self, phase, integral, ticked):
        super().kernel_update(phase, integral, ticked)
        # The reference keeps the integral as a numpy scalar; it starts (at zero) on entering the push.
        if integral is not None and ticked and phase == L.PUSH:
            self.integral = np.float64(integral[0])

    def rates(self, arm):
        inv_m = _model.mass_bounds(arm.params)[1]
        fac = model_factor(arm, self.model)
        return max(self.kp * fac, self.kt * inv_m), max(self.kd * fac, (self.bn + self.bt) * inv_m)

    def describe(self):
        out = {"type": "WallPush", "wall": [list(self.wall.a), list(self.wall.b)], "point": self.point.tolist(),
               "force": self.force, "kf": self.kf, "ki": self.ki, "bn": self.bn, "kt": self.kt, "bt": self.bt}
        if getattr(self, "contact", None) is not None:
            out["contact_point"] = self.contact.tolist()
            out["normal"] = self.normal.tolist()
        return out
