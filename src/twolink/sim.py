"""Fixed-step simulation of the 2R arm: integrators, environment, runs and results.

Three layers, each usable on its own:

* :func:`step` is the pure physics transition: ``(q, qd)`` -> ``(q, qd)``
  over ``dt`` with the motor torque held constant (zero-order hold) and the
  environment's contact forces evaluated inside the integrator.
* :class:`Simulator` adds a controller that runs at its own period
  (``control_dt``, a multiple of ``dt``), optional torque limits, the
  stiffness guard and the divergence check. It holds the state, advances by
  whole steps with :meth:`Simulator.step`, and hands out read-only
  snapshots; simulated time is ``t0 + k dt`` and never depends on the wall
  clock, so a real-time front end calls ``step`` from a frame accumulator.
* :func:`simulate` runs a :class:`Simulator` for a fixed duration and
  records a :class:`Result` (arrays time-first).

Everything broadcasts over a leading batch axis: ``q0`` of shape ``(B, 2)``
and per-batch controller gains run ``B`` arms in lockstep.

Sign conventions: ``f_ext`` is the force the environment applies *to* the
end effector; ``Result.f_contact`` is the force the arm applies *to* the
environment (``-f_ext``), which is what a force sensor at a wall reads.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import operator
from typing import Callable, NamedTuple

import numpy as np

from ._validate import as_vec2, check_int, check_nonnegative, check_number, check_point, check_positive
from .arm import Arm, Params, _forward_dynamics, _jacobian, _mass_terms

__all__ = ["simulate", "step", "Simulator", "Snapshot", "Result", "Env", "Wall", "SimulationError",
           "INTEGRATORS", "stiffness_rate", "contact_rate", "control_rate", "choose_substeps",
           "check_control_rate", "register_fast_path", "register_step_path"]

INTEGRATORS = ("rk4", "semi-implicit-euler", "dop853")

# Largest |lambda| * h per substep before the guard subdivides the step. RK4 is
# stable to about 2.8 on both axes; 1.0 keeps its error per step small too.
_STEP_LIMIT = {"rk4": 1.0, "semi-implicit-euler": 0.5, "dop853": math.inf}
MAX_SUBSTEPS = 64
_CONTROL_LIMIT = 2.0  # largest rate * control_dt a held (sampled) control law tolerates
_QD_LIMIT = 1e4     # rad/s; beyond this a run is treated as diverged
_V_EPS = 1e-2       # m/s, regularisation of Coulomb friction


class SimulationError(RuntimeError):
    """A run diverged (non-finite or runaway state).

    Attributes
    ----------
    t : float
        Simulated time at which the divergence was detected (s).
    """

    def __init__(self, message: str, t: float = math.nan):
        super().__init__(message)
        self.t = t


# --------------------------------------------------------------- environment
@dataclasses.dataclass(frozen=True)
class Wall:
    """A straight wall segment the end effector can push against.

    The wall is a unilateral penalty contact: when the end effector is
    inside the slab behind the segment (within ``thickness`` of it, on the
    side away from the arm's base, and between the end points) the wall
    pushes back with ``max(0, k d + c d_dot)`` along its normal, ``d`` being
    the penetration. Optional Coulomb friction (regularised below 1 cm/s)
    opposes sliding along the wall. Only the end effector touches the wall;
    the links pass through it.

    Parameters
    ----------
    a, b : (float, float)
        End points (m); they must differ.
    stiffness : float
        Contact stiffness (N/m), > 0. The default 2e4 N/m gives 0.5 mm of
        penetration at 10 N.
    damping : float
        Contact damping (N s/m), >= 0.
    friction : float
        Coulomb friction coefficient, >= 0.
    thickness : float
        Depth of the slab behind the segment in which contact acts (m), > 0.
    """

    a: tuple
    b: tuple
    stiffness: float = 2e4
    damping: float = 50.0
    friction: float = 0.0
    thickness: float = 0.05
    _geom: tuple = dataclasses.field(default=None, init=False, repr=False, compare=False)
    _normals: dict = dataclasses.field(default=None, init=False, repr=False, compare=False)

    def __post_init__(self):
        set_ = object.__setattr__
        a = check_point("wall end A", self.a)
        b = check_point("wall end B", self.b)
        if math.hypot(b[0] - a[0], b[1] - a[1]) < 1e-9:
            raise ValueError(f"wall must have a nonzero length: its end points A = {a} and B = {b} coincide")
        set_(self, "a", a)
        set_(self, "b", b)
        set_(self, "stiffness", check_positive("wall stiffness", self.stiffness))
        set_(self, "damping", check_nonnegative("wall damping", self.damping))
        set_(self, "friction", check_nonnegative("wall friction", self.friction))
        set_(self, "thickness", check_positive("wall thickness", self.thickness))
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        set_(self, "_geom", (np.array(a), (np.array(b) - np.array(a)) / length, length))
        set_(self, "_normals", {})

    @classmethod
    def coerce(cls, wall, name: str = "wall") -> "Wall":
        """``wall`` if it is a :class:`Wall`, else a default wall between a pair of points.

        Raises
        ------
        ValueError
            If ``wall`` is neither a Wall nor ``((x1, y1), (x2, y2))``.
        """
        if isinstance(wall, cls):
            return wall
        try:
            a, b = wall
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a Wall or ((x1, y1), (x2, y2)), got {wall!r}") from None
        return cls(a, b)

    @property
    def length(self) -> float:
        """Length of the segment (m)."""
        return self._geom[2]

    @property
    def tangent(self) -> np.ndarray:
        """Unit vector from ``a`` to ``b``, shape (2,)."""
        return self._geom[1].copy()

    def normal(self, base) -> np.ndarray:
        """Unit normal pointing away from ``base``, into the wall.

        Parameters
        ----------
        base : (float, float)
            The arm's shoulder position (m).

        Returns
        -------
        n : ndarray, shape (2,)

        Raises
        ------
        ValueError
            If the base lies on the wall's line, where "into the wall" is undefined.
        """
        key = (float(base[0]), float(base[1]))
        n = self._normals.get(key)
        if n is None:
            a, u, _ = self._geom
            n = np.array([u[1], -u[0]])
            side = float(np.dot(np.asarray(key) - a, n))
            if abs(side) < 1e-9:
                raise ValueError(f"the arm's base {key} lies on the line of the wall from {self.a} to {self.b}; "
                                 "move the wall off the base")
            n = -n if side > 0 else n
            self._normals[key] = n
        return n.copy()

    def project(self, p) -> np.ndarray:
        """The point of the segment closest to ``p``.

        Parameters
        ----------
        p : array_like, shape (..., 2)
            Points (m).

        Returns
        -------
        ndarray, shape (..., 2)
        """
        p = as_vec2("p", p)
        a, u, length = self._geom
        s = np.clip(((p - a) @ u), 0.0, length)
        return a + s[..., None] * u

    def force_on(self, base, p, v) -> np.ndarray:
        """Force the wall applies to a point at ``p`` moving with ``v``.

        Parameters
        ----------
        base : (float, float)
            The arm's base, which fixes the free side of the wall (m).
        p, v : ndarray, shape (..., 2)
            Position (m) and velocity (m/s) of the end effector.

        Returns
        -------
        f : ndarray, shape (..., 2)
            (N); zero out of contact.
        """
        return _wall_force(self, self.normal(base), p, v)


def _wall_force(w: Wall, n, p, v):
    a, u, length = w._geom
    rel = p - a
    s = rel @ u
    d = rel @ n
    active = (s >= 0.0) & (s <= length) & (d > 0.0) & (d < w.thickness)
    if not np.any(active):
        return np.zeros(np.shape(p))
    vn = v @ n
    fn = np.where(active, np.maximum(0.0, w.stiffness * d + w.damping * vn), 0.0)
    f = -fn[..., None] * n
    if w.friction > 0.0:
        vt = v @ u
        ft = -w.friction * fn * vt / np.sqrt(vt * vt + _V_EPS * _V_EPS)
        f = f + ft[..., None] * u
    return f


@dataclasses.dataclass(frozen=True)
class Env:
    """What the arm can touch.

    Parameters
    ----------
    walls : sequence of Wall or ((x1, y1), (x2, y2))
        Wall segments; pairs of points become walls with default contact
        parameters.

    Examples
    --------
    >>> env = Env(walls=[((1.2, -1.0), (1.2, 1.0))])
    >>> env.walls[0].stiffness
    20000.0
    """

    walls: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "walls", tuple(Wall.coerce(w, "each of walls") for w in self.walls))

    def contact_force(self, arm: Arm, q, qd) -> np.ndarray:
        """Total force the environment applies to the end effector.

        Parameters
        ----------
        arm : Arm
        q, qd : ndarray, shape (..., 2)
            Joint angles (rad) and rates (rad/s).

        Returns
        -------
        f_ext : ndarray, shape (..., 2)
            (N).
        """
        return _contact(arm, self, q, qd)

    def rates(self, arm: Arm) -> tuple[float, float]:
        """Stiffness and damping rates of the contacts for the stiffness guard.

        Returns
        -------
        omega2 : float
            Upper bound on the squared contact frequency (1/s^2).
        gamma : float
            Upper bound on the contact damping rate (1/s).
        """
        inv_m = mass_bounds(arm)[1]
        return (sum(w.stiffness for w in self.walls) * inv_m, sum(w.damping for w in self.walls) * inv_m)


def _contact(arm: Arm, env: Env | None, q, qd):
    if env is None or not env.walls:
        return None
    p = arm.params
    ee, v = _ee_state(p, q, qd)
    f = None
    for w in env.walls:
        fw = _wall_force(w, w.normal(arm.base), ee, v)
        f = fw if f is None else f + fw
    return f


def _ee_state(p: Params, q, qd):
    """End-effector position and velocity, each (..., 2); the kernel behind fk and ee_velocity."""
    q1 = q[..., 0]
    q12 = q1 + q[..., 1]
    c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q12), np.sin(q12)
    w1, w12 = qd[..., 0], qd[..., 0] + qd[..., 1]
    ee = np.empty(np.broadcast_shapes(q.shape, qd.shape))
    v = np.empty_like(ee)
    ee[..., 0] = p.bx + p.l1 * c1 + p.l2 * c12
    ee[..., 1] = p.by + p.l1 * s1 + p.l2 * s12
    v[..., 0] = -p.l1 * s1 * w1 - p.l2 * s12 * w12
    v[..., 1] = p.l1 * c1 * w1 + p.l2 * c12 * w12
    return ee, v


# ------------------------------------------------------------ stiffness guard
@functools.lru_cache(maxsize=64)
def _mass_bounds_cached(params: Params):
    q2 = np.linspace(-np.pi, np.pi, 721)
    q = np.stack([np.zeros_like(q2), q2], axis=-1)
    m11, m12, m22 = _mass_terms(params, q)
    # Largest eigenvalue of M^-1 is 1 / smallest eigenvalue of M (closed form for 2x2).
    tr, det = m11 + m22, m11 * m22 - m12 * m12
    lam_min_m = 0.5 * (tr - np.sqrt(np.maximum(tr * tr - 4.0 * det, 0.0)))
    J = _jacobian(params, q)
    # W = J M^-1 J^T, the inverse of the end effector's effective mass (operational space inertia).
    Minv = np.stack([np.stack([m22, -m12], -1), np.stack([-m12, m11], -1)], -2) / det[..., None, None]
    W = J @ Minv @ np.swapaxes(J, -1, -2)
    lam_max_w = np.linalg.eigvalsh(W)[..., -1]
    return float(np.max(1.0 / lam_min_m)), float(np.max(lam_max_w))


def mass_bounds(arm: Arm) -> tuple[float, float]:
    """Bounds on the arm's inverse inertias over all configurations.

    Returns
    -------
    inv_joint : float
        max over q of the largest eigenvalue of ``M(q)^-1`` (1/(kg m^2)).
    inv_cartesian : float
        max over q of the largest eigenvalue of ``J M^-1 J^T`` (1/kg), the
        inverse of the smallest effective mass of the end effector.
    """
    return _mass_bounds_cached(arm.params)


def contact_rate(arm: Arm, env: Env | None, f_contact=None) -> float:
    """Fastest rate of the contacts that the integrator has to resolve (1/s).

    ``max(sqrt(sum k / m), sum c / m)`` with ``m`` the arm's smallest
    effective end-effector mass over all configurations: an upper bound on
    the modulus of the contact's eigenvalues. Regularised Coulomb friction
    acts like a damper of ``mu f_n / v_eps`` while sticking; it counts with
    twice the current contact force ``f_contact`` (N) when that is given.
    """
    if env is None or not env.walls:
        return 0.0
    w2, gam = env.rates(arm)
    if f_contact is not None:
        mu = sum(w.friction for w in env.walls)
        if mu > 0.0:
            fmax = float(np.max(np.linalg.norm(np.asarray(f_contact), axis=-1), initial=0.0))
            gam += 2.0 * mu * fmax / _V_EPS * mass_bounds(arm)[1]
    return max(math.sqrt(w2), gam)


def control_rate(arm: Arm, controller) -> float:
    """Fastest closed-loop rate a controller's gains create (1/s), from ``controller.rates(arm)``."""
    if controller is None or getattr(controller, "kinematic", False):
        return 0.0
    w2, gam = controller.rates(arm)
    return max(math.sqrt(w2), gam)


def stiffness_rate(arm: Arm, controller=None, env: Env | None = None) -> float:
    """The larger of :func:`contact_rate` and :func:`control_rate` (1/s)."""
    return max(contact_rate(arm, env), control_rate(arm, controller))


def choose_substeps(rate: float, dt: float, integrator: str = "rk4", max_substeps: int = MAX_SUBSTEPS) -> int:
    """Number of physics substeps per ``dt`` so that ``rate * dt / n`` stays resolved.

    Only stiffness inside the integrator (contacts) counts: the motor torque
    is held constant over ``dt``, so the controller's gains do not affect the
    integrator (see :func:`check_control_rate` for them).

    Raises
    ------
    ValueError
        If more than ``max_substeps`` would be needed; the message suggests a dt.
    """
    limit = _STEP_LIMIT[integrator]
    if not math.isfinite(limit) or rate * dt <= limit:
        return 1
    n = math.ceil(rate * dt / limit)
    if n > max_substeps:
        raise ValueError(f"the run is too stiff for dt = {dt:g} s: its fastest contact rate {rate:.4g} 1/s needs "
                         f"{n} substeps (> max_substeps = {max_substeps}); use dt <= {limit / rate:.3g} s "
                         "or lower the contact stiffness")
    return n


def check_control_rate(rate: float, control_dt: float) -> None:
    """Refuse gains the sampled controller cannot stabilise at its period.

    A controller that holds its torque over ``control_dt`` becomes unstable
    once ``rate * control_dt`` approaches 2 (a spring or damper sampled
    too slowly); substeps cannot help, because the torque is held.

    Raises
    ------
    ValueError
        If ``rate * control_dt > 2``; the message suggests a period.
    """
    if rate * control_dt > _CONTROL_LIMIT:
        raise ValueError(f"the controller gains are too stiff for a control period of {control_dt:g} s: their "
                         f"fastest closed-loop rate {rate:.4g} 1/s needs dt (and control_dt) <= "
                         f"{_CONTROL_LIMIT / rate:.3g} s; lower the gains (k, b, kp, kd) or the time step")


# --------------------------------------------------------------- integrators
def _accel(p: Params, arm, env, q, qd, tau):
    f = _contact(arm, env, q, qd)
    return _forward_dynamics(p, q, qd, tau, f)


def _rk4(p, arm, env, q, qd, tau, h):
    a1 = _accel(p, arm, env, q, qd, tau)
    q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
    a2 = _accel(p, arm, env, q2, v2, tau)
    q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
    a3 = _accel(p, arm, env, q3, v3, tau)
    q4, v4 = q + h * v3, qd + h * a3
    a4 = _accel(p, arm, env, q4, v4, tau)
    q_new = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
    qd_new = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return q_new, qd_new


def _semi_implicit_euler(p, arm, env, q, qd, tau, h):
    qd_new = qd + h * _accel(p, arm, env, q, qd, tau)
    return q + h * qd_new, qd_new


def _dop853(p, arm, env, q, qd, tau, h, rtol=1e-11, atol=1e-12):
    from scipy.integrate import solve_ivp

    shape = q.shape

    def rhs(_t, y):
        yy = y.reshape(shape[:-1] + (4,))
        qq, vv = yy[..., :2], yy[..., 2:]
        return np.concatenate([vv, _accel(p, arm, env, qq, vv, tau)], axis=-1).ravel()

    y0 = np.concatenate([q, qd], axis=-1).ravel()
    sol = solve_ivp(rhs, (0.0, h), y0, method="DOP853", rtol=rtol, atol=atol)
    if not sol.success:  # pragma: no cover - scipy reports a failure
        raise SimulationError(f"dop853 failed: {sol.message}")
    y = sol.y[:, -1].reshape(shape[:-1] + (4,))
    return y[..., :2].copy(), y[..., 2:].copy()


_STEPPERS = {"rk4": _rk4, "semi-implicit-euler": _semi_implicit_euler, "dop853": _dop853}


def _check_integrator(integrator):
    if integrator not in _STEPPERS:
        raise ValueError(f"integrator must be one of {', '.join(INTEGRATORS)}, got {integrator!r}")
    return integrator


def step(arm: Arm, q, qd, tau, dt: float, env: Env | None = None, integrator: str = "rk4", substeps: int = 1):
    """Advance the physics by ``dt`` with the motor torque held constant.

    This is the pure transition function: no controller, no state kept.

    Parameters
    ----------
    arm : Arm
    q, qd : array_like, shape (..., 2)
        Joint angles (rad) and rates (rad/s) at the start.
    tau : array_like, shape (..., 2)
        Motor torques held over the step (N m).
    dt : float
        Step (s), > 0.
    env : Env, optional
        Contacts, evaluated inside the integrator.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
    substeps : int
        Equal substeps per ``dt``, >= 1.

    Returns
    -------
    q, qd : ndarray, shape (..., 2)
        State after ``dt``.
    """
    stepper = _STEPPERS[_check_integrator(integrator)]
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    tau = np.broadcast_to(np.asarray(tau, dtype=float), np.broadcast_shapes(q.shape, qd.shape))
    q, qd = np.broadcast_arrays(q, qd)
    h = dt / substeps
    p = arm.params
    for _ in range(substeps):
        q, qd = stepper(p, arm, env, q, qd, tau, h)
    return q, qd


# ----------------------------------------------------------------- simulator
class Snapshot(NamedTuple):
    """Read-only copy of a simulator's state for rendering or logging.

    All arrays have shape (..., 2) except ``points`` (..., 3, 2).
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    f_contact: np.ndarray
    ee: np.ndarray
    points: np.ndarray
    saturated: np.ndarray
    phase: str


def _torque_limits(limits):
    if limits is None:
        return None
    lim = np.asarray(limits, dtype=float)
    if lim.ndim == 0:
        lim = np.full(2, float(lim))
    if lim.shape[-1:] != (2,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
        raise ValueError(f"torque_limits must be one or two finite numbers > 0 (N m), got {np.asarray(limits).tolist()}")
    return lim


class Simulator:
    """A stepping simulation: arm, controller, environment and state.

    Parameters
    ----------
    arm : Arm
        The simulated (true) arm.
    controller : Controller or None
        ``None`` applies zero torque (passive arm).
    q0 : array_like, shape (..., 2)
        Initial joint angles (rad); a leading batch axis runs several arms.
    qd0 : array_like, shape (..., 2), optional
        Initial joint rates (rad/s), zero by default.
    dt : float
        Physics step (s), > 0.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
    env : Env, optional
    control_dt : float, optional
        Controller period (s), a whole multiple of ``dt`` (default ``dt``).
        The torque is held between controller updates.
    torque_limits : float or (float, float), optional
        Per-joint |tau| limits (N m); commands are clipped to them.
    substeps : int, optional
        Physics substeps per ``dt``. By default the stiffness guard picks
        them from the contact stiffness and damping and the arm's smallest
        effective mass.
    t0 : float
        Initial time (s).
    fast : bool, optional
        Let :meth:`step` hand whole chunks of steps to a compiled path
        registered for the controller's type (default). ``False`` always runs
        the numpy reference loop; may be changed between steps.

    Notes
    -----
    The stiffness guard runs at every controller tick: contacts too stiff for
    ``dt`` get physics substeps (recorded in ``substeps``); gains too stiff
    for the control period raise ``ValueError`` (substeps cannot help a
    held torque). A diverging state raises :class:`SimulationError`.

    The attributes ``arm``, ``env``, ``controller`` and ``torque_limits`` may
    be changed between steps (the lab does so live). The automatic substep
    count follows them. After a change to the arm, call
    :meth:`Controller.reset` or the controller's own retarget method if its
    plan depends on the geometry.
    """

    def __init__(self, arm: Arm, controller=None, q0=(0.0, 0.0), qd0=None, dt: float = 1e-3,
                 integrator: str = "rk4", env: Env | None = None, control_dt: float | None = None,
                 torque_limits=None, substeps: int | None = None, t0: float = 0.0, fast: bool | None = None):
        if not isinstance(arm, Arm):
            raise ValueError(f"arm must be a twolink.Arm, got {type(arm).__name__}")
        self.dt = check_positive("dt", dt)
        self.integrator = _check_integrator(integrator)
        if control_dt is None:
            self._m = 1
        else:
            control_dt = check_positive("control_dt", control_dt)
            m = round(control_dt / self.dt)
            if m < 1 or abs(m * self.dt - control_dt) > 1e-9 * control_dt:
                raise ValueError(f"control_dt must be a whole multiple of dt = {self.dt:g} s, got {control_dt:g} s")
            self._m = m
        self._fixed_substeps = None if substeps is None else check_int("substeps", substeps, 1)
        if env is not None and not isinstance(env, Env):
            raise ValueError(f"env must be a twolink.Env or None, got {type(env).__name__}")
        self.arm = arm
        self.env = env
        self.controller = controller
        self.torque_limits = torque_limits
        self.fast = fast
        self.reset(q0, qd0, t0)

    # ---------------------------------------------------------------- state
    @property
    def control_dt(self) -> float:
        """Controller period (s)."""
        return self._m * self.dt

    @property
    def torque_limits(self):
        """Per-joint torque limits (N m), shape (2,), or None."""
        return self._limits

    @torque_limits.setter
    def torque_limits(self, value):
        self._limits = _torque_limits(value)

    @property
    def t(self) -> float:
        """Simulated time (s)."""
        return self.t0 + self._k * self.dt

    @property
    def steps_taken(self) -> int:
        """Physics steps since the last reset."""
        return self._k

    def reset(self, q0, qd0=None, t0: float = 0.0):
        """Put the arm at ``(q0, qd0)`` at time ``t0`` and restart the controller there."""
        q = np.array(as_vec2("q0", q0), dtype=float)
        qd = np.zeros_like(q) if qd0 is None else np.array(as_vec2("qd0", qd0), dtype=float)
        q, qd = np.broadcast_arrays(q, qd)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            raise ValueError("q0 and qd0 must be finite")
        self.q, self.qd = q.copy(), qd.copy()
        self.t0 = check_number("t0", t0)
        self._k = 0
        self.tau = np.zeros_like(self.q)
        self.saturated = np.zeros(self.q.shape, dtype=bool)
        self.substeps = 1
        self.f_contact = self._sense()
        if self.controller is not None:
            self.controller.reset(self.arm, self.t, self.q, self.qd)

    def _sense(self):
        f = _contact(self.arm, self.env, self.q, self.qd)
        return np.zeros_like(self.q) if f is None else -f

    def snapshot(self) -> Snapshot:
        """A copy of the current state, safe to keep while the simulation goes on."""
        pts = self.arm.joint_positions(self.q)
        return Snapshot(self.t, self.q.copy(), self.qd.copy(), self.tau.copy(), self.f_contact.copy(),
                        pts[..., 2, :].copy(), pts, self.saturated.copy(),
                        getattr(self.controller, "phase", "passive" if self.controller is None else ""))

    def retarget(self, target, **kwargs):
        """Give the controller a new Cartesian target, replanned from the current state.

        Calls ``controller.set_target(arm, target, t, q, qd, **kwargs)``.
        """
        self.controller.set_target(self.arm, target, self.t, self.q, self.qd, **kwargs)

    # ---------------------------------------------------------------- stepping
    def command(self):
        """Ask the controller for a torque at the current state and latch it.

        Called by :meth:`step` at every controller tick. Returns the applied
        (clipped) torque, shape (..., 2).
        """
        ctrl = self.controller
        if ctrl is None or getattr(ctrl, "kinematic", False):
            tau = np.zeros_like(self.q)
        else:
            tau = np.asarray(ctrl.torque(self.arm, self.t, self.q, self.qd, self.f_contact, self.control_dt),
                             dtype=float)
            tau = np.broadcast_to(tau, self.q.shape)
        if self._limits is not None:
            self.saturated = np.abs(tau) > self._limits
            tau = np.clip(tau, -self._limits, self._limits)
        else:
            self.saturated = np.zeros(self.q.shape, dtype=bool)
        self.tau = np.array(tau)
        return self.tau

    def _auto_substeps(self):
        if self._fixed_substeps is not None:
            return self._fixed_substeps
        return choose_substeps(contact_rate(self.arm, self.env, self.f_contact), self.dt, self.integrator)

    def check(self):
        """Apply the stiffness guard now; returns the substeps it chooses.

        Raises
        ------
        ValueError
            If the gains are too stiff for the control period, or the contacts
            for ``dt`` even with substeps.
        """
        check_control_rate(control_rate(self.arm, self.controller), self.control_dt)
        return self._auto_substeps()

    def step(self, n: int = 1):
        """Advance ``n`` physics steps of ``dt``.

        A compiled path registered for the controller's type (see
        :func:`register_step_path`) runs as many of the steps as it covers;
        the numpy reference loop runs the rest. Both give the same states,
        torques, phases and errors (to rounding).

        Raises
        ------
        SimulationError
            If the state becomes non-finite or runs away (|qd| > 1e4 rad/s).
        ValueError
            From the stiffness guard, at the controller tick where it trips.
        """
        n = operator.index(n)  # as range(n) would insist, before a compiled path sees it
        if n > 0 and self.fast is not False:
            fn = _step_path(self)
            if fn is not None:
                n -= fn(self, n)
        ctrl = self.controller
        kin = ctrl is not None and getattr(ctrl, "kinematic", False)
        stepper = _STEPPERS[self.integrator]
        p = self.arm.params
        for _ in range(n):
            if self._k % self._m == 0:
                self.substeps = 1 if kin else self.check()
                self.command()
            if kin:
                q, qd = ctrl.advance(self.arm, self.t, self.q, self.qd, self.dt)
                q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
            else:
                q, qd = self.q, self.qd
                h = self.dt / self.substeps
                for _ in range(self.substeps):
                    q, qd = stepper(p, self.arm, self.env, q, qd, self.tau, h)
            self._k += 1
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))) or np.max(np.abs(qd)) > _QD_LIMIT:
                raise SimulationError(
                    f"the simulation diverged at t = {self.t:.6g} s (joint rates beyond {_QD_LIMIT:g} rad/s or "
                    f"not finite) with dt = {self.dt:g} s, {self.substeps} substep(s) and integrator "
                    f"{self.integrator!r}; lower dt, the gains or the stiffness", t=self.t)
            self.q, self.qd = q, qd
            self.f_contact = self._sense()
        return self


# Compiled chunks of Simulator.step register here, keyed by controller type
# (None for passive). fn(simulator, n) advances the simulator by up to n steps
# exactly as the reference loop would (state, latched torque, saturation,
# substeps, f_contact, the controller's phase and internal state) and returns
# how many it ran; 0 declines. The reference loop then runs the remaining
# steps, so a path may stop early wherever the reference must take over: at an
# unsupported case, just before a step that diverges (the reference raises
# SimulationError there), or before a controller tick the stiffness guard
# refuses (the reference raises ValueError there).
_STEP_PATHS: dict = {}
_step_paths_loaded = False


def register_step_path(controller_type, fn: Callable) -> None:
    """Plug a compiled chunk stepper in for one controller type (``None``: passive).

    ``fn(simulator, n) -> int`` must reproduce :meth:`Simulator.step` for the
    steps it runs (to rounding error) and return how many it ran (0 to decline).
    """
    _STEP_PATHS[controller_type] = fn


def _step_path(sim: Simulator):
    """The registered chunk stepper for ``sim``'s controller, or None (single arms only)."""
    global _step_paths_loaded
    if sim.q.shape != (2,):
        return None
    if not _step_paths_loaded:
        _step_paths_loaded = True
        from . import _kernels

        _kernels.load("step")  # registers the compiled chunk steppers (imports numba)
    ctrl = sim.controller
    return _STEP_PATHS.get(None if ctrl is None else type(ctrl))


