"""swarmshape beside VMAS: agent-steps per second at the same total agent count, one env and batched.

Usage::

    pip install -e ".[bench]"      # vmas and CPU torch
    python benchmarks/bench_vmas.py                              # the issue's configurations
    python benchmarks/bench_vmas.py --configs 10x1 10x100 --seconds 5

A configuration ``NxB`` is ``B`` independent worlds of ``N`` agents each.

* **VMAS** (1.5.2): its ``flocking`` scenario (agents that collide with
  each other and with 5 spherical obstacles, a lidar of 8 rays each,
  observations and rewards of every agent) with ``num_envs = B``, uniform
  random continuous actions drawn before the timing, torch on the CPU with
  one thread. One VMAS step is 0.1 s of simulated time (5 physics
  substeps).
* **swarmshape**: ``ch3-open-40`` (walls, 5 static obstacles and a moving
  one, 8 rays each, agent contacts) with ``N`` agents (the start disc
  rescaled), strategy ``apf`` with its defaults (safety filter, the route
  over the shared map), stepped as ``swarmshape run`` steps it: sensing,
  planning, acting, the plant, the monitors and the recorder at its
  default cadence. ``B`` worlds are ``B`` :class:`~swarmshape.runtime.Mission`
  objects stepped in turn. One step is 0.05 s of simulated time.
* **swarmshape batched**: the same ``B`` worlds as one
  :class:`~swarmshape.batch.BatchMission` (one array of ``N·B`` agents on
  tiles of one plane), strategy ``apf`` with ``route: false`` (a batch has
  no shared map per world) and the batch's per-world monitors (contacts,
  minimum distance, arrival, paths; no recorded frames). When every world
  has arrived the batch starts its next episode.
* **swarmshape batched, every core**: the same batch split into
  ``--workers`` shards of contiguous worlds, each a ``BatchMission`` in its
  own single-threaded process, stepped in lockstep
  (:class:`~swarmshape.shards.ShardedBatch`; one barrier a step).

The two are timed alternately (``--rounds`` rounds of ``--seconds`` each,
the median reported), so that load on the machine hits both alike. The
ratio is swarmshape's agent-steps/s over VMAS's; per simulated second it
halves (VMAS steps twice as much time).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

#: VMAS's scenario and its options closest to ours (5 obstacles is flocking's default).
VMAS_SCENARIO = "flocking"
VMAS_OPTIONS = {"n_obstacles": 5, "n_lidar_rays": 8}
#: Our scenario: an open field with 5 static obstacles, a moving one and 8 rays.
OURS = "ch3-open-40"
#: Long enough that no timed mission ends; the recorder keeps the cadence of the scenario's own time limit.
OVERRIDES = ["run.max_time=10000"]
#: Frames a mission records at most over its time limit (the runtime's default).
MAX_FRAMES = 1000
#: Random action sets drawn before the timing and cycled (drawing them costs VMAS a Python loop per agent).
ACTION_SETS = 16
#: ``1000x1`` is not among them: flocking spawns its agents at least 0.15 m apart in a 2 × 2 m square, which
#: holds about 170.
DEFAULT_CONFIGS = ["10x1", "100x1", "10x100", "10x500"]


def parse_config(text: str) -> tuple[int, int]:
    """``"NxB"`` → ``(N, B)``."""
    try:
        n, b = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SystemExit(f"--configs: {text!r} is not NxB (agents x worlds), e.g. 10x100") from None
    if n < 1 or b < 1:
        raise SystemExit(f"--configs: {text!r}: agents and worlds must be at least 1")
    return n, b


class VmasCase:
    """``B`` flocking worlds of ``N`` agents in one VMAS env."""

    def __init__(self, n: int, b: int, seed: int = 0):
        import torch
        import vmas

        torch.set_num_threads(1)
        self.env = vmas.make_env(VMAS_SCENARIO, num_envs=b, device="cpu", continuous_actions=True, seed=seed,
                                 n_agents=n, **VMAS_OPTIONS)
        self.env.reset()
        self.actions = [self.env.get_random_actions() for _ in range(ACTION_SETS)]
        self.k = 0
        self.step()  # first call allocations

    def step(self) -> None:
        self.env.step(self.actions[self.k % ACTION_SETS])
        self.k += 1


class OursCase:
    """``B`` missions of ``N`` agents on :data:`OURS`, stepped in turn."""

    def __init__(self, n: int, b: int, seed: int = 0):
        from swarmshape.runtime import Mission
        from swarmshape.scenarios import load_scenario
        from swarmshape.sim import make_strategy
        from swarmshape.start import with_agent_count

        own = load_scenario(OURS)
        every = max(1, math.ceil(own.run.max_time / own.run.dt / MAX_FRAMES))  # the default cadence
        scenario = with_agent_count(load_scenario(OURS, [*OVERRIDES, f"run.record_every={every}"]), n)
        self.seed = seed
        self.episodes = 0
        self.missions = []
        for w in range(b):
            m = Mission.from_scenario(scenario, make_strategy(scenario, "apf"))
            m.reset(seed + w)
            m.step()
            self.missions.append(m)

    def step(self) -> None:
        for m in self.missions:
            if m.done:  # an arrived swarm starts its next episode, as in a sweep or a learning loop
                self.episodes += 1
                m.reset(self.seed + len(self.missions) + self.episodes)
            m.step()


class BatchCase:
    """The ``B`` worlds of :class:`OursCase` as one :class:`~swarmshape.batch.BatchMission`."""

    def __init__(self, n: int, b: int, seed: int = 0):
        from swarmshape.batch import BatchMission
        from swarmshape.control import strategies
        from swarmshape.scenarios import load_scenario
        from swarmshape.start import with_agent_count

        scenario = with_agent_count(load_scenario(OURS, OVERRIDES), n)
        self.batch = BatchMission([scenario] * b, strategies.make("apf", {"route": False}))
        self.seed = seed
        self.episodes = 0
        self.batch.reset([seed + w for w in range(b)])
        self.batch.step()

    def step(self) -> None:
        if self.batch.done:
            self.episodes += 1
            b = self.batch.size
            self.batch.reset([self.seed + b * self.episodes + w for w in range(b)])
        self.batch.step()


class ShardedCase(BatchCase):
    """The worlds of :class:`BatchCase` in ``workers`` shards (:class:`~swarmshape.shards.ShardedBatch`)."""

    def __init__(self, n: int, b: int, seed: int = 0, workers: int = 2):
        from swarmshape.scenarios import load_scenario
        from swarmshape.shards import ShardedBatch
        from swarmshape.start import with_agent_count

        scenario = with_agent_count(load_scenario(OURS, OVERRIDES), n)
        self.batch = ShardedBatch([scenario] * b, "apf", {"route": False}, workers=workers)
        self.seed = seed
        self.episodes = 0
        self.batch.reset([seed + w for w in range(b)])
        self.batch.step()


def timed(case, seconds: float, min_steps: int = 1) -> tuple[int, float]:
    """Steps of ``case`` for about ``seconds`` of wall time: ``(steps, wall)``."""
    t0 = time.perf_counter()
    k = 0
    while k < min_steps or time.perf_counter() - t0 < seconds:
        case.step()
        k += 1
    return k, time.perf_counter() - t0


def measure(n: int, b: int, seconds: float, rounds: int, workers: int) -> dict:
    """Both simulators on one configuration, alternately; the medians of agent-steps/s and ms per step."""
    cases = {"vmas": VmasCase(n, b), "ours": OursCase(n, b), "batch": BatchCase(n, b),
             "sharded": ShardedCase(n, b, workers=workers)}
    rates = {name: [] for name in cases}
    ms = {name: [] for name in cases}
    for _ in range(rounds):
        for name, case in cases.items():
            k, wall = timed(case, seconds)
            rates[name].append(n * b * k / wall)
            ms[name].append(1e3 * wall / k)
    row = {"agents": n, "worlds": b}
    for name in rates:
        row[f"{name}_agent_steps_per_s"] = float(np.median(rates[name]))
        row[f"{name}_ms_per_step"] = float(np.median(ms[name]))
    row["ratio"] = row["ours_agent_steps_per_s"] / row["vmas_agent_steps_per_s"]
    row["batch_ratio"] = row["batch_agent_steps_per_s"] / row["vmas_agent_steps_per_s"]
    row["sharded_ratio"] = row["sharded_agent_steps_per_s"] / row["vmas_agent_steps_per_s"]
    cases["sharded"].batch.close()
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", nargs="+", default=DEFAULT_CONFIGS, help="NxB: B worlds of N agents")
    ap.add_argument("--seconds", type=float, default=4.0, help="wall time of each timing (at least one step)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2, help="processes of the sharded batch (one per core)")
    args = ap.parse_args(argv)
    configs = [parse_config(c) for c in args.configs]
    print("| agents × worlds | total | VMAS ms/step | VMAS agent-steps/s | missions ms/step | "
          "missions agent-steps/s | ratio | batched ms/step | batched agent-steps/s | ratio | "
          f"{args.workers} shards ms/step | {args.workers} shards agent-steps/s | ratio |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n, b in configs:
        r = measure(n, b, args.seconds, args.rounds, args.workers)
        print(f"| {n} × {b} | {n * b:,} | {r['vmas_ms_per_step']:,.1f} | {r['vmas_agent_steps_per_s']:,.0f} | "
              f"{r['ours_ms_per_step']:,.1f} | {r['ours_agent_steps_per_s']:,.0f} | {r['ratio']:.2f}× | "
              f"{r['batch_ms_per_step']:,.1f} | {r['batch_agent_steps_per_s']:,.0f} | {r['batch_ratio']:.2f}× | "
              f"{r['sharded_ms_per_step']:,.1f} | {r['sharded_agent_steps_per_s']:,.0f} | {r['sharded_ratio']:.2f}× |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
