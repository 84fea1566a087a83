"""Running code from a user's own Python file: loading it, and reporting its errors in its own terms.

Students and researchers bring their own controllers and their own Task 0
functions to twolink (:mod:`twolink.check`, the lab's controller slot). This
module is the one place that executes such a file:

* :func:`load_file` imports a ``.py`` file the user named, as a fresh module.
  A missing file, a syntax error or an exception at import becomes a
  :class:`UserCodeError` whose one-line message gives the file, the line and
  the error.
* :func:`user_frames` and :func:`describe` reduce a traceback to the frames in
  the user's own file, which is all a student needs to see.
* :func:`call_limited` calls a user function with a time limit; an endless
  loop is interrupted by a timer signal that raises :class:`UserTimeout`
  inside the call (the way pytest-timeout does it), again and again until it
  returns, where the platform allows. The limit counts CPU time, so a busy
  machine does not trip it.
* :func:`as_real` checks what the user's code returned: real, finite numbers of
  the right shape, refused by type otherwise.

A *file* runs in a worker process (:mod:`twolink.worker`, whose child uses
:func:`load_file` and :func:`as_real` under its own limits); :func:`call_limited`
is for Python objects handed over from the user's own program, which run in
this process. Nothing is ever executed except the code the user named.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib.util
import linecache
import math
import signal
import sys
import threading
import traceback
import types
from pathlib import Path

__all__ = ["UserCodeError", "UserTimeout", "UserValueError", "UserFrame", "load_file", "user_frames", "describe",
           "call_limited", "as_real", "resolve_path", "timer_available", "WALL_FACTOR"]

WALL_FACTOR = 4.0    # a call may wait (sleep, block) this many times its CPU-time limit
REFIRE = 0.05        # s: after a time-out the timers fire again this often until the call returns


class UserCodeError(ValueError):
    """A user's file cannot be used: missing, not Python, a syntax error, an error at import, nothing to run."""


class UserTimeout(BaseException):
    """Raised inside a user's call that ran past its time limit.

    A BaseException, like KeyboardInterrupt, so that ``except Exception:`` in the
    user's code does not swallow it; the timer fires again every
    :data:`REFIRE` seconds until the call returns, so a loop around a bare
    ``except:`` is interrupted again and again (code from a file runs in a
    worker process instead, which is simply ended: :mod:`twolink.worker`).
    """


class UserValueError(ValueError):
    """A value the user's code returned is not what twolink asked for (the message names its type)."""


@dataclasses.dataclass(frozen=True)
class UserFrame:
    """One frame of a traceback in the user's file."""

    path: str
    line: int
    function: str
    code: str

    def __str__(self) -> str:
        where = f"{self.path}:{self.line} in {self.function}"
        return f"{where}: {self.code}" if self.code else where


def resolve_path(path) -> Path:
    """The user's ``.py`` file as an absolute path; UserCodeError if it is missing, a folder or not ``.py``."""
    p = Path(path).expanduser()
    if str(path) == "":
        raise UserCodeError("the file name is empty")
    if not p.exists():
        raise UserCodeError(f"{path}: no such file")
    if p.is_dir():
        raise UserCodeError(f"{path} is a directory, not a Python file")
    if p.suffix != ".py":
        raise UserCodeError(f"{path}: expected a Python file ending in .py")
    return p.resolve()


