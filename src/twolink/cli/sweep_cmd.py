"""``twolink sweep spring``: gain maps of the virtual spring over a (k, b) grid.

All (k, b) pairs run together as one batch: the arms advance in lockstep,
vectorised over the batch axis, and the metrics are accumulated on the fly
so a large grid needs no trajectory memory.
"""

from __future__ import annotations

import sys

from ._common import add_arm_args, arm_from_args, parse_grid, print_json
from .simulate_cmd import SPRING_BAND


def register(subparsers) -> None:
    """Add ``sweep`` and its ``spring`` scenario."""
    p = subparsers.add_parser("sweep", help="parameter sweeps (gain maps)",
                              description="Run many simulations at once and map the results.")
    sub = p.add_subparsers(dest="scenario", metavar="SCENARIO", parser_class=type(p))
    sub.required = True
    s = sub.add_parser(
        "spring", help="settling time, overshoot and peak torque over a (k, b) grid",
        description="Release the arm from START on a virtual spring to REST for every (k, b) of a grid, all runs "
                    "batched in lockstep, and draw heat maps of settling time, overshoot and peak torque with "
                    "the critical-damping curve b = 2 sqrt(k m) overlaid.")
    s.add_argument("--k", required=True, metavar="MIN:MAX:N", help="stiffness grid (N/m), MIN >= 0")
    s.add_argument("--b", required=True, metavar="MIN:MAX:N", help="damping grid (N s/m), MIN >= 0")
    s.add_argument("--start", type=float, nargs=2, required=True, metavar=("X", "Y"), help="release point (m)")
    s.add_argument("--rest", type=float, nargs=2, required=True, metavar=("X", "Y"), help="rest point (m)")
    s.add_argument("--out", required=True, metavar="MAP.png", help="write the heat maps here")
    s.add_argument("--elbow", choices=("down", "up"), default="down", help="IK branch at the start (default down)")
    g = s.add_argument_group("simulation")
    g.add_argument("--duration", type=float, metavar="S", help="simulated time per run (s), default 3")
    g.add_argument("--dt", type=float, metavar="S", help="time step (s), default 0.001")
    g.add_argument("--integrator", choices=("rk4", "semi-implicit-euler"), help="integrator (default rk4)")
    add_arm_args(s)
    o = s.add_argument_group("output")
    o.add_argument("--csv", metavar="FILE.csv", help="write one row per (k, b)")
    o.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    s.set_defaults(handler=run_spring_sweep)


