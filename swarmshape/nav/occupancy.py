"""A shared occupancy grid built from the swarm's pooled range readings (pure array functions).

Every agent's rays update one log-odds grid (Thrun, Burgard & Fox,
*Probabilistic Robotics*, Ch. 9): each cell a ray crosses before its
reading is evidence of free space, the cell of a reading that is an
obstacle (not another agent, within the sensing thresholds) is evidence of
occupancy. A cell is updated at most once per scan however many rays cross
it, so a thousand agents looking at one wall do not make it a thousand
times more certain than one agent would.

Cells whose evidence has flipped between free and occupied saw something
move; their occupied evidence fades with a half-life (:func:`occupied`),
so the trail a moving obstacle leaves where nobody looks again clears
itself, while walls seen only ever occupied are remembered.

The grid's cell count is bounded (:func:`grid_for`): a larger arena gets
coarser cells, never more memory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..accel import PARALLEL_MIN, have_numba, njit_parallel, prange

__all__ = ["GridSpec", "grid_for", "ray_cells", "update_log_odds", "occupied", "MAX_MAP_CELLS"]

#: Largest number of cells a map holds (about 10 bytes each: 20 MB); larger arenas get coarser cells.
MAX_MAP_CELLS = 2**21


@dataclass(frozen=True)
class GridSpec:
    """A regular grid over the arena: ``shape = (ny, nx)`` cells of side ``cell`` from ``origin``."""

    origin: tuple[float, float]
    cell: float
    shape: tuple[int, int]

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    def index(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Row, column and inside-the-grid mask of ``(P, 2)`` world points."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ix = np.floor((p[:, 0] - self.origin[0]) / self.cell)
        iy = np.floor((p[:, 1] - self.origin[1]) / self.cell)
        ny, nx = self.shape
        inside = np.isfinite(ix) & np.isfinite(iy) & (ix >= 0) & (ix < nx) & (iy >= 0) & (iy < ny)
        return np.where(inside, iy, 0).astype(np.int64), np.where(inside, ix, 0).astype(np.int64), inside

    def flat(self, points: np.ndarray) -> np.ndarray:
        """Flat indices of the cells holding the points that lie inside the grid."""
        iy, ix, inside = self.index(points)
        return (iy * self.shape[1] + ix)[inside]

    def clamped(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of each point, points outside moved to the nearest border cell."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        ny, nx = self.shape
        ix = np.clip(np.floor((p[:, 0] - self.origin[0]) / self.cell), 0, nx - 1)
        iy = np.clip(np.floor((p[:, 1] - self.origin[1]) / self.cell), 0, ny - 1)
        return np.nan_to_num(iy).astype(np.int64), np.nan_to_num(ix).astype(np.int64)

    def centres(self, iy: np.ndarray, ix: np.ndarray) -> np.ndarray:
        """World coordinates ``(P, 2)`` of cell centres."""
        return np.stack([self.origin[0] + (ix + 0.5) * self.cell, self.origin[1] + (iy + 0.5) * self.cell], axis=1)


def grid_for(bounds, cell: float, max_cells: int = MAX_MAP_CELLS) -> GridSpec:
    """The grid covering ``bounds = (xmin, ymin, xmax, ymax)`` with cells of ``cell``, coarsened to ``max_cells``."""
    x0, y0, x1, y1 = (float(v) for v in bounds)
    w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    c = max(float(cell), math.sqrt(w * h / max_cells))
    while math.ceil(w / c) * math.ceil(h / c) > max_cells:
        c *= 1.01
    return GridSpec((x0, y0), c, (max(1, math.ceil(h / c)), max(1, math.ceil(w / c))))


def ray_cells(spec: GridSpec, origins: np.ndarray, angles: np.ndarray, ranges: np.ndarray, obstacle: np.ndarray,
              range_min: float, range_max: float, trace: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The cells the rays saw free and occupied in one scan, each listed once.

    Parameters
    ----------
    spec
        The grid.
    origins
        ``(N, 2)`` ray origins (the agents' positions).
    angles
        ``(N, m)`` world-frame ray angles [rad].
    ranges
        ``(N, m)`` readings [length units]; ``inf`` where nothing was hit.
    obstacle
        ``(N, m)`` bool: the reading is an obstacle (not another agent, within the thresholds).
    range_min, range_max
        The sensor's limits: a reading under ``range_min`` tells nothing (the
        ray is skipped); a ray with no reading was free out to ``range_max``.
    trace
        ``(N,)`` bool: the agents whose rays free the cells they cross
        (default all); every agent's hits are marked.

    Returns
    -------
    free, occupied
        Sorted unique flat indices; a cell both crossed and hit counts as
        occupied (the samples, half a cell apart, reach into the hit's cell).
        A crossed cell next to a cell hit in the same scan
        (:func:`clear_surface`) is not counted free: a ray grazing a wall
        crosses the wall's own cells on their open side before its hit.
    """
    r = np.asarray(ranges, dtype=float).ravel()
    ang = np.asarray(angles, dtype=float).ravel()
    m = np.asarray(ranges).shape[1] if np.ndim(ranges) == 2 else 1
    o = np.repeat(np.asarray(origins, dtype=float).reshape(-1, 2), m, axis=0)
    informative = ~(r < range_min) & np.isfinite(ang)
    length = np.where(np.isfinite(r), np.minimum(r, range_max), range_max)
    traced = informative if trace is None else informative & np.repeat(np.asarray(trace, dtype=bool), m)
    free_to = np.where(traced, length, -1.0)
    step = 0.5 * spec.cell  # half a cell: no cell a ray crosses is skipped along its axis
    t = np.arange(max(1, math.ceil(range_max / step))) * step
    ny, nx = spec.shape
    # cell coordinates of every sample, (rays, samples), one multiply-add each
    inv = 1.0 / spec.cell
    tk = t.astype(np.float32)
    rows = np.flatnonzero(traced)
    bx = ((o[rows, 0] - spec.origin[0]) * inv).astype(np.float32)
    by = ((o[rows, 1] - spec.origin[1]) * inv).astype(np.float32)
    dx = (np.cos(ang[rows]) * inv).astype(np.float32)
    dy = (np.sin(ang[rows]) * inv).astype(np.float32)
    free = np.zeros(spec.size, dtype=bool)
    if have_numba():
        run = _free_compiled.parallel if len(rows) * len(t) >= PARALLEL_MIN else _free_compiled
        run(bx, by, dx, dy, tk, t, np.ascontiguousarray(free_to[rows]), int(nx), int(ny), free)
    else:
        fx = bx[:, None] + tk * dx[:, None]
        fy = by[:, None] + tk * dy[:, None]
        keep = (t[None, :] < free_to[rows, None]) & (fx >= 0) & (fx < nx) & (fy >= 0) & (fy < ny)
        free[fy[keep].astype(np.int64) * nx + fx[keep].astype(np.int64)] = True
    hit = informative & np.asarray(obstacle, dtype=bool).ravel() & np.isfinite(r) & (r <= range_max)
    occ_flat = spec.flat(o[hit] + r[hit, None] * np.stack([np.cos(ang[hit]), np.sin(ang[hit])], axis=1))
    clear_surface(free, spec, occ_flat)
    occ = np.zeros(spec.size, dtype=bool)
    occ[occ_flat] = True
    return np.flatnonzero(free), np.flatnonzero(occ)


