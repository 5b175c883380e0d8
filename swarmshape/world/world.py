"""The arena and its obstacles: static polygons, walls and moving obstacles.

Obstacles are held as vertex rings (for plotting and shapely geometry) and as
segment arrays (for ray casting, distance queries and the no-tunnelling
integrator). Obstacle ids: static obstacles ``0..K-1`` in file order, the arena
walls ``K`` (when present), then moving obstacles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..accel import PARALLEL_MIN, backend, njit, njit_parallel, prange
from ..arrays import rows as take_rows
from ..config import Scenario
from ..limits import MAX_FINE_GRID_CELLS
from ..resources import grid_shape
from .geometry import circle_polygon, point_segment_distance, polygon_segments
from .grid import SegmentGrid

__all__ = ["World", "MovingObstacle", "shape_vertices"]


def signed_area(verts: np.ndarray) -> float:
    """Shoelace signed area of a vertex ring (positive when counter-clockwise)."""
    x, y = verts[:, 0], verts[:, 1]
    return float(0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def shape_vertices(kind: str, spec, sides: int = 32) -> np.ndarray:
    """Counter-clockwise vertex ring ``(V, 2)`` of a scenario shape.

    Every obstacle ring is counter-clockwise, so the outside of each edge is
    on its right; ray casting uses this to skip edges facing away.
    """
    if kind == "rectangle":
        (x0, y0), (x1, y1) = spec.min, spec.max
        verts = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
    elif kind == "circle":
        verts = circle_polygon(spec.center, spec.radius, sides)
    elif kind == "polygon":
        verts = np.asarray(spec, dtype=float)
    else:
        raise ValueError(f"unknown shape {kind!r}")
    return verts if signed_area(verts) > 0 else verts[::-1].copy()


class MovingObstacle:
    """A rigid obstacle translating with constant velocity or along waypoints.

    Constant-velocity obstacles bounce off the arena border (or ``bounds``); waypoint
    obstacles move at ``speed`` along the polyline, looping back to the first
    waypoint when ``loop`` is true and stopping at the last otherwise.

    Parameters
    ----------
    base
        ``(V, 2)`` vertices relative to the reference point.
    ref
        ``(2,)`` reference point (the shape's centroid).
    velocity, waypoints, speed, loop
        Its motion: a constant velocity, or waypoints at ``speed`` [m/s].
    is_circle, radius
        Whether the shape is a circle, and its radius [m].
    bounds
        ``(xmin, ymin, xmax, ymax)`` a velocity-driven obstacle bounces in; None: the arena's.

    Its reference point and next waypoint live in arrays that a
    :class:`World` shares among all its movers (:meth:`share`), so that they
    can be stepped as arrays (:func:`step_movers`).
    """

    def __init__(self, base: np.ndarray, ref: np.ndarray, velocity: np.ndarray | None = None,
                 waypoints: np.ndarray | None = None, speed: float = 0.0, loop: bool = True, is_circle: bool = False,
                 radius: float = 0.0, bounds: tuple[float, float, float, float] | None = None):
        self.base = base
        self.velocity = velocity
        self.waypoints = waypoints
        self.speed = speed
        self.loop = loop
        self.is_circle = is_circle
        self.radius = radius
        self.bounds = bounds
        self._refs = np.asarray(ref, dtype=float).reshape(1, 2).copy()
        self._nexts = np.ones(1, dtype=np.int64)
        self._row = 0

    def share(self, refs: np.ndarray, nexts: np.ndarray, row: int) -> None:
        """Keep the reference point in ``refs[row]`` and the next waypoint in ``nexts[row]`` from now on."""
        refs[row] = self.ref
        nexts[row] = self.next_index
        self._refs, self._nexts, self._row = refs, nexts, row

    @property
    def ref(self) -> np.ndarray:
        """``(2,)`` reference point now (a view of the shared array: copy it to keep it)."""
        return self._refs[self._row]

    @ref.setter
    def ref(self, value) -> None:
        self._refs[self._row] = np.asarray(value, dtype=float).reshape(2)

    @property
    def next_index(self) -> int:
        """Index of the waypoint it heads for."""
        return int(self._nexts[self._row])

    @next_index.setter
    def next_index(self, value: int) -> None:
        self._nexts[self._row] = value

    @property
    def vertices(self) -> np.ndarray:
        return self.base + self.ref

    @property
    def bound_radius(self) -> float:
        """Radius of the circle about ``ref`` that holds the shape [m]."""
        return float(np.max(np.linalg.norm(self.base, axis=1)))

    def current_velocity(self) -> np.ndarray:
        if self.velocity is not None:
            return self.velocity.copy()
        if self.waypoints is None or self.next_index >= len(self.waypoints):
            return np.zeros(2)
        d = self.waypoints[self.next_index] - self.ref
        n = np.linalg.norm(d)
        return d / n * self.speed if n > 0 else np.zeros(2)

    def step(self, dt: float, bounds: tuple[float, float, float, float]) -> None:
        """Advance by ``dt`` seconds."""
        if self.velocity is not None:
            self.ref = self.ref + self.velocity * dt
            lo = self.vertices.min(axis=0)
            hi = self.vertices.max(axis=0)
            for k, (blo, bhi) in enumerate(((bounds[0], bounds[2]), (bounds[1], bounds[3]))):
                if lo[k] < blo and self.velocity[k] < 0:
                    self.velocity[k] = -self.velocity[k]
                    self.ref[k] += 2 * (blo - lo[k])
                elif hi[k] > bhi and self.velocity[k] > 0:
                    self.velocity[k] = -self.velocity[k]
                    self.ref[k] -= 2 * (hi[k] - bhi)
            return
        budget = self.speed * dt
        while budget > 1e-12 and self.waypoints is not None:
            if self.next_index >= len(self.waypoints):
                if not self.loop:
                    return
                self.next_index = 0
            d = self.waypoints[self.next_index] - self.ref
            n = float(np.linalg.norm(d))
            if n <= budget:
                self.ref = self.waypoints[self.next_index].astype(float).copy()
                budget -= n
                self.next_index += 1
            else:
                self.ref = self.ref + d / n * budget
                budget = 0.0


#: A body overlaps an obstacle when its centre is closer to an edge than its radius less this [m]:
#: one that rests on a surface (the resolver backs it off by a hair) does not count.
OVERLAP_SLACK = 1e-9


class World:
    """Arena, static obstacles and moving obstacles of a scenario.

    Parameters
    ----------
    scenario
        A validated scenario.
    reach
        Largest radius used in segment queries (ray length, one step of travel
        plus a body radius); sets the cell size of the segment grid.
    """

    def __init__(self, scenario: Scenario, reach: float | None = None):
        self.width = float(scenario.arena.width)
        self.height = float(scenario.arena.height)
        self.bounds = (0.0, 0.0, self.width, self.height)
        self.walls = bool(scenario.arena.walls)
        self.static_polygons: list[np.ndarray] = []
        self.moving: list[MovingObstacle] = []
        for item in scenario.obstacles:
            if item.moving is not None:
                kind, spec = item.moving.shape()
                verts = shape_vertices(kind, spec)
                ref = verts.mean(axis=0) if kind != "circle" else np.asarray(spec.center, float)
                mv = item.moving
                self.moving.append(
                    MovingObstacle(
                        base=verts - ref,
                        ref=ref.astype(float),
                        velocity=None if mv.velocity is None else np.asarray(mv.velocity, float),
                        waypoints=None if mv.waypoints is None else np.asarray(mv.waypoints, float),
                        speed=float(mv.speed or 0.0),
                        loop=bool(mv.loop),
                        is_circle=kind == "circle",
                        radius=float(spec.radius) if kind == "circle" else 0.0,
                    )
                )
            else:
                kind, spec = item.shape()
                self.static_polygons.append(shape_vertices(kind, spec))
        segs, owner = [], []
        for k, poly in enumerate(self.static_polygons):
            s = polygon_segments(poly)
            segs.append(s)
            owner.append(np.full(len(s), k))
        self.wall_id = len(self.static_polygons) if self.walls else -1
        if self.walls:
            w, h = self.width, self.height
            # clockwise: the free side of the walls (the arena) is on their right
            border = np.array([[0, 0], [0, h], [w, h], [w, 0]], dtype=float)
            s = polygon_segments(border)
            segs.append(s)
            owner.append(np.full(len(s), self.wall_id))
        self.static_segments = np.concatenate(segs) if segs else np.zeros((0, 2, 2))
        self.static_owner = np.concatenate(owner).astype(np.int64) if owner else np.zeros(0, np.int64)
        n_static_ids = len(self.static_polygons) + (1 if self.walls else 0)
        self.moving_ids = np.arange(n_static_ids, n_static_ids + len(self.moving))
        self.n_obstacles = n_static_ids + len(self.moving)
        diag = float(np.hypot(self.width, self.height))
        self.reach = float(reach) if reach is not None else min(5.0, diag)
        # the coarse grid also serves the Verlet lists of sensing (radius + skin)
        self.grid = SegmentGrid(
            self.static_segments, self.reach * (1 + self.SKIN_FRACTION), self.bounds, cell=0.5 * self.reach
        )
        self._fine_grid: SegmentGrid | None = None
        self._verlet: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._moving_segments_cache: tuple[np.ndarray, np.ndarray] | None = None
        self._moving_velocity_cache: np.ndarray | None = None
        self._components_cache: tuple[np.ndarray, ...] | None = None
        self._ref_cells: RefCells | None = None
        self._all_segments_cache: tuple[np.ndarray, np.ndarray] | None = None
        self._segments_buffer: tuple[np.ndarray, np.ndarray] | None = None
        self._components_buffer: tuple[np.ndarray, ...] | None = None
        self._mover_tables()

    def _mover_tables(self) -> None:
        """Each moving obstacle's edges about its reference point, which mover owns each edge, its first edge.

        The movers' reference points and next waypoints move into two arrays
        of the world (:meth:`MovingObstacle.share`).
        """
        self._mover_refs = np.zeros((len(self.moving), 2))
        self._mover_nexts = np.ones(len(self.moving), dtype=np.int64)
        for k, m in enumerate(self.moving):
            m.share(self._mover_refs, self._mover_nexts, k)
        rel = [polygon_segments(m.base) for m in self.moving]
        sizes = np.array([len(r) for r in rel], dtype=np.int64)
        self._mover_edges = np.concatenate(rel) if rel else np.zeros((0, 2, 2))
        self._edge_mover = np.repeat(np.arange(len(rel)), sizes)
        self._mover_first = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64) if rel else sizes
        self._mover_sizes = sizes
        self._mover_table = MoverTable.of(self.moving)
        self._mover_start = [(m.ref.copy(), None if m.velocity is None else m.velocity.copy()) for m in self.moving]
        self._mover_radii = np.array([m.bound_radius for m in self.moving], dtype=float)

    # ------------------------------------------------------------------ state
    def step(self, dt: float) -> None:
        """Advance the moving obstacles by ``dt`` seconds."""
        if len(self.moving) >= self.MANY_MOVERS:
            step_movers(self.moving, dt, self.bounds, self._mover_table, self._mover_refs, self._mover_nexts)
        else:
            for mv in self.moving:
                mv.step(dt, mv.bounds if mv.bounds is not None else self.bounds)
        if self.moving:
            self._forget_moving()

    def _forget_moving(self) -> None:
        self._ref_cells = None
        self._all_segments_cache = None
        self._moving_segments_cache = None
        self._moving_velocity_cache = None
        self._components_cache = None

    def clear_caches(self) -> None:
        """Forget the cached Verlet lists and moving-obstacle geometry (the next query rebuilds them)."""
        self._verlet.clear()
        self._forget_moving()

    def move_obstacle(self, k: int, position) -> None:
        """Place moving obstacle ``k`` (0-based among the moving ones) with its reference point at ``position``.

        For a caller stepping a mission who moves an obstacle between steps;
        its velocity or waypoints carry on from there.
        """
        if not 0 <= k < len(self.moving):
            raise IndexError(f"no moving obstacle {k} (the world has {len(self.moving)})")
        self.moving[k].ref = np.asarray(position, dtype=float).reshape(2).copy()
        self._forget_moving()

    def restart_movers(self, indices=None) -> None:
        """Put moving obstacles ``indices`` (all by default) back where and as the scenario starts them."""
        for k in range(len(self.moving)) if indices is None else indices:
            ref, velocity = self._mover_start[k]
            mv = self.moving[k]
            mv.ref = ref.copy()
            mv.velocity = None if velocity is None else velocity.copy()
            mv.next_index = 1
        self._forget_moving()

    def moving_refs(self) -> np.ndarray:
        """``(K, 2)`` reference point of each moving obstacle now (the live array: read it before the next step)."""
        return self._mover_refs

    def moving_radii(self) -> np.ndarray:
        """``(K,)`` radius of the circle about its reference point that holds each moving obstacle [m]."""
        return self._mover_radii

    def moving_segments(self) -> tuple[np.ndarray, np.ndarray]:
        """Current moving-obstacle segments ``(Sm, 2, 2)`` and their owner ids.

        Views of the world's segment buffer, rewritten in place when the
        movers move: read them before the next :meth:`step`.
        """
        if self._moving_segments_cache is None:
            if self.moving:
                self._place_movers()
            else:
                self._moving_segments_cache = (np.zeros((0, 2, 2)), np.zeros(0, np.int64))
        return self._moving_segments_cache

    def _place_movers(self) -> None:
        """Write each moving edge at its mover's reference point into the segment and component buffers.

        The static part of both buffers is written once; the movers' tail
        (:func:`place_mover_edges`) every time they have moved. Fills the
        caches of :meth:`moving_segments`, :meth:`segments` and
        :meth:`segment_components`.
        """
        n_static = len(self.static_segments)
        if self._segments_buffer is None:
            segs = np.empty((n_static + len(self._edge_mover), 2, 2))
            segs[:n_static] = self.static_segments
            owner = np.concatenate([self.static_owner, take_rows(self.moving_ids, self._edge_mover)])
            self._segments_buffer = (segs, owner)
            a = self.static_segments[:, 0]
            e = self.static_segments[:, 1] - self.static_segments[:, 0]
            comps = [np.empty(len(segs)) for _ in range(4)]
            for buf, part in zip(comps, (a[:, 0], a[:, 1], e[:, 0], e[:, 1]), strict=True):
                buf[:n_static] = part
            self._components_buffer = (*comps, owner)
        segs, owner = self._segments_buffer
        ax, ay, ex, ey, _ = self._components_buffer
        place = _place_compiled if backend("auto") == "numba" else place_mover_edges_numpy
        place(self._mover_edges, self._mover_refs, self._edge_mover, n_static, segs, ax, ay, ex, ey)
        self._moving_segments_cache = (segs[n_static:], owner[n_static:])
        self._all_segments_cache = self._segments_buffer
        self._components_cache = self._components_buffer

    def moving_velocities(self) -> np.ndarray:
        """Velocity ``(Sm, 2)`` of each moving segment."""
        if not self.moving:
            return np.zeros((0, 2))
        if self._moving_velocity_cache is None:
            if len(self.moving) >= self.MANY_MOVERS:
                per = mover_velocities(self.moving, self._mover_table, self._mover_refs, self._mover_nexts)
            else:
                per = np.array([m.current_velocity() for m in self.moving], dtype=float)
            self._moving_velocity_cache = take_rows(per, self._edge_mover)
        return self._moving_velocity_cache.copy()

    def segment_components(self) -> tuple[np.ndarray, ...]:
        """Current segments as flat arrays ``(ax, ay, ex, ey, owner)``, ``e = b - a``.

        The cheap layout for vectorised ray casting; cached until the moving
        obstacles move (then their tail is rewritten in place).
        """
        if self._components_cache is None:
            if self.moving:
                self._place_movers()
            else:
                segs = self.static_segments
                a = segs[:, 0]
                e = segs[:, 1] - segs[:, 0]
                self._components_cache = tuple(
                    np.ascontiguousarray(c) for c in (a[:, 0], a[:, 1], e[:, 0], e[:, 1])) + (self.static_owner,)
        return self._components_cache

    def segments(self) -> tuple[np.ndarray, np.ndarray]:
        """All current segments ``(S, 2, 2)``: static first, then moving; and owners.

        With moving obstacles the arrays are rewritten in place when they
        move: read them before the next :meth:`step`.
        """
        if not self.moving:
            return self.static_segments, self.static_owner
        if self._all_segments_cache is None:
            self._place_movers()
        return self._all_segments_cache

    # ---------------------------------------------------------------- queries
    FINE_REACH = 1.0

    def _fine_cell(self) -> float | None:
        """The fine grid's cell: :attr:`FINE_REACH`, doubled until the grid fits the cell cap; None if the
        coarse grid's cells are no larger."""
        xmin, ymin, xmax, ymax = self.bounds
        cell = self.FINE_REACH
        while cell < self.grid.cell:
            nx, ny = grid_shape(xmax - xmin, ymax - ymin, self.FINE_REACH, cell)
            if nx * ny <= MAX_FINE_GRID_CELLS:
                return cell
            cell *= 2.0
        return None

    def _grid_for(self, radius: float) -> SegmentGrid:
        """The coarse grid (sensing range) or, for short queries, a finer one."""
        if radius <= self.FINE_REACH < self.grid.reach:
            if self._fine_grid is None:
                cell = self._fine_cell()
                self._fine_grid = (SegmentGrid(self.static_segments, self.FINE_REACH, self.bounds, cell=cell)
                                   if cell is not None else self.grid)
            return self._fine_grid
        return self.grid

    def query_segments(
        self, points: np.ndarray, radius: float, exact: bool = True
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pairs ``(point, segment)`` within ``radius``; segment ids index :meth:`segments`.

        Static segments come from a grid; moving obstacles are culled by their
        bounding circle first. With ``exact=False`` the pairs are a cheap
        superset (bounding boxes grown by ``radius``). Pairs are grouped by
        point index.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if exact:
            pi, si = self._grid_for(radius).query(points, radius, exact=True)
        else:
            pi, si = self._static_superset(points, radius)
        if not self.moving:
            return pi, si
        rows, segs = self._moving_pairs(points, radius, exact)
        if len(rows) == 0:
            return pi, si
        if len(self.moving) >= self.MANY_MOVERS and backend("auto") == "numba":
            # both lists grouped by point: one merge instead of a sort
            return _merge_compiled(pi, si, rows, segs, len(self.static_segments))
        rows = np.concatenate([pi, rows])
        segs = np.concatenate([si, segs + len(self.static_segments)])
        order = np.argsort(rows, kind="stable")
        return rows[order], segs[order]

    #: From this many moving obstacles on, their candidate points come from a
    #: grid of their reference points instead of one test of every point per
    #: obstacle, and they are stepped as arrays (:func:`step_movers`).
    MANY_MOVERS = 16

    def _moving_pairs(self, points: np.ndarray, radius: float, exact: bool) -> tuple[np.ndarray, np.ndarray]:
        """Pairs ``(point, moving segment)`` within ``radius``; a point's segments in increasing order.

        An obstacle's segments are tested for the points within its bounding
        circle grown by ``radius``; with ``exact`` only the segments within
        ``radius`` are kept. The pairs come obstacle by obstacle (a few
        movers) or point by point (:data:`MANY_MOVERS` and more);
        :meth:`query_segments` groups them by point.
        """
        ms, _ = self.moving_segments()
        refs = self.moving_refs()
        reach = self._mover_radii + radius
        if len(self.moving) < self.MANY_MOVERS:
            return self._pairs_mover_by_mover(points, refs, reach, ms, radius, exact)
        if self._ref_cells is None or self._ref_cells.cell < float(reach.max()):
            # one table a step serves every query up to the world's reach
            side = max(float(reach.max()), float(reach.max()) - radius + self.reach)
            self._ref_cells = RefCells.build(refs, side)
        p, mv = near_refs(points, refs, reach, cells=self._ref_cells)
        if backend("auto") == "numba":
            ends = ms.reshape(-1, 4)
            return _mover_pairs_compiled(points, p, mv.copy(), self._mover_first, self._mover_sizes, ends,
                                         float(radius), bool(exact))
        nv = self._mover_sizes[mv]
        rows = np.repeat(p, nv)
        within = np.arange(int(nv.sum())) - np.repeat(np.cumsum(nv) - nv, nv)
        segs = np.repeat(self._mover_first[mv], nv) + within
        if exact and len(rows):
            d = point_segment_distance(points[rows], ms[segs, 0], ms[segs, 1])
            rows, segs = rows[d <= radius], segs[d <= radius]
        order = np.lexsort((segs, rows))
        return rows[order], segs[order]

    def _pairs_mover_by_mover(self, points, refs, reach, ms, radius: float, exact: bool):
        """:meth:`_moving_pairs` for a few movers: each tests every point against its bounding circle."""
        rows_all, segs_all = [], []
        for k in range(len(self.moving)):
            dx = points[:, 0] - refs[k, 0]
            dy = points[:, 1] - refs[k, 1]
            near = np.flatnonzero(dx * dx + dy * dy <= reach[k] ** 2)
            if not len(near):
                continue
            nv, first = int(self._mover_sizes[k]), int(self._mover_first[k])
            rows = np.repeat(near, nv)
            segs = np.tile(np.arange(first, first + nv), len(near))
            if exact:
                d = point_segment_distance(points[rows], ms[segs, 0], ms[segs, 1])
                rows, segs = rows[d <= radius], segs[d <= radius]
            rows_all.append(rows)
            segs_all.append(segs)
        if not rows_all:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        return np.concatenate(rows_all), np.concatenate(segs_all)

    #: Verlet skin of the cached static-segment pair lists, in arena units
    SKIN_FRACTION = 0.1

    def _static_superset(self, points: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """A superset of the static pairs within ``radius``, from a Verlet list.

        The pair list is built for ``radius + skin`` and reused while no point
        has moved more than ``skin`` since it was built (so no pair within
        ``radius`` can be missing); the skin is a tenth of the radius.
        """
        skin = self.SKIN_FRACTION * radius
        grid = self._grid_for(radius + skin)
        if radius + skin > grid.reach:
            # beyond what one cell lookup covers: no cached list
            return grid.query(points, radius, exact=False)
        entry = self._verlet.get(radius)
        if entry is not None:
            ref, pi, si = entry
            if ref.shape == points.shape:
                d = points - ref
                if float(np.max(np.einsum("ij,ij->i", d, d), initial=0.0)) <= skin * skin:
                    return pi, si
        pi, si = grid.query(points, radius + skin, exact=False)
        if len(self._verlet) > 8:
            self._verlet.clear()
        self._verlet[radius] = (points.copy(), pi, si)
        return pi, si

    def clearance(self, points: np.ndarray, radius: float) -> np.ndarray:
        """Distance from each point to the nearest obstacle, capped at ``radius`` (``inf`` beyond)."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        out = np.full(len(points), np.inf)
        pi, si = self.query_segments(points, radius)
        if len(pi):
            segs, _ = self.segments()
            d = point_segment_distance(points[pi], segs[si, 0], segs[si, 1])
            np.minimum.at(out, pi, d)
        return out

    def inside_obstacle(self, points: np.ndarray, static: bool = True) -> np.ndarray:
        """Whether each point lies inside an obstacle polygon or outside the walls ``(N,)``.

        With ``static=False`` only moving obstacles and the walls are tested: the
        no-tunnelling integrator keeps agents out of static polygons, so the
        per-step collision count needs only these.
        """
        import shapely

        points = np.asarray(points, dtype=float).reshape(-1, 2)
        inside = np.zeros(len(points), dtype=bool)
        polys = list(self.static_polygons) if static else []
        polys += [m.vertices for m in self.moving]
        for verts in polys:
            lo, hi = verts.min(axis=0), verts.max(axis=0)
            cand = np.flatnonzero(np.all((points >= lo) & (points <= hi), axis=1))
            if len(cand):
                geom = shapely.Polygon(verts)
                inside[cand] |= shapely.contains_xy(geom, points[cand, 0], points[cand, 1])
        if self.walls:
            outside = (
                (points[:, 0] < 0)
                | (points[:, 1] < 0)
                | (points[:, 0] > self.width)
                | (points[:, 1] > self.height)
            )
            inside |= outside
        return inside

    def overlap(self, points: np.ndarray, body_radius: float, static: bool = True) -> np.ndarray:
        """Whether a body of ``body_radius`` at each point overlaps an obstacle ``(N,)``."""
        return self.touching(points, body_radius - OVERLAP_SLACK) | self.inside_obstacle(points, static=static)

    def touching(self, points: np.ndarray, radius: float) -> np.ndarray:
        """``(N,)`` bool: some obstacle edge lies closer than ``radius`` to the point (``clearance < radius``).

        The segment query's own distances decide (its pairs within the float
        just below ``radius``): no distance is computed twice.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        if radius <= 0:
            return np.zeros(len(points), dtype=bool)
        below = float(np.nextafter(radius, -np.inf))
        out = self._grid_for(below).near_any(points, below)
        if self.moving:
            pi, _ = self._moving_pairs(points, below, exact=True)
            out[pi] = True
        return out

    def free_mask(self, points: np.ndarray, clearance: float) -> np.ndarray:
        """Points whose body of radius ``clearance`` is clear of every obstacle."""
        d = self.clearance(points, clearance)
        return (d >= clearance) & ~self.inside_obstacle(points)


#: Largest dense cell table :func:`near_refs` builds; beyond, it looks cells up by binary search.
MAX_REF_CELLS = 4_000_000


@dataclass(frozen=True)
class RefCells:
    """Reference points binned in square cells, for :func:`near_refs`.

    Attributes
    ----------
    lo, cell, nx, ny
        Corner of cell ``(0, 0)`` (one empty ring below the points), cell side, cells along x and y.
    key, order
        Each point's cell ``y * nx + x`` and the points sorted by it.
    first, count
        Each cell's first position in ``order`` and its number of points (None beyond :data:`MAX_REF_CELLS`).
    """

    lo: np.ndarray
    cell: float
    nx: int
    ny: int
    key: np.ndarray
    order: np.ndarray
    first: np.ndarray | None
    count: np.ndarray | None

    @classmethod
    def build(cls, refs: np.ndarray, cell: float) -> RefCells:
        refs = np.asarray(refs, dtype=float).reshape(-1, 2)
        cell = max(float(cell), 1e-9)
        lo = refs.min(axis=0) - cell
        rc = np.floor((refs - lo) / cell).astype(np.int64)
        nx, ny = int(rc[:, 0].max()) + 2, int(rc[:, 1].max()) + 2
        key = rc[:, 1] * nx + rc[:, 0]
        order = np.argsort(key, kind="stable")
        first = count = None
        if nx * ny <= MAX_REF_CELLS:
            count = np.bincount(key, minlength=nx * ny)
            first = np.cumsum(count) - count
        return cls(lo, cell, nx, ny, key, order, first, count)


def near_refs(points: np.ndarray, refs: np.ndarray, reach, kernel: str = "auto",
              cells: RefCells | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``(point, ref)`` within ``reach`` of each other (``reach``: a number or one per ref).

    The refs binned in cells of side ``max(reach)`` (:class:`RefCells`; or
    ``cells``, built for these refs with a side at least ``max(reach)``);
    each point tests the refs of its cell and the 8 adjacent,
    ``dx² + dy² <= reach²``. Compiled (:func:`near_refs_loops`) when numba
    is installed and the cell table is dense; the pairs are the same,
    ordered by point.
    """
    points = np.ascontiguousarray(points, dtype=float).reshape(-1, 2)
    refs = np.ascontiguousarray(refs, dtype=float).reshape(-1, 2)
    reach = np.broadcast_to(np.asarray(reach, dtype=float), (len(refs),))
    if len(points) == 0 or len(refs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    if cells is None or cells.cell < float(reach.max()):
        cells = RefCells.build(refs, float(reach.max()))
    reach2 = np.ascontiguousarray(reach * reach)
    if cells.first is not None and backend(kernel) == "numba":
        kernel_ = _near_refs_compiled.parallel if len(points) >= PARALLEL_MIN else _near_refs_compiled
        return kernel_(points, refs, reach2, float(cells.lo[0]), float(cells.lo[1]), cells.cell,
                       cells.nx, cells.ny, cells.first, cells.count, cells.order)
    p, r = _cell_candidates(points, cells.lo, cells.cell, cells.nx, cells.ny, cells.key, cells.order)
    dx = points[p, 0] - refs[r, 0]
    dy = points[p, 1] - refs[r, 1]
    keep = dx * dx + dy * dy <= reach2[r]
    p, r = p[keep], r[keep]
    by_point = np.argsort(p, kind="stable")
    return p[by_point], r[by_point]


def _cell_candidates(points, lo, cell, nx, ny, key, order) -> tuple[np.ndarray, np.ndarray]:
    """``(point, ref)`` pairs of the refs in each point's cell and the 8 adjacent (binary search on the keys)."""
    sorted_keys = key[order]
    pc = np.floor((points - lo) / cell).astype(np.int64)
    rows, cols = [], []
    for ox in (-1, 0, 1):
        for oy in (-1, 0, 1):
            cx, cy = pc[:, 0] + ox, pc[:, 1] + oy
            ok = (cx >= 0) & (cx < nx) & (cy >= 0) & (cy < ny)
            k = np.where(ok, cy * nx + cx, -1)
            a = np.searchsorted(sorted_keys, k, side="left")
            n = np.where(ok, np.searchsorted(sorted_keys, k, side="right") - a, 0)
            total = int(n.sum())
            if total:
                rows.append(np.repeat(np.arange(len(points)), n))
                cols.append(order[np.repeat(a - (np.cumsum(n) - n), n) + np.arange(total)])
    if not rows:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(rows), np.concatenate(cols)


def near_refs_loops(points, refs, reach2, lo0, lo1, cell, nx, ny, first, count, order):
    """:func:`near_refs` over a dense cell table as loops: count each point's pairs, then write them.

    Each point is one iteration of both passes (its count, then its pairs
    from its offset in the prefix sum), so threads sharing the points
    return the same pairs in the same order.
    """
    n = points.shape[0]
    found = np.zeros(n + 1, dtype=np.int64)
    rows = np.empty(0, dtype=np.int64)
    cols = np.empty(0, dtype=np.int64)
    for write in range(2):
        for i in prange(n):
            cx = int(np.floor((points[i, 0] - lo0) / cell))
            cy = int(np.floor((points[i, 1] - lo1) / cell))
            k = 0
            at = found[i] if write else 0
            for x in range(cx - 1, cx + 2):
                for y in range(cy - 1, cy + 2):
                    if x < 0 or x >= nx or y < 0 or y >= ny:
                        continue
                    c = y * nx + x
                    for q in range(first[c], first[c] + count[c]):
                        m = order[q]
                        dx = points[i, 0] - refs[m, 0]
                        dy = points[i, 1] - refs[m, 1]
                        if dx * dx + dy * dy <= reach2[m]:
                            if write:
                                rows[at + k] = i
                                cols[at + k] = m
                            k += 1
            if not write:
                found[i + 1] = k
        if not write:
            for i in range(n):
                found[i + 1] += found[i]
            rows = np.empty(found[n], dtype=np.int64)
            cols = np.empty(found[n], dtype=np.int64)
    return rows, cols


_near_refs_compiled = njit_parallel(near_refs_loops)


def place_mover_edges(edges, refs, edge_mover, first, segs, ax, ay, ex, ey):
    """Moving edges at their movers' reference points, written into the buffers from row ``first`` on.

    ``segs[first + s] = edges[s] + refs[edge_mover[s]]``; the components
    ``a = segs[:, 0]`` and ``e = segs[:, 1] - segs[:, 0]`` of the placed
    edges (the placed end points, then their difference, as a numpy
    expression over ``segs`` computes them). Loops, compiled by numba.
    """
    for s in range(edges.shape[0]):
        k = edge_mover[s]
        q = first + s
        x0 = edges[s, 0, 0] + refs[k, 0]
        y0 = edges[s, 0, 1] + refs[k, 1]
        x1 = edges[s, 1, 0] + refs[k, 0]
        y1 = edges[s, 1, 1] + refs[k, 1]
        segs[q, 0, 0] = x0
        segs[q, 0, 1] = y0
        segs[q, 1, 0] = x1
        segs[q, 1, 1] = y1
        ax[q] = x0
        ay[q] = y0
        ex[q] = x1 - x0
        ey[q] = y1 - y0


_place_compiled = njit(place_mover_edges)


def place_mover_edges_numpy(edges, refs, edge_mover, first, segs, ax, ay, ex, ey):
    """:func:`place_mover_edges` as numpy expressions: the same numbers."""
    tail = segs[first:]
    np.add(edges, take_rows(refs, edge_mover)[:, None, :], out=tail)
    ax[first:] = tail[:, 0, 0]
    ay[first:] = tail[:, 0, 1]
    ex[first:] = tail[:, 1, 0] - tail[:, 0, 0]
    ey[first:] = tail[:, 1, 1] - tail[:, 0, 1]


def mover_pairs_loops(points, p, mv, first, sizes, ends, radius, exact):
    """:meth:`World._moving_pairs` after the movers' cell query as loops: the same pairs in the same order.

    ``(p, mv)`` are the (point, mover) pairs within reach, grouped by point;
    each point's movers are sorted (``mv`` is reordered in place), then
    every segment of each (``first[k]`` on, ``sizes[k]`` of them; end
    points ``ends`` ``(S, 4)``), kept with ``exact`` when within ``radius``
    by the arithmetic of :func:`~swarmshape.world.geometry.point_segment_distance`.
    Pairs come by point, then by segment (the numpy path's ``lexsort``).
    """
    q = 0
    while q < len(p):  # each point's movers in increasing order (a point has a few)
        e = q + 1
        while e < len(p) and p[e] == p[q]:
            e += 1
        for a in range(q + 1, e):
            v = mv[a]
            b = a - 1
            while b >= q and mv[b] > v:
                mv[b + 1] = mv[b]
                b -= 1
            mv[b + 1] = v
        q = e
    total = 0
    rows = np.empty(0, dtype=np.int64)
    segs = np.empty(0, dtype=np.int64)
    for write in range(2):
        m = 0
        for q in range(len(p)):
            px = points[p[q], 0]
            py = points[p[q], 1]
            k = mv[q]
            for s in range(first[k], first[k] + sizes[k]):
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
                    rows[m] = p[q]
                    segs[m] = s
                m += 1
        total = m
        if not write:
            rows = np.empty(total, dtype=np.int64)
            segs = np.empty(total, dtype=np.int64)
    return rows, segs


_mover_pairs_compiled = njit(mover_pairs_loops)


def merge_by_point_loops(pi, si, rows, segs, offset):
    """Two pair lists grouped by point merged into one, each point's first pairs first; ``segs`` + ``offset``.

    The order of a stable sort by point of the two lists concatenated
    (:meth:`World.query_segments`'s numpy path), in one pass.
    """
    n1, n2 = len(pi), len(rows)
    out_p = np.empty(n1 + n2, dtype=np.int64)
    out_s = np.empty(n1 + n2, dtype=np.int64)
    a = b = 0
    for k in range(n1 + n2):
        if b >= n2 or (a < n1 and pi[a] <= rows[b]):
            out_p[k] = pi[a]
            out_s[k] = si[a]
            a += 1
        else:
            out_p[k] = rows[b]
            out_s[k] = segs[b] + offset
            b += 1
    return out_p, out_s


_merge_compiled = njit(merge_by_point_loops)


@dataclass(frozen=True)
class MoverTable:
    """What does not change of many movers, as arrays (:func:`step_movers`, :func:`mover_velocities`).

    Attributes
    ----------
    waypoints
        ``(K, W, 2)`` each mover's waypoints, nan padded; ``count`` ``(K,)`` how many.
    speed, loop
        ``(K,)`` waypoint speed [m/s] and whether it loops.
    follows, velocity_rows
        Indices of the movers that follow waypoints, and of those driven by a constant velocity.
    base_lo, base_hi
        ``(K, 2)`` each shape's extent about its reference point.
    """

    waypoints: np.ndarray
    count: np.ndarray
    speed: np.ndarray
    loop: np.ndarray
    follows: np.ndarray
    velocity_rows: np.ndarray
    base_lo: np.ndarray
    base_hi: np.ndarray

    @classmethod
    def of(cls, movers) -> MoverTable:
        count = np.array([len(m.waypoints) if m.waypoints is not None else 0 for m in movers], dtype=np.int64)
        table = np.full((len(movers), max(1, int(count.max(initial=0))), 2), np.nan)
        for k, m in enumerate(movers):
            if count[k]:
                table[k, :count[k]] = m.waypoints
        follows = np.array([k for k, m in enumerate(movers) if m.velocity is None and m.waypoints is not None],
                           dtype=np.int64)
        moved = np.array([k for k, m in enumerate(movers) if m.velocity is not None], dtype=np.int64)
        lo = np.array([m.base.min(axis=0) for m in movers], dtype=float).reshape(-1, 2)
        hi = np.array([m.base.max(axis=0) for m in movers], dtype=float).reshape(-1, 2)
        return cls(table, count, np.array([m.speed for m in movers], dtype=float),
                   np.array([m.loop for m in movers], dtype=bool), follows, moved, lo, hi)


def step_movers(movers, dt: float, bounds: tuple[float, float, float, float], table: MoverTable,
                refs: np.ndarray, nexts: np.ndarray) -> None:
    """:meth:`MovingObstacle.step` of many movers at once, as arrays.

    The same rule as the method, written over arrays (the distances' last
    bits may differ from the method's scalar norm). ``table`` is
    :meth:`MoverTable.of` of ``movers``; ``refs`` and ``nexts`` the arrays
    the movers share (:meth:`MovingObstacle.share`), updated in place.
    """
    _bounce_movers(movers, table, refs, dt, bounds)
    idx = table.follows
    if not len(idx):
        return
    wp, count, loop = table.waypoints[idx], table.count[idx], table.loop[idx]
    ref, nxt = refs[idx], nexts[idx]
    budget = table.speed[idx] * dt
    active = budget > 1e-12
    rows = np.arange(len(idx))
    while active.any():
        wrap = active & (nxt >= count)
        active &= ~(wrap & ~loop)
        nxt[wrap & loop] = 0
        d = wp[rows, np.minimum(nxt, count - 1)] - ref
        n = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        arrive = active & (n <= budget)
        part = active & ~arrive
        ref[arrive] = wp[rows[arrive], nxt[arrive]]
        budget[arrive] -= n[arrive]
        nxt[arrive] += 1
        ref[part] += d[part] / n[part, None] * budget[part, None]
        budget[part] = 0.0
        active &= budget > 1e-12
    refs[idx] = ref
    nexts[idx] = nxt


def _bounce_movers(movers, table: MoverTable, refs: np.ndarray, dt: float, bounds) -> None:
    """The constant-velocity movers' step of :meth:`MovingObstacle.step` as arrays: move, then bounce off
    their bounds (the same arithmetic: a shape's extent is its base's plus the reference point)."""
    rows = table.velocity_rows
    if not len(rows):
        return
    vel = np.array([movers[k].velocity for k in rows], dtype=float)
    box = np.array([movers[k].bounds if movers[k].bounds is not None else bounds for k in rows], dtype=float)
    ref = refs[rows] + vel * dt
    lo = table.base_lo[rows] + ref
    hi = table.base_hi[rows] + ref
    flipped = np.zeros(len(rows), dtype=bool)
    for axis in (0, 1):
        low = (lo[:, axis] < box[:, axis]) & (vel[:, axis] < 0)
        high = ~low & (hi[:, axis] > box[:, axis + 2]) & (vel[:, axis] > 0)
        ref[low, axis] += 2 * (box[low, axis] - lo[low, axis])
        ref[high, axis] -= 2 * (hi[high, axis] - box[high, axis + 2])
        vel[low | high, axis] = -vel[low | high, axis]
        flipped |= low | high
    refs[rows] = ref
    for q in np.flatnonzero(flipped):
        movers[rows[q]].velocity[:] = vel[q]


def mover_velocities(movers, table: MoverTable, refs: np.ndarray, nexts: np.ndarray) -> np.ndarray:
    """``(K, 2)`` :meth:`MovingObstacle.current_velocity` of many movers at once (arguments as :func:`step_movers`)."""
    out = np.zeros((len(movers), 2))
    count = table.count
    rows = np.flatnonzero((count > 0) & (nexts < count))
    d = table.waypoints[rows, nexts[rows]] - refs[rows]
    n = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    out[rows] = np.where(n[:, None] > 0, d / np.maximum(n, 1e-300)[:, None] * table.speed[rows, None], 0.0)
    for k in table.velocity_rows:
        out[k] = movers[k].velocity
    return out
