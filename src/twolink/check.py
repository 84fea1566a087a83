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
import json
import math
import struct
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

__all__ = ["FUNCTIONS", "CONVENTIONS", "TOLERANCE", "SCHEMA", "STATUSES", "Row", "Report", "Rubric", "check"]

SCHEMA = 2                # version of the JSON report (1: before score, points, status and required)
STATUSES = ("pass", "fail", "todo", "error", "timeout", "forbidden")

CONVENTIONS = ("relative", "absolute")
TOLERANCE = 1e-9          # worst relative error that still passes
ARMS = 5                  # random arms a check draws by default
MAX_STATES = 100_000      # the most random states a check may draw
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
    status: str                      # one of STATUSES
    max_rel_error: float | None = None
    worst: dict | None = None        # the inputs of the worst state, plain lists (failures only)
    repro: str | None = None         # a call that reproduces the worst state (failures only)
    slip: str | None = None          # the known slip or convention mix-up it matches
    slip_id: str | None = None
    message: str | None = None       # what went wrong, in words (an error, a wrong shape, ...)
    points: float = 1.0              # what it is worth (the rubric's, default 1)
    score: float = 0.0               # points earned: all of them on a pass, none otherwise
    required: bool = True            # whether the report passes only if this row passes
    entry: str | None = None         # the worst wrong entry, "M[0,0]"
    expected: object = None          # the model's answer at the worst case (the file's convention)
    got: object = None               # the file's answer there
    forbidden: list | None = None    # the twolink functions it called that the rubric does not allow
    expected_entry: float | None = None   # the value of `entry` in `expected` and in `got`
    got_entry: float | None = None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    @property
    def feedback(self) -> str:
        """What a student reads about this row: the wrong entry, the slip, the message."""
        parts = []
        if self.status == "fail" and self.entry is not None:
            parts.append(f"{self.entry}: expected {_num(self.expected_entry)}, got {_num(self.got_entry)}")
        if self.status in ("fail", "error", "timeout", "forbidden"):
            parts += [x for x in (self.slip, self.message) if x]
        elif self.status == "pass" and self.message:
            parts.append(self.message)
        return "\n".join(parts)


def _num(x) -> str:
    return "-" if x is None else f"{x:.6g}" if abs(x) < 1e-3 or abs(x) >= 1e5 else f"{x:.4f}"


