"""Routes over an occupancy grid: clearance, a navigation function by fast marching, and its descent.

The navigation function ``T`` solves the eikonal equation ``|∇T| = 1/F``
(Sethian's fast marching, scikit-fmm) from the goal outward; ``T(x)`` is the
cost of the cheapest route from ``x`` to the goal and descending it never
meets a local minimum, so it serves every agent and region at once. The
speed ``F`` encodes the map:

* cells closer than ``hard`` to an occupied cell are impassable (the
  distance transform of the occupied cells, scipy.ndimage);
* between ``hard`` and ``soft`` the speed rises linearly from
  :data:`MIN_SPEED_FRACTION` to 1, so routes keep to the middle of a passage;
* unknown cells are passable at ``1 / unknown_cost`` of the speed: an
  optimistic planner in an unknown world.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable

import numpy as np

from ..accel import PARALLEL_MIN, backend, njit, njit_parallel, prange
from .occupancy import GridSpec

__all__ = ["clearance", "coarsen", "navigation_speed", "navigation_field", "join_cells", "descend", "farthest_visible",
           "segment_clear", "segment_cost",
           "MIN_SPEED_FRACTION", "PASSAGE_SPEED", "ROOM_SQUEEZE"]

#: Speed at the ``hard`` clearance as a fraction of the open-space speed (> 0: the eikonal speed must be positive).
MIN_SPEED_FRACTION = 0.2
#: Speed where a passage lets a region through with an easy squeeze (:func:`navigation_speed`'s
#: ``room``): a tenth off at most, so that such a passage stays cheaper than a way round over unknown
#: cells at ``unknown_cost`` twice the price, and near-ties still break toward room.
PASSAGE_SPEED = 0.9
#: An easy squeeze: the region's ellipse at most this squared times as long as wide (aspect 4), i.e. a
#: passage half as wide as the region's radius. Narrower ones ask a long file of a large swarm.
ROOM_SQUEEZE = 2.0
#: The 8-connected neighbourhood of a cell (row, column offsets).
NEIGHBOURS = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)], dtype=np.int64)


def clearance(occupied: np.ndarray, cell: float, walls: bool = True, reach: float | None = None) -> np.ndarray:
    """Distance [length units] from each cell centre to the nearest occupied cell (or the arena edge).

    Parameters
    ----------
    occupied
        ``(ny, nx)`` bool grid.
    cell
        Cell side [length units].
    walls
        The arena edge counts as occupied (a ring of cells just outside the grid).
    reach
        Distances beyond ``reach`` [length units] read ``inf`` (a route's
        speed stops growing at its ``soft`` clearance, so nothing farther is
        needed); None: exact everywhere. With few occupied cells and numba
        installed, the capped distances are stamped round each occupied cell
        (:func:`stamped_clearance_loops`) instead of transforming the whole
        grid; both give the same numbers.
    """
    from scipy import ndimage  # imported on use: importing swarmshape stays light

    occ = np.asarray(occupied, dtype=bool)
    r = None if reach is None else int(math.floor(reach / cell))  # the reach in whole cells
    if r is not None:
        cells = np.flatnonzero(occ.reshape(-1))
        if backend("auto") == "numba" and len(cells) * (2 * r + 1) ** 2 <= STAMP_WORK_PER_CELL * occ.size:
            return _stamped_compiled(cells, occ.shape[0], occ.shape[1], r, bool(walls), float(cell))
    if walls:
        occ = np.pad(occ, 1, constant_values=True)
    if not occ.any():
        return np.full(np.asarray(occupied).shape, np.inf)
    d = ndimage.distance_transform_edt(~occ) * cell
    d = d[1:-1, 1:-1] if walls else d
    if r is not None:
        d[d > r * cell] = np.inf
    return d


#: Stamping discs round the occupied cells is used while it touches at most this many cells per grid cell. On
#: this project's machine scipy's whole-grid transform costs as much as about 48 stamped cells per grid cell
#: (844² and 300² grids, reaches of 14 and 6 cells); 32 keeps a margin below that.
STAMP_WORK_PER_CELL = 32


def stamped_clearance_loops(cells, ny, nx, r, walls, cell):
    """:func:`clearance` capped at ``r`` cells: ``sqrt(d²) · cell`` where ``d² <= r²``, else inf, ``(ny, nx)``.

    ``d²`` is the least squared distance in cells to an occupied cell
    (``cells``, flat indices) or, with ``walls``, to the ring just outside
    the grid (``k²`` for a cell ``k`` cells from it). Each ``d²`` is an
    exact integer and the square root is IEEE's, so the distance is the
    same number as scipy's exact transform gives.
    """
    d2 = np.full((ny, nx), np.inf)
    if walls:
        for y in range(ny):
            ky = min(y + 1, ny - y)
            near = ky <= r
            for x in range(nx):
                if not near and r <= x < nx - r:
                    continue  # far from every edge
                k = min(ky, x + 1, nx - x)
                if k <= r:
                    d2[y, x] = k * k
    for c in cells:
        cy = c // nx
        cx = c - cy * nx
        for oy in range(max(-r, -cy), min(r, ny - 1 - cy) + 1):
            rest = r * r - oy * oy
            y = cy + oy
            for ox in range(max(-r, -cx), min(r, nx - 1 - cx) + 1):
                q = ox * ox
                if q <= rest and q + oy * oy < d2[y, cx + ox]:
                    d2[y, cx + ox] = q + oy * oy
    for y in range(ny):
        for x in range(nx):
            if d2[y, x] != np.inf:
                d2[y, x] = np.sqrt(d2[y, x]) * cell
    return d2


_stamped_compiled = njit(stamped_clearance_loops)


def coarsen(spec: GridSpec, factor: int) -> GridSpec:
    """The grid with cells ``factor`` times larger over the same origin."""
    ny, nx = spec.shape
    return GridSpec(spec.origin, spec.cell * factor, (math.ceil(ny / factor), math.ceil(nx / factor)))


def _padded(a: np.ndarray, factor: int, fill) -> np.ndarray:
    """``a`` padded with ``fill`` at its far edges to whole ``factor × factor`` blocks (``a`` itself if it fits)."""
    ny, nx = a.shape
    py, px = (-ny) % factor, (-nx) % factor
    if py == 0 and px == 0:
        return a
    out = np.full((ny + py, nx + px), fill, dtype=a.dtype)
    out[:ny, :nx] = a
    return out


def _block_reduce(p: np.ndarray, factor: int, ufunc) -> np.ndarray:
    """``ufunc`` over ``factor × factor`` blocks of ``p`` (whole blocks), as strided slices: rows, then columns."""
    rows = functools.reduce(ufunc, (p[k::factor] for k in range(factor)))
    return functools.reduce(ufunc, (rows[:, k::factor] for k in range(factor)))


def block_min(a: np.ndarray, factor: int) -> np.ndarray:
    """Minimum over ``factor × factor`` blocks (padding counts as 0: the edge is a wall)."""
    if factor == 1:
        return a
    return _block_reduce(_padded(a, factor, 0.0), factor, np.minimum)


def block_mean(a: np.ndarray, factor: int) -> np.ndarray:
    """Mean over ``factor × factor`` blocks (padding counts as 0).

    Summed in float32: exact for 0/1 grids (the map's seen cells), whatever the order.
    """
    if factor == 1:
        return a.astype(float)
    return _block_reduce(_padded(a.astype(np.float32), factor, 0.0), factor, np.add) / float(factor * factor)


def navigation_speed(clear: np.ndarray, known: np.ndarray, hard: float, soft: float,
                     unknown_cost: float, room: float | None = None) -> np.ndarray:
    """The eikonal speed ``F`` of each cell; 0 where the cell is impassable (clearance under ``hard``).

    Parameters
    ----------
    clear
        Clearance of each cell [length units] (:func:`clearance`).
    known
        Bool, cells the map has evidence for; the others cost ``unknown_cost`` times more.
    hard, soft
        Clearances below which a cell is impassable, and above which it is open [length units].
    unknown_cost
        Cost factor of unknown cells (>= 1).
    room
        Where larger than ``soft``: the radius of the region that follows the route [length units].
        The speed then reaches :data:`PASSAGE_SPEED` at ``squeeze = max(soft, room /
        ROOM_SQUEEZE)``, the half-width at which the region squeezed into an ellipse of its area is
        :data:`ROOM_SQUEEZE` ² times as long as wide, and 1 at ``room``: a passage that asks a long
        thin file of the region costs as the middle of a passage does, one it passes with an easy
        squeeze a tenth more at most, so such a passage stays cheaper than a way round over unknown
        cells.
    """
    roomy = room is not None and room > soft
    squeeze = max(soft, room / ROOM_SQUEEZE) if roomy else soft
    top = PASSAGE_SPEED if roomy else 1.0
    speed = MIN_SPEED_FRACTION + (top - MIN_SPEED_FRACTION) * np.clip((clear - hard) / max(squeeze - hard, 1e-9), 0.0, 1.0)
    if roomy:
        speed = speed + (1.0 - PASSAGE_SPEED) * np.clip((clear - squeeze) / (room - squeeze), 0.0, 1.0)
    speed = np.where(known, speed, speed / unknown_cost)
    return np.where(clear >= hard, speed, 0.0)


def navigation_field(spec: GridSpec, speed: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Travel cost ``T`` from every cell to the nearest goal (fast marching); ``inf`` where unreachable.

    The goals are discs of 1.5 cells, passable whatever the map says (a
    goal is where the mission wants the swarm, sensed obstacles or not).
    """
    import skfmm

    ny, nx = spec.shape
    ys = spec.origin[1] + (np.arange(ny) + 0.5) * spec.cell
    xs = spec.origin[0] + (np.arange(nx) + 0.5) * spec.cell
    g = np.asarray(goals, dtype=float).reshape(-1, 2)
    phi = np.full(spec.shape, np.inf)
    for gx, gy in g:  # a handful of goals
        phi = np.minimum(phi, np.hypot(xs[None, :] - gx, ys[:, None] - gy))
    phi -= 1.5 * spec.cell
    source = phi < 0
    if not source.any():  # every goal outside the grid: aim at the nearest cells
        iy, ix = spec.clamped(g)
        source[iy, ix] = True
        phi[iy, ix] = -1.0
    sp = np.where(source, np.maximum(speed, 1.0), speed)
    blocked = sp <= 0
    if (~blocked & ~source).sum() == 0:
        return np.where(source, 0.0, np.inf)
    try:
        t = skfmm.travel_time(np.ma.MaskedArray(phi, blocked), np.where(blocked, 1.0, sp), dx=spec.cell, order=1)
    except ValueError:  # no zero contour reaches a passable cell
        return np.where(source, 0.0, np.inf)
    out = np.ma.filled(t.astype(float), np.inf)
    out[source] = 0.0
    return out


def nearest_finite(field: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For every cell, the row and column of the nearest cell with a finite cost and the distance to it [cells]."""
    from scipy import ndimage

    bad = ~np.isfinite(field)
    if not bad.any() or bad.all():
        iy, ix = np.indices(field.shape)
        return iy, ix, np.where(bad, np.inf, 0.0)
    dist, (iy, ix) = ndimage.distance_transform_edt(bad, return_indices=True)
    return iy, ix, dist


def join_cells(field: np.ndarray, iy: np.ndarray, ix: np.ndarray, reach: int,
               cell: float, visible: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """Where each start cell joins the route: itself if its cost is finite, else the cheapest way on.

    A start inside an obstacle's margin (infinite cost) joins at the finite
    cell within ``reach`` cells (a square window) that minimises the cell's
    cost (:func:`navigation_field`, length units) plus the straight distance
    to it (``cell`` [length units] per cell). The nearest finite cell
    alone may lie on the side away from the goal, and on either side of a
    ridge of the field from one step to the next: an agent pressed against
    an obstacle then turns back and forth between two ways round it.
    Starts with no finite cell in the window keep their own cell.

    ``visible(k, cy, cx)``, where given, says for the margin starts
    ``k`` ``(P,)`` (indices into ``iy``) whether each sees each candidate
    cell ``(cy, cx)`` ``(P, W)`` (bool ``(P, W)``): only cells a start
    sees are joined, so a start against a thin wall does not join the
    route on the wall's far side, which is nearer the goal through the
    wall. A start that sees no finite cell of its window takes the
    cheapest one.
    """
    iy = np.asarray(iy, dtype=np.int64).copy()
    ix = np.asarray(ix, dtype=np.int64).copy()
    bad = np.flatnonzero(~np.isfinite(field[iy, ix]))
    if len(bad) == 0 or reach <= 0:
        return iy, ix
    ny, nx = field.shape
    steps = np.arange(-reach, reach + 1)
    oy, ox = (a.ravel() for a in np.meshgrid(steps, steps, indexing="ij"))
    cy = iy[bad, None] + oy[None, :]
    cx = ix[bad, None] + ox[None, :]
    inside = (cy >= 0) & (cy < ny) & (cx >= 0) & (cx < nx)
    cost = np.where(inside, field[np.clip(cy, 0, ny - 1), np.clip(cx, 0, nx - 1)], np.inf)
    cost = cost + cell * np.hypot(oy, ox)[None, :]
    if visible is not None:
        cost = _visible_costs(cost, bad, cy, cx, visible)
    best = np.argmin(cost, axis=1)
    found = np.isfinite(cost[np.arange(len(bad)), best])
    iy[bad[found]] = cy[found, best[found]]
    ix[bad[found]] = cx[found, best[found]]
    return iy, ix


def _visible_costs(cost: np.ndarray, bad: np.ndarray, cy: np.ndarray, cx: np.ndarray,
                   visible: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]) -> np.ndarray:
    """``cost`` ``(P, W)`` with the finite cells a start does not see made infinite (rows seeing none kept)."""
    finite = np.isfinite(cost)
    rows, cols = np.nonzero(finite)
    seen = np.zeros_like(finite)
    if len(rows):
        seen[rows, cols] = visible(bad[rows], cy[rows, cols][:, None], cx[rows, cols][:, None])[:, 0]
    keep = seen | ~seen.any(axis=1, keepdims=True)
    return np.where(keep, cost, np.inf)


def descend(field: np.ndarray, start_iy: np.ndarray, start_ix: np.ndarray, steps: int,
            kernel: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """The cells of ``steps`` moves of each start cell to its cheapest 8-neighbour while the cost drops.

    Fast marching leaves no local minimum, so every finite cell's descent
    ends at the goal; a walk stays put once there (or where nothing is
    cheaper). Vectorised over the starts. Returns rows and columns
    ``(P, steps + 1)``, the start first. ``kernel``: ``numba`` walks each
    start in a compiled loop (:func:`descend_loops`, the same cells).
    """
    iy, ix = np.asarray(start_iy, dtype=np.int64).copy(), np.asarray(start_ix, dtype=np.int64).copy()
    padded = np.pad(field, 1, constant_values=np.inf)
    if backend(kernel) == "numba":
        run = _descend_compiled.parallel if len(iy) * int(steps) >= PARALLEL_MIN else _descend_compiled
        return run(np.ascontiguousarray(padded, dtype=float), iy, ix, int(steps), NEIGHBOURS)
    rows, cols = [iy.copy()], [ix.copy()]
    for _ in range(int(steps)):
        cy = iy[:, None] + 1 + NEIGHBOURS[None, :, 0]
        cx = ix[:, None] + 1 + NEIGHBOURS[None, :, 1]
        vals = padded[cy, cx]  # (P, 8)
        k = np.argmin(vals, axis=1)
        best = vals[np.arange(len(k)), k]
        move = best < field[iy, ix]
        iy = np.where(move, iy + NEIGHBOURS[k, 0], iy)
        ix = np.where(move, ix + NEIGHBOURS[k, 1], ix)
        rows.append(iy.copy())
        cols.append(ix.copy())
    return np.stack(rows, axis=1), np.stack(cols, axis=1)


def descend_loops(padded, iy0, ix0, steps, nbr):
    """:func:`descend` per start (a :func:`~swarmshape.accel.prange` loop over the starts).

    ``padded`` is the field with a border of ``inf``. The move picks the
    first of the 8 neighbours with the least cost, or the first NaN, as
    ``np.argmin`` does, and is taken only when strictly cheaper.
    """
    p = iy0.shape[0]
    rows = np.empty((p, steps + 1), dtype=np.int64)
    cols = np.empty((p, steps + 1), dtype=np.int64)
    for q in prange(p):
        iy = iy0[q]
        ix = ix0[q]
        rows[q, 0] = iy
        cols[q, 0] = ix
        for s in range(steps):
            k = 0
            best = padded[iy + 1 + nbr[0, 0], ix + 1 + nbr[0, 1]]
            if best == best:
                for c in range(1, 8):
                    v = padded[iy + 1 + nbr[c, 0], ix + 1 + nbr[c, 1]]
                    if v != v:  # NaN: argmin's choice
                        k = c
                        best = v
                        break
                    if v < best:
                        k = c
                        best = v
            if best < padded[iy + 1, ix + 1]:
                iy += nbr[k, 0]
                ix += nbr[k, 1]
            rows[q, s + 1] = iy
            cols[q, s + 1] = ix
    return rows, cols


def farthest_visible(spec: GridSpec, ok: np.ndarray, start: np.ndarray, path: np.ndarray, skip: float) -> np.ndarray:
    """Index along each path of the farthest point the start sees with every earlier point (string pulling).

    ``path`` is ``(P, K, 2)``; a point is seen when the straight segment to
    it runs over ``ok`` cells, ignoring the first ``skip`` of it (the start
    may itself lie close to a wall). The waypoint a straight move can reach
    without cutting the corners the route turns around.
    """
    p, k = path.shape[:2]
    a = np.repeat(np.asarray(start, dtype=float).reshape(-1, 1, 2), k, axis=1).reshape(-1, 2)
    b = path.reshape(-1, 2)
    seen = segment_clear(spec, ok, a, b, skip=skip).reshape(p, k)
    seen[:, 0] = True
    prefix = np.cumprod(seen, axis=1).astype(bool)
    return prefix.sum(axis=1) - 1


def segment_clear(spec: GridSpec, passable: np.ndarray, a: np.ndarray, b: np.ndarray,
                  skip: float = 0.0, kernel: str = "auto") -> np.ndarray:
    """Whether each straight segment ``a[k] → b[k]`` runs over passable cells only (sampled at half cells).

    Samples within ``skip`` of ``a`` are not tested. ``kernel``
    (:func:`~swarmshape.accel.backend`): ``numba`` tests each segment in one
    compiled loop that stops at its first blocked sample (threaded over the
    segments for long lists: :func:`segment_clear_loops`), with the same
    arithmetic and so the same answers as the numpy expression.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    length = np.linalg.norm(b - a, axis=1)
    k = max(2, int(math.ceil(float(length.max(initial=0.0)) / (0.5 * spec.cell))) + 1)
    s = np.linspace(0.0, 1.0, k)
    if backend(kernel) == "numba":
        ny, nx = spec.shape
        run = _clear_compiled.parallel if len(a) * k >= PARALLEL_MIN else _clear_compiled
        return run(a, b, length, s, np.ascontiguousarray(passable, dtype=np.bool_), float(spec.origin[0]),
                   float(spec.origin[1]), float(spec.cell), int(ny), int(nx), float(skip))
    pts = a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]  # (P, k, 2)
    iy, ix = spec.clamped(pts.reshape(-1, 2))
    ok = passable[iy, ix].reshape(len(a), k)
    if skip > 0:
        ok |= (s[None, :] * length[:, None]) < skip
    return ok.all(axis=1)


def segment_clear_loops(a, b, length, s, passable, ox, oy, cell, ny, nx, skip):
    """:func:`segment_clear`'s test of every segment at the samples ``s`` (a :func:`~swarmshape.accel.prange` loop).

    Each segment is its own iteration, so the answers do not depend on the
    thread count.
    """
    n = a.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for p in prange(n):
        dx = b[p, 0] - a[p, 0]
        dy = b[p, 1] - a[p, 1]
        clear = True
        for q in range(s.shape[0]):
            if skip > 0 and s[q] * length[p] < skip:
                continue
            # GridSpec.clamped: floor((v - origin) / cell) clipped to the grid, NaN to 0
            fx = np.floor((a[p, 0] + s[q] * dx - ox) / cell)
            fy = np.floor((a[p, 1] + s[q] * dy - oy) / cell)
            ix = 0 if fx != fx else int(min(max(fx, 0.0), nx - 1.0))
            iy = 0 if fy != fy else int(min(max(fy, 0.0), ny - 1.0))
            if not passable[iy, ix]:
                clear = False
                break
        out[p] = clear
    return out


def segment_cost(spec: GridSpec, speed: np.ndarray, a: np.ndarray, b: np.ndarray, floor: float,
                 kernel: str = "auto") -> np.ndarray:
    """Travel cost ``∫ ds / F`` of each straight segment ``a[k] → b[k]`` over the eikonal speed ``speed``.

    The same cost the navigation function ``T`` gives a route (``|∇T| = 1/F``),
    so a segment and the route can be compared [length units at full speed].
    Midpoint rule over pieces of at most half a cell (each segment's own
    count, so its cost does not depend on the others'); a sample where the
    speed is below ``floor`` (> 0) counts at ``floor``, so a segment that
    crosses cells the route keeps out of is dear but finite. ``kernel``
    (:func:`~swarmshape.accel.backend`): ``numba`` sums each segment in one
    compiled loop (:func:`segment_cost_loops`), in the numpy expression's order.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    length = np.linalg.norm(b - a, axis=1)
    pieces = np.maximum(1, np.ceil(length / (0.5 * spec.cell))).astype(np.int64)
    slowness = 1.0 / np.maximum(np.asarray(speed, dtype=float), float(floor))
    if backend(kernel) == "numba":
        ny, nx = spec.shape
        run = _cost_compiled.parallel if int(pieces.sum()) >= PARALLEL_MIN else _cost_compiled
        return run(a, b, length, pieces, np.ascontiguousarray(slowness), float(spec.origin[0]),
                   float(spec.origin[1]), float(spec.cell), int(ny), int(nx))
    q = np.arange(int(pieces.max(initial=1)))
    s = (q[None, :] + 0.5) / pieces[:, None]  # (P, K); samples past a segment's own count are masked
    pts = a[:, None, :] + s[..., None] * (b - a)[:, None, :]
    iy, ix = spec.clamped(pts.reshape(-1, 2))
    per = np.where(q[None, :] < pieces[:, None], slowness[iy, ix].reshape(s.shape), 0.0)
    total = np.zeros(len(a))
    for k in range(s.shape[1]):  # the compiled loop's order of summation
        total += per[:, k]
    return total * length / pieces


def segment_cost_loops(a, b, length, pieces, slowness, ox, oy, cell, ny, nx):
    """:func:`segment_cost`'s midpoint sum of every segment (a :func:`~swarmshape.accel.prange` loop).

    Each segment is its own iteration, so the sums do not depend on the thread count.
    """
    n = a.shape[0]
    out = np.empty(n)
    for p in prange(n):
        dx = b[p, 0] - a[p, 0]
        dy = b[p, 1] - a[p, 1]
        k = pieces[p]
        total = 0.0
        for q in range(k):
            s = (q + 0.5) / k
            # GridSpec.clamped: floor((v - origin) / cell) clipped to the grid, NaN to 0
            fx = np.floor((a[p, 0] + s * dx - ox) / cell)
            fy = np.floor((a[p, 1] + s * dy - oy) / cell)
            ix = 0 if fx != fx else int(min(max(fx, 0.0), nx - 1.0))
            iy = 0 if fy != fy else int(min(max(fy, 0.0), ny - 1.0))
            total += slowness[iy, ix]
        out[p] = total * length[p] / k
    return out


_clear_compiled = njit_parallel(segment_clear_loops)
_cost_compiled = njit_parallel(segment_cost_loops)
_descend_compiled = njit_parallel(descend_loops)
