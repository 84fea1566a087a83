"""Your own controller, from a plain Python file, run safely beside twolink's own.

Two forms of controller file are accepted (docs/your-code.md walks through both):

* **Function form**, for students::

      PARAMS = {"kp": (200.0, 0.0, 2000.0)}     # optional: name -> (default, low, high)

      def torque(t, q, qd, goal, arm):
          return goal.params["kp"] * (arm.ik(goal.target) - q) - 20.0 * qd + arm.gravity(q)

  ``t`` in s, ``q`` in rad (relative angles), ``qd`` in rad/s, ``arm`` a
  :class:`twolink.Arm`; it returns the motor torques in N m, shape (2,).
  ``goal`` is a read-only :class:`Goal`. An optional
  ``reset(t, q, qd, goal, arm)`` is called when the run starts or restarts and
  whenever the goal changes.
* **Class form**, for researchers: a subclass of :class:`twolink.Controller`
  built with no arguments, or with the ``PARAMS`` values as keyword arguments.
  Before each call its ``goal`` attribute is set to the current :class:`Goal`.

``FILE.py:NAME`` picks a function or class by name; without ``:NAME`` the
file's ``torque`` function, or else its one Controller subclass, is used.

:class:`UserController` wraps either form as an ordinary controller for
:func:`twolink.simulate` and the lab. Whatever the user's code does, the
simulation carries on: an exception, a torque that is NaN, infinite or of the
wrong shape, or a call that runs past its time limit makes the arm fall back
to a safe hold (gravity compensation with joint damping) and records the
error, with the user's own file and line; a successful :meth:`~UserController.reload`
resumes the user's law. With ``strict=True`` (the command line) such an error
raises :class:`UserRuntimeError` instead.

A file's law runs with the user's own rights in a worker process
(:mod:`twolink.worker`): an exit, a crash, a hang behind any ``except`` or a
print cannot reach twolink; a reload starts a new worker and swaps it in once it
has imported the file. A Python object runs in this process, under re-armed
timer signals (:func:`twolink.usercode.call_limited`).
"""

from __future__ import annotations

import collections
import dataclasses
import inspect
import math
import os
import time
import types
from pathlib import Path

import numpy as np

from .. import _model
from ..usercode import UserCodeError, UserTimeout, UserValueError, as_real, call_limited, describe, resolve_path
from .base import Controller

__all__ = ["Goal", "UserController", "UserRuntimeError", "parse_params", "HOLD_DAMPING_RATE", "pick_law",
           "check_law_signature", "merge_params", "build_instance", "choose_period", "LAB_PERIOD"]

HOLD_DAMPING_RATE = 6.0     # 1/s: joint damping of the safe hold, relative to each joint's inertia
DEFAULT_TIMEOUT = 0.5       # s of CPU time: a call that computes longer is interrupted
DEFAULT_BUDGET = 1.0 / 60.0  # s: a call slower than this (a frame at 60 fps) is reported
LAB_PERIOD = 0.001          # s: the lab calls your law at every 1 ms physics step (1 kHz) unless it is too slow
LAB_LAW_SHARE = 0.25        # of a frame's time: the most a window lets your law's calls take (else a longer hold)
COST_SMOOTHING = 0.05       # weight of the newest call in UserController.cost


def choose_period(cost: float, dt: float = LAB_PERIOD, share: float = LAB_LAW_SHARE) -> float:
    """The hold a window gives a law costing ``cost`` s per call: the shortest whole ``dt`` within its share.

    Called every ``m dt``, the law takes ``cost / (m dt)`` of real time; the smallest ``m`` that keeps
    this within ``share`` is ``ceil(cost / (share dt))`` (at least 1: every physics step).

    Parameters
    ----------
    cost : float
        Seconds per call (the parent's wall time, a worker's round trip included).
    dt : float
        The physics step (s).
    share : float
        The fraction of real time the calls may take, in (0, 1].

    Returns
    -------
    float
        The period (s), a whole multiple of ``dt``.
    """
    if not (math.isfinite(cost) and cost >= 0.0):
        raise ValueError(f"cost must be a time >= 0 s, got {cost!r}")
    return max(1, math.ceil(cost / (share * dt) - 1e-9)) * dt


class UserRuntimeError(RuntimeError):
    """The user's controller failed during a run (strict mode).

    Attributes
    ----------
    t : float
        Simulated time of the failing call (s).
    """

    def __init__(self, message: str, t: float = math.nan):
        super().__init__(message)
        self.t = t


