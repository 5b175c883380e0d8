"""The batched runtime: B worlds stepped as one array agree with B missions stepped alone."""

import numpy as np
import pytest

from swarmshape.batch import BatchMission, batch_problems, tile_scenarios
from swarmshape.control import strategies
from swarmshape.errors import ScenarioError
from swarmshape.maps import generate
from swarmshape.runtime import Mission, SimulationError
from swarmshape.world.world import World, near_refs

#: Steps over which a batched world and the same world alone are compared: short enough that rounding
#: (positions carry the tile's offset) has not grown; the two agree to about 1e-13 m there.
SHORT = 120
#: What "the same" means over SHORT steps [m].
CLOSE = 1e-7

KEYS = ("success", "mission_time", "steps", "targets_reached", "obstacle_collisions", "agent_collisions")


def apf():
    return strategies.make("apf", {"route": False})


def short(scenario, seconds):
    return scenario.model_copy(update={"run": scenario.run.model_copy(update={"max_time": float(seconds)})})


def alone(scenario, seed, steps):
    m = Mission.from_scenario(scenario, apf())
    m.reset(seed)
    out = []
    for _ in range(steps):
        if m.done:
            break
        m.step()
        out.append(m.plant.state().positions.copy())
    return m, out


def world_positions(batch, w):
    lay = batch.layout
    return batch.plant.state().positions[lay.starts[w]:lay.starts[w + 1]] - lay.offsets[w]


@pytest.fixture(scope="module")
def maps():
    """Three generated worlds of one swarm design: a funnel, a field of obstacles, crossing movers."""
    return [short(generate(f, seed=s, agents=12, strategy="apf").scenario, SHORT * 0.05)
            for f, s in (("funnel", 0), ("field", 1), ("crossing", 2))]


def test_each_world_of_a_batch_moves_as_it_would_alone(maps):
    batch = BatchMission(maps, apf())
    batch.reset([3, 4, 5])
    runs = [alone(sc, seed, SHORT) for sc, seed in zip(maps, (3, 4, 5), strict=True)]
    worst = np.zeros(len(maps))
    for k in range(SHORT):
        batch.step()
        for w, (_, traj) in enumerate(runs):
            if k < len(traj):
                worst[w] = max(worst[w], np.abs(world_positions(batch, w) - traj[k]).max())
    assert np.all(worst < CLOSE), worst
    assert batch.done
    for w, row in enumerate(batch.results()):
        ref = runs[w][0].result().summary
        for key in KEYS:
            assert row[key] == ref[key], (w, key)
        for key in ("path_length_mean", "tvi", "min_agent_distance", "reached_fraction"):
            assert row[key] == pytest.approx(ref[key], abs=1e-6), (w, key)
        assert row["batch_size"] == 3 and row["seed"] == 3 + w and row["scenario"] == maps[w].name


def test_a_world_does_not_feel_the_others(maps):
    a = BatchMission([maps[0], maps[1]], apf())
    b = BatchMission([maps[0], maps[2], maps[2]], apf())
    a.reset([0, 1])
    b.reset([0, 7, 8])
    for _ in range(60):
        a.step()
        b.step()
        assert np.abs(world_positions(a, 0) - world_positions(b, 0)).max() < 1e-9


def test_tiles_do_not_overlap_and_keep_each_world_walled(maps):
    combined, lay = tile_scenarios(maps)
    assert lay.size == 3 and lay.counts.tolist() == [12, 12, 12] and len(lay.world_of) == 36
    lo = lay.offsets
    hi = lo + np.array([[sc.arena.width, sc.arena.height] for sc in maps])
    for i in range(3):
        for j in range(i + 1, 3):
            apart = np.maximum(lo[j] - hi[i], lo[i] - hi[j]).max()
            assert apart >= 10.0  # the gap between two tiles' walls
    world = World(combined)
    # every world's own walls are there: a point just outside an arena is inside an obstacle
    outside = np.array([[lo[w, 0] - 0.5, lo[w, 1] + 1.0] for w in range(3)])
    assert world.inside_obstacle(outside).all()
    assert len(combined.targets) == sum(len(sc.targets) for sc in maps)


