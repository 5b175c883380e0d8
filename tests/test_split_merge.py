"""Strategy ``split_merge`` (Chapter 6): tracks, splits, merges, leaders, outputs."""

import json

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, strategies
from swarmshape.control.base import Observation
from swarmshape.errors import ParameterError
from swarmshape.regions.subregions import depth_profile, find_lanes, lane_geometry
from swarmshape.runtime import MissionContext
from swarmshape.start import scale_world, with_agent_count


def _profile(lanes, bins=60, depth=10.0, floor=4.0):
    """A depth profile with ``lanes`` as (first, last) free strips, obstacle fronts elsewhere."""
    p = np.full(bins, floor)
    for lo, hi in lanes:
        p[lo : hi + 1] = depth
    return p


@pytest.mark.parametrize(
    "lanes", [[(20, 35)], [(5, 15), (40, 52)], [(0, 10), (25, 33), (48, 59)]], ids=["one", "two", "three"]
)
def test_find_lanes_on_synthetic_profiles(lanes):
    prof = _profile(lanes)
    found = find_lanes(prof, prominence=2.0)
    assert len(found) == len(lanes)
    for (lo, hi), (left, peak, right) in zip(lanes, found, strict=True):
        assert lo <= peak <= hi
        assert left == lo - 1 and right == hi + 1  # the obstacle strips (or the window edge) around it


def test_find_lanes_ignores_bumps_below_the_prominence():
    prof = _profile([(10, 25)])
    prof[40:44] = 5.5  # a shallow recess in an obstacle front: not a track
    assert len(find_lanes(prof, prominence=2.0)) == 1


def test_depth_profile_and_lane_geometry():
    # two walls ahead at depth 5 with a 4 m gap centred 3 m to the left of the heading
    xs = np.concatenate([np.linspace(-10, -5, 30), np.linspace(-1, 6, 30)])
    pts = np.stack([xs, np.full_like(xs, 5.0)], axis=1)
    behind = np.array([[0.0, -3.0]])  # behind the centre: ignored
    offsets, prof = depth_profile(np.vstack([pts, behind]), (0.0, 0.0), (0.0, 1.0), 12.0, 10.0, 48)
    assert prof.max() == 10.0 and np.isclose(prof.min(), 5.0)
    lanes = find_lanes(prof, prominence=2.0)
    gap = [ln for ln in lanes if 1 < offsets[ln[1]] < 5]  # offsets run to the left of the heading (-x here)
    assert len(gap) == 1
    l1, l2, width, mid, far = lane_geometry((0.0, 0.0), (0.0, 1.0), offsets, prof, gap[0], 12.0)
    assert 3.0 < width < 5.5  # the 4 m gap, to a strip's width
    assert np.isclose(mid[1], 5.0) and -4.0 < mid[0] < -2.0
    assert far[1] == pytest.approx(10.0)


def test_params_rejected_by_name():
    with pytest.raises(ParameterError) as exc:
        strategies.make("split_merge", {"min_group": 0, "nope": 1}, "controller.params")
    assert any("controller.params.nope: unknown parameter" in p for p in exc.value.problems)
    with pytest.raises(ParameterError) as exc:
        strategies.make("split_merge", {"min_group": 0, "deep": 1.5, "bins": 2.5, "k_c": -1, "resplit": "yes",
                                         "stall": 0},
                        "controller.params")
    text = "\n".join(exc.value.problems)
    assert "controller.params.min_group: must be an integer >= 1, got 0" in text
    assert "controller.params.deep: must be <= 1, got 1.5" in text
    assert "controller.params.bins: must be an integer >= 8, got 2.5" in text
    assert "controller.params.k_c" in text
    assert "controller.params.resplit: must be true or false, got 'yes'" in text
    assert "controller.params.stall: must be > 0, got 0" in text


def _splits_and_merges(events):
    return [e for e in events if e["kind"] == "split"], [e for e in events if e["kind"] == "merge"]


def test_split_rejoin_splits_in_two_rejoins_and_arrives():
    res = Simulation(load_scenario("ch6-split-rejoin-40"), seed=0).run()
    s = res.summary
    assert s["strategy"] == "split_merge"
    assert s["success"] and s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0
    splits, merges = _splits_and_merges(res.events)
    assert s["splits"] == len(splits) >= 1 and s["merges"] == len(merges) >= 1
    first = splits[0]
    assert len(first["sizes"]) == 2 and sum(first["sizes"]) == first["parent_size"] == 100
    assert sum(first["areas"]) == pytest.approx(first["parent_area"], rel=0.05)  # Eq. 6.8
    m = merges[-1]
    assert m["theorem"] and m["area"] == pytest.approx(sum(m["areas"]))  # Eqs. 6.15-6.24
    assert m["b"] == max(m["minors"]) and m["a"] == pytest.approx(m["area"] / (np.pi * m["b"]))
    # every group's axes and area are in the timeseries, and the frames colour groups and mark leaders
    ts = res.timeseries
    for gid in first["into"]:
        assert ts[f"group{gid}_area"].notna().any() and ts[f"group{gid}_a"].notna().any()
    assert ts["groups"].max() == 2
    fr = res.frames
    k = int(np.argmax(ts["groups"].to_numpy() == 2))
    assert set(np.unique(fr["group"][k])) == {0, 1}
    assert np.all(fr["leaders"][k][:2] >= 0)


