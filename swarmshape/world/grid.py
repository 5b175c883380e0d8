"""Uniform-grid index of static segments for radius queries.

Each cell stores every segment whose bounding box comes within ``reach`` of
the cell, deduplicated at build time, so a query is one cell lookup per point
followed by an exact distance filter. Query cost grows with the segments near
the points, not with all segments of the world.
"""

from __future__ import annotations

import numpy as np

from ..accel import PARALLEL_MIN, have_numba, njit, njit_parallel, prange
from ..arrays import rows as take_rows
from ..resources import grid_shape
from .geometry import point_segment_distance

__all__ = ["SegmentGrid", "cell_lists", "expand_csr"]


def expand_csr(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Expand per-row ``(start, count)`` spans into flat (row, position) arrays.

    Returns ``rows`` (the index of the row each element came from) and
    ``positions`` (``starts[row] + k`` for ``k < counts[row]``), both of length
    ``counts.sum()``.
    """
    counts = np.asarray(counts, dtype=np.int64)
    total = int(counts.sum())
    rows = np.repeat(np.arange(len(counts)), counts)
    if total == 0:
        return rows, np.zeros(0, dtype=np.int64)
    offsets = np.cumsum(counts) - counts
    within = np.arange(total) - np.repeat(offsets, counts)
    return rows, np.repeat(np.asarray(starts, dtype=np.int64), counts) + within


def cell_lists(segments: np.ndarray, reach: float, origin: np.ndarray, cell: float, nx: int,
               ny: int) -> tuple[np.ndarray, np.ndarray]:
    """Each cell's segments: ``(counts, flat)``, cell ``i * ny + j`` holding ``flat[starts:starts + counts]``.

    A segment is listed in every cell its bounding box grown by ``reach``
    touches (clipped to the grid), in increasing segment order within a
    cell. Vectorised: one entry per (segment, cell) pair, sorted by cell.
    """
    if len(segments) == 0:
        return np.zeros(nx * ny, dtype=np.int64), np.zeros(0, dtype=np.int64)
    top = np.array([nx - 1, ny - 1])
    lo = np.clip(np.floor((segments.min(axis=1) - reach - origin) / cell).astype(np.int64), 0, top)
    hi = np.clip(np.floor((segments.max(axis=1) + reach - origin) / cell).astype(np.int64), 0, top)
    wide = hi[:, 0] - lo[:, 0] + 1
    tall = hi[:, 1] - lo[:, 1] + 1
    per = wide * tall
    seg = np.repeat(np.arange(len(segments)), per)
    k = np.arange(int(per.sum())) - np.repeat(np.cumsum(per) - per, per)  # the entry's place in its box
    i = lo[seg, 0] + k // tall[seg]
    j = lo[seg, 1] + k % tall[seg]
    key = i * ny + j
    order = np.argsort(key, kind="stable")  # segments stay in increasing order within a cell
    return np.bincount(key, minlength=nx * ny).astype(np.int64), seg[order].astype(np.int64)


class SegmentGrid:
    """Cell lists of segments for queries of radius up to ``reach``.

    Parameters
    ----------
    segments
        ``(S, 2, 2)`` segment end points.
    reach
        Largest query radius supported by a single cell lookup.
    bounds
        ``(xmin, ymin, xmax, ymax)`` of the region queried; points outside it
        fall back to the border cells, which still hold every segment within
        ``reach`` of them as long as they stay within ``reach`` of the bounds.
    cell
        Cell size; defaults to ``reach``.
    """

    def __init__(self, segments: np.ndarray, reach: float, bounds, cell: float | None = None):
        self.segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        self.reach = float(reach)
        self.cell = float(cell if cell is not None else reach)
        xmin, ymin, xmax, ymax = bounds
        pad = self.reach
        self.origin = np.array([xmin - pad, ymin - pad])
        self.shape = grid_shape(xmax - xmin, ymax - ymin, pad, self.cell)
        nx, ny = self.shape
        self._max_ij = np.array([nx - 1, ny - 1], dtype=np.int64)
        self.counts, self.flat = cell_lists(self.segments, self.reach, self.origin, self.cell, nx, ny)
        self.starts = np.cumsum(self.counts) - self.counts
        self.lo = self.segments.min(axis=1) if len(self.segments) else np.zeros((0, 2))
        self.hi = self.segments.max(axis=1) if len(self.segments) else np.zeros((0, 2))
        self._boxes: dict[float, tuple[np.ndarray, ...]] = {}
        self._ends = np.ascontiguousarray(self.segments.reshape(-1, 4))  # (ax, ay, bx, by) rows
        # the boxes' columns (xmin, ymin, xmax, ymax), which the compiled queries grow by their radius
        self._box_columns = tuple(np.ascontiguousarray(c) for c in (self.lo[:, 0], self.lo[:, 1], self.hi[:, 0],
                                                                     self.hi[:, 1]))

    def grown_boxes(self, radius: float) -> tuple[np.ndarray, ...]:
        """Segment bounding boxes grown by ``radius``: ``(xmin, ymin, xmax, ymax)``, cached."""
        cached = self._boxes.get(radius)
        if cached is None:
            cached = (
                self.lo[:, 0] - radius, self.lo[:, 1] - radius,
                self.hi[:, 0] + radius, self.hi[:, 1] + radius,
            )
            if len(self._boxes) > 8:
                self._boxes.clear()
            self._boxes[radius] = cached
        return cached

    def cells_of(self, points: np.ndarray) -> np.ndarray:
        """Flat cell index of each point ``(N,)``."""
        ij = ((points - self.origin) * (1.0 / self.cell)).astype(np.int64)
        np.clip(ij, 0, self._max_ij, out=ij)
        return ij[:, 0] * self.shape[1] + ij[:, 1]

    def candidates(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """All (point, segment) pairs that may lie within ``reach`` (unfiltered)."""
        cells = self.cells_of(points)
        rows, pos = expand_csr(self.starts[cells], self.counts[cells])
        return rows, self.flat[pos]

    def loop_args(self, points: np.ndarray, radius: float, exact: bool, first_only: bool = False) -> tuple:
        """The arguments of :func:`grid_query_loops` (and its compiled twin) for this query."""
        return (
            np.ascontiguousarray(points), float(self.origin[0]), float(self.origin[1]), 1.0 / self.cell,
            int(self._max_ij[0]), int(self._max_ij[1]), int(self.shape[1]), self.starts, self.counts,
            self.flat, *self._box_columns, self._ends, float(radius), bool(exact), bool(first_only),
        )

    def query(self, points: np.ndarray, radius: float, exact: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Pairs ``(point_index, segment_index)`` with distance ``<= radius``.

        With ``exact=False`` the pairs are those whose segment bounding box,
        grown by ``radius``, holds the point: a superset of the exact pairs that
        is cheaper to find (enough for ray casting, whose hits are range-checked
        anyway). Pairs come grouped by point index in increasing order.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if len(self.segments) == 0 or len(points) == 0:
            empty = np.zeros(0, dtype=np.int64)
            return empty, empty
        if radius > self.reach + 1e-12:
            # longer than a cell lookup covers: test every segment (correct, slow);
            # World sizes its grids so that its own queries never come here
            rows = np.repeat(np.arange(len(points)), len(self.segments))
            segs = np.tile(np.arange(len(self.segments)), len(points))
        elif have_numba():
            # the same pairs in the same order, in one compiled pass (threaded for many points)
            if len(points) >= PARALLEL_MIN:
                return _query_blocks.parallel(*self.loop_args(points, radius, exact))
            return _query_compiled(*self.loop_args(points, radius, exact))
        else:
            rows, segs = self.candidates(points)
        px = points[rows, 0]
        py = points[rows, 1]
        lo = self.grown_boxes(radius)
        keep = (px >= lo[0][segs]) & (px <= lo[2][segs]) & (py >= lo[1][segs]) & (py <= lo[3][segs])
        rows, segs = rows[keep], segs[keep]
        if not exact:
            return rows, segs
        seg = take_rows(self.segments, segs)
        d = point_segment_distance(take_rows(points, rows), seg[:, 0], seg[:, 1])
        keep = d <= radius
        return rows[keep], segs[keep]


    def near_any(self, points: np.ndarray, radius: float) -> np.ndarray:
        """``(N,)`` bool: some segment lies within ``radius`` of each point (:meth:`query`'s exact rule).

        Compiled, each point stops at its first segment within ``radius``.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.zeros(len(points), dtype=bool)
        if len(self.segments) == 0 or len(points) == 0:
            return out
        if have_numba() and radius <= self.reach + 1e-12:
            args = self.loop_args(points, radius, True, first_only=True)
            rows, _ = (_query_blocks.parallel if len(points) >= PARALLEL_MIN else _query_compiled)(*args)
        else:
            rows, _ = self.query(points, radius, exact=True)
        out[rows] = True
        return out


def grid_query_loops(points, ox, oy, inv_cell, max_i, max_j, ny, starts, counts, flat,
                     xmin, ymin, xmax, ymax, ends, radius, exact, first_only):
    """:meth:`SegmentGrid.query` for queries within ``reach`` as loops (compiled with numba when installed).

    Per point (in order), the segments of its cell (in cell order) whose
    bounding box (``xmin``..``ymax``) grown by ``radius`` holds it; with ``exact`` also within ``radius`` by
    the arithmetic of :func:`~swarmshape.world.geometry.point_segment_distance`.
    Returns ``(rows, segs)``, the same pairs in the same order as the numpy path;
    with ``first_only`` only each point's first pair.
    """
    n = points.shape[0]
    cell = np.empty(n, dtype=np.int64)
    total = 0
    for k in range(n):
        i = int((points[k, 0] - ox) * inv_cell)
        j = int((points[k, 1] - oy) * inv_cell)
        i = min(max(i, 0), max_i)
        j = min(max(j, 0), max_j)
        cell[k] = i * ny + j
        total += counts[cell[k]]
    rows = np.empty(total, dtype=np.int64)
    segs = np.empty(total, dtype=np.int64)
    m = 0
    for k in range(n):
        px = points[k, 0]
        py = points[k, 1]
        c = cell[k]
        for q in range(starts[c], starts[c] + counts[c]):
            s = flat[q]
            if not (px >= xmin[s] - radius and px <= xmax[s] + radius and py >= ymin[s] - radius
                    and py <= ymax[s] + radius):
                continue
            if exact:
                ax = ends[s, 0]
                ay = ends[s, 1]
                abx = ends[s, 2] - ax
                aby = ends[s, 3] - ay
                apx = px - ax
                apy = py - ay
                denom = abx * abx + aby * aby
                t = (apx * abx + apy * aby) / (denom if denom > 0 else 1.0)
                t = min(max(t, 0.0), 1.0)
                dx = px - (ax + t * abx)
                dy = py - (ay + t * aby)
                if not np.sqrt(dx * dx + dy * dy) <= radius:
                    continue
            rows[m] = k
            segs[m] = s
            m += 1
            if first_only:
                break
    return rows[:m], segs[:m]


_query_compiled = njit(grid_query_loops)


def grid_query_blocks(points, ox, oy, inv_cell, max_i, max_j, ny, starts, counts, flat,
                      xmin, ymin, xmax, ymax, ends, radius, exact, first_only):
    """:func:`grid_query_loops` with the points shared among threads: the same pairs in the same order.

    Each point's pairs are counted first, then written from the point's
    offset, so that no two threads write the same place.
    """
    n = points.shape[0]
    found = np.zeros(n + 1, dtype=np.int64)
    rows = np.empty(0, dtype=np.int64)
    segs = np.empty(0, dtype=np.int64)
    for write in range(2):
        for k in prange(n):
            px = points[k, 0]
            py = points[k, 1]
            i = min(max(int((px - ox) * inv_cell), 0), max_i)
            j = min(max(int((py - oy) * inv_cell), 0), max_j)
            c = i * ny + j
            m = 0
            for q in range(starts[c], starts[c] + counts[c]):
                s = flat[q]
                if not (px >= xmin[s] - radius and px <= xmax[s] + radius and py >= ymin[s] - radius
                    and py <= ymax[s] + radius):
                    continue
                if exact:
                    ax = ends[s, 0]
                    ay = ends[s, 1]
                    abx = ends[s, 2] - ax
                    aby = ends[s, 3] - ay
                    apx = px - ax
                    apy = py - ay
                    denom = abx * abx + aby * aby
                    t = (apx * abx + apy * aby) / (denom if denom > 0 else 1.0)
                    t = min(max(t, 0.0), 1.0)
                    dx = px - (ax + t * abx)
                    dy = py - (ay + t * aby)
                    if not np.sqrt(dx * dx + dy * dy) <= radius:
                        continue
                if write:
                    rows[found[k] + m] = k
                    segs[found[k] + m] = s
                m += 1
                if first_only:
                    break
            if not write:
                found[k + 1] = m
        if not write:
            for k in range(n):
                found[k + 1] += found[k]
            rows = np.empty(found[n], dtype=np.int64)
            segs = np.empty(found[n], dtype=np.int64)
    return rows, segs


_query_blocks = njit_parallel(grid_query_blocks)
