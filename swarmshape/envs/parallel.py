"""A PettingZoo ``ParallelEnv``: one agent per robot of a swarmshape scenario.

Each agent observes its own sensor ranges, its nearest neighbours and its
goal (:class:`~swarmshape.envs.core.ObservationLayout`) and acts with a
command of the strategies' kind (a velocity, by default) that the
simulator's dynamics and motion resolver carry out. An agent that reaches a
target is terminated and held still; every agent is truncated at the
scenario's ``run.max_time``. Rewards: :class:`~swarmshape.envs.core.RewardWeights`.
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from .core import RewardWeights, SwarmCore

__all__ = ["SwarmParallelEnv"]


class SwarmParallelEnv(ParallelEnv):
    """A swarmshape scenario as a PettingZoo parallel environment.

    Parameters
    ----------
    scenario
        A built-in scenario name, a YAML path or a validated scenario.
    overrides
        ``KEY=VALUE`` scenario overrides (as ``--set``).
    command_kind
        ``velocity`` (default) or ``acceleration``.
    neighbours
        Nearest agents each agent observes.
    rewards
        Reward weights (a mapping of :class:`~swarmshape.envs.core.RewardWeights` terms).
    agents
        Number of agents (default: the scenario's ``swarm.count``; the start region rescales as ``--agents``).
    """

    metadata = {"name": "swarmshape_parallel_v0", "render_modes": []}

    def __init__(self, scenario="ch3-open-40", *, overrides=(), command_kind: str = "velocity",
                 neighbours: int = 4, rewards: dict | None = None, agents: int | None = None):
        from .gym import resolve_scenario

        self.scenario = resolve_scenario(scenario, overrides, agents)
        self.core_ = SwarmCore(self.scenario, command_kind=command_kind, neighbours=neighbours,
                               rewards=RewardWeights.from_mapping(rewards))
        self.possible_agents = [f"robot_{i}" for i in range(self.core_.n)]
        self.row_ = {a: i for i, a in enumerate(self.possible_agents)}
        self.agents: list[str] = []
        self.render_mode = None
        d, b = self.core_.layout.size, self.core_.action_bound
        self.obs_space_ = spaces.Box(-1.0, 1.0, (d,), np.float32)
        self.act_space_ = spaces.Box(-b, b, (2,), np.float32)
        self.seed_ = None

    @functools.cache  # noqa: B019 - one space object per agent, as PettingZoo expects
    def observation_space(self, agent):
        return self.obs_space_

    @functools.cache  # noqa: B019
    def action_space(self, agent):
        return self.act_space_

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.seed_ = int(seed)
        elif self.seed_ is None:
            self.seed_ = int(np.random.SeedSequence().entropy % (2**31))
        else:
            self.seed_ += 1  # a new episode of the same stream
        obs = self.core_.reset(self.seed_)
        self.agents = list(self.possible_agents)
        return ({a: obs[i] for i, a in enumerate(self.possible_agents)},
                {a: {} for a in self.possible_agents})

    def step(self, actions):
        cmd = np.zeros((self.core_.n, 2))
        if actions:
            rows = [self.row_[a] for a in actions]
            cmd[rows] = np.asarray([actions[a] for a in actions], dtype=float).reshape(len(rows), 2)
        obs, rew, arrived, over = self.core_.step(cmd)
        truncated = over and self.core_.truncated
        live = self.agents
        rows = [self.row_[a] for a in live]
        out = ({a: obs[k] for a, k in zip(live, rows, strict=True)},
               {a: float(rew[k]) for a, k in zip(live, rows, strict=True)},
               {a: bool(arrived[k]) for a, k in zip(live, rows, strict=True)},
               {a: bool(truncated) for a in live}, {a: {} for a in live})
        self.agents = [] if over else [a for a, k in zip(live, rows, strict=True) if not arrived[k]]
        return out

    def state(self) -> np.ndarray:
        """The global state: every agent's observation, stacked ``(N · D,)``."""
        return self.core_.observations_.ravel()

    def close(self):
        pass
