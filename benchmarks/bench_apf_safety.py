"""What ``apf``'s safety filter costs and what it buys, side by side in one run.

Usage::

    python benchmarks/bench_apf_safety.py                  # N = 100, 1000; 10 s missions; 3 rounds
    python benchmarks/bench_apf_safety.py --agents 1000 --time 10 --rounds 5

A swarm started in formation (a disc packed at the start lattice, r^s apart)
in a walled arena with four static blocks, the double integrator of Chapter
3, runs ``apf`` with ``safety: true`` (the default) and ``safety: false``
(the thesis's pure model), alternating which goes first each round. The
table gives the median wall time of each, their ratio with its range over
the rounds, and what each run measured: agent contact pair-steps and the
minimum agent distance.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from swarmshape.config import parse_scenario
from swarmshape.sim import Simulation


def formation(n: int, seconds: float, safety: bool):
    """``n`` agents packed in a disc at the centre of a walled arena with four blocks."""
    spacing = 1.0  # max(2.5 body radii, r^s)
    radius = math.sqrt(1.6 * n * spacing**2 * math.sqrt(3) / 2 / math.pi) + spacing
    side = 2 * radius + 60.0
    c = side / 2
    blocks = [{"rectangle": {"min": [x, y], "max": [x + 3, y + 3]}} for x in (10, side - 13) for y in (10, side - 13)]
    return parse_scenario({
        "name": f"formation-{n}", "arena": {"width": side, "height": side}, "obstacles": blocks,
        "targets": [[side - 10, c]], "goal_tolerance": 3.0,
        "swarm": {"count": n, "start": {"disc": {"center": [c, c], "radius": radius}}, "body_radius": 0.25,
                  "repulsion_radius": 1.0, "dynamics": "double_integrator", "max_speed": 1.0, "max_accel": 2.0},
        "controller": {"kind": "apf", "params": {"safety": safety}}, "run": {"max_time": seconds},
    })


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[100, 1000])
    ap.add_argument("--time", type=float, default=10.0, help="simulated seconds per mission")
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    print("| N | safety on: wall s | contacts | min distance m | safety off: wall s | contacts | min distance m "
          "| on / off (range) |")
    print("|---:|---:|---:|---:|---:|---:|---:|---|")
    for n in args.agents:
        walls = {True: [], False: []}
        seen = {}
        for r in range(args.rounds):
            for safety in ((True, False) if r % 2 == 0 else (False, True)):
                s = Simulation(formation(n, args.time, safety), seed=0).run().summary
                walls[safety].append(s["wall_time"])
                seen[safety] = (s["agent_collisions"], s["min_agent_distance"])
        ratio = np.asarray(walls[True]) / np.asarray(walls[False])
        on, off = np.median(walls[True]), np.median(walls[False])
        print(f"| {n} | {on:.2f} | {seen[True][0]} | {seen[True][1]:.3f} | {off:.2f} | {seen[False][0]} | "
              f"{seen[False][1]:.3f} | {on / off:.2f} ({ratio.min():.2f}–{ratio.max():.2f}) |", flush=True)


if __name__ == "__main__":
    main()
