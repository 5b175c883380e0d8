"""Per-step cost of the steppable runtime against the inline loop it replaced, side by side.

Usage::

    python benchmarks/bench_loop.py                    # N = 100, 1000; 300 steps; 3 rounds
    python benchmarks/bench_loop.py --agents 1000 --steps 200 --rounds 5

The world of ``bench_step.py`` (200 x 200 m, 1,044 segments, a moving
obstacle) with a start disc for N agents and the ``apf`` strategy. Each round
runs the same mission twice, alternating which goes first: once through
``Mission.step()`` (plant, controller clock, monitors) and once through
``inline_loop``, the former ``Simulation.run`` body kept here as the
reference (sensing, faults, replanning, acting, the resolver, collision and
goal accounting and the recorder written out in one function). Both must
give the same summary; the table gives the median milliseconds per step of
each over all rounds, their ratio, and the range of the ratio round by
round (the machine's own noise).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from bench_step import build

from swarmshape import metrics as M
from swarmshape.config import parse_scenario
from swarmshape.control import Observation
from swarmshape.control.apf import APFStrategy
from swarmshape.faults import FaultInjector
from swarmshape.neighbors import NeighborList
from swarmshape.record import Recorder
from swarmshape.runtime import Mission, MissionContext
from swarmshape.start import start_positions
from swarmshape.world import AgentState, SensorModel, World, make_dynamics, resolve_motion


def scenario_for(n: int, steps: int):
    sc, *_ = build(n)
    data = sc.model_dump(mode="python", exclude_none=True)
    data["swarm"]["start"] = {"disc": {"center": [100.0, 100.0], "radius": 0.75 * math.sqrt(n) + 2}}
    data["obstacles"] = [o for o in data["obstacles"] if "moving" in o or _clear_of_start(o, n)]
    data["run"] = {"dt": 0.05, "replan_period": 0.25, "max_time": steps * 0.05}
    return parse_scenario(data)


def _clear_of_start(o, n) -> bool:
    shape = o.get("circle") or o.get("rectangle")
    c = np.asarray(shape.get("center", shape.get("min")), float)
    return float(np.linalg.norm(c - 100.0)) > 0.75 * math.sqrt(n) + 12


def inline_loop(sc, strategy, seed: int, times: list[float]) -> dict:
    """The former ``Simulation.run`` per-step path, written out in one function (the reference)."""
    root = np.random.SeedSequence(seed)
    rng_start, rng_sense, rng_fault, rng_strategy = (np.random.default_rng(s) for s in root.spawn(4))
    n = sc.swarm.count
    sw = sc.swarm
    world = World(sc, reach=max(sc.sensors.range_max, sw.max_speed * sc.run.dt + sw.body_radius))
    sensors, dynamics = SensorModel.from_config(sc.sensors), make_dynamics(sw)
    pos = start_positions(sc, world, rng_start)
    targets = np.asarray(sc.targets, dtype=float)
    state = AgentState(pos.copy(), np.zeros((n, 2)), np.full(n, np.arctan2(*(targets[0] - pos.mean(axis=0))[::-1])))
    strategy.reset(MissionContext.from_scenario(sc, strategy.command_kind), rng_strategy)
    faults = FaultInjector(list(sc.faults), n, rng_fault)
    dt, body_r = sc.run.dt, sw.body_radius
    max_steps = int(math.ceil(sc.run.max_time / dt - 1e-9))
    record_every = max(1, math.ceil(max_steps / 1000))
    recorder = Recorder(n=n, r_s=sw.repulsion_radius, n_obstacles=world.n_obstacles,
                        density_kind=strategy.structural_density)
    alive, plan, next_replan = np.ones(n, dtype=bool), None, 0.0
    path, obstacle_collisions, agent_collisions, min_dist, close_nl = np.zeros(n), 0, 0, math.inf, None
    for step in range(max_steps):
        t0 = time.perf_counter()
        t = step * dt
        faults.apply(t, plan.leaders if plan is not None else None)
        reading = sensors.sense(world, state.positions, state.headings, rng_sense, faults.sensor_ok,
                                with_ids=step % record_every == 0)
        obs = Observation(t, state.positions, state.velocities, state.headings, alive, reading.ranges,
                          reading.hit_points, targets, reading.angles)
        if plan is None or t >= next_replan - 1e-9:
            plan = strategy.plan(obs)
            next_replan += sc.run.replan_period
        cmd = np.asarray(strategy.act(obs, plan), dtype=float)
        strategy.observe_command(obs, cmd)
        intended = dynamics.intend(state, cmd, strategy.command_kind, dt)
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
        path += np.sqrt(moved[:, 0] * moved[:, 0] + moved[:, 1] * moved[:, 1])
        state = AgentState(new_pos, vel, intended.headings)
        world.step(dt)
        obstacle_collisions += int(world.overlap(state.positions, body_r, static=False).sum())
        if not math.isfinite(min_dist):
            min_dist = M.min_pair_distance(state.positions)
        bound = max(min_dist, 2 * body_r) if math.isfinite(min_dist) else 2 * body_r
        if close_nl is None or bound > close_nl.cutoff:
            close_nl = NeighborList(bound, skin=max(bound, 0.2))
        _, _, _, d2 = close_nl.pairs(state.positions)
        close_d = np.sqrt(d2[d2 <= bound * bound])
        if len(close_d):
            min_dist = min(min_dist, float(close_d.min()))
            agent_collisions += int(np.count_nonzero(close_d < 2 * body_r))
        reached = M.at_a_target(state.positions, targets, sc.goal_tolerance)
        working = faults.actuator_ok
        done = bool(np.any(working)) and bool(np.all(reached[working]))
        if step % record_every == 0 or done:
            recorder.record((step + 1) * dt, state, plan, reading, path, working, reached,
                            obstacle_collisions, agent_collisions, world)
        times.append(time.perf_counter() - t0)
        if done:
            break
    return {"obstacle_collisions": obstacle_collisions, "agent_collisions": agent_collisions,
            "path_length_mean": float(path.mean())}


def mission_loop(sc, strategy, seed: int, times: list[float]) -> dict:
    mission = Mission.from_scenario(sc, strategy)
    mission.reset(seed)
    while not mission.done:
        t0 = time.perf_counter()
        mission.step()
        times.append(time.perf_counter() - t0)
    s = mission.result().summary
    return {k: s[k] for k in ("obstacle_collisions", "agent_collisions", "path_length_mean")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--agents", type=int, nargs="*", default=[100, 1000])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    print(f"{'N':>6} {'inline ms/step':>15} {'Mission ms/step':>16} {'ratio':>7} {'round ratios':>24}")
    for n in args.agents:
        sc = scenario_for(n, args.steps)
        t_inline: list[float] = []
        t_mission: list[float] = []
        ratios = []
        for r in range(args.rounds):
            ti: list[float] = []
            tm: list[float] = []
            order = [(inline_loop, ti), (mission_loop, tm)]
            out = [f(sc, APFStrategy(safety=False), 0, ts) for f, ts in (order if r % 2 == 0 else order[::-1])]
            a, b = out if r % 2 == 0 else out[::-1]
            if {k: round(v, 9) for k, v in a.items()} != {k: round(v, 9) for k, v in b.items()}:
                raise SystemExit(f"the loops disagree: {a} vs {b}")
            ratios.append(float(np.median(tm) / np.median(ti)))
            t_inline += ti
            t_mission += tm
        mi, mm = 1e3 * float(np.median(t_inline)), 1e3 * float(np.median(t_mission))
        spread = f"{min(ratios):.3f}-{max(ratios):.3f}"
        print(f"{n:>6} {mi:>15.3f} {mm:>16.3f} {mm / mi:>7.3f} {spread:>24}")


if __name__ == "__main__":
    main()
