"""Pure geometry over arrays: segments, point–segment distance, ray casting.

Segments are ``(S, 2, 2)`` float arrays ``[[ax, ay], [bx, by]]``; points are
``(N, 2)``. All functions are vectorised over their leading axes.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "polygon_segments",
    "circle_polygon",
    "point_segment_distance",
    "ray_segment_distance",
    "swept_contact_fraction",
]


def circle_polygon(center, radius: float, sides: int = 32) -> np.ndarray:
    """Vertices ``(sides, 2)`` of a regular polygon circumscribing a circle.

    The polygon circumscribes the circle (its edges are tangent to it), so an
    agent kept off the polygon is kept off the circle too.
    """
    ang = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    rr = radius / np.cos(np.pi / sides)
    c = np.asarray(center, dtype=float)
    return c + rr * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def polygon_segments(vertices: np.ndarray) -> np.ndarray:
    """Closed ring of vertices ``(V, 2)`` → its edges ``(V, 2, 2)``."""
    v = np.asarray(vertices, dtype=float)
    if len(v) > 1 and v[0, 0] == v[-1, 0] and v[0, 1] == v[-1, 1]:
        v = v[:-1]
    return np.stack([v, np.roll(v, -1, axis=0)], axis=1)


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def point_segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points to segments, broadcast over leading axes.

    Parameters
    ----------
    points, a, b
        Arrays ``(..., 2)`` that broadcast together: the points and the
        segment end points.

    Returns
    -------
    numpy.ndarray
        Euclidean distances ``(...)``.
    """
    ab = b - a
    ap = points - a
    denom = np.einsum("...k,...k->...", ab, ab)
    t = np.einsum("...k,...k->...", ap, ab) / np.where(denom > 0, denom, 1.0)
    t = np.clip(t, 0.0, 1.0)
    closest = a + t[..., None] * ab
    d = points - closest
    return np.sqrt(np.einsum("...k,...k->...", d, d))


def ray_segment_distance(origins, directions, a, b) -> np.ndarray:
    """Distance along rays to segments (``inf`` where a ray misses).

    ``origins`` and ``directions`` (unit vectors) and the segment end points
    ``a``, ``b`` are ``(..., 2)`` arrays that broadcast together. Solves
    ``p + t d = a + s (b - a)`` with ``t >= 0`` and ``0 <= s <= 1``; parallel
    rays count as misses.
    """
    ex, ey = b[..., 0] - a[..., 0], b[..., 1] - a[..., 1]
    dx, dy = directions[..., 0], directions[..., 1]
    wx, wy = a[..., 0] - origins[..., 0], a[..., 1] - origins[..., 1]
    den = _cross(dx, dy, ex, ey)
    ok = np.abs(den) > 1e-12
    safe = np.where(ok, den, 1.0)
    t = _cross(wx, wy, ex, ey) / safe
    s = _cross(wx, wy, dx, dy) / safe
    hit = ok & (t >= 0.0) & (s >= -1e-12) & (s <= 1.0 + 1e-12)
    return np.where(hit, t, np.inf)


def swept_contact_fraction(p, delta, a, b, radius: float) -> np.ndarray:
    """Earliest fraction ``s in [0, 1]`` of a move at which a disc touches a segment.

    A disc of ``radius`` centred at ``p`` moves by ``delta``; the function
    returns the smallest ``s`` with ``dist(p + s * delta, [a, b]) == radius``,
    or ``inf`` if it never comes that close during the move. Pairs that already
    overlap at ``s = 0`` return ``0`` when the move ends nearer the segment or
    across its line beside it, else ``inf``, so bodies can always back out of
    contact (sliding round an end point included).

    All inputs broadcast as ``(..., 2)`` arrays.
    """
    p = np.asarray(p, float)
    delta = np.asarray(delta, float)
    r2 = radius * radius
    best = np.full(np.broadcast_shapes(p.shape, delta.shape, a.shape, b.shape)[:-1], np.inf)

    # interior of the segment: |n . (p + s delta - a)| = radius with the foot inside
    e = b - a
    le = np.sqrt(np.einsum("...k,...k->...", e, e))
    le_safe = np.where(le > 0, le, 1.0)
    n = np.stack([-e[..., 1], e[..., 0]], axis=-1) / le_safe[..., None]
    h0 = np.einsum("...k,...k->...", p - a, n)
    hd = np.einsum("...k,...k->...", delta, n)
    moving_in = np.abs(hd) > 1e-15
    sgn = np.sign(h0)
    s_line = np.where(moving_in, (sgn * radius - h0) / np.where(moving_in, hd, 1.0), np.inf)
    valid = moving_in & (np.abs(h0) >= radius) & (s_line >= 0) & (s_line <= 1) & (le > 0)
    foot = p + np.where(valid, s_line, 0.0)[..., None] * delta - a
    u = np.einsum("...k,...k->...", foot, e) / np.where(le > 0, le * le, 1.0)
    valid &= (u >= 0) & (u <= 1)
    best = np.where(valid, np.minimum(best, s_line), best)

    # end points: |p + s delta - c|^2 = r^2
    dd = np.einsum("...k,...k->...", delta, delta)
    for c in (a, b):
        w = p - c
        bq = 2.0 * np.einsum("...k,...k->...", w, delta)
        cq = np.einsum("...k,...k->...", w, w) - r2
        disc = bq * bq - 4.0 * dd * cq
        okq = (dd > 1e-30) & (disc >= 0) & (cq >= 0)
        sq = (-bq - np.sqrt(np.where(okq, disc, 0.0))) / np.where(okq, 2.0 * dd, 1.0)
        okq &= (sq >= 0) & (sq <= 1)
        best = np.where(okq, np.minimum(best, sq), best)

    # already overlapping: block the move if it ends nearer the segment or
    # across its line beside it; a body may slide round an end point or along
    # the face (a move that first nears an end point and then leaves it, in
    # one step, backs out), so one overlap never glues two bodies together
    d0 = point_segment_distance(p, a, b)
    inside = d0 < radius
    if np.any(inside):
        p1 = p + delta
        h1 = h0 + hd
        u1 = np.einsum("...k,...k->...", p1 - a, e) / np.where(le > 0, le * le, 1.0)
        across = (sgn * h1 < 0) & (u1 >= 0) & (u1 <= 1)
        further_in = (point_segment_distance(p1, a, b) < d0) | across
        best = np.where(inside & further_in, 0.0, np.where(inside, np.inf, best))
    return best
