"""The steppable runtime: a :class:`Mission` joins a plant, a strategy and monitors.

::

                ┌──────── Mission: reset(seed) / step() / done / result() ────────┐
     Plant ──sense──▶ Observation ──plan (controller clock)──▶ Plan ──act──▶ commands ──▶ Plant
       │                                                                                  │
       └── true state (Truth) ──▶ monitors: paths, collisions, goals, recorder ◀───────────┘

* The **plant** is the physical side (:class:`Plant`): it senses for the
  current state, applies commands for one plant step, and reports the true
  state. :class:`SimulatedPlant` holds the world, sensors, dynamics, motion
  resolver and fault injection, stepped by ``dt``; a plant of real robots
  steps on the wall clock.
* The **controller clock** is the replan period: the mission replans when
  the plant's time has reached the next replan instant, whatever the plant's
  step.
* **Monitors** watch the true state and never steer (:class:`Monitor`).
"""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from . import metrics as M
from .accel import OneBlasThread
from .control.base import Observation, Plan, Strategy
from .errors import SwarmshapeError
from .events import Event, FailureDetected, LinkLost, Readmitted, count_events
from .faults import FaultInjector
from .neighbors import NeighborList
from .record import Recorder, RunResult
from .start import start_positions
from .world import AgentState, Reading, SensorModel, World, make_dynamics, resolve_motion

__all__ = [
    "MissionContext",
    "StepInfo",
    "Truth",
    "Plant",
    "SimulatedPlant",
    "Monitor",
    "PathMonitor",
    "CollisionMonitor",
    "GoalMonitor",
    "RecorderMonitor",
    "Mission",
    "SimulationError",
]

#: The phases of :meth:`Mission.step`, timed on the wall clock: sensing (the plant's readings and the
#: Observation), planning (the strategy's replan, when due), acting (its commands), the plant's step
#: (dynamics, motion resolver, moving obstacles), the monitors (paths, contacts, arrival, extra ones)
#: and the recorder (frames and per-frame metrics).
PHASES = ("sense", "plan", "act", "plant", "monitors", "record")
#: Tolerance of the controller clock: a replan due within this of now is due now [s].
CLOCK_EPS = 1e-9
#: Recording budget of a run: at most this many bytes of float64 positions are kept.
FRAME_BYTES = 2e8
#: but never fewer than this many frames.
MIN_FRAMES = 50


class SimulationError(SwarmshapeError):
    """A strategy produced an unusable command (wrong shape, NaN)."""


@dataclass(frozen=True)
class MissionContext:
    """What a strategy may know of the mission besides its observations.

    Lengths in the scenario's units (metres unless ``units: cm``), times in
    seconds. A robot receives the same context from the central computer.
    """

    count: int
    bounds: tuple[float, float, float, float]  # arena (xmin, ymin, xmax, ymax)
    targets: np.ndarray  # (K, 2)
    goal_tolerance: float
    body_radius: float
    repulsion_radius: float  # r^s
    max_speed: float
    max_accel: float
    dt: float  # the plant's step (the local controller runs every step)
    replan_period: float  # the controller clock
    sensor_count: int
    sensor_spacing: float  # radians
    sensor_offset: float  # radians, first ray relative to the heading
    range_min: float
    range_max: float
    command_kind: str = "velocity"
    targets_rule: str = "any"  # mission.targets: any | all
    dynamics: str = "single_integrator"  # the robots' drive model (swarm.dynamics)
    units_per_metre: float = 1.0  # 100 for a scenario in centimetres
    #: seconds a command takes to act beyond the plant step (a fleet's network and robot loop)
    command_delay: float = 0.0
    #: standard deviation of each observed position's error, scenario units (estimated poses)
    position_error: float = 0.0

    @classmethod
    def from_scenario(cls, scenario, command_kind: str = "velocity", *, command_delay: float = 0.0,
                      position_error: float = 0.0) -> MissionContext:
        """The context of a validated scenario for a strategy issuing ``command_kind`` commands.

        ``command_delay`` and ``position_error`` come from the plant
        (:meth:`Plant.estimate_errors`); the simulator's are 0.
        """
        sw, se = scenario.swarm, scenario.sensors
        return cls(
            count=sw.count,
            bounds=(0.0, 0.0, float(scenario.arena.width), float(scenario.arena.height)),
            targets=np.asarray(scenario.targets, dtype=float),
            goal_tolerance=float(scenario.goal_tolerance),
            body_radius=float(sw.body_radius),
            repulsion_radius=float(sw.repulsion_radius),
            max_speed=float(sw.max_speed),
            max_accel=float(sw.max_accel),
            dt=float(scenario.run.dt),
            replan_period=float(scenario.run.replan_period),
            sensor_count=int(se.count),
            sensor_spacing=float(se.spacing),
            sensor_offset=float(se.offset),
            range_min=float(se.range_min),
            range_max=float(se.range_max),
            command_kind=command_kind,
            targets_rule=scenario.targets_rule,
            dynamics=str(sw.dynamics),
            units_per_metre=scenario.units_per_metre,
            command_delay=float(command_delay),
            position_error=float(position_error),
        )


