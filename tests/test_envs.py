"""The learning environments: PettingZoo's and Gymnasium's own checks, observations and rewards by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env  # noqa: E402
from pettingzoo.test import parallel_api_test, parallel_seed_test  # noqa: E402

from swarmshape.control.base import Observation  # noqa: E402
from swarmshape.envs import SwarmEnv, SwarmParallelEnv  # noqa: E402
from swarmshape.envs.core import (  # noqa: E402
    ObservationLayout,
    RewardWeights,
    agent_observations,
    agent_rewards,
)
from swarmshape.scenarios import builtin_names  # noqa: E402


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_is_a_registered_gymnasium_env_that_passes_check_env(name):
    env = gymnasium.make(f"swarmshape/{name}")
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_scenario_passes_the_parallel_api_test(name):
    parallel_api_test(SwarmParallelEnv(name), num_cycles=20)


@pytest.mark.parametrize("name", ["ch3-open-40", "ch7-case3-dynamic", "ch6-split-rejoin-40"])
def test_the_parallel_env_is_reproducible_from_its_seed(name):
    # the check steps until every agent is done: random actions never arrive, so the episode is cut at 5 s
    parallel_seed_test(lambda: SwarmParallelEnv(name, overrides=["run.max_time=5"]))


def test_an_observation_reads_ranges_neighbours_and_the_goal_as_laid_out():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 3.0]])
    vel = np.array([[0.5, 0.0], [0.0, 0.0], [0.0, -1.0]])
    obs = Observation(t=0.0, positions=pos, velocities=vel, headings=np.zeros(3), alive=np.ones(3, bool),
                      ranges=np.array([[2.0, np.inf], [np.inf, np.inf], [4.0, 1.0]]),
                      hit_points=np.full((3, 2, 2), np.nan), targets=np.array([[10.0, 0.0]]))
    lay = ObservationLayout(rays=2, neighbours=2, neighbour_range=4.0, goal_scale=20.0, max_speed=1.0)
    o = agent_observations(obs, lay, range_max=4.0)
    assert o.shape == (3, lay.size) == (3, 2 + 10 + 3 + 2) and o.dtype == np.float32
    assert o[0, :2].tolist() == [0.5, 1.0]  # 2 m of 4, nothing within range
    # agent 0's nearest neighbour is agent 1, 1 m to +x: present, (0.25, 0), relative velocity (-0.5, 0) / 2
    assert o[0, 2:7] == pytest.approx([1.0, 0.25, 0.0, -0.25, 0.0])
    assert o[0, 7:12] == pytest.approx([1.0, 0.0, 0.75, -0.25, -0.5])  # agent 2, 3 m to +y
    assert o[0, 12:15] == pytest.approx([1.0, 0.0, 10.0 / 20.0])  # the goal: +x, 10 m of 20
    assert o[2, 12:15] == pytest.approx([10 / math.hypot(10, 3), -3 / math.hypot(10, 3), math.hypot(10, 3) / 20])
    assert o[0, 15:] == pytest.approx([0.5, 0.0])
    lone = agent_observations(Observation(t=0.0, positions=pos[:1], velocities=vel[:1], headings=np.zeros(1),
                                          alive=np.ones(1, bool), ranges=obs.ranges[:1],
                                          hit_points=obs.hit_points[:1], targets=obs.targets), lay, 4.0)
    assert np.all(lone[0, 2:12] == 0.0)  # no neighbour: every slot absent


def test_rewards_weigh_progress_arrival_contacts_and_time():
    w = RewardWeights(progress=1.0, arrival=10.0, contact=-5.0, time=-0.01)
    r = agent_rewards(np.array([5.0, 5.0, 5.0]), np.array([4.95, 5.0, 4.9]), np.array([False, False, True]),
                      np.array([False, True, False]), step_reach=0.05, weights=w)
    assert r == pytest.approx([1.0 - 0.01, -5.0 - 0.01, 2.0 + 10.0 - 0.01])
    with pytest.raises(ValueError, match="unknown term"):
        RewardWeights.from_mapping({"progres": 1.0})
    with pytest.raises(ValueError, match="rewards.arrival"):
        RewardWeights.from_mapping({"arrival": float("nan")})


def test_a_scripted_policy_straight_at_the_goal_arrives_and_its_agents_terminate():
    """Three robots in Chapter 7's open arena, each driven at full speed toward the target, over seeds.

    The policy ignores its neighbours, so the packed robots touch on the way: contacts are not weighed here.
    """
    arrived = 0
    for seed in range(3):
        env = SwarmParallelEnv("ch7-case1-open", rewards={"contact": 0.0})
        obs, _ = env.reset(seed=seed)
        vmax = env.core_.max_speed
        total = dict.fromkeys(env.possible_agents, 0.0)
        while env.agents:
            actions = {a: (vmax * obs[a][-5:-3]).astype(np.float32) for a in env.agents}  # along the goal's unit
            obs, rew, term, trunc, _ = env.step(actions)
            for a, r in rew.items():
                total[a] += r
        done = env.core_.arrived_
        arrived += int(done.all())
        assert all(total[a] > 10.0 for a in env.possible_agents)  # progress and arrival outweigh the time term
    assert arrived >= 2


def test_the_centralised_env_sums_the_agents_rewards_and_terminates_when_all_arrive():
    env = SwarmEnv("ch7-case1-open")
    obs, _ = env.reset(seed=0)
    vmax = env.core_.max_speed
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(vmax * obs[:, -5:-3])
        steps += 1
    assert isinstance(reward, float) and steps > 10
    assert terminated != truncated
    if terminated:
        assert info["arrived"] == 3


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="command_kind"):
        SwarmEnv("ch7-case1-open", command_kind="wheels")
    with pytest.raises(ValueError, match="rewards"):
        SwarmParallelEnv("ch7-case1-open", rewards={"speed": 1.0})
    with pytest.raises(ValueError, match="agents"):
        SwarmEnv("ch7-case1-open", agents=0)


def _same_step(a, b, close=1e-5):
    """Two vector steps agree: observations to float32 rounding, rewards, terminations, truncations, infos."""
    assert np.abs(a[0] - b[0]).max() < close
    assert np.allclose(a[1], b[1], atol=1e-6)
    assert (a[2] == b[2]).all() and (a[3] == b[3]).all()
    assert sorted(a[4]) == sorted(b[4])
    for k in ("arrived", "_arrived", "_final_obs"):
        if k in b[4]:
            assert (a[4][k] == b[4][k]).all(), k
    if "final_obs" in b[4]:
        for x, y in zip(a[4]["final_obs"], b[4]["final_obs"], strict=True):
            assert (x is None and y is None) or np.abs(x - y).max() < close


@pytest.mark.parametrize("scenario", ["ch3-open-40", "ch7-case1-open"])
def test_the_vector_env_steps_its_worlds_as_copies_of_the_centralised_env_would(scenario):
    """Against Gymnasium's SyncVectorEnv of SwarmEnv (same-step autoreset), over a time limit and past it."""
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    from swarmshape.envs import SwarmVectorEnv

    kw = {"scenario": scenario, "overrides": ["run.max_time=1.5"]}
    vec = SwarmVectorEnv(num_envs=3, **kw)
    ref = SyncVectorEnv([lambda: SwarmEnv(**kw) for _ in range(3)], autoreset_mode=AutoresetMode.SAME_STEP)
    assert vec.observation_space == ref.observation_space and vec.action_space == ref.action_space
    o1, _ = vec.reset(seed=11)
    o2, _ = ref.reset(seed=11)
    assert np.abs(o1 - o2).max() < 1e-6
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(45):  # 30 steps to the limit, then the next episodes
        act = rng.uniform(-1, 1, vec.action_space.shape).astype(np.float32)
        a, b = vec.step(act), ref.step(act)
        _same_step(a, b)
        ended += int(a[3].sum())
    assert ended == 3


def test_the_vector_env_is_the_registered_ids_vector_entry_point():
    env = gymnasium.make_vec("swarmshape/ch3-open-40", num_envs=2, vectorization_mode="vector_entry_point")
    from swarmshape.envs import SwarmVectorEnv

    assert isinstance(env, SwarmVectorEnv) and env.observation_space.shape[0] == 2
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    obs, rew, term, trunc, info = env.step(env.action_space.sample())
    assert obs.shape == env.observation_space.shape and rew.shape == (2,) and info["arrived"].shape == (2,)
    with pytest.raises(ValueError, match="num_envs"):
        SwarmVectorEnv(num_envs=0)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=[1, 2, 3])
