"""Write golden.json: the Python package's own numbers that the browser port is held to.

``python -m twolink.web.golden`` (or ``python src/twolink/web/golden.py``) writes the file beside this
script; ``node --test src/twolink/web/`` checks the JavaScript port against it (model functions to
1e-12 relative, the 10 s runs to 1e-9), and tests/test_web_golden.py fails when the committed file
no longer matches what the package computes.

What it holds:

* ``model``: random arms and states, and for each the end-effector position, Jacobian, mass matrix,
  gravity, Coriolis terms, friction, forward and inverse dynamics (with an end-effector force),
  energy, the linearisation, and the inverse kinematics of a reachable point on both elbow branches.
  A third of the arms have joint friction (``b1, b2, cf1, cf2`` non-zero).
* ``lqr``: the upright and hanging LQR gains and Riccati solutions (scipy's), which the port solves
  itself (riccati.js), and the swing-up's balance designs.
* ``runs``: 10 s RK4 runs at dt = 1 ms of every controller the port has (ComputedTorque, PDGravity,
  Impedance in its spring and location modes, WallPush against a wall, KinematicFollower, LQR, a
  passive arm, with and without friction) and the energy swing-up of the acrobot and the pendubot
  on the benchmark's arm with a passive joint (a zero torque limit), on the numpy reference loop
  (``fast=False``), every 100th step kept.
* ``scenes``: each page scene's scripted pointer events (and the push of the swing-up scene) and
  the run they give, by the Python controllers driven as the scene drives the port's
  (``SCENE_SCRIPTS``; scenes.test.js plays the same events into the scenes of scenes.js).

It also writes ``constants.js``: the swing-up's default gains, weights and limits, the benchmark
arm and protocol numbers, and the Python estimates of the swing-up's region of attraction
(``estimate_rho``, a sampled bisection the port does not repeat), all read from the package here, so
that a retuned default reaches the page by running this script again.

Chaos: a swing-up is sensitive to its start. The port's runs match the Python ones to 1e-9 over the
full 10 s here (3e-11 at worst) because the swings reach the balance, where the LQR contracts the
difference, within 1.5 s, before the rounding differences of the two sides (a few ulp per step) grow
past 1e-9; the pendubot at 1 ms control, which is never caught, still drifts apart only to 3e-11 in
10 s. The tests report the error per run. A retuned gain that swings longer could need a shorter
horizon for the 1e-9 comparison: ``SWINGUP_HORIZON`` (s) sets it, stored per run as ``horizon``.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
GOLDEN = HERE / "golden.json"
CONSTANTS = HERE / "constants.js"
EVERY = 100        # keep every 100th step of a run
SEED = 20261224


def _arm_params(rng, friction=False) -> dict:
    l1, l2 = rng.uniform(0.3, 1.5, 2)
    m1, m2 = rng.uniform(0.3, 3.0, 2)
    prm = {"l1": l1, "l2": l2, "m1": m1, "m2": m2,
           "lc1": l1 * rng.uniform(0.2, 0.8), "lc2": l2 * rng.uniform(0.2, 0.8),
           "I1": m1 * l1 ** 2 * rng.uniform(0.02, 0.15), "I2": m2 * l2 ** 2 * rng.uniform(0.02, 0.15),
           "g": rng.uniform(0.0, 12.0), "base": [rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)]}
    if friction:
        prm.update(b1=rng.uniform(0.0, 0.5), b2=rng.uniform(0.0, 0.5), cf1=rng.uniform(0.0, 1.0),
                   cf2=rng.uniform(0.0, 1.0))
    return prm


def _floats(x):
    return np.asarray(x, dtype=float).tolist()


def model_cases(n: int = 24) -> list[dict]:
    """Random arms and states with every model function's value."""
    from twolink import Arm, _model

    rng = np.random.default_rng(SEED)
    out = []
    for i in range(n):
        prm = _arm_params(rng, friction=i % 3 == 2)
        arm = Arm(**{k: v for k, v in prm.items() if k != "base"}, base=tuple(prm["base"]))
        p = arm.params
        q = rng.uniform(-math.pi, math.pi, 2)
        qd = rng.uniform(-3.0, 3.0, 2)
        if i % 6 == 5:
            qd[0] = rng.uniform(-0.01, 0.01)     # inside the smoothed Coulomb law's steep part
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
            "friction": _floats(np.stack(_model.friction_terms(p, qd))),
            "linearize": [_floats(m) for m in arm.linearize(q, qd, tau)],
            "linearize_hold": [_floats(m) for m in arm.linearize(q)],
            "ik_down": _floats(arm.ik(target, "down")), "ik_up": _floats(arm.ik(target, "up")),
            "ik_near": _floats(arm.ik_near(target, q)),
        })
    return out


