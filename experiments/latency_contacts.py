"""Agent contacts when commands act late and positions are estimated: the simulator with a delayed, noisy plant.

    python experiments/latency_contacts.py [--seeds 3] [--delays 0,2,4] [--noise 0,0.5] [--out F.json]
    python experiments/latency_contacts.py --table BEFORE.json AFTER.json   # two versions side by side

A robot fleet's central controller sees each robot where its estimate puts it
(camera noise, odometry between frames) and its commands reach the wheels a
cycle or more later. This harness reproduces both in the pure simulator — a
:class:`~swarmshape.runtime.SimulatedPlant` whose commands wait ``delay``
steps in a queue and whose reported positions carry Gaussian noise of
``noise`` scenario units — and counts the steps with two bodies overlapping
(the truth) over Chapter 7's hardware arenas and case 2, for several seeds.
The strategy is told the delay and the noise through the mission context
(``command_delay``, ``position_error``), as the fleet's central controller is.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import deque
from pathlib import Path

import numpy as np

from swarmshape.runtime import Mission, MissionContext, SimulatedPlant
from swarmshape.scenarios import load_scenario
from swarmshape.sim import make_strategy
from swarmshape.world.dynamics import AgentState

#: (label, scenario, strategy, agents) of the family: Chapter 7's arenas with the region strategies, and case 2.
CASES = (
    ("Fig. 7.10 ellipse, 6 robots", "ch7-arena-390x170", "ellipse", None),
    ("Fig. 7.13 split-merge, 6 robots", "ch7-arena-390x170", "split_merge", None),
    ("case 2, 4 robots", "ch7-case2-static", None, 4),
)


class LatePlant(SimulatedPlant):
    """A simulated plant whose commands act ``delay`` steps late and whose reported positions are noisy.

    Parameters
    ----------
    delay
        Steps a command waits before the dynamics execute it (the first
        ``delay`` steps execute a standing command).
    noise
        Standard deviation of the Gaussian error of each reported position,
        scenario units, drawn afresh every step (the truth is unaffected).
    rng
        The noise generator.
    """

    def __init__(self, scenario, *, delay: int, noise: float, rng: np.random.Generator):
        super().__init__(scenario)
        self.delay, self.noise, self.rng = int(delay), float(noise), rng

    def estimate_errors(self) -> dict[str, float]:
        return {"command_delay": self.delay * self.dt, "position_error": self.noise}

    def reset(self, rng_start, rng_sense, rng_fault) -> None:
        super().reset(rng_start, rng_sense, rng_fault)
        self.queue_: deque | None = None
        self.seen_step_ = -1

    def state(self) -> AgentState:
        if self.seen_step_ != self.steps:
            s = super().state()
            err = self.rng.normal(0.0, self.noise, s.positions.shape) if self.noise > 0 else 0.0
            self.seen_ = AgentState(s.positions + err, s.velocities, s.headings)
            self.seen_step_ = self.steps
        return self.seen_

    def apply(self, commands, command_kind) -> None:
        if self.queue_ is None:
            stand = np.zeros_like(np.asarray(commands, dtype=float))
            self.queue_ = deque([stand] * self.delay)
        self.queue_.append(np.array(commands, dtype=float))
        super().apply(self.queue_.popleft(), command_kind)


def run_one(scenario_name: str, strategy: str | None, agents: int | None, seed: int, delay: int,
            noise: float, told: bool = True) -> dict:
    """One mission on a :class:`LatePlant`; its outcome and contact counts.

    ``told``: the strategy's context carries the plant's delay and noise
    (:meth:`LatePlant.estimate_errors`); ``False`` runs it as if the plant
    were exact (the filters' behaviour without the allowance).
    """
    sc = load_scenario(scenario_name, overrides=[f"swarm.count={agents}"] if agents else None)
    st = make_strategy(sc, strategy)
    plant = LatePlant(sc, delay=delay, noise=noise, rng=np.random.default_rng([seed, 7]))
    errors = plant.estimate_errors() if told else {}
    context = MissionContext.from_scenario(sc, st.command_kind, **errors)
    m = Mission(st, plant, context, max_time=sc.run.max_time, record_every=sc.run.record_every,
                scenario=sc, n_obstacles=plant.world.n_obstacles)
    m.reset(seed)
    while not m.done:
        m.step()
    s = m.result().summary
    return {k: s.get(k) for k in ("success", "mission_time", "agent_collisions", "obstacle_collisions",
                                  "min_agent_distance")}


def _cell(row: dict) -> str:
    runs = row["runs"]
    ok = [r["mission_time"] for r in runs if r["success"]]
    t = f"{np.mean(ok):.1f}" if ok else "–"
    return (f"{sum(bool(r['success']) for r in runs)}/{len(runs)}, {t} s, "
            f"{sum(r['agent_collisions'] for r in runs)} ({min(r['min_agent_distance'] for r in runs):.1f})")


def table(before: list[dict], after: list[dict]) -> str:
    """Markdown: success, mean time of the successful runs, contact steps summed (smallest distance), per row."""
    key = {(r["case"], r["delay_steps"], r["noise"]): r for r in after}
    lines = ["| case | delay [steps] | noise sd | before: success, time, contact steps (min distance) | after |",
             "|---|---:|---:|---|---|"]
    for r in before:
        a = key.get((r["case"], r["delay_steps"], r["noise"]))
        lines.append(f"| {r['case']} | {r['delay_steps']} | {r['noise']:g} | {_cell(r)} | "
                     f"{_cell(a) if a else '–'} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--delays", default="0,2,4", help="command delays, in steps")
    ap.add_argument("--noise", default="0,0.5", help="position noise sd, scenario units")
    ap.add_argument("--cases", default=None, help="labels to run, ';'-separated (default: all)")
    ap.add_argument("--untold", action="store_true",
                    help="do not tell the strategy the delay and the noise (the filters without the allowance)")
    ap.add_argument("--out", default=None)
    ap.add_argument("--table", nargs=2, metavar=("BEFORE", "AFTER"), help="print two result files side by side")
    args = ap.parse_args(argv)
    if args.table:
        print(table(*(json.loads(Path(f).read_text()) for f in args.table)))
        return 0
    wanted = None if args.cases is None else {c.strip() for c in args.cases.split(";") if c.strip()}
    rows = []
    for label, scen, strat, agents in CASES:
        if wanted is not None and label not in wanted:
            continue
        for d in (int(x) for x in args.delays.split(",")):
            for sd in (float(x) for x in args.noise.split(",")):
                runs = [run_one(scen, strat, agents, s, d, sd, told=not args.untold) for s in range(args.seeds)]
                row = {"case": label, "delay_steps": d, "noise": sd, "told": not args.untold, "runs": runs}
                rows.append(row)
                print(f"{label} | delay {d} | noise {sd} | success "
                      f"{sum(bool(r['success']) for r in runs)}/{len(runs)} | contact steps "
                      f"{[r['agent_collisions'] for r in runs]} | min distance "
                      f"{[round(r['min_agent_distance'], 2) for r in runs]}", flush=True)
                if args.out:
                    Path(args.out).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
