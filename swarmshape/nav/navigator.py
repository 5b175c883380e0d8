"""``Route``: the swarm's shared occupancy map and the routes every strategy follows.

One ``Route`` per mission, fed every replan with the whole swarm's
readings (:meth:`Route.observe`); planners ask it where to head
(:meth:`Route.toward`). Where the straight line to the goal crosses no
known obstacle the answer is the goal itself — the thesis's behaviour,
unchanged in open space — and elsewhere it is the farthest point, at most
``lookahead`` along the descent of the navigation function
(:mod:`swarmshape.nav.route`), that is seen with every point before it.
The navigation functions are rebuilt at most every ``period`` seconds while
the map changes, and at once when a route in use runs into a newly sensed
obstacle.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from typing import Any

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from ..limits import MAX_INT, short_repr
from ..registry import Parameters, check_keyword_params
from .occupancy import MAX_MAP_CELLS, grid_for, occupied, ray_cells, update_log_odds
from .route import (
    MIN_SPEED_FRACTION,
    block_mean,
    block_min,
    clearance,
    coarsen,
    descend,
    farthest_visible,
    join_cells,
    navigation_field,
    navigation_speed,
    nearest_finite,
    segment_clear,
    segment_cost,
)

__all__ = ["Route", "make_route", "route_problems"]

#: Navigation functions kept at once (one per goal set: the targets, a sub-swarm's own target, ...).
MAX_FIELDS = 8
#: Points whose line-of-sight test or line cost runs in one batch (bounds the samples held in memory).
LOS_BATCH = 512
#: Cells beyond the soft clearance up to which the map's clearance is computed exactly: two, so that a
#: distance read as inf (beyond the reach) is still at least ``soft`` after the half-cell shift of ``_build``.
CLEARANCE_REACH_CELLS = 2
#: A block of the map counts as known when this fraction of its cells has evidence.
KNOWN_FRACTION = 0.5
#: Relative slack of :meth:`Route._shortcut_pays`: first-order fast marching is exact along plane waves and
#: overestimates a point source's cost by a few per cent near it, and a route's cost is read at its cell.
SHORTCUT_SLACK = 0.05
#: Cells of slack of :meth:`Route._shortcut_pays` (at the unknown cells' price): the point's offset in its
#: cell, the goal's 1.5-cell disc of zero cost, and the line's sampling at half cells.
SHORTCUT_SLACK_CELLS = 2.0
#: A line's cost counts as its length within this factor (the midpoint sum's rounding).
FULL_SPEED_ROUNDING = 1.0 + 1e-9
#: Evidence of occupied cells kept when no route reaches the goal (the map's old evidence is doubted).
DOUBT_FACTOR = 0.5
#: A hit in a cell whose evidence says free by at least this many more crossings than hits (log-odds at or
#: below this many ``l_free``) is a moving obstacle's face: a wall's cells are hit more often than a grazing ray
#: crosses them, so they seldom gather that much free evidence (and such a cell is hit alone: :func:`paired_cells`).
MOVER_FREE_SCANS = 5
#: Seconds the cells where a moving obstacle was seen are remembered (:meth:`Route.moving_points`).
MOVER_MEMORY = 1.0
#: Shortest time between the two scans a moving obstacle's velocity is estimated from [s]: two replans of
#: the default period, so that a mover of a third of the swarm's speed has crossed a cell of a body radius.
MOVER_BASELINE = 0.5
#: Cells round each cell of a moving obstacle's face whose velocities are averaged (:func:`face_mean`): a
#: metre at the default cell of a body radius, the size of the smallest generated movers.
MOVER_FACE_CELLS = 5
#: A moving obstacle's face is matched between those scans only within this many times the swarm's top
#: speed of travel (movers faster than that are not told from two different faces).
MOVER_MATCH_SPEED = 2.0
#: Cells round the cells where moving obstacles were seen within which the route looks for their bodies and
#: trails (:meth:`Route.without_movers`): 10 m at the default cell of a body radius, a generated mover's
#: size and the trail a mover of the swarm's speed leaves in one fade half-life.
MOVER_WINDOW_CELLS = 50



class Route(Parameters):
    """The shared occupancy map and the routes to the goals over it.

    Parameters
    ----------
    cell
        Map cell side [length units]; default the body radius. Coarsened so
        the map holds at most ``max_cells`` cells.
    unknown_cost
        Cost factor of crossing unknown cells (>= 1; 1: unknown is as good as free).
    margin
        Clearance beyond the body radius a route keeps from occupied cells;
        default one body radius (the generator's passability test asks for 3).
    keep_clear
        Clearance above which a cell costs nothing extra; default ``3 r^s``:
        routes keep to the middle of passages narrower than that. Without
        it, the radius of the region a planner moves along the route
        (:meth:`reset`'s ``region_radius``), where larger, is room the route
        would like: the speed ramps up to half of it (where the region's
        squeeze is easy) and rises by a tenth from there to it
        (:func:`~swarmshape.nav.route.navigation_speed`'s ``room``).
    period
        Seconds between rebuilds of the navigation functions while the map changes.
    lookahead
        How far along the route the waypoint lies; default the sensing range.
    fade
        Half-life [s] of the occupied evidence of cells where something moved.
    l_occ, l_free, l_max
        Log-odds added by a hit, by a ray crossing (< 0), and the clamp ``±l_max``.
    max_cells
        Largest map (cells).
    route_cells
        Largest navigation grid (cells); the map is pooled in blocks to fit.
    max_rays
        Most rays whose free space one update traces (a larger swarm's agents
        take turns; every hit is marked each update).
    """

    def __init__(
        self,
        *,
        cell: float | None = None,
        unknown_cost: float = 2.0,
        margin: float | None = None,
        keep_clear: float | None = None,
        period: float = 1.0,
        lookahead: float | None = None,
        fade: float = 10.0,
        l_occ: float = 0.85,
        l_free: float = -0.4,
        l_max: float = 3.5,
        max_cells: int = MAX_MAP_CELLS,
        route_cells: int = 65_536,
        max_rays: int = 20_000,
    ):
        self.cell = cell
        self.unknown_cost = unknown_cost
        self.margin = margin
        self.keep_clear = keep_clear
        self.period = period
        self.lookahead = lookahead
        self.fade = fade
        self.l_occ = l_occ
        self.l_free = l_free
        self.l_max = l_max
        self.max_cells = max_cells
        self.route_cells = route_cells
        self.max_rays = max_rays

    # ------------------------------------------------------------------ params
    def validate(self) -> list[str]:
        p = self.get_params()
        problems = []
        for name in ("cell", "margin", "keep_clear", "lookahead", "period", "fade", "l_occ", "l_max", "unknown_cost"):
            v = p[name]
            if v is None and name in ("cell", "margin", "keep_clear", "lookahead"):
                continue
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                problems.append(f"{name}: must be a finite number, got {short_repr(v)}")
            elif v < 0 or (v == 0 and name not in ("margin", "fade")):
                problems.append(f"{name}: must be > 0, got {short_repr(v)}")
        v = p["l_free"]
        if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v < 0):
            problems.append(f"l_free: must be a negative number, got {short_repr(v)}")
        if not problems and self.unknown_cost < 1:
            problems.append(f"unknown_cost: must be >= 1, got {short_repr(self.unknown_cost)}")
        for name in ("max_cells", "route_cells", "max_rays"):
            v = p[name]
            if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= min(MAX_INT, 2**26):
                problems.append(f"{name}: must be an integer in [16, {2**26}], got {short_repr(v)}")
        return problems

    # ------------------------------------------------------------------- reset
    def reset(self, context, region_radius: float | None = None) -> None:
        """An empty map over the mission's arena (a :class:`~swarmshape.runtime.MissionContext`).

        ``region_radius`` [length units] is the radius of the region a
        planner moves along the route (its centre follows the waypoints):
        without ``keep_clear``, the route's speed keeps rising up to that
        clearance (by a tenth from half of it on), so the centre's way runs
        that far from walls where the space allows, and a passage the region
        squeezes through easily is not traded for a long way round
        (docs/interpretation.md, "The route").
        """
        body = float(context.body_radius)
        self.spec_ = grid_for(context.bounds, float(self.cell or body), self.max_cells)
        self.log_odds_ = np.zeros(self.spec_.shape, dtype=np.float32)
        self.seen_ = np.zeros(self.spec_.shape, dtype=bool)
        self.dynamic_ = np.zeros(self.spec_.shape, dtype=bool)
        self.last_hit_ = np.zeros(self.spec_.shape, dtype=np.float32)
        self.factor_ = max(1, math.ceil(math.sqrt(self.spec_.size / self.route_cells)))
        self.coarse_ = coarsen(self.spec_, self.factor_)
        self.hard_ = body + float(self.margin if self.margin is not None else body)
        soft = 3.0 * context.repulsion_radius if self.keep_clear is None else self.keep_clear
        self.soft_ = max(float(soft), self.hard_ + self.coarse_.cell)
        # the planner's region, where wider, only as room the route would like (none with a keep_clear given)
        room = float(region_radius or 0.0) if self.keep_clear is None else 0.0
        self.room_ = room if room > self.soft_ else None
        self.los_clear_ = body  # a straight line is blocked where it passes within a body radius of an occupied cell
        self.look_ = float(self.lookahead if self.lookahead is not None else context.range_max)
        self.range_ = (float(context.range_min), float(context.range_max))
        self.body_ = body
        self.max_speed_ = float(context.max_speed)
        self.speed_: np.ndarray | None = None
        self.los_ok_: np.ndarray | None = None
        self.fields_: OrderedDict[tuple, tuple[np.ndarray, tuple[np.ndarray, ...]]] = OrderedDict()
        self.changed_ = True
        self.built_at_ = -math.inf
        self.t_ = 0.0  # time of the last observation [s]
        self.movers_: list[tuple[float, np.ndarray]] = []  # (time, cell centres) of moving obstacles seen
        self.mover_motion_: tuple[np.ndarray, np.ndarray] | None = None  # movers() since the last scan
        self.stats_ = {"map_updates": 0, "route_builds": 0, "route_fields": 0, "route_blocked": 0,
                       "map_time": 0.0, "route_time": 0.0}

    # ----------------------------------------------------------------- observe
    def observe(self, obs) -> None:
        """Add one observation's readings (every agent, every ray) to the map."""
        from ..control.pooling import UsableReadings, usable_readings

        t0 = time.perf_counter()
        u = obs.usable
        if not (isinstance(u, UsableReadings) and u.range_limits == self.range_ and u.body_radius == self.body_):
            u = usable_readings(obs, self.range_, self.body_)
        alive = np.asarray(obs.alive, dtype=bool)
        angles = obs.ray_angles
        if angles is None:  # directions of the hits only: misses tell nothing
            rel = obs.hit_points - obs.positions[:, None, :]
            angles = np.arctan2(rel[..., 1], rel[..., 0])
        idx = np.flatnonzero(alive)
        free, occ = ray_cells(self.spec_, obs.positions[idx], np.asarray(angles)[idx], obs.ranges[idx],
                              u.mask[idx], *self.range_, trace=self._traced(len(idx), obs.ranges.shape[1]))
        touched = np.concatenate([free, occ])
        before = self._occupied_at(touched, obs.t)
        self._note_movers(occ, float(obs.t))
        update_log_odds(self.log_odds_, self.seen_, self.dynamic_, self.last_hit_, free, occ, float(obs.t),
                        l_free=float(self.l_free), l_occ=float(self.l_occ), l_min=-float(self.l_max),
                        l_max=float(self.l_max))
        if len(touched) and np.any(before != self._occupied_at(touched, obs.t)):
            self.changed_ = True
        self.t_ = float(obs.t)
        self.stats_["map_updates"] += 1
        self.stats_["map_time"] += time.perf_counter() - t0

    def _note_movers(self, occ: np.ndarray, t: float) -> None:
        """Remember this scan's hits that the map was sure were free (before it adds the scan), in pairs."""
        sure_free = self.log_odds_.reshape(-1)[occ] <= MOVER_FREE_SCANS * float(self.l_free)
        cells = paired_cells(occ[sure_free], self.spec_.shape)
        iy, ix = np.divmod(cells, self.spec_.shape[1])
        self.movers_ = [(u, p) for u, p in self.movers_ if t - u < MOVER_MEMORY] + [(t, self.spec_.centres(iy, ix))]
        self.mover_motion_ = None  # every planner sharing the map asks after this scan: estimated once

    def moving_points(self) -> np.ndarray:
        """``(P, 2)`` centres of the cells where a moving obstacle was seen in the last ``MOVER_MEMORY`` seconds.

        A cell counts when a hit lands where the map had gathered at least
        ``MOVER_FREE_SCANS`` crossings' more free evidence than hits, next to
        another such hit of the same scan (:func:`paired_cells`): what lies
        there now came after the swarm had seen the place empty. A
        moving obstacle's face that comes toward the swarm is seen this way;
        one that moves away uncovers cells the map held occupied, and is not.
        """
        if not self.movers_:
            return np.zeros((0, 2))
        return np.vstack([p for _, p in self.movers_])

    def movers(self) -> tuple[np.ndarray, np.ndarray]:
        """Where moving obstacles were seen and how fast they move: ``(points (P, 2), velocities (P, 2))``.

        The latest scan's cells of :meth:`moving_points`, each with the
        velocity of its face: the displacement from the nearest such cell of
        a scan at least ``MOVER_BASELINE`` earlier, over the time between
        them (a face seen head on moves along its normal), averaged over the
        cells of the face within ``MOVER_FACE_CELLS`` cells (a cell's match
        is off by up to a cell sideways, a face's ends to opposite sides). A cell with no
        match within ``MOVER_MATCH_SPEED`` times the top speed has a NaN
        velocity; with no such earlier scan every remembered cell is
        returned, with NaN velocities.
        """
        if self.mover_motion_ is None:
            self.mover_motion_ = self._mover_motion()
        return self.mover_motion_

    def _mover_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`movers` computed from the remembered scans."""
        seen = [(u, p) for u, p in self.movers_ if len(p)]
        if not seen:
            return np.zeros((0, 2)), np.zeros((0, 2))
        t1, p1 = seen[-1]
        earlier = [(u, p) for u, p in seen if t1 - u >= MOVER_BASELINE - 1e-9]
        if not earlier:
            pts = np.vstack([p for _, p in seen])
            return pts, np.full(pts.shape, np.nan)
        t0, p0 = earlier[0]
        dt = t1 - t0
        dist, k = cKDTree(p0).query(p1, distance_upper_bound=MOVER_MATCH_SPEED * self.max_speed_ * dt)
        raw = np.full(p1.shape, np.nan)
        ok = np.isfinite(dist)
        raw[ok] = (p1[ok] - p0[k[ok]]) / dt
        return p1, face_mean(p1, raw, MOVER_FACE_CELLS * self.spec_.cell)

    def _occupied_now(self, t: float) -> np.ndarray:
        return occupied(self.log_odds_, self.dynamic_, self.last_hit_, t, self.fade)

    def _occupied_at(self, cells: np.ndarray, t: float) -> np.ndarray:
        """Whether each of the flat ``cells`` is believed occupied now."""
        return occupied(self.log_odds_.reshape(-1)[cells], self.dynamic_.reshape(-1)[cells],
                        self.last_hit_.reshape(-1)[cells], t, self.fade)

    def without_movers(self, occ: np.ndarray) -> np.ndarray:
        """``occ`` less the cells of moving obstacles: what the route plans over.

        A moving obstacle's cells are the occupied cells marked dynamic (seen
        free before they were hit) that are 8-connected to a cell next to
        one where a mover was seen (:meth:`moving_points`), within
        :data:`MOVER_WINDOW_CELLS` of those: its face, its sides and the
        trail it leaves while the evidence fades. A route round a mover runs
        along its lane as the mover moves on; the region keeps out of the
        mover's way itself (docs/interpretation.md, "A region keeps out of a
        moving obstacle's way"). A new array when anything is removed.
        """
        pts = self.moving_points()
        if len(pts) == 0:
            return occ
        iy, ix = self.spec_.clamped(pts)
        ny, nx = occ.shape
        y0, y1 = max(int(iy.min()) - MOVER_WINDOW_CELLS, 0), min(int(iy.max()) + MOVER_WINDOW_CELLS + 1, ny)
        x0, x1 = max(int(ix.min()) - MOVER_WINDOW_CELLS, 0), min(int(ix.max()) + MOVER_WINDOW_CELLS + 1, nx)
        body = occ[y0:y1, x0:x1] & self.dynamic_[y0:y1, x0:x1]
        labels, count = ndimage.label(body, structure=np.ones((3, 3), dtype=bool))
        if count == 0:
            return occ
        seen = np.zeros(body.shape, dtype=bool)
        seen[iy - y0, ix - x0] = True
        near = ndimage.binary_dilation(seen, structure=np.ones((3, 3), dtype=bool))
        movers = np.zeros(count + 1, dtype=bool)
        movers[labels[near]] = True
        movers[0] = False
        if not movers.any():
            return occ
        out = occ.copy()
        out[y0:y1, x0:x1] &= ~movers[labels]
        return out

    def _traced(self, n: int, rays: int) -> np.ndarray | None:
        """Agents whose rays are traced this update: all, or a rotating share of ``max_rays`` rays.

        Every agent's hits mark the map each update; with more than
        ``max_rays`` rays, the free space along them is traced for one of
        ``k`` interleaved agent subsets per update, each in turn, so a dense
        swarm's update costs at most ``max_rays`` rays (its neighbours' rays
        cross the same cells).
        """
        if n * rays <= self.max_rays:
            return None
        k = math.ceil(n * rays / self.max_rays)
        return (np.arange(n) % k) == (self.stats_["map_updates"] % k)

    # ------------------------------------------------------------------- build
    def _build(self, t: float) -> None:
        """Clearance, speed and line-of-sight grids of the map as it is now; the old fields dropped."""
        t0 = time.perf_counter()
        occ = self.without_movers(self._occupied_now(t))
        # the speed is flat beyond the soft clearance: farther distances are not needed
        reach = max(self.soft_, self.room_ or 0.0) + CLEARANCE_REACH_CELLS * self.spec_.cell
        clear = block_min(clearance(occ, self.spec_.cell, reach=reach), self.factor_) - 0.5 * self.spec_.cell
        known = block_mean(self.seen_, self.factor_) >= KNOWN_FRACTION
        self.speed_ = navigation_speed(clear, known, self.hard_, self.soft_, float(self.unknown_cost), self.room_)
        self.los_ok_ = clear >= self.los_clear_
        self.sight_ok_ = self.speed_ > 0
        self.open_ = ~occ
        self.fields_.clear()
        self.changed_ = False
        self.built_at_ = t
        self.stats_["route_builds"] += 1
        self.stats_["route_time"] += time.perf_counter() - t0

    def _field(self, goals: np.ndarray):
        """The navigation function toward ``goals`` and its nearest-finite-cell lookup and distance (cached)."""
        iy, ix = self.coarse_.clamped(goals)
        key = tuple(sorted(zip(iy.tolist(), ix.tolist(), strict=True)))
        if key in self.fields_:
            self.fields_.move_to_end(key)
            return self.fields_[key]
        t0 = time.perf_counter()
        field = navigation_field(self.coarse_, self.speed_, goals)
        entry = (field, nearest_finite(field))
        self.fields_[key] = entry
        while len(self.fields_) > MAX_FIELDS:
            self.fields_.popitem(last=False)
        self.stats_["route_fields"] += 1
        self.stats_["route_time"] += time.perf_counter() - t0
        return entry

    @property
    def route_grid_cells(self) -> int:
        """Cells of the navigation grid (the map pooled in blocks to at most ``route_cells``)."""
        return int(self.coarse_.size)

    def invalidate(self) -> None:
        """Rebuild the grids and navigation functions at the next query, whatever the period."""
        self.speed_ = None

    def field_for(self, goals: np.ndarray) -> np.ndarray:
        """The navigation function toward ``goals`` on the navigation grid (``inf`` where unreachable)."""
        if self.speed_ is None:
            self._build(self.t_)
        return self._field(np.asarray(goals, dtype=float).reshape(-1, 2))[0]

    def costs(self, point: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """``(K,)`` route cost from ``point`` to each of ``goals`` on the map as it stands [length units].

        One navigation function toward ``point`` (cached as :meth:`toward`'s
        are), read at every goal: the travel cost is the same both ways on
        the map's isotropic speed, so any number of goals costs one fast
        march. ``inf`` where no route joins them. The map is not doubted
        when one is missing (:meth:`toward` does that for the goal it heads for).
        """
        if self.speed_ is None:
            self._build(self.t_)
        field, (niy, nix, _) = self._field(np.asarray(point, dtype=float).reshape(1, 2))
        iy, ix = self.coarse_.clamped(np.asarray(goals, dtype=float).reshape(-1, 2))
        return field[niy[iy, ix], nix[iy, ix]].astype(float)

    # ------------------------------------------------------------------ toward
    def toward(self, points: np.ndarray, goals: np.ndarray, t: float | None = None):
        """Where each point should head to reach the nearest of ``goals``.

        Parameters
        ----------
        points
            ``(P, 2)`` positions (region centres or agents).
        goals
            ``(K, 2)`` goal points; the route leads to the nearest by route cost.
        t
            Time [s] (default: the last observation's).

        Returns
        -------
        waypoints
            ``(P, 2)``: the nearest goal where the straight line to it is
            clear and costs no more than the route (:meth:`_shortcut_pays`),
            else the farthest point of the route, at most ``lookahead`` along
            it, seen over passable cells with every point before it.
        remaining
            ``(P,)`` route cost to the goal [length units at full speed];
            the straight distance where the line is taken.
        routed
            ``(P,)`` bool: the waypoint comes from the route.
        """
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        g = np.asarray(goals, dtype=float).reshape(-1, 2)
        t = self.t_ if t is None else float(t)
        if self.speed_ is None or (self.changed_ and t - self.built_at_ >= self.period):
            self._build(t)
        d = np.linalg.norm(p[:, None, :] - g[None, :, :], axis=2)
        nearest = g[np.argmin(d, axis=1)]
        wp, remaining = nearest.copy(), d.min(axis=1)
        clear = self._los(p, nearest)
        if clear.any():
            clear[clear] = self._shortcut_pays(p[clear], nearest[clear], g)
        routed = np.zeros(len(p), dtype=bool)
        if clear.all():
            return wp, remaining, routed
        wp_r, rem_r, ok = self._descend(p[~clear], g)
        if self.changed_ and not self._los(p[~clear][ok], wp_r[ok]).all():
            self._build(t)  # the route runs into something just sensed: rebuild now
            wp_r, rem_r, ok = self._descend(p[~clear], g)
        if not ok.any():
            self._doubt()
        idx = np.flatnonzero(~clear)[ok]
        wp[idx], remaining[idx], routed[idx] = wp_r[ok], rem_r[ok], True
        return wp, remaining, routed

    def line_clear(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Whether each straight segment ``a[k] → b[k]`` keeps a body radius from every known obstacle."""
        if self.los_ok_ is None:
            self._build(self.t_)
        return self._los(np.asarray(a, dtype=float).reshape(-1, 2), np.asarray(b, dtype=float).reshape(-1, 2))

    def _los(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        out = np.ones(len(a), dtype=bool)
        for s in range(0, len(a), LOS_BATCH):
            out[s : s + LOS_BATCH] = segment_clear(self.coarse_, self.los_ok_, a[s : s + LOS_BATCH],
                                                   b[s : s + LOS_BATCH])
        return out

    def _shortcut_pays(self, p: np.ndarray, ends: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """Whether each clear straight line ``p[k] → ends[k]`` costs no more than the route from ``p[k]``.

        Both are priced on the map's speeds (:func:`~swarmshape.nav.route.segment_cost`
        and the navigation function), so a line over unknown cells or close
        along a wall is taken only where no known way is cheaper: a line that
        reads clear over unknown cells from one point and crosses a known
        cell from the next would otherwise swap the heading between the goal
        and the route's way at every replan. A point with no route keeps its
        clear line. The slack covers the fast march's error (at most
        :data:`SHORTCUT_SLACK` of the cost) and the offset of the point in
        its cell and of the goal's disc (:data:`SHORTCUT_SLACK_CELLS` cells at
        the unknown cells' price). A line at full speed all along costs its
        length, which no route undercuts: it is taken without the navigation
        function (none is computed when every line is such).
        """
        floor = MIN_SPEED_FRACTION / float(self.unknown_cost)
        line = np.concatenate([segment_cost(self.coarse_, self.speed_, p[s : s + LOS_BATCH], ends[s : s + LOS_BATCH],
                                            floor) for s in range(0, len(p), LOS_BATCH)])
        pays = line <= np.linalg.norm(ends - p, axis=1) * FULL_SPEED_ROUNDING  # full speed all along: none cheaper
        if pays.all():
            return pays
        field, (niy, nix, _) = self._field(goals)
        iy, ix = self.coarse_.clamped(p[~pays])
        route = field[niy[iy, ix], nix[iy, ix]].astype(float)
        slack = SHORTCUT_SLACK * route + SHORTCUT_SLACK_CELLS * self.coarse_.cell * float(self.unknown_cost)
        pays[~pays] = ~np.isfinite(route) | (line[~pays] <= route + slack)
        return pays

    def _descend(self, p: np.ndarray, goals: np.ndarray):
        """Waypoints down the navigation function from ``p`` (string-pulled); ``ok`` False where no route exists."""
        field, (_, _, gap) = self._field(goals)
        iy, ix = self.coarse_.clamped(p)
        # a start inside an obstacle's margin joins the route at the cheapest
        # passable cell within that reach; one farther away is cut off from the goal (no route)
        cell = self.coarse_.cell
        ok = gap[iy, ix] * cell <= self.hard_ + 2.0 * cell
        iy, ix = join_cells(field, iy, ix, math.ceil(self.hard_ / cell) + 2, cell,
                            visible=lambda k, cy, cx: self._sees(p[k], cy, cx))
        steps = max(1, math.ceil(self.look_ / self.coarse_.cell))
        ry, rx = descend(field, iy, ix, steps)
        path = self.coarse_.centres(ry.ravel(), rx.ravel()).reshape(len(p), steps + 1, 2)
        far = farthest_visible(self.coarse_, self.sight_ok_, p, path, skip=self.hard_)
        return path[np.arange(len(p)), far], field[iy, ix], ok

    def _sees(self, p: np.ndarray, cy: np.ndarray, cx: np.ndarray) -> np.ndarray:
        """Whether the straight line from each point ``p[k]`` to the centre of each coarse cell ``(cy[k], cx[k])``
        crosses no occupied cell of the map (bool, the shape of ``cy``)."""
        b = self.coarse_.centres(cy.ravel(), cx.ravel())
        a = np.repeat(p, cy.shape[1], axis=0)
        return segment_clear(self.spec_, self.open_, a, b).reshape(cy.shape)

    def _doubt(self) -> None:
        """No route reaches the goal: the map's occupied evidence is halved and the grids rebuilt soon."""
        pos = self.log_odds_ > 0
        self.log_odds_[pos] *= DOUBT_FACTOR
        self.changed_ = True
        self.stats_["route_blocked"] += 1

    # ----------------------------------------------------------------- outputs
    def arrays(self) -> dict[str, np.ndarray]:
        """The map for ``map.npz``: log-odds (float16), evidence mask, origin, cell, and occupied cells now."""
        t = self.t_
        return {
            "log_odds": self.log_odds_.astype(np.float16),
            "seen": self.seen_.copy(),
            "occupied": self._occupied_now(t),
            "origin": np.asarray(self.spec_.origin, dtype=float),
            "cell": np.asarray(self.spec_.cell, dtype=float),
        }

    def report(self) -> dict[str, Any]:
        """Map and route figures for ``summary.json`` (reproducible: no wall-clock figure, see :meth:`timings`)."""
        s = self.stats_
        return {
            "map_cell": float(self.spec_.cell),
            "map_cells": int(self.spec_.size),
            "map_known_fraction": float(self.seen_.mean()),
            "map_updates": int(s["map_updates"]),
            "route_fields": int(s["route_fields"]),
            "route_blocked": int(s["route_blocked"]),
        }

    def timings(self) -> dict[str, float]:
        """Wall-clock cost so far [ms]: mean map update, mean grid rebuild or navigation function."""
        s = self.stats_
        builds = s["route_builds"] + s["route_fields"]
        return {"map_update_ms_mean": 1e3 * s["map_time"] / max(1, s["map_updates"]),
                "route_build_ms_mean": 1e3 * s["route_time"] / max(1, builds),
                "map_update_ms_total": 1e3 * s["map_time"], "route_ms_total": 1e3 * s["route_time"]}


def face_mean(points: np.ndarray, values: np.ndarray, radius: float) -> np.ndarray:
    """Each row of ``values`` ``(P, 2)`` replaced by the mean of the finite rows whose ``points`` lie within ``radius``.

    NaN where none does.
    """
    out = np.full(values.shape, np.nan)
    ok = np.isfinite(values[:, 0])
    if not ok.any():
        return out
    tree = cKDTree(points[ok])
    for i, near in enumerate(tree.query_ball_point(points, radius)):
        if near:
            out[i] = values[ok][near].mean(axis=0)
    return out


def paired_cells(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The flat ``cells`` with another of them among their eight neighbours (grid ``shape = (ny, nx)``).

    A moving obstacle's face enters several cells at once; a wall's cell
    that a grazing ray had crossed often enough is hit alone.
    """
    cells = np.asarray(cells, dtype=np.int64)
    if len(cells) < 2:
        return cells[:0]
    ny, nx = shape
    iy, ix = np.divmod(cells, nx)
    paired = np.zeros(len(cells), dtype=bool)
    for oy in (-1, 0, 1):
        for ox in (-1, 0, 1):
            if oy == 0 and ox == 0:
                continue
            y, x = iy + oy, ix + ox
            inside = (y >= 0) & (y < ny) & (x >= 0) & (x < nx)
            paired |= inside & np.isin(y * nx + x, cells)
    return cells[paired]


def route_problems(spec) -> list[str]:
    """``route.name: reason`` problems of a strategy's ``route`` parameter (true, false or a mapping)."""
    if isinstance(spec, bool):
        return []
    if not isinstance(spec, dict):
        return [f"route: must be true, false or a mapping of route options, got {short_repr(spec)}"]
    problems = check_keyword_params(Route, spec, "route")
    if problems:
        return problems
    return [f"route.{p}" for p in Route(**spec).validate()]


def make_route(spec) -> Route | None:
    """The :class:`Route` a strategy's ``route`` parameter asks for (None for ``false``)."""
    if spec is False or spec is None:
        return None
    return Route() if spec is True else Route(**spec)