@dataclasses.dataclass
class Report:
    """The result of :func:`check`; ``print(report.table())`` shows what ``twolink check`` prints.

    ``passed`` is true only when every required row passes; ``score`` is the points of the
    rows that pass, out of ``max_score``. ``to_dict()`` is the JSON report (:data:`SCHEMA`),
    ``to_gradescope()`` Gradescope's ``results.json``.
    """

    source: str
    angles: str | None
    states: int
    arms: int
    tolerance: float
    rows: list
    output: list = dataclasses.field(default_factory=list)   # the last lines the student's code printed
    task: str = "maths"
    rubric: str | None = None          # the rubric file, if one was given
    criteria: str | None = None        # the task's pass criteria, in words

    @property
    def required(self) -> list:
        return [r.name for r in self.rows if r.required]

    @property
    def score(self) -> float:
        return float(sum(r.score for r in self.rows))

    @property
    def max_score(self) -> float:
        return float(sum(r.points for r in self.rows))

    @property
    def passed(self) -> bool:
        """Whether every required row passes (and at least one row is required)."""
        req = [r for r in self.rows if r.required]
        return bool(req) and all(r.status == "pass" for r in req)

    @property
    def exit_code(self) -> int:
        """0 when every required row passes, 1 otherwise."""
        return 0 if self.passed else 1

    def to_dict(self) -> dict:
        """Everything as plain values, for an autograder (``twolink check --json``)."""
        rows = {}
        for r in self.rows:
            d = r.to_dict()
            d["feedback"] = r.feedback or None
            rows[r.name] = d
        return {"schema": SCHEMA, "task": self.task, "source": self.source, "angles": self.angles,
                "states": self.states, "arms": self.arms, "tolerance": self.tolerance, "passed": self.passed,
                "score": self.score, "max_score": self.max_score, "required": self.required,
                "rubric": self.rubric, "criteria": self.criteria,
                "functions": rows, "output": list(self.output)}

    def to_gradescope(self) -> dict:
        """Gradescope's ``results.json``: a test per row, the score, the printed lines hidden from students."""
        tests = []
        for r in self.rows:
            text = f"{r.status.upper() if r.status != 'pass' else 'pass'}" + ("" if r.required else " (optional)")
            if r.feedback:
                text += "\n" + r.feedback
            if r.repro and r.status != "pass":
                text += "\nreproduce it with: " + r.repro
            tests.append({"name": r.name, "score": float(r.score), "max_score": float(r.points),
                          "status": "passed" if r.status == "pass" else "failed",
                          "output": text, "visibility": "visible"})
        verdict = "passed" if self.passed else "not passed"
        summary = (f"twolink check ({self.task}): {verdict}, {self.score:g} of {self.max_score:g} points; "
                   f"required: {', '.join(self.required) or 'none'}")
        return {"score": self.score, "output": summary, "visibility": "visible", "stdout_visibility": "hidden",
                "tests": tests, "extra_data": {"twolink_schema": SCHEMA, "passed": self.passed,
                                               "output": list(self.output)[-20:]}}

    def table(self) -> str:
        """The report as text: a row per function; for a failure the call that shows its worst case and why."""
        what = "functions" if self.task == "maths" else "checks"
        if self.task == "maths":
            head = (f"twolink check {self.source}: {self.angles} angles, {self.states} random states on "
                    f"{self.arms} uniform-rod arms, tolerance {self.tolerance:g}")
            lines = [head, "worst cases are calls you can paste after `import numpy as np; from twolink import Arm`"]
        else:
            lines = [f"twolink check --task {self.task} {self.source}"]
            if self.criteria:
                lines += _wrap(self.criteria)
        lines += ["", f"{'function' if self.task == 'maths' else 'check':18s} {'status':9s} {'points':>8s} "
                      f"{'worst rel. error' if self.task == 'maths' else 'measured':>16s}"]
        for r in self.rows:
            err = "-" if r.max_rel_error is None else f"{r.max_rel_error:.2e}"
            status = "pass" if r.status == "pass" else r.status.upper()
            pts = f"{r.score:g}/{r.points:g}" + ("" if r.required else "*")
            lines.append(f"{r.name:18s} {status:9s} {pts:>8s} {err:>16s}")
            if r.repro and r.status != "pass":
                lines.append(f"    {r.repro}")
            if r.feedback:
                for para in r.feedback.splitlines():
                    lines.extend("    " + part for part in _wrap(para))
        passed = sum(r.status == "pass" for r in self.rows)
        todo = sum(r.status == "todo" for r in self.rows)
        if self.task == "maths":
            tail = f"{passed} of {len(self.rows)} functions agree with twolink's model"
            tail += f"; {todo} not written yet (they raise NotImplementedError)." if todo else "."
        else:
            tail = f"{passed} of {len(self.rows)} {what} pass."
        optional = any(not r.required for r in self.rows)
        lines += ["", tail, f"score {self.score:g} of {self.max_score:g}" + (" (* optional)" if optional else "")
                  + (", passed" if self.passed else ", not passed")]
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


# --------------------------------------------- slips of a student's own derivation
def _coriolis_cross(arm, s):
    """The ``qd1 qd2`` part of ``C(q, qd) qd`` (the Coriolis term proper), from the model."""
    q, qd = s["q"], s["qd"]
    z = np.zeros_like(qd)
    one = np.stack([qd[..., 0], z[..., 1]], axis=-1)
    two = np.stack([z[..., 0], qd[..., 1]], axis=-1)
    return arm.coriolis(q, qd) - arm.coriolis(q, one) - arm.coriolis(q, two)