@dataclasses.dataclass(frozen=True)
class Goal:
    """What the scene asks the controller for, read-only.

    Attributes
    ----------
    target : ndarray, shape (2,)
        The point to go to (m): the cursor's closest reachable point, the spring's
        equilibrium, or the contact point on the wall.
    force : ndarray, shape (2,)
        The push the end effector should apply (N): ``F`` along the wall's normal in the
        wall scene, zero elsewhere.
    f_contact : ndarray, shape (2,)
        The measured contact force, the force the arm applies to the wall (N).
    params : mapping
        The current values of the file's ``PARAMS``.
    """

    target: np.ndarray
    force: np.ndarray
    f_contact: np.ndarray
    params: types.MappingProxyType

    @classmethod
    def make(cls, target=(0.0, 0.0), force=(0.0, 0.0), f_contact=(0.0, 0.0), params=None) -> "Goal":
        return cls(_frozen(target, "target"), _frozen(force, "force"), _frozen(f_contact, "f_contact"),
                   types.MappingProxyType(dict(params or {})))


def _frozen(value, name):
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"goal {name} must be two finite numbers, got {np.asarray(value).tolist()}")
    arr.flags.writeable = False
    return arr


def parse_params(params, where: str) -> dict:
    """``PARAMS`` of a user's file as ``{name: (default, low, high)}`` floats, checked.

    Raises
    ------
    UserCodeError
        If it is not a dict of ``name -> (default, low, high)`` with ``low <= default <= high``.
    """
    if params is None:
        return {}
    if not isinstance(params, dict):
        raise UserCodeError(f"{where}: PARAMS must be a dict name -> (default, low, high), got {type(params).__name__}")
    out = {}
    for name, spec in params.items():
        if not isinstance(name, str) or not name.isidentifier():
            raise UserCodeError(f"{where}: PARAMS names must be identifiers, got {name!r}")
        try:
            if isinstance(spec, (str, bytes)) or any(isinstance(x, (bool, str, bytes, complex)) for x in spec):
                raise TypeError
            default, lo, hi = (float(x) for x in spec)
        except OverflowError:
            raise UserCodeError(f"{where}: PARAMS[{name!r}] = {_short_repr(spec)}: a value is beyond the float "
                                "range (about 1.8e308)") from None
        except (TypeError, ValueError):
            raise UserCodeError(f"{where}: PARAMS[{name!r}] must be (default, low, high), got "
                                f"{_short_repr(spec)}") from None
        if not all(math.isfinite(x) for x in (default, lo, hi)):
            raise UserCodeError(f"{where}: PARAMS[{name!r}] = {_short_repr(spec)}: default, low and high must be "
                                "finite numbers")
        if not lo <= default <= hi:
            raise UserCodeError(f"{where}: PARAMS[{name!r}] = {spec!r} needs low <= default <= high with a "
                                "finite default")
        out[name] = (default, lo, hi)
    return out


