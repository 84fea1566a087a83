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
* ``describe() -> dict`` gives the parameters for reports.

A *kinematic* controller (``kinematic = True``) does not produce torques: it
sets the state directly through ``advance(arm, t, q, qd, dt) -> (q, qd)``,
the state at ``t + dt``. No dynamics are simulated for it.

``arm`` passed to these methods is the simulated arm. A controller that uses
a model (``model=``) computes with that model instead, which lets a run show
what a wrong mass estimate does.
"""

from __future__ import annotations

import numpy as np

from .._validate import as_vec2, check_array
from ..arm import Arm, _coriolis_terms, _gravity_terms, _mass_terms

__all__ = ["Controller", "reachable_point", "goal_from_target"]


class Controller:
    """Base class; subclasses override :meth:`torque` (or :meth:`advance`)."""

    kinematic = False
    #: Current phase name, e.g. "move", "hold", "push"; recorded in Result.events.
    phase = "run"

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

    def describe(self) -> dict:
        """The controller's parameters as plain values."""
        return {"type": type(self).__name__}


# ------------------------------------------------------------------ helpers
def _gain(name, value, allow_zero=True):
    """A non-negative gain, scalar or per batch / per joint; returned as an array."""
    return check_array(name, value, 0.0, lo_open=not allow_zero)


def _cart_gain(name, value):
    """Cartesian gain: scalar(s) of shape (...) -> k I, or matrices of shape (..., 2, 2) (symmetric PSD)."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim >= 2 and arr.shape[-2:] == (2, 2):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        if not np.allclose(arr, np.swapaxes(arr, -1, -2), rtol=1e-12, atol=1e-12):
            raise ValueError(f"{name} as a 2x2 matrix must be symmetric, got {arr.tolist()}")
        if np.any(np.linalg.eigvalsh(arr) < -1e-12 * np.max(np.abs(arr), initial=1.0)):
            raise ValueError(f"{name} as a 2x2 matrix must be positive semi-definite, got {arr.tolist()}")
        return arr
    arr = _gain(name, arr)
    return arr[..., None, None] * np.eye(2)


def _norm2(mat) -> float:
    """Largest spectral norm over a batch of symmetric 2x2 matrices."""
    return float(np.max(np.abs(np.linalg.eigvalsh(mat)))) if np.size(mat) else 0.0


def _tf(value, name="tf"):
    return check_array(name, value, 0.0, lo_open=True, hint="(the motion's duration in s)")


def reachable_point(arm: Arm, p, limits=None):
    """The reachable point closest to ``p`` (m), shape (..., 2).

    Uses :func:`twolink.workspace.closest_reachable` (exact, honours joint
    limits) when that module is available; otherwise projects onto the
    annulus ``|l1 - l2| <= r <= l1 + l2`` around the base.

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
    p = as_vec2("target", p)
    if not np.all(np.isfinite(p)):
        raise ValueError(f"target must be finite, got {p.tolist()}")
    try:
        from ..workspace import closest_reachable
    except ImportError:  # pragma: no cover - the workspace module ships with the package
        closest_reachable = None
    if closest_reachable is not None:
        reach = closest_reachable(arm, p, limits=limits)
        return np.asarray(reach.point, dtype=float), np.asarray(reach.q, dtype=float)
    if limits is not None:  # pragma: no cover
        raise ValueError("joint limits need twolink.workspace.closest_reachable, which is not available")
    base = np.asarray(arm.base)
    d = p - base
    r = np.linalg.norm(d, axis=-1)
    lo, hi = arm.reach
    rc = np.clip(r, lo, hi)
    safe = r > 0.0
    unit = np.where(safe[..., None], d / np.where(safe, r, 1.0)[..., None], np.array([1.0, 0.0]))
    return base + unit * rc[..., None], None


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
    best = None
    best_cost = None
    for elbow in ("down", "up"):
        q = arm.ik(reached, elbow=elbow)
        q = q_ref + (q - q_ref + np.pi) % (2.0 * np.pi) - np.pi
        ok = limits.contains_q(q)
        cost = np.where(ok, np.sum((q - q_ref) ** 2, axis=-1), np.inf)
        if best is None:
            best, best_cost = q, cost
        else:
            take = cost < best_cost
            best = np.where(take[..., None], q, best)
            best_cost = np.minimum(cost, best_cost)
    q_goal = np.where(np.isfinite(best_cost)[..., None], best, np.broadcast_to(q_ws, best.shape))
    return reached, q_goal


def _jt(J, f):
    return np.einsum("...ji,...j->...i", J, f)


def _inverse_dynamics(p, q, qd, qdd):
    m11, m12, m22 = _mass_terms(p, q)
    c1, c2 = _coriolis_terms(p, q, qd)
    g1, g2 = _gravity_terms(p, q)
    return np.stack([m11 * qdd[..., 0] + m12 * qdd[..., 1] + c1 + g1,
                     m12 * qdd[..., 0] + m22 * qdd[..., 1] + c2 + g2], axis=-1)


def _gravity(p, q):
    return np.stack(_gravity_terms(p, q), axis=-1)


def _model_factor(arm: Arm, model: Arm | None) -> float:
    """How much faster a wrong model can make a computed-torque loop (mass ratio, >= 1)."""
    if model is None:
        return 1.0
    return max(1.0, model.m1 / arm.m1, model.m2 / arm.m2, arm.m1 / model.m1, arm.m2 / model.m2)


def _finite_point(name, value):
    arr = as_vec2(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite point (x, y), got {arr.tolist()}")
    return np.array(arr, dtype=float)

