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

Gains are fixed here (``params``); see docs/interpretation.md for every
reading of the thesis's equations.
"""

from __future__ import annotations

import numpy as np

from ..neighbors import NeighborList, pair_sum, scatter_add
from .base import Observation, Plan, Strategy, positive

__all__ = ["APFStrategy", "apf_control"]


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
    n = len(positions)
    u = np.zeros((n, 2))
    idx = np.flatnonzero(alive)
    if len(idx) == 0:
        return u
    x = positions
    v = velocities
    xbar = x[idx].mean(axis=0)

    # neighbour pairs within the cutoff (KD-tree), repulsion (3.4) and v̄_i
    if neighbors is None:
        neighbors = NeighborList(neighbor_radius, skin=0.0)
    i, j, diff, d2 = neighbors.pairs(x, alive)
    rep = pair_sum(n, i, j, (k_r * np.exp(-d2 / (delta * r_s * r_s)))[:, None] * diff)
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    vsum = scatter_add(n, np.concatenate([i, j]), np.concatenate([v[j], v[i]]))
    vbar = np.where(deg[:, None] > 0, vsum / np.maximum(deg, 1)[:, None], v)

    attraction = k_a * (x - xbar) + k_v * (v - vbar)  # Eq. 3.3

    # obstacle avoidance (3.21) from each sensed point (3.20), over the finite hits only
    ag, ray = np.nonzero(np.isfinite(hit_points[..., 0]))
    rel = x[ag] - hit_points[ag, ray]
    dist = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    keep = dist <= oa_range
    ag, rel, dist = ag[keep], rel[keep], dist[keep]
    dsafe = np.maximum(dist, 1e-9)
    weight = k_oa * np.exp(-(dsafe**2) / (r_s * r_s)) / dsafe
    avoid = scatter_add(n, ag, weight[:, None] * rel)

    # goal term with sliding along the nearest sensed obstacle
    to_goal = np.broadcast_to(target, x.shape) - x
    gdist = np.sqrt(np.einsum("ij,ij->i", to_goal, to_goal))
    gdir = to_goal / np.maximum(gdist, 1e-9)[:, None]
    v_des = gdir * (goal_speed * np.minimum(1.0, gdist / goal_slow_radius))[:, None]
    if len(ag):
        order = np.lexsort((dist, ag))
        first = order[np.r_[True, ag[order][1:] != ag[order][:-1]]]
        who = ag[first]
        normal = rel[first] / dsafe[first][:, None]
        into = np.einsum("ij,ij->i", v_des[who], normal)
        slide = into < 0
        v_des[who[slide]] -= into[slide, None] * normal[slide]
    goal = k_g * (v_des - v)

    u = -attraction + rep + avoid + goal  # Eq. 3.2 / 3.5 with 3.21 and the goal term
    u[~alive] = 0.0
    return u


class APFStrategy(Strategy):
    """Chapter 3 attraction/repulsion/obstacle-avoidance swarm with fixed gains.

    Parameters
    ----------
    k_a, k_v, k_r, k_oa
        Gains of Eqs. 3.3, 3.4 and 3.21.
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
    """

    name = "apf"
    command_kind = "acceleration"
    structural_density = "6.25"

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

    def validate(self) -> list[str]:
        p = self.get_params()
        problems = positive(p, ("k_a", "k_v", "k_r", "k_oa", "k_g"), allow_zero=True)
        problems += positive(p, ("delta", "goal_speed"))
        for name in ("goal_slow_radius", "neighbor_radius"):
            if p[name] is not None:
                problems += positive(p, (name,))
        if not problems and self.goal_speed > 1:
            problems.append(f"goal_speed: must be <= 1 (a fraction of max_speed), got {self.goal_speed}")
        return problems

    def reset(self, scenario, rng: np.random.Generator) -> None:
        self.r_s_ = float(scenario.swarm.repulsion_radius)
        self.target_ = np.asarray(scenario.targets[0], dtype=float)
        self.speed_ = self.goal_speed * float(scenario.swarm.max_speed)
        self.slow_ = float(self.goal_slow_radius or scenario.goal_tolerance)
        cutoff = np.sqrt(self.delta * np.log(1e3))  # exp(-x²/(δ r²)) = 1e-3
        self.neighbor_radius_ = float(self.neighbor_radius or cutoff) * self.r_s_
        self.oa_range_ = float(np.sqrt(np.log(1e3))) * self.r_s_ * 1.5
        self.oa_range_ = max(self.oa_range_, 2.0 * float(scenario.swarm.body_radius))
        self.neighbors_ = NeighborList(self.neighbor_radius_)

    def plan(self, obs: Observation) -> Plan:
        n = obs.n
        alive = obs.alive
        centre = obs.positions[alive].mean(axis=0) if np.any(alive) else np.zeros(2)
        return Plan(
            regions=[],
            group=np.zeros(n, dtype=np.int64),
            goals=np.repeat(self.target_[None], n, axis=0),
            leaders=np.array([-1]),
            info={"centroid_x": float(centre[0]), "centroid_y": float(centre[1])},
        )

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        return apf_control(
            obs.positions,
            obs.velocities,
            obs.alive,
            obs.hit_points,
            plan.goals,
            k_a=self.k_a,
            k_v=self.k_v,
            k_r=self.k_r,
            k_oa=self.k_oa,
            k_g=self.k_g,
            delta=self.delta,
            r_s=self.r_s_,
            goal_speed=self.speed_,
            goal_slow_radius=self.slow_,
            neighbor_radius=self.neighbor_radius_,
            oa_range=self.oa_range_,
            neighbors=self.neighbors_,
        )
