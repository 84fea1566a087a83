"""What the lab shows and saves: the frame on its surface, screenshots, the history figure.

:class:`Renderer` draws the current scene's :class:`~.scenes.base.Frame`
(:func:`~.draw.draw_frame`), the readouts (in whichever corner hides less of
the scene's fixed content), the messages, the panel and the help overlay;
it saves the picture as PNG and the last 10 s as a matplotlib figure.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..output import atomic_write


class Renderer:
    """Draws and saves the lab's pictures.

    Parameters
    ----------
    lab : Lab
        The lab whose window, scene, settings, panel and messages it shows.
    save_dir : str or Path
        Where :meth:`screenshot` and :meth:`figure` save without a path.
    """

    def __init__(self, lab, save_dir):
        from .draw import BackgroundLayer

        self.lab = lab
        self.save_dir = Path(save_dir)
        self.background = BackgroundLayer()   # grid, workspace points and boundary, wall: redrawn on change only
        self._shot_count = 0
        self._fig_count = 0

    def render(self) -> None:
        """Draw the current scene and the HUD onto the surface."""
        from .draw import draw_frame
        from .hud import draw_alert, draw_bottom, draw_help, draw_readouts

        lab = self.lab
        pg, win = lab.pygame, lab.window
        surface, view, fonts = win.surface, win.view, win.fonts
        meter = lab.runner.meter
        snap = lab.scene.snapshot()
        draw_frame(surface, view, snap, lab.settings, fonts.small, background=self.background)
        joints = snap.arm.joint_positions(snap.q)
        along = np.concatenate([joints[:-1] + f * (joints[1:] - joints[:-1]) for f in (0.25, 0.5, 0.75)])
        avoid = list(view.screen_from_world(np.concatenate([joints, along])))
        if snap.cursor is not None:
            avoid.append(view.screen_from_world(snap.cursor))
        origin = self._readout_origin(snap)
        draw_readouts(surface, origin, fonts, snap, meter.fps, meter.real_time_factor, avoid)
        status = lab.kernels.status    # shown for as long as it lasts
        t = lab.script_time
        view_rect = pg.Rect(win.view_rect)
        messages = lab.ctx.messages + ([(t, status)] if status else [])
        draw_bottom(surface, view_rect, fonts, snap.instruction, messages, t)
        if snap.alert:
            draw_alert(surface, view_rect, fonts, snap.alert)
        lab.panel.draw(surface, pg.Rect(win.panel_rect), fonts, lab.settings, lab.settings.scene, lab.paused)
        if lab.help:
            draw_help(surface, pg.Rect(0, 0, *win.size), fonts)

    def _readout_origin(self, snap):
        """Top-left or bottom-left corner for the readouts, whichever hides less of the scene's fixed content."""
        from .hud import readout_size

        lab = self.lab
        win, meter = lab.window, lab.runner.meter
        fonts = win.fonts
        vx, vy, vw, vh = win.view_rect
        w, h = readout_size(fonts, snap, meter.fps, meter.real_time_factor)
        top = (vx + 12, vy + 12)
        bottom = (vx + 12, vy + vh - h - 12 - 2 * fonts.normal.get_linesize() - 20)
        if bottom[1] <= top[1] + h:
            return top
        pts = [np.asarray(line, float)[::4] for line in (snap.boundary or [])]
        if snap.points is not None and len(snap.points):
            pts.append(np.asarray(snap.points, float)[:: max(1, len(snap.points) // 400)])
        for p in (snap.wall or ()) + ((snap.rest,) if snap.rest is not None else ()):
            pts.append(np.asarray(p, float)[None, :])
        if not pts:
            return top
        px = win.view.screen_from_world(np.concatenate(pts, axis=0))

        def covered(o):
            return int(np.count_nonzero((px[:, 0] >= o[0]) & (px[:, 0] <= o[0] + w)
                                        & (px[:, 1] >= o[1]) & (px[:, 1] <= o[1] + h)))

        return bottom if covered(bottom) < covered(top) else top

    # ------------------------------------------------------------ files
    def _next_path(self, stem: str, ext: str, count: int) -> Path:
        self.save_dir.mkdir(parents=True, exist_ok=True)
        while True:
            count += 1
            path = self.save_dir / f"twolink-{stem}-{count:03d}.{ext}"
            if not path.exists():
                return path

    def screenshot(self, path=None) -> Path:
        """Draw the current frame and save it as PNG (see :meth:`twolink.app.app.Lab.screenshot`)."""
        if path is None:
            path = self._next_path(self.lab.scene.name, "png", self._shot_count)
            self._shot_count += 1
        path = Path(path)
        if path.suffix.lower() != ".png":
            raise ValueError(f"a screenshot is a PNG file: its name must end in .png, got {str(path)!r}")
        self.render()
        atomic_write(path, self._save_png)
        return path

    def _save_png(self, path) -> None:
        pg = self.lab.pygame
        try:
            pg.image.save(self.lab.window.surface, str(path))
        except pg.error as exc:   # pygame reports a full disk or a vanished folder this way
            raise OSError(f"cannot save the image: {exc}") from None

    def figure(self, path=None) -> Path:
        """Save a matplotlib figure of the last 10 s of the current scene."""
        from .figure import save_history_figure

        scene = self.lab.scene
        if path is None:
            path = self._next_path(scene.name + "-history", "png", self._fig_count)
            self._fig_count += 1
        save_history_figure(scene.history_arrays(), path, title=f"twolink lab: {scene.name}"
                            + (f" ({scene.mode})" if scene.mode else ""))
        return Path(path)

    def image_array(self):
        """The surface's pixels as an (H, W, 3) uint8 array (drawn first)."""
        self.render()
        return np.transpose(self.lab.pygame.surfarray.array3d(self.lab.window.surface), (1, 0, 2))
