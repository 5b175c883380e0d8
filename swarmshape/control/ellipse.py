"""Strategy ``ellipse``: geometric virtual-region control (Chapter 4).

Global controller (every replan period, :meth:`EllipseStrategy.plan`):

1. pool the sensed obstacle points of every agent believed alive, keep those
   within the thresholds ``[d_thre-, d_thre+]`` and outside the region
   (Eq. 4.26), drop points that coincide with agents (Eq. 4.28), stack them
   (Eq. 4.29);
2. find the free space ahead between the two nearest obstacle clusters by
   2-means (Eq. 4.30);
3. move the region (Eq. 4.31) toward the target with saturated speed
   (Eq. 4.32), align its major axis through the gap (Eqs. 4.32–4.33), squeeze
   the minor axis to the gap with a clearance margin and conserve the area
   (Eqs. 4.34–4.35), relax back to a circle when the way is free; the region
   never overlaps a sensed obstacle point and advances only while its members
   keep up;
4. hold when a moving obstacle closes the gap (Eqs. 4.36–4.37);
5. detect agents whose error changes only with the region's motion
   (Eq. 4.46), stop counting them and shrink the area (Eq. 4.47).

Local controller (every step, :meth:`EllipseStrategy.act`): convergence to the
region centre (Eq. 4.4, in the region's metric) plus the cohesion/formation
term (Eq. 4.41 with ``R_s`` of Eq. 4.45), a boundary term that keeps members
inside, and safety filters that keep hard minimum distances to every agent and
sensed obstacle. See docs/interpretation.md for each reading of the thesis.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..accel import have_numba, njit
from ..events import Event, FailureDetected, FormationSwitched
from ..nav import make_route, route_problems
from ..neighbors import NeighborList, decay_pair_sum, pair_sum
from ..regions.ellipse import (
    average_distance,
    back_away,
    behind_side,
    candidate_shapes,
    centre_slide,
    cohesion_distance,
    fit_to_gap,
    free_space_gap,
    initial_radius,
    normalized_radius,
    outside_region,
    ringed,
    search_region_move,
)
from .base import Observation, Plan, Strategy, VirtualRegion, booleans, positive
from .pooling import pooled_points
from .safety import TOUCHING_BODIES, SafetyFilter, plant_errors
from .tour import TargetTour, target_costs, tour_needed

__all__ = ["EllipseStrategy", "region_metric", "ellipse_local_control"]


#: An agent beyond this normalised radius of the region that has not moved is stuck.
STUCK_RADIUS = 1.2
#: "Has not moved": less than this over the failure window [m] (scaled to the scenario's units) ...
STUCK_TRAVEL = 0.2
#: ... and less than this fraction of what max_speed covers in the window (slow robots: a
#: 20 cm/s differential drive turning toward its command covers little and is not stuck).
STUCK_TRAVEL_FRACTION = 0.15
#: Eq. 4.46 judges an agent only when it was commanded at least this net travel over the
#: failure window [m] (scaled to the scenario's units): a shorter command says nothing.
FAILURE_MIN_TRAVEL = 0.2
#: The region advances at full speed once ``follow`` of the members are inside
#: it grown by this factor (members trail a moving region by about a body).
FOLLOW_GROWTH = 1.3
#: A region whose minor axis is at least this fraction of r_c counts as a circle (Algorithm 1 idles).
CIRCLE_MINOR = 0.98
#: An agent is at a local minimum only with a reading within this many body radii (2.5 times the
#: safety filter's standoff): one that is merely slow in free space (a differential drive turning,
#: a robot that has only just started) is left to its region's pull.
STUCK_NEAR_BODIES = 4.0
#: Eq. 4.46 does not judge an agent with a point any agent sensed in the failure window within this
#: many body radii: the safety filter keeps agents 1.6 radii off what they see, so it is against it.
BLOCKED_BODIES = 2.0
#: Headings a stuck agent's detour scores (a small vector-field histogram).
DETOUR_HEADINGS = 16
#: How far ahead a detour heading is scored, and what half of it must run free [m] (scaled to the scenario's units) ...
DETOUR_LOOK = 2.0
#: ... and at most this fraction of the sensing range (a detour follows what the sonars could see).
DETOUR_LOOK_RANGE = 0.4
#: Other agents a detour considers as blockers.
DETOUR_NEIGHBOURS = 24
#: Speed of a detour, as a fraction of max_speed.
DETOUR_SPEED = 0.8
#: Up to this many members the convergence gain is k_c; beyond, it falls as
#: FULL_GAIN_AGENTS / N (the pull's centre pressure grows with r_c^2 ~ N).
FULL_GAIN_AGENTS = 50.0
#: A candidate region must stay this fraction of the clearance off every sensed point.
REGION_MARGIN = 0.5
#: Seconds of travel at the swarm's top speed kept between a routed region and where a moving obstacle was seen
#: coming (:meth:`~swarmshape.nav.navigator.Route.moving_points`): the region leaves a mover's way before
#: the mover reaches its members, who cannot part faster than the barrier lets them yield link by link.
MOVER_LOOKAHEAD = 2.0
#: Points on the circle of that radius round each point where a moving obstacle was seen.
MOVER_RING = 8
#: A moving obstacle seen within the region's major half-axis plus this many ring radii of its centre sets the
#: side the region slides to: its ring can block the region's candidates (one ring radius past the region's
#: edge), and one more radius covers the step the region and the mover make before the next replan.
MOVER_NEAR_RINGS = 2.0
#: ``max_aspect`` without a route: a gap needing a longer ellipse is treated as closed and the region goes round it.
STRAIGHT_MAX_ASPECT = 8.0
#: ``max_aspect`` with a route: going round is the route's job, and where it leads through a gap the
#: region squeezes to what the gap needs (a single file of ~30 agent widths at most); the candidate
#: search still refuses any shape that does not fit the sensed free space.
ROUTE_MAX_ASPECT = 32.0
#: A routed region that fits nowhere still moves along the route when its centre keeps this many
#: minimum minor axes off every sensed point: the members squeeze into the region's free part (a
#: large swarm turning a corridor's corner or crossing a field, where no ellipse of its area is clear).
ROUTE_CENTRE_CLEARANCE = 1.0
#: Smallest sideways step of the candidate search, as a fraction of the minor axis.
LATERAL_STEP = 0.25


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


def readings_within(ranges: np.ndarray, distance: float) -> np.ndarray:
    """``(N,)`` bool: rows of ``ranges`` ``(N, m)`` with a reading ``<= distance`` (compiled when numba is installed)."""
    r = np.asarray(ranges, dtype=float)
    if r.ndim == 2 and have_numba():
        return _within_compiled(np.ascontiguousarray(r), float(distance))
    return np.min(r, axis=1, initial=np.inf) <= distance


def readings_within_loops(ranges, distance):
    """:func:`readings_within` as one pass."""
    out = np.zeros(ranges.shape[0], dtype=np.bool_)
    for k in range(ranges.shape[0]):
        for j in range(ranges.shape[1]):
            if ranges[k, j] <= distance:
                out[k] = True
                break
    return out


_within_compiled = njit(readings_within_loops)


def near_points(x: np.ndarray, points: np.ndarray, distance: float) -> np.ndarray:
    """``(N,)`` bool: rows of ``x`` ``(N, 2)`` within ``distance`` of any of ``points`` ``(K, 2)``."""
    if len(points) == 0 or len(x) == 0:
        return np.zeros(len(x), dtype=bool)
    d, _ = cKDTree(points).query(x, distance_upper_bound=distance)
    return np.isfinite(d)  # beyond the bound the query answers inf


def _boundary_term(me: np.ndarray, q: np.ndarray, k_b: float, r_c: float) -> np.ndarray:
    """The pull back inside the region of agents beyond ``0.9`` of its radius (subtracted from ``u``)."""
    norm_me = np.sqrt(np.einsum("ij,ij->i", me, me))
    out = np.maximum(q - 0.9, 0.0)
    return (k_b * out / np.maximum(norm_me, 1e-9))[:, None] * me * r_c  # keep members inside


def region_terms_loops(me, q, k_c, k_b, r_c):
    """``-k_c me`` minus :func:`_boundary_term` in one pass, the same arithmetic per row."""
    u = np.empty_like(me)
    nk = -k_c
    for k in range(me.shape[0]):
        m0 = me[k, 0]
        m1 = me[k, 1]
        norm = np.sqrt(m0 * m0 + m1 * m1)
        out = max(q[k] - 0.9, 0.0)
        w = k_b * out / max(norm, 1e-9)
        u[k, 0] = nk * m0 - w * m0 * r_c
        u[k, 1] = nk * m1 - w * m1 * r_c
    return u


_region_terms_compiled = njit(region_terms_loops)


def region_metric(a: float, b: float, theta: float, r_c: float) -> np.ndarray:
    """Gain matrix ``M = R diag((r_c/a)², (r_c/b)²) Rᵀ`` of the convergence term.

    With ``u = -k_c M (x - O_e)`` the level sets of the pull are ellipses of the
    region's shape, so agents settle in the ellipse instead of a circle;
    ``M = I`` for a circle of radius ``r_c``.
    """
    c, s = math.cos(theta), math.sin(theta)
    R = np.array([[c, -s], [s, c]])
    return R @ np.diag([(r_c / a) ** 2, (r_c / b) ** 2]) @ R.T


def ellipse_local_control(
    positions: np.ndarray,
    members: np.ndarray,
    center: np.ndarray,
    a: float,
    b: float,
    theta: float,
    r_c: float,
    *,
    k_c: float,
    k_f: float,
    k_b: float,
    R_s: float,
    neighbors: NeighborList | None,
    edges: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Desired velocities ``(N, 2)`` of the local controller (Eqs. 4.4, 4.5/4.41, 4.6).

    Parameters
    ----------
    positions
        ``(N, 2)`` agent positions.
    members
        ``(N,)`` agents driven into the region (others get 0).
    center, a, b, theta, r_c
        The region and the radius of the circle of equal area.
    k_c, k_f, k_b
        Convergence (4.4), formation/cohesion (4.5/4.41) and boundary gains.
    R_s
        Cohesion distance of Eq. 4.45.
    neighbors
        Verlet list for the cohesion pairs (cutoff a few ``R_s``); ``None``
        leaves the cohesion term out (the caller adds it).
    edges
        ``(i, j, rho)``: a formation graph ``ρ∘Δ``. When given, the formation
        term acts on its edges (attracting beyond ``ρ_ij``, repelling inside,
        Eq. 4.5 read as in docs/interpretation.md); otherwise Eq. 4.41 acts
        on all pairs within the cutoff.
    """
    x = positions
    n = len(x)
    e = x - center
    M = region_metric(a, b, theta, r_c)
    me = e @ M.T
    q = normalized_radius(x, center, a, b, theta)
    if edges is None and have_numba():
        # Eq. 4.4 and the boundary term in one compiled pass (bit-identical)
        u = _region_terms_compiled(np.ascontiguousarray(me), q, float(k_c), float(k_b), float(r_c))
    elif edges is None:
        u = -k_c * me  # Eq. 4.4 in the region's metric
        u -= _boundary_term(me, q, k_b, r_c)
    else:
        # with a formation, Eq. 4.4 pulls the formation's centroid to O_e so the
        # formation term alone sets the inter-agent distances (Theorem 2, e_f -> 0)
        centroid = x[members].mean(axis=0) if np.any(members) else center
        u = np.repeat((-k_c * (centroid - center) @ M.T)[None], n, axis=0)
        u -= _boundary_term(me, q, k_b, r_c)
    if edges is not None:
        i, j, rho = edges
        diff = x[i] - x[j]
        d = np.sqrt(np.maximum(np.einsum("ij,ij->i", diff, diff), 1e-18))
        mag = k_f * np.exp(-d / rho) * (rho - d) / rho
        u += pair_sum(n, i, j, (mag / d)[:, None] * diff)
    else:
        # all agents repel (failed ones are obstacles to flow around); only
        # members are driven, so forces on the others are dropped below
        if neighbors is not None:  # None: the caller adds the cohesion term itself
            u += decay_pair_sum(x, neighbors, np.full(n, float(R_s)), k_f)  # Eq. 4.41, R_ij = R_s
    u[~members] = 0.0
    return u


