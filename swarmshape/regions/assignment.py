"""Minimum-distance assignment of agents to goals for large swarms: Bertsekas's auction.

:func:`assign_points` is what ``polygon``'s re-pack calls (Eq. 5.10's
circles): the exact Hungarian method (``scipy.optimize.linear_sum_assignment``
on the distance matrix) for small problems, and from :data:`AUCTION_MIN`
points on, where numba is installed, :func:`auction_assignment`, whose
total distance is within :data:`ASSIGNMENT_TOLERANCE` of the minimum.
Distances between a packed swarm and a lattice moved a few spacings away
are nearly tied in every assignment that moves the agents in parallel, and
the exact method's augmenting paths grow long on them: 0.12–0.34 s a call
at 1,000 agents (docs/performance.md, "The re-pack's assignment").

The auction bids one row at a time (Gauss-Seidel), each bid seeing the
prices the last one left: a compiled loop. Bidding all unassigned rows at
once (Jacobi rounds, which numpy can express) was tried and took several
times longer on these problems, so without numba the exact method runs at
every size.

Eq. 6.13's group slots keep the exact method: they are assigned once per
split, not at every re-pack.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist

from ..accel import backend, njit

__all__ = ["assign_points", "auction_assignment", "auction_phase_loops", "AUCTION_MIN", "ASSIGNMENT_TOLERANCE"]

#: Points from which :func:`assign_points` runs the auction: below, the exact method takes at most about
#: 11 ms (docs/performance.md, "The re-pack's assignment"), and every recorded table of the thesis's swarm
#: sizes keeps its exact assignments.
AUCTION_MIN = 256
#: Largest excess of the auction's total distance over the minimum [length units, the whole swarm's]: a
#: millimetre, far below the packing's spacing of ``2 r^s`` and the goal tolerance of any controller.
ASSIGNMENT_TOLERANCE = 1e-3
#: ε-scaling: each phase divides ε by this factor (Bertsekas suggests 4–10).
EPS_FACTOR = 5.0


def assign_points(a: np.ndarray, b: np.ndarray, kernel: str = "auto") -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a minimum-total-distance assignment between points ``a`` ``(R, 2)`` and ``b`` ``(C, 2)``.

    As ``linear_sum_assignment`` on their distance matrix: rows ascending,
    every point of the smaller set assigned. From :data:`AUCTION_MIN`
    points on both sides, with the ``numba`` kernel
    (:func:`~swarmshape.accel.backend`), the assignment is the auction's
    (total within :data:`ASSIGNMENT_TOLERANCE` of the minimum); otherwise
    the exact one.
    """
    a = np.asarray(a, dtype=float).reshape(-1, 2)
    b = np.asarray(b, dtype=float).reshape(-1, 2)
    cost = cdist(a, b)  # the (R, C) distances with no (R, C, 2) difference array: 0.8 GB less at 10,000 points
    if min(len(a), len(b)) < AUCTION_MIN or backend(kernel) != "numba":
        return linear_sum_assignment(cost)
    if len(a) > len(b):
        cols = auction_assignment(cost.T, ASSIGNMENT_TOLERANCE)  # a point of a for each of b
        order = np.argsort(cols, kind="stable")
        return cols[order], order
    return np.arange(len(a)), auction_assignment(cost, ASSIGNMENT_TOLERANCE)


def auction_assignment(cost: np.ndarray, tolerance: float) -> np.ndarray:
    """Column of each row of ``cost`` ``(R, C)``, ``R <= C``: distinct, total within ``tolerance`` of the minimum.

    Bertsekas's auction with ε-scaling on the benefits ``-cost``: each
    unassigned row bids for its best column by the gap to its second best
    plus ε. Every phase ends with all rows assigned in ε-complementary
    slackness, which bounds the total's excess over the minimum by
    ``C·ε``; the last phase's ε is ``tolerance / C``. With fewer rows than
    columns, ``C - R`` rows of zero cost are added (they take the columns
    left over), so the problem the auction solves is square. It ends on
    every finite problem: each bid raises a price by at least ε. Needs
    numba (:func:`auction_phase_loops` compiled).

    Parameters
    ----------
    cost
        Finite costs [length units].
    tolerance
        Largest excess of the total over the minimum (> 0).
    """
    c = np.asarray(cost, dtype=float)
    r, m = c.shape
    if r > m:
        raise ValueError(f"cost: more rows ({r}) than columns ({m}); transpose it")
    if not np.isfinite(c).all():
        raise ValueError("cost: must be finite")
    if not tolerance > 0:
        raise ValueError(f"tolerance: must be > 0, got {tolerance!r}")
    if r == 0 or m == 1:
        return np.zeros(r, dtype=np.int64)
    square = np.zeros((m, m))
    square[:r] = c
    eps_final = float(tolerance) / m
    price = np.zeros(m)
    for eps in _phases(max(float(c.max() - c.min()) / EPS_FACTOR, eps_final), eps_final, EPS_FACTOR):
        assigned = _auction_phase_compiled(square, price, float(eps))
    return assigned[:r]


def _phases(eps0: float, eps_final: float, factor: float):
    """The ε of each phase: ``eps0`` divided by ``factor`` until ``eps_final``, which is the last."""
    eps = eps0
    while True:
        yield eps
        if eps <= eps_final:
            return
        eps = max(eps / factor, eps_final)


def auction_phase_loops(cost, price, eps):
    """One phase of the auction on a square ``cost`` (every row assigned at ``eps``); updates ``price``.

    Gauss-Seidel bidding: the unassigned rows wait in a queue (in index
    order, then in the order they are outbid); the first bids for its best
    column (the first maximum of ``-cost - price``) that column's price
    plus the gap to its second best value plus ``eps``, takes it, and the
    column's previous owner joins the queue's end.
    """
    m = cost.shape[0]
    owner = np.full(m, -1, dtype=np.int64)
    assigned = np.full(m, -1, dtype=np.int64)
    queue = np.arange(m)
    head = 0
    waiting = m
    while waiting > 0:
        i = queue[head]
        head = (head + 1) % m
        waiting -= 1
        best = -math.inf
        second = -math.inf
        jb = 0
        for j in range(m):
            v = -cost[i, j] - price[j]
            if v > best:
                second = best
                best = v
                jb = j
            elif v > second:
                second = v
        price[jb] += (best - second) + eps
        o = owner[jb]
        if o >= 0:
            assigned[o] = -1
            queue[(head + waiting) % m] = o
            waiting += 1
        owner[jb] = i
        assigned[i] = jb
    return assigned


_auction_phase_compiled = njit(auction_phase_loops)
