"""Packing N equal circles in a polygon and assigning them to agents (Chapter 5, Eqs. 5.9–5.10).

* :func:`lattice_packing` — two-dimensional lattice packing with translation
  (Sec. 5.4.3): hexagonal and square lattices with spacing ``2 r`` searched over
  offset and orientation; a circle is kept iff its centre lies in the polygon
  eroded by ``r`` (the Minkowski difference of Eq. 5.9, shapely's negative buffer).
* :func:`trim_and_pack` — the trimming-and-packing fallback: circles pushed
  from the middle toward the boundary (candidates sorted by their distance to
  the eroded boundary, taken greedily when ``2 r`` from every circle taken)
  fill narrow polygons the lattice cannot; the better of the two is returned,
  so it never packs fewer than the lattice.
* :func:`assign_circles` — a distinct circle per agent by minimum total
  distance (:func:`~swarmshape.regions.assignment.assign_points`: exact
  for small swarms, the auction's within a millimetre of the minimum for large).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .assignment import assign_points

__all__ = ["lattice_points", "lattice_packing", "trim_and_pack", "pack_circles", "assign_circles"]


def lattice_points(bounds, spacing: float, kind: str, angle: float, offset) -> np.ndarray:
    """Lattice points covering ``bounds = (xmin, ymin, xmax, ymax)``."""
    xmin, ymin, xmax, ymax = bounds
    c = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    half = 0.5 * np.hypot(xmax - xmin, ymax - ymin) + 2 * spacing
    if kind == "hex":
        u, v = np.array([spacing, 0.0]), np.array([spacing / 2, spacing * np.sqrt(3) / 2])
    elif kind == "square":
        u, v = np.array([spacing, 0.0]), np.array([0.0, spacing])
    else:
        raise ValueError(f"unknown lattice {kind!r}")
    k = int(np.ceil(half / (spacing * (np.sqrt(3) / 2 if kind == "hex" else 1.0)))) + 1
    i, j = np.meshgrid(np.arange(-k, k + 1), np.arange(-k, k + 1))
    pts = i.reshape(-1, 1) * u + j.reshape(-1, 1) * v + np.asarray(offset, float) * spacing
    ca, sa = np.cos(angle), np.sin(angle)
    pts = pts @ np.array([[ca, sa], [-sa, ca]]) + c
    keep = (np.abs(pts[:, 0] - c[0]) <= half) & (np.abs(pts[:, 1] - c[1]) <= half)
    return pts[keep]


def _inside(geom, pts: np.ndarray) -> np.ndarray:
    import shapely

    if len(pts) == 0 or geom.is_empty:
        return np.zeros(len(pts), dtype=bool)
    shapely.prepare(geom)
    return shapely.contains_xy(geom, pts[:, 0], pts[:, 1])


def _fits(polygon, pts: np.ndarray, r: float) -> np.ndarray:
    """Exact Eq. 5.9 test: the centre is inside and at least ``r`` from the boundary.

    shapely's negative buffer approximates the eroded arcs by chords, which can
    let a circle poke out by a few per cent of ``r``; this check cannot.
    """
    import shapely

    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    inside = _inside(polygon, pts)
    d = shapely.distance(polygon.boundary, shapely.points(pts))
    return inside & (d >= r * (1 - 1e-9))


def lattice_packing(polygon, r: float, kinds=("hex", "square"), angles: int = 6, offsets: int = 3) -> np.ndarray:
    """Centres ``(M, 2)`` of the best translated/rotated lattice packing of circles of radius ``r``.

    The search covers ``angles`` orientations over the lattice's symmetry and an
    ``offsets × offsets`` grid of translations per lattice; the configuration
    with the most circles wins (ties: the most compact about the polygon's centroid).
    """
    eroded = polygon.buffer(-r)  # Minkowski difference Φ ⊖ disc (Eq. 5.9)
    if eroded.is_empty:
        return np.zeros((0, 2))
    spacing = 2.0 * r * (1 + 1e-9)
    centroid = np.array(polygon.centroid.coords[0])
    best, best_key = np.zeros((0, 2)), (-1, 0.0)
    for kind in kinds:
        sym = np.pi / 3 if kind == "hex" else np.pi / 2
        for a in np.arange(angles) * sym / angles:
            for ox in np.arange(offsets) / offsets:
                for oy in np.arange(offsets) / offsets:
                    pts = lattice_points(polygon.bounds, spacing, kind, a, (ox, oy))
                    pts = pts[_inside(eroded, pts)]
                    key = (len(pts), -float(np.mean(np.linalg.norm(pts - centroid, axis=1))) if len(pts) else 0.0)
                    if key > best_key:
                        best, best_key = pts, key
    return best[_fits(polygon, best, r)]


def _greedy_fill(cand: np.ndarray, r: float, fixed: np.ndarray, n: int | None) -> np.ndarray:
    """Take candidates in order when ``2 r`` from every fixed and taken circle."""
    blocked = np.zeros(len(cand), dtype=bool)
    tree = cKDTree(cand)
    if len(fixed):
        for near in tree.query_ball_point(fixed, 2 * r * (1 - 1e-9)):
            blocked[near] = True
    taken = np.zeros(len(cand), dtype=bool)
    count = len(fixed)
    for k in range(len(cand)):  # loops over candidate points at plan time, not over agents per step
        if blocked[k]:
            continue
        if n is not None and count >= n:
            break
        taken[k] = True
        count += 1
        blocked[tree.query_ball_point(cand[k], 2 * r * (1 - 1e-9))] = True
    return np.vstack([fixed.reshape(-1, 2), cand[taken]])


def trim_and_pack(polygon, r: float, n: int | None = None, resolution: float = 0.25) -> np.ndarray:
    """The trimming-and-packing method of Sec. 5.4.3 (Fig. 5.7b).

    Circles are pushed from the middle toward the boundary — lattices
    anchored on the eroded boundary (:func:`_anchored_lattice`) — and the
    unpackable spaces are filled: candidates on a fine grid (``resolution ·
    r``) inside the eroded polygon, taken boundary-first (by their distance to
    the eroded boundary) when ``2 r`` from every circle so far. Three fills
    are compared — around the translated lattice, around the anchored lattice,
    and from scratch — and the one with the most circles is returned, so it
    never packs fewer than the lattice. Stops at ``n`` circles when given.
    """
    import shapely

    eroded = polygon.buffer(-r)
    if eroded.is_empty:
        return np.zeros((0, 2))
    xmin, ymin, xmax, ymax = eroded.bounds
    h = resolution * r
    gx, gy = np.meshgrid(np.arange(xmin, xmax + h, h), np.arange(ymin, ymax + h, h))
    cand = np.stack([gx.ravel(), gy.ravel()], axis=1)
    cand = cand[_inside(eroded, cand)]
    cand = cand[_fits(polygon, cand, r)]
    lattice = lattice_packing(polygon, r)
    if len(cand) == 0:
        return lattice
    depth = shapely.distance(eroded.boundary, shapely.points(cand))
    order = np.lexsort((cand[:, 1], cand[:, 0], np.round(depth / h).astype(np.int64)))
    cand = cand[order]
    anchored = _anchored_lattice(polygon, eroded, r)
    fills = [
        _greedy_fill(cand, r, base if n is None else base[:n], n) for base in (lattice, anchored)
    ]
    fills.append(_greedy_fill(cand, r, np.zeros((0, 2)), n))
    return max(fills, key=len)


def _anchored_lattice(polygon, eroded, r: float, anchors: int = 24, angles: int = 6) -> np.ndarray:
    """Lattices translated so a lattice point sits on the eroded boundary ("pushed to the boundary").

    In a narrow polygon the rows that fit are those touching its sides; a
    lattice anchored at each of ``anchors`` points of the eroded boundary,
    in ``angles`` orientations, finds them where a coarse translation grid
    misses the narrow window.
    """
    ring = np.asarray(eroded.exterior.coords if eroded.geom_type == "Polygon"
                      else max(eroded.geoms, key=lambda g: g.area).exterior.coords)[:-1]
    if len(ring) == 0:
        return np.zeros((0, 2))
    idx = np.unique(np.linspace(0, len(ring) - 1, min(anchors, len(ring))).round().astype(int))
    spacing = 2.0 * r * (1 + 1e-9)
    best = np.zeros((0, 2))
    grown = eroded.buffer(1e-6 * r)  # anchors sit on the boundary: include it
    for kind in ("hex", "square"):
        sym = np.pi / 3 if kind == "hex" else np.pi / 2
        for a in np.arange(angles) * sym / angles:
            base = lattice_points(polygon.bounds, spacing, kind, a, (0.0, 0.0))
            for anchor in ring[idx]:
                near = base[np.argmin(np.sum((base - anchor) ** 2, axis=1))]
                pts = base + (anchor - near)
                pts = pts[_inside(grown, pts)]
                pts = pts[_fits(polygon, pts, r)]
                if len(pts) > len(best):
                    best = pts
    return best


def pack_circles(polygon, r: float, n: int, trim_from: float = 0.0) -> tuple[np.ndarray, str]:
    """``n`` (or as many as fit) circle centres and the method used (``lattice`` | ``trimming``).

    Lattice packing first; when it holds fewer than ``n`` circles (but at least
    ``trim_from · n``), trimming and packing, keeping whichever packs more.
    With more than ``n`` circles the ``n`` nearest the polygon's centroid are kept.
    """
    pts = lattice_packing(polygon, r)
    method = "lattice"
    if trim_from * n <= len(pts) < n:
        alt = trim_and_pack(polygon, r, n)
        if len(alt) > len(pts):
            pts, method = alt, "trimming"
    if len(pts) > n:
        c = np.array(polygon.centroid.coords[0])
        pts = pts[np.argsort(np.linalg.norm(pts - c, axis=1), kind="stable")[:n]]
    return pts, method


def assign_circles(positions: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Index ``(N,)`` of the circle given to each agent, minimum total distance (Eq. 5.10 read as
    an assignment: "without blocking the path of another agent").

    With fewer circles than agents the unassigned agents get ``-1``.
    """
    x = np.asarray(positions, dtype=float)
    c = np.asarray(centres, dtype=float)
    out = np.full(len(x), -1, dtype=np.int64)
    if len(c) == 0 or len(x) == 0:
        return out
    rows, cols = assign_points(x, c)
    out[rows] = cols
    return out
