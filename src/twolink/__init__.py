"""twolink: a toolkit and interactive lab for the planar two-link (2R) arm.

The core (:class:`Arm`, angle conversions) is imported eagerly; everything
else loads on first use, so ``import twolink`` stays light and never pulls in
matplotlib or pygame.
"""

from __future__ import annotations

import importlib

from ._version import __version__
from .angles import (
    deg_from_rad,
    rad_from_deg,
    to_absolute,
    to_relative,
    torque_to_absolute,
    torque_to_relative,
    wrap_angle,
)
from .arm import Arm, UnreachableError

# name -> module that defines it; resolved lazily by __getattr__ (PEP 562).
_LAZY = {
    # simulation
    "simulate": "twolink.sim",
    "Result": "twolink.sim",
    "Env": "twolink.sim",
    "Wall": "twolink.sim",
    "SimulationError": "twolink.sim",
    # trajectories
    "trajectory": "twolink.trajectory",
    # controllers
    "control": "twolink.control",
    "Controller": "twolink.control",
    "UserController": "twolink.control",
    "KinematicFollower": "twolink.control",
    "ComputedTorque": "twolink.control",
    "PDGravity": "twolink.control",
    "Impedance": "twolink.control",
    "WallPush": "twolink.control",
    "LQR": "twolink.control",
    # gain sweeps
    "sweep": "twolink.sweep",
    "spring_sweep": "twolink.sweep",
    # workspace
    "workspace": "twolink.workspace",
    "JointLimits": "twolink.workspace",
    "closest_reachable": "twolink.workspace",
    # config
    "load_config": "twolink.config",
    # your own code
    "check": "twolink.check",
    # the RealAIGym benchmark
    "realaigym": "twolink.realaigym",
}

__all__ = [
    "__version__",
    "Arm",
    "UnreachableError",
    "to_absolute",
    "to_relative",
    "torque_to_absolute",
    "torque_to_relative",
    "wrap_angle",
    "rad_from_deg",
    "deg_from_rad",
    *_LAZY,
]


def __getattr__(name):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'twolink' has no attribute {name!r}")
    mod = importlib.import_module(module)
    value = mod if module.rsplit(".", 1)[-1] == name else getattr(mod, name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