def test_monitors_count_contacts_and_arrivals_per_world():
    """External commands: world 0's two agents are driven into each other, world 1's stand still."""
    from swarmshape.config import parse_scenario

    data = {"name": "two", "arena": {"width": 40, "height": 40}, "targets": [[35, 35]],
            "swarm": {"count": 2, "start": {"positions": [[10, 30], [12, 30]]}, "body_radius": 0.25},
            "run": {"max_time": 3}}
    sc = parse_scenario(data)
    at_goal = parse_scenario({**data, "targets": [[11, 30]]})
    batch = BatchMission([sc, sc, at_goal], None, command_kind="velocity")
    batch.reset([0, 0, 0])
    lay = batch.layout
    toward = np.zeros((6, 2))
    toward[0] = [1.0, 0.0]
    toward[1] = [-1.0, 0.0]
    infos = []
    while not batch.done:
        infos.append(batch.step(toward))
    rows = batch.results()
    assert rows[0]["agent_collisions"] > 0 and rows[0]["min_agent_distance"] < 2 * sc.swarm.body_radius
    assert rows[1]["agent_collisions"] == 0 and rows[1]["min_agent_distance"] == pytest.approx(2.0)
    assert rows[2]["success"] and rows[2]["mission_time"] == pytest.approx(0.05) and rows[2]["steps"] == 1
    assert not rows[0]["success"] and rows[0]["steps"] == 60
    assert not infos[0].running[2] and infos[0].running[:2].all()
    assert rows[1]["path_length_mean"] == 0.0 and rows[1]["tvi"] == 1.0
    assert lay.local(batch.plant.state().positions)[2:4].tolist() == [[10.0, 30.0], [12.0, 30.0]]


def test_bad_batches_are_refused_naming_the_field(maps):
    faster = maps[1].model_copy(update={"swarm": maps[1].swarm.model_copy(update={"max_speed": 2.0})})
    assert batch_problems([maps[0], faster]) == [
        "world[1].swarm.max_speed: differs from world[0]'s (a batch shares one swarm design)"]
    open_field = maps[0].model_copy(update={"arena": maps[0].arena.model_copy(update={"walls": False})})
    with pytest.raises(ScenarioError, match=r"world\[0\]\.arena\.walls"):
        BatchMission([open_field], apf())
    with pytest.raises(ScenarioError, match="params.tuner"):
        BatchMission(maps, strategies.make("apf", {"route": False, "tuner": "bat"}))
    with pytest.raises(ScenarioError, match="strategy: 'ellipse'"):
        BatchMission(maps, strategies.make("ellipse"))
    with pytest.raises(ScenarioError, match="scenarios"):
        BatchMission([], apf())
    batch = BatchMission(maps, None, command_kind="velocity")
    with pytest.raises(ScenarioError, match="seeds"):
        batch.reset([0, 1])
    batch.reset([0, 1, 2])
    with pytest.raises(SimulationError, match=r"commands: need \(36, 2\)"):
        batch.step(np.zeros((35, 2)))
    with pytest.raises(ValueError, match="commands"):
        batch.step()


# ----------------------------------------------------------------------------- many movers


def _movers_world(k, rng):
    obstacles = []
    for q in range(k):
        c = rng.uniform(5, 95, 2).tolist()
        if q % 3 == 0:
            obstacles.append({"moving": {"circle": {"center": c, "radius": 1.0},
                                         "velocity": rng.uniform(-6, 6, 2).tolist()}})
        else:
            way = [c, rng.uniform(5, 95, 2).tolist(), rng.uniform(5, 95, 2).tolist()]
            obstacles.append({"moving": {"rectangle": {"min": c, "max": [c[0] + 1.5, c[1] + 0.8]},
                                         "waypoints": way, "speed": float(rng.uniform(0.3, 3.0)),
                                         "loop": bool(q % 2)}})
    from swarmshape.config import parse_scenario

    return World(parse_scenario({"name": "movers", "arena": {"width": 100, "height": 100},
                                 "obstacles": obstacles, "targets": [[50, 50]],
                                 "swarm": {"count": 1, "start": {"positions": [[1, 1]]}}}))


def test_movers_stepped_as_arrays_follow_the_scalar_rule():
    """A world of 20 movers steps them as arrays; the same movers stepped one by one agree."""
    a, b = _movers_world(20, np.random.default_rng(5)), _movers_world(20, np.random.default_rng(5))
    assert len(a.moving) >= a.MANY_MOVERS
    sizes = [len(m.base) for m in b.moving]
    bounced = 0
    for _ in range(400):
        vb = np.array([m.current_velocity() for m in b.moving])
        assert np.abs(a.moving_velocities() - np.repeat(vb, sizes, axis=0)).max() < 1e-12
        before = [None if m.velocity is None else m.velocity.copy() for m in a.moving]
        a.step(0.05)
        for m in b.moving:
            m.step(0.05, b.bounds)
        bounced += sum(v is not None and not np.array_equal(v, m.velocity) for v, m in zip(before, a.moving,
                                                                                          strict=True))
        assert np.abs(a.moving_refs() - np.array([m.ref for m in b.moving])).max() < 1e-9
        assert [m.next_index for m in a.moving] == [m.next_index for m in b.moving]
        assert all((m.velocity is None and n.velocity is None) or np.array_equal(m.velocity, n.velocity)
                   for m, n in zip(a.moving, b.moving, strict=True))
    assert bounced > 0


