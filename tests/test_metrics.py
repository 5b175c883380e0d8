import numpy as np
import pytest

from swarmshape import metrics as M

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # sides 1, diagonals sqrt 2


def test_pair_counts():
    assert M.pair_count_within(SQUARE, 1.0) == 4
    assert M.pair_count_within(SQUARE, 1.0, strict=True) == 0
    assert M.pair_count_within(SQUARE, 1.5) == 6


def test_structural_densities_hand_computed():
    # 4 agents → 12 ordered pairs; 8 ordered side pairs at 1, 4 diagonal pairs at sqrt 2
    assert M.structural_density_6_25(SQUARE, 0.5) == pytest.approx(8 / 12)  # x <= 1
    assert M.structural_density_6_25(SQUARE, 0.75) == pytest.approx(1.0)  # x <= 1.5
    assert M.structural_density_4_50(SQUARE, 1.0) == pytest.approx(1.0)  # 1 <= x < 2
    assert M.structural_density_4_50(SQUARE, 0.6) == pytest.approx(8 / 12)  # 0.6 <= x < 1.2
    assert M.structural_density_5_13(SQUARE, 0.5) == pytest.approx(4 / 12)  # 1 < x <= 2
    assert M.structural_density_5_13(SQUARE, 0.25) == pytest.approx(8 / 12)  # 0.5 < x <= 1
    assert M.structural_density_5_13(SQUARE, 0.2) == pytest.approx(0.0)  # 0.4 < x <= 0.8
    # the lower bound of Eq. 5.13 is exclusive: 1 < x <= 2 drops the sides
    assert M.pair_fraction_between(SQUARE, 1.0, 2.0, lo_inclusive=False) == pytest.approx(4 / 12)


def test_formation_errors():
    # Eq. 7.1 with r_s = 0.5: in formation when 1 <= x <= 1.5 → all 12 pairs
    assert M.formation_error_7_1(SQUARE, 0.5) == pytest.approx(0.0)
    # r_s = 0.6: 1.2 <= x <= 1.8 → only diagonals (4 of 12)
    assert M.formation_error_7_1(SQUARE, 0.6) == pytest.approx(1 - 4 / 12)
    # Eq. 4.22 on the square's sides with desired distance 2: each edge (4 - 1)^2 = 9, doubled
    i, j = np.array([0, 1, 2, 3]), np.array([1, 2, 3, 0])
    assert M.formation_error_4_22(SQUARE, i, j, np.full(4, 2.0)) == pytest.approx(2 * 4 * 9)
    assert M.formation_error_4_22(SQUARE, i, j, np.ones(4)) == 0.0


def test_cohesion_index():
    d_ref = M.cohesion_reference_distance(4, 0.5)
    assert d_ref == pytest.approx(2 / 3 * np.sqrt(4 * 1.0 * np.sqrt(3) / 2 / np.pi))
    # square's mean distance to centroid is sqrt(0.5) ≈ 0.707 > d_ref ≈ 0.70 → CI just below 1
    assert M.cohesion_index(SQUARE, 0.5) == pytest.approx(d_ref / np.sqrt(0.5))
    assert M.cohesion_index(SQUARE * 10, 0.5) == pytest.approx(d_ref / np.sqrt(50))
    assert M.cohesion_index(SQUARE * 0.1, 0.5) == 1.0


def test_cov():
    assert M.coefficient_of_variation([1, 1, 1]) == 0.0
    assert M.coefficient_of_variation([1, 3]) == pytest.approx(0.5)


def test_lambda_min():
    # two agents 1 apart: F = [[0, 1], [1, 0]] → eigenvalues ±1
    assert M.distance_matrix_lambda_min(SQUARE[:2], 0.5) == pytest.approx(-1.0)
    # farther than 2 r_s: F = 0
    assert M.distance_matrix_lambda_min(SQUARE[:2], 0.4) == pytest.approx(0.0)