def drivable_velocity(u: np.ndarray, headings: np.ndarray, dynamics: str) -> np.ndarray:
    """``(N, 2)`` part of the velocity commands ``u`` the drive turns into travel [units/s].

    A holonomic agent (``single_integrator``, ``double_integrator``) can
    travel along its whole command. A differential drive (``unicycle``)
    only drives along its heading and never backwards: the component
    ``max(u . h, 0) h`` moves it, the rest turns it
    (:class:`~swarmshape.world.dynamics.Unicycle`). Eq. 4.46 compares an
    agent's motion with this part, so a robot turning in place toward its
    command is not taken for a broken one.
    """
    if dynamics != "unicycle":
        return u
    h = np.stack([np.cos(headings), np.sin(headings)], axis=1)
    forward = np.maximum(np.einsum("ij,ij->i", u, h), 0.0)
    return forward[:, None] * h


def _read_only(a: np.ndarray) -> np.ndarray:
    view = a.view()
    view.flags.writeable = False
    return view


class EllipseStrategy(Strategy):
    """Chapter 4 geometric virtual-region navigation (circle ↔ ellipse).

    Parameters
    ----------
    k_c
        Convergence gain of Eq. 4.4, 1/s.
    k_f
        Formation/cohesion gain of Eqs. 4.5/4.41, 1/s (Table 4.1: 5).
    k_b
        Boundary gain keeping members inside the region, 1/s.
    k_v
        Translation gain ``k_vcir`` of Eq. 4.32, 1/s (Table 4.1: 10).
    region_speed
        Saturation of the region speed as a fraction of ``swarm.max_speed``.
    packing
        Area fraction the agents' repulsion discs fill (initial area
        ``N π r_s² / packing``).
    initial_radius
        Initial circle radius ``r_c``; default from ``packing``.
    clearance
        Margin between the region and the obstacles; default ``max(r_s, 2 body_radius)``.
    lookahead
        How far ahead of the region boundary obstacles are considered; default ``range_max``.
    axis_rate
        Fraction of the way to the target axes covered per replan (0 < rate <= 1).
    follow
        Fraction of the members that must be inside the region (grown by 30 %)
        for it to advance at full speed.
    failure_window
        Replans over which an agent must not move while the region does to be
        declared failed (Eq. 4.46).
    wait_tolerance
        Relative drop of the average distance AD (Eq. 4.36) that makes the region
        wait for a moving obstacle.
    gap_points
        Which sensed points ahead define the free-space gap (Eq. 4.30):
        ``outside`` the region (Chapter 4's reading of Eq. 4.26) or ``all``
        of them — the walls of a gap narrower than the region lie inside it
        (the sub-swarm planners of ``split_merge`` use ``all``).
    gap_memory
        Seconds a free-space gap is remembered after its walls were last
        sensed (0: only this replan's points). A region much wider than the
        sensing range, wedged at a lane's mouth, senses the mouth's corners
        only now and then (readings under ``range_min`` are dropped); without
        the memory it squeezes toward the gap on one replan and relaxes back
        to a circle on the next (docs/interpretation.md, "Chapter 6").
    formation
        ``None`` (cohesion mode, Eq. 4.41) or a formation ``ρ∘Δ``: a built-in
        name (``triangular``, ``pentagon``, ``line``, ``lattice``) or a mapping
        ``{name | positions, spacing, adjacency}``; see :mod:`swarmshape.formation`.
    max_trees
        Bound ``K`` on the spanning trees scored by the shape matching (Algorithm 1).
    max_aspect
        Largest ``a / b`` the region may take; a gap that would need a longer
        ellipse is treated as closed and the region goes around it. Default
        :data:`STRAIGHT_MAX_ASPECT` (8) without a route and
        :data:`ROUTE_MAX_ASPECT` (32) with one: where the route leads through
        a gap there is no cheaper way round.
    route
        ``true`` (default): the region heads along the route over the
        swarm's shared occupancy map (:class:`~swarmshape.nav.Route`) where
        the straight line to the target crosses a known obstacle; a mapping
        sets the route's options; ``false``: straight at the target, the
        thesis's behaviour.
    tour
        ``true`` (default): under ``mission.targets: all`` with two targets
        or more, the region visits the targets in turn, the nearest not yet
        visited first (:class:`~swarmshape.control.tour.TargetTour`);
        ``false``: it heads for the nearest target only (a ``split_merge``
        sub-swarm's planner, which its strategy points).
    """

    name = "ellipse"
    command_kind = "velocity"
    structural_density = "4.50"

    def __init__(
        self,
        *,
        k_c: float = 0.6,
        k_f: float = 2.0,
        k_b: float = 3.0,
        k_v: float = 10.0,
        region_speed: float = 0.5,
        packing: float = 0.68,
        initial_radius: float | None = None,
        clearance: float | None = None,
        lookahead: float | None = None,
        axis_rate: float = 0.5,
        follow: float = 0.8,
        failure_window: int = 6,
        wait_tolerance: float = 0.05,
        formation=None,
        max_trees: int = 32,
        max_aspect: float | None = None,
        gap_points: str = "outside",
        gap_memory: float = 0.0,
        route=True,
        tour: bool = True,
    ):
        self.k_c = k_c
        self.k_f = k_f
        self.k_b = k_b
        self.k_v = k_v
        self.region_speed = region_speed
        self.packing = packing
        self.initial_radius = initial_radius
        self.clearance = clearance
        self.lookahead = lookahead
        self.axis_rate = axis_rate
        self.follow = follow
        self.failure_window = failure_window
        self.wait_tolerance = wait_tolerance
        self.formation = formation
        self.max_trees = max_trees
        self.max_aspect = max_aspect
        self.gap_points = gap_points
        self.gap_memory = gap_memory
        self.route = route
        self.tour = tour

    # ------------------------------------------------------------------ params
    def validate(self) -> list[str]:
        p = self.get_params()
        problems = positive(p, ("k_c", "k_f", "k_b", "k_v", "region_speed", "packing", "axis_rate", "follow"))
        ma = p["max_aspect"]
        if isinstance(ma, int | float) and not isinstance(ma, bool) and ma < 1:
            problems.append(f"max_aspect: must be >= 1, got {ma}")
        elif ma is not None and (not isinstance(ma, int | float) or isinstance(ma, bool)):
            problems.append(f"max_aspect: must be a number, got {ma!r}")
        problems += positive(p, ("wait_tolerance", "gap_memory"), allow_zero=True)
        if p["gap_points"] not in ("outside", "all"):
            problems.append(f"gap_points: must be 'outside' or 'all', got {p['gap_points']!r}")
        problems += booleans(p, ("tour",))
        for name in ("initial_radius", "clearance", "lookahead"):
            if p[name] is not None:
                problems += positive(p, (name,), allow_zero=(name == "clearance"))
        for name, hi in (("region_speed", 1.0), ("packing", 0.907), ("axis_rate", 1.0), ("follow", 1.0)):
            v = p[name]
            if isinstance(v, int | float) and not isinstance(v, bool) and v > hi:
                problems.append(f"{name}: must be <= {hi}, got {v}")
        mt = p["max_trees"]
        if isinstance(mt, bool) or not isinstance(mt, int) or mt < 1:
            problems.append(f"max_trees: must be an integer >= 1, got {mt!r}")
        fw = p["failure_window"]
        if isinstance(fw, bool) or not isinstance(fw, int) or fw < 2:
            problems.append(f"failure_window: must be an integer >= 2, got {fw!r}")
        if p["formation"] is not None:
            from ..formation import check_formation_spec

            problems += [f"formation{q}" for q in check_formation_spec(p["formation"])]
        return problems + route_problems(p["route"])

    def validate_for(self, context) -> list[str]:
        if self.formation is None:
            return []
        from ..formation import check_formation_spec

        return [f"formation{q}" for q in check_formation_spec(self.formation, context.count)]

    # ------------------------------------------------------------------- reset
    def reset(self, context, rng: np.random.Generator) -> None:
        self.keep_swarm_constants(context)
        self.period_ = float(context.replan_period)
        r_c = self.initial_radius or initial_radius(self.n_, self.r_s_, self.packing)
        self.area0_ = math.pi * r_c * r_c
        self.area_ = self.area0_
        self.count_ = self.n_  # members the area was made for (a sub-swarm sets its own)
        self.clear_ = float(self.clearance if self.clearance is not None else max(self.r_s_, 2 * self.body_))
        self.look_ = float(self.lookahead if self.lookahead is not None else self.range_[1])
        self.b_min_ = max(self.r_s_, 1.5 * self.body_)
        self.center_: np.ndarray | None = None
        self.a_ = self.b_ = r_c
        self.theta_ = 0.0
        self.metre_ = float(context.units_per_metre)  # scenario length units per metre
        self.drive_ = str(context.dynamics)
        window_travel = self.vmax_ * self.failure_window * self.period_
        self.stuck_travel_ = min(STUCK_TRAVEL * self.metre_, STUCK_TRAVEL_FRACTION * window_travel)
        self.detour_look_ = min(DETOUR_LOOK * self.metre_, DETOUR_LOOK_RANGE * self.range_[1])
        self.history_: list[tuple[np.ndarray, np.ndarray, np.ndarray, float]] = []
        self.sensed_: list[np.ndarray] = []  # every agent's hit points of the last failure_window replans
        self.cmd_travel_ = np.zeros((self.n_, 2))
        self.contact_t_ = np.full(self.n_, -np.inf)  # last time each agent touched an obstacle
        self.failed_ = np.zeros(self.n_, dtype=bool)
        self.rescale_ = False  # the plant changed the members (notice_failures): Eq. 4.47 again
        self.prev_gap_: dict | None = None
        self.seen_gap_: tuple[float, dict] | None = None  # (time, gap) last sensed, for gap_memory
        self.prev_ad_: float | None = None
        self.waiting_ = False
        self.slide_side_ = 1.0
        self.lost_ = 0  # replans with no member near the region (recentre_if_lost)
        self.stuck_ = np.zeros(self.n_, dtype=bool)
        self.detour_dir_ = np.full(self.n_, -1, dtype=np.int64)
        self.detour_until_ = np.full(self.n_, -np.inf)
        self.safety_ = SafetyFilter(body_radius=self.body_, max_speed=self.vmax_, dt=self.dt_, **plant_errors(context))
        self.min_sep_ = self.safety_.min_separation
        self.obstacle_distance_ = self.safety_.obstacle_distance
        self.cohesion_nl_ = NeighborList(3.0 * self.r_s_ * 2.0)
        self.formation_ = None
        if self.formation is not None:
            from ..formation import make_formation

            self.formation_ = make_formation(self.formation, self.n_, 2.0 * self.r_s_)
        self.base_formation_ = self.formation_
        self.rng_ = rng
        self.route_ = make_route(self.route)
        self.owns_route_ = self.route_ is not None
        if self.route_ is not None:
            self.route_.reset(context, region_radius=r_c)
        self.tour_ = (TargetTour(self.targets_, context.goal_tolerance)
                      if self.tour and tour_needed(context.targets_rule, len(self.targets_)) else None)

    # -------------------------------------------------------------------- plan
    @property
    def r_c_(self) -> float:
        return math.sqrt(self.area_ / math.pi)

    # ------------------------------------------------- the planner's public API
    # (what split_merge and polygon use of a group's planner; read-only views
    # and setters, so no other object touches the planner's state directly)
    @property
    def center(self) -> np.ndarray | None:
        """The region's centre ``O_e`` (None before the first plan)."""
        return self.center_

    @property
    def axes(self) -> tuple[float, float, float]:
        """The region's semi-axes ``a``, ``b`` and orientation ``theta`` [rad]."""
        return self.a_, self.b_, self.theta_

    @property
    def area(self) -> float:
        """The region's area (Eq. 4.47 after failures)."""
        return self.area_

    @property
    def circle_radius(self) -> float:
        """Radius ``r_c`` of the circle of the region's area."""
        return self.r_c_

    @property
    def clearance_margin(self) -> float:
        """Margin kept between the region and the obstacles."""
        return self.clear_

    @property
    def failed(self) -> np.ndarray:
        """``(N,)`` bool, read-only: agents this planner declared failed (Eq. 4.46)."""
        return _read_only(self.failed_)

    @property
    def stuck(self) -> np.ndarray:
        """``(N,)`` bool, read-only: members the local controller walks out of a pocket."""
        return _read_only(self.stuck_)

    @property
    def waiting(self) -> bool:
        """Whether the region waits for a moving obstacle to reopen the gap (Eqs. 4.36-4.37)."""
        return self.waiting_

    @property
    def remembered_gap(self) -> tuple[float, dict] | None:
        """``(time, gap)`` of the last free-space gap sensed (kept ``gap_memory`` s), or None."""
        return self.seen_gap_

    @property
    def min_minor_axis(self) -> float:
        """Smallest minor semi-axis the region squeezes to (``max(r_s, 1.5 body_radius)``)."""
        return self.b_min_

    def region(self) -> VirtualRegion:
        """The current region (a copy of its centre; the origin before the first plan)."""
        c = self.center_ if self.center_ is not None else np.zeros(2)
        return VirtualRegion(np.asarray(c, float).copy(), self.a_, self.b_, self.theta_)

    def set_region(self, center=None, a: float | None = None, b: float | None = None,
                   theta: float | None = None) -> None:
        """Move or reshape the region (each value given replaces the current one)."""
        if center is not None:
            self.center_ = center
        if a is not None:
            self.a_ = a
        if b is not None:
            self.b_ = b
        if theta is not None:
            self.theta_ = theta

    def set_failed(self, failed: np.ndarray) -> None:
        """Replace the set of agents declared failed (a sub-swarm inherits its parent's)."""
        self.failed_ = np.array(failed, dtype=bool)

    def set_count(self, count: int) -> None:
        """The number of members the area is made for (Eq. 4.47 scales by the group's own losses)."""
        self.count_ = max(1, int(count))

    def recentre_if_lost(self, members_xy: np.ndarray) -> bool:
        """Bring back a region that has lost all its members; True when it moved.

        A region slid sideways into space its members never sensed (the
        inside of an obstacle whose face nobody saw) holds no member and,
        with none following, never moves again. After ``failure_window``
        calls (replans) with no member inside the region grown by
        :data:`FOLLOW_GROWTH`, its centre jumps to the member nearest the
        members' centroid (a point in free space).
        """
        xm = np.asarray(members_xy, dtype=float).reshape(-1, 2)
        if not len(xm):
            return False
        near = normalized_radius(xm, self.center_, FOLLOW_GROWTH * self.a_, FOLLOW_GROWTH * self.b_,
                                 self.theta_) <= 1.0
        self.lost_ = 0 if np.any(near) else self.lost_ + 1
        if self.lost_ < self.failure_window:
            return False
        c = xm.mean(axis=0)
        self.center_ = xm[int(np.argmin(np.sum((xm - c) ** 2, axis=1)))].copy()
        self.lost_ = 0
        return True

    @property
    def lost_replans(self) -> int:
        """Consecutive replans with no member near the region (see :meth:`recentre_if_lost`)."""
        return self.lost_

    def share_route(self, route) -> None:
        """Head along ``route`` (a :class:`~swarmshape.nav.Route` another strategy owns and feeds); None: straight."""
        self.route_ = route
        self.owns_route_ = False

    def navigator(self):
        return self.route_ if self.owns_route_ else None

    def current_targets(self) -> np.ndarray:
        """``(K, 2)`` the points the region heads for now (the nearest is taken): the tour's stop, or the targets."""
        return self.targets_

    def set_targets(self, targets: np.ndarray) -> None:
        """``(K, 2)`` points the region heads for (the nearest is taken)."""
        self.targets_ = np.asarray(targets, dtype=float).reshape(-1, 2)

    def _detect_failures(self, obs: Observation, members: np.ndarray) -> list[int]:
        """Eq. 4.46: agents whose error ``x_i - O_e`` changed only with the region.

        An agent whose error margin changed by exactly ``-ΔO_e`` over the window
        did not move. To tell a broken actuator from an agent that was simply
        told to stay, it must also have been commanded to travel a fair
        net distance (at least a quarter of what the region travelled, and
        :data:`FAILURE_MIN_TRAVEL`) while covering less than a tenth of it.
        The commanded travel is what the drive could deliver
        (:func:`drivable_velocity`): a differential-drive robot turning in
        place was not told to travel.
        """
        self.history_.append((obs.positions.copy(), self.center_.copy(), self.cmd_travel_.copy(), obs.t))
        self._sensed_in_window(obs)
        w = self.failure_window
        if len(self.history_) > w:
            self.history_.pop(0)
        if len(self.history_) < w:
            return []
        (x0, o0, c0, t0), (x1, o1, c1, _) = self.history_[0], self.history_[-1]
        region_move = float(np.linalg.norm(o1 - o0))
        commanded = np.linalg.norm(c1 - c0, axis=1)  # net commanded displacement
        de = (x1 - o1) - (x0 - o0)  # change of the error margin (Eq. 4.46)
        moved = np.linalg.norm(de + (o1 - o0), axis=1)
        need = max(FAILURE_MIN_TRAVEL * self.metre_, 0.25 * region_move)
        stuck = (commanded >= need) & (moved < 0.1 * commanded)
        # an agent held in contact (a moving obstacle pinning it) is blocked, not broken
        stuck &= self.contact_t_ < t0
        new = np.flatnonzero(stuck & members & ~self.failed_)
        return self._not_against_sensed(new, x1).tolist()

    def _sensed_in_window(self, obs: Observation) -> None:
        """Keep every agent's hit points of the last ``failure_window`` replans (for :meth:`_not_against_sensed`)."""
        fin = np.isfinite(obs.ranges).ravel()
        self.sensed_.append(obs.hit_points.reshape(-1, 2)[fin])
        if len(self.sensed_) > self.failure_window:
            self.sensed_.pop(0)

    def _not_against_sensed(self, agents: np.ndarray, x: np.ndarray) -> np.ndarray:
        """The ``agents`` with no point any agent sensed in the window within :data:`BLOCKED_BODIES` body radii.

        An agent pressed against a corner between its own rays is blocked,
        not broken, and the swarm may have seen that corner: a failed agent
        is never commanded again, so a wrong verdict would leave it there.
        """
        if not self.sensed_:
            return agents
        return agents[~near_points(x[agents], np.vstack(self.sensed_), BLOCKED_BODIES * self.body_)]

    def plan(self, obs: Observation) -> Plan:
        """One replan of the Chapter 4 region: failures, stuck agents, gap, shape, speed, move."""
        x = obs.positions
        if self.center_ is None:
            self._start_region(x, obs.alive & ~self.failed_)
        if self.owns_route_:
            self.route_.observe(obs)
        members, events = self._apply_failures(obs)
        self._update_stuck(obs, members)
        oe = self.center_
        if self.tour_ is not None:
            self.targets_ = self.tour_.update(x, members, lambda: target_costs(self.route_, oe, self.tour_.targets))
        heading, dist = self._heading(oe, obs.t)
        pts_all = pooled_points(obs, members, self.range_, self.body_)
        pts = pts_all[outside_region(pts_all, oe, self.a_, self.b_, self.theta_)]
        gap = self._gap_ahead(pts, pts_all, oe, heading)
        target_shape, steer, b_fs = self._target_shape(obs.t, gap, oe, heading)
        self._update_waiting(gap, pts)
        a_new, b_new, th_new = self._relaxed_shape(*target_shape)
        step = self._region_speed(x, members, oe, dist) * self.period_
        self._pass_behind_movers(steer)
        self._move_region(self._with_movers(pts_all), x, members, steer, step, (a_new, b_new, th_new))
        info = {"b_fs": b_fs, "obstacle_points": float(len(pts_all)), "region_waiting": float(self.waiting_),
                "stuck_agents": float(self.stuck_.sum())}
        if self.formation_ is not None:
            events += self._update_formation(obs.t)
            from ..metrics import formation_error_4_22

            fi, fj, rho = self.formation_.edges()
            info["formation_error_4_22"] = formation_error_4_22(x, fi, fj, rho)
        region = VirtualRegion(self.center_.copy(), self.a_, self.b_, self.theta_,
                               "circle" if abs(self.a_ - self.b_) < 1e-6 else "ellipse")
        n = obs.n
        group = np.where(members, 0, -1).astype(np.int64)
        return Plan(
            regions=[region],
            group=group,
            goals=np.repeat(self.center_[None], n, axis=0),
            leaders=np.array([-1]),
            formation=self.formation_,
            events=events,
            info=info,
            stuck=self.stuck_,
        )

    def _start_region(self, x: np.ndarray, members: np.ndarray) -> None:
        """The first region: at the members' centroid, its major axis toward the first target."""
        self.center_ = x[members].mean(axis=0) if np.any(members) else x.mean(axis=0)
        to_t = self.targets_[0] - self.center_
        self.theta_ = math.atan2(to_t[1], to_t[0])

    def _apply_failures(self, obs: Observation) -> tuple[np.ndarray, list[Event]]:
        """Eqs. 4.46-4.47: newly failed agents leave the members and shrink the area.

        Agents the plant declared failed or re-admitted since the last
        replan (:meth:`notice_failures`) rescale the area the same way,
        without an event of the strategy's own (the plant raised it).
        """
        members = obs.alive & ~self.failed_
        events: list[Event] = []
        failed_now = self._detect_failures(obs, members)
        if failed_now:
            self.failed_[failed_now] = True
            members = obs.alive & ~self.failed_
        if failed_now or self.rescale_:
            n_alive = int(members.sum())
            # Eq. 4.47; with no member left the area of one keeps the region's axes finite
            self.area_ = self.area0_ * max(1, n_alive) / self.count_
            self.rescale_ = False
            if failed_now:
                events.append(FailureDetected(agents=failed_now, area=self.area_, working=n_alive))
        return members, events

    def notice_failures(self, agents: np.ndarray) -> None:
        """Robots the plant lost leave the members; the area shrinks at the next replan (Eq. 4.47)."""
        self.failed_[np.asarray(agents, dtype=np.int64)] = True
        self.rescale_ = True

    def notice_recoveries(self, agents: np.ndarray) -> None:
        """Robots the plant re-admitted rejoin the members; the area grows back at the next replan."""
        self.failed_[np.asarray(agents, dtype=np.int64)] = False
        self.rescale_ = True

    def _update_stuck(self, obs: Observation, members: np.ndarray) -> None:
        """Members outside the region that have not moved for a while are at a local minimum.

        Outside means beyond :data:`STUCK_RADIUS` in normalised radius; not
        moved means less than ``stuck_travel_`` over the failure window
        (:data:`STUCK_TRAVEL`, :data:`STUCK_TRAVEL_FRACTION`) with something
        sensed, or an agent known to have failed, within
        :data:`STUCK_NEAR_BODIES` body radii (the rays do not see agents, and
        failed agents are the thesis's local minima), or an obstacle
        kept running into it (pushed ahead of a moving obstacle). With a
        route, a member outside whose straight line to the centre crosses a
        known obstacle is cut off, moved or not (:meth:`cut_off`). ``act``
        walks them around it; a detour heading, once chosen, is followed for
        a few seconds.
        """
        self.stuck_ = np.zeros(self.n_, dtype=bool)
        if len(self.history_) < self.failure_window:
            return
        x = obs.positions
        moved = np.linalg.norm(x - self.history_[0][0], axis=1)
        q = normalized_radius(x, self.center_, self.a_, self.b_, self.theta_)
        pushed = self.contact_t_ >= self.history_[0][3]
        near = STUCK_NEAR_BODIES * self.body_
        blocked = readings_within(obs.ranges, near) | near_points(x, x[self.failed_], near)
        outside = members & (q > STUCK_RADIUS)
        stuck = outside & (((moved < self.stuck_travel_) & blocked) | pushed)
        stuck |= self.cut_off(x, outside & ~stuck)
        detouring = self.detour_until_ > obs.t
        self.detour_dir_[~stuck & ~detouring] = -1
        self.stuck_ = stuck | (detouring & members)

    def cut_off(self, x: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """``(N,)`` bool: the ``candidates`` whose straight line to the region's centre crosses a known obstacle.

        Such a member pulled straight at the centre presses into the wall
        between (a region at rest — at the target, or waiting — never frees
        it by moving on); its detour follows the route instead
        (:meth:`detour_aims`). Without a route: none.
        """
        out = np.zeros(len(x), dtype=bool)
        idx = np.flatnonzero(candidates)
        if self.route_ is None or not len(idx):
            return out
        out[idx] = ~self.route_.line_clear(x[idx], np.repeat(self.center_[None], len(idx), axis=0))
        return out

    def _heading(self, oe: np.ndarray, t: float) -> tuple[np.ndarray, float]:
        """Unit vector from the centre toward the nearest target and the distance left (the current axis when there).

        With a route, toward its waypoint and the route's remaining cost;
        else straight at the target (Eq. 4.31).
        """
        if self.route_ is not None:
            wp, remaining, _ = self.route_.toward(oe[None], self.targets_, t)
            to_t, dist = wp[0] - oe, float(remaining[0])
        else:
            target = self.targets_[np.argmin(np.linalg.norm(self.targets_ - oe, axis=1))]
            to_t = target - oe
            dist = float(np.linalg.norm(to_t))
        step = float(np.linalg.norm(to_t))
        heading = to_t / step if step > 1e-9 else np.array([math.cos(self.theta_), math.sin(self.theta_)])
        return heading, dist

    def _gap_ahead(self, pts: np.ndarray, pts_all: np.ndarray, oe: np.ndarray, heading: np.ndarray):
        """Eqs. 4.29-4.30: the free-space gap among the pooled points ahead within the look-ahead."""
        gap_pts = pts if self.gap_points == "outside" else pts_all
        if not len(gap_pts):
            return None
        rel = gap_pts - oe
        ahead = (np.linalg.norm(rel, axis=1) <= self.a_ + self.look_) & (rel @ heading > -self.b_)
        return free_space_gap(gap_pts[ahead], oe, heading)

    def _target_shape(self, t: float, gap, oe: np.ndarray, heading: np.ndarray):
        """Eqs. 4.31-4.35: the shape to squeeze toward and the direction to steer.

        A circle of the region's area toward the target, unless a passable gap
        narrower than the region lies ahead (this replan's, or one sensed
        within ``gap_memory`` s): then the ellipse of the same area fitted to
        it, steered to the point ``a`` past the gap's middle along its axis.
        Returns ``((a, b, theta), steer, b_fs)``.
        """
        r_c = self.r_c_
        shape = (r_c, r_c, math.atan2(heading[1], heading[0]))
        steer, b_fs = heading, float("nan")
        fit_gap = gap
        if gap is not None:
            self.seen_gap_ = (t, gap)
        elif self.seen_gap_ is not None and t - self.seen_gap_[0] <= self.gap_memory:
            fit_gap = self.seen_gap_[1]  # walls sensed a moment ago are still there
        if fit_gap is None:
            return shape, steer, b_fs
        b_fs = fit_gap["b_fs"]
        mid_ahead = float((fit_gap["mid"] - oe) @ fit_gap["axis"]) > -self.a_
        fit = fit_to_gap(r_c, b_fs, self.clear_, self.b_min_, self.area_)
        passable = fit[0] <= self._max_aspect() * fit[1] + 1e-9
        if b_fs < 2.0 * (r_c + self.clear_) and mid_ahead and passable:
            shape = (fit[0], fit[1], math.atan2(fit_gap["axis"][1], fit_gap["axis"][0]))
            d_aim = fit_gap["mid"] + fit_gap["axis"] * fit[0] - oe
            steer = d_aim / max(float(np.linalg.norm(d_aim)), 1e-9)
        return shape, steer, b_fs

    def _max_aspect(self) -> float:
        if self.max_aspect is not None:
            return float(self.max_aspect)
        return ROUTE_MAX_ASPECT if self.route_ is not None else STRAIGHT_MAX_ASPECT

    def _update_waiting(self, gap, pts: np.ndarray) -> None:
        """Eqs. 4.36-4.37: wait while a moving obstacle closes the free space.

        The region waits when both the average distance AD of the obstacle
        points to the last gap's middle and the gap's width dropped by more
        than ``wait_tolerance`` since the last replan.
        """
        self.waiting_ = False
        if gap is not None and self.prev_gap_ is not None:
            ad_now = average_distance(pts, self.prev_gap_["mid"])
            if (
                self.prev_ad_ is not None
                and ad_now < self.prev_ad_ * (1 - self.wait_tolerance)
                and gap["b_fs"] < self.prev_gap_["b_fs"] * (1 - self.wait_tolerance)
            ):
                self.waiting_ = True
        if gap is not None:
            self.prev_ad_ = average_distance(pts, gap["mid"])
        self.prev_gap_ = gap

    def _relaxed_shape(self, a_t: float, b_t: float, theta_t: float) -> tuple[float, float, float]:
        """Eqs. 4.32-4.35: ``axis_rate`` of the way to the target shape, the area kept, ``b`` clamped."""
        b_new = self.b_ + self.axis_rate * (b_t - self.b_)
        b_new = min(max(b_new, self.b_min_), self.r_c_)
        a_new = self.area_ / (math.pi * b_new)
        th_new = self.theta_ + self.axis_rate * _wrap(theta_t - self.theta_)
        return a_new, b_new, th_new

    def _region_speed(self, x: np.ndarray, members: np.ndarray, oe: np.ndarray, dist: float) -> float:
        """Eq. 4.32's speed ``k_v |O_T - O_e|``, saturated, slowed while the members lag, 0 while waiting.

        Full speed needs ``follow`` of the members inside the region grown by
        :data:`FOLLOW_GROWTH`; the region stops when it leads their centroid
        by more than its semi-major axis plus the look-ahead (ahead of them it
        would move into space nobody has sensed).
        """
        inside = normalized_radius(x[members], oe, FOLLOW_GROWTH * self.a_, FOLLOW_GROWTH * self.b_,
                                   self.theta_) <= 1.0
        frac_in = float(inside.mean()) if len(inside) else 0.0
        follow = min(1.0, frac_in / self.follow)
        if np.any(members) and float(np.linalg.norm(oe - x[members].mean(axis=0))) > self.a_ + self.look_:
            follow = 0.0
        v = min(self.k_v * dist, self.region_speed * self.vmax_) * follow
        return 0.0 if self.waiting_ else v

    def _pass_behind_movers(self, steer: np.ndarray) -> None:
        """With a route, slide toward the side the moving obstacles near the region have left (:func:`behind_side`).

        The movers near the region are those seen within its major half-axis
        plus :data:`MOVER_NEAR_RINGS` ring radii of its centre (a mover far
        off says nothing about this region's way). A region whose way on is
        blocked by a mover's ring slides sideways; sliding the way the mover
        goes would keep it beside the mover along its lane.
        """
        if self.route_ is None:
            return
        pts, vel = self.route_.movers()
        reach = self.a_ + MOVER_NEAR_RINGS * MOVER_LOOKAHEAD * self.vmax_
        near = np.einsum("ij,ij->i", pts - self.center_, pts - self.center_) <= reach * reach
        side = behind_side(steer, vel[near])
        if side is not None:
            self.slide_side_ = side

    def _with_movers(self, pts_all: np.ndarray) -> np.ndarray:
        """The sensed points and, with a route, a ring of :data:`MOVER_LOOKAHEAD` s of travel round every moving obstacle seen."""
        if self.route_ is None:
            return pts_all
        movers = self.route_.moving_points()
        if len(movers) == 0:
            return pts_all
        return np.vstack([pts_all, ringed(movers, MOVER_LOOKAHEAD * self.vmax_, MOVER_RING)])

    def _move_region(self, pts_all: np.ndarray, x: np.ndarray, members: np.ndarray, steer: np.ndarray,
                     step: float, new_shape: tuple[float, float, float]) -> None:
        """Move and reshape the region to the first clear candidate, or back away from the intruders."""
        oe = self.center_
        margin = self.clear_ * REGION_MARGIN
        shapes = candidate_shapes(new_shape, (self.a_, self.b_, self.theta_))
        lateral_step = max(step, LATERAL_STEP * new_shape[1])
        chosen, self.slide_side_ = search_region_move(
            pts_all, oe, steer, step, lateral_step, shapes, self.slide_side_, margin
        )
        if self.route_ is not None and step > 0 and (chosen is None or np.array_equal(chosen[0], oe)):
            # no clear candidate moves: a routed region steps on along the route if its centre
            # stays clear, whether or not it would still fit where it stands
            chosen = self._overlap_move(pts_all, steer, step, new_shape) or chosen
        if chosen is None:
            centroid = x[members].mean(axis=0) if np.any(members) else None
            chosen = (back_away(pts_all, oe, self.a_, self.b_, self.theta_, margin, centroid, step), *new_shape)
        self.center_, self.a_, self.b_, self.theta_ = (
            np.asarray(chosen[0], float), float(chosen[1]), float(chosen[2]), float(chosen[3])
        )

    def _overlap_move(self, pts_all: np.ndarray, steer: np.ndarray, step: float,
                      new_shape: tuple[float, float, float]):
        """A routed region that fits nowhere: one step along the route, overlapping the obstacles.

        Taken when the centre keeps :data:`ROUTE_CENTRE_CLEARANCE` minimum
        minor axes (plus the candidates' margin) off every sensed point, the
        step turned off the route's direction to slide round a point in its
        way where the straight one would come closer (:func:`centre_slide`); the
        waypoint is in sight of the centre over passable cells, so the centre
        travels free space and the members squeeze into the region's free
        part. None when it would come closer (the region backs away).
        """
        clear = ROUTE_CENTRE_CLEARANCE * self.b_min_ + self.clear_ * REGION_MARGIN
        cand, self.slide_side_ = centre_slide(pts_all, self.center_, steer, step, clear, self.slide_side_)
        return None if cand is None else (cand, *new_shape)

    def _update_formation(self, t: float) -> list[dict]:
        """Algorithm 1: switch to the best spanning tree when the formation no longer fits."""
        from ..formation import fits_region, shape_match

        margin = 0.5 * self.r_s_
        cur, base = self.formation_, self.base_formation_
        if fits_region(cur.layout, self.a_, self.b_, margin):
            if cur is not base and self.b_ >= CIRCLE_MINOR * self.r_c_ and fits_region(base.layout, self.a_, self.b_, margin):
                self.formation_ = base
                return [FormationSwitched(formation=base.name, reason="restored")]
            return []
        if self.b_ >= CIRCLE_MINOR * self.r_c_:
            return []  # a circle: Algorithm 1 acts only on squeezed regions
        new, info = shape_match(base, self.a_, self.b_, self.max_trees, self.rng_, margin)
        if np.array_equal(new.adjacency, cur.adjacency):
            return []
        self.formation_ = new
        return [FormationSwitched(formation=new.name, reason="does not fit", zeta=info["zeta"],
                                  candidates=info["candidates"], spanning_trees=info["spanning_trees"],
                                  a=self.a_, b=self.b_)]

    # --------------------------------------------------------------------- act
    def _detour(
        self, x: np.ndarray, stuck: np.ndarray, center: np.ndarray, hits: np.ndarray, t: float
    ) -> np.ndarray:
        """Velocities of stuck agents from a small vector-field histogram.

        For each stuck agent, 16 headings are scored by how far they run free
        of other bodies (by the agents' separation) and sensed obstacle points
        (by the safety filter's distance off them) (up to ``look`` =
        ``detour_look_``, :data:`DETOUR_LOOK`) and
        by how much they point toward the region; the agent takes the best
        heading with a free run of at least half the look-ahead (else the
        longest free run) and follows it for ``2 look / v_max`` seconds, so it
        walks out of the pocket instead of pressing back into it. "Toward the
        region" is toward :meth:`detour_aims`.

        An agent cut off from the centre (its aim the route's waypoint, a
        point it sees) needs a free run only as far as that aim, and it
        chooses again at every step instead of holding the heading: the
        route is the guide there, and a held heading in a passage that
        bends within the look-ahead carries it past the bend into the wall
        beyond, back and forth.
        """
        idx = np.flatnonzero(stuck)
        look = self.detour_look_
        ang = np.linspace(0, 2 * np.pi, DETOUR_HEADINGS, endpoint=False)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)  # (D, 2)
        # blockers: other agents within reach, and the agent's sensed points
        k = min(len(x), DETOUR_NEIGHBOURS)
        dist, nb = cKDTree(x).query(x[idx], k=k, distance_upper_bound=look + self.metre_)
        valid = np.isfinite(dist) & (nb != idx[:, None]) & (nb < len(x))
        pts = np.where(valid[..., None], x[np.minimum(nb, len(x) - 1)], np.nan)  # (S, K, 2)
        pts = np.concatenate([pts, hits[idx]], axis=1)
        rel = pts - x[idx][:, None, :]  # (S, K', 2)
        proj = np.einsum("skc,dc->sdk", rel, dirs)  # distance along each heading
        perp2 = np.einsum("skc,skc->sk", rel, rel)[:, None, :] - proj**2
        # the distances the safety filter keeps: agents' separation, and its distance off sensed points
        reach2 = np.concatenate([np.full(k, self.min_sep_), np.full(hits.shape[1], self.obstacle_distance_)]) ** 2
        hit = (proj > 0) & (perp2 < reach2)
        free = np.where(hit, proj - np.sqrt(np.maximum(reach2 - perp2, 0.0)), np.inf)
        free = np.nan_to_num(free, nan=np.inf).min(axis=2).clip(max=look)  # (S, D)
        aims, guided = self._detour_aims_guided(x[idx], center)
        to_c = aims - x[idx]
        to_aim = np.linalg.norm(to_c, axis=1)
        to_c /= np.maximum(to_aim, 1e-9)[:, None]
        score = to_c @ dirs.T  # (S, D)
        need = np.where(guided, np.minimum(0.5 * look, to_aim), 0.5 * look)
        ok = free >= need[:, None]
        best = np.where(ok.any(axis=1), np.argmax(np.where(ok, score, -np.inf), axis=1), np.argmax(free, axis=1))
        keep = (self.detour_dir_[idx] >= 0) & (self.detour_until_[idx] > t) & ~guided
        chosen = np.where(keep, self.detour_dir_[idx], best).astype(np.int64)
        self.detour_until_[idx[~keep]] = t + 2.0 * look / self.vmax_
        self.detour_dir_[idx] = chosen
        return DETOUR_SPEED * self.vmax_ * dirs[chosen]

    def detour_aims(self, points: np.ndarray, center: np.ndarray) -> np.ndarray:
        """``(S, 2)``: where stuck agents at ``points`` head for — the region's centre, or the route's waypoint.

        With a route, an agent whose straight line to the centre crosses a
        known obstacle heads for its waypoint toward the planner's targets
        instead: the region travels the same route, so the agent walks round
        the wall (through the door the region took) and catches up, where
        the centre's bearing would press it into the wall.
        """
        return self._detour_aims_guided(points, center)[0]

    def _detour_aims_guided(self, points: np.ndarray, center: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`detour_aims` and ``(S,)`` bool: which of them are the route's waypoints (cut off)."""
        aims = np.repeat(np.asarray(center, dtype=float)[None], len(points), axis=0)
        if self.route_ is None or not len(points):
            return aims, np.zeros(len(points), dtype=bool)
        cut_off = ~self.route_.line_clear(points, aims)
        if np.any(cut_off):
            aims[cut_off] = self.route_.toward(points[cut_off], self.targets_)[0]
        return aims, cut_off

    def cohesion_distance(self, region: VirtualRegion, n_members: int) -> float:
        """``R_s`` of Eq. 4.45 for ``n_members`` agents in ``region``."""
        return cohesion_distance(region.a, region.b, n_members)

    def local_velocity(self, positions: np.ndarray, members: np.ndarray, region: VirtualRegion,
                       cohesion: bool = True, formation=None) -> np.ndarray:
        """The local controller's velocities toward ``region``, before the safety filters.

        ``positions`` may be every agent (with ``members`` the driven ones) or
        just a group's members (``members`` all true, ``cohesion=False``: the
        caller adds the cohesion term over all agents; no formation then).
        ``formation`` is the Plan's formation (None: cohesion mode, Eq. 4.41).
        """
        r_c = math.sqrt(region.area / math.pi)
        n_m = max(1, int(np.count_nonzero(members)))
        R_s = self.cohesion_distance(region, n_m)  # Eq. 4.45
        edges = formation.edges() if formation is not None else None
        # the pull of Eq. 4.4 builds a pressure ~ k_c r_c² at the centre that
        # the short-range cohesion term must carry; r_c² grows with N, so the
        # gain is k_c for up to 50 agents and falls as 50/N beyond
        k_c = self.k_c * min(1.0, FULL_GAIN_AGENTS / n_m) if edges is None else self.k_c
        return ellipse_local_control(
            positions, members, region.center, region.a, region.b, region.theta, r_c,
            k_c=k_c, k_f=self.k_f, k_b=self.k_b, R_s=R_s,
            neighbors=self.cohesion_nl_ if cohesion else None, edges=edges,
        )

    def detour_velocities(self, v: np.ndarray, positions: np.ndarray, stuck: np.ndarray, center: np.ndarray,
                          hits: np.ndarray, t: float) -> np.ndarray:
        """``v`` with the stuck agents' rows replaced by their detour headings."""
        if np.any(stuck):
            v[stuck] = self._detour(positions, stuck, center, hits, t)
        return v

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        """The local controller toward ``plan.regions[0]`` for the agents of ``plan.group`` 0, then safety."""
        members = obs.alive & (plan.group >= 0)
        reg = plan.regions[0]
        u = self.local_velocity(obs.positions, members, reg, formation=plan.formation)
        stuck = plan.stuck if plan.stuck is not None else np.zeros(obs.n, dtype=bool)

        def detour(v: np.ndarray) -> np.ndarray:
            return self.detour_velocities(v, obs.positions, stuck, reg.center, obs.hit_points, obs.t)

        return self.safety_(obs.positions, u, obs.velocities, obs.hit_points, pre=detour)

    def observe_command(self, obs: Observation, command: np.ndarray) -> None:
        self.note_command(obs, command)

    def note_command(self, obs: Observation, u: np.ndarray, touching: np.ndarray | None = None) -> None:
        """Record the step's filtered commands for Eq. 4.46 and which agents touch an obstacle.

        Touching is a range reading within ``TOUCHING_BODIES`` (1.3) body radii
        (the safety filter keeps agents ``OBSTACLE_BODIES`` (1.6) radii off
        what they sense, so only an obstacle that
        drives into an agent gets that close). ``touching`` ``(N,)`` may be
        passed in when several planners share one observation.
        """
        self.cmd_travel_ += drivable_velocity(u, obs.headings, self.drive_) * self.dt_
        if touching is None:
            touching = self.touching(obs)
        self.contact_t_[touching] = obs.t

    def touching(self, obs: Observation) -> np.ndarray:
        """``(N,)`` bool: agents with a range reading within ``TOUCHING_BODIES`` body radii."""
        return readings_within(obs.ranges, TOUCHING_BODIES * self.body_)