#: Cells (Chebyshev distance) round a scan's hit cells that its rays do not count as free. A wall
#: seen by many rays is hit along its length each scan; one cell covers the wall cells a grazing ray
#: clips beside those hits, which otherwise flip between free and occupied and fade as if they moved.
SURFACE_CELLS = 1


def clear_surface(free: np.ndarray, spec: GridSpec, cells: np.ndarray, reach: int = SURFACE_CELLS) -> None:
    """Set ``free`` (flat, in place) False at every cell within ``reach`` cells (8-neighbourhood) of the flat ``cells``.

    One vector pass per offset, no sort: a 10,000-agent scan costs a few milliseconds.
    """
    cells = np.asarray(cells, dtype=np.int64)
    free[cells] = False
    if reach <= 0 or len(cells) == 0:
        return
    ny, nx = spec.shape
    iy, ix = np.divmod(cells, nx)
    for oy in range(-reach, reach + 1):
        y = iy + oy
        row_ok = (y >= 0) & (y < ny)
        for ox in range(-reach, reach + 1):
            if oy == 0 and ox == 0:
                continue
            x = ix + ox
            inside = row_ok & (x >= 0) & (x < nx)
            free[(y * nx + x)[inside]] = False


def free_cells_loops(bx, by, dx, dy, tk, t, free_to, nx, ny, free):
    """Mark ``free`` (flat, in place) at every sample of every ray short of its ``free_to`` (a prange loop).

    The samples' cell coordinates are ``b + t_k d`` in float32, as
    :func:`ray_cells` computes them; a ray stops at its first sample past
    its length. Every write sets ``True``, so the marks do not depend on the
    thread count.
    """
    for r in prange(bx.shape[0]):
        for s in range(tk.shape[0]):
            if not t[s] < free_to[r]:
                break
            fx = bx[r] + tk[s] * dx[r]
            fy = by[r] + tk[s] * dy[r]
            if fx >= 0 and fx < nx and fy >= 0 and fy < ny:
                free[int(fy) * nx + int(fx)] = True


