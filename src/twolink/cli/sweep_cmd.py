"""``twolink sweep spring``: gain maps of the virtual spring over a (k, b) grid.

The CLI side of :func:`twolink.sweep.spring_sweep`: the grid's pairs are split
into chunks that each run the compiled sweep kernel, in this process, in
``--workers N`` local processes or on a Dask cluster (``--dask ADDRESS``);
the metrics are the ones ``twolink simulate spring`` reports for one run.
"""

from __future__ import annotations

from ._common import (
    Progress,
    add_arm_args,
    add_file_output,
    add_sim_args,
    arm_from_args,
    parse_grid,
    plan_outputs,
    print_json,
    sim_settings,
)

# Sweeps of this many simulated arm-steps or more are "long" (about half a second of work for the compiled
# kernel; the numpy reference is about 20x slower per arm-step): they run in smaller chunks of at most
# _CHUNK_ARM_STEPS (a second or two each), so that the progress on stderr moves.
_PROGRESS_FROM = 2_000_000
_PROGRESS_FROM_NUMPY = 100_000
_CHUNK_ARM_STEPS = 10_000_000
MAX_WORKERS = 256   # local processes; each one imports twolink and numba before it does any work


def register(subparsers) -> None:
    """Add ``sweep`` and its ``spring`` scenario."""
    p = subparsers.add_parser("sweep",
                              description="Run many simulations at once and map the results.")
    sub = p.add_subparsers(dest="scenario", metavar="SCENARIO", parser_class=type(p))
    sub.required = True
    s = sub.add_parser(
        "spring", help="settling time, overshoot and peak torque over a (k, b) grid",
        description="Release the arm from START on a virtual spring to REST for every (k, b) of a grid and draw "
                    "heat maps of settling time, overshoot and peak torque with the critical-damping curve "
                    "b = 2 sqrt(k m) overlaid. The pairs run in chunks through a compiled batch kernel, here, "
                    "in local processes (--workers) or on a Dask cluster (--dask); each cell equals the single "
                    "'twolink simulate spring' run with the same gains.")
    s.add_argument("--k", required=True, metavar="MIN:MAX:N", help="stiffness grid (N/m), MIN >= 0")
    s.add_argument("--b", required=True, metavar="MIN:MAX:N", help="damping grid (N s/m), MIN >= 0")
    s.add_argument("--start", type=float, nargs=2, required=True, metavar=("X", "Y"), help="release point (m)")
    s.add_argument("--rest", type=float, nargs=2, required=True, metavar=("X", "Y"), help="rest point (m)")
    add_file_output(s, "--out", "figure", "write the heat maps here", stem="MAP", required=True)
    s.add_argument("--elbow", choices=("down", "up"), default="down", help="IK branch at the start (default down)")
    s.add_argument("--no-gravity-compensation", action="store_true", help="let the spring carry the arm's weight")
    add_sim_args(s)
    e = s.add_argument_group("execution")
    e.add_argument("--workers", type=int, metavar="N",
                   help="run the chunks in N local processes (default 1: this process; not with --dask)")
    e.add_argument("--dask", metavar="ADDRESS",
                   help="run the chunks on a Dask distributed scheduler, e.g. tcp://host:8786 "
                        "(needs pip install 'twolink[dask]'; twolink must be installed on the workers)")
    e.add_argument("--chunk-size", type=int, metavar="N", help="(k, b) pairs per chunk (default: a few chunks "
                                                                  "per worker)")
    add_arm_args(s)
    o = s.add_argument_group("output (checked before the sweep; written all or nothing)")
    add_file_output(o, "--csv", "csv", "write one row per (k, b)")
    o.add_argument("--json", action="store_true", help="print one JSON object (SI units)")
    s.set_defaults(handler=run_spring_sweep)


