"""Cost of one global-controller update of ``ellipse`` or ``polygon``.

Usage::

    python benchmarks/bench_ellipse.py                 # ellipse, ch4-corridor-1000, 1,000 agents
    python benchmarks/bench_ellipse.py --agents 200 --max-time 60
    python benchmarks/bench_ellipse.py --strategy polygon --scenario ch5-irregular-50 --agents 50

Runs the scenario and times every call of ``EllipseStrategy.plan`` (pooling
the sensed points, 2-means free space, region update with obstacle checks,
failure detection) and of ``act`` (the local controller with its safety
filters), reporting median, 90th percentile and maximum in milliseconds.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmshape import Simulation, load_scenario
from swarmshape.control.ellipse import EllipseStrategy
from swarmshape.start import with_agent_count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="ch4-corridor-1000")
    ap.add_argument("--agents", type=int, default=None)
    ap.add_argument("--max-time", type=float, default=200.0)
    ap.add_argument("--strategy", default="ellipse", choices=["ellipse", "polygon"])
    args = ap.parse_args()
    sc = load_scenario(args.scenario, [f"run.max_time={args.max_time}"])
    if args.agents:
        sc = with_agent_count(sc, args.agents)
    if args.strategy == "polygon":
        from swarmshape.control.polygon import PolygonStrategy

        strategy = PolygonStrategy()
    else:
        strategy = EllipseStrategy()
    timings: dict[str, list[float]] = {"plan": [], "act": []}
    for name in ("plan", "act"):
        fn = getattr(strategy, name)

        def timed(*a, _fn=fn, _name=name):
            t0 = time.perf_counter()
            out = _fn(*a)
            timings[_name].append(time.perf_counter() - t0)
            return out

        setattr(strategy, name, timed)
    res = Simulation(sc, strategy, seed=0).run()
    print(f"{sc.name} / {args.strategy}: {sc.swarm.count} agents, {res.summary['steps']} steps, "
          f"success {res.summary['success']}, wall {res.summary['wall_time']:.1f} s")
    for name, v in timings.items():
        ms = 1e3 * np.asarray(v)
        print(f"  {name:4s} calls {len(ms):5d}  median {np.median(ms):7.2f} ms  p90 {np.percentile(ms, 90):7.2f} ms"
              f"  max {ms.max():7.2f} ms")


if __name__ == "__main__":
    main()
