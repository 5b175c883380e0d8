import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmshape.world import SensorModel, cast_rays, ray_angles
from swarmshape.world.geometry import point_segment_distance
from swarmshape.world.grid import SegmentGrid

from .helpers import make_world, reference_min_distance, reference_rays

OBSTACLES = [
    {"rectangle": {"min": [5, 5], "max": [7, 12]}},
    {"polygon": [[12, 3], [16, 4], [14, 8]]},
    {"circle": {"center": [13, 14], "radius": 2}},
    {"moving": {"circle": {"center": [4, 16], "radius": 1}, "velocity": [0.5, 0]}},
]


@pytest.fixture(scope="module")
def world():
    return make_world(OBSTACLES)


def test_vectorised_matches_loop(world):
    rng = np.random.default_rng(0)
    pts = rng.uniform(0.3, 19.7, size=(400, 2))
    pts = pts[~world.inside_obstacle(pts)][:150]  # agents never sit inside obstacles
    ang = ray_angles(rng.uniform(-np.pi, np.pi, len(pts)), 8, np.pi / 4)
    r, ids = cast_rays(world, pts, ang, 4.0)
    rr, rids = reference_rays(world, pts, ang, 4.0)
    np.testing.assert_allclose(r, rr, rtol=0, atol=1e-9)
    assert np.array_equal(ids, rids)


def test_moving_obstacle_is_seen_and_moves(world):
    pts = np.array([[1.0, 16.0]])
    ang = np.zeros((1, 1))
    r0, ids0 = cast_rays(world, pts, ang, 5.0)
    assert ids0[0, 0] == world.moving_ids[0]
    w = make_world(OBSTACLES)
    w.step(1.0)
    r1, _ = cast_rays(w, pts, ang, 5.0)
    assert r1[0, 0] == pytest.approx(r0[0, 0] + 0.5, abs=1e-6)


def test_grid_query_matches_brute_force(world):
    rng = np.random.default_rng(1)
    pts = rng.uniform(-1, 21, size=(300, 2))
    segs = world.static_segments
    grid = SegmentGrid(segs, 3.0, world.bounds, cell=1.7)
    pi, si = grid.query(pts, 3.0)
    d = point_segment_distance(pts[:, None, :], segs[None, :, 0], segs[None, :, 1])
    brute = {(i, s) for i, s in zip(*np.nonzero(d <= 3.0), strict=True)}
    assert set(zip(pi.tolist(), si.tolist(), strict=True)) == brute


def test_clearance_matches_loop(world):
    rng = np.random.default_rng(2)
    pts = rng.uniform(0.5, 19.5, size=(60, 2))
    c = world.clearance(pts, 3.0)
    for p, v in zip(pts, c, strict=True):
        ref = reference_min_distance(world, p)
        assert (v == np.inf and ref > 3.0) or v == pytest.approx(ref, abs=1e-9)


@settings(max_examples=80, deadline=None)
@given(
    x=st.floats(0.3, 19.7), y=st.floats(0.3, 19.7), heading=st.floats(-np.pi, np.pi),
    m=st.integers(1, 16), rmax=st.floats(0.5, 8.0),
)
def test_hits_lie_on_boundaries_within_range(x, y, heading, m, rmax):
    w = make_world(OBSTACLES[:3])
    model = SensorModel(count=m, spacing=2 * np.pi / m, range_max=rmax)
    rd = model.sense(w, np.array([[x, y]]), np.array([heading]), np.random.default_rng(0))
    assert not np.any(np.isnan(rd.ranges))
    fin = np.isfinite(rd.ranges)
    assert np.all(rd.ranges[fin] >= 0) and np.all(rd.ranges[fin] <= rmax + 1e-9)
    assert np.all(np.isnan(rd.hit_points[~fin]))
    segs, _ = w.segments()
    for p in rd.hit_points[fin]:
        d = point_segment_distance(p[None, :], segs[:, 0], segs[:, 1]).min()
        assert d < 1e-7


def test_noise_dropout_and_failures():
    w = make_world(OBSTACLES[:1])
    pos = np.full((200, 2), [4.0, 8.0])
    heads = np.zeros(200)
    clean = SensorModel(count=1, spacing=1.0, range_max=5.0).sense(w, pos, heads, np.random.default_rng(0))
    assert np.allclose(clean.ranges, 1.0)
    noisy = SensorModel(count=1, spacing=1.0, range_max=5.0, noise_std=0.1).sense(
        w, pos, heads, np.random.default_rng(0)
    )
    assert 0.05 < np.std(noisy.ranges) < 0.15
    drop = SensorModel(count=1, spacing=1.0, range_max=5.0, dropout=0.5).sense(
        w, pos, heads, np.random.default_rng(0)
    )
    lost = np.isinf(drop.ranges).mean()
    assert 0.35 < lost < 0.65
    working = np.ones(200, dtype=bool)
    working[:10] = False
    dead = SensorModel(count=1, spacing=1.0, range_max=5.0).sense(w, pos, heads, np.random.default_rng(0), working)
    assert np.all(np.isinf(dead.ranges[:10])) and np.all(np.isfinite(dead.ranges[10:]))


