"""Animated replay of a run (GIF), drawn with matplotlib's Pillow writer.

``swarmshape run SCENARIO --animate`` writes ``animation.gif`` beside the
other figures; ``RunResult.animate(path)`` does the same from Python.
"""

from __future__ import annotations

import numpy as np

__all__ = ["animate"]


def animate(result, path, frames: int = 120, fps: int = 12, dpi: int = 80) -> None:
    """Write an animated GIF of the recorded frames (at most ``frames`` of them).

    Shows obstacles, targets, agents (failed ones in red), the virtual regions
    (ellipses or polygon outlines) and moving obstacles at each frame.
    """
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.patches import Ellipse
    from matplotlib.patches import Polygon as MplPolygon

    from .figures import _plt, draw_world

    plt = _plt()
    fr = result.frames
    pos = fr["positions"]
    if len(pos) == 0:
        raise ValueError("the run recorded no frames to animate")
    idx = np.unique(np.linspace(0, len(pos) - 1, min(frames, len(pos))).round().astype(int))
    fig, ax = plt.subplots(figsize=(6, 6))
    draw_world(ax, result)
    dots = ax.scatter(pos[0, :, 0], pos[0, :, 1], s=8, c="tab:blue")
    title = ax.set_title("")
    dynamic: list = []
    moving = fr.get("moving_refs")
    outlines = fr.get("region_outlines")

    def draw(k):
        f = idx[k]
        for art in dynamic:
            art.remove()
        dynamic.clear()
        alive = fr["alive"][f]
        dots.set_offsets(pos[f])
        dots.set_color(np.where(alive, "tab:blue", "red"))
        for r_i, reg in enumerate(fr["regions"][f]):
            if not np.all(np.isfinite(reg)):
                continue
            if outlines is not None and np.all(np.isfinite(outlines[f, r_i])):
                patch = MplPolygon(outlines[f, r_i], closed=True, fill=False, edgecolor="red", lw=1.2)
            else:
                cx, cy, a, b, th = (float(v) for v in reg)
                patch = Ellipse((cx, cy), 2 * a, 2 * b, angle=np.degrees(th), fill=False, edgecolor="red", lw=1.2)
            dynamic.append(ax.add_patch(patch))
        if moving is not None and result.moving_shapes:
            for shape, ref in zip(result.moving_shapes, moving[f], strict=False):
                dynamic.append(ax.add_patch(MplPolygon(shape + ref, closed=True, color="red", alpha=0.5)))
        title.set_text(f"{result.summary.get('scenario')} · {result.summary.get('strategy')} · t = {fr['t'][f]:.1f} s")
        return [dots, title, *dynamic]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
