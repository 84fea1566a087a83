"""Animations of simulation results with matplotlib, for notebooks and web pages.

:func:`animate` draws a run frame by frame as a
:class:`matplotlib.animation.FuncAnimation` and wraps it in an
:class:`Animation`. Its HTML form (:meth:`Animation.to_jshtml`, matplotlib's
JavaScript player) carries every frame as an embedded image with play, step
and speed controls, so it plays in a notebook, and on a static web page, with
no server behind it. :meth:`twolink.sim.Result.animate`, and a ``Result``
left as the last line of a notebook cell, hand off to it.

Frames are sampled in simulated time, so the animation plays back in real
time; a run longer than ``max_frames / fps`` seconds is shown faster, and the
caption says by how much.
"""

from __future__ import annotations

import re

import numpy as np

from .sim import batch_member

__all__ = ["Animation", "animate", "frame_times"]

_STYLESHEET = re.compile(r"<link[^>]*font-awesome[^>]*>\s*", re.S)
_ICON = re.compile(r'<i class="fa fa-([a-z-]+( fa-flip-horizontal)?)"></i>')
_ICONS = {"minus": "&minus;", "fast-backward": "&#x21E4;", "step-backward": "&lsaquo;", "play": "&#x25B6;",
          "play fa-flip-horizontal": "&#x25C0;", "pause": "&#x275A;&#x275A;", "step-forward": "&rsaquo;",
          "fast-forward": "&#x21E5;", "plus": "+"}


def frame_times(t, fps: float, max_frames: int):
    """The sample indices an animation shows, and its playback speed.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Sample times of the run (s).
    fps : float
        Frames per simulated second, > 0.
    max_frames : int
        Upper bound on the number of frames, >= 2.

    Returns
    -------
    idx : ndarray of int, shape (F,)
        Index into ``t`` of each frame's sample (the first sample at or after the frame's time).
    speed : float
        Playback speed relative to real time (1 or more).
    """
    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    if not (isinstance(max_frames, (int, np.integer)) and max_frames >= 2):
        raise ValueError(f"max_frames must be an integer >= 2, got {max_frames!r}")
    t = np.asarray(t, dtype=float)
    duration = float(t[-1] - t[0])
    n = int(duration * fps) + 1
    speed = 1.0
    if n > max_frames:
        speed = n / max_frames
        n = int(max_frames)
    times = t[0] + np.linspace(0.0, duration, max(n, 1))
    idx = np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)
    return idx, speed


class Animation:
    """A run drawn as a matplotlib animation; shows itself as HTML in a notebook.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
    frames : int
        Number of frames.
    speed : float
        Playback speed relative to real time (1 or more).
    fps : float
        Frames per second of the playback.
    """

    def __init__(self, figure, draw, frames: int, speed: float, fps: float):
        self.figure = figure
        self._draw = draw
        self.frames = frames
        self.speed = speed
        self.fps = fps
        self._animation = None
        self._html = None

    def draw_frame(self, i: int):
        """Draw frame ``i`` (0 <= i < frames) into :attr:`figure`; returns the artists it changed."""
        if not 0 <= i < self.frames:
            raise ValueError(f"frame must be in [0, {self.frames - 1}], got {i}")
        return self._draw(i)

    @property
    def animation(self):
        """The :class:`matplotlib.animation.FuncAnimation`, made when first asked for."""
        if self._animation is None:
            from matplotlib.animation import FuncAnimation

            self._animation = FuncAnimation(self.figure, self._draw, frames=self.frames, interval=1000.0 / self.fps,
                                            blit=True, repeat=False)
        return self._animation

    def to_jshtml(self) -> str:
        """The animation as one self-contained HTML fragment (frames embedded as PNG, JavaScript controls).

        matplotlib's player draws its buttons with an icon font from a CDN; here the stylesheet link is
        dropped and the icons are plain characters, so the player works offline and fetches nothing.
        """
        if self._html is None:
            html = self.animation.to_jshtml(fps=self.fps, default_mode="once")
            html = _STYLESHEET.sub("", html)
            self._html = _ICON.sub(lambda m: _ICONS.get(m.group(1), m.group(1)), html)
        return self._html

    def _repr_html_(self) -> str:
        return self.to_jshtml()

    def save(self, path, **kwargs) -> None:
        """Write the animation to a file with :meth:`matplotlib.animation.Animation.save` (GIF, HTML, MP4...)."""
        self.animation.save(path, fps=self.fps, **kwargs)


