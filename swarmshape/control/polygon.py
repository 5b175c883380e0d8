"""Strategy ``polygon``: EFA virtual boundary, circle packing and assignment (Chapter 5).

Global controller (:meth:`PolygonStrategy.plan`), run again once the agents
have arrived at their circles (or after a timeout):

1. pool the sensed obstacle points (Eqs. 5.3–5.5) of the last few plans;
2. move a guide region with Chapter 4's planner (gap detection, squeezing
   through gaps, never overlapping a sensed point) — the "obstacle detection
   of ``ellipse``" reused;
3. order the points into the free-space profile around its centre (nearest
   point per bearing sector, capped by the guide ellipse scaled to the area N
   circles need), pull it in by a clearance margin and fit EFA with
   ``harmonics`` terms and ``k`` points (Eqs. 5.6–5.8); clip the contour to
   the arena and away from every sensed point;
4. pack ``N`` circles of radius ``r^s`` (lattice with translation, Eq. 5.9,
   then trimming and packing); grow the cap along free directions while fewer
   than ``N`` fit;
5. give each agent a distinct circle by minimum total distance (Eq. 5.10 as
   an assignment).

Local controller (:meth:`PolygonStrategy.act`): Eq. 5.11 — attraction to the
assigned centre, repulsion ``exp(-x_ij / 2 r^s)(x_i - x_j)`` — with the
saturation and safety filters of :mod:`swarmshape.control.safety`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..events import PackingShort
from ..nav import route_problems
from ..neighbors import NeighborList, pair_sum
from ..regions.efa import efa_fit, free_space_profile, profile_contour
from ..regions.ellipse import free_space_gap
from ..regions.packing import assign_circles, pack_circles
from .base import Observation, Plan, Strategy, VirtualRegion, booleans, integers, positive
from .pooling import pooled_points
from .safety import SafetyFilter, plant_errors

__all__ = ["PolygonStrategy"]


#: No packing of discs in a polygon is denser than this (the hexagonal lattice
#: reaches 0.907 only in the plane; boundary losses bring finite packings under it).
MAX_PACKING_DENSITY = 0.72
#: Packing tries trimming only once the lattice holds this fraction of N.
TRIM_FROM = 0.75
#: Sensed points are thinned to a grid of this many clearances before their discs merge.
THIN_GRID = 0.25
#: Each thinned point blocks a disc of this many clearances (covers the thinning's shift).
OBSTACLE_BUFFER = 1.2


@dataclasses.dataclass(frozen=True)
class _ContourJob:
    """What the contour attempts of one replan share."""

    pts: np.ndarray  # remembered sensed points (P, 2)
    center: np.ndarray  # the guide region's centre
    cap: np.ndarray  # (bins,) the guide ellipse scaled to the area of N circles, per bearing
    arena: object  # shapely polygon: the arena shrunk by the clearance
    obstacles: object  # shapely geometry of the sensed points' discs, or None
    need: float  # area of N circles of radius r_s
    n_m: int
    w_ahead: np.ndarray  # (bins,) growth weight per bearing


def _more_circles(a, b):
    """The attempt packing more circles (either may be None)."""
    if a is None:
        return b
    if b is None:
        return a
    return b if len(b[1]) > len(a[1]) else a


class PolygonStrategy(Strategy):
    """Chapter 5 arbitrary polygonal virtual region with packed circles.

    Parameters
    ----------
    k_a, k_r
        Attraction and repulsion gains of Eq. 5.11, 1/s.
    harmonics
        EFA harmonics ``n`` (Table 5.1: 14).
    points
        Points ``k`` of the reconstructed contour (Table 5.1: 100).
    bins
        Bearing sectors of the free-space profile.
    growth
        Area of the region relative to ``N π r_s²`` before packing (≥ 1).
    step
        How far the centre advances per plan, metres; default the region radius.
    arrive
        Fraction of the agents that must be within ``r_s`` of their circle
        before the next region is planned.
    timeout
        Seconds after which the next region is planned anyway.
    memory
        Number of past plans whose sensed points are kept.
    max_growth
        Largest factor by which the contour's cap may grow along free
        directions when ``N`` circles do not fit.
    bisections
        Bisection steps between no growth and ``max_growth`` that find the
        smallest contour holding ``N`` circles.
    route
        The guide region's route over the shared occupancy map (as
        ``ellipse``'s ``route``): ``true``, ``false`` or route options.
    tour
        Under ``mission.targets: all``, the guide region visits the targets
        in turn (as ``ellipse``'s ``tour``).
    """

    name = "polygon"
    command_kind = "velocity"
    structural_density = "5.13"

    def __init__(
        self,
        *,
        k_a: float = 1.5,
        k_r: float = 0.3,
        harmonics: int = 14,
        points: int = 100,
        bins: int = 72,
        growth: float = 1.6,
        step: float | None = None,
        arrive: float = 0.9,
        timeout: float = 2.0,
        memory: int = 3,
        max_growth: float = 2.6,
        bisections: int = 3,
        route=True,
        tour: bool = True,
    ):
        self.k_a = k_a
        self.k_r = k_r
        self.harmonics = harmonics
        self.points = points
        self.bins = bins
        self.growth = growth
        self.step = step
        self.arrive = arrive
        self.timeout = timeout
        self.memory = memory
        self.max_growth = max_growth
        self.bisections = bisections
        self.route = route
        self.tour = tour

    def validate(self) -> list[str]:
        p = self.get_params()
        problems = positive(p, ("k_a", "growth", "arrive", "timeout", "max_growth"))
        problems += positive(p, ("k_r",), allow_zero=True)
        problems += integers(p, {"harmonics": 1, "points": 3, "bins": 8, "memory": 1, "bisections": 0})
        problems += route_problems(p["route"])
        problems += booleans(p, ("tour",))
        if p["step"] is not None:
            problems += positive(p, ("step",))
        if isinstance(p["arrive"], int | float) and not isinstance(p["arrive"], bool) and p["arrive"] > 1:
            problems.append(f"arrive: must be <= 1, got {p['arrive']}")
        if isinstance(p["growth"], int | float) and not isinstance(p["growth"], bool) and p["growth"] < 1:
            problems.append(f"growth: must be >= 1, got {p['growth']}")
        mg = p["max_growth"]
        if isinstance(mg, int | float) and not isinstance(mg, bool) and mg < 1:
            problems.append(f"max_growth: must be >= 1, got {mg}")
        return problems

    def reset(self, context, rng: np.random.Generator) -> None:
        self.keep_swarm_constants(context)
        self.arena_ = tuple(float(v) for v in context.bounds)
        self.clear_ = max(0.5 * self.r_s_, 1.5 * self.body_)
        self.memory_: list[np.ndarray] = []
        self.plan_: Plan | None = None
        self.planned_at_ = -math.inf
        self.safety_ = SafetyFilter(body_radius=self.body_, max_speed=self.vmax_, dt=self.dt_, **plant_errors(context))
        self.rep_nl_ = NeighborList(4.0 * self.r_s_)
        from .ellipse import EllipseStrategy

        # the guide region: Chapter 4's planner, sized for N circles of radius r_s
        self.mover_ = EllipseStrategy(packing=1.0 / self.growth, max_aspect=20.0, clearance=self.clear_,
                                      route=self.route, tour=self.tour)
        self.mover_.reset(context, rng)

    def navigator(self):
        return self.mover_.navigator()

    # ------------------------------------------------------------------ plan
    def _arrived(self, obs: Observation, members: np.ndarray) -> bool:
        """Whether ``arrive`` of the members reached their packed circles (none working: not arrived)."""
        if self.plan_ is None:
            return True
        if not np.any(members):
            return False
        d = np.linalg.norm(obs.positions - self.plan_.goals, axis=1)
        return float(np.mean(d[members] <= max(self.r_s_, 2 * self.body_))) >= self.arrive

    def plan(self, obs: Observation) -> Plan:
        """Sec. 5.6: move the guide region, fit the smallest EFA contour that holds N circles, pack, assign."""
        members = np.asarray(obs.alive, dtype=bool)
        # the region's centre and shape move as in Chapter 4 (gap detection,
        # squeezing, waiting, never overlapping a sensed point)
        guide = self.mover_.plan(obs)
        pts_now = pooled_points(obs, members, self.range_, self.body_)
        self.memory_.append(pts_now)
        self.memory_ = self.memory_[-self.memory :]
        if self.plan_ is not None and not self._arrived(obs, members) and obs.t - self.planned_at_ < self.timeout:
            return Plan(self.plan_.regions, self.plan_.group, self._route_goals(obs, members, self.plan_.goals),
                        self.plan_.leaders, events=list(guide.events), info=dict(self.plan_.info))
        job = self._contour_job(obs, members, guide.regions[0])
        best = self._smallest_holding_contour(job)
        events = list(guide.events)
        if best is None or len(best[1]) == 0:  # nothing packable: follow the guide region
            plan = Plan(guide.regions, guide.group, np.repeat(job.center[None], obs.n, axis=0), guide.leaders,
                        events=events, info={"circles": 0.0})
        else:
            plan = self._packed_plan(obs, members, job, best, pts_now, events)
        self.plan_ = plan
        self.planned_at_ = obs.t
        return dataclasses.replace(plan, goals=self._route_goals(obs, members, plan.goals))

    def _route_goals(self, obs: Observation, members: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """``goals`` with each member cut off from its circle by a known wall sent along the route instead.

        The member heads for its waypoint toward the mission's targets (the
        guide region travels that route) until the straight line to its
        circle keeps clear of every known obstacle (docs/interpretation.md,
        "Members cut off from the region"). Without a route: ``goals``.
        """
        route = self.mover_.navigator()
        idx = np.flatnonzero(members)
        if route is None or not len(idx):
            return goals
        x = obs.positions[idx]
        cut_off = ~route.line_clear(x, goals[idx])
        if not np.any(cut_off):
            return goals
        out = goals.copy()
        out[idx[cut_off]] = route.toward(x[cut_off], self.mover_.current_targets(), obs.t)[0]
        return out

    def _contour_job(self, obs: Observation, members: np.ndarray, ell: VirtualRegion) -> _ContourJob:
        """What every contour attempt of this replan shares: points, caps, arena, obstacles, weights."""
        import shapely

        x = obs.positions
        pts = np.vstack(self.memory_) if self.memory_ else np.zeros((0, 2))
        n_m = max(1, int(members.sum()))
        center = np.asarray(ell.center, dtype=float)
        ang = (np.arange(self.bins) + 0.5) * 2 * np.pi / self.bins
        phi = ang - ell.theta
        # distance from the centre to the guiding ellipse along each bearing
        r_ell = ell.a * ell.b / np.sqrt((ell.b * np.cos(phi)) ** 2 + (ell.a * np.sin(phi)) ** 2)
        scale = math.sqrt(self.growth * n_m * self.r_s_**2 / max(ell.a * ell.b, 1e-9))
        arena = shapely.box(*self.arena_).buffer(-self.clear_)
        # sensed points thinned to a grid of THIN_GRID clearances (moving each by at
        # most 0.18 clearance, covered by the OBSTACLE_BUFFER factor) before their discs are merged
        cell = THIN_GRID * self.clear_
        thin = np.unique(np.round(pts / cell), axis=0) * cell if len(pts) else pts
        obstacles = (
            shapely.MultiPoint([tuple(p) for p in thin]).buffer(OBSTACLE_BUFFER * self.clear_, quad_segs=4)
            if len(thin) else None
        )
        # growth goes ahead (the way the guide region moves), not back over the
        # space the swarm has left: weight max(0, cos(bearing - heading))
        ahead = center - x[members].mean(axis=0) if members.any() else np.zeros(2)
        if float(np.linalg.norm(ahead)) < 1e-6:
            ahead = np.asarray(self.mover_.current_targets()[0], dtype=float) - center
        w_ahead = np.maximum(0.0, np.cos(ang - math.atan2(ahead[1], ahead[0])))
        return _ContourJob(pts, center, r_ell * scale, arena, obstacles, n_m * math.pi * self.r_s_**2, n_m, w_ahead)

    def _attempt(self, job: _ContourJob, grow: float, last: bool, uniform: bool = False):
        """Eqs. 5.6-5.8: the contour with the cap grown by ``grow`` and its packing, or None."""
        import shapely

        w = 1.0 if uniform else job.w_ahead
        cap = job.cap * (1.0 + (grow - 1.0) * w) + self.clear_
        prof = np.minimum(free_space_profile(job.pts, job.center, float(cap.max()), self.bins), cap)
        ring = profile_contour(prof, job.center, margin=self.clear_)
        poly = shapely.Polygon(efa_fit(ring, self.harmonics, self.points)).buffer(0).intersection(job.arena)
        if job.obstacles is not None:
            poly = poly.difference(job.obstacles)
        if poly.geom_type != "Polygon":
            parts = [g for g in getattr(poly, "geoms", []) if g.geom_type == "Polygon"]
            if not parts:
                return None
            poly = max(parts, key=lambda g: g.distance(shapely.Point(job.center)) * -1e9 + g.area)
        if poly.area < job.need / MAX_PACKING_DENSITY and not last:
            return None  # no packing of unit discs is that dense: grow before packing
        # trimming is worth its cost only near the target count (or as the last resort)
        circles, method = pack_circles(poly, self.r_s_, job.n_m, trim_from=0.0 if last else TRIM_FROM)
        return poly, circles, method, uniform

    def _smallest_holding_contour(self, job: _ContourJob):
        """Sec. 5.6.1: the smallest contour that holds N circles.

        "Fitted in such a manner that the maximum N circles can be packed
        inside it": the cap as planned, else the largest growth (ahead, then
        in every free direction), then a bisection between the two.
        """
        n_m = job.n_m
        best = self._attempt(job, 1.0, False)
        if best is not None and len(best[1]) >= n_m:
            return best
        hi_try = self._attempt(job, self.max_growth, False)
        if hi_try is None or len(hi_try[1]) < n_m:  # ahead is not enough: every free direction
            hi_try = _more_circles(hi_try, self._attempt(job, self.max_growth, True, uniform=True))
        if hi_try is None or len(hi_try[1]) < n_m:
            return _more_circles(best, hi_try)
        lo, hi, best = 1.0, self.max_growth, hi_try
        for _ in range(self.bisections):
            mid = 0.5 * (lo + hi)
            got = self._attempt(job, mid, False, uniform=best[3])
            if got is not None and len(got[1]) >= n_m:
                hi, best = mid, got
            else:
                lo = mid
        return best

    def _packed_plan(self, obs: Observation, members: np.ndarray, job: _ContourJob, best, pts_now: np.ndarray,
                     events: list) -> Plan:
        """Eq. 5.10: each member's packed circle as its goal; the contour as the region."""
        poly, circles, method, _ = best
        center, n_m = job.center, job.n_m
        goals = np.repeat(center[None], obs.n, axis=0)
        idx = np.flatnonzero(members)
        a = assign_circles(obs.positions[idx], circles)
        ok = a >= 0
        goals[idx[ok]] = circles[a[ok]]
        area = float(poly.area)
        eq = math.sqrt(area / math.pi)
        verts = np.asarray(poly.exterior.coords)[:-1]
        heading = np.asarray(self.mover_.current_targets()[0]) - center
        heading = heading / max(float(np.linalg.norm(heading)), 1e-9)
        gap = free_space_gap(pts_now, center, heading)
        region = VirtualRegion(np.asarray(poly.centroid.coords[0]), eq, eq, 0.0, "polygon", verts)
        info = {
            "b_fs": gap["b_fs"] if gap else float("nan"),
            "circles": float(len(circles)),
            "packing_trimming": float(method == "trimming"),
            "obstacle_points": float(len(job.pts)),
        }
        if len(circles) < n_m:
            events.append(PackingShort(circles=len(circles), agents=n_m))
        return Plan([region], np.where(members, 0, -1).astype(np.int64), goals, np.array([-1]),
                    events=events, info=info)

    # ------------------------------------------------------------------- act
    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        x = obs.positions
        n = len(x)
        members = np.asarray(obs.alive, dtype=bool)
        u = -self.k_a * (x - plan.goals)  # attraction of Eq. 5.11
        i, j, diff, d2 = self.rep_nl_.pairs(x)
        d = np.sqrt(d2)
        u += pair_sum(n, i, j, (self.k_r * np.exp(-d / (2 * self.r_s_)))[:, None] * diff)  # repulsion of Eq. 5.11
        u[~members] = 0.0
        return self.safety_(x, u, obs.velocities, obs.hit_points)