# The runs: (name, controller type, its options as both sides spell them, q0, qd0, walls, torque limits[, arm]).
# Option values are plain JSON; "model" is an arm's parameters; the arm is RUN_ARM unless given.
WALL = [[1.2, -1.0], [1.2, 1.0]]
RUN_ARM = {"l1": 1.0, "l2": 0.7, "m1": 1.0, "m2": 1.0}
FRICTION_ARM = {**RUN_ARM, "b1": 0.2, "b2": 0.1, "cf1": 0.3, "cf2": 0.15}
UP = [math.pi / 2, 0.0]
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
    # joint friction (viscous and smoothed Coulomb) in the simulated arm, and a controller that knows it
    ("passive_friction", None, {}, [0.3, 0.5], [0.0, 1.0], None, None, FRICTION_ARM),
    ("computed_torque_friction", "ComputedTorque", {"target": [0.4, 1.2], "tf": 1.5, "model": FRICTION_ARM},
     [0.1, 0.3], [0.0, 0.0], None, None, FRICTION_ARM),
    ("pd_gravity_friction_unmodelled", "PDGravity", {"q_goal": [1.0, -0.7], "kp": 80.0, "tf": 2.0}, [0.0, 0.0],
     [0.0, 0.0], None, None, FRICTION_ARM),
    # LQR about the upright pose, from a push away from it, with both joints and with friction
    ("lqr_upright", "LQR", {"q_goal": UP, "Q": [100.0, 100.0, 1.0, 1.0], "R": [1.0, 1.0]}, [1.45, 0.2],
     [0.3, -0.5], None, None),
    ("lqr_upright_friction_limited", "LQR",
     {"q_goal": UP, "Q": [[50.0, 5.0, 0.0, 0.0], [5.0, 80.0, 0.0, 0.0], [0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]],
      "R": [[1.0, 0.2], [0.2, 2.0]], "model": FRICTION_ARM}, [1.3, 0.35], [0.0, 0.0], None, [12.0, 6.0],
     FRICTION_ARM),
)
DURATION = 10.0
DT = 1e-3
SWINGUP_HORIZON = DURATION   # the swing-up runs are compared to 1e-9 up to this time (s); see the module docstring


def _benchmark():
    """The benchmark's arm and protocol from the package: (arm parameters, torque limits per system, start)."""
    from twolink import realaigym
    from twolink.realaigym.evaluate import Q0

    a = realaigym.arm()
    prm = {k: float(getattr(a, k)) for k in ("l1", "l2", "m1", "m2", "lc1", "lc2", "I1", "I2", "g",
                                             "b1", "b2", "cf1", "cf2")}
    return prm, {k: [float(x) for x in v] for k, v in realaigym.SYSTEMS.items()}, [float(x) for x in Q0]


def swingup_runs() -> tuple:
    """The swing-up runs: each system on the benchmark's arm from the benchmark's start, passive joint limit 0."""
    from twolink import realaigym

    prm, systems, q0 = _benchmark()
    # at the benchmark's control period (the page's), and with the controller at every 1 ms step
    return tuple((f"swingup_{name}{'' if cdt else '_control_1ms'}", "EnergySwingUp", {"system": name}, q0,
                  [0.0, 0.0], None, lim, prm, cdt)
                 for cdt in (float(realaigym.DT), None) for name, lim in systems.items())


def _controller(kind, opts):
    from twolink import Arm, control

    if kind is None:
        return None
    opts = dict(opts)
    if "model" in opts:
        opts["model"] = Arm(**opts["model"])
    return getattr(control, kind)(**opts)


