"""Safety filters on velocity commands: hard minimum distances to agents and obstacles.

A discrete barrier rule (in the spirit of the Robotarium's barrier
certificates, without a QP): the closing speed of two bodies may not exceed
``gamma · (distance - minimum)``. Each agent limits its own command against
its neighbours' observed velocities, so the rule holds even when a neighbour
does not comply; a neighbour's motion toward the agent counts, its motion
away does not (it may stop in this very step), so agents never chase each
other on the lag of an observation. With ``gamma · dt <= 1`` the gap shrinks at
most geometrically and never closes, whatever the other terms of the
controller ask for. Pairs are handled in a few Jacobi sweeps, vectorised over
all close pairs.
"""

from __future__ import annotations

import math

import numpy as np

from ..accel import have_numba, njit, njit_parallel, prange
from ..arrays import rowdot, rows, where_rows
from ..neighbors import NeighborList, scatter_add

__all__ = ["SafetyFilter", "PairLimits", "separate_agents", "keep_off_obstacles", "min_separation", "delayed_barrier_rate",
           "plant_errors"]


#: Jacobi sweeps of :func:`separate_agents` before its deadlock rule.
SWEEPS = 6


def deadlock_creep(gamma: float, min_distance: float) -> float:
    """Speed [m/s] at which the deadlock rule backs an agent away: a hundredth of the barrier speed ``γ · d_min``.

    Slow enough that backing away from one neighbour cannot close on another
    within a step; computed as ``0.1 · γ · d_min · 0.1`` (the rounding every
    recorded result used).
    """
    return 0.1 * gamma * min_distance * 0.1


def separate_agents(
    positions: np.ndarray,
    u: np.ndarray,
    velocities: np.ndarray,
    min_distance: float,
    gamma: float,
    neighbors: NeighborList,
    sweeps: int = SWEEPS,
    pairs: tuple | None = None,
) -> np.ndarray:
    """Velocity commands ``(N, 2)`` with no agent closing on a neighbour faster than allowed.

    Each agent limits its own command against every neighbour's *observed*
    velocity (what a robot can measure), so the rule holds even when the
    neighbour does not comply — a failed actuator, a real robot's lag.

    Parameters
    ----------
    positions, u
        ``(N, 2)`` positions and desired velocities.
    velocities
        ``(N, 2)`` observed velocities of the agents.
    min_distance
        Smallest allowed centre distance (two body radii plus a margin).
    gamma
        Barrier rate, 1/s: allowed closing speed ``gamma (x_ij - min_distance)``.
    neighbors
        Verlet list whose cutoff covers the pairs that can come close in a step.
        Its ``kernel_`` also picks how the sweeps run: the numpy expression
        below over both directions of every pair, or compiled agent by agent
        (:class:`PairLimits`; threaded from ``PARALLEL_ENDS`` pair ends), with
        bit-identical results.
    sweeps
        Jacobi sweeps before the deadlock rule.
    pairs
        ``neighbors.pairs(positions)`` when the caller already has them (the
        numpy expression only).
    """
    creep = deadlock_creep(gamma, min_distance)
    if neighbors.backend == "numba":
        limits = PairLimits().compute(positions, velocities, neighbors, min_distance, gamma)
        return limits.separate(u, creep, sweeps)
    u = np.array(u, dtype=float, copy=True)
    i, j, diff, d2 = neighbors.pairs(positions) if pairs is None else pairs
    if len(i) == 0:
        return u
    d = np.sqrt(np.maximum(d2, 1e-24))
    nrm = diff / d[:, None]  # from j to i
    allowed = gamma * (d - min_distance)
    # both directions of every pair: agent `me` limited against neighbour `other`
    me = np.concatenate([i, j])
    other = np.concatenate([j, i])
    n_away = np.concatenate([nrm, -nrm])  # unit vector from other to me
    lim = np.concatenate([allowed, allowed])
    # a neighbour moving toward me counts; one moving away does not license
    # me to close in (it may stop this very step: no chasing on its lag)
    toward = np.maximum(rowdot(rows(velocities, other), n_away), 0.0)
    for _ in range(sweeps):
        closing = toward - rowdot(rows(u, me), n_away)
        excess = closing - lim
        bad = excess > 1e-12
        if not np.any(bad):
            return u
        u += scatter_add(len(u), me[bad], excess[bad, None] * where_rows(bad, n_away))
    # constraints that fight each other (an agent hemmed in on several sides):
    # an agent still closing on a neighbour too fast backs slowly away from
    # the neighbours it violates instead (stopping there would deadlock it)
    closing = toward - rowdot(rows(u, me), n_away)
    viol = (closing - lim > 1e-9) & (closing > 0)
    if np.any(viol):
        still = np.unique(me[viol])
        away = rows(scatter_add(len(u), me[viol], where_rows(viol, n_away)), still)
        norm = np.linalg.norm(away, axis=1, keepdims=True)
        u[still] = np.where(norm > 1e-9, away / np.maximum(norm, 1e-9) * creep, 0.0)
        u = _stop_creep_into_others(u, still, me, n_away, lim)
    return u


