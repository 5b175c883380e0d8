"""The shared occupancy map and the routes over it (swarmshape.nav)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmshape.config import parse_scenario
from swarmshape.control import strategies
from swarmshape.errors import ParameterError
from swarmshape.nav import Route
from swarmshape.nav.occupancy import GridSpec, grid_for, occupied, ray_cells, update_log_odds
from swarmshape.nav.route import (
    MIN_SPEED_FRACTION,
    PASSAGE_SPEED,
    ROOM_SQUEEZE,
    clearance,
    descend,
    navigation_field,
    navigation_speed,
)
from swarmshape.runtime import MissionContext

from .helpers import count_true, mission_runs

SPEC = GridSpec((0.0, 0.0), 1.0, (10, 10))  # ten 1 m cells a side


def _cell(iy, ix):
    return iy * 10 + ix


def _empty_map():
    shape = SPEC.shape
    return (np.zeros(shape, np.float32), np.zeros(shape, bool), np.zeros(shape, bool), np.zeros(shape, np.float32))


# ----------------------------------------------------------------- the rays
def test_a_ray_frees_the_cells_it_crosses_and_occupies_the_cell_it_hits():
    free, occ = ray_cells(SPEC, np.array([[0.5, 2.5]]), np.array([[0.0]]), np.array([[4.0]]),
                          np.array([[True]]), 0.1, 8.0)
    assert occ.tolist() == [_cell(2, 4)]  # the hit at x = 4.5
    assert free.tolist() == [_cell(2, k) for k in range(3)]  # x = 0.5 .. 2.5: not the hit's cell, nor next to it


def test_a_miss_frees_the_ray_to_the_sensing_range():
    free, occ = ray_cells(SPEC, np.array([[0.5, 0.5]]), np.array([[np.pi / 2]]), np.array([[np.inf]]),
                          np.array([[False]]), 0.1, 5.0)
    assert occ.size == 0
    assert free.tolist() == [_cell(k, 0) for k in range(6)]  # y = 0.5 .. 5.5


def test_a_ray_grazing_a_wall_does_not_free_the_wall_cells_beside_the_scans_hits():
    # a wall whose face runs at y = 5.4 through the cells of row 5; rays from below hit it in every
    # other cell, and one ray grazes along the face from x = 0.5 and hits it at x = 6.5
    up = np.array([[k + 0.5, 1.5] for k in (0, 2, 4, 6)])
    graze = np.array([[0.5, 5.1]])
    angle = math.atan2(0.3, 6.0)
    origins = np.vstack([up, graze])
    angles = np.array([[np.pi / 2]] * 4 + [[angle]])
    ranges = np.array([[3.9]] * 4 + [[math.hypot(6.0, 0.3)]])
    free, occ = ray_cells(SPEC, origins, angles, ranges, np.ones((5, 1), bool), 0.1, 8.0)
    wall = {_cell(5, k) for k in range(7)}
    assert {_cell(5, k) for k in (0, 2, 4, 6)} <= set(occ.tolist())
    assert not wall & set(free.tolist())  # the cells the grazing ray clipped stay unseen, not free
    assert {_cell(1, 0), _cell(2, 2)} <= set(free.tolist())  # the open space below is free


def test_a_reading_on_another_agent_frees_up_to_it_but_occupies_nothing():
    free, occ = ray_cells(SPEC, np.array([[0.5, 0.5]]), np.array([[0.0]]), np.array([[3.0]]),
                          np.array([[False]]), 0.1, 5.0)
    assert occ.size == 0 and free.tolist() == [_cell(0, k) for k in range(4)]  # x = 0.5 .. 3.5


def test_a_reading_under_the_minimum_range_tells_nothing():
    free, occ = ray_cells(SPEC, np.array([[0.5, 0.5]]), np.array([[0.0]]), np.array([[0.05]]),
                          np.array([[True]]), 0.1, 5.0)
    assert free.size == 0 and occ.size == 0


def test_untraced_rays_mark_their_hits_but_free_nothing():
    origins = np.array([[0.5, 0.5], [0.5, 5.5]])
    free, occ = ray_cells(SPEC, origins, np.zeros((2, 1)), np.full((2, 1), 3.0), np.ones((2, 1), bool), 0.1, 5.0,
                          trace=np.array([True, False]))
    assert occ.tolist() == [_cell(0, 3), _cell(5, 3)]
    assert free.tolist() == [_cell(0, k) for k in range(2)]


def test_a_large_swarm_traces_a_rotating_share_of_its_rays():
    obs = _seeing_wall(10.0, 0.0, ys=np.arange(0.5, 20.0, 2.0))  # 10 agents x 29 rays
    maps = {}
    for budget in (16, 20_000):
        route = Route(max_rays=budget)
        route.reset(_context())
        route.observe(obs)
        maps[budget] = route.arrays()
    assert np.array_equal(maps[16]["occupied"], maps[20_000]["occupied"])  # every hit marks the map
    assert maps[16]["seen"].sum() < maps[20_000]["seen"].sum() / 2  # one agent of ten traced its rays


def test_many_rays_through_one_cell_count_once_per_scan():
    origins = np.full((50, 2), 0.5)
    free, occ = ray_cells(SPEC, origins, np.zeros((50, 1)), np.full((50, 1), 2.0), np.ones((50, 1), bool), 0.1, 5.0)
    lo, seen, dyn, last = _empty_map()
    update_log_odds(lo, seen, dyn, last, free, occ, 1.0, l_free=-0.4, l_occ=0.85, l_min=-3.5, l_max=3.5)
    assert lo[0, 2] == pytest.approx(0.85) and lo[0, 0] == pytest.approx(-0.4)


def test_evidence_is_clamped_and_a_moving_obstacle_fades_where_nobody_looks():
    lo, seen, dyn, last = _empty_map()
    wall, crossing = np.array([_cell(5, 5)]), np.array([_cell(2, 2)])
    none = np.array([], dtype=np.int64)
    update_log_odds(lo, seen, dyn, last, crossing, none, 0.0, l_free=-0.4, l_occ=0.85, l_min=-3.5, l_max=3.5)
    for t in range(10):  # the wall is hit every scan, the crossing cell once, after it was seen free
        hits = np.concatenate([wall, crossing]) if t == 0 else wall
        update_log_odds(lo, seen, dyn, last, none, hits, float(t), l_free=-0.4, l_occ=0.85, l_min=-3.5, l_max=3.5)
    assert lo[5, 5] == pytest.approx(3.5)  # clamped
    assert dyn[2, 2] and not dyn[5, 5]
    assert occupied(lo, dyn, last, 0.0, fade=2.0)[2, 2]
    later = occupied(lo, dyn, last, 60.0, fade=2.0, threshold=0.1)
    assert later[5, 5] and not later[2, 2]  # the wall stays, the moving obstacle's trace is gone
    assert seen[2, 2] and not seen[0, 0]


def test_the_map_has_bounded_cells_at_any_arena_size():
    spec = grid_for((0, 0, 1e5, 1e5), 0.1, max_cells=2**20)
    assert spec.size <= 2**20 and spec.cell * spec.shape[1] >= 1e5
    small = grid_for((0, 0, 10, 5), 0.5)
    assert small.shape == (10, 20) and small.cell == 0.5


def _faded_reference(lo, dyn, last, t, fade, threshold=0.0):
    """The fading rule written over the whole grid."""
    factor = np.where(dyn, np.exp2(-np.maximum(t - last, 0.0) / fade), 1.0)
    return np.where(lo > 0, lo * factor, lo) > threshold


def test_only_dynamic_cells_fade_and_the_rest_keep_their_evidence():
    rng = np.random.default_rng(3)
    for _ in range(40):
        shape = tuple(rng.integers(1, 30, 2))
        lo = rng.uniform(-3.5, 3.5, shape).astype(np.float32)
        dyn = rng.random(shape) < rng.choice([0.0, 0.05, 0.5])
        last = rng.uniform(0.0, 50.0, shape).astype(np.float32)
        t, threshold = float(rng.uniform(0.0, 60.0)), float(rng.choice([0.0, 0.1]))
        got = occupied(lo, dyn, last, t, fade=2.0, threshold=threshold)
        assert np.array_equal(got, _faded_reference(lo, dyn, last, t, 2.0, threshold))
        assert np.array_equal(occupied(lo, dyn, last, t, fade=0.0), lo > 0)


def _exact_clearance(occ, cell, walls):
    from scipy import ndimage

    grid = np.pad(occ, 1, constant_values=True) if walls else occ
    if not grid.any():
        return np.full(occ.shape, np.inf)
    d = ndimage.distance_transform_edt(~grid) * cell
    return d[1:-1, 1:-1] if walls else d


@pytest.mark.parametrize("compiled", [False, True])
def test_clearance_within_its_reach_is_the_exact_distance_transform(compiled):
    from swarmshape.nav.route import stamped_clearance_loops

    if compiled:
        pytest.importorskip("numba")
    rng = np.random.default_rng(5)
    for _ in range(60 if compiled else 15):
        shape = tuple(int(k) for k in rng.integers(1, 40 if compiled else 16, 2))
        occ = rng.random(shape) < rng.choice([0.0, 0.01, 0.05, 0.3])
        cell, walls, reach = float(rng.choice([0.1, 0.25, 1 / 3])), bool(rng.integers(2)), float(rng.uniform(0, 3))
        r = math.floor(reach / cell)
        exact = _exact_clearance(occ, cell, walls)
        want = np.where(exact > r * cell, np.inf, exact)
        # the capped transform, whichever way it is computed, and the stamping loop itself
        assert np.array_equal(clearance(occ, cell, walls, reach=reach), want)
        if compiled:
            from swarmshape.nav.route import _stamped_compiled as stamp
        else:
            stamp = stamped_clearance_loops
        cells = np.flatnonzero(occ.reshape(-1))
        assert np.array_equal(stamp(cells, shape[0], shape[1], r, walls, cell), want)
    assert np.array_equal(clearance(occ, cell, walls), _exact_clearance(occ, cell, walls))  # no reach: exact


def test_block_reductions_pool_whole_and_partial_blocks():
    from swarmshape.nav.route import block_mean, block_min

    rng = np.random.default_rng(7)
    for _ in range(40):
        ny, nx = (int(k) for k in rng.integers(1, 30, 2))
        f = int(rng.integers(1, 6))
        a = rng.random((ny, nx))
        a[a > 0.8] = np.inf
        seen = rng.random((ny, nx)) < 0.5
        py, px = -(-ny // f) * f, -(-nx // f) * f
        pa = np.zeros((py, px))
        pa[:ny, :nx] = a
        ps = np.zeros((py, px), np.float32)
        ps[:ny, :nx] = seen
        assert np.array_equal(block_min(a, f), pa.reshape(py // f, f, px // f, f).min(axis=(1, 3)))
        assert np.array_equal(block_mean(seen, f), ps.reshape(py // f, f, px // f, f).sum(axis=(1, 3)) / (f * f))


# ---------------------------------------------------------------- the route
def _wall_world():
    """A 40 x 20 grid of 0.5 m cells with a wall across x = 10 m from y = 0 to 15 m (a way round above)."""
    spec = GridSpec((0.0, 0.0), 0.5, (40, 80))
    occ = np.zeros(spec.shape, bool)
    occ[0:30, 20] = True
    return spec, occ


def _walk(field, spec, start, goal, steps=400):
    iy, ix = spec.clamped(np.asarray([start]))
    path = [(int(iy[0]), int(ix[0]))]
    ry, rx = descend(field, iy, ix, steps)
    for y, x in zip(ry[0], rx[0], strict=True):
        if (int(y), int(x)) != path[-1]:
            path.append((int(y), int(x)))
    return np.array(path)


def test_the_route_goes_round_a_known_wall():
    spec, occ = _wall_world()
    speed = navigation_speed(clearance(occ, spec.cell), np.ones(spec.shape, bool), 0.6, 2.0, 2.0)
    goal = np.array([[15.0, 2.0]])
    field = navigation_field(spec, speed, goal)
    path = _walk(field, spec, (5.0, 2.0), goal[0])
    end = spec.centres(path[-1:, 0], path[-1:, 1])[0]
    assert np.linalg.norm(end - goal[0]) < 1.0  # it arrives
    assert not occ[path[:, 0], path[:, 1]].any()
    assert path[:, 0].max() >= 30  # over the wall's end at y = 15 m
    assert clearance(occ, spec.cell)[path[:, 0], path[:, 1]].min() >= 0.6


def test_unknown_space_is_passable_at_a_cost():
    spec, occ = _wall_world()
    known = np.zeros(spec.shape, bool)
    known[:, :30] = True  # right of x = 15 m nobody has looked
    clear = clearance(occ, spec.cell)
    speed = navigation_speed(clear, known, 0.6, 2.0, 3.0)
    field = navigation_field(spec, speed, np.array([[35.0, 2.0]]))
    assert np.isfinite(field[4, 10])  # the route reaches the goal through the unknown
    open_field = navigation_field(spec, navigation_speed(clear, np.ones(spec.shape, bool), 0.6, 2.0, 3.0),
                                  np.array([[35.0, 2.0]]))
    assert field[4, 10] > open_field[4, 10]  # but dearer than known free space


def test_a_closed_wall_leaves_no_route():
    spec = GridSpec((0.0, 0.0), 0.5, (20, 40))
    occ = np.zeros(spec.shape, bool)
    occ[:, 20] = True
    speed = navigation_speed(clearance(occ, spec.cell), np.ones(spec.shape, bool), 0.6, 2.0, 2.0)
    field = navigation_field(spec, speed, np.array([[18.0, 5.0]]))
    assert np.isinf(field[5, 5]) and np.isfinite(field[5, 30])


def _context(**kw) -> MissionContext:
    data = {"name": "nav", "arena": {"width": 40, "height": 20}, "targets": [[35.0, 5.0]],
            "swarm": {"count": 4, "start": {"disc": {"center": [5, 5], "radius": 1}}}}
    return MissionContext.from_scenario(parse_scenario(data))


def test_route_heads_straight_in_open_space_and_round_a_sensed_wall():
    route = Route(period=0.0)
    route.reset(_context())
    wp, rem, routed = route.toward(np.array([[5.0, 5.0]]), np.array([[35.0, 5.0]]), 0.0)
    assert not routed[0] and np.allclose(wp[0], [35.0, 5.0]) and rem[0] == pytest.approx(30.0)
    obs = _seeing_wall(10.0, 1.0, span=(-6.0, 16.0))  # a wall 2 m ahead, across the way from y = -6 to 16
    pos = obs.positions
    route.observe(obs)
    wp, rem, routed = route.toward(pos, np.array([[35.0, 5.0]]), 1.0)
    assert routed[0] and rem[0] > 27.0
    assert abs(wp[0, 1] - 5.0) > 2.0  # it turns along the wall, not into it
    # one navigation function for the open map (the straight line is priced against it), one after the wall
    assert route.report()["map_updates"] == 1 and route.report()["route_fields"] == 2


def _seeing_free_way(points, t: float):
    """An observation of agents at ``points`` whose four rays (along the axes) all run their full range unhit."""
    from swarmshape.control.base import Observation

    pos = np.asarray(points, dtype=float)
    n = len(pos)
    ang = np.repeat(np.array([[0.0, 0.5 * np.pi, np.pi, -0.5 * np.pi]]), n, axis=0)
    return Observation(t=t, positions=pos, velocities=np.zeros((n, 2)), headings=np.zeros(n),
                       alive=np.ones(n, bool), ranges=np.full((n, 4), np.inf), hit_points=np.full((n, 4, 2), np.nan),
                       targets=np.array([[35.0, 5.0]]), ray_angles=ang)


def test_a_clear_line_over_unknown_cells_gives_way_to_a_cheaper_known_way():
    # a way seen free from (5, 5) up to y = 12, along to x = 35 and down to the goal (5 + 30 + 5 m, ~44 m at
    # full speed); the straight line below it is clear but unknown (30 m at half speed, ~60 m)
    route = Route(period=0.0)
    route.reset(_context())
    corner = [(5.0, y) for y in np.arange(5.0, 12.1, 2.0)] + [(x, 12.0) for x in np.arange(5.0, 35.1, 2.0)]
    way = corner + [(35.0, y) for y in np.arange(5.0, 12.1, 2.0)]
    route.observe(_seeing_free_way(way, 0.25))
    assert route.line_clear(np.array([[5.0, 5.0]]), np.array([[35.0, 5.0]]))[0]
    wp, rem, routed = route.toward(np.array([[5.0, 5.0]]), np.array([[35.0, 5.0]]), 0.25)
    assert routed[0] and wp[0, 1] > 6.0  # up the known way, not along the unknown line
    assert rem[0] < 50.0
    # where the line itself is known free, it is the route, taken without a navigation function toward its end
    fields = route.report()["route_fields"]
    wp, rem, routed = route.toward(np.array([[5.0, 12.0]]), np.array([[35.0, 12.0]]), 0.25)
    assert not routed[0] and np.allclose(wp[0], [35.0, 12.0])
    assert route.report()["route_fields"] == fields


def _seeing_wall(x_wall: float, t: float, span=(0.0, 20.0), ys=(5.0,), gap=None):
    """An observation of agents at x = 8 m (heights ``ys``) whose 29 rays each see a wall at ``x_wall`` over ``span``
    (less an opening over ``gap``)."""
    from swarmshape.control.base import Observation

    n = len(ys)
    pos = np.stack([np.full(n, 8.0), np.asarray(ys, dtype=float)], axis=1)
    ang = np.repeat(np.linspace(-1.4, 1.4, 29)[None, :], n, axis=0)
    d = (x_wall - 8.0) / np.cos(ang)
    y = pos[:, 1:2] + d * np.sin(ang)
    wall = (d <= 5.0) & (y >= span[0]) & (y <= span[1])
    if gap is not None:
        wall &= (y < gap[0]) | (y > gap[1])
    rng = np.where(wall, d, np.inf)
    hits = np.where(np.isfinite(rng)[..., None], pos[:, None, :] + rng[..., None] * np.stack(
        [np.cos(ang), np.sin(ang)], axis=-1), np.nan)
    return Observation(t=t, positions=pos, velocities=np.zeros((n, 2)), headings=np.zeros(n),
                       alive=np.ones(n, bool), ranges=rng, hit_points=hits, targets=np.array([[35.0, 5.0]]),
                       ray_angles=ang)


def test_an_obstacle_seen_where_the_map_was_sure_of_free_space_is_a_mover():
    from swarmshape.nav.navigator import MOVER_FREE_SCANS, MOVER_MEMORY

    route = Route(period=0.0)
    route.reset(_context())
    t = 0.0
    for _ in range(MOVER_FREE_SCANS + 3):  # a wall 4 m ahead, the way to it seen free again and again
        t += 0.25
        route.observe(_seeing_wall(12.0, t, span=(-100.0, 100.0)))
        assert len(route.moving_points()) == 0  # a wall seen from the first scan on is no mover
    t += 0.25
    route.observe(_seeing_wall(10.0, t, span=(3.0, 7.0)))  # something came into the free space
    movers = route.moving_points()
    assert len(movers) > 0
    assert np.all(np.abs(movers[:, 0] - 10.0) <= route.spec_.cell)
    assert np.all((movers[:, 1] > 2.5) & (movers[:, 1] < 7.5))
    for _ in range(3):  # it stays: its cells' evidence turns occupied, and after MOVER_MEMORY it is forgotten
        t += MOVER_MEMORY / 2
        route.observe(_seeing_wall(10.0, t, span=(3.0, 7.0)))
    assert len(route.moving_points()) == 0


def test_with_no_route_on_the_map_the_planner_heads_straight_and_doubts_the_map():
    route = Route(period=0.0)
    route.reset(_context())
    for k in range(8):  # agents along x = 8 m see a wall right across the arena, again and again
        route.observe(_seeing_wall(10.0, float(k), span=(-100.0, 100.0), ys=np.arange(0.5, 20.0, 2.0)))
    route.invalidate()
    before = route.arrays()["log_odds"].max()
    wp, _, routed = route.toward(np.array([[8.0, 5.0]]), np.array([[35.0, 5.0]]), 8.0)
    assert not routed[0] and np.allclose(wp[0], [35.0, 5.0])
    assert route.report()["route_blocked"] == 1
    assert route.arrays()["log_odds"].max() == pytest.approx(before / 2, rel=0.01)


def test_the_map_is_written_to_the_run_directory_and_drawn(tmp_path):
    from swarmshape.record import load_run, write_run
    from swarmshape.sim import Simulation

    sc = parse_scenario({**_pocket(6), "run": {"max_time": 8.0}})
    res = Simulation(sc, "ellipse", seed=0).run()
    write_run(res, tmp_path / "run", plot=False)
    back = load_run(tmp_path / "run")
    assert (tmp_path / "run" / "map.npz").exists()
    assert np.array_equal(back.occupancy["occupied"], res.occupancy["occupied"])
    assert back.occupancy["seen"].any() and float(back.occupancy["cell"]) == pytest.approx(0.2)
    fig = back.plot("trajectory")
    assert any(im.get_array().shape == res.occupancy["occupied"].shape for im in fig.axes[0].get_images())
    straight = Simulation(sc, strategies.make("ellipse", {"route": False}), seed=0).run()
    write_run(straight, tmp_path / "straight", plot=False)
    assert not (tmp_path / "straight" / "map.npz").exists()


def test_route_options_are_checked_by_name():
    with pytest.raises(ParameterError, match=r"params\.route\.cell: must be > 0"):
        strategies.make("ellipse", {"route": {"cell": -1}})
    with pytest.raises(ParameterError, match=r"route\.colour: unknown parameter"):
        strategies.make("split_merge", {"route": {"colour": 1}})
    with pytest.raises(ParameterError, match=r"params\.route: must be true, false or a mapping"):
        strategies.make("apf", {"route": "yes"})
    with pytest.raises(ParameterError, match=r"route\.unknown_cost: must be >= 1"):
        strategies.make("polygon", {"route": {"unknown_cost": 0.5}})


# --------------------------------------------------------------- missions
def _pocket(count: int = 12) -> dict:
    """A U-shaped pocket around the start, open away from the target behind its closed end."""
    walls = [{"rectangle": {"min": [9.0, 4.0], "max": [10.0, 17.0]}},
             {"rectangle": {"min": [20.0, 4.0], "max": [21.0, 17.0]}},
             {"rectangle": {"min": [9.0, 16.0], "max": [21.0, 17.0]}}]
    return {"name": "pocket", "arena": {"width": 30, "height": 32, "walls": True}, "obstacles": walls,
            "targets": [[15.0, 27.0]], "goal_tolerance": 3.0,
            "swarm": {"count": count, "body_radius": 0.2, "repulsion_radius": 0.5,
                      "start": {"disc": {"center": [15.0, 11.0], "radius": 1.6}}},
            "run": {"max_time": 150.0}}


@pytest.mark.parametrize("strategy", ["ellipse", "apf", "split_merge",
                                      pytest.param("polygon", marks=pytest.mark.slow)])
def test_a_swarm_in_a_dead_end_pocket_backs_out_and_arrives(strategy):
    sc = parse_scenario(_pocket())
    runs = mission_runs(sc, strategy)
    assert count_true(r.summary["success"] for r in runs) >= 2
    assert all(r.summary["obstacle_collisions"] == 0 for r in runs)
    assert all(r.summary["route_fields"] >= 1 for r in runs)
    assert all(r.occupancy is not None and r.occupancy["occupied"].any() for r in runs)


def test_without_the_route_the_pocket_holds_the_swarm():
    sc = parse_scenario({**_pocket(), "run": {"max_time": 60.0}})
    runs = mission_runs(sc, strategies.make("ellipse", {"route": False}), seeds=(0,))
    assert not runs[0].summary["success"] and runs[0].occupancy is None
    assert "route_fields" not in runs[0].summary


# ----------------------------------------------------- a region on a route
def test_a_region_that_fits_nowhere_steps_on_while_its_centre_keeps_clear():
    from swarmshape.regions.ellipse import centre_step

    walls = np.array([[0.0, 2.0], [3.0, 2.0], [0.0, -2.0], [3.0, -2.0]])  # a corridor 4 m wide
    east = np.array([1.0, 0.0])
    moved = centre_step(walls, np.zeros(2), east, 0.5, 1.0)
    assert np.allclose(moved, [0.5, 0.0])
    assert centre_step(walls, np.zeros(2), np.array([0.0, 1.0]), 1.5, 1.0) is None  # toward the wall: too close
    assert centre_step(walls, np.zeros(2), east, 0.0, 1.0) is None  # no step, no move
    assert np.allclose(centre_step(np.zeros((0, 2)), np.zeros(2), east, 2.0, 1.0), [2.0, 0.0])


def test_a_routed_centre_slides_round_a_point_in_its_way():
    from swarmshape.regions.ellipse import centre_slide

    east = np.array([1.0, 0.0])
    post = np.array([[1.6, -0.2]])  # a small obstacle just ahead and to the right of the route
    cand, side = centre_slide(post, np.zeros(2), east, 0.5, 1.2, 1.0)
    assert np.linalg.norm(cand) == pytest.approx(0.5) and np.linalg.norm(cand - post[0]) >= 1.2
    assert cand[1] > 0 and side == 1.0  # it turned left, the side it prefers
    right = centre_slide(post + [0.0, 0.4], np.zeros(2), east, 0.5, 1.2, 1.0)  # the post now left of the way
    assert right[0] is not None and np.linalg.norm(right[0] - (post[0] + [0.0, 0.4])) >= 1.2
    free, same = centre_slide(np.array([[5.0, 0.0]]), np.zeros(2), east, 0.5, 1.2, -1.0)
    assert np.allclose(free, [0.5, 0.0]) and same == -1.0  # nothing in the way: straight on, side kept
    ring = np.stack([np.cos(np.linspace(0, 2 * np.pi, 24, endpoint=False)),
                     np.sin(np.linspace(0, 2 * np.pi, 24, endpoint=False))], axis=1) * 1.0
    assert centre_slide(ring, np.zeros(2), east, 0.5, 1.2, 1.0) == (None, 1.0)  # hemmed in: no step


def test_a_routed_region_clear_only_where_it_stands_steps_on():
    # a ring of sensed points 0.1 m beyond the region's margin, open only along the way: every
    # moving candidate overlaps it, the region fits where it stands, and its centre keeps clear
    ang = np.linspace(0.0, 2.0 * np.pi, 60, endpoint=False)
    ang = ang[np.abs(np.cos(ang)) < 0.9]
    moved = {}
    for route in (True, False):
        planner = strategies.make("ellipse", {"route": route})
        planner.reset(_context(), np.random.default_rng(0))
        centre = np.array([20.0, 5.0])
        planner.set_region(center=centre, a=1.0, b=1.0, theta=0.0)
        ring = 1.0 + 0.5 * planner.clearance_margin + 0.1
        pts = centre + ring * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        planner._move_region(pts, np.tile(centre, (4, 1)), np.ones(4, bool), np.array([1.0, 0.0]), 0.3,
                             (1.0, 1.0, 0.0))
        moved[route] = planner.center - centre
    assert np.allclose(moved[True], [0.3, 0.0])  # with a route: one step along it
    assert np.allclose(moved[False], [0.0, 0.0])  # the thesis's planner stays where it fits


def _planner_seeing_a_mover(mover: bool):
    """A routed planner whose swarm saw the way ahead free, then (``mover``) something come into it at x = 10 m."""
    from swarmshape.nav.navigator import MOVER_FREE_SCANS

    planner = strategies.make("ellipse", {"route": True})
    planner.reset(_context(), np.random.default_rng(0))
    t = 0.0
    for _ in range(MOVER_FREE_SCANS + 3):
        t += 0.25
        planner.navigator().observe(_seeing_wall(12.0, t, span=(-100.0, 100.0)))
    obs = _seeing_wall(10.0 if mover else 12.0, t + 0.25, span=(3.0, 7.0) if mover else (-100.0, 100.0))
    planner.navigator().observe(obs)
    return planner, obs.hit_points[np.isfinite(obs.ranges)]


def test_a_movers_velocity_is_its_faces_displacement_between_scans():
    from swarmshape.nav.navigator import MOVER_BASELINE, MOVER_FREE_SCANS

    route = Route(period=0.0)
    route.reset(_context())
    t = 0.0
    for _ in range(MOVER_FREE_SCANS + 3):
        t += 0.25
        route.observe(_seeing_wall(12.0, t, span=(-100.0, 100.0)))
    route.observe(_seeing_wall(10.6, t + 0.25, span=(3.0, 7.0)))  # a face comes toward the agents at x = 8 m
    pts, vel = route.movers()
    assert len(pts) and np.isnan(vel).all()  # one scan: no velocity yet
    route.observe(_seeing_wall(10.2, t + 0.25 + MOVER_BASELINE, span=(3.0, 7.0)))
    pts, vel = route.movers()
    assert len(pts) and np.all(np.abs(pts[:, 0] - 10.2) <= route.spec_.cell)
    known = np.isfinite(vel[:, 0])
    assert known.mean() > 0.5
    assert np.allclose(vel[known, 0], -0.4 / MOVER_BASELINE, atol=route.spec_.cell / MOVER_BASELINE)
    # averaged over the face, each cell's heading is within 20 degrees of the face's true motion
    assert np.all(np.abs(vel[known, 1]) < np.tan(np.radians(20.0)) * np.abs(vel[known, 0]))


def test_the_side_behind_a_mover_is_the_side_it_has_left():
    from swarmshape.regions.ellipse import behind_side

    north = np.array([0.0, 1.0])  # left of north is west
    assert behind_side(north, np.array([[0.5, 0.0], [0.4, 0.1]])) == 1.0  # it goes east: pass it on the west
    assert behind_side(north, np.array([[-0.5, 0.0], [np.nan, np.nan]])) == -1.0
    assert behind_side(north, np.full((2, 2), np.nan)) is None  # no velocity known
    assert behind_side(north, np.array([[0.0, -0.5]])) is None  # it comes head on: no side is behind it


@pytest.mark.parametrize("far", [False, True], ids=["near", "far"])
def test_only_a_mover_near_the_region_sets_the_side_it_slides_to(far):
    from swarmshape.nav.navigator import MOVER_BASELINE, MOVER_FREE_SCANS

    planner = strategies.make("ellipse", {"route": True})
    planner.reset(_context(), np.random.default_rng(0))
    route, t = planner.navigator(), 0.0
    for _ in range(MOVER_FREE_SCANS + 3):
        t += 0.25
        route.observe(_seeing_wall(12.0, t, span=(-100.0, 100.0)))
    route.observe(_seeing_wall(10.6, t + 0.25, span=(3.0, 7.0)))  # a face comes west, toward the agents
    route.observe(_seeing_wall(10.2, t + 0.25 + MOVER_BASELINE, span=(3.0, 7.0)))
    planner.set_region(center=np.array([8.0, 45.0 if far else 5.0]), a=1.0, b=1.0)
    planner.slide_side_ = 1.0  # west, the way the mover goes
    planner._pass_behind_movers(np.array([0.0, 1.0]))  # the way on is north: the mover has left the east
    assert planner.slide_side_ == (1.0 if far else -1.0)  # far off, the side the region chose stands


def _seeing_blob(t: float, x_face: float | None):
    """Agents at x = 8 m whose rays see nothing within range (``x_face`` None) or a face at ``x_face`` over y 3-7 m."""
    return _seeing_wall(30.0 if x_face is None else x_face, t, span=(3.0, 7.0))


@pytest.mark.parametrize("history", [True, False], ids=["mover", "wall"])
def test_the_route_plans_through_a_moving_obstacle_not_round_it(history):
    from swarmshape.nav.navigator import MOVER_FREE_SCANS

    route = Route(period=0.0)
    route.reset(_context())
    t = 0.0
    if history:  # the way ahead seen free again and again before the obstacle comes into it
        for _ in range(MOVER_FREE_SCANS + 3):
            t += 0.25
            route.observe(_seeing_blob(t, None))
    for _ in range(4):  # the obstacle stays in view until its cells' evidence says occupied
        t += 0.25
        route.observe(_seeing_blob(t, 10.0))
    occ = route.arrays()["occupied"]
    iy, ix, _ = route.spec_.index(np.array([[10.0 + 1e-6, 5.0]]))
    assert occ[iy[0], ix[0]]  # the face's cell at y = 5 m is believed occupied either way
    assert (len(route.moving_points()) > 0) == history
    kept = route.without_movers(occ)
    assert kept[iy[0], ix[0]] != history  # a mover's cells are left out of what the route plans over
    assert np.array_equal(kept, occ) != history
    wp, _, routed = route.toward(np.array([[8.0, 5.0]]), np.array([[35.0, 5.0]]), t)
    if history:
        assert not routed[0] and np.allclose(wp[0], [35.0, 5.0])  # straight on: the region waits for it
    else:
        assert routed[0] and abs(wp[0, 1] - 5.0) > 1.5  # round the wall


def test_ringed_points_circle_each_point():
    from swarmshape.regions.ellipse import ringed

    ring = ringed(np.array([[0.0, 0.0], [5.0, 1.0]]), 2.0, 8)
    assert ring.shape == (18, 2) and np.allclose(ring[:2], [[0.0, 0.0], [5.0, 1.0]])
    assert np.allclose(np.linalg.norm(ring[2:10], axis=1), 2.0)
    assert np.allclose(np.linalg.norm(ring[10:] - [5.0, 1.0], axis=1), 2.0)


def test_paired_cells_keep_hits_with_a_neighbour():
    from swarmshape.nav.navigator import paired_cells

    shape = (5, 6)
    cells = np.array([0, 7, 20, 29, 23])  # (0,0)-(1,1) touch diagonally; (3,2) and (3,5) stand alone; (4,5) by (3,5)
    assert sorted(paired_cells(cells, shape).tolist()) == [0, 7, 23, 29]
    assert paired_cells(np.array([5, 6]), shape).size == 0  # (0,5) and (1,0): neighbours in the flat index only
    assert paired_cells(np.array([3]), shape).size == 0


@pytest.mark.parametrize("mover", [True, False], ids=["mover", "wall"])
def test_a_routed_region_keeps_a_movers_way_clear(mover):
    from swarmshape.control.ellipse import MOVER_LOOKAHEAD

    east = np.array([1.0, 0.0])
    planner, seen = _planner_seeing_a_mover(mover)
    movers = planner.navigator().moving_points()
    assert (len(movers) > 0) == mover
    # the region's edge stops short of the ring round the reading at x = 10 m (top speed 1 m/s)
    inner = 10.0 + 0.5 * planner.navigator().spec_.cell - MOVER_LOOKAHEAD * 1.0
    margin = 0.5 * planner.clearance_margin
    centre = np.array([inner - 1.0 - margin - 0.15, 5.0])
    planner.set_region(center=centre, a=1.0, b=1.0, theta=0.0)
    planner._move_region(planner._with_movers(seen), np.tile(centre, (4, 1)), np.ones(4, bool), east, 0.3,
                         (1.0, 1.0, 0.0))
    moved = planner.center - centre
    if mover:
        assert moved[0] < 0.3 - 1e-9  # the full step east would enter the mover's ring
        assert planner.center[0] + 1.0 + margin <= inner + 1e-9
    else:
        assert np.allclose(moved, [0.3, 0.0])  # a wall seen from the first scan on is no mover


def _planner_seeing_wall(route=True):
    planner = strategies.make("ellipse", {"route": route})
    planner.reset(_context(), np.random.default_rng(0))
    if route:
        planner.navigator().observe(_seeing_wall(10.0, 1.0, span=(-6.0, 16.0)))
    return planner


def test_a_stuck_agent_cut_off_by_a_known_wall_heads_for_the_route_not_the_centre():
    planner = _planner_seeing_wall()
    centre = np.array([12.0, 5.0])  # beyond the wall at x = 10 m
    aims = planner.detour_aims(np.array([[8.0, 5.0], [11.0, 8.0]]), centre)
    assert abs(aims[0, 1] - 5.0) > 2.0  # along the wall toward its end, not into it
    assert np.allclose(aims[1], centre)  # on the centre's side: straight to it
    straight = _planner_seeing_wall(route=False)
    assert np.allclose(straight.detour_aims(np.array([[8.0, 5.0]]), centre), centre[None])


def test_a_cut_off_member_chooses_its_detour_heading_again_at_every_step():
    """Guided by the route, a cut-off member does not hold a heading; one on the centre's side does."""
    from swarmshape.control.ellipse import DETOUR_HEADINGS

    planner = _planner_seeing_wall()
    centre = np.array([12.0, 5.0])  # beyond the wall at x = 10 m
    x = np.array([[8.0, 5.0], [11.0, 8.0], [0.0, 0.0], [0.0, 19.0]])  # cut off; on the centre's side; far away
    stuck = np.array([True, True, False, False])
    hits = np.full((4, 1, 2), np.nan)
    west = DETOUR_HEADINGS // 2  # a heading away from both aims, held "until" t = 100 s
    planner.detour_dir_[:] = west
    planner.detour_until_[:] = 100.0
    v = planner._detour(x, stuck, centre, hits, 1.0)
    aims = planner.detour_aims(x[:2], centre)
    assert planner.detour_dir_[0] != west and v[0] @ (aims[0] - x[0]) > 0  # toward its waypoint
    assert planner.detour_dir_[1] == west and v[1][0] < 0  # held: a pocket's way out, as before


