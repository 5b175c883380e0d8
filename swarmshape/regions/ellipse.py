"""Elliptical virtual regions: pure functions over arrays (Chapter 4, Eqs. 4.26–4.37).

An ellipse is ``(center (2,), a, b, theta)`` with semi-axes ``a >= b`` and the
major axis at angle ``theta``. A circle is ``a == b``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..accel import have_numba, njit

__all__ = [
    "to_local",
    "normalized_radius",
    "ellipse_polygon",
    "outside_region",
    "two_means",
    "free_space_gap",
    "fit_to_gap",
    "region_clear",
    "initial_radius",
    "average_distance",
    "cohesion_distance",
    "candidate_shapes",
    "search_region_move",
    "ringed",
    "behind_side",
    "back_away",
    "centre_slide",
    "centre_step",
    "ROTATION_TRIALS",
    "LATERAL_TRIALS",
    "STEP_SCALES",
]

#: Rotations [rad] of the current shape tried when the target shape does not fit.
ROTATION_TRIALS = (0.25, -0.25, 0.5, -0.5)
#: Sideways offsets tried, in lateral steps, on the side the region last slid to first.
LATERAL_TRIALS = (0.0, 0.5, -0.5, 1.0, -1.0)
#: Fractions of the full step tried, the full step first; 0 is a purely sideways move.
STEP_SCALES = (1.0, 0.5, 0.0)


def to_local(points: np.ndarray, center, theta: float) -> np.ndarray:
    """Coordinates ``(P, 2)`` of points in the ellipse frame (major axis along x)."""
    c, s = np.cos(theta), np.sin(theta)
    d = np.asarray(points, dtype=float) - np.asarray(center, dtype=float)
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)


def normalized_radius(points: np.ndarray, center, a: float, b: float, theta: float) -> np.ndarray:
    """``sqrt((ξ/a)² + (η/b)²)`` of each point: < 1 inside, 1 on, > 1 outside the ellipse.

    Runs as one compiled pass when numba is installed
    (:func:`normalized_radius_loops`), with bit-identical results.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim == 2 and p.shape[1] == 2 and len(p) > 16 and have_numba():
        c0, c1 = (float(v) for v in np.asarray(center, dtype=float).reshape(2))
        return _radius_compiled(np.ascontiguousarray(p), c0, c1, float(np.cos(theta)), float(np.sin(theta)),
                                float(a), float(b))
    return normalized_radius_numpy(p, center, a, b, theta)


def normalized_radius_numpy(points: np.ndarray, center, a: float, b: float, theta: float) -> np.ndarray:
    """:func:`normalized_radius` as numpy expressions (the reference)."""
    loc = to_local(points, center, theta)
    return np.sqrt((loc[:, 0] / a) ** 2 + (loc[:, 1] / b) ** 2)


def normalized_radius_loops(p, c0, c1, c, s, a, b):
    """:func:`normalized_radius` over the rows of ``p`` (compiled with numba when installed)."""
    out = np.empty(p.shape[0])
    for k in range(p.shape[0]):
        d0 = p[k, 0] - c0
        d1 = p[k, 1] - c1
        u = (c * d0 + s * d1) / a
        v = (-s * d0 + c * d1) / b
        out[k] = np.sqrt(u * u + v * v)
    return out


_radius_compiled = njit(normalized_radius_loops)


def ellipse_polygon(center, a: float, b: float, theta: float, k: int = 64) -> np.ndarray:
    """``(k, 2)`` vertices of the ellipse boundary, counter-clockwise."""
    s = np.linspace(0, 2 * np.pi, k, endpoint=False)
    c, si = np.cos(theta), np.sin(theta)
    x, y = a * np.cos(s), b * np.sin(s)
    return np.asarray(center, float) + np.stack([c * x - si * y, si * x + c * y], axis=1)


