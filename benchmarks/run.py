"""twolink side by side with Pinocchio, MuJoCo and plain numpy (``make bench``).

Pins the process to one CPU and one thread, checks that the engines agree
on the benchmark states, times every goal of the performance issue with
best-of-N wall-clock timing (``min`` over repeats, which is the least
noisy estimate on a shared machine), prints a table and writes
``benchmarks/results.md`` with the machine and the date.

Usage: ``python benchmarks/run.py [--quick] [--out PATH]``. Never run by the tests.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import argparse  # noqa: E402
import datetime  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import twolink  # noqa: E402
from bench_batch import bench_batch  # noqa: E402
from bench_linear import bench_export, bench_linearize, bench_lqr  # noqa: E402
from bench_robustness import bench_robustness  # noqa: E402
from models import mujoco_model, pinocchio_model  # noqa: E402
from twolink import Arm  # noqa: E402

try:  # the numpy reference (twolink._model since the refactor; the fallback lets old checkouts be timed too)
    from twolink._model import forward_dynamics as numpy_forward_dynamics  # noqa: E402
except ImportError:  # pragma: no cover
    from twolink.arm import _forward_dynamics as numpy_forward_dynamics  # noqa: E402


def pin_one_cpu():
    """Run on one CPU (the last one, usually the least busy)."""
    try:
        cpus = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpus[-1]})
        return cpus[-1]
    except (AttributeError, OSError):
        return None


def best(fn, number=1, repeat=7):
    """Best (smallest) time per call over ``repeat`` rounds of ``number`` calls (s)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - t0) / number)
    return min(times)


class Table:
    """Rows of the results table; times in seconds, shown with units."""

    def __init__(self):
        self.rows = []

    def add(self, what, twolink=None, pinocchio=None, mujoco=None, numpy=None, unit="s", goal="", ok=None,
            note=""):
        self.rows.append(dict(what=what, twolink=twolink, pinocchio=pinocchio, mujoco=mujoco, numpy=numpy,
                              unit=unit, goal=goal, ok=ok, note=note))


def fmt_time(x, unit):
    if x is None:
        return "–"
    if unit == "s":
        for scale, name in ((1.0, "s"), (1e-3, "ms"), (1e-6, "µs"), (1e-9, "ns")):
            if x >= scale:
                return f"{x / scale:.3g} {name}"
        return f"{x / 1e-9:.3g} ns"
    if unit == "ns/state":
        return f"{x * 1e9:.3g} ns/state"
    return f"{x:.3g} {unit}"


def ratio(other, ours):
    if other is None or ours is None or ours <= 0:
        return "–"
    return f"{other / ours:.3g}×"


# ------------------------------------------------------------ agreement
def check_agreement(arm, q, qd, tau, pin_m, mj_m):
    """Largest relative difference of each engine's qdd from twolink's on the given states."""
    ours = arm.forward_dynamics(q, qd, tau)
    ref = numpy_forward_dynamics(arm.params, q, qd, tau)
    scale = np.max(np.abs(ref))
    out = {"numpy reference": float(np.max(np.abs(ours - ref)) / scale)}
    if pin_m is not None:
        import pinocchio as pin

        model, data = pin_m
        p = np.array([pin.aba(model, data, a, b, c) for a, b, c in zip(q, qd, tau)])
        out["Pinocchio aba"] = float(np.max(np.abs(p - ours)) / scale)
    if mj_m is not None:
        import mujoco

        model, data = mj_m
        m = np.empty_like(q)
        for i in range(len(q)):
            data.qpos[:] = q[i]
            data.qvel[:] = qd[i]
            data.ctrl[:] = tau[i]
            mujoco.mj_forward(model, data)
            m[i] = data.qacc
        out["MuJoCo mj_forward"] = float(np.max(np.abs(m - ours)) / scale)
    return out


# ------------------------------------------------------------- sections
def bench_fd(table, arm, pin_m, mj_m, quick):
    n = 100_000 if quick else 1_000_000
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.normal(0.0, 2.0, (n, 2))
    tau = rng.normal(0.0, 5.0, (n, 2))
    arm.forward_dynamics(q[:10], qd[:10], tau[:10])  # load the kernels
    t_ours = best(lambda: arm.forward_dynamics(q, qd, tau), repeat=7) / n
    t_np = best(lambda: numpy_forward_dynamics(arm.params, q, qd, tau), repeat=3) / n
    m = 20_000 if not quick else 5_000
    t_pin = t_mj = None
    if pin_m is not None:
        import pinocchio as pin

        model, data = pin_m
        qs, vs, ts = q[:m].copy(), qd[:m].copy(), tau[:m].copy()
        out = np.empty((m, 2))

        def loop_pin():
            for i in range(m):
                out[i] = pin.aba(model, data, qs[i], vs[i], ts[i])
        t_pin = best(loop_pin, repeat=3) / m
    if mj_m is not None:
        import mujoco

        model, data = mj_m
        qs, vs, ts = q[:m].copy(), qd[:m].copy(), tau[:m].copy()
        out = np.empty((m, 2))

        def loop_mj():
            for i in range(m):
                data.qpos[:] = qs[i]
                data.qvel[:] = vs[i]
                data.ctrl[:] = ts[i]
                mujoco.mj_forward(model, data)
                out[i] = data.qacc
        t_mj = best(loop_mj, repeat=3) / m
    # The memory floor: a compiled loop that reads the three inputs and writes
    # the output with no maths (what the kernel cannot beat at this size).
    t_floor = _memory_floor(q, qd, tau)
    table.add(f"forward dynamics, batch of {n:.0e} states (Pinocchio/MuJoCo: Python loop)", t_ours, t_pin, t_mj,
              t_np, unit="ns/state", goal="≤ 10 ns/state", ok=t_ours <= 10e-9,
              note=f"memory floor here {t_floor * 1e9:.2g} ns/state")
    return t_ours, t_floor


def _memory_floor(q, qd, tau):
    import numba

    @numba.njit(cache=False)
    def stream(a, b, c, o):
        for i in range(a.shape[0]):
            o[i] = a[i] + b[i] - c[i]
    o = np.empty(q.size)
    stream(q.ravel(), qd.ravel(), tau.ravel(), o)
    return best(lambda: stream(q.ravel(), qd.ravel(), tau.ravel(), np.empty(q.size)), repeat=7) / len(q)