def test_a_stuck_agent_walks_out_of_a_slot_it_fits_into():
    """A slot 0.7 m wide (two walls a body radius and 0.15 m from the agent): the safety filter lets the
    agent move along it, so the detour does too, out toward the centre rather than into a wall."""
    planner = _planner_seeing_wall(route=False)
    body = planner.body_
    half = body + 0.75 * body  # wall to centre: more than the filter's distance off obstacles, under the separation
    assert planner.obstacle_distance_ < half < planner.min_sep_
    x = np.array([[5.0, 6.0], [20.0, 15.0]])  # the other agent far away
    ys = np.arange(4.5, 8.01, 0.1)
    walls = np.concatenate([np.stack([np.full(len(ys), 5.0 - half), ys], 1), np.stack([np.full(len(ys), 5.0 + half), ys], 1)])
    hits = np.full((2, len(walls), 2), np.nan)
    hits[0] = walls
    v = planner._detour(x, np.array([True, False]), np.array([5.0, 0.0]), hits, 1.0)  # the centre south of the slot
    assert v[0, 1] < 0 and abs(v[0, 0]) < 1e-9  # straight down the slot


def test_a_member_held_beside_a_failed_agent_is_stuck_though_its_rays_see_nothing():
    """The rays see obstacles only: a member at rest outside the region next to a broken robot is at a
    local minimum; one at rest in free space is not (Chapter 7's slow robots)."""
    from swarmshape.control.base import Observation

    planner = _planner_seeing_wall(route=False)
    planner.set_region(center=np.array([30.0, 10.0]))
    x = np.array([[5.0, 5.0], [5.0, 5.5], [5.0, 15.0], [30.0, 10.0]])  # beside the failed one; alone; failed
    planner.notice_failures(np.array([1]))
    for k in range(planner.failure_window):  # nobody moved over the window
        planner.history_.append((x.copy(), planner.center_.copy(), np.zeros((4, 2)), 0.25 * k))
    obs = Observation(t=2.0, positions=x, velocities=np.zeros((4, 2)), headings=np.zeros(4),
                      alive=np.array([True, False, True, True]), ranges=np.full((4, 8), np.inf),
                      hit_points=np.full((4, 8, 2), np.nan), targets=np.array([[35.0, 5.0]]))
    members = np.array([True, False, True, True])
    planner._update_stuck(obs, members)
    assert planner.stuck_.tolist() == [True, False, False, False]


