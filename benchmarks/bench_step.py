"""Per-step cost of sense + act + integrate (issue: foundation, speed targets).

Usage::

    python benchmarks/bench_step.py            # N = 100, 1000, 10000
    python benchmarks/bench_step.py --agents 1000 --steps 50

A 200 x 200 m world with walls, 30 circles (32 sides each) and 20 rectangles
(>= 1,000 segments), 8 rays per agent (range 5 m), agents on random free
points, the Chapter 3 ``apf`` controller on the double integrator. Each step
runs exactly the simulator's per-step path: sensing (ray casting with noise),
the local controller (KD-tree neighbours with cutoff), the dynamics and the
no-tunnelling resolver, then the moving obstacles. The table gives median
milliseconds per phase and agent-steps per second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmshape.config import parse_scenario
from swarmshape.control.apf import APFStrategy
from swarmshape.runtime import MissionContext
from swarmshape.world import AgentState, SensorModel, World, make_dynamics, resolve_motion


def build(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(30):
        c = rng.uniform(10, 190, 2).round(2).tolist()
        obstacles.append({"circle": {"center": c, "radius": float(rng.uniform(1, 4))}})
    for _ in range(20):
        lo = rng.uniform(5, 185, 2)
        hi = lo + rng.uniform(1, 8, 2)
        obstacles.append({"rectangle": {"min": lo.round(2).tolist(), "max": hi.round(2).tolist()}})
    obstacles.append({"moving": {"circle": {"center": [100, 100], "radius": 3}, "velocity": [0.5, 0.2]}})
    sc = parse_scenario(
        {
            "name": "bench",
            "arena": {"width": 200, "height": 200},
            "obstacles": obstacles,
            "targets": [[190, 190]],
            "swarm": {"count": n, "start": {"disc": {"center": [100, 100], "radius": 5}},
                      "dynamics": "double_integrator", "repulsion_radius": 0.5},
            "sensors": {"count": 8, "range_max": 5.0, "noise_std": 0.01},
        }
    )
    world = World(sc, reach=5.0)
    pts = rng.uniform(1, 199, (4 * n, 2))
    pts = pts[world.free_mask(pts, 0.5)][:n]
    state = AgentState(pts, np.zeros((n, 2)), rng.uniform(-np.pi, np.pi, n))
    strat = APFStrategy(safety=False)
    strat.reset(MissionContext.from_scenario(sc, strat.command_kind), rng)
    return sc, world, state, strat


def bench(n: int, steps: int, warmup: int = 3):
    sc, world, state, strat = build(n)
    sensors = SensorModel.from_config(sc.sensors)
    dyn = make_dynamics(sc.swarm)
    rng = np.random.default_rng(1)
    alive = np.ones(n, bool)
    from swarmshape.control import Observation

    plan = None
    times = {"sense": [], "act": [], "integrate": [], "total": []}
    for k in range(warmup + steps):
        t0 = time.perf_counter()
        rd = sensors.sense(world, state.positions, state.headings, rng, with_ids=False)
        t1 = time.perf_counter()
        obs = Observation(0.0, state.positions, state.velocities, state.headings, alive,
                          rd.ranges, rd.hit_points, np.asarray(sc.targets), rd.angles)
        if plan is None:
            plan = strat.plan(obs)
        u = strat.act(obs, plan)
        t2 = time.perf_counter()
        nxt = dyn.intend(state, u, strat.command_kind, sc.run.dt)
        pos, blocked = resolve_motion(world, state.positions, nxt.positions, sc.swarm.body_radius, sc.run.dt)
        state = AgentState(pos, nxt.velocities, nxt.headings)
        world.step(sc.run.dt)
        t3 = time.perf_counter()
        if k >= warmup:
            times["sense"].append(t1 - t0)
            times["act"].append(t2 - t1)
            times["integrate"].append(t3 - t2)
            times["total"].append(t3 - t0)
    med = {k: 1e3 * float(np.median(v)) for k, v in times.items()}
    med["mean"] = 1e3 * float(np.mean(times["total"]))
    med["max"] = 1e3 * float(np.max(times["total"]))
    return med, len(world.static_segments)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, nargs="*", default=[100, 1000, 10000])
    ap.add_argument("--steps", type=int, default=30)
    args = ap.parse_args()
    print(f"{'N':>7} {'segments':>8} {'sense ms':>9} {'act ms':>8} {'integr. ms':>10} {'total ms':>9} "
          f"{'mean ms':>8} {'max ms':>8} {'agent-steps/s':>14}")
    for n in args.agents:
        med, nseg = bench(n, args.steps)
        rate = n / (med["mean"] / 1e3)
        print(f"{n:>7} {nseg:>8} {med['sense']:>9.3f} {med['act']:>8.3f} {med['integrate']:>10.3f} "
              f"{med['total']:>9.3f} {med['mean']:>8.3f} {med['max']:>8.3f} {rate:>14.3g}")


if __name__ == "__main__":
    main()
