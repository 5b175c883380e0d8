"""Strategy ``apf``: attraction–repulsion–obstacle-avoidance swarm (Chapter 3).

Double-integrator agents (Eq. 3.1) with the control input

``u_i = -u_i^a + u_i^r + u_i^OA + u_i^g``

* attraction (Eq. 3.3): ``u^a = k_a (x_i - x̄) + k_v (v_i - v̄_i)``, ``x̄`` the
  mean position of the swarm, ``v̄_i`` the mean velocity of the neighbours;
* repulsion (Eq. 3.4): ``k_r Σ_j exp(-x_ij² / (δ r_s²)) (x_i - x_j)``;
* obstacle avoidance (Eq. 3.21) from every sensed point ``O`` of
  Eq. 3.20: ``k_OA exp(-d² / r_s²) (x_i - O) / d``;
* the goal (migration) term the thesis omits: ``k_g (v_des - v_i)`` with
  ``v_des`` pointing at the target, slowing inside ``goal_slow_radius`` and
  sliding along sensed obstacles instead of pushing into them.

Gains are fixed (``params``), or tuned per agent and step by a
metaheuristic (``tuner: pso | bfo | bgpso | psoabg | bat``) minimising Θ_i of
Eq. 3.22 on the look-ahead state (:mod:`swarmshape.tuning.objective`); see
docs/interpretation.md for every reading of the thesis's equations.
"""

from __future__ import annotations

import math

import numpy as np

from ..accel import backend, njit
from ..arrays import exp_decay, rows
from ..nav import make_route, route_problems
from ..neighbors import NeighborList, pair_sum, scatter_add
from .base import Observation, Plan, Strategy, booleans, integers, positive
from .safety import SafetyFilter, min_separation, plant_errors
from .tour import TargetTour, target_costs, tour_needed

__all__ = ["APFStrategy", "apf_control", "apf_terms", "combine_terms", "repulsion_and_velocity_sums", "GAIN_NAMES"]

#: the tuned gains, in the order of the tuners' search space
GAIN_NAMES = ("k_a", "k_v", "k_r", "k_oa")
#: runs with at most this many agents record every agent's gains
GAINS_PER_AGENT_MAX = 32

#: Swarm size up to which Eq. 3.3's attraction acts in full (:func:`attraction_scale`): the region
#: strategies' convergence gain starts to fall at the same size, and Chapter 3's swarms are all smaller.
FULL_ATTRACTION_AGENTS = 50

#: What Θ_i's velocity term matches: the neighbours' velocity moved on by the agent's own goal term, or now.
VELOCITY_CONSENSUS = ("goal", "now")
#: What Θ_i's progress term scores for an agent cut off from the swarm by a known wall: its own approach to its
#: own goal, or the swarm centre's approach to the centre's waypoint.
APART_PROGRESS = ("own", "swarm")


def apf_terms(
    positions: np.ndarray,
    velocities: np.ndarray,
    alive: np.ndarray,
    hit_points: np.ndarray,
    target: np.ndarray,
    *,
    k_g: float,
    delta: float,
    r_s: float,
    goal_speed: float,
    goal_slow_radius: float,
    neighbor_radius: float,
    oa_range: float,
    neighbors: NeighborList | None = None,
    apart: np.ndarray | None = None,
    groups: np.ndarray | None = None,
    full_attraction: float | None = None,
) -> dict[str, np.ndarray]:
    """The unit-gain terms of Eqs. 3.3, 3.4 and 3.21 and the goal term, each ``(N, 2)``.

    The command is linear in the gains: ``u = −k_a A − k_v W + k_r R + k_oa O + G``
    with ``A = x_i − x̄``, ``W = v_i − v̄_i`` (Eq. 3.3),
    ``R = Σ_j exp(−x_ij²/(δ r_s²)) (x_i − x_j)`` (Eq. 3.4),
    ``O = Σ_O exp(−d²/r_s²) (x_i − O)/d`` (Eq. 3.21) and the goal term ``G``.
    Also returns ``vbar`` (the neighbours' mean velocity) and ``xbar``.
    ``apart`` ``(N,)`` bool marks agents cut off from the swarm by a known
    obstacle (the route's map): they neither feel the attraction nor count
    in ``x̄``, and follow their goal term (their route) back; None: nobody.
    ``groups`` ``(N,)`` int gives each agent the swarm it coheres with
    (``x̄`` per swarm: the worlds of a batch, :mod:`swarmshape.batch`);
    None: one swarm. ``full_attraction``: ``A`` is scaled by
    :func:`attraction_scale` (None: Eq. 3.3 as printed, at any size).
    """
    n = len(positions)
    zero = np.zeros((n, 2))
    out = {"A": zero, "W": zero, "R": zero, "O": zero, "G": zero, "vbar": zero, "xbar": np.zeros(2)}
    idx = np.flatnonzero(alive)
    if len(idx) == 0:
        return out
    x = positions
    v = velocities
    together = idx if apart is None or apart[idx].all() else idx[~apart[idx]]
    xbar = x[together].mean(axis=0) if groups is None else group_centroids(x, together, groups)

    # neighbour pairs within the cutoff (KD-tree), repulsion (3.4) and v̄_i
    if neighbors is None:
        neighbors = NeighborList(neighbor_radius, skin=0.0)
    i, j, diff, d2 = neighbors.pairs(x, alive)
    rep, deg, vsum = repulsion_and_velocity_sums(n, i, j, diff, exp_decay(d2, delta * r_s * r_s), v,
                                                 neighbors.backend)
    vbar = np.where(deg[:, None] > 0, vsum / np.maximum(deg, 1)[:, None], v)

    # obstacle avoidance (3.21) from each sensed point (3.20), over the finite hits only
    compiled = neighbors.backend == "numba"
    ag, ray, rel, dist = sensed_readings(x, hit_points, oa_range, compiled)
    dsafe = np.maximum(dist, 1e-9)
    weight = np.exp(-(dsafe**2) / (r_s * r_s)) / dsafe
    if compiled:
        avoid, who, first = _readings_compiled(n, ag, weight, rel, dist)
    else:
        avoid = scatter_add(n, ag, weight[:, None] * rel)
        none = np.zeros(0, dtype=np.int64)
        who, first = nearest_reading(n, hit_points.shape[1], ag, ray, dist) if len(ag) else (none, none)

    # goal term with sliding along the nearest sensed obstacle
    if compiled:
        goal = _goal_compiled(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(v, dtype=float),
                              np.ascontiguousarray(np.broadcast_to(target, x.shape), dtype=float),
                              float(goal_speed), float(goal_slow_radius), float(k_g), who, first,
                              np.ascontiguousarray(rel), dsafe)
    else:
        goal = k_g * (goal_velocity(x, target, goal_speed, goal_slow_radius, rel, dsafe, who, first) - v)
    attract = x - (xbar if groups is None else xbar[groups])
    scale = attraction_scale(idx, groups, full_attraction)
    if scale is not None:
        attract *= scale
    if apart is not None:
        attract[apart] = 0.0
    return {"A": attract, "W": v - vbar, "R": rep, "O": avoid, "G": goal, "vbar": vbar, "xbar": xbar}


