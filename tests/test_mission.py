"""Mission semantics: which targets count, arrival at another swarm size, the start region when rescaled."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmshape.config import parse_scenario
from swarmshape.errors import ScenarioError
from swarmshape.runtime import GoalMonitor, MissionContext, Truth
from swarmshape.scenarios import load_scenario
from swarmshape.sim import Simulation
from swarmshape.start import scale_world, with_agent_count

TARGETS = [[10.0, 30.0], [30.0, 30.0], [50.0, 30.0]]


def _three_targets(rule: str | None = None, count: int = 30) -> dict:
    data = {"name": "three", "arena": {"width": 60, "height": 40}, "targets": TARGETS, "goal_tolerance": 3.0,
            "swarm": {"count": count, "start": {"disc": {"center": [30, 5], "radius": 4}}}}
    if rule is not None:
        data["mission"] = {"targets": rule}
    return data


def _truth(positions: np.ndarray, t: float = 1.0) -> Truth:
    n = len(positions)
    return Truth(step=1, t=t, positions=positions, velocities=np.zeros_like(positions), headings=np.zeros(n),
                 displacement=np.zeros_like(positions), working=np.ones(n, dtype=bool))


def _goals(rule: str | None, count: int = 30) -> GoalMonitor:
    monitor = GoalMonitor()
    monitor.reset(MissionContext.from_scenario(parse_scenario(_three_targets(rule, count))))
    return monitor


def _at(target: int, k: int, rng) -> np.ndarray:
    return np.asarray(TARGETS[target]) + rng.uniform(-1.5, 1.5, (k, 2))


def test_two_or_more_targets_default_to_all_one_target_to_any():
    assert parse_scenario(_three_targets()).targets_rule == "all"
    assert parse_scenario(_three_targets("any")).targets_rule == "any"
    one = _three_targets()
    one["targets"] = TARGETS[:1]
    assert parse_scenario(one).targets_rule == "any"
    with pytest.raises(ScenarioError, match="mission.targets"):
        parse_scenario(_three_targets("most"))


def test_the_whole_swarm_at_one_of_three_targets_is_not_a_success_under_all():
    rng = np.random.default_rng(0)
    monitor = _goals("all")
    monitor.update(_truth(_at(0, 30, rng)), None, None)
    assert monitor.reached_fraction == 1.0 and monitor.targets_reached == 1 and not monitor.done
    relaxed = _goals("any")
    relaxed.update(_truth(_at(0, 30, rng)), None, None)
    assert relaxed.done and relaxed.targets_reached == 1


def test_three_sub_swarms_at_three_targets_succeed():
    rng = np.random.default_rng(1)
    monitor = _goals("all")
    monitor.update(_truth(np.vstack([_at(0, 12, rng), _at(1, 10, rng), _at(2, 8, rng)]), t=7.5), None, None)
    assert monitor.targets_reached == 3 and monitor.done and monitor.mission_time == 7.5
    assert monitor.summary() == {"targets_reached": 3, "targets_total": 3, "mission_targets": "all"}


def test_a_straggler_is_not_a_sub_swarm_but_a_small_group_is():
    rng = np.random.default_rng(2)
    # 30 agents, 3 targets: a sub-swarm is ceil(0.25 * 30 / 3) = 3 agents
    straggler = _goals("all")
    straggler.update(_truth(np.vstack([_at(0, 20, rng), _at(1, 8, rng), _at(2, 2, rng)])), None, None)
    assert straggler.targets_reached == 2 and not straggler.done
    small = _goals("all")
    small.update(_truth(np.vstack([_at(0, 19, rng), _at(1, 8, rng), _at(2, 3, rng)])), None, None)
    assert small.targets_reached == 3 and small.done


def test_a_target_reached_earlier_stays_reached():
    rng = np.random.default_rng(3)
    monitor = _goals("all")
    monitor.update(_truth(np.vstack([_at(0, 10, rng), np.full((20, 2), 5.0)]), t=1.0), None, None)
    monitor.update(_truth(np.vstack([_at(1, 15, rng), _at(2, 15, rng)]), t=2.0), None, None)
    assert monitor.targets_reached == 3 and monitor.done and monitor.mission_time == 2.0


def test_summary_reports_targets_reached():
    data = _three_targets(count=6)
    data["run"] = {"max_time": 0.5}
    s = Simulation(parse_scenario(data), "ellipse", seed=0).run().summary
    assert s["targets_reached"] == 0 and s["targets_total"] == 3 and s["mission_targets"] == "all"
    assert not s["success"]


def test_scale_world_scales_the_start_disc_once():
    sc = load_scenario("ch6-split-rejoin-40")
    n0, disc = sc.swarm.count, sc.swarm.start.disc
    for n in (250, 1000):
        k = math.sqrt(n / n0)
        big = with_agent_count(sc, n, scale=True)
        assert big.swarm.start.disc.radius == pytest.approx(disc.radius * k)
        assert big.swarm.start.disc.center == pytest.approx((disc.center[0] * k, disc.center[1] * k))
        assert big.arena.width == pytest.approx(sc.arena.width * k)
        assert big.goal_tolerance == pytest.approx(sc.goal_tolerance * k)
    assert scale_world(sc, 2.0).swarm.start.disc.radius == pytest.approx(2 * disc.radius)


def test_more_agents_get_a_goal_disc_that_holds_them():
    sc = load_scenario("ch3-open-40")
    assert with_agent_count(sc, 24).goal_tolerance == pytest.approx(sc.goal_tolerance * 2)
    assert with_agent_count(sc, 3).goal_tolerance == sc.goal_tolerance  # never shrinks
    assert with_agent_count(sc, 24, scale_goal=False).goal_tolerance == sc.goal_tolerance


def test_a_goal_tolerance_set_by_the_user_is_kept_when_the_count_changes(tmp_path):
    from swarmshape.experiments import cell_scenario

    cell = {"scenario": "ch3-open-40", "strategy": "apf", "agents": 30, "seed": 0}
    kept, _ = cell_scenario(cell, ["goal_tolerance=7.0"])
    grown, _ = cell_scenario(cell, [])
    assert kept.goal_tolerance == 7.0 and grown.goal_tolerance == pytest.approx(3.0 * math.sqrt(5))


def _packed_disc(n: int, safety: bool, **params) -> dict:
    """``n`` agents packed at the start lattice (r^s apart) in a walled 100 x 100 arena with four static blocks."""
    blocks = [{"rectangle": {"min": [x, y], "max": [x + 3, y + 3]}} for x, y in ((10, 80), (80, 10), (80, 80),
                                                                                 (10, 10))]
    return {"name": "formation", "arena": {"width": 100, "height": 100}, "obstacles": blocks,
            "targets": [[90, 50]], "goal_tolerance": 20.0,
            "swarm": {"count": n, "start": {"disc": {"center": [50, 50], "radius": 18.0}}, "body_radius": 0.25,
                      "repulsion_radius": 1.0, "dynamics": "double_integrator", "max_speed": 1.0, "max_accel": 2.0},
            "controller": {"kind": "apf", "params": {"safety": safety, **params}}, "run": {"max_time": 4.0}}


@pytest.mark.parametrize("seed", [0, 1])
def test_apf_keeps_a_thousand_agents_in_formation_apart(seed):
    s = Simulation(parse_scenario(_packed_disc(1000, safety=True)), seed=seed).run().summary
    assert s["agent_collisions"] == 0 and s["obstacle_collisions"] == 0
    assert s["min_agent_distance"] >= 2 * 0.25


def test_the_pure_apf_model_collapses_a_thousand_agents():
    # Eqs. 3.2-3.5 as printed: no filter, and the attraction at full strength whatever the swarm's size
    s = Simulation(parse_scenario(_packed_disc(1000, safety=False, attraction_agents=None)), seed=0).run().summary
    assert s["agent_collisions"] > 1000 and s["min_agent_distance"] < 0.25
