"""Compile the fast kernels before anyone waits for them.

numba compiles a kernel the first time it is called with a new type
signature, and keeps the machine code on disk. :func:`warm` makes those first
calls ahead of time: it runs, for each kernel module, a few tiny workloads
through the same public paths the CLI and the lab use (``simulate``,
``Simulator.step``, ``spring_sweep``, ``Arm.forward_dynamics``, the Gymnasium
environments' reset and step), so that every signature they need is compiled
and cached. Each kernel module's workload is named in its record
(:mod:`twolink._kernels.registry`). ``twolink warmup`` calls it
with a progress bar; the lab calls it in a subprocess (to compile) and then
in a thread (to load the cache) while it runs on the numpy reference:
:class:`Background`.

:func:`by_cost` is the "auto" policy the CLI runs its commands under: small
work on a cold cache runs on numpy, and a compile is announced on one line
(see :func:`twolink._kernels.load`).
"""

from __future__ import annotations

import os
import sys
import threading
import time

from . import _kernels

# numpy, subprocess and tempfile load with the work that needs them: the CLI imports this module for
# `by_cost` before every command.

__all__ = ["KERNELS", "warm", "cached", "cache_dir", "compile_estimate", "by_cost", "background_policy",
           "Background", "available", "load_for", "warmed"]

KERNELS = _kernels.MODULES   # from the one record per module (twolink._kernels.registry)


def available() -> bool:
    """Whether the fast paths are on (``TWOLINK_JIT`` is not 0) and numba is installed."""
    return _kernels.available()


def cached(names=KERNELS) -> bool:
    """Whether every listed kernel module is compiled and cached for its current source.

    True once :func:`warm` has run them; also when numba's index files
    show machine code for every kernel (which may lack an argument type).
    """
    return _kernels.warmed(names) or all(_kernels.is_cached(n) for n in names)


def warmed(names=KERNELS) -> bool:
    """Whether :func:`warm` has run every listed module on the current kernels (nothing left to compile)."""
    return _kernels.warmed(names)


def cache_dir():
    """The folder that holds the compiled kernels, or None when they run uncached."""
    return _kernels.cache_dir()


def compile_estimate(names=KERNELS) -> float:
    """Rough seconds to compile the listed kernel modules that are not cached yet (0 if all are)."""
    return _kernels.compile_estimate(names)


def load_for(names, work) -> None:
    """Load the listed kernel modules now if ``work`` (arm-steps) pays for it under the current policy."""
    for n in names:
        _kernels.load(n, work=work)


def by_cost(report):
    """Context manager: kernels load by cost, and ``report(line)`` gets the compile and cache notices."""
    return _kernels.policy("auto", report)


def background_policy(report=None):
    """Context manager: the kernels never block; each is used once a :class:`Background` has loaded it."""
    return _kernels.policy("background", report)


# ------------------------------------------------------------------ the workloads
def _arm():
    from .arm import Arm

    return Arm(l1=1.0, l2=0.8, m1=1.0, m2=0.8)


def warm_arm():
    """fd_one, the batched forward dynamics with and without a force, and the end-effector track."""
    import numpy as np

    arm = _arm()
    q = np.array([0.3, 0.5])
    arm.forward_dynamics(q, q.copy(), q.copy())
    Q = np.tile(q, (4, 1))
    arm.forward_dynamics(Q, Q, Q)
    arm.forward_dynamics(Q, Q, Q, f_ext=Q)
    kern = _kernels.load("arm")
    if kern is not None:
        kern.ee_state(arm.packed, Q, Q)


def warm_sim():
    """simulate() with each controller the whole-run loop covers, as the CLI's tasks run them."""
    import numpy as np

    from .control import ComputedTorque, Impedance, PDGravity, WallPush
    from .sim import Env, Perturbations, Wall, simulate

    arm = _arm()
    q0 = np.array([0.2, 1.2])
    d = 0.01
    simulate(arm, None, q0, duration=d)
    simulate(arm, ComputedTorque(target=(1.2, 0.5), tf=0.5), q0, duration=d)
    simulate(arm, ComputedTorque(target=(1.2, 0.5), tf=0.5, path="line"), q0, duration=d)
    simulate(arm, ComputedTorque(target=(1.2, 0.5), tf=0.5, model=arm.replace(m1=1.2)), q0, duration=d,
             torque_limits=(50.0, 50.0))
    simulate(arm, PDGravity(q_goal=(0.5, 0.5)), q0, duration=d)
    simulate(arm, PDGravity(q_goal=(0.5, 0.5), tf=0.5), q0, duration=d)
    simulate(arm, Impedance(400.0, 15.0, (0.9, 0.6)), q0, duration=d)
    simulate(arm, Impedance(np.array([100.0, 400.0]), np.array([5.0, 15.0]), (0.9, 0.6)),
             np.tile(q0, (2, 1)), duration=d)
    wall = Wall((1.2, -1.0), (1.2, 1.0))
    simulate(arm, None, q0, duration=d, env=Env([wall]))
    simulate(arm, WallPush(wall, (1.2, 0.3), 10.0, tf=0.5), q0, duration=d, env=Env([wall]))
    simulate(arm, None, q0, duration=d, integrator="semi-implicit-euler")
    simulate(arm, PDGravity(q_goal=(0.5, 0.5)), q0, duration=d, perturb=Perturbations(qd_noise=0.1, delay=0.002))


