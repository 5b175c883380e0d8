"""A Gymnasium vector environment: many worlds of one scenario stepped as one batch (:mod:`swarmshape.batch`).

``SwarmVectorEnv(scenario, num_envs=B)`` is ``B`` copies of
:class:`~swarmshape.envs.gym.SwarmEnv` — the same spaces, observations,
rewards, terminations and truncations, world for world, up to rounding —
stepped as one :class:`~swarmshape.batch.BatchMission` instead of ``B``
missions in turn. A world whose episode ends starts its next one in the same
step (Gymnasium's ``SAME_STEP`` autoreset): its last observation and info
are in ``infos["final_obs"]`` and ``infos["final_info"]``.
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..batch import BatchMission
from .core import ObservationLayout, RewardWeights, agent_observations, agent_rewards
from .gym import resolve_scenario

__all__ = ["SwarmVectorEnv"]


class SwarmVectorEnv(VectorEnv):
    """``num_envs`` worlds of one scenario for a centralised controller each, stepped as one batch.

    Parameters
    ----------
    scenario
        A built-in name, a path or a validated scenario (walled, no faults:
        what a batch takes).
    num_envs
        Number of worlds ``B``.
    overrides, command_kind, neighbours, rewards, agents
        As :class:`~swarmshape.envs.gym.SwarmEnv`.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, scenario="ch3-open-40", num_envs: int = 8, *, overrides=(), command_kind: str = "velocity",
                 neighbours: int = 4, rewards: dict | None = None, agents: int | None = None):
        if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
            raise ValueError(f"num_envs: must be an integer >= 1, got {num_envs!r}")
        if command_kind not in ("velocity", "acceleration"):
            raise ValueError(f"command_kind: must be velocity or acceleration, got {command_kind!r}")
        if int(neighbours) < 0:
            raise ValueError(f"neighbours: must be >= 0, got {neighbours}")
        self.scenario = resolve_scenario(scenario, overrides, agents)
        self.num_envs = num_envs
        self.command_kind = command_kind
        self.weights_ = RewardWeights.from_mapping(rewards)
        self.batch_ = BatchMission([self.scenario] * num_envs, None, command_kind=command_kind)
        sw, se, a = self.scenario.swarm, self.scenario.sensors, self.scenario.arena
        self.n = int(sw.count)
        self.range_max = float(se.range_max)
        self.layout_ = ObservationLayout(rays=int(se.count), neighbours=int(neighbours),
                                         neighbour_range=2.0 * self.range_max,
                                         goal_scale=math.hypot(float(a.width), float(a.height)),
                                         max_speed=float(sw.max_speed))
        self.action_bound = float(sw.max_speed) if command_kind == "velocity" else float(sw.max_accel)
        self.step_reach_ = float(sw.max_speed) * float(self.scenario.run.dt)
        self.single_observation_space = spaces.Box(-1.0, 1.0, (self.n, self.layout_.size), np.float32)
        self.single_action_space = spaces.Box(-self.action_bound, self.action_bound, (self.n, 2), np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        lay = self.batch_.layout
        self.world_targets_ = self.batch_.monitor.targets_  # (B, K, 2) on the plane
        self.worlds_ = lay.world_of
        self.world_rngs_ = [seeding.np_random(None)[0] for _ in range(num_envs)]

    def reset(self, *, seed=None, options=None):
        """Every world's first observation ``(B, N, D)``: world ``i`` seeded as ``SwarmEnv`` with ``seed + i``."""
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: need {self.num_envs} seeds, got {len(seeds)}")
            self.world_rngs_ = [seeding.np_random(s)[0] for s in seeds]
        self.batch_.reset([self._episode_seed(w) for w in range(self.num_envs)])
        self.arrived_ = np.zeros(self.n * self.num_envs, dtype=bool)
        self.dist_ = self._distances(self.batch_.plant.state().positions)
        return self._observations(), {}

    def _episode_seed(self, w: int) -> int:
        return int(self.world_rngs_[w].integers(2**31))

    def _distances(self, positions: np.ndarray) -> np.ndarray:
        """``(M,)`` each agent's distance to its world's nearest target."""
        return np.sqrt(self.batch_.monitor.target_d2(positions).min(axis=1))

    def _observations(self) -> np.ndarray:
        obs = self.batch_.observation
        per = agent_observations(obs, self.layout_, self.range_max, worlds=self.worlds_,
                                 world_targets=self.world_targets_)
        return per.reshape(self.num_envs, self.n, self.layout_.size)

    def step(self, actions):
        """One plant step of every world; the ended ones start again (their last observation in ``infos``)."""
        b, n = self.num_envs, self.n
        cmd = np.clip(np.nan_to_num(np.asarray(actions, dtype=float)), -self.action_bound, self.action_bound)
        cmd = cmd.reshape(b * n, 2).copy()
        cmd[self.arrived_] = 0.0
        self.batch_.step(cmd)
        mon, plant = self.batch_.monitor, self.batch_.plant
        positions = plant.state().positions
        reached = mon.reached_ & ~self.arrived_
        dist = self._distances(positions)
        contact = mon.agent_contacts(positions, plant.world)
        per_agent = agent_rewards(self.dist_, dist, reached, contact, self.step_reach_, self.weights_)
        per_agent[self.arrived_] = 0.0
        self.dist_ = dist
        self.arrived_ |= reached
        rewards = np.bincount(self.worlds_, weights=per_agent, minlength=b)
        arrived = np.bincount(self.worlds_[self.arrived_], minlength=b)
        all_in = arrived == n
        ended = ~mon.running | all_in
        truncated = ended & ~all_in & ~mon.done_
        terminated = ended & ~truncated
        obs = self._observations()
        infos = {"arrived": arrived.copy(), "_arrived": np.ones(b, dtype=bool)}
        if ended.any():
            infos = self._restart(np.flatnonzero(ended), obs, arrived)
            obs = self._observations()
        return obs, rewards, terminated, truncated, infos

    def _restart(self, ended: np.ndarray, obs: np.ndarray, arrived: np.ndarray) -> dict:
        """Start the ``ended`` worlds' next episodes; the infos of their last step (``SAME_STEP`` keys)."""
        b = self.num_envs
        mask = np.zeros(b, dtype=bool)
        mask[ended] = True
        final_obs = np.full(b, None, dtype=object)
        for w in ended:
            final_obs[w] = obs[w].copy()
        lay = self.batch_.layout
        for w in ended:
            self.batch_.reset_world(int(w), self._episode_seed(int(w)))
            rows = slice(lay.starts[w], lay.starts[w + 1])
            self.arrived_[rows] = False
        self.dist_ = self._distances(self.batch_.plant.state().positions)
        out = {"final_obs": final_obs, "_final_obs": mask,
               "final_info": {"arrived": np.where(mask, arrived, 0), "_arrived": mask.copy()},
               "_final_info": mask.copy()}
        if not mask.all():  # a restarted world's info is its reset's (empty), as in SyncVectorEnv
            out.update(arrived=np.where(mask, 0, arrived), _arrived=~mask)
        return out
