"""Packing benchmark (issue: strategy polygon): 20 polygons, lattice vs trimming-and-packing.

Usage::

    python benchmarks/bench_packing.py

Twenty polygons — narrow strips, L shapes, irregular star-shaped polygons and
a few EFA contours — each packed with circles of radius r = 1 by translated
lattice packing and by trimming and packing. For each: the area in units of
π r², lattice and trimming counts, the count ``pack_circles`` returns for
``N = floor(area / (1.3 π r²))`` (the largest N the area target covers) and the
time of each method.
"""

from __future__ import annotations

import math
import time

import numpy as np
import shapely

from swarmshape.regions.efa import efa_fit
from swarmshape.regions.packing import lattice_packing, pack_circles, trim_and_pack


def polygons() -> list[tuple[str, shapely.Polygon]]:
    rng = np.random.default_rng(0)
    out = []
    for w, length in ((2.3, 20), (3.0, 16), (3.8, 14), (4.5, 12), (5.5, 10)):
        out.append((f"strip {w}x{length}", shapely.box(0, 0, length, w)))
    for arm in (2.5, 3.2, 4.0, 5.0, 6.0):
        out.append((f"L arm {arm}", shapely.Polygon([(0, 0), (12, 0), (12, arm), (arm, arm), (arm, 12), (0, 12)])))
    for k in range(6):
        m = int(rng.integers(6, 11))
        ang = np.sort(rng.uniform(0, 2 * np.pi, m))
        rad = rng.uniform(3, 8, m)
        out.append((f"irregular {k}", shapely.Polygon(np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1)).buffer(0)))
    for k in range(4):
        m = 40
        ang = np.linspace(0, 2 * np.pi, m, endpoint=False)
        rad = 5 + rng.uniform(-1.5, 1.5) * np.cos(3 * ang + k) + 0.8 * np.sin(5 * ang)
        ring = np.stack([rad * np.cos(ang) * (1 + 0.3 * k), rad * np.sin(ang)], 1)
        out.append((f"EFA contour {k}", shapely.Polygon(efa_fit(ring, 14, 100)).buffer(0)))
    return out


def main() -> None:
    r = 1.0
    print(f"{'polygon':<16} {'area/pi r2':>10} {'lattice':>7} {'trim':>5} {'N(1.3)':>6} {'packed':>6}"
          f" {'lattice ms':>10} {'trim ms':>8}")
    worst_ok = True
    for name, poly in polygons():
        t0 = time.perf_counter()
        lat = lattice_packing(poly, r)
        t1 = time.perf_counter()
        trim = trim_and_pack(poly, r)
        t2 = time.perf_counter()
        n = int(math.floor(poly.area / (1.3 * math.pi * r * r)))
        packed, _ = pack_circles(poly, r, n)
        worst_ok &= len(packed) >= n
        print(f"{name:<16} {poly.area / math.pi:>10.1f} {len(lat):>7d} {len(trim):>5d} {n:>6d} {len(packed):>6d}"
              f" {1e3 * (t1 - t0):>10.1f} {1e3 * (t2 - t1):>8.1f}")
    print("pack_circles reaches N = floor(area / 1.3 pi r^2) on every polygon:", worst_ok)


if __name__ == "__main__":
    main()
