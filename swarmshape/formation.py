"""Formations ``ρ∘Δ`` and spanning-tree-assisted shape matching (Chapter 4.3).

A :class:`FormationGraph` holds a desired layout ``(N, 2)``, its adjacency
``Δ`` and desired distances ``ρ`` (Eqs. 4.2–4.3). When the layout no longer
fits the virtual region, :func:`shape_match` generates a bounded set of
spanning trees of ``Δ`` (Eq. 4.38 counts them; there are exponentially many),
embeds each tree with its edge lengths inside the region, scores its convex
hull against the region with the mismatch factor ``ζ`` (Eqs. 4.39–4.40,
shapely) and returns the best (Algorithm 1).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import breadth_first_order, minimum_spanning_tree

__all__ = [
    "FormationGraph",
    "BUILTIN_FORMATIONS",
    "builtin_layout",
    "make_formation",
    "check_formation_spec",
    "spanning_tree_count",
    "candidate_trees",
    "embed_in_ellipse",
    "mismatch_factor",
    "shape_match",
    "fits_region",
]

BUILTIN_FORMATIONS = ("triangular", "pentagon", "line", "lattice")


@dataclass
class FormationGraph:
    """Desired formation: layout, adjacency ``Δ`` and distances ``ρ``."""

    name: str
    layout: np.ndarray  # (N, 2) desired relative positions
    adjacency: np.ndarray  # (N, N) bool, symmetric, zero diagonal

    @property
    def n(self) -> int:
        return len(self.layout)

    @property
    def distances(self) -> np.ndarray:
        """``ρ∘Δ`` (Eq. 4.3): desired distance on edges, 0 elsewhere."""
        d = np.linalg.norm(self.layout[:, None] - self.layout[None], axis=-1)
        return np.where(self.adjacency, d, 0.0)

    def edges(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(i, j, ρ_ij)`` of the edges, ``i < j``."""
        i, j = np.nonzero(np.triu(self.adjacency, 1))
        rho = np.linalg.norm(self.layout[i] - self.layout[j], axis=1)
        return i, j, rho


def _hex_points(n: int, spacing: float) -> np.ndarray:
    k = int(np.ceil(np.sqrt(n))) + 2
    pts = np.array(
        [[(c + 0.5 * (r % 2)) * spacing, r * spacing * np.sqrt(3) / 2] for r in range(-k, k + 1) for c in range(-k, k + 1)]
    )
    centre = pts[np.argmin(np.linalg.norm(pts, axis=1))]
    pts = pts - centre
    order = np.lexsort((np.arctan2(pts[:, 1], pts[:, 0]), np.round(np.linalg.norm(pts, axis=1), 9)))
    return pts[order[:n]]


def builtin_layout(name: str, n: int, spacing: float) -> np.ndarray:
    """Layout ``(n, 2)`` of a built-in formation with nearest spacing ``spacing``."""
    if name == "line":
        return np.stack([np.arange(n) * spacing, np.zeros(n)], axis=1)
    if name == "lattice":
        return _hex_points(n, spacing)
    if name == "triangular":
        pts = []
        row = 0
        while len(pts) < n:
            for c in range(row + 1):
                if len(pts) < n:
                    pts.append([(c - row / 2) * spacing, -row * spacing * np.sqrt(3) / 2])
            row += 1
        return np.asarray(pts, dtype=float)
    if name == "pentagon":
        if n == 1:
            return np.zeros((1, 2))
        ring = n - 1
        radius = spacing / (2 * np.sin(np.pi / ring)) if ring > 1 else spacing
        radius = max(radius, spacing)
        ang = np.pi / 2 + 2 * np.pi * np.arange(ring) / ring
        return np.vstack([[0.0, 0.0], np.stack([radius * np.cos(ang), radius * np.sin(ang)], axis=1)])
    raise ValueError(f"unknown formation {name!r}")


