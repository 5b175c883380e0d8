"""Animated replays of a run: a GIF (matplotlib's Pillow writer) and an MP4 (imageio-ffmpeg).

``swarmshape run SCENARIO --animate`` writes ``animation.gif`` beside the
other figures; ``RunResult.animate(path)`` does the same from Python.
``swarmshape export RUN_DIR --mp4`` writes ``replay.mp4`` (:func:`write_mp4`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["animate", "write_mp4", "Replay"]

#: MP4 frames at most (every recorded frame up to this many, evenly spaced beyond).
MP4_MAX_FRAMES = 3000
#: H.264 encodes whole 16-pixel macro blocks: the MP4's figure is a multiple of 16 px on each side.
MACRO_BLOCK = 16


class Replay:
    """A run's recorded frames drawn on one matplotlib figure, frame by frame.

    Shows obstacles, targets, agents (failed ones in red), the virtual
    regions (ellipses or polygon outlines) and moving obstacles.

    Parameters
    ----------
    result
        A :class:`~swarmshape.record.RunResult`.
    frames
        Frames to show at most (evenly spaced over the recording; None: all).
    size
        Figure side [in].
    """

    def __init__(self, result, frames: int | None = 120, size: float = 6.0):
        from .figures import _plt, draw_world

        self.result = result
        fr = result.frames
        pos = fr["positions"]
        if len(pos) == 0:
            raise ValueError("the run recorded no frames to animate")
        count = len(pos) if frames is None else min(frames, len(pos))
        self.idx_ = np.unique(np.linspace(0, len(pos) - 1, count).round().astype(int))
        self.plt_ = _plt()
        self.fig, self.ax_ = self.plt_.subplots(figsize=(size, size))
        draw_world(self.ax_, result)
        self.dots_ = self.ax_.scatter(pos[0, :, 0], pos[0, :, 1], s=8, c="tab:blue")
        self.title_ = self.ax_.set_title("")
        self.dynamic_: list = []

    @property
    def count(self) -> int:
        """Frames the replay shows."""
        return len(self.idx_)

    def draw(self, k: int) -> list:
        """Draw the ``k``-th shown frame; the artists that changed."""
        from matplotlib.patches import Ellipse
        from matplotlib.patches import Polygon as MplPolygon

        result, fr, ax = self.result, self.result.frames, self.ax_
        f = self.idx_[k]
        for art in self.dynamic_:
            art.remove()
        self.dynamic_.clear()
        self.dots_.set_offsets(fr["positions"][f])
        self.dots_.set_color(np.where(fr["alive"][f], "tab:blue", "red"))
        outlines = fr.get("region_outlines")
        for r_i, reg in enumerate(fr["regions"][f]):
            if not np.all(np.isfinite(reg)):
                continue
            if outlines is not None and np.all(np.isfinite(outlines[f, r_i])):
                patch = MplPolygon(outlines[f, r_i], closed=True, fill=False, edgecolor="red", lw=1.2)
            else:
                cx, cy, a, b, th = (float(v) for v in reg)
                patch = Ellipse((cx, cy), 2 * a, 2 * b, angle=np.degrees(th), fill=False, edgecolor="red", lw=1.2)
            self.dynamic_.append(ax.add_patch(patch))
        moving = fr.get("moving_refs")
        if moving is not None and result.moving_shapes:
            for shape, ref in zip(result.moving_shapes, moving[f], strict=False):
                self.dynamic_.append(ax.add_patch(MplPolygon(shape + ref, closed=True, color="red", alpha=0.5)))
        s = result.summary
        self.title_.set_text(f"{s.get('scenario')} · {s.get('strategy')} · t = {fr['t'][f]:.1f} s")
        return [self.dots_, self.title_, *self.dynamic_]

    def close(self) -> None:
        self.plt_.close(self.fig)


def animate(result, path, frames: int = 120, fps: int = 12, dpi: int = 80) -> None:
    """Write an animated GIF of the recorded frames (at most ``frames`` of them)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    replay = Replay(result, frames)
    try:
        anim = FuncAnimation(replay.fig, replay.draw, frames=replay.count, blit=False)
        anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    finally:
        replay.close()


def write_mp4(result, path, *, fps: int = 20, frames: int | None = MP4_MAX_FRAMES, size_px: int = 640) -> int:
    """Write an H.264 MP4 of the recorded frames (imageio-ffmpeg's own ffmpeg); the frames written.

    ``size_px`` (rounded to a multiple of 16) is the video's side.
    """
    import imageio_ffmpeg

    side = max(MACRO_BLOCK, MACRO_BLOCK * round(size_px / MACRO_BLOCK))
    dpi = 100
    replay = Replay(result, frames, size=side / dpi)
    replay.fig.set_dpi(dpi)
    writer = imageio_ffmpeg.write_frames(str(path), (side, side), fps=fps, codec="libx264", pix_fmt_in="rgb24",
                                         macro_block_size=MACRO_BLOCK, output_params=["-movflags", "+faststart"])
    writer.send(None)  # start ffmpeg
    try:
        for k in range(replay.count):
            replay.draw(k)
            replay.fig.canvas.draw()
            rgb = np.asarray(replay.fig.canvas.buffer_rgba())[..., :3]
            writer.send(np.ascontiguousarray(rgb))
    finally:
        writer.close()
        replay.close()
    return replay.count
