"""The threaded kernels (numba ``parallel=True``): the same numbers as their numpy twins, for 1 and 2 threads."""

from __future__ import annotations

import numpy as np
import pytest

from swarmshape import accel, bench
from swarmshape import metrics as M

needs_numba = pytest.mark.skipif(not accel.have_numba(), reason="the fast extra (numba) is not installed")


@pytest.fixture
def thread_counts():
    """Run a body under 1 and 2 threads, restoring the count."""
    before = accel.threads()
    yield [1, 2]
    accel.set_threads(before)


def test_set_threads_checks_its_argument(thread_counts):
    with pytest.raises(ValueError, match="threads"):
        accel.set_threads(0)
    assert accel.set_threads(1) == 1
    assert accel.threads() == 1


def test_repulsion_and_velocity_sums_agree_exactly():
    from swarmshape.control import apf

    rng = np.random.default_rng(3)
    n, p = 400, 6000
    i, j = rng.integers(0, n, p), rng.integers(0, n, p)
    diff, w, v = rng.normal(size=(p, 2)), rng.random(p), rng.normal(size=(n, 2))
    ref = apf.repulsion_and_velocity_sums(n, i, j, diff, w, v, "numpy")
    impls = [apf.repulsion_and_velocity_sums_loops]
    if accel.have_numba():
        impls.append(lambda *a: apf.repulsion_and_velocity_sums(*a, "numba"))
    for impl in impls:
        got = impl(n, i, j, diff, w, v)
        assert all(np.array_equal(a, b) for a, b in zip(got, ref, strict=True))
    # v̄ and the degree by hand for one agent
    k = int(i[0])
    mine = np.r_[j[i == k], i[j == k]]
    assert ref[1][k] == len(mine)
    np.testing.assert_allclose(ref[2][k], v[mine].sum(axis=0))


def _segments(rng, count):
    a = rng.uniform(-10, 110, (count, 2))
    return a, a + rng.normal(0, 8, (count, 2))


@needs_numba
@pytest.mark.parametrize("skip", [0.0, 0.7])
def test_segment_clear_threads_agree_with_numpy(skip, thread_counts):
    from swarmshape.nav.occupancy import GridSpec
    from swarmshape.nav.route import segment_clear

    rng = np.random.default_rng(1)
    spec = GridSpec((-3.0, -2.0), 0.25, (300, 400))
    passable = rng.random(spec.shape) > 0.002
    a, b = _segments(rng, 3000)  # x samples well over PARALLEL_MIN: the threaded loop
    ref = segment_clear(spec, passable, a, b, skip, kernel="numpy")
    assert 0.5 < ref.mean() < 0.99  # both answers occur
    for t in thread_counts:
        accel.set_threads(t)
        assert np.array_equal(segment_clear(spec, passable, a, b, skip, kernel="numba"), ref)
    assert np.array_equal(segment_clear(spec, passable, a[:3], b[:3], skip, kernel="numba"), ref[:3])  # serial


def test_segment_clear_loops_blocked_and_open():
    """A hand-made grid: a wall column blocks the segments across it, not those beside it."""
    from swarmshape.nav.route import segment_clear_loops

    passable = np.ones((10, 10), dtype=bool)
    passable[2:8, 5] = False  # cells x in [5, 6), y in [2, 8)
    a = np.array([[0.5, 4.5], [0.5, 9.5], [0.5, 4.5]])
    b = np.array([[9.5, 4.5], [9.5, 9.5], [5.2, 4.5]])
    s = np.linspace(0, 1, 40)
    length = np.linalg.norm(b - a, axis=1)
    got = segment_clear_loops(a, b, length, s, passable, 0.0, 0.0, 1.0, 10, 10, 0.0)
    assert got.tolist() == [False, True, False]
    # skipping the first 5 m of the third segment leaves only its blocked end... which is within the skip
    got = segment_clear_loops(a[2:], b[2:], length[2:], s, passable, 0.0, 0.0, 1.0, 10, 10, 5.0)
    assert got.tolist() == [True]


@needs_numba
def test_segment_cost_threads_agree_with_numpy(thread_counts):
    from swarmshape.nav.occupancy import GridSpec
    from swarmshape.nav.route import segment_cost

    rng = np.random.default_rng(2)
    spec = GridSpec((-3.0, -2.0), 0.25, (300, 400))
    speed = np.where(rng.random(spec.shape) > 0.01, rng.uniform(0.1, 1.0, spec.shape), 0.0)
    a, b = _segments(rng, 3000)
    ref = segment_cost(spec, speed, a, b, 0.1, kernel="numpy")
    for t in thread_counts:
        accel.set_threads(t)
        assert np.array_equal(segment_cost(spec, speed, a, b, 0.1, kernel="numba"), ref)
    assert np.array_equal(segment_cost(spec, speed, a[:3], b[:3], 0.1, kernel="numba"), ref[:3])  # serial