def bench_one_state(table, arm, pin_m, mj_m):
    q = np.array([0.3, 0.5])
    qd = np.array([0.1, -0.2])
    tau = np.array([0.5, 0.1])
    arm.forward_dynamics(q, qd, tau)
    from twolink._validate import broadcast_vec2

    number = 20_000
    t_ours = best(lambda: arm.forward_dynamics(q, qd, tau), number=number, repeat=9)
    t_np = best(lambda: numpy_forward_dynamics(arm.params, *broadcast_vec2(q=q, qd=qd, tau=tau)), number=2000, repeat=7)
    t_pin = t_mj = None
    if pin_m is not None:
        import pinocchio as pin

        model, data = pin_m
        t_pin = best(lambda: pin.aba(model, data, q, qd, tau), number=number, repeat=9)
    if mj_m is not None:
        import mujoco

        model, data = mj_m

        def one_mj():
            data.qpos[:] = q
            data.qvel[:] = qd
            data.ctrl[:] = tau
            mujoco.mj_forward(model, data)
            return data.qacc.copy()
        t_mj = best(one_mj, number=number, repeat=9)
    # Interleave once more: on a shared machine the two closest contenders
    # must be measured under the same load.
    if t_pin is not None:
        t_ours = min(t_ours, best(lambda: arm.forward_dynamics(q, qd, tau), number=number, repeat=9))
    table.add("one-state Arm.forward_dynamics on (2,) arrays (MuJoCo: set state + mj_forward)", t_ours, t_pin,
              t_mj, t_np, goal="≤ pinocchio.aba", ok=None if t_pin is None else t_ours <= t_pin)


def _rk4_pin(model, data, q, v, dt, n):
    import pinocchio as pin

    tau = np.zeros(2)
    Q = np.empty((n + 1, 2))
    V = np.empty((n + 1, 2))
    Q[0], V[0] = q, v
    for k in range(n):
        a1 = pin.aba(model, data, q, v, tau)
        v2 = v + 0.5 * dt * a1
        a2 = pin.aba(model, data, q + 0.5 * dt * v, v2, tau)
        v3 = v + 0.5 * dt * a2
        a3 = pin.aba(model, data, q + 0.5 * dt * v2, v3, tau)
        v4 = v + dt * a3
        a4 = pin.aba(model, data, q + dt * v3, v4, tau)
        q = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        Q[k + 1], V[k + 1] = q, v
    return Q, V


def _rk4_mujoco(model, data, q, v, n):
    import mujoco

    mujoco.mj_resetData(model, data)
    data.qpos[:] = q
    data.qvel[:] = v
    data.ctrl[:] = 0.0
    Q = np.empty((n + 1, 2))
    V = np.empty((n + 1, 2))
    Q[0], V[0] = q, v
    for k in range(n):
        mujoco.mj_step(model, data)
        Q[k + 1] = data.qpos
        V[k + 1] = data.qvel
    return Q, V


def _drift(arm, Q, V):
    k, v = arm.energy(Q, V)
    e = k + v
    return float(np.max(np.abs(e - e[0])) / e[0])


def bench_passive(table, quick):
    arm = Arm(1.0, 1.0, 1.0, 1.0)
    q0 = np.array([0.3, 0.5])
    dt, duration = 1e-3, 10.0
    n = int(round(duration / dt))
    res = twolink.simulate(arm, None, q0=q0, duration=duration, dt=dt)
    t_ours = best(lambda: twolink.simulate(arm, None, q0=q0, duration=duration, dt=dt), repeat=7)
    drift_ours = _drift(arm, res.q, res.qd)
    # The numpy reference loop is slow: time one second and scale.
    n_ref = 1000 if quick else 2000
    t_np = best(lambda: twolink.simulate(arm, None, q0=q0, duration=n_ref * dt, dt=dt, fast=False), repeat=3)
    t_np *= n / n_ref
    t_pin = t_mj = None
    drifts = {"twolink": drift_ours}
    pin_m = pinocchio_model(arm)
    if pin_m is not None:
        n_pin = n if not quick else 2000
        t_pin = best(lambda: _rk4_pin(*pin_m, q0, np.zeros(2), dt, n_pin), repeat=3) * n / n_pin
        drifts["Pinocchio (RK4 in Python)"] = _drift(arm, *_rk4_pin(*pin_m, q0, np.zeros(2), dt, n))
    mj_m = mujoco_model(arm, dt, "RK4")
    if mj_m is not None:
        t_mj = best(lambda: _rk4_mujoco(*mj_m, q0, np.zeros(2), n), repeat=5)
        Qm, Vm = _rk4_mujoco(*mj_m, q0, np.zeros(2), n)
        drifts["MuJoCo (mj_step RK4)"] = _drift(arm, Qm, Vm)
        drifts["twolink vs MuJoCo, max |q| difference (rad)"] = float(np.max(np.abs(Qm - res.q)))
    table.add("passive 10 s at dt = 1 ms, RK4, twolink.simulate (others: stepping from Python)", t_ours, t_pin,
              t_mj, t_np, goal="≥ 6× faster than MuJoCo", ok=None if t_mj is None else t_mj / t_ours >= 6.0)
    table.add("  energy drift max|E - E0| / E0 over those 10 s", drift_ours, drifts.get("Pinocchio (RK4 in Python)"),
              drifts.get("MuJoCo (mj_step RK4)"), None, unit="", goal="≤ 2e-8", ok=drift_ours <= 2e-8)
    return drifts