def test_moving_pairs_from_the_grid_are_the_pairs_of_every_point_and_mover():
    world = _movers_world(40, np.random.default_rng(2))
    points = np.random.default_rng(3).uniform(0, 100, (3000, 2))
    for radius, exact in ((0.3, True), (2.0, True), (6.0, True), (2.0, False)):
        got = world.query_segments(points, radius, exact=exact)
        world.MANY_MOVERS = 10_000  # the same world, every point tested against every mover
        want = world.query_segments(points, radius, exact=exact)
        del world.MANY_MOVERS
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
        assert (got[1] >= len(world.static_segments)).sum() > 50  # pairs with movers among them
    refs = np.random.default_rng(4).uniform(0, 50, (60, 2))
    p, r = near_refs(points[:500] / 2, refs, 3.0)
    d = np.linalg.norm(points[:500, None] / 2 - refs[None], axis=-1)
    close = set(zip(*np.nonzero(d <= 3.0), strict=True))
    assert close <= set(zip(p.tolist(), r.tolist(), strict=True))


# ----------------------------------------------------------------------------- sweeps


def _spec(tmp_path, name, **extra):
    import yaml

    from swarmshape.experiments import load_sweep_spec

    body = {"maps": {"funnel": {}, "field": {}}, "strategies": ["apf"], "agents": [12], "seeds": 2, "workers": 1,
            "set": {"run.max_time": SHORT * 0.05}, "params": {"route": False}, "out": f"{name}.parquet", **extra}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(body))
    return load_sweep_spec(path)


def test_a_batched_sweep_gives_the_rows_of_cells_run_alone(tmp_path):
    from swarmshape.experiments import run_sweep

    alone_df = run_sweep(_spec(tmp_path, "alone"))
    batched = run_sweep(_spec(tmp_path, "batched", batch=4))
    assert (batched["status"] == "ok").all() and (batched["batch_size"] == 4).all()
    assert len(batched) == len(alone_df) == 4
    key = ["scenario", "seed"]
    a = alone_df.sort_values(key).reset_index(drop=True)
    b = batched.sort_values(key).reset_index(drop=True)
    for col in (*KEYS, "scenario", "seed", "agents", "strategy", "route_length"):
        assert a[col].tolist() == b[col].tolist(), col
    assert np.allclose(a["path_length_mean"], b["path_length_mean"], atol=1e-6)


def test_cells_a_batch_refuses_run_alone_and_say_why(tmp_path):
    from swarmshape.experiments import run_sweep

    df = run_sweep(_spec(tmp_path, "regions", batch=4, strategies=["ellipse"]))
    assert (df["status"] == "ok").all()
    assert df["batch_refused"].str.contains("strategy: 'ellipse'").all()
    assert "batch_size" not in df.columns


def test_batch_is_checked_in_the_spec(tmp_path):
    with pytest.raises(ScenarioError, match="batch: must be an integer"):
        _spec(tmp_path, "bad", batch=0)


def test_sweep_command_takes_batch(tmp_path, capsys):
    from swarmshape.cli import main

    spec = _spec(tmp_path, "cli")
    path = tmp_path / "cli.yaml"
    assert main(["sweep", str(path), "--batch", "0", "--quiet"]) == 2
    assert "--batch: must be in 1.." in capsys.readouterr().err
    assert main(["sweep", str(path), "--batch", "4", "--quiet", "--out", str(tmp_path / "t.parquet")]) == 0
    import pandas as pd

    df = pd.read_parquet(tmp_path / "t.parquet")
    assert len(df) == 4 and (df["batch_size"] == 4).all() and spec.batch == 1


