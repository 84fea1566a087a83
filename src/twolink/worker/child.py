"""The worker process: imports the user's file and answers twolink's calls, inside its limits.

Started by :class:`twolink.worker.Worker` as ``python -c ...`` with one JSON
argument (the file, the mode, the limits, the pipe descriptors). It imports as
little of twolink as the mode needs, then

* lowers its own limits: an address space (``RLIMIT_AS``), and around the
  import and every call a CPU-time timer (``ITIMER_PROF``, whose signal ends
  the process: no ``except`` can catch it) with ``RLIMIT_CPU`` behind it;
* imports the file, reports what it found (:data:`~twolink.worker.protocol.INFO`),
  and serves requests until twolink closes the pipe.

Everything the user's code returns is checked here (:func:`twolink.usercode.as_real`),
within the limits, so a ``__float__`` that loops ends this process, not twolink's.
Its stdout and stderr are a pipe twolink reads; the replies go through their own pipe.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import resource
import signal
import sys
import time

from . import protocol as P


class _Channel:
    def __init__(self, rfd, wfd):
        self.rfd, self.wfd = rfd, wfd
        self.buf = b""

    def send(self, code, payload=b""):
        data = P.frame(code, payload)
        while data:
            n = os.write(self.wfd, data)
            data = data[n:]

    def receive(self):
        """(code, payload), or None when twolink has gone."""
        while True:
            if len(self.buf) >= P.HEADER.size:
                code, n = P.HEADER.unpack_from(self.buf)
                if len(self.buf) >= P.HEADER.size + n:
                    payload = self.buf[P.HEADER.size:P.HEADER.size + n]
                    self.buf = self.buf[P.HEADER.size + n:]
                    return code, payload
            chunk = os.read(self.rfd, 1 << 16)
            if not chunk:
                return None
            self.buf += chunk


class _Limits:
    """The CPU-time limit around one piece of the user's code."""

    def __init__(self, cpu):
        self.cpu = float(cpu)

    def __enter__(self):
        # SIGPROF's default action ends the process; re-installed each time, in case the user's code changed it.
        signal.signal(signal.SIGPROF, signal.SIG_DFL)
        signal.signal(signal.SIGXCPU, signal.SIG_DFL)
        used = time.process_time()
        soft, hard = resource.getrlimit(resource.RLIMIT_CPU)
        want = math.ceil(used + self.cpu) + 1
        if hard == resource.RLIM_INFINITY or want <= hard:
            resource.setrlimit(resource.RLIMIT_CPU, (want, hard))
        signal.setitimer(signal.ITIMER_PROF, self.cpu)
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        self.elapsed = time.perf_counter() - self.start
        return False


def _limit_memory(extra):
    """Cap the address space at what the process uses now plus ``extra`` bytes."""
    if not extra or extra <= 0:
        return
    try:
        with open("/proc/self/statm") as f:
            used = int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        used = 0
    limit = int(used + extra)
    _soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    try:
        resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    except (ValueError, OSError):
        pass


def _die_with_parent():
    try:  # Linux: end this process if twolink's ends while the user's code sleeps
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _explain(exc, path, what):
    from ..usercode import describe

    if isinstance(exc, SystemExit):
        return f"{what} called sys.exit({exc.code!r})"
    return f"{what} raised {describe(exc, path)}"