def outside_region(points: np.ndarray, center, a: float, b: float, theta: float) -> np.ndarray:
    """Threshold rule of Eq. 4.26 for pooled points: keep points outside the region.

    Eq. 4.26 keeps readings ``d >= r_c - |x_i - O_c|``, i.e. hits beyond the
    region boundary as seen from the agent; for an ellipse the same test is
    the point's normalised radius ``>= 1``.
    """
    if len(points) == 0:
        return np.zeros(0, dtype=bool)
    return normalized_radius(points, center, a, b, theta) >= 1.0


def two_means(points: np.ndarray, split_dir: np.ndarray, iters: int = 20) -> np.ndarray:
    """Deterministic 2-means labels ``(P,)`` of obstacle points (Eq. 4.30, Fig. 4.5).

    Seeded by the sign of each point's coordinate along ``split_dir`` (the
    direction across the swarm's heading), so the two clusters start as the
    obstacles on either side of the path. Labels are 0/1; a cluster may end
    up empty when all points lie on one side.
    """
    p = np.asarray(points, dtype=float)
    if len(p) == 0:
        return np.zeros(0, dtype=np.int64)
    proj = (p - p.mean(axis=0)) @ split_dir
    labels = (proj > 0).astype(np.int64)
    if labels.min() == labels.max():
        return labels
    for _ in range(iters):
        c0 = p[labels == 0].mean(axis=0)
        c1 = p[labels == 1].mean(axis=0)
        new = (np.sum((p - c1) ** 2, axis=1) < np.sum((p - c0) ** 2, axis=1)).astype(np.int64)
        if new.min() == new.max() or np.array_equal(new, labels):
            break
        labels = new
    return labels


#: A gap is ahead only when the way through it runs within 60° of the heading (cosine): the mouth of
#: a side passage the swarm walks past has its two edges on either side of the heading too.
GAP_AHEAD_COS = 0.5


def free_space_gap(points: np.ndarray, center, heading: np.ndarray):
    """The free space between the two nearest obstacle clusters (Eq. 4.30).

    Parameters
    ----------
    points
        Pooled obstacle points ahead of the region ``(P, 2)``.
    center
        Region centre ``O_e``.
    heading
        Unit vector of the intended motion.

    Returns
    -------
    dict or None
        ``b_fs`` (gap width), ``r1``, ``r2`` (the closest points of the two
        clusters), ``mid`` (their midpoint), ``axis`` (unit passage direction,
        across the gap, pointing along ``heading``), ``theta1``, ``theta2``
        (bearings of ``r1``, ``r2`` from the centre); ``None`` when the points
        do not form two clusters on either side of the path, or when the way
        through the gap runs more than 60° off ``heading``
        (:data:`GAP_AHEAD_COS`).

    Notes
    -----
    The thesis measures ``b_fs`` between the two cluster *centres*; a long wall
    puts its centre far from the gap, so we measure between the two closest
    points of the clusters, which is the free space the swarm must pass.
    """
    p = np.asarray(points, dtype=float)
    if len(p) < 2:
        return None
    heading = np.asarray(heading, dtype=float)
    across = np.array([-heading[1], heading[0]])
    labels = two_means(p, across)
    if labels.min() == labels.max():
        return None
    p0, p1 = p[labels == 0], p[labels == 1]
    d, k = cKDTree(p1).query(p0)
    i = int(np.argmin(d))
    r1, r2 = p0[i], p1[k[i]]
    width = float(d[i])
    # the clusters must lie on either side of the path through the gap
    side1 = float((r1 - np.asarray(center)) @ across)
    side2 = float((r2 - np.asarray(center)) @ across)
    if side1 * side2 > 0 and min(abs(side1), abs(side2)) > 0.25 * width:
        return None
    gap = r2 - r1
    axis = np.array([-gap[1], gap[0]]) / max(width, 1e-12)
    if axis @ heading < 0:
        axis = -axis
    if axis @ heading < GAP_AHEAD_COS:
        return None  # a passage the swarm would cross sideways: beside its way, not ahead
    c = np.asarray(center, dtype=float)
    return {
        "b_fs": width,
        "r1": r1,
        "r2": r2,
        "mid": 0.5 * (r1 + r2),
        "axis": axis,
        "theta1": float(np.arctan2(*(r1 - c)[::-1])),
        "theta2": float(np.arctan2(*(r2 - c)[::-1])),
    }


