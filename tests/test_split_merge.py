"""Strategy ``split_merge`` (Chapter 6): tracks, splits, merges, leaders, outputs."""

import json

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, strategies
from swarmshape.control.ellipse import EllipseStrategy
from swarmshape.errors import ParameterError
from swarmshape.regions.subregions import (
    assign_free_target,
    depth_profile,
    find_lanes,
    is_wedged,
    lane_geometry,
    segment_clear,
)
from swarmshape.runtime import MissionContext
from swarmshape.start import scale_world, with_agent_count

from .helpers import mission_runs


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
    assert "controller.params.resplit: must be true, false or null, got 'yes'" in text
    assert "controller.params.stall: must be > 0, got 0" in text


def _splits_and_merges(events):
    return [e for e in events if e["kind"] == "split"], [e for e in events if e["kind"] == "merge"]


def _check_split_rejoin(res) -> None:
    """The structure of a ch6-split-rejoin-40 run that split and merged (Eqs. 6.8, 6.15-6.24)."""
    s = res.summary
    splits, merges = _splits_and_merges(res.events)
    assert s["splits"] == len(splits) >= 1 and s["merges"] == len(merges) >= 1
    first = splits[0]
    assert len(first["sizes"]) == 2 and sum(first["sizes"]) == first["parent_size"] == s["agents"]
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


def test_split_rejoin_splits_in_two_rejoins_and_arrives():
    runs = mission_runs(load_scenario("ch6-split-rejoin-40"))
    assert all(r.summary["strategy"] == "split_merge" for r in runs)
    assert all(r.summary["obstacle_collisions"] == 0 and r.summary["agent_collisions"] == 0 for r in runs)
    ok = [r for r in runs if r.summary["success"] and r.summary["splits"] >= 1 and r.summary["merges"] >= 1]
    assert len(ok) >= 2  # a rate over seeds, not one trajectory
    for res in ok:
        _check_split_rejoin(res)


def _check_three_targets(res, targets) -> None:
    """Each sub-swarm of a three-way split ends at the target it was sent to."""
    split = _splits_and_merges(res.events)[0][0]
    assert len(split["sizes"]) == 3 and sum(split["sizes"]) == res.summary["agents"]
    assert sorted(map(tuple, split["targets"])) == sorted(map(tuple, targets))
    final = res.frames["positions"][-1]
    sent = np.asarray(split["targets"])
    nearest = np.argmin(np.linalg.norm(final[:, None] - sent[None], axis=-1), axis=1)
    assert sorted(np.bincount(nearest, minlength=3).tolist()) == sorted(split["sizes"])


def test_three_targets_each_sub_swarm_reaches_its_own_target():
    sc = load_scenario("ch6-three-targets-100")
    runs = mission_runs(sc)
    assert all(r.summary["obstacle_collisions"] == 0 and r.summary["agent_collisions"] == 0 for r in runs)
    # success means every target reached (mission.targets defaults to all for three targets)
    assert all(r.summary["targets_reached"] == 3 for r in runs if r.summary["success"])
    ok = [r for r in runs if r.summary["success"]]
    assert len(ok) >= 2
    for res in ok:
        _check_three_targets(res, sc.targets)


def test_a_bound_group_gives_a_target_nobody_heads_for_to_its_lane():
    # two kept tracks of a group bound for target 2; track 1 bends toward target 1, which nobody heads for
    cos = np.array([[0.2, 0.5, 0.99], [0.4, 0.90, 0.95]])
    assert assign_free_target(cos, 2, claimed={2}, tolerance=0.1).tolist() == [2, 1]
    assert assign_free_target(cos, 2, claimed={1, 2}, tolerance=0.1) is None  # target 1 has its group
    bent_less = np.array([[0.2, 0.5, 0.99], [0.4, 0.70, 0.95]])
    assert assign_free_target(bent_less, 2, claimed={2}, tolerance=0.1) is None  # no track nearly toward it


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
    wall = np.stack([np.full(9, 3.0), np.linspace(-2, 2, 9)], axis=1)  # a thin obstacle between the centres
    assert not segment_clear([0.0, 0.0], [6.0, 0.0], wall, 0.5)
    assert segment_clear([0.0, 0.0], [6.0, 0.0], wall + [0.0, 5.0], 0.5)  # the same obstacle, off to the side
    assert segment_clear([0.0, 0.0], [6.0, 0.0], np.zeros((0, 2)), 0.5)


