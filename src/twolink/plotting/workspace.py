"""Workspace figure: sampled points, exact boundary, base, sample poses."""

from __future__ import annotations

import math

import numpy as np

from .. import workspace as ws
from ..angles import deg_from_rad
from ..workspace.limits import as_limits

__all__ = ["plot_workspace", "limits_label"]


def limits_label(limits) -> str:
    """A one-line description of joint limits in degrees, for titles and legends."""
    if limits is None or limits.free == (True, True):
        return "free rotation"
    parts = []
    for name, span, free in (("q1", limits.q1, limits.free[0]), ("q2", limits.q2, limits.free[1])):
        if free:
            parts.append(f"{name} free")
        else:
            lo, hi = deg_from_rad(span)
            parts.append(f"{name} \u2208 [{lo:g}\u00b0, {hi:g}\u00b0]")
    return ", ".join(parts) + f" ({limits.convention})"


def plot_workspace(arm, limits=None, *, dq1: float = math.radians(1.0), dq2: float = math.radians(1.0),
                   points=None, colour: str | None = None, poses: int = 3, ax=None, title: bool = True):
    """Draw the workspace: the sampled points, the exact boundary, the base and a few poses.

    Parameters
    ----------
    arm : Arm
    limits : JointLimits, optional
        ``None`` is free rotation.
    dq1, dq2 : float
        Sampling steps (rad), as :func:`twolink.workspace.sample`.
    points : array_like, shape (N, 2), optional
        Precomputed points to draw instead of sampling (then ``colour``
        must be None).
    colour : {None, "manipulability"}
        Colour the points by ``|det J|``.
    poses : int
        How many sample arm poses to draw (0 for none), >= 0.
    ax : matplotlib Axes, optional
        Draw into this axes; a new figure is made otherwise.
    title : bool
        Put the exact area and the limits in the title.

    Returns
    -------
    fig : matplotlib Figure
    """
    if colour not in (None, "manipulability"):
        raise ValueError(f"colour must be None or 'manipulability', got {colour!r}")
    if points is not None and colour is not None:
        raise ValueError("colour needs the sampled configurations; pass points=None")
    if isinstance(poses, bool) or not isinstance(poses, int) or poses < 0:
        raise ValueError(f"poses must be an integer >= 0, got {poses!r}")
    import matplotlib.pyplot as plt

    lim = limits
    bnd = ws.boundary(arm, lim)
    values = None
    if points is None:
        if colour == "manipulability":
            points, values = ws.manipulability_map(arm, lim, dq1, dq2)
        else:
            points = ws.sample(arm, lim, dq1, dq2)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    (x0, x1), (y0, y1) = _view(arm, bnd, points)
    if ax is None:
        # size the figure to the data's aspect ratio so the equal-aspect axes fill it
        width = 7.5 if values is not None else 6.8
        height = float(np.clip(6.0 * (y1 - y0) / (x1 - x0) + 1.3, 3.6, 8.0))
        fig, ax = plt.subplots(figsize=(width, height))
        # fixed margins (in inches, so they hold for every height): no layout engine to run at save time
        fig.subplots_adjust(left=0.75 / width, right=1.0 - (0.15 if values is None else 0.05) / width,
                            bottom=0.55 / height, top=1.0 - (0.55 if title else 0.15) / height)
    else:
        fig = ax.figure

    # marker size so that the cloud reads as a filled area without blotting the boundary
    size = float(np.clip(2.0e4 / max(len(points), 1), 0.3, 8.0))
    if values is None:
        ax.scatter(points[:, 0], points[:, 1], s=size, color="#7aa6d6", linewidths=0, alpha=0.8,
                   rasterized=len(points) > 5000, label=f"sampled points ({len(points)})", zorder=1)
    else:
        sc = ax.scatter(points[:, 0], points[:, 1], s=size, c=values, cmap="viridis", linewidths=0,
                        vmin=0.0, vmax=arm.l1 * arm.l2, rasterized=len(points) > 5000,
                        label=f"sampled points ({len(points)})", zorder=1)
        fig.colorbar(sc, ax=ax, shrink=0.8, label=r"manipulability $|\det J|$ (m$^2$/rad$^2$)")
    for i, loop in enumerate(bnd.loops):
        ax.plot(loop[:, 0], loop[:, 1], color="#b2182b", lw=1.6, zorder=3,
                label="exact boundary" if i == 0 else None)
    if poses:
        _draw_poses(ax, arm, lim, poses)
    ax.plot(*arm.base, marker="^", ms=11, color="k", zorder=6, ls="none", label="base")

    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, lw=0.4, alpha=0.5)
    # matplotlib's loc="best" tests every sample point against every place it tries: 4 s of a 10 s
    # `twolink workspace --out` for 1.3e5 points. The same choice made on a subsample costs nothing.
    leg = ax.legend(loc=_emptiest_corner(points, bnd.loops, (x0, x1), (y0, y1)), fontsize=8, framealpha=0.85)
    for handle in getattr(leg, "legend_handles", getattr(leg, "legendHandles", [])):
        if hasattr(handle, "set_sizes"):   # the point cloud's marker, made visible in the legend
            handle.set_sizes([20.0])
    if title:
        ax.set_title(f"Workspace, exact area {bnd.area:.4f} m\u00b2\n"
                     f"l1 = {arm.l1:g} m, l2 = {arm.l2:g} m; {limits_label(lim)}", fontsize=10)
    return fig


