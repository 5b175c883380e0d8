"""Speed of the tuned ``apf`` (issue: metaheuristic gain tuning).

Usage::

    python benchmarks/bench_tuning.py                  # per-step tuning cost, 6 and 30 agents, every tuner
    python benchmarks/bench_tuning.py --mission pso    # also one whole 30-agent mission with that tuner
    python benchmarks/bench_tuning.py --tuners pso --mission bat --set goal_tolerance=7   # Table 3.6's setting

Targets: one tuned step for 30 agents with PSO 50 particles × 50 iterations
≤ 20 ms; a whole 30-agent mission ≤ 60 s of wall time (the thesis: 812 s).
"""

from __future__ import annotations

import argparse
import time

from swarmshape import Simulation, load_scenario
from swarmshape.control.apf import APFStrategy
from swarmshape.start import with_agent_count


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mission", help="tuner for one whole 30-agent mission of ch3-open-40")
    ap.add_argument("--tuners", default="pso,bat,bfo,bgpso,psoabg")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for the mission (e.g. goal_tolerance=7, as in Table 3.6)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the mission")
    ap.add_argument("--kernel", default="auto", help="Θ_i kernel: auto | numpy | numba")
    args = ap.parse_args()
    # compile the kernels (numba) before anything is timed
    Simulation(load_scenario("ch3-open-40", ["run.max_time=0.2"]), APFStrategy(tuner="pso", kernel=args.kernel, safety=False),
               seed=0).run()
    for n in (6, 30):
        sc = load_scenario("ch3-open-40", ["run.max_time=2"])
        if n != 6:
            sc = with_agent_count(sc, n)
        for name in args.tuners.split(","):
            st = APFStrategy(tuner=name, kernel=args.kernel, safety=False)
            Simulation(sc, st, seed=0).run()
            rep = st.report()
            print(f"{n:3d} agents  {name:7s} {st.backend:5s} {1e3 * rep['tune_time_per_step']:8.1f} ms per tuned step "
                  f"({rep['tunings']} steps, defaults)", flush=True)
    if args.mission:
        sc = with_agent_count(load_scenario("ch3-open-40", args.set), 30)
        st = APFStrategy(tuner=args.mission, kernel=args.kernel, safety=False)
        t0 = time.perf_counter()
        s = Simulation(sc, st, seed=args.seed).run().summary
        print(f"30-agent mission with {args.mission} (seed {args.seed}, {st.backend}): success {s['success']} at {s['mission_time']} s, "
              f"collisions {s['obstacle_collisions']} / {s['agent_collisions']}, "
              f"wall {time.perf_counter() - t0:.1f} s (tuning {s['tune_time']:.1f} s)")


if __name__ == "__main__":
    main()
