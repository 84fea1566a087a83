"""The P key's figure: the last 10 s of a scene, drawn with matplotlib (Agg, no pyplot)."""

from __future__ import annotations

import numpy as np

from ..angles import deg_from_rad


def save_history_figure(hist: dict, path, title: str = "twolink lab") -> None:
    """Save q, qdot, tau, end-effector error and force over time as a PNG.

    Parameters
    ----------
    hist : dict
        From :meth:`Scene.history_arrays`: ``t`` (N,) s, ``q`` (N, 2) rad,
        ``qd`` (N, 2) rad/s, ``tau`` (N, 2) N m, ``ee_error`` (N, 2) m,
        ``force`` (N, 2) N and ``force_label``.
    path : str or Path
        Output file.
    title : str
        Figure title.

    Raises
    ------
    ValueError
        If there are fewer than two samples yet.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    t = np.asarray(hist["t"], float)
    if t.size < 2:
        raise ValueError("nothing recorded yet (let the scene run for a moment)")
    fig = Figure(figsize=(8.0, 9.0), dpi=100, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(5, 1, sharex=True)
    q = deg_from_rad(hist["q"])
    qd = deg_from_rad(hist["qd"])
    err = np.asarray(hist["ee_error"], float)
    err_norm = np.hypot(err[:, 0], err[:, 1]) * 1e3
    force = np.asarray(hist["force"], float)
    rows = [
        (axes[0], [(q[:, 0], "q1"), (q[:, 1], "q2")], "q (deg)"),
        (axes[1], [(qd[:, 0], "q1 rate"), (qd[:, 1], "q2 rate")], "q̇ (deg/s)"),
        (axes[2], [(hist["tau"][:, 0], "τ1"), (hist["tau"][:, 1], "τ2")], "τ (N m)"),
        (axes[3], [(err_norm, "|ee − target|")], "ee error (mm)"),
        (axes[4], [(force[:, 0], "Fx"), (force[:, 1], "Fy"), (np.hypot(force[:, 0], force[:, 1]), "|F|")],
         f"{hist.get('force_label', 'force')} (N)"),
    ]
    for ax, series, ylabel in rows:
        for y, label in series:
            y = np.asarray(y, float)
            if np.any(np.isfinite(y)):
                ax.plot(t, y, label=label, lw=1.4)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(loc="upper right", fontsize=8, ncols=len(series))
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"{title}: last {t[-1] - t[0]:.1f} s")
    from ..output import atomic_write

    atomic_write(path, lambda tmp: fig.savefig(str(tmp)))
