"""A Gymnasium environment for a centralised controller of a swarmshape scenario, registered for every built-in.

One action commands every agent (``(N, 2)``, the strategies' command kind);
the observation stacks every agent's (:class:`~swarmshape.envs.core.ObservationLayout`,
``(N, D)``); the reward is the sum of the agents' (:func:`~swarmshape.envs.core.agent_rewards`).
The episode terminates when every agent has arrived and is truncated at the
scenario's ``run.max_time``.

``import swarmshape.envs`` registers ``swarmshape/<scenario>`` for every
built-in scenario with Gymnasium (:func:`register_envs`), so that
``gymnasium.make("swarmshape/ch3-open-40")`` works.
"""

from __future__ import annotations

import gymnasium as gymnasium_
import numpy as np
from gymnasium import spaces

from .core import RewardWeights, SwarmCore

__all__ = ["SwarmEnv", "register_envs", "resolve_scenario", "ENV_NAMESPACE"]

#: Gymnasium namespace of the registered environments.
ENV_NAMESPACE = "swarmshape"


def resolve_scenario(scenario, overrides=(), agents: int | None = None):
    """A validated scenario from a name, a path or a scenario, with overrides and an agent count."""
    from ..scenarios import load_scenario
    from ..start import with_agent_count

    sc = load_scenario(scenario, list(overrides)) if isinstance(scenario, str) else scenario
    if agents is not None:
        if not 1 <= int(agents) <= 100_000:
            raise ValueError(f"agents: must be in 1..100000, got {agents}")
        sc = with_agent_count(sc, int(agents))
    return sc


class SwarmEnv(gymnasium_.Env):
    """A swarmshape scenario for one centralised controller.

    Parameters are those of :class:`~swarmshape.envs.parallel.SwarmParallelEnv`.
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario="ch3-open-40", *, overrides=(), command_kind: str = "velocity",
                 neighbours: int = 4, rewards: dict | None = None, agents: int | None = None):
        self.scenario = resolve_scenario(scenario, overrides, agents)
        self.core_ = SwarmCore(self.scenario, command_kind=command_kind, neighbours=neighbours,
                               rewards=RewardWeights.from_mapping(rewards))
        n, d, b = self.core_.n, self.core_.layout.size, self.core_.action_bound
        self.observation_space = spaces.Box(-1.0, 1.0, (n, d), np.float32)
        self.action_space = spaces.Box(-b, b, (n, 2), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        episode_seed = int(self.np_random.integers(2**31))
        return self.core_.reset(episode_seed), {}

    def step(self, action):
        obs, rew, arrived, over = self.core_.step(np.asarray(action, dtype=float).reshape(self.core_.n, 2))
        truncated = over and self.core_.truncated
        terminated = over and not truncated
        return obs, float(rew.sum()), bool(terminated), bool(truncated), {"arrived": int(arrived.sum())}


def register_envs() -> list[str]:
    """Register ``swarmshape/<name>`` for every built-in scenario (idempotent); the ids."""
    from gymnasium.envs.registration import register, registry

    from ..scenarios import builtin_names

    ids = []
    for name in builtin_names():
        env_id = f"{ENV_NAMESPACE}/{name}"
        if env_id not in registry:
            register(id=env_id, entry_point="swarmshape.envs.gym:SwarmEnv",
                     vector_entry_point="swarmshape.envs.vector:SwarmVectorEnv", kwargs={"scenario": name})
        ids.append(env_id)
    return ids
