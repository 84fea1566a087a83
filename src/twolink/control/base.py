"""The controller interface and the helpers the controllers share.

A controller is a small object with explicit parameters and only the state
it needs (a plan, an integral term, a phase). The simulator drives it:

* ``reset(arm, t, q, qd)`` starts (or restarts) it at time ``t`` from the
  state ``(q, qd)``; plans are made here, from the measured state.
* ``torque(arm, t, q, qd, f_contact, dt) -> tau`` is called once per
  controller period ``dt`` and returns the motor torque command (N m),
  shape ``(..., 2)``. ``f_contact`` is the measured force the arm exerts on
  the environment (N), zero without contact.
* ``rates(arm) -> (omega2, gamma)`` bounds the closed loop's squared
  frequency (1/s^2) and damping rate (1/s) for the stiffness guard.
* ``contact_force_bound() -> float`` bounds the normal force (N) it will
  press a wall with (0 if it does not aim to touch one); the guard sizes the
  substeps of a rough wall from it before that force builds up.
* ``describe() -> dict`` gives the parameters for reports.

A *kinematic* controller (``kinematic = True``) does not produce torques: it
sets the state directly through ``advance(arm, t, q, qd, dt) -> (q, qd)``,
the state at ``t + dt``. No dynamics are simulated for it.

``arm`` passed to these methods is the simulated arm. A controller that uses
a model (``model=``) computes with that model instead, which lets a run show
what a wrong mass estimate does.

Optional capabilities, declared here with their defaults and looked at once,
when a controller is assigned to a simulator (:func:`capabilities`):

* ``kinematic`` (above);
* ``phase``, the current phase name, recorded in ``Result.events``;
* ``plan``, the controller's reference plan (an object with ``eval(t)``) or
  None; the whole-run loop samples a plan it cannot evaluate itself;
* ``model``, the arm the controller computes with (None: the simulated arm);
* ``held_torque(t) -> tau or None``: a controller that holds its last torque
  between calls of a law that cannot be compiled (a user's law at its own
  period) says so; None (the default) for the others;
* ``sense(f_contact)``: takes the sensed contact force of the ticks that the
  compiled stepper ran under a held torque; None by default.

The built-in controllers also describe themselves to the compiled loops:
``kernel_spec(batch_shape)`` packs their numbers in the layouts of
:mod:`twolink._kernels.layout` (one method per controller, used by the
whole-run loop and by the lab's stepper alike), and ``kernel_update`` takes
back the phase and integral a compiled loop advanced. A controller without a
spec (the default, and any subclass that may change the law) always runs in
numpy.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from .. import _model
from .._kernels import layout as L
from .._validate import as_vec2, check_array
from ..arm import Arm

__all__ = ["Controller", "KernelSpec", "Capabilities", "capabilities", "reachable_point", "goal_from_target"]


class KernelSpec(NamedTuple):
    """A controller's numbers for the compiled loops (layouts in :mod:`twolink._kernels.layout`).

    Attributes
    ----------
    kind : int
        Controller kind code (``COMPUTED_TORQUE``, ...).
    C : ndarray, shape (B, n)
        One row of constants per arm, in the kind's column layout.
    PL : ndarray, shape (B, PL_SIZE), or None
        The quintic plan per arm; None when the controller follows no plan the
        kernels can evaluate (then the whole-run loop samples ``plan`` in numpy).
    phase : int
        Current phase code (same for every arm).
    integral : ndarray, shape (B, 2)
        Current integral terms.
    """

    kind: int
    C: np.ndarray
    PL: np.ndarray | None
    phase: int
    integral: np.ndarray


class Controller:
    """Base class; subclasses override :meth:`torque` (or :meth:`advance`)."""

    #: True for a controller that sets the state itself (``advance``) instead of producing torques.
    kinematic = False
    #: Current phase name, e.g. "move", "hold", "push"; recorded in Result.events.
    phase = "run"
    #: Kind code of the compiled law (:mod:`twolink._kernels.layout`), or None.
    kernel_kind = None
    #: The reference plan being followed (``eval(t) -> (q, qd, qdd)``), or None.
    plan = None
    #: ``held_torque(t) -> tau or None`` for a controller that holds a torque between calls of its law
    #: (see :meth:`twolink.control.UserController.held_torque`); None: it does not.
    held_torque = None
    #: ``sense(f_contact)`` takes the contact force (N) of ticks run without calling :meth:`torque`; None: unused.
    sense = None

    def __init__(self, model: Arm | None = None):
        if model is not None and not isinstance(model, Arm):
            raise ValueError(f"model must be a twolink.Arm or None, got {type(model).__name__}")
        self.model = model

    def _model(self, arm: Arm) -> Arm:
        return self.model if self.model is not None else arm

    def reset(self, arm: Arm, t: float, q, qd) -> None:
        """Start at time ``t`` (s) from joint angles ``q`` (rad) and rates ``qd`` (rad/s), shape (..., 2)."""

    def torque(self, arm: Arm, t: float, q, qd, f_contact, dt: float):
        """Motor torque command (N m), shape (..., 2)."""
        raise NotImplementedError

    def rates(self, arm: Arm) -> tuple[float, float]:
        """``(omega2, gamma)``: closed-loop squared frequency (1/s^2) and damping rate (1/s) bounds."""
        return (0.0, 0.0)

    def contact_force_bound(self) -> float:
        """Largest normal contact force (N) the controller aims to press with; 0: it does not push on purpose.

        With Coulomb friction the stiffness guard chooses the substeps from
        this bound at the start of a run, before the force builds up.
        """
        return 0.0

    def describe(self) -> dict:
        """The controller's parameters as plain values."""
        return {"type": type(self).__name__}

    # ------------------------------------------------------------ kernels
    def kernel_spec(self, batch_shape: tuple) -> KernelSpec | None:
        """The controller's current numbers for the compiled loops, or None to run in numpy.

        Parameters
        ----------
        batch_shape : tuple
            The simulator's batch shape (``()`` for one arm).
        """
        return None

    def kernel_update(self, phase: int, integral, ticked: bool) -> None:
        """Take back what a compiled loop advanced.

        Parameters
        ----------
        phase : int
            The phase code reached.
        integral : ndarray, shape (2,), or None
            The integral terms reached (one arm), or None if not tracked.
        ticked : bool
            Whether a controller tick ran (the integral only moves at ticks).
        """
        if self.kernel_kind is not None:
            self.phase = L.PHASES[self.kernel_kind][phase]

    def kernel_reason(self) -> str:
        """Why this controller's law runs in numpy ("" when it has a compiled one).

        A subclass of a built-in controller runs in numpy, since the compiled law is the built-in
        class's own and the subclass may change it; the reason names the class and what it overrides.
        """
        return _kernel_reason(type(self))

    def _compiled(self, cls) -> bool:
        """Whether the compiled law of ``cls`` is this controller's: True for ``cls`` itself, not a subclass."""
        return type(self) is cls

    def _kernel_tables(self, key: tuple, build):
        """``build()`` (the constants and plan tables), made again only when an object in ``key`` changes.

        ``key`` holds the very objects the tables are made from (gain arrays, which the
        controllers keep read-only, the plan, floats). The lab's stepper asks for the
        tables at every call, and building them each time cost more than the steps.
        """
        cached = self.__dict__.get("_tables_cache")
        if cached is not None and len(cached[0]) == len(key) and all(a is b for a, b in zip(cached[0], key)):
            return cached[1]
        tables = build()
        self._tables_cache = (key, tables)
        return tables


