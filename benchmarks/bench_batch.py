"""Benchmark rows for batched ``simulate`` (issue 15, section 1).

Called by ``benchmarks/run.py`` (``make bench``); also runs on its own, pinned
to one CPU, for just these rows: ``python benchmarks/bench_batch.py [--quick]``.

Everything is measured in the same run, interleaved round by round so that
every row sees the same load on a shared machine, and reported as the best
round with the spread over the rounds:

* passive RK4 at 1 ms for B = 1e4 arms, ns per arm-step (goal <= 30 ns);
* computed torque and impedance on the same arms, per arm-step against the
  passive run of the same round (goal <= 2x);
* ``mujoco.rollout`` on one thread (``nthread=0``), the model from
  ``Arm.to_mjcf()``, the same arms, RK4 and dt, open loop at zero torque,
  against a passive run of as many steps (goal >= 100x), with the final
  states compared; MuJoCo takes fewer steps than the other rows, or it alone
  would take minutes;
* the peak memory of 1e4 arms x 10 s at 1 ms with ``record=100``, in a fresh
  process (goal: well under 1 GB).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

if __name__ == "__main__":      # one thread, as in run.py (set before numpy loads)
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[_var] = "1"

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import twolink  # noqa: E402
from twolink import Arm  # noqa: E402
from twolink.control import ComputedTorque, Impedance  # noqa: E402

ARM = Arm(1.0, 0.7, 1.0, 1.0)
DT = 1e-3


def _start(B, seed=0):
    rng = np.random.default_rng(seed)
    q0 = np.column_stack([rng.uniform(-0.6, 0.9, B), rng.uniform(0.4, 2.2, B)])
    return q0, rng.normal(0.0, 0.5, (B, 2))


def _mujoco_rollout(q0, qd0, n, chunk=1000):
    """``fn()`` that rolls every arm out for ``n`` steps in mujoco.rollout on this thread and returns the final
    ``(q, qd)``; None if MuJoCo is missing. Arms go in chunks, into one preallocated output, so that its
    ``(arms, steps, state)`` record stays small and is not counted as allocation."""
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return None
    model = mujoco.MjModel.from_xml_string(ARM.to_mjcf(timestep=DT))
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    B = len(q0)
    x0 = np.zeros((B, mujoco.mj_stateSize(model, spec)))   # (time, qpos, qvel) for this model
    x0[:, 1:3], x0[:, 3:5] = q0, qd0
    ctrl = np.zeros((1, 1, model.nu))
    out = np.empty((min(chunk, B), n, x0.shape[1]))
    runner = rollout.Rollout(nthread=0)

    def fn():
        final = np.empty((B, x0.shape[1]))
        for lo in range(0, B, chunk):
            hi = min(B, lo + chunk)
            st = out[:hi - lo]
            runner.rollout(model, data, x0[lo:hi], ctrl, nstep=n, state=st)
            final[lo:hi] = st[:, -1]
        return final[:, 1:3], final[:, 3:5]
    return fn


def _peak_memory():
    """Peak RSS (MB) of a fresh process running 1e4 arms x 10 s at 1 ms with record=100, and the record's MB."""
    code = ("import resource, numpy as np, twolink; "
            "q0 = np.column_stack([np.linspace(-0.5, 1.0, 10000), np.full(10000, 0.8)]); "
            "res = twolink.simulate(twolink.Arm(1.0, 0.7, 1.0, 1.0), None, q0=q0, duration=10.0, record=100); "
            "rec = sum(getattr(res, k).nbytes for k in ('t', 'q', 'qd', 'tau', 'f_contact', 'saturated')); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, rec)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, check=True)
    rss_kib, rec = r.stdout.split()
    return int(rss_kib) / 1024, int(rec) / 1e6


def bench_batch(table, best, quick, rounds=3):
    """The batch rows; returns notes (spreads, agreement) for the report."""
    B = 2000 if quick else 10_000
    n = 200 if quick else 500
    n_mj = 20 if quick else 50     # mujoco.rollout takes ~1 µs per arm-step on a quiet core: fewer steps, same arms
    q0, qd0 = _start(B)
    runs = {
        "passive": lambda: twolink.simulate(ARM, None, q0=q0, qd0=qd0, duration=n * DT, dt=DT, record="final"),
        "computed torque": lambda: twolink.simulate(ARM, ComputedTorque(target=(0.7, 1.1), tf=0.3, kp=300.0),
                                                    q0=q0, qd0=qd0, duration=n * DT, dt=DT, record="final"),
        "impedance": lambda: twolink.simulate(ARM, Impedance(k=250.0, b=15.0, rest=(0.9, 0.5)), q0=q0, qd0=qd0,
                                              duration=n * DT, dt=DT, record="final"),
    }
    steps = {name: B * n for name in runs}
    mj = _mujoco_rollout(q0, qd0, n_mj)
    if mj is not None:
        runs["passive, as long as the MuJoCo run"] = lambda: twolink.simulate(ARM, None, q0=q0, qd0=qd0,
                                                                              duration=n_mj * DT, dt=DT,
                                                                              record="final")
        runs["mujoco.rollout"] = mj
        steps["passive, as long as the MuJoCo run"] = steps["mujoco.rollout"] = B * n_mj
    for name, fn in runs.items():   # compile and warm up (MuJoCo needs neither)
        if name != "mujoco.rollout":
            fn()
    times = {name: [] for name in runs}
    for _ in range(rounds):
        for name, fn in runs.items():
            times[name].append(best(fn, repeat=1 if name == "mujoco.rollout" else 3))
    per = {name: np.array(t) / steps[name] for name, t in times.items()}
    passive = per["passive"]
    spread = {name: float(p.max() / p.min()) for name, p in per.items()}
    notes = [f"- {B} arms, {n} steps ({n_mj} for the MuJoCo comparison): best of {rounds} interleaved rounds"]
    t_p = float(passive.min())
    table.add(f"batched simulate: passive RK4, {B:.0e} arms at 1 ms, per arm-step", t_p, goal="≤ 30 ns",
              ok=t_p <= 30e-9, note=f"rounds {', '.join(f'{x * 1e9:.3g}' for x in passive)} ns")
    for name in ("computed torque", "impedance"):
        r = per[name] / passive       # round by round, each against its own passive run
        table.add(f"batched simulate: {name}, {B:.0e} arms, per arm-step vs passive (same round)", float(r.min()),
                  unit="× passive", goal="≤ 2× passive", ok=float(r.min()) <= 2.0,
                  note=f"rounds {', '.join(f'{x:.2f}' for x in r)}; best {per[name].min() * 1e9:.3g} ns/arm-step")
    if mj is not None:
        ours = per["passive, as long as the MuJoCo run"]
        r = per["mujoco.rollout"] / ours
        t_o, t_mj = float(ours.min()), float(per["mujoco.rollout"].min())
        table.add(f"batched simulate vs mujoco.rollout (one thread, Arm.to_mjcf(), same {B:.0e} arms, RK4, dt, "
                  f"open loop, {n_mj} steps), per arm-step", t_o, None, t_mj, None, goal="≥ 100× mujoco.rollout",
                  ok=t_mj / t_o >= 100.0, note=f"ratio by round {', '.join(f'{x:.0f}×' for x in r)}")
        q_mj, qd_mj = mj()
        res = runs["passive, as long as the MuJoCo run"]()
        notes.append(f"- twolink vs mujoco.rollout final states, {B} arms after {n_mj} steps: max |dq| = "
                     f"{np.max(np.abs(res.q[-1] - q_mj)):.2g} rad, max |dqd| = "
                     f"{np.max(np.abs(res.qd[-1] - qd_mj)):.2g} rad/s (goal ≤ 1e-9 rad; tests/test_batch.py "
                     "checks 300 arms over 1000 steps)")
    notes.append("- ns per arm-step by round: " + "; ".join(
        f"{name} " + ", ".join(f"{x * 1e9:.3g}" for x in p) + f" (spread ×{spread[name]:.2f})"
        for name, p in per.items()))
    if not quick:
        rss, rec = _peak_memory()
        table.add("batched simulate: 1e4 arms × 10 s at 1 ms, record=100, peak RSS of a fresh process", rss,
                  unit="MB", goal="well under 1 GB", ok=rss < 600.0, note=f"the Result's arrays {rec:.0f} MB")
    return notes


def main(argv=None):
    import argparse

    import run

    ap = argparse.ArgumentParser(description="Only the batched-simulate rows of make bench.")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    cpu = run.pin_one_cpu()
    table = run.Table()
    t0 = time.perf_counter()
    notes = bench_batch(table, run.best, args.quick)
    print(run.render(table, {}, {}, ["", "Batched simulate:"] + notes
                     + ["", f"pinned to CPU {cpu}, one thread; {time.perf_counter() - t0:.0f} s"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
