"""The stiffness guard: how many substeps a run needs, and which gains it refuses.

Two kinds of stiffness can break a fixed-step run. Contacts act inside the
integrator, so a stiff wall gets physics substeps (:func:`contact_substeps`,
:func:`choose_substeps` of :func:`contact_rate`). Friction is part of it:
sticking friction is a damper that grows with the normal force, so its rate
is counted from a force bound known before the force builds up (the
controller's ``contact_force_bound()``), and from twice the current force.
A controller's gains act through a torque held over its period, which
substeps cannot help, so gains too stiff for the period are refused
(:func:`check_control_rate` from :func:`control_rate`).
Both rates are bounds over every configuration, from the arm's smallest
inertias (:func:`mass_bounds`). The joints' own friction (``Arm.b1 ... cf2``)
is left out on purpose: the viscous part is far from stiff for any physical
arm, and the smoothed Coulomb law is stiff only in a band of width about
0.01 rad/s around rest, where its torque saturates at ``cf pi / 2``, so a
step too long for its slope chatters inside that band instead of diverging;
substepping it would also make runs differ from the RealAIGym benchmark,
which steps the same law with plain RK4 at its 2 ms. :data:`QD_LIMIT` is the joint rate beyond
which a run counts as diverged.
"""

from __future__ import annotations

import math

import numpy as np

from . import _model
from .arm import Arm
from .env import V_EPS, Env

__all__ = ["mass_bounds", "contact_rate", "friction_force", "contact_substeps", "control_rate", "stiffness_rate",
           "choose_substeps",
           "check_control_rate", "MAX_SUBSTEPS", "STEP_LIMIT", "CONTROL_LIMIT", "QD_LIMIT"]

# Largest |lambda| * h per substep before the guard subdivides the step. RK4 is
# stable to about 2.8 on both axes; 1.0 keeps its error per step small too.
STEP_LIMIT = {"rk4": 1.0, "semi-implicit-euler": 0.5, "dop853": math.inf}
MAX_SUBSTEPS = 64
CONTROL_LIMIT = 2.0  # largest rate * control_dt a held (sampled) control law tolerates
QD_LIMIT = 1e4       # rad/s; beyond this a run is treated as diverged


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
    return _model.mass_bounds(arm.params)


def friction_force(env: Env | None, f_contact=None, f_bound: float = 0.0) -> float:
    """The normal force (N) the friction part of the guard counts with: ``max(2 |f_contact|, f_bound)``.

    Twice the current contact force leaves room for it to grow before the
    next controller tick; ``f_bound`` (a controller's
    ``contact_force_bound()``) holds from the start, before the force builds up.
    0 for smooth walls.
    """
    if env is None or not env.walls or env.friction <= 0.0:
        return 0.0
    fmax = 0.0
    if f_contact is not None:
        fmax = float(np.max(np.linalg.norm(np.asarray(f_contact, dtype=float), axis=-1), initial=0.0))
    return max(2.0 * fmax, float(f_bound))


def contact_rate(arm: Arm, env: Env | None, f_contact=None, f_bound: float = 0.0) -> float:
    """Fastest rate of the contacts that the integrator has to resolve (1/s).

    ``max(sqrt(sum k / m), sum c / m)`` with ``m`` the arm's smallest
    effective end-effector mass over all configurations: an upper bound on
    the modulus of the contact's eigenvalues. Regularised Coulomb friction
    acts like a damper of ``mu f_n / v_eps`` while sticking; it counts with
    the normal force of :func:`friction_force`: twice the current contact
    force ``f_contact`` (N), or the bound ``f_bound`` (N) if that is larger.
    """
    if env is None or not env.walls:
        return 0.0
    w2, gam = env.rates(arm)
    fn = friction_force(env, f_contact, f_bound)
    if fn > 0.0:
        gam += env.friction * fn / V_EPS * mass_bounds(arm)[1]
    return max(math.sqrt(w2), gam)