def load_file(path, *, module_name: str | None = None) -> types.ModuleType:
    """Import the user's file ``path`` as a new module (a fresh copy on every call).

    Parameters
    ----------
    path : str or Path
        A ``.py`` file.
    module_name : str, optional
        Name to register the module under in ``sys.modules`` (so that classes defined
        in it pickle and dataclasses work); default derived from the path.

    Returns
    -------
    module

    Raises
    ------
    UserCodeError
        If the file is missing or not a ``.py`` file, does not compile (the message is
        ``FILE:LINE: syntax error: ...``), or raises while it is imported (the message
        names the error and the line of the user's file it came from).
    """
    p = resolve_path(path)
    try:
        source = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise UserCodeError(f"{path}: cannot be read ({exc})") from None
    try:
        code = compile(source, str(p), "exec")
    except SyntaxError as exc:
        line = exc.lineno if exc.lineno is not None else "?"
        raise UserCodeError(f"{path}:{line}: syntax error: {exc.msg}") from None
    except ValueError as exc:  # e.g. null bytes
        raise UserCodeError(f"{path}: cannot be compiled ({exc})") from None
    if module_name is None:
        digest = hashlib.sha1(str(p).encode()).hexdigest()[:8]
        module_name = f"twolink_user_{_identifier(p.stem)}_{digest}"
    spec = importlib.util.spec_from_loader(module_name, loader=None, origin=str(p))
    module = importlib.util.module_from_spec(spec)
    module.__file__ = str(p)
    linecache.checkcache(str(p))
    previous = sys.modules.get(module_name)
    sys.modules[module_name] = module
    try:
        exec(code, module.__dict__)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # anything else the file raises (SystemExit too) is reported, not propagated
        if previous is not None:
            sys.modules[module_name] = previous
        else:
            sys.modules.pop(module_name, None)
        raise UserCodeError(f"{path}: error while importing it: {describe(exc, p, one_line=True)}") from None
    return module


def _identifier(stem: str) -> str:
    out = "".join(c if c.isalnum() or c == "_" else "_" for c in stem)
    return out if out and not out[0].isdigit() else f"m_{out}"


def user_frames(exc: BaseException, path) -> list[UserFrame]:
    """The frames of ``exc``'s traceback that lie in the user's file ``path``, innermost last."""
    target = str(Path(path).resolve())
    frames = []
    for fs in traceback.extract_tb(exc.__traceback__):
        try:
            same = str(Path(fs.filename).resolve()) == target
        except (OSError, ValueError):
            same = False
        if same:
            linecache.checkcache(fs.filename)
            code = (linecache.getline(fs.filename, fs.lineno) or fs.line or "").strip()
            frames.append(UserFrame(str(path), int(fs.lineno), fs.name, code))
    return frames


def describe(exc: BaseException, path, one_line: bool = False) -> str:
    """``"Type: message"`` plus where in the user's file it happened (only the user's frames).

    Parameters
    ----------
    exc : BaseException
    path : str or Path
        The user's file.
    one_line : bool
        Only the innermost user frame, on the same line.
    """
    if isinstance(exc, SyntaxError) and exc.lineno is not None:
        head = f"{type(exc).__name__}: {exc.msg} (line {exc.lineno})"
    else:
        msg = " ".join(str(exc).split())
        head = f"{type(exc).__name__}: {msg}" if msg else type(exc).__name__
    frames = user_frames(exc, path)
    if not frames:
        return head
    if one_line:
        return f"{head} at {frames[-1]}"
    return "\n".join([head] + [f"  at {f}" for f in frames])


def timer_available() -> bool:
    """Whether :func:`call_limited` can interrupt a call here (Unix timers, on the main thread)."""
    return (hasattr(signal, "setitimer") and hasattr(signal, "SIGPROF")
            and threading.current_thread() is threading.main_thread())


def call_limited(fn, *args, timeout: float | None = None, **kwargs):
    """``fn(*args, **kwargs)``, interrupted with :class:`UserTimeout` when it runs too long.

    Two timers run during the call: one of the process's CPU time, which fires after
    ``timeout`` seconds of computing (so ``while True: pass`` in the user's code ends
    however busy the machine is), and one of wall time, which fires after
    ``WALL_FACTOR`` times as long (so a call that sleeps or waits ends too). Their
    handlers raise :class:`UserTimeout` (a BaseException) inside the call, the way
    pytest-timeout does it, and fire again every :data:`REFIRE` seconds until the
    call returns; a call that swallowed one still counts as timed out. Without timers
    (Windows, or not on the main thread) the call simply runs to completion.

    Parameters
    ----------
    fn : callable
    timeout : float, optional
        Seconds of CPU time, > 0; None or inf for no limit.
    """
    if timeout is None or not math.isfinite(timeout) or not timer_available():
        return fn(*args, **kwargs)
    limit = max(float(timeout), 1e-4)

    fired = []
    active = [True]

    def on_timer(signum, _frame):
        if not active[0]:   # the call has returned: a late signal must not raise inside twolink
            return
        kind = "of computing" if signum == signal.SIGPROF else "of waiting"
        fired.append(kind)
        raise UserTimeout(f"the call did not return within {timeout:g} s {kind}")

    previous = signal.signal(signal.SIGPROF, on_timer), signal.signal(signal.SIGALRM, on_timer)
    signal.setitimer(signal.ITIMER_PROF, limit, REFIRE)
    signal.setitimer(signal.ITIMER_REAL, WALL_FACTOR * limit, REFIRE)
    try:
        out = fn(*args, **kwargs)
        active[0] = False
        if fired:   # the user's code caught the time-out and returned anyway: it still timed out
            raise UserTimeout(f"the call did not return within {timeout:g} s {fired[0]}")
        return out
    finally:
        active[0] = False
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGPROF, previous[0])
        signal.signal(signal.SIGALRM, previous[1])


