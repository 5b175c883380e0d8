"""Wall time of one ``split_merge`` mission (issue: strategy split_merge; target ≤ 10 s at 1,000 agents).

Usage::

    python benchmarks/bench_split_merge.py                 # ch6-split-rejoin-40, 1,000 agents, seed 0
    python benchmarks/bench_split_merge.py --agents 250 --scenario ch6-dynamic-targets
    python benchmarks/bench_split_merge.py --repeat 2      # the second run: numba already loaded
    SWARMSHAPE_NO_NUMBA=1 python benchmarks/bench_split_merge.py   # the numpy kernels (same result)

The world is scaled by sqrt(N / N0) as in the Table 6.2/6.3 sweeps. The
first run in a process includes numba's start-up (importing it and loading
the cached kernels, about 1 s).
"""

from __future__ import annotations

import argparse
import time

from swarmshape import Simulation, load_scenario
from swarmshape.accel import have_numba
from swarmshape.start import with_agent_count


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="ch6-split-rejoin-40")
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=1, help="runs in this process (the first loads numba)")
    args = ap.parse_args()
    print(f"compiled kernels: {'yes' if have_numba() else 'no (numpy)'}")
    for k in range(args.repeat):
        sc = with_agent_count(load_scenario(args.scenario), args.agents, scale=True)
        t0 = time.perf_counter()
        s = Simulation(sc, None, seed=args.seed).run().summary
        wall = time.perf_counter() - t0
        print(f"run {k + 1}: {args.scenario} ×{args.agents} seed {args.seed}: success {s['success']} at "
              f"{s['mission_time']} s, collisions {s['obstacle_collisions']} / {s['agent_collisions']}, splits "
              f"{s['splits']}, merges {s['merges']}, {s['steps']} steps, wall {wall:.1f} s "
              f"({1e3 * wall / s['steps']:.2f} ms/step)", flush=True)


if __name__ == "__main__":
    main()
