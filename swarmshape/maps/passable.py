"""Is a map passable for its swarm? A grid flood fill with clearance.

The static obstacles (and the walls) are rasterised on a grid of cells no
larger than a third of the clearance; the Euclidean distance transform of the
free cells (``scipy.ndimage``) gives each cell's distance to the nearest
blocked one; cells at least ``clearance`` from every obstacle form an
8-connected graph (``scipy.sparse.csgraph``) in which the start and every
target must lie in one component. The shortest walk through it that the
mission needs — to the farthest target, or through every target in turn
under ``mission.targets: all`` — bounds the mission's length (a generated
map's ``run.max_time``).

Moving obstacles are left out: they do not close a way for good.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from ..config import Scenario

__all__ = ["PassCheck", "check_passable", "shortest_tour", "swarm_clearance", "CLEARANCE_MARGIN_BODIES",
           "MAX_CHECK_CELLS", "EXACT_TOUR_TARGETS"]

#: A path must keep two body radii plus this many more from every obstacle:
#: one body squeezes through a gap of twice that, with room for the filters'
#: margin (the safety filter keeps 1.6 body radii off obstacles).
CLEARANCE_MARGIN_BODIES = 1.0
#: Largest grid the check rasterises (cells); coarser cells beyond.
MAX_CHECK_CELLS = 1_000_000
#: Cells per clearance length (the distance transform's resolution).
CELLS_PER_CLEARANCE = 3
#: Up to this many targets the tour through all of them is the shortest of
#: every order (7! = 5,040 orders); beyond, the nearest-first order (longer
#: or equal, so the time limit only grows).
EXACT_TOUR_TARGETS = 7


@dataclass(frozen=True)
class PassCheck:
    """The outcome of :func:`check_passable`.

    Attributes
    ----------
    passable
        The start and every target are joined by a path of the clearance.
    clearance
        The distance the path keeps from every obstacle [m].
    cell
        Grid cell size [m].
    route_length
        Length of the shortest such path to the farthest target [m]
        (``inf`` when not passable).
    reason
        Why the map is not passable (empty when it is).
    mission_length
        Length of the shortest walk the mission needs [m]: ``route_length``,
        or under ``mission.targets: all`` with two targets or more the
        shortest walk from the start through every target (one body reaches
        each in turn; :func:`shortest_tour`).
    """

    passable: bool
    clearance: float
    cell: float
    route_length: float
    reason: str = ""
    mission_length: float = math.inf


def swarm_clearance(body_radius: float, margin_bodies: float = CLEARANCE_MARGIN_BODIES) -> float:
    """The clearance a passable path keeps: ``(2 + margin_bodies) body_radius`` [m]."""
    return (2.0 + margin_bodies) * body_radius


def _grid(width: float, height: float, clearance: float) -> tuple[float, int, int]:
    cell = max(clearance / CELLS_PER_CLEARANCE, math.sqrt(width * height / MAX_CHECK_CELLS))
    return cell, max(1, math.ceil(width / cell)), max(1, math.ceil(height / cell))


def blocked_cells(scenario: Scenario, cell: float, nx: int, ny: int) -> np.ndarray:
    """``(ny, nx)`` bool: cells whose centre lies inside a static obstacle (row ``k`` at ``y = (k + ½) cell``)."""
    from ..world import World

    world = World(scenario)
    xs = (np.arange(nx) + 0.5) * cell
    ys = (np.arange(ny) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys)
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    return world.inside_obstacle(pts, static=True).reshape(ny, nx)


def _free_graph(free: np.ndarray, cell: float):
    """The 8-connected graph of the free cells: a symmetric CSR matrix of edge lengths [m]."""
    from scipy.sparse import coo_matrix

    ny, nx = free.shape
    ks, xs = np.nonzero(free)
    rows, cols, lens = [], [], []
    for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
        k2, x2 = ks + dy, xs + dx
        ok = (k2 < ny) & (x2 >= 0) & (x2 < nx)
        ok[ok] = free[k2[ok], x2[ok]]
        rows.append(ks[ok] * nx + xs[ok])
        cols.append(k2[ok] * nx + x2[ok])
        lens.append(np.full(int(ok.sum()), cell * math.hypot(dx, dy)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(lens)
    n = ny * nx
    return coo_matrix((np.r_[w, w], (np.r_[r, c], np.r_[c, r])), shape=(n, n)).tocsr()


def _cell_of(point, cell: float, nx: int, ny: int) -> int:
    i = min(nx - 1, max(0, int(point[0] / cell)))
    k = min(ny - 1, max(0, int(point[1] / cell)))
    return k * nx + i


def _start_point(scenario: Scenario) -> tuple[float, float]:
    st = scenario.swarm.start
    if st.disc is not None:
        return st.disc.center
    if st.rectangle is not None:
        (x0, y0), (x1, y1) = st.rectangle.min, st.rectangle.max
        return ((x0 + x1) / 2, (y0 + y1) / 2)
    pos = np.asarray(st.positions, dtype=float)
    return tuple(pos.mean(axis=0).tolist())


def check_passable(scenario: Scenario, clearance: float | None = None) -> PassCheck:
    """Whether the swarm's start joins every target by a path of ``clearance``.

    Parameters
    ----------
    scenario
        A validated scenario; its static obstacles and walls are what blocks.
    clearance
        Distance the path keeps from every obstacle [m]; default
        :func:`swarm_clearance` of the swarm's body radius.
    """
    from scipy.ndimage import distance_transform_edt
    from scipy.sparse.csgraph import dijkstra

    if clearance is None:
        clearance = swarm_clearance(scenario.swarm.body_radius)
    w, h = float(scenario.arena.width), float(scenario.arena.height)
    cell, nx, ny = _grid(w, h, clearance)
    blocked = blocked_cells(scenario, cell, nx, ny)
    if scenario.arena.walls:  # the walls block beyond the border
        blocked = np.pad(blocked, 1, constant_values=True)
        dist = distance_transform_edt(~blocked)[1:-1, 1:-1] * cell
    else:
        dist = distance_transform_edt(~blocked) * cell if blocked.any() else np.full(blocked.shape, np.inf)
    # a cell centre's distance to the nearest blocked centre overstates the
    # distance to the obstacle's edge by at most half a cell
    free = dist - 0.5 * cell >= clearance
    start = _cell_of(_start_point(scenario), cell, nx, ny)
    goals = [_cell_of(t, cell, nx, ny) for t in scenario.targets]
    flat = free.ravel()
    if not flat[start]:
        return PassCheck(False, clearance, cell, math.inf, "the start lies within the clearance of an obstacle")
    for k, g in enumerate(goals):
        if not flat[g]:
            return PassCheck(False, clearance, cell, math.inf, f"target {k} lies within the clearance of an obstacle")
    tour = scenario.targets_rule == "all" and len(goals) >= 2
    lengths = dijkstra(_free_graph(free, cell), indices=[start, *goals] if tour else start, limit=np.inf)
    lengths = np.atleast_2d(lengths)
    far = [float(lengths[0, g]) for g in goals]
    for k, d in enumerate(far):
        if not math.isfinite(d):
            return PassCheck(False, clearance, cell, math.inf,
                             f"no path with {clearance:.3g} m clearance joins the start to target {k}")
    mission = shortest_tour(lengths[:, goals]) if tour else max(far)
    return PassCheck(True, clearance, cell, max(far), mission_length=mission)


def shortest_tour(d: np.ndarray) -> float:
    """Length of the shortest walk from the start through every target, ending at any [m].

    Parameters
    ----------
    d
        ``(K + 1, K)`` path lengths: row 0 from the start, row ``1 + j``
        from target ``j``, column ``k`` to target ``k``.

    Every order for up to :data:`EXACT_TOUR_TARGETS` targets; the
    nearest-first order beyond.
    """
    d = np.asarray(d, dtype=float)
    k = d.shape[1]
    if k <= EXACT_TOUR_TARGETS:
        return min(_walk(d, order) for order in itertools.permutations(range(k)))
    order, left = [], set(range(k))
    row = 0
    while left:
        nxt = min(left, key=lambda j: d[row, j])
        order.append(nxt)
        left.remove(nxt)
        row = 1 + nxt
    return _walk(d, order)


def _walk(d: np.ndarray, order) -> float:
    """Length of the walk start → ``order[0]`` → ``order[1]`` → ... over ``d`` (:func:`shortest_tour`)."""
    total, row = 0.0, 0
    for j in order:
        total += float(d[row, j])
        row = 1 + j
    return total
