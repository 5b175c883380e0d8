"""Thesis-style static figures: trajectories (Figs. 3.11–3.14, 4.9) and metrics over time.

matplotlib is imported inside the functions, so importing swarmshape never
pulls it in.
"""

from __future__ import annotations

import numpy as np

__all__ = ["trajectory_figure", "metrics_figure", "draw_world", "draw_occupancy"]


def _plt():
    import matplotlib

    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg", "ps", "cairo"):
        matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def draw_occupancy(ax, occupancy: dict) -> None:
    """The shared map under the world: cells believed occupied (orange), seen free (pale), unknown (blank)."""
    from matplotlib.colors import ListedColormap

    occ, seen = occupancy["occupied"], occupancy["seen"]
    x0, y0 = (float(v) for v in occupancy["origin"])
    c = float(occupancy["cell"])
    ny, nx = occ.shape
    img = np.where(occ, 2, np.where(seen, 1, 0))
    cmap = ListedColormap([(1, 1, 1, 0), (0.85, 0.92, 1.0, 1.0), (1.0, 0.6, 0.2, 1.0)])
    ax.imshow(img, origin="lower", extent=(x0, x0 + nx * c, y0, y0 + ny * c), cmap=cmap, vmin=0, vmax=2,
              interpolation="nearest", zorder=0)


def draw_world(ax, result) -> None:
    """Obstacles (black), arena walls (magenta), targets (green crosses) and the shared map if any."""
    from matplotlib.patches import Polygon as MplPolygon

    sc = result.scenario
    if getattr(result, "occupancy", None) is not None:
        draw_occupancy(ax, result.occupancy)
    for poly in result.world_polygons or []:
        ax.add_patch(MplPolygon(poly, closed=True, facecolor="0.25", edgecolor="black", lw=1.0))
    if sc is not None:
        w, h = sc.arena.width, sc.arena.height
        if sc.arena.walls:
            ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], color="magenta", lw=2.0)
        tg = np.asarray(sc.targets)
        ax.plot(tg[:, 0], tg[:, 1], "x", color="green", ms=12, mew=3, label="target")
        ax.set_xlim(-0.02 * w, 1.02 * w)
        ax.set_ylim(-0.02 * h, 1.02 * h)
        unit = sc.units
        ax.set_xlabel(f"x [{unit}]")
        ax.set_ylabel(f"y [{unit}]")
    ax.set_aspect("equal")


def _stations(n_frames: int, k: int) -> np.ndarray:
    if n_frames <= 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.linspace(0, n_frames - 1, min(k, n_frames)).round().astype(int))


def _draw_station(ax, result, f: int, k: int, colour) -> None:
    """Frame ``f`` as station ``k + 1``: agents (by group), failed ones, regions, leaders, moving obstacles."""
    from matplotlib.patches import Ellipse
    from matplotlib.patches import Polygon as MplPolygon

    fr = result.frames
    alive = fr["alive"][f]
    p = fr["positions"][f]
    groups = fr.get("group")
    if groups is not None and np.max(groups[f], initial=0) > 0:
        ax.scatter(p[alive, 0], p[alive, 1], c=groups[f][alive], cmap="tab10", marker="*", s=40, zorder=3)
    else:
        ax.plot(p[alive, 0], p[alive, 1], "*", color=colour, ms=6, zorder=3)
    if np.any(~alive):
        ax.plot(p[~alive, 0], p[~alive, 1], "s", color="red", ms=4, zorder=3)
    c = p[alive].mean(axis=0) if np.any(alive) else p.mean(axis=0)
    ax.annotate(str(k + 1), c, xytext=(6, 6), textcoords="offset points", fontsize=11, weight="bold")
    outlines = fr.get("region_outlines")
    for r_i, reg in enumerate(fr["regions"][f]):
        if not np.all(np.isfinite(reg)):
            continue
        if outlines is not None and np.all(np.isfinite(outlines[f, r_i])):
            ax.add_patch(MplPolygon(outlines[f, r_i], closed=True, fill=False, edgecolor="red", lw=1.2))
            continue
        cx, cy, a, b, th = (float(v) for v in reg)
        ax.add_patch(Ellipse((cx, cy), 2 * a, 2 * b, angle=np.degrees(th), fill=False, edgecolor="red", lw=1.2))
    leaders = fr.get("leaders")
    if leaders is not None:
        ld = leaders[f][leaders[f] >= 0]
        if len(ld):
            ax.plot(p[ld, 0], p[ld, 1], "o", mfc="none", mec="magenta", ms=9, mew=1.5)
    moving = fr.get("moving_refs")
    if moving is not None and result.moving_shapes:
        for shape, ref in zip(result.moving_shapes, moving[f], strict=False):
            ax.add_patch(MplPolygon(shape + ref, closed=True, facecolor="none", edgecolor="red", lw=1.0))
            ax.annotate(str(k + 1), ref, color="red", fontsize=8, ha="center", va="center")


