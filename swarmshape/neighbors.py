"""Neighbour search with a cutoff: KD-tree pairs, O(N log N).

Pair terms of the local controllers decay exponentially; they are evaluated
only for pairs closer than a cutoff where the term has fallen to ~1e-3 of its
peak, found with :class:`scipy.spatial.cKDTree`.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .accel import backend, forced_kernel, have_numba, njit, njit_parallel, prange
from .arrays import rowdot, rows, where_rows

__all__ = ["NeighborList", "decay_pair_sum", "neighbor_pairs", "pair_sum", "scatter_add"]


def neighbor_pairs(positions: np.ndarray, cutoff: float, mask: np.ndarray | None = None):
    """Unordered pairs ``(i, j)``, ``i < j``, with ``|x_i - x_j| <= cutoff``.

    Parameters
    ----------
    positions
        ``(N, 2)`` agent positions.
    cutoff
        Pair distance limit.
    mask
        Optional ``(N,)`` bool; only agents with ``mask`` take part.

    Returns
    -------
    i, j : numpy.ndarray
        Integer arrays of equal length, indices into ``positions``.
    """
    positions = np.asarray(positions, dtype=float)
    idx = None if mask is None else np.flatnonzero(mask)
    if (len(positions) if idx is None else len(idx)) < 2:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    tree = cKDTree(positions if idx is None else positions[idx], balanced_tree=False, compact_nodes=False)
    pairs = tree.query_pairs(cutoff, output_type="ndarray")
    if len(pairs) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    if idx is None:
        return pairs[:, 0].astype(np.int64), pairs[:, 1].astype(np.int64)
    return idx[pairs[:, 0]], idx[pairs[:, 1]]


class NeighborList:
    """Verlet neighbour list: KD-tree pairs within ``cutoff + skin``, reused between steps.

    The list is rebuilt only when some agent has moved more than ``skin / 2``
    since it was built (or the mask changed), so it always holds every pair
    within ``cutoff``; :meth:`pairs` filters it to the exact cutoff.

    Parameters
    ----------
    cutoff
        Pair distance limit.
    skin
        Extra margin of the stored list; default 20 % of the cutoff.
    kernel
        ``auto | numpy | numba`` (:func:`swarmshape.accel.backend`): the
        filter to the exact cutoff as numpy gathers or one compiled pass
        (:func:`filter_pairs`); both return the same pairs, in the same order,
        with bit-identical differences.
    """

    @property
    def backend(self) -> str:
        """The kernel in use: ``numpy`` or ``numba``."""
        return self.kernel_

    @property
    def rebuilds(self) -> int:
        """How many times the list was rebuilt (a KD-tree each)."""
        return self.rebuilds_

    def force_kernel(self, kernel: str) -> None:
        """Use ``kernel`` whether or not numba is installed (:func:`~swarmshape.accel.forced_kernel`)."""
        self.kernel_ = forced_kernel(kernel)

    def __init__(self, cutoff: float, skin: float | None = None, kernel: str = "auto"):
        self.cutoff = float(cutoff)
        self.skin = float(0.2 * cutoff if skin is None else skin)
        self.kernel_ = backend(kernel)
        self._ref: np.ndarray | None = None
        self._mask: np.ndarray | None = None
        self._i = self._j = np.zeros(0, dtype=np.int64)
        self.rebuilds_ = 0
        self._ends_key: tuple[int, int] | None = None
        self._ends: tuple[np.ndarray, np.ndarray] | None = None

    def ends_by_agent(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The stored pairs' ends grouped by agent, for ``n`` agents: ``(start, ends)`` (:func:`pair_ends_by_agent`).

        Computed once per rebuild of the list; call :meth:`candidates` first
        so that the list is current.
        """
        key = (self.rebuilds_, int(n))
        if self._ends_key != key:
            self._ends = pair_ends_by_agent(n, self._i, self._j)
            self._ends_key = key
        return self._ends

    def pairs(self, positions: np.ndarray, mask: np.ndarray | None = None):
        """Pairs ``(i, j, diff, d2)`` with ``|x_i - x_j| <= cutoff``; ``diff = x_i - x_j``."""
        x = np.asarray(positions, dtype=float)
        i, j = self.candidates(x, mask)
        if self.kernel_ == "numba":
            if len(i) >= PAIRS_PARALLEL_MIN and have_numba():
                return _kept_blocks.parallel(x, i, j, self.cutoff * self.cutoff, _NO_SCALE, False)
            return _filter_compiled(x, i, j, self.cutoff * self.cutoff)
        return filter_pairs(x, i, j, self.cutoff * self.cutoff)

    def candidates(self, positions: np.ndarray, mask: np.ndarray | None = None):
        """The stored pairs ``(i, j)`` within ``cutoff + skin``, rebuilt first if stale.

        A superset of the pairs within ``cutoff``, for callers that filter
        them themselves (:func:`decay_pair_sum`).
        """
        x = np.asarray(positions, dtype=float)
        stale = (
            self._ref is None
            or self._ref.shape != x.shape
            or (mask is None) != (self._mask is None)
            or (mask is not None and not np.array_equal(mask, self._mask))
        )
        if not stale:
            if self.kernel_ == "numba":
                moved2 = _moved_compiled(x, self._ref)
            else:
                d = x - self._ref
                moved2 = float(np.max(rowdot(d, d), initial=0.0))
            stale = moved2 > (0.5 * self.skin) ** 2
        if stale:
            self._i, self._j = neighbor_pairs(x, self.cutoff + self.skin, mask)
            self._ref = x.copy()
            self._mask = None if mask is None else np.asarray(mask).copy()
            self.rebuilds_ += 1
        return self._i, self._j


