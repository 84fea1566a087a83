"""Check a student's own Task 0 maths against twolink's verified model (``twolink check``).

A student writes any of these functions, one state at a time, in a plain
Python file (``examples/exercises/task0_template.py`` has the signatures):

=====================================  ==================================================
``fk(q, arm)``                         end-effector position ``(x, y)`` (m)
``jacobian(q, arm)``                   ``d ee / d q``, 2x2 (m/rad)
``ik(p, arm)``                         joint angles reaching ``p`` (rad), either elbow
``static_torque(q, F, arm)``           torques that push on the environment with ``F`` (N m)
``mass_matrix(q, arm)``                ``M(q)``, 2x2 (kg m^2)
``gravity(q, arm)``                    the torques that hold the arm still (N m)
``inverse_dynamics(q, qd, qdd, arm)``  ``M qdd + C qd + G`` (N m)
``lagrangian(q, qd, arm)``             ``K - V`` (J), up to a constant
``momentum(q, qd, arm)``               ``dL/dqd`` (kg m^2/s)
=====================================  ==================================================

:func:`check` calls each one it finds on a few hundred seeded random states of
uniform-rod arms (the mini-project's), compares it with the model, and
returns a :class:`Report`: one row per function with its status, its worst
relative error and the call that produced it, written so that it can be
pasted and run. In the absolute convention (``angles="absolute"`` or
``ANGLES = "absolute"`` in the file), both angles are measured from +x and
torques are the generalised forces of those angles (docs/theory.md, section 6).

Where a wrong answer matches one of the mini-project's known slips
(docs/theory.md, section 9) or a mix-up of the two angle conventions, the row
names it in plain words.
"""

from __future__ import annotations

import dataclasses
import math
import types
from pathlib import Path

import numpy as np

from . import _model
from .angles import (
    jacobian_to_absolute,
    jacobian_to_relative,
    mass_to_absolute,
    mass_to_relative,
    to_absolute,
    to_relative,
    torque_to_absolute,
    torque_to_relative,
    wrap_angle,
)
from .arm import Arm
from .usercode import UserCodeError, UserTimeout, UserValueError, as_real, call_limited, describe, resolve_path

__all__ = ["FUNCTIONS", "CONVENTIONS", "TOLERANCE", "Row", "Report", "check"]

CONVENTIONS = ("relative", "absolute")
TOLERANCE = 1e-9          # worst relative error that still passes
CALL_TIMEOUT = 2.0        # s of CPU time per call of the student's function (TWOLINK_USER_TIMEOUT overrides it)

# name -> (the inputs it takes, the shape of its result)
FUNCTIONS = {
    "fk": (("q",), (2,)),
    "jacobian": (("q",), (2, 2)),
    "ik": (("p",), (2,)),
    "static_torque": (("q", "F"), (2,)),
    "mass_matrix": (("q",), (2, 2)),
    "gravity": (("q",), (2,)),
    "inverse_dynamics": (("q", "qd", "qdd"), (2,)),
    "lagrangian": (("q", "qd"), ()),
    "momentum": (("q", "qd"), (2,)),
}


# ------------------------------------------------------------------ results
@dataclasses.dataclass
class Row:
    """The verdict on one function."""

    name: str
    status: str                      # "pass", "fail", "error", or "todo" (still raises NotImplementedError)
    max_rel_error: float | None = None
    worst: dict | None = None        # the inputs of the worst state, plain lists
    repro: str | None = None         # a call that reproduces the worst state
    slip: str | None = None          # the known slip or convention mix-up it matches
    slip_id: str | None = None
    message: str | None = None       # what went wrong, in words (an error, a wrong shape, ...)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclasses.dataclass
