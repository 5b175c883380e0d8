"""Whole-run cost and peak memory of a large simulation.

Usage::

    python benchmarks/bench_memory.py                     # 10,000 agents, 5,000 steps
    python benchmarks/bench_memory.py --agents 1000 --steps 2000

Runs :class:`swarmshape.Simulation` end to end (sensing, ``apf``, dynamics,
no-tunnelling, collision and goal bookkeeping, decimated float32 recording of
frames and metrics) on the benchmark world of ``bench_step.py`` and reports
wall time per step and the process's peak resident memory. The agents drift
slowly toward the target without centroid attraction, so the density stays
that of the benchmark world throughout.
"""

from __future__ import annotations

import argparse
import resource
import time

from bench_step import build

from swarmshape import Simulation, parse_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, default=10_000)
    ap.add_argument("--steps", type=int, default=5_000)
    ap.add_argument("--frames", type=int, default=1_000, help="recording budget (frames kept)")
    args = ap.parse_args()
    sc, _, _, _ = build(1)
    data = sc.model_dump(mode="python", exclude_none=True)
    data["swarm"]["count"] = args.agents
    data["swarm"]["start"] = {"rectangle": {"min": [2, 2], "max": [198, 90]}}
    data["run"] = {"dt": 0.05, "replan_period": 0.25, "max_time": args.steps * 0.05}
    # a slow drift without centroid attraction keeps the density of the
    # benchmark world (Eq. 3.3's pull toward the mean would pile 10,000 agents up)
    data["controller"] = {"kind": "apf", "params": {"k_a": 0.0, "goal_speed": 0.1, "safety": False}}
    scenario = parse_scenario(data)
    t0 = time.perf_counter()
    res = Simulation(scenario, "apf", seed=0, max_frames=args.frames).run()
    wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    frames = res.frames["positions"]
    print(f"agents {args.agents}  steps {res.summary['steps']}  wall {wall:.1f} s  "
          f"({1e3 * wall / res.summary['steps']:.2f} ms/step)  frames {frames.shape[0]} "
          f"({frames.nbytes / 2**20:.1f} MiB float32)  peak RSS {peak_mb:.0f} MiB")


if __name__ == "__main__":
    main()
