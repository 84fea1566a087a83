"""Code from a user's file, run in a child process that twolink starts, feeds and watches.

A controller file (``simulate custom``, ``lab --controller``, a script's
``controller``, ``twolink.lab.run(controller="FILE.py")``) and a file given to
``twolink check`` never run inside twolink's own process. A :class:`Worker`
starts ``python`` on :mod:`twolink.worker.child`, which imports the file and
answers calls over a pair of pipes (:mod:`twolink.worker.protocol`: packed
floats for a torque, about 20-40 us a round trip). Whatever the file does, twolink
keeps its own process, its output and its verdicts:

* **limits**: the import and every call run under a CPU-time limit (enforced in
  the child by a timer whose signal ends it, with ``RLIMIT_CPU`` behind it) and
  a wall-time limit (enforced here: a reply that does not come in time ends the
  child), in an address space capped with ``RLIMIT_AS``;
* **output**: the child's stdout and stderr are a pipe read by a thread here,
  kept as ``Worker.lines`` and handed to ``on_output`` line by line, never
  written to twolink's own stdout;
* **endings**: a child that exits, crashes, is killed or overruns a limit is
  reported as :class:`WorkerGone`, in the user's terms ("exited with status 0",
  "did not return within 0.5 s of computing").

Nothing the child sends is unpickled: replies are floats, text and JSON, so a
file that patches twolink inside its own process changes nothing here.
"""

from __future__ import annotations

import collections
import dataclasses
import inspect
import json
import math
import os
import pickle
import select
import signal
import subprocess
import sys
import threading
import time
import weakref
from pathlib import Path

from . import protocol as P

__all__ = ["Limits", "Worker", "WorkerGone", "WorkerRefused", "DEFAULT_LIMITS", "limits_from_env", "OUTPUT_LINES",
           "available"]

OUTPUT_LINES = 50            # lines of the child's output kept for the lab's HUD and the reports
START_ALLOWANCE = 60.0       # s: twolink's own imports in the child, on a loaded machine, before the file's


@dataclasses.dataclass(frozen=True)
class Limits:
    """The limits of a worker, in seconds and bytes.

    Attributes
    ----------
    call_cpu, call_wall : float
        CPU time and wall time of one call (torque, reset, a checked function).
    import_cpu, import_wall : float
        CPU time and wall time of importing the file (and building a class-form controller).
    memory : int
        Bytes of address space the user's code may add to the worker's own (``RLIMIT_AS``).
    """

    call_cpu: float = 0.5
    call_wall: float = 2.0
    import_cpu: float = 5.0
    import_wall: float = 10.0
    memory: int = 2 << 30

    @classmethod
    def from_timeout(cls, timeout: float, memory: int = 2 << 30) -> "Limits":
        """Limits scaled from the CPU time ``timeout`` of one call.

        A call may take 4x as long in all (at least 1 s more than its CPU time, so that a
        short limit is not tripped by a loaded machine's scheduling); the import 10x of
        computing (at least 0.5 s) and 20x in all (at least 2 s more than that).
        """
        t = float(timeout)
        import_cpu = max(10.0 * t, 0.5)
        return cls(t, max(4.0 * t, t + 1.0), import_cpu, max(20.0 * t, import_cpu + 2.0), memory)


DEFAULT_LIMITS = Limits()