def pair_ends_by_agent(n: int, i: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both ends of the pairs ``(i, j)`` grouped by agent: ``(start (n + 1,), ends (2P,))``.

    Agent ``a``'s entries are ``ends[start[a]:start[a + 1]]``: ``k < P`` is
    pair ``k`` seen from its ``i`` end, ``k >= P`` pair ``k - P`` seen from
    its ``j`` end; first the pairs where ``a`` is ``i``, then those where it
    is ``j``, each in list order (a stable counting sort of ``[i, j]``).
    That is the order ``np.bincount`` adds the pairs' terms to ``a`` in, so
    a sum gathered per agent over its ends is bit-identical to the
    pair-ordered one.
    """
    i = np.ascontiguousarray(i, dtype=np.int64)
    j = np.ascontiguousarray(j, dtype=np.int64)
    if have_numba():
        return _ends_compiled(int(n), i, j)
    me = np.concatenate([i, j])
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(me, minlength=n), out=start[1:])
    return start, np.argsort(me, kind="stable").astype(np.int64)


def pair_ends_by_agent_loops(n, i, j):
    """:func:`pair_ends_by_agent` as a counting sort (compiled with numba when installed)."""
    p = len(i)
    start = np.zeros(n + 1, dtype=np.int64)
    for k in range(p):
        start[i[k] + 1] += 1
        start[j[k] + 1] += 1
    for a in range(n):
        start[a + 1] += start[a]
    fill = start[:n].copy()
    ends = np.empty(2 * p, dtype=np.int64)
    for k in range(p):
        ends[fill[i[k]]] = k
        fill[i[k]] += 1
    for k in range(p):
        ends[fill[j[k]]] = p + k
        fill[j[k]] += 1
    return start, ends


_ends_compiled = njit(pair_ends_by_agent_loops)


def filter_pairs(x: np.ndarray, i: np.ndarray, j: np.ndarray, cutoff2: float):
    """The candidate pairs ``(i, j)`` with ``|x_i - x_j|² <= cutoff2``: ``(i, j, diff, d2)``, numpy version."""
    diff = rows(x, i)
    diff -= rows(x, j)
    d2 = rowdot(diff, diff)
    keep = d2 <= cutoff2
    return i[keep], j[keep], where_rows(keep, diff), d2[keep]


def filter_pairs_loops(x, i, j, cutoff2):
    """:func:`filter_pairs` as one pass over the candidates (compiled with numba when installed)."""
    n = len(i)
    oi = np.empty(n, dtype=np.int64)
    oj = np.empty(n, dtype=np.int64)
    od = np.empty((n, 2))
    o2 = np.empty(n)
    k = 0
    for p in range(n):
        a = i[p]
        b = j[p]
        dx = x[a, 0] - x[b, 0]
        dy = x[a, 1] - x[b, 1]
        d2 = dx * dx + dy * dy
        if d2 <= cutoff2:
            oi[k] = a
            oj[k] = b
            od[k, 0] = dx
            od[k, 1] = dy
            o2[k] = d2
            k += 1
    return oi[:k], oj[:k], od[:k], o2[:k]


_filter_compiled = njit(filter_pairs_loops)

#: Pairs per block of the parallel filters: fixed, so that the blocks (and the output's order) do not depend on
#: the thread count.
PAIR_BLOCK = 8192
#: Candidate pairs from which the filters run threaded in blocks. The blocked kernel's two passes cost about
#: 1.6 times the one-pass loop on one thread; on this project's 2-core machine the two threads beat the one-pass
#: loop only from about 1.5·10⁵ pairs (1.2× at 2·10⁵, 1.3× at 6·10⁵; slower at 2·10⁴).
PAIRS_PARALLEL_MIN = 150_000


def kept_pairs_blocks(x, i, j, cutoff2, scale, exponent):
    """The pairs within ``sqrt(cutoff2)`` over blocks of :data:`PAIR_BLOCK` pairs, each block its own iteration.

    Returns ``(i, j, diff, last)``: ``last`` is ``d2`` (:func:`filter_pairs_loops`)
    or, with ``exponent``, ``-d / R_ij`` with ``R_ij = (scale_i + scale_j) / 2``
    (:func:`decay_exponents_loops`). A first pass finds each block's kept
    pairs, a prefix sum places the blocks, and a second pass writes them:
    the same pairs in the same order and the same numbers as the one-pass
    loops, for any thread count.
    """
    n = len(i)
    nb = (n + PAIR_BLOCK - 1) // PAIR_BLOCK
    d2 = np.empty(n)
    kept = np.zeros(nb + 1, dtype=np.int64)
    for blk in prange(nb):
        c = 0
        for p in range(blk * PAIR_BLOCK, min(n, (blk + 1) * PAIR_BLOCK)):
            dx = x[i[p], 0] - x[j[p], 0]
            dy = x[i[p], 1] - x[j[p], 1]
            d2[p] = dx * dx + dy * dy
            c += 1 if d2[p] <= cutoff2 else 0
        kept[blk + 1] = c
    for blk in range(nb):
        kept[blk + 1] += kept[blk]
    m = kept[nb]
    oi = np.empty(m, dtype=np.int64)
    oj = np.empty(m, dtype=np.int64)
    od = np.empty((m, 2))
    last = np.empty(m)
    for blk in prange(nb):
        k = kept[blk]
        for p in range(blk * PAIR_BLOCK, min(n, (blk + 1) * PAIR_BLOCK)):
            if d2[p] <= cutoff2:
                a = i[p]
                b = j[p]
                oi[k] = a
                oj[k] = b
                od[k, 0] = x[a, 0] - x[b, 0]
                od[k, 1] = x[a, 1] - x[b, 1]
                last[k] = -np.sqrt(d2[p]) / (0.5 * (scale[a] + scale[b])) if exponent else d2[p]
                k += 1
    return oi, oj, od, last


_kept_blocks = njit_parallel(kept_pairs_blocks)
#: The ``scale`` of :func:`kept_pairs_blocks` when only distances are asked for.
_NO_SCALE = np.zeros(0)


def max_moved2_loops(x, ref):
    """Largest squared displacement ``max |x_k - ref_k|²`` (0 for no rows), one pass."""
    m = 0.0
    for k in range(x.shape[0]):
        dx = x[k, 0] - ref[k, 0]
        dy = x[k, 1] - ref[k, 1]
        d2 = dx * dx + dy * dy
        if d2 > m:
            m = d2
    return m


_moved_compiled = njit(max_moved2_loops)


def decay_pair_sum(
    x: np.ndarray, neighbors: NeighborList, scale: np.ndarray, gain: float, mask: np.ndarray | None = None
) -> np.ndarray:
    """Cohesion of Eq. 4.41 summed over the pairs within the list's cutoff: ``(N, 2)``.

    Agent ``i`` gets ``Σ_j gain · exp(-|x_i - x_j| / R_ij) (x_i - x_j)`` with
    ``R_ij = (scale_i + scale_j) / 2`` (each agent's cohesion distance
    ``R_s``, Eq. 4.45, in m).

    With ``neighbors.backend == "numba"`` the cutoff filter and the sums run
    as compiled loops around numpy's ``exp``; the result is bit-identical to
    the numpy expression (:func:`filter_pairs` then :func:`pair_sum`).
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    i, j = neighbors.candidates(x, mask)
    c2 = neighbors.cutoff * neighbors.cutoff
    scale = np.asarray(scale, dtype=float)
    if neighbors.backend == "numba":
        if len(i) >= PAIRS_PARALLEL_MIN and have_numba():
            i, j, diff, s = _kept_blocks.parallel(x, i, j, c2, scale, True)
        else:
            i, j, diff, s = _decay_compiled(x, i, j, c2, scale)
        np.exp(s, out=s)  # the kept pairs' own array: no temporaries
        s *= gain
        return _sum_compiled(n, i, j, s, diff)
    i, j, diff, d2 = filter_pairs(x, i, j, c2)
    rp = 0.5 * (scale[i] + scale[j])
    return pair_sum(n, i, j, (gain * np.exp(-np.sqrt(d2) / rp))[:, None] * diff)


def decay_exponents_loops(x, i, j, cutoff2, scale):
    """The kept pairs of :func:`decay_pair_sum` with their exponents ``-d / R_ij``: ``(i, j, diff, s)``.

    :func:`filter_pairs_loops` fused with the exponent (one pass over the
    candidates instead of a filter and a second pass over the kept pairs;
    the cohesion sum runs every step).
    """
    n = len(i)
    oi = np.empty(n, dtype=np.int64)
    oj = np.empty(n, dtype=np.int64)
    od = np.empty((n, 2))
    os = np.empty(n)
    k = 0
    for p in range(n):
        a = i[p]
        b = j[p]
        dx = x[a, 0] - x[b, 0]
        dy = x[a, 1] - x[b, 1]
        d2 = dx * dx + dy * dy
        # written unconditionally, kept by advancing k (no branch to mispredict)
        oi[k] = a
        oj[k] = b
        od[k, 0] = dx
        od[k, 1] = dy
        os[k] = -np.sqrt(d2) / (0.5 * (scale[a] + scale[b]))
        k += 1 if d2 <= cutoff2 else 0
    return oi[:k], oj[:k], od[:k], os[:k]


def weighted_pair_sum_loops(n, i, j, w, diff):
    """``pair_sum(n, i, j, w[:, None] * diff)`` as one pass, summing in the same order as ``bincount``."""
    plus = np.zeros((n, 2))
    minus = np.zeros((n, 2))
    for p in range(len(i)):
        vx = w[p] * diff[p, 0]
        vy = w[p] * diff[p, 1]
        plus[i[p], 0] += vx
        plus[i[p], 1] += vy
        minus[j[p], 0] += vx
        minus[j[p], 1] += vy
    return plus - minus


_decay_compiled = njit(decay_exponents_loops)
_sum_compiled = njit(weighted_pair_sum_loops)


def pair_sum(n: int, i: np.ndarray, j: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Antisymmetric accumulation: agent ``i`` gets ``+vec``, agent ``j`` gets ``-vec``.

    ``vec`` is ``(P, 2)``; returns ``(n, 2)``.
    """
    out = np.empty((n, 2))
    out[:, 0] = np.bincount(i, weights=vec[:, 0], minlength=n)
    out[:, 0] -= np.bincount(j, weights=vec[:, 0], minlength=n)
    out[:, 1] = np.bincount(i, weights=vec[:, 1], minlength=n)
    out[:, 1] -= np.bincount(j, weights=vec[:, 1], minlength=n)
    return out


def scatter_add(n: int, idx: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Sum rows of ``vec`` ``(P, 2)`` into ``(n, 2)`` bins given by ``idx``."""
    out = np.empty((n, 2))
    out[:, 0] = np.bincount(idx, weights=vec[:, 0], minlength=n)
    out[:, 1] = np.bincount(idx, weights=vec[:, 1], minlength=n)
    return out
