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

The code runs with the user's own rights, in this process, and only from the
file the user named (see :mod:`twolink.usercode`).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import time
import types
from pathlib import Path

import numpy as np

from .. import _model
from ..usercode import UserCodeError, UserTimeout, call_limited, describe, load_file
from .base import Controller

__all__ = ["Goal", "UserController", "UserRuntimeError", "parse_params", "HOLD_DAMPING_RATE"]

HOLD_DAMPING_RATE = 6.0     # 1/s: joint damping of the safe hold, relative to each joint's inertia
DEFAULT_TIMEOUT = 0.5       # s of CPU time: a call that computes longer is interrupted
DEFAULT_BUDGET = 1.0 / 60.0  # s: a call slower than this (a frame at 60 fps) is reported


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
            default, lo, hi = (float(x) for x in spec)
        except (TypeError, ValueError):
            raise UserCodeError(f"{where}: PARAMS[{name!r}] must be (default, low, high), got {spec!r}") from None
        if not (math.isfinite(default) and lo <= default <= hi) or math.isnan(lo) or math.isnan(hi):
            raise UserCodeError(f"{where}: PARAMS[{name!r}] = {spec!r} needs low <= default <= high with a "
                                "finite default")
        out[name] = (default, lo, hi)
    return out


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
    timeout : float
        Seconds after which one call is interrupted (on the main thread, where timer
        signals work).
    budget : float
        Seconds above which a call is reported as slow (:attr:`slow`).
    model : Arm, optional
        The arm model the safe hold uses (default the simulated arm).

    Attributes
    ----------
    error : str or None
        The last failure of the user's code, in words with the user's file and line.
    failed : bool
        True while the safe hold is driving the arm.
    slow : str or None
        A note about the last call slower than ``budget``.
    params : dict
        Current parameter values.
    """

    phase = "run"

    def __init__(self, source, params=None, strict: bool = False, timeout: float = DEFAULT_TIMEOUT,
                 budget: float = DEFAULT_BUDGET, model=None):
        super().__init__(model)
        self.strict = bool(strict)
        self.timeout = float(timeout)
        self.budget = float(budget)
        self.source = source
        self.path = None
        self.name = None
        self.specs: dict = {}
        self.params: dict = {}
        self.error = None
        self.slow = None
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
    def _load(self):
        """Load ``self.source``; sets the law. Raises UserCodeError for a bad file."""
        src = self.source
        if isinstance(src, (str, os.PathLike)):
            path, name = _split_source(src)
            module = load_file(path)
            self.path, self.name = Path(path), name
            self._mtime = _mtime(path)
            law, kind = _pick(module, name, path)
            specs = parse_params(getattr(module, "PARAMS", None), str(path))
            reset = getattr(module, "reset", None) if kind == "function" else None
        elif isinstance(src, Controller):
            law, kind, specs, reset = src, "instance", parse_params(getattr(src, "PARAMS", None), "controller"), None
        elif isinstance(src, type) and issubclass(src, Controller):
            law, kind, specs, reset = src, "class", parse_params(getattr(src, "PARAMS", None), src.__name__), None
        elif callable(src):
            law, kind, specs = src, "function", parse_params(getattr(src, "PARAMS", None), "torque")
            reset = getattr(src, "reset", None)
        else:
            raise ValueError(f"controller must be a file FILE.py[:NAME], a function torque(t, q, qd, goal, arm) or "
                             f"a twolink.Controller, got {type(src).__name__}")
        if kind == "function":
            _check_signature(law, ("t", "q", "qd", "goal", "arm"), self._where(law))
        old = self.params
        self.specs = specs
        self.params = {k: (old[k] if k in old and specs[k][1] <= old[k] <= specs[k][2] else v[0])
                       for k, v in specs.items()}
        self._kind = kind
        self._reset_fn = reset if callable(reset) else None
        self._law = law
        self._instance = None
        if kind == "class":
            try:
                self._instance = law(**self.params) if self.params else law()
            except Exception as exc:  # the user's constructor
                raise UserCodeError(f"{self._label()}: building {law.__name__} failed: "
                                    f"{self._describe(exc, one_line=True)}") from None
        elif kind == "instance":
            self._instance = law
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)

    def _label(self) -> str:
        if self.path is not None:
            return f"{self.path}" + (f":{self.name}" if self.name else "")
        return getattr(self._law, "__name__", type(self._law).__name__) if hasattr(self, "_law") else "controller"

    def _where(self, obj) -> str:
        return str(self.path) if self.path is not None else getattr(obj, "__name__", "torque")

    def _describe(self, exc, one_line=False) -> str:
        path = self.path
        if path is None:
            code = getattr(self._law, "__code__", None) or getattr(type(getattr(self, "_instance", None)),
                                                                   "torque", None)
            path = getattr(code, "co_filename", None) if code is not None else None
        return describe(exc, path, one_line=one_line) if path else f"{type(exc).__name__}: {exc}"

    @property
    def label(self) -> str:
        """What the HUD calls it: the file (and name), or the function's or class's name."""
        return self._label()

    def changed_on_disk(self) -> bool:
        """Whether the file was saved since it was last loaded (a cheap ``stat``; False without a file)."""
        return self.path is not None and _mtime(self.path) != self._mtime

    def reload(self) -> bool:
        """Load the file again, keeping the arm's state; True if the new version took over.

        A file that no longer loads leaves the last good version running (or the safe hold, if
        that had failed) and records the error in :attr:`error`.
        """
        if self.path is None:
            return False
        self._mtime = _mtime(self.path)
        saved = (self.specs, self.params, self._kind, self._reset_fn, self._law, self._instance)
        try:
            self._load()
        except UserCodeError as exc:
            self.specs, self.params, self._kind, self._reset_fn, self._law, self._instance = saved
            self._fail(str(exc), None, reload=True)
            return False
        self.reloads += 1
        self.failed = False
        self.error = None
        self._note(f"reloaded {self.path.name}")
        if self._started is not None:
            arm, t, q, qd = self._started
            self._call_reset(arm, t, q, qd)
        return True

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
        self._goal = Goal.make(self._targets["target"], self._targets["force"], self._goal.f_contact, self.params)
        if self._kind == "class" and hasattr(self._instance, name):
            setattr(self._instance, name, x)
        return x

    # ------------------------------------------------------------ controller interface
    def reset(self, arm, t, q, qd):
        self._started = (arm, float(t), np.array(q, dtype=float), np.array(qd, dtype=float))
        self.failed = False if self.error is None else self.failed
        self._call_reset(arm, t, q, qd)

    def _call_reset(self, arm, t, q, qd):
        if self.failed:
            return
        try:
            if self._kind == "function":
                if self._reset_fn is not None:
                    call_limited(self._reset_fn, float(t), _ro(q), _ro(qd), self._goal, arm, timeout=self.timeout)
            elif self._instance is not None:
                self._instance.goal = self._goal
                call_limited(self._instance.reset, arm, float(t), _ro(q), _ro(qd), timeout=self.timeout)
        except Exception as exc:  # the user's reset: never crash the run
            self._fail(f"reset failed: {self._describe(exc)}", t)

    def torque(self, arm, t, q, qd, f_contact, dt):
        f = np.asarray(f_contact, dtype=float)
        if not np.array_equal(f, self._goal.f_contact):
            self._goal = Goal.make(self._targets["target"], self._targets["force"], f, self.params)
        if self.failed:
            return self.hold(arm, q, qd)
        start = time.perf_counter()
        try:
            if self._kind == "function":
                out = call_limited(self._law, float(t), _ro(q), _ro(qd), self._goal, arm, timeout=self.timeout)
            else:
                self._instance.goal = self._goal
                out = call_limited(self._instance.torque, arm, float(t), _ro(q), _ro(qd), _ro(f), float(dt),
                                   timeout=self.timeout)
        except UserTimeout:
            return self._fail(f"torque() did not return within {self.timeout:g} s (an endless loop?); "
                              "it was interrupted", t, arm, q, qd)
        except Exception as exc:  # the user's code
            return self._fail(self._describe(exc), t, arm, q, qd)
        elapsed = time.perf_counter() - start
        if elapsed > self.budget:
            self.slow = (f"torque() took {elapsed * 1e3:.1f} ms at t = {float(t):.3f} s, more than the "
                         f"{self.budget * 1e3:.1f} ms budget")
        try:
            tau = np.asarray(out, dtype=float)
        except (TypeError, ValueError):
            return self._fail(f"torque() returned {type(out).__name__} {out!r:.60}, not two numbers (N m)",
                              t, arm, q, qd)
        if tau.shape != (2,):
            return self._fail(f"torque() returned shape {tau.shape}, expected (2,): the two motor torques (N m)",
                              t, arm, q, qd)
        if not np.all(np.isfinite(tau)):
            return self._fail(f"torque() returned {tau.tolist()} at t = {float(t):.4g} s (not finite)", t, arm, q, qd)
        return tau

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


def _pick(module, name, path):
    """The law a file names: ``(object, "function" | "class")``."""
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