def test_a_member_behind_a_known_wall_is_cut_off_whether_it_moved_or_not():
    planner = _planner_seeing_wall()
    planner.set_region(center=np.array([12.0, 5.0]))  # beyond the wall at x = 10 m
    x = np.array([[8.0, 5.0], [11.0, 8.0], [8.0, 4.0]])
    assert planner.cut_off(x, np.array([True, True, False])).tolist() == [True, False, False]
    straight = _planner_seeing_wall(route=False)
    straight.set_region(center=np.array([12.0, 5.0]))
    assert not straight.cut_off(x, np.ones(3, bool)).any()


@pytest.mark.slow
def test_a_large_region_turns_a_corridor_corner():
    from swarmshape.maps import generate

    runs = [mission_runs(generate("bend", seed, agents=50).scenario, "ellipse", seeds=(seed,))[0]
            for seed in range(3)]
    assert count_true(r.summary["success"] for r in runs) >= 2
    assert all(r.summary["obstacle_collisions"] == 0 for r in runs)


def test_a_packed_member_cut_off_from_its_circle_follows_the_route():
    polygon = strategies.make("polygon")
    polygon.reset(_context(), np.random.default_rng(0))
    obs = _seeing_wall(10.0, 1.0, span=(-6.0, 16.0))
    polygon.navigator().observe(obs)
    goals = np.array([[12.0, 5.0]])  # its circle, beyond the wall at x = 10 m
    routed = polygon._route_goals(obs, np.ones(1, bool), goals)
    assert abs(routed[0, 1] - 5.0) > 2.0  # along the wall toward its end
    assert np.allclose(polygon._route_goals(obs, np.ones(1, bool), np.array([[6.0, 5.0]])), [[6.0, 5.0]])