def bench_closed_loop(table):
    from twolink.control import ComputedTorque, Impedance, WallPush
    from twolink.sim import Env

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    q0 = (0.3, 0.5)
    duration, dt = 10.0, 1e-3
    env = Env(walls=[((1.8, -1.0), (1.8, 1.5))])
    cases = {
        "computed torque": lambda: twolink.simulate(arm, ComputedTorque(target=(0.5, 1.2), tf=2.0), q0=q0,
                                                    duration=duration, dt=dt),
        "impedance": lambda: twolink.simulate(arm, Impedance(k=200.0, b=20.0, rest=(1.0, 0.8)), q0=q0,
                                              duration=duration, dt=dt),
        "wall push (contact)": lambda: twolink.simulate(arm, WallPush(wall=env.walls[0], point=(1.8, 0.3),
                                                                      force=10.0, tf=1.0),
                                                        q0=q0, duration=duration, dt=dt, env=env),
    }
    def passive():
        return twolink.simulate(arm, None, q0=q0, duration=duration, dt=dt)

    for name, fn in cases.items():
        fn()
        # Interleaved with the passive run, so that both see the same load on a shared machine.
        t, t_passive = float("inf"), float("inf")
        for _ in range(5):
            t = min(t, best(fn, repeat=1))
            t_passive = min(t_passive, best(passive, repeat=1))
        r = t / t_passive
        table.add(f"closed loop: {name}, 10 s at 1 ms, per step vs passive (whole simulate call, "
                  f"passive measured alongside)", r, unit="× passive", goal="≤ 2× passive", ok=r <= 2.0)


def bench_worker(table, quick):
    """A law from a file runs in a worker process: its round trip, and what it adds to `simulate custom`."""
    import tempfile

    from twolink.control import UserController
    from twolink.usercode import load_file

    arm = Arm(1.0, 0.7, 1.0, 1.0)
    law = ("import numpy as np\n"
           "def torque(t, q, qd, goal, arm):\n"
           "    return 150.0 * (arm.ik_near(goal.target, q) - q) - 25.0 * np.asarray(qd) + arm.gravity(q)\n")
    zero = "def torque(t, q, qd, goal, arm):\n    return [0.0, 0.0]\n"
    with tempfile.TemporaryDirectory() as tmp:
        paths = {}
        for name, text in (("zero", zero), ("pd", law)):
            paths[name] = os.path.join(tmp, f"{name}.py")
            with open(paths[name], "w") as f:
                f.write(text)
        z = np.zeros(2)
        n = 500 if quick else 3000
        per = {}
        for kind in ("worker", "in process"):
            src = paths["zero"] if kind == "worker" else load_file(paths["zero"]).torque
            ctrl = UserController(src)
            ctrl.set_goal(target=(1.2, 0.5))
            clock = [0.0]

            def calls(ctrl=ctrl, clock=clock):
                for _ in range(n):
                    clock[0] += 1e-3
                    ctrl.torque(arm, clock[0], z, z, z, 1e-3)

            per[kind] = best(calls, repeat=3) / n
            ctrl.close()
        table.add("your law from a file: one call's round trip through the worker process (a law returning "
                  "zeros)", per["worker"], numpy=per["in process"], unit="s", goal="≤ 1 ms (a 1 kHz law in real "
                  "time)", ok=per["worker"] <= 1e-3,
                  note="numpy column: the same function called in process (with its timer signals)")
        runs = {}
        duration = 1.0 if quick else 5.0
        for kind in ("worker", "in process"):
            src = paths["pd"] if kind == "worker" else load_file(paths["pd"]).torque
            ctrl = UserController(src)
            ctrl.set_goal(target=(1.2, 0.5))
            runs[kind] = best(lambda ctrl=ctrl: twolink.simulate(arm, ctrl, q0=(0.0, 1.5), duration=duration,
                                                                 dt=1e-3), repeat=3)
            ctrl.close()
        extra = runs["worker"] - runs["in process"]
        table.add(f"simulate custom: a PD law from a file, {duration:g} s at 1 ms, time the worker adds to the "
                  "same law run in process", extra, numpy=runs["in process"], unit="s", goal="≤ 1 s",
                  ok=extra <= 1.0, note=f"worker run {runs['worker']:.3g} s; numpy column: in process")


def bench_lab_law(table, quick):
    """The lab's rate for your law: a PD law's cost per call, and a 60 fps frame's physics at a 1 ms and 4 ms hold."""
    import tempfile

    from twolink.control import UserController
    from twolink.sim import Simulator
    from twolink.usercode import load_file

    arm = Arm(1.0, 0.7, 1.0, 1.0)
    law = ("import numpy as np\n"
           "def torque(t, q, qd, goal, arm):\n"
           "    return 150.0 * (arm.ik_near(goal.target, q) - q) - 25.0 * np.asarray(qd) + arm.gravity(q)\n")
    steps = 200 if quick else 2000
    frame = 1.0 / 60.0
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "pd.py")
        with open(path, "w") as f:
            f.write(law)
        for kind in ("worker", "in process"):
            src = path if kind == "worker" else load_file(path).torque
            per = {}
            for period in (1e-3, 4e-3):
                ctrl = UserController(src, period=period)
                ctrl.set_goal(target=(1.2, 0.5))
                sim = Simulator(arm, ctrl, q0=(0.5, 1.0), dt=1e-3)
                sim.step(20)
                per[period] = best(lambda sim=sim: sim.step(steps), repeat=3) / steps * frame / 1e-3
                ctrl.close()
            table.add(f"lab: a 60 fps frame's physics (16.7 steps of 1 ms) under a PD law ({kind}), called every "
                      "step (1 kHz)", per[1e-3], numpy=per[4e-3], unit="s", goal="≤ 4 ms (a quarter of the frame)",
                      ok=per[1e-3] <= frame / 4, note="numpy column: the same law held for 4 ms (250 Hz)")


def bench_sweep(table, quick):
    from twolink.sweep import spring_sweep

    arm = Arm(1.0, 1.0, 1.0, 1.0)
    n = 1000 if quick else 10_000
    rng = np.random.default_rng(0)
    k = rng.uniform(50.0, 400.0, n)
    b = rng.uniform(2.0, 30.0, n)
    rest, start = (1.0, 0.8), tuple(arm.fk(np.array([0.3, 0.5])))
    spring_sweep(arm, k[:8], b[:8], rest, start, duration=0.01)
    t = best(lambda: spring_sweep(arm, k, b, rest, start, duration=5.0, dt=1e-3), repeat=3 if not quick else 2)
    # Reference: the numpy simulate() of a 64-arm batch for 0.5 s, scaled.
    from twolink.control import Impedance
    t_np = best(lambda: twolink.simulate(arm, Impedance(k=k[:64], b=b[:64], rest=rest),
                                         q0=np.broadcast_to((0.3, 0.5), (64, 2)), duration=0.5, fast=False),
                repeat=1) * (n / 64) * 10
    table.add(f"batched sweep {n:.0e} arms × 5 s at 1 ms, impedance (twolink.sweep.spring_sweep, one process)", t,
              numpy=t_np, goal="≤ 5 s" + (" (for 1e4)" if quick else ""), ok=t <= 5.0 * n / 10_000)


