"""A swarm that cannot split tours the targets of a ``targets: all`` mission; the time limit counts the tour."""

import math

import numpy as np
import pytest

from swarmshape import Simulation
from swarmshape.config import parse_scenario
from swarmshape.control.tour import TargetTour, next_stop, target_costs, tour_needed
from swarmshape.maps import generate
from swarmshape.maps.passable import check_passable, shortest_tour
from swarmshape.metrics import sub_swarm_size, targets_reached_now


def test_a_tour_is_needed_only_for_every_one_of_two_targets_or_more():
    assert tour_needed("all", 2) and tour_needed("all", 4)
    assert not tour_needed("all", 1) and not tour_needed("any", 3)


def test_the_next_stop_is_the_cheapest_target_not_yet_visited():
    costs = np.array([5.0, 1.0, 3.0, np.inf])
    assert next_stop(costs, np.array([False, False, False, False])) == 1
    assert next_stop(costs, np.array([False, True, False, False])) == 2
    assert next_stop(costs, np.array([False, True, True, False])) == 0
    assert next_stop(costs, np.array([True, True, True, False])) == 3  # unreachable now, but the one left
    assert next_stop(costs, np.ones(4, dtype=bool)) == 1  # all visited: the nearest, where the swarm stays


def test_a_sub_swarm_is_a_quarter_of_an_equal_share_and_at_least_one_agent():
    assert sub_swarm_size(20, 4) == 2 and sub_swarm_size(20, 2) == 3 and sub_swarm_size(1, 5) == 1
    targets = np.array([[0.0, 0.0], [10.0, 0.0]])
    pos = np.array([[0.5, 0.0], [0.0, 0.5], [0.2, 0.2], [9.0, 0.0], [30.0, 0.0], [31.0, 0.0]])
    # 6 agents, 2 targets: a sub-swarm is 1 agent; both targets have one within 1.5 m
    assert targets_reached_now(pos, targets, 1.5).tolist() == [True, True]
    assert targets_reached_now(pos, targets, 0.9).tolist() == [True, False]


def test_the_tour_keeps_its_stop_until_the_swarm_is_there_then_takes_the_cheapest_left():
    targets = np.array([[0.0, 10.0], [10.0, 10.0], [20.0, 10.0]])
    tour = TargetTour(targets, tolerance=1.0)
    calls = []

    def costs(c):
        calls.append(1)
        return np.linalg.norm(targets - c, axis=1)

    swarm = np.array([[9.0, 0.0], [11.0, 0.0]])
    alive = np.ones(2, dtype=bool)
    assert tour.update(swarm, alive, lambda: costs(swarm.mean(axis=0))).tolist() == [[10.0, 10.0]]
    swarm2 = swarm + [[-8.0, 0.0], [-10.0, 0.0]]  # nearer target 0 now, target 1 not visited yet: kept
    assert tour.update(swarm2, alive, lambda: costs(swarm2.mean(axis=0))).tolist() == [[10.0, 10.0]]
    assert len(calls) == 1
    there = np.array([[10.0, 10.2], [10.0, 9.8]])
    assert tour.update(there, alive, lambda: costs(there.mean(axis=0))).tolist() in ([[0.0, 10.0]], [[20.0, 10.0]])
    assert tour.visited.tolist() == [False, True, False] and len(calls) == 2
    dead = np.array([False, False])  # nobody the controller counts on: nothing is visited
    far = np.array([[0.0, 10.0], [20.0, 10.0]])
    tour.update(far, dead, lambda: costs(far.mean(axis=0)))
    assert tour.visited.tolist() == [False, True, False]


def test_straight_costs_without_a_route():
    assert target_costs(None, np.array([0.0, 0.0]), np.array([[3.0, 4.0], [0.0, 1.0]])).tolist() == [5.0, 1.0]


def test_the_shortest_tour_tries_every_order_and_ends_anywhere():
    # start -> A 10, start -> B 1, A <-> B 10: start, B, A is 11; start, A, B is 20
    d = np.array([[10.0, 1.0], [0.0, 10.0], [10.0, 0.0]])
    assert shortest_tour(d) == pytest.approx(11.0)


