"""Animated GIFs of simulation results, drawn with Pillow.

Frames are sampled in simulated time at ``fps`` frames per second and play
back in real time (a run longer than ``max_frames / fps`` seconds is shown
faster, and the caption says so). Drawing is supersampled for smooth lines.
"""

from __future__ import annotations

import numpy as np

__all__ = ["save_gif", "render_frames"]

_SS = 2  # supersampling factor


def _bounds(arm, extra):
    base = np.asarray(arm.base)
    r = arm.reach[1] * 1.08
    lo, hi = base - r, base + r
    for p in extra:
        p = np.asarray(p, dtype=float).reshape(-1, 2)
        lo = np.minimum(lo, p.min(axis=0) - 0.05)
        hi = np.maximum(hi, p.max(axis=0) + 0.05)
    return lo, hi


def render_frames(result, *, fps: float = 25.0, size: int = 480, max_frames: int = 250, member: int = 0,
                  target=None, wall=None, rest=None, trail: bool = True):
    """The frames of an animation as Pillow images.

    Parameters
    ----------
    result : Result
    fps : float
        Frames per simulated second, > 0.
    size : int
        Image width and height (px).
    max_frames : int
        Upper bound on the number of frames; longer runs are sped up.
    member : int
        Batch member to draw.
    target, rest : (float, float), optional
        Points to mark (m).
    wall : ((x1, y1), (x2, y2)), optional
        Wall segment (m).
    trail : bool
        Draw the end effector's path so far.

    Returns
    -------
    frames : list of PIL.Image.Image
    speed : float
        Playback speed relative to real time (1 or more).
    """
    from PIL import Image, ImageDraw

    from .plotting.sim import batch_member

    if not fps > 0:
        raise ValueError(f"fps must be > 0, got {fps!r}")
    arm = result.arm
    t = result.t
    q = batch_member(result.q, member)
    ee = batch_member(result.ee, member)
    fc = batch_member(result.f_contact, member)
    duration = float(t[-1] - t[0])
    n = int(duration * fps) + 1
    speed = 1.0
    if n > max_frames:
        speed = n / max_frames
        n = max_frames
    times = t[0] + np.linspace(0.0, duration, n)
    idx = np.clip(np.searchsorted(t, times - 1e-12), 0, len(t) - 1)
    pts = arm.joint_positions(q[idx])
    extras = [p for p in (target, rest) if p is not None]
    if wall is not None:
        extras.append(np.asarray(wall, dtype=float))
    lo, hi = _bounds(arm, extras)
    span = float(np.max(hi - lo))
    centre = 0.5 * (lo + hi)
    W = size * _SS
    scale = W / span

    def px(p):
        p = np.asarray(p, dtype=float)
        x = (p[..., 0] - centre[0]) * scale + W / 2
        y = W / 2 - (p[..., 1] - centre[1]) * scale  # world y-up -> image y-down
        return np.stack([x, y], axis=-1)

    base_px = px(np.asarray(arm.base))
    rr = arm.reach[1] * scale
    frames = []
    ee_px = px(ee)
    fmax = float(np.max(np.linalg.norm(fc, axis=1), initial=0.0))
    for f, (i, p) in enumerate(zip(idx, pts)):
        img = Image.new("RGB", (W, W), (250, 250, 250))
        d = ImageDraw.Draw(img)
        d.ellipse([base_px[0] - rr, base_px[1] - rr, base_px[0] + rr, base_px[1] + rr], outline=(215, 215, 215),
                  width=_SS)
        if wall is not None:
            a, b = px(np.asarray(wall, dtype=float))
            d.line([tuple(a), tuple(b)], fill=(140, 90, 50), width=6 * _SS)
        if rest is not None:
            c = px(rest)
            r = 7 * _SS
            d.ellipse([c[0] - r, c[1] - r, c[0] + r, c[1] + r], outline=(40, 150, 60), width=2 * _SS)
        if target is not None:
            c = px(target)
            r = 7 * _SS
            d.line([c[0] - r, c[1] - r, c[0] + r, c[1] + r], fill=(210, 40, 40), width=2 * _SS)
            d.line([c[0] - r, c[1] + r, c[0] + r, c[1] - r], fill=(210, 40, 40), width=2 * _SS)
        if trail and i > 0:
            step = max(1, i // 400)
            path = [tuple(v) for v in ee_px[: i + 1: step]] + [tuple(ee_px[i])]
            d.line(path, fill=(60, 120, 220), width=2 * _SS)
        joints = px(p)
        d.line([tuple(v) for v in joints], fill=(40, 40, 40), width=7 * _SS, joint="curve")
        for v, r in zip(joints, (8, 6, 5)):
            d.ellipse([v[0] - r * _SS, v[1] - r * _SS, v[0] + r * _SS, v[1] + r * _SS], fill=(90, 90, 90))
        if fmax > 0 and np.linalg.norm(fc[i]) > 1e-9:
            # Force on the wall as an arrow from the tip, scaled to 15 % of the view at its peak.
            tip = joints[-1]
            vec = fc[i] / fmax * 0.15 * span * scale
            end = tip + np.array([vec[0], -vec[1]])
            d.line([tuple(tip), tuple(end)], fill=(30, 160, 60), width=3 * _SS)
            d.ellipse([end[0] - 4 * _SS, end[1] - 4 * _SS, end[0] + 4 * _SS, end[1] + 4 * _SS], fill=(200, 40, 40))
        caption = f"t = {times[f] - t[0]:5.2f} s" + (f"  (x{speed:.1f})" if speed > 1.0 else "")
        d.text((10 * _SS, 8 * _SS), caption, fill=(20, 20, 20), font_size=14 * _SS)
        frames.append(img.reduce(_SS))
    return frames, speed


def save_gif(result, path, *, fps: float = 25.0, size: int = 480, max_frames: int = 250, member: int = 0,
             target=None, wall=None, rest=None, trail: bool = True) -> int:
    """Write an animated GIF of a run; returns the number of frames.

    Parameters are those of :func:`render_frames`; ``path`` is the output file.
    """
    from PIL import Image

    frames, _ = render_frames(result, fps=fps, size=size, max_frames=max_frames, member=member, target=target,
                              wall=wall, rest=rest, trail=trail)
    # One shared palette (from the last frame, which has the whole trail) keeps the encoding fast and stable.
    palette = frames[-1].quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    frames = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    from .output import atomic_write

    # format= : a GIF whatever the file's name says (PIL would pick the format from the extension)
    atomic_write(path, lambda tmp: frames[0].save(tmp, format="GIF", save_all=True, append_images=frames[1:],
                                                  duration=int(round(1000.0 / fps)), loop=0))
    return len(frames)