@dataclass(frozen=True)
class StepInfo:
    """What one :meth:`Mission.step` did."""

    step: int  # index of the step taken (0 for the first)
    t: float  # plant time after it [s]
    replanned: bool
    events: tuple[Event, ...]
    done: bool
    reached_fraction: float  # of the working agents


@dataclass(frozen=True)
class Truth:
    """The plant's true state after a step: what monitors see, never the controllers."""

    step: int  # index of the step just taken
    t: float  # time after it [s]
    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    headings: np.ndarray  # (N,)
    displacement: np.ndarray  # (N, 2) this step's motion
    working: np.ndarray  # (N,) bool: actuators working
    world: World | None = None  # the simulated world, None on hardware


class Plant(ABC):
    """The physical side of a mission: sense, apply commands for one step, report the truth."""

    @property
    @abstractmethod
    def t(self) -> float:
        """Current time [s]."""

    @property
    @abstractmethod
    def steps(self) -> int:
        """Plant steps taken since :meth:`reset`."""

    @abstractmethod
    def reset(self, rng_start: np.random.Generator, rng_sense: np.random.Generator,
              rng_fault: np.random.Generator) -> None:
        """Place the agents and start the clock."""

    @abstractmethod
    def sense(self, leaders: np.ndarray | None, with_ids: bool) -> tuple[Reading, list[Event]]:
        """One sensing cycle for the current state, and the events (faults) of this instant."""

    @abstractmethod
    def state(self) -> AgentState:
        """The agents' positions, velocities and headings as the controllers see them."""

    @abstractmethod
    def apply(self, commands: np.ndarray, command_kind: str) -> None:
        """Execute ``commands`` for one plant step."""

    @abstractmethod
    def truth(self) -> Truth:
        """The true state after the last step."""

    def estimates(self) -> dict[str, np.ndarray] | None:
        """Arrays of the plant's pose estimates beside the truth, for ``estimates.npz``; None: none (the simulator)."""
        return None

    def estimate_errors(self) -> dict[str, float]:
        """What the controllers should allow for: ``command_delay`` [s] and ``position_error`` [units].

        The keyword arguments of :meth:`MissionContext.from_scenario`. A plant
        whose commands act within the step on positions it knows exactly (the
        simulator) returns zeros.
        """
        return {"command_delay": 0.0, "position_error": 0.0}