class Report:
    """The result of :func:`check`; ``print(report.table())`` shows what ``twolink check`` prints."""

    source: str
    angles: str
    states: int
    arms: int
    tolerance: float
    rows: list
    output: list = dataclasses.field(default_factory=list)   # the last lines the student's code printed

    @property
    def passed(self) -> bool:
        """Whether every function written agrees with the model (and at least one is written)."""
        written = [r for r in self.rows if r.status != "todo"]
        return bool(written) and all(r.status == "pass" for r in written)

    @property
    def exit_code(self) -> int:
        """0 when every function agrees, 1 when one does not."""
        return 0 if self.passed else 1

    def to_dict(self) -> dict:
        """Everything as plain values, for an autograder (``twolink check --json``)."""
        return {"source": self.source, "angles": self.angles, "states": self.states, "arms": self.arms,
                "tolerance": self.tolerance, "passed": self.passed,
                "functions": {r.name: r.to_dict() for r in self.rows}, "output": list(self.output)}

    def table(self) -> str:
        """The report as text: a row per function with the call that shows its worst case, then the slips."""
        head = (f"twolink check {self.source}: {self.angles} angles, {self.states} random states on "
                f"{self.arms} uniform-rod arms, tolerance {self.tolerance:g}")
        lines = [head, "worst cases are calls you can paste after `import numpy as np; from twolink import Arm`", "",
                 f"{'function':18s} {'status':7s} {'worst rel. error':>16s}"]
        for r in self.rows:
            err = "-" if r.max_rel_error is None else f"{r.max_rel_error:.2e}"
            status = "pass" if r.status == "pass" else r.status.upper()
            lines.append(f"{r.name:18s} {status:7s} {err:>16s}")
            if r.repro:
                lines.append(f"    {r.repro}")
            for text in ([r.slip] if r.slip else []) + ([r.message] if r.message else []):
                if r.status in ("fail", "error"):
                    lines.extend("    " + part for part in _wrap(text))
        passed = sum(r.status == "pass" for r in self.rows)
        todo = sum(r.status == "todo" for r in self.rows)
        tail = f"{passed} of {len(self.rows)} functions agree with twolink's model"
        lines += ["", tail + (f"; {todo} not written yet (they raise NotImplementedError)." if todo else ".")]
        return "\n".join(lines)


def _wrap(text, width=100):
    import textwrap

    out = []
    for i, para in enumerate(text.splitlines()):
        out += textwrap.wrap(para, width, initial_indent="-> " if i == 0 else "   ", subsequent_indent="   ")
    return out


# --------------------------------------------------------------- references
def _arms(rng, n):
    """Uniform rods (the mini-project's links), base at the origin; no link exactly 1 m long (see the slips)."""
    arms = []
    for _ in range(n):
        l1, l2 = rng.uniform(0.4, 1.8, 2)
        m1, m2 = rng.uniform(0.4, 3.0, 2)
        arms.append(Arm(float(l1), float(l2), float(m1), float(m2), g=float(rng.uniform(2.0, 15.0))))
    return arms


