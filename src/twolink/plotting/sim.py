"""Figures of simulation results: the arm in the plane and its time series."""

from __future__ import annotations

import numpy as np

from ..output import atomic_write

__all__ = ["plot_result", "plot_spring_maps"]


def batch_member(arr, member):
    """One batch member of a time-first array (N, ..., 2) -> (N, 2)."""
    arr = np.asarray(arr)
    if arr.ndim <= 2:
        return arr
    flat = arr.reshape(arr.shape[0], -1, arr.shape[-1])
    return flat[:, member]


def plot_result(result, path=None, *, fig=None, member: int = 0, target=None, wall=None, rest=None,
                poses: int = 6, title: str | None = None):
    """Draw a run: arm poses and tip path in the plane, joint angles, torques, and error or force.

    Parameters
    ----------
    result : Result
        A run from :func:`twolink.simulate`.
    path : str or os.PathLike, optional
        Save the figure here (PNG by the extension).
    fig : matplotlib Figure, optional
        Draw into this figure (cleared first); a new one otherwise.
    member : int
        Which batch member to draw for a batched run.
    target : (float, float), optional
        Goal point to mark (m); the bottom-right panel shows the distance to it.
    wall : ((x1, y1), (x2, y2)), optional
        Wall segment to draw (m); the bottom-right panel shows the contact force.
    rest : (float, float), optional
        Spring rest point to mark (m).
    poses : int
        Number of arm poses drawn along the run, >= 1.
    title : str, optional
        Figure title; default from the controller's description.

    Returns
    -------
    fig : matplotlib Figure
    """
    from matplotlib.figure import Figure

    if fig is None:
        fig = Figure(figsize=(11, 7.5), layout="constrained")
    else:
        fig.clear()
    arm = result.arm
    t = result.t
    q = batch_member(result.q, member)
    tau = batch_member(result.tau, member)
    ee = batch_member(result.ee, member)
    fc = batch_member(result.f_contact, member)
    sat = batch_member(result.saturated, member)
    ax_arm, ax_q = fig.add_subplot(2, 2, 1), fig.add_subplot(2, 2, 2)
    ax_tau, ax_4 = fig.add_subplot(2, 2, 3, sharex=ax_q), fig.add_subplot(2, 2, 4, sharex=ax_q)

    # The plane: reach circle, poses fading in, tip path, marks.
    base = np.asarray(arm.base)
    lo, hi = arm.reach
    ang = np.linspace(0, 2 * np.pi, 361)
    for r in (hi, lo):
        if r > 0:
            ax_arm.plot(base[0] + r * np.cos(ang), base[1] + r * np.sin(ang), color="0.85", lw=1, zorder=0)
    ax_arm.plot(ee[:, 0], ee[:, 1], color="tab:blue", lw=1.2, label="end-effector path", zorder=2)
    idx = np.unique(np.linspace(0, len(t) - 1, max(1, poses)).round().astype(int))
    pts = arm.joint_positions(q[idx])
    for j, p in enumerate(pts):
        alpha = 0.25 + 0.75 * (j + 1) / len(idx)
        ax_arm.plot(p[:, 0], p[:, 1], "-o", color="0.2", alpha=alpha, lw=2.5, ms=4, zorder=3,
                    label="arm (fading: earlier)" if j == len(idx) - 1 else None)
    ax_arm.plot(*base, "ks", ms=8, zorder=4, label="base")
    if wall is not None:
        (x1, y1), (x2, y2) = wall
        ax_arm.plot([x1, x2], [y1, y2], color="tab:brown", lw=4, solid_capstyle="butt", label="wall", zorder=1)
    if target is not None:
        ax_arm.plot(*target, "x", color="tab:red", ms=10, mew=2, label="goal", zorder=5)
    if rest is not None:
        ax_arm.plot(*rest, "o", mfc="none", mec="tab:green", ms=10, mew=2, label="rest point", zorder=5)
    ax_arm.set_aspect("equal", adjustable="datalim")
    ax_arm.set_xlabel("x (m)")
    ax_arm.set_ylabel("y (m)")
    ax_arm.grid(True, alpha=0.3)
    ax_arm.legend(loc="best", fontsize=8)

    ax_q.plot(t, q[:, 0], label="q1")
    ax_q.plot(t, q[:, 1], label="q2 (relative)")
    ax_q.set_ylabel("joint angle (rad)")
    ax_q.grid(True, alpha=0.3)
    ax_q.legend(fontsize=8)

    if result.kinematic:
        ax_tau.text(0.5, 0.5, "kinematic run: no torques simulated", ha="center", va="center",
                    transform=ax_tau.transAxes)
    else:
        ax_tau.plot(t, tau[:, 0], label="tau1")
        ax_tau.plot(t, tau[:, 1], label="tau2")
        if sat.any():
            ax_tau.fill_between(t, 0, 1, where=sat.any(axis=1), color="tab:red", alpha=0.15,
                                transform=ax_tau.get_xaxis_transform(), label="saturated")
        ax_tau.legend(fontsize=8)
    ax_tau.set_ylabel("motor torque (N m)")
    ax_tau.set_xlabel("time (s)")
    ax_tau.grid(True, alpha=0.3)

    if wall is not None or np.any(fc != 0):
        ax_4.plot(t, fc[:, 0], label="Fx")
        ax_4.plot(t, fc[:, 1], label="Fy")
        ax_4.plot(t, np.linalg.norm(fc, axis=1), "k--", lw=1, label="|F|")
        ax_4.set_ylabel("force on the wall (N)")
        ax_4.legend(fontsize=8)
    else:
        goal = target if target is not None else rest
        if goal is not None:
            err = np.linalg.norm(ee - np.asarray(goal), axis=1)
            ax_4.semilogy(t, np.maximum(err, 1e-12), color="tab:purple")
            ax_4.set_ylabel("distance to goal (m)")
        else:
            ax_4.plot(t, result.energy().reshape(len(t), -1)[:, member], color="tab:purple")
            ax_4.set_ylabel("energy (J)")
    for name_t, name in getattr(result, "events", []):
        for ax in (ax_q, ax_tau, ax_4):
            ax.axvline(name_t, color="0.6", lw=0.8, ls=":")
        ax_q.annotate(name, (name_t, 1.0), xycoords=("data", "axes fraction"), fontsize=7, color="0.4",
                      rotation=90, va="top", ha="right")
    ax_4.set_xlabel("time (s)")
    ax_4.grid(True, alpha=0.3)
    if title is None:
        kind = result.info.get("type", "passive") if result.info else "passive"
        title = f"{kind}: {result.integrator}, dt = {result.dt:g} s"
    fig.suptitle(title)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    return fig


