"""Which of twolink's own functions a student's code calls: the worker's record for ``twolink check``.

A Task 0 answer computed with ``arm.mass_matrix`` (or ``twolink._model``, or any
other function of the package) is not the student's own. While a checked
function runs, :class:`Recorder` is the thread's profile function
(``sys.setprofile``, and ``threading.setprofile`` for threads started meanwhile):
every Python function of the twolink package entered directly from code that is
not twolink's (the student's file, numpy calling back, a builtin such as ``map``)
is written down by name (``arm.mass_matrix``, ``twolink._model.mass_matrix``).
Calls twolink makes to itself underneath are not: only the entry point counts.

What would otherwise get round it is watched with an audit hook (``sys.addaudithook``,
which cannot be removed): changing the profile or trace function during a call,
starting a process, and importing twolink's compiled kernels (numba functions have
no Python frame to see), which counts against every function of the file.
Not detected: a copy of twolink's source text pasted into the student's own file.
"""

from __future__ import annotations

import os
import sys
import threading

# The Arm's parameters and plain data: reading them is not computing with the model.
ALWAYS_ALLOWED = frozenset({
    "arm.params", "arm.reach", "arm.packed", "arm.replace",
    "arm.__init__", "arm.__post_init__", "arm.__repr__", "arm.__eq__", "arm.__hash__", "arm.__setattr__",
    "arm.__getattr__", "arm.__reduce__", "arm.__getstate__", "arm.__setstate__",
})
# audit events that stand for getting round the record
_TAMPER = {"sys.setprofile": "sys.setprofile (turning off twolink's call record)",
           "sys.settrace": "sys.settrace (turning off twolink's call record)",
           "subprocess.Popen": "subprocess.Popen (another process)", "os.system": "os.system (another process)",
           "os.exec": "os.exec (another process)", "os.posix_spawn": "os.posix_spawn (another process)",
           "os.spawn": "os.spawn (another process)", "os.fork": "os.fork (another process)"}


def public_name(module: str, qualname: str) -> str:
    """How a twolink function is named in the report: ``arm.mass_matrix``, ``twolink._model.gravity``."""
    if module == "twolink.arm" and qualname.startswith("Arm."):
        return "arm." + qualname[4:]
    return f"{module}.{qualname}"


class Recorder:
    """The twolink functions the student's code calls between ``start`` and ``stop``.

    Everything the record depends on (``sys.setprofile``, ``sys.getprofile``,
    ``threading.setprofile``, the list it writes to) is captured when the recorder is made,
    before the student's file is imported, and the profile and audit functions are
    closures: patching this module, its class, ``sys`` or ``threading`` from the file
    changes nothing that the record uses.
    """

    def __init__(self, student_path):
        import twolink

        root = os.path.dirname(os.path.abspath(twolink.__file__)) + os.sep
        student = os.path.abspath(student_path) if student_path else None
        # "threads": the thread that runs the student's code and any it starts while recorded; the audit hook is
        # process-wide, and another thread of the process (a lab's kernel loader, a test runner's) is not theirs.
        state = {"calls": [], "file_wide": [], "active": False, "loading": False, "own": False, "threads": set()}
        set_profile, get_profile, set_thread_profile = sys.setprofile, sys.getprofile, threading.setprofile
        get_ident, set_add = threading.get_ident, set.add
        str_startswith, list_append = str.startswith, list.append
        tamper = dict(_TAMPER)

        def ours(filename):
            return str_startswith(filename, root) and filename != student

        def note(name, into):
            if name not in into:
                list_append(into, name)

        def hook(frame, event, arg):
            if event != "call":
                return
            set_add(state["threads"], get_ident())   # (threading.setprofile: a thread the student's code started)
            code = frame.f_code
            if not ours(code.co_filename):
                return
            back = frame.f_back
            if back is not None and ours(back.f_code.co_filename):
                return               # twolink calling itself (the worker's own loop, the model's helpers)
            note(public_name(frame.f_globals.get("__name__", "?"), code.co_qualname), state["calls"])

        def audit(event, args):
            if get_ident() not in state["threads"]:
                return
            if event == "import":
                name = args[0] if args else ""
                if (isinstance(name, str) and str_startswith(name, "twolink._kernels.")
                        and (state["active"] or state["loading"])):
                    note(f"{name} (twolink's compiled model)", state["file_wide"])
                return
            if state["active"] and not state["own"] and event in tamper:
                note(tamper[event], state["calls"])

        def start():
            state["calls"] = []
            state["threads"] = {get_ident()}
            state["own"] = True
            set_profile(hook)
            set_thread_profile(hook)
            state["own"] = False
            state["active"] = True

        def stop():
            state["active"] = False
            state["own"] = True
            if get_profile() is not hook:
                note(tamper["sys.setprofile"], state["calls"])
            set_profile(None)
            set_thread_profile(None)
            state["own"] = False
            return list(state["calls"]) + [c for c in state["file_wide"] if c not in state["calls"]]

        def loading(flag):
            state["loading"] = bool(flag)
            if flag:
                state["threads"] = {get_ident()}

        self.start, self.stop, self.set_loading = start, stop, loading
        self.is_active = lambda: state["active"]
        sys.addaudithook(audit)

    @property
    def active(self) -> bool:
        return self.is_active()


_SHARED = None


def shared(student_path=None) -> Recorder:
    """The one recorder of this process (an audit hook cannot be removed, so there is one)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = Recorder(student_path)
    return _SHARED