class SimulatedPlant(Plant):
    """The simulator: world, sensors, dynamics, no-tunnelling resolver and fault injection.

    Parameters
    ----------
    scenario
        Validated scenario (the world, the swarm, the faults, ``run.dt``).
    world, sensors, dynamics
        Components; built from the scenario when not given.
    """

    def __init__(self, scenario, *, world: World | None = None, sensors: SensorModel | None = None,
                 dynamics=None):
        self.scenario = scenario
        sw = scenario.swarm
        step_travel = sw.max_speed * scenario.run.dt
        reach = max(scenario.sensors.range_max, step_travel + sw.body_radius)
        self.world = world if world is not None else World(scenario, reach=reach)
        self.sensors = sensors if sensors is not None else SensorModel.from_config(scenario.sensors)
        self.dynamics = dynamics if dynamics is not None else make_dynamics(sw)
        self.dt = float(scenario.run.dt)
        self.body_radius = float(sw.body_radius)

    @property
    def t(self) -> float:
        return self.step_ * self.dt

    @property
    def steps(self) -> int:
        return self.step_

    @property
    def working(self) -> np.ndarray:
        """``(N,)`` bool: agents whose actuators work."""
        return self.faults_.actuator_ok

    def reset(self, rng_start, rng_sense, rng_fault) -> None:
        sc = self.scenario
        n = sc.swarm.count
        pos = start_positions(sc, self.world, rng_start)
        targets = np.asarray(sc.targets, dtype=float)
        heading0 = np.arctan2(*(targets[0] - pos.mean(axis=0))[::-1])
        self.state_ = AgentState(pos.copy(), np.zeros((n, 2)), np.full(n, heading0))
        self.rng_sense_ = rng_sense
        self.faults_ = FaultInjector(list(sc.faults), n, rng_fault)
        self.step_ = 0
        self.displacement_ = np.zeros((n, 2))

    def sense(self, leaders, with_ids):
        events = self.faults_.apply(self.t, leaders)
        reading = self.sensors.sense(
            self.world, self.state_.positions, self.state_.headings, self.rng_sense_, self.faults_.sensor_ok,
            with_ids=with_ids,
        )
        return reading, events

    def state(self) -> AgentState:
        return self.state_

    def apply(self, commands, command_kind) -> None:
        """Dynamics, stopped actuators, the no-tunnelling resolver, then the moving obstacles."""
        state, dt = self.state_, self.dt
        intended = self.dynamics.intend(state, commands, command_kind, dt)
        stopped = ~self.faults_.actuator_ok
        if np.any(stopped):
            intended.positions[stopped] = state.positions[stopped]
            intended.velocities[stopped] = 0.0
            intended.headings[stopped] = state.headings[stopped]
        new_pos, blocked = resolve_motion(self.world, state.positions, intended.positions, self.body_radius, dt)
        vel = intended.velocities
        if np.any(blocked):
            vel = vel.copy()
            vel[blocked] = (new_pos[blocked] - state.positions[blocked]) / dt
        self.displacement_ = new_pos - state.positions
        self.state_ = AgentState(new_pos, vel, intended.headings)
        self.world.step(dt)
        self.step_ += 1

    def truth(self) -> Truth:
        s = self.state_
        return Truth(self.step_ - 1, self.t, s.positions, s.velocities, s.headings, self.displacement_,
                     self.faults_.actuator_ok, self.world)


# ----------------------------------------------------------------------------- monitors


class Monitor:
    """Watches the true state after every step; never steers. Subclasses override what they need."""

    def reset(self, context: MissionContext) -> None:
        """Start a new mission."""

    def update(self, truth: Truth, plan: Plan | None, reading: Reading | None) -> None:
        """See one step's outcome."""

    def summary(self) -> dict:
        """Figures for ``summary.json``."""
        return {}


class PathMonitor(Monitor):
    """Path length of every agent (the travel variance index and mean path length)."""

    def reset(self, context):
        self.path_ = np.zeros(context.count)

    @property
    def path(self) -> np.ndarray:
        """``(N,)`` path length of every agent so far."""
        return self.path_

    def update(self, truth, plan, reading):
        moved = truth.displacement
        self.path_ += np.sqrt(moved[:, 0] * moved[:, 0] + moved[:, 1] * moved[:, 1])  # = np.linalg.norm(axis=1)


class CollisionMonitor(Monitor):
    """Agent-steps overlapping an obstacle, pair-steps closer than two bodies, the minimum distance."""

    def reset(self, context):
        self.body_ = context.body_radius
        self.obstacle_collisions_ = 0
        self.agent_collisions_ = 0
        self.min_dist_ = math.inf
        self.close_nl_: NeighborList | None = None  # pairs closer than the running minimum distance

    def update(self, truth, plan, reading):
        body_r = self.body_
        if truth.world is not None:
            self.obstacle_collisions_ += int(truth.world.overlap(truth.positions, body_r, static=False).sum())
        # only pairs closer than the running minimum, or touching, matter here
        if not math.isfinite(self.min_dist_):
            self.min_dist_ = M.min_pair_distance(truth.positions)
        bound = max(self.min_dist_, 2 * body_r) if math.isfinite(self.min_dist_) else 2 * body_r
        if self.close_nl_ is None or bound > self.close_nl_.cutoff:
            # the bound only shrinks, so one list serves; a skin as wide as
            # the bound keeps rebuilds (a KD-tree each) rare
            self.close_nl_ = NeighborList(bound, skin=max(bound, 0.2))
        _, _, _, close_d2 = self.close_nl_.pairs(truth.positions)
        close_d = np.sqrt(close_d2[close_d2 <= bound * bound])
        if len(close_d):
            self.min_dist_ = min(self.min_dist_, float(close_d.min()))
            self.agent_collisions_ += int(np.count_nonzero(close_d < 2 * body_r))

    @property
    def obstacle_collisions(self) -> int:
        """Agent-steps with a body overlapping an obstacle."""
        return self.obstacle_collisions_

    @property
    def agent_collisions(self) -> int:
        """Pair-steps closer than two body radii."""
        return self.agent_collisions_

    def summary(self):
        return {
            "obstacle_collisions": self.obstacle_collisions_,
            "agent_collisions": self.agent_collisions_,
            "min_agent_distance": None if not math.isfinite(self.min_dist_) else self.min_dist_,
        }