def trajectory_figure(result, stations: int = 5, trails: bool = True, ax=None):
    """Trajectory figure: start crosses, agents at numbered stations, regions, target.

    Parameters
    ----------
    result
        A :class:`~swarmshape.record.RunResult`.
    stations
        Number of instants at which agents (and regions) are drawn.
    trails
        Draw each agent's path as a thin line.
    """
    plt = _plt()
    fr = result.frames
    pos = fr["positions"]
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 7))
    else:
        fig = ax.figure
    draw_world(ax, result)
    if len(pos) == 0:
        return fig
    if trails and pos.shape[1] <= 2000:
        ax.plot(pos[:, :, 0], pos[:, :, 1], color="tab:blue", lw=0.4, alpha=0.35)
    ax.plot(pos[0, :, 0], pos[0, :, 1], "x", color="blue", ms=5, label="start")
    idx = _stations(len(pos), stations)
    cmap = plt.get_cmap("viridis")
    for k, f in enumerate(idx):
        _draw_station(ax, result, f, k, cmap(k / max(1, len(idx) - 1)))
    s = result.summary
    ax.set_title(
        f"{s.get('scenario')} · {s.get('strategy')} · N={s.get('agents')} · seed {s.get('seed')}"
        f" · {'success' if s.get('success') else 'no success'}"
        + (f" at t={s['mission_time']:.1f}s" if s.get("mission_time") else "")
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    return fig


_METRIC_PANELS = (
    ("reached_fraction", "reached fraction"),
    ("cohesion_index", "cohesion index CI"),
    ("structural_density_6_25", "structural density"),
    ("formation_error_7_1", "formation error (7.1)"),
    ("min_agent_distance", "min agent distance"),
    ("soi", "obstacle-sensing index (4.49)"),
    ("formation_error_4_22", "formation error (4.22)"),
    ("region_area", "region area"),
    ("region_a", "region semi-axes"),
)


def metrics_figure(result, columns=None):
    """Metric-over-time panels from the timeseries (region panels only when present)."""
    plt = _plt()
    ts = result.timeseries
    panels = []
    for col, label in _METRIC_PANELS if columns is None else [(c, c) for c in columns]:
        if col in ts and ts[col].notna().any():
            panels.append((col, label))
    ncol = 2
    nrow = max(1, int(np.ceil(len(panels) / ncol)))
    fig, axes = plt.subplots(nrow, ncol, figsize=(10, 2.4 * nrow), sharex=True, squeeze=False)
    for ax, (col, label) in zip(axes.ravel(), panels, strict=False):
        ax.plot(ts["t"], ts[col], lw=1.2)
        if col == "region_a" and "region_b" in ts:
            ax.plot(ts["t"], ts["region_b"], lw=1.2)
            ax.legend(["a (major)", "b (minor)"], fontsize=8)
        if col == "structural_density_6_25":
            for other in ("structural_density_4_50", "structural_density_5_13"):
                if other in ts:
                    ax.plot(ts["t"], ts[other], lw=0.8, alpha=0.7)
            ax.legend(["Eq. 6.25", "Eq. 4.50", "Eq. 5.13"], fontsize=7)
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.ravel()[len(panels):]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.tight_layout()
    return fig


def region_figure(result, ax=None):
    """Region area and semi-axes over time (Figs. 4.13, 6.8, 6.10, 6.12).

    A run with sub-swarms (``group<id>_area`` columns, strategy
    ``split_merge``) draws one line per group, its id in the legend, and the
    total area of all regions in black.
    """
    import re

    plt = _plt()
    ts = result.timeseries
    if ax is None:
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    else:
        fig, axes = ax.figure, [ax, ax.twinx()]
    gids = sorted({int(m.group(1)) for c in ts.columns if (m := re.fullmatch(r"group(\d+)_area", c))})
    if gids:
        axes[0].plot(ts["t"], ts["region_area"], lw=1.6, color="black", label="all regions")
        for gid in gids:
            line = axes[0].plot(ts["t"], ts[f"group{gid}_area"], lw=1.2, label=f"group {gid}")[0]
            col = line.get_color()
            axes[1].plot(ts["t"], ts[f"group{gid}_a"], lw=1.2, color=col, label=f"a, group {gid}")
            axes[1].plot(ts["t"], ts[f"group{gid}_b"], lw=1.0, ls="--", color=col)
        axes[0].legend(fontsize=7, ncol=2)
        axes[1].set_ylabel("semi-axes (a solid, b dashed)")
    else:
        axes[0].plot(ts["t"], ts["region_area"], lw=1.4, color="tab:red")
        axes[1].plot(ts["t"], ts["region_a"], lw=1.2, label="a (major)")
        axes[1].plot(ts["t"], ts["region_b"], lw=1.2, label="b (minor)")
        axes[1].set_ylabel("semi-axis")
        axes[1].legend(fontsize=8)
    axes[0].set_ylabel("area")
    axes[0].grid(alpha=0.3)
    axes[1].set_xlabel("t [s]")
    axes[1].grid(alpha=0.3)
    axes[0].set_title(f"{result.summary.get('scenario')}: virtual region over time")
    fig.tight_layout()
    return fig


def formation_figure(result, ax=None):
    """Standardised formation error (Eq. 4.22) with the obstacle-sensing index (Fig. 4.12b)."""
    plt = _plt()
    ts = result.timeseries
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.5))
    else:
        fig = ax.figure
    fe = ts["formation_error_4_22"].to_numpy(float)
    peak = np.nanmax(fe) if np.any(np.isfinite(fe)) else 1.0
    ax.plot(ts["t"], fe / (peak if peak > 0 else 1.0), lw=1.4, label="formation error (4.22) / max")
    ax.plot(ts["t"], ts["soi"], lw=1.0, alpha=0.8, label="obstacle-sensing index (4.49)")
    ax.set_xlabel("t [s]")
    ax.set_ylim(-0.02, 1.05)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"{result.summary.get('scenario')}: formation error and sensed obstacles")
    fig.tight_layout()
    return fig
