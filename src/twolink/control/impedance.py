"""Task 3: a virtual spring and damper at the end effector (impedance control)."""

from __future__ import annotations

import numpy as np

from .. import _model, trajectory
from .._kernels import layout as L
from .._validate import check_nonnegative
from .base import (
    Controller,
    KernelSpec,
    check_cartesian_gain,
    check_duration,
    check_finite_point,
    check_gain,
    goal_from_target,
    per_arm,
    spectral_norm,
)

__all__ = ["Impedance", "effective_mass"]


def effective_mass(arm, q):
    """The end effector's effective (operational-space) inertia and its principal axes.

    ``Lambda(q) = (J M^-1 J^T)^-1``; computed from ``W = J M^-1 J^T`` with a
    linear solve (no inverse).

    Parameters
    ----------
    arm : Arm
    q : array_like, shape (..., 2)
        Joint angles (rad).

    Returns
    -------
    masses : ndarray, shape (..., 2)
        Eigenvalues of Lambda, ascending (kg); ``inf`` along a singular
        direction.
    directions : ndarray, shape (..., 2, 2)
        ``directions[..., :, i]`` is the unit world direction of ``masses[..., i]``.
    """
    q = np.asarray(q, dtype=float)
    W = _model.inverse_mass_cartesian(arm.params, q)
    w, V = np.linalg.eigh(W)  # ascending w -> descending mass
    with np.errstate(divide="ignore"):
        m = np.where(w > 0, 1.0 / np.where(w > 0, w, 1.0), np.inf)
    return m[..., ::-1], V[..., :, ::-1]