def fit_to_gap(r_c: float, b_fs: float, clearance: float, b_min: float, area: float) -> tuple[float, float]:
    """Semi-axes ``(a, b)`` of the region that fits a gap (Eqs. 4.34–4.35).

    Eq. 4.34 compares the gap *width* ``b_fs`` with the radius; the region is
    ``2 b`` wide, so the semi-minor axis is ``min(r_c, b_fs / 2 - clearance)``
    (never below ``b_min``), and the area ``π a b`` is conserved (Eq. 4.35:
    ``a = r_c² / b`` when ``area = π r_c²``).
    """
    b = min(r_c, 0.5 * b_fs - clearance)
    b = max(b, b_min)
    a = area / (np.pi * b)
    return float(max(a, b)), float(min(a, b))


def region_clear(points: np.ndarray, center, a: float, b: float, theta: float, margin: float) -> bool:
    """True when no obstacle point lies inside the region grown by ``margin``."""
    if len(points) == 0:
        return True
    return bool(np.all(normalized_radius(points, center, a + margin, b + margin, theta) >= 1.0))


def initial_radius(n: int, r_s: float, packing: float) -> float:
    """Radius of the circle that holds ``n`` agents of repulsion radius ``r_s``.

    ``π r_c² = n π r_s² / packing``. With the default packing 0.68 this gives
    57.8 unit² for 50 agents with ``r_s = 0.5`` — the thesis measures 57.65.
    """
    return float(r_s * np.sqrt(n / packing))


def average_distance(points: np.ndarray, mid: np.ndarray) -> float:
    """``AD`` of Eq. 4.36: mean distance of the sensed points to the gap midpoint."""
    p = np.asarray(points, dtype=float)
    if len(p) == 0:
        return float("inf")
    return float(np.mean(np.linalg.norm(p - np.asarray(mid), axis=1)))


def cohesion_distance(a: float, b: float, n: int) -> float:
    """Eq. 4.45: the cohesion distance ``R_s = sqrt(a b / N)`` of a region holding ``n`` members (at least 1)."""
    return math.sqrt(a * b / max(1, n))


def candidate_shapes(target: tuple[float, float, float], current: tuple[float, float, float]) -> list[tuple]:
    """Shapes ``(a, b, theta)`` the region may take, in order of preference (Eqs. 4.32-4.35).

    The target shape, the current one, then the current one rotated by each
    of :data:`ROTATION_TRIALS`.
    """
    a, b, th = current
    return [target, current] + [(a, b, th + da) for da in ROTATION_TRIALS]


def ringed(points: np.ndarray, radius: float, k: int) -> np.ndarray:
    """``points`` ``(P, 2)`` and ``k`` points on the circle of ``radius`` round each: ``(P (k + 1), 2)``.

    A region kept clear of these keeps about ``radius`` from every point
    (the ring's chords come within ``radius cos(pi / k)``).
    """
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    ang = 2.0 * np.pi * np.arange(k) / k
    ring = radius * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return np.vstack([p, (p[:, None, :] + ring[None]).reshape(-1, 2)])


def behind_side(steer: np.ndarray, velocities: np.ndarray) -> float | None:
    """The side (+1: left of ``steer``) behind moving obstacles of ``velocities`` ``(P, 2)``, NaN rows unknown.

    Their mean velocity's component across ``steer`` points the way they go;
    the side behind them is the other one. None when no velocity is known
    or it runs along ``steer``.
    """
    v = np.asarray(velocities, dtype=float).reshape(-1, 2)
    v = v[np.isfinite(v[:, 0])]
    if len(v) == 0:
        return None
    across = float(-steer[1] * v[:, 0].mean() + steer[0] * v[:, 1].mean())
    if across == 0.0:
        return None
    return -1.0 if across > 0 else 1.0