def test_with_the_route_each_world_follows_its_own_route_as_it_would_alone():
    """apf's default, the route over a shared map: one map and route per world of the batch."""
    scs = [short(generate(f, seed=s, agents=12, strategy="apf").scenario, 100 * 0.05)
           for f, s in (("bend", 0), ("rooms", 1))]
    batch = BatchMission(scs, strategies.make("apf"))
    batch.reset([3, 4])
    runs = []
    for sc, seed in zip(scs, (3, 4), strict=True):
        m = Mission.from_scenario(sc, strategies.make("apf"))
        m.reset(seed)
        runs.append(m)
    for _ in range(100):
        batch.step()
        for w, m in enumerate(runs):
            m.step()
            assert np.abs(world_positions(batch, w) - m.plant.state().positions).max() < CLOSE
    assert batch.plan_.stuck is not None and not np.array_equal(batch.plan_.goals, batch.goals_)


def test_a_world_started_again_runs_as_a_fresh_mission(maps):
    """World 1 (crossing movers) restarts mid-batch: its agents and its movers begin as a new mission's."""
    batch = BatchMission([maps[0], maps[2]], apf())
    batch.reset([0, 1])
    for _ in range(30):
        batch.step()
    batch.reset_world(1, 9)
    mission, traj = alone(maps[2], 9, 60)
    for k in range(60):
        info = batch.step()
        assert np.abs(world_positions(batch, 1) - traj[k]).max() < CLOSE
    row = batch.results()[1]
    assert row["seed"] == 9 and row["steps"] == 60 and info.running[1]
    assert row["path_length_mean"] == pytest.approx(mission.paths.path.mean(), abs=1e-6)
    with pytest.raises(IndexError):
        batch.reset_world(2, 0)


def test_cell_lists_hold_every_segment_whose_grown_box_touches_the_cell():
    from swarmshape.world.grid import cell_lists

    rng = np.random.default_rng(6)
    a = rng.uniform(0, 20, (60, 2))
    segs = np.stack([a, a + rng.normal(0, 3, (60, 2))], axis=1)
    origin, cell, nx, ny, reach = np.array([-2.0, -2.0]), 1.5, 17, 16, 1.0
    counts, flat = cell_lists(segs, reach, origin, cell, nx, ny)
    starts = np.cumsum(counts) - counts
    lo, hi = segs.min(axis=1) - reach - origin, segs.max(axis=1) + reach - origin
    for i in range(nx):
        for j in range(ny):
            want = [s for s in range(60)
                    if min(max(int(np.floor(lo[s, 0] / cell)), 0), nx - 1) <= i <= min(int(np.floor(hi[s, 0] / cell)), nx - 1)
                    and min(max(int(np.floor(lo[s, 1] / cell)), 0), ny - 1) <= j <= min(int(np.floor(hi[s, 1] / cell)), ny - 1)]
            c = i * ny + j
            assert flat[starts[c]:starts[c] + counts[c]].tolist() == want


def test_a_batch_too_large_for_its_grid_is_refused(maps):
    from swarmshape.batch import MAX_BATCH_GRID_CELLS

    big = maps[0].model_copy(update={"arena": maps[0].arena.model_copy(update={"width": 900.0, "height": 900.0})})
    with pytest.raises(ScenarioError, match=r"batch: 64 worlds of this size need .* grid cells \(at most"):
        tile_scenarios([big] * 64)
    assert MAX_BATCH_GRID_CELLS >= 1_000_000


def test_worlds_lie_farther_apart_than_the_strategy_reads(maps):
    """A fast swarm's safety filter brakes for agents far away: the tiles move apart to keep its worlds apart."""
    fast = [sc.model_copy(update={"swarm": sc.swarm.model_copy(update={"max_speed": 8.0, "max_accel": 1.0})})
            for sc in maps]
    batch = BatchMission(fast, apf())
    reach = batch.strategy.interaction_radius()
    assert reach > 100.0
    lo = batch.layout.offsets
    hi = lo + np.array([[sc.arena.width, sc.arena.height] for sc in fast])
    apart = min(np.maximum(lo[j] - hi[i], lo[i] - hi[j]).max() for i in range(3) for j in range(i + 1, 3))
    assert apart > reach