def warm_step():
    """Simulator.step with each controller and phase the lab's scenes use."""
    import numpy as np

    from .control import ComputedTorque, Impedance, PDGravity, WallPush
    from .sim import Env, Simulator, Wall
    from .workspace import JointLimits

    arm = _arm()
    q0 = np.array([0.5, 1.0])
    sim = Simulator(arm, None, q0=q0)
    sim.step(5)
    for ctrl in (ComputedTorque(target=(1.0, 0.6), tf=0.3), ComputedTorque(q_goal=q0.copy(), tf=0.2),
                 ComputedTorque(target=(1.0, 0.6), tf=0.3, path="line"),
                 ComputedTorque(target=(1.0, 0.6), tf=0.3, joint_limits=JointLimits(q1=(-170, 170),
                                                                                    q2=(-150, 150))),
                 PDGravity(q_goal=(0.5, 0.5))):
        sim = Simulator(arm, ctrl, q0=q0)
        sim.step(5)
    sim = Simulator(arm, None, q0=q0)
    ctrl = Impedance(k=400.0, b=15.0, rest=(0.9, 0.6), tf=0.5)
    sim.controller = ctrl
    ctrl.reset(sim.arm, sim.t, sim.q, sim.qd)
    sim.step(5)
    ctrl.move_to(sim.arm, (1.0, 0.5), sim.t, sim.q, sim.qd, tf=0.5)
    sim.step(5)
    ctrl.drag((1.1, 0.4))
    sim.step(5)
    ctrl.release()
    sim.step(5)
    wall = Wall((1.2, -1.0), (1.2, 1.0))
    sim = Simulator(arm, None, q0=q0)
    push = WallPush(wall=wall, point=(1.2, 0.3), force=10.0, tf=0.3)
    push.reset(sim.arm, sim.t, sim.q, sim.qd)
    sim.env = Env(walls=[wall])
    sim.controller = push
    sim.step(5)


def warm_sweep():
    """A 2 x 2 spring sweep, in blocks, as ``twolink sweep spring`` runs it."""
    import numpy as np

    from .sweep import spring_sweep

    spring_sweep(_arm(), np.array([[100.0, 400.0]]), np.array([[5.0], [15.0]]), (0.9, 0.6), (1.3, -0.4),
                 duration=0.01)


def warm_envs():
    """A reset and a step of every registered Gymnasium environment, single and vector (nothing without Gymnasium)."""
    import importlib.util

    if importlib.util.find_spec("gymnasium") is None:
        return
    import gymnasium
    import numpy as np

    from . import envs

    for env_id in envs.ENV_IDS:
        env = gymnasium.make(env_id)
        env.reset(seed=0)
        env.step(np.zeros(env.action_space.shape))
        env.close()
        vec = gymnasium.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        vec.reset(seed=0)
        vec.step(np.zeros(vec.action_space.shape))
        vec.close()


WORKLOADS = {k.name: globals()[k.workload] for k in _kernels.KERNELS}


def warm(names=KERNELS, progress=None) -> dict:
    """Compile (or load from the cache) every kernel of the listed modules; returns seconds per module.

    Parameters
    ----------
    names : iterable of str
        Kernel modules, from :data:`KERNELS`.
    progress : callable, optional
        ``progress(name, cached_before)`` before each module and
        ``progress(None, None)`` at the end.

    Returns
    -------
    dict
        ``{name: (seconds, was_cached)}``; empty when the fast paths are off.
    """
    names = list(names)
    for n in names:
        if n not in WORKLOADS:
            raise ValueError(f"kernel must be one of {', '.join(KERNELS)}, got {n!r}")
    out = {}
    if not available():
        return out
    with _kernels.eager_here():
        for n in names:
            was = _kernels.is_cached(n)
            if progress is not None:
                progress(n, was)
            t = time.perf_counter()
            WORKLOADS[n]()
            _kernels.mark_warmed(n)
            out[n] = (time.perf_counter() - t, was)
    if progress is not None:
        progress(None, None)
    return out


