"""Range sensing: vectorised ray casting for all N·m rays (Eqs. 5.4 / 6.2).

Each agent ``i`` casts ``m`` rays at angles ``theta_i + offset + j z`` and each
ray that meets an obstacle within ``range_max`` yields its own world-frame
point ``p_i + d_j [cos, sin]`` (the product form of Eqs. 5.4 / 6.2; see
docs/interpretation.md on Eq. 4.27).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .geometry import ray_segment_distance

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


def cast_rays(world, origins: np.ndarray, angles: np.ndarray, range_max: float):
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

    Returns
    -------
    ranges : numpy.ndarray
        ``(N, m)`` distance to the first obstacle along each ray, ``inf`` if none.
    hit_ids : numpy.ndarray
        ``(N, m)`` id of the obstacle hit, ``-1`` if none.
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    n, m = angles.shape
    ranges = np.full((n, m), np.inf)
    hit_ids = np.full((n, m), -1, dtype=np.int64)
    pi, si = world.query_segments(origins, range_max)
    if len(pi) == 0:
        return ranges, hit_ids
    segs, owner = world.segments()
    dirs = np.stack([np.cos(angles[pi]), np.sin(angles[pi])], axis=-1)  # (P, m, 2)
    seg = segs[si]
    t = ray_segment_distance(origins[pi][:, None, :], dirs, seg[:, None, 0], seg[:, None, 1])
    t = np.where(t <= range_max, t, np.inf)
    starts = np.flatnonzero(np.r_[True, pi[1:] != pi[:-1]])
    agents = pi[starts]
    tmin = np.minimum.reduceat(t, starts, axis=0)
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(pi)]))
    best = (t == tmin[group]) & np.isfinite(t)
    ids = np.where(best, owner[si][:, None], -1)
    ranges[agents] = tmin
    hit_ids[agents] = np.maximum.reduceat(ids, starts, axis=0)
    return ranges, hit_ids


@dataclass(frozen=True)
class Reading:
    """One sensing cycle of all agents."""

    ranges: np.ndarray  # (N, m), inf where nothing was read
    hit_points: np.ndarray  # (N, m, 2), nan where nothing was read
    hit_ids: np.ndarray  # (N, m), obstacle id of each true hit (ground truth), -1 if none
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
    ):
        self.count = count
        self.spacing = spacing
        self.offset = offset
        self.range_max = range_max
        self.noise_std = noise_std
        self.dropout = dropout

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
    ) -> Reading:
        """Read all sensors of all agents.

        ``working`` (``(N,)`` bool) marks agents whose sensors work; failed
        sensors read nothing.
        """
        angles = ray_angles(headings, self.count, self.spacing, self.offset)
        ranges, ids = cast_rays(world, positions, angles, self.range_max)
        if self.noise_std > 0:
            noisy = ranges + self.noise_std * rng.standard_normal(ranges.shape)
            noisy = np.maximum(noisy, 0.0)
            ranges = np.where(np.isfinite(ranges) & (noisy <= self.range_max), noisy, np.inf)
        if self.dropout > 0:
            lost = rng.random(ranges.shape) < self.dropout
            ranges = np.where(lost, np.inf, ranges)
        if working is not None and not np.all(working):
            ranges = np.where(working[:, None], ranges, np.inf)
        ids = np.where(np.isfinite(ranges), ids, -1)
        finite = np.isfinite(ranges)
        r = np.where(finite, ranges, np.nan)
        hits = positions[:, None, :] + r[..., None] * np.stack([np.cos(angles), np.sin(angles)], -1)
        return Reading(ranges=ranges, hit_points=hits, hit_ids=ids, angles=angles)