def _short_repr(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def merge_params(specs: dict, old: dict) -> dict:
    """The values of ``specs`` (``{name: (default, low, high)}``): ``old``'s where in range, else the defaults."""
    out = {}
    for k, (default, lo, hi) in specs.items():
        v = old.get(k) if isinstance(old, dict) else None
        out[k] = float(v) if isinstance(v, (int, float)) and lo <= v <= hi else default
    return out


def build_instance(law, params: dict, label: str, path=None):
    """A class-form controller built with the PARAMS values as keyword arguments (UserCodeError if it fails)."""
    try:
        return law(**params) if params else law()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the user's constructor (SystemExit too)
        text = describe(exc, path, one_line=True) if path else f"{type(exc).__name__}: {exc}"
        hint = ""
        if isinstance(exc, TypeError) and "argument" in str(exc) and params:
            hint = (f" (twolink builds it as {law.__name__}({', '.join(f'{k}=...' for k in params)}): the "
                    "PARAMS values are passed as keyword arguments, so __init__ must take them)")
        raise UserCodeError(f"{label}: building {law.__name__} failed: {text}{hint}") from None


def _split_source(source):
    """``(path, name)`` from ``"FILE.py:NAME"`` or ``"FILE.py"``."""
    text = os.fspath(source)
    if ":" in text and not text.endswith(".py") and Path(text.rsplit(":", 1)[0]).suffix == ".py":
        path, name = text.rsplit(":", 1)
        return path, name or None
    return text, None


class UserController(Controller):
    """A user's controller (a file, a function or a Controller) run with a safety net.

    Parameters
    ----------
    source : str, Path, callable or Controller
        ``"FILE.py"`` or ``"FILE.py:NAME"`` (see the module notes), a function
        ``torque(t, q, qd, goal, arm)``, a Controller subclass, or a Controller instance.
    params : dict, optional
        Values for the file's ``PARAMS`` (checked against their ranges).
    strict : bool
        Raise :class:`UserRuntimeError` when the user's code fails, instead of falling
        back to the safe hold. The command line runs strict; the lab does not.
    timeout : float, optional
        Seconds of computing after which one call is stopped (> 0); default 0.5, or
        the environment's ``TWOLINK_USER_TIMEOUT``. Code from a file runs in a worker
        process (:mod:`twolink.worker`) that is ended at this limit, or after 4 times
        as long in all (a sleep), or at its import limits (10 and 20 times); a
        Python object runs here, interrupted by timer signals on the main thread.
    budget : float
        Seconds above which a call is reported as slow (:attr:`slow`).
    model : Arm, optional
        The arm model the safe hold uses (default the simulated arm).
    period : float, optional
        Seconds between calls of your law; in between its last torque is held (a
        zero-order hold, as a robot's control loop does). None calls it at every
        controller tick. The lab uses :data:`LAB_PERIOD`, every 1 ms physics step; a
        window lengthens it for a law too slow for that (:func:`choose_period`). A
        hold too long for the law's gains makes the loop unstable: see :meth:`stability`.

    Attributes
    ----------
    error : str or None
        The last failure of the user's code, in words with the user's file and line.
    failed : bool
        True while the safe hold is driving the arm.
    slow : str or None
        A note about the last call slower than ``budget``.
    cost : float or None
        Seconds per call of your law (smoothed wall time in this process, a worker's
        round trip included); None before the first call.
    params : dict
        Current parameter values.
    """

    phase = "run"

    def __init__(self, source, params=None, strict: bool = False, timeout: float | None = None,
                 budget: float = DEFAULT_BUDGET, model=None, period: float | None = None, *, on_output=None):
        super().__init__(model)
        from ..worker import OUTPUT_LINES, limits_from_env

        self._worker = None           # the worker process running a file's law
        self._pending = None          # a worker importing a newer save of the file
        self._swapped = False         # a newer save took over on a call, not yet reported by reload()
        self._worker_arm = None
        self.reload_wait = 0.0        # s that reload() waits for the new worker (the lab's window: none)
        self.on_output = on_output
        self.output_lines = collections.deque(maxlen=OUTPUT_LINES)   # the last lines your code printed
        self.peak_torque = (0.0, math.nan)   # (largest |torque| your law returned (N m), its time (s))
        self.cost = None              # s per call of your law, smoothed (the wall time here, a worker's trip too)
        self.timeout = limits_from_env(DEFAULT_TIMEOUT) if timeout is None else timeout
        if period is not None and not (isinstance(period, (int, float)) and 0.0 < period < 1.0):
            raise ValueError(f"period must be None or a time in (0, 1) s, got {period!r}")
        self.period = None if period is None else float(period)
        self._held = None             # (time of the last call, its torque) under the zero-order hold
        self.strict = bool(strict)
        self.budget = float(budget)
        self.source = source
        self.path = None
        self.name = None
        self.specs: dict = {}
        self.params: dict = {}
        self.error = None
        self.slow = None
        self.slow_at = None           # simulated time of that call (s)
        self.failed = False
        self.reloads = 0
        self.messages: list = []      # (time, text) for the lab's HUD
        self._mtime = None
        self._goal = Goal.make()
        self._targets = dict(target=(0.0, 0.0), force=(0.0, 0.0))
        self._started = None          # (arm, t, q, qd) of the last reset, to reset a reloaded law
        self._load()
        if params:
            for name, value in dict(params).items():
                self.set_param(name, value)

    # ------------------------------------------------------------ loading
    @property
    def timeout(self) -> float:
        """Seconds of computing one call may take (> 0)."""
        return self._timeout

    @timeout.setter
    def timeout(self, value) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0.0:
            raise ValueError(f"timeout must be a time > 0 s (inf for no limit), got {value!r}")
        self._timeout = float(value)
        for w in (self._worker, self._pending):
            if w is not None:
                w.limits = self._limits()

    def _limits(self):
        from ..worker import Limits

        return Limits.from_timeout(min(self._timeout, 1e6))

    def _on_line(self, line):
        self.output_lines.append(line)
        if self.on_output is not None:
            self.on_output(line)

    def _start_worker(self):
        from ..worker import Worker

        return Worker(str(self.path), "controller", self._limits(), name=self.name, params=self.params,
                      label=self._label(), on_output=self._on_line)

    def _load(self):
        """Load ``self.source``; sets the law. Raises UserCodeError for a bad file."""
        src = self.source
        if isinstance(src, (str, os.PathLike)):
            from ..worker import available

            path, name = _split_source(src)
            resolve_path(path)
            self.path, self.name = Path(path), name
            self._mtime = _mtime(path)
            if not available():   # no worker processes on this platform: the file runs here, as a Python object
                from ..usercode import load_file

                module = load_file(path)
                law, kind = pick_law(module, name, path)
                specs = parse_params(getattr(module, "PARAMS", None), str(path))
                reset = getattr(module, "reset", None) if kind == "function" else None
                return self._use(law, kind, specs, reset)
            worker = self._start_worker()
            worker.wait()
            if worker.info is None:
                worker.close()
                raise UserCodeError(worker.load_error or f"{path}: did not load")
            self._adopt(worker)
            return
        if isinstance(src, Controller):
            law, kind, specs, reset = src, "instance", parse_params(getattr(src, "PARAMS", None), "controller"), None
        elif isinstance(src, type) and issubclass(src, Controller):
            law, kind, specs, reset = src, "class", parse_params(getattr(src, "PARAMS", None), src.__name__), None
        elif callable(src):
            law, kind, specs = src, "function", parse_params(getattr(src, "PARAMS", None), "torque")
            reset = getattr(src, "reset", None)
        else:
            raise ValueError(f"controller must be a file FILE.py[:NAME], a function torque(t, q, qd, goal, arm) or "
                             f"a twolink.Controller, got {type(src).__name__}")
        self._use(law, kind, specs, reset)

    def _use(self, law, kind, specs, reset):
        """Make an in-process law (a Python object, or a file where there are no workers) the law."""
        if kind == "function":
            check_law_signature(law, self._where(law))
        elif kind in ("class", "instance"):
            _check_has_torque(law if kind == "class" else type(law), "controller")
        old = self.params
        self.specs = specs
        self.params = merge_params(specs, old)
        self._kind = kind
        self._reset_fn = reset if callable(reset) else None
        self._law = law
        self._instance = None
        self._held = None
        if kind == "class":
            self._instance = build_instance(law, self.params, self._label(), self._code_path())
        elif kind == "instance":
            self._instance = law
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)

    def _adopt(self, worker):
        """Make a worker that imported the file the law (its specs and params checked again here)."""
        info = worker.info
        try:
            specs = parse_params(info.get("specs") or {}, str(self.path))
            kind = info.get("kind")
            if kind not in ("function", "class"):
                raise UserCodeError(f"{self.path}: its worker sent garbage")
        except (UserCodeError, AttributeError) as exc:
            worker.close()
            raise UserCodeError(str(exc)) from None
        if self._worker is not None and self._worker is not worker:
            self._worker.close()
        self._worker = worker
        self._worker_arm = None
        self.specs = specs
        self.params = merge_params(specs, self.params)
        self._kind = "worker"
        self._file_kind = kind
        self._reset_fn = None
        self._law = None
        self._instance = None
        self._held = None
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)
        if self.params != merge_params(specs, info.get("params") or {}):
            self._worker_params(self.params)

    def _worker_params(self, values):
        from ..worker import WorkerGone, WorkerRefused

        try:
            self._worker.send_params(values)
        except (WorkerGone, WorkerRefused) as exc:
            self._worker_lost(exc)
            self._fail(f"setting PARAMS failed: {exc}", None)

    def _worker_lost(self, exc):
        from ..worker import WorkerGone

        if isinstance(exc, WorkerGone) and self._worker is not None:
            self._worker.close()
            self._worker = None

    def close(self) -> None:
        """End the worker processes of a file's law (they also end with this process)."""
        for w in (self._worker, self._pending):
            if w is not None:
                w.close(drain=0.5)   # the last lines it printed still reach on_output
        self._pending = None

    def _code_path(self):
        code = getattr(self._law, "__code__", None) if hasattr(self, "_law") else None
        if code is None and hasattr(self, "_law"):
            fn = getattr(self._law if isinstance(self._law, type) else type(self._law), "torque", None)
            code = getattr(fn, "__code__", None)
        return getattr(code, "co_filename", None)

    def _label(self) -> str:
        if self.path is not None:
            return f"{self.path}" + (f":{self.name}" if self.name else "")
        law = getattr(self, "_law", None)
        return getattr(law, "__name__", type(law).__name__) if law is not None else "controller"

    def _where(self, obj) -> str:
        return str(self.path) if self.path is not None else getattr(obj, "__name__", "torque")

    def _describe(self, exc, one_line=False) -> str:
        path = self.path or self._code_path()
        if isinstance(exc, SystemExit):
            return f"torque() called sys.exit({exc.code!r})"
        return describe(exc, path, one_line=one_line) if path else f"{type(exc).__name__}: {exc}"

    @property
    def label(self) -> str:
        """What the HUD calls it: the file (and name), or the function's or class's name."""
        return self._label()

    def changed_on_disk(self) -> bool:
        """Whether the file was saved since it was last loaded, or a newer save is ready or has taken over.

        A cheap ``stat`` and a look at the pipe, never a wait; False without a file.
        """
        if self.path is None:
            return False
        if self._swapped or _mtime(self.path) != self._mtime:
            return True
        return self._pending is not None and self._pending.poll() != "loading"

    def reload(self, wait: float | None = None) -> bool:
        """Load the file again, keeping the arm's state; True if the new version took over.

        The new version is imported by a new worker process, within its limits, while the
        old law keeps running: without ``wait`` (default ``reload_wait``, 0 s) this
        returns at once, False while the import is under way, and the new law takes over
        at a later call of :meth:`torque` or :meth:`reload` once it has loaded (then
        :meth:`changed_on_disk` is True until :meth:`reload` has reported it). A file
        that no longer loads leaves the last good version running (or the safe hold, if
        that had failed) and records the error in :attr:`error`.
        """
        if self.path is None:
            return False
        if self._swapped:
            self._swapped = False
            return True
        if self._kind != "worker" and self._pending is None:
            return self._reload_here()
        stamp = _mtime(self.path)
        if stamp != self._mtime or self._pending is None:
            self._mtime = stamp
            if self._pending is not None:
                self._pending.close()
            try:
                resolve_path(self.path)
            except UserCodeError as exc:
                self._pending = None
                self._fail(str(exc), None, reload=True)
                return False
            self._pending = self._start_worker()
        return self._finish_reload(self.reload_wait if wait is None else wait)

    def _reload_here(self) -> bool:
        """Reload a file that runs in this process (no workers on this platform)."""
        self._mtime = _mtime(self.path)
        saved = (self.specs, self.params, self._kind, self._reset_fn, self._law, self._instance)
        try:
            self._load()
        except UserCodeError as exc:
            self.specs, self.params, self._kind, self._reset_fn, self._law, self._instance = saved
            self._fail(str(exc), None, reload=True)
            return False
        return self._reloaded()

    def _reloaded(self) -> bool:
        self.reloads += 1
        self.failed = False
        self.error = None
        self._note(f"reloaded {self.path.name}")
        if self._started is not None:
            arm, t, q, qd = self._started
            self._call_reset(arm, t, q, qd)
        return True

    def _finish_reload(self, wait=0.0) -> bool:
        pending = self._pending
        if wait and wait > 0.0:
            pending.wait(wait)
        state = pending.poll()
        if state == "loading":
            return False
        self._pending = None
        if state == "failed":
            pending.close()
            self._fail(pending.load_error or f"{self.path}: did not load", None, reload=True)
            return False
        try:
            self._adopt(pending)
        except UserCodeError as exc:
            self._fail(str(exc), None, reload=True)
            return False
        return self._reloaded()

    # ------------------------------------------------------------ goal and parameters
    @property
    def goal(self) -> Goal:
        """The current goal (read-only)."""
        return self._goal

    def set_goal(self, target=None, force=None, arm=None, t=None, q=None, qd=None) -> None:
        """Change the target (m) and/or the push force (N); calls the user's reset if it changed."""
        changed = False
        for key, value in (("target", target), ("force", force)):
            if value is not None:
                value = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
                changed |= value != self._targets[key]
                self._targets[key] = value
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)
        if changed:
            self._held = None
        if changed and arm is not None and t is not None:
            self._call_reset(arm, t, q, qd)

    def set_param(self, name: str, value) -> float:
        """Set one of the file's ``PARAMS`` (checked against its range); returns the value."""
        if name not in self.specs:
            known = ", ".join(self.specs) or "none"
            raise ValueError(f"unknown parameter {name!r} of {self._label()}; its PARAMS are: {known}")
        _, lo, hi = self.specs[name]
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in [{lo:g}, {hi:g}], got {value!r}") from None
        if not (lo <= x <= hi):
            raise ValueError(f"{name} must be in [{lo:g}, {hi:g}], got {x:g}")
        self.params[name] = x
        self._held = None
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)
        if self._kind == "worker":
            if self._worker is not None:
                self._worker_params({name: x})
        elif self._kind == "class" and hasattr(self._instance, name):
            setattr(self._instance, name, x)
        return x

    # ------------------------------------------------------------ controller interface
    def reset(self, arm, t, q, qd):
        self._held = None
        self._started = (arm, float(t), np.array(q, dtype=float), np.array(qd, dtype=float))
        self.failed = False if self.error is None else self.failed
        self._call_reset(arm, t, q, qd)

    def _call_reset(self, arm, t, q, qd):
        if self.failed:
            return
        if self._kind == "worker":
            from ..worker import WorkerGone, WorkerRefused

            try:
                self._worker_call(2, arm, t, q, qd, self._goal.f_contact, 0.0, "reset()")
            except (WorkerGone, WorkerRefused) as exc:
                self._worker_lost(exc)
                self._fail(f"reset failed: {exc}" if isinstance(exc, WorkerRefused) else str(exc), t)
            return
        try:
            if self._kind == "function":
                if self._reset_fn is not None:
                    call_limited(self._reset_fn, float(t), _ro(q), _ro(qd), self._goal, arm, timeout=self.timeout)
            elif self._instance is not None:
                self._instance.goal = self._goal
                call_limited(self._instance.reset, arm, float(t), _ro(q), _ro(qd), timeout=self.timeout)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # the user's reset (SystemExit too): never crash the run
            self._fail(f"reset failed: {self._describe(exc)}", t)

    def sense(self, f_contact) -> np.ndarray:
        """Take the measured contact force (N, shape (2,)) into the goal, as every call of :meth:`torque` does first."""
        f = np.asarray(f_contact, dtype=float)
        if not np.array_equal(f, self._goal.f_contact):
            self._goal = Goal.make(self._targets["target"], self._targets["force"], f, self.params)
        return f

    def held_torque(self, t):
        """The torque :meth:`torque` returns at time ``t`` (s) without calling your law, or None.

        Under a ``period`` your law's last torque (N m, shape (2,), before any torque limits) is
        held until a period after its call; None when the law is due at ``t``: no period, no
        torque held (the start, a new goal, parameter or file), or the safe hold driving the arm.
        Between the calls the simulator runs the steps compiled (its stiffness guard and the
        torque limits still apply at every tick); it hands this controller each tick's contact
        force through :meth:`sense`.
        """
        held = self._held
        if self.failed or held is None or self.period is None or not 0.0 <= float(t) - held[0] < self.period - 1e-9:
            return None
        return held[1]

    def torque(self, arm, t, q, qd, f_contact, dt):
        f = self.sense(f_contact)
        if self._pending is not None and self._pending.poll() != "loading":
            self._swapped = self._finish_reload() or self._swapped   # a newer save is ready: it takes over here
        if self.failed:
            return self.hold(arm, q, qd)
        held = self.held_torque(t)
        if held is not None:
            return held
        start = time.perf_counter()
        tau = self._call(arm, t, q, qd, f, dt, start)
        if not self.failed:
            took = time.perf_counter() - start
            self.cost = took if self.cost is None else self.cost + COST_SMOOTHING * (took - self.cost)
        return tau

    def _call(self, arm, t, q, qd, f, dt, start):
        if self._kind == "worker":
            return self._torque_worker(arm, t, q, qd, f, dt)
        try:
            if self._kind == "function":
                out = call_limited(self._law, float(t), _ro(q), _ro(qd), self._goal, arm, timeout=self.timeout)
            else:
                self._instance.goal = self._goal
                out = call_limited(self._instance.torque, arm, float(t), _ro(q), _ro(qd), _ro(f), float(dt),
                                   timeout=self.timeout)
            elapsed = time.perf_counter() - start
            tau = call_limited(as_real, out, (2,), "torque()", "N m", timeout=self.timeout)
        except UserTimeout:
            return self._fail(f"torque() did not return within {self.timeout:g} s (an endless loop?); "
                              "it was interrupted", t, arm, q, qd)
        except UserValueError as exc:
            return self._fail(str(exc), t, arm, q, qd)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # the user's code (SystemExit too)
            return self._fail(self._describe(exc), t, arm, q, qd)
        return self._took(tau, t, elapsed)

    def _took(self, tau, t, elapsed):
        if elapsed > self.budget:
            self.slow_at = float(t)
            self.slow = (f"torque() took {elapsed * 1e3:.1f} ms at t = {float(t):.3f} s, more than the "
                         f"{self.budget * 1e3:.1f} ms budget")
        peak = float(np.max(np.abs(tau)))
        if peak > self.peak_torque[0]:
            self.peak_torque = (peak, float(t))
        if self.period is not None:
            self._held = (float(t), tau)
        return tau

    def _worker_call(self, code, arm, t, q, qd, f, dt, what):
        """One torque (code 1) or reset (code 2) call in the worker: the reply's payload."""
        from ..worker import WorkerGone
        from ..worker import protocol as P

        w = self._worker
        if w is None:
            raise WorkerGone(f"{what}: your controller's worker process is gone (save the file to reload it)")
        if arm is not self._worker_arm:
            w.send_arm(arm)
            self._worker_arm = arm
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        f = np.asarray(f, dtype=float)
        g = self._goal
        payload = P.TORQUE_IN.pack(float(t), q[0], q[1], qd[0], qd[1], f[0], f[1], float(dt),
                                   g.target[0], g.target[1], g.force[0], g.force[1], min(self._timeout, 1e6))
        return w.request(code, payload, what=what)

    def _torque_worker(self, arm, t, q, qd, f, dt):
        from ..worker import WorkerGone, WorkerRefused
        from ..worker import protocol as P

        try:
            reply = self._worker_call(1, arm, t, q, qd, f, dt, "torque()")
            t0, t1, elapsed = P.TORQUE_OUT.unpack(reply)
        except (WorkerGone, WorkerRefused) as exc:
            self._worker_lost(exc)
            return self._fail(str(exc), t, arm, q, qd)
        except Exception:  # a reply of the wrong size: the worker is not to be trusted any more
            self._worker_lost(WorkerGone(""))
            return self._fail("torque(): its worker sent garbage", t, arm, q, qd)
        tau = np.array([t0, t1])
        if not np.all(np.isfinite(tau)):
            return self._fail(f"torque() returned {tau.tolist()} (not finite)", t, arm, q, qd)
        return self._took(tau, t, elapsed)

    def hold_period(self, control_dt: float) -> float:
        """Seconds your law's torque is held for under a simulator ticking every ``control_dt`` (s)."""
        return max(float(control_dt), self.period or 0.0)

    def stability(self, arm, t, q, qd, period: float):
        """The discrete closed loop of your law held for ``period`` (s) at the pose ``q``, or None.

        Your law's Jacobian is estimated by central differences of 8 extra calls at ``(t, q, qd)``
        with the current goal (:func:`twolink.stability.law_gains`), which change nothing here: no
        held torque, no peak, no failure (a call that fails gives None). Only the function form is
        probed (a class may keep state between calls); None for a class, or in the safe hold.

        Returns
        -------
        twolink.stability.HeldLoop or None
        """
        from ..stability import held_loop, law_gains

        kind = self._file_kind if self._kind == "worker" else self._kind
        if self.failed or kind != "function":
            return None
        f = self._goal.f_contact

        def law(qq, qqd):
            if self._kind == "worker":
                from ..worker import protocol as P

                out = P.TORQUE_OUT.unpack(self._worker_call(1, arm, t, qq, qqd, f, period, "torque()"))[:2]
            else:
                out = call_limited(self._law, float(t), _ro(qq), _ro(qqd), self._goal, arm, timeout=self.timeout)
            tau = np.asarray(as_real(out, (2,), "torque()", "N m"), dtype=float)
            if not np.all(np.isfinite(tau)):
                raise UserValueError("not finite")
            return tau

        try:
            K = law_gains(law, q, qd)
        except KeyboardInterrupt:
            raise
        except BaseException:  # the user's code, or a worker that went away: no verdict
            return None
        if not np.all(np.isfinite(K)):
            return None
        return held_loop(arm, K, q, period)

    def hold(self, arm, q, qd):
        """The safe hold: gravity compensation and joint damping (``HOLD_DAMPING_RATE`` times each joint's inertia)."""
        p = self._model(arm).params
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        m11, _m12, m22 = _model.mass_terms(p, q)
        damping = HOLD_DAMPING_RATE * np.stack([m11, m22], axis=-1)
        return np.stack(_model.gravity_terms(p, q), axis=-1) - damping * qd

    def _fail(self, message, t, arm=None, q=None, qd=None, reload=False):
        when = "" if t is None else f" (t = {float(t):.4g} s)"
        text = f"{self._label()}: {message}{when}"
        if self.strict:
            raise UserRuntimeError(text, t=math.nan if t is None else float(t))
        self.error = text
        if not reload:
            self.failed = True
            self._note(f"your controller failed; holding the arm: {text}")
        else:
            self._note(f"not reloaded: {text}")
        return None if arm is None else self.hold(arm, q, qd)

    def fail(self, message: str, t=None) -> None:
        """Record a failure found outside the call (e.g. the run diverged under this law); the safe hold takes over.

        Raises :class:`UserRuntimeError` in strict mode, as any other failure does.
        """
        self._fail(message, t)

    def _note(self, text):
        self.messages.append(text)
        del self.messages[:-20]

    def rates(self, arm):
        # The user's law is unknown to the guard; the safe hold's damping is the rate it can vouch for:
        # HOLD_DAMPING_RATE times the largest diagonal inertia over the smallest eigen-inertia.
        p = self._model(arm).params
        return 0.0, HOLD_DAMPING_RATE * (p.a + 2.0 * abs(p.b)) * _model.mass_bounds(arm.params)[0]

    def describe(self):
        return {"type": "UserController", "source": self._label(), "params": dict(self.params),
                "failed": self.failed, "error": self.error}