def plot_spring_maps(k, b, metrics: dict, critical: dict | None = None, path=None, *, fig=None,
                     title: str | None = None):
    """Heat maps of a (k, b) sweep: settling time, overshoot and peak torque.

    Parameters
    ----------
    k : ndarray, shape (Nk,)
        Stiffness values (N/m), increasing.
    b : ndarray, shape (Nb,)
        Damping values (N s/m), increasing.
    metrics : dict
        ``settle_time`` (s), ``overshoot`` (m) and ``peak_torque`` (N m),
        each of shape (Nb, Nk); NaN settling time means "not settled".
    critical : dict, optional
        Critical-damping curves to overlay, ``label -> effective mass (kg)``;
        each draws ``b = 2 sqrt(k m)``.
    path : str or os.PathLike, optional
        Save the figure here.
    fig : matplotlib Figure, optional
    title : str, optional

    Returns
    -------
    fig : matplotlib Figure
    """
    import matplotlib
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure

    k = np.asarray(k, dtype=float)
    b = np.asarray(b, dtype=float)
    if fig is None:
        fig = Figure(figsize=(15, 4.8), layout="constrained")
    else:
        fig.clear()
    panels = (("settle_time", "settling time (s)", "viridis"), ("overshoot", "overshoot (m)", "magma"),
              ("peak_torque", "peak |torque| (N m)", "cividis"))

    def edges(v):
        """Cell edges around the values; gains are >= 0, so the axis never shows a negative one."""
        if len(v) == 1:
            e = np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] != 0 else np.array([0.0, 1.0])
        else:
            mid = 0.5 * (v[1:] + v[:-1])
            e = np.r_[v[0] - (mid[0] - v[0]), mid, v[-1] + (v[-1] - mid[-1])]
        if v[0] >= 0.0:
            e[0] = max(e[0], 0.0)
        return e

    ke, be = edges(k), edges(b)
    kk = np.linspace(max(ke[0], 0.0), ke[-1], 400)
    for i, (key, label, cmap) in enumerate(panels):
        ax = fig.add_subplot(1, 3, i + 1)
        data = np.asarray(metrics[key], dtype=float)
        masked = np.ma.masked_invalid(data)
        norm = None
        if key == "overshoot":
            pos = data[np.isfinite(data) & (data > 0)]
            if pos.size and pos.max() / max(pos.min(), 1e-12) > 100:
                norm = LogNorm(vmin=max(pos.min(), pos.max() * 1e-4), vmax=pos.max())
                masked = np.ma.masked_where(~np.isfinite(data) | (data <= 0), data)
        cm = matplotlib.colormaps[cmap].with_extremes(bad="0.8")
        mesh = ax.pcolormesh(ke, be, masked, cmap=cm, norm=norm, shading="flat")
        cb = fig.colorbar(mesh, ax=ax)
        cb.set_label(label)
        grey = {"settle_time": "grey: not settled", "overshoot": "grey: none; log scale" if norm else None}
        for j, (name, m) in enumerate((critical or {}).items()):
            ax.plot(kk, 2.0 * np.sqrt(kk * m), color="white" if j == 0 else "tab:red", lw=2 if j == 0 else 1.2,
                    ls="-" if j == 0 else "--", label=f"critical damping, {name} (m = {m:.3g} kg)")
        ax.set_xlim(ke[0], ke[-1])
        ax.set_ylim(be[0], be[-1])
        ax.set_xlabel("k (N/m)")
        ax.set_ylabel("b (N s/m)")
        note = grey.get(key) if key != "settle_time" or np.any(~np.isfinite(data)) else None
        ax.set_title(label.split(" (")[0] + (f"  ({note})" if note else ""))
        if i == 0:
            ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    if title:
        fig.suptitle(title)
    if path is not None:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110))
    return fig