def animate(result, *, fps: float = 20.0, max_frames: int = 60, member: int = 0, target=None, wall=None,
            rest=None, trail: bool = True, size: float = 4.0, dpi: int = 80, title: str | None = None) -> Animation:
    """Animate a run: the arm, its tip's trail, and the goal, rest point or wall of its controller.

    Parameters
    ----------
    result : Result
        A run from :func:`twolink.simulate`.
    fps : float
        Frames per simulated second, > 0.
    max_frames : int
        Upper bound on the number of frames (longer runs play faster), >= 2.
        Each frame is one embedded image in the HTML, so this bounds its size.
    member : int
        Batch member to draw for a batched run.
    target, rest : (float, float), optional
        Goal and spring rest point to mark (m); default from the controller's
        description in ``result.info``, where it has one.
    wall : ((x1, y1), (x2, y2)), optional
        Wall segment to draw (m); default from ``result.info``.
    trail : bool
        Draw the end effector's path so far.
    size : float
        Figure width and height (inches).
    dpi : int
        Resolution of the frames.
    title : str, optional
        Figure title; default the controller's type.

    Returns
    -------
    Animation
        Shown as an animation when it is the last value of a notebook cell.
    """
    from matplotlib.figure import Figure

    info = result.info or {}
    target = info.get("target") if target is None else target
    rest = info.get("rest") if rest is None else rest
    wall = info.get("wall") if wall is None else wall
    arm = result.arm
    t = result.t
    q = batch_member(result.q, member)
    ee = batch_member(result.ee, member)
    fc = batch_member(result.f_contact, member)
    idx, speed = frame_times(t, fps, max_frames)
    pts = arm.joint_positions(q[idx])

    fig = Figure(figsize=(size, size), dpi=dpi)
    fig.subplots_adjust(left=0.12, right=0.97, bottom=0.08, top=0.92)
    # The figure keeps matplotlib's base canvas, whose draw is a no-op: saving the frames then draws each
    # one once (through Agg) instead of twice.
    ax = fig.add_subplot()
    base = np.asarray(arm.base, dtype=float)
    ang = np.linspace(0.0, 2.0 * np.pi, 241)
    for r in arm.reach:
        if r > 0:
            ax.plot(base[0] + r * np.cos(ang), base[1] + r * np.sin(ang), color="0.85", lw=1, zorder=0)
    marks = [base + arm.reach[1] * np.array([[-1.0, -1.0], [1.0, 1.0]])]
    if wall is not None:
        w = np.asarray(wall, dtype=float)
        ax.plot(w[:, 0], w[:, 1], color="tab:brown", lw=4, solid_capstyle="butt", zorder=1)
        marks.append(w)
    if target is not None:
        ax.plot(*np.asarray(target, dtype=float), "x", color="tab:red", ms=10, mew=2, zorder=5)
        marks.append(np.asarray(target, dtype=float).reshape(1, 2))
    if rest is not None:
        ax.plot(*np.asarray(rest, dtype=float), "o", mfc="none", mec="tab:green", ms=10, mew=2, zorder=5)
        marks.append(np.asarray(rest, dtype=float).reshape(1, 2))
    lo = np.min([m.min(axis=0) for m in marks], axis=0) - 0.1
    hi = np.max([m.max(axis=0) for m in marks], axis=0) + 0.1
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.plot(*base, "ks", ms=7, zorder=4)
    ax.grid(True, alpha=0.3)
    ax.locator_params(nbins=4)   # few tick labels: text is most of the cost of a frame
    ax.tick_params(labelsize=8)
    ax.set_title((title if title is not None else str(info.get("type", "passive"))) + "   (x, y in m)", fontsize=9)
    (path_line,) = ax.plot([], [], color="tab:blue", lw=1.2, zorder=2)
    (links,) = ax.plot([], [], "-o", color="0.2", lw=3, ms=5, zorder=3)
    (force,) = ax.plot([], [], color="tab:green", lw=2.5, zorder=4)
    caption = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
    fmax = float(np.max(np.linalg.norm(fc, axis=-1), initial=0.0))
    span = float(np.max(hi - lo))

    def draw(f):
        i = idx[f]
        p = pts[f]
        links.set_data(p[:, 0], p[:, 1])
        if trail:
            step = max(1, i // 400)
            path = np.concatenate([ee[: i + 1: step], ee[i: i + 1]])
            path_line.set_data(path[:, 0], path[:, 1])
        if fmax > 0 and np.linalg.norm(fc[i]) > 1e-9:
            # The force on the wall as a segment from the tip, 15 % of the view at its peak.
            end = p[-1] + fc[i] / fmax * 0.15 * span
            force.set_data([p[-1, 0], end[0]], [p[-1, 1], end[1]])
        else:
            force.set_data([], [])
        caption.set_text(f"t = {t[i] - t[0]:.2f} s" + (f"  (x{speed:.1f})" if speed > 1.0 else ""))
        return links, path_line, force, caption

    return Animation(fig, draw, len(idx), speed, float(fps))