def run_spring_sweep(args) -> int:
    import numpy as np

    from .._kernels import enabled as jit_enabled
    from ..parallel import default_chunk_size
    from ..spring import release_mass
    from ..sweep import MAX_RUNS, check_sweep_size, spring_sweep

    plan_outputs(args, [("--out", "figure"), ("--csv", "csv")])
    k_lo, k_hi, nk = parse_grid("--k", args.k)
    b_lo, b_hi, nb = parse_grid("--b", args.b)
    if k_lo < 0:
        raise ValueError(f"--k must have MIN >= 0 (stiffness in N/m), got {args.k!r}")
    if b_lo < 0:
        raise ValueError(f"--b must have MIN >= 0 (damping in N s/m), got {args.b!r}")
    if args.workers is not None and args.dask is not None:
        raise ValueError("--workers does not apply with --dask (the Dask cluster's own workers run the chunks)")
    if args.workers is None:
        args.workers = 1
    if not 1 <= args.workers <= MAX_WORKERS:
        raise ValueError(f"--workers must be an integer in 1..{MAX_WORKERS}, got {args.workers}")
    if args.chunk_size is not None and args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be an integer >= 1, got {args.chunk_size}")
    if args.dask is not None and not args.dask.strip():
        raise ValueError("--dask must be a scheduler address such as tcp://127.0.0.1:8786, got ''")
    arm = arm_from_args(args)
    settings = sim_settings(args, 3.0)
    n_steps = settings["steps"]
    runs = nk * nb
    if runs > MAX_RUNS:
        raise ValueError(f"--k and --b give {nk} x {nb} = {runs:.4g} (k, b) pairs, more than the cap of "
                         f"{MAX_RUNS:.0e}; use fewer grid points")
    check_sweep_size(runs, settings["duration"], settings["dt"])   # the size and the cap, before any array
    k = np.linspace(k_lo, k_hi, nk)
    b = np.linspace(b_lo, b_hi, nb)
    compiled = jit_enabled() and settings["integrator"] in ("rk4", "semi-implicit-euler")
    long = n_steps * runs >= (_PROGRESS_FROM if compiled else _PROGRESS_FROM_NUMPY)
    chunk_size = args.chunk_size
    if chunk_size is None:
        # More, smaller chunks for long sweeps, so that progress shows; the map does not depend on it.
        chunk_size = default_chunk_size(runs, 1 if args.dask else args.workers, per_worker=16 if long else 4)
        if long:
            chunk_size = max(1, min(chunk_size, _CHUNK_ARM_STEPS // n_steps))
    where = f"Dask at {args.dask}" if args.dask else (f"{args.workers} processes" if args.workers > 1
                                                      else "this process")
    bar = Progress(runs, f"sweep: {runs} spring runs ({where})", unit="runs")

    def progress(done, total, n_runs):
        bar.update(n_runs)

    from ..plotting import preload

    preload()   # matplotlib imports on the other core while the compiled sweep runs (it releases the GIL)
    try:
        res = spring_sweep(arm, k[np.newaxis, :], b[:, np.newaxis], args.rest, args.start,
                           duration=settings["duration"], dt=settings["dt"], integrator=settings["integrator"],
                           control_dt=settings["control_dt"], torque_limits=settings["torque_limits"],
                           elbow=args.elbow, gravity_compensation=not args.no_gravity_compensation,
                           workers=args.workers, dask=args.dask, chunk_size=chunk_size, callback=progress)
    finally:
        bar.close()

    rest = np.asarray(args.rest, dtype=float)
    start = np.asarray(args.start, dtype=float)
    from ..control import effective_mass

    q_rest = arm.ik_near(rest, res["q0"])
    masses, _dirs = effective_mass(arm, q_rest)
    m_u = release_mass(arm, rest, start, res["q0"])
    kk, bb = res["k"], res["b"]
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(kk > 0, bb / (2.0 * np.sqrt(kk * m_u)), np.inf)
    critical = {"along the release": m_u, "lightest axis": float(masses[0]), "heaviest axis": float(masses[1])}
    from ..plotting.sim import plot_spring_maps

    title = (f"virtual spring: release at ({start[0]:g}, {start[1]:g}) m, rest ({rest[0]:g}, {rest[1]:g}) m, "
             f"{res['duration']:g} s, {k.size}x{b.size} runs")
    outputs = args.outputs
    outputs.write("--out", lambda tmp: plot_spring_maps(k, b, res, critical=critical, path=tmp, title=title))
    if "--csv" in outputs:
        rows = np.column_stack([kk.ravel(), bb.ravel(), res["settle_time"].ravel(), res["overshoot"].ravel(),
                                res["peak_torque"].ravel(), res["final_error"].ravel(), res["max_error"].ravel(),
                                zeta.ravel()])
        outputs.write("--csv", lambda tmp: np.savetxt(
            tmp, rows, delimiter=",", fmt="%.10g", comments="",
            header="k,b,settle_time,overshoot,peak_torque,final_error,max_error,damping_ratio"))
    outputs.commit()
    out = {"k": k, "b": b, "settle_time": res["settle_time"], "overshoot": res["overshoot"],
           "peak_torque": res["peak_torque"], "final_error": res["final_error"], "max_error": res["max_error"],
           "damping_ratio": zeta, "effective_mass_along_release": m_u, "effective_mass": masses,
           "settle_band": res["band"], "rest": rest, "start": start, "duration": res["duration"],
           "dt": res["dt"], "integrator": settings["integrator"], "substeps": res["substeps"], "runs": int(runs),
           "chunks": res["chunks"], "workers": None if args.dask else args.workers, "dask": args.dask,
           "out": args.out}
    if args.json:
        print_json(out)
    else:
        settled = np.isfinite(res["settle_time"])
        print(f"swept {runs} (k, b) pairs, {res['steps']} steps each, in {res['chunks']} chunks ({where}); "
              f"map -> {args.out}")
        print(f"settled within {res['band']:.3g} m: {int(settled.sum())} of {settled.size}; effective mass along "
              f"the release {m_u:.3g} kg (critical damping b = 2 sqrt(k * {m_u:.3g}))")
        if settled.any():
            i = np.nanargmin(np.where(settled, res["settle_time"], np.nan))
            print(f"fastest settling: k = {kk.ravel()[i]:g} N/m, b = {bb.ravel()[i]:g} N s/m, "
                  f"{res['settle_time'].ravel()[i]:.3g} s (damping ratio {zeta.ravel()[i]:.2f})")
    return 0
