"""The auction assignment: within its tolerance of the exact minimum; the exact method below its size or without numba."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from swarmshape import accel
from swarmshape.regions import assignment as A
from swarmshape.regions.packing import assign_circles

needs_numba = pytest.mark.skipif(not accel.have_numba(), reason="the fast extra (numba) is not installed")


def _lattice(n: int, rng) -> np.ndarray:
    """``n`` points of a square lattice of 0.5 m nearest the origin, jittered by 5 cm."""
    k = int(np.ceil(np.sqrt(n))) + 2
    g = np.stack(np.meshgrid(np.arange(-k, k), np.arange(-k, k)), -1).reshape(-1, 2) * 0.5
    g = g[np.argsort(np.linalg.norm(g, axis=1), kind="stable")[:n]]
    return g + rng.normal(0.0, 0.05, g.shape)


def _distances(p, q) -> np.ndarray:
    return np.linalg.norm(p[:, None, :] - q[None, :, :], axis=-1)


def _exact_total(cost) -> float:
    r, c = linear_sum_assignment(cost)
    return float(cost[r, c].sum())


@needs_numba
@pytest.mark.parametrize("shape", [(40, 40), (25, 40), (1, 6), (7, 7), (1, 1), (3, 1)])
def test_auction_is_within_its_tolerance_of_the_minimum_on_random_costs(shape):
    rng = np.random.default_rng(shape[0])
    cost = rng.uniform(0.0, 10.0, shape)
    if shape[0] > shape[1]:
        with pytest.raises(ValueError, match="more rows"):
            A.auction_assignment(cost, 1e-6)
        return
    got = A.auction_assignment(cost, 1e-6)
    assert got.shape == (shape[0],) and len(np.unique(got)) == shape[0] and got.min() >= 0
    assert cost[np.arange(shape[0]), got].sum() <= _exact_total(cost) + 1e-6


@needs_numba
@pytest.mark.parametrize("shift", [(2.0, 0.3), (0.3, 0.1), (5.0, 0.0)])
def test_auction_on_a_lattice_moved_a_few_spacings(shift):
    """The re-pack's case: agents on a jittered lattice, circles on a wider one moved up to ten spacings."""
    rng = np.random.default_rng(7)
    x = _lattice(300, rng)
    c = _lattice(280, rng) * 1.05 + np.asarray(shift)
    cost = _distances(c, x)
    got = A.auction_assignment(cost, A.ASSIGNMENT_TOLERANCE)  # each circle an agent
    assert len(np.unique(got)) == len(c)
    assert cost[np.arange(len(c)), got].sum() <= _exact_total(cost) + A.ASSIGNMENT_TOLERANCE


def test_assign_points_is_exact_below_the_auction_size_or_without_numba():
    rng = np.random.default_rng(5)
    a, b = rng.uniform(0, 10, (300, 2)), rng.uniform(0, 10, (290, 2))
    r0, c0 = linear_sum_assignment(_distances(a[:30], b[:20]))
    r, c = A.assign_points(a[:30], b[:20])
    assert np.array_equal(r, r0) and np.array_equal(c, c0)
    r0, c0 = linear_sum_assignment(_distances(a, b))
    r, c = A.assign_points(a, b, kernel="numpy")
    assert np.array_equal(r, r0) and np.array_equal(c, c0)


@needs_numba
def test_assign_points_takes_either_side_larger(monkeypatch):
    rng = np.random.default_rng(5)
    a, b = rng.uniform(0, 10, (30, 2)), rng.uniform(0, 10, (20, 2))
    monkeypatch.setattr(A, "AUCTION_MIN", 10)  # the auction's way, more rows than columns
    r, c = A.assign_points(a, b)
    assert np.all(np.diff(r) > 0) and len(np.unique(c)) == 20 and len(r) == 20
    assert _distances(a, b)[r, c].sum() <= _exact_total(_distances(a, b)) + A.ASSIGNMENT_TOLERANCE
    r, c = A.assign_points(b, a)
    assert np.array_equal(r, np.arange(20)) and len(np.unique(c)) == 20


def test_auction_rejects_bad_input():
    with pytest.raises(ValueError, match="finite"):
        A.auction_assignment(np.array([[np.inf, 1.0], [1.0, 2.0]]), 1e-3)
    with pytest.raises(ValueError, match="tolerance"):
        A.auction_assignment(np.ones((2, 2)), 0.0)
    assert A.auction_assignment(np.zeros((0, 3)), 1e-3).shape == (0,)


def test_a_large_swarm_gets_distinct_circles_nearly_as_short_as_the_exact_ones():
    rng = np.random.default_rng(11)
    x = _lattice(A.AUCTION_MIN + 40, rng)
    c = _lattice(A.AUCTION_MIN + 20, rng) + np.array([3.0, 1.0])
    a = assign_circles(x, c)
    assert (a < 0).sum() == 20 and len(np.unique(a[a >= 0])) == len(c)
    ok = a >= 0
    assert _distances(x, c)[ok, a[ok]].sum() <= _exact_total(_distances(x, c)) + A.ASSIGNMENT_TOLERANCE
