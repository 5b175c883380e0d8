"""The re-pack's assignment (Eq. 5.10): the exact method against the auction, side by side.

Usage::

    python benchmarks/bench_assignment.py                    # 128-2,000 agents, 3 rounds
    python benchmarks/bench_assignment.py --agents 1000 --rounds 5

Each case is a packed swarm (a 0.5 m lattice, 5 cm of jitter) and the
circles of the next region: a lattice 5 % wider, 3 % fewer, moved by a
shift of a few spacings, as a ``polygon`` re-pack meets them. For each:
milliseconds of ``scipy.optimize.linear_sum_assignment`` and of
:func:`~swarmshape.regions.assignment.auction_assignment` (at the planners'
tolerance, numba) on the same distance matrix, timed alternately round by
round, and the auction's excess total distance over the exact minimum [m].
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.optimize import linear_sum_assignment

from swarmshape.accel import have_numba
from swarmshape.regions.assignment import ASSIGNMENT_TOLERANCE, auction_assignment

SHIFTS = ((0.3, 0.1), (2.0, 0.3), (5.0, 0.0))


def lattice(n: int, rng) -> np.ndarray:
    """``n`` points of a 0.5 m square lattice nearest the origin, jittered by 5 cm."""
    k = int(np.ceil(np.sqrt(n))) + 2
    g = np.stack(np.meshgrid(np.arange(-k, k), np.arange(-k, k)), -1).reshape(-1, 2) * 0.5
    g = g[np.argsort(np.linalg.norm(g, axis=1), kind="stable")[:n]]
    return g + rng.normal(0.0, 0.05, g.shape)


def case(n: int, shift, rounds: int) -> dict:
    rng = np.random.default_rng(n)
    x = lattice(n, rng)
    c = lattice(int(0.97 * n), rng) * 1.05 + np.asarray(shift)
    cost = np.linalg.norm(x[:, None, :] - c[None, :, :], axis=-1)
    exact, auction = [], []
    for _ in range(rounds):
        t0 = time.perf_counter()
        r, k = linear_sum_assignment(cost)
        exact.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        a = auction_assignment(cost.T, ASSIGNMENT_TOLERANCE)  # a distinct agent for each circle
        auction.append(time.perf_counter() - t0)
    excess = float(cost[a, np.arange(len(c))].sum() - cost[r, k].sum())
    return {"agents": n, "circles": len(c), "shift": shift, "exact_ms": [1e3 * t for t in exact],
            "auction_ms": [1e3 * t for t in auction], "excess_m": excess}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--agents", type=int, nargs="+", default=[128, 256, 512, 1000, 2000])
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    if not have_numba():
        raise SystemExit("the auction is a compiled loop: install the fast extra (pip install 'swarmshape[fast]')")
    auction_assignment(np.eye(3), ASSIGNMENT_TOLERANCE)  # compile before timing
    print("| agents | circles | shift (m) | exact (ms) | auction (ms) | ratio (median) | excess (m) |")
    print("|---:|---:|---|---|---|---:|---:|")
    for n in args.agents:
        for shift in SHIFTS:
            row = case(n, shift, args.rounds)
            e, a = row["exact_ms"], row["auction_ms"]
            print(f"| {n} | {row['circles']} | {shift} | {', '.join(f'{t:.1f}' for t in e)} | "
                  f"{', '.join(f'{t:.1f}' for t in a)} | {np.median(e) / np.median(a):.1f}× | {row['excess_m']:.1e} |",
                  flush=True)


if __name__ == "__main__":
    main()