def _changed(fn_names, change):
    """Answers of the model of a changed arm (``change(arm) -> Arm.replace keywords``)."""
    return {n: (lambda arm, s, n=n: _reference(n, arm.replace(**change(arm)), s)) for n in fn_names}


def _at(fn_names, scale):
    """Answers of the model at the angles ``scale * q`` (a degrees/radians mix-up)."""
    return {n: (lambda arm, s, n=n: _reference(n, arm, dict(s, q=s["q"] * scale))) for n in fn_names}


_DYN = ("mass_matrix", "inverse_dynamics", "lagrangian", "momentum")
_LINKS = (((1,), "link 1"), ((2,), "link 2"), ((1, 2), "both links"))


def _model_slips():
    """Slips of one's own derivation, ``(id, words, {function: f(arm, relative states) -> relative answer})``.

    Each is the model's answer for a changed arm, at changed angles, or with one term changed.
    """
    out = []
    for links, label in _LINKS:
        tag = "".join(map(str, links))
        out.append((f"rod-inertia-1/12-{tag}",
                    f"the rod inertia of {label} about its centre is m l^2 / 12; the answer uses m l^2 (the 1/12 "
                    "is missing)",
                    _changed(_DYN, lambda arm, links=links: {f"I{i}": getattr(arm, f"m{i}") * getattr(arm, f"l{i}") ** 2
                                                             for i in links})))
        out.append((f"rod-inertia-1/3-{tag}",
                    f"the rod inertia of {label} about its joint is m l^2 / 3; the answer uses m l^2 (the 1/3 is "
                    "missing)",
                    _changed(_DYN, lambda arm, links=links: {
                        f"I{i}": 0.75 * getattr(arm, f"m{i}") * getattr(arm, f"l{i}") ** 2 for i in links})))
        out.append((f"centre-at-l-{tag}",
                    f"the centre of mass of {label} is at l/2 along the rod; the answer puts it at l (the end)",
                    _changed(_DYN + ("gravity",), lambda arm, links=links: {
                        f"lc{i}": getattr(arm, f"l{i}") for i in links})))
    for i in range(2):
        for j in range(2):
            sign = np.ones((2, 2))
            sign[i, j] = -1.0
            out.append((f"jacobian-sign-{i}{j}", f"J[{i},{j}] has the wrong sign (check the derivative of "
                        f"{'x' if i == 0 else 'y'} by q{j + 1}: d cos = -sin, d sin = +cos)",
                        {"jacobian": lambda arm, s, sign=sign: arm.jacobian(s["q"]) * sign}))
    out.append(("no-coriolis", "the Coriolis and centrifugal torques C(q, qd) qd are missing: the answer is "
                "M qdd + G only", {"inverse_dynamics": lambda arm, s: _reference("inverse_dynamics", arm, s)
                                   - arm.coriolis(s["q"], s["qd"])}))
    out.append(("no-coriolis-cross", "the Coriolis term in qd1 qd2 is missing (the centrifugal qd1^2 and qd2^2 "
                "terms are there): d/dt of dL/dqd gives it twice", {
                    "inverse_dynamics": lambda arm, s: (_reference("inverse_dynamics", arm, s)
                                                        - _coriolis_cross(arm, s))}))
    q_fns = ("fk", "jacobian", "static_torque", "mass_matrix", "gravity", "inverse_dynamics", "lagrangian",
             "momentum")
    out.append(("degrees-for-radians", "the angles are converted to radians again: they already are radians "
                "(math.radians / np.deg2rad of q); twolink's angles are radians throughout", _at(q_fns, math.pi / 180)))
    out.append(("radians-as-degrees", "the angles are converted to degrees before cos/sin, which take radians",
                _at(q_fns, 180 / math.pi)))
    return out