def _stop_creep_into_others(u: np.ndarray, still: np.ndarray, me: np.ndarray, n_away: np.ndarray,
                            lim: np.ndarray) -> np.ndarray:
    """Stop a deadlocked agent whose creep away from some neighbours closes on another.

    The creep direction sums the violated constraints only; in a jammed crowd
    it can point at a neighbour the agent does not violate yet. Its own
    approach to every neighbour (their motion aside) may not exceed the
    barrier's allowance (never negative: standing still is always allowed).
    """
    mine = np.isin(me, still)
    own = -rowdot(rows(u, me[mine]), n_away[mine])
    bad = own > np.maximum(lim[mine], 0.0) + 1e-12
    if np.any(bad):
        u[np.unique(me[mine][bad])] = 0.0
    return u


def pair_ends_limits_loops(x, i, j, start, ends, vel, cutoff2, min_distance, gamma, nx, ny, lim, toward, kept):
    """Each agent's barrier limits against its neighbours within ``sqrt(cutoff2)``, grouped by agent.

    ``start``, ``ends``: the candidate pairs' ends by agent
    (:meth:`~swarmshape.neighbors.NeighborList.ends_by_agent`). For agent
    ``a`` the kept ends are written to ``nx, ny, lim, toward[start[a]:
    start[a] + kept[a]]`` in that order: the unit direction from the
    neighbour to ``a``, the allowed closing speed ``gamma (d - min_distance)``
    and the neighbour's observed speed toward ``a`` (never negative). The
    distances are computed as :func:`~swarmshape.neighbors.filter_pairs_loops`
    computes them, so the numbers are those of the pair-ordered expression of
    :func:`separate_agents`. A ``prange`` loop over the agents, each writing
    its own slots: the same numbers for any thread count.
    """
    n = len(start) - 1
    p = len(i)
    for a in prange(n):
        c = start[a]
        for s in range(start[a], start[a + 1]):
            k = ends[s]
            q = k if k < p else k - p
            dx = x[i[q], 0] - x[j[q], 0]
            dy = x[i[q], 1] - x[j[q], 1]
            d2 = dx * dx + dy * dy
            if not d2 <= cutoff2:
                continue
            d = np.sqrt(max(d2, 1e-24))
            ax = dx / d
            ay = dy / d
            o = j[q]
            if k >= p:  # the pair seen from its j end
                ax = -ax
                ay = -ay
                o = i[q]
            nx[c] = ax
            ny[c] = ay
            lim[c] = gamma * (d - min_distance)
            toward[c] = max(vel[o, 0] * ax + vel[o, 1] * ay, 0.0)
            c += 1
        kept[a] = c - start[a]


