"""Θ_i of Eq. 3.22 on the look-ahead state: the cost the ``apf`` tuners minimise.

Eq. 3.22 multiplies each term by a gain, so minimising it as printed just
picks the bounds (docs/interpretation.md, Chapter 3). Here the gains act only through
the state they produce: for candidate gains ``g = (k_a, k_v, k_r, k_oa)`` the
agent's command ``u(g) = −k_a A − k_v W + k_r R + k_oa O + G`` (linear in
``g``, see :func:`swarmshape.control.apf.apf_terms`) is held for
``horizon`` seconds, giving ``x_i'`` and ``v_i'``, and the four terms of
Eq. 3.22 are evaluated there, as norms, with fixed weights:

``Θ_i = w_T N (‖x̄' − T‖ − ‖x̄ − T‖) / (v_max h) + w_v ‖v_i' − v̄_i‖ / v_max
+ w_r mean_j |‖x_i' − x_j‖ / (2 r_s) − 1| + w_o (r_s / d_i')²``

with ``x̄' = x̄ + (x_i' − x_i) / N`` (only agent ``i`` moves in the
prediction; with ``neighbour_motion: constant_velocity`` the neighbours move
on at their observed velocities, ``x_j' = x_j + v_j h``), the ``K`` nearest
neighbours ``j`` within the neighbourhood and
``d_i'`` the distance from ``x_i'`` to the agent's nearest sensed point, plus
a collision barrier ``1000 Σ_j max(0, 1 − ‖x_i' − x_j‖ / d_min)²`` for
neighbours closer than ``d_min`` (two body radii and 15 %: the third term of
Eq. 3.22 is meant to avoid collisions, and its linear form alone does not). The
first term is the change of the swarm centre's distance to the target that
agent ``i`` causes, scaled so that moving straight at it at full speed scores
−1: each term is then of order one, and the tuned swarm still heads for the
target (the thesis's ``‖x̄ − T‖`` alone varies with one agent's gains by only
``1/N`` of its motion). For an agent outside the goal disc, neighbours that
have arrived are left out of ``v̄_i`` in the second term
(:func:`arrival_consensus`): matching their zero velocity would stop it short.
For an agent given its own goal (``apf``'s route, an agent cut off from the
swarm by a known wall) the first term scores its own approach to that goal
instead (:func:`progress_origin`).
"""

from __future__ import annotations

import math

import numpy as np

from ..accel import backend, forced_kernel, njit

__all__ = ["GainObjective", "arrival_consensus", "goal_consensus", "progress_origin", "theta_loops"]


def _planar(a: np.ndarray) -> np.ndarray:
    """``(..., 2)`` planar vectors as complex numbers ``(...)``."""
    return a[..., 0] + 1j * a[..., 1]