def _states(rng, arm, n):
    q = rng.uniform(-math.pi, math.pi, (n, 2))
    lo, hi = arm.reach
    span = hi - lo
    r = rng.uniform(lo + 0.03 * span, hi - 0.03 * span, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return {"q": q, "qd": rng.normal(0.0, 2.0, (n, 2)), "qdd": rng.normal(0.0, 5.0, (n, 2)),
            "F": rng.normal(0.0, 10.0, (n, 2)), "p": np.stack([r * np.cos(a), r * np.sin(a)], axis=-1)}


def _reference(name, arm, s):
    """twolink's answer, relative angles and motor torques, for the states ``s`` (relative)."""
    q = s["q"]
    if name == "fk":
        return arm.fk(q)
    if name == "jacobian":
        return arm.jacobian(q)
    if name == "static_torque":
        return arm.static_torque(q, s["F"])
    if name == "mass_matrix":
        return arm.mass_matrix(q)
    if name == "gravity":
        return arm.gravity(q)
    if name == "inverse_dynamics":
        return arm.inverse_dynamics(q, s["qd"], s["qdd"])
    if name == "lagrangian":
        k, v = arm.energy(q, s["qd"])
        return k - v
    if name == "momentum":
        return np.einsum("...ij,...j->...i", arm.mass_matrix(q), s["qd"])
    raise KeyError(name)


def _to_absolute(name, out):
    """A relative-convention answer re-expressed for absolute angles (``phi = A q``)."""
    if name == "jacobian":
        return jacobian_to_absolute(out)                     # J_phi = J_q A^-1
    if name == "mass_matrix":
        return mass_to_absolute(out)                         # M_phi = A^-T M A^-1
    if name in ("static_torque", "gravity", "inverse_dynamics", "momentum"):
        return torque_to_absolute(out)                       # covectors: A^-T
    return out                                               # positions and energies


def _from_absolute(name, out):
    """An absolute-convention answer re-expressed for relative angles."""
    if name == "jacobian":
        return jacobian_to_relative(out)
    if name == "mass_matrix":
        return mass_to_relative(out)
    if name in ("static_torque", "gravity", "inverse_dynamics", "momentum"):
        return torque_to_relative(out)
    return out


def _student_inputs(s, angles):
    """The states as the student's functions take them in the chosen convention."""
    if angles == "relative":
        return s
    out = dict(s)
    for key in ("q", "qd", "qdd"):        # the map is linear: rates and accelerations convert alike
        out[key] = to_absolute(s[key])
    return out


# ----------------------------------------------------- the mini-project's slips
def _slips(arm):
    """Known slips, each ``(id, words, {function: f(absolute states) -> absolute-convention answer})``.

    Each wrong answer is the model's answer (:func:`_reference_abs`) plus what the slip changes,
    written with the model's lumped parameters (``arm.params``: ``b = m2 l1 lc2``, ``d = I2 + m2 lc2^2``).
    """
    p = arm.params
    dp1 = arm.m2 * (arm.l1 - arm.l1 ** 2)    # m2 l1 qd1^2 where m2 (l1 qd1)^2 belongs: shoulder inertia
    dd = 0.75 * arm.m2 * arm.l2 ** 2 - p.d    # eq. (6): (1/2 + 1/4) m2 l2^2 where (1/12 + 1/4) m2 l2^2 belongs

    def coupling(s):
        """``b cos(phi2 - phi1)`` and ``b sin(phi2 - phi1)``: the coupling inertia and its rate term."""
        q2 = to_relative(s["q"])[..., 1]
        return p.b * np.cos(q2), p.b * np.sin(q2)

    def vec(s, v1, v2):
        lead = s["q"].shape[:-1]
        return np.stack([np.broadcast_to(v1, lead), np.broadcast_to(v2, lead)], axis=-1)

    def mat(s, m11, m12, m21, m22):
        return np.stack([vec(s, m11, m12), vec(s, m21, m22)], axis=-2)

    def slip(changes):
        """The slip's answers: the model's, plus each function's change (a function of absolute states)."""
        return {name: (lambda s, name=name, change=change: _reference_abs(name, arm, s, "absolute") + change(s))
                for name, change in changes.items()}

    def w(s, i):
        return s["qd"][..., i]

    def a(s, i):
        return s["qdd"][..., i]

    def eq6(coefficient, rate):
        """Slip 5: the qdd2 coefficient (``dd``), and/or the coupling on qd1 instead of qdd1."""
        def torque(s):
            bc = coupling(s)[0]
            return vec(s, 0.0, coefficient * dd * a(s, 1) + rate * bc * (w(s, 0) - a(s, 0)))

        def mass(s):
            return mat(s, 0.0, 0.0, -rate * coupling(s)[0], coefficient * dd)
        return slip({"inverse_dynamics": torque, "mass_matrix": mass})

    def ik_variant(use_atan, beta_sign):
        def f(s):
            x, y = s["p"][..., 0], s["p"][..., 1]
            c2, s2, k1 = _model.ik_terms(arm.l1, arm.l2, np.hypot(x, y))   # the elbow terms of the model's IK
            th = np.arctan2(s2, c2)
            with np.errstate(divide="ignore", invalid="ignore"):
                alpha = np.arctan(y / x) if use_atan else np.arctan2(y, x)
                beta = np.arctan(arm.l2 * s2 / k1) if use_atan else np.arctan2(arm.l2 * s2, k1)
            q1 = alpha + beta_sign * beta
            return np.stack([q1, q1 + th], axis=-1)
        return f

    return [
        ("l1-qd1-squared",
         "the term m2 (l1 qd1)^2 is written m2 l1 qd1^2, as in the mini-project's printed Lagrangian "
         "(docs/theory.md, section 9, slip 2): the square belongs to l1 qd1, so the shoulder's inertia "
         "gets m2 l1^2, not m2 l1",
         slip({"lagrangian": lambda s: 0.5 * dp1 * w(s, 0) ** 2,
               "momentum": lambda s: vec(s, dp1 * w(s, 0), 0.0),
               "mass_matrix": lambda s: mat(s, dp1, 0.0, 0.0, 0.0),
               "inverse_dynamics": lambda s: vec(s, dp1 * a(s, 0), 0.0)})),
        ("half-missing-dL-dqd2",
         "dL/dqd2 is missing a factor 1/2 on its coupling term, as in the mini-project (docs/theory.md, "
         "section 9, slip 3): differentiating (1/2) m2 l1 l2 cos(q2 - q1) qd1 qd2 by qd2 keeps the 1/2",
         # p2 gains b cos(phi2 - phi1) qd1; the elbow's torque gains its time derivative.
         slip({"momentum": lambda s: vec(s, 0.0, coupling(s)[0] * w(s, 0)),
               "mass_matrix": lambda s: mat(s, 0.0, 0.0, coupling(s)[0], 0.0),
               "inverse_dynamics": lambda s: vec(s, 0.0, coupling(s)[0] * a(s, 0)
                                                 + coupling(s)[1] * w(s, 0) * (w(s, 0) - w(s, 1)))})),
        ("eq6-coefficient-and-qd1",
         "both slips of the mini-project's equation (6) (docs/theory.md, section 9, slip 5): the qdd2 "
         "coefficient is (1/12 + 1/4) m2 l2^2 = m2 l2^2 / 3, not (1/2 + 1/4) m2 l2^2, and the cos(q2 - q1) "
         "coupling multiplies qdd1, not qd1",
         eq6(True, True)),
        ("eq6-coefficient",
         "the qdd2 coefficient of the elbow equation is (1/12 + 1/4) m2 l2^2 = m2 l2^2 / 3; the "
         "mini-project's equation (6) prints (1/2 + 1/4) m2 l2^2 (docs/theory.md, section 9, slip 5)",
         eq6(True, False)),
        ("eq6-qd1",
         "in the elbow equation the (1/2) m2 l1 l2 cos(q2 - q1) coupling multiplies the acceleration qdd1, "
         "not the rate qd1 as in the mini-project's equation (6) (docs/theory.md, section 9, slip 5)",
         eq6(False, True)),
        ("tan-inverse",
         "tan^-1(y/x) only knows the half-plane x > 0: for targets with x < 0 it is off by pi and the arm "
         "points the wrong way; use atan2(y, x) (and atan2 for the elbow's angle too) (docs/theory.md, "
         "section 4). The rest is right once the mini-project's \"alpha = alpha - beta\" is read as "
         "q1 = alpha - beta.",
         {"ik": ik_variant(True, -1.0)}),
        ("alpha-minus-beta",
         "the mini-project's \"alpha = alpha - beta\" means the shoulder angle is q1 = alpha - beta, with "
         "alpha = atan2(y, x) the direction of the target and beta the angle between link 1 and that "
         "direction (docs/theory.md, section 9, item 7)",
         {"ik": ik_variant(False, 0.0)}),
        ("alpha-minus-beta-and-tan-inverse",
         "two slips: the shoulder angle is q1 = alpha - beta (\"alpha = alpha - beta\" in the mini-project), "
         "and tan^-1(y/x) must be atan2(y, x) for targets with x < 0 (docs/theory.md, sections 4 and 9)",
         {"ik": ik_variant(True, 0.0)}),
        ("beta-sign",
         "q1 = alpha + beta with q2 = q1 + theta mixes the two elbows: with theta = acos(...) >= 0 the "
         "shoulder angle is alpha - beta (docs/theory.md, section 4)",
         {"ik": ik_variant(False, 1.0)}),
    ]


# ------------------------------------------------------------------- checking
def _functions(source, timeout=None, on_output=None):
    """``(label, {name: callable}, ANGLES or None, path or None, session or None)`` from a path, a module or a dict.

    A file is imported in a worker process (:mod:`twolink.worker`); its functions are
    :class:`_Remote` stand-ins that call into it, so the grading stays in this process.
    """
    if isinstance(source, (str, Path)):
        from .worker import available

        if not available():   # no worker processes on this platform: the file is imported here
            from .usercode import load_file

            module = load_file(source)
            return str(source), _functions_of(vars(module)), getattr(module, "ANGLES", None), Path(source), None
        session = _Session(source, timeout, on_output)
        info = session.start()
        fns = {name: _Remote(session, name) for name in FUNCTIONS if name in (info.get("functions") or ())}
        angles = info.get("angles")
        return str(source), fns, angles if isinstance(angles, str) else None, Path(source), session
    if isinstance(source, types.ModuleType):
        path = getattr(source, "__file__", None)
        return source.__name__, _functions_of(vars(source)), getattr(source, "ANGLES", None), path, None
    if isinstance(source, dict):
        return "<functions>", _functions_of(source), source.get("ANGLES"), None, None
    raise ValueError(f"source must be a file path, a module or a dict of functions, got {type(source).__name__}")


def _functions_of(namespace):
    return {name: namespace[name] for name in FUNCTIONS if callable(namespace.get(name))}


class _Session:
    """The worker process running a student's file, started again after it has died."""

    def __init__(self, path, timeout, on_output):
        from .worker import Limits, limits_from_env

        resolve_path(path)
        self.path = str(path)
        self.timeout = limits_from_env(CALL_TIMEOUT) if timeout is None else float(timeout)
        self.limits = Limits.from_timeout(self.timeout)
        self.on_output = on_output
        self.lines: list = []
        self.worker = None
        self.arm = None

    def _line(self, line):
        self.lines.append(line)
        del self.lines[:-200]
        if self.on_output is not None:
            self.on_output(line)

    def start(self) -> dict:
        from .worker import Worker

        self.worker = Worker(self.path, "check", self.limits, functions=tuple(FUNCTIONS), label=self.path,
                             on_output=self._line)
        self.arm = None
        if not self.worker.wait():
            error = self.worker.load_error or f"{self.path}: did not load"
            self.close()
            exc = UserCodeError(error)
            exc.output = list(self.lines)
            raise exc
        return self.worker.info

    def call(self, name, args, shape):
        import pickle

        from .worker import WorkerGone, WorkerRefused, WorkerTodo
        from .worker import protocol as P

        if self.worker is None:
            try:
                self.start()
            except UserCodeError as exc:
                raise _Bad(f"{name}: the file no longer loads: {exc}") from None
        *inputs, arm = args
        try:
            if arm is not self.arm:
                self.worker.send_arm(arm)
                self.arm = arm
            payload = self.worker.request(P.CALL, pickle.dumps((name, inputs, shape, self.timeout)), what=name)
        except WorkerTodo:
            raise _Todo() from None
        except WorkerRefused as exc:
            raise _Bad(str(exc)) from None
        except WorkerGone as exc:
            self.close()
            raise _Bad(str(exc)) from None
        out = np.frombuffer(payload, dtype="<f8")
        if out.size != math.prod(shape):
            self.close()
            raise _Bad(f"{name}: its worker sent garbage")
        return out.reshape(shape).copy()

    def close(self):
        if self.worker is not None:
            self.worker.close(drain=1.0)     # every line it printed, for the report
            self.worker = None


class _Remote:
    """A student's function that lives in the worker process."""

    def __init__(self, session, name):
        self.session, self.name = session, name

    def __call__(self, *args):
        return self.session.call(self.name, args, FUNCTIONS[self.name][1])


def _call(fn, name, args, shape, path):
    """The student's answer as a float array of ``shape``, or raise ``_Bad`` with the reason in words."""
    if isinstance(fn, _Remote):
        return fn(*args)     # checked in the worker, within its limits
    try:
        out = call_limited(fn, *args, timeout=CALL_TIMEOUT)
        return call_limited(as_real, out, shape, name, timeout=CALL_TIMEOUT)
    except UserTimeout:
        raise _Bad(f"{name} did not return within {CALL_TIMEOUT:g} s (an endless loop?)") from None
    except UserValueError as exc:
        raise _Bad(str(exc)) from None
    except NotImplementedError:
        raise _Todo() from None
    except KeyboardInterrupt:
        raise
    except SystemExit as exc:
        raise _Bad(f"{name} called sys.exit({exc.code!r})") from None
    except Exception as exc:  # the student's code: report it, never crash
        raise _Bad(f"{name} raised " + (describe(exc, path) if path else f"{type(exc).__name__}: {exc}")) from None


class _Bad(Exception):
    pass


class _Todo(Exception):
    """The function is still the template's stub."""


def _fmt(x) -> str:
    return "[" + ", ".join(repr(float(v)) for v in np.ravel(x)) + "]"


def _arm_repr(arm) -> str:
    return f"Arm(l1={arm.l1!r}, l2={arm.l2!r}, m1={arm.m1!r}, m2={arm.m2!r}, g={arm.g!r})"


def _repro(name, inputs, arm) -> str:
    args = ", ".join(f"np.array({_fmt(inputs[k])})" for k in FUNCTIONS[name][0])
    return f"{name}({args}, {_arm_repr(arm)})"


def _rel(got, want, floor):
    """Per-state relative error ``|got - want| / max(|want|, floor)`` over the last axes."""
    axes = tuple(range(1, got.ndim))
    diff = np.max(np.abs(got - want), axis=axes) if axes else np.abs(got - want)
    size = np.max(np.abs(want), axis=axes) if axes else np.abs(want)
    return diff / np.maximum(size, floor)


def _floor(name, arm, want):
    """A magnitude below which an answer counts as zero: the arm's own scale for that quantity."""
    typical = float(np.median(np.max(np.abs(want), axis=tuple(range(1, want.ndim))) if want.ndim > 1
                              else np.abs(want)))
    return max(1e-6 * typical, 1e-12 * (arm.l1 + arm.l2), 1e-300)


def _check_one(name, fn, arms, states, angles, path, tol):
    shape = FUNCTIONS[name][1]
    worst = (-1.0, None, None)
    bad_states = []   # (arm index, state index) where it fails
    answers = []
    for ai, (arm, s) in enumerate(zip(arms, states)):
        inp = _student_inputs(s, angles)
        n = len(s["q"])
        got = np.empty((n,) + shape)
        for i in range(n):
            args = [np.array(inp[k][i]) for k in FUNCTIONS[name][0]] + [arm]
            try:
                got[i] = _call(fn, name, args, shape, path)
            except _Todo:
                return Row(name, "todo", message="not written yet (it raises NotImplementedError)")
            except _Bad as exc:
                state = {k: np.asarray(inp[k][i]).tolist() for k in FUNCTIONS[name][0]}
                return Row(name, "error", None, state, _repro(name, {k: inp[k][i] for k in inp}, arm),
                           message=str(exc))
        answers.append(got)
        if name == "ik":
            q_rel = to_relative(got) if angles == "absolute" else got
            rel = np.linalg.norm(arm.fk(q_rel) - s["p"], axis=-1) / (arm.l1 + arm.l2)
            beyond = np.max(np.abs(got), axis=-1) > 2.0 * math.pi + 1e-9
            rel = np.where(beyond, np.maximum(rel, 1.0), rel)
        else:
            want = _reference(name, arm, s)
            if angles == "absolute":
                want = _to_absolute(name, want)
            if name == "lagrangian":  # up to a constant per arm
                got = got - np.mean(got - want)
            rel = _rel(got, want, _floor(name, arm, want))
        k = int(np.argmax(rel))
        if rel[k] > worst[0]:
            worst = (float(rel[k]), ai, k)
        bad_states += [(ai, int(i)) for i in np.flatnonzero(rel > tol)]
    err, ai, k = worst
    inp = _student_inputs(states[ai], angles)
    row = Row(name, "pass" if err <= tol else "fail", err,
              {key: np.asarray(inp[key][k]).tolist() for key in FUNCTIONS[name][0]},
              _repro(name, {key: inp[key][k] for key in inp}, arms[ai]))
    if row.status == "fail":
        _explain(row, name, answers, arms, states, angles, tol, bad_states)
    return row


def _explain(row, name, answers, arms, states, angles, tol, bad_states):
    """Name the slip or mix-up the wrong answers match, if any."""
    def matches(expected):
        """Whether the answers equal ``expected(arm, s)`` (in the student's convention) on every arm."""
        for got, arm, s in zip(answers, arms, states):
            want = expected(arm, s)
            if name == "ik":
                if not np.max(np.abs(wrap_angle(got - want))) <= 1e-9:
                    return False
                continue
            g = got - np.mean(got - want) if name == "lagrangian" else got
            if not np.max(_rel(g, want, _floor(name, arm, want))) <= tol:
                return False
        return True

    def in_student_convention(x):
        if angles == "absolute":
            return x
        return to_relative(x) if name == "ik" else _from_absolute(name, x)

    # The mini-project's slips, written for absolute angles (mapped over for a relative-angle file).
    for slip_id, words, table in _slips(arms[0]):
        if name in table and matches(lambda arm, s, sid=slip_id: in_student_convention(
                _slip_fn(arm, sid, name)(_student_inputs(s, "absolute")))):
            row.slip, row.slip_id = words, slip_id
            return
    # A file written for the other convention.
    other = "absolute" if angles == "relative" else "relative"
    if name == "ik":
        other_ok = all(np.max(np.linalg.norm(arm.fk(to_relative(got) if other == "absolute" else got) - s["p"],
                                             axis=-1)) <= tol * (arm.l1 + arm.l2)
                       for got, arm, s in zip(answers, arms, states))
    else:
        other_ok = matches(lambda arm, s: _reference_abs(name, arm, _student_inputs(s, angles), other))
    if other_ok:
        row.slip_id = f"{other}-angles"
        row.slip = (f"this is the right answer for {other} angles, but the file is being checked in {angles} "
                    f"angles: run `twolink check FILE --angles {other}`, or put ANGLES = \"{other}\" in the file")
        return
    if angles == "relative" and name in ("static_torque", "gravity", "inverse_dynamics") and matches(
            lambda arm, s: _to_absolute(name, _reference(name, arm, s))):
        row.slip_id = "absolute-torques"
        row.slip = ("these are the generalised forces of the absolute angles (like the mini-project's Task 2 "
                    "torques), not the motor torques: the shoulder motor also carries the elbow motor's "
                    "reaction, so it supplies tau1 + tau2 (docs/theory.md, section 6)")
        return
    if name == "ik" and bad_states and all(states[a]["p"][i, 0] < 0 for a, i in bad_states):
        row.message = ("it fails only for targets with x < 0: the quadrant is lost somewhere "
                       "(tan^-1(y/x) instead of atan2(y, x)?)")


def _relative_states(s_abs):
    """Absolute-angle states back to relative angles (the reference works in those)."""
    out = dict(s_abs)
    for key in ("q", "qd", "qdd"):
        out[key] = to_relative(s_abs[key])
    return out


def _reference_abs(name, arm, states_, convention):
    """The model's answer in ``convention`` for states whose angles are read in that convention.

    Used to recognise a file written for the other convention: its inputs are then read as
    that convention's angles.
    """
    if convention == "absolute":
        return _to_absolute(name, _reference(name, arm, _relative_states(states_)))
    return _reference(name, arm, states_)


def _slip_fn(arm, slip_id, name):
    for sid, _words, table in _slips(arm):
        if sid == slip_id:
            return table[name]
    raise KeyError(slip_id)


def check(source, angles: str | None = None, states: int = 300, arms: int = 5, seed: int = 0,
          tolerance: float = TOLERANCE, *, timeout: float | None = None, on_output=None) -> Report:
    """Compare a student's Task 0 functions with twolink's model.

    Parameters
    ----------
    source : str, Path, module or dict
        A ``.py`` file, an imported module, or a dict of functions (e.g. ``globals()``
        in a notebook). Any of the names in :data:`FUNCTIONS` are checked.
    angles : {"relative", "absolute"}, optional
        The convention the functions use; default the file's ``ANGLES``, else relative.
    states : int
        Random states in all, spread over ``arms`` uniform-rod arms (seeded).
    arms : int
    seed : int
    tolerance : float
        Worst relative error that passes.
    timeout : float, optional
        Seconds of computing per call of a file's function (default 2, or
        ``TWOLINK_USER_TIMEOUT``); the file runs in a worker process, ended at this
        limit or 4 times as long in all, and restarted for the next function.
    on_output : callable, optional
        Called with each line the file prints (they are also in ``Report.output``).

    Returns
    -------
    Report

    Raises
    ------
    twolink.usercode.UserCodeError
        If the file cannot be loaded or defines none of the functions.
    ValueError
        For a bad ``angles``, ``states`` or ``arms``.
    """
    label, fns, file_angles, path, session = _functions(source, timeout, on_output)
    try:
        return _check(label, fns, file_angles, path, session, angles, states, arms, seed, tolerance)
    finally:
        if session is not None:
            session.close()


def _check(label, fns, file_angles, path, session, angles, states, arms, seed, tolerance):
    angles = angles if angles is not None else (file_angles or "relative")
    if angles not in CONVENTIONS:
        where = "angles" if file_angles is None or angles != file_angles else f"ANGLES in {label}"
        raise ValueError(f"{where} must be 'relative' or 'absolute', got {angles!r}")
    if not fns:
        raise UserCodeError(f"{label} defines none of the functions twolink check looks for: "
                            f"{', '.join(FUNCTIONS)}")
    if not (isinstance(states, int) and isinstance(arms, int) and 1 <= arms <= states <= 100_000):
        raise ValueError(f"states and arms must be integers with 1 <= arms <= states <= 100000, "
                         f"got states={states!r}, arms={arms!r}")
    rng = np.random.default_rng(seed)
    arm_list = _arms(rng, arms)
    per = [states // arms + (1 if i < states % arms else 0) for i in range(arms)]
    state_list = [_states(rng, arm, n) for arm, n in zip(arm_list, per)]
    rows = [_check_one(name, fns[name], arm_list, state_list, angles, path, tolerance)
            for name in FUNCTIONS if name in fns]
    output = []
    if session is not None:
        session.close()
        output = list(session.lines)
    return Report(label, angles, states, arms, tolerance, rows, output)
