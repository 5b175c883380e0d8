import dataclasses
import math

import numpy as np
import pytest
import shapely
from shapely.geometry import MultiPoint

from swarmshape import Simulation, load_scenario
from swarmshape.control.ellipse import EllipseStrategy, ellipse_local_control, region_metric
from swarmshape.errors import ParameterError
from swarmshape.formation import (
    FormationGraph,
    candidate_trees,
    check_formation_spec,
    embed_in_ellipse,
    make_formation,
    mismatch_factor,
    shape_match,
    spanning_tree_count,
)
from swarmshape.neighbors import NeighborList
from swarmshape.regions.ellipse import (
    ellipse_polygon,
    fit_to_gap,
    free_space_gap,
    initial_radius,
    normalized_radius,
    outside_region,
    region_clear,
    two_means,
)
from swarmshape.runtime import MissionContext

from .helpers import count_true, mission_runs


def test_normalized_radius_and_threshold_rule():
    c = np.array([1.0, 2.0])
    pts = np.array([[3.0, 2.0], [1.0, 3.0], [1.0, 2.0], [5.0, 2.0]])
    q = normalized_radius(pts, c, 2.0, 1.0, 0.0)
    np.testing.assert_allclose(q, [1.0, 1.0, 0.0, 2.0])
    rot = normalized_radius(np.array([[1.0, 4.0]]), c, 2.0, 1.0, math.pi / 2)
    assert rot[0] == pytest.approx(1.0)
    # Eq. 4.26: only points outside the region are obstacle readings
    assert outside_region(pts, c, 2.0, 1.0, 0.0).tolist() == [True, True, False, True]


def test_fit_to_gap_hand_case():
    # Eq. 4.34/4.35: gap 4 m, clearance 0.5 → b = 1.5, area of r_c = 3 conserved
    area = math.pi * 9
    a, b = fit_to_gap(3.0, 4.0, 0.5, 0.4, area)
    assert b == pytest.approx(1.5) and a == pytest.approx(6.0)
    # a wide gap keeps the circle
    assert fit_to_gap(3.0, 20.0, 0.5, 0.4, area) == pytest.approx((3.0, 3.0))
    # never narrower than b_min
    a, b = fit_to_gap(3.0, 0.5, 0.5, 0.4, area)
    assert b == pytest.approx(0.4) and a * b == pytest.approx(9.0)


def test_gap_between_two_walls():
    # two walls across the heading (+y) with a 4 m gap between x = 8 and x = 12
    left = np.stack([np.linspace(0, 8, 30), np.full(30, 10.0)], axis=1)
    right = np.stack([np.linspace(12, 20, 30), np.full(30, 10.0)], axis=1)
    pts = np.vstack([left, right])
    gap = free_space_gap(pts, np.array([10.0, 5.0]), np.array([0.0, 1.0]))
    assert gap["b_fs"] == pytest.approx(4.0)
    np.testing.assert_allclose(gap["mid"], [10.0, 10.0])
    np.testing.assert_allclose(gap["axis"], [0.0, 1.0], atol=1e-12)
    labels = two_means(pts, np.array([1.0, 0.0]))
    assert set(labels[:30]) == {labels[0]} and set(labels[30:]) == {1 - labels[0]}
    # points on one side only do not make a gap
    assert free_space_gap(left + [20, 0], np.array([10.0, 5.0]), np.array([0.0, 1.0])) is None


def test_the_mouth_of_a_side_passage_is_not_a_gap_ahead():
    # two dividers end at y = 17 with a lane between x = 44 and x = 62 going up (+y); the swarm
    # below them heads along the stem (+x, a little up): it walks past the lane's mouth
    corner_l = np.stack([np.full(10, 44.0), np.linspace(17.0, 22.0, 10)], axis=1)
    corner_r = np.stack([np.full(10, 62.0), np.linspace(17.0, 22.0, 10)], axis=1)
    pts = np.vstack([corner_l, corner_r])
    centre = np.array([53.0, 13.0])
    assert free_space_gap(pts, centre, np.array([0.96, 0.26])) is None
    # heading into the lane, the same mouth is the gap ahead
    gap = free_space_gap(pts, centre, np.array([0.0, 1.0]))
    assert gap["b_fs"] == pytest.approx(18.0)
    np.testing.assert_allclose(gap["axis"], [0.0, 1.0], atol=1e-12)
    # within 60 degrees of the heading it still counts
    assert free_space_gap(pts, centre, np.array([np.sin(0.9), np.cos(0.9)])) is not None