def test_apf_agents_sent_another_way_round_a_divider_take_the_swarms_way_when_they_see_it():
    import dataclasses

    from swarmshape.control.apf import other_way_round, route_goals

    route = Route(period=0.0)
    route.reset(_context())
    obs = _seeing_wall(10.0, 1.0, span=(3.5, 7.0), ys=(4.0, 5.0, 6.0))  # a divider 2 m ahead, y = 3.5..7 m
    route.observe(obs)
    target = np.array([35.0, 5.0])
    own, _, _ = route.toward(obs.positions, target[None], 1.0)
    assert own[0, 1] < 3.5 and own[2, 1] > 7.0  # on the ridge: each side of the swarm sent its own way
    goals, shared, _ = route_goals(route, obs, np.array([8.0, 5.0]), target, observe=False)
    assert shared[1] < 3.5  # the centre's waypoint: round the divider's lower end
    assert np.array_equal(goals[2], shared)  # sent round the upper end, it takes the swarm's way
    assert np.array_equal(goals[:2], own[:2])  # already on the swarm's way: its own waypoint
    cut_off = np.array([[9.5, 12.0]])  # above the divider: its line to a waypoint below it crosses it
    cut_own = route.toward(cut_off, target[None], 1.0)[0]
    assert not other_way_round(route, cut_off, cut_own, shared[None])[0]
    in_sight = np.array([[6.0, 9.0]])  # sees the target over the divider's upper end, and the swarm's waypoint
    assert other_way_round(route, in_sight, target[None], shared[None])[0]
    obs = dataclasses.replace(obs, positions=np.vstack([obs.positions, in_sight]), alive=np.ones(4, bool))
    goals, _, _ = route_goals(route, obs, np.array([8.0, 5.0]), target, observe=False)
    assert np.array_equal(goals[3], target)  # in sight of the target: straight at it