# ------------------------------------------------------------------ in the background
class Background:
    """Brings kernels into a running program without blocking it.

    If the kernels are not cached, a subprocess (``twolink warmup --quiet``)
    compiles them: a separate interpreter, so neither the GIL nor numba's
    compiler lock slows the caller. Then a thread loads them from the cache
    and :func:`twolink._kernels.publish` hands them out to the
    ``"background"`` policy: from then on :meth:`twolink.sim.Simulator.step`
    runs compiled. Call :meth:`poll` now and then (the lab does, every frame).

    Parameters
    ----------
    names : tuple of str
        Kernel modules to bring in.
    start : bool
        Start at once (otherwise call :meth:`start`).
    """

    def __init__(self, names=("step",), start: bool = True):
        self.names = tuple(names)
        self.state = "off" if not available() else "idle"   # idle, compiling, loading, ready, failed, off
        self.error = None
        self.seconds = None
        self._proc = None
        self._log = None
        self._thread = None
        self._t0 = None
        if start:
            self.start()

    @property
    def status(self):
        """A line for the user while the kernels are being compiled, else None."""
        return "compiling fast kernels (first run only)" if self.state == "compiling" else None

    def start(self) -> None:
        """Compile in a subprocess if needed, else start loading."""
        if self.state != "idle":
            return
        self._t0 = time.perf_counter()
        if warmed(self.names) or _kernels.cache_dir() is None:
            self._load()   # uncached, the subprocess's work could not be shared: compile in the thread
            return
        import subprocess
        import tempfile

        self._log = tempfile.TemporaryFile()
        cmd = [sys.executable, "-m", "twolink", "warmup", "--quiet", *self.names]
        env = dict(os.environ)
        where = _kernels.prepare_cache()
        if where.numba is None:   # a folder numba does not know (the temp fallback): the compiler writes there too
            env["NUMBA_CACHE_DIR"] = os.path.dirname(where.write)
        try:
            self._proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                          stderr=self._log, env=env)
        except OSError as exc:
            self._fail(f"cannot start the compiler process: {exc}")
            return
        self.state = "compiling"

    def _load(self) -> None:
        self.state = "loading"
        self._thread = threading.Thread(target=self._load_here, name="twolink-kernels", daemon=True)
        self._thread.start()

    def _load_here(self) -> None:
        try:
            warm(self.names)
        except Exception as exc:  # a broken toolchain must not take the program down: stay on numpy
            self.error = f"{type(exc).__name__}: {exc}"

    def poll(self) -> str | None:
        """Advance the state machine; returns "ready" or "failed" once, when that happens, else None."""
        if self.state == "compiling" and self._proc.poll() is not None:
            code = self._proc.returncode
            if code != 0:
                self._fail(f"the compiler process exited with status {code}: {self._last_log_line()}")
                return "failed"
            self._close_log()
            self._load()
        if self.state == "loading" and not self._thread.is_alive():
            if self.error is not None:
                self._fail(self.error)
                return "failed"
            _kernels.publish(self.names)
            self.state = "ready"
            self.seconds = time.perf_counter() - self._t0
            return "ready"
        return None

    def wait(self, timeout: float | None = None) -> str:
        """Block until ready or failed (tests and benchmarks); returns the state."""
        end = None if timeout is None else time.perf_counter() + timeout
        while self.state in ("compiling", "loading"):
            if self.state == "compiling":
                self._proc.wait(None if end is None else max(0.0, end - time.perf_counter()))
            elif self.state == "loading":
                self._thread.join(None if end is None else max(0.0, end - time.perf_counter()))
            self.poll()
            if end is not None and time.perf_counter() >= end:
                break
        return self.state

    def _last_log_line(self) -> str:
        if self._log is None:
            return ""
        self._log.seek(0)
        lines = [ln for ln in self._log.read().decode("utf-8", "replace").splitlines() if ln.strip()]
        self._close_log()
        return lines[-1].strip() if lines else "no message"

    def _close_log(self) -> None:
        if self._log is not None:
            self._log.close()
            self._log = None

    def _fail(self, why: str) -> None:
        self.state = "failed"
        self.error = why
        self._close_log()

    def close(self) -> None:
        """Stop a compile still running (what it finished stays cached)."""
        if self._proc is not None and self._proc.poll() is None:
            import subprocess

            self._proc.terminate()
            try:
                self._proc.wait(5)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        self._close_log()
