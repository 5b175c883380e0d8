"""Thesis metrics as pure functions over arrays.

Positions are ``(N, 2)`` arrays; pair counts use a KD-tree, so every metric
is O(N log N) in the number of agents (``lambda_min`` excepted, see there).
The three structural densities of the thesis differ and are kept apart:

============================  =========================  ==============
function                      cohesive pair              equation
============================  =========================  ==============
``structural_density_4_50``   ``R_s <= x < 2 R_s``       Eq. 4.50
``structural_density_5_13``   ``2 r_s < x <= 4 r_s``     Eq. 5.13/5.14
``structural_density_6_25``   ``x <= 2 r_s``             Eq. 6.25
============================  =========================  ==============
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
from scipy.spatial import cKDTree

from .accel import have_numba, njit, njit_parallel, prange

__all__ = [
    "at_a_target",
    "recent_motion",
    "pair_count_within",
    "pair_counts",
    "pair_metrics",
    "pair_fraction_between",
    "structural_density_4_50",
    "structural_density_5_13",
    "structural_density_6_25",
    "STRUCTURAL_DENSITIES",
    "formation_error_4_22",
    "formation_error_7_1",
    "cohesion_index",
    "cohesion_reference_distance",
    "coefficient_of_variation",
    "distance_matrix_lambda_min",
    "obstacle_sensing_counts",
    "obstacle_sensing_index",
    "travel_variance_index",
    "unused_area",
    "ellipse_area",
    "success_rate",
    "agent_collision_pairs",
    "min_pair_distance",
    "close_pair_distances",
    "path_lengths",
]


def _tree(x: np.ndarray) -> cKDTree:
    return cKDTree(x, balanced_tree=False, compact_nodes=False)


def pair_counts(positions: np.ndarray, radii, strict=False, tree: cKDTree | None = None) -> np.ndarray:
    """Unordered pair counts ``|x_ij| <= r`` for every ``r`` in ``radii`` in one tree traversal.

    ``strict`` (a bool or one bool per radius) counts ``< r`` instead.
    """
    x = np.asarray(positions, dtype=float)
    r = np.atleast_1d(np.asarray(radii, dtype=float)).copy()
    strict = np.broadcast_to(np.asarray(strict, dtype=bool), r.shape)
    r[strict] = np.nextafter(r[strict], -np.inf)
    n = len(x)
    out = np.zeros(len(r), dtype=np.int64)
    valid = r >= 0
    if n < 2 or not np.any(valid):
        return out
    if tree is None and have_numba() and np.all(np.isfinite(x)):
        out[valid] = _cell_pair_counts(x, r[valid])
        return out
    tree = tree if tree is not None else _tree(x)
    order = np.argsort(r[valid])
    counts = np.asarray(tree.count_neighbors(tree, r[valid][order]), dtype=np.int64)
    res = np.empty_like(counts)
    res[order] = counts
    out[valid] = (res - n) // 2  # drop the n self-pairs, halve the ordered pairs
    return out


#: Most cells of the cell list of :func:`pair_counts` per agent (a far straggler widens the cells, not the list).
CELLS_PER_AGENT = 4


def cell_list(x: np.ndarray, reach: float) -> tuple:
    """Agents binned in square cells at least ``reach`` wide: ``(order, starts, origin, cell, nx, ny)``.

    ``order`` lists the agents cell by cell (row-major, ``starts`` the CSR
    offsets of the ``nx × ny`` cells), so every pair closer than ``reach``
    lies in the same or adjacent cells.
    """
    lo = x.min(axis=0)
    span = np.maximum(x.max(axis=0) - lo, 1e-9)
    cell = max(float(reach), 1e-9)
    while np.prod(np.floor(span / cell) + 1) > CELLS_PER_AGENT * len(x) + 16:
        cell *= 2.0
    nx, ny = (int(v) for v in np.floor(span / cell) + 1)
    ij = np.minimum(np.floor((x - lo) / cell).astype(np.int64), [nx - 1, ny - 1])
    key = ij[:, 0] * ny + ij[:, 1]
    order = np.argsort(key, kind="stable")
    starts = np.searchsorted(key[order], np.arange(nx * ny + 1))
    return order, starts, lo, cell, nx, ny


def _cell_pair_counts(x: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """:func:`pair_counts` by a cell list and a compiled, threaded count (integers: exact for any thread count)."""
    order, starts, lo, cell, nx, ny = cell_list(x, float(radii.max()))
    counts = _pair_counts_compiled.parallel(np.take(x, order, axis=0), starts, float(lo[0]), float(lo[1]),
                                            cell, nx, ny, radii * radii)
    return counts.sum(axis=0)


def cell_pair_counts_loops(xs, starts, ox, oy, cell, nx, ny, r2):
    """Per agent ``i``, the agents ``j > i`` with ``|x_ij|² <= r2[k]`` for each ``k``: ``(N, K)`` (a prange loop).

    ``xs`` holds the positions in :func:`cell_list`'s order (cell by cell,
    so that neighbours lie close in memory); the pairs are those of the
    3 × 3 cells around ``i``'s cell, each counted at its lower index; each
    agent's row is its own iteration.
    """
    n = xs.shape[0]
    kk = r2.shape[0]
    out = np.zeros((n, kk), dtype=np.int64)
    for i in prange(n):
        ci = min(int(np.floor((xs[i, 0] - ox) / cell)), nx - 1)
        cj = min(int(np.floor((xs[i, 1] - oy) / cell)), ny - 1)
        for a in range(max(ci - 1, 0), min(ci + 2, nx)):
            for b in range(max(cj - 1, 0), min(cj + 2, ny)):
                c = a * ny + b
                for j in range(max(starts[c], i + 1), starts[c + 1]):
                    dx = xs[i, 0] - xs[j, 0]
                    dy = xs[i, 1] - xs[j, 1]
                    d2 = dx * dx + dy * dy
                    for k in range(kk):
                        if d2 <= r2[k]:
                            out[i, k] += 1
    return out


_pair_counts_compiled = njit_parallel(cell_pair_counts_loops)


def pair_count_within(positions: np.ndarray, r: float, strict: bool = False) -> int:
    """Number of unordered pairs ``i < j`` with ``|x_ij| <= r`` (``< r`` if ``strict``)."""
    return int(pair_counts(positions, [r], strict)[0])


def pair_metrics(positions: np.ndarray, r_s: float, R_s: float) -> dict[str, float]:
    """The pair-count metrics of one frame from a single KD-tree traversal.

    Returns ``structural_density_4_50``, ``structural_density_5_13``,
    ``structural_density_6_25`` and ``formation_error_7_1`` (see their
    functions); equal to calling each of them.
    """
    x = np.asarray(positions, dtype=float)
    n = len(x)
    if n < 2:
        return {
            "structural_density_4_50": 0.0, "structural_density_5_13": 0.0,
            "structural_density_6_25": 0.0, "formation_error_7_1": 0.0,
        }
    radii = [R_s, 2 * R_s, 2 * r_s, 4 * r_s, 2 * r_s, 3 * r_s]
    strict = [True, True, False, False, True, False]
    c = pair_counts(x, radii, strict)
    scale = 2.0 / (n * (n - 1))
    return {
        "structural_density_4_50": scale * (c[1] - c[0]),
        "structural_density_5_13": scale * (c[3] - c[2]),
        "structural_density_6_25": scale * c[2],
        "formation_error_7_1": 1.0 - scale * (c[5] - c[4]),
    }


def pair_fraction_between(
    positions: np.ndarray,
    lo: float,
    hi: float,
    lo_inclusive: bool = True,
    hi_inclusive: bool = True,
) -> float:
    """Fraction of the ``N (N - 1)`` ordered pairs whose distance lies in the interval."""
    x = np.asarray(positions, dtype=float)
    n = len(x)
    if n < 2:
        return 0.0
    upper = pair_count_within(x, hi, strict=not hi_inclusive)
    lower = pair_count_within(x, lo, strict=lo_inclusive)
    return 2.0 * (upper - lower) / (n * (n - 1))


def structural_density_4_50(positions: np.ndarray, R_s: float) -> float:
    """Structural density of Eq. 4.50: pairs with ``R_s <= |x_ij| < 2 R_s``.

    ``R_s = sqrt(a b / N)`` is the cohesion radius of Eq. 4.45.
    """
    return pair_fraction_between(positions, R_s, 2 * R_s, lo_inclusive=True, hi_inclusive=False)


def structural_density_5_13(positions: np.ndarray, r_s: float) -> float:
    """Structural density of Eqs. 5.13–5.14: pairs with ``2 r_s < |x_ij| <= 4 r_s``."""
    return pair_fraction_between(positions, 2 * r_s, 4 * r_s, lo_inclusive=False, hi_inclusive=True)


def structural_density_6_25(positions: np.ndarray, r_s: float) -> float:
    """Structural density of Eq. 6.25: pairs with ``|x_ij| <= 2 r_s``."""
    return pair_fraction_between(positions, 0.0, 2 * r_s, lo_inclusive=True, hi_inclusive=True)


#: name → (function, which radius it takes: "R_s" or "r_s")
STRUCTURAL_DENSITIES = {
    "4.50": (structural_density_4_50, "R_s"),
    "5.13": (structural_density_5_13, "r_s"),
    "6.25": (structural_density_6_25, "r_s"),
}


def formation_error_4_22(positions: np.ndarray, i: np.ndarray, j: np.ndarray, desired: np.ndarray) -> float:
    """Formation error of Eq. 4.22: ``Σ_i Σ_{j in N_i} ((ρ∘Δ)_ij² - |x_ij|²)²``.

    Parameters
    ----------
    positions
        ``(N, 2)`` agent positions.
    i, j
        Edges of the desired formation graph, each unordered edge once; the
        double sum of Eq. 4.22 visits each edge from both ends, so the sum
        over edges is doubled.
    desired
        ``(E,)`` desired distances ``(ρ∘Δ)_ij`` of the edges.
    """
    x = np.asarray(positions, dtype=float)
    diff = x[np.asarray(i)] - x[np.asarray(j)]
    d2 = np.einsum("ij,ij->i", diff, diff)
    return float(2.0 * np.sum((np.asarray(desired, float) ** 2 - d2) ** 2))


def formation_error_7_1(positions: np.ndarray, r_s: float) -> float:
    """Formation error of Eq. 7.1: ``1 -`` fraction of pairs with ``2 r_s <= |x_ij| <= 3 r_s``.

    The thesis prints the empty interval ``2r^s >= x >= 3r^s``; its text means
    ``2r^s <= x <= 3r^s`` (docs/interpretation.md). 0 is best, 1 worst.
    """
    if len(positions) < 2:
        return 0.0
    return 1.0 - pair_fraction_between(positions, 2 * r_s, 3 * r_s)


def cohesion_reference_distance(n: int, r_s: float) -> float:
    """Mean distance to the centroid of ``n`` agents hex-packed at spacing ``2 r_s``.

    The packed agents fill a disc of area ``n (2 r_s)² sqrt(3) / 2``; the mean
    distance of a uniform disc of radius ``R`` to its centre is ``2R/3``.
    """
    area = n * (2.0 * r_s) ** 2 * np.sqrt(3.0) / 2.0
    return float(2.0 / 3.0 * np.sqrt(area / np.pi))


def cohesion_index(positions: np.ndarray, r_s: float) -> float:
    """Cohesion index CI in ``[0, 1]`` (Table 3.5, Sec. 3.8.2).

    The thesis derives CI from "the mean distance of all agents with respect to
    the group centroid" without a formula; we use
    ``CI = min(1, d_ref / d_mean)`` with ``d_ref`` the same mean distance for a
    tight hexagonal packing at spacing ``2 r_s``
    (:func:`cohesion_reference_distance`): 1 for a swarm as compact as a
    force-balanced formation (Theorem 1), falling as it spreads out.
    """
    x = np.asarray(positions, dtype=float)
    if len(x) < 2:
        return 1.0
    d_mean = float(np.mean(np.linalg.norm(x - x.mean(axis=0), axis=1)))
    if d_mean <= 0:
        return 1.0
    return float(min(1.0, cohesion_reference_distance(len(x), r_s) / d_mean))


def coefficient_of_variation(values) -> float:
    """COV = standard deviation / mean (population std); ``nan`` for an empty or zero-mean set."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0 or np.mean(v) == 0:
        return float("nan")
    return float(np.std(v) / np.mean(v))