_REAL_SCALARS = (int, float)


def _kind_of(value) -> str | None:
    """Why ``value`` is not a real number or a (nested) sequence of them, in words, or None if it is."""
    import numpy as np

    if isinstance(value, (bool, np.bool_)):
        return "bool"
    if isinstance(value, (_REAL_SCALARS + (np.integer, np.floating))):
        return None
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "iuf":
            return None
        if value.dtype.kind == "O":
            for item in value.flat:
                bad = _kind_of(item)
                if bad is not None:
                    return f"array holding {bad}"
            return None
        return f"array of {value.dtype.name}"
    if isinstance(value, (list, tuple)):
        for item in value:
            bad = _kind_of(item)
            if bad is not None:
                return f"{type(value).__name__} holding {bad}"
        return None
    return type(value).__name__


def as_real(value, shape: tuple, what: str, unit: str = ""):
    """``value`` as a float array of ``shape``, refusing anything but real, finite numbers.

    ``bool``, ``complex``, ``str``, ``None`` and other objects are refused by their type
    (nothing is converted silently: ``[True, False]`` is not a torque, ``"14.7"`` is not a
    number); an object with ``__array__`` (a tensor, say) is converted, and a conversion
    that raises is reported as such. A shape of ``()`` also takes shape (1,) or (1, 1).

    Parameters
    ----------
    value : object
        What the user's code returned.
    shape : tuple of int
    what : str
        Who returned it, for the message: ``"torque()"``.
    unit : str
        The unit named in the message, e.g. ``"N m"``.

    Raises
    ------
    UserValueError
        With a one-line message naming the value's type (and its value, shortened).
    """
    import numpy as np

    want = f"{'two' if shape == (2,) else 'real'} numbers" + (f" ({unit})" if unit else "")
    bad = _kind_of(value)
    plain = isinstance(value, (np.generic, np.ndarray, list, tuple)) or type(value).__module__ == "builtins"
    if bad is not None and plain:
        raise UserValueError(f"{what} returned {_short(bad, value)}, not {want}")
    if bad is not None:   # some other object: numpy's conversion (it may be a tensor), refused on any error
        try:
            arr = np.asarray(value)
        except Exception as exc:  # the user's __array__ / __float__ / __len__ raised
            raise UserValueError(f"{what} returned an object of type {bad} that cannot be read as numbers "
                                 f"({type(exc).__name__}: {' '.join(str(exc).split())[:80]})") from None
        if arr.dtype.kind not in "iuf":
            raise UserValueError(f"{what} returned an object of type {bad} ({arr.dtype.name} when converted), "
                                 f"not {want}")
        value = arr
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:   # ragged lists, ints beyond float range
        raise UserValueError(f"{what} returned {_short(type(value).__name__, value)}, not {want} "
                             f"({' '.join(str(exc).split())[:80]})") from None
    if arr.shape != shape:
        if shape == () and arr.shape in ((1,), (1, 1)):
            arr = arr.reshape(())
        else:
            expected = shape if shape else "a number"
            raise UserValueError(f"{what} returned shape {arr.shape}, expected {expected}"
                                 + (f": {want}" if shape == (2,) else ""))
    if not np.all(np.isfinite(arr)):
        raise UserValueError(f"{what} returned {arr.tolist()} (not finite)")
    return arr


def _short(kind: str, value) -> str:
    try:
        text = repr(value)
    except Exception:  # the user's __repr__
        text = "?"
    text = " ".join(text.split())
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{kind} {text}"
