"""What the learning environments share: a mission driven by external commands, observations and rewards.

Both environments (:mod:`swarmshape.envs.parallel`, :mod:`swarmshape.envs.gym`)
step the same :class:`~swarmshape.runtime.Mission` as ``swarmshape run``:
the simulated plant (world, sensors, dynamics, motion resolver, faults) and
the monitors (paths, contacts, arrival) are the simulator's. Only the
strategy is replaced: :class:`ExternalCommands` returns whatever commands
the learner gave for the step.

Per-agent observations and rewards are pure functions over ``(N, ...)``
arrays (:func:`agent_observations`, :func:`agent_rewards`): no Python loop
over agents.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..control.base import Observation, Plan, Strategy
from ..runtime import Mission

__all__ = ["ExternalCommands", "RewardWeights", "ObservationLayout", "SwarmCore", "agent_observations",
           "agent_rewards", "agent_contacts", "apart_by_world", "nearest_target", "COMMAND_KINDS"]

#: Command kinds a learner may send (the strategies' ``command_kind``).
COMMAND_KINDS = ("velocity", "acceleration")


class ExternalCommands(Strategy):
    """A strategy whose commands come from outside: the learner's actions for this step.

    Parameters
    ----------
    command_kind
        ``velocity`` [units/s] or ``acceleration`` [units/s²] commands ``(N, 2)``.
    """

    name = "external"

    def __init__(self, command_kind: str = "velocity"):
        self.command_kind = command_kind

    def validate(self) -> list[str]:
        if self.command_kind not in COMMAND_KINDS:
            return [f"command_kind: must be one of {', '.join(COMMAND_KINDS)}, got {self.command_kind!r}"]
        return []

    def reset(self, context, rng):
        self.n_ = context.count
        self.targets_ = np.asarray(context.targets, dtype=float)
        self.command_ = np.zeros((self.n_, 2))

    def set_command(self, command: np.ndarray) -> None:
        """The commands ``(N, 2)`` the next :meth:`act` returns."""
        self.command_ = np.asarray(command, dtype=float)

    def plan(self, obs: Observation) -> Plan:
        goals = self.targets_[nearest_target(obs.positions, self.targets_)]
        return Plan(regions=[], group=np.zeros(self.n_, dtype=np.int64), goals=goals, leaders=np.array([-1]))

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:
        return self.command_


def nearest_target(positions: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(N,)`` index of each position's nearest target."""
    d = positions[:, None, :] - targets[None, :, :]
    return np.argmin(np.einsum("ijk,ijk->ij", d, d), axis=1)


@dataclass(frozen=True)
class RewardWeights:
    """The per-agent reward's terms (:func:`agent_rewards`), each a weight.

    ``progress``: per step, the decrease of the distance to the nearest
    target over the distance the agent could travel in the step (1 at full
    speed straight at it); ``arrival``: once, on the step the agent first
    reaches a target; ``contact``: per step the agent's body overlaps an
    obstacle or another agent's (a negative weight penalises it);
    ``time``: per step, every agent still on its way.
    """

    progress: float = 1.0
    arrival: float = 10.0
    contact: float = -5.0
    time: float = -0.01

    @classmethod
    def from_mapping(cls, values: dict | None) -> RewardWeights:
        """Weights from a mapping; an unknown term is a ``ValueError`` naming it."""
        values = dict(values or {})
        unknown = sorted(set(values) - set(cls.__dataclass_fields__))
        if unknown:
            raise ValueError(f"rewards: unknown term(s) {unknown}; expected {sorted(cls.__dataclass_fields__)}")
        for k, v in values.items():
            if not (isinstance(v, int | float) and math.isfinite(v)):
                raise ValueError(f"rewards.{k}: must be a finite number, got {v!r}")
        return cls(**{k: float(v) for k, v in values.items()})