@pytest.mark.parametrize("n", [3, 30, 150])
def test_lambda_min_is_the_least_eigenvalue_of_the_dense_distance_matrix(n):
    """Eqs. 3.26-3.27 written out densely: the sparse build and the one-eigenvalue solver give its λ_min."""
    rng = np.random.default_rng(n)
    x = rng.uniform(0, 0.6 * np.sqrt(n), (n, 2))
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)
    f = np.where(d <= 2 * 0.5, d, 0.0)
    np.fill_diagonal(f, 0.0)
    assert M.distance_matrix_lambda_min(x, 0.5) == pytest.approx(np.linalg.eigvalsh(f)[0], abs=1e-12)


def test_obstacle_sensing_index():
    ids = np.array([[0, 0, -1], [0, 1, -1], [2, -1, -1], [-1, -1, -1]])
    so = M.obstacle_sensing_counts(ids, 3)
    assert so.tolist() == [2, 1, 1]  # agent 0 sees obstacle 0 twice but counts once
    assert M.obstacle_sensing_index(ids, 3) == pytest.approx(2 / 4)
    assert M.obstacle_sensing_index(np.full((2, 2), -1), 3) == 0.0


def test_tvi():
    assert M.travel_variance_index([2, 2, 2]) == pytest.approx(1.0)
    assert M.travel_variance_index([1, 0, 0, 0]) == pytest.approx(1 / 4)  # worst case 1/N
    assert M.travel_variance_index([1, 3]) == pytest.approx(16 / (2 * 10))


def test_areas_and_rates():
    assert M.unused_area(10.0, 2, 1.0) == pytest.approx(10 - 2 * np.pi)
    assert M.ellipse_area(2, 3) == pytest.approx(6 * np.pi)
    assert M.success_rate([True, False, True, True]) == 0.75


def test_collisions_and_distances():
    assert M.agent_collision_pairs(SQUARE, 0.5) == 0  # touching, not overlapping
    assert M.agent_collision_pairs(SQUARE, 0.51) == 4
    assert M.min_pair_distance(SQUARE) == pytest.approx(1.0)
    traj = np.array([SQUARE, SQUARE + [3, 4]])
    np.testing.assert_allclose(M.path_lengths(traj), 5.0)


def test_pair_metrics_match_individual_functions():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, (300, 2))
    got = M.pair_metrics(x, 0.5, 0.7)
    assert got["structural_density_4_50"] == pytest.approx(M.structural_density_4_50(x, 0.7))
    assert got["structural_density_5_13"] == pytest.approx(M.structural_density_5_13(x, 0.5))
    assert got["structural_density_6_25"] == pytest.approx(M.structural_density_6_25(x, 0.5))
    assert got["formation_error_7_1"] == pytest.approx(M.formation_error_7_1(x, 0.5))
    # against a brute-force count
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(300, 1)]
    assert M.pair_counts(x, [1.0, 0.5], [False, True]).tolist() == [int((d <= 1).sum()), int((d < 0.5).sum())]
    assert M.min_pair_distance(x) == pytest.approx(d.min())
    assert M.min_pair_distance(x, upper=d.min() / 2) == np.inf


def test_close_pair_distances():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, (200, 2))
    d = np.linalg.norm(x[:, None] - x[None], axis=-1)[np.triu_indices(200, 1)]
    got = np.sort(M.close_pair_distances(x, 0.3))
    np.testing.assert_allclose(got, np.sort(d[d <= 0.3]))


def test_at_a_target_matches_the_norm_expression():
    from swarmshape.metrics import at_a_target, at_a_target_loops

    rng = np.random.default_rng(14)
    p = rng.uniform(0, 50, (3000, 2))
    t = rng.uniform(0, 50, (3, 2))
    ref = np.linalg.norm(p[:, None] - t[None], axis=-1).min(axis=1) <= 6.0
    assert ref.any() and not ref.all()
    assert np.array_equal(at_a_target_loops(p, t, 6.0), ref)
    assert np.array_equal(at_a_target(p, t, 6.0), ref)
    d = rng.normal(0, 3, (5000, 2))
    assert np.array_equal(np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]), np.linalg.norm(d, axis=1))
