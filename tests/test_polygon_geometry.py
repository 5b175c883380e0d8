import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmshape.regions.efa import (
    efa_coefficients,
    efa_fit,
    efa_offsets,
    free_space_profile,
    profile_contour,
)
from swarmshape.regions.packing import assign_circles, lattice_packing, pack_circles, trim_and_pack


def _dense(poly_xy, per_edge=25):
    pts = []
    for a, b in zip(poly_xy, np.roll(poly_xy, -1, axis=0), strict=True):
        for t in np.linspace(0, 1, per_edge, endpoint=False):
            pts.append(a + (b - a) * t)
    return np.asarray(pts)


def test_efa_of_a_circle_is_the_first_harmonic():
    s = np.linspace(0, 2 * np.pi, 100, endpoint=False)
    ring = np.stack([3 + 2 * np.cos(s), 1 + 2 * np.sin(s)], axis=1)
    co = efa_coefficients(ring, 3)
    np.testing.assert_allclose(co[0], [2.0, 0.0, 0.0, 2.0], atol=2e-3)
    np.testing.assert_allclose(co[1:], 0.0, atol=1e-9)
    np.testing.assert_allclose(efa_offsets(ring), (3.0, 1.0), atol=1e-9)


@pytest.mark.parametrize(
    "shape",
    [
        np.array([[0, 0], [2, 0], [2, 1], [0, 1.0]]),
        np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4.0]]),
        np.array([[0, 0], [3, 1], [5, 0], [4, 3], [1, 4.0]]),
    ],
    ids=["rectangle", "L", "irregular"],
)
def test_efa_error_falls_as_harmonics_rise(shape):
    ring = _dense(shape)
    truth = shapely.Polygon(shape)
    errs = [truth.symmetric_difference(shapely.Polygon(efa_fit(ring, n, 200))).area / truth.area for n in (1, 4, 14, 30)]
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False))
    assert errs[-1] < 0.02


def test_free_space_profile_orders_unordered_points():
    rng = np.random.default_rng(0)
    ang = rng.uniform(0, 2 * np.pi, 400)  # unordered points on a circle of radius 3
    pts = np.stack([3 * np.cos(ang), 3 * np.sin(ang)], axis=1)
    prof = free_space_profile(pts, (0.0, 0.0), r_max=10.0, bins=36)
    np.testing.assert_allclose(prof, 3.0)
    ring = profile_contour(prof, (0.0, 0.0), margin=0.5)
    assert shapely.Polygon(ring).is_valid
    np.testing.assert_allclose(np.linalg.norm(ring, axis=1), 2.5)
    # an empty sector reads r_max
    half = pts[pts[:, 1] > 0]
    prof = free_space_profile(half, (0.0, 0.0), r_max=10.0, bins=36)
    assert np.all(prof[18:] == 10.0) and np.all(prof[1:17] == pytest.approx(3.0))


def _random_polygon(draw):
    k = draw(st.integers(5, 10))
    rad = draw(st.lists(st.floats(2.0, 8.0), min_size=k, max_size=k))
    ang = np.sort(np.asarray(draw(st.lists(st.floats(0, 2 * np.pi), min_size=k, max_size=k, unique=True))))
    pts = np.stack([np.asarray(rad) * np.cos(ang), np.asarray(rad) * np.sin(ang)], axis=1)
    return shapely.Polygon(pts).buffer(0)


@settings(max_examples=30, deadline=None)
@given(data=st.data(), r=st.floats(0.4, 1.2))
def test_packings_never_overlap_or_leave_the_polygon(data, r):
    poly = _random_polygon(data.draw)
    if poly.is_empty or poly.geom_type != "Polygon":
        return
    for pts in (lattice_packing(poly, r, angles=3, offsets=2), trim_and_pack(poly, r, resolution=0.5)):
        if len(pts) > 1:
            d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts)) * 1e9
            assert d.min() >= 2 * r - 1e-7
        for p in pts:
            assert poly.contains(shapely.Point(p).buffer(r * (1 - 1e-6), quad_segs=16))


def test_trimming_packs_a_narrow_polygon_better():
    # a 14 x 3.8 strip holds two staggered rows of unit circles only when the rows touch its sides
    strip = shapely.box(0, 0, 14, 3.8)
    lat = lattice_packing(strip, 1.0)
    trim = trim_and_pack(strip, 1.0)
    assert len(lat) == 7 and len(trim) >= 12  # Fig. 5.7: trimming packs more than the lattice
    pts, method = pack_circles(strip, 1.0, 12)
    assert len(pts) == 12 and method == "trimming"
    L = shapely.Polygon([(0, 0), (12, 0), (12, 5), (5, 5), (5, 12), (0, 12)])
    assert len(trim_and_pack(L, 1.0)) >= len(lattice_packing(L, 1.0))


def test_assignment_is_a_bijection_of_minimum_cost():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, (12, 2))
    c = rng.uniform(0, 10, (12, 2))
    a = assign_circles(x, c)
    assert sorted(a.tolist()) == list(range(12))
    cost = np.linalg.norm(x - c[a], axis=1).sum()
    for _ in range(200):  # no random swap does better
        i, j = rng.choice(12, 2, replace=False)
        b = a.copy()
        b[i], b[j] = b[j], b[i]
        assert np.linalg.norm(x - c[b], axis=1).sum() >= cost - 1e-9
    few = assign_circles(x, c[:5])
    assert (few >= 0).sum() == 5 and len(set(few[few >= 0].tolist())) == 5


def test_polygon_strategy_params_rejected():
    from swarmshape import strategies
    from swarmshape.errors import ParameterError

    with pytest.raises(ParameterError) as exc:
        strategies.make("polygon", {"harmonics": 0, "points": 2, "bogus": 1}, "controller.params")
    assert any("controller.params.bogus: unknown parameter" in p for p in exc.value.problems)
    with pytest.raises(ParameterError) as exc:
        strategies.make("polygon", {"harmonics": 0, "points": 2}, "controller.params")
    text = "\n".join(exc.value.problems)
    assert "controller.params.harmonics: must be an integer >= 1, got 0" in text
    assert "controller.params.points: must be an integer >= 3, got 2" in text
    with pytest.raises(ParameterError) as exc:
        strategies.make("polygon", {"max_growth": 0.5, "bisections": -1}, "controller.params")
    text = "\n".join(exc.value.problems)
    assert "controller.params.max_growth: must be >= 1, got 0.5" in text
    assert "controller.params.bisections: must be an integer >= 0, got -1" in text


def test_polygon_strategy_on_ch5_irregular_50():
    from swarmshape import load_scenario

    from .helpers import count_true, mission_runs

    # past the first polygons, between the blocks and the disc: a rate over seeds
    sc = load_scenario("ch5-irregular-50", ["swarm.start={rectangle: {min: [21, 18], max: [29, 26]}}",
                                            "run.max_time=150"])
    runs = mission_runs(sc, "polygon")
    assert count_true(r.summary["success"] for r in runs) >= 2
    assert all(r.summary["obstacle_collisions"] == 0 and r.summary["agent_collisions"] == 0 for r in runs)
    for res in runs:
        ts = res.timeseries
        assert ts["circles"].max() == 14 and ts["unused_area"].notna().any()
        assert res.summary["structural_density_kind"] == "Eq. 5.13"
