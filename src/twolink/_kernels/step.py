"""Compiled chunks of :meth:`twolink.sim.Simulator.step` for one arm.

:meth:`Simulator.step <twolink.sim.Simulator.step>` hands its steps to the
adapter :func:`twolink.sim.fast.advance_simulator`. The interactive lab calls
``Simulator.step(k)`` with ``k`` of a few steps many times per frame and edits
the controller between calls (new targets, gains, rest point, drag point), so
the adapter asks the controller for its numbers (``kernel_spec``) afresh at
every call, runs the steps here (:func:`advance`) and hands everything back
(``Simulator.adopt``, the controller's ``kernel_update``).

:func:`advance` is :func:`twolink._kernels.loop.arm_loop`, the loop of a whole
run of one arm, as a chunk: the per-step law of every controller is the one of
its ``torque`` method, from :mod:`twolink._kernels.laws`, and an arm's steps
have the same bits as in :func:`twolink._kernels.sim.run`; results equal the
numpy reference loop to rounding (tests/test_step_paths.py checks 1e-12).

A controller whose law cannot be compiled but which holds its torque between
calls (a user's law at its own period, ``UserController.held_torque``) gets
the steps between those calls with the kind ``HELD_TORQUE``, whose tick
applies the held torque.

The kernel stops early, and the reference loop takes the remaining steps,

* after a controller tick that changed the phase (the adapter then hands
  the new phase back and runs the stiffness guard for it before going on),
* before a step that diverges, with the controller's state from before that
  step's tick, so that the reference redoes the step and raises
  :class:`twolink.SimulationError` itself.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from . import JIT_OPTIONS
from .layout import EV_SIZE
from .loop import arm_loop, no_perturbations

__all__ = ["advance"]

_OPT = JIT_OPTIONS


@nb.njit(**_OPT)
def advance(P, PM, W, C, REF, PL, R, S):
    """Run up to ``R[R_K1] - R[R_K0]`` steps from step index ``R[R_K0]``; returns the steps run, ``S`` updated.

    :func:`~twolink._kernels.loop.arm_loop` as a chunk: it stops after a controller tick that
    changed the phase and before a step that diverges (``S[S_STATUS]``: DONE, PHASE_CHANGED,
    DIVERGED), and records nothing.

    Parameters (all trusted; layouts in :mod:`twolink._kernels.layout`)
    ---------------------------------------------------------------------
    P, PM : (P_SIZE,) packed parameters of the simulated arm and of the controller's model.
    W : (n_walls, W_SIZE) wall table.
    C : (1, nc) the constants of the kind ``R[R_KIND]`` (HELD_TORQUE: the torque to apply at every tick).
    REF : unused table; PL : (1, PL_SIZE) the quintic plan (see :func:`twolink._kernels.laws.reference`).
    R : (R_SIZE,) the settings: kind, integrator, the first step ``R_K0`` and the end ``R_K1`` (also in
        ``R_N``: a chunk has no last row), period in steps, the substeps the guard chose for ticks in this
        call, step and the simulator's start time (s; tick time ``t0 + k dt`` as in the reference),
        divergence limit, torque limits (inf for none).
    S : (S_SIZE,) one arm's state in and out: the ``X_`` rows (q, qd, tau, f_contact sensed by the arm,
        saturated 0/1, integral), the phase code and the substeps in effect; out: whether a tick ran,
        the status, the sensed force of the last tick.
    """
    # (No rows, no events: a chunk records neither. Made here: arguments cost more to pass than to make.)
    none = np.empty((0, 1, 2))
    rec = (none, none, none, none, np.empty((0, 1, 2), dtype=np.bool_))
    pt = no_perturbations(R)
    _status, done = arm_loop((P, PM, W), (C, REF, PL), R, S.reshape((S.shape[0], 1)), 0,
                             (np.empty(EV_SIZE, np.int64), rec), True, pt, False)
    return done