# Where a legend may go, in matplotlib's order of preference, and the part of the axes it covers
# (x0, x1, y0, y1 as fractions; a legend of four short lines takes about a third by a quarter).
_LEGEND_PLACES = (("upper right", (0.62, 1.0, 0.72, 1.0)), ("upper left", (0.0, 0.38, 0.72, 1.0)),
                  ("lower left", (0.0, 0.38, 0.0, 0.28)), ("lower right", (0.62, 1.0, 0.0, 0.28)),
                  ("center left", (0.0, 0.38, 0.36, 0.64)), ("center right", (0.62, 1.0, 0.36, 0.64)),
                  ("lower center", (0.31, 0.69, 0.0, 0.28)), ("upper center", (0.31, 0.69, 0.72, 1.0)))


def _emptiest_corner(points, loops, xlim, ylim, most: int = 4000) -> str:
    """The legend place covering the fewest sample points and boundary vertices (a subsample of them)."""
    pts = [np.asarray(points, dtype=float)[:: max(1, len(points) // most)]]
    pts += [np.asarray(loop, dtype=float)[:: max(1, len(loop) // 200)] for loop in loops]
    xy = np.concatenate([p.reshape(-1, 2) for p in pts], axis=0)
    u = (xy[:, 0] - xlim[0]) / (xlim[1] - xlim[0])
    v = (xy[:, 1] - ylim[0]) / (ylim[1] - ylim[0])
    counts = [np.count_nonzero((u >= a) & (u <= b) & (v >= c) & (v <= d)) for _name, (a, b, c, d) in _LEGEND_PLACES]
    return _LEGEND_PLACES[int(np.argmin(counts))][0]


def _draw_poses(ax, arm, limits, n):
    """A few arm poses spread over the joint box, drawn as links and joints."""
    lim = as_limits(limits)
    (a1, b1), (a2, b2) = lim.box()
    f1, f2 = lim.free
    # spread over the box: q1 evenly, q2 by a golden-ratio sequence (no two poses alike)
    k = np.arange(n) + 0.5
    fr1 = 0.1 + 0.8 * k / n
    fr2 = 0.1 + 0.8 * np.mod(k * 0.618034 + 0.35, 1.0)
    u = np.stack([a1 + fr1 * (b1 - a1), a2 + fr2 * (b2 - a2)], axis=-1)
    if f2 and not lim.absolute:
        u[:, 1] = np.linspace(0.6, 2.2, n) if n > 1 else 1.2  # readable elbow bends
    q = lim.relative_from_native(u)
    pts = arm.joint_positions(q)
    for k, p in enumerate(pts):
        ax.plot(p[:, 0], p[:, 1], color="0.25", lw=2.2, alpha=0.75, solid_capstyle="round", zorder=4,
                label="sample poses" if k == 0 else None)
        ax.plot(p[1:, 0], p[1:, 1], ls="none", marker="o", ms=4.5, mfc="white", mec="0.25", zorder=5)


def _view(arm, bnd, points):
    """Axis limits that show the workspace, the base and a margin."""
    xs = [arm.base[0]]
    ys = [arm.base[1]]
    if bnd.arcs:
        xs += list(bnd.bounds[0])
        ys += list(bnd.bounds[1])
    if len(points):
        xs += [points[:, 0].min(), points[:, 0].max()]
        ys += [points[:, 1].min(), points[:, 1].max()]
    pad = 0.08 * (arm.l1 + arm.l2)
    return (min(xs) - pad, max(xs) + pad), (min(ys) - pad, max(ys) + pad)
