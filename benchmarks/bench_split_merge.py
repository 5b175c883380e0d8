"""Wall time of one ``split_merge`` mission (issue: strategy split_merge; target ≤ 10 s at 1,000 agents).

Usage::

    python benchmarks/bench_split_merge.py                 # ch6-split-rejoin-40, 1,000 agents, seed 0
    python benchmarks/bench_split_merge.py --agents 250 --scenario ch6-dynamic-targets

The world is scaled by sqrt(N / N0) as in the Table 6.2/6.3 sweeps.
"""

from __future__ import annotations

import argparse
import time

from swarmshape import Simulation, load_scenario
from swarmshape.start import with_agent_count


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="ch6-split-rejoin-40")
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sc = with_agent_count(load_scenario(args.scenario), args.agents, scale=True)
    t0 = time.perf_counter()
    s = Simulation(sc, None, seed=args.seed).run().summary
    wall = time.perf_counter() - t0
    print(f"{args.scenario} ×{args.agents} seed {args.seed}: success {s['success']} at {s['mission_time']} s, "
          f"collisions {s['obstacle_collisions']} / {s['agent_collisions']}, splits {s['splits']}, "
          f"merges {s['merges']}, {s['steps']} steps, wall {wall:.1f} s ({1e3 * wall / s['steps']:.2f} ms/step)")


if __name__ == "__main__":
    main()