def test_region_clear_and_initial_radius():
    pts = np.array([[3.0, 0.0]])
    assert region_clear(pts, np.zeros(2), 2.0, 1.0, 0.0, 0.5)
    assert not region_clear(pts, np.zeros(2), 2.0, 1.0, 0.0, 1.5)
    # 50 agents, r_s = 0.5: the thesis measures 57.65 unit² (Fig. 4.13)
    r = initial_radius(50, 0.5, 0.68)
    assert math.pi * r * r == pytest.approx(57.75, abs=0.1)


def test_region_metric_shapes_the_pull():
    M = region_metric(4.0, 1.0, 0.0, 2.0)
    np.testing.assert_allclose(M, np.diag([0.25, 4.0]))
    assert np.linalg.det(M) == pytest.approx(1.0)
    np.testing.assert_allclose(region_metric(2.0, 2.0, 0.7, 2.0), np.eye(2), atol=1e-12)


def test_local_controller_converges_into_ellipse():
    rng = np.random.default_rng(0)
    x = rng.uniform(-6, 6, (40, 2))
    members = np.ones(40, bool)
    a, b, th = 4.0, 1.6, 0.4
    r_c = math.sqrt(a * b)
    nl = NeighborList(3.0)
    R_s = math.sqrt(a * b / 40)
    for _ in range(600):
        u = ellipse_local_control(x, members, np.zeros(2), a, b, th, r_c, k_c=0.6, k_f=2.0, k_b=3.0,
                                  R_s=R_s, neighbors=nl)
        n = np.linalg.norm(u, axis=1, keepdims=True)
        x = x + 0.05 * u * np.minimum(1, 1 / np.maximum(n, 1e-9))
    assert np.mean(normalized_radius(x, np.zeros(2), a, b, th) <= 1.05) >= 0.95


def test_formations_and_spanning_trees():
    f = make_formation("triangular", 6, 1.0)
    assert f.n == 6 and f.adjacency.sum() == 2 * 9  # a 3-row triangle has 9 unit edges
    i, j, rho = f.edges()
    np.testing.assert_allclose(rho, 1.0)
    K4 = ~np.eye(4, dtype=bool)
    assert spanning_tree_count(K4) == pytest.approx(16.0)  # Cayley: 4^(4-2)
    trees = candidate_trees(K4, 100, np.random.default_rng(0))
    assert len(trees) == 16  # all of them, deduplicated
    assert all(t.sum() == 2 * 3 for t in trees)
    assert len(candidate_trees(K4, 5, np.random.default_rng(0))) == 5  # bounded
    for name in ("pentagon", "line", "lattice"):
        g = make_formation(name, 7, 1.0)
        assert g.n == 7 and np.all(g.adjacency == g.adjacency.T)


def test_shape_matching_picks_template_closest_tree():
    layout = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    f = FormationGraph("square", layout, ~np.eye(4, dtype=bool))
    a, b, margin = 4.0, 0.6, 0.1
    best, info = shape_match(f, a, b, 100, np.random.default_rng(0), margin)
    template = shapely.Polygon(ellipse_polygon((0, 0), a, b, 0.0, 64))
    rho = np.linalg.norm(layout[:, None] - layout[None], axis=-1)
    scores = []
    for t in candidate_trees(f.adjacency, 100, np.random.default_rng(0)):
        pos = embed_in_ellipse(layout, t, rho, a - margin, b - margin)
        scores.append(mismatch_factor(template, MultiPoint([tuple(p) for p in pos]).convex_hull.buffer(margin)))
    assert info["zeta"] == pytest.approx(min(scores))
    assert info["candidates"] == 16 and info["spanning_trees"] == pytest.approx(16)
    assert np.all(normalized_radius(best.layout, np.zeros(2), a, b, 0.0) <= 1 + 1e-9)


def test_mismatch_factor_hand_case():
    A = shapely.box(0, 0, 2, 1)
    assert mismatch_factor(A, A) == pytest.approx(1 / 2)  # Z = 1, X = 1 (one template area)
    B = shapely.box(0, 0, 1, 1)
    # Z = 2 / 1, X = 1/2 → ζ = 2 / 2.5
    assert mismatch_factor(A, B) == pytest.approx(0.8)
    assert mismatch_factor(A, shapely.box(5, 5, 6, 6)) == 1.0