def spring_sweep(arm, k, b, rest, start, duration=3.0, dt=1e-3, integrator="rk4", elbow="down", progress=None):
    """Every (k, b) pair of a grid, simulated as one lockstep batch.

    Parameters
    ----------
    arm : Arm
    k : ndarray, shape (Nk,)
        Stiffness values (N/m), >= 0.
    b : ndarray, shape (Nb,)
        Damping values (N s/m), >= 0.
    rest, start : (float, float)
        Rest point and release point (m).
    duration, dt : float
        Simulated time and step (s).
    integrator : str
    elbow : {"down", "up"}
        IK branch at the start.
    progress : callable, optional
        ``progress(steps_done)``, called every 1 % of the run.

    Returns
    -------
    dict
        ``settle_time``, ``overshoot``, ``peak_torque``, ``final_error``
        (shape (Nb, Nk), as :func:`twolink.cli.simulate_cmd.spring_metrics`
        computes them from a full run), ``final_q`` (Nb, Nk, 2), ``band``,
        ``steps`` and ``substeps``.
    """
    import numpy as np

    from .._validate import check_positive
    from ..sim import Simulator, _ee_state
    from .simulate_cmd import spring_setup

    k = np.asarray(k, dtype=float)
    b = np.asarray(b, dtype=float)
    kk, bb = np.meshgrid(k, b)
    shape = kk.shape
    ctrl, q0 = spring_setup(arm, kk.ravel(), bb.ravel(), rest, start, elbow)
    duration = check_positive("duration", duration)
    sim = Simulator(arm, ctrl, np.broadcast_to(q0, (kk.size, 2)), dt=dt, integrator=integrator)
    n = max(1, int(round(duration / sim.dt)))
    sim.check()
    rest = np.asarray(rest, dtype=float)
    d0 = np.asarray(start, dtype=float) - rest
    dist = float(np.linalg.norm(d0))
    band = max(SPRING_BAND * dist, 5e-4)
    u = d0 / dist if dist > 0 else np.zeros(2)
    p = arm.params
    over = np.zeros(kk.size)
    peak = np.zeros(kk.size)
    last_out = np.full(kk.size, -1)
    every = max(1, n // 100)
    max_sub = 1

    def observe(i):
        rel = _ee_state(p, sim.q, sim.qd)[0] - rest
        np.maximum(over, -(rel @ u), out=over)
        last_out[np.linalg.norm(rel, axis=-1) > band] = i
        return rel

    for i in range(n):
        observe(i)
        sim.step()
        np.maximum(peak, np.max(np.abs(sim.tau), axis=-1), out=peak)
        max_sub = max(max_sub, sim.substeps)
        if progress is not None and (i + 1) % every == 0:
            progress(i + 1)
    rel = observe(n)
    sim.command()  # the torque commanded at the final state, as simulate() records it
    np.maximum(peak, np.max(np.abs(sim.tau), axis=-1), out=peak)
    t = sim.t0 + np.arange(n + 1) * sim.dt
    idx = last_out + 1
    settle = np.where(idx <= n, t[np.minimum(idx, n)] - t[0], np.nan)
    return {"settle_time": settle.reshape(shape), "overshoot": np.maximum(over, 0.0).reshape(shape),
            "peak_torque": peak.reshape(shape), "final_error": np.linalg.norm(rel, axis=-1).reshape(shape),
            "final_q": sim.q.reshape(shape + (2,)), "band": band, "steps": n, "substeps": max_sub,
            "controller": ctrl, "q0": q0}


def run_spring_sweep(args) -> int:
    import numpy as np

    from ..control import effective_mass
    from ..sim import SimulationError
    from .simulate_cmd import _simulation_failed, sim_settings

    k_lo, k_hi, nk = parse_grid("--k", args.k)
    b_lo, b_hi, nb = parse_grid("--b", args.b)
    if k_lo < 0:
        raise ValueError(f"--k must have MIN >= 0 (stiffness in N/m), got {args.k!r}")
    if b_lo < 0:
        raise ValueError(f"--b must have MIN >= 0 (damping in N s/m), got {args.b!r}")
    k = np.linspace(k_lo, k_hi, nk)
    b = np.linspace(b_lo, b_hi, nb)
    arm = arm_from_args(args)
    settings = sim_settings(args, 3.0)
    n_steps = max(1, int(round(settings["duration"] / settings["dt"])))
    bar = None
    if not args.json and sys.stderr.isatty() and n_steps * k.size * b.size >= 200_000:
        from tqdm import tqdm

        bar = tqdm(total=n_steps, unit="step", desc=f"{k.size * b.size} runs in lockstep", file=sys.stderr,
                   leave=False)

    def progress(done):
        if bar is not None:
            bar.update(done - bar.n)

    try:
        res = spring_sweep(arm, k, b, args.rest, args.start, duration=settings["duration"], dt=settings["dt"],
                           integrator=settings["integrator"], elbow=args.elbow, progress=progress)
    except SimulationError as exc:
        return _simulation_failed(exc)
    finally:
        if bar is not None:
            bar.close()

    rest = np.asarray(args.rest, dtype=float)
    ctrl = res["controller"]
    q_rest = arm.ik_near(rest, res["q0"])
    masses, dirs = effective_mass(arm, q_rest)
    d0 = np.asarray(args.start, dtype=float) - rest
    u = d0 / np.linalg.norm(d0) if np.linalg.norm(d0) > 0 else dirs[:, 0]
    # Mass felt along the release direction: 1 / (u^T Lambda^-1 u).
    lam_inv = dirs @ np.diag(1.0 / masses) @ dirs.T
    m_u = float(1.0 / (u @ lam_inv @ u))
    kk, bb = np.meshgrid(k, b)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(kk > 0, bb / (2.0 * np.sqrt(kk * m_u)), np.inf)
    critical = {"along the release": m_u, "lightest axis": float(masses[0]), "heaviest axis": float(masses[1])}
    from ..plotting.sim import plot_spring_maps

    plot_spring_maps(k, b, res, critical=critical, path=args.out,
                     title=f"virtual spring: release at ({args.start[0]:g}, {args.start[1]:g}) m, rest "
                           f"({rest[0]:g}, {rest[1]:g}) m, {settings['duration']:g} s, {k.size}x{b.size} runs")
    if args.csv:
        rows = np.column_stack([kk.ravel(), bb.ravel(), res["settle_time"].ravel(), res["overshoot"].ravel(),
                                res["peak_torque"].ravel(), res["final_error"].ravel(), zeta.ravel()])
        np.savetxt(args.csv, rows, delimiter=",", fmt="%.10g", comments="",
                   header="k,b,settle_time,overshoot,peak_torque,final_error,damping_ratio")
    out = {"k": k, "b": b, "settle_time": res["settle_time"], "overshoot": res["overshoot"],
           "peak_torque": res["peak_torque"], "final_error": res["final_error"], "damping_ratio": zeta,
           "effective_mass_along_release": m_u, "effective_mass": masses, "settle_band": res["band"],
           "rest": rest, "start": np.asarray(args.start, dtype=float), "duration": res["steps"] * settings["dt"],
           "dt": settings["dt"], "integrator": settings["integrator"], "substeps": res["substeps"],
           "runs": int(k.size * b.size), "out": args.out}
    if args.json:
        print_json(out)
    else:
        settled = np.isfinite(res["settle_time"])
        print(f"swept {k.size * b.size} (k, b) pairs in lockstep, {res['steps']} steps each; map -> {args.out}")
        print(f"settled within {res['band']:.3g} m: {int(settled.sum())} of {settled.size}; effective mass along "
              f"the release {m_u:.3g} kg (critical damping b = 2 sqrt(k * {m_u:.3g}))")
        if settled.any():
            i = np.nanargmin(np.where(settled, res["settle_time"], np.nan))
            print(f"fastest settling: k = {kk.ravel()[i]:g} N/m, b = {bb.ravel()[i]:g} N s/m, "
                  f"{res['settle_time'].ravel()[i]:.3g} s (damping ratio {zeta.ravel()[i]:.2f})")
    del ctrl
    return 0