# -------------------------------------------------------------------- result
@dataclasses.dataclass
class Result:
    """A recorded run; arrays are time-first.

    Attributes
    ----------
    t : ndarray, shape (N,)
        Time (s).
    q, qd : ndarray, shape (N, ..., 2)
        Joint angles (rad) and rates (rad/s).
    tau : ndarray, shape (N, ..., 2)
        Motor torques applied from ``t[i]`` on (N m); the last row is the
        controller's command at the final state.
    ee, ee_vel : ndarray, shape (N, ..., 2)
        End-effector position (m) and velocity (m/s).
    f_contact : ndarray, shape (N, ..., 2)
        Force the arm exerts on the environment (N).
    saturated : ndarray of bool, shape (N, ..., 2)
        Where a torque limit clipped the command.
    arm : Arm
    dt, control_dt : float
        Physics step and controller period (s).
    integrator : str
    substeps : int
        Largest number of substeps per ``dt`` the stiffness guard used.
    kinematic : bool
        True for kinematic controllers, which set the state directly; their
        torques are reported as zero because no dynamics were simulated.
    events : list of (float, str)
        Controller phase changes (time, new phase).
    info : dict
        The controller's description (gains, targets, ...).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    ee: np.ndarray
    ee_vel: np.ndarray
    f_contact: np.ndarray
    saturated: np.ndarray
    arm: Arm
    dt: float
    control_dt: float
    integrator: str
    substeps: int = 1
    kinematic: bool = False
    events: list = dataclasses.field(default_factory=list)
    info: dict = dataclasses.field(default_factory=dict)

    def __len__(self):
        return len(self.t)

    @property
    def batch_shape(self) -> tuple:
        """Shape of the batch axes between time and the last axis."""
        return self.q.shape[1:-1]

    def energy(self) -> np.ndarray:
        """Total mechanical energy ``K + V`` at every sample (J), shape (N, ...)."""
        k, v = self.arm.energy(self.q, self.qd)
        return k + v

    def settle_time(self, goal, tol: float) -> np.ndarray:
        """First time after which ``|ee - goal| <= tol`` holds to the end (s).

        Parameters
        ----------
        goal : array_like, shape (..., 2)
            Goal point (m), broadcast against the batch.
        tol : float or array_like, shape (...)
            Radius of the band (m).

        Returns
        -------
        ndarray, shape (...)
            NaN where the end effector is outside the band at the end of the run.
        """
        err = np.linalg.norm(self.ee - np.asarray(goal, dtype=float), axis=-1)
        return _settle_time(self.t, err, tol)

    def summary(self) -> dict:
        """Key numbers of the run as plain values (SI, radians)."""
        out = {
            "duration": float(self.t[-1] - self.t[0]),
            "samples": int(len(self.t)),
            "dt": self.dt,
            "control_dt": self.control_dt,
            "integrator": self.integrator,
            "substeps": int(self.substeps),
            "kinematic": bool(self.kinematic),
            "final_q": self.q[-1].tolist(),
            "final_qd": self.qd[-1].tolist(),
            "final_ee": self.ee[-1].tolist(),
            "max_abs_torque": None if self.kinematic else np.max(np.abs(self.tau), axis=0).tolist(),
            "saturated_fraction": float(np.mean(np.any(self.saturated, axis=-1))),
            "max_contact_force": float(np.max(np.linalg.norm(self.f_contact, axis=-1))),
        }
        if not self.kinematic:
            e = self.energy()
            out["energy_start"] = np.asarray(e[0]).tolist()
            out["energy_end"] = np.asarray(e[-1]).tolist()
        if self.events:
            out["events"] = [[float(t), str(name)] for t, name in self.events]
        if self.info:
            out["controller"] = self.info
        return out

    def _columns(self):
        names = ["t", "q1", "q2", "qd1", "qd2", "tau1", "tau2", "ee_x", "ee_y", "ee_vx", "ee_vy",
                 "f_contact_x", "f_contact_y", "saturated1", "saturated2"]
        n = len(self.t)
        batch = int(np.prod(self.batch_shape)) if self.batch_shape else 1
        t = np.repeat(self.t, batch)
        cols = [t]
        for arr in (self.q, self.qd, self.tau, self.ee, self.ee_vel, self.f_contact, self.saturated):
            a = np.asarray(arr, dtype=float).reshape(n * batch, 2)
            cols += [a[:, 0], a[:, 1]]
        if self.batch_shape:
            names.insert(1, "batch")
            cols.insert(1, np.tile(np.arange(batch), n).astype(float))
        return names, np.column_stack(cols)

    def to_csv(self, path) -> None:
        """Write the time series as CSV (SI units, radians), one row per sample (and batch member)."""
        names, data = self._columns()
        np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.10g")

    def to_npz(self, path) -> None:
        """Write the arrays (and the arm's parameters) as a NumPy ``.npz`` file."""
        arm = {f"arm_{k}": getattr(self.arm, k) for k in ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2", "g")}
        np.savez(path, t=self.t, q=self.q, qd=self.qd, tau=self.tau, ee=self.ee, ee_vel=self.ee_vel,
                 f_contact=self.f_contact, saturated=self.saturated, dt=self.dt, control_dt=self.control_dt,
                 arm_base=np.asarray(self.arm.base), **arm)

    def plot(self, path=None, **kwargs):
        """Plot the run with :func:`twolink.plotting.sim.plot_result`; returns the figure."""
        from .plotting.sim import plot_result

        return plot_result(self, path=path, **kwargs)


def _settle_time(t, err, tol):
    """First time after which err <= tol to the end; NaN if not settled. err shape (N, ...)."""
    tol = np.asarray(tol, dtype=float)
    outside = err > tol
    # Index of the last sample outside the band; settled from the next sample on.
    n = len(t)
    rev = outside[::-1]
    any_out = rev.any(axis=0)
    last_out = n - 1 - np.argmax(rev, axis=0)
    idx = np.where(any_out, last_out + 1, 0)
    settled = idx < n
    return np.where(settled, t[np.minimum(idx, n - 1)] - t[0], np.nan)


# ------------------------------------------------------------------ simulate
# Compiled loops register here, keyed by controller type (None for passive).
# A fast path is called as fn(arm, controller, q0, qd0, n_steps, dt, integrator,
# env, control_steps, torque_limits, substeps[, t0=]) and returns a dict of arrays
# {"q", "qd", "tau", "f_contact", "saturated"} of shape (n_steps + 1, ..., 2)
# (optionally "substeps" and "events"), or None to decline (then the numpy
# reference runs). With friction the reference chooses substeps per tick from
# the measured contact force (contact_rate), which a fast path must match or decline.
_FAST_PATHS: dict = {}


@functools.lru_cache(maxsize=None)
def _takes_t0(fn) -> bool:
    """Whether a registered fast path accepts the start time (older ones may not)."""
    return "t0" in inspect.signature(fn).parameters


def register_fast_path(controller_type, fn: Callable) -> None:
    """Plug a compiled simulation loop in for one controller type (``None``: passive).

    The function must reproduce the numpy reference loop of :func:`simulate`
    (same ZOH, same substeps, same saturation) to rounding error.
    """
    _FAST_PATHS[controller_type] = fn


def simulate(arm: Arm, controller=None, q0=(0.0, 0.0), qd0=None, duration: float = 1.0, dt: float = 1e-3,
             integrator: str = "rk4", env: Env | None = None, control_dt: float | None = None,
             torque_limits=None, substeps: int | None = None, t0: float = 0.0, callback=None,
             fast: bool | None = None) -> Result:
    """Simulate the arm under a controller for a fixed time.

    Parameters
    ----------
    arm : Arm
        The simulated (true) arm.
    controller : Controller or None
        ``None``: zero torque. It is reset at ``(t0, q0, qd0)`` first.
    q0 : array_like, shape (..., 2)
        Initial joint angles (rad); ``(B, 2)`` runs B arms in lockstep.
    qd0 : array_like, shape (..., 2), optional
        Initial joint rates (rad/s); zero by default.
    duration : float
        Simulated time (s), > 0; rounded to a whole number of steps.
    dt : float
        Physics step and sampling interval (s), > 0.
    integrator : {"rk4", "semi-implicit-euler", "dop853"}
        ``"dop853"`` (scipy, adaptive, tight tolerance) is for reference runs.
    env : Env, optional
        Walls to touch.
    control_dt : float, optional
        Controller period (s), a whole multiple of ``dt``; default ``dt``.
    torque_limits : float or (float, float), optional
        Per-joint |tau| limits (N m).
    substeps : int, optional
        Fixed physics substeps per ``dt``; default: the stiffness guard's choice.
    t0 : float
        Start time (s).
    callback : callable, optional
        ``callback(steps_done, steps_total)``, called about every 1% of the
        run (for progress bars).
    fast : bool, optional
        Use a registered compiled loop for this controller type when one
        exists (default); where none covers the run, the per-step loop still
        uses the compiled chunk steppers of :meth:`Simulator.step`. ``False``
        forces the numpy reference throughout.

    Returns
    -------
    Result

    Raises
    ------
    ValueError
        For bad parameters, or a run too stiff for ``dt`` even with substeps.
    SimulationError
        If the run diverges.

    Examples
    --------
    >>> from twolink import Arm
    >>> res = simulate(Arm(1.0, 1.0, 1.0, 1.0), None, q0=(0.3, 0.5), duration=0.1)
    >>> res.q.shape, float(res.t[-1])
    ((101, 2), 0.1)
    """
    sim = Simulator(arm, controller, q0, qd0, dt=dt, integrator=integrator, env=env, control_dt=control_dt,
                    torque_limits=torque_limits, substeps=substeps, t0=t0, fast=fast)
    duration = check_positive("duration", duration)
    sim.check()
    n = max(1, int(round(duration / sim.dt)))
    if n > 50_000_000:
        raise ValueError(f"duration / dt = {n} steps is too many (at most 5e7)")
    t = sim.t0 + np.arange(n + 1) * sim.dt
    kin = controller is not None and getattr(controller, "kinematic", False)

    from . import _kernels

    if fast is not False:
        _kernels.load("sim")  # the compiled loops register themselves on first use (imports numba)
    fn = None if fast is False else _FAST_PATHS.get(type(controller) if controller is not None else None)
    arrays = None
    if fn is not None:
        extra = {"t0": sim.t0} if _takes_t0(fn) else {}
        arrays = fn(arm, controller, sim.q, sim.qd, n, sim.dt, sim.integrator, env, sim._m, sim.torque_limits,
                    substeps, **extra)
    events = []
    max_sub = 1
    if arrays is None:
        shape = (n + 1,) + sim.q.shape
        Q, QD, TAU, FC = (np.empty(shape) for _ in range(4))
        SAT = np.zeros(shape, dtype=bool)
        phase = getattr(controller, "phase", None)
        every = max(1, n // 100)
        for k in range(n):
            Q[k], QD[k], FC[k] = sim.q, sim.qd, sim.f_contact
            sim.step()
            TAU[k], SAT[k] = sim.tau, sim.saturated
            max_sub = max(max_sub, sim.substeps)
            new_phase = getattr(controller, "phase", None)
            if new_phase != phase:
                events.append((float(sim.t), str(new_phase)))
                phase = new_phase
            if callback is not None and (k + 1) % every == 0:
                callback(k + 1, n)
        Q[n], QD[n], FC[n] = sim.q, sim.qd, sim.f_contact
        if n % sim._m == 0:
            sim.command()
        TAU[n], SAT[n] = sim.tau, sim.saturated
    else:
        Q, QD, TAU, FC, SAT = (arrays[k] for k in ("q", "qd", "tau", "f_contact", "saturated"))
        max_sub = int(arrays.get("substeps", sim._auto_substeps()))
        events = list(arrays.get("events", []))
        if callback is not None:
            callback(n, n)
    fast_arm = None if fast is False else _kernels.load("arm")
    ee, ee_vel = fast_arm.ee_state(arm._pa, Q, QD) if fast_arm else _ee_state(arm.params, Q, QD)
    info = controller.describe() if controller is not None and hasattr(controller, "describe") else {}
    return Result(t=t, q=Q, qd=QD, tau=TAU, ee=ee, ee_vel=ee_vel, f_contact=FC, saturated=SAT, arm=arm,
                  dt=sim.dt, control_dt=sim.control_dt, integrator=sim.integrator, substeps=max_sub,
                  kinematic=kin, events=events, info=info)