SUB_SWARM_SHARE = M.SUB_SWARM_SHARE  # re-exported: the rule lives in swarmshape.metrics


class GoalMonitor(Monitor):
    """Arrival (docs/interpretation.md, "Arrival").

    Every working agent within ``goal_tolerance`` of some target ends the
    mission; under ``targets_rule == "all"`` every target must also have been
    reached by a sub-swarm (:data:`SUB_SWARM_SHARE`) at some step of the run.
    """

    def reset(self, context):
        self.targets_ = context.targets
        self.tol_ = context.goal_tolerance
        self.rule_ = context.targets_rule
        self.reached_ = np.zeros(context.count, dtype=bool)
        self.working_ = np.ones(context.count, dtype=bool)
        self.targets_reached_ = np.zeros(len(context.targets), dtype=bool)
        self.done_ = False
        self.mission_time_: float | None = None

    def update(self, truth, plan, reading):
        self.reached_ = M.at_a_target(truth.positions, self.targets_, self.tol_)
        self.working_ = truth.working
        n_working = int(np.count_nonzero(self.working_))
        if not self.targets_reached_.all():  # once every target is reached, they stay reached
            self.targets_reached_ |= M.targets_reached_now(truth.positions[self.working_], self.targets_, self.tol_)
        arrived = n_working > 0 and bool(np.all(self.reached_[self.working_]))
        self.done_ = arrived and (self.rule_ == "any" or bool(np.all(self.targets_reached_)))
        if self.done_ and self.mission_time_ is None:
            self.mission_time_ = truth.t

    @property
    def targets_reached(self) -> int:
        """How many targets a sub-swarm has reached so far."""
        return int(np.count_nonzero(self.targets_reached_))

    def summary(self):
        return {"targets_reached": self.targets_reached, "targets_total": len(self.targets_),
                "mission_targets": self.rule_}

    @property
    def reached(self) -> np.ndarray:
        """``(N,)`` bool: agents within the tolerance of a target after the last step."""
        return self.reached_

    @property
    def working(self) -> np.ndarray:
        """``(N,)`` bool: agents whose actuators work."""
        return self.working_

    @property
    def done(self) -> bool:
        """Every working agent has arrived."""
        return self.done_

    @property
    def mission_time(self) -> float | None:
        """When the last working agent arrived [s], or None."""
        return self.mission_time_

    @property
    def reached_fraction(self) -> float:
        w = self.working_
        return float(self.reached_[w].mean()) if np.any(w) else 0.0


class RecorderMonitor(Monitor):
    """Decimated frames and per-frame metrics (:class:`~swarmshape.record.Recorder`).

    Parameters
    ----------
    paths, collisions, goals
        The monitors whose figures each frame carries.
    record_every
        Record every k-th step (and the last).
    n_obstacles, density_kind
        For the obstacle-sensing index and the structural density reported.
    """

    def __init__(self, paths: PathMonitor, collisions: CollisionMonitor, goals: GoalMonitor, *,
                 record_every: int, n_obstacles: int, density_kind: str):
        self.paths = paths
        self.collisions = collisions
        self.goals = goals
        self.record_every = record_every
        self.n_obstacles = n_obstacles
        self.density_kind = density_kind

    def reset(self, context):
        self.recorder_ = Recorder(n=context.count, r_s=context.repulsion_radius, n_obstacles=self.n_obstacles,
                                  density_kind=self.density_kind)

    def update(self, truth, plan, reading):
        if truth.step % self.record_every == 0 or self.goals.done:
            c = self.collisions
            state = AgentState(truth.positions, truth.velocities, truth.headings)
            self.recorder_.record(
                truth.t, state, plan, reading, self.paths.path, truth.working, self.goals.reached,
                c.obstacle_collisions, c.agent_collisions, truth.world,
            )

    @property
    def recorder(self) -> Recorder:
        """The frames and metrics rows recorded so far."""
        return self.recorder_