def test_segment_cost_is_length_over_speed_and_counts_slow_cells_at_the_floor():
    """A hand-made grid: half speed on the right half, a blocked column counted at the floor."""
    from swarmshape.nav.occupancy import GridSpec
    from swarmshape.nav.route import segment_cost

    spec = GridSpec((0.0, 0.0), 1.0, (10, 10))
    speed = np.ones(spec.shape)
    speed[:, 5:] = 0.5
    speed[0:2, 2] = 0.0  # cells x in [2, 3), y in [0, 2)
    a = np.array([[0.0, 5.5], [5.0, 5.5], [0.0, 5.5], [0.0, 1.0]])
    b = np.array([[5.0, 5.5], [10.0, 5.5], [10.0, 5.5], [4.0, 1.0]])
    for kernel in ("numpy", "numba") if accel.have_numba() else ("numpy",):
        got = segment_cost(spec, speed, a, b, 0.25, kernel=kernel)
        np.testing.assert_allclose(got, [5.0, 10.0, 15.0, 3.0 + 1.0 / 0.25], rtol=1e-12)


@pytest.mark.parametrize("impl", ["blocks", "parallel"])
def test_filter_pairs_blocks_agree_exactly(impl, thread_counts):
    import swarmshape.neighbors as nb

    rng = np.random.default_rng(0)
    x = rng.uniform(0, 30, (3000, 2))
    i, j = nb.neighbor_pairs(x, 1.8)
    assert len(i) > 2 * nb.PAIR_BLOCK  # several blocks
    ref = nb.filter_pairs(x, i, j, 1.5**2)
    if impl == "parallel" and not accel.have_numba():
        pytest.skip("the fast extra (numba) is not installed")
    for t in thread_counts:
        accel.set_threads(t)
        run = nb.kept_pairs_blocks if impl == "blocks" else nb._kept_blocks.parallel
        got = run(x, i, j, 2.25, nb._NO_SCALE, False)
        assert all(np.array_equal(a, b) for a, b in zip(got, ref, strict=True))


def _clouds():
    rng = np.random.default_rng(0)
    lattice = bench._hex_disc(3000, 0.5, np.array([50.0, 50.0]))  # exact ties at the lattice spacing
    return {"uniform": rng.uniform(0, 30, (2000, 2)), "lattice": lattice,
            "straggler": np.r_[lattice, [[1e4, 1e4]]], "rounded": rng.normal(0, 3, (500, 2)).round(1)}


@pytest.mark.parametrize("cloud", ["uniform", "lattice", "straggler", "rounded"])
def test_pair_counts_and_min_distance_by_cells_match_the_kd_tree(cloud, thread_counts):
    x = _clouds()[cloud]
    radii, strict = [0.5, 1.0, 1.0, 2.0, 1.0, 1.5], [True, True, False, False, True, False]
    ref = M.pair_counts(x, radii, strict, tree=M._tree(x))
    for t in thread_counts:
        accel.set_threads(t)
        assert np.array_equal(M.pair_counts(x, radii, strict), ref)
        for upper in (2.0, 0.5, 0.05):
            assert M.min_pair_distance(x, upper) == M.min_pair_distance(x, upper, tree=M._tree(x))


def test_cell_pair_counts_loops_by_hand():
    """Three agents on a line, 1 m apart: pairs within 1.0 and 2.0 m, each counted once at the lower index."""
    x = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    order, starts, lo, cell, nx, ny = M.cell_list(x, 2.0)
    got = M.cell_pair_counts_loops(x[order], starts, lo[0], lo[1], cell, nx, ny, np.array([1.0, 4.0]))
    assert got.sum(axis=0).tolist() == [2, 3]
    near = M.cell_nearest_loops(x[order], starts, lo[0], lo[1], cell, nx, ny, 4.0)
    assert sorted(near.tolist()) == [1.0, 1.0, 1.0]


