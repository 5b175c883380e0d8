"""Circle-based robot gathering: the baseline of Tables 3.6 and 7.4.

The thesis compares its bat-tuned swarm with "circle-based robot gathering
[2]" but its reference list is not part of the text we have. We build the
classic circle-based gathering rule of Ando, Oasa, Suzuki and Yamashita,
"Distributed memoryless point convergence algorithm for mobile robots with
limited visibility", *IEEE Trans. Robotics and Automation* 15(5), 1999: each
robot moves toward the centre of the smallest circle enclosing the robots it
sees, never so far that a visible neighbour could leave its sight (every
move stays inside the disc of radius ``V/2`` around the midpoint with each
neighbour). To navigate, a gathered swarm (the enclosing circle no larger
than a packed disc of the swarm) translates toward the target as one rigid
circle — "the circular structure always sustains rigidity" (§7.3.4). Fat
robots keep a spacing of ``2 r^s`` by a short-range repulsion; obstacles
repel and the shared safety filter keeps every hard distance.

The smallest enclosing circle of each agent's visible set is found for all
agents at once with the Bădoiu–Clarkson iteration (``c ← c + (p_far − c) /
(k + 1)``, Bădoiu and Clarkson, "Smaller core-sets for balls", SODA 2003),
whose centre error after ``k`` steps is at most ``R / sqrt(k)``;
:func:`enclosing_circles_reference` is the exact loop version the tests
compare it with.
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np
from scipy.spatial import cKDTree

from .base import Observation, Plan, Strategy, integers, positive
from .safety import SafetyFilter, plant_errors

__all__ = ["GatheringStrategy", "enclosing_circles", "enclosing_circles_reference", "visibility_limit"]


def enclosing_circles(points: np.ndarray, mask: np.ndarray, iterations: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Approximate smallest enclosing circle of each row's point set.

    Parameters
    ----------
    points
        ``(N, K, 2)`` candidate points of each set.
    mask
        ``(N, K)`` bool, which points belong to each set (at least one each).
    iterations
        Bădoiu–Clarkson steps; the centre is within ``R / sqrt(iterations)``.

    Returns
    -------
    centres : ``(N, 2)``; radii : ``(N,)`` (the farthest member from the centre).
    """
    first = np.argmax(mask, axis=1)
    c = points[np.arange(len(points)), first].copy()
    rows = np.arange(len(points))
    for k in range(1, iterations + 1):
        d2 = np.sum((points - c[:, None, :]) ** 2, axis=2)
        d2 = np.where(mask, d2, -1.0)
        far = points[rows, np.argmax(d2, axis=1)]
        c += (far - c) / (k + 1)
    d2 = np.where(mask, np.sum((points - c[:, None, :]) ** 2, axis=2), 0.0)
    return c, np.sqrt(d2.max(axis=1))


