"""Strategy ``split_merge``: sub-swarms at forks, leaders, and rejoining (Chapter 6).

Every (sub-)swarm is a *group* with one leader. The leader's obstacle
avoidance controller (OAC) is Chapter 4's global planner — one
:class:`~swarmshape.control.ellipse.EllipseStrategy` per group, fed only its
members' sensing — and every member runs the convergence controller (CC), the
Chapter 4 local controller towards its group's region.

At each replan (:meth:`SplitMergeStrategy.plan`):

1. each group's planner moves its region (waypoint first, then its target);
2. a group whose leader failed (or left) elects the member nearest its
   region centre (Eq. 6.14);
3. a group sees the tracks ahead in the depth profile of its pooled points
   (Fig. 6.4; peaks with prominence and the minima around them, Eqs.
   6.6–6.7). It splits when two or more passable tracks lie ahead and either
   they lead to different targets or the way straight to its target is
   blocked: areas in proportion to the openings (6.8), member counts by
   largest remainder (6.11–6.12), members by a capacity-constrained assignment
   to the openings' centres (6.10, 6.13), a leader each (6.14); each
   sub-swarm first heads into its track, then to the target it leads to.
   A sub-swarm bound for one target splits only over tracks leading to it,
   unless it is wedged: ``stall`` seconds without progress in front of a
   single track to its target narrower than its region, with free space
   to the tracks beside it — then it hands members to those tracks too;
4. two groups bound for the same target whose next regions intersect, after
   having been apart, merge into one ellipse with ``b = max bⁱ`` and
   ``a = ΣAⁱ/(π b)`` (6.15–6.18); Theorem 1 (``A ≥ π r_s² ΣQⁱ``) is checked;
5. an agent far outside its group's region joins the group whose region is
   nearest (no agent is left behind).

Events: ``split`` and ``merge`` (group ids, sizes, areas), ``leader_elected``
and ``reassigned``. The plan's info carries each group's size, axes and area
(``group<id>_size``, ``group<id>_a``, ``group<id>_b``, ``group<id>_area``), so
the timeseries holds them (Figs. 6.8, 6.10, 6.12).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..events import Event, LeaderElected, Merge, Reassigned, Split
from ..metrics import targets_reached_now
from ..nav import make_route, route_problems
from ..neighbors import NeighborList, decay_pair_sum
from ..regions.ellipse import normalized_radius
from ..regions.subregions import (
    allocate_counts,
    area_theorem_holds,
    assign_free_target,
    assign_groups,
    depth_profile,
    find_lanes,
    is_wedged,
    lane_geometry,
    merge_axes,
    promote_leaders,
    regions_intersect,
    route_classes,
    segment_clear,
    subregion_areas,
)
from .base import Observation, Plan, Strategy, VirtualRegion, booleans, integers, positive
from .ellipse import EllipseStrategy
from .pooling import pooled_points, usable_readings
from .safety import SafetyFilter, plant_errors
from .tour import tour_needed

__all__ = ["SplitMergeStrategy"]

#: The depth profile spans this many look-ahead depths to each side of the heading.
PROFILE_HALF_WIDTH = 1.5
#: Depths within this fraction of the look-ahead depth count as one level when finding tracks.
LANE_TOLERANCE = 0.05
#: A track nearly as much toward a free target as toward its own (cosines within this) takes it.
RETARGET_COSINE = 0.1

#: EllipseStrategy parameters a split_merge strategy passes to its groups' planners
PLANNER_PARAMS = ("k_c", "k_f", "k_b", "region_speed", "packing", "clearance", "max_aspect")


@dataclasses.dataclass
class _Group:
    """One (sub-)swarm: its planner (the leader's OAC) and where it is bound."""

    gid: int
    planner: EllipseStrategy
    target: np.ndarray | None  # None: the nearest of the targets it serves
    waypoint: np.ndarray | None  # a point inside its track, visited first
    leader: int
    born: float
    from_split: bool = False  # made by a split (splits again only with ``resplit``)
    best: float = math.inf  # the region centre's smallest distance to its goal so far
    progress_t: float = 0.0  # when that distance last shrank by a metre
    serves: np.ndarray | None = None  # indices of the targets a group with no one target serves (None: all)


class SplitMergeStrategy(Strategy):
    """Chapter 6 leader–follower swarm that splits at forks and merges again.

    Parameters
    ----------
    k_c, k_f, k_b, region_speed, packing, clearance, max_aspect
        Passed to every group's Chapter 4 planner (see ``ellipse``).
    bins
        Lateral strips of the depth profile.
    prominence
        Prominence a track's peak needs, as a fraction of the look-ahead depth.
    deep
        A track must be free for this fraction of the look-ahead depth.
    blocked
        The way ahead counts as blocked where its free depth is below this
        fraction of the look-ahead depth.
    min_group
        Smallest sub-swarm a split may create.
    cooldown
        Seconds after a group is created before it may split or merge.
    memory
        Number of past plans whose sensed points are kept.
    lost
        Normalised distance from its region beyond which an agent joins the
        group whose region is nearest.
    waypoint_timeout
        Seconds after a split after which a sub-swarm heads for its target
        even if its region has not reached the point inside its track.
    resplit
        Whether a sub-swarm made by a split and bound for one target may
        split again over the tracks ahead (around an obstacle inside its
        track, a moving one included). Default: ``true`` without a route,
        ``false`` with one (the route leads the sub-swarm round the
        obstacle; every further split sends a smaller group down another
        track to explore). A sub-swarm that serves several targets splits
        again either way, where their tracks or routes part.
    stall
        Seconds without progress (its region's centre not 1 m nearer its
        target) after which a sub-swarm bound for one target may split over
        tracks leading to other targets too: a group too large for its lane
        hands the surplus to the lanes beside it.
    route
        One route over the swarm's shared occupancy map, followed by every
        group toward its own target (as ``ellipse``'s ``route``): ``true``,
        ``false`` or route options.
    tour
        ``true`` (default): under ``mission.targets: all``, a group heads
        only for the targets of its share that no sub-swarm has reached yet,
        and a group whose targets have all been reached takes over those no
        group was given (a swarm too small to split once per target visits
        them in turn); ``false``: the thesis's rule (a group heads for the
        nearest target of its share).
    """

    name = "split_merge"
    command_kind = "velocity"
    structural_density = "6.25"

    def __init__(
        self,
        *,
        k_c: float = 0.6,
        k_f: float = 2.0,
        k_b: float = 3.0,
        region_speed: float = 0.5,
        packing: float = 0.68,
        clearance: float | None = None,
        max_aspect: float = 8.0,
        bins: int = 48,
        prominence: float = 0.25,
        deep: float = 0.85,
        blocked: float = 0.75,
        min_group: int = 3,
        cooldown: float = 4.0,
        memory: int = 20,
        lost: float = 2.5,
        waypoint_timeout: float = 15.0,
        resplit: bool | None = None,
        stall: float = 30.0,
        route=True,
        tour: bool = True,
    ):
        self.k_c = k_c
        self.k_f = k_f
        self.k_b = k_b
        self.region_speed = region_speed
        self.packing = packing
        self.clearance = clearance
        self.max_aspect = max_aspect
        self.bins = bins
        self.prominence = prominence
        self.deep = deep
        self.blocked = blocked
        self.min_group = min_group
        self.cooldown = cooldown
        self.memory = memory
        self.lost = lost
        self.waypoint_timeout = waypoint_timeout
        self.resplit = resplit
        self.stall = stall
        self.route = route
        self.tour = tour

    # ------------------------------------------------------------------ params
    def _planner_params(self) -> dict:
        # the groups' planners share the strategy's one route (share_route), never make their own
        # and head where the strategy points them (no tour of their own)
        return {**{k: getattr(self, k) for k in PLANNER_PARAMS}, "route": False, "tour": False}

    def validate(self) -> list[str]:
        p = self.get_params()
        problems = EllipseStrategy(**self._planner_params()).validate() + route_problems(p["route"])
        problems += positive(p, ("prominence", "deep", "blocked", "lost", "waypoint_timeout", "stall"))
        problems += positive(p, ("cooldown",), allow_zero=True)
        for name in ("prominence", "deep", "blocked"):
            v = p[name]
            if isinstance(v, int | float) and not isinstance(v, bool) and v > 1:
                problems.append(f"{name}: must be <= 1, got {v}")
        problems += booleans(p, ("tour",))
        if p["resplit"] is not None and not isinstance(p["resplit"], bool):
            problems.append(f"resplit: must be true, false or null, got {p['resplit']!r}")
        problems += integers(p, {"bins": 8, "min_group": 1, "memory": 1})
        return problems

    # ------------------------------------------------------------------- reset
    def reset(self, context, rng: np.random.Generator) -> None:
        self.context_ = context
        self.keep_swarm_constants(context)
        self.rng_ = rng
        self.route_ = make_route(self.route)
        if self.route_ is not None:  # shared by groups of every size: the default keep_clear (docs/interpretation.md)
            self.route_.reset(context)
        self.resplit_ = self.route_ is None if self.resplit is None else bool(self.resplit)
        self.tol_ = float(context.goal_tolerance)
        self.touring_ = self.tour and tour_needed(context.targets_rule, len(context.targets))
        self.visited_ = np.zeros(len(context.targets), dtype=bool)
        self.next_gid_ = 0
        self.apart_: set[frozenset] = set()
        self.memory_: dict[int, list[np.ndarray]] = {}
        self.group_ = np.zeros(self.n_, dtype=np.int64)  # group id of each agent
        root = self._new_group(self._planner(self.n_, None), None, None, -1, 0.0)
        self.groups_: list[_Group] = [root]
        self.group_[:] = root.gid
        self.subplans_: list[Plan] = []
        self.plan_: Plan | None = None
        self.local_: EllipseStrategy | None = None  # local controller for a Plan another instance made
        self.cohesion_nl_ = NeighborList(6.0 * self.r_s_)
        self.safety_ = SafetyFilter(body_radius=self.body_, max_speed=self.vmax_, dt=self.dt_,
                                    **plant_errors(context))

    def navigator(self):
        return self.route_

    def notice_failures(self, agents: np.ndarray) -> None:
        """Robots the plant lost leave every group's members (each group's area shrinks, Eq. 4.47)."""
        for g in self.groups_:
            g.planner.notice_failures(agents)

    def notice_recoveries(self, agents: np.ndarray) -> None:
        """Robots the plant re-admitted rejoin the group they belong to."""
        for g in self.groups_:
            g.planner.notice_recoveries(agents)

    def _planner(self, count: int, area: float | None) -> EllipseStrategy:
        """A Chapter 4 planner for a group of ``count`` agents (of ``area``, default its own)."""
        params = self._planner_params()
        params["gap_points"] = "all"  # a lane narrower than the sub-swarm's region has its walls inside it
        if area is not None:
            params["initial_radius"] = math.sqrt(area / math.pi)
        pl = EllipseStrategy(**params)
        pl.reset(self.context_, self.rng_.spawn(1)[0])
        pl.share_route(self.route_)
        pl.set_count(count)  # Eq. 4.47 shrinks the area by the group's own losses
        return pl

    def _new_group(self, planner, target, waypoint, leader, t, serves=None) -> _Group:
        g = _Group(self.next_gid_, planner, target, waypoint, int(leader), float(t), progress_t=float(t),
                   serves=serves)
        self.next_gid_ += 1
        self._aim(g)
        return g

    def _aim(self, g: _Group) -> None:
        """Point the group's planner at its waypoint, else its target (else every target it serves)."""
        if g.waypoint is not None:
            g.planner.set_targets(np.asarray(g.waypoint, dtype=float)[None])
        elif g.target is not None:
            g.planner.set_targets(np.asarray(g.target, dtype=float)[None])
        else:
            g.planner.set_targets(self.targets_[self._served(g)])

    def _share(self, g: _Group) -> np.ndarray:
        """Indices of the targets ``g`` was given: its one target, its share of them, or all."""
        if g.target is not None:
            return np.array([int(np.argmin(np.linalg.norm(self.targets_ - g.target, axis=1)))])
        return np.arange(len(self.targets_)) if g.serves is None else np.asarray(g.serves)

    def _adopt_orphans(self) -> None:
        """Under ``targets: all``: a group whose every target has been reached takes over the targets that no
        sub-swarm has reached and no other group was given (too few agents to split once per target)."""
        if not self.touring_ or self.visited_.all():
            return
        for g in self.groups_:
            if g.waypoint is not None or not self.visited_[self._share(g)].all():
                continue
            claimed = np.zeros(len(self.targets_), dtype=bool)
            for h in self.groups_:
                if h is not g:
                    claimed[self._share(h)] = True
            orphans = np.flatnonzero(~self.visited_ & ~claimed)
            if len(orphans):
                g.target, g.serves = None, orphans
                self._aim(g)

    def _served(self, g: _Group) -> np.ndarray:
        """Indices of the targets ``g`` serves: its one target, or of its share of them (or all) those no
        sub-swarm has reached yet under ``targets: all`` (all of the share once every one is reached)."""
        share = self._share(g)
        if g.target is not None:
            return share
        left = share[~self.visited_[share]]
        return left if len(left) else share

    def _goal(self, g: _Group, center: np.ndarray) -> np.ndarray:
        if g.target is not None:
            return g.target
        served = self.targets_[self._served(g)]
        return served[int(np.argmin(np.linalg.norm(served - center, axis=1)))]

    # -------------------------------------------------------------------- plan
    def plan(self, obs: Observation) -> Plan:
        alive = np.asarray(obs.alive, dtype=bool)
        events: list[Event] = []
        # the readings every group's pooling keeps, tested against the agents once
        obs = dataclasses.replace(obs, usable=usable_readings(obs, self.range_, self.body_))
        if self.route_ is not None:
            self.route_.observe(obs)
        if self.touring_:  # targets a sub-swarm has reached (the mission's rule)
            self.visited_ |= targets_reached_now(obs.positions[alive], self.targets_, self.tol_)
            self._adopt_orphans()
        # groups without a working member are gone
        keep = []
        for g in self.groups_:
            m = alive & (self.group_ == g.gid) & ~g.planner.failed
            if m.any():
                keep.append(g)
        if not keep:  # every agent failed: keep one group so the plan stays well formed
            keep = self.groups_[:1]
        self.groups_ = keep
        # 1. the leaders' OACs move each group's region
        subplans = dict(zip((g.gid for g in self.groups_), self._plan_groups(self.groups_, obs, alive, events),
                            strict=True))
        # 2-3. splits
        for g in list(self.groups_):
            if obs.t - g.born < self.cooldown:
                continue
            made = self._try_split(g, obs, alive, events)
            if made:
                i = self.groups_.index(g)
                self.groups_[i : i + 1] = made
        # 4. merges
        self._try_merge(obs, alive, events)
        fresh = [g for g in self.groups_ if g.gid not in subplans]  # new groups plan once now
        subplans.update(zip((g.gid for g in fresh), self._plan_groups(fresh, obs, alive, events), strict=True))
        self.subplans_ = [subplans[g.gid] for g in self.groups_]
        # 5. no agent left behind
        self._reassign(obs, alive, self.subplans_, events)
        self.plan_ = self._combined(obs, alive, self.subplans_, events)
        return self.plan_

    def _members(self, g: _Group, alive: np.ndarray) -> np.ndarray:
        return alive & (self.group_ == g.gid)

    def _plan_groups(self, groups, obs: Observation, alive: np.ndarray, events: list[Event]) -> list[Plan]:
        plans = []
        for g in groups:
            members = self._members(g, alive)
            pl = g.planner
            if g.waypoint is not None and pl.center is not None:
                # the waypoint is reached when the region's centre is within its half-width of it
                near = float(np.linalg.norm(pl.center - g.waypoint)) <= max(pl.axes[1], 2 * self.r_s_)
                if near or obs.t - g.born > self.waypoint_timeout:
                    g.waypoint = None
                    self._aim(g)
            elif g.target is None and self.touring_:
                self._aim(g)  # the targets of its share still to be reached
            sub = pl.plan(dataclasses.replace(obs, alive=members))
            self._regroup(g, obs.positions, members & ~pl.failed)
            d_goal = float(np.linalg.norm(pl.center - self._goal(g, pl.center)))
            if d_goal < g.best - 1.0:
                g.best, g.progress_t = d_goal, float(obs.t)
            for ev in sub.events:
                events.append(dataclasses.replace(ev, group=g.gid))
            usable = members & ~pl.failed
            if g.leader < 0 or not usable[g.leader]:
                old = g.leader
                g.leader = int(promote_leaders(obs.positions, np.where(usable, 0, -1), [pl.center])[0])
                if g.leader >= 0:
                    events.append(LeaderElected(group=g.gid, leader=g.leader, previous=old if old >= 0 else None))
            plans.append(sub)
        return plans

    def _regroup(self, g: _Group, x: np.ndarray, members: np.ndarray) -> None:
        """Bring back a region that has lost all its members (:meth:`EllipseStrategy.recentre_if_lost`)."""
        if np.any(members):
            g.planner.recentre_if_lost(x[members])

    # ---------------------------------------------------------------- split
    def _points(self, g: _Group, obs: Observation, members: np.ndarray) -> np.ndarray:
        pts = pooled_points(obs, members, self.range_, self.body_)
        mem = self.memory_.setdefault(g.gid, [])
        mem.append(pts)
        del mem[: -self.memory]
        return np.vstack(mem) if mem else np.zeros((0, 2))

    def _try_split(self, g: _Group, obs: Observation, alive: np.ndarray, events: list[Event]) -> list[_Group] | None:
        """Split ``g`` at a fork ahead (Sec. 6.2): tracks, their targets, counts, children; None if it does not."""
        members = self._members(g, alive) & ~g.planner.failed
        pts = self._points(g, obs, members)
        n_m = int(members.sum())
        if n_m < 2 * self.min_group or g.waypoint is not None or len(pts) == 0:
            return None
        parted = self._parted_routes(g, obs.t, n_m)
        if parted is not None:
            return self._spawn_route_children(g, obs, members, *parted, events)
        if g.from_split and not self.resplit_ and len(self._served(g)) < 2:
            return None  # bound for one target: the route leads it round what is in its track
        fork = self._fork_ahead(g, pts)
        if fork is None:
            return None
        c, goal, heading, depth, offsets, prof, geo = fork
        routed = self._route_tracks(g, obs.t, c, geo, pts)
        if routed is None:
            return None
        several, geo, lane_target = routed
        if not several and self._way_ahead_open(offsets, prof, depth, geo):
            return None
        allocated = self._allocate_tracks(geo, lane_target, n_m)
        if allocated is None:
            return None
        geo, widths, counts, lane_target = allocated
        return self._spawn_children(g, obs, members, geo, widths, counts, lane_target, goal, heading, events)

    def _fork_ahead(self, g: _Group, pts: np.ndarray):
        """Fig. 6.4, Eqs. 6.6-6.7: the passable tracks ahead in the depth profile, when at a fork.

        Returns ``(centre, goal, heading, depth, offsets, profile, tracks)``
        or None: at the target, fewer than two tracks, or not yet at the fork
        (the obstacle between two tracks must be within the region's reach,
        its semi-major axis plus 2 r_s, and seen across at least 2 strips).
        """
        pl = g.planner
        c = np.asarray(pl.center, dtype=float)
        goal = self._goal(g, c)
        heading = goal - c
        dist = float(np.linalg.norm(heading))
        if dist < 1e-9:
            return None
        heading = heading / dist
        a = pl.axes[0]
        depth = a + self.range_[1]
        if dist < a:
            return None  # at the target
        half = PROFILE_HALF_WIDTH * depth
        offsets, prof = depth_profile(pts, c, heading, half, depth, self.bins)
        lanes = find_lanes(prof, self.prominence * depth, tolerance=LANE_TOLERANCE * depth)
        need = 2.0 * (max(self.r_s_, 1.5 * self.body_) + pl.clearance_margin)
        geo = []
        for lane in lanes:
            l1, l2, width, mid, far = lane_geometry(c, heading, offsets, prof, lane, half)
            if prof[lane[1]] >= self.deep * depth and width >= need:
                geo.append((lane, l1, l2, width, mid, far))
        if len(geo) < 2:
            return None
        for (la, *_), (lb, *_) in zip(geo[:-1], geo[1:], strict=True):
            sep = [prof[k] for k in (la[2], lb[0]) if 0 <= k < len(prof)]
            if sep and min(sep) > a + 2.0 * self.r_s_:
                return None
            if int(np.sum(prof[la[1] : lb[1] + 1] < self.deep * depth)) < 2:
                return None
        return c, goal, heading, depth, offsets, prof, geo

    def _route_tracks(self, g: _Group, t: float, c: np.ndarray, geo: list, pts: np.ndarray):
        """Which target each track leads to, and which tracks a bound group may split over.

        Returns ``(several, tracks, lane_target)`` or None: ``several`` when
        the tracks lead to different targets the group may serve (it splits
        without the way ahead being blocked); ``lane_target`` the target
        index per kept track (None: the group's own goal for every child).
        """
        several = g.target is None and len(self.targets_) > 1
        if len(self.targets_) <= 1:
            return several, geo, None
        # each track leads to the target nearest its direction
        dirs = np.array([(far - c) / max(float(np.linalg.norm(far - c)), 1e-9) for *_, far in geo])
        to_t = self.targets_ - c
        to_t = to_t / np.maximum(np.linalg.norm(to_t, axis=1), 1e-9)[:, None]
        cos = dirs @ to_t.T  # (tracks, targets)
        lane_target = np.argmax(cos, axis=1)
        own = None if g.target is None else int(np.argmin(np.linalg.norm(self.targets_ - g.target, axis=1)))
        if own is not None and t - g.progress_t >= self.stall and self._wedged(g, c, geo, lane_target, own, pts):
            return True, geo, lane_target
        if own is None:  # a free group: it serves every target of its share its tracks lead to, if more than one
            served = self._served(g)
            lane_target = served[np.argmax(cos[:, served], axis=1)]
            several = len(set(lane_target.tolist())) >= 2
            return several, geo, lane_target if several else None
        # a sub-swarm bound for one target splits only over the tracks that
        # lead to it, never into a neighbouring target's lane
        cos = cos[lane_target == own]
        geo = [x for x, k in zip(geo, lane_target, strict=True) if k == own]
        if len(geo) < 2:
            return None
        return False, geo, self._retarget(cos, own)

    def _wedged(self, g: _Group, c: np.ndarray, geo: list, lane_target: np.ndarray, own: int,
                pts: np.ndarray) -> bool:
        """A bound group stalled before its one track, narrower than its region, hands its surplus on.

        See :func:`~swarmshape.regions.subregions.is_wedged`: from inside a
        lane the unsensed space behind its walls looks like tracks to the
        other targets, so free space must join the region's centre to every
        other track's entrance. Its children then head for their own tracks' targets.
        """
        pl = g.planner
        widths = np.array([tr[3] for tr in geo])
        region_width = 2.0 * (pl.circle_radius + pl.clearance_margin)
        if not is_wedged(widths, lane_target, own, region_width, np.ones(len(geo), dtype=bool)):
            return False  # the free-space test (the dear part) only where the rest holds
        mine = int(np.flatnonzero(lane_target == own)[0])
        joined = np.array([k == mine or self._free_between(c, tr[4], pts) for k, tr in enumerate(geo)])
        return is_wedged(widths, lane_target, own, region_width, joined)

    def _retarget(self, cos: np.ndarray, own: int) -> np.ndarray | None:
        """A target no group is bound for goes to the kept track most nearly toward it
        (:func:`~swarmshape.regions.subregions.assign_free_target`, within :data:`RETARGET_COSINE`)."""
        claimed = {int(np.argmin(np.linalg.norm(self.targets_ - o.target, axis=1)))
                   for o in self.groups_ if o.target is not None}
        return assign_free_target(cos, own, claimed, RETARGET_COSINE)

    def _way_ahead_open(self, offsets: np.ndarray, prof: np.ndarray, depth: float, geo: list) -> bool:
        """The strip straight ahead is free for ``blocked`` of the depth, or lies inside a track."""
        k0 = int(np.argmin(np.abs(offsets)))
        in_lane = any(lane[0] < k0 < lane[2] for lane, *_ in geo)
        return prof[k0] >= self.blocked * depth or in_lane

    def _allocate_tracks(self, geo: list, lane_target, n_m: int):
        """Eqs. 6.11-6.12: members per track by largest remainder; the narrowest tracks dropped until
        every child has ``min_group``. Returns ``(tracks, widths, counts, lane_target)`` or None."""
        widths = np.array([w for _, _, _, w, _, _ in geo])
        counts = allocate_counts(widths, n_m)
        while counts.min() < self.min_group and len(geo) > 2:  # drop the narrowest track
            k = int(np.argmin(widths))
            geo.pop(k)
            widths = np.delete(widths, k)
            if lane_target is not None:
                lane_target = np.delete(lane_target, k)
            counts = allocate_counts(widths, n_m)
        if counts.min() < self.min_group:
            return None
        return geo, widths, counts, lane_target

    def _spawn_children(self, g: _Group, obs: Observation, members: np.ndarray, geo: list, widths, counts,
                        lane_target, goal: np.ndarray, heading: np.ndarray, events: list[Event]) -> list[_Group]:
        """Eqs. 6.8, 6.10, 6.13, 6.14: the children's areas, members, leaders, waypoints and targets."""
        pl = g.planner
        parent_area = float(pl.area)
        areas = subregion_areas(widths, parent_area)  # Eq. 6.8
        centres = np.array([mid for *_, mid, _ in geo])  # Eq. 6.10
        idx = np.flatnonzero(members)
        sub = assign_groups(obs.positions[idx], centres, counts)  # Eq. 6.13
        children = []
        for k, (*_, mid, far) in enumerate(geo):
            own = idx[sub == k]
            target = self.targets_[lane_target[k]] if lane_target is not None else goal
            # the waypoint: into the track, one sub-region radius past its entrance (Eq. 6.10's centre)
            wp = mid + heading * math.sqrt(areas[k] / math.pi)
            children.append(self._child(pl, obs, own, float(areas[k]), facing=far, nearest=mid,
                                        target=np.asarray(target, float), waypoint=wp))
        self._record_split(g, children, counts, areas, parent_area, int(members.sum()), widths, events)
        return children

    def _child(self, parent: EllipseStrategy, obs: Observation, own: np.ndarray, area: float, *, facing, nearest,
               target, waypoint, serves=None) -> _Group:
        """A child group of agents ``own`` (area, region at their centroid facing ``facing``, the leader the
        member nearest ``nearest``, Eq. 6.14), made by a split."""
        child_pl = self._planner(len(own), area)
        child_pl.set_failed(parent.failed)
        start = obs.positions[own].mean(axis=0)
        child_pl.set_region(center=start, theta=math.atan2(*(np.asarray(facing) - start)[::-1]))
        leader = int(own[np.argmin(np.linalg.norm(obs.positions[own] - nearest, axis=1))])
        child = self._new_group(child_pl, target, waypoint, leader, obs.t, serves=serves)
        child.from_split = True
        self.group_[own] = child.gid
        return child

    def _record_split(self, g: _Group, children: list[_Group], counts, areas, parent_area: float, parent_size: int,
                      widths, events: list[Event]) -> None:
        """The parent's memory dropped and the :class:`Split` event."""
        self.memory_.pop(g.gid, None)
        events.append(Split(
            group=g.gid, into=[ch.gid for ch in children],
            sizes=[int(v) for v in counts], areas=[float(v) for v in areas],
            parent_size=parent_size, parent_area=parent_area,
            widths=[float(v) for v in widths],
            leaders=[ch.leader for ch in children],
            targets=[self._goal(ch, ch.planner.center).tolist() for ch in children],
            serves=[self._served(ch).tolist() for ch in children],
        ))

    def _parted_routes(self, g: _Group, t: float, n_m: int):
        """The targets ``g`` serves, grouped by the way their routes leave its region; None if one way.

        With a route, a fork is where the map's routes to different targets
        part round a known obstacle (docs/interpretation.md, "Sub-swarms"):
        the waypoint toward each served target is taken from the region's
        centre, and two targets go the same way when the segment between
        their waypoints crosses no known obstacle
        (:func:`~swarmshape.regions.subregions.route_classes`). Returns the
        targets' indices per way, each way's aim (the mean of its waypoints)
        and whether those waypoints come from the route (points in sight
        round the obstacle, not the targets themselves), when there are two
        or more ways and each way's share of the ``n_m`` members (by its
        number of targets, Eq. 6.11) is at least ``min_group``.
        """
        served = self._served(g)
        if self.route_ is None or g.target is not None or len(served) < 2:
            return None
        c = np.asarray(g.planner.center, dtype=float)
        toward = [self.route_.toward(c[None], self.targets_[k][None], t) for k in served]
        wps = np.array([w[0] for w, _, _ in toward])
        routed = np.array([bool(r[0]) for _, _, r in toward])
        i, j = np.triu_indices(len(served), 1)
        pair_clear = np.eye(len(served), dtype=bool)
        pair_clear[i, j] = self.route_.line_clear(wps[i], wps[j])
        labels = route_classes(pair_clear)
        if labels.max() == 0:
            return None
        ways = [served[labels == q] for q in range(int(labels.max()) + 1)]
        if allocate_counts([len(w) for w in ways], n_m).min() < self.min_group:
            return None
        aims = np.array([wps[labels == q].mean(axis=0) for q in range(len(ways))])
        return ways, aims, np.array([bool(routed[labels == q].all()) for q in range(len(ways))])

    def _spawn_route_children(self, g: _Group, obs: Observation, members: np.ndarray, ways: list[np.ndarray],
                              aims: np.ndarray, routed: np.ndarray, events: list[Event]) -> list[_Group]:
        """One child per way of :meth:`_parted_routes`: members and area by its share of the targets
        (Eqs. 6.8, 6.11), members by the capacity-constrained assignment to the way's aim (6.13), a
        leader (6.14); a child with one target is bound for it, one with several serves them. A way
        whose aim is a route's waypoint is the child's waypoint, visited first: the child starts on
        its side of the obstacle the routes part round."""
        pl = g.planner
        parent_area = float(pl.area)
        weights = np.array([len(w) for w in ways], dtype=float)
        counts = allocate_counts(weights, int(members.sum()))
        areas = subregion_areas(weights, parent_area)
        idx = np.flatnonzero(members)
        sub = assign_groups(obs.positions[idx], aims, counts)
        children = []
        for k, way in enumerate(ways):
            own = idx[sub == k]
            target = np.asarray(self.targets_[way[0]], float) if len(way) == 1 else None
            children.append(self._child(pl, obs, own, float(areas[k]), facing=aims[k], nearest=aims[k], target=target,
                                        waypoint=aims[k] if routed[k] else None,
                                        serves=None if len(way) == 1 else way))
        self._record_split(g, children, counts, areas, parent_area, int(members.sum()), [], events)
        return children

    # ---------------------------------------------------------------- merge
    def _try_merge(self, obs: Observation, alive: np.ndarray, events: list[Event]) -> None:
        while True:
            gs = self.groups_
            if len(gs) < 2:
                return
            regions = [self._region(g) for g in gs]
            hit = regions_intersect(regions)
            pair = None
            for i in range(len(gs)):
                for j in range(i + 1, len(gs)):
                    key = frozenset((gs[i].gid, gs[j].gid))
                    same = gs[i].target is not None and gs[j].target is not None and np.allclose(
                        gs[i].target, gs[j].target
                    )
                    if not hit[i, j]:
                        self.apart_.add(key)
                        continue
                    ready = min(obs.t - gs[i].born, obs.t - gs[j].born) >= self.cooldown
                    if same and ready and key in self.apart_ and pair is None and self._joined(gs[i], gs[j]):
                        pair = (i, j)
            if pair is None:
                return
            gi, gj = gs[pair[0]], gs[pair[1]]
            sizes = [int((self._members(g, alive) & ~g.planner.failed).sum()) for g in (gi, gj)]
            areas = [float(g.planner.area) for g in (gi, gj)]
            a, b = merge_axes(areas, [gi.planner.axes[1], gj.planner.axes[1]])  # Eqs. 6.15-6.18
            total = float(sum(areas))
            w = np.array(areas) / total
            center = w[0] * gi.planner.center + w[1] * gj.planner.center
            big = gi if areas[0] >= areas[1] else gj
            pl = self._planner(sum(sizes), total)
            pl.set_failed(gi.planner.failed | gj.planner.failed)
            pl.set_region(center, a, b, big.planner.axes[2])
            members = self._members(gi, alive) | self._members(gj, alive)
            usable = members & ~pl.failed
            leader = int(promote_leaders(obs.positions, np.where(usable, 0, -1), [center])[0])
            merged = self._new_group(pl, gi.target, None, leader, obs.t)
            self.group_[(self.group_ == gi.gid) | (self.group_ == gj.gid)] = merged.gid
            for g in (gi, gj):
                self.memory_.pop(g.gid, None)
            self.groups_ = [g for g in gs if g is not gi and g is not gj] + [merged]
            events.append(Merge(
                groups=[gi.gid, gj.gid], into=merged.gid, sizes=sizes,
                areas=areas, area=total, a=a, b=b,
                minors=[float(gi.planner.axes[1]), float(gj.planner.axes[1])], leader=leader,
                theorem=area_theorem_holds(total, self.r_s_, sizes),
            ))

    def _joined(self, gi: _Group, gj: _Group) -> bool:
        """Whether free space joins the two regions' centres.

        Regions can intersect across a thin obstacle; merged there, the new
        region's centre would sit inside it. The straight line between the
        centres must keep ``b_min`` clear of every point either group sensed
        in its memory window.
        """
        pts = [np.vstack(self.memory_[g.gid]) for g in (gi, gj) if self.memory_.get(g.gid)]
        pts = np.vstack(pts) if pts else np.zeros((0, 2))
        return self._free_between(gi.planner.center, gj.planner.center, pts)

    def _free_between(self, a, b, pts: np.ndarray) -> bool:
        """Whether the segment ``a``–``b`` keeps ``b_min`` clear of every point of ``pts``."""
        return segment_clear(a, b, pts, max(self.r_s_, 1.5 * self.body_))

    def _region(self, g: _Group) -> VirtualRegion:
        pl = g.planner
        return pl.region()

    # ------------------------------------------------------------- reassign
    def _reassign(self, obs: Observation, alive: np.ndarray, subplans: list[Plan], events: list[Event]) -> None:
        if len(self.groups_) < 2:
            return
        x = obs.positions
        q = np.stack([
            normalized_radius(x, r.center, r.a, r.b, r.theta)
            for r in (p.regions[0] for p in subplans)
        ], axis=1)  # (N, G)
        gids = np.array([g.gid for g in self.groups_])
        own = np.argmax(self.group_[:, None] == gids[None, :], axis=1)
        q_own = q[np.arange(len(x)), own]
        best = np.argmin(q, axis=1)
        move = alive & (q_own > self.lost) & (best != own) & (q[np.arange(len(x)), best] < 0.5 * q_own)
        for k in np.unique(best[move]):
            ids = np.flatnonzero(move & (best == k))
            self.group_[ids] = gids[k]
            events.append(Reassigned(agents=ids.tolist(), group=int(gids[k])))

    # ------------------------------------------------------------- combine
    def _combined(self, obs: Observation, alive: np.ndarray, subplans: list[Plan], events: list[Event]) -> Plan:
        n = obs.n
        regions, leaders = [], []
        group = np.full(n, -1, dtype=np.int64)
        stuck = np.zeros(n, dtype=bool)
        goals = np.repeat(np.asarray(obs.positions.mean(axis=0))[None], n, axis=0)
        info: dict[str, float] = {"groups": float(len(self.groups_))}
        for k, (g, sp) in enumerate(zip(self.groups_, subplans, strict=True)):
            r = sp.regions[0]
            members = self._members(g, alive) & ~g.planner.failed
            regions.append(r)
            leaders.append(g.leader)
            group[members] = k
            stuck |= g.planner.stuck & members
            goals[self.group_ == g.gid] = r.center
            info[f"group{g.gid}_size"] = float(members.sum())
            info[f"group{g.gid}_a"] = float(r.a)
            info[f"group{g.gid}_b"] = float(r.b)
            info[f"group{g.gid}_area"] = float(r.area)
            if k == 0:
                info["b_fs"] = float(sp.info.get("b_fs", float("nan")))
        return Plan(regions, group, goals, np.asarray(leaders, dtype=np.int64), events=events, info=info,
                    stuck=stuck)

    # --------------------------------------------------------------------- act
    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        """Every group's convergence controller on its members, then one safety pass over all agents.

        Group ``k`` of the Plan is ``plan.regions[k]`` with the agents of
        ``plan.group == k``; ``plan.stuck`` marks the agents on a detour. The
        local controllers' detour memory is the groups' own when this
        instance made the Plan, a fresh one's otherwise (a robot's own).
        """
        x = obs.positions
        u = np.zeros((obs.n, 2))
        alive = np.asarray(obs.alive, dtype=bool)
        detours = []
        driven = np.zeros(obs.n, dtype=bool)
        R = np.full(obs.n, np.inf)  # each agent's cohesion distance R_s (Eq. 4.45)
        stuck_all = plan.stuck if plan.stuck is not None else np.zeros(obs.n, dtype=bool)
        for k, (reg, local) in enumerate(zip(plan.regions, self._local_controllers(plan), strict=True)):
            members = alive & (plan.group == k)
            idx = np.flatnonzero(members)
            if len(idx) == 0:
                continue
            u[idx] = local.local_velocity(x[idx], np.ones(len(idx), dtype=bool), reg, cohesion=False)
            driven[idx] = True
            R[idx] = local.cohesion_distance(reg, len(idx))
            stuck = stuck_all & members
            if np.any(stuck):
                detours.append((local, stuck, reg.center))

        # Eq. 4.41 over all agents in one pass: members of other groups and
        # failed agents repel too; a pair uses the mean of its agents' R_s
        R[~np.isfinite(R)] = np.min(R) if np.isfinite(R).any() else self.r_s_
        coh = decay_pair_sum(x, self.cohesion_nl_, R, self.k_f)
        coh[~driven] = 0.0
        u += coh

        def detour(v: np.ndarray) -> np.ndarray:
            for pl, stuck, center in detours:
                v = pl.detour_velocities(v, x, stuck, center, obs.hit_points, obs.t)
            return v

        return self.safety_(x, u, obs.velocities, obs.hit_points, pre=detour)

    def _local_controllers(self, plan: Plan) -> list[EllipseStrategy]:
        """The Chapter 4 local controller of each of the Plan's groups."""
        if plan is self.plan_ and len(self.groups_) == len(plan.regions):
            return [g.planner for g in self.groups_]
        if self.local_ is None:
            # its own generator: the groups' planners keep their spawn order
            self.local_ = EllipseStrategy(**self._planner_params())
            self.local_.reset(self.context_, np.random.default_rng(0))
        return [self.local_] * len(plan.regions)

    def observe_command(self, obs: Observation, command: np.ndarray) -> None:
        touching = self.groups_[0].planner.touching(obs) if self.groups_ else None
        for g in self.groups_:
            g.planner.note_command(obs, command, touching)  # Eq. 4.46 compares with what was commanded
