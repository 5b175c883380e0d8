"""What the shared occupancy map and the route cost: one map update and one replan, and whole missions.

Usage::

    python benchmarks/bench_route.py                        # N = 50, 1000, 10000; 5 repeats
    python benchmarks/bench_route.py --agents 1000 --repeats 9 --mission-time 20

Part 1 (per replan): a swarm packed in a disc (r^s apart) in a walled arena
with obstacle blocks ahead; the simulator senses once, then
:class:`swarmshape.nav.Route` is timed on that observation: the map update
(every ray of every agent), the rebuild of the clearance and speed grids,
one navigation function (fast marching), and the waypoints of one region
centre and of every agent (what ``apf`` asks). The replan period is 0.25 s.

Part 2 (whole missions): ``ellipse`` with ``route: true`` and ``route:
false`` on the same scenario for ``--mission-time`` simulated seconds,
alternating which goes first, median wall time and the ratio.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

import numpy as np

from swarmshape.config import parse_scenario
from swarmshape.nav import Route
from swarmshape.runtime import Mission
from swarmshape.sim import Simulation

REPLAN_PERIOD = 0.25


def formation(n: int, seconds: float = 10.0, route: bool = True):
    """``n`` agents packed in a disc in a walled arena, a row of blocks between them and the target."""
    spacing = 1.0
    radius = math.sqrt(1.6 * n * spacing**2 * math.sqrt(3) / 2 / math.pi) + spacing
    side = 2 * radius + 60.0
    c = side / 2
    x_blocks = c + radius + 8.0
    blocks = [{"rectangle": {"min": [x_blocks, y], "max": [x_blocks + 2.0, y + 4.0]}}
              for y in np.arange(4.0, side - 8.0, 8.0).tolist()]
    return parse_scenario({
        "name": f"route-{n}", "arena": {"width": side, "height": side, "walls": True}, "obstacles": blocks,
        "targets": [[side - 6.0, c]], "goal_tolerance": 3.0,
        "swarm": {"count": n, "start": {"disc": {"center": [c - 10.0, c], "radius": radius}},
                  "body_radius": 0.25, "repulsion_radius": 1.0},
        "controller": {"kind": "ellipse", "params": {"route": route}}, "run": {"max_time": seconds},
    })


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(1e3 * (time.perf_counter() - t0))
    return statistics.median(times)


def per_replan(n: int, repeats: int) -> dict:
    """Median milliseconds of each route operation on one sensed observation of ``n`` agents."""
    sc = formation(n)
    mission = Mission.from_scenario(sc, Simulation(sc).strategy)
    obs = mission.reset(0)
    route = Route()
    route.reset(mission.context)
    target = np.asarray(sc.targets, dtype=float)
    centre = obs.positions.mean(axis=0)[None]
    route.observe(obs)

    def rebuild_and_field():
        route.invalidate()
        route.toward(centre, target, obs.t)
        route.field_for(target)

    out = {
        "map update": _median_ms(lambda: route.observe(obs), repeats),
        "grids + navigation function": _median_ms(rebuild_and_field, repeats),
        "region waypoint": _median_ms(lambda: route.toward(centre, target, obs.t), repeats),
        "agent waypoints": _median_ms(lambda: route.toward(obs.positions, target, obs.t), repeats),
    }
    out["map cells"] = route.report()["map_cells"]
    out["route cells"] = route.route_grid_cells
    return out


def missions(n: int, seconds: float, rounds: int) -> tuple[float, float]:
    walls = {True: [], False: []}
    for r in range(rounds):
        for route in ((True, False) if r % 2 == 0 else (False, True)):
            walls[route].append(Simulation(formation(n, seconds, route), seed=0).run().summary["wall_time"])
    return statistics.median(walls[True]), statistics.median(walls[False])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[50, 1000, 10000])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--mission-agents", type=int, nargs="*", default=[50, 1000])
    ap.add_argument("--mission-time", type=float, default=20.0, help="simulated seconds per mission")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    print("| N | map cells | route cells | map update ms | grids + navigation function ms | region waypoint ms "
          "| every agent's waypoint ms | update + replan / 0.25 s |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in args.agents:
        r = per_replan(n, args.repeats)
        budget = (r["map update"] + r["grids + navigation function"] + r["region waypoint"]) / (1e3 * REPLAN_PERIOD)
        print(f"| {n:,} | {r['map cells']:,} | {r['route cells']:,} | {r['map update']:.1f} "
              f"| {r['grids + navigation function']:.1f} | {r['region waypoint']:.2f} "
              f"| {r['agent waypoints']:.1f} | {budget:.0%} |", flush=True)
    if args.mission_agents:
        print()
        print(f"| N | ellipse, route on: wall s | route off: wall s | on / off ({args.mission_time:g} s missions) |")
        print("|---:|---:|---:|---:|")
        for n in args.mission_agents:
            on, off = missions(n, args.mission_time, args.rounds)
            print(f"| {n:,} | {on:.2f} | {off:.2f} | {on / off:.2f} |", flush=True)


if __name__ == "__main__":
    main()