def goal_velocity(x, target, goal_speed, goal_slow_radius, rel, dsafe, who, first):
    """The goal term's desired velocity ``(N, 2)``: toward the target, slowing within ``goal_slow_radius``.

    Each agent in ``who`` slides along its nearest reading (``first``
    indexes ``rel`` and ``dsafe``): the part of the velocity into it is
    removed.
    """
    to_goal = np.broadcast_to(target, x.shape) - x
    gdist = np.sqrt(np.einsum("ij,ij->i", to_goal, to_goal))
    gdir = to_goal / np.maximum(gdist, 1e-9)[:, None]
    v_des = gdir * (goal_speed * np.minimum(1.0, gdist / goal_slow_radius))[:, None]
    if len(who):
        normal = rel[first] / dsafe[first][:, None]
        into = np.einsum("ij,ij->i", v_des[who], normal)
        slide = into < 0
        v_des[who[slide]] -= into[slide, None] * normal[slide]
    return v_des


def goal_term_loops(x, v, target, goal_speed, slow, k_g, who, first, rel, dsafe):
    """The goal term ``k_g (v_des − v)`` ``(N, 2)`` of :func:`goal_velocity` in one pass: the same numbers."""
    n = x.shape[0]
    v_des = np.empty((n, 2))
    for a in range(n):
        tx = target[a, 0] - x[a, 0]
        ty = target[a, 1] - x[a, 1]
        gd = np.sqrt(tx * tx + ty * ty)
        g = max(gd, 1e-9)
        speed = goal_speed * min(1.0, gd / slow)
        v_des[a, 0] = tx / g * speed
        v_des[a, 1] = ty / g * speed
    for q in range(len(who)):
        a = who[q]
        f = first[q]
        nx = rel[f, 0] / dsafe[f]
        ny = rel[f, 1] / dsafe[f]
        into = v_des[a, 0] * nx + v_des[a, 1] * ny
        if into < 0:
            v_des[a, 0] -= into * nx
            v_des[a, 1] -= into * ny
    out = np.empty((n, 2))
    for a in range(n):
        out[a, 0] = k_g * (v_des[a, 0] - v[a, 0])
        out[a, 1] = k_g * (v_des[a, 1] - v[a, 1])
    return out


_goal_compiled = njit(goal_term_loops)


def sensed_readings(x: np.ndarray, hit_points: np.ndarray, oa_range: float,
                    compiled: bool = False) -> tuple[np.ndarray, ...]:
    """The sensed points within ``oa_range`` (Eq. 3.20): ``(agent, ray, x_i − O, |x_i − O|)``, row-major.

    ``compiled``: one pass of :func:`sensed_readings_loops` (the same numbers).
    """
    if compiled:
        return _sensed_compiled(np.ascontiguousarray(x, dtype=float), np.ascontiguousarray(hit_points, dtype=float),
                                float(oa_range))
    ag, ray = np.nonzero(np.isfinite(hit_points[..., 0]))
    rel = x[ag] - hit_points[ag, ray]
    dist = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    keep = dist <= oa_range
    return ag[keep], ray[keep], rel[keep], dist[keep]


def sensed_readings_loops(x, hit_points, oa_range):
    """:func:`sensed_readings` as loops: count the kept readings, then write them."""
    n, m = hit_points.shape[0], hit_points.shape[1]
    total = 0
    for write in range(2):
        if write:
            ag = np.empty(total, dtype=np.int64)
            ray = np.empty(total, dtype=np.int64)
            rel = np.empty((total, 2))
            dist = np.empty(total)
        k = 0
        for a in range(n):
            for r in range(m):
                hx = hit_points[a, r, 0]
                if not np.isfinite(hx):
                    continue
                dx = x[a, 0] - hx
                dy = x[a, 1] - hit_points[a, r, 1]
                d = np.sqrt(dx * dx + dy * dy)
                if not d <= oa_range:
                    continue
                if write:
                    ag[k] = a
                    ray[k] = r
                    rel[k, 0] = dx
                    rel[k, 1] = dy
                    dist[k] = d
                k += 1
        total = k
    return ag, ray, rel, dist


_sensed_compiled = njit(sensed_readings_loops)


def readings_sums_loops(n, ag, weight, rel, dist):
    """Eq. 3.21's sum per agent and each reading agent's nearest reading, in one pass over the readings.

    The sums add in the readings' order (as ``scatter_add``); the nearest
    reading is the first of the least distance (as :func:`nearest_reading`).
    Returns ``(avoid (n, 2), who, first)``.
    """
    avoid = np.zeros((n, 2))
    best = np.full(n, np.inf)
    at = np.full(n, -1, dtype=np.int64)
    for k in range(len(ag)):
        a = ag[k]
        avoid[a, 0] += weight[k] * rel[k, 0]
        avoid[a, 1] += weight[k] * rel[k, 1]
        if dist[k] < best[a]:
            best[a] = dist[k]
            at[a] = k
    count = 0
    for a in range(n):
        if at[a] >= 0:
            count += 1
    who = np.empty(count, dtype=np.int64)
    first = np.empty(count, dtype=np.int64)
    c = 0
    for a in range(n):
        if at[a] >= 0:
            who[c] = a
            first[c] = at[a]
            c += 1
    return avoid, who, first


_readings_compiled = njit(readings_sums_loops)