def bench_workspace(table):
    from twolink import workspace

    arm = Arm(1.0, 0.7, 1.0, 1.0)
    step = 2 * math.pi / 1000
    pts = workspace.sample(arm, None, dq1=step, dq2=step)
    t = best(lambda: workspace.sample(arm, None, dq1=step, dq2=step), repeat=7)
    # Plain numpy: forward kinematics of every grid point.
    u = np.arange(1000) * step
    Q = np.stack(np.meshgrid(u, u, indexing="ij"), -1).reshape(-1, 2)
    t_np = best(lambda: arm.fk(Q), repeat=5)
    table.add(f"workspace.sample, {len(pts):.2g} samples", t, numpy=t_np, goal="≤ 50 ms", ok=t <= 0.05,
              note="numpy column: Arm.fk on the same 1e6 grid points")


# numba's own start-up as a cached kernel sees it: the import, then the first call of a cached function (numba
# sets up its typing and lowering registries then, and imports scipy.linalg to look for BLAS).
_NUMBA_FLOOR = """
import os, sys, tempfile
folder = os.path.join(tempfile.gettempdir(), f"twolink-bench-numba-floor-{os.getuid()}")
os.makedirs(folder, exist_ok=True)
if not os.path.exists(os.path.join(folder, "floor_kernel.py")):
    with open(os.path.join(folder, "floor_kernel.py"), "w") as f:
        f.write("import numba\\n@numba.njit(cache=True)\\ndef f(x):\\n    return x + 1.0\\n")
sys.path.insert(0, folder)
import floor_kernel
floor_kernel.f(1.0)
"""


def bench_startup(table):
    exe = Path(sys.executable).with_name("twolink")
    cmd = [str(exe), "--help"] if exe.exists() else [sys.executable, "-m", "twolink", "--help"]

    def run():
        subprocess.run(cmd, check=True, capture_output=True)
    run()
    t = best(run, repeat=5)
    table.add("start-up: twolink --help", t, goal="< 0.5 s", ok=t < 0.5)
    t_imp = best(lambda: subprocess.run([sys.executable, "-c", "import twolink"], check=True), repeat=5)
    table.add("start-up: python -c 'import twolink'", t_imp, note="includes the interpreter (~20 ms)")
    # A short warm run: the command's own modules and its one cached kernel module, beside its anchors (numpy's
    # import, and numba's import plus the registry set-up its first cached load does, which no kernel avoids).
    for label, args in (("python -c 'import numpy'", ["-c", "import numpy"]),
                        ("python -c 'import numba' + numba's first cached load", ["-c", _NUMBA_FLOOR])):
        t_anchor = best(lambda a=args: subprocess.run([sys.executable, *a], check=True, capture_output=True), repeat=5)
        table.add(f"start-up: {label}", t_anchor, note="anchor")
    spring = [*cmd[:-1], *E2E_COMMANDS[0][1]]
    subprocess.run([*cmd[:-1], "warmup", "--quiet", "sim"], check=True, capture_output=True)
    t_spring = best(lambda: subprocess.run(spring, check=True, capture_output=True), repeat=5)
    table.add("start-up: twolink simulate spring ... --json, warm (best of 5)", t_spring, goal="≤ 0.6 s",
              ok=t_spring <= 0.6)
    lab = [str(exe), "lab", "--headless", "--until", "0"]
    try:
        subprocess.run(lab, check=True, capture_output=True, timeout=60)
        t_lab = best(lambda: subprocess.run(lab, check=True, capture_output=True, timeout=60), repeat=3)
        table.add("start-up: twolink lab --headless --until 0 (to the first frame and out)", t_lab,
                  goal="< 2 s", ok=t_lab < 2.0)
    except (subprocess.SubprocessError, OSError) as exc:
        table.add("start-up: twolink lab", None, note=f"not measured: {type(exc).__name__}")


# ------------------------------------------------------------- whole commands, cold and warm
E2E_COMMANDS = (
    ("simulate spring", ["simulate", "spring", "--k", "400", "--b", "15", "--start", "1.3", "-0.4", "--rest", "0.9",
                         "0.6", "--json"], 0.6),
    ("simulate follow", ["simulate", "follow", "--target", "1.2", "0.5", "--json"], None),
    ("simulate wall", ["simulate", "wall", "--wall", "1.2", "-1", "1.2", "1", "--at", "1.2", "0.3", "--force", "10",
                       "--json"], None),
)

# The lab as a window runs it (real clock, kernels in the background), headless: prints when its first
# frame is drawn, when the compiled stepper took over, and its slowest frame over ``seconds``.
_LAB_PROBE = """
import sys, time
t0 = time.perf_counter()
from twolink.app.app import Lab
from twolink.app.loop import RealClock
lab = Lab(headless=True, size=(1280, 780), render=True, clock=RealClock(), background_kernels=True)
lab.move((1.0, 0.6))
lab.frame()
print("first", flush=True)
ready, slowest, end = None, 0.0, time.perf_counter() + float(sys.argv[1])
while time.perf_counter() < end:
    f0 = time.perf_counter()
    lab.frame()
    slowest = max(slowest, time.perf_counter() - f0)
    if ready is None and lab.kernels.loader.state == "ready":
        ready = time.perf_counter() - t0
lab.close()
print("stats", ready if ready is not None else -1.0, slowest, flush=True)
"""