def _ro(x):
    arr = np.array(x, dtype=float)
    arr.flags.writeable = False
    return arr


def _mtime(path):
    try:
        st = os.stat(path)
        return (st.st_mtime_ns, st.st_size)
    except OSError:
        return None


def check_law_signature(fn, where, names=("t", "q", "qd", "goal", "arm")):
    """UserCodeError unless the function form's ``fn`` takes ``(t, q, qd, goal, arm)``."""
    _check_signature(fn, names, where)


def _check_has_torque(cls, where):
    if getattr(cls, "torque", None) is Controller.torque:
        raise UserCodeError(f"{where}: class {cls.__name__} has no torque(self, arm, t, q, qd, f_contact, dt) "
                            "method: a twolink.Controller subclass must define it")


def _check_signature(fn, names, where):
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):
        return
    try:
        sig.bind(*names)
    except TypeError:
        got = ", ".join(sig.parameters)
        raise UserCodeError(f"{where}: {getattr(fn, '__name__', 'torque')}({got}) must take "
                            f"({', '.join(names)})") from None


def pick_law(module, name, path):
    """The law a file names: ``(object, "function" | "class")``; UserCodeError if there is none."""
    law, kind = _pick(module, name, path)
    if kind == "class":
        _check_has_torque(law, str(path))
    return law, kind