def test_a_routed_agent_s_goal_point_lies_at_its_way_to_go_along_its_heading():
    from swarmshape.control.apf import route_goals, taper_points

    x = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])
    goals = np.array([[3.0, 4.0], [1.0, 3.0], [5.0, 6.0]])
    out = taper_points(x, goals, np.array([20.0, 1.0, 0.0]))
    assert np.allclose(out[0], [12.0, 16.0])  # 5 m to the waypoint, 20 m to go: the same heading, 20 m out
    assert np.array_equal(out[1:], goals[1:])  # nearer to go than the point, or the target itself: kept
    route = Route(period=0.0)
    route.reset(_context())
    obs = _seeing_wall(10.0, 1.0, span=(3.5, 7.0), ys=(4.0, 5.0, 6.0))  # a divider 2 m ahead
    route.observe(obs)
    target = np.array([35.0, 5.0])
    goals, _, to_go = route_goals(route, obs, np.array([8.0, 5.0]), target, observe=False)
    assert np.all(to_go > np.linalg.norm(goals - obs.positions, axis=1))  # routed: more to go than the waypoint
    moved = taper_points(obs.positions, goals, to_go)
    assert np.allclose(np.linalg.norm(moved - obs.positions, axis=1), to_go)
    heading = [(p - obs.positions) / np.linalg.norm(p - obs.positions, axis=1, keepdims=True) for p in (moved, goals)]
    assert np.allclose(*heading)