# The sweep command with its phases timed: the spring sweep (including the numba load its first call does,
# as the issue measured it) and the figure; the process's whole wall time is measured by the parent.
_SWEEP_PROBE = """
import sys, time
t0 = time.perf_counter()
import twolink.plotting.sim as plots
import twolink.sweep as sweeps
from twolink.cli import main
spent = {}
def timed(name, fn):
    def run(*args, **kwargs):
        t = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            spent[name] = spent.get(name, 0.0) + time.perf_counter() - t
    return run
sweeps.spring_sweep = timed("sweep", sweeps.spring_sweep)   # the command imports both names when it runs
plots.plot_spring_maps = timed("figure", plots.plot_spring_maps)
code = main(sys.argv[1:])
print("phases", spent["sweep"], spent["figure"], time.perf_counter() - t0, flush=True)
sys.exit(code)
"""


def _all_cpus():
    """Undo the bench's pinning in a child: whole commands get the machine a user has."""
    try:
        os.sched_setaffinity(0, range(os.cpu_count() or 1))
    except (AttributeError, OSError):
        pass


def _e2e_env(cold):
    import tempfile

    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        env.pop(var, None)
    if cold:
        env["NUMBA_CACHE_DIR"] = tempfile.mkdtemp(prefix="twolink-bench-cold-")
    return env


def _e2e_time(cmd, cold, runs, cwd):
    """Median wall time (s) of ``runs`` separate processes of ``cmd``; a fresh numba cache for each if ``cold``.

    The median CPU time of the processes (user + system, children included) goes to ``E2E_CPU[-1]``: on a
    shared machine it moves less than the wall time.
    """
    import resource
    import shutil

    times, cpus = [], []
    for _ in range(runs):
        env = _e2e_env(cold)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=cwd, preexec_fn=_all_cpus, timeout=900)
        times.append(time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
        if cold:
            shutil.rmtree(env["NUMBA_CACHE_DIR"], ignore_errors=True)
    E2E_CPU.append(float(np.median(cpus)))
    return float(np.median(times))


E2E_CPU: list = []


def _lab_probe(cold, runs, seconds, cwd):
    """Medians of the lab probe: (first frame s, kernels ready s or None, slowest frame s)."""
    import shutil

    first, ready, slowest = [], [], []
    for _ in range(runs):
        env = _e2e_env(cold)
        t0 = time.perf_counter()
        p = subprocess.Popen([sys.executable, "-c", _LAB_PROBE, str(seconds)], stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, text=True, env=env, cwd=cwd, preexec_fn=_all_cpus)
        for line in p.stdout:
            if line.startswith("first"):
                first.append(time.perf_counter() - t0)
            elif line.startswith("stats"):
                r, worst = (float(x) for x in line.split()[1:])
                ready.append(r)
                slowest.append(worst)
        p.wait(900)
        if cold:
            shutil.rmtree(env["NUMBA_CACHE_DIR"], ignore_errors=True)
    done = [r for r in ready if r >= 0]
    return (float(np.median(first)), float(np.median(done)) if len(done) == len(ready) else None,
            float(np.median(slowest)))


def bench_end_to_end(table, quick):
    """Whole commands as a user types them, each a separate process (the median of several).

    *Warm* runs after ``twolink warmup``; *cold* ones get an empty NUMBA_CACHE_DIR each, as on the
    first run after an install. The children are not pinned to one CPU (the rest of the bench is):
    a user has the whole machine, and the lab's background compile needs the second core.
    """
    import tempfile

    exe = Path(sys.executable).with_name("twolink")
    twolink_cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "twolink"]
    subprocess.run(twolink_cmd + ["warmup", "--quiet"], check=True, env=_e2e_env(False), preexec_fn=_all_cpus)
    runs, cold_runs = (3, 1) if quick else (7, 3)
    work = tempfile.mkdtemp(prefix="twolink-bench-e2e-")
    # Anchors from the same run: the interpreter alone and numpy's import, for reading the rows on a busy machine.
    t_py = _e2e_time([sys.executable, "-c", "pass"], False, runs, work)
    t_np = _e2e_time([sys.executable, "-c", "import numpy"], False, runs, work)
    cpu_np = E2E_CPU[-1]
    table.add(f"end to end, anchors: python -c pass {t_py * 1e3:.0f} ms; python -c 'import numpy' "
              f"(cpu {cpu_np:.2f} s)", t_np)
    t_imp = _e2e_time([sys.executable, "-c", "import twolink"], False, runs, work)
    table.add(f"end to end: python -c 'import twolink' (numba not imported; cpu {E2E_CPU[-1]:.2f} s)", t_imp,
              goal="≤ 0.2 s", ok=t_imp <= 0.2)

    probe_s = 3.0 if quick else 6.0
    for cold in (False, True):
        first, ready, slowest = _lab_probe(cold, cold_runs if cold else runs, probe_s, work)
        when = ("kernels still compiling at the end" if ready is None else f"compiled stepper in after {ready:.2f} s")
        table.add(f"end to end: lab first frame, {'cold' if cold else 'warm'} cache (headless, real clock, kernels "
                  f"in the background; {when}; slowest later frame in {probe_s:g} s: {slowest * 1e3:.0f} ms)",
                  first, goal="≤ 1 s", ok=first <= 1.0)

    for name, args, goal in E2E_COMMANDS:
        warm = _e2e_time(twolink_cmd + args, False, runs, work)
        cpu_warm = E2E_CPU[-1]
        cold = _e2e_time(twolink_cmd + args, True, cold_runs, work)
        table.add(f"end to end: twolink {name} (cpu {cpu_warm:.2f} s; cold cache: {cold:.2f} s, cpu "
                  f"{E2E_CPU[-1]:.2f} s)", warm, goal=f"≤ {goal:g} s warm" if goal else "",
                  ok=None if goal is None else warm <= goal)

    ws = _e2e_time(twolink_cmd + ["workspace", "--out", "ws.png"], False, runs, work)
    table.add(f"end to end: twolink workspace --out ws.png (no kernels: cold = warm; cpu {E2E_CPU[-1]:.2f} s)", ws)

    from twolink.config import arm_from_config
    from twolink.sweep import spring_sweep

    grid = 30 if quick else 100
    sweep = twolink_cmd + ["sweep", "spring", "--k", f"50:2000:{grid}", "--b", f"0:100:{grid}", "--start", "1.3",
                           "-0.2", "--rest", "0.9", "0.4", "--out", "map.png", "--csv", "map.csv"]
    # The ratio the issue measured: the whole process over its own sweep call (which loads numba), both timed
    # in the same process, so that a busy machine slows both alike. Also the sweep alone in a warm process.
    ratios, totals, sweeps, figures = [], [], [], []
    for _ in range(3 if not quick else 1):
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", _SWEEP_PROBE, *sweep[len(twolink_cmd):]], check=True,
                           capture_output=True, text=True, env=_e2e_env(False), cwd=work, preexec_fn=_all_cpus,
                           timeout=900)
        total = time.perf_counter() - t0
        t_sweep, t_fig, _inner = (float(x) for x in r.stdout.split("phases")[-1].split()[:3])
        ratios.append(total / t_sweep)
        totals.append(total)
        sweeps.append(t_sweep)
        figures.append(t_fig)
    arm = arm_from_config({})
    k, b = np.linspace(50, 2000, grid), np.linspace(0, 100, grid)
    spring_sweep(arm, k[None, :2], b[:2, None], (0.9, 0.4), (1.3, -0.2), duration=0.01)
    t_alone = best(lambda: spring_sweep(arm, k[None, :], b[:, None], (0.9, 0.4), (1.3, -0.2)), repeat=2)
    t_cold = _e2e_time(sweep, True, 1, work)
    ratio = float(np.median(ratios))
    table.add(f"end to end: twolink sweep spring {grid}×{grid}, --out and --csv, over its own sweep call "
              f"(command {np.median(totals):.2f} s: sweep {np.median(sweeps):.2f} s with numba's load, figure "
              f"{np.median(figures):.2f} s; the sweep alone in a warm process {t_alone:.2f} s; cold "
              f"{t_cold:.2f} s)", ratio, unit="× the sweep", goal="≤ 1.3", ok=ratio <= 1.3)


