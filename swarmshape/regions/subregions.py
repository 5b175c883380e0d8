"""Sub-regions for splitting and merging a swarm (Chapter 6, Eqs. 6.6–6.24): pure functions.

These are the building blocks of the ``split_merge`` strategy: openings of the
free-space profile, sub-ellipses in proportion to them, integer member counts,
a capacity-constrained choice of members, leaders, and the merge of
overlapping regions with the area theorem.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.signal import find_peaks
from scipy.spatial.distance import cdist

__all__ = [
    "depth_profile",
    "find_lanes",
    "lane_geometry",
    "find_openings",
    "opening_geometry",
    "subregion_areas",
    "subregion_axes",
    "allocate_counts",
    "assign_groups",
    "promote_leaders",
    "merge_axes",
    "area_theorem_holds",
    "regions_intersect",
    "segment_clear",
    "is_wedged",
    "assign_free_target",
]


def depth_profile(points: np.ndarray, center, heading, half_width: float, depth: float, bins: int):
    """Free depth ahead against lateral offset (Fig. 6.4): ``(offsets (bins,), depth (bins,))``.

    The pooled points are expressed in the frame of the region centre with
    ``heading`` as the forward axis; each of ``bins`` lateral strips over
    ``[-half_width, half_width]`` reads the forward distance of its nearest
    point ahead, or ``depth`` where none is seen (free as far as the swarm can
    tell). Peaks of this curve are the tracks ahead; its minima the obstacle
    fronts around them (Eq. 6.6).
    """
    h = np.asarray(heading, dtype=float)
    h = h / max(float(np.linalg.norm(h)), 1e-12)
    lat = np.array([-h[1], h[0]])
    edges = np.linspace(-half_width, half_width, bins + 1)
    offsets = 0.5 * (edges[:-1] + edges[1:])
    prof = np.full(bins, float(depth))
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(p):
        rel = p - np.asarray(center, dtype=float)
        f, s = rel @ h, rel @ lat
        ok = (f > 0) & (f < depth) & (np.abs(s) < half_width)
        idx = np.minimum(((s[ok] + half_width) / (2 * half_width) * bins).astype(np.int64), bins - 1)
        np.minimum.at(prof, idx, f[ok])
    return offsets, prof


def find_lanes(profile: np.ndarray, prominence: float, tolerance: float = 0.0) -> list[tuple[int, int, int]]:
    """Tracks of a depth profile: ``(left_min, peak, right_min)`` bin indices.

    Like :func:`find_openings` on a profile that is not circular: the ends are
    closed (padded with zero depth, so a track running to the window's edge
    is found). Each minimum (Eq. 6.6) is the strip nearest the peak within
    ``tolerance`` of the lowest depth between the peak and its neighbouring
    peak, among the strips at least half the prominence below the peak; where
    there is none the track runs to the window's edge and the minimum is
    ``-1`` or ``len(profile)``.
    """
    p = np.concatenate([[0.0], np.asarray(profile, dtype=float), [0.0]])
    peaks, _ = find_peaks(p, prominence=prominence)
    end = len(p) - 1

    def nearest_min(lo: int, hi: int, pk: int, last: bool) -> int:
        k = np.arange(max(lo, 1), min(hi, end - 1) + 1)  # the real strips between the peaks
        k = k[p[k] <= p[pk] - 0.5 * prominence]
        if len(k) == 0:  # free up to the window's edge
            return lo if not last else hi
        k = k[p[k] <= p[k].min() + tolerance]
        return int(k.max() if not last else k.min())

    out = []
    for j, pk in enumerate(peaks):
        lo = peaks[j - 1] if j > 0 else 0
        hi = peaks[j + 1] if j + 1 < len(peaks) else end
        left = nearest_min(lo, pk, pk, last=False)
        right = nearest_min(pk, hi, pk, last=True)
        out.append((left - 1, int(pk) - 1, right - 1))
    return out


def lane_geometry(center, heading, offsets: np.ndarray, profile: np.ndarray, lane, half_width: float):
    """Points ``l1``, ``l2`` bounding a track, its width ``b_fs`` (Eq. 6.7), centre (Eq. 6.10) and far point.

    A minimum beyond the window (index ``-1`` or ``len``) lies on the window's
    edge at the depth of the track's other minimum (the track is at least that
    wide there); the far point is the peak's strip at its free depth.
    """
    c = np.asarray(center, dtype=float)
    h = np.asarray(heading, dtype=float)
    h = h / max(float(np.linalg.norm(h)), 1e-12)
    lat = np.array([-h[1], h[0]])
    n = len(profile)

    inside = [k for k in (lane[0], lane[2]) if 0 <= k < n]
    edge_depth = float(min(profile[k] for k in inside)) if inside else 0.0

    def point(k: int) -> np.ndarray:
        if k < 0:
            return c - half_width * lat + edge_depth * h
        if k >= n:
            return c + half_width * lat + edge_depth * h
        return c + offsets[k] * lat + profile[k] * h

    l1, l2 = point(lane[0]), point(lane[2])
    far = c + offsets[lane[1]] * lat + profile[lane[1]] * h
    return l1, l2, float(np.linalg.norm(l1 - l2)), 0.5 * (l1 + l2), far


def find_openings(profile: np.ndarray, prominence: float, min_width: int = 1) -> list[tuple[int, int, int]]:
    """Openings of a circular free-space profile: ``(left_min, peak, right_min)`` bin indices.

    Peaks are found with ``scipy.signal.find_peaks`` (with ``prominence``) on
    the profile wrapped around once, so an opening across bearing 0 is found
    whole; the local minima around each peak (Eq. 6.6: zero slope, positive
    curvature) are the lowest bins between it and its neighbouring peaks.
    """
    p = np.asarray(profile, dtype=float)
    n = len(p)
    if n < 3 or np.ptp(p) <= 0:
        return []
    ext = np.concatenate([p, p, p])
    peaks, _ = find_peaks(ext, prominence=prominence, width=min_width)
    peaks = peaks[(peaks >= n) & (peaks < 2 * n)]
    if len(peaks) == 0:
        return []
    out = []
    for k, pk in enumerate(peaks):
        prev_pk = peaks[k - 1] - (n if k == 0 else 0)
        next_pk = peaks[(k + 1) % len(peaks)] + (n if k == len(peaks) - 1 else 0)
        if len(peaks) == 1:
            prev_pk, next_pk = pk - n, pk + n
        left = prev_pk + 1 + int(np.argmin(ext[prev_pk + 1 : pk])) if pk - prev_pk > 1 else pk
        right = pk + int(np.argmin(ext[pk : next_pk]))
        out.append((int(left % n), int(pk % n), int(right % n)))
    return out


def opening_geometry(center, profile: np.ndarray, opening: tuple[int, int, int]):
    """Points ``l1``, ``l2`` of an opening's minima, its width ``b_fs`` (Eq. 6.7) and centre (Eq. 6.10)."""
    n = len(profile)
    c = np.asarray(center, dtype=float)

    def point(k: int) -> np.ndarray:
        ang = (k + 0.5) * 2 * np.pi / n
        return c + profile[k] * np.array([np.cos(ang), np.sin(ang)])

    l1, l2 = point(opening[0]), point(opening[2])
    return l1, l2, float(np.linalg.norm(l1 - l2)), 0.5 * (l1 + l2)