def distance_matrix_lambda_min(positions: np.ndarray, r_s: float) -> float:
    """Smallest eigenvalue of the neighbour distance matrix ``F`` (Eqs. 3.26–3.27).

    ``F_ij = |x_ij|`` for neighbours with ``|x_ij| <= 2 r_s`` and 0 otherwise
    (symmetric, zero diagonal). Dense ``O(N³)``: meant for the small swarms of
    Chapter 3; the recorder skips it above a few hundred agents.
    """
    x = np.asarray(positions, dtype=float)
    n = len(x)
    if n < 2:
        return 0.0
    pairs = _tree(x).query_pairs(2.0 * float(r_s), output_type="ndarray")  # |x_ij| <= 2 r_s
    if len(pairs) == 0:
        return 0.0
    f = np.zeros((n, n))
    i, j = pairs[:, 0], pairs[:, 1]
    diff = x[i] - x[j]
    d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    f[i, j] = d
    f[j, i] = d
    # only the smallest eigenvalue (LAPACK's MRRR driver): 1.4-1.6x faster than the whole spectrum at 100-300 agents
    return float(scipy.linalg.eigh(f, eigvals_only=True, subset_by_index=[0, 0], driver="evr")[0])


def obstacle_sensing_counts(hit_ids: np.ndarray, n_obstacles: int) -> np.ndarray:
    """``SO(t)`` of Eq. 4.48: robots that sensed each obstacle ``(U,)``.

    ``hit_ids`` is ``(N, m)`` obstacle ids per ray, ``-1`` for no hit; a robot
    counts once per obstacle however many of its rays hit it.
    """
    ids = np.asarray(hit_ids)
    n = ids.shape[0]
    agent = np.repeat(np.arange(n), ids.shape[1])
    flat = ids.reshape(-1)
    keep = flat >= 0
    if not np.any(keep) or n_obstacles <= 0:
        return np.zeros(max(n_obstacles, 0), dtype=np.int64)
    pairs = np.unique(agent[keep] * n_obstacles + flat[keep])
    return np.bincount(pairs % n_obstacles, minlength=n_obstacles)