def test_three_targets_each_sub_swarm_reaches_its_own_target():
    res = Simulation(load_scenario("ch6-three-targets-100"), seed=0).run()
    s = res.summary
    assert s["success"] and s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0
    split = _splits_and_merges(res.events)[0][0]
    assert len(split["sizes"]) == 3 and sum(split["sizes"]) == 50
    assert sorted(map(tuple, split["targets"])) == sorted(map(tuple, load_scenario("ch6-three-targets-100").targets))
    # where the agents end: each target holds the members of the group sent to it
    final = res.frames["positions"][-1]
    targets = np.asarray(split["targets"])
    nearest = np.argmin(np.linalg.norm(final[:, None] - targets[None], axis=-1), axis=1)
    counts = np.bincount(nearest, minlength=3)
    assert sorted(counts.tolist()) == sorted(split["sizes"])


def test_a_bound_group_gives_a_target_nobody_heads_for_to_its_lane():
    # Table 6.3, N = 50, seed 7: a group bound for the right-hand target splits
    # over the right and the middle lanes; the middle child must head for the
    # middle target (nobody else does), not keep the right-hand one and shuttle
    # behind the middle lane's moving obstacle until the time runs out
    sc = load_scenario("ch6-dynamic-targets", ["run.max_time=160"])
    res = Simulation(sc, seed=7).run()
    assert res.summary["success"] and res.summary["agent_collisions"] == 0
    middle = list(sc.targets[1])
    second = [e for e in res.events if e["kind"] == "split"][1]
    assert middle in [list(t) for t in second["targets"]]


def test_leader_failure_elects_the_member_nearest_the_centre():
    sc = load_scenario("ch6-split-rejoin-40", ["run.max_time=12", "faults=[{at: 2.0, kind: leader}]"])
    res = Simulation(sc, seed=0).run()
    ev = res.events
    injected = next(e for e in ev if e["kind"] == "fault_injected")
    leader = injected["agents"][0]
    detected = next(e for e in ev if e["kind"] == "failure_detected" and leader in e["agents"])
    elected = [e for e in ev if e["kind"] == "leader_elected" and e.get("previous") == leader]
    assert elected, "no new leader after the leader failed"
    assert elected[0]["t"] <= detected["t"] + sc.run.replan_period + 1e-9  # within one replan
    assert elected[0]["leader"] != leader


def test_deterministic():
    sc = load_scenario("ch6-split-rejoin-40", ["run.max_time=8"])
    a = Simulation(sc, seed=3).run()
    b = Simulation(sc, seed=3).run()
    sa, sb = dict(a.summary), dict(b.summary)
    sa.pop("wall_time"), sb.pop("wall_time")
    assert json.dumps(sa, sort_keys=True) == json.dumps(sb, sort_keys=True)
    assert np.array_equal(a.frames["positions"], b.frames["positions"])


def test_scale_world_keeps_proportions():
    sc = load_scenario("ch6-split-rejoin-40")
    big = scale_world(sc, 2.0)
    assert big.arena.width == 80 and big.goal_tolerance == 2 * sc.goal_tolerance
    assert big.targets[0] == (40.0, 68.0)
    assert big.swarm.repulsion_radius == sc.swarm.repulsion_radius
    n = with_agent_count(sc, 400, scale=True)
    assert n.swarm.count == 400 and n.arena.width == pytest.approx(80.0)


def test_groups_merge_only_where_free_space_joins_their_centres():
    sc = load_scenario("ch6-split-rejoin-40")
    st = strategies.make("split_merge")
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    a = st._new_group(st._planner(10, 50.0), np.array([0.0, 0.0]), None, 0, 0.0)
    b = st._new_group(st._planner(10, 50.0), np.array([0.0, 0.0]), None, 1, 0.0)
    a.planner.center_, b.planner.center_ = np.array([0.0, 0.0]), np.array([6.0, 0.0])
    wall = np.stack([np.full(9, 3.0), np.linspace(-2, 2, 9)], axis=1)  # a thin obstacle between them
    st.memory_ = {a.gid: [wall[:4]], b.gid: [wall[4:]]}
    assert not st._joined(a, b)
    st.memory_ = {a.gid: [wall + [0.0, 5.0]], b.gid: []}  # the same obstacle, off to the side
    assert st._joined(a, b)


