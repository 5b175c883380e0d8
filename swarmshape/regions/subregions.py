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

__all__ = [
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
]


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
    cost = np.linalg.norm(x[:, None, :] - c[slots][None, :, :], axis=-1)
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
