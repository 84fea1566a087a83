"""The kernel modules, one record each: every table about them derives from :data:`KERNELS`.

A new kernel module is one line here (its name, what it costs, which
workload of :mod:`twolink.warmup` compiles it) and that workload function.
No numba, no file access: importing this is free.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["Kernel", "KERNELS", "MODULES", "COMPILE_SECONDS", "NUMPY_SECONDS", "record"]


class Kernel(NamedTuple):
    """One kernel module, ``twolink._kernels.<name>``.

    Attributes
    ----------
    name : str
        The module's name inside :mod:`twolink._kernels`.
    compile_seconds : float
        A cold compile of the module alone on the 2-core development VM (s), for
        the "auto" policy and the "compiling ... (~N s)" line (docs/performance.md).
    numpy_seconds : float
        The numpy reference's time per unit of ``work`` (s), for the "auto" policy (the Gymnasium
        environments load without a work estimate: theirs is for reference).
    unit : str
        What one unit of ``work`` is, as the callers of :func:`~twolink._kernels.load` count it.
    workload : str
        The function of :mod:`twolink.warmup` that calls every signature the public paths use.
    """

    name: str
    compile_seconds: float
    numpy_seconds: float
    unit: str
    workload: str


# In the order `twolink warmup` compiles them.
KERNELS = (
    Kernel("arm", 5.0, 3e-7, "state", "warm_arm"),
    Kernel("sim", 20.0, 5e-4, "arm-step", "warm_sim"),
    Kernel("step", 15.0, 5e-4, "arm-step", "warm_step"),
    Kernel("sweep", 40.0, 2e-5, "arm-step", "warm_sweep"),   # (the batch loop with its wall and libm paths)
    Kernel("envs", 10.0, 1e-5, "env-step", "warm_envs"),
)

MODULES = tuple(k.name for k in KERNELS)
COMPILE_SECONDS = {k.name: k.compile_seconds for k in KERNELS}
NUMPY_SECONDS = {k.name: k.numpy_seconds for k in KERNELS}


def record(name: str) -> Kernel:
    """The record of kernel module ``name``; ValueError naming the choices for an unknown one."""
    for k in KERNELS:
        if k.name == name:
            return k
    raise ValueError(f"kernel must be one of {', '.join(MODULES)}, got {name!r}")