def obstacle_sensing_index(hit_ids: np.ndarray, n_obstacles: int) -> float:
    """``SOI(t) = max(SO) / Σ SO`` (Eq. 4.49); 0 when nothing is sensed."""
    so = obstacle_sensing_counts(hit_ids, n_obstacles)
    total = so.sum()
    return float(so.max() / total) if total > 0 else 0.0


def travel_variance_index(lengths) -> float:
    """Travel variance index ``L_V = (Σ l_i)² / (N Σ l_i²)`` (Eq. 4.51), in ``[1/N, 1]``.

    1 when every agent travelled the same distance; 1 also when none moved.
    """
    v = np.asarray(lengths, dtype=float)
    if len(v) == 0:
        return float("nan")
    sq = float(np.sum(v * v))
    if sq == 0:
        return 1.0
    return float(np.sum(v) ** 2 / (len(v) * sq))


def recent_motion(t: np.ndarray, positions: np.ndarray, working: np.ndarray, window: float) -> float:
    """Mean straight-line displacement of the working agents over the last ``window`` seconds [length units].

    ``t`` ``(F,)`` frame times, ``positions`` ``(F, N, 2)``, ``working``
    ``(N,)``. It tells a swarm still travelling when a run ends from one
    that stood still; ``nan`` with fewer than two frames or no working agent.
    """
    t = np.asarray(t, dtype=float)
    if len(t) < 2 or not np.any(working):
        return float("nan")
    k = int(np.searchsorted(t, t[-1] - window, side="right")) - 1
    k = min(max(k, 0), len(t) - 2)
    d = np.linalg.norm(np.asarray(positions[-1], float) - np.asarray(positions[k], float), axis=1)
    return float(d[np.asarray(working, dtype=bool)].mean())