def search_region_move(points: np.ndarray, center: np.ndarray, steer: np.ndarray, step: float,
                       lateral_step: float, shapes: list[tuple], side: float, margin: float):
    """The first candidate region clear of ``points`` (Eq. 4.32's motion, searched).

    Candidates move ``step * scale`` along ``steer`` (each of
    :data:`STEP_SCALES`) and ``lateral * lateral_step`` across it (each of
    :data:`LATERAL_TRIALS`, mirrored to the ``side`` the region last slid
    to), in each of ``shapes``. With no step to take nothing moves. If no
    moving candidate is clear, the region stays where it is in the first
    shape that fits there.

    Returns
    -------
    chosen
        ``(center, a, b, theta)`` or None when nothing fits.
    side
        The side to slide to next time (changed by a purely sideways move).
    """
    across = np.array([-steer[1], steer[0]])
    laterals = tuple(v * side if v else v for v in LATERAL_TRIALS)
    if have_numba():
        return _search_compiled_path(points, center, steer, step, lateral_step, shapes, side, margin, across,
                                     laterals)
    for scale in STEP_SCALES:
        for a_c, b_c, th_c in shapes:
            for lateral in laterals:
                if scale == 0.0 and lateral == 0.0:
                    continue
                cand = center + steer * step * scale + across * lateral * lateral_step
                if step > 0 and region_clear(points, cand, a_c, b_c, th_c, margin):
                    if scale == 0.0:
                        # blocked ahead: keep sliding along the obstacle on the same side
                        side = 1.0 if lateral > 0 else -1.0
                    return (cand, a_c, b_c, th_c), side
    for a_c, b_c, th_c in shapes:
        if region_clear(points, center, a_c, b_c, th_c, margin):
            return (center, a_c, b_c, th_c), side
    return None, side


def _search_compiled_path(points, center, steer, step, lateral_step, shapes, side, margin, across, laterals):
    """:func:`search_region_move` with every candidate tested in one compiled pass (:func:`first_clear_loops`).

    The candidates are built in the loop's order by the same arithmetic, so
    the region chosen is the one the loop chooses.
    """
    order = [(scale, k, lateral) for scale in STEP_SCALES for k in range(len(shapes)) for lateral in laterals
             if not (scale == 0.0 and lateral == 0.0)]
    # each shape's axes grown by the margin and its cos/sin as scalars, as normalized_radius computes them
    axes = np.array([(float(a) + margin, float(b) + margin) for a, b, _ in shapes]).reshape(-1, 2)
    cs = np.array([(float(np.cos(t)), float(np.sin(t))) for _, _, t in shapes]).reshape(-1, 2)
    pts = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 2))
    if step > 0:
        k = np.array([o[1] for o in order], dtype=np.int64)
        scale = np.array([o[0] for o in order])[:, None]
        lateral = np.array([o[2] for o in order])[:, None]
        cand = center + steer[None, :] * step * scale + across[None, :] * lateral * lateral_step
        first = _first_clear_compiled(pts, np.ascontiguousarray(cand), axes[k, 0], axes[k, 1], cs[k, 0], cs[k, 1])
        if first >= 0:
            sc, _, lat = order[first]
            if sc == 0.0:
                side = 1.0 if lat > 0 else -1.0
            a_c, b_c, th_c = shapes[order[first][1]]
            return (cand[first], a_c, b_c, th_c), side
    first = _first_clear_compiled(pts, np.repeat(np.asarray(center, dtype=float).reshape(1, 2), len(shapes), axis=0),
                                  axes[:, 0].copy(), axes[:, 1].copy(), cs[:, 0].copy(), cs[:, 1].copy())
    if first >= 0:
        a_c, b_c, th_c = shapes[first]
        return (center, a_c, b_c, th_c), side
    return None, side