def agent_sweeps_loops(u, start, kept, nx, ny, lim, toward, sweeps, used):
    """The Jacobi sweeps of :func:`separate_agents`, agent by agent; ``u`` in place.

    An agent's correction in a sweep depends on its own command only, so
    each agent runs its sweeps until it violates nothing (``used[a]``: the
    sweeps it changed its command in), summing its corrections in the order
    of its ends (:func:`pair_ends_limits_loops`), which is the order
    ``np.bincount`` sums the pair-ordered expression in. A ``prange`` loop,
    each agent writing its own row.
    """
    n = u.shape[0]
    for a in prange(n):
        s0 = start[a]
        s1 = s0 + kept[a]
        ux = u[a, 0]
        uy = u[a, 1]
        count = 0
        for _ in range(sweeps):
            accx = 0.0
            accy = 0.0
            bad = False
            for s in range(s0, s1):
                excess = toward[s] - (ux * nx[s] + uy * ny[s]) - lim[s]
                if excess > 1e-12:
                    accx += excess * nx[s]
                    accy += excess * ny[s]
                    bad = True
            if not bad:
                break
            ux += accx
            uy += accy
            count += 1
        used[a] = count
        u[a, 0] = ux
        u[a, 1] = uy


def agent_deadlock_loops(u, start, kept, nx, ny, lim, toward, sweeps, creep, used):
    """The deadlock rule of :func:`separate_agents` for the agents that changed their command in every sweep.

    Such an agent still closing on a neighbour too fast backs away at
    ``creep`` along the sum of the directions it violates (in the order of
    its ends), and stops instead where that creep closes on any neighbour
    faster than its barrier allows. A ``prange`` loop, ``u`` in place.
    """
    n = u.shape[0]
    for a in prange(n):
        if used[a] < sweeps:
            continue
        s0 = start[a]
        s1 = s0 + kept[a]
        awx = 0.0
        awy = 0.0
        still = False
        for s in range(s0, s1):
            closing = toward[s] - (u[a, 0] * nx[s] + u[a, 1] * ny[s])
            if closing - lim[s] > 1e-9 and closing > 0:
                awx += nx[s]
                awy += ny[s]
                still = True
        if not still:
            continue
        norm = np.sqrt(awx * awx + awy * awy)
        if norm > 1e-9:
            u[a, 0] = awx / norm * creep
            u[a, 1] = awy / norm * creep
        else:
            u[a, 0] = 0.0
            u[a, 1] = 0.0
        for s in range(s0, s1):
            if -(u[a, 0] * nx[s] + u[a, 1] * ny[s]) > max(lim[s], 0.0) + 1e-12:
                u[a, 0] = 0.0
                u[a, 1] = 0.0
                break


def settle_signed_zeros(u, used):
    """Add ``+0.0`` to the agents that stopped before the last sweep any agent took, in place.

    The pair-ordered expression adds every sweep's (zero) correction to
    every agent, which turns a ``-0.0`` component into ``+0.0``; this keeps
    the results bit-identical to it.
    """
    last = 0
    for a in range(len(used)):
        last = max(last, used[a])
    for a in range(len(used)):
        if used[a] < last:
            u[a, 0] += 0.0
            u[a, 1] += 0.0


#: Pair ends (two per candidate pair) from which :class:`PairLimits` runs threaded. Measured on this project's
#: 2-core machine: the threads cost as much as they save at about 8,000 ends (1.4x faster at 10,000 in a packed
#: crowd of 200 agents, 1.2x slower at 4,400-5,800 ends).
PARALLEL_ENDS = 8192

_limits_compiled = njit_parallel(pair_ends_limits_loops)
_agent_sweeps_compiled = njit_parallel(agent_sweeps_loops)
_agent_deadlock_compiled = njit_parallel(agent_deadlock_loops)
_settle_compiled = njit(settle_signed_zeros)