@dataclass(frozen=True)
class ObservationLayout:
    """How one agent's observation vector is laid out (every entry in [-1, 1]).

    ``rays`` sensor ranges over the sensor's range (1: nothing within
    range); for each of the ``neighbours`` nearest other agents: present
    (1/0), relative position over ``neighbour_range`` and relative velocity
    over twice the top speed (clipped); the nearest target's direction (a
    unit vector) and its distance over ``goal_scale`` (clipped); the
    agent's own velocity over the top speed.
    """

    rays: int
    neighbours: int
    neighbour_range: float
    goal_scale: float
    max_speed: float

    @property
    def size(self) -> int:
        return self.rays + 5 * self.neighbours + 3 + 2


def agent_observations(obs: Observation, layout: ObservationLayout, range_max: float, *,
                       worlds: np.ndarray | None = None, world_targets: np.ndarray | None = None,
                       goal_scale: np.ndarray | None = None) -> np.ndarray:
    """``(N, layout.size)`` float32 observations of every agent from the runtime's :class:`Observation`.

    For the agents of a batch of worlds (:mod:`swarmshape.batch`):
    ``worlds`` ``(N,)`` each agent's world (its neighbours come from it
    alone), ``world_targets`` ``(B, K, 2)`` each world's targets (nan
    padded) and ``goal_scale`` ``(N,)`` each agent's distance scale
    (default ``layout.goal_scale``).
    """
    n = obs.n
    pos, vel = obs.positions, obs.velocities
    rays = np.where(np.isfinite(obs.ranges), obs.ranges / range_max, 1.0)[:, : layout.rays]
    k = min(layout.neighbours, n - 1)
    nb = np.zeros((n, layout.neighbours, 5))
    if k > 0:
        where = pos if worlds is None else apart_by_world(pos, worlds)
        _, idx = cKDTree(where).query(where, k=k + 1)
        idx = idx[:, 1:]  # the nearest is the agent itself
        present = np.ones(idx.shape, dtype=bool) if worlds is None else worlds[idx] == worlds[:, None]
        idx = np.where(present, idx, np.arange(n)[:, None])
        nb[:, :k, 0] = present
        nb[:, :k, 1:3] = (pos[idx] - pos[:, None, :]) / layout.neighbour_range
        nb[:, :k, 3:5] = (vel[idx] - vel[:, None, :]) / (2.0 * layout.max_speed)
    if worlds is None:
        to_goal = obs.targets[nearest_target(pos, obs.targets)] - pos
    else:
        own = world_targets[worlds]  # (N, K, 2)
        d2 = np.nan_to_num(np.einsum("ijk,ijk->ij", own - pos[:, None], own - pos[:, None]), nan=np.inf)
        to_goal = own[np.arange(n), np.argmin(d2, axis=1)] - pos
    dist = np.hypot(to_goal[:, 0], to_goal[:, 1])
    unit = to_goal / np.maximum(dist, 1e-12)[:, None]
    goal = np.column_stack([unit, dist / (layout.goal_scale if goal_scale is None else goal_scale)])
    out = np.concatenate([rays, nb.reshape(n, -1), goal, vel / layout.max_speed], axis=1)
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def apart_by_world(positions: np.ndarray, worlds: np.ndarray) -> np.ndarray:
    """Positions shifted along x by their world index times more than the plane's extent.

    A nearest-neighbour search over them finds each agent's own world's
    agents first (the ranking only: distances are taken from the positions).
    """
    span = 2.0 * float(np.ptp(positions, axis=0).max(initial=0.0)) + 1.0
    out = np.array(positions, dtype=float)
    out[:, 0] += worlds * span
    return out


def agent_contacts(positions: np.ndarray, body_radius: float, world) -> np.ndarray:
    """``(N,)`` bool: each body overlaps an obstacle (moving ones too) or another agent's body."""
    touching = np.zeros(len(positions), dtype=bool)
    pairs = cKDTree(positions).query_pairs(2.0 * body_radius, output_type="ndarray")
    if len(pairs):
        touching[pairs.ravel()] = True
    return touching | world.overlap(positions, body_radius, static=False)