def test_the_shortest_tour_of_many_targets_takes_the_nearest_first():
    xs = np.arange(1.0, 10.0)  # nine targets on a line at x = 1..9, the start at 0
    d = np.vstack([np.abs(xs - 0.0), np.abs(xs[:, None] - xs[None, :])])
    assert shortest_tour(d) == pytest.approx(9.0)


def _two_targets(rule):
    return {
        "name": "two", "arena": {"width": 30, "height": 20, "walls": True},
        "targets": [[5, 15], [25, 15]], "goal_tolerance": 2.0, "mission": {"targets": rule},
        "swarm": {"count": 6, "start": {"disc": {"center": [15, 3], "radius": 1.5}}},
    }


def test_the_mission_length_of_every_target_is_the_walk_through_them():
    every = check_passable(parse_scenario(_two_targets("all")))
    one = check_passable(parse_scenario(_two_targets("any")))
    straight = math.hypot(10, 12)
    assert one.mission_length == one.route_length == pytest.approx(straight, rel=0.05)
    assert every.route_length == pytest.approx(straight, rel=0.05)
    assert every.mission_length == pytest.approx(straight + 20.0, rel=0.05)


def test_a_generated_fork_with_a_target_per_lane_is_timed_for_the_tour():
    g = generate("fork", 0, {"lanes": 2, "targets": "each"}, agents=6)
    assert g.check.mission_length > g.check.route_length
    assert g.scenario.run.max_time == pytest.approx(round(4.0 * g.check.mission_length / 1.0, 1))


@pytest.mark.parametrize("strategy", ["ellipse", "apf"])
def test_one_swarm_visits_every_target_of_a_two_lane_fork(strategy):
    runs = []
    for seed in (0, 1, 2):  # three generated forks, a rate over them
        sc = generate("fork", seed, {"lanes": 2, "targets": "each", "lane_length": 6.0}, agents=8,
                      strategy=strategy).scenario
        runs.append(Simulation(sc, strategy, seed=seed).run().summary)
    for s in runs:
        assert s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0
    assert sum(s["success"] and s["targets_reached"] == 2 for s in runs) >= 2


def test_without_the_tour_one_swarm_stays_at_one_target():
    from swarmshape.control import strategies

    sc = generate("fork", 0, {"lanes": 2, "targets": "each", "lane_length": 6.0}, agents=8).scenario
    sc = sc.model_copy(update={"run": sc.run.model_copy(update={"max_time": 120.0})})
    s = Simulation(sc, strategies.make("ellipse", {"tour": False}), seed=0).run().summary
    assert s["targets_reached"] == 1 and not s["success"]


def test_a_batch_refuses_a_world_of_every_target():
    from swarmshape.batch import batch_problems

    sc = parse_scenario(_two_targets("all"))
    assert any(p.startswith("world[0].targets:") for p in batch_problems([sc]))
    assert batch_problems([parse_scenario(_two_targets("any"))]) == []


@pytest.mark.parametrize("strategy", ["ellipse", "polygon", "apf", "split_merge"])
def test_tour_must_be_a_boolean(strategy):
    from swarmshape.control import strategies
    from swarmshape.errors import ParameterError

    with pytest.raises(ParameterError, match="tour"):
        strategies.make(strategy, {"tour": "yes"}, "controller.params")


def test_apf_tells_its_local_controller_the_stop_through_the_plan():
    from swarmshape.runtime import Mission
    from swarmshape.sim import make_strategy

    for rule, touring in (("all", True), ("any", False)):
        sc = parse_scenario(_two_targets(rule))
        mission = Mission.from_scenario(sc, make_strategy(sc, "apf"))
        mission.reset(0)
        mission.step()
        aim = mission.plan.aim
        if touring:
            assert aim is not None and any(np.allclose(aim, t) for t in sc.targets)
        else:
            assert aim is None


def test_a_swarm_too_small_to_split_once_per_lane_still_reaches_every_target():
    # 6 agents and sub-swarms of at least 3: two groups for three lanes; the group whose target was
    # reached takes over the one nobody was given
    runs = []
    for seed in (0, 1, 2):
        sc = generate("fork", seed, {"lanes": 3, "targets": "each", "lane_length": 6.0}, agents=6,
                      strategy="split_merge").scenario
        runs.append(Simulation(sc, "split_merge", seed=seed).run().summary)
    for s in runs:
        assert s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0
    assert sum(s["success"] and s["targets_reached"] == 3 for s in runs) >= 2