def nearest_reading(n: int, m: int, ag: np.ndarray, ray: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each reading agent's nearest reading: ``(who, first)``, agents ascending, ``first`` indexing ``ag``.

    ``ag``, ``ray`` and ``dist`` list readings in row-major order of an
    ``(n, m)`` agent × ray table; of equal distances the lower ray wins.
    """
    table = np.full((n, m), np.inf)
    table[ag, ray] = dist
    where = np.full((n, m), -1, dtype=np.int64)
    where[ag, ray] = np.arange(len(ag))
    who = np.flatnonzero(np.isfinite(table).any(axis=1))
    return who, where[who, np.argmin(table[who], axis=1)]


def attraction_scale(alive: np.ndarray, groups: np.ndarray | None,
                     full_agents: float | None) -> float | np.ndarray | None:
    """The factor on Eq. 3.3's attraction: 1 in a swarm of up to ``full_agents`` agents, ``full_agents / N`` beyond.

    The attraction ``k_a (x_i − x̄)`` grows with the distance to the
    centroid, and the pressure it builds at a swarm's centre, summed along
    a radius, with the swarm's area: with ``N``. Eq. 3.4's repulsion per
    pair does not grow, so a large swarm packs tighter, and where a passage
    makes it stretch, its front is held within ``k_g v_des / k_a`` of the
    centroid (0.7 m at the default gains and 1 m/s) however many agents must pass.
    Scaling by ``full_agents / N`` keeps that pressure at a
    ``full_agents``-agent swarm's (the same rule as the region strategies'
    convergence gain). ``alive``: indices of the agents that count; N is
    counted per swarm of ``groups`` (None: one swarm). Returns None where
    every swarm is at most ``full_agents`` strong (or ``full_agents`` is
    None), else the factor (one swarm) or ``(N, 1)`` factors for the rows
    of the attraction term (``groups``).
    """
    if full_agents is None or len(alive) == 0:
        return None
    if groups is None:
        if len(alive) <= full_agents:
            return None
        return full_agents / len(alive)
    count = np.bincount(groups[alive], minlength=int(groups.max(initial=-1)) + 1)
    if count.max(initial=0) <= full_agents:
        return None
    return np.minimum(1.0, full_agents / np.maximum(count, 1))[groups][:, None]


def group_centroids(x: np.ndarray, members: np.ndarray, groups: np.ndarray) -> np.ndarray:
    """``(G, 2)`` centroid of each group's ``members`` (``x̄`` of Eq. 3.3 per swarm); a group without members: 0."""
    g = groups[members]
    size = max(int(groups.max(initial=-1)) + 1, 0)
    count = np.bincount(g, minlength=size).astype(float)
    sums = np.stack([np.bincount(g, weights=x[members, k], minlength=size) for k in (0, 1)], axis=1)
    return sums / np.maximum(count, 1.0)[:, None]


def repulsion_and_velocity_sums(n: int, i: np.ndarray, j: np.ndarray, diff: np.ndarray, w: np.ndarray,
                                v: np.ndarray, kernel: str = "numpy") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pair sums of Eqs. 3.3–3.4 over the pairs ``(i, j)``: repulsion ``(n, 2)``, degree ``(n,)``, Σ v_j ``(n, 2)``.

    Repulsion: agent ``i`` gets ``+w·diff``, agent ``j`` gets ``−w·diff``
    (``w = exp(−x_ij²/(δ r_s²))``); each agent's neighbour count; and the
    sum of its neighbours' velocities (for ``v̄_i``). ``kernel="numba"``
    runs one compiled pass that sums in ``np.bincount``'s order, so the
    result is bit-identical to the numpy expression.
    """
    if kernel == "numba":
        return _apf_pairs_compiled(n, i, j, np.ascontiguousarray(diff), w, np.ascontiguousarray(v, dtype=float))
    rep = pair_sum(n, i, j, w[:, None] * diff)
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    vsum = scatter_add(n, np.concatenate([i, j]), np.concatenate([rows(v, j), rows(v, i)]))
    return rep, deg, vsum


def repulsion_and_velocity_sums_loops(n, i, j, diff, w, v):
    """:func:`repulsion_and_velocity_sums` as loops, summing per agent in ``np.bincount``'s order.

    The repulsion accumulates the ``+`` and ``−`` sides apart and subtracts
    them (as :func:`~swarmshape.neighbors.pair_sum` does); the velocity sum
    adds every pair's ``v_j`` at ``i`` first, then every ``v_i`` at ``j``
    (the order of the concatenated index ``[i, j]``).
    """
    plus = np.zeros((n, 2))
    minus = np.zeros((n, 2))
    deg = np.zeros(n, dtype=np.int64)
    vsum = np.zeros((n, 2))
    for p in range(len(i)):
        a = i[p]
        b = j[p]
        vx = w[p] * diff[p, 0]
        vy = w[p] * diff[p, 1]
        plus[a, 0] += vx
        plus[a, 1] += vy
        minus[b, 0] += vx
        minus[b, 1] += vy
        deg[a] += 1
        deg[b] += 1
        vsum[a, 0] += v[b, 0]
        vsum[a, 1] += v[b, 1]
    for p in range(len(i)):
        a = i[p]
        b = j[p]
        vsum[b, 0] += v[a, 0]
        vsum[b, 1] += v[a, 1]
    return plus - minus, deg, vsum


_apf_pairs_compiled = njit(repulsion_and_velocity_sums_loops)


def combine_terms(terms: dict[str, np.ndarray], gains: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """``u = −k_a A − k_v W + k_r R + k_oa O + G`` (Eq. 3.2/3.5) for gains ``(4,)`` or ``(N, 4)``."""
    g = np.broadcast_to(np.asarray(gains, dtype=float), (len(alive), 4))
    u = (-g[:, 0:1] * terms["A"] - g[:, 1:2] * terms["W"] + g[:, 2:3] * terms["R"] + g[:, 3:4] * terms["O"]
         + terms["G"])
    u = np.array(u, copy=True)
    u[~np.asarray(alive, dtype=bool)] = 0.0
    return u


def apf_control(
    positions: np.ndarray,
    velocities: np.ndarray,
    alive: np.ndarray,
    hit_points: np.ndarray,
    target: np.ndarray,
    *,
    k_a: float,
    k_v: float,
    k_r: float,
    k_oa: float,
    k_g: float,
    delta: float,
    r_s: float,
    goal_speed: float,
    goal_slow_radius: float,
    neighbor_radius: float,
    oa_range: float,
    neighbors: NeighborList | None = None,
) -> np.ndarray:
    """Acceleration command ``(N, 2)`` of Eqs. 3.2–3.5 and 3.21 plus the goal term.

    Parameters
    ----------
    positions, velocities
        ``(N, 2)`` state, metres and metres per second.
    alive
        ``(N,)`` agents that take part (others get zero command).
    hit_points
        ``(N, m, 2)`` sensed obstacle points (Eq. 3.20), ``nan`` where none.
    target
        ``(2,)`` or ``(N, 2)`` goal of each agent.
    k_a, k_v, k_r, k_oa, k_g
        Gains of attraction (3.3), velocity consensus (3.3), repulsion (3.4),
        obstacle avoidance (3.21) and goal tracking.
    delta, r_s
        Repulsion shape ``δ`` and region of repulsion ``r^s`` (Eq. 3.4).
    goal_speed, goal_slow_radius
        Cruise speed toward the target and the radius inside which it tapers.
    neighbor_radius
        Radius of the neighbourhood ``N_i`` for ``v̄_i`` and the repulsion cutoff.
    oa_range
        Sensed points farther than this are ignored (Eq. 3.21 is < 1e-3 there).
    neighbors
        Optional :class:`~swarmshape.neighbors.NeighborList` (cutoff
        ``neighbor_radius``) reused between calls; a fresh KD-tree otherwise.
    """
    terms = apf_terms(
        positions, velocities, alive, hit_points, target, k_g=k_g, delta=delta, r_s=r_s, goal_speed=goal_speed,
        goal_slow_radius=goal_slow_radius, neighbor_radius=neighbor_radius, oa_range=oa_range, neighbors=neighbors,
    )
    return combine_terms(terms, np.array([k_a, k_v, k_r, k_oa]), alive)


def route_goals(route, obs: Observation, centre: np.ndarray, target: np.ndarray,
                observe: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(N, 2)`` the point each agent's goal term heads for along ``route`` to ``target``, the swarm
    centre's (``centre``) waypoint, and ``(N,)`` each agent's route cost to go from where its point is a
    waypoint (0 where it is the target: the straight line to it is clear, or the agent is not alive).

    The map is fed ``obs`` first, unless ``observe`` is false (the caller fed it). Each alive agent
    follows its own waypoint, except where it is routed (it does not see the target) and its heading
    for that waypoint parts from its heading for the centre's waypoint, over the same reach
    (:func:`equal_reach`), by more than the swarm is wide (:func:`wider_than_swarm`) and round a known
    obstacle (:func:`other_way_round`), while it sees the centre's waypoint: then it heads for the
    centre's. In front of a divider the ridge of the navigation function runs through the swarm, and
    per-agent waypoints send each side to its own lane while the attraction terms hold it together;
    the swarm then goes the centre's way. Round an obstacle narrower than the swarm the agents keep
    their own ways and the swarm closes behind it. An agent not alive keeps the target.
    """
    goals = np.repeat(target[None], obs.n, axis=0)
    if observe:
        route.observe(obs)
    idx = np.flatnonzero(np.asarray(obs.alive, dtype=bool))
    wp, remaining, routed = route.toward(np.vstack([obs.positions[idx], centre[None]]), target[None], obs.t)
    own, shared = wp[:-1], wp[-1]
    x = obs.positions[idx]
    a, b = equal_reach(x, own, shared)
    ask = np.flatnonzero(routed[:-1] & wider_than_swarm(a - b, x - centre))
    join = np.zeros(len(idx), dtype=bool)
    join[ask] = other_way_round(route, x[ask], a[ask], b[ask])
    join[join] = route.line_clear(x[join], np.repeat(shared[None], int(join.sum()), axis=0))
    goals[idx] = np.where(join[:, None], shared[None], own)
    to_go = np.zeros(obs.n)
    to_go[idx] = np.where(routed[:-1] | join, remaining[:-1], 0.0)
    return goals, shared, to_go