@needs_numba
def test_a_mission_is_the_same_on_one_and_two_threads(thread_counts):
    """A dense 600-agent apf swarm for 15 steps: the threaded cell-list metrics and map marking run."""
    from swarmshape.config import parse_scenario
    from swarmshape.runtime import Mission
    from swarmshape.sim import make_strategy

    sc = parse_scenario(bench.bench_scenario(600, "dense"))
    out = []
    for t in thread_counts:
        accel.set_threads(t)
        m = Mission.from_scenario(sc, make_strategy(sc, "apf"))
        m.reset(0)
        for _ in range(15):
            m.step()
        out.append((m.observation.positions.copy(), m.collisions.summary(), m.recorder.recorder.timeseries()))
    assert np.array_equal(out[0][0], out[1][0])
    assert out[0][1] == out[1][1]
    assert out[0][2].equals(out[1][2])  # the recorded metrics: pair counts and minimum distances among them


def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return sorted({lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"})


@needs_numba
def test_a_step_runs_blas_on_one_thread_and_gives_the_count_back():
    """Inside a step numba's kernels hold the cores; the user's BLAS thread count is restored after it."""
    pytest.importorskip("threadpoolctl")
    from threadpoolctl import threadpool_limits

    from swarmshape.config import parse_scenario
    from swarmshape.runtime import Mission, Monitor
    from swarmshape.sim import make_strategy

    class BlasWatch(Monitor):
        def reset(self, context):
            self.seen_ = []

        def update(self, truth, plan, reading):
            self.seen_.extend(_blas_threads())

    sc = parse_scenario(bench.bench_scenario(60, "dense"))
    watch = BlasWatch()
    m = Mission.from_scenario(sc, make_strategy(sc, "apf"), monitors=[watch])
    m.reset(0)
    with threadpool_limits(limits=2, user_api="blas"):
        users = _blas_threads()  # 2, or fewer on a machine with fewer cores
        for _ in range(3):
            m.step()
        after = _blas_threads()
    assert watch.seen_ and set(watch.seen_) == {1}
    assert after == users


def test_one_blas_thread_does_nothing_without_numba(monkeypatch):
    monkeypatch.setenv("SWARMSHAPE_NO_NUMBA", "1")
    guard = accel.OneBlasThread()
    with guard():
        pass
    assert guard.controller_ is None


def test_sweep_workers_start_with_one_numba_thread(monkeypatch):
    import os

    from swarmshape import experiments

    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    with experiments._single_threaded_workers():
        assert os.environ["NUMBA_NUM_THREADS"] == "1"
    assert "NUMBA_NUM_THREADS" not in os.environ


@pytest.mark.parametrize("impl", ["blocks", "parallel"])
def test_decay_exponents_blocks_agree_exactly(impl, thread_counts):
    import swarmshape.neighbors as nb

    rng = np.random.default_rng(2)
    x = rng.uniform(0, 30, (3000, 2))
    scale = rng.uniform(0.4, 1.2, len(x))
    i, j = nb.neighbor_pairs(x, 1.8)
    ref = nb.decay_exponents_loops(x, i, j, 1.5**2, scale)
    if impl == "parallel" and not accel.have_numba():
        pytest.skip("the fast extra (numba) is not installed")
    run = nb.kept_pairs_blocks if impl == "blocks" else nb._kept_blocks.parallel
    for t in thread_counts:
        accel.set_threads(t)
        got = run(x, i, j, 2.25, scale, True)
        assert all(np.array_equal(a, b) for a, b in zip(got, ref, strict=True))


def test_descend_kernels_walk_the_same_cells(thread_counts):
    """Random costs with walls (inf), holes (NaN) and ties: the compiled walk and the loop take numpy's cells."""
    from swarmshape.nav.route import NEIGHBOURS, descend, descend_loops

    rng = np.random.default_rng(0)
    f = rng.random((120, 150)) * 100
    f[30:40, 20:90] = np.inf
    f[5, 5] = np.nan
    f[60:70, 60:70] = f[60:70, 60:70].round(0)
    iy, ix = rng.integers(0, 120, 500), rng.integers(0, 150, 500)
    ref = descend(f, iy, ix, 30, kernel="numpy")
    got = [descend_loops(np.pad(f, 1, constant_values=np.inf), iy[:40], ix[:40], 30, NEIGHBOURS)]
    ref_head = (ref[0][:40], ref[1][:40])
    assert all(np.array_equal(a, b) for a, b in zip(got[0], ref_head, strict=True))
    if accel.have_numba():
        for t in thread_counts:
            accel.set_threads(t)
            assert all(np.array_equal(a, b) for a, b in zip(descend(f, iy, ix, 30, kernel="numba"), ref, strict=True))


def test_ray_cells_compiled_marks_the_same_cells(monkeypatch, thread_counts):
    import swarmshape.nav.occupancy as occ

    rng = np.random.default_rng(0)
    spec = occ.GridSpec((-5.0, -5.0), 0.25, (200, 260))
    n, m = 600, 8
    origins = rng.uniform(-8, 70, (n, 2))  # some outside the grid
    angles = rng.uniform(-4, 4, (n, m))
    ranges = np.where(rng.random((n, m)) < 0.5, rng.uniform(0, 6, (n, m)), np.inf)
    args = (spec, origins, angles, ranges, rng.random((n, m)) < 0.7, 0.1, 5.0, rng.random(n) < 0.9)
    with monkeypatch.context() as mp:
        mp.setattr(occ, "have_numba", lambda: False)
        ref = occ.ray_cells(*args)
        mp.setattr(occ, "have_numba", lambda: True)
        mp.setattr(occ, "_free_compiled", type("Loop", (), {"parallel": staticmethod(occ.free_cells_loops),
                                                            "__call__": staticmethod(occ.free_cells_loops)})())
        loops = occ.ray_cells(*args)
    assert all(np.array_equal(a, b) for a, b in zip(loops, ref, strict=True))
    if accel.have_numba():
        for t in thread_counts:
            accel.set_threads(t)
            assert all(np.array_equal(a, b) for a, b in zip(occ.ray_cells(*args), ref, strict=True))


@needs_numba
@pytest.mark.parametrize("exact", [True, False])
def test_grid_query_blocks_give_the_serial_pairs_in_order(exact, thread_counts):
    from swarmshape.world import grid as G

    rng = np.random.default_rng(8)
    a, b = _segments(rng, 3000)
    g = G.SegmentGrid(np.stack([a, b], axis=1), 3.0, (0.0, 0.0, 100.0, 100.0), cell=1.5)
    points = rng.uniform(-5, 105, (9000, 2))
    args = g.loop_args(points, 2.5, exact)
    want = G._query_compiled(*args)
    for t in thread_counts:
        accel.set_threads(t)
        got = G._query_blocks.parallel(*args)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    assert G.grid_query_blocks(*g.loop_args(points[:300], 2.5, exact))[0].tolist() == \
        G.grid_query_loops(*g.loop_args(points[:300], 2.5, exact))[0].tolist()


@needs_numba
def test_ray_cast_groups_read_what_the_serial_cast_reads(thread_counts):
    from swarmshape.config import parse_scenario
    from swarmshape.world import sensing as S
    from swarmshape.world.world import World

    rng = np.random.default_rng(4)
    boxes = [{"rectangle": {"min": c.tolist(), "max": (c + rng.uniform(0.5, 3, 2)).tolist()}}
             for c in rng.uniform(2, 95, (150, 2))]
    world = World(parse_scenario({"name": "boxes", "arena": {"width": 100, "height": 100}, "obstacles": boxes,
                                  "targets": [[50, 50]], "swarm": {"count": 1, "start": {"positions": [[1, 1]]}}}))
    origins = rng.uniform(1, 99, (6000, 2))
    angles = S.ray_angles(rng.uniform(-np.pi, np.pi, 6000), 8, np.pi / 4)
    before = S.CAST_PARALLEL_MIN
    try:
        S.CAST_PARALLEL_MIN = 10**12
        want = S._cast_rays(world, origins, angles, 5.0, None, True, "numba")
        for t in thread_counts:
            accel.set_threads(t)
            S.CAST_PARALLEL_MIN = 0
            got = S._cast_rays(world, origins, angles, 5.0, None, True, "numba")
            assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    finally:
        S.CAST_PARALLEL_MIN = before
    assert np.isfinite(want[0]).any() and (want[1] >= 0).any()


def test_apf_obstacle_terms_compiled_and_loops_agree_exactly():
    from swarmshape.control import apf
    from swarmshape.neighbors import NeighborList

    rng = np.random.default_rng(2)
    n, m = 1500, 8
    x = rng.uniform(0, 60, (n, 2))
    v = rng.normal(size=(n, 2))
    hp = x[:, None, :] + rng.normal(0, 2, (n, m, 2))
    hp[rng.random((n, m)) < 0.5] = np.nan
    hp[5, 3] = hp[5, 2]  # two readings at one distance: the lower ray is the nearest
    want = apf.sensed_readings(x, hp, 2.5)
    got = apf.sensed_readings_loops(x, hp, 2.5)
    assert all(np.array_equal(a, b) for a, b in zip(want, got, strict=True))
    ag, ray, rel, dist = want
    weight = np.exp(-dist**2) / dist
    avoid, who, first = apf.readings_sums_loops(n, ag, weight, rel, dist)
    from swarmshape.neighbors import scatter_add

    assert np.array_equal(avoid, scatter_add(n, ag, weight[:, None] * rel))
    w2, f2 = apf.nearest_reading(n, m, ag, ray, dist)
    assert np.array_equal(who, w2) and np.array_equal(first, f2)
    if accel.have_numba():
        kw = dict(k_g=2.0, delta=4.0, r_s=1.0, goal_speed=0.7, goal_slow_radius=3.0, neighbor_radius=5.0,
                  oa_range=2.5)
        a = apf.apf_terms(x, v, np.ones(n, bool), hp, np.array([50.0, 50.0]),
                          neighbors=NeighborList(5.0, kernel="numpy"), **kw)
        b = apf.apf_terms(x, v, np.ones(n, bool), hp, np.array([50.0, 50.0]),
                          neighbors=NeighborList(5.0, kernel="numba"), **kw)
        assert all(np.array_equal(a[k], b[k]) for k in a)
    # the goal term, one target per agent: the loops against the numpy expression
    target = x + rng.normal(0, 4, (n, 2))
    dsafe = np.maximum(dist, 1e-9)
    want = 2.0 * (apf.goal_velocity(x, target, 0.7, 3.0, rel, dsafe, who, first) - v)
    assert np.array_equal(apf.goal_term_loops(x, v, target, 0.7, 3.0, 2.0, who, first, rel, dsafe), want)


def test_ray_directions_are_numpys_cos_and_sin(thread_counts):
    from swarmshape.world.sensing import ray_directions, ray_directions_loops

    rng = np.random.default_rng(11)
    angles = rng.uniform(-40, 40, (1500, 8))
    agents = np.sort(rng.choice(1500, 900, replace=False))
    want = np.cos(angles[agents]), np.sin(angles[agents])
    cos, sin = np.empty_like(want[0]), np.empty_like(want[0])
    ray_directions_loops(angles, agents[:50], cos[:50], sin[:50])
    assert np.array_equal(cos[:50], want[0][:50]) and np.array_equal(sin[:50], want[1][:50])
    assert all(np.array_equal(a, b) for a, b in zip(ray_directions(angles, agents, "numpy"), want, strict=True))
    if accel.have_numba():
        for t in thread_counts:
            accel.set_threads(t)
            got = ray_directions(angles, agents, "numba")  # 7,200 rays: the threaded compilation
            assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


@needs_numba
def test_near_refs_threads_give_the_serial_pairs_in_order(thread_counts):
    from swarmshape.world import world as W

    rng = np.random.default_rng(12)
    refs = rng.uniform(0, 100, (400, 2))
    reach = rng.uniform(0.5, 3.0, 400)
    points = rng.uniform(-2, 102, (9000, 2))
    cells = W.RefCells.build(refs, float(reach.max()))
    args = (points, refs, reach * reach, float(cells.lo[0]), float(cells.lo[1]), cells.cell, cells.nx, cells.ny,
            cells.first, cells.count, cells.order)
    want = W._near_refs_compiled(*args)
    assert len(want[0]) > 1000
    for t in thread_counts:
        accel.set_threads(t)
        got = W._near_refs_compiled.parallel(*args)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])
    small = W.near_refs_loops(points[:200], *args[1:])
    keep = want[0] < 200
    assert np.array_equal(small[0], want[0][keep]) and np.array_equal(small[1], want[1][keep])


@pytest.mark.parametrize("count", [300, 9000])
def test_near_any_is_the_exact_query_marked(count, thread_counts):
    from swarmshape.world import grid as G

    rng = np.random.default_rng(13)
    a, b = _segments(rng, 200)
    g = G.SegmentGrid(np.stack([a, b], axis=1), 3.0, (0.0, 0.0, 100.0, 100.0), cell=1.5)
    points = rng.uniform(-5, 105, (count, 2))
    for radius in (0.4, 1.0, 2.5):
        rows, _ = g.query(points, radius, exact=True)
        want = np.zeros(count, dtype=bool)
        want[rows] = True
        assert 0 < want.sum() < count
        for t in thread_counts:
            accel.set_threads(t)
            assert np.array_equal(g.near_any(points, radius), want)
        first = G.grid_query_loops(*g.loop_args(points[:100], radius, True, first_only=True))[0]
        assert np.array_equal(first, np.flatnonzero(want[:100]))
