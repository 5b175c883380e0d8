"""One agent of a tuned ``apf`` run on a generated map, every few seconds: where it is, where it heads, its gains.

    python experiments/trace_apf_agent.py rooms 3 --agents 6 --agent 2
    python experiments/trace_apf_agent.py rooms 3 --agents 6 --agent 2 --param apart_progress=swarm

Prints, every ``--every`` seconds of simulated time, the agent's position and
speed, the point its goal term heads for, the swarm centre's waypoint (what
Θ_i's progress term scores), its gains ``(k_a, k_v, k_r, k_oa)``, whether it
is cut off from the swarm by a known wall, the swarm's centroid and its
nearest sensed point; then the run's outcome. The map and the run are those
of a sweep cell with the same family, seed and size
(:func:`swarmshape.experiments.cell_scenario`).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def parse_param(text: str) -> tuple[str, object]:
    """``NAME=VALUE`` with VALUE read as JSON where it parses (numbers, booleans), else as a string."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"--param: expected NAME=VALUE, got {text!r}")
    try:
        return name, json.loads(value)
    except json.JSONDecodeError:
        return name, value


def trace_line(t: float, obs, plan, strategy, who: int) -> str:
    """One line of the trace at time ``t`` (s) for agent ``who``."""
    x, v = obs.positions[who], obs.velocities[who]
    hits = obs.hit_points[who]
    seen = np.isfinite(hits).all(axis=1)
    nearest = float(np.min(np.linalg.norm(hits[seen] - x, axis=1))) if seen.any() else float("nan")
    centre = obs.positions[np.asarray(obs.alive, dtype=bool)].mean(axis=0)
    apart = plan.stuck is not None and bool(plan.stuck[who])
    return (f"t={t:6.1f} x=({x[0]:.2f}, {x[1]:.2f}) speed={np.linalg.norm(v):.2f} "
            f"goal=({plan.goals[who, 0]:.2f}, {plan.goals[who, 1]:.2f}) "
            f"centre_waypoint=({strategy.swarm_goal_[0]:.2f}, {strategy.swarm_goal_[1]:.2f}) "
            f"gains={np.round(strategy.gains_[who], 1).tolist()} cut_off={apart} "
            f"centroid=({centre[0]:.1f}, {centre[1]:.1f}) nearest_point={nearest:.2f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("family", help="a map family (swarmshape families)")
    ap.add_argument("seed", type=int, help="the map's and the run's seed")
    ap.add_argument("--agents", type=int, default=6)
    ap.add_argument("--agent", type=int, default=0, help="which agent to trace")
    ap.add_argument("--tuner", default="pso")
    ap.add_argument("--every", type=float, default=2.0, help="seconds of simulated time between lines")
    ap.add_argument("--param", type=parse_param, action="append", default=[], metavar="NAME=VALUE",
                    help="an apf parameter (repeatable)")
    args = ap.parse_args(argv)
    if not 0 <= args.agent < args.agents:
        print(f"--agent: must be in 0..{args.agents - 1}, got {args.agent}", file=sys.stderr)
        return 2
    if args.every <= 0:
        print(f"--every: must be > 0, got {args.every}", file=sys.stderr)
        return 2

    from swarmshape import strategies
    from swarmshape.errors import SwarmshapeError
    from swarmshape.experiments import cell_scenario
    from swarmshape.runtime import Mission

    cell = {"map": json.dumps({"family": args.family, "params": {}}), "seed": args.seed, "agents": args.agents,
            "strategy": "apf", "scenario": args.family}
    try:
        scenario, _ = cell_scenario(cell, ["run.record_every=10"])
        base = dict(scenario.controller.params) if scenario.controller.kind == "apf" else {}
        strategy = strategies.make("apf", {**base, "tuner": args.tuner, **dict(args.param)}, "--param")
    except SwarmshapeError as err:
        print(err, file=sys.stderr)
        return 2
    mission = Mission.from_scenario(scenario, strategy)
    mission.reset(args.seed)
    every = max(1, int(round(args.every / mission.context.dt)))
    steps = 0
    while not mission.done:
        mission.step()
        steps += 1
        if steps % every == 0:
            print(trace_line(steps * mission.context.dt, mission.observation, mission.plan, strategy, args.agent))
    summary = mission.result().summary
    print(f"success={summary.get('success')} reached_fraction={summary.get('reached_fraction')} "
          f"mission_time={summary.get('mission_time')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