def test_fan_of_five_sonars():
    w = make_world([])
    model = SensorModel(count=5, spacing=np.pi / 4, offset=-np.pi / 2, range_max=50)
    rd = model.sense(w, np.array([[10.0, 10.0]]), np.array([0.0]), np.random.default_rng(0))
    # rays at -90, -45, 0, 45, 90 degrees: the walls are 10 m away straight ahead and to the sides
    np.testing.assert_allclose(rd.ranges[0, [0, 2, 4]], 10.0)
    np.testing.assert_allclose(rd.ranges[0, [1, 3]], 10.0 * np.sqrt(2))


@pytest.mark.parametrize("with_ids", [True, False], ids=["ids", "no-ids"])
def test_compiled_ray_casting_is_bit_identical(world, with_ids):
    import swarmshape.world.sensing as sensing
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(3)
    pts = rng.uniform(0.3, 19.7, size=(600, 2))
    pts = pts[~world.inside_obstacle(pts)]
    ang = ray_angles(rng.uniform(-np.pi, np.pi, len(pts)), 12, np.pi / 6)
    ang[:5] = 0.0  # axis-parallel rays: ties between segments and zero denominators
    ref = cast_rays(world, pts, ang, 4.0, with_ids=with_ids, kernel="numpy")
    given = cast_rays(world, pts, ang, 4.0, directions=(np.cos(ang), np.sin(ang)), with_ids=with_ids)
    np.testing.assert_array_equal(given[0], ref[0])  # directions passed in or computed for the agents near walls
    compiled = sensing._cast_compiled
    impls = [sensing.cast_rays_loops] + ([compiled] if have_numba() else [])
    try:
        for impl in impls:
            sensing._cast_compiled = impl
            got = sensing.cast_rays(world, pts, ang, 4.0, with_ids=with_ids, kernel="numba" if have_numba() else "numpy")
            if not have_numba():  # route through the loop entry point by hand
                got = _loops_cast(sensing, world, pts, ang, with_ids)
            np.testing.assert_array_equal(got[0], ref[0])
            if with_ids:
                np.testing.assert_array_equal(got[1], ref[1])
            else:
                assert got[1] is None
    finally:
        sensing._cast_compiled = compiled
    assert np.isfinite(ref[0]).sum() > 100  # the check saw hits


def _loops_cast(sensing, world, pts, ang, with_ids):
    n, m = ang.shape
    ranges = np.full((n, m), np.inf)
    ids = np.full((n, m), -1, dtype=np.int64) if with_ids else np.empty((0, m), dtype=np.int64)
    pi, si = world.query_segments(pts, 4.0, exact=False)
    sensing.cast_rays_loops(pts, np.cos(ang), np.sin(ang), pi, pi, si, *world.segment_components(), 4.0,
                            ranges, ids, with_ids)
    return ranges, ids if with_ids else None


def test_sensor_model_rejects_unknown_kernel(world):
    model = SensorModel(count=4, spacing=np.pi / 2, range_max=3.0, kernel="gpu")
    with pytest.raises(ValueError, match="kernel: must be one of"):
        model.sense(world, np.array([[1.0, 1.0]]), np.zeros(1), np.random.default_rng(0))


@pytest.mark.parametrize("exact", [True, False], ids=["exact", "boxes"])
def test_grid_query_kernels_agree_exactly(exact):
    import swarmshape.world.grid as grid_mod
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(5)
    segs = rng.uniform(0, 40, (120, 2, 2))
    segs[:5, 1] = segs[:5, 0]  # degenerate segments (points)
    grid = SegmentGrid(segs, reach=3.0, bounds=(0, 0, 40, 40))
    pts = rng.uniform(-2, 42, (800, 2))  # some outside the bounds: border cells
    saved = grid_mod.have_numba
    try:
        grid_mod.have_numba = lambda: False
        ref = grid.query(pts, 2.5, exact=exact)
    finally:
        grid_mod.have_numba = saved
    got = grid_mod.grid_query_loops(*grid.loop_args(pts, 2.5, exact))
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_array_equal(a, b)
    if have_numba():
        for a, b in zip(grid.query(pts, 2.5, exact=exact), ref, strict=True):
            np.testing.assert_array_equal(a, b)
    assert len(ref[0]) > 200


@pytest.mark.parametrize("noise", [0.0, 0.05], ids=["exact", "noisy"])
def test_sensor_model_kernels_agree_exactly(world, noise):
    from swarmshape.accel import have_numba

    if not have_numba():
        pytest.skip("numba not installed: only the numpy kernels exist")
    rng = np.random.default_rng(9)
    pts = rng.uniform(0.3, 19.7, size=(500, 2))
    pts = pts[~world.inside_obstacle(pts)]
    heads = rng.uniform(-np.pi, np.pi, len(pts))
    out = []
    for kernel in ("numpy", "numba"):
        model = SensorModel(count=8, spacing=np.pi / 4, range_max=4.0, noise_std=noise, dropout=0.1, kernel=kernel)
        out.append(model.sense(world, pts, heads, np.random.default_rng(1), with_ids=True))
    a, b = out
    np.testing.assert_array_equal(a.ranges, b.ranges)
    np.testing.assert_array_equal(a.hit_points, b.hit_points)
    np.testing.assert_array_equal(a.hit_ids, b.hit_ids)
    assert np.isfinite(a.ranges).sum() > 100