class PairLimits:
    """The barrier limits of every agent against its neighbours, grouped by agent (one step's positions).

    Built by :meth:`compute`; :meth:`separate` runs the sweeps of
    :func:`separate_agents` on a command with them, so the two separations
    of :class:`SafetyFilter` share one pass over the pairs. The buffers are
    kept between steps (a fresh array of a few megabytes costs its page
    faults).
    """

    def __init__(self):
        self.start_ = np.zeros(1, dtype=np.int64)
        self.kept_ = np.zeros(0, dtype=np.int64)
        self.buffers_ = np.zeros((4, 0))
        self.wide_ = False

    def compute(self, positions: np.ndarray, velocities: np.ndarray, neighbors: NeighborList, min_distance: float,
                gamma: float) -> PairLimits:
        """The limits at ``positions`` for neighbours' observed ``velocities`` (scenario units, per second)."""
        x = np.ascontiguousarray(positions, dtype=float)
        i, j = neighbors.candidates(x)
        start, ends = neighbors.ends_by_agent(len(x))
        if self.buffers_.shape[1] < len(ends):
            self.buffers_ = np.empty((4, len(ends)))
        if len(self.kept_) != len(x):
            self.kept_ = np.empty(len(x), dtype=np.int64)
        self.wide_ = len(ends) >= PARALLEL_ENDS
        kernel = _limits_compiled.parallel if self.wide_ else _limits_compiled
        nx, ny, lim, toward = self.buffers_
        kernel(x, i, j, start, ends, np.ascontiguousarray(velocities, dtype=float),
               neighbors.cutoff * neighbors.cutoff, float(min_distance), float(gamma), nx, ny, lim, toward, self.kept_)
        self.start_ = start
        return self

    def separate(self, u: np.ndarray, creep: float, sweeps: int) -> np.ndarray:
        """:func:`separate_agents` of a copy of ``u`` ``(N, 2)`` with these limits."""
        u = np.array(u, dtype=float, copy=True)
        used = np.empty(len(u), dtype=np.int64)
        sweep = _agent_sweeps_compiled.parallel if self.wide_ else _agent_sweeps_compiled
        deadlock = _agent_deadlock_compiled.parallel if self.wide_ else _agent_deadlock_compiled
        args = (self.start_, self.kept_, *self.buffers_)
        sweep(u, *args, int(sweeps), used)
        deadlock(u, *args, int(sweeps), float(creep), used)
        _settle_compiled(u, used)
        return u


def keep_off_obstacles(
    positions: np.ndarray,
    u: np.ndarray,
    hit_points: np.ndarray,
    min_distance: float,
    gamma: float,
) -> np.ndarray:
    """Remove the part of each command that approaches a sensed obstacle point too fast.

    ``hit_points`` is ``(N, m, 2)`` (``nan`` where nothing was sensed); for
    each sensed point at distance ``d`` the approach speed is limited to
    ``gamma (d - min_distance)`` (negative: the agent backs off). Runs as
    compiled loops when numba is installed (:func:`obstacle_limits_loops`),
    with bit-identical results.
    """
    u = np.array(u, dtype=float, copy=True)
    if have_numba() and u.ndim == 2 and hit_points.ndim == 3:
        return _obstacle_compiled(np.ascontiguousarray(positions, dtype=float), u,
                                  np.ascontiguousarray(hit_points, dtype=float), float(min_distance), float(gamma))
    ag, ray = np.nonzero(np.isfinite(hit_points[..., 0]))
    if len(ag) == 0:
        return u
    rel = positions[ag] - hit_points[ag, ray]
    d = np.sqrt(np.einsum("ij,ij->i", rel, rel))
    near = d < min_distance + 5.0 * max(min_distance, 1e-9)
    ag, rel, d = ag[near], rel[near], d[near]
    if len(ag) == 0:
        return u
    nrm = rel / np.maximum(d, 1e-12)[:, None]
    allowed = gamma * (d - min_distance)
    for _ in range(2):
        approach = -np.einsum("ij,ij->i", u[ag], nrm)
        excess = approach - allowed
        bad = excess > 0
        if not np.any(bad):
            break
        u += scatter_add(len(u), ag[bad], excess[bad, None] * nrm[bad])
    return u