def test_moving_edges_are_placed_at_their_references_as_numpy_places_them():
    from swarmshape.world import world as Wm

    world = _movers_world(40, np.random.default_rng(5))
    for _ in range(3):
        world.step(0.1)
        segs, owner = world.segments()
        ms, mo = world.moving_segments()
        # the moving tail: each mover's ring about its reference point
        rings = np.concatenate([np.stack([m.vertices, np.roll(m.vertices, -1, axis=0)], axis=1)
                                for m in world.moving])
        np.testing.assert_allclose(ms, rings, atol=1e-9)
        assert np.array_equal(segs[len(world.static_segments):], ms) and np.array_equal(segs[:len(
            world.static_segments)], world.static_segments)
        ax, ay, ex, ey, own = world.segment_components()
        assert np.array_equal(ax, segs[:, 0, 0]) and np.array_equal(ay, segs[:, 0, 1])
        assert np.array_equal(ex, segs[:, 1, 0] - segs[:, 0, 0]) and np.array_equal(ey, segs[:, 1, 1] - segs[:, 0, 1])
        assert np.array_equal(own, owner) and np.array_equal(mo, owner[len(world.static_segments):])
    # the numpy twin writes the same numbers
    args = (world._mover_edges, world.moving_refs(), world._edge_mover, 3)
    n = 3 + len(world._edge_mover)
    bufs = [np.zeros((n, 2, 2))] + [np.zeros(n) for _ in range(4)]
    other = [np.zeros((n, 2, 2))] + [np.zeros(n) for _ in range(4)]
    Wm.place_mover_edges_numpy(*args, *bufs)
    Wm.place_mover_edges(*args, *other)
    assert all(np.array_equal(a, b) for a, b in zip(bufs, other, strict=True))


def test_arrivals_are_counted_per_world_as_the_numpy_expression_counts_them(monkeypatch):
    from swarmshape import batch as B

    rng = np.random.default_rng(3)
    worlds, tol = 6, 1.5
    targets = rng.uniform(0.0, 10.0, (worlds, 3, 2))
    targets[::2, 2] = np.nan  # worlds with two targets only
    world_of = np.repeat(np.arange(worlds), 40)
    near = targets[world_of, rng.integers(0, 2, len(world_of))]
    ang = rng.uniform(0.0, 2 * np.pi, len(world_of))
    radius = rng.choice([0.5 * tol, tol, 2.0 * tol], len(world_of))  # inside, on and outside the tolerance
    p = near + radius[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    auto = B.batch_arrivals(p, world_of, targets, tol)  # compiled where numba is installed
    loops = B.batch_arrivals_loops(p, world_of, targets, tol)
    monkeypatch.setenv("SWARMSHAPE_NO_NUMBA", "1")
    reached, counts = B.batch_arrivals(p, world_of, targets, tol)
    for other in (auto, loops):
        assert np.array_equal(other[0], reached) and np.array_equal(other[1], counts)
    assert 0 < reached.sum() < len(p) and counts[::2, 2].sum() == 0
    d = np.linalg.norm(p[:, None] - targets[world_of], axis=2)
    assert np.array_equal(reached, np.nanmin(d, axis=1) <= tol)


@pytest.mark.parametrize("movers_per_world", [0, 2])
def test_walls_and_movers_near_each_agent_are_found_as_the_numpy_expression_finds_them(monkeypatch,
                                                                                       movers_per_world):
    from swarmshape import batch as B

    rng = np.random.default_rng(4)
    worlds, per = 5, 30
    layout = B.BatchLayout(offsets=np.stack([np.arange(worlds) * 30.0, np.zeros(worlds)], axis=1),
                           counts=np.full(worlds, per), world_of=np.repeat(np.arange(worlds), per),
                           starts=np.arange(worlds + 1) * per, pitch=np.array([30.0, 20.0]))
    sizes = np.tile([20.0, 10.0], (worlds, 1))
    p = layout.offsets[layout.world_of] + rng.uniform(-2.0, 22.0, (worlds * per, 2))  # some outside the walls
    movers = np.arange(worlds * movers_per_world, dtype=np.int64).reshape(worlds, movers_per_world)
    if movers_per_world:
        movers[0, 1] = -1  # a world with one mover fewer
    refs = layout.offsets[np.repeat(np.arange(worlds), movers_per_world)] + rng.uniform(0, 20, (movers.size, 2))
    reach = rng.uniform(2.0, 6.0, movers.size)
    auto = B.outside_and_near_movers(p, layout, sizes, movers, refs, reach)  # compiled where numba is installed
    loops = B.outside_and_near_movers_loops(p, layout.world_of, layout.offsets, sizes, movers, refs, reach)
    monkeypatch.setenv("SWARMSHAPE_NO_NUMBA", "1")
    numpy = B.outside_and_near_movers(p, layout, sizes, movers, refs, reach)
    for other in (auto, loops):
        assert all(np.array_equal(a, b) for a, b in zip(other, numpy, strict=True))
    assert 0 < numpy[0].sum() < len(p)
    assert (len(numpy[1]) > 0) == bool(movers_per_world)
