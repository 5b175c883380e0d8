"""The simulation loop: sense → plan (every replan period) → act → integrate.

:class:`Simulation` wires a validated scenario to a strategy, a world, a
sensor model and a dynamics model (all passed in or built from the scenario)
and returns a :class:`~swarmshape.record.RunResult`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from . import metrics as M
from .config import Scenario
from .control import Observation, Plan, Strategy, strategies
from .errors import ParameterError, ScenarioError, SwarmshapeError
from .faults import FaultInjector
from .neighbors import NeighborList
from .record import Recorder, RunResult
from .start import start_positions
from .world import AgentState, SensorModel, World, make_dynamics, resolve_motion

__all__ = ["Simulation", "SimulationError", "run_scenario", "make_strategy"]


class SimulationError(SwarmshapeError):
    """A strategy produced an unusable command (wrong shape, NaN)."""


def make_strategy(scenario: Scenario, name: str | None = None) -> Strategy:
    """Instantiate the scenario's strategy (or ``name``) with ``controller.params``.

    Parameters given for another strategy are not carried over: when ``name``
    differs from ``controller.kind`` the strategy gets its defaults.
    """
    kind = name or scenario.controller.kind
    params = scenario.controller.params if kind == scenario.controller.kind else {}
    try:
        strategy = strategies.make(kind, params, where="controller.params", validate=False)
    except ScenarioError as err:
        if kind not in strategies:
            raise ScenarioError(f"controller.kind: {err.problems[0]}") from None
        raise
    check_strategy(strategy, scenario)
    return strategy


def check_strategy(strategy: Strategy, scenario: Scenario) -> None:
    """Raise :class:`ParameterError` for parameters invalid alone or with this scenario."""
    problems = list(strategy.validate()) + list(strategy.validate_for(scenario))
    if problems:
        raise ParameterError([f"controller.params.{p}" for p in dict.fromkeys(problems)])


class Simulation:
    """One run of a scenario with a strategy.

    Parameters
    ----------
    scenario
        Validated scenario.
    strategy
        A strategy instance or registry name; default ``controller.kind``.
    seed
        Run seed; default ``scenario.seed``. Child generators for placement,
        sensing, faults and the strategy are spawned from it.
    world, sensors, dynamics
        Components; built from the scenario when not given.
    max_frames
        Recording budget: frames are decimated to at most this many.
    progress
        ``callback(step, max_steps, t, reached_fraction)`` called every ~0.5 s.
    """

    def __init__(
        self,
        scenario: Scenario,
        strategy: Strategy | str | None = None,
        *,
        seed: int | None = None,
        world: World | None = None,
        sensors: SensorModel | None = None,
        dynamics=None,
        max_frames: int = 1000,
        progress: Callable[[int, int, float, float], None] | None = None,
    ):
        self.scenario = scenario
        if isinstance(strategy, Strategy):
            check_strategy(strategy, scenario)
            self.strategy = strategy
        else:
            self.strategy = make_strategy(scenario, strategy)
        self.seed = scenario.seed if seed is None else int(seed)
        sw = scenario.swarm
        step_travel = sw.max_speed * scenario.run.dt
        reach = max(scenario.sensors.range_max, step_travel + sw.body_radius)
        self.world = world if world is not None else World(scenario, reach=reach)
        self.sensors = sensors if sensors is not None else SensorModel.from_config(scenario.sensors)
        self.dynamics = dynamics if dynamics is not None else make_dynamics(sw)
        self.max_frames = max_frames
        self.progress = progress

    def run(self) -> RunResult:
        """Run until every working agent reached a target or ``max_time``."""
        sc = self.scenario
        wall0 = time.perf_counter()
        root = np.random.SeedSequence(self.seed)
        rng_start, rng_sense, rng_fault, rng_strategy = (np.random.default_rng(s) for s in root.spawn(4))
        n = sc.swarm.count
        world = self.world
        pos = start_positions(sc, world, rng_start)
        targets = np.asarray(sc.targets, dtype=float)
        heading0 = np.arctan2(*(targets[0] - pos.mean(axis=0))[::-1])
        state = AgentState(pos.copy(), np.zeros((n, 2)), np.full(n, heading0))
        strategy = self.strategy
        strategy.reset(sc, rng_strategy)
        faults = FaultInjector(list(sc.faults), n, rng_fault)
        dt = sc.run.dt
        max_steps = int(math.ceil(sc.run.max_time / dt - 1e-9))
        record_every = sc.run.record_every or max(1, math.ceil(max_steps / self.max_frames))
        frames_cap = max(50, int(2e8 // max(1, 8 * n)))
        record_every = max(record_every, math.ceil(max_steps / frames_cap))
        body_r = sc.swarm.body_radius
        r_s = sc.swarm.repulsion_radius
        tol = sc.goal_tolerance
        recorder = Recorder(
            n=n, r_s=r_s, n_obstacles=world.n_obstacles, density_kind=strategy.structural_density
        )
        believed_alive = np.ones(n, dtype=bool)
        events: list[dict] = []
        plan: Plan | None = None
        next_replan = 0.0
        path = np.zeros(n)
        obstacle_collisions = 0
        agent_collisions = 0
        min_dist = math.inf
        mission_time = None
        reached = np.zeros(n, dtype=bool)
        last_progress = time.perf_counter()
        step = 0
        t = 0.0
        reading = None
        close_nl: NeighborList | None = None  # pairs closer than the running minimum distance

        def goal_status(p: np.ndarray) -> np.ndarray:
            return M.at_a_target(p, targets, tol)

        for step in range(max_steps):
            t = step * dt
            leaders = plan.leaders if plan is not None else None
            events.extend(faults.apply(t, leaders))
            reading = self.sensors.sense(
                world, state.positions, state.headings, rng_sense, faults.sensor_ok,
                with_ids=step % record_every == 0,
            )
            obs = Observation(
                t=t,
                positions=state.positions,
                velocities=state.velocities,
                headings=state.headings,
                alive=believed_alive,
                ranges=reading.ranges,
                hit_points=reading.hit_points,
                targets=targets,
                ray_angles=reading.angles,
            )
            if plan is None or t >= next_replan - 1e-9:
                plan = strategy.plan(obs)
                next_replan += sc.run.replan_period
                for ev in plan.events:
                    ev = dict(ev)
                    ev.setdefault("t", round(t, 9))
                    events.append(ev)
                    if ev.get("kind") == "failure_detected" and "agents" in ev:
                        believed_alive = believed_alive.copy()
                        believed_alive[np.asarray(ev["agents"], dtype=np.int64)] = False
            cmd = np.asarray(strategy.act(obs, plan), dtype=float)
            if cmd.shape != (n, 2) or not np.all(np.isfinite(cmd)):
                raise SimulationError(
                    f"strategy {strategy.name!r} returned a command of shape {cmd.shape} "
                    f"with {int(np.sum(~np.isfinite(cmd)))} non-finite values at t={t:.2f}"
                )
            intended = self.dynamics.intend(state, cmd, strategy.command_kind, dt)
            stopped = ~faults.actuator_ok
            if np.any(stopped):
                intended.positions[stopped] = state.positions[stopped]
                intended.velocities[stopped] = 0.0
                intended.headings[stopped] = state.headings[stopped]
            new_pos, blocked = resolve_motion(world, state.positions, intended.positions, body_r, dt)
            vel = intended.velocities
            if np.any(blocked):
                vel = vel.copy()
                vel[blocked] = (new_pos[blocked] - state.positions[blocked]) / dt
            moved = new_pos - state.positions
            path += np.sqrt(moved[:, 0] * moved[:, 0] + moved[:, 1] * moved[:, 1])  # = np.linalg.norm(axis=1)
            state = AgentState(new_pos, vel, intended.headings)
            world.step(dt)
            t = (step + 1) * dt

            overlap = world.overlap(state.positions, body_r, static=False)
            obstacle_collisions += int(overlap.sum())
            # only pairs closer than the running minimum, or touching, matter here
            if not math.isfinite(min_dist):
                min_dist = M.min_pair_distance(state.positions)
            bound = max(min_dist, 2 * body_r) if math.isfinite(min_dist) else 2 * body_r
            if close_nl is None or bound > close_nl.cutoff:
                # the bound only shrinks, so one list serves; a skin as wide as
                # the bound keeps rebuilds (a KD-tree each) rare
                close_nl = NeighborList(bound, skin=max(bound, 0.2))
            _, _, _, close_d2 = close_nl.pairs(state.positions)
            close_d = np.sqrt(close_d2[close_d2 <= bound * bound])
            if len(close_d):
                min_dist = min(min_dist, float(close_d.min()))
                agent_collisions += int(np.count_nonzero(close_d < 2 * body_r))
            reached = goal_status(state.positions)
            working = faults.actuator_ok
            done = bool(np.any(working)) and bool(np.all(reached[working]))
            if step % record_every == 0 or done:
                recorder.record(
                    t, state, plan, reading, path, working, reached,
                    obstacle_collisions, agent_collisions, world,
                )
            if done:
                mission_time = t
                break
            if self.progress is not None and time.perf_counter() - last_progress > 0.5:
                last_progress = time.perf_counter()
                self.progress(step + 1, max_steps, t, float(reached[working].mean()) if np.any(working) else 0.0)

        steps = step + 1
        working = faults.actuator_ok
        reached_fraction = float(reached[working].mean()) if np.any(working) else 0.0
        success = mission_time is not None
        series = recorder.timeseries()
        kind = strategy.structural_density
        summary = {
            "scenario": sc.name,
            "strategy": strategy.name,
            "agents": n,
            "seed": self.seed,
            "success": success,
            "reached_fraction": reached_fraction,
            "mission_time": mission_time,
            "steps": steps,
            "sim_time": round(t, 9),
            "wall_time": None,
            "obstacle_collisions": obstacle_collisions,
            "agent_collisions": agent_collisions,
            "min_agent_distance": None if not math.isfinite(min_dist) else min_dist,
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
            "failures_detected": int((~believed_alive).sum()),
            "splits": sum(1 for e in events if e.get("kind") == "split"),
            "merges": sum(1 for e in events if e.get("kind") == "merge"),
            "formation_switches": sum(1 for e in events if e.get("kind") == "formation_switched"),
            "region_area_mean": _mean(series, "region_area"),
            "region_area_final": _last(series, "region_area"),
            "region_area_cov": M.coefficient_of_variation(series["region_area"]) if "region_area" in series and series["region_area"].notna().any() else None,
        }
        summary.update(strategy.report())
        summary = {k: _clean(v) for k, v in summary.items()}
        wall = time.perf_counter() - wall0
        summary["wall_time"] = round(wall, 4)
        return RunResult(
            summary=summary,
            timeseries=series,
            frames=recorder.frames(),
            events=events,
            scenario=sc,
            world_polygons=[p.copy() for p in world.static_polygons],
            moving_shapes=[m.base.copy() for m in world.moving] or None,
            path_lengths=path,
        )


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


def run_scenario(scenario: Scenario, strategy: str | Strategy | None = None, seed: int | None = None, **kw) -> RunResult:
    """Convenience: ``Simulation(scenario, strategy, seed=seed, **kw).run()``."""
    return Simulation(scenario, strategy, seed=seed, **kw).run()