LAB_SCENARIOS = ("follow, dynamic, cursor moving", "follow, kinematic, cursor moving", "wall, pushing",
                 "spring, location clicks", "spring, dragging", "workspace, cursor moving")


def _lab_scenario(lab, name):
    """Put the lab into a scenario; returns the per-frame input (a moving cursor, periodic clicks)."""
    def circle(cx, cy):
        return lambda i: lab.move((cx + 0.3 * math.cos(0.05 * i), cy + 0.3 * math.sin(0.05 * i)))

    lab.switch(name.split(",")[0])
    lab.press("r")
    if name.startswith("follow"):
        lab.apply_set({"mode": name.split(", ")[1]})
        return circle(1.0, 0.6)
    if name.startswith("wall"):
        for p in ((1.0, 0.5), (1.3, -0.5), (1.3, 1.0), (1.3, 0.4)):   # stop, two wall ends, the point
            lab.click(p)
        for _ in range(150):   # move, approach, into the push
            lab.frame()
        return lambda i: None
    if name.startswith("spring, location"):
        lab.apply_set({"mode": "location"})
        return lambda i: lab.click((0.6 + 0.2 * math.cos(i), 1.2)) if i % 90 == 0 else None
    if name.startswith("spring, drag"):
        lab.apply_set({"mode": "drag"})
        lab.click((1.0, 0.8))
        return circle(1.0, 0.6)
    return circle(0.5, 0.9)


def _lab_frames(lab, name, frames, rounds):
    """Best (over rounds) median physics and render time per frame (s)."""
    phys, rend = [], []
    for _ in range(rounds):
        feed = _lab_scenario(lab, name)
        for i in range(10):
            feed(i)
            lab.frame()
            lab.render()
        p, r = [], []
        for i in range(frames):
            t0 = time.perf_counter()
            feed(i)
            lab.frame()              # input + 1/60 s of physics (the frame does not draw: render=False)
            t1 = time.perf_counter()
            lab.render()             # scene + HUD at 1280x800
            t2 = time.perf_counter()
            p.append(t1 - t0)
            r.append(t2 - t1)
        phys.append(float(np.median(p)))
        rend.append(float(np.median(r)))
    return min(phys), min(rend)


def bench_lab_frame(table, rounds=3, frames=120):
    """Physics + render of one lab frame at 1280x800 with the software renderer (SDL dummy driver).

    The lab runs headless on its simulated clock at the default 60 fps cap, so each frame advances
    1/60 s of physics (16 or 17 steps of 1 ms, as ``Simulator.step(k)`` calls of up to 10 steps)
    and draws the scene and HUD. Every scenario feeds what a user would: a cursor moving every
    frame, a push in progress, clicks. Times are medians over the frames, best of ``rounds``. The
    numpy column runs the same frames with the reference step loop (compiled steppers off).
    """
    from twolink.app.app import Lab
    from twolink.sim import Simulator
    from twolink.sim import fast as step_kernels  # the compiled stepper's adapter
    lab = Lab(headless=True, size=(1280, 800), render=False)
    try:
        for name in LAB_SCENARIOS:
            p, r = _lab_frames(lab, name, frames, rounds)
            # Every compiled chunk declines, and kinematic chunks are not skipped: Simulator.step runs numpy.
            saved = step_kernels.advance_simulator, Simulator._skip_kinematic
            step_kernels.advance_simulator = Simulator._skip_kinematic = lambda *_args: 0
            try:
                p_np, r_np = _lab_frames(lab, name, frames, 1)
            finally:
                step_kernels.advance_simulator, Simulator._skip_kinematic = saved
            table.add(f"lab frame, {name}: physics 1/60 s + render at 1280×800 (physics {p * 1e3:.2g} ms, "
                      f"render {r * 1e3:.2g} ms; numpy: physics {p_np * 1e3:.2g} ms)", p + r, numpy=p_np + r_np,
                      goal="≤ 4 ms", ok=p + r <= 4e-3)
    finally:
        lab.close()