def subregion_areas(widths, total_area: float) -> np.ndarray:
    """``A_e^i = b_fs^i / Σ b_fs · A_e`` (Eq. 6.8)."""
    w = np.asarray(widths, dtype=float)
    return total_area * w / w.sum()


def subregion_axes(areas, widths, clearance: float, b_min: float) -> tuple[np.ndarray, np.ndarray]:
    """Semi-axes ``(a, b)`` of each sub-ellipse (Eq. 6.9).

    Eq. 6.9 sets the minor axis to the opening ``b_fs``; as in Eq. 4.34 the
    region is ``2b`` wide, so ``b = max(b_min, b_fs / 2 − clearance)`` and
    ``a = A / (π b)`` (never below ``b``).
    """
    b = np.maximum(np.asarray(widths, dtype=float) / 2 - clearance, b_min)
    a = np.maximum(np.asarray(areas, dtype=float) / (np.pi * b), b)
    return a, b


def allocate_counts(weights, n: int) -> np.ndarray:
    """Integer member counts in proportion to ``weights`` summing to ``n`` (Eqs. 6.11–6.12).

    Largest-remainder rounding of ``w_i / Σ w · n``; ties go to the larger
    weight, then the lower index, so the result is deterministic.
    """
    w = np.asarray(weights, dtype=float)
    quota = w / w.sum() * n
    counts = np.floor(quota).astype(np.int64)
    rest = n - int(counts.sum())
    order = np.lexsort((np.arange(len(w)), -w, -(quota - counts)))
    counts[order[:rest]] += 1
    return counts


def assign_groups(positions: np.ndarray, centres: np.ndarray, counts) -> np.ndarray:
    """Group of each agent ``(N,)``: a capacity-constrained assignment to the centres (Eq. 6.13).

    Eq. 6.13 picks for each group the agents nearest its centre, which can give
    one agent to two groups. Here each group's centre is repeated
    ``counts[j]`` times and agents are matched to the slots by minimum total
    distance, so every agent joins exactly one group and group ``j`` gets
    exactly ``counts[j]`` members.
    """
    x = np.asarray(positions, dtype=float)
    c = np.asarray(centres, dtype=float)
    counts = np.asarray(counts, dtype=np.int64)
    slots = np.repeat(np.arange(len(c)), counts)
    cost = cdist(x, c)[:, slots]
    rows, cols = linear_sum_assignment(cost)
    group = np.full(len(x), -1, dtype=np.int64)
    group[rows] = slots[cols]
    return group