_free_compiled = njit_parallel(free_cells_loops)


def update_log_odds(log_odds: np.ndarray, seen: np.ndarray, dynamic: np.ndarray, last_hit: np.ndarray,
                    free: np.ndarray, occ: np.ndarray, t: float, *, l_free: float, l_occ: float,
                    l_min: float, l_max: float) -> None:
    """Add one scan's evidence to the grid in place (the inverse sensor model of *Probabilistic Robotics*, Eq. 9.7).

    ``free`` cells gain ``l_free`` (< 0), ``occ`` cells ``l_occ`` (> 0), both
    clamped to ``[l_min, l_max]`` so a cell can always change its mind. A
    cell seen free after it was occupied, or hit after it was seen free, is
    marked ``dynamic`` (something moved there); ``last_hit`` keeps each
    cell's latest occupied reading [s].
    """
    lo = log_odds.reshape(-1)
    dyn = dynamic.reshape(-1)
    dyn[free[lo[free] > 0.0]] = True
    dyn[occ[lo[occ] < 0.0]] = True
    lo[free] = np.clip(lo[free] + l_free, l_min, l_max)
    lo[occ] = np.clip(lo[occ] + l_occ, l_min, l_max)
    seen.reshape(-1)[free] = True
    seen.reshape(-1)[occ] = True
    last_hit.reshape(-1)[occ] = t


def occupied(log_odds: np.ndarray, dynamic: np.ndarray, last_hit: np.ndarray, t: float, fade: float,
             threshold: float = 0.0) -> np.ndarray:
    """Cells believed occupied at time ``t``: log-odds above ``threshold`` after fading.

    A dynamic cell's occupied evidence halves every ``fade`` seconds since
    its last hit; other cells keep theirs.
    """
    occ = log_odds > threshold
    if fade > 0:
        # only dynamic cells with occupied evidence fade: the others keep their log-odds
        fading = np.flatnonzero((np.asarray(dynamic) & (np.asarray(log_odds) > 0)).reshape(-1))
        if len(fading):
            lo = log_odds.reshape(-1)[fading]
            factor = np.exp2(-np.maximum(t - last_hit.reshape(-1)[fading], 0.0) / fade)
            occ.reshape(-1)[fading] = lo * factor > threshold
    return occ
