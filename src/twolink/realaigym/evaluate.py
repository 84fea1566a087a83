"""The RealAIGym v2 simulation protocol for a twolink controller: one nominal run, scored."""

from __future__ import annotations

import math

import numpy as np

from ..sim import simulate
from .convention import to_benchmark
from .criteria import score
from .presets import arm as benchmark_arm
from .protocol import DT, SYSTEMS, T_FINAL, TORQUE_LIMIT

__all__ = ["evaluate", "best_controller", "run_limits", "Q0", "PASSIVE_LIMIT", "BEST_SETTINGS"]

#: The limit (N m) the simulator is given for the passive joint: 0, the benchmark's passive joint (a zero
#: torque limit makes a joint passive). The controllers put exactly 0 there themselves as well.
PASSIVE_LIMIT = 0.0

#: The :class:`~twolink.control.TVLQR` settings of :func:`best_controller`, per system, chosen for the
#: robustness battery and for pushes (docs/underactuated.md, "The battery") without moving the nominal
#: run (the same swing-up; the upright LQR and the fallback thresholds act only off the nominal):
#:
#: * acrobot: a softer upright LQR (``R_up`` 20 instead of 1, rate weights 3 instead of 1), which
#:   tolerates a measurement delay of up to ~26 ms instead of ~12 ms and more rate noise; the
#:   re-swing only when the arm is 2 rad or 10 rad/s off the nominal (default 1 rad, 6 rad/s:
#:   under model errors tracking often still recovers from what trips those);
#: * both: balance gives way to re-swinging only past 30 rho (default 3: noisy rates and pushes trip
#:   3 rho while the saturated LQR still catches the arm, and the re-swing rarely comes back in time;
#:   much higher levels never re-swing and lose the pushes that do throw the arm off).
#:
#: Checked on seeds 0 to 5 of the battery's random criteria and on seeded pushes in the lab's way
#: (both joints), not tuned to seed 0.
BEST_SETTINGS = {
    "acrobot": {"R_up": 20.0, "Q_up": (10.0, 10.0, 3.0, 3.0), "fallback_error": (2.0, 10.0),
                "fallback_level": 30.0},
    "pendubot": {"fallback_level": 30.0},
}

#: The start, hanging at rest, in twolink's angles (rad): the benchmark's X0 = 0.
Q0 = (-math.pi / 2, 0.0)


def run_limits(system: str, passive: float = 0.0) -> tuple[float, float]:
    """The torque limits ``(joint 1, joint 2)`` (N m) a run of ``system`` uses.

    ``passive`` is the limit given to the passive joint: 0 (the benchmark's,
    :data:`SYSTEMS`) once :func:`twolink.simulate` takes a passive joint, or
    the active joint's 6 N m for a simulator that does not yet (the
    controllers put exactly 0 there themselves, so the run is the same).
    """
    if system not in SYSTEMS:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {system!r}")
    return tuple(TORQUE_LIMIT if lim > 0.0 else float(passive) for lim in SYSTEMS[system])


def evaluate(controller, system: str = "acrobot", *, arm=None, duration: float = T_FINAL,
             passive_limit: float | None = None):
    """Run ``controller`` in the RealAIGym protocol and score it.

    Start hanging at rest (benchmark ``X0 = 0``, twolink ``q = (-pi/2, 0)``),
    RK4 at ``dt = 0.002`` s with one step per sample and the controller called
    every step, for 10 s, ``|tau| <= 6`` N m on the active joint.

    Parameters
    ----------
    controller : Controller
        The law; it must put 0 on the passive joint (the result's torques are
        checked).
    system : {"acrobot", "pendubot"}
    arm : Arm, optional
        The simulated arm; default :func:`twolink.realaigym.arm`.
    duration : float
        Run length (s), default 10.
    passive_limit : float, optional
        Torque limit of the passive joint in the simulator (N m); default 0
        when the simulator accepts it, else 6 (see :func:`run_limits`).

    Returns
    -------
    scores : dict
        :func:`twolink.realaigym.score` of the run.
    result : Result
        The twolink run (twolink's angles); ``to_benchmark(result.q, result.qd)``
        and ``result.tau`` are what was scored.

    Raises
    ------
    ValueError
        For an unknown system, or a controller that drives the passive joint.
    """
    limits = run_limits(system, PASSIVE_LIMIT if passive_limit is None else passive_limit)
    passive = 0 if system == "acrobot" else 1
    res = simulate(benchmark_arm() if arm is None else arm, controller, q0=Q0, qd0=(0.0, 0.0),
                   duration=duration, dt=DT, integrator="rk4", torque_limits=limits, substeps=1)
    if np.any(res.tau[:, passive] != 0.0):
        raise ValueError(f"the controller drives the passive joint {passive + 1} of the {system} "
                         f"(max |tau| {np.max(np.abs(res.tau[:, passive])):g} N m); it must be 0")
    X = to_benchmark(res.q, res.qd)
    return score(res.t, X, res.tau), res


def best_controller(system: str):
    """twolink's best controller for ``system`` in this protocol (what ``twolink realaigym run`` runs).

    Returns
    -------
    Controller
        A fresh :class:`twolink.control.TVLQR` along the system's shipped
        iLQR swing-up (:func:`twolink.realaigym.trajectory`), balancing with
        the upright LQR at its end and re-swinging by energy pumping when
        thrown off, with the system's :data:`BEST_SETTINGS`
        (docs/underactuated.md gives its scores, nominal and robustness).
    """
    from ..control.tvlqr import TVLQR
    from .trajectories import trajectory

    if system not in SYSTEMS:
        raise ValueError(f"system must be one of {sorted(SYSTEMS)}, got {system!r}")
    return TVLQR(trajectory(system), system, **BEST_SETTINGS[system])