_MODEL_SLIPS = _model_slips()

ENTRY_NAMES = {"fk": "p", "jacobian": "J", "static_torque": "tau", "mass_matrix": "M", "gravity": "G",
               "inverse_dynamics": "tau", "lagrangian": "L", "momentum": "p", "ik": "fk(q)"}


def _entry(name, index) -> str:
    if name == "lagrangian":
        return "L"
    if name == "fk":
        return "xy"[index[0]]
    return f"{ENTRY_NAMES[name]}[{','.join(str(i) for i in index)}]"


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

    def __init__(self, path, timeout, on_output, functions=tuple(FUNCTIONS)):
        from .worker import Limits, limits_from_env

        resolve_path(path)
        self.path = str(path)
        self.timeout = limits_from_env(CALL_TIMEOUT) if timeout is None else float(timeout)
        self.limits = Limits.from_timeout(self.timeout)
        self.on_output = on_output
        self.lines: list = []
        self.worker = None
        self.arm = None
        self.functions = tuple(functions)

    def _line(self, line):
        self.lines.append(line)
        del self.lines[:-200]
        if self.on_output is not None:
            self.on_output(line)

    def start(self) -> dict:
        from .worker import Worker

        self.worker = Worker(self.path, "check", self.limits, functions=self.functions, label=self.path,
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
        at = next(i for i, a in enumerate(args) if isinstance(a, Arm))
        arm = args[at]
        inputs = list(args[:at]) + list(args[at + 1:])
        try:
            if arm is not self.arm:
                self.worker.send_arm(arm)
                self.arm = arm
            payload = self.worker.request(P.CALL, pickle.dumps((name, inputs, shape, self.timeout, at)),
                                           what=name)
        except WorkerTodo:
            raise _Todo() from None
        except WorkerRefused as exc:
            raise _Bad(str(exc)) from None
        except WorkerGone as exc:
            self.close()
            raise (_Timeout if "did not return within" in str(exc) else _Bad)(str(exc)) from None
        try:
            (n,) = P.CALL_OUT.unpack_from(payload)
            out = np.frombuffer(payload[P.CALL_OUT.size:P.CALL_OUT.size + n], dtype="<f8")
            calls = json.loads(payload[P.CALL_OUT.size + n:].decode())
            if out.size != math.prod(shape) or not all(isinstance(c, str) for c in calls):
                raise ValueError
        except (ValueError, struct.error):
            self.close()
            raise _Bad(f"{name}: its worker sent garbage") from None
        return out.reshape(shape).copy(), calls

    def close(self):
        if self.worker is not None:
            self.worker.close(drain=1.0)     # every line it printed, for the report
            self.worker = None


class _Remote:
    """A student's function that lives in the worker process."""

    def __init__(self, session, name, shape=None):
        self.session, self.name = session, name
        self.shape = FUNCTIONS[name][1] if shape is None else shape

    def __call__(self, *args):
        return self.session.call(self.name, args, self.shape)


def _call(fn, name, args, shape, path):
    """The student's answer as a float array of ``shape``, or raise ``_Bad`` with the reason in words."""
    if isinstance(fn, _Remote):
        return fn(*args)     # checked in the worker, within its limits, with the twolink calls it made
    from .worker.record import shared

    recorder = shared()
    recorder.start()
    try:
        out = call_limited(fn, *args, timeout=CALL_TIMEOUT)
        if name == "reachable" and isinstance(out, (bool, np.bool_)):
            out = float(out)          # Task 4's answer is a truth value
        return call_limited(as_real, out, shape, name, timeout=CALL_TIMEOUT), recorder.stop()
    except UserTimeout:
        raise _Timeout(f"{name} did not return within {CALL_TIMEOUT:g} s (an endless loop?)") from None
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
    finally:
        if recorder.active:
            recorder.stop()


class _Bad(Exception):
    pass


class _Timeout(_Bad):
    """The function overran its time limit."""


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


def _check_one(name, fn, arms, states, angles, path, tol, allowed=lambda call: False):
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
                got[i], calls = _call(fn, name, args, shape, path)
            except _Todo:
                return Row(name, "todo", message="not written yet (it raises NotImplementedError)")
            except _Bad as exc:
                state = {k: np.asarray(inp[k][i]).tolist() for k in FUNCTIONS[name][0]}
                return Row(name, "timeout" if isinstance(exc, _Timeout) else "error", None, state,
                           _repro(name, {k: inp[k][i] for k in inp}, arm), message=str(exc))
            banned = [c for c in calls if not allowed(c)]
            if banned:
                return Row(name, "forbidden", forbidden=banned, message=(
                    f"{name} computes its answer with twolink's own {', '.join(banned)}: write the maths "
                    "yourself (only the arm's parameters, arm.l1, arm.m2, arm.lc1, arm.I2, arm.g, ..., may be read)"))
        answers.append(got)
        if name == "ik":   # any angles that reach the target pass, whole turns included: the same pose
            q_rel = to_relative(got) if angles == "absolute" else got
            rel = np.linalg.norm(arm.fk(q_rel) - s["p"], axis=-1) / (arm.l1 + arm.l2)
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
    if err <= tol:
        row = Row(name, "pass", err)
        if name == "ik":
            turns = [(a, i) for a, got in enumerate(answers) for i in np.flatnonzero(np.max(np.abs(got), -1)
                                                                                   > 2 * math.pi + 1e-9)]
            if turns:   # beyond what atan2 - atan2 gives: say why it still passes
                a, i = turns[0]
                q = answers[a][i]
                row.message = (f"{len(turns)} answers are off by whole turns, e.g. q = {np.round(q, 4).tolist()} "
                               f"is the same pose as {np.round(wrap_angle(q), 4).tolist()}: accepted")
        return row
    row = Row(name, "fail", err, {key: np.asarray(inp[key][k]).tolist() for key in FUNCTIONS[name][0]},
              _repro(name, {key: inp[key][k] for key in inp}, arms[ai]))
    _worst_entry(row, name, answers[ai], arms[ai], states[ai], k, angles)
    _explain(row, name, answers, arms, states, angles, tol, bad_states)
    return row


def _worst_entry(row, name, answers, arm, s, k, angles):
    """The entry of the worst case that is furthest off, with the expected and the returned value."""
    got = answers[k]
    if name == "ik":
        q_rel = to_relative(got) if angles == "absolute" else got
        got_v, want = arm.fk(q_rel), s["p"][k]
    else:
        want_all = _reference(name, arm, s)
        if angles == "absolute":
            want_all = _to_absolute(name, want_all)
        want, got_v = want_all[k], got
        if name == "lagrangian":    # up to the constant fitted over all the states
            got_v = got - np.mean(answers - want_all)
    diff = np.abs(np.asarray(got_v) - np.asarray(want))
    index = np.unravel_index(int(np.argmax(diff)), diff.shape) if diff.ndim else ()
    row.entry = _entry(name, index) if name != "ik" else f"tip {'xy'[index[0]]} of fk(your q)"
    row.expected = np.asarray(want).tolist()
    row.got = np.asarray(got_v).tolist() if name != "ik" else np.asarray(got).tolist()
    row.expected_entry = float(np.asarray(want)[index])
    row.got_entry = float(np.asarray(got_v)[index])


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
    # Slips of one's own derivation, written for relative angles (mapped over for an absolute-angle file).
    def from_relative(x):
        if angles == "relative":
            return x
        return to_absolute(x) if name == "ik" else _to_absolute(name, x)

    for slip_id, words, table in _MODEL_SLIPS:
        if name in table and matches(lambda arm, s, f=table[name]: from_relative(f(arm, s))):
            row.slip, row.slip_id = words, slip_id
            return
    if name == "ik":
        def reaches(scale):
            for got, arm, s in zip(answers, arms, states):
                q = got * scale
                q_rel = to_relative(q) if angles == "absolute" else q
                if not np.max(np.linalg.norm(arm.fk(q_rel) - s["p"], axis=-1)) <= 1e-6 * (arm.l1 + arm.l2):
                    return False
            return True
        if reaches(math.pi / 180):
            row.slip_id = "ik-degrees"
            row.slip = "the angles are right in degrees: return radians (math.radians, or skip math.degrees)"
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


# ------------------------------------------------------------------- the rubric
@dataclasses.dataclass(frozen=True)
class Rubric:
    """Which rows are required, what each is worth, and which twolink calls each may make.

    A TOML file (``twolink check --rubric FILE.toml``)::

        task = "maths"                  # optional: the task it is written for (maths, follow, ...)
        allow = ["arm.reach"]           # optional: twolink functions every row may call ("*": any)

        [functions.fk]                  # a row: a Task 0 function, or a task's check
        points = 2                      # >= 0, default 1
        required = true                 # default true
        allow = ["twolink.angles.wrap_angle"]

    With a ``[functions]`` table, the rows it does not list are still checked and
    reported, worth 0 points and not required.
    """

    points: dict
    required: frozenset
    allow: dict                 # row -> tuple of allowed call names or patterns ending in "*"
    path: str | None = None

    @classmethod
    def default(cls, names, required=None) -> "Rubric":
        names = list(names)
        return cls({n: 1.0 for n in names}, frozenset(names if required is None else required),
                   {n: () for n in names})

    @classmethod
    def load(cls, path, names, task: str = "maths") -> "Rubric":
        """Read and check a rubric file; ValueError naming the problem, with the file."""
        import tomllib

        names = list(names)
        where = f"rubric {path}"
        try:
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except FileNotFoundError:
            raise ValueError(f"{where}: no such file") from None
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise ValueError(f"{where}: {' '.join(str(exc).split())}") from None
        unknown = set(data) - {"task", "allow", "functions"}
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; the keys are task, allow, "
                             "functions")
        if "task" in data and data["task"] != task:
            raise ValueError(f"{where}: written for task {data['task']!r}, but the check is for task {task!r}")
        common = _allow_list(data.get("allow", []), f"{where}: allow")
        table = data.get("functions")
        if table is None:
            base = cls.default(names)
            return cls(base.points, base.required, {n: common for n in names}, str(path))
        if not isinstance(table, dict):
            raise ValueError(f"{where}: functions must be a table of [functions.NAME] entries")
        bad = [k for k in table if k not in names]
        if bad:
            raise ValueError(f"{where}: unknown function(s) {', '.join(bad)}; task {task} has "
                             f"{', '.join(names)}")
        points, required, allow = {}, set(), {}
        for n in names:
            entry = table.get(n)
            if entry is None:
                points[n], allow[n] = 0.0, common
                continue
            if not isinstance(entry, dict):
                raise ValueError(f"{where}: functions.{n} must be a table (points, required, allow)")
            extra = set(entry) - {"points", "required", "allow"}
            if extra:
                raise ValueError(f"{where}: functions.{n}: unknown key(s) {', '.join(sorted(extra))}; the keys are "
                                 "points, required, allow")
            pts = entry.get("points", 1.0)
            if isinstance(pts, bool) or not isinstance(pts, (int, float)) or not math.isfinite(pts) or pts < 0:
                raise ValueError(f"{where}: functions.{n}.points must be a number >= 0, got {pts!r}")
            req = entry.get("required", True)
            if not isinstance(req, bool):
                raise ValueError(f"{where}: functions.{n}.required must be true or false, got {req!r}")
            points[n] = float(pts)
            if req:
                required.add(n)
            allow[n] = common + _allow_list(entry.get("allow", []), f"{where}: functions.{n}.allow")
        return cls(points, frozenset(required), allow, str(path))

    def allows(self, name):
        """A predicate: whether row ``name`` may call the twolink function named ``call``."""
        patterns = self.allow.get(name, ())

        def allowed(call):
            from .worker.record import ALWAYS_ALLOWED

            if call in ALWAYS_ALLOWED:
                return True
            return any(p == "*" or p == call or (p.endswith("*") and call.startswith(p[:-1])) for p in patterns)
        return allowed

    def apply(self, rows) -> None:
        for r in rows:
            r.points = self.points.get(r.name, 0.0)
            r.required = r.name in self.required
            r.score = r.points if r.status == "pass" else 0.0