def test_apf_agents_round_an_obstacle_narrower_than_the_swarm_keep_their_own_ways():
    from swarmshape.control.apf import route_goals

    route = Route(period=0.0)
    route.reset(_context())
    ys = np.linspace(-1.0, 11.0, 13)  # a swarm 12 m wide before a 3.5 m post
    route.observe(_seeing_wall(10.0, 1.0, span=(3.5, 7.0), ys=ys))
    obs = _seeing_wall(10.0, 1.0, span=(3.5, 7.0), ys=ys)
    own, _, _ = route.toward(obs.positions, np.array([[35.0, 5.0]]), 1.0)
    goals, _, _ = route_goals(route, obs, obs.positions.mean(axis=0), np.array([35.0, 5.0]), observe=False)
    assert np.array_equal(goals, own)


def _two_targets(obstacles: list) -> dict:
    return {"name": "two-targets", "arena": {"width": 40, "height": 20}, "obstacles": obstacles,
            "targets": [[34.0, 4.0], [34.0, 16.0]], "goal_tolerance": 2.5,
            "swarm": {"count": 12, "start": {"disc": {"center": [4.0, 10.0], "radius": 1.5}}},
            "controller": {"kind": "split_merge"}, "run": {"max_time": 10.0}}


@pytest.mark.parametrize("divider", [True, False])
def test_routes_to_two_targets_part_round_a_known_divider(divider):
    from swarmshape.runtime import Mission

    obstacles = [{"rectangle": {"min": [9.0, 9.0], "max": [38.0, 11.0]}}] if divider else []
    strategy = strategies.make("split_merge", {"cooldown": 100.0})  # no split: the rule is read directly
    mission = Mission.from_scenario(parse_scenario(_two_targets(obstacles)), strategy)
    mission.reset(0)
    parted = None
    while parted is None and mission.plant.t < 5.0:  # the divider's end is 3.5 m from the swarm's front
        mission.step()
        parted = strategy._parted_routes(strategy.groups_[0], mission.plant.t, 12)
    if not divider:
        assert parted is None  # nothing known between the two routes: one way
        return
    ways, aims, routed = parted
    assert [w.tolist() for w in ways] == [[0], [1]]
    assert aims[0, 1] < 9.0 < 11.0 < aims[1, 1]  # each way's aim on its own side of the divider
    assert routed.all()