def test_bad_params_are_reported_before_the_run():
    sc = load_scenario("ch4-six")
    with pytest.raises(ParameterError) as exc:
        Simulation(sc, EllipseStrategy(formation={"positions": [[0, 0], [1, 0]]}))
    assert "formation.positions: has 2 points but the swarm has 6 agents" in exc.value.problems[0]
    from swarmshape import strategies

    with pytest.raises(ParameterError) as exc:
        strategies.make("ellipse", {"k_c": -1, "formation": "hexagon", "failure_window": 1}, "controller.params")
    text = "\n".join(exc.value.problems)
    assert "controller.params.k_c: must be > 0, got -1" in text
    assert "controller.params.formation: unknown formation 'hexagon'" in text
    assert "failure_window" in text
    assert check_formation_spec({"name": "line", "spacing": 0}) == [".spacing: must be > 0, got 0"]


def test_failure_detected_and_area_shrinks():
    sc = load_scenario("ch4-maze-80", ["run.max_time=30", "faults=[{at: 5.0, kind: actuator, agents: [3, 7]}]"])
    res = Simulation(sc, "ellipse", seed=0).run()
    det = [e for e in res.events if e["kind"] == "failure_detected"]
    assert det and sorted(sum((e["agents"] for e in det), [])) == [3, 7]
    assert det[0]["t"] - 5.0 < 3.0  # within a few replans
    area0 = math.pi * initial_radius(50, 0.5, 0.68) ** 2
    assert res.summary["region_area_final"] == pytest.approx(area0 * 48 / 50, rel=1e-6)
    assert res.summary["agent_collisions"] == 0 and res.summary["obstacle_collisions"] == 0


def test_ch4_six_integration():
    # just below the first (4 m) gap, through both gaps to the target: a rate over seeds
    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [23, 8.5], radius: 2.5}}", "run.max_time=150"])
    runs = mission_runs(sc, "ellipse")
    assert count_true(r.summary["success"] for r in runs) >= 2
    assert all(r.summary["obstacle_collisions"] == 0 and r.summary["agent_collisions"] == 0 for r in runs)
    for res in runs:
        fe = res.timeseries["formation_error_4_22"].to_numpy()
        if res.summary["success"]:
            assert fe[-1] < 0.01 * fe[0]  # the formation error returns near zero (Fig. 4.12b)
        ts = res.timeseries
        assert "region_a" in ts and ts["region_b"].min() < ts["region_a"].max()  # squeezed at the gap


def _obs(positions, points, t):
    from swarmshape.control import Observation

    n = len(positions)
    m = len(points) // n + 1
    hits = np.full((n, m, 2), np.nan)
    flat = hits.reshape(-1, 2)
    flat[: len(points)] = points
    ranges = np.linalg.norm(hits - positions[:, None, :], axis=-1)
    ranges = np.where(np.isfinite(ranges), ranges, np.inf)
    return Observation(t, positions, np.zeros_like(positions), np.zeros(n), np.ones(n, bool), ranges, hits,
                       np.array([[10.0, 30.0]]))


def test_region_waits_while_a_moving_obstacle_closes_the_gap():
    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [10, 10], radius: 2}}", "targets=[[10, 30]]"])
    st = EllipseStrategy(initial_radius=1.2)
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    x = np.array([[9.0, 9.5], [10.0, 9.5], [11.0, 9.5], [9.5, 10.5], [10.5, 10.5], [10.0, 11.2]])
    left = np.stack([np.linspace(5, 8.5, 12), np.full(12, 13.0)], axis=1)
    right = np.stack([np.linspace(11.5, 15, 12), np.full(12, 13.0)], axis=1)
    st.plan(_obs(x, np.vstack([left, right]), 0.0))
    c1 = st.center.copy()
    st.plan(_obs(x, np.vstack([left, right]), 0.25))
    assert not st.waiting and st.center[1] > c1[1]  # a static gap: the region advances
    c2 = st.center.copy()
    closing = right - [1.5, 0]  # the right-hand obstacle moved into the gap
    st.plan(_obs(x, np.vstack([left, closing]), 0.5))
    assert st.waiting
    np.testing.assert_allclose(st.center, c2)  # Eq. 4.37: hold until the free space reopens


def test_cohesion_radius_eq_4_45():
    # R_s = sqrt(a b / N): a 50-agent circle of area 57.75 has R_s = 0.607
    r = initial_radius(50, 0.5, 0.68)
    assert math.sqrt(r * r / 50) == pytest.approx(0.6065, abs=1e-3)