def _adjacency_from_layout(layout: np.ndarray, name: str) -> np.ndarray:
    n = len(layout)
    d = np.linalg.norm(layout[:, None] - layout[None], axis=-1)
    if n < 2:
        return np.zeros((n, n), dtype=bool)
    if name == "pentagon":
        adj = np.zeros((n, n), dtype=bool)
        adj[0, 1:] = adj[1:, 0] = True
        ring = np.arange(1, n)
        adj[ring, np.roll(ring, -1)] = adj[np.roll(ring, -1), ring] = n > 2
    else:
        nearest = np.min(d + np.eye(n) * 1e18, axis=1)
        adj = d <= 1.05 * np.max(nearest)
    np.fill_diagonal(adj, False)
    # keep the graph connected: add the shortest edge between components
    from scipy.sparse.csgraph import connected_components

    while True:
        k, lab = connected_components(csr_matrix(adj), directed=False)
        if k <= 1:
            break
        dd = np.where(lab[:, None] != lab[None], d, np.inf)
        i, j = np.unravel_index(np.argmin(dd), dd.shape)
        adj[i, j] = adj[j, i] = True
    return adj


def _check_positions(spec, n: int | None) -> tuple[np.ndarray | None, list[str]]:
    """The formation's ``positions`` as an array (None when absent or bad) and their problems."""
    if "positions" not in spec:
        return None, []
    try:
        pos = np.asarray(spec["positions"], dtype=float)
    except (TypeError, ValueError):
        pos = None
    if pos is None or pos.ndim != 2 or pos.shape[1] != 2 or not np.all(np.isfinite(pos)):
        return None, [".positions: must be a list of [x, y] points"]
    if n is not None and len(pos) != n:
        return pos, [f".positions: has {len(pos)} points but the swarm has {n} agents"]
    if len(np.unique(pos, axis=0)) < len(pos):
        return pos, [".positions: two points coincide"]
    return pos, []


def _check_adjacency(spec, pos: np.ndarray | None, n: int | None) -> list[str]:
    """Problems of the formation's ``adjacency`` (a symmetric 0/1 matrix matching the positions)."""
    problems = []
    try:
        adj = np.asarray(spec["adjacency"], dtype=float)
    except (TypeError, ValueError):
        adj = None
    if adj is None or adj.ndim != 2 or adj.shape[0] != adj.shape[1]:
        problems.append(".adjacency: must be a square 0/1 matrix")
    else:
        if not np.all((adj == 0) | (adj == 1)) or not np.array_equal(adj, adj.T):
            problems.append(".adjacency: must be a symmetric 0/1 matrix")
        if pos is not None and len(adj) != len(pos):
            problems.append(f".adjacency: is {len(adj)}x{len(adj)} but positions has {len(pos)} points")
        if n is not None and len(adj) != n:
            problems.append(f".adjacency: is {len(adj)}x{len(adj)} but the swarm has {n} agents")
    if "positions" not in spec:
        problems.append(".adjacency: needs positions (the desired layout)")
    return problems


def check_formation_spec(spec, n: int | None = None) -> list[str]:
    """Problems (``: reason`` suffixed to ``formation``) with a formation spec."""
    if isinstance(spec, str):
        if spec not in BUILTIN_FORMATIONS:
            return [f": unknown formation {spec!r} (built-ins: {', '.join(BUILTIN_FORMATIONS)})"]
        return []
    if not isinstance(spec, Mapping):
        return [f": must be a built-in name or a mapping, got {type(spec).__name__}"]
    problems = []
    unknown = set(spec) - {"name", "spacing", "positions", "adjacency"}
    problems += [f".{k}: unknown key" for k in sorted(unknown)]
    if "name" in spec and "positions" in spec:
        problems.append(": give either name or positions, not both")
    if "name" in spec and spec["name"] not in BUILTIN_FORMATIONS:
        problems.append(f".name: unknown formation {spec['name']!r}")
    if "spacing" in spec:
        s = spec["spacing"]
        if isinstance(s, bool) or not isinstance(s, int | float) or not s > 0:
            problems.append(f".spacing: must be > 0, got {s!r}")
    pos, more = _check_positions(spec, n)
    problems += more
    if "adjacency" in spec:
        problems += _check_adjacency(spec, pos, n)
    return problems


