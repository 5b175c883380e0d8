"""A batch of worlds split into shards in worker processes: the worlds' results of one batch, to rounding."""

import numpy as np
import pytest

from swarmshape.batch import BatchMission
from swarmshape.control import strategies
from swarmshape.errors import ParameterError, ScenarioError
from swarmshape.maps import generate
from swarmshape.runtime import SimulationError
from swarmshape.shards import ShardedBatch, shard_bounds

#: mission seconds of the compared runs: short enough that the tiles' rounding has not grown (tests/test_batch.py)
SECONDS = 5.0
KEYS = ("success", "steps", "targets_reached", "obstacle_collisions", "agent_collisions")


def short(scenario, seconds=SECONDS):
    return scenario.model_copy(update={"run": scenario.run.model_copy(update={"max_time": float(seconds)})})


@pytest.fixture(scope="module")
def worlds():
    return [short(generate(f, seed=s, agents=8, strategy="apf").scenario)
            for f, s in (("funnel", 0), ("field", 1), ("crossing", 2), ("field", 3), ("funnel", 4))]


def test_shard_bounds_split_contiguous_worlds_of_about_equal_agents():
    assert shard_bounds([10] * 6, 2) == [(0, 3), (3, 6)]
    assert shard_bounds([10] * 5, 2) in ([(0, 2), (2, 5)], [(0, 3), (3, 5)])
    assert shard_bounds([100, 1, 1, 1], 2) == [(0, 1), (1, 4)]
    assert shard_bounds([5, 5], 4) == [(0, 1), (1, 2)]
    for counts in ([3, 9, 1, 7, 7, 2, 8], [1] * 13, [50, 1, 1, 1, 1]):
        for k in (1, 2, 3, 5):
            b = shard_bounds(counts, k)
            assert b[0][0] == 0 and b[-1][1] == len(counts) and len(b) == min(k, len(counts))
            assert all(s < e for s, e in b) and all(b[q][1] == b[q + 1][0] for q in range(len(b) - 1))


def test_sharded_worlds_end_as_in_one_batch(worlds):
    seeds = [3, 4, 5, 6, 7]
    one = BatchMission(worlds, strategies.make("apf", {"route": False}))
    one.reset(seeds)
    while not one.done:
        one.step()
    want = one.results()
    with ShardedBatch(worlds, "apf", {"route": False}, workers=2) as sb:
        assert sb.bounds_ == [(0, 3), (3, 5)] and sb.size == 5
        sb.reset(seeds)
        steps = 0
        while not sb.done:
            info = sb.step()
            steps += 1
            assert info.running.shape == (5,) and info.reached_fraction.shape == (5,)
        got = sb.results()
        with pytest.raises(RuntimeError, match="reset"):
            sb.step()
        sb.reset(seeds)  # a second episode on the same shards
        sb.step()
    assert steps == max(r["steps"] for r in want)
    assert [r["seed"] for r in got] == seeds and [r["scenario"] for r in got] == [w.name for w in worlds]
    for a, b in zip(got, want, strict=True):
        assert {k: a[k] for k in KEYS} == {k: b[k] for k in KEYS}
        for key in ("min_agent_distance", "path_length_mean", "reached_fraction"):
            assert np.isclose(a[key], b[key], rtol=0, atol=1e-7), key


def test_bad_shards_are_refused_in_the_callers_process(worlds):
    with pytest.raises(ScenarioError, match="workers"):
        ShardedBatch(worlds, "apf", {"route": False}, workers=0)
    with pytest.raises(ScenarioError, match="workers"):
        ShardedBatch(worlds, "apf", {"route": False}, workers=True)
    with pytest.raises(ParameterError, match="params.no_such"):
        ShardedBatch(worlds, "apf", {"no_such": 1})
    with pytest.raises(ScenarioError, match="scenarios"):
        ShardedBatch([], "apf")


def test_a_shard_that_cannot_build_its_batch_says_why(worlds):
    # worlds of two swarm designs cannot share a batch: the shard's own message comes back, naming the field
    odd = worlds[1].model_copy(update={"run": worlds[1].run.model_copy(update={"dt": 0.1})})
    with pytest.raises(SimulationError, match=r"shard 1 \(worlds 2-3\).*run\.dt"):
        ShardedBatch([worlds[0], worlds[1], worlds[2], odd], "apf", {"route": False}, workers=2)
    with ShardedBatch(worlds[:2], "apf", {"route": False}, workers=2) as sb, \
            pytest.raises(ScenarioError, match="seeds"):
        sb.reset([1])