class GainObjective:
    """Batched Θ_i for the agents ``agents``; call with ``(X (B', P, 4), rows (B',))``.

    Parameters
    ----------
    terms
        :func:`~swarmshape.control.apf.apf_terms` of this step.
    positions, velocities, hit_points
        The agents' state ``(N, 2)`` and sensed points ``(N, m, 2)``.
    agents
        ``(B,)`` ids of the agents being tuned (``rows`` index into it).
    neighbours
        ``(B, K)`` neighbour ids of each tuned agent, ``-1`` for none.
    target
        ``(2,)`` target ``T``.
    horizon, max_speed, max_accel, r_s, n_alive
        Look-ahead time (s), the agents' limits, ``r^s`` and the swarm size.
    min_distance
        Centre distance below which two agents count as colliding (barrier).
    velocity_reference, velocity_weight
        ``(B, 2)`` velocity each agent's second term matches (default: the
        ``vbar`` of ``terms``, ``v̄_i`` of Eq. 3.3) and ``(B,)`` factors of that
        term (default 1); see :func:`arrival_consensus`.
    own_goals
        ``(B, 2)`` each agent's own goal, NaN where the first term scores the
        swarm centre's progress toward ``target`` (default: everywhere); see
        :func:`progress_origin`.
    neighbour_motion
        Where the neighbours are taken to be at the end of the look-ahead:
        ``static`` (where they are now) or ``constant_velocity``
        (``x_j + v_j h``: each neighbour keeps its observed velocity).
    weights
        ``(w_T, w_v, w_r, w_o)``.
    kernel
        ``auto | numpy | numba`` (:func:`swarmshape.accel.backend`): the
        compiled loops of :func:`theta_loops` or the numpy expression; the
        two agree to rounding (tests/test_tuning.py).
    """

    def force_kernel(self, kernel: str) -> None:
        """Use ``kernel`` whether or not numba is installed (:func:`~swarmshape.accel.forced_kernel`)."""
        self.kernel_ = forced_kernel(kernel)

    def __init__(self, terms, positions, velocities, hit_points, agents, neighbours, target, *, horizon: float,
                 max_speed: float, max_accel: float, r_s: float, n_alive: int, weights,
                 min_distance: float = 0.0, kernel: str = "auto", neighbour_motion: str = "static",
                 velocity_reference: np.ndarray | None = None, velocity_weight: np.ndarray | None = None,
                own_goals: np.ndarray | None = None):
        a = np.asarray(agents, dtype=np.int64)
        self.x = positions[a]
        self.v = velocities[a]
        self.base = np.stack([-terms["A"][a], -terms["W"][a], terms["R"][a], terms["O"][a]], axis=1)  # (B, 4, 2)
        self.G = terms["G"][a]
        self.vbar = terms["vbar"][a] if velocity_reference is None else np.asarray(velocity_reference, dtype=float)
        self.wv = (np.ones(len(a)) if velocity_weight is None
                   else np.ascontiguousarray(velocity_weight, dtype=float))
        self.xbar = terms["xbar"]
        nb = np.asarray(neighbours, dtype=np.int64)
        self.nbx = positions[np.maximum(nb, 0)]  # (B, K, 2)
        if neighbour_motion == "constant_velocity":
            self.nbx = self.nbx + velocities[np.maximum(nb, 0)] * float(horizon)
        elif neighbour_motion != "static":
            raise ValueError(f"neighbour_motion: must be 'static' or 'constant_velocity', got {neighbour_motion!r}")
        self.nbm = (nb >= 0).astype(float)  # which neighbour slots are real
        self.nbc = np.maximum(self.nbm.sum(axis=1), 1.0)
        hits = hit_points[a]
        self.hits = np.where(np.isfinite(hits), hits, 1e6)  # no point: far away (B, m, 2)
        self.hits = self.hits[:, np.isfinite(hits[..., 0]).any(axis=0)] if len(a) else self.hits  # rays hitting
        self.T = np.asarray(target, dtype=float)
        self.h = float(horizon)
        self.vmax = float(max_speed)
        self.amax = float(max_accel)
        self.r_s = float(r_s)
        self.n = max(1, int(n_alive))
        self.w = np.asarray(weights, dtype=float)
        self.dmin = float(min_distance)
        self.g0_, self.d0_ = progress_origin(self.x, self.xbar, self.T, self.n, own_goals)
        # neighbours and sensed points in one array: one distance computation for both
        self.pts = np.concatenate([self.nbx, self.hits], axis=1)
        self.nbw_ = np.ascontiguousarray(self.nbm / self.nbc[:, None])  # neighbour weights (B, K)
        self.k = self.nbx.shape[1]
        self._cache: dict | None = None
        self.kernel_ = backend(kernel)

    def _rows(self, rows: np.ndarray) -> dict:
        """The per-problem arrays for ``rows``, gathered once per distinct ``rows``.

        A search asks for the same problems 50 times in a row; gathering
        them on every call cost as much as the arithmetic. Planar vectors are
        held as complex numbers: a norm or a difference is then one numpy
        operation instead of four (the objective is op-count bound at these
        sizes, about (30, 50, 14) elements).
        """
        c = self._cache
        if c is not None and len(c["rows"]) == len(rows) and np.array_equal(c["rows"], rows):
            return c
        nbm = self.nbm[rows]
        c = {
            "rows": rows.copy(),
            "base": _planar(self.base[rows])[:, :, None],  # (B, 4, 1)
            "G": _planar(self.G[rows])[:, None],
            "x": _planar(self.x[rows])[:, None],
            "v": _planar(self.v[rows])[:, None],
            "vbar": _planar(self.vbar[rows])[:, None],
            "wv": self.wv[rows][:, None],
            # points on the leading axis: reductions over them run over whole
            # contiguous (B, P) blocks (a strided last-axis min cost 10x more)
            "pts": np.ascontiguousarray(_planar(self.pts[rows]).T)[:, :, None],  # (K + m, B, 1)
            "nbw": np.ascontiguousarray(self.nbw_[rows].T)[:, :, None],  # (K, B, 1)
            "nbm": np.ascontiguousarray(nbm.T)[:, :, None],
            "g0": _planar(self.g0_[rows])[:, None],
            "d0": self.d0_[rows][:, None],
        }
        self._cache = c
        return c

    def predict(self, X: np.ndarray, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Look-ahead position and velocity ``(B', P, 2)`` under gains ``X`` ``(B', P, 4)``."""
        c = self._rows(np.asarray(rows, dtype=np.int64))
        x1, v1 = self._predict(X, c)
        return np.stack([x1.real, x1.imag], axis=-1), np.stack([v1.real, v1.imag], axis=-1)

    def _predict(self, X: np.ndarray, c: dict) -> tuple[np.ndarray, np.ndarray]:
        u = (X @ c["base"])[..., 0]  # (B, P) complex: the command is linear in the gains
        u += c["G"]
        u *= np.minimum(1.0, self.amax / np.maximum(np.abs(u), 1e-12))
        v1 = u
        v1 *= self.h
        v1 += c["v"]
        v1 *= np.minimum(1.0, self.vmax / np.maximum(np.abs(v1), 1e-12))
        x1 = v1 + c["v"]
        x1 *= 0.5 * self.h
        x1 += c["x"]
        return x1, v1

    def __call__(self, X: np.ndarray, rows: np.ndarray) -> np.ndarray:
        if self.kernel_ == "numba":
            w_t, w_v, w_r, w_o = (float(w) for w in self.w)
            return _theta_compiled(
                np.ascontiguousarray(X, dtype=float), np.asarray(rows, dtype=np.int64), self.x, self.v, self.base,
                self.G, self.vbar, self.wv, self.pts, self.nbw_, self.nbm, self.k, self.g0_, self.d0_,
                self.h, self.vmax, self.amax, self.r_s, float(self.n), w_t, w_v, w_r, w_o, self.dmin)
        c = self._rows(np.asarray(rows, dtype=np.int64))
        x1, v1 = self._predict(X, c)
        w_t, w_v, w_r, w_o = self.w
        g = x1 - c["x"]
        g *= 1.0 / self.n
        g += c["g0"]
        cost = np.abs(g)
        cost -= c["d0"]
        cost *= w_t * self.n / (self.vmax * self.h)
        v1 -= c["vbar"]
        cost += np.abs(v1) * (w_v / self.vmax) * c["wv"]
        d = np.abs(x1[None] - c["pts"])  # (K + m, B, P) distances to neighbours and sensed points
        k = self.k
        if k:
            dn = d[:k]
            dev = np.abs(dn * (0.5 / self.r_s) - 1.0)
            dev *= c["nbw"]
            cost += w_r * dev.sum(axis=0)
            if self.dmin > 0:
                hit = np.maximum(0.0, 1.0 - dn / self.dmin)
                hit *= hit
                hit *= c["nbm"]
                cost += 1000.0 * hit.sum(axis=0)
        if len(d) > k:
            dm = np.maximum(d[k:].min(axis=0), 0.1 * self.r_s)
            cost += w_o * self.r_s**2 / (dm * dm)
        return cost


def theta_loops(X, rows, x, v, base, G, vbar, wv, pts, nbw, nbm, k, g0, d0, h, vmax, amax, r_s, n,
                w_t, w_v, w_r, w_o, dmin):
    """:meth:`GainObjective.__call__` as plain loops (compiled with numba when installed).

    The same arithmetic as the numpy expression, with no temporaries beyond
    one problem's particles: the loops over particles are innermost so the
    compiler can vectorise them. ``X`` ``(B', P, 4)``, ``rows`` ``(B',)``;
    the other arrays are the objective's per-problem arrays over all ``B``
    problems (``pts`` ``(B, K + m, 2)``, neighbours first; ``g0`` ``(B, 2)`` and
    ``d0`` ``(B,)`` of :func:`progress_origin`). Returns the costs
    ``(B', P)``.
    """
    nb, npart = X.shape[0], X.shape[1]
    npts = pts.shape[1]
    out = np.empty((nb, npart))
    px = np.empty(npart)
    py = np.empty(npart)
    dev = np.empty(npart)
    bar = np.empty(npart)
    dm = np.empty(npart)
    c_t = w_t * n / (vmax * h)
    c_v = w_v / vmax
    c_o = w_o * r_s**2
    half_r = 0.5 / r_s
    inv_dmin = 1.0 / dmin if dmin > 0 else 0.0
    floor2 = (0.1 * r_s) ** 2
    for ib in range(nb):
        r = rows[ib]
        b0x, b0y, b1x, b1y = base[r, 0, 0], base[r, 0, 1], base[r, 1, 0], base[r, 1, 1]
        b2x, b2y, b3x, b3y = base[r, 2, 0], base[r, 2, 1], base[r, 3, 0], base[r, 3, 1]
        xr, yr, vxr, vyr = x[r, 0], x[r, 1], v[r, 0], v[r, 1]
        for p in range(npart):
            a0, a1, a2, a3 = X[ib, p, 0], X[ib, p, 1], X[ib, p, 2], X[ib, p, 3]
            ux = a0 * b0x + a1 * b1x + a2 * b2x + a3 * b3x + G[r, 0]
            uy = a0 * b0y + a1 * b1y + a2 * b2y + a3 * b3y + G[r, 1]
            s = min(1.0, amax / max(math.sqrt(ux * ux + uy * uy), 1e-12))
            vx = ux * s * h + vxr
            vy = uy * s * h + vyr
            s = min(1.0, vmax / max(math.sqrt(vx * vx + vy * vy), 1e-12))
            vx *= s
            vy *= s
            qx = (vx + vxr) * (0.5 * h) + xr
            qy = (vy + vyr) * (0.5 * h) + yr
            px[p] = qx
            py[p] = qy
            gx = (qx - xr) * (1.0 / n) + g0[r, 0]
            gy = (qy - yr) * (1.0 / n) + g0[r, 1]
            ex = vx - vbar[r, 0]
            ey = vy - vbar[r, 1]
            out[ib, p] = (math.sqrt(gx * gx + gy * gy) - d0[r]) * c_t + math.sqrt(ex * ex + ey * ey) * c_v * wv[r]
            dev[p] = 0.0
            bar[p] = 0.0
            dm[p] = math.inf
        for j in range(k):
            tx, ty, wj, mj = pts[r, j, 0], pts[r, j, 1], nbw[r, j], nbm[r, j]
            for p in range(npart):
                ex = px[p] - tx
                ey = py[p] - ty
                dj = math.sqrt(ex * ex + ey * ey)
                dev[p] += abs(dj * half_r - 1.0) * wj
                e = max(0.0, 1.0 - dj * inv_dmin)
                bar[p] += e * e * mj
        for j in range(k, npts):  # the nearest sensed point, compared squared
            tx, ty = pts[r, j, 0], pts[r, j, 1]
            for p in range(npart):
                ex = px[p] - tx
                ey = py[p] - ty
                dm[p] = min(dm[p], ex * ex + ey * ey)
        for p in range(npart):
            cost = out[ib, p]
            if k:
                cost += w_r * dev[p]
                if dmin > 0:
                    cost += 1000.0 * bar[p]
            if npts > k:
                cost += c_o / max(dm[p], floor2)
            out[ib, p] = cost
    return out


_theta_compiled = njit(theta_loops)


def progress_origin(x: np.ndarray, xbar: np.ndarray, target: np.ndarray, n: int,
                    own_goals: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(B, 2)`` offsets ``g0`` and ``(B,)`` distances ``d0`` of Θ_i's first term (Eq. 3.22).

    The term is ``w_T N (‖δ_i / N + g0_i‖ − d0_i) / (v_max h)`` for the
    agent's look-ahead move ``δ_i``. With ``g0_i = x̄ − T`` it is the change of
    the swarm centre's distance to the target that agent ``i`` causes; with
    ``g0_i = (x_i − T_i) / N`` (``d0_i = ‖g0_i‖``) it is the change of the
    agent's own distance to its own goal ``T_i``, on the same scale. The own
    form is taken where ``own_goals`` holds a point, the centre's where it
    holds NaN.

    Parameters
    ----------
    x
        ``(B, 2)`` positions of the tuned agents, m.
    xbar
        ``(2,)`` the swarm's centroid, m.
    target
        ``(2,)`` the swarm's goal ``T``, m.
    n
        Number of agents alive (``N``).
    own_goals
        ``(B, 2)`` own goal of each agent, NaN for the swarm centre's form.
    """
    x = np.asarray(x, dtype=float)
    g0 = np.repeat((np.asarray(xbar, dtype=float) - np.asarray(target, dtype=float))[None], len(x), axis=0)
    if own_goals is not None:
        goals = np.asarray(own_goals, dtype=float)
        own = np.isfinite(goals).all(axis=1)
        g0[own] = (x[own] - goals[own]) / float(n)
    return np.ascontiguousarray(g0), np.linalg.norm(g0, axis=1)


def arrival_consensus(positions: np.ndarray, velocities: np.ndarray, agents: np.ndarray, neighbours: np.ndarray,
                      vbar: np.ndarray, target: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """The velocity Θ_i's second term matches, with arrived neighbours left out of it.

    Eq. 3.22's ``‖v_i − v̄_i‖`` keeps an agent moving with its neighbours. An
    agent that has reached the target (within ``tolerance``) stops; a
    neighbour still on its way that matched its zero velocity would stop too,
    outside the target, and never arrive (from rest the look-ahead's progress
    toward the target is half the speed it costs in this term). So for an
    agent not yet arrived with an arrived agent among its ``neighbours``,
    the reference is the mean velocity of the neighbours still on their way,
    and with none of them the term is dropped (weight 0). Agents that have
    arrived, and agents none of whose neighbours has, keep ``v̄_i``.

    Parameters
    ----------
    positions, velocities
        ``(N, 2)`` state.
    agents
        ``(B,)`` ids of the tuned agents.
    neighbours
        ``(B, K)`` their neighbours in Θ_i (``-1``: no neighbour).
    vbar
        ``(N, 2)`` ``v̄_i`` of Eq. 3.3.
    target, tolerance
        The target ``(2,)`` and the distance within which an agent has reached it.

    Returns
    -------
    reference, weight
        ``(B, 2)`` velocities to match and ``(B,)`` factors (1 or 0) of the term.
    """
    a = np.asarray(agents, dtype=np.int64)
    nb = np.asarray(neighbours, dtype=np.int64).reshape(len(a), -1)
    arrived = np.linalg.norm(positions - np.asarray(target, dtype=float), axis=1) <= tolerance
    real = nb >= 0
    safe = np.maximum(nb, 0)
    done = real & arrived[safe]
    going = real & ~arrived[safe]
    reference = np.array(vbar[a], dtype=float)
    weight = np.ones(len(a))
    change = ~arrived[a] & done.any(axis=1)
    count = going.sum(axis=1)
    mean = (velocities[safe] * going[..., None]).sum(axis=1) / np.maximum(count, 1)[:, None]
    reference[change] = mean[change]
    weight[change & (count == 0)] = 0.0
    return reference, weight


def goal_consensus(reference: np.ndarray, goal_accel: np.ndarray, agents: np.ndarray, *,
                   horizon: float, max_accel: float, max_speed: float) -> np.ndarray:
    """Θ_i's velocity reference at the end of the look-ahead: moved on by the agent's own goal term.

    Eq. 3.22's ``‖v_i' − v̄_i‖`` compares agent ``i``'s velocity *after* the
    look-ahead with its neighbours' velocity *now*. Every agent feels the goal
    term, so the neighbours speed up too; against their present velocity,
    every acceleration costs in this term twice what it buys in the progress
    term (the look-ahead moves an agent by the mean of its start and end
    speeds), and the tuner holds the whole swarm at the speed it has — where
    a door or a wall slows some members, the consensus slows all. The
    reference here is the neighbours' velocity moved on by the agent's own
    goal term over the same look-ahead: ``v̄_i + h clip(G_i, a_max)``, clipped
    to ``v_max`` (Eq. 3.1's limits): the acceleration the goal term asks for
    costs nothing in this term, any other is measured from it. (The
    neighbours' goal terms instead of its own send a swarm closing on its
    target from around it outward: their mean points away from the target
    on agent ``i``'s side.)

    Parameters
    ----------
    reference
        ``(B, 2)`` velocities the term matches now (``v̄_i``, or
        :func:`arrival_consensus`'s).
    goal_accel
        ``(N, 2)`` goal term ``G`` of every agent, m/s².
    agents
        ``(B,)`` tuned agents.
    horizon, max_accel, max_speed
        Look-ahead (s) and the agents' limits (m/s², m/s).

    Returns
    -------
    ``(B, 2)`` reference velocities, m/s.
    """
    from ..world.dynamics import clip_norm

    a = np.asarray(agents, dtype=np.int64)
    g = clip_norm(np.asarray(goal_accel, dtype=float), max_accel)
    return clip_norm(np.asarray(reference, dtype=float) + float(horizon) * g[a], max_speed)