def obstacle_limits_loops(positions, u, hits, min_distance, gamma):
    """:func:`keep_off_obstacles` as loops (compiled with numba when installed); updates ``u`` in place.

    The sensed points near each agent in (agent, ray) order, then two Jacobi
    passes whose corrections are summed per agent in that order, as
    ``np.bincount`` sums them.
    """
    n, m = hits.shape[0], hits.shape[1]
    cap = 0
    for a in range(n):
        for r in range(m):
            if np.isfinite(hits[a, r, 0]):
                cap += 1
    ag = np.empty(cap, dtype=np.int64)
    nx = np.empty(cap)
    ny = np.empty(cap)
    lim = np.empty(cap)
    reach = min_distance + 5.0 * max(min_distance, 1e-9)
    k = 0
    for a in range(n):
        for r in range(m):
            if not np.isfinite(hits[a, r, 0]):
                continue
            rx = positions[a, 0] - hits[a, r, 0]
            ry = positions[a, 1] - hits[a, r, 1]
            d = np.sqrt(rx * rx + ry * ry)
            if not d < reach:
                continue
            dd = max(d, 1e-12)
            ag[k] = a
            nx[k] = rx / dd
            ny[k] = ry / dd
            lim[k] = gamma * (d - min_distance)
            k += 1
    if k == 0:
        return u
    acc = np.zeros((n, 2))
    for _ in range(2):
        acc[:] = 0.0
        any_bad = False
        for q in range(k):
            a = ag[q]
            excess = -(u[a, 0] * nx[q] + u[a, 1] * ny[q]) - lim[q]
            if excess > 0:
                acc[a, 0] += excess * nx[q]
                acc[a, 1] += excess * ny[q]
                any_bad = True
        if not any_bad:
            break
        for a in range(n):
            u[a, 0] += acc[a, 0]
            u[a, 1] += acc[a, 1]
    return u


_obstacle_compiled = njit(obstacle_limits_loops)


#: Agents are kept two body radii apart plus this slack (15 %: one step of
#: closing speed at the barrier rate stays clear of contact).
SEPARATION_SLACK = 1.15
#: Agents are kept this many body radii off every sensed obstacle point.
OBSTACLE_BODIES = 1.6
#: A reading within this many body radii means an obstacle drove into the
#: agent: the filter keeps an agent's own motion OBSTACLE_BODIES off what it
#: senses, so only a moving obstacle gets closer. Must stay below OBSTACLE_BODIES.
TOUCHING_BODIES = 1.3
#: Barrier rate of the filters, per step: half of a violation is removed each step.
BARRIER_RATE = 0.5
#: The neighbour list reaches this many steps of travel at full speed beyond the separation.
NEIGHBOR_STEPS = 8


#: Standard deviations of position error the filters keep clear of: a pair's
#: relative error has sd ``sqrt(2) sigma``; two of them leave about 2 % of the
#: steps at which an estimate places two agents wrongly by the whole margin.
ERROR_SDS = 2.0


def min_separation(body_radius: float, position_error: float = 0.0) -> float:
    """The centre-to-centre distance agents are kept apart.

    ``2 body_radius SEPARATION_SLACK`` plus, when positions are estimates
    with error sd ``position_error`` (each agent's, scenario units), the
    margin ``ERROR_SDS sqrt(2) position_error`` for the pair's relative error.
    """
    return 2.0 * body_radius * SEPARATION_SLACK + ERROR_SDS * math.sqrt(2.0) * position_error


def delayed_barrier_rate(delay_steps: float, rate: float = BARRIER_RATE) -> float:
    """The barrier rate per step that keeps a gap from overshooting when commands act late.

    A gap held at the barrier's limit by commands that act ``d`` steps late
    follows ``g[k+1] = g[k] - a g[k-d]`` (``a = gamma dt``). It decays without
    ever crossing zero when ``a <= d^d / (d+1)^(d+1)`` (the characteristic
    polynomial ``z^(d+1) - z^d + a`` keeps a positive real root that
    dominates); a larger rate makes the gap oscillate through contact. The
    bound is 1 for ``d = 0`` (so ``rate``, 0.5, applies), 1/4 for one step,
    4/27 for two, about 0.1 for three.

    Parameters
    ----------
    delay_steps
        The command delay in plant steps (``MissionContext.command_delay / dt``),
        not necessarily whole.
    rate
        The rate without delay.
    """
    d = max(float(delay_steps), 0.0)
    return min(rate, d**d / (d + 1.0) ** (d + 1.0))


