"""Range sensing: vectorised ray casting for all N·m rays (Eqs. 5.4 / 6.2).

Each agent ``i`` casts ``m`` rays at angles ``theta_i + offset + j z`` and each
ray that meets an obstacle within ``range_max`` yields its own world-frame
point ``p_i + d_j [cos, sin]`` (the product form of Eqs. 5.4 / 6.2; see
docs/interpretation.md on Eq. 4.27).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..accel import PARALLEL_MIN, backend, njit, njit_parallel, prange
from ..arrays import rows

__all__ = ["ray_angles", "cast_rays", "SensorModel", "Reading"]


def ray_angles(headings: np.ndarray, count: int, spacing: float, offset: float = 0.0) -> np.ndarray:
    """World-frame ray angles ``(N, m)`` in radians.

    Parameters
    ----------
    headings
        Agent headings ``theta_i`` ``(N,)``, radians.
    count
        Rays per agent ``m``.
    spacing
        Angle between rays ``z``, radians.
    offset
        Angle of the first ray relative to the heading, radians.
    """
    return headings[:, None] + offset + spacing * np.arange(count)[None, :]


def cast_rays(
    world,
    origins: np.ndarray,
    angles: np.ndarray,
    range_max: float,
    directions=None,
    with_ids: bool = True,
    kernel: str = "numpy",
):
    """Cast every ray against every obstacle segment near its origin.

    Parameters
    ----------
    world
        A :class:`~swarmshape.world.world.World`.
    origins
        Ray origins ``(N, 2)``.
    angles
        Ray angles ``(N, m)``, radians.
    range_max
        Longest distance reported; farther hits read ``inf``.
    directions
        Optional precomputed ``(cos(angles), sin(angles))``.
    with_ids
        Also find which obstacle each ray hit (skipped when not needed, e.g.
        on steps that are not recorded).
    kernel
        ``numpy`` (the expression below) or ``numba``/``auto``: the same
        arithmetic compiled (:func:`cast_rays_loops`), bit-identical.

    Returns
    -------
    ranges : numpy.ndarray
        ``(N, m)`` distance to the first obstacle along each ray, ``inf`` if none.
        Origins inside an obstacle see out through its far side only (edges
        facing away are culled); the integrator never lets agents in.
    hit_ids : numpy.ndarray or None
        ``(N, m)`` id of the obstacle hit, ``-1`` if none; ``None`` unless ``with_ids``.
    """
    ranges, hit_ids, _ = _cast_rays(world, origins, angles, range_max, directions, with_ids, kernel)
    return ranges, hit_ids


def _cast_rays(world, origins, angles, range_max, directions, with_ids, kernel):
    """:func:`cast_rays`, also returning ``(cos, sin, row_of_agent)``: the ray directions it computed.

    ``row_of_agent[i]`` is agent ``i``'s row of ``cos``/``sin`` (``-1``:
    none computed; such an agent read nothing); ``None`` when no agent is
    near a segment.
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    n, m = angles.shape
    ranges = np.full((n, m), np.inf)
    hit_ids = np.full((n, m), -1, dtype=np.int64) if with_ids else None
    pi, si = world.query_segments(origins, range_max, exact=False)
    if len(pi) == 0:
        return ranges, hit_ids, None
    sax, say, sex, sey, owner = world.segment_components()
    # pairs come grouped by agent: where each agent's pairs begin
    first = np.empty(len(pi), dtype=bool)
    first[0] = True
    np.not_equal(pi[1:], pi[:-1], out=first[1:])
    if directions is not None:
        cos, sin = directions
        row_of = np.arange(n)
    else:
        # directions only of the agents near a segment (the others read nothing)
        near_agents = pi[first]
        cos, sin = ray_directions(angles, near_agents, kernel)
        row_of = np.full(n, -1, dtype=np.int64)
        row_of[near_agents] = np.arange(len(near_agents))
    crow = row_of[pi]  # each pair's row of cos/sin
    dirs = (cos, sin, row_of)
    if backend(kernel) == "numba":
        ids = hit_ids if with_ids else np.empty((0, m), dtype=np.int64)
        args = (np.ascontiguousarray(origins), np.ascontiguousarray(cos), np.ascontiguousarray(sin), crow,
                pi, si, sax, say, sex, sey, owner, float(range_max), ranges, ids, bool(with_ids))
        if len(pi) >= CAST_PARALLEL_MIN:
            # each thread casts whole agents' rays
            _cast_groups.parallel(*args, np.r_[np.flatnonzero(first), len(pi)])
        else:
            _cast_compiled(*args)
        return ranges, hit_ids, dirs
    # back-face culling: obstacle rings are counter-clockwise (walls clockwise),
    # so a ray from outside first meets an edge whose right side holds the origin
    facing = sex[si] * (origins[pi, 1] - say[si]) - sey[si] * (origins[pi, 0] - sax[si]) <= 0
    pi, si, crow = pi[facing], si[facing], crow[facing]
    if len(pi) == 0:
        return ranges, hit_ids, dirs
    ex = sex[si][:, None]
    ey = sey[si][:, None]
    wx = (sax[si] - origins[pi, 0])[:, None]
    wy = (say[si] - origins[pi, 1])[:, None]
    dx = rows(cos, crow)
    dy = rows(sin, crow)
    # p + t d = a + s e  (Eqs. 5.4 / 6.2 rays against segments), vectorised over (pair, ray)
    den = dx * ey - dy * ex
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        t = (wx * ey - wy * ex) / den
        u = (wx * dy - wy * dx) / den
    hit = (np.abs(den) > 1e-12) & (t >= 0.0) & (t <= range_max) & (u >= -1e-12) & (u <= 1.0 + 1e-12)
    t = np.where(hit, t, np.inf)
    starts = np.flatnonzero(np.r_[True, pi[1:] != pi[:-1]])
    agents = pi[starts]
    tmin = np.minimum.reduceat(t, starts, axis=0)
    ranges[agents] = tmin
    if with_ids:
        group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(pi)]))
        best = (t == tmin[group]) & hit
        ids = np.where(best, owner[si][:, None], -1)
        hit_ids[agents] = np.maximum.reduceat(ids, starts, axis=0)
    return ranges, hit_ids, dirs