def make_formation(spec, n: int, spacing: float) -> FormationGraph:
    """Build a formation from a built-in name or a ``{name | positions, spacing, adjacency}`` mapping."""
    if isinstance(spec, str):
        spec = {"name": spec}
    spacing = float(spec.get("spacing", spacing))
    if "positions" in spec:
        layout = np.asarray(spec["positions"], dtype=float)
        name = "custom"
    else:
        name = spec.get("name", "lattice")
        layout = builtin_layout(name, n, spacing)
    layout = layout - layout.mean(axis=0)
    if "adjacency" in spec:
        adj = np.asarray(spec["adjacency"], dtype=float) > 0.5
        np.fill_diagonal(adj, False)
    else:
        adj = _adjacency_from_layout(layout, name)
    return FormationGraph(name, layout, adj)


def spanning_tree_count(adjacency: np.ndarray) -> float:
    """Number of spanning trees by Kirchhoff's theorem (Eq. 4.38): ``Π λ_k / v``."""
    a = np.asarray(adjacency, dtype=float)
    v = len(a)
    if v <= 1:
        return 1.0
    lap = np.diag(a.sum(axis=1)) - a
    lam = np.sort(np.linalg.eigvalsh(lap))[1:]
    if lam[0] < 1e-9:
        return 0.0
    return float(np.exp(np.sum(np.log(lam)) - np.log(v)))


def _tree_from_weights(adj: np.ndarray, w: np.ndarray) -> np.ndarray:
    weights = np.where(adj, w + 1.0, 0.0)
    t = minimum_spanning_tree(csr_matrix(np.triu(weights, 1))).toarray() > 0
    return t | t.T


