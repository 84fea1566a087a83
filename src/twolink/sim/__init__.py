"""Running the arm under a controller: :class:`Simulator` and :func:`simulate`.

The package has three parts:

* :mod:`twolink.sim.simulator`: :class:`Simulator`, the state and the
  controller ticks; its numpy loop is the reference of every run's rules;
* :mod:`twolink.sim.run`: :func:`simulate`, a whole run for a fixed time,
  returning a :class:`~twolink.result.Result` (arrays time-first);
* :mod:`twolink.sim.perturb`: :class:`Perturbations` (sensor noise, filter, delay, the
  motor's lag and noise, external torque profiles) and the numpy reference of their rules;
* :mod:`twolink.sim.fast`: the adapter that packs a simulator into arrays for
  the compiled kernels (:mod:`twolink._kernels.sim` for whole runs,
  :mod:`twolink._kernels.step` for chunks of steps) and unpacks their results.

Everything broadcasts over a leading batch axis: ``q0`` of shape ``(B, 2)``
and per-batch controller gains run ``B`` arms in lockstep.

Sign conventions: ``f_ext`` is the force the environment applies *to* the
end effector; ``Result.f_contact`` is the force the arm applies *to* the
environment (``-f_ext``), which is what a force sensor at a wall reads.

This package also re-exports the pieces a run is made of, so that
``twolink.sim`` stays the one place to import them from: :class:`Env`,
:class:`Wall`, :class:`Result`, :class:`SimulationError`, the integrators
and the stiffness guard.
"""

from __future__ import annotations

from ..env import Env, Wall, contact_force
from ..errors import SimulationError
from ..guard import (
    MAX_SUBSTEPS,
    QD_LIMIT,
    check_control_rate,
    choose_substeps,
    contact_rate,
    contact_substeps,
    control_rate,
    mass_bounds,
    stiffness_rate,
)
from ..integrators import INTEGRATORS, STEPPERS, check_integrator, step
from ..result import Result, kept_steps, record_bytes, record_every
from .perturb import Perturbations, gaussian_profile, random_gaussian_profile
from .run import RECORD_MEMORY_FRACTION, record_memory_limit, simulate
from .simulator import MAX_STEPS, Simulator, Snapshot

__all__ = ["simulate", "step", "Simulator", "Snapshot", "Result", "Env", "Wall", "SimulationError",
           "INTEGRATORS", "Perturbations", "gaussian_profile", "random_gaussian_profile",
           "stiffness_rate", "contact_rate", "control_rate", "choose_substeps",
           "check_control_rate", "mass_bounds", "MAX_SUBSTEPS", "QD_LIMIT", "record_memory_limit"]

# Names importable from twolink.sim before it became a package, kept for the modules and tests that use them.
_compat = (contact_force, contact_substeps, STEPPERS, check_integrator, kept_steps, record_bytes, record_every,
           RECORD_MEMORY_FRACTION, MAX_STEPS)