def taper_points(x: np.ndarray, goals: np.ndarray, to_go: np.ndarray) -> np.ndarray:
    """``goals`` ``(N, 2)`` moved out along each agent's heading for them to its way still to go ``to_go`` [m].

    The goal term's speed tapers within ``goal_slow_radius`` of its point.
    A waypoint lies at most the route's look-ahead ahead, and nearer round
    a corner, so an agent heading for one would slow wherever the look-ahead
    is shorter than that radius (a large swarm's, which grows with its goal
    tolerance) and at every corner. Moved out to the route's cost to go,
    the point keeps the heading and the taper counts the way left to the
    target. Points nearer than their ``to_go`` are moved; the others (the
    target itself, ``to_go`` 0) are returned as they are.
    """
    rel = goals - x
    d = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    out = np.array(goals, dtype=float, copy=True)
    far = (to_go > d) & (d > 0.0)
    out[far] = x[far] + rel[far] * (to_go[far] / d[far])[:, None]
    return out


def equal_reach(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points along ``x → a`` and ``x → b`` (each ``(N, 2)``; ``b`` may be one point) at the nearer one's
    distance from ``x``: two headings compared over the same reach."""
    u, v = a - x, np.broadcast_to(b, x.shape) - x
    du, dv = np.linalg.norm(u, axis=1), np.linalg.norm(v, axis=1)
    reach = np.minimum(du, dv)
    return (x + u * (reach / np.maximum(du, 1e-12))[:, None],
            x + v * (reach / np.maximum(dv, 1e-12))[:, None])


#: A uniform disc of RMS radius ρ is ``2 √2 ρ`` wide: the width of a swarm in units of its RMS distance from its
#: centre.
SWARM_WIDTH_RMS = 2.0 * math.sqrt(2.0)

#: Where the lines of :func:`other_way_round` end on the segment between two waypoints, as fractions of it:
#: a known obstacle narrower than a quarter of that segment can slip between the lines.
WAY_ROUND_FAN = (0.25, 0.5, 0.75)


def wider_than_swarm(gaps: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: each gap ``(N, 2)`` is longer than the swarm is wide.

    The width is :data:`SWARM_WIDTH_RMS` times the RMS length of ``offsets``
    (each agent's offset from the swarm centre). Two waypoints closer than that
    lie round an obstacle the swarm flows past on both sides and closes
    behind; farther apart, the two ways tear it.
    """
    width2 = SWARM_WIDTH_RMS**2 * float(np.einsum("ij,ij->", offsets, offsets)) / max(len(offsets), 1)
    return np.einsum("ij,ij->i", gaps, gaps) > width2


def other_way_round(route, x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: ``x`` sees ``b``, and heading for ``a`` goes another way round a known obstacle.

    ``a`` is a point ``x`` sees (along its own heading). The straight
    paths ``x → a → b`` and ``x → b`` go the same way round every obstacle
    unless one lies in the triangle ``(x, a, b)``; the test is a fan of
    straight lines from ``x`` to points of the segment ``a b``
    (:data:`WAY_ROUND_FAN`) and the segment itself, each checked against
    ``route``'s known obstacles (:meth:`line_clear`: a body radius of
    clearance).
    """
    n = len(x)
    if n == 0:
        return np.zeros(0, dtype=bool)
    t = np.asarray(WAY_ROUND_FAN)
    fan = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]  # (N, F, 2)
    # lines: x → b, x → each fan point, a → b
    starts = np.concatenate([np.repeat(x[:, None, :], 1 + len(t), axis=1), a[:, None, :]], axis=1)
    ends = np.concatenate([b[:, None, :], fan, b[:, None, :]], axis=1)
    clear = route.line_clear(starts.reshape(-1, 2), ends.reshape(-1, 2)).reshape(n, len(t) + 2)
    return clear[:, 0] & ~clear[:, 1:].all(axis=1)


def route_apart(route, obs: Observation, centre: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: alive agents whose straight line to ``centre`` crosses an obstacle ``route`` knows."""
    apart = np.zeros(obs.n, dtype=bool)
    idx = np.flatnonzero(np.asarray(obs.alive, dtype=bool))
    apart[idx] = ~route.line_clear(obs.positions[idx], np.repeat(centre[None], len(idx), axis=0))
    return apart


def world_observation(obs: Observation, span: slice, target: np.ndarray) -> Observation:
    """The rows ``span`` of a batch's observation (one world's agents) with that world's ``target``."""
    return Observation(t=obs.t, positions=obs.positions[span], velocities=obs.velocities[span],
                       headings=obs.headings[span], alive=obs.alive[span], ranges=obs.ranges[span],
                       hit_points=obs.hit_points[span], targets=target[None],
                       ray_angles=None if obs.ray_angles is None else obs.ray_angles[span])


class APFStrategy(Strategy):
    """Chapter 3 attraction/repulsion/obstacle-avoidance swarm, fixed or tuned gains.

    Parameters
    ----------
    k_a, k_v, k_r, k_oa
        Gains of Eqs. 3.3, 3.4 and 3.21 (the starting gains when tuned).
    k_g
        Goal-tracking gain, 1/s (the migration term of docs/interpretation.md).
    delta
        ``δ`` of Eq. 3.4; Theorem 1 needs ``sqrt(δ) >= 2``.
    goal_speed
        Cruise speed toward the target as a fraction of ``swarm.max_speed``.
    goal_slow_radius
        Distance to the target below which the cruise speed tapers, metres;
        default: the scenario's ``goal_tolerance``.
    neighbor_radius
        Neighbourhood radius in units of ``r^s``; default: where Eq. 3.4 decays
        to 1e-3 of its peak.
    tuner
        ``none`` (fixed gains) or a registered tuner (``pso``, ``bfo``,
        ``bgpso``, ``psoabg``, ``bat``, ``bbat``) that sets each agent's gains
        ``(k_a, k_v, k_r, k_oa)`` by minimising Θ_i (Eq. 3.22).
    tuner_params
        The tuner's own settings (e.g. ``{particles: 50, iterations: 50}``).
    tune_every
        Steps between tunings (1: every step, as in the thesis).
    lookahead
        Seconds the candidate command is held to predict the state Θ_i is
        evaluated on.
    gain_bounds
        ``[[lo, hi]] × 4`` bounds of ``k_a, k_v, k_r, k_oa``.
    theta_weights
        Weights ``(w_T, w_v, w_r, w_o)`` of Θ_i's four terms.
    neighbours_k
        Nearest neighbours in Θ_i's cohesion term.
    neighbour_motion
        ``static`` or ``constant_velocity``: where Θ_i's cohesion and
        collision terms take the neighbours to be after the look-ahead — where
        they are, or moved on at their observed velocities (see
        docs/interpretation.md, "Chapter 3": 30 agents press together far
        less with ``constant_velocity``).
    safety
        Pass the command through the shared safety filter
        (:class:`~swarmshape.control.safety.SafetyFilter`, as the region
        strategies do): the velocity the command would reach in one step is
        filtered so no two agents close in below 2.3 body radii and none
        drives into a sensed obstacle, and the command becomes the
        acceleration to that velocity. ``false`` (with ``attraction_agents:
        null`` beyond 50 agents) runs the thesis's pure model of Eqs. 3.2-3.5
        (large swarms started in formation then collapse onto their centroid:
        the attraction grows with the swarm, the repulsion does not).
    arrival_consensus
        ``true`` (default): for an agent outside the goal disc, neighbours
        that have arrived are left out of the velocity Θ_i matches
        (:func:`~swarmshape.tuning.objective.arrival_consensus`), so a
        tuned straggler does not stop beside a swarm at rest at the target;
        ``false``: Θ_i matches ``v̄_i`` of Eq. 3.3 always (Chapter 3's tables).
    velocity_consensus
        ``goal`` (default): Θ_i's velocity term matches the neighbours'
        velocity moved on by the agent's own goal term over the look-ahead
        (:func:`~swarmshape.tuning.objective.goal_consensus`), so the tuner
        lets the swarm speed up together; ``now``: their velocity now,
        as Eq. 3.22 prints it (Chapter 3's tables).
    apart_progress
        ``own`` (default): for an agent cut off from the swarm by a known wall
        (the route on), Θ_i's progress term scores the agent's own approach
        to its own goal along its route
        (:func:`~swarmshape.tuning.objective.progress_origin`); ``swarm``: the
        swarm centre's approach to the centre's waypoint, as for every other
        agent. Without the route no agent is cut off.
    route
        ``true`` (default): each agent's goal term points along the route
        over the swarm's shared occupancy map (:class:`~swarmshape.nav.Route`)
        where the straight line to the target crosses a known obstacle, and
        the tuner's Θ_i measures progress toward the swarm centre's
        waypoint (an agent cut off: see ``apart_progress``); a mapping sets
        the route's options; ``false``: straight at the target (the thesis's
        model).
    attraction_agents
        Swarm size up to which Eq. 3.3's attraction acts in full; in a larger
        swarm it is scaled by ``attraction_agents / N``
        (:func:`attraction_scale`: its pressure at the swarm's centre grows
        with N, and it holds a large swarm's front within a metre of the
        centroid where a passage makes the swarm stretch). Default 50: every
        swarm of Chapter 3 is smaller. ``null``: Eq. 3.3 as printed at any size.
    tour
        ``true`` (default): under ``mission.targets: all`` with two targets
        or more, the swarm visits the targets in turn, the nearest not yet
        visited first (:class:`~swarmshape.control.tour.TargetTour`);
        ``false``: every agent heads for the first target.
    kernel
        ``auto | numpy | numba``: how Θ_i is evaluated (numba: the ``fast``
        extra; ``auto`` uses it when installed). Both give the same costs to
        rounding, so a run's trajectory can differ between the two after many
        steps; on one installation a seed always gives the same run.
    """

    name = "apf"
    command_kind = "acceleration"
    structural_density = "6.25"
    timing_keys = ("tune_time", "tune_time_per_step")

    def __init__(
        self,
        *,
        k_a: float = 2.0,
        k_v: float = 0.8,
        k_r: float = 6.0,
        k_oa: float = 25.0,
        k_g: float = 2.0,
        delta: float = 4.0,
        goal_speed: float = 0.7,
        goal_slow_radius: float | None = None,
        neighbor_radius: float | None = None,
        tuner: str = "none",
        tuner_params: dict | None = None,
        tune_every: int = 1,
        lookahead: float = 0.5,
        gain_bounds: list | None = None,
        theta_weights: list | None = None,
        neighbours_k: int = 6,
        kernel: str = "auto",
        neighbour_motion: str = "static",
        safety: bool = True,
        arrival_consensus: bool = True,
        velocity_consensus: str = "goal",
        apart_progress: str = "own",
        attraction_agents: int | None = FULL_ATTRACTION_AGENTS,
        route=True,
        tour: bool = True,
    ):
        self.k_a = k_a
        self.k_v = k_v
        self.k_r = k_r
        self.k_oa = k_oa
        self.k_g = k_g
        self.delta = delta
        self.goal_speed = goal_speed
        self.goal_slow_radius = goal_slow_radius
        self.neighbor_radius = neighbor_radius
        self.tuner = tuner
        self.tuner_params = tuner_params
        self.tune_every = tune_every
        self.lookahead = lookahead
        self.gain_bounds = gain_bounds
        self.theta_weights = theta_weights
        self.neighbours_k = neighbours_k
        self.kernel = kernel
        self.neighbour_motion = neighbour_motion
        self.safety = safety
        self.arrival_consensus = arrival_consensus
        self.velocity_consensus = velocity_consensus
        self.apart_progress = apart_progress
        self.attraction_agents = attraction_agents
        self.route = route
        self.tour = tour

    def validate(self) -> list[str]:
        p = self.get_params()
        problems = positive(p, ("k_a", "k_v", "k_r", "k_oa", "k_g"), allow_zero=True)
        problems += positive(p, ("delta", "goal_speed"))
        for name in ("goal_slow_radius", "neighbor_radius"):
            if p[name] is not None:
                problems += positive(p, (name,))
        if p["attraction_agents"] is not None:
            problems += integers(p, {"attraction_agents": 1})
        for name in ("safety", "arrival_consensus"):
            if not isinstance(p[name], bool):
                problems.append(f"{name}: must be true or false, got {p[name]!r}")
        if not problems and self.goal_speed > 1:
            problems.append(f"goal_speed: must be <= 1 (a fraction of max_speed), got {self.goal_speed}")
        problems += self._tuning_problems()
        return problems + route_problems(p["route"])

    def _tuning_problems(self) -> list[str]:
        from ..errors import ParameterError
        from ..tuning import tuners

        p = self.get_params()
        problems = []
        if not isinstance(p["tuner"], str) or (p["tuner"] != "none" and p["tuner"] not in tuners):
            problems.append(f"tuner: unknown tuner {p['tuner']!r} (known: none, {', '.join(tuners.names())})")
        elif p["tuner"] != "none":
            if p["tuner_params"] is not None and not isinstance(p["tuner_params"], dict):
                problems.append(f"tuner_params: must be a mapping, got {p['tuner_params']!r}")
            else:
                try:
                    tuners.make(p["tuner"], p["tuner_params"] or {}, "tuner_params")
                except ParameterError as err:
                    problems += list(err.problems)
        elif p["tuner_params"]:
            problems.append("tuner_params: given but tuner is 'none'")
        problems += integers(p, {"tune_every": 1, "neighbours_k": 0})
        problems += positive(p, ("lookahead",))
        gb = p["gain_bounds"]
        if gb is not None:
            arr = np.asarray(gb, dtype=object)
            ok = arr.shape == (4, 2) and all(
                isinstance(v, int | float) and not isinstance(v, bool) and np.isfinite(v) for v in arr.ravel()
            )
            if not ok or np.any(np.asarray(gb, dtype=float)[:, 0] > np.asarray(gb, dtype=float)[:, 1]) or np.any(
                np.asarray(gb, dtype=float) < 0
            ):
                problems.append(f"gain_bounds: must be 4 pairs [lo, hi] with 0 <= lo <= hi, got {gb!r}")
        tw = p["theta_weights"]
        if tw is not None and (
            not isinstance(tw, list | tuple) or len(tw) != 4
            or not all(isinstance(v, int | float) and not isinstance(v, bool) and v >= 0 for v in tw)
        ):
            problems.append(f"theta_weights: must be 4 numbers >= 0, got {tw!r}")
        if p["velocity_consensus"] not in VELOCITY_CONSENSUS:
            problems.append(f"velocity_consensus: must be one of {', '.join(VELOCITY_CONSENSUS)}, "
                            f"got {p['velocity_consensus']!r}")
        if p["apart_progress"] not in APART_PROGRESS:
            problems.append(f"apart_progress: must be one of {', '.join(APART_PROGRESS)}, "
                            f"got {p['apart_progress']!r}")
        if p["neighbour_motion"] not in ("static", "constant_velocity"):
            problems.append(f"neighbour_motion: must be 'static' or 'constant_velocity', got {p['neighbour_motion']!r}")
        problems += booleans(p, ("tour",))
        try:
            backend(p["kernel"])
        except ValueError as err:
            problems.append(str(err))
        return problems

    def reset(self, context, rng: np.random.Generator) -> None:
        self.r_s_ = float(context.repulsion_radius)
        self.target_ = np.asarray(context.targets[0], dtype=float)
        self.speed_ = self.goal_speed * float(context.max_speed)
        self.slow_ = float(self.goal_slow_radius or context.goal_tolerance)
        cutoff = np.sqrt(self.delta * np.log(1e3))  # exp(-x²/(δ r²)) = 1e-3
        self.neighbor_radius_ = float(self.neighbor_radius or cutoff) * self.r_s_
        self.oa_range_ = float(np.sqrt(np.log(1e3))) * self.r_s_ * 1.5
        self.oa_range_ = max(self.oa_range_, 2.0 * float(context.body_radius))
        self.neighbors_ = NeighborList(self.neighbor_radius_)
        n = context.count
        self.gains_ = np.tile(np.array([self.k_a, self.k_v, self.k_r, self.k_oa], dtype=float), (n, 1))
        self.tuner_ = None
        if self.tuner != "none":
            from ..tuning import tuners

            self.tuner_ = tuners.make(self.tuner, self.tuner_params or {}, "tuner_params")
        bounds = np.asarray(self.gain_bounds if self.gain_bounds is not None
                            else [[0.0, 10.0], [0.0, 10.0], [0.0, 10.0], [0.0, 50.0]], dtype=float)
        self.lo_, self.hi_ = bounds[:, 0], bounds[:, 1]
        self.weights_ = np.asarray(self.theta_weights if self.theta_weights is not None else [1.0] * 4, float)
        self.rng_ = rng
        self.kernel_ = backend(self.kernel)
        self.dt_ = float(context.dt)
        self.vmax_ = float(context.max_speed)
        self.amax_ = float(context.max_accel)
        self.tol_ = float(context.goal_tolerance)
        self.min_dist_ = min_separation(float(context.body_radius))
        self.safety_ = (SafetyFilter(body_radius=float(context.body_radius), max_speed=self.vmax_, dt=self.dt_,
                                     max_accel=self.amax_, **plant_errors(context))
                        if self.safety else None)
        self.still_ = np.zeros(n)
        self.steps_ = 0
        self.tune_time_ = 0.0
        self.tunings_ = 0
        self.gain_sum_ = np.zeros(4)
        self.gain_sq_ = np.zeros(4)
        self.gain_n_ = 0
        self.route_ = make_route(self.route)
        if self.route_ is not None:
            self.route_.reset(context)
        self.swarm_goal_ = self.target_.copy()  # the swarm centre's waypoint, for the tuner
        self.tour_ = (TargetTour(context.targets, context.goal_tolerance)
                      if self.tour and tour_needed(context.targets_rule, len(context.targets)) else None)

    @property
    def backend(self) -> str:
        """The kernel Θ_i runs on: ``numpy`` or ``numba``."""
        return self.kernel_

    @property
    def gains(self) -> np.ndarray:
        """``(N, 4)`` current gains ``k_a, k_v, k_r, k_oa`` of every agent (tuned or fixed)."""
        return self.gains_

    @property
    def tuning_box(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds ``(4,)`` the tuner searches the gains in."""
        return self.lo_, self.hi_

    def navigator(self):
        return self.route_

    def report(self) -> dict:
        """Table 3.4: mean and std of each tuned gain over all agents and tunings; tuning time; the route's figures."""
        return super().report() | self._gain_report()

    def _gain_report(self) -> dict:
        if self.tuner_ is None or self.gain_n_ == 0:
            return {}
        mean = self.gain_sum_ / self.gain_n_
        std = np.sqrt(np.maximum(self.gain_sq_ / self.gain_n_ - mean**2, 0.0))
        out = {"tuner": self.tuner, "tunings": self.tunings_, "tune_time": self.tune_time_,
               "tune_time_per_step": self.tune_time_ / max(1, self.tunings_)}
        for k, name in enumerate(GAIN_NAMES):
            out[f"gain_{name}_mean"] = float(mean[k])
            out[f"gain_{name}_std"] = float(std[k])
        return out

    def plan(self, obs: Observation) -> Plan:
        n = obs.n
        alive = obs.alive
        centre = obs.positions[alive].mean(axis=0) if np.any(alive) else np.zeros(2)
        info = {"centroid_x": float(centre[0]), "centroid_y": float(centre[1])}
        if self.route_ is not None:
            self.route_.observe(obs)
        if self.tour_ is not None:  # the stop the goal term and the tuner (through Plan.aim) head for
            self.target_ = self.tour_.update(obs.positions, alive,
                                             lambda: target_costs(self.route_, centre, self.tour_.targets))[0]
        if self.tuner_ is not None:  # the gains in force (Table 3.4, Figs. 3.15-3.18)
            g = self.gains_[alive] if np.any(alive) else self.gains_
            for k, name in enumerate(GAIN_NAMES):
                info[f"{name}_mean"] = float(g[:, k].mean())
                info[f"{name}_std"] = float(g[:, k].std())
                if n <= GAINS_PER_AGENT_MAX:
                    for i in range(n):  # a column per agent, for the per-agent figures
                        info[f"{name}_{i}"] = float(self.gains_[i, k])
        return Plan(
            regions=[],
            group=np.zeros(n, dtype=np.int64),
            goals=self._goals(obs, centre),
            leaders=np.array([-1]),
            stuck=self._apart(obs, centre),
            info=info,
            aim=None if self.tour_ is None else self.target_.copy(),
        )

    def batch_problems(self) -> list[str]:
        """A batch runs fixed gains (a tuner is per swarm); the route, when on, is one per world."""
        if self.tuner != "none":
            return ["params.tuner: a batch of worlds runs fixed gains; set tuner: none"]
        return []

    def interaction_radius(self) -> float:
        """The neighbourhood of Eqs. 3.3-3.4 or the safety filter's braking reach, whichever is wider."""
        return max(self.neighbor_radius_, self.safety_.neighbors.cutoff if self.safety_ is not None else 0.0)

    def reset_batch(self, contexts: list, starts: np.ndarray) -> None:
        """One route per world over its own tile (when the route is on), and each world's rows and target."""
        self.world_contexts_ = list(contexts)
        self.world_rows_ = [slice(int(starts[w]), int(starts[w + 1])) for w in range(len(contexts))]
        self.world_targets_ = [np.asarray(c.targets[0], dtype=float) for c in contexts]
        self.routes_ = [self._world_route(c) for c in contexts] if self.route_ is not None else None

    def _world_route(self, context):
        route = make_route(self.route)
        route.reset(context)
        return route

    def reset_batch_world(self, w: int) -> None:
        if self.routes_ is not None:
            self.routes_[w] = self._world_route(self.world_contexts_[w])

    def batch_plan(self, obs: Observation, goals: np.ndarray, worlds: np.ndarray) -> Plan:
        """Each world's agents head for its target, or along its own route (:meth:`_goals` and :meth:`_apart`
        of each world's observation)."""
        goals = np.array(goals, dtype=float)
        apart = None
        if self.routes_ is not None:
            apart = np.zeros(obs.n, dtype=bool)
            for span, route, target in zip(self.world_rows_, self.routes_, self.world_targets_, strict=True):
                sub = world_observation(obs, span, target)
                alive = np.asarray(sub.alive, dtype=bool)
                centre = sub.positions[alive].mean(axis=0) if alive.any() else np.zeros(2)
                way, _, to_go = route_goals(route, sub, centre, target)
                goals[span] = taper_points(sub.positions, way, to_go)
                apart[span] = route_apart(route, sub, centre)
        return Plan(regions=[], group=np.asarray(worlds, dtype=np.int64), goals=goals,
                    leaders=np.array([-1]), stuck=apart)

    def _goals(self, obs: Observation, centre: np.ndarray) -> np.ndarray:
        """``(N, 2)`` point each agent's goal term heads for: the target, or its waypoint along the route
        moved out to its way to go (:func:`taper_points`)."""
        if self.route_ is None:
            return np.repeat(self.target_[None], obs.n, axis=0)
        goals, self.swarm_goal_, to_go = route_goals(self.route_, obs, centre, self.target_, observe=False)
        return taper_points(obs.positions, goals, to_go)

    def _apart(self, obs: Observation, centre: np.ndarray) -> np.ndarray | None:
        """Agents whose straight line to the swarm centre crosses a known obstacle (None without a route)."""
        return None if self.route_ is None else route_apart(self.route_, obs, centre)

    def _own_goals(self, plan: Plan) -> np.ndarray | None:
        """``(N, 2)`` the goal whose approach Θ_i scores for each agent cut off from the swarm, NaN for the
        others (``apart_progress``); None when none is cut off."""
        if self.apart_progress != "own" or plan.stuck is None or not np.any(plan.stuck):
            return None
        return np.where(np.asarray(plan.stuck, dtype=bool)[:, None], plan.goals, np.nan)

    def _tune(self, obs: Observation, terms: dict, target: np.ndarray, own_goals: np.ndarray | None = None) -> None:
        """Each working agent's gains minimising Θ_i (Eq. 3.22) on the look-ahead state; ``own_goals`` (``(N, 2)``,
        NaN for none) are the goals whose approach Θ_i's first term scores instead of the swarm centre's."""
        import time

        from ..tuning.objective import GainObjective, arrival_consensus, goal_consensus

        agents = np.flatnonzero(obs.alive)
        if len(agents) == 0:
            return
        t0 = time.perf_counter()
        x = obs.positions
        k = min(self.neighbours_k, len(agents) - 1)
        if k > 0:
            from scipy.spatial import cKDTree

            d, nb = cKDTree(x[agents]).query(x[agents], k=k + 1, distance_upper_bound=self.neighbor_radius_)
            nb = np.where(np.isfinite(d), agents[np.minimum(nb, len(agents) - 1)], -1)[:, 1:]
        else:
            nb = np.full((len(agents), 0), -1)
        reference = weight = None
        if self.arrival_consensus:
            reference, weight = arrival_consensus(x, obs.velocities, agents, nb, terms["vbar"], target,
                                                  self.tol_)
        if self.velocity_consensus == "goal":
            reference = goal_consensus(terms["vbar"][agents] if reference is None else reference, terms["G"],
                                       agents, horizon=self.lookahead, max_accel=self.amax_, max_speed=self.vmax_)
        objective = GainObjective(
            terms, x, obs.velocities, obs.hit_points, agents, nb, self.swarm_goal_, horizon=self.lookahead,
            max_speed=self.vmax_, max_accel=self.amax_, r_s=self.r_s_, n_alive=len(agents), weights=self.weights_,
            min_distance=self.min_dist_, kernel=self.kernel_, neighbour_motion=self.neighbour_motion,
            velocity_reference=reference, velocity_weight=weight,
            own_goals=None if own_goals is None else own_goals[agents],
        )
        stalled = self.still_[agents] >= 1.0
        best, _ = self.tuner_.minimize(objective, len(agents), self.lo_, self.hi_, self.rng_,
                                       x0=self.gains_[agents], stalled=stalled)
        self.gains_[agents] = best
        self.gain_sum_ += best.sum(axis=0)
        self.gain_sq_ += (best**2).sum(axis=0)
        self.gain_n_ += len(agents)
        self.tunings_ += 1
        self.tune_time_ += time.perf_counter() - t0

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        terms = apf_terms(
            obs.positions,
            obs.velocities,
            obs.alive,
            obs.hit_points,
            plan.goals,
            k_g=self.k_g,
            delta=self.delta,
            r_s=self.r_s_,
            goal_speed=self.speed_,
            goal_slow_radius=self.slow_,
            neighbor_radius=self.neighbor_radius_,
            oa_range=self.oa_range_,
            neighbors=self.neighbors_,
            apart=plan.stuck,
            groups=plan.group if plan.group.max(initial=0) > 0 else None,
            full_attraction=self.attraction_agents,
        )
        if self.tuner_ is not None:
            # an agent that has hardly moved for a while away from its target has stalled (psoabg)
            speed = np.linalg.norm(obs.velocities, axis=1)
            target = self.target_ if plan.aim is None else plan.aim
            far = np.linalg.norm(obs.positions - target, axis=1) > self.tol_
            self.still_ = np.where((speed < 0.05 * self.vmax_) & far, self.still_ + self.dt_, 0.0)
            if self.steps_ % self.tune_every == 0:
                self._tune(obs, terms, target, self._own_goals(plan))
        self.steps_ += 1
        u = combine_terms(terms, self.gains_, obs.alive)
        if self.safety_ is not None:
            u = self._filtered(obs, u)
        return u

    def _filtered(self, obs: Observation, u: np.ndarray) -> np.ndarray:
        """The acceleration to the safety-filtered velocity one step ahead (the ``safety`` parameter).

        The velocity the command reaches after one step, ``v + clip(u, a_max) dt``
        (Eq. 3.1), is filtered (:class:`~swarmshape.control.safety.SafetyFilter`)
        and the command becomes ``(v_safe - v) / dt``. The filter's barrier
        removes half of a violation a step; an agent whose braking needs more
        than ``a_max`` is caught by the next steps of the same barrier.
        """
        from ..world.dynamics import clip_norm

        v = obs.velocities
        wanted = v + clip_norm(u, self.amax_) * self.dt_
        safe = self.safety_(obs.positions, wanted, v, obs.hit_points)
        out = (safe - v) / self.dt_
        out[~obs.alive] = 0.0
        return out