@functools.lru_cache(maxsize=256)
def _kernel_reason(cls) -> str:
    """:meth:`Controller.kernel_reason` of the class ``cls`` (a class's answer never changes: cached,
    since the lab assigns controllers to its simulator around every step)."""
    own = next((c for c in cls.__mro__ if "kernel_spec" in vars(c)), Controller)
    if own is Controller:
        return f"{cls.__name__} has no compiled law"
    if cls is own:
        return ""
    changed = [name for name in ("torque", "reset", "kernel_spec") if getattr(cls, name) is not getattr(own, name)]
    what = f"overrides {own.__name__}.{changed[0]}" if changed else f"is a subclass of {own.__name__}"
    return f"{cls.__name__} {what}; the compiled law is {own.__name__}'s own"


class Capabilities(NamedTuple):
    """What a simulator may do with a controller, read once when it is assigned (:func:`capabilities`).

    Attributes
    ----------
    kinematic : bool
        The controller sets the state (``advance``); no dynamics are simulated.
    held_torque : callable or None
        ``held_torque(t) -> tau or None`` (see :class:`Controller`).
    sense : callable or None
        ``sense(f_contact)``.
    kernel_spec : callable or None
        ``kernel_spec(batch_shape) -> KernelSpec or None``; None where no compiled law exists.
    kernel_update : callable or None
        ``kernel_update(phase, integral, ticked)``.
    reason : str
        Why the law runs in numpy ("" when it may run compiled); see :meth:`Controller.kernel_reason`.
    contact_force_bound : callable or None
        ``contact_force_bound() -> float`` (see :meth:`Controller.contact_force_bound`); None: 0 N, it does
        not push on purpose. The stiffness guard gets its value from the simulator.
    """

    kinematic: bool
    held_torque: object
    sense: object
    kernel_spec: object
    kernel_update: object
    reason: str
    contact_force_bound: object = None


PASSIVE_CAPABILITIES = Capabilities(False, None, None, None, None, "")


def capabilities(ctrl) -> Capabilities:
    """The :class:`Capabilities` of ``ctrl`` (a :class:`Controller`, or None for a passive arm).

    The one place that looks at which of the optional hooks a controller has.
    """
    if ctrl is None:
        return PASSIVE_CAPABILITIES
    reason = ctrl.kernel_reason() if isinstance(ctrl, Controller) else f"{type(ctrl).__name__} has no compiled law"
    kinematic = bool(getattr(ctrl, "kinematic", False))
    if kinematic:
        reason = f"{type(ctrl).__name__} is kinematic: it sets the state itself, no dynamics to compile"
    spec = getattr(ctrl, "kernel_spec", None) if not reason else None
    bound = getattr(ctrl, "contact_force_bound", None)
    return Capabilities(kinematic, getattr(ctrl, "held_torque", None), getattr(ctrl, "sense", None), spec,
                        getattr(ctrl, "kernel_update", None), reason, bound if callable(bound) else None)


