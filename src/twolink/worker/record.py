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
    """The twolink functions the student's code calls while :meth:`window` is open."""

    def __init__(self, student_path):
        import twolink

        self.root = os.path.dirname(os.path.abspath(twolink.__file__)) + os.sep
        self.student = os.path.abspath(student_path) if student_path else None
        self.calls: list = []
        self.file_wide: list = []    # the kernels imported, at load or in a call: against every function
        self.active = False
        self.loading = False         # the file is being imported (set by the worker around its import)
        self._own = False            # twolink's own setprofile calls are not tampering
        self._hook = self._profile   # one bound method, so that it can be recognised
        sys.addaudithook(self._audit)

    def _ours(self, filename) -> bool:
        return filename.startswith(self.root) and filename != self.student

    def _note(self, name, into=None):
        into = self.calls if into is None else into
        if name not in into:
            into.append(name)

    def _profile(self, frame, event, arg):
        if event != "call":
            return
        code = frame.f_code
        if not self._ours(code.co_filename):
            return
        back = frame.f_back
        if back is not None and self._ours(back.f_code.co_filename):
            return                   # twolink calling itself (the worker's own loop, the model's helpers)
        self._note(public_name(frame.f_globals.get("__name__", "?"), code.co_qualname))

    def _audit(self, event, args):
        if event == "import":
            name = args[0] if args else ""
            if isinstance(name, str) and name.startswith("twolink._kernels.") and (self.active or self.loading):
                self._note(f"{name} (twolink's compiled model)", self.file_wide)
            return
        if self.active and not self._own and event in _TAMPER:
            self._note(_TAMPER[event])

    def start(self):
        self.calls = []
        self._own = True
        sys.setprofile(self._hook)
        threading.setprofile(self._hook)
        self._own = False
        self.active = True

    def stop(self) -> list:
        """The calls recorded since :meth:`start` (and any kernel import of the file's)."""
        self.active = False
        self._own = True
        if sys.getprofile() is not self._hook:
            self._note(_TAMPER["sys.setprofile"])
        sys.setprofile(None)
        threading.setprofile(None)
        self._own = False
        return list(self.calls) + [c for c in self.file_wide if c not in self.calls]


_SHARED = None


def shared(student_path=None) -> Recorder:
    """The one recorder of this process (an audit hook cannot be removed, so there is one)."""
    global _SHARED
    if _SHARED is None:
        _SHARED = Recorder(student_path)
    return _SHARED