def first_clear_loops(p, cand, a, b, cos, sin):
    """Index of the first candidate ellipse (centre ``cand[k]``, axes ``a[k], b[k]``) holding none of ``p``; −1 if none.

    A point is outside when its normalised radius (the arithmetic of
    :func:`normalized_radius_loops`) is at least 1; each candidate stops at
    its first point inside.
    """
    for k in range(cand.shape[0]):
        c0 = cand[k, 0]
        c1 = cand[k, 1]
        c = cos[k]
        s = sin[k]
        clear = True
        for q in range(p.shape[0]):
            d0 = p[q, 0] - c0
            d1 = p[q, 1] - c1
            u = (c * d0 + s * d1) / a[k]
            v = (-s * d0 + c * d1) / b[k]
            if not np.sqrt(u * u + v * v) >= 1.0:
                clear = False
                break
        if clear:
            return k
    return -1


_first_clear_compiled = njit(first_clear_loops)


def back_away(points: np.ndarray, center: np.ndarray, a: float, b: float, theta: float, margin: float,
              members_centroid: np.ndarray | None, step: float) -> np.ndarray:
    """Where a region that fits nowhere moves: away from the points intruding into it.

    The push is the sum of unit vectors from the intruding points to the
    centre. When the members are more than ``a`` away and the push points
    away from them, the region heads back to them instead: the members are
    in free space, and past an obstacle's sensed face the push would be into
    the obstacle. The move is ``max(step, b / 10)`` long.
    """
    loc = normalized_radius(points, center, a + margin, b + margin, theta)
    bad = points[loc < 1.0]
    push = np.sum((center - bad) / np.maximum(np.linalg.norm(center - bad, axis=1), 1e-9)[:, None], axis=0)
    if members_centroid is not None:
        home = members_centroid - center
        if float(np.linalg.norm(home)) > a and float(push @ home) < 0.0:
            push = home
    return center + push / max(float(np.linalg.norm(push)), 1e-9) * max(step, 0.1 * b)


#: Turns [rad] off the route's direction a routed region's centre step tries, in order, when the straight
#: step comes too close to a sensed point: it slides round the point (a small obstacle inside a large
#: swarm's region, a wall end), at most square across the route.
CENTRE_TURNS = (0.0, np.pi / 6, np.pi / 3, np.pi / 2)


def centre_slide(points: np.ndarray, center: np.ndarray, steer: np.ndarray, step: float, clearance: float,
                 side: float) -> tuple[np.ndarray | None, float]:
    """:func:`centre_step` along ``steer`` turned by each of :data:`CENTRE_TURNS`, the first that keeps ``clearance``.

    Each turn is tried toward ``side`` (+1: to the left of ``steer``) first,
    then the other way. Returns the new centre (None when every turn comes
    too close) and the side it slid to (``side`` when it went straight).
    """
    sx, sy = float(steer[0]), float(steer[1])
    for turn in CENTRE_TURNS:
        for sign in ((side,) if turn == 0.0 else (side, -side)):
            c, s = np.cos(sign * turn), np.sin(sign * turn)
            cand = centre_step(points, center, np.array([sx * c - sy * s, sx * s + sy * c]), step, clearance)
            if cand is not None:
                return cand, (side if turn == 0.0 else sign)
    return None, side


def centre_step(points: np.ndarray, center: np.ndarray, steer: np.ndarray, step: float,
                clearance: float) -> np.ndarray | None:
    """The centre moved ``step`` along ``steer`` if it keeps ``clearance`` off every point, else None.

    The move of a routed region that no candidate of
    :func:`search_region_move` fits (docs/interpretation.md, "Navigating the
    unknown"): the region may overlap the sensed obstacles while its centre
    travels the route's free space. No step (``step <= 0``) is no move.
    """
    if step <= 0.0:
        return None
    cand = np.asarray(center, dtype=float) + np.asarray(steer, dtype=float) * step
    if len(points) and float(np.min(np.linalg.norm(np.asarray(points) - cand, axis=1))) < clearance:
        return None
    return cand
