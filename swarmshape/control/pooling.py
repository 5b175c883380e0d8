"""Pooling the agents' sensed obstacle points for a global controller (Eqs. 4.27–4.29, 5.3–5.5, 6.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..arrays import where_rows
from .base import Observation

__all__ = ["UsableReadings", "pooled_points", "usable_readings"]


@dataclass(frozen=True)
class UsableReadings:
    """Which readings of one observation :func:`pooled_points` keeps, for given thresholds."""

    range_limits: tuple[float, float]
    body_radius: float
    mask: np.ndarray  # (N, m) bool


def usable_readings(obs: Observation, range_limits, body_radius: float) -> UsableReadings:
    """The readings of every agent that :func:`pooled_points` would keep.

    A strategy with several planners (one per sub-swarm) computes this once
    per plan and passes it in ``Observation.usable``: each planner's pooling
    then selects its members' rows instead of testing every point against
    every agent again. The points are the same, in the same order.
    """
    lo, hi = (float(v) for v in range_limits)
    ok = np.isfinite(obs.ranges) & (obs.ranges >= lo) & (obs.ranges <= hi)
    flat = ok.ravel()
    if obs.n > 1 and flat.any():
        sel = np.flatnonzero(flat)
        d, _ = cKDTree(obs.positions).query(obs.hit_points.reshape(-1, 2)[sel],
                                            distance_upper_bound=body_radius * 1.01)
        flat = flat.copy()
        flat[sel] = d > body_radius * 1.01
    return UsableReadings((lo, hi), float(body_radius), flat.reshape(ok.shape))


def pooled_points(obs: Observation, members: np.ndarray, range_limits, body_radius: float) -> np.ndarray:
    """World-frame obstacle points ``(P, 2)`` sensed by ``members``.

    Keeps readings within the thresholds ``[d_thre-, d_thre+]`` (Eqs. 5.3,
    5.5), drops readings that coincide with an agent (Eq. 4.28: a neighbour
    eclipsing the ray) and stacks them over all agents (Eq. 4.29). When
    ``obs.usable`` holds :func:`usable_readings` for the same thresholds,
    the members' rows of it are used.
    """
    lo, hi = range_limits
    u = obs.usable
    if (
        isinstance(u, UsableReadings)
        and u.range_limits == (float(lo), float(hi))
        and u.body_radius == float(body_radius)
        and u.mask.shape == obs.ranges.shape
    ):
        ok = u.mask & np.asarray(members, dtype=bool)[:, None]
        return where_rows(ok.ravel(), obs.hit_points.reshape(-1, 2))
    ok = np.isfinite(obs.ranges) & (obs.ranges >= lo) & (obs.ranges <= hi)
    ok &= np.asarray(members, dtype=bool)[:, None]
    pts = where_rows(ok.ravel(), obs.hit_points.reshape(-1, 2))
    if len(pts) and obs.n > 1:
        d, _ = cKDTree(obs.positions).query(pts, distance_upper_bound=body_radius * 1.01)
        pts = where_rows(d > body_radius * 1.01, pts)
    return pts