def contact_substeps(arm: Arm, env: Env | None, dt: float, integrator: str = "rk4", f_contact=None,
                     controller=None, max_substeps: int = MAX_SUBSTEPS, *, f_bound: float | None = None) -> int:
    """Substeps per ``dt`` for the contacts: :func:`choose_substeps` of :func:`contact_rate`.

    With friction the normal force counted is the larger of twice
    ``f_contact`` and the controller's bound on the force it presses with:
    ``f_bound`` (N) if given (the simulator passes the one its controller's
    capabilities resolved), else ``controller.contact_force_bound()`` (a
    :class:`~twolink.control.Controller` declares it), else 0.

    Raises
    ------
    ValueError
        If more than ``max_substeps`` would be needed; with friction the
        message names the friction coefficient and the force it counted.
    """
    if f_bound is None:
        f_bound = 0.0 if controller is None else float(controller.contact_force_bound())
    rate = contact_rate(arm, env, f_contact, f_bound)
    try:
        return choose_substeps(rate, dt, integrator, max_substeps)
    except ValueError:
        fn = friction_force(env, f_contact, f_bound)
        limit = STEP_LIMIT[integrator]
        if fn <= 0.0 or contact_rate(arm, env) * dt > limit * max_substeps:
            raise   # the wall is too stiff without its friction
        # The largest friction coefficient the substeps allow at this dt (from the damping rate's budget).
        w2, gam = env.rates(arm)
        mu_max = max(limit * max_substeps / dt - gam, 0.0) * V_EPS / (fn * mass_bounds(arm)[1])
        raise ValueError(
            f"friction mu = {env.friction:g} is too stiff for dt = {dt:g} s at a contact force of {fn:.4g} N: "
            f"sticking friction acts as a damper of mu f / v_eps = {env.friction * fn / V_EPS:.4g} N s/m, whose "
            f"rate {rate:.4g} 1/s needs {_count(rate * dt / limit)} substeps (> max_substeps = {max_substeps}); "
            f"use {_dt_hint(limit, rate)} or friction mu <= {mu_max:.3g}") from None


def control_rate(arm: Arm, controller, *, kinematic: bool | None = None) -> float:
    """Fastest closed-loop rate a controller's gains create (1/s), from ``controller.rates(arm)``.

    0 for no controller or a kinematic one: ``kinematic`` if given (the
    simulator passes its controller's resolved capability), else the
    controller's declared ``kinematic`` attribute.
    """
    if controller is None or (controller.kinematic if kinematic is None else kinematic):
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
    limit = STEP_LIMIT[integrator]
    if not math.isfinite(limit) or rate * dt <= limit:
        return 1
    ratio = rate * dt / limit     # compared as a float: a wall of stiffness 1e308 makes it inf
    if not ratio <= max_substeps:
        raise ValueError(f"the run is too stiff for dt = {dt:g} s: its fastest contact rate {rate:.4g} 1/s needs "
                         f"{_count(ratio)} substeps (> max_substeps = {max_substeps}); use {_dt_hint(limit, rate)} "
                         "or lower the contact stiffness")
    return math.ceil(ratio)


def _count(ratio: float) -> str:
    """``ceil(ratio)`` for a message, without an OverflowError when the ratio is inf."""
    if not math.isfinite(ratio):
        return "over 1e+308"
    return str(math.ceil(ratio)) if ratio < 1e9 else f"{ratio:.3g}"


def _dt_hint(limit: float, rate: float) -> str:
    """``dt <= ...`` for a message; a rate of inf or near it has no usable step."""
    dt = limit / rate
    return f"dt <= {dt:.3g} s" if dt > 0.0 and math.isfinite(dt) and rate < 1e300 else "a smaller dt"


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
    if rate * control_dt > CONTROL_LIMIT:
        raise ValueError(f"the controller gains are too stiff for a control period of {control_dt:g} s: their "
                         f"fastest closed-loop rate {rate:.4g} 1/s needs dt (and control_dt) <= "
                         f"{CONTROL_LIMIT / rate:.3g} s; lower the gains (k, b, kp, kd, ki) or the time step")