def test_route_costs_go_round_a_known_wall():
    route = Route(period=0.0)
    route.reset(_context())
    route.observe(_seeing_wall(10.0, 1.0, span=(-6.0, 16.0)))  # the part of a wall at x = 10 m within range
    costs = route.costs(np.array([8.0, 5.0]), np.array([[6.0, 5.0], [12.0, 5.0]]))
    assert costs[0] < 4.0  # on this side: about the straight 2 m
    assert costs[1] > 2 * 4.0  # beyond the wall: round the part seen, not the straight 4 m


def test_a_start_inside_a_margin_joins_the_route_where_the_way_on_is_cheapest():
    from swarmshape.nav.route import join_cells, nearest_finite

    # the goal lies up (+y): cost 9 - row; a margin (inf) fills rows 4-5; a start in it at row 4 is
    # nearest the free cell below (row 3, cost 6), but the way on is the cell above (row 6, cost 3)
    field = np.tile((9.0 - np.arange(10))[:, None], (1, 10))
    field[4:6, :] = np.inf
    niy, nix, _ = nearest_finite(field)
    assert (niy[4, 2], nix[4, 2]) == (3, 2)
    iy, ix = join_cells(field, np.array([4, 7]), np.array([2, 2]), 4, 1.0)
    assert (iy[0], ix[0]) == (6, 2)  # 3 + 2 cells of travel, against 6 + 1
    assert (iy[1], ix[1]) == (7, 2)  # a start on the route stays where it is
    iy, ix = join_cells(np.full((5, 5), np.inf), np.array([2]), np.array([2]), 2, 1.0)
    assert (iy[0], ix[0]) == (2, 2)  # nothing finite in reach: the start's own cell


