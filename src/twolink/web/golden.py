"""Write golden.json: the Python package's own numbers that the browser port is held to.

``python -m twolink.web.golden`` (or ``python src/twolink/web/golden.py``) writes the file beside this
script; ``node --test src/twolink/web/`` checks the JavaScript port against it (model functions to
1e-12 relative, the 10 s runs to 1e-9), and tests/test_web_golden.py fails when the committed file
no longer matches what the package computes.

What it holds:

* ``model``: random arms and states, and for each the end-effector position, Jacobian, mass matrix,
  gravity, Coriolis terms, forward and inverse dynamics (with an end-effector force), energy, and
  the inverse kinematics of a reachable point on both elbow branches.
* ``runs``: 10 s RK4 runs at dt = 1 ms of every controller the port has (ComputedTorque, PDGravity,
  Impedance in its spring and location modes, WallPush against a wall, KinematicFollower, a passive arm), on the
  numpy reference loop (``fast=False``), every 100th step kept.

The arms have no joint friction: twolink's Python model has none yet, so the port's ``b``/``cf``
terms are checked in the JavaScript tests against the frictionless dynamics with the friction torque
added, not against golden vectors; add them here when the Python Arm has them.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden.json"
EVERY = 100        # keep every 100th step of a run
SEED = 20261224


def _arm_params(rng) -> dict:
    l1, l2 = rng.uniform(0.3, 1.5, 2)
    m1, m2 = rng.uniform(0.3, 3.0, 2)
    return {"l1": l1, "l2": l2, "m1": m1, "m2": m2,
            "lc1": l1 * rng.uniform(0.2, 0.8), "lc2": l2 * rng.uniform(0.2, 0.8),
            "I1": m1 * l1 ** 2 * rng.uniform(0.02, 0.15), "I2": m2 * l2 ** 2 * rng.uniform(0.02, 0.15),
            "g": rng.uniform(0.0, 12.0), "base": [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)]}


def _floats(x):
    return np.asarray(x, dtype=float).tolist()


def model_cases(n: int = 24) -> list[dict]:
    """Random arms and states with every model function's value."""
    from twolink import Arm, _model

    rng = np.random.default_rng(SEED)
    out = []
    for _ in range(n):
        prm = _arm_params(rng)
        arm = Arm(**{k: v for k, v in prm.items() if k != "base"}, base=tuple(prm["base"]))
        p = arm.params
        q = rng.uniform(-math.pi, math.pi, 2)
        qd = rng.uniform(-3.0, 3.0, 2)
        tau = rng.uniform(-20.0, 20.0, 2)
        f = rng.uniform(-10.0, 10.0, 2)
        qdd = rng.uniform(-5.0, 5.0, 2)
        lo, hi = arm.reach
        r, phi = rng.uniform(lo + 0.01 * (hi - lo), hi - 0.01 * (hi - lo)), rng.uniform(-math.pi, math.pi)
        target = np.array(arm.base) + r * np.array([math.cos(phi), math.sin(phi)])
        kin, pot = _model.energy(p, q, qd)
        out.append({
            "arm": prm, "q": _floats(q), "qd": _floats(qd), "tau": _floats(tau), "f_ext": _floats(f),
            "qdd_in": _floats(qdd), "target": _floats(target),
            "fk": _floats(arm.fk(q)), "elbow": _floats(_model.elbow(p, q)), "jacobian": _floats(arm.jacobian(q)),
            "mass_matrix": _floats(arm.mass_matrix(q)), "gravity": _floats(arm.gravity(q)),
            "coriolis": _floats(np.stack(_model.coriolis_terms(p, q, qd))),
            "forward_dynamics": _floats(_model.forward_dynamics(p, q, qd, tau)),
            "forward_dynamics_f": _floats(_model.forward_dynamics(p, q, qd, tau, f)),
            "inverse_dynamics_f": _floats(_model.inverse_dynamics(p, q, qd, qdd, f)),
            "energy": [float(kin), float(pot)],
            "ik_down": _floats(arm.ik(target, "down")), "ik_up": _floats(arm.ik(target, "up")),
            "ik_near": _floats(arm.ik_near(target, q)),
        })
    return out