def ray_directions(angles: np.ndarray, agents: np.ndarray, kernel: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """``cos`` and ``sin`` ``(len(agents), m)`` of the ray angles of ``agents`` (rows of ``angles``).

    Compiled (:func:`ray_directions_loops`, the agents shared among threads
    from :data:`~swarmshape.accel.PARALLEL_MIN` rays on) when numba is
    installed: element by element the same numbers as ``np.cos``/``np.sin``
    (both call the C library's functions).
    """
    if backend(kernel) != "numba":
        near = rows(angles, agents)
        return np.cos(near), np.sin(near)
    angles = np.ascontiguousarray(angles, dtype=float)
    cos = np.empty((len(agents), angles.shape[1]))
    sin = np.empty_like(cos)
    kernel_ = _directions.parallel if cos.size >= PARALLEL_MIN else _directions
    kernel_(angles, agents, cos, sin)
    return cos, sin


def ray_directions_loops(angles, agents, cos, sin):
    """:func:`ray_directions` as loops: row ``k`` of ``cos``/``sin`` from row ``agents[k]`` of ``angles``."""
    m = angles.shape[1]
    for k in prange(len(agents)):
        a = agents[k]
        for r in range(m):
            cos[k, r] = np.cos(angles[a, r])
            sin[k, r] = np.sin(angles[a, r])


_directions = njit_parallel(ray_directions_loops)


def cast_rays_loops(origins, cos, sin, crow, pi, si, sax, say, sex, sey, owner, range_max, ranges, ids, with_ids):
    """:func:`cast_rays` after the segment query as loops: :func:`cast_rays_groups` with every pair in one group.

    The same arithmetic per (agent, segment, ray) as the numpy expression;
    the minimum over segments is exact, and the id of a ray's hit is the
    largest owner among the segments at that minimum, as there. Pair ``p``
    (agent ``pi[p]``, segment ``si[p]``) takes its ray directions from row
    ``crow[p]`` of ``cos``/``sin``. Fills ``ranges`` (and ``ids`` when
    ``with_ids``) in place.
    """
    cast_rays_groups(origins, cos, sin, crow, pi, si, sax, say, sex, sey, owner, range_max, ranges, ids, with_ids,
                     np.array([0, len(pi)], dtype=np.int64))


def _cast_compiled(origins, cos, sin, crow, pi, si, sax, say, sex, sey, owner, range_max, ranges, ids, with_ids):
    """:func:`cast_rays_loops` compiled: the serial compilation of :func:`cast_rays_groups`, one group."""
    _cast_groups(origins, cos, sin, crow, pi, si, sax, say, sex, sey, owner, range_max, ranges, ids, with_ids,
                 np.array([0, len(pi)], dtype=np.int64))


#: Relative and absolute slack [length units] on the range in the ray cast's box test: a segment is skipped only
#: when it lies beyond the range by more than any rounding of the hit distance.
REACH_SLACK = 1e-9
#: (agent, segment) pairs from which the ray cast is shared among threads
CAST_PARALLEL_MIN = 4096


def cast_rays_groups(origins, cos, sin, crow, pi, si, sax, say, sex, sey, owner, range_max, ranges, ids, with_ids,
                     groups):
    """:func:`cast_rays_loops` with the agents shared among threads: the same numbers.

    ``groups[g]:groups[g + 1]`` are the pairs of one agent (pairs come
    grouped by agent), cast in their order by one thread, which alone
    writes that agent's row of ``ranges`` and ``ids``.
    """
    m = cos.shape[1]
    # a segment wholly farther than the range along an axis is skipped (no ray reaches it)
    reach = range_max * (1.0 + REACH_SLACK) + REACH_SLACK
    for g in prange(len(groups) - 1):
        for p in range(groups[g], groups[g + 1]):
            a = pi[p]
            s = si[p]
            ex = sex[s]
            ey = sey[s]
            wx = sax[s] - origins[a, 0]
            wy = say[s] - origins[a, 1]
            if not ex * -wy - ey * -wx <= 0:
                continue  # back face
            if (wx > reach and wx + ex > reach) or (wx < -reach and wx + ex < -reach) \
                    or (wy > reach and wy + ey > reach) or (wy < -reach and wy + ey < -reach):
                continue
            c = crow[p]
            for r in range(m):
                dx = cos[c, r]
                dy = sin[c, r]
                den = dx * ey - dy * ex
                if not abs(den) > 1e-12:
                    continue
                t = (wx * ey - wy * ex) / den
                if not (t >= 0.0 and t <= range_max):
                    continue  # the second division only for a hit within range
                u = (wx * dy - wy * dx) / den
                if u >= -1e-12 and u <= 1.0 + 1e-12:
                    cur = ranges[a, r]
                    if t < cur:
                        ranges[a, r] = t
                        if with_ids:
                            ids[a, r] = owner[s]
                    elif t == cur and with_ids and owner[s] > ids[a, r]:
                        ids[a, r] = owner[s]


_cast_groups = njit_parallel(cast_rays_groups)


def hit_points_loops(positions, ranges, cos, sin, row_of):
    """Hit points ``p_i + d [cos, sin]`` ``(N, m, 2)`` of the finite readings (``nan`` elsewhere), one pass.

    ``cos``/``sin`` hold the ray directions of the agents near a segment,
    agent ``i`` in row ``row_of[i]`` (only those agents can read anything).
    """
    n, m = ranges.shape
    hits = np.full((n, m, 2), np.nan)
    for a in range(n):
        c = row_of[a]
        if c < 0:
            continue
        for r in range(m):
            d = ranges[a, r]
            if np.isfinite(d):
                hits[a, r, 0] = positions[a, 0] + d * cos[c, r]
                hits[a, r, 1] = positions[a, 1] + d * sin[c, r]
    return hits


_hits_compiled = njit(hit_points_loops)


@dataclass(frozen=True)
class Reading:
    """One sensing cycle of all agents."""

    ranges: np.ndarray  # (N, m), inf where nothing was read
    hit_points: np.ndarray  # (N, m, 2), nan where nothing was read
    hit_ids: np.ndarray | None  # (N, m) obstacle id of each hit (ground truth), -1 if none
    angles: np.ndarray  # (N, m) world-frame ray angles


class SensorModel:
    """Range sensors with limits, Gaussian noise, dropout and failures.

    Parameters
    ----------
    count, spacing, offset
        Number of rays ``m``, spacing ``z`` (radians) and first-ray offset.
    range_max
        Upper threshold ``d_thre+``: farther readings are ``inf``.
    noise_std
        Standard deviation of additive Gaussian noise on each reading.
    dropout
        Probability that a reading is lost (reads ``inf``).
    kernel
        ``auto | numpy | numba``: how the rays are cast (:func:`cast_rays`);
        the results are bit-identical.

    Notes
    -----
    ``range_min`` (``d_thre-``) is a planner threshold, not a blind zone: the
    sensor reports near obstacles so that no controller is blind to an
    imminent collision (docs/interpretation.md).
    """

    def __init__(
        self,
        *,
        count: int,
        spacing: float,
        offset: float = 0.0,
        range_max: float,
        noise_std: float = 0.0,
        dropout: float = 0.0,
        kernel: str = "auto",
    ):
        self.count = count
        self.spacing = spacing
        self.offset = offset
        self.range_max = range_max
        self.noise_std = noise_std
        self.dropout = dropout
        self.kernel = kernel

    @classmethod
    def from_config(cls, sensors) -> SensorModel:
        return cls(
            count=sensors.count,
            spacing=sensors.spacing,
            offset=sensors.offset,
            range_max=sensors.range_max,
            noise_std=sensors.noise_std,
            dropout=sensors.dropout,
        )

    def sense(
        self,
        world,
        positions: np.ndarray,
        headings: np.ndarray,
        rng: np.random.Generator,
        working: np.ndarray | None = None,
        with_ids: bool = True,
    ) -> Reading:
        """Read all sensors of all agents.

        ``working`` (``(N,)`` bool) marks agents whose sensors work; failed
        sensors read nothing. ``with_ids`` also reports the (ground-truth)
        obstacle each reading came from, for the metrics.
        """
        angles = ray_angles(headings, self.count, self.spacing, self.offset)
        ranges, ids, dirs = _cast_rays(world, positions, angles, self.range_max, None, with_ids, self.kernel)
        if self.noise_std > 0:
            fin = np.isfinite(ranges)
            noisy = np.maximum(ranges[fin] + self.noise_std * rng.standard_normal(int(fin.sum())), 0.0)
            noisy[noisy > self.range_max] = np.inf
            ranges[fin] = noisy
        if self.dropout > 0:
            lost = rng.random(ranges.shape) < self.dropout
            ranges[lost] = np.inf
        if working is not None and not np.all(working):
            ranges[~working] = np.inf
        finite = np.isfinite(ranges)
        if ids is not None:
            ids[~finite] = -1
        # the points read: p_i + d [cos, sin] (nan where nothing was read)
        if dirs is not None and backend(self.kernel) == "numba":
            hits = _hits_compiled(np.ascontiguousarray(positions, dtype=float), ranges, dirs[0], dirs[1], dirs[2])
            return Reading(ranges=ranges, hit_points=hits, hit_ids=ids, angles=angles)
        hits = np.full(ranges.shape + (2,), np.nan)
        ag, ray = np.nonzero(finite)
        if len(ag):
            ang = angles[ag, ray]
            r = ranges[ag, ray]
            hits[ag, ray, 0] = positions[ag, 0] + r * np.cos(ang)
            hits[ag, ray, 1] = positions[ag, 1] + r * np.sin(ang)
        return Reading(ranges=ranges, hit_points=hits, hit_ids=ids, angles=angles)