def _pick(module, name, path):
    defined = {k: v for k, v in vars(module).items() if not k.startswith("_")}
    classes = {k: v for k, v in defined.items()
               if isinstance(v, type) and issubclass(v, Controller) and v is not Controller
               and getattr(v, "__module__", None) == module.__name__}
    functions = {k: v for k, v in defined.items() if isinstance(v, types.FunctionType)
                 and v.__module__ == module.__name__}
    listing = (f"it defines functions: {', '.join(functions) or 'none'}; "
               f"Controller subclasses: {', '.join(classes) or 'none'}")
    if name is not None:
        obj = defined.get(name)
        if obj is None:
            raise UserCodeError(f"{path} has no {name!r}; {listing}")
        if name in classes:
            return obj, "class"
        if name in functions:
            return obj, "function"
        raise UserCodeError(f"{path}: {name!r} is neither a function nor a twolink.Controller subclass; {listing}")
    if "torque" in functions:
        return functions["torque"], "function"
    if len(classes) == 1:
        return next(iter(classes.values())), "class"
    if len(classes) > 1:
        raise UserCodeError(f"{path} defines several Controller subclasses ({', '.join(classes)}); pick one with "
                            f"{path}:NAME")
    raise UserCodeError(f"{path} defines no torque(t, q, qd, goal, arm) function and no twolink.Controller "
                        f"subclass; {listing}")
