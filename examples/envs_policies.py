"""A random and a scripted policy on swarmshape's learning environments (nothing is trained).

    python examples/envs_policies.py [--scenario ch7-case1-open] [--episodes 3]

The PettingZoo parallel env gives each robot its own observation; the
scripted policy drives every robot at full speed along its observation's
goal direction (entries ``[-5:-3]``: the nearest target's unit vector), the
random one samples each robot's action space. The Gymnasium env does the
same with one ``(N, 2)`` action for the whole swarm.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np

import swarmshape.envs  # noqa: F401  (registers swarmshape/<scenario> with Gymnasium)
from swarmshape.envs import SwarmParallelEnv


def scripted(env, obs):
    vmax = env.core_.max_speed
    return {a: (vmax * obs[a][-5:-3]).astype(np.float32) for a in env.agents}


def random_policy(env, obs):
    return {a: env.action_space(a).sample() for a in env.agents}


def episode(env, policy, seed: int) -> tuple[float, int, int]:
    obs, _ = env.reset(seed=seed)
    ret, steps = 0.0, 0
    while env.agents:
        obs, rew, _, _, _ = env.step(policy(env, obs))
        ret += sum(rew.values())
        steps += 1
    return ret, steps, int(env.core_.arrived_.sum())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="ch7-case1-open")
    ap.add_argument("--episodes", type=int, default=3)
    args = ap.parse_args(argv)
    env = SwarmParallelEnv(args.scenario)
    for name, policy in (("scripted", scripted), ("random", random_policy)):
        for seed in range(args.episodes):
            ret, steps, arrived = episode(env, policy, seed)
            print(f"{name:8s} seed {seed}: return {ret:9.1f}, {steps} steps, {arrived}/{env.core_.n} arrived")
    gym_env = gymnasium.make(f"swarmshape/{args.scenario}")
    obs, _ = gym_env.reset(seed=0)
    vmax = gym_env.unwrapped.core_.max_speed
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = gym_env.step(vmax * obs[:, -5:-3])
        total += reward
        done = terminated or truncated
    print(f"gymnasium scripted seed 0: return {total:.1f}, {info['arrived']} arrived, "
          f"{'terminated' if terminated else 'truncated'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