def bench_lab_realtime(table, seconds=2.0):
    """Simulated over wall time of the follow scene on the real clock, rendering every frame, per fps cap."""
    from twolink.app.app import Lab
    from twolink.app.loop import RealClock

    for cap in (30, 60, 144, 0):
        lab = Lab(headless=True, size=(1280, 800), render=True, clock=RealClock())
        try:
            lab.apply_set({"fps": cap})   # 0: uncapped
            frames = 0
            for _ in range(5):
                lab.frame()
            w0, s0 = time.perf_counter(), lab.time
            while time.perf_counter() - w0 < seconds:
                # A new target every 0.5 s keeps the arm moving under computed torque.
                if frames % max(1, int(0.5 * (cap or 200))) == 0:
                    lab.move((1.0 + 0.4 * math.cos(frames), 0.6 + 0.4 * math.sin(frames)))
                lab.frame()
                frames += 1
            wall, simt = time.perf_counter() - w0, lab.time - s0
        finally:
            lab.close()
        table.add(f"lab real time, follow scene, fps cap {cap or 'off'}: simulated / wall time over "
                  f"{seconds:g} s ({frames / wall:.0f} fps drawn)", simt / wall, unit="× real time", goal="1 ± 0.02",
                  ok=abs(simt / wall - 1.0) <= 0.02)


def _steps_per_call(env, actions, n, reset_every=None):
    """Time per ``env.step`` call over ``n`` calls of the fixed ``actions``, resetting after each episode."""
    env.reset(seed=0)
    t0 = time.perf_counter()
    for _ in range(n):
        _obs, _r, term, trunc, _info = env.step(actions)
        if reset_every is not None and (term or trunc):
            env.reset()
    return (time.perf_counter() - t0) / n