def promote_leaders(positions: np.ndarray, group: np.ndarray, centres: np.ndarray, eligible=None) -> np.ndarray:
    """Leader of each group: its eligible member nearest the group's centre (Eq. 6.14); -1 if none."""
    x = np.asarray(positions, dtype=float)
    ok = np.ones(len(x), dtype=bool) if eligible is None else np.asarray(eligible, dtype=bool)
    leaders = np.full(len(centres), -1, dtype=np.int64)
    for j, c in enumerate(np.asarray(centres, dtype=float)):  # loops over groups, not agents
        members = np.flatnonzero((group == j) & ok)
        if len(members):
            leaders[j] = members[np.argmin(np.linalg.norm(x[members] - c, axis=1))]
    return leaders


def merge_axes(areas, minors) -> tuple[float, float]:
    """Semi-axes ``(a, b)`` of the merged region: ``b = max bⁱ``, ``a = ΣAⁱ / (π b)`` (Eqs. 6.15–6.18)."""
    b = float(np.max(minors))
    a = float(np.sum(areas) / (np.pi * b))
    return max(a, b), b


def area_theorem_holds(area: float, r_s: float, counts) -> bool:
    """Theorem of Eqs. 6.19–6.24: ``A ≥ π r_s² Σ Qⁱ`` for the merged region."""
    return bool(area >= np.pi * r_s * r_s * float(np.sum(counts)) * (1 - 1e-12))


def regions_intersect(regions) -> np.ndarray:
    """``(R, R)`` bool matrix: which virtual regions' ellipses intersect (shapely)."""
    import shapely

    from .ellipse import ellipse_polygon

    geoms = [shapely.Polygon(ellipse_polygon(r.center, r.a, r.b, r.theta, 64)) for r in regions]
    k = len(geoms)
    out = np.zeros((k, k), dtype=bool)
    for i in range(k):
        for j in range(i + 1, k):
            out[i, j] = out[j, i] = geoms[i].intersects(geoms[j])
    return out


def segment_clear(a, b, points: np.ndarray, clearance: float) -> bool:
    """Whether the segment ``a``-``b`` keeps more than ``clearance`` from every point ``(P, 2)``."""
    from ..world.geometry import point_segment_distance

    if len(points) == 0:
        return True
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    d = point_segment_distance(points, a[None], b[None])
    return bool(np.all(d > clearance))


def is_wedged(widths: np.ndarray, lane_target: np.ndarray, own: int, region_width: float,
              joined: np.ndarray) -> bool:
    """Whether a group bound for target ``own`` is wedged before its one track (Chapter 6 reading).

    Wedged: exactly one track leads to ``own``, that track is narrower than
    ``region_width`` (the region's ``2 (r_c + clearance)``), and free space
    joins the region to every other track (``joined`` ``(tracks,)`` bool;
    the own track's entry is ignored). The caller checks the stall itself.
    """
    mine = np.flatnonzero(np.asarray(lane_target) == own)
    if len(mine) != 1 or len(widths) < 2:
        return False
    k = int(mine[0])
    others = [j for j in range(len(widths)) if j != k]
    return bool(widths[k] < region_width and all(joined[j] for j in others))


def assign_free_target(cos: np.ndarray, own: int, claimed: set[int], tolerance: float) -> np.ndarray | None:
    """Targets per track when a bound group splits: a free target goes to the track most nearly toward it.

    ``cos`` ``(tracks, targets)`` holds the cosines between each kept
    track's direction and each target's. The unclaimed target (not ``own``,
    nobody bound for it) most nearly ahead of some track goes to that track,
    if the track points at it within ``tolerance`` in cosine of ``own``.
    Returns per-track target indices, or None (every child keeps ``own``).
    """
    free = [t for t in range(cos.shape[1]) if t not in claimed and t != own]
    if not free:
        return None
    t_free = max(free, key=lambda t: float(cos[:, t].max()))
    k_free = int(np.argmax(cos[:, t_free]))
    if cos[k_free, t_free] <= cos[k_free, own] - tolerance:
        return None
    retarget = np.full(len(cos), own)
    retarget[k_free] = t_free
    return retarget


def route_classes(pair_clear: np.ndarray) -> np.ndarray:
    """Labels ``(K,)`` of targets whose routes pass the same side of every known obstacle.

    ``pair_clear[i, j]`` says whether the straight segment between the
    waypoints of targets ``i`` and ``j`` (each seen from the region's centre)
    keeps clear of the known obstacles: then nothing known lies between the
    two routes' first legs and they count as one way (the same homotopy
    class locally). Labels are the connected components of that relation,
    numbered in order of their first target.
    """
    from scipy.sparse.csgraph import connected_components

    clear = np.asarray(pair_clear, dtype=bool)
    _, labels = connected_components(clear | clear.T, directed=False)
    # renumber in order of first appearance so the labels do not depend on scipy's numbering
    _, first = np.unique(labels, return_index=True)
    order = np.argsort(np.argsort(first))
    return order[labels]

