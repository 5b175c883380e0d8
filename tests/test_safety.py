"""The safety filter when commands act late and positions are estimates (a robot fleet's plant)."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest

from swarmshape.control.safety import (
    BARRIER_RATE,
    ERROR_SDS,
    SafetyFilter,
    delayed_barrier_rate,
    min_separation,
)


def _gap_at_the_barrier(a: float, delay: int, steps: int = 400) -> np.ndarray:
    """``g[k+1] = g[k] - a g[k-delay]``: a gap closed at the barrier's limit by late commands."""
    g = [1.0] * (delay + 1)
    for _ in range(steps):
        g.append(g[-1] - a * g[-1 - delay])
    return np.array(g)


def test_the_barrier_rate_without_delay_is_the_default():
    assert delayed_barrier_rate(0.0) == BARRIER_RATE
    assert delayed_barrier_rate(1.0) == pytest.approx(0.25)
    assert delayed_barrier_rate(2.0) == pytest.approx(4.0 / 27.0)
    rates = [delayed_barrier_rate(d) for d in np.linspace(0.0, 6.0, 25)]
    assert all(b <= a + 1e-15 for a, b in zip(rates, rates[1:], strict=False))


@pytest.mark.parametrize("delay", [1, 2, 3, 4])
def test_at_the_delayed_rate_a_gap_never_crosses_zero_and_at_the_default_it_does(delay):
    safe = _gap_at_the_barrier(delayed_barrier_rate(delay), delay)
    assert np.all(safe > 0.0) and safe[-1] < 0.05  # it still closes to the separation
    assert np.any(_gap_at_the_barrier(BARRIER_RATE, delay) < 0.0)


def _head_on(delay_steps: int, told: bool, dt: float = 0.05, steps: int = 120) -> float:
    """Two agents driven at each other at full speed; commands act ``delay_steps`` late.

    Returns the smallest centre distance over the run divided by two body radii.
    """
    r, vmax = 5.0, 20.0
    f = SafetyFilter(body_radius=r, max_speed=vmax, dt=dt, command_delay=delay_steps * dt if told else 0.0)
    x = np.array([[0.0, 0.0], [60.0, 0.0]])
    v = np.zeros((2, 2))
    queue = deque([np.zeros((2, 2))] * delay_steps)
    no_hits = np.full((2, 1, 2), np.nan)
    closest = np.inf
    for _ in range(steps):
        wanted = np.array([[vmax, 0.0], [-vmax, 0.0]])
        queue.append(f(x, wanted, v, no_hits))
        v = queue.popleft()
        x = x + v * dt
        closest = min(closest, float(np.linalg.norm(x[1] - x[0])))
    return closest / (2.0 * r)


@pytest.mark.parametrize("delay", [2, 4])
def test_late_commands_keep_agents_apart_only_when_the_filter_is_told_the_delay(delay):
    assert _head_on(delay, told=False) < 1.0  # bodies overlap
    assert _head_on(delay, told=True) >= 1.0
    assert _head_on(0, told=False) >= 1.0


def test_a_position_error_widens_the_separation_and_the_obstacle_distance():
    plain = SafetyFilter(body_radius=5.0, max_speed=20.0, dt=0.05)
    noisy = SafetyFilter(body_radius=5.0, max_speed=20.0, dt=0.05, position_error=0.5)
    assert noisy.min_separation == pytest.approx(plain.min_separation + ERROR_SDS * math.sqrt(2.0) * 0.5)
    assert noisy.min_separation == pytest.approx(min_separation(5.0, 0.5))
    assert noisy.obstacle_distance == pytest.approx(plain.obstacle_distance + ERROR_SDS * 0.5)
    assert noisy.gamma == plain.gamma


def test_the_neighbour_list_reaches_the_braking_distance_of_a_slow_barrier():
    f = SafetyFilter(body_radius=5.0, max_speed=20.0, dt=0.05, command_delay=0.2)
    assert f.neighbors.cutoff >= f.min_separation + 2.0 * 20.0 / f.gamma - 1e-9


def test_a_fleet_plant_allows_for_its_link_latency_its_robot_loop_and_its_camera_noise():
    pytest.importorskip("msgpack")
    from swarmshape.fleet.clock import FleetClock
    from swarmshape.fleet.config import parse_fleet
    from swarmshape.fleet.launch import scenario_body, simulated_fleet
    from swarmshape.fleet.plant import FleetPlant
    from swarmshape.fleet.robot import BODY_STEP
    from swarmshape.scenarios import load_scenario

    sc = load_scenario("ch7-case1-open")
    data = simulated_fleet(sc.swarm.count, latency=0.1, jitter=0.02, body=scenario_body(sc))
    fleet = parse_fleet(data, "fleet")
    plant = FleetPlant(sc, fleet, link=None, clock=FleetClock())
    errors = plant.estimate_errors()
    assert errors["command_delay"] == pytest.approx(0.12 + BODY_STEP)
    assert errors["position_error"] == pytest.approx(fleet.camera.position_noise * sc.units_per_metre)


def test_the_latency_harness_plant_acts_late_and_tells_the_strategy(tiny_scenario_dict):
    """experiments/latency_contacts.py's plant: commands wait in a queue; the context carries the allowance."""
    import importlib.util
    from pathlib import Path

    from swarmshape.config import parse_scenario
    from swarmshape.runtime import MissionContext

    path = Path(__file__).resolve().parents[1] / "experiments" / "latency_contacts.py"
    spec = importlib.util.spec_from_file_location("latency_contacts", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    tiny_scenario_dict["swarm"]["dynamics"] = "single_integrator"
    sc = parse_scenario(tiny_scenario_dict)
    plant = mod.LatePlant(sc, delay=2, noise=0.0, rng=np.random.default_rng(0))
    plant.reset(*(np.random.default_rng(s) for s in range(3)))
    x0 = plant.truth().positions.copy()
    push = np.tile([0.5, 0.0], (sc.swarm.count, 1))
    for _ in range(2):
        plant.apply(push, "velocity")
    np.testing.assert_allclose(plant.truth().positions, x0)  # the first two steps ran the standing command
    plant.apply(push, "velocity")
    assert np.all(plant.truth().positions[:, 0] > x0[:, 0])
    ctx = MissionContext.from_scenario(sc, "velocity", **plant.estimate_errors())
    assert ctx.command_delay == pytest.approx(2 * sc.run.dt) and ctx.position_error == 0.0