def _allow_list(value, where):
    if not isinstance(value, list) or not all(isinstance(v, str) and v for v in value):
        raise ValueError(f"{where} must be a list of twolink function names (e.g. \"arm.fk\", "
                         f"\"twolink.angles.*\"), got {value!r}")
    return tuple(value)


def check(source, angles: str | None = None, states: int = 300, arms: int = ARMS, seed: int = 0,
          tolerance: float = TOLERANCE, *, timeout: float | None = None, on_output=None,
          rubric=None) -> Report:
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
    rubric : Rubric or path, optional
        Points, required rows and allowed twolink calls. Default: one point a function,
        every function required (for a file, all of :data:`FUNCTIONS`, those it lacks
        counted as ``todo``; for a dict or module, those it has), no twolink calls
        allowed but the arm's parameters.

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
    if rubric is not None and not isinstance(rubric, Rubric):
        rubric = Rubric.load(rubric, FUNCTIONS)
    label, fns, file_angles, path, session = _functions(source, timeout, on_output)
    try:
        if rubric is None:
            rubric = Rubric.default(FUNCTIONS if isinstance(source, (str, Path)) else fns)
        return _check(label, fns, file_angles, path, session, angles, states, arms, seed, tolerance, rubric)
    finally:
        if session is not None:
            session.close()