def _run_record(name, kind, opts, q0, qd0, walls, limits, arm_prm, res, events=None):
    keep = slice(None, None, EVERY)
    rec = {"name": name, "controller": kind, "options": opts, "q0": q0, "qd0": qd0, "walls": walls,
           "torque_limits": limits, "duration": DURATION, "dt": DT, "every": EVERY,
           "substeps": int(res.substeps), "arm": arm_prm,
           "t": _floats(res.t[keep]), "q": _floats(res.q[keep]), "qd": _floats(res.qd[keep]),
           "tau": _floats(res.tau[keep]), "f_contact": _floats(res.f_contact[keep])}
    if events is not None:
        rec["phases"] = events
    return rec


def runs() -> list[dict]:
    """Each controller's 10 s run on the numpy reference loop, every EVERY-th step."""
    from twolink import Arm, Env, simulate

    out = []
    for name, kind, opts, q0, qd0, walls, limits, *rest in RUNS + swingup_runs():
        arm_prm = rest[0] if rest else RUN_ARM
        control_dt = rest[1] if len(rest) > 1 else None
        env = Env(walls=[tuple(map(tuple, w)) for w in walls]) if walls else None
        ctrl = _controller(kind, opts)
        res = simulate(Arm(**arm_prm), ctrl, q0=q0, qd0=qd0, duration=DURATION, dt=DT, env=env,
                       torque_limits=limits, control_dt=control_dt, fast=False)
        # the phase changes (step index, new phase): the swing-up's hand-over to the balance is one
        events = None
        if kind == "EnergySwingUp":
            events = [[int(round(float(t) / DT)), str(ph)] for t, ph in res.events]
        out.append({**_run_record(name, kind, opts, q0, qd0, walls, limits, arm_prm, res, events),
                    "control_dt": control_dt, "horizon": SWINGUP_HORIZON if kind == "EnergySwingUp" else DURATION})
    return out


def lqr_cases() -> list[dict]:
    """LQR designs (scipy's Riccati solution) that the port solves for itself."""
    from twolink import Arm, control

    out = []
    for arm_prm, goal, Q, R in ((RUN_ARM, UP, [100.0, 100.0, 1.0, 1.0], [1.0, 1.0]),
                                (FRICTION_ARM, UP, [10.0, 1.0, 0.5, 0.1], [2.0, 0.5]),
                                (RUN_ARM, [-math.pi / 2, 0.0], [1.0, 1.0, 1.0, 1.0], [1.0, 1.0]),
                                (RUN_ARM, [0.7, 1.1], [30.0, 20.0, 1.0, 1.0], [0.5, 0.5])):
        c = control.LQR(goal, Q=Q, R=R)
        arm = Arm(**arm_prm)
        K = c.design(arm)
        out.append({"kind": "LQR", "arm": arm_prm, "q_goal": goal, "Q": Q, "R": R, "K": _floats(K),
                    "P": _floats(c.P), "tau_hold": _floats(c.tau_hold)})
    prm, _, _ = _benchmark()
    for name in ("acrobot", "pendubot"):
        c = control.EnergySwingUp(name)
        K, S, rho = c.design(Arm(**prm))
        out.append({"kind": "EnergySwingUp", "system": name, "arm": prm, "K": _floats(K), "S": _floats(S),
                    "rho": float(rho), "E_up": float(c.E_up)})
    return out


def constants() -> dict:
    """The numbers the port takes from the package (written to constants.js), read off the package's own objects."""
    from twolink import Arm, realaigym
    from twolink.control import EnergySwingUp

    prm, systems, q0 = _benchmark()
    made = {name: EnergySwingUp(name) for name in systems}
    first = next(iter(made.values()))
    c = {"defaults": {name: {"kp": e.kp, "kd": e.kd, "ke": e.ke, "smoothing": e.smoothing} for name, e in made.items()},
         "Q": _floats(first.Q), "R": float(first.R), "fallback": float(first.fallback),
         "torque_limit": float(first.torque_limit), "rho": []}
    for name, ctrl in made.items():
        ctrl.design(Arm(**prm))
        c["rho"].append({"system": name, "arm": prm, "Q": _floats(ctrl.Q), "R": float(ctrl.R),
                         "torque_limit": float(ctrl.torque_limit), "rho": float(ctrl.rho)})
    bench = {"arm": prm, "systems": systems, "q0": q0, "height": float(realaigym.HEIGHT),
             "dt": float(realaigym.DT), "t_final": float(realaigym.T_FINAL)}
    return {"SWINGUP": c, "BENCHMARK": bench}