def candidate_trees(adjacency: np.ndarray, k: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Up to ``k`` distinct spanning trees of ``Δ`` (bounded: their number grows exponentially).

    Breadth-first trees from every root (the "cut-formation" expansion keeps
    a vertex's edges and cuts the cycles), then random-weight minimum spanning
    trees, deduplicated.
    """
    adj = np.asarray(adjacency, dtype=bool)
    n = len(adj)
    seen: set[bytes] = set()
    out: list[np.ndarray] = []

    def add(t: np.ndarray) -> None:
        key = np.packbits(np.triu(t, 1)).tobytes()
        if key not in seen and len(out) < k:
            seen.add(key)
            out.append(t)

    graph = csr_matrix(adj.astype(float))
    for root in range(n):
        order, pred = breadth_first_order(graph, root, directed=False, return_predecessors=True)
        t = np.zeros_like(adj)
        for v in order[1:]:
            t[v, pred[v]] = t[pred[v], v] = True
        add(t)
    tries = 0
    while len(out) < k and tries < 4 * k:
        add(_tree_from_weights(adj, rng.random(adj.shape)))
        tries += 1
    return out


def embed_in_ellipse(
    layout: np.ndarray, tree: np.ndarray, rho: np.ndarray, a: float, b: float, iters: int = 60
) -> np.ndarray:
    """Embed a tree with edge lengths ``ρ`` inside an axis-aligned ellipse ``(a, b)``.

    The tree is unfolded along its diameter (the longest path, laid on the
    major axis; side branches alternate above and below it), then edge-length
    projections (each tree edge back to ``ρ_ij``) alternate with projections
    of outlying vertices onto the ellipse. Returns ``(N, 2)`` positions
    centred on the origin.
    """
    from scipy.sparse.csgraph import shortest_path

    n = len(layout)
    if n == 1:
        return np.zeros((1, 2))
    w = np.where(tree, rho, 0.0)
    dist = shortest_path(csr_matrix(w), directed=False)
    u = int(np.argmax(dist[0]))
    v = int(np.argmax(dist[u]))
    along = 0.5 * (dist[u] - dist[v])  # coordinate along the diameter
    off = 0.5 * (dist[u] + dist[v] - dist[u, v])  # distance from the diameter path
    sign = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    x = np.stack([along, sign * off], axis=1)
    x -= x.mean(axis=0)
    i, j = np.nonzero(np.triu(tree, 1))
    target = rho[i, j]
    deg = np.maximum(np.bincount(np.r_[i, j], minlength=n), 1)[:, None]
    for _ in range(iters):
        d = x[i] - x[j]
        L = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
        corr = (0.5 * (L - target) / L)[:, None] * d
        delta = np.zeros_like(x)
        np.add.at(delta, i, -corr)
        np.add.at(delta, j, corr)
        x = x + delta / deg
        x -= x.mean(axis=0)
        q = np.sqrt((x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2)
        out = q > 1
        x[out] /= q[out, None]
    return x


def mismatch_factor(template, shape) -> float:
    """Mismatch factor ``ζ = Z / (Z + X)`` of Eqs. 4.39–4.40.

    ``X = |A ∩ B|`` and ``Z = |A ∪ B| / |A ∩ B|`` for the template ``A`` (the
    region) and the experimental shape ``B`` (a formation's hull). Eq. 4.39
    adds a dimensionless ratio to an area; we measure ``X`` in units of the
    template's area so ``ζ`` does not depend on the length unit. ``ζ = 1``
    when the shapes do not intersect; smaller is a better match.
    """
    inter = template.intersection(shape).area
    if inter <= 0:
        return 1.0
    Z = template.union(shape).area / inter
    X = inter / template.area
    return float(Z / (Z + X))


def fits_region(points: np.ndarray, a: float, b: float, margin: float = 0.0) -> bool:
    """Whether centred points fit inside the axis-aligned ellipse ``(a - margin, b - margin)``."""
    p = np.asarray(points, dtype=float) - np.mean(points, axis=0)
    if len(p) > 1:
        _, _, vt = np.linalg.svd(p, full_matrices=False)
        p = p @ vt.T
    aa, bb = max(a - margin, 1e-9), max(b - margin, 1e-9)
    return bool(np.all((p[:, 0] / aa) ** 2 + (p[:, 1] / bb) ** 2 <= 1.0 + 1e-9))


def shape_match(
    formation: FormationGraph, a: float, b: float, k: int, rng: np.random.Generator, margin: float = 0.0
):
    """Algorithm 1: the spanning tree whose embedded hull best matches the ellipse.

    Returns ``(best FormationGraph, info)`` where ``info`` has ``zeta`` (best
    mismatch factor), ``candidates`` (trees scored) and ``spanning_trees``
    (Eq. 4.38 count of the source graph).
    """
    import shapely
    from shapely.geometry import MultiPoint

    from .regions.ellipse import ellipse_polygon

    template = shapely.Polygon(ellipse_polygon((0.0, 0.0), a, b, 0.0, 64))
    rho = np.linalg.norm(formation.layout[:, None] - formation.layout[None], axis=-1)
    best = None
    trees = candidate_trees(formation.adjacency, k, rng)
    pad = max(margin, 1e-6)
    for t in trees:
        pos = embed_in_ellipse(formation.layout, t, rho, max(a - margin, 1e-6), max(b - margin, 1e-6))
        hull = MultiPoint([tuple(p) for p in pos]).convex_hull.buffer(pad)
        z = mismatch_factor(template, hull)
        if best is None or z < best[0] - 1e-12:
            best = (z, t, pos)
    z, t, pos = best
    graph = FormationGraph(f"{formation.name}-tree", pos, t)
    info = {"zeta": z, "candidates": len(trees), "spanning_trees": spanning_tree_count(formation.adjacency)}
    return graph, info