def _check(label, fns, file_angles, path, session, angles, states, arms, seed, tolerance, rubric):
    angles = angles if angles is not None else (file_angles or "relative")
    if angles not in CONVENTIONS:
        where = "angles" if file_angles is None or angles != file_angles else f"ANGLES in {label}"
        raise ValueError(f"{where} must be 'relative' or 'absolute', got {angles!r}")
    if not fns:
        raise UserCodeError(f"{label} defines none of the functions twolink check looks for: "
                            f"{', '.join(FUNCTIONS)}")
    if not (isinstance(states, int) and isinstance(arms, int) and 1 <= arms <= states <= MAX_STATES):
        raise ValueError(f"states and arms must be integers with 1 <= arms <= states <= {MAX_STATES}, "
                         f"got states={states!r}, arms={arms!r}")
    rng = np.random.default_rng(seed)
    arm_list = _arms(rng, arms)
    per = [states // arms + (1 if i < states % arms else 0) for i in range(arms)]
    state_list = [_states(rng, arm, n) for arm, n in zip(arm_list, per)]
    rows = []
    for name in FUNCTIONS:
        if name in fns:
            rows.append(_check_one(name, fns[name], arm_list, state_list, angles, path, tolerance,
                                   rubric.allows(name)))
        elif name in rubric.points:
            rows.append(Row(name, "todo", message=f"not written yet ({label} has no function {name})"))
    rubric.apply(rows)
    output = []
    if session is not None:
        session.close()
        output = list(session.lines)
    return Report(label, angles, states, arms, tolerance, rows, output, rubric=rubric.path)


# The pieces the task checkers (taskcheck.py) share with the Task 0 check.
Session, Remote, call_function = _Session, _Remote, _call
CallFailed, CallTimeout, NotWritten = _Bad, _Timeout, _Todo
