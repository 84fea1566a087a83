"""Bench rows for the RealAIGym robustness battery: twolink's batched battery against the benchmark's way.

The benchmark's own simulator (``double_pendulum/simulation/simulation.py``) steps one arm at a time in
Python: per 2 ms step a measurement (delay, noise), the controller, the motor's response and noise, an
RK4 step of a numpy plant (four right-hand sides, each building M, C, G and F and inverting M), and
its records. ``benchmark_way_step`` does the same work in plain Python and numpy; a sample of its runs
is timed and scaled to the battery's 722 runs of 5000 steps, which the row says.
"""

from __future__ import annotations

import time

import numpy as np

from twolink import realaigym
from twolink.realaigym.presets import BENCHMARK_PARAMETERS

__all__ = ["bench_robustness", "benchmark_way_run"]


def _plant_rhs(x, u, p):
    """The benchmark plant's ``rhs``: numpy matrices and an inverse, one state."""
    m1, m2, l1, r1, r2, I1, I2, g = p
    s1, _c1 = np.sin(x[0]), np.cos(x[0])   # (the benchmark computes both)
    c2, s2 = np.cos(x[1]), np.sin(x[1])
    s12 = np.sin(x[0] + x[1])
    M = np.array([[I1 + I2 + m2 * l1 ** 2 + 2 * m2 * l1 * r2 * c2, I2 + m2 * l1 * r2 * c2],
                  [I2 + m2 * l1 * r2 * c2, I2]])
    C = np.array([[-2 * m2 * l1 * r2 * s2 * x[3], -m2 * l1 * r2 * s2 * x[3]],
                  [m2 * l1 * r2 * s2 * x[2], 0.0]])
    G = np.array([-m1 * g * r1 * s1 - m2 * g * (l1 * s1 + r2 * s12), -m2 * g * r2 * s12])
    F = np.array([0.0 * x[2] + 0.0 * np.arctan(100 * x[2]), 0.0 * x[3] + 0.0 * np.arctan(100 * x[3])])
    B = np.diag([0.0, 1.0])
    acc = np.linalg.inv(M).dot(B.dot(u) + G - C.dot(x[2:]) - F)
    return np.concatenate([x[2:], acc])


def benchmark_way_run(steps: int = 5000, dt: float = 0.002, seed: int = 0) -> float:
    """One run of ``steps`` steps done the benchmark's way (a linear law on the measured state); returns
    the final shoulder angle (so that nothing is optimised away)."""
    q = BENCHMARK_PARAMETERS
    p = (q["m1"], q["m2"], q["l1"], q["r1"], q["r2"], q["I1"], q["I2"], q["g"])
    rng = np.random.default_rng(seed)
    K = np.array([[0.0, 0.0, 0.0, 0.0], [-20.0, -5.0, -2.0, -1.0]])
    goal = np.array([np.pi, 0.0, 0.0, 0.0])
    x = np.zeros(4)
    xs, us = [x.copy()], []
    t = 0.0
    for _ in range(steps):
        x_meas = np.copy(xs[max(-1, -len(xs))])                       # get_measurement: delay, noise
        x_meas = rng.normal(x_meas, [0.0, 0.0, 0.1, 0.1], np.shape(x))
        u = np.clip(K.dot(goal - x_meas), -6.0, 6.0)                   # the controller
        last = np.asarray(us[-1]) if us else np.zeros(2)               # get_real_applied_u: response, noise
        nu = last + 1.0 * (u - last)
        nu = rng.normal(nu, [0.0, 0.0], np.shape(nu))
        nu[0] = np.clip(nu[0], -0.0, 0.0)
        nu[1] = np.clip(nu[1], -6.0, 6.0)
        k1 = _plant_rhs(x, nu, p)                                      # the RK4 step
        k2 = _plant_rhs(x + 0.5 * dt * k1, nu, p)
        k3 = _plant_rhs(x + 0.5 * dt * k2, nu, p)
        k4 = _plant_rhs(x + dt * k3, nu, p)
        x = x + dt * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
        t += dt
        xs.append(list(x))
        us.append(list(nu))
    return float(x[0])


def _compiled_controller(system):
    """twolink's best controller if its law is compiled, else a compiled PD law (timing only) and a note."""
    from twolink.control import PDGravity
    from twolink.control.base import capabilities

    ctrl = realaigym.best_controller(system)
    caps = capabilities(ctrl)
    if caps.kernel_spec is not None and not caps.reason:
        return ctrl, type(ctrl).__name__
    return PDGravity(q_goal=(np.pi / 2, 0.0), kp=30.0, kd=3.0), \
        f"PDGravity holding the active joint (a compiled law, for the timing: {caps.reason})"


def bench_robustness(table, quick):
    sample = 1 if quick else 3
    for system in ("acrobot",) if quick else ("acrobot", "pendubot"):
        ctrl, name = _compiled_controller(system)
        realaigym.robustness(ctrl, system, n_var=2, repetitions=1, perturbation_runs=1, duration=0.1)   # compile
        t0 = time.perf_counter()
        res = realaigym.robustness(ctrl, system)
        t_battery = time.perf_counter() - t0
        t0 = time.perf_counter()
        for i in range(sample):
            benchmark_way_run(seed=i)
        per_run = (time.perf_counter() - t0) / sample
        t_python = per_run * res["runs"]
        table.add(f"robustness battery, {system}: the {res['runs']} runs of 10 s at 2 ms, {name}",
                  t_battery, goal="≤ 2 s", ok=t_battery <= 2.0)
        r = t_python / t_battery
        table.add(f"robustness battery, {system}: the benchmark's way (plain-Python RK4 step by step, "
                  f"{sample} run(s) timed, {per_run * 1e6 / 5000:.3g} µs per step, scaled to {res['runs']} runs: "
                  f"{t_python:.3g} s) vs twolink's", r, unit="×", goal="≥ 200×", ok=r >= 200.0)