def unused_area(area: float, n: int, r_s: float) -> float:
    """Unused area ``UA = A_Φ - N π r_s²`` (Eq. 5.12)."""
    return float(area - n * np.pi * r_s * r_s)


def ellipse_area(a: float, b: float) -> float:
    """Area ``π a b`` of an ellipse with semi-axes ``a``, ``b``."""
    return float(np.pi * a * b)


def success_rate(successes) -> float:
    """Fraction of successful runs."""
    s = np.asarray(successes, dtype=bool)
    return float(s.mean()) if len(s) else float("nan")


def agent_collision_pairs(positions: np.ndarray, body_radius: float) -> int:
    """Pairs of bodies that overlap: ``|x_ij| < 2 body_radius``."""
    return pair_count_within(positions, 2 * body_radius, strict=True)


def close_pair_distances(positions: np.ndarray, bound: float) -> np.ndarray:
    """Distances ``(P,)`` of all pairs closer than a finite ``bound``.

    One KD-tree pair query that returns few pairs when the bound is small; the
    simulator uses it for the running minimum distance and the collision count
    (pairs closer than two body radii).
    """
    x = np.asarray(positions, dtype=float)
    if len(x) < 2:
        return np.zeros(0)
    pairs = _tree(x).query_pairs(float(bound), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0)
    diff = x[pairs[:, 0]] - x[pairs[:, 1]]
    return np.sqrt(np.einsum("ij,ij->i", diff, diff))