def test_a_group_wedged_at_a_narrow_mouth_hands_its_surplus_to_the_lanes_beside_it():
    # a 12 m region in front of the middle lane's 14 m mouth, the three lanes' fronts sensed
    p = strategies.make("split_merge").get_params()
    fronts = np.concatenate([np.linspace(37, 43, 13), np.linspace(57, 63, 13)])
    pts = np.stack([fronts, np.full_like(fronts, 45.0)], axis=1)  # the lane walls' bottom faces
    c, heading, depth = np.array([50.0, 35.0]), np.array([0.0, 1.0]), 12.0 + 5.0
    offsets, prof = depth_profile(pts, c, heading, 1.5 * depth, depth, p["bins"])
    tracks = [lane_geometry(c, heading, offsets, prof, lane, 1.5 * depth)
              for lane in find_lanes(prof, p["prominence"] * depth, tolerance=0.05 * depth)]
    assert len(tracks) == 3
    widths = np.array([t[2] for t in tracks])
    middle = int(np.argmin([abs(t[3][0] - 50.0) for t in tracks]))
    assert widths[middle] == pytest.approx(14.0, abs=2.5)  # the mouth, to a strip
    lane_target = np.argsort(np.argsort([t[3][0] for t in tracks]))  # targets left to right
    own = int(lane_target[middle])
    region = 2.0 * (12.0 + 1.6)  # 2 (r_c + clearance)
    joined = np.ones(3, dtype=bool)
    assert is_wedged(widths, lane_target, own, region, joined)
    # a group narrow enough for the mouth is not wedged
    assert not is_wedged(widths, lane_target, own, 2.0 * (5.0 + 1.6), joined)
    # nor one that no free space joins to the other tracks (from inside a lane,
    # the unsensed space behind its walls looks like tracks to the other targets)
    wall = np.stack([np.full(21, 40.0), np.linspace(35, 45, 21)], axis=1)
    behind_wall = np.array([segment_clear(c, t[3], np.vstack([pts, wall]), 1.6) or k == middle
                            for k, t in enumerate(tracks)])
    assert not behind_wall.all() and not is_wedged(widths, lane_target, own, region, behind_wall)
    # nor one with two tracks to its target
    assert not is_wedged(widths, np.full(3, own), own, region, joined)


def test_a_region_that_lost_all_its_members_comes_back_to_them():
    # a region slid into a wall's unsensed inside holds no member; with none following it never moves
    sc = load_scenario("ch6-split-rejoin-40")
    pl = EllipseStrategy()
    pl.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    x = np.random.default_rng(2).uniform(-3, 3, (sc.swarm.count, 2)) + [10.0, 10.0]
    pl.set_region(center=np.array([30.0, 30.0]))
    for _ in range(pl.failure_window - 1):
        assert not pl.recentre_if_lost(x)
    assert np.array_equal(pl.center, [30.0, 30.0])  # a moment away is not lost
    assert pl.recentre_if_lost(x)
    c = x.mean(axis=0)
    assert np.array_equal(pl.center, x[np.argmin(np.linalg.norm(x - c, axis=1))])
    pl.set_region(center=np.array([30.0, 30.0]))
    pl.recentre_if_lost(x)
    pl.recentre_if_lost(np.vstack([x[:-1], [[30.0, 31.0]]]))  # one member near it again
    assert pl.lost_replans == 0


def test_a_three_lane_fork_with_three_targets_succeeds_only_when_all_three_are_reached():
    from swarmshape.maps import generate

    runs = []
    for seed in (0, 1, 2):  # three generated forks, a rate over them
        sc = generate("fork", seed, {"lanes": 3, "targets": "each"}, agents=20).scenario
        runs.append(Simulation(sc, "split_merge", seed=seed).run().summary)
    for s in runs:
        assert s["targets_total"] == 3 and s["mission_targets"] == "all"
        assert s["success"] == (s["reached_fraction"] == 1.0 and s["targets_reached"] == 3)
        assert s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0
    assert sum(s["success"] for s in runs) >= 2
    assert all(s["splits"] >= 1 for s in runs if s["success"])