@pytest.mark.slow
def test_thousand_agents_through_a_corridor():
    res = Simulation(load_scenario("ch4-corridor-1000"), "ellipse", seed=0).run()
    s = res.summary
    assert s["success"] and s["obstacle_collisions"] == 0 and s["agent_collisions"] == 0


def _failures_over_windows(st, observe, u, replans: int = 12) -> list[int]:
    """Agents ``st`` declares failed over ``replans`` replans of ``observe(t)``, commanded ``u`` 5 steps each."""
    flagged = []
    for k in range(replans):
        obs = observe(0.25 * k)
        plan = st.plan(obs)
        flagged += [a for e in plan.events if e.kind == "failure_detected" for a in e.agents]
        for _ in range(5):
            st.note_command(obs, u)
    return flagged


@pytest.mark.parametrize("held", [False, True], ids=["free", "held-in-contact"])
def test_an_agent_held_against_an_obstacle_is_not_a_failure(held):
    """Eq. 4.46 flags an agent that does not move as commanded, unless an obstacle holds it."""
    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [10, 10], radius: 2}}", "targets=[[10, 30]]"])
    st = EllipseStrategy(initial_radius=1.2)
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    x = np.array([[9.0, 9.5], [10.0, 9.5], [11.0, 9.5], [9.5, 10.5], [10.5, 10.5], [10.0, 11.2]])
    body = sc.swarm.body_radius
    pts = np.array([[9.0 - 1.1 * body, 9.5]]) if held else np.zeros((0, 2))
    u = np.zeros((6, 2))
    u[0] = [-1.0, 0.0]  # agent 0 is told to move and does not
    assert _failures_over_windows(st, lambda t: _obs(x, pts, t), u) == ([] if held else [0])


@pytest.mark.parametrize("memory", [0.0, 5.0], ids=["no-memory", "memory"])
def test_gap_memory_keeps_squeezing_when_the_walls_drop_out_of_sight(memory):
    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [10, 10], radius: 2}}", "targets=[[10, 30]]"])
    st = EllipseStrategy(initial_radius=2.0, gap_memory=memory)
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    x = np.array([[9.0, 9.5], [10.0, 9.5], [11.0, 9.5], [9.5, 10.5], [10.5, 10.5], [10.0, 11.2]])
    left = np.stack([np.linspace(4, 8.0, 12), np.full(12, 13.0)], axis=1)
    right = np.stack([np.linspace(12.0, 16, 12), np.full(12, 13.0)], axis=1)
    st.plan(_obs(x, np.vstack([left, right]), 0.0))
    b1 = st.axes[1]
    assert b1 < 2.0  # squeezing toward the 4 m gap
    st.plan(_obs(x, np.zeros((0, 2)), 0.25))  # nobody senses the walls this time
    if memory:
        assert st.axes[1] < b1  # the remembered gap: still squeezing
    else:
        assert st.axes[1] > b1  # relaxing back toward the circle
    st.plan(_obs(x, np.zeros((0, 2)), 0.25 + memory + 0.5))
    assert st.remembered_gap is not None and st.axes[1] > st.min_minor_axis


def test_gap_memory_validated():
    from swarmshape import strategies

    with pytest.raises(ParameterError, match="controller.params.gap_memory: must be >= 0, got -1"):
        strategies.make("ellipse", {"gap_memory": -1}, "controller.params")


def _unicycle_obs(positions, headings, t):
    from swarmshape.control import Observation

    n = len(positions)
    return Observation(t, positions, np.zeros_like(positions), headings, np.ones(n, bool),
                       np.full((n, 1), np.inf), np.full((n, 1, 2), np.nan), np.array([[10.0, 30.0]]))


@pytest.mark.parametrize("facing", [False, True], ids=["turning-away", "facing-its-command"])
def test_a_differential_drive_turning_in_place_is_not_a_failure(facing):
    """Eq. 4.46 compares motion with the travel the drive could deliver: along the heading, never backwards."""
    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [10, 10], radius: 2}}", "targets=[[10, 30]]",
                                   "swarm.dynamics=unicycle"])
    st = EllipseStrategy(initial_radius=1.2)
    ctx = MissionContext.from_scenario(sc)
    assert ctx.dynamics == "unicycle"
    st.reset(ctx, np.random.default_rng(0))
    x = np.array([[9.0, 9.5], [10.0, 9.5], [11.0, 9.5], [9.5, 10.5], [10.5, 10.5], [10.0, 11.2]])
    headings = np.zeros(6)
    headings[0] = math.pi if facing else 0.0  # agent 0 is told to go -x and does not move
    u = np.zeros((6, 2))
    u[0] = [-1.0, 0.0]
    assert _failures_over_windows(st, lambda t: _unicycle_obs(x, headings, t), u) == ([0] if facing else [])