def min_pair_distance(positions: np.ndarray, upper: float = np.inf, tree: cKDTree | None = None) -> float:
    """Smallest distance between two agents (``inf`` for fewer than two).

    With ``upper`` only pairs closer than it are looked for (``inf`` is
    returned when there are none), which is much faster when few are.
    """
    x = np.asarray(positions, dtype=float)
    if len(x) < 2:
        return float("inf")
    if tree is None and math.isfinite(upper) and upper > 0 and have_numba() and np.all(np.isfinite(x)):
        order, starts, lo, cell, nx, ny = cell_list(x, float(upper))
        near = _nearest_compiled.parallel(np.take(x, order, axis=0), starts, float(lo[0]), float(lo[1]), cell,
                                          nx, ny, float(upper) * float(upper))
        return float(np.sqrt(near.min()))
    tree = tree if tree is not None else _tree(x)
    d, _ = tree.query(x, k=2, distance_upper_bound=upper)
    return float(d[:, 1].min())


def cell_nearest_loops(xs, starts, ox, oy, cell, nx, ny, upper2):
    """Per agent, the least ``|x_ij|²`` below ``upper2`` over the other agents (``inf`` if none): ``(N,)``.

    ``xs`` in :func:`cell_list`'s order; a prange loop over the agents (each
    row its own iteration; a minimum is exact in any order).
    """
    n = xs.shape[0]
    out = np.full(n, np.inf)
    for i in prange(n):
        ci = min(int(np.floor((xs[i, 0] - ox) / cell)), nx - 1)
        cj = min(int(np.floor((xs[i, 1] - oy) / cell)), ny - 1)
        best = np.inf
        for a in range(max(ci - 1, 0), min(ci + 2, nx)):
            for b in range(max(cj - 1, 0), min(cj + 2, ny)):
                c = a * ny + b
                for j in range(starts[c], starts[c + 1]):
                    if j == i:
                        continue
                    dx = xs[i, 0] - xs[j, 0]
                    dy = xs[i, 1] - xs[j, 1]
                    d2 = dx * dx + dy * dy
                    if d2 < upper2 and d2 < best:
                        best = d2
        out[i] = best
    return out