class Impedance(Controller):
    """``tau = J^T (K (x_rest - x) - B xd) + G(q)``: the end effector on a virtual spring.

    Three phases, switched live:

    * ``"spring"`` (default): the law above; released from anywhere, the arm
      springs back to ``rest``.
    * ``"move"`` (*location mode*): :meth:`move_to` first drives the arm to
      a point with computed torque along a quintic of ``tf`` seconds (as in
      Task 1 with dynamics), holds it ``hold`` seconds, then releases it
      into the spring phase on its own.
    * ``"drag"`` (*drag mode*): :meth:`drag` couples the end effector to a
      moving point through a stiff spring-damper (``drag_k``, ``drag_b``)
      until :meth:`release`.

    Parameters
    ----------
    k : float, array_like of shape (...), or (..., 2, 2)
        Spring stiffness (N/m), >= 0: a scalar (isotropic), per-batch
        scalars, or symmetric positive semi-definite matrices.
    b : same forms as ``k``
        Damping (N s/m), >= 0.
    rest : array_like, shape (..., 2)
        Rest point of the spring (m).
    gravity_compensation : bool
        Add ``G(q)`` from ``model``. Without it the arm sags below ``rest``.
    model : Arm, optional
        The controller's model of the arm (kinematics and gravity).
    location : array_like, shape (..., 2), optional
        Start in location mode: move there first, then release.
    tf : float
        Duration of a location-mode move (s), > 0; larger is slower.
    hold : float
        Time to hold at the location before the release (s), >= 0.
    drag_k, drag_b : float
        Coupling stiffness (N/m) and damping (N s/m) of drag mode; ``drag_b``
        defaults to ``2 sqrt(drag_k * 1 kg)``.
    kp, kd : float
        Gains of the location-mode move (1/s^2, 1/s); see ComputedTorque.
    joint_limits : JointLimits, optional
        For the closest reachable point of a move.
    """

    def __init__(self, k, b, rest, gravity_compensation: bool = True, model=None, location=None,
                 tf: float = 1.0, hold: float = 0.0, drag_k: float = 2000.0, drag_b=None, kp: float = 400.0,
                 kd=None, joint_limits=None):
        super().__init__(model)
        self.K = check_cartesian_gain("k", k)
        self.B = check_cartesian_gain("b", b)
        self.k, self.b = np.asarray(k, dtype=float), np.asarray(b, dtype=float)
        self.rest = check_finite_point("rest", rest)
        self.gravity_compensation = bool(gravity_compensation)
        self.location = None if location is None else check_finite_point("location", location)
        self.tf = check_duration(tf)
        self.hold = check_nonnegative("hold", hold)
        self.drag_K = check_cartesian_gain("drag_k", drag_k)
        self.drag_B = check_cartesian_gain("drag_b", 2.0 * np.sqrt(np.asarray(drag_k, dtype=float)) if drag_b is None
                                 else drag_b)
        self.kp = check_gain("kp", kp, allow_zero=False)
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else check_gain("kd", kd)
        self._drag_norms = (spectral_norm(self.drag_K), spectral_norm(self.drag_B))
        self._norms = (spectral_norm(self.K), spectral_norm(self.B))
        self.joint_limits = joint_limits
        self.drag_target = None
        self.plan = None
        self.release_at = None
        self.q_ref = None
        self.phase = "spring"

    # ------------------------------------------------------------- phases
    def reset(self, arm, t, q, qd):
        self.q_ref = np.array(q, dtype=float)
        self.plan = None
        self.phase = "spring"
        if self.location is not None:
            self.move_to(arm, self.location, t, q, qd)

    def move_to(self, arm, point, t, q, qd, tf=None, hold=None):
        """Location mode: go to ``point`` (m) in ``tf`` s from the state at ``t``, hold, then release."""
        model = self._model(arm)
        point = check_finite_point("point", point)
        if tf is not None:
            self.tf = check_duration(tf)
        if hold is not None:
            self.hold = check_nonnegative("hold", hold)
        q = np.asarray(q, dtype=float)
        self.location = point
        self.reached, q_goal = goal_from_target(model, point, q, self.joint_limits)
        a0 = 0.0 if self.plan is None or self.phase != "move" else self.plan.eval(t)[2]
        self.plan = trajectory.quintic(q, q_goal, self.tf, t0=t, v0=qd, a0=a0)
        self.release_at = float(np.max(self.plan.t_end)) + self.hold
        self.phase = "move"

    def drag(self, point):
        """Drag mode: couple the end effector to ``point`` (m); call again as the point moves."""
        self.drag_target = check_finite_point("point", point)
        self.phase = "drag"

    grab = drag

    def release(self):
        """Let go (from drag or location mode): the spring to ``rest`` takes over."""
        self.phase = "spring"

    def set_gains(self, k=None, b=None):
        """Change the spring stiffness and/or damping (same forms as the constructor)."""
        if k is not None:
            self.K, self.k = check_cartesian_gain("k", k), np.asarray(k, dtype=float)
        if b is not None:
            self.B, self.b = check_cartesian_gain("b", b), np.asarray(b, dtype=float)
        self._norms = (spectral_norm(self.K), spectral_norm(self.B))

    # ------------------------------------------------------------- control
    def torque(self, arm, t, q, qd, f_contact, dt):
        p = self._model(arm).params
        if self.phase == "move":
            q_d, qd_d, qdd_d = self.plan.eval(t)
            tau = _model.inverse_dynamics(p, q, qd, qdd_d + self.kd * (qd_d - qd) + self.kp * (q_d - q))
            if t >= self.release_at:
                self.phase = "spring"
            return tau
        ee, v = _model.ee_state(p, q, qd)
        if self.phase == "drag":
            K, B, x0 = self.drag_K, self.drag_B, self.drag_target
        else:
            K, B, x0 = self.K, self.B, self.rest
        f = np.einsum("...ij,...j->...i", K, x0 - ee) - np.einsum("...ij,...j->...i", B, v)
        tau = _model.jt_force(p, q, f)
        if self.gravity_compensation:
            tau = tau + np.stack(_model.gravity_terms(p, q), axis=-1)
        return tau

    # ------------------------------------------------------------- kernels
    kernel_kind = L.IMPEDANCE

    def kernel_spec(self, batch_shape):
        if not self._compiled(Impedance) or self.phase not in L.PHASES[L.IMPEDANCE]:
            return None
        code = L.PHASES[L.IMPEDANCE].index(self.phase)
        key = (batch_shape, code, self.K, self.B, self.gravity_compensation, self.rest, self.drag_K, self.drag_B)
        if code == L.DRAG:
            key += (self.drag_target,)
        elif code == L.IMP_MOVE:
            key += (self.plan, self.release_at, self.kp, self.kd)
        tables = self._kernel_tables(key, lambda: self._tables(batch_shape, code))
        if tables is None:
            return None
        C, PL = tables
        return KernelSpec(L.IMPEDANCE, C, PL, code, np.zeros((len(C), 2)))

    def _tables(self, batch_shape, code):
        cols = [(L.IMP_K, self.K.reshape(self.K.shape[:-2] + (4,)), 4),
                (L.IMP_B, self.B.reshape(self.B.shape[:-2] + (4,)), 4),
                (L.IMP_GC, 1.0 if self.gravity_compensation else 0.0, 1),
                (L.IMP_REST, self.rest, 2),
                (L.IMP_DRAG_K, self.drag_K.reshape(self.drag_K.shape[:-2] + (4,)), 4),
                (L.IMP_DRAG_B, self.drag_B.reshape(self.drag_B.shape[:-2] + (4,)), 4)]
        PL = None
        release_at = np.inf
        if code == L.DRAG:
            if self.drag_target is None:
                return None
            cols.append((L.IMP_DRAG_TARGET, self.drag_target, 2))
        elif code == L.IMP_MOVE:
            if self.plan is None or self.release_at is None:
                return None
            PL = trajectory.kernel_table(self.plan, batch_shape)
            if PL is None:
                return None
            cols += [(L.IMP_KP, self.kp, 2), (L.IMP_KD, self.kd, 2)]
            release_at = self.release_at
        C = np.zeros((int(np.prod(batch_shape)) if batch_shape else 1, L.IMP_SIZE))
        for col, value, width in cols:
            arr = per_arm(value, batch_shape, width)
            if arr is None:
                return None
            C[:, col:col + width] = arr
        C[:, L.IMP_RELEASE_AT] = release_at
        return C, PL

    def rates(self, arm):
        # Only the active phase's gains act; the guard runs at every tick, so a phase change is checked too.
        if self.phase == "move":
            return float(np.max(self.kp)), float(np.max(self.kd))
        inv_m = _model.mass_bounds(arm.params)[1]
        k, b = self._drag_norms if self.phase == "drag" else self._norms
        return k * inv_m, b * inv_m

    # ------------------------------------------------------------- analysis
    def rest_pose(self, arm, q_ref=None):
        """Joint angles (rad) that put the end effector at ``rest``, on the branch nearest ``q_ref``."""
        model = self._model(arm)
        if q_ref is None:
            q_ref = self.q_ref
        if q_ref is None:
            return model.ik(self.rest, elbow="down")
        return model.ik_near(self.rest, q_ref)

    def modes(self, arm, q=None):
        """Linearised modes of the spring about the rest pose.

        Near ``rest`` the end effector behaves like ``Lambda xdd + B xd + K x = 0``
        with ``Lambda`` the effective mass (:func:`effective_mass`). For an
        isotropic ``K`` and ``B`` the modes lie along Lambda's principal axes,
        with ``omega_n = sqrt(k / m)`` and ``zeta = b / (2 sqrt(k m))``. For
        matrix gains the directions solve ``K phi = omega^2 Lambda phi`` and
        the damping ratio is the modal estimate ``phi^T B phi / (2 omega phi^T Lambda phi)``.

        Parameters
        ----------
        arm : Arm
        q : array_like, shape (..., 2), optional
            Configuration; default :meth:`rest_pose`.

        Returns
        -------
        dict
            ``effective_mass`` (..., 2) kg, ``directions`` (..., 2, 2) (unit
            columns), ``natural_frequency`` (..., 2) rad/s, ``damping_ratio``
            (..., 2), ordered by effective mass, lightest first.
        """
        model = self._model(arm)
        q = self.rest_pose(arm) if q is None else np.asarray(q, dtype=float)
        W = _model.inverse_mass_cartesian(model.params, q)
        masses, dirs = effective_mass(model, q)
        K = np.broadcast_to(self.K, np.broadcast_shapes(self.K.shape, self.B.shape, W.shape))
        B = np.broadcast_to(self.B, K.shape)
        iso = np.all(np.isclose(K, K[..., :1, :1] * np.eye(2), rtol=1e-12, atol=0.0), axis=(-2, -1))
        if not np.all(iso):
            # Generalised problem K phi = w^2 Lambda phi  <=>  (W K) phi = w^2 phi.
            w2, vecs = np.linalg.eig(np.broadcast_to(W, K.shape) @ K)
            vecs = np.real(vecs)
            vecs = vecs / np.linalg.norm(vecs, axis=-2, keepdims=True)
            dirs = np.where(iso[..., None, None], np.broadcast_to(dirs, vecs.shape), vecs)
        dirs = np.broadcast_to(dirs, K.shape)
        Wb = np.broadcast_to(W, K.shape)
        lam_phi = np.linalg.solve(Wb, dirs)                     # Lambda phi
        m = np.einsum("...ji,...ji->...i", dirs, lam_phi)
        k = np.einsum("...ji,...jk,...ki->...i", dirs, K, dirs)
        b = np.einsum("...ji,...jk,...ki->...i", dirs, B, dirs)
        order = np.argsort(m, axis=-1)
        m, k, b = (np.take_along_axis(x, order, -1) for x in (m, k, b))
        dirs = np.take_along_axis(dirs, order[..., None, :], -1)
        wn = np.sqrt(k / m)
        with np.errstate(divide="ignore", invalid="ignore"):
            zeta = np.where(k > 0, b / (2.0 * np.sqrt(np.where(k > 0, k, 1.0) * m)), np.inf)
        return {"effective_mass": m, "directions": dirs, "natural_frequency": wn, "damping_ratio": zeta}

    def damping_ratio(self, arm, q=None):
        """Damping ratio of the least damped mode about the rest pose; shape (...). See :meth:`modes`."""
        return np.min(self.modes(arm, q)["damping_ratio"], axis=-1)

    def describe(self):
        return {"type": "Impedance", "k": self.k.tolist(), "b": self.b.tolist(), "rest": self.rest.tolist(),
                "gravity_compensation": self.gravity_compensation,
                "location": None if self.location is None else self.location.tolist()}