def constants_js() -> str:
    """constants.js: an ES module of the numbers from constants()."""
    lines = ["// Written by golden.py from the Python package (twolink.control.swingup, twolink.realaigym); "
             "do not edit.",
             "// Run `python src/twolink/web/golden.py` after changing those; tests/test_web_golden.py checks "
             "it is current."]
    for name, value in constants().items():
        lines.append(f"export const {name} = {json.dumps(value)};")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ the page's scenes, scripted
# Each script is the page's default settings (params.js) and pointer events at physics steps of 1 ms; the
# Python side drives its own controllers the way the scene's handlers drive the port's (scenes.js):
#   follow  (dynamic): a move retargets ComputedTorque(tf) from the measured state
#   wall    : a hold (ComputedTorque to the start, tf 0.2 s), three clicks (the wall's ends, the point), then
#             WallPush(force F, tf) against that wall
#   spring  (drag): press -> Impedance.drag(p), moves -> drag(p), release -> release()
#   swingup : EnergySwingUp on the benchmark arm, motor limits applied by the scene, the controller ticking at the
#             benchmark's period; a click pushes the tip horizontally, away from the pointer, for PUSH_TIME s
SCENE_ARM = {"l1": 1.0, "l2": 0.7, "m1": 1.0, "m2": 1.0, "g": 9.81}
Q_START = [30 * math.pi / 180, 60 * math.pi / 180]
PUSH_TIME = 0.1
SCENE_SETTINGS = {"tf": 1.0, "force": 20.0, "k": 1000.0, "b": 30.0, "rest": [1.0, 0.6], "spring_hold": 0.3,
                  "push": 0.5}


def _scene_scripts():
    tip0 = [float(x) for x in _arm(SCENE_ARM).fk(Q_START)]
    drag = [[100, "down", tip0]] + [[100 + 30 * i, "move", [tip0[0] - 0.05 * i, tip0[1] + 0.02 * i]]
                                    for i in range(1, 11)] + [[800, "up", [tip0[0] - 0.5, tip0[1] + 0.2]]]
    return (
        {"scene": "follow", "settings": {}, "steps": 3000,
         "events": [[0, "move", [0.3, 1.25]], [500, "move", [-0.5, 1.0]], [1500, "move", [2.2, 1.2]]]},
        {"scene": "wall", "settings": {}, "steps": 5000,
         "events": [[200, "down", [1.25, -0.6]], [400, "down", [1.25, 1.0]], [600, "down", [1.25, 0.3]]]},
        {"scene": "spring", "settings": {}, "steps": 3000, "events": drag},
        {"scene": "swingup", "settings": {"swingSystem": "acrobot"}, "steps": 8000,
         "events": [[4000, "down", [-0.3, 0.5]]]},
        {"scene": "swingup", "settings": {"swingSystem": "pendubot"}, "steps": 8000,
         "events": [[4000, "down", [0.3, 0.5]]]},
    )


def _arm(prm):
    from twolink import Arm

    return Arm(**prm)


def _pushed(inner, limits, pushes):
    """The swing-up scene's controller: the motor limits on ``inner``'s torque, plus J^T f of the pushes."""
    from twolink.control import Controller

    class Pushed(Controller):
        def reset(self, arm, t, q, qd):
            inner.reset(arm, t, q, qd)

        @property
        def phase(self):
            return inner.phase

        def torque(self, arm, t, q, qd, f_contact, dt):
            tau = np.clip(inner.torque(arm, t, q, qd, f_contact, dt), -np.asarray(limits), np.asarray(limits))
            f = np.zeros(2)
            for t0, t1, fp in pushes:
                if t0 <= t < t1:
                    f = f + fp
            if f[0] == 0.0 and f[1] == 0.0:
                return tau
            return tau + arm.jacobian(q).T @ f

    return Pushed()


