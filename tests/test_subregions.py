import numpy as np
import pytest

from swarmshape.control import VirtualRegion
from swarmshape.regions.subregions import (
    allocate_counts,
    area_theorem_holds,
    assign_groups,
    find_openings,
    merge_axes,
    opening_geometry,
    promote_leaders,
    regions_intersect,
    subregion_areas,
    subregion_axes,
)


def _profile(peaks, bins=72, base=2.0, height=6.0, width=4):
    prof = np.full(bins, base)
    for k in peaks:
        for d in range(-width, width + 1):
            prof[(k + d) % bins] = max(prof[(k + d) % bins], height - abs(d) * (height - base) / (width + 1))
    return prof


@pytest.mark.parametrize("peaks", [[18], [10, 40], [5, 30, 55], [70]], ids=["one", "two", "three", "across-zero"])
def test_openings_on_synthetic_profiles(peaks):
    prof = _profile(peaks)
    found = find_openings(prof, prominence=1.0)
    assert sorted(p for _, p, _ in found) == sorted(peaks)
    for left, pk, right in found:
        assert prof[left] < prof[pk] and prof[right] < prof[pk]


def test_noise_is_not_an_opening():
    rng = np.random.default_rng(0)
    prof = 3.0 + 0.05 * rng.standard_normal(72)
    assert find_openings(prof, prominence=1.0) == []


def test_opening_geometry_and_subregions():
    prof = np.full(4, 2.0)
    l1, l2, width, centre = opening_geometry((0.0, 0.0), prof, (0, 1, 1))
    assert width == pytest.approx(np.linalg.norm(l1 - l2)) and np.allclose(centre, (l1 + l2) / 2)
    # Eq. 6.8: areas in proportion to the openings; Eq. 6.9 with semi-axes
    areas = subregion_areas([2.0, 6.0], 40.0)
    np.testing.assert_allclose(areas, [10.0, 30.0])
    a, b = subregion_axes(areas, [2.0, 6.0], clearance=0.25, b_min=0.5)
    np.testing.assert_allclose(b, [0.75, 2.75])
    np.testing.assert_allclose(np.pi * a * b, areas)


@pytest.mark.parametrize("n", [1, 7, 50, 100, 1000])
def test_allocation_is_a_partition_of_n(n):
    w = np.array([3.3, 1.1, 5.6])
    c = allocate_counts(w, n)
    assert c.sum() == n and np.all(c >= 0)
    assert np.all(np.abs(c - w / w.sum() * n) < 1.0)  # largest remainder: within one of the quota


def test_capacity_assignment_gives_each_agent_one_group():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, (30, 2))
    centres = np.array([[0.0, 0.0], [10.0, 0.0], [5.0, 10.0]])
    counts = allocate_counts([1, 1, 1], 30)
    g = assign_groups(x, centres, counts)
    assert np.all(g >= 0) and np.bincount(g, minlength=3).tolist() == counts.tolist()
    leaders = promote_leaders(x, g, centres)
    for j, c in enumerate(centres):
        members = np.flatnonzero(g == j)
        assert leaders[j] == members[np.argmin(np.linalg.norm(x[members] - c, axis=1))]
    # a failed leader is replaced by the next nearest member (Eq. 6.14)
    ok = np.ones(30, bool)
    ok[leaders[0]] = False
    again = promote_leaders(x, g, centres, eligible=ok)
    assert again[0] != leaders[0] and g[again[0]] == 0


def test_merge_geometry_and_area_theorem():
    areas = [np.pi * 2 * 1, np.pi * 3 * 1.5]
    a, b = merge_axes(areas, [1.0, 1.5])
    assert b == 1.5 and np.pi * a * b == pytest.approx(sum(areas))
    assert area_theorem_holds(np.pi * a * b, 0.5, [10, 12])  # 6.5 pi >= 0.25 pi * 22
    assert not area_theorem_holds(np.pi * a * b, 0.5, [20, 20])
    r1 = VirtualRegion(np.array([0.0, 0.0]), 2.0, 1.0)
    r2 = VirtualRegion(np.array([3.5, 0.0]), 2.0, 1.0)
    r3 = VirtualRegion(np.array([10.0, 0.0]), 2.0, 1.0)
    m = regions_intersect([r1, r2, r3])
    assert m[0, 1] and not m[0, 2] and not m[1, 2]