# ------------------------------------------------------------------ helpers
def _frozen(arr):
    arr = np.array(arr, dtype=float)
    arr.flags.writeable = False
    return arr


def check_gain(name, value, allow_zero=True):
    """A non-negative gain, scalar or per batch / per joint; returned as a read-only array (a copy)."""
    return _frozen(check_array(name, value, 0.0, lo_open=not allow_zero))


def check_cartesian_gain(name, value):
    """Cartesian gain: scalar(s) of shape (...) -> k I, or matrices of shape (..., 2, 2) (symmetric PSD)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim >= 2 and arr.shape[-2:] == (2, 2):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        if not np.allclose(arr, np.swapaxes(arr, -1, -2), rtol=1e-12, atol=1e-12):
            raise ValueError(f"{name} as a 2x2 matrix must be symmetric, got {arr.tolist()}")
        if np.any(np.linalg.eigvalsh(arr) < -1e-12 * np.max(np.abs(arr), initial=1.0)):
            raise ValueError(f"{name} as a 2x2 matrix must be positive semi-definite, got {arr.tolist()}")
        return _frozen(arr)
    arr = check_gain(name, arr)
    return _frozen(arr[..., None, None] * np.eye(2))


def spectral_norm(mat) -> float:
    """Largest spectral norm over a batch of symmetric 2x2 matrices."""
    return float(np.max(np.abs(np.linalg.eigvalsh(mat)))) if np.size(mat) else 0.0


def check_duration(value, name="tf"):
    """A motion duration (s), > 0, scalar or per batch."""
    return check_array(name, value, 0.0, lo_open=True, hint="(the motion's duration in s)")


def check_finite_point(name, value):
    """A finite point or batch of points, shape (..., 2) (m or rad)."""
    arr = as_vec2(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite point (x, y), got {arr.tolist()}")
    return _frozen(arr)


def model_factor(arm: Arm, model: Arm | None) -> float:
    """How much faster a wrong model can make a computed-torque loop (mass ratio, >= 1)."""
    if model is None:
        return 1.0
    return max(1.0, model.m1 / arm.m1, model.m2 / arm.m2, arm.m1 / model.m1, arm.m2 / model.m2)


def per_arm(value, batch_shape, width: int):
    """``value`` broadcast to ``batch_shape + (width,)`` as a (B, width) float array, or None if it does not fit."""
    arr = np.asarray(value, dtype=float)
    if not batch_shape and arr.ndim <= 1 and arr.size in (1, width):
        # One arm (the lab's stepper asks at every call): a scalar or one value per column, without broadcast_to.
        return arr.reshape(1, width) if arr.size == width else np.full((1, width), arr.item())
    B = int(np.prod(batch_shape)) if batch_shape else 1
    try:
        return np.broadcast_to(np.asarray(value, dtype=float), tuple(batch_shape) + (width,)).reshape(B, width)
    except ValueError:
        return None


def reachable_point(arm: Arm, p, limits=None):
    """The reachable point closest to ``p`` (m), shape (..., 2).

    Uses :func:`twolink.workspace.closest_reachable`, which is exact and
    honours joint limits.

    Parameters
    ----------
    arm : Arm
    p : array_like, shape (..., 2)
        Desired point (m).
    limits : JointLimits, optional
        Joint limits.
    """
    return _closest(arm, p, limits)[0]


def _closest(arm, p, limits):
    from ..workspace import closest_reachable

    p = as_vec2("target", p)
    if not np.all(np.isfinite(p)):
        raise ValueError(f"target must be finite, got {p.tolist()}")
    reach = closest_reachable(arm, p, limits=limits)
    return np.asarray(reach.point, dtype=float), np.asarray(reach.q, dtype=float)


def goal_from_target(arm: Arm, target, q_ref, limits=None):
    """Clamp a Cartesian target into reach and solve IK on the branch nearest ``q_ref``.

    Without joint limits the nearest of the two IK branches is taken,
    unwrapped next to ``q_ref`` (so no joint turns more than half a turn).
    With limits, the nearest branch that satisfies them is taken, else the
    solution the workspace search returned.

    Returns
    -------
    reached : ndarray, shape (..., 2)
        The reachable point used (m).
    q_goal : ndarray, shape (..., 2)
        Joint angles that reach it (rad).
    """
    reached, q_ws = _closest(arm, target, limits)
    q_ref = np.asarray(q_ref, dtype=float)
    if limits is None:
        return reached, arm.ik_near(reached, q_ref)
    branches = [arm.ik(reached, elbow=elbow) for elbow in ("down", "up")]
    best, cost = _model.nearest_branch(branches, q_ref, allowed=limits.contains_q)
    q_goal = np.where(np.isfinite(cost)[..., None], best, np.broadcast_to(q_ws, best.shape))
    return reached, q_goal