# ----------------------------------------------------------------------------- mission


@dataclass
class ReplanClock:
    """The controller clock: the next replan instant [s]."""

    period: float
    next: float = 0.0

    def due(self, t: float, first: bool) -> bool:
        return first or t >= self.next - CLOCK_EPS

    def advance(self) -> None:
        self.next += self.period


class Mission:
    """One mission, stepped by the caller: ``reset(seed)``, then ``step()`` until ``done``, then ``result()``.

    Parameters
    ----------
    strategy
        The controllers (reset with the mission's context).
    plant
        The physical side (:class:`SimulatedPlant` or a fleet of robots).
    context
        What the strategy may know of the mission (:class:`MissionContext`).
    max_time
        The mission ends unsuccessfully after ``ceil(max_time / dt)`` plant steps [s].
    record_every
        Record every k-th step; default: at most ``max_frames`` frames.
    max_frames
        Recording budget when ``record_every`` is not given.
    monitors
        Extra monitors, updated after the built-in ones (paths, collisions,
        goals, recorder); their ``summary()`` figures join ``summary.json``.
    scenario
        The scenario the run directory records, when there is one.
    n_obstacles
        Obstacle count for the obstacle-sensing index (Eq. 4.49).
    """

    def __init__(self, strategy: Strategy, plant: Plant, context: MissionContext, *, max_time: float,
                 record_every: int | None = None, max_frames: int = 1000, monitors: list[Monitor] | None = None,
                 scenario=None, n_obstacles: int = 0):
        self.strategy = strategy
        self.plant = plant
        self.context = context
        self.max_time = max_time
        self.scenario = scenario
        self.max_steps = int(math.ceil(max_time / context.dt - 1e-9))
        every = record_every or max(1, math.ceil(self.max_steps / max_frames))
        frames_cap = max(MIN_FRAMES, int(FRAME_BYTES // max(1, 8 * context.count)))
        self.record_every = max(every, math.ceil(self.max_steps / frames_cap))
        self.paths = PathMonitor()
        self.collisions = CollisionMonitor()
        self.goals = GoalMonitor()
        self.recorder = RecorderMonitor(self.paths, self.collisions, self.goals, record_every=self.record_every,
                                        n_obstacles=n_obstacles, density_kind=strategy.structural_density)
        self.extra_monitors = list(monitors or [])
        self.seed_: int | None = None
        self.one_blas_ = OneBlasThread()

    @classmethod
    def from_scenario(cls, scenario, strategy: Strategy, *, world: World | None = None,
                      sensors: SensorModel | None = None, dynamics=None, max_frames: int = 1000,
                      monitors: list[Monitor] | None = None) -> Mission:
        """A simulated mission of ``scenario`` (``run.max_time``, ``run.record_every``)."""
        plant = SimulatedPlant(scenario, world=world, sensors=sensors, dynamics=dynamics)
        context = MissionContext.from_scenario(scenario, strategy.command_kind, **plant.estimate_errors())
        return cls(strategy, plant, context, max_time=scenario.run.max_time, record_every=scenario.run.record_every,
                   max_frames=max_frames, monitors=monitors, scenario=scenario,
                   n_obstacles=plant.world.n_obstacles)

    @property
    def monitors(self) -> list[Monitor]:
        """Every monitor, in update order."""
        return [self.paths, self.collisions, self.goals, self.recorder, *self.extra_monitors]

    # ------------------------------------------------------------------ stepping
    def reset(self, seed: int = 0) -> Observation:
        """Start the mission: place the agents, reset the strategy and monitors; the first Observation."""
        self.wall0_ = time.perf_counter()
        self.seed_ = int(seed)
        rng_start, rng_sense, rng_fault, rng_strategy = (
            np.random.default_rng(s) for s in np.random.SeedSequence(self.seed_).spawn(4)
        )
        self.plant.reset(rng_start, rng_sense, rng_fault)
        self.strategy.reset(self.context, rng_strategy)
        for m in self.monitors:
            m.reset(self.context)
        self.clock_ = ReplanClock(self.context.replan_period)
        self.phase_s_ = dict.fromkeys(PHASES, 0.0)
        self.believed_alive_ = np.ones(self.context.count, dtype=bool)
        self.events_: list[Event] = []
        self.plan_: Plan | None = None
        self.reading_: Reading | None = None
        self.obs_: Observation | None = None
        self.done_ = False
        return self.observation

    @property
    def phase_times(self) -> dict[str, float]:
        """Wall seconds spent in each phase of :meth:`step` since :meth:`reset` (:data:`PHASES`)."""
        return dict(self.phase_s_)

    @property
    def done(self) -> bool:
        """True once every working agent has arrived or ``max_time`` has passed."""
        return self.done_

    @property
    def plan(self) -> Plan | None:
        """The latest Plan."""
        return self.plan_

    @property
    def observation(self) -> Observation:
        """What the controllers see now; sensed when first asked for after a step."""
        if self.obs_ is None:
            self.obs_ = self._observe()
        return self.obs_

    def _observe(self) -> Observation:
        leaders = self.plan_.leaders if self.plan_ is not None else None
        reading, events = self.plant.sense(leaders, with_ids=self.plant.steps % self.record_every == 0)
        for ev in events:
            self._plant_event(ev.stamped(self.plant.t))
        self.reading_ = reading
        state = self.plant.state()
        return Observation(
            t=self.plant.t,
            positions=state.positions,
            velocities=state.velocities,
            headings=state.headings,
            alive=self.believed_alive_,
            ranges=reading.ranges,
            hit_points=reading.hit_points,
            targets=self.context.targets,
            ray_angles=reading.angles,
        )

    def _plant_event(self, ev: Event) -> None:
        """Record a plant's event; a robot fleet's lost or re-admitted robots change ``alive``."""
        self.events_.append(ev)
        if isinstance(ev, LinkLost | Readmitted) and len(ev.agents):
            rows = np.asarray(ev.agents, dtype=np.int64)
            self.believed_alive_ = self.believed_alive_.copy()
            self.believed_alive_[rows] = isinstance(ev, Readmitted)
            if isinstance(ev, LinkLost):
                self.strategy.notice_failures(rows)
            else:
                self.strategy.notice_recoveries(rows)

    def step(self) -> StepInfo:
        """One plant step: replan if the controller clock says so, act, apply, update the monitors.

        BLAS runs on one thread inside the step, where numba's threaded
        kernels hold the cores (:class:`~swarmshape.accel.OneBlasThread`).
        """
        if self.done_:
            raise RuntimeError("Mission.step() after the mission is done; call reset()")
        with self.one_blas_():
            return self._step()

    def _step(self) -> StepInfo:
        n_events = len(self.events_)
        clock, spent = time.perf_counter, self.phase_s_
        t0 = clock()
        obs = self.observation
        t1 = clock()
        replanned = self.clock_.due(obs.t, self.plan_ is None)
        if replanned:
            self._replan(obs)
        t2 = clock()
        cmd = self._command(obs)
        self.strategy.observe_command(obs, cmd)
        t3 = clock()
        self.plant.apply(cmd, self.strategy.command_kind)
        truth = self.plant.truth()
        self.obs_ = None
        t4 = clock()
        recording = 0.0
        for m in self.monitors:
            if m is self.recorder:
                r0 = clock()
                m.update(truth, self.plan_, self.reading_)
                recording = clock() - r0
            else:
                m.update(truth, self.plan_, self.reading_)
        t5 = clock()
        for phase, dt in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4 - recording, recording),
                             strict=True):
            spent[phase] += dt
        self.done_ = self.goals.done or self.plant.steps >= self.max_steps
        return StepInfo(truth.step, truth.t, replanned, tuple(self.events_[n_events:]), self.done_,
                        self.goals.reached_fraction)

    def _replan(self, obs: Observation) -> None:
        """``strategy.plan``; its events are stamped, and detected failures leave ``alive``."""
        self.plan_ = self.strategy.plan(obs)
        self.clock_.advance()
        for ev in self.plan_.events:
            ev = ev.stamped(obs.t)
            self.events_.append(ev)
            if isinstance(ev, FailureDetected) and len(ev.agents):
                self.believed_alive_ = self.believed_alive_.copy()
                self.believed_alive_[np.asarray(ev.agents, dtype=np.int64)] = False

    def _command(self, obs: Observation) -> np.ndarray:
        cmd = np.asarray(self.strategy.act(obs, self.plan_), dtype=float)
        n = self.context.count
        if cmd.shape != (n, 2) or not np.all(np.isfinite(cmd)):
            raise SimulationError(
                f"strategy {self.strategy.name!r} returned a command of shape {cmd.shape} "
                f"with {int(np.sum(~np.isfinite(cmd)))} non-finite values at t={obs.t:.2f}"
            )
        return cmd

    # ------------------------------------------------------------------ result
    def result(self) -> RunResult:
        """The run so far: summary, per-frame metrics, frames and events."""
        series = self.recorder.recorder.timeseries()
        frames = self.recorder.recorder.frames()
        summary = self._summary(series, frames)
        summary["wall_time"] = round(time.perf_counter() - self.wall0_, 4)
        world = getattr(self.plant, "world", None)
        return RunResult(
            summary=summary,
            timeseries=series,
            frames=frames,
            events=[e.to_dict() for e in self.events_],
            scenario=self.scenario,
            world_polygons=[p.copy() for p in world.static_polygons] if world is not None else None,
            moving_shapes=([m.base.copy() for m in world.moving] or None) if world is not None else None,
            path_lengths=self.paths.path,
            occupancy=self.strategy.shared_map(),
            estimates=self.plant.estimates(),
        )

    def _summary(self, series, frames: dict) -> dict:
        """``summary.json``: the run-directory contract's keys, the monitors' and the strategy's figures."""
        working = self.goals.working
        path = self.paths.path
        kind = self.strategy.structural_density
        name = self.scenario.name if self.scenario is not None else "mission"
        summary = {
            "scenario": name,
            "strategy": self.strategy.name,
            "agents": self.context.count,
            "seed": self.seed_,
            "success": self.goals.mission_time is not None,
            "reached_fraction": self.goals.reached_fraction,
            "mission_time": self.goals.mission_time,
            **self.goals.summary(),
            "steps": self.plant.steps,
            "sim_time": round(self.plant.t, 9),
            "wall_time": None,
            **self.collisions.summary(),
            "structural_density_mean": _mean(series, f"structural_density_{kind.replace('.', '_')}"),
            "structural_density_kind": f"Eq. {kind}",
            "structural_density_4_50_mean": _mean(series, "structural_density_4_50"),
            "structural_density_5_13_mean": _mean(series, "structural_density_5_13"),
            "structural_density_6_25_mean": _mean(series, "structural_density_6_25"),
            "cohesion_index_mean": _mean(series, "cohesion_index"),
            "cohesion_index_cov": M.coefficient_of_variation(series["cohesion_index"]) if len(series) else None,
            "formation_error_7_1_mean": _mean(series, "formation_error_7_1"),
            "tvi": M.travel_variance_index(path[working]) if np.any(working) else None,
            "path_length_mean": float(path[working].mean()) if np.any(working) else None,
            "failed_agents": int((~working).sum()),
            # how far the working agents moved in the run's last 10 s (recorded frames)
            "motion_last_10s_mean": M.recent_motion(frames["t"], frames["positions"], working, FINAL_MOTION_WINDOW),
            "failures_detected": int((~self.believed_alive_).sum()),
            **count_events(self.events_),
            "region_area_mean": _mean(series, "region_area"),
            "region_area_final": _last(series, "region_area"),
            "region_area_cov": (M.coefficient_of_variation(series["region_area"])
                                if "region_area" in series and series["region_area"].notna().any() else None),
        }
        summary.update(self.strategy.report())
        for m in self.extra_monitors:
            summary.update(m.summary())
        return {k: _clean(v) for k, v in summary.items()}


#: Seconds over which ``motion_last_10s_mean`` measures the working agents' displacement at the end of a run.
FINAL_MOTION_WINDOW = 10.0


def _mean(series, col: str):
    if col not in series or len(series) == 0:
        return None
    v = series[col].to_numpy(dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if len(v) else None


def _last(series, col: str):
    if col not in series or len(series) == 0:
        return None
    v = float(series[col].iloc[-1])
    return v if math.isfinite(v) else None


def _clean(v):
    """JSON-friendly scalars: numpy → python, NaN/inf → None, floats rounded to 12 digits."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        if not math.isfinite(v):
            return None
        return float(f"{v:.12g}")
    return v