def plant_errors(context) -> dict[str, float]:
    """The :class:`SafetyFilter` arguments from a mission context's ``command_delay`` and ``position_error``."""
    return {"command_delay": float(context.command_delay), "position_error": float(context.position_error)}


class SafetyFilter:
    """The filter chain the region strategies apply to their velocity commands.

    Saturate at ``max_speed``; keep :func:`min_separation` (2.3 body radii)
    from every agent (:func:`separate_agents`); keep :data:`OBSTACLE_BODIES`
    body radii from every sensed point (:func:`keep_off_obstacles`); separate
    once more, since the obstacle rule may push an agent toward a neighbour;
    saturate again. The barrier rate is ``BARRIER_RATE / dt``.

    Parameters
    ----------
    body_radius, max_speed, dt
        From the scenario's ``swarm`` and ``run`` blocks.
    max_accel
        For agents that change velocity at most ``max_accel`` [m/s²] (the
        double integrator of Eq. 3.1): the barrier rate becomes at most
        ``max_accel / max_speed``, so the braking the barrier asks for,
        ``gamma · closing speed``, never exceeds what the agent can do.
        ``None``: the agents reach any commanded velocity within a step.
    command_delay
        Seconds a command takes to act beyond the plant step
        (``MissionContext.command_delay``; a robot fleet's network and robot
        loop): the barrier rate is lowered to :func:`delayed_barrier_rate`.
    position_error
        Standard deviation of each observed position's error, scenario units
        (``MissionContext.position_error``): agents are kept
        :func:`min_separation` apart with its margin, and obstacles
        ``ERROR_SDS position_error`` further off.

    The neighbour list reaches the distance at which two agents approaching
    each other at full speed must start braking, and at least
    ``NEIGHBOR_STEPS`` steps of travel beyond the separation.
    """

    def __init__(self, *, body_radius: float, max_speed: float, dt: float, max_accel: float | None = None,
                 command_delay: float = 0.0, position_error: float = 0.0):
        from ..world.dynamics import clip_norm

        self._clip = clip_norm
        self.max_speed = max_speed
        self.min_separation = min_separation(body_radius, position_error)
        self.obstacle_distance = OBSTACLE_BODIES * body_radius + ERROR_SDS * position_error
        self.gamma = delayed_barrier_rate(command_delay / dt) / dt
        if max_accel is not None:
            self.gamma = min(self.gamma, max_accel / max_speed)
        reach = max(self.min_separation + NEIGHBOR_STEPS * max_speed * dt,
                    self.min_separation + 2.0 * max_speed / self.gamma)
        # a wide skin: the list is short, and rebuilding it is the dearer part
        self.neighbors = NeighborList(reach, skin=0.5 * reach)
        self.limits_ = PairLimits()

    def __call__(self, positions, u, velocities, hit_points, pre=None) -> np.ndarray:
        """Filtered commands ``(N, 2)``; ``pre(u)`` may adjust them after the first saturation."""
        u = self._clip(np.asarray(u, dtype=float), self.max_speed)
        if pre is not None:
            u = pre(u)
        if self.neighbors.backend == "numba":
            # both separations at the same positions share one pass over the pairs
            limits = self.limits_.compute(positions, velocities, self.neighbors, self.min_separation, self.gamma)
            creep = deadlock_creep(self.gamma, self.min_separation)
            u = limits.separate(u, creep, SWEEPS)
            u = keep_off_obstacles(positions, u, hit_points, self.obstacle_distance, self.gamma)
            u = limits.separate(u, creep, SWEEPS)
            return self._clip(u, self.max_speed)
        close = self.neighbors.pairs(positions)
        u = separate_agents(positions, u, velocities, self.min_separation, self.gamma, self.neighbors, pairs=close)
        u = keep_off_obstacles(positions, u, hit_points, self.obstacle_distance, self.gamma)
        u = separate_agents(positions, u, velocities, self.min_separation, self.gamma, self.neighbors, pairs=close)
        return self._clip(u, self.max_speed)