def _wedged_group(progress_t):
    """A 50-agent group bound for the middle target of ``ch6-dynamic-targets``, its region
    (radius 12 m) in front of the middle lane's 14 m mouth, the three lanes' fronts sensed."""
    sc = load_scenario("ch6-dynamic-targets")
    st = strategies.make("split_merge")
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    n = sc.swarm.count
    rng = np.random.default_rng(1)
    ang, rad = rng.uniform(0, 2 * np.pi, n), 10.0 * np.sqrt(rng.uniform(0, 1, n))
    x = np.stack([50 + rad * np.cos(ang), 35 + rad * np.sin(ang)], axis=1)
    g = st._new_group(st._planner(n, np.pi * 12.0**2), np.asarray(sc.targets[1], float), None, 0, 0.0)
    g.from_split, g.progress_t = True, progress_t
    g.planner.center_ = np.array([50.0, 35.0])
    st.groups_, st.group_[:] = [g], g.gid
    fronts = np.concatenate([np.linspace(37, 43, 13), np.linspace(57, 63, 13)])
    pts = np.stack([fronts, np.full_like(fronts, 45.0)], axis=1)  # the lane walls' bottom faces
    st._points = lambda *_: pts
    m = 8
    obs = Observation(t=100.0, positions=x, velocities=np.zeros((n, 2)), headings=np.zeros(n),
                      alive=np.ones(n, bool), ranges=np.full((n, m), np.inf),
                      hit_points=np.full((n, m, 2), np.nan), targets=np.asarray(sc.targets, float))
    return st, g, obs


def test_a_group_wedged_at_a_narrow_mouth_hands_its_surplus_to_the_lanes_beside_it():
    # Table 6.3, N = 500: the middle sub-swarm (267 agents) wedged at its lane's mouth
    st, g, obs = _wedged_group(progress_t=0.0)  # no progress for 100 s
    events = []
    children = st._try_split(g, obs, obs.alive, events)
    assert children is not None and len(children) == 3
    split = events[-1]
    assert sum(split.sizes) == 50
    assert sorted(map(tuple, split.targets)) == sorted(map(tuple, st.targets_.tolist()))
    middle = split.targets.index(list(st.targets_[1]))
    assert split.widths[middle] == pytest.approx(14.0, abs=2.5)  # the mouth, to a strip
    # a group that advanced a moment ago is not wedged: its one track is its own
    st, g, obs = _wedged_group(progress_t=90.0)
    assert st._try_split(g, obs, obs.alive, []) is None
    # nor is one that no free space joins to the other tracks (from inside a lane,
    # the unsensed space behind its walls looks like tracks to the other targets)
    st, g, obs = _wedged_group(progress_t=0.0)
    fronts = st._points()
    wall = np.stack([np.full(21, 40.0), np.linspace(35, 45, 21)], axis=1)  # between it and the left track
    st._points = lambda *_: np.vstack([fronts, wall])
    assert st._try_split(g, obs, obs.alive, []) is None
    # nor is a group narrow enough for the mouth
    st, g, obs = _wedged_group(progress_t=0.0)
    g.planner.area_ = np.pi * 5.0**2
    assert st._try_split(g, obs, obs.alive, []) is None


def test_a_region_that_lost_all_its_members_comes_back_to_them():
    # Table 6.3, N = 500, seed 3: a sub-swarm's region slid into a lane wall's unsensed inside,
    # held no member, and with none following never moved again
    sc = load_scenario("ch6-split-rejoin-40")
    st = strategies.make("split_merge")
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    g = st.groups_[0]
    x = np.random.default_rng(2).uniform(-3, 3, (sc.swarm.count, 2)) + [10.0, 10.0]
    g.planner.center_ = np.array([30.0, 30.0])
    members = np.ones(len(x), bool)
    for _ in range(g.planner.failure_window - 1):
        st._regroup(g, x, members)
    assert np.array_equal(g.planner.center_, [30.0, 30.0])  # a moment away is not lost
    st._regroup(g, x, members)
    c = x.mean(axis=0)
    assert np.array_equal(g.planner.center_, x[np.argmin(np.linalg.norm(x - c, axis=1))])
    g.planner.center_ = np.array([30.0, 30.0])
    st._regroup(g, x, members)
    st._regroup(g, np.vstack([x[:-1], [[30.0, 31.0]]]), members)  # one member near it again
    assert g.lost == 0