def test_a_start_against_a_thin_wall_joins_the_route_on_its_own_side():
    from swarmshape.nav.route import join_cells

    # as above, but a wall fills row 5 (the margin's upper row): the cheaper cell above is behind it
    field = np.tile((9.0 - np.arange(10))[:, None], (1, 10))
    field[4:6, :] = np.inf

    def visible(k, cy, cx):  # a cell is seen from the start (row 4) when no wall row lies between them
        return ~((cy > 5) & (np.array([4, 7])[k][:, None] < 5))

    iy, ix = join_cells(field, np.array([4, 7]), np.array([2, 2]), 4, 1.0, visible=visible)
    assert (iy[0], ix[0]) == (3, 2)  # the way on this side of the wall
    assert (iy[1], ix[1]) == (7, 2)
    iy, ix = join_cells(field, np.array([4]), np.array([2]), 4, 1.0, visible=lambda k, cy, cx: cy < 0)
    assert (iy[0], ix[0]) == (6, 2)  # seeing no finite cell: the cheapest, as without the test


def test_an_agent_pressed_against_a_thin_wall_is_routed_along_its_own_side():
    import dataclasses

    route = Route(period=0.0, cell=0.4)  # cells as coarse as a large arena's: the far side is within the join's reach
    route.reset(_context())
    near = _seeing_wall(10.0, 1.0, span=(-6.0, 16.0))  # the wall at x = 10 m, seen from x = 8
    mirror = np.array([-1.0, 1.0])
    far = dataclasses.replace(near, positions=near.positions * mirror + [20.0, 0.0],  # and from x = 12
                              hit_points=near.hit_points * mirror + [20.0, 0.0], ray_angles=np.pi - near.ray_angles)
    route.observe(near)
    route.observe(far)
    goal = np.array([[11.0, 5.0]])  # just behind the wall, known free: straight through it is far cheaper
    wp, _, ok = route.toward(np.array([[9.65, 5.0]]), goal, 1.0)  # inside the wall's margin, 0.35 m off it
    assert ok[0]
    assert wp[0, 0] < 10.0  # the waypoint stays on the agent's side of the wall


def test_a_larger_region_s_route_costs_more_through_a_narrow_opening():
    def cost(region_radius=None, **params):
        route = Route(period=0.0, **params)
        route.reset(_context(), region_radius=region_radius)
        # a wall 2 m ahead of agents at y = -2..12 m, with a 1.6 m opening at y = 4.2..5.8 m
        route.observe(_seeing_wall(10.0, 1.0, span=(-20.0, 30.0), ys=np.arange(-2.0, 13.0), gap=(4.2, 5.8)))
        return route.costs(np.array([6.0, 5.0]), np.array([[35.0, 5.0]]))[0]

    default, tiny = cost(), cost(0.5)
    assert tiny == default  # a region smaller than 3 r^s keeps the default
    wide, wider = cost(3.0), cost(6.0)
    assert default < wide < wider
    assert cost(6.0, keep_clear=1.5) == default  # an explicit keep_clear wins


def test_the_room_a_region_would_like_costs_a_tenth_at_most_where_it_squeezes_easily():
    known = np.ones((1, 8), bool)
    # a 20-agent region (2.7 m): half its radius is under the soft clearance, which keeps its ramp
    clear = np.array([[0.3, 0.4, 0.95, 1.5, 2.1, 2.7, 4.0, 6.0]])
    ramp = (0.95 - 0.4) / (1.5 - 0.4)
    speed = navigation_speed(clear, known, 0.4, 1.5, 2.0, room=2.7)[0]
    expected = [0.0, MIN_SPEED_FRACTION, MIN_SPEED_FRACTION + (PASSAGE_SPEED - MIN_SPEED_FRACTION) * ramp,
                PASSAGE_SPEED, PASSAGE_SPEED + (1.0 - PASSAGE_SPEED) * 0.5, 1.0, 1.0, 1.0]
    np.testing.assert_allclose(speed, expected, atol=1e-12)
    # a 200-agent region (8.6 m): the ramp runs to half its radius, where the squeeze is easy (aspect 4)
    big = np.array([[0.4, 1.5, 4.3 - 1e-9, 4.3, 6.45, 8.6, 9.0, 12.0]])
    speed = navigation_speed(big, known, 0.4, 1.5, 2.0, room=8.6)[0]
    assert 8.6 / 4.3 == ROOM_SQUEEZE
    np.testing.assert_allclose(speed[[0, 3, 4, 5, 6]], [MIN_SPEED_FRACTION, PASSAGE_SPEED,
                                                        PASSAGE_SPEED + (1.0 - PASSAGE_SPEED) * 0.5, 1.0, 1.0])
    assert speed[1] < PASSAGE_SPEED * 0.5 and speed[2] < PASSAGE_SPEED  # a long file of the region is dear
    plain = navigation_speed(clear, known, 0.4, 1.5, 2.0)[0]
    np.testing.assert_allclose(plain[3:], 1.0)  # without room, open from the soft clearance on
    narrow = navigation_speed(clear, known, 0.4, 1.5, 2.0, room=1.0)  # room under the soft clearance: none
    assert np.array_equal(narrow, navigation_speed(clear, known, 0.4, 1.5, 2.0))