def limits_from_env(default: float) -> float:
    """The call's CPU-time limit: ``TWOLINK_USER_TIMEOUT`` (s) if set to a positive number, else ``default``."""
    text = os.environ.get("TWOLINK_USER_TIMEOUT", "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"TWOLINK_USER_TIMEOUT must be a number of seconds > 0, got {text!r}") from None
    if not (value > 0.0 and value < 1e6):
        raise ValueError(f"TWOLINK_USER_TIMEOUT must be a number of seconds in (0, 1e6), got {text!r}")
    return value


def available() -> bool:
    """Whether files can run in a worker here (POSIX: pipes, poll, resource limits); elsewhere they run in process."""
    return os.name == "posix" and hasattr(select, "poll")


class WorkerRefused(Exception):
    """The user's code answered with an error (it raised, or returned something that is not numbers)."""


class WorkerTodo(Exception):
    """The user's function raised NotImplementedError (``twolink check``: not written yet)."""


class WorkerGone(Exception):
    """The worker process ended or was ended; the message says why, in the user's terms."""


_SIGNALS = {
    signal.SIGSEGV: "crashed (segmentation fault)",
    signal.SIGBUS: "crashed (bus error)",
    signal.SIGFPE: "crashed (floating-point exception)",
    signal.SIGABRT: "aborted (SIGABRT)",
    signal.SIGILL: "crashed (illegal instruction)",
    signal.SIGKILL: "was killed (SIGKILL: out of memory?)",
    signal.SIGTERM: "was terminated (SIGTERM)",
}


class _Sink:
    """Where the reader thread puts the child's lines: a deque, and the callback (weakly, if a bound method)."""

    def __init__(self, lines, callback):
        self.lines = lines
        self.callback = weakref.WeakMethod(callback) if inspect.ismethod(callback) else (lambda: callback)

    def line(self, raw):
        text = raw.decode("utf-8", "replace").rstrip("\r")
        self.lines.append(text)
        fn = self.callback()
        if fn is not None:
            try:
                fn(text)
            except Exception:  # a closed stderr must not end the reader
                pass


def _read_output(fd, sink):
    pending = b""
    try:
        while True:
            chunk = os.read(fd, 1 << 16)
            if not chunk:
                break
            pending += chunk
            *done, pending = pending.split(b"\n")
            for raw in done:
                sink.line(raw)
            if len(pending) > 1 << 16:     # a print without a newline that never ends
                sink.line(pending)
                pending = b""
    except OSError:
        pass
    finally:
        if pending:
            sink.line(pending)
        os.close(fd)


def _source_root() -> str:
    return str(Path(__file__).resolve().parents[2])


class Worker:
    """One child process running one user file.

    Parameters
    ----------
    path : str
        The user's ``.py`` file.
    mode : {"controller", "check"}
    limits : Limits
    name : str, optional
        ``FILE.py:NAME``'s name (controller mode).
    params : dict, optional
        Values of the file's PARAMS to keep where they fit (a reload keeps the live ones).
    functions : sequence of str
        The names ``twolink check`` looks for (check mode).
    label : str
        How messages name the file.
    on_output : callable, optional
        Called with each line the user's code prints (from a reader thread).

    The process starts at once; :meth:`poll` tells, without waiting, whether the
    file has been imported, and :meth:`wait` waits for it within the import limits.
    """

    def __init__(self, path, mode: str, limits: Limits = DEFAULT_LIMITS, *, name=None, params=None,
                 functions=(), label=None, on_output=None):
        self.path = str(path)
        self.label = label or self.path
        self.limits = limits
        self.on_output = on_output
        self.lines: collections.deque = collections.deque(maxlen=OUTPUT_LINES)
        self.info = None          # what the child found in the file (a dict), once imported
        self.load_error = None    # why the file did not load (one line), if it did not
        self.gone = None          # why the process ended, once it has
        self._started_at = None   # when the child began importing the file (monotonic s)
        self._buf = b""
        self._poller = None
        req_r, self._req_w = os.pipe()
        self._rep_r, rep_w = os.pipe()
        out_r, out_w = os.pipe()
        cfg = {"path": self.path, "mode": mode, "name": name, "params": params or {}, "functions": list(functions),
               "label": self.label, "limits": dataclasses.asdict(limits), "rfd": req_r, "wfd": rep_w}
        env = dict(os.environ)
        env["PYTHONUNBUFFERED"] = "1"
        for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")   # a 2x2 law needs no thread pools, and their buffers cost address space
        # The same twolink as this process's: its folder goes on the path if it is not there already (an
        # installed package's is); the current folder that `-c` puts first does not.
        boot = ("import sys\n"
                "if sys.path and sys.path[0] == '':\n    del sys.path[0]\n"
                f"if {_source_root()!r} not in sys.path:\n    sys.path.insert(0, {_source_root()!r})\n"
                "from twolink.worker.child import main\nmain(sys.argv)\n")
        try:
            self.proc = subprocess.Popen([sys.executable, "-c", boot, json.dumps(cfg)], pass_fds=(req_r, rep_w),
                                         stdin=subprocess.DEVNULL, stdout=out_w, stderr=out_w, env=env,
                                         start_new_session=True, close_fds=True)
        finally:
            os.close(req_r)
            os.close(rep_w)
            os.close(out_w)
        self._spawned_at = time.monotonic()
        # The reader holds no reference to this Worker (nor, through a bound method, to its owner), so that
        # dropping them ends the child (__del__) and with it the reader.
        sink = _Sink(self.lines, on_output)
        self._reader = threading.Thread(target=_read_output, args=(out_r, sink), daemon=True,
                                        name=f"twolink-output-{Path(self.path).name}")
        self._reader.start()

    # ------------------------------------------------------------ output

    def output(self, drain: float = 0.0) -> list:
        """The last lines the user's code printed (after waiting up to ``drain`` s for the pipe to empty)."""
        if drain > 0.0 and self.proc.poll() is not None:
            self._reader.join(drain)
        return list(self.lines)

    # ------------------------------------------------------------ the import
    def poll(self) -> str:
        """``"loading"``, ``"ready"`` or ``"failed"`` (then ``load_error`` says why), without waiting."""
        if self.info is not None:
            return "ready"
        if self.load_error is not None:
            return "failed"
        self._await_import(0.0)
        return "ready" if self.info is not None else "failed" if self.load_error is not None else "loading"

    def wait(self, timeout: float | None = None) -> bool:
        """Wait for the import (within its limits, or ``timeout`` s); True if the file loaded."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.poll() == "loading":
            left = None if end is None else end - time.monotonic()
            if left is not None and left <= 0:
                return False
            self._await_import(0.05 if left is None else min(left, 0.05))
        return self.info is not None

    def _await_import(self, wait):
        now = time.monotonic()
        if self._started_at is None:
            deadline = self._spawned_at + START_ALLOWANCE
        else:
            deadline = self._started_at + self.limits.import_wall
        try:
            msg = self._receive(min(wait, max(deadline - now, 0.0)), block_deadline=deadline)
        except WorkerGone as exc:
            self.load_error = f"{self.label}: error while importing it: {exc}"
            return
        if msg is None:
            if time.monotonic() >= deadline:
                self._kill()
                what = (f"did not finish importing within {self.limits.import_wall:g} s (a sleep, or a loop "
                        "waiting at import?)") if self._started_at is not None else "its worker process did not start"
                self.load_error = f"{self.label}: error while importing it: the file {what}"
            return
        code, payload = msg
        if code == P.STARTED:
            self._started_at = time.monotonic()
            return self._await_import(wait)
        if code == P.INFO:
            try:
                info = json.loads(payload)
                if not isinstance(info, dict):
                    raise ValueError
            except ValueError:
                self._kill()
                self.load_error = f"{self.label}: error while importing it: its worker sent garbage"
                return
            self.info = info
        elif code == P.ERROR:
            self.load_error = payload.decode("utf-8", "replace")
            self.close(drain=1.0)
        else:
            self._kill()
            self.load_error = f"{self.label}: error while importing it: its worker sent garbage"

    # ------------------------------------------------------------ calls
    def request(self, code: int, payload: bytes = b"", what: str = "the call") -> bytes:
        """Send one request and return the reply's payload (OK).

        Raises
        ------
        WorkerRefused
            The user's code raised or returned something that is not numbers (the message says which).
        WorkerTodo
            It raised NotImplementedError.
        WorkerGone
            The process ended or overran a limit; it is not usable any more.
        """
        if self.gone is not None:
            raise WorkerGone(self.gone)
        try:
            self._send(P.frame(code, payload))
        except OSError:
            raise WorkerGone(self._ended(what)) from None
        deadline = time.monotonic() + self.limits.call_wall
        msg = self._receive(self.limits.call_wall, block_deadline=deadline, what=what)
        if msg is None:
            self._kill()
            self.gone = (f"{what} did not return within {self.limits.call_wall:g} s (the limits: "
                         f"{self.limits.call_cpu:g} s of computing, {self.limits.call_wall:g} s in all; a sleep "
                         "or a blocking call?); it was stopped")
            raise WorkerGone(self.gone)
        rcode, out = msg
        if rcode == P.OK:
            return out
        if rcode == P.ERROR:
            raise WorkerRefused(out.decode("utf-8", "replace"))
        if rcode == P.TODO:
            raise WorkerTodo()
        self._kill()
        self.gone = f"{what}: its worker sent garbage"
        raise WorkerGone(self.gone)

    def _send(self, data):
        while data:
            n = os.write(self._req_w, data)
            data = data[n:]

    def _receive(self, wait, block_deadline, what="the import"):
        """One message, or None if none came within ``wait`` s; WorkerGone at end of file."""
        while True:
            if len(self._buf) >= P.HEADER.size:
                code, n = P.HEADER.unpack_from(self._buf)
                if n > P.MAX_PAYLOAD:
                    self._kill()
                    self.gone = f"{what}: its worker sent garbage"
                    raise WorkerGone(self.gone)
                if len(self._buf) >= P.HEADER.size + n:
                    payload = self._buf[P.HEADER.size:P.HEADER.size + n]
                    self._buf = self._buf[P.HEADER.size + n:]
                    return code, payload
                wait = max(block_deadline - time.monotonic(), 0.0)   # a message begun is waited for
            if self._poller is None:   # poll, not select: a process with 1024 open files can still wait
                self._poller = select.poll()
                self._poller.register(self._rep_r, select.POLLIN)
            ready = self._poller.poll(math.ceil(max(wait, 0.0) * 1000.0))
            if not ready:
                return None
            chunk = os.read(self._rep_r, 1 << 16)
            if not chunk:
                self.gone = self._ended(what)
                raise WorkerGone(self.gone)
            self._buf += chunk

    def _ended(self, what) -> str:
        try:
            rc = self.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            self._kill()
            rc = self.proc.returncode
        if rc is not None and rc >= 0:
            return f"your code exited with status {rc} in {what} (os._exit?)"
        sig = -rc if rc is not None else 0
        if sig in (signal.SIGPROF, signal.SIGXCPU):
            limit = self.limits.import_cpu if what == "the import" else self.limits.call_cpu
            return f"{what} did not return within {limit:g} s of computing (an endless loop?); it was stopped"
        try:
            name = signal.Signals(sig).name
        except ValueError:
            name = f"signal {sig}"
        return f"{what} {_SIGNALS.get(sig, f'ended its process ({name})')}"

    # ------------------------------------------------------------ ending
    def _kill(self):
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGKILL)   # its own session: the user's children go too
            except OSError:
                self.proc.kill()
        try:
            self.proc.wait(timeout=5.0)
        except subprocess.TimeoutExpired:  # pragma: no cover - a process that survives SIGKILL
            pass
        if self.gone is None:
            self.gone = "stopped"

    def close(self, drain: float = 0.05) -> None:
        """End the process and free its pipes, at once (a lab frame may be waiting).

        The child holds nothing worth a polite ending: it is killed, with any processes it
        started. What it printed before is still read; ``drain`` s are given to that.
        """
        self._kill()
        for fd in (self._req_w, self._rep_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self._req_w = self._rep_r = -1
        self._reader.join(drain)

    def __del__(self):
        try:
            if self._req_w != -1:
                self.close()
        except Exception:  # interpreter shutdown
            pass

    # ------------------------------------------------------------ helpers for callers
    def send_arm(self, arm) -> None:
        """Hand the child the arm its calls get."""
        self.request(P.ARM, pickle.dumps(arm), what="setting the arm")

    def send_params(self, values: dict) -> None:
        """The new values of the file's PARAMS."""
        self.request(P.PARAMS, json.dumps({k: float(v) for k, v in values.items()}).encode(), what="setting PARAMS")