def _play(script):
    """Run one scene script on the Python side; returns the record (every EVERY-th step and the outcome)."""
    from twolink import Env, control
    from twolink.sim import Simulator

    st, scene = SCENE_SETTINGS, script["scene"]
    events = {}
    for k, kind, p in script["events"]:
        events.setdefault(k, []).append((kind, p))
    if scene == "swingup":
        prm, systems, q0 = _benchmark()
        system = script["settings"]["swingSystem"]
        arm = _arm(prm)
        pushes = []
        ctrl = control.EnergySwingUp(system)
        from twolink import realaigym

        sim = Simulator(arm, _pushed(ctrl, systems[system], pushes), q0=q0, dt=DT, control_dt=realaigym.DT,
                        fast=False)
    else:
        arm = _arm(SCENE_ARM)
        ctrl = {"follow": lambda: control.ComputedTorque(tf=st["tf"]),
                "wall": lambda: control.ComputedTorque(q_goal=Q_START, tf=0.2),
                "spring": lambda: control.Impedance(k=st["k"], b=st["b"], rest=st["rest"], tf=st["tf"],
                                                    hold=st["spring_hold"])}[scene]()
        sim = Simulator(arm, ctrl, q0=Q_START, dt=DT, fast=False)
    clicks = []
    rows = []
    for k in range(script["steps"] + 1):
        for kind, p in events.get(k, ()):
            if scene == "follow":
                ctrl.set_target(arm, p, sim.t, sim.q, sim.qd, tf=st["tf"])
            elif scene == "wall":
                clicks.append(p)
                if len(clicks) == 3:
                    wall = (tuple(clicks[0]), tuple(clicks[1]))
                    sim.env = Env(walls=[wall])
                    ctrl = control.WallPush(wall=wall, point=clicks[2], force=st["force"], tf=st["tf"])
                    sim.controller = ctrl
                    ctrl.reset(arm, sim.t, sim.q, sim.qd)
            elif scene == "spring":
                if kind == "down" or (kind == "move" and ctrl.phase == "drag"):
                    ctrl.drag(p)
                elif kind == "up" and ctrl.phase == "drag":
                    ctrl.release()
            elif scene == "swingup":
                tip = arm.fk(sim.q)
                sign = 1.0 if p[0] <= tip[0] else -1.0
                pushes.append((sim.t, sim.t + PUSH_TIME - 1e-9, np.array([sign * st["push"], 0.0])))
        if k % EVERY == 0:
            rows.append((sim.t, sim.q.copy(), sim.qd.copy(), sim.tau.copy(), sim.f_contact.copy(),
                         sim.controller.phase))
        if k < script["steps"]:
            sim.step()
    tip = arm.fk(sim.q)
    t, q, qd, tau, fc, phase = zip(*rows)
    return {**script, "dt": DT, "every": EVERY, "q0": Q_START if scene != "swingup" else _benchmark()[2],
            "push_time": PUSH_TIME, "scene_settings": SCENE_SETTINGS,
            "t": _floats(t), "q": _floats(q), "qd": _floats(qd), "tau": _floats(tau), "f_contact": _floats(fc),
            "phase": list(phase), "tip": _floats(tip)}


def scene_runs() -> list[dict]:
    """Every scene script's run on the Python side."""
    return [_play(s) for s in _scene_scripts()]


def build() -> dict:
    """The golden vectors as a JSON-ready dict."""
    return {"about": "written by src/twolink/web/golden.py from the Python package; do not edit",
            "model": model_cases(), "lqr": lqr_cases(), "runs": runs(), "scenes": scene_runs()}


def write(path: Path = GOLDEN) -> Path:
    """Write the golden vectors to ``path`` (default: golden.json beside this script) and constants.js beside it."""
    (path.parent / CONSTANTS.name).write_text(constants_js())
    path.write_text(json.dumps(build(), separators=(",", ":")) + "\n")
    return path


if __name__ == "__main__":
    p = write(Path(sys.argv[1]) if len(sys.argv) > 1 else GOLDEN)
    print(f"wrote {p} ({p.stat().st_size / 1024:.0f} kB)")