# The runs: (name, controller type, its options as both sides spell them, q0, qd0, walls, torque limits).
# Option values are plain JSON; "model" is an arm's parameters.
WALL = [[1.2, -1.0], [1.2, 1.0]]
RUN_ARM = {"l1": 1.0, "l2": 0.7, "m1": 1.0, "m2": 1.0}
RUNS = (
    ("computed_torque", "ComputedTorque", {"target": [0.4, 1.2], "tf": 1.5, "kp": 400.0}, [0.1, 0.3], [0.0, 0.0],
     None, None),
    ("computed_torque_wrong_model_ki", "ComputedTorque",
     {"target": [1.1, -0.6], "tf": 1.0, "kp": [300.0, 500.0], "ki": 400.0,
      "model": {"l1": 1.0, "l2": 0.7, "m1": 1.3, "m2": 0.8}}, [0.5, 0.8], [0.5, -0.2], None, None),
    ("computed_torque_out_of_reach", "ComputedTorque", {"target": [2.5, 1.0], "tf": 2.0}, [-0.5, 1.0], [0.0, 0.0],
     None, [30.0, 15.0]),
    ("pd_gravity_quintic", "PDGravity", {"q_goal": [1.0, -0.7], "kp": 80.0, "tf": 2.0}, [0.0, 0.0], [0.0, 0.0],
     None, None),
    ("pd_gravity_step", "PDGravity", {"target": [0.9, 0.9], "kp": [60.0, 30.0]}, [-1.2, 0.4], [0.0, 0.0], None,
     None),
    ("impedance_spring", "Impedance", {"k": 120.0, "b": 15.0, "rest": [1.0, 0.6]}, [-0.8, 1.5], [1.0, 0.0], None,
     None),
    ("impedance_location", "Impedance",
     {"k": [[200.0, 20.0], [20.0, 80.0]], "b": 10.0, "rest": [0.8, -0.5], "location": [0.3, 1.2], "tf": 1.0,
      "hold": 0.5}, [0.2, 0.9], [0.0, 0.0], None, None),
    ("wall_push", "WallPush", {"wall": WALL, "point": [1.2, 0.2], "force": 10.0, "tf": 1.0},
     [0.5, 1.2], [0.0, 0.0], [WALL], None),
    ("kinematic_follower", "KinematicFollower", {"target": [-0.6, 1.3], "steps": 40}, [0.2, 0.4], [0.0, 0.0],
     None, None),
    ("passive", None, {}, [0.3, 0.5], [0.0, 1.0], None, None),
)
DURATION = 10.0
DT = 1e-3


def _controller(kind, opts):
    from twolink import Arm, control

    if kind is None:
        return None
    opts = dict(opts)
    if "model" in opts:
        opts["model"] = Arm(**opts["model"])
    return getattr(control, kind)(**opts)


def runs() -> list[dict]:
    """Each controller's 10 s run on the numpy reference loop, every EVERY-th step."""
    from twolink import Arm, Env, simulate

    arm = Arm(**RUN_ARM)
    out = []
    for name, kind, opts, q0, qd0, walls, limits in RUNS:
        env = Env(walls=[tuple(map(tuple, w)) for w in walls]) if walls else None
        res = simulate(arm, _controller(kind, opts), q0=q0, qd0=qd0, duration=DURATION, dt=DT, env=env,
                       torque_limits=limits, fast=False)
        keep = slice(None, None, EVERY)
        out.append({"name": name, "controller": kind, "options": opts, "q0": q0, "qd0": qd0, "walls": walls,
                    "torque_limits": limits, "duration": DURATION, "dt": DT, "every": EVERY,
                    "substeps": int(res.substeps), "arm": RUN_ARM,
                    "t": _floats(res.t[keep]), "q": _floats(res.q[keep]), "qd": _floats(res.qd[keep]),
                    "tau": _floats(res.tau[keep]), "f_contact": _floats(res.f_contact[keep])})
    return out


def build() -> dict:
    """The golden vectors as a JSON-ready dict."""
    return {"about": "written by src/twolink/web/golden.py from the Python package; do not edit",
            "model": model_cases(), "runs": runs()}


def write(path: Path = GOLDEN) -> Path:
    """Write the golden vectors to ``path`` (default: golden.json beside this script)."""
    path.write_text(json.dumps(build(), separators=(",", ":")) + "\n")
    return path


if __name__ == "__main__":
    p = write(Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
    print(f"wrote {p} ({p.stat().st_size / 1024:.0f} kB)")