def test_drivable_velocity_keeps_the_forward_part_of_a_unicycle_command():
    from swarmshape.control.ellipse import drivable_velocity

    u = np.array([[1.0, 0.0], [0.0, 2.0], [-1.0, 0.0]])
    h = np.zeros(3)
    np.testing.assert_allclose(drivable_velocity(u, h, "unicycle"), [[1.0, 0.0], [0.0, 0.0], [0.0, 0.0]], atol=1e-12)
    np.testing.assert_array_equal(drivable_velocity(u, h, "single_integrator"), u)


def test_chapter_7_arena_robots_are_not_taken_for_failed_ones():
    # 20 cm/s differential-drive robots in centimetres: none declared failed, a rate over seeds
    runs = [Simulation(load_scenario("ch7-arena-390x170", ["run.max_time=40"]), "ellipse", seed=s).run()
            for s in (0, 1)]
    assert all(r.summary["failures_detected"] == 0 for r in runs)
    assert all(r.summary["obstacle_collisions"] == 0 for r in runs)


def test_an_agent_against_a_corner_another_agent_sensed_is_not_a_failure():
    """Blocked, not broken: a point any agent sensed in the window within 2 body radii holds it (Eq. 4.46)."""
    from swarmshape.control import Observation

    sc = load_scenario("ch4-six", ["swarm.start={disc: {center: [10, 10], radius: 2}}", "targets=[[10, 30]]"])
    st = EllipseStrategy(initial_radius=1.2)
    st.reset(MissionContext.from_scenario(sc), np.random.default_rng(0))
    x = np.array([[9.0, 9.5], [10.0, 9.5], [11.0, 9.5], [9.5, 10.5], [10.5, 10.5], [10.0, 11.2]])
    body = sc.swarm.body_radius
    corner = np.array([9.0 - 1.05 * body, 9.5 - 1.05 * body])  # beside agent 0, between its rays
    hits = np.full((6, 1, 2), np.nan)
    hits[3, 0] = corner  # agent 3 saw it
    ranges = np.where(np.isfinite(hits[..., 0]), np.linalg.norm(hits[:, :, :] - x[:, None, :], axis=-1), np.inf)
    obs_with = Observation(0.0, x, np.zeros_like(x), np.zeros(6), np.ones(6, bool), ranges, hits,
                           np.array([[10.0, 30.0]]))
    u = np.zeros((6, 2))
    u[0] = [-1.0, -1.0]  # agent 0 is told to move into the corner and does not
    assert _failures_over_windows(st, lambda t: dataclasses.replace(obs_with, t=t), u) == []


@pytest.mark.parametrize("crowd", [0, 5, 60, 400])
def test_region_search_compiled_path_chooses_as_the_loop(crowd, monkeypatch):
    """The candidates tested in one compiled pass give the loop's region and side, over random scenes."""
    import swarmshape.regions.ellipse as ell
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(crowd)
    for _ in range(30):
        pts = rng.normal(0, 6, (crowd, 2))
        center = rng.normal(0, 2, 2)
        steer = rng.normal(size=2)
        steer /= np.linalg.norm(steer)
        a, b = sorted(rng.uniform(0.5, 4, 2), reverse=True)
        shapes = ell.candidate_shapes((a * 1.3, b * 0.8, 0.2), (a, b, float(rng.uniform(-3, 3))))
        args = (pts, center, steer, float(rng.choice([0.0, 0.4])), 0.7, shapes, float(rng.choice([-1.0, 1.0])), 0.3)
        extra = (np.array([-steer[1], steer[0]]), tuple(v * args[6] if v else v for v in ell.LATERAL_TRIALS))
        with monkeypatch.context() as mp:
            mp.setattr(ell, "have_numba", lambda: False)
            ref = ell.search_region_move(*args)
            mp.setattr(ell, "_first_clear_compiled", ell.first_clear_loops)  # the loop twin, numba or not
            got = [ell._search_compiled_path(*args, *extra)]
        if have_numba():
            got.append(ell._search_compiled_path(*args, *extra))
        for g in got:
            assert g[1] == ref[1]
            assert (g[0] is None) == (ref[0] is None)
            if ref[0] is not None:
                assert np.array_equal(g[0][0], ref[0][0]) and g[0][1:] == ref[0][1:]