_nearest_compiled = njit_parallel(cell_nearest_loops)


def path_lengths(trajectory: np.ndarray) -> np.ndarray:
    """Path length of each agent ``(N,)`` from a trajectory ``(T, N, 2)``."""
    t = np.asarray(trajectory, dtype=float)
    if len(t) < 2:
        return np.zeros(t.shape[1] if t.ndim == 3 else 0)
    return np.sum(np.linalg.norm(np.diff(t, axis=0), axis=-1), axis=0)


def at_a_target(positions: np.ndarray, targets: np.ndarray, tolerance: float) -> np.ndarray:
    """``(N,)`` bool: agents within ``tolerance`` (m) of some target ``(K, 2)`` (the mission's goal test).

    Compiled when numba is installed (:func:`at_a_target_loops`), with the
    same distances bit for bit.
    """
    p = np.asarray(positions, dtype=float)
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    if have_numba() and p.ndim == 2:
        return _targets_compiled(np.ascontiguousarray(p), np.ascontiguousarray(t), float(tolerance))
    d = np.linalg.norm(p[:, None, :] - t[None, :, :], axis=-1)
    return d.min(axis=1, initial=np.inf) <= tolerance


def agents_at_targets(positions: np.ndarray, targets: np.ndarray, tolerance: float) -> np.ndarray:
    """``(K,)`` int: how many of ``positions`` lie within ``tolerance`` (m) of each target ``(K, 2)``.

    An agent within the tolerance of two targets counts for both (a goal disc
    is a place, not a share of the swarm). One vectorised pass per target.
    """
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    tol2 = float(tolerance) ** 2
    return np.array([int(np.count_nonzero(((p - q) ** 2).sum(axis=1) <= tol2)) for q in t], dtype=np.int64)


#: A target counts as reached by a sub-swarm when at least this share of an
#: equal split of the working agents (``n_working / K``) is within the goal
#: tolerance of it at once, and at least one agent: one straggler is not a
#: sub-swarm, a smaller-than-equal group (Chapter 6 splits by path width) is.
SUB_SWARM_SHARE = 0.25


def sub_swarm_size(n_working: int, n_targets: int) -> int:
    """Agents that make a sub-swarm at one of ``n_targets`` targets: :data:`SUB_SWARM_SHARE` of an equal share."""
    return max(1, math.ceil(SUB_SWARM_SHARE * n_working / max(1, n_targets)))


def targets_reached_now(positions: np.ndarray, targets: np.ndarray, tolerance: float) -> np.ndarray:
    """``(K,)`` bool: targets a sub-swarm of ``positions`` (the working agents) is at now (:func:`sub_swarm_size`)."""
    p = np.asarray(positions, dtype=float).reshape(-1, 2)
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    return agents_at_targets(p, t, tolerance) >= sub_swarm_size(len(p), len(t))


def at_a_target_loops(p, t, tolerance):
    """:func:`at_a_target` as one pass over agents and targets."""
    out = np.zeros(p.shape[0], dtype=np.bool_)
    for k in range(p.shape[0]):
        best = np.inf
        for q in range(t.shape[0]):
            dx = p[k, 0] - t[q, 0]
            dy = p[k, 1] - t[q, 1]
            d = np.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
        out[k] = best <= tolerance
    return out


_targets_compiled = njit(at_a_target_loops)