def main(argv) -> None:
    cfg = json.loads(argv[1])
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # Ctrl-C is twolink's to handle
    _die_with_parent()
    ch = _Channel(cfg["rfd"], cfg["wfd"])
    limits = cfg["limits"]
    import numpy as np

    from ..arm import Arm  # noqa: F401  (the arms twolink sends are unpickled here)
    from ..usercode import UserCodeError, UserValueError, as_real, load_file

    mode = cfg["mode"]
    law = kind = reset_fn = instance = None
    functions = {}
    if mode == "controller":
        from ..control.user import Goal, build_instance, check_law_signature, merge_params, parse_params, pick_law
    _limit_memory(limits["memory"])
    path = cfg["path"]
    recorder = None
    if mode == "check":   # before the import: a kernel imported at load time counts too
        from .record import shared

        recorder = shared(path)
        record_start, record_stop = recorder.start, recorder.stop   # before the file can patch anything
    dumps, as_real_ = json.dumps, as_real
    ch.send(P.STARTED)

    # ---------------------------------------------------------------- the import
    try:
        with _Limits(limits["import_cpu"]):
            if recorder is not None:
                recorder.set_loading(True)
            module = load_file(path)
            if recorder is not None:
                recorder.set_loading(False)
            if mode == "controller":
                law, kind = pick_law(module, cfg["name"], path)
                specs = parse_params(getattr(module, "PARAMS", None), path)
                if kind == "function":
                    check_law_signature(law, path)
                params = merge_params(specs, cfg.get("params") or {})
                reset_fn = getattr(module, "reset", None) if kind == "function" else None
                reset_fn = reset_fn if callable(reset_fn) else None
                instance = build_instance(law, params, cfg["label"], path) if kind == "class" else None
                info = {"kind": kind, "specs": {k: list(v) for k, v in specs.items()}, "params": params,
                        "has_reset": reset_fn is not None}
            else:
                names = cfg["functions"]
                functions = {n: getattr(module, n) for n in names if callable(getattr(module, n, None))}
                angles = getattr(module, "ANGLES", None)
                info = {"functions": sorted(functions),
                        "angles": None if angles is None else (angles if isinstance(angles, str) else repr(angles))}
    except UserCodeError as exc:
        ch.send(P.ERROR, str(exc).encode("utf-8", "replace"))
        return
    except BaseException as exc:  # the user's constructor or PARAMS (SystemExit too)
        ch.send(P.ERROR, f"{path}: {_explain(exc, path, 'loading it')}".encode("utf-8", "replace"))
        return
    ch.send(P.INFO, dumps(info).encode())

    # ---------------------------------------------------------------- the calls
    call_cpu = limits["call_cpu"]
    arm = None
    last = None
    goal = None
    state = {"params": info.get("params", {})}

    def make_goal(x):
        return Goal.make(x[8:10], x[10:12], x[5:7], state["params"])

    while True:
        msg = ch.receive()
        if msg is None or msg[0] == P.QUIT:
            return
        code, payload = msg
        try:
            if code == P.TORQUE or code == P.RESET:
                x = P.TORQUE_IN.unpack(payload)
                if goal is None or x[5:7] != last[5:7] or x[8:12] != last[8:12]:
                    goal = make_goal(x)
                last = x
                q = np.array(x[1:3])
                qd = np.array(x[3:5])
                q.flags.writeable = False
                qd.flags.writeable = False
                what = "torque()" if code == P.TORQUE else "reset()"
                try:
                    with _Limits(x[12]) as lim:
                        if kind == "function":
                            if code == P.TORQUE:
                                out = law(x[0], q, qd, goal, arm)
                            elif reset_fn is not None:
                                reset_fn(x[0], q, qd, goal, arm)
                        else:
                            instance.goal = goal
                            if code == P.TORQUE:
                                f = np.array(x[5:7])
                                f.flags.writeable = False
                                out = instance.torque(arm, x[0], q, qd, f, x[7])
                            else:
                                instance.reset(arm, x[0], q, qd)
                        if code == P.TORQUE:
                            tau = as_real(out, (2,), "torque()", "N m")
                except UserValueError as exc:
                    ch.send(P.ERROR, str(exc).encode("utf-8", "replace"))
                    continue
                except BaseException as exc:  # the user's code, whatever it raised
                    ch.send(P.ERROR, _explain(exc, path, what).encode("utf-8", "replace"))
                    continue
                if code == P.TORQUE:
                    ch.send(P.OK, P.TORQUE_OUT.pack(float(tau[0]), float(tau[1]), lim.elapsed))
                else:
                    ch.send(P.OK, P.ELAPSED.pack(lim.elapsed))
            elif code == P.ARM:
                arm = pickle.loads(payload)
                ch.send(P.OK)
            elif code == P.PARAMS:
                values = json.loads(payload)
                state["params"].update(values)
                if last is not None:
                    goal = make_goal(last)
                else:
                    goal = None
                if instance is not None:
                    for k, v in values.items():
                        if hasattr(instance, k):
                            with _Limits(call_cpu):
                                setattr(instance, k, v)
                ch.send(P.OK)
            elif code == P.CALL:
                name, args, shape, cpu, *where = pickle.loads(payload)
                at = where[0] if where else len(args)      # where the arm goes among the arguments
                calls = []
                try:
                    with _Limits(cpu):
                        record_start()
                        try:
                            out = functions[name](*args[:at], arm, *args[at:])
                            if name == "reachable" and isinstance(out, (bool, np.bool_)):
                                out = float(out)          # Task 4's answer is a truth value
                            arr = as_real_(out, tuple(shape), name)
                        finally:
                            calls = record_stop()
                except NotImplementedError:
                    ch.send(P.TODO)
                    continue
                except UserValueError as exc:
                    ch.send(P.ERROR, str(exc).encode("utf-8", "replace"))
                    continue
                except BaseException as exc:  # the student's code
                    ch.send(P.ERROR, _explain(exc, path, name).encode("utf-8", "replace"))
                    continue
                data = np.ascontiguousarray(arr, dtype="<f8").tobytes()
                ch.send(P.OK, P.CALL_OUT.pack(len(data)) + data + dumps(calls).encode())
            else:
                ch.send(P.ERROR, f"unknown request {code}".encode())
        except BaseException as exc:  # setattr of a PARAMS value, an arm that does not unpickle, ...
            ch.send(P.ERROR, _explain(exc, path, "your code").encode("utf-8", "replace"))


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv)
