"""Environment steps per second of the learning environments, beside the mission they wrap.

Usage::

    python benchmarks/bench_envs.py                 # N = 10, 100, 1000
    python benchmarks/bench_envs.py --agents 100 --steps 200

``ch3-open-40`` with ``--agents N`` (the start region rescaled), uniform
random velocity actions, measured alternately in one run: the Gymnasium
env (one ``(N, 2)`` action), the PettingZoo parallel env (a dict of ``N``
actions; its dicts are PettingZoo's API) and the bare
:class:`~swarmshape.runtime.Mission` stepping the same commands through
:class:`~swarmshape.envs.core.ExternalCommands` (the simulator alone). Each
env step is one plant step (``run.dt`` of simulated time) plus the
observations and rewards of every agent (vectorised). The table gives env
steps per second and agent-steps per second (the median of ``--repeats``).

A second table sets ``B`` worlds of ``N`` agents (``--vector NxB``) as
Gymnasium's ``SyncVectorEnv`` of ``B`` :class:`~swarmshape.envs.SwarmEnv`
beside :class:`~swarmshape.envs.SwarmVectorEnv` (the same worlds stepped as
one batch), alternately: world-steps per second and agent-steps per second.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from swarmshape.envs import SwarmEnv, SwarmParallelEnv
from swarmshape.envs.core import ExternalCommands
from swarmshape.runtime import Mission

SCENARIO = "ch3-open-40"
#: Long enough that no measured episode ends (the time limit) and random actions keep the swarm in the arena.
OVERRIDES = ["run.max_time=10000"]


def time_gym(n: int, steps: int, rng) -> float:
    env = SwarmEnv(SCENARIO, agents=n, overrides=OVERRIDES)
    env.reset(seed=0)
    acts = rng.uniform(-1, 1, (steps, n, 2)) * env.core_.action_bound
    t = time.perf_counter()
    for a in acts:
        env.step(a)
    return time.perf_counter() - t


def time_parallel(n: int, steps: int, rng) -> float:
    env = SwarmParallelEnv(SCENARIO, agents=n, overrides=OVERRIDES)
    env.reset(seed=0)
    b = env.core_.action_bound
    acts = rng.uniform(-b, b, (steps, n, 2)).astype(np.float32)
    names = env.possible_agents
    t = time.perf_counter()
    for a in acts:
        env.step(dict(zip(names, a, strict=True)))
    return time.perf_counter() - t


def time_mission(n: int, steps: int, rng) -> float:
    env = SwarmEnv(SCENARIO, agents=n, overrides=OVERRIDES)  # the same scenario object
    strategy = ExternalCommands("velocity")
    mission = Mission.from_scenario(env.scenario, strategy, max_frames=2)
    mission.reset(0)
    acts = rng.uniform(-1, 1, (steps, n, 2)) * env.core_.action_bound
    t = time.perf_counter()
    for a in acts:
        strategy.set_command(a)
        mission.step()
        mission.observation  # noqa: B018 - sensing, as the env does each step
    return time.perf_counter() - t


def time_sync(n: int, b: int, steps: int, rng) -> float:
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    env = SyncVectorEnv([lambda: SwarmEnv(SCENARIO, agents=n, overrides=OVERRIDES) for _ in range(b)],
                        autoreset_mode=AutoresetMode.SAME_STEP)
    return _time_vector(env, steps, rng)


def time_vector(n: int, b: int, steps: int, rng) -> float:
    from swarmshape.envs import SwarmVectorEnv

    return _time_vector(SwarmVectorEnv(SCENARIO, num_envs=b, agents=n, overrides=OVERRIDES), steps, rng)


def _time_vector(env, steps: int, rng) -> float:
    env.reset(seed=0)
    hi = env.single_action_space.high.max()
    acts = rng.uniform(-hi, hi, (steps, *env.action_space.shape)).astype(np.float32)
    t = time.perf_counter()
    for a in acts:
        env.step(a)
    return time.perf_counter() - t


def vector_table(configs: list[str], steps: int, repeats: int) -> None:
    print("| N × B | SyncVectorEnv world-steps/s | SwarmVectorEnv world-steps/s | SwarmVectorEnv agent-steps/s | "
          "speed-up |")
    print("|---|---:|---:|---:|---:|")
    for text in configs:
        n, b = (int(v) for v in text.lower().split("x"))
        rng = np.random.default_rng(n * b)
        runs = {"sync": [], "vec": []}
        for _ in range(repeats):
            runs["sync"].append(time_sync(n, b, steps, rng))
            runs["vec"].append(time_vector(n, b, steps, rng))
        rate = {k: b * steps / float(np.median(v)) for k, v in runs.items()}
        print(f"| {n} × {b} | {rate['sync']:,.0f} | {rate['vec']:,.0f} | {rate['vec'] * n:,.0f} | "
              f"{rate['vec'] / rate['sync']:.1f}× |", flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[10, 100, 1000])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--vector", nargs="*", default=["10x10", "10x100"], metavar="NxB",
                    help="B worlds of N agents: SyncVectorEnv beside SwarmVectorEnv (none: skip)")
    args = ap.parse_args(argv)
    print("| N | gymnasium env steps/s | pettingzoo env steps/s | mission alone steps/s | "
          "gymnasium agent-steps/s | env cost over the mission |")
    print("|---:|---:|---:|---:|---:|---:|")
    for n in args.agents:
        rng = np.random.default_rng(n)
        runs = {"gym": [], "par": [], "mis": []}
        for _ in range(args.repeats):  # alternately, so that load on the machine hits all three alike
            runs["gym"].append(time_gym(n, args.steps, rng))
            runs["par"].append(time_parallel(n, args.steps, rng))
            runs["mis"].append(time_mission(n, args.steps, rng))
        rate = {k: args.steps / float(np.median(v)) for k, v in runs.items()}
        print(f"| {n} | {rate['gym']:,.0f} | {rate['par']:,.0f} | {rate['mis']:,.0f} | {rate['gym'] * n:,.0f} | "
              f"{rate['mis'] / rate['gym']:.2f}× |")
    if args.vector:
        print()
        vector_table(args.vector, args.steps, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