def enclosing_circles_reference(point_sets: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Exact smallest enclosing circles by brute force over pairs and triples (small sets; tests)."""
    centres, radii = [], []
    for pts in point_sets:
        pts = np.asarray(pts, dtype=float)
        best_c, best_r = pts[0], 0.0 if len(pts) == 1 else math.inf
        cands = [(p + q) / 2 for p, q in combinations(pts, 2)]
        for p, q, s in combinations(pts, 3):
            m = np.array([q - p, s - p])
            det = 2 * (m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0])
            if abs(det) > 1e-12:
                b = np.array([m[0] @ m[0], m[1] @ m[1]])
                cands.append(p + np.array([m[1, 1] * b[0] - m[0, 1] * b[1], m[0, 0] * b[1] - m[1, 0] * b[0]]) / det)
        for c in cands:
            r = float(np.max(np.linalg.norm(pts - c, axis=1)))
            if r < best_r - 1e-12:
                best_c, best_r = c, r
        centres.append(best_c)
        radii.append(best_r)
    return np.array(centres), np.array(radii)


def visibility_limit(x: np.ndarray, direction: np.ndarray, neighbours: np.ndarray, mask: np.ndarray,
                     visibility: float) -> np.ndarray:
    """Longest step ``(N,)`` along unit ``direction`` keeping every neighbour in sight (Ando et al.).

    The step ends inside each disc of radius ``V/2`` centred on the midpoint
    of the agent and a visible neighbour, so the two stay within ``V`` whatever
    the neighbour does in the same step.
    """
    w = 0.5 * (x[:, None, :] - neighbours)  # x_i − m_ij
    wd = np.einsum("nkc,nc->nk", w, direction)
    disc = wd * wd - np.einsum("nkc,nkc->nk", w, w) + 0.25 * visibility * visibility
    s = -wd + np.sqrt(np.maximum(disc, 0.0))
    return np.where(mask, s, np.inf).min(axis=1, initial=np.inf)


class GatheringStrategy(Strategy):
    """Circle-based gathering, then the gathered circle migrates to the target.

    Parameters
    ----------
    visibility
        Radius within which an agent sees the others, metres; default the
        sensors' ``range_max``.
    max_neighbours
        Most neighbours an agent takes into its enclosing circle.
    gather_speed
        Speed toward the enclosing-circle centre, a fraction of ``max_speed``.
    goal_speed
        Migration speed of the gathered circle, a fraction of ``max_speed``.
    gathered
        The swarm counts as gathered when an agent's enclosing circle is no
        larger than ``gathered`` times the radius of a packed disc of the
        swarm (``r^s sqrt(N / 0.9069)``).
    k_rep, k_obs
        Gains of the spacing repulsion (within ``2 r^s``) and of the obstacle
        repulsion (within ``1.5 r^s`` of a sensed point).
    iterations
        Bădoiu–Clarkson steps of the enclosing circles.
    """

    name = "gathering"
    command_kind = "velocity"
    structural_density = "6.25"

    def __init__(self, *, visibility: float | None = None, max_neighbours: int = 16, gather_speed: float = 0.5,
                 goal_speed: float = 0.7, gathered: float = 1.6, k_rep: float = 2.0, k_obs: float = 2.0,
                 iterations: int = 60):
        self.visibility = visibility
        self.max_neighbours = max_neighbours
        self.gather_speed = gather_speed
        self.goal_speed = goal_speed
        self.gathered = gathered
        self.k_rep = k_rep
        self.k_obs = k_obs
        self.iterations = iterations

    def validate(self) -> list[str]:
        p = self.get_params()
        problems = positive(p, ("gather_speed", "goal_speed", "gathered"))
        problems += positive(p, ("k_rep", "k_obs"), allow_zero=True)
        if p["visibility"] is not None:
            problems += positive(p, ("visibility",))
        for name in ("gather_speed", "goal_speed"):
            v = p[name]
            if isinstance(v, int | float) and not isinstance(v, bool) and v > 1:
                problems.append(f"{name}: must be <= 1 (a fraction of max_speed), got {v}")
        problems += integers(p, {"max_neighbours": 1, "iterations": 1})
        return problems

    def reset(self, context, rng: np.random.Generator) -> None:
        sw = context
        self.n_ = sw.count
        self.r_s_ = float(sw.repulsion_radius)
        self.vmax_ = float(sw.max_speed)
        self.vis_ = float(self.visibility if self.visibility is not None else context.range_max)
        self.target_ = np.asarray(context.targets[0], dtype=float)
        self.tol_ = float(context.goal_tolerance)
        self.packed_ = self.r_s_ * math.sqrt(self.n_ / 0.9069)
        self.safety_ = SafetyFilter(body_radius=float(sw.body_radius), max_speed=self.vmax_, dt=float(context.dt),
                                    **plant_errors(context))
        self.migrating_ = np.zeros(self.n_, dtype=bool)
        self.dt_ = float(context.dt)

    def plan(self, obs: Observation) -> Plan:
        n = obs.n
        alive = np.asarray(obs.alive, dtype=bool)
        centre = obs.positions[alive].mean(axis=0) if np.any(alive) else np.zeros(2)
        return Plan(regions=[], group=np.zeros(n, dtype=np.int64), goals=np.repeat(self.target_[None], n, axis=0),
                    leaders=np.array([-1]),
                    info={"centroid_x": float(centre[0]), "centroid_y": float(centre[1]),
                          "migrating": float(self.migrating_[alive].mean()) if np.any(alive) else 0.0})

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        x = obs.positions
        n = obs.n
        alive = np.asarray(obs.alive, dtype=bool)
        idx = np.flatnonzero(alive)
        u = np.zeros((n, 2))
        if len(idx) == 0:
            return u
        xa = x[idx]
        k = min(self.max_neighbours + 1, len(idx))
        d, nb = cKDTree(xa).query(xa, k=k, distance_upper_bound=self.vis_)
        d = d.reshape(len(idx), k)
        nb = nb.reshape(len(idx), k)
        seen = np.isfinite(d)  # column 0 is the agent itself
        pts = xa[np.minimum(nb, len(idx) - 1)]
        c, rad = enclosing_circles(pts, seen, self.iterations)
        # Ando et al.: toward the enclosing-circle centre, keeping every neighbour in sight
        to_c = c - xa
        dist = np.linalg.norm(to_c, axis=1)
        dirn = to_c / np.maximum(dist, 1e-12)[:, None]
        others = seen.copy()
        others[:, 0] = False
        reach = np.minimum(dist, visibility_limit(xa, dirn, pts, others, self.vis_))
        v = dirn * np.minimum(self.gather_speed * self.vmax_, reach / self.dt_)[:, None]
        # the gathered circle migrates to the target as one rigid body
        gathered = rad <= self.gathered * self.packed_
        self.migrating_[idx] |= gathered
        to_t = self.target_ - xa
        dt_ = np.linalg.norm(to_t, axis=1)
        slow = np.minimum(1.0, dt_ / max(self.tol_, 1e-9))
        v += np.where(self.migrating_[idx][:, None], to_t / np.maximum(dt_, 1e-12)[:, None], 0.0) * (
            self.goal_speed * self.vmax_ * slow)[:, None]
        # fat robots keep 2 r^s apart
        gap = d[:, 1:]
        near = np.isfinite(gap) & (gap < 2.0 * self.r_s_)
        away = xa[:, None, :] - pts[:, 1:]
        push = np.where(near, 1.0 - gap / (2.0 * self.r_s_), 0.0) / np.maximum(np.where(near, gap, 1.0), 1e-9)
        v += self.k_rep * self.vmax_ * np.einsum("nk,nkc->nc", push, away)
        # sensed obstacle points repel within 1.5 r^s
        h = obs.hit_points[idx]
        rel = xa[:, None, :] - h
        dh = np.linalg.norm(rel, axis=2)
        close = np.isfinite(dh) & (dh < 1.5 * self.r_s_)
        w = np.where(close, (1.5 * self.r_s_ - np.where(close, dh, 0.0)) / np.maximum(np.where(close, dh, 1.0), 1e-9),
                     0.0)
        v += self.k_obs * self.vmax_ * np.einsum("nm,nmc->nc", w, np.nan_to_num(rel))
        u[idx] = v
        return self.safety_(x, u, obs.velocities, obs.hit_points)
