"""Regenerate twolink's shipped swing-up trajectories (src/twolink/realaigym/data/*_swingup.csv).

Each is the iLQR solution of its recipe (twolink.realaigym.trajectories.RECIPES) on the
benchmark's arm; the run is deterministic, so the same numpy gives the same file. Prints each
trajectory's RealAI criteria under twolink's TVLQR in the nominal protocol.

    PYTHONPATH=src python scripts/swingup_trajectories.py              # both systems
    PYTHONPATH=src python scripts/swingup_trajectories.py pendubot --check   # compare, do not write
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from twolink import realaigym
from twolink.realaigym import trajectories

DATA = Path(__file__).resolve().parents[1] / "src" / "twolink" / "realaigym" / "data"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("systems", nargs="*", default=sorted(realaigym.SYSTEMS), choices=sorted(realaigym.SYSTEMS))
    ap.add_argument("--check", action="store_true", help="compare with the shipped files instead of writing them")
    args = ap.parse_args(argv)
    status = 0
    for system in args.systems:
        traj, info = trajectories.optimise(system)
        path = DATA / f"{system}_swingup.csv"
        if args.check:
            old = trajectories.trajectory(system)
            err = float(np.max(np.abs(old.x - traj.x))) if old.x.shape == traj.x.shape else float("inf")
            print(f"{system}: max |x - shipped| = {err:.3g}")
            status |= int(not err < 1e-9)
        else:
            trajectories.write(path, traj)
            print(f"{system}: wrote {path} ({len(traj.t)} rows, {info['iterations']} iterations, "
                  f"cost {info['cost']:.6g})")
        scores, _ = realaigym.evaluate(realaigym.best_controller(system), system)
        print("  " + ", ".join(f"{k} {v:.4g}" for k, v in scores.items()))
    return status


if __name__ == "__main__":
    sys.exit(main())
