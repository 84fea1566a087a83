"""A/B timing of two twolink source trees, side by side on one core.

    python benchmarks/ab.py OLD_SRC NEW_SRC [--rounds 7] [--rows passive,wall push,...] [--cpu 1]

``OLD_SRC`` and ``NEW_SRC`` are ``src`` folders (e.g. of a ``git worktree add /tmp/old 515eb2e``).
Warm both kernel caches first (``PYTHONPATH=OLD_SRC python -m twolink warmup``, the same for NEW_SRC),
or the first round times numba compiling.

Each round starts one fresh process per tree (``taskset -c CPU``), old and new in alternating
order, and each process times every row (best of a few calls after a warm-up call). A row's time
is the minimum over the rounds, so a shared machine's load mostly drops out; read the ratios,
not the absolute times. The rows are the speed rows of ``make bench`` (benchmarks/run.py) that
the kernels decide: whole ``twolink.simulate`` runs of one arm (passive, computed torque,
impedance, wall push; 10 s at 1 ms, RK4, from q0 = (0, 1.5)), a passive batch, the spring sweep,
batched forward dynamics, the Gymnasium Reach-v0 step and vector env, and the lab's physics per
frame (follow scene, dynamic; wall scene, pushing). A row a tree cannot run prints ``-``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

ROWS = ("passive", "computed torque", "impedance", "wall push", "batch passive", "sweep", "forward dynamics",
        "gym step", "gym vector", "lab follow", "lab wall")
UNITS = {"batch passive": "ns/arm-step", "forward dynamics": "ns/state", "gym step": "us", "gym vector": "ns/env-step",
         "sweep": "ms", "lab follow": "us/frame", "lab wall": "us/frame"}
SCALE = {"ms": 1e3, "us": 1e6, "ns/arm-step": 1e9, "ns/state": 1e9, "ns/env-step": 1e9, "us/frame": 1e6}


def _best(fn, repeat):
    fn()
    t = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t = min(t, time.perf_counter() - t0)
    return t


def _single(controller_name):
    import numpy as np

    import twolink
    from twolink import Arm
    from twolink.control import ComputedTorque, Impedance, WallPush
    from twolink.sim import Env, Wall

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    env = None
    if controller_name == "passive":
        ctrl = None
    elif controller_name == "computed torque":
        ctrl = ComputedTorque(target=(1.2, 0.5))
    elif controller_name == "impedance":
        ctrl = Impedance(rest=(0.9, 0.6), k=400.0, b=15.0)
    else:
        env = Env([Wall((1.2, -1.0), (1.2, 1.0))])
        ctrl = WallPush(env.walls[0], (1.2, 0.3), 10.0)
    q0 = np.array([0.0, 1.5])
    return _best(lambda: twolink.simulate(arm, ctrl, q0=q0, duration=10.0, dt=1e-3, env=env), 5)


def _batch_passive():
    import numpy as np

    import twolink
    from twolink import Arm

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    n = 10_000
    q0 = np.random.default_rng(0).uniform(-1.0, 1.0, (n, 2))
    t = _best(lambda: twolink.simulate(arm, None, q0=q0, duration=1.0, dt=1e-3, record="final"), 3)
    return t / (n * 1000)


def _sweep():
    import numpy as np

    from twolink import Arm
    from twolink.sweep import spring_sweep

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    rng = np.random.default_rng(0)
    k = rng.uniform(50.0, 400.0, 10_000)
    b = rng.uniform(2.0, 30.0, 10_000)
    rest, start = (1.0, 0.8), tuple(arm.fk(np.array([0.3, 0.5])))
    spring_sweep(arm, k[:8], b[:8], rest, start, duration=0.01)
    return _best(lambda: spring_sweep(arm, k, b, rest, start, duration=5.0, dt=1e-3), 1)


def _forward_dynamics():
    import numpy as np

    from twolink import Arm

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    n = 1_000_000
    rng = np.random.default_rng(0)
    q, qd, tau = rng.normal(size=(n, 2)), rng.normal(size=(n, 2)), rng.normal(size=(n, 2))
    return _best(lambda: arm.forward_dynamics(q, qd, tau), 7) / n


def _gym(vector):
    import gymnasium as gym
    import numpy as np

    import twolink.envs  # noqa: F401  (registers the environments)

    a = np.array([0.3, -0.2])
    if vector:
        B, steps = 4096, 200
        env = gym.make_vec("twolink/Reach-v0", num_envs=B)
        a = np.tile(a, (B, 1))
    else:
        B, steps = 1, 4000
        env = gym.make("twolink/Reach-v0")

    def run():
        env.reset(seed=0)
        for _ in range(steps):
            _obs, _r, term, trunc, _info = env.step(a)
            if not vector and (term or trunc):
                env.reset()

    t = _best(run, 3) / (steps * B)
    env.close()
    return t


def _lab(scene):
    from twolink.app.app import Lab

    lab = Lab(headless=True, size=(1280, 800), render=False)
    try:
        lab.switch(scene)
        lab.press("r")
        if scene == "follow":
            lab.apply_set({"mode": "dynamic"})
            def feed(i):
                lab.move((1.0 + 0.3 * math.cos(0.05 * i), 0.6 + 0.3 * math.sin(0.05 * i)))
        else:
            for p in ((1.0, 0.5), (1.3, -0.5), (1.3, 1.0), (1.3, 0.4)):   # stop, two wall ends, the point
                lab.click(p)
            for _ in range(150):   # move, approach, into the push
                lab.frame()
            def feed(i):
                return None
        frames = 120

        def run():
            for i in range(frames):
                feed(i)
                lab.frame()

        return _best(run, 3) / frames
    finally:
        lab.close()


def _measure(row):
    if row in ("passive", "computed torque", "impedance", "wall push"):
        return _single(row)
    return {"batch passive": _batch_passive, "sweep": _sweep, "forward dynamics": _forward_dynamics,
            "gym step": lambda: _gym(False), "gym vector": lambda: _gym(True), "lab follow": lambda: _lab("follow"),
            "lab wall": lambda: _lab("wall")}[row]()


def child(rows):
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
    out = {}
    for row in rows:
        try:
            out[row] = _measure(row)
        except Exception as exc:  # a row the tree cannot run (an API it lacks)
            out[row] = None
            print(f"{row}: {type(exc).__name__}: {exc}", file=sys.stderr)
    print(json.dumps(out))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--rows", default=",".join(ROWS), help="comma-separated, from: " + ", ".join(ROWS))
    ap.add_argument("--cpu", default="1", help="the core for taskset (empty: no pinning)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    rows = [r.strip() for r in args.rows.split(",") if r.strip()]
    if args.child:
        child(rows)
        return
    bad = [r for r in rows if r not in ROWS]
    if bad:
        ap.error(f"--rows: unknown {bad}; allowed: {', '.join(ROWS)}")
    best = {tree: dict.fromkeys(rows, math.inf) for tree in ("old", "new")}
    for i in range(args.rounds):
        order = ("old", "new") if i % 2 == 0 else ("new", "old")
        for tree in order:
            src = os.path.abspath(getattr(args, tree))
            env = dict(os.environ, PYTHONPATH=src, SDL_VIDEODRIVER="dummy", SDL_AUDIODRIVER="dummy")
            cmd = [sys.executable, os.path.abspath(__file__), "--child", "--rows", ",".join(rows), src, src]
            if args.cpu:
                cmd = ["taskset", "-c", args.cpu] + cmd
            res = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
            if res.returncode != 0:
                sys.exit(f"{tree} round {i}: {res.stderr.strip().splitlines()[-1:]}")
            for row, t in json.loads(res.stdout.strip().splitlines()[-1]).items():
                if t is not None:
                    best[tree][row] = min(best[tree][row], t)
        print(f"round {i + 1}/{args.rounds} done", file=sys.stderr)
    print("| row | unit | old | new | new/old |\n|---|---|---|---|---|")
    for row in rows:
        unit = UNITS.get(row, "ms")
        o, n = best["old"][row], best["new"][row]
        fo = "-" if o == math.inf else f"{o * SCALE[unit]:.4g}"
        fn = "-" if n == math.inf else f"{n * SCALE[unit]:.4g}"
        r = "-" if math.inf in (o, n) else f"{n / o:.3f}"
        print(f"| {row} | {unit} | {fo} | {fn} | {r} |")


if __name__ == "__main__":
    main()