def agent_rewards(dist_before: np.ndarray, dist_after: np.ndarray, arrived_now: np.ndarray, contact: np.ndarray,
                  step_reach: float, weights: RewardWeights) -> np.ndarray:
    """``(N,)`` rewards of one step (:class:`RewardWeights`); ``step_reach`` is top speed × dt."""
    progress = (dist_before - dist_after) / step_reach
    return (weights.progress * progress + weights.arrival * arrived_now + weights.contact * contact
            + weights.time).astype(np.float64)


class SwarmCore:
    """A simulated mission stepped by external commands: observations, rewards, arrivals.

    Parameters
    ----------
    scenario
        A validated scenario (its swarm, world, sensors, ``run.dt`` and ``run.max_time``).
    command_kind
        ``velocity`` or ``acceleration``.
    neighbours
        Nearest agents in each observation.
    rewards
        :class:`RewardWeights`.
    """

    def __init__(self, scenario, *, command_kind: str = "velocity", neighbours: int = 4,
                 rewards: RewardWeights | None = None):
        self.scenario = scenario
        self.command_kind = command_kind
        self.neighbours = int(neighbours)
        self.rewards = rewards if rewards is not None else RewardWeights()
        self.strategy_ = ExternalCommands(command_kind)
        problems = self.strategy_.validate()
        if problems:
            raise ValueError(problems[0])
        if self.neighbours < 0:
            raise ValueError(f"neighbours: must be >= 0, got {self.neighbours}")
        sw, se = scenario.swarm, scenario.sensors
        self.n = int(sw.count)
        self.max_speed = float(sw.max_speed)
        self.range_max = float(se.range_max)
        a = scenario.arena
        self.layout = ObservationLayout(rays=int(se.count), neighbours=self.neighbours,
                                        neighbour_range=2.0 * self.range_max,
                                        goal_scale=math.hypot(float(a.width), float(a.height)),
                                        max_speed=self.max_speed)
        self.action_bound = self.max_speed if command_kind == "velocity" else float(sw.max_accel)

    def reset(self, seed: int) -> np.ndarray:
        """A new mission with ``seed``; the ``(N, D)`` observations."""
        self.mission_ = Mission.from_scenario(self.scenario, self.strategy_, max_frames=2)
        self.obs_ = self.mission_.reset(seed)
        self.arrived_ = np.zeros(self.n, dtype=bool)
        self.dist_ = self._distances(self.obs_.positions)
        self.observations_ = agent_observations(self.obs_, self.layout, self.range_max)
        return self.observations_

    def _distances(self, positions: np.ndarray) -> np.ndarray:
        t = self.obs_.targets
        return np.linalg.norm(t[nearest_target(positions, t)] - positions, axis=1)

    def step(self, commands: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Apply ``(N, 2)`` commands (arrived agents held still) for one plant step.

        Returns the observations ``(N, D)``, rewards ``(N,)``, the agents that
        have arrived so far ``(N,)`` and whether the mission is over (every
        agent arrived, or ``run.max_time``).
        """
        cmd = np.clip(np.nan_to_num(np.asarray(commands, dtype=float)), -self.action_bound, self.action_bound)
        cmd[self.arrived_] = 0.0
        self.strategy_.set_command(cmd)
        self.mission_.step()
        self.obs_ = self.mission_.observation
        truth = self.mission_.plant.truth()
        reached = self.mission_.goals.reached & ~self.arrived_
        dist = self._distances(truth.positions)
        contact = agent_contacts(truth.positions, float(self.scenario.swarm.body_radius), self.mission_.plant.world)
        step_reach = self.max_speed * float(self.scenario.run.dt)
        rewards = agent_rewards(self.dist_, dist, reached, contact, step_reach, self.rewards)
        rewards[self.arrived_] = 0.0  # an agent that arrived earlier is out of the episode
        self.dist_ = dist
        self.arrived_ = self.arrived_ | reached
        over = self.mission_.done or bool(self.arrived_.all())
        self.observations_ = agent_observations(self.obs_, self.layout, self.range_max)
        return self.observations_, rewards, self.arrived_.copy(), over

    @property
    def truncated(self) -> bool:
        """The mission ran out of time (``run.max_time``) with agents still on their way."""
        return self.mission_.done and not bool(self.arrived_.all()) and not self.mission_.goals.done