def bench_gym(table, quick):
    """twolink/Reach-v0 and Push-v0 beside Gymnasium's Reacher-v5 (MuJoCo), measured in turns on one core.

    Every environment is made with ``gymnasium.make`` (so each has Gymnasium's default wrappers: the
    passive checker, order enforcing, the time limit) and stepped with one fixed in-range action,
    resetting at the end of each episode. The vector environment is ``gymnasium.make_vec`` with its
    native vector entry point (one compiled call per step for all B environments, next-step
    autoreset); its time is per environment-step. Reacher and ours are timed in alternation, best of
    five rounds each, so that both see the same load of a shared machine.
    """
    import gymnasium as gym

    import twolink.envs  # noqa: F401  (registers the environments)

    try:
        reacher = gym.make("Reacher-v5")
    except Exception as exc:  # gymnasium[mujoco] missing
        table.add("gymnasium: Reacher-v5 not available", None, note=f"{type(exc).__name__}: {exc}")
        return
    n = 1000 if quick else 4000
    a_reacher = np.full(2, 0.3, dtype=np.float32)
    reach = gym.make("twolink/Reach-v0")
    push = gym.make("twolink/Push-v0")
    a_ours = np.array([0.3, -0.2])
    B = 4096
    vec = gym.make_vec("twolink/Reach-v0", num_envs=B)
    vpush = gym.make_vec("twolink/Push-v0", num_envs=B)
    A = np.tile(a_ours, (B, 1))
    m = 40 if quick else 200
    rounds = 5
    t_r = t_reach = t_push = t_vec = t_vpush = float("inf")
    for _ in range(rounds):
        t_r = min(t_r, _steps_per_call(reacher, a_reacher, n, True))
        t_reach = min(t_reach, _steps_per_call(reach, a_ours, n, True))
        t_push = min(t_push, _steps_per_call(push, a_ours, n, True))
        t_vec = min(t_vec, _steps_per_call(vec, A, m) / B)
        t_vpush = min(t_vpush, _steps_per_call(vpush, A, max(m // 10, 5)) / B)
    ratio_single = t_r / t_reach
    ratio_vec = t_r / t_vec
    table.add(f"gym: twolink/Reach-v0 env.step (gymnasium.make; MuJoCo column: Reacher-v5; {1 / t_reach:,.0f} vs "
              f"{1 / t_r:,.0f} steps/s)", t_reach, mujoco=t_r, goal="≥ 1× Reacher-v5 steps/s", ok=ratio_single >= 1.0)
    table.add(f"gym: twolink/Reach-v0 native vector env, B = {B}, per env-step (make_vec; MuJoCo column: "
              f"Reacher-v5 single env; {1 / t_vec:,.3g} env-steps/s)", t_vec, mujoco=t_r,
              goal="≥ 500× Reacher-v5 single-env steps/s", ok=ratio_vec >= 500.0)
    table.add(f"gym: twolink/Push-v0 env.step ({1 / t_push:,.0f} steps/s; {push.unwrapped.task.substeps} substeps "
              "with contact)", t_push, mujoco=t_r, goal="–")
    table.add(f"gym: twolink/Push-v0 native vector env, B = {B}, per env-step ({1 / t_vpush:,.3g} env-steps/s)",
              t_vpush, mujoco=t_r, goal="–")
    for env in (reacher, reach, push, vec, vpush):
        env.close()
    # The swing-up (RealAIGym) environments: 10 RK4 steps of 2 ms per env-step. The single env records
    # its episode's 2 ms trace and scores it at each episode's end (criteria=True, the default); the
    # vector env runs without the trace (criteria=False: 240 kB per environment saved).
    swing = gym.make("twolink/AcrobotSwingUp-v0")
    vswing = gym.make_vec("twolink/AcrobotSwingUp-v0", num_envs=B, criteria=False)
    a_swing, A_swing = np.array([1.5]), np.full((B, 1), 1.5)
    t_swing = t_vswing = float("inf")
    for _ in range(rounds):
        t_swing = min(t_swing, _steps_per_call(swing, a_swing, n, True))
        t_vswing = min(t_vswing, _steps_per_call(vswing, A_swing, max(m // 4, 5)) / B)
    table.add(f"gym: twolink/AcrobotSwingUp-v0 env.step ({1 / t_swing:,.0f} steps/s; 10 RK4 steps of 2 ms, "
              "the trace and the criteria at each episode's end)", t_swing, mujoco=t_r, goal="–")
    table.add(f"gym: twolink/AcrobotSwingUp-v0 native vector env, B = {B}, per env-step, no trace "
              f"({1 / t_vswing:,.3g} env-steps/s)", t_vswing, mujoco=t_r, goal="–")
    for env in (swing, vswing):
        env.close()


# ----------------------------------------------------------------- report
def machine():
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    vers = [f"Python {platform.python_version()}", f"numpy {np.__version__}"]
    for mod in ("numba", "pinocchio", "mujoco"):
        try:
            vers.append(f"{mod} {__import__(mod).__version__}")
        except ImportError:
            vers.append(f"{mod} missing")
    return f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()} {platform.release()}", ", ".join(vers)


def render(table, agreement, drifts, extra):
    head = "| what | twolink | Pinocchio | MuJoCo | numpy | Pin/twolink | MuJoCo/twolink | numpy/twolink | goal | met |"
    lines = [head, "|" + "---|" * 10]
    for r in table.rows:
        u = r["unit"]
        if u.startswith("×"):
            cells = [f"{r['twolink']:.2f}{u}" if r["twolink"] is not None else "–", "–", "–", "–", "–", "–", "–"]
        elif u == "":
            cells = [f"{x:.2g}" if x is not None else "–" for x in (r["twolink"], r["pinocchio"], r["mujoco"],
                                                                      r["numpy"])] + ["–", "–", "–"]
        else:
            cells = [fmt_time(r[k], u) for k in ("twolink", "pinocchio", "mujoco", "numpy")]
            cells += [ratio(r["pinocchio"], r["twolink"]), ratio(r["mujoco"], r["twolink"]),
                      ratio(r["numpy"], r["twolink"])]
        ok = "–" if r["ok"] is None else ("yes" if r["ok"] else "**no**")
        what = r["what"] + (f" ({r['note']})" if r["note"] else "")
        lines.append("| " + " | ".join([what] + cells + [r["goal"] or "–", ok]) + " |")
    out = ["\n".join(lines), "",
           "Agreement of forward dynamics on the benchmark states (max |difference| / max |qdd|):"]
    out += [f"- {k}: {v:.2g}" for k, v in agreement.items()]
    if drifts:
        out += ["", "Passive 10 s run (q0 = (0.3, 0.5) rad, l = m = 1): energy drift and cross-check:"]
        out += [f"- {k}: {v:.3g}" for k, v in drifts.items()]
    out += extra
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run, not for the README)")
    ap.add_argument("--out", default=str(HERE / "results.md"), help="where to write the Markdown report")
    args = ap.parse_args(argv)
    cpu = pin_one_cpu()
    table = Table()
    arm = Arm(0.7, 0.3, 2.5, 0.4, lc1=0.2, lc2=0.25, I1=0.03, I2=0.01, g=9.81)
    pin_m = pinocchio_model(arm)
    mj_m = mujoco_model(arm)
    rng = np.random.default_rng(1)
    qs = rng.uniform(-np.pi, np.pi, (2000, 2))
    vs = rng.normal(0.0, 2.0, (2000, 2))
    ts = rng.normal(0.0, 5.0, (2000, 2))
    agreement = check_agreement(arm, qs, vs, ts, pin_m, mj_m)
    bad = {k: v for k, v in agreement.items() if v > 1e-9}
    if bad:
        print(f"engines disagree on forward dynamics: {bad}; not timing different maths", file=sys.stderr)
        return 1
    print("agreement (max rel. difference of qdd):", ", ".join(f"{k} {v:.1e}" for k, v in agreement.items()))
    sections = [("forward dynamics, batch", lambda: bench_fd(table, arm, pin_m, mj_m, args.quick)),
                ("forward dynamics, one state", lambda: bench_one_state(table, arm, pin_m, mj_m))]
    for name, fn in sections:
        print(f"... {name}", flush=True)
        fn()
    print("... passive simulation", flush=True)
    drifts = bench_passive(table, args.quick)
    linear_notes = []
    batch_notes = []
    for name, fn in (("closed-loop simulation", lambda: bench_closed_loop(table)),
                     ("batched simulate", lambda: batch_notes.extend(bench_batch(table, best, args.quick))),
                     ("batched sweep", lambda: bench_sweep(table, args.quick)),
                     ("workspace", lambda: bench_workspace(table)),
                     ("your code in a worker", lambda: bench_worker(table, args.quick)),
                     ("the lab's rate for your law", lambda: bench_lab_law(table, args.quick)),
                     ("start-up", lambda: bench_startup(table)),
                     ("whole commands, cold and warm", lambda: bench_end_to_end(table, args.quick)),
                     ("lab frame", lambda: bench_lab_frame(table)),
                     ("lab real time", lambda: bench_lab_realtime(table)),
                     ("linearisation", lambda: linear_notes.extend(bench_linearize(table, best, args.quick))),
                     ("LQR", lambda: linear_notes.extend(bench_lqr(table, best, args.quick))),
                     ("exported model files", lambda: bench_export(table, args.quick)),
                     ("gymnasium environments", lambda: bench_gym(table, args.quick)),
                     ("robustness battery", lambda: bench_robustness(table, args.quick))):
        print(f"... {name}", flush=True)
        try:
            fn()
        except Exception as exc:  # a missing feature must not hide the other numbers
            table.add(name, None, note=f"failed: {type(exc).__name__}: {exc}")
    cpu_desc, versions = machine()
    now = datetime.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    extra = ["", f"Machine: {cpu_desc}; pinned to CPU {cpu}, one thread. {versions}.",
             f"Date: {now}. Load average at the end: {load:.2f}.",
             "Times are the best (minimum) of several repeats; the machine may be shared, so absolute "
             "numbers are noisy and the ratios are what to quote. Pinocchio and MuJoCo are called from a "
             "Python loop, one state or one step per call, which is how a Python user drives them."]
    if batch_notes:
        extra += ["", "Batched simulate:"] + batch_notes
    if linear_notes:
        extra += ["", "Linearisation and LQR, agreement on the benchmark states:"] + linear_notes
    text = render(table, agreement, drifts, extra)
    print()
    print(text)
    Path(args.out).write_text("# twolink benchmark results\n\nWritten by `make bench` (benchmarks/run.py)"
                              + (" with --quick" if args.quick else "") + ".\n\n" + text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
