"""Benchmark rows for linearisation, LQR and the exported model files.

Called by ``benchmarks/run.py`` (``make bench``); also runs on its own, pinned
to one CPU, for just these rows: ``python benchmarks/bench_linear.py [--quick]``.

Every time is measured in the same run beside its anchor and reported as a
ratio: ``Arm.linearize`` (analytic) against central differences of
``Arm.forward_dynamics`` on the same states, against Pinocchio's analytic ABA
derivatives and against python-control's numerical ``linearize`` of a
``NonlinearIOSystem``; the LQR design against ``control.lqr``; an LQR run
against the passive run and the numpy reference loop.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

if __name__ == "__main__":      # one thread, as in run.py (set before numpy loads)
    for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ[_var] = "1"

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import twolink  # noqa: E402
from models import pinocchio_model  # noqa: E402
from twolink import Arm  # noqa: E402


def _central_differences(arm, q, qd, tau, h=1e-6):
    """A, B by central differences of Arm.forward_dynamics: 12 batched evaluations."""
    x = np.concatenate([q, qd], axis=-1)

    def f(x, u):
        return np.concatenate([x[..., 2:], arm.forward_dynamics(x[..., :2], x[..., 2:], u)], axis=-1)
    A = np.stack([(f(x + h * e, tau) - f(x - h * e, tau)) / (2 * h) for e in np.eye(4)], axis=-1)
    B = np.stack([(f(x, tau + h * e) - f(x, tau - h * e)) / (2 * h) for e in np.eye(2)], axis=-1)
    return A, B


def _pin_linearize(model, data, q, v, tau):
    import pinocchio as pin

    # the results are views of data's buffers, overwritten by the next call: callers copy what they keep
    return pin.computeABADerivatives(model, data, q, v, tau)


def bench_linearize(table, best, quick=False):
    """Rows: batch and one-state linearisation against differences, Pinocchio and python-control.

    Returns agreement lines (max relative differences of A and B) for the report.
    """
    arm = Arm(0.7, 0.3, 2.5, 0.4, lc1=0.2, lc2=0.25, I1=0.03, I2=0.01, g=9.81)
    n = 10_000 if quick else 100_000
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.normal(0.0, 2.0, (n, 2))
    tau = rng.normal(0.0, 5.0, (n, 2))
    arm.forward_dynamics(q[:10], qd[:10], tau[:10])     # load the kernels
    A, B = arm.linearize(q, qd, tau)
    A_fd, B_fd = _central_differences(arm, q, qd, tau)
    err_a = np.max(np.abs(A - A_fd)) / np.max(np.abs(A))
    err_b = np.max(np.abs(B - B_fd)) / np.max(np.abs(B))
    notes = [f"- Arm.linearize vs central differences (h = 1e-6): A {err_a:.1e}, B {err_b:.1e} "
             "(max |difference| / max |entry|)"]
    t_ours = best(lambda: arm.linearize(q, qd, tau), repeat=5) / n
    t_fd = best(lambda: _central_differences(arm, q, qd, tau), repeat=3) / n
    t_pin = t_pin1 = None
    pin_m = pinocchio_model(arm)
    m = 2000 if quick else 20_000
    if pin_m is not None:
        model, data = pin_m
        ref = [[np.array(x) for x in _pin_linearize(model, data, q[i], qd[i], tau[i])] for i in range(200)]
        err_a = max(np.max(np.abs(np.hstack([r[0], r[1]]) - A[i, 2:])) for i, r in enumerate(ref))
        err_b = max(np.max(np.abs(np.triu(r[2]) + np.triu(r[2], 1).T - B[i, 2:])) for i, r in enumerate(ref))
        notes.append(f"- Arm.linearize vs Pinocchio computeABADerivatives: A {err_a / np.max(np.abs(A)):.1e}, "
                     f"B {err_b / np.max(np.abs(B)):.1e}")
        qs, vs, ts = q[:m].copy(), qd[:m].copy(), tau[:m].copy()

        def loop_pin():
            for i in range(m):
                _pin_linearize(model, data, qs[i], vs[i], ts[i])
        t_pin = best(loop_pin, repeat=3) / m
        q1, v1, t1 = qs[0], vs[0], ts[0]
        t_pin1 = best(lambda: _pin_linearize(model, data, q1, v1, t1), number=2000, repeat=5)
    table.add(f"Arm.linearize, batch of {n:.0e} states, per state (analytic A, B)", t_ours, t_pin, None, t_fd,
              note="Pinocchio: computeABADerivatives per state from Python; numpy column: central differences "
                   "of Arm.forward_dynamics, 12 batched calls")
    q1, v1, t1 = q[0].copy(), qd[0].copy(), tau[0].copy()
    t_one = best(lambda: arm.linearize(q1, v1, t1), number=2000, repeat=5)
    t_fd1 = best(lambda: _central_differences(arm, q1, v1, t1), number=500, repeat=5)
    table.add("Arm.linearize, one state", t_one, t_pin1, None, t_fd1,
              note="numpy column: central differences of Arm.forward_dynamics on the one state")
    try:
        import control
    except ImportError:
        return notes

    def update(t, x, u, params):
        return np.concatenate([x[2:], arm.forward_dynamics(x[:2], x[2:], u)])
    sys_nl = control.nlsys(update, None, states=4, inputs=2, outputs=4, name="twolink")
    x0 = np.concatenate([q1, v1])
    lin = control.linearize(sys_nl, x0, t1)
    notes.append(f"- Arm.linearize vs python-control linearize (numerical): A "
                 f"{np.max(np.abs(lin.A - A[0])) / np.max(np.abs(A[0])):.1e}, "
                 f"B {np.max(np.abs(lin.B - B[0])) / np.max(np.abs(B[0])):.1e}")
    t_pc = best(lambda: control.linearize(sys_nl, x0, t1), number=50, repeat=5)
    table.add("python-control: control.linearize of the same dynamics as a NonlinearIOSystem, one state, vs "
              "Arm.linearize", t_pc / t_one, unit="× the time of Arm.linearize")
    return notes


def bench_lqr(table, best, quick=False):
    """Rows: the LQR design against control.lqr, and an LQR run against passive and the numpy loop."""
    from twolink.control import LQR

    arm = Arm(1.0, 0.7, 1.0, 1.0)
    up = np.array([np.pi / 2, 0.0])
    Q, R = np.diag([100.0, 100.0, 1.0, 1.0]), np.eye(2)

    def design():
        return LQR(up, Q, R).design(arm)
    K = design()
    t_design = best(design, number=50, repeat=5)
    notes = []
    try:
        import control

        A, B = arm.linearize(up)
        K_pc = control.lqr(A, B, Q, R)[0]
        notes.append(f"- LQR gain vs control.lqr: max |difference| / max |K| = "
                     f"{np.max(np.abs(K - K_pc)) / np.max(np.abs(K)):.1e}")
        t_pc = best(lambda: control.lqr(arm.linearize(up)[0], arm.linearize(up)[1], Q, R), number=50, repeat=5)
        table.add("LQR design at the upright pose (linearize + Riccati + gain), python-control "
                  "(linearize + control.lqr) vs twolink.control.LQR.design", t_pc / t_design,
                  unit="× the time of LQR.design")
    except ImportError:
        pass
    duration = 0.5 if quick else 2.0
    q0 = up + np.array([0.1, -0.1])

    def run_lqr():
        return twolink.simulate(arm, LQR(up, Q, R), q0=q0, duration=duration)

    def run_passive():
        return twolink.simulate(arm, None, q0=q0, duration=duration)

    def run_numpy():
        return twolink.simulate(arm, None, q0=q0, duration=duration, fast=False)
    run_lqr(), run_passive()
    t_lqr = t_passive = t_numpy = float("inf")
    for _ in range(3):      # interleaved, so that all three see the same load
        t_lqr = min(t_lqr, best(run_lqr, repeat=1))
        t_passive = min(t_passive, best(run_passive, repeat=1))
        t_numpy = min(t_numpy, best(run_numpy, repeat=1))
    table.add(f"closed loop: LQR upright, {duration:g} s at 1 ms (numpy controller, no compiled law), vs the "
              f"compiled passive run", t_lqr / t_passive, unit="× passive")
    table.add("  the same LQR run vs the passive numpy reference loop (simulate fast=False)", t_lqr / t_numpy,
              unit="× the numpy reference")
    return notes


def bench_export(table, quick=False):
    """Row: forward dynamics of the exported files in MuJoCo and Pinocchio against Arm (max relative difference)."""
    arm = Arm(0.7, 0.3, 2.5, 0.4, lc1=0.2, lc2=0.25, I1=0.03, I2=0.01, g=9.81, base=(0.2, -0.1))
    rng = np.random.default_rng(4)
    n = 200 if quick else 2000
    q = rng.uniform(-np.pi, np.pi, (n, 2))
    qd = rng.normal(0.0, 2.0, (n, 2))
    tau = rng.normal(0.0, 5.0, (n, 2))
    ours = arm.forward_dynamics(q, qd, tau)
    scale = np.max(np.abs(ours))
    err_mj = err_pin = None
    try:
        import mujoco

        model = mujoco.MjModel.from_xml_string(arm.to_mjcf())
        data = mujoco.MjData(model)
        out = np.empty_like(q)
        for i in range(n):
            data.qpos[:], data.qvel[:], data.ctrl[:] = q[i], qd[i], tau[i]
            mujoco.mj_forward(model, data)
            out[i] = data.qacc
        err_mj = float(np.max(np.abs(out - ours)) / scale)
    except ImportError:
        pass
    try:
        import pinocchio as pin

        model = pin.buildModelFromXML(arm.to_urdf())
        model.gravity.linear = np.array([0.0, -arm.g, 0.0])
        data = model.createData()
        out = np.array([pin.aba(model, data, np.array([np.cos(a[0]), np.sin(a[0]), np.cos(a[1]), np.sin(a[1])]),
                                b, c) for a, b, c in zip(q, qd, tau)])
        err_pin = float(np.max(np.abs(out - ours)) / scale)
    except ImportError:
        pass
    table.add("exported files: qdd of Arm.to_urdf() in Pinocchio and Arm.to_mjcf() in MuJoCo vs Arm, max |difference| "
              "/ max |qdd|", None, err_pin, err_mj, None, unit="", goal="≤ 1e-12",
              ok=None if err_mj is None and err_pin is None else max(e for e in (err_mj, err_pin) if e is not None)
              <= 1e-12)


def main(argv=None):
    import argparse

    import run

    ap = argparse.ArgumentParser(description="Only the linearisation, LQR and export rows of make bench.")
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    cpu = run.pin_one_cpu()
    table = run.Table()
    notes = bench_linearize(table, run.best, args.quick)
    notes += bench_lqr(table, run.best, args.quick)
    bench_export(table, args.quick)
    print(run.render(table, {}, {}, ["", "Agreement:"] + notes + ["", f"pinned to CPU {cpu}, one thread"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
