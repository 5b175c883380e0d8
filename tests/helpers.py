"""Shared helpers for the tests: small worlds and plain-loop reference implementations."""

import math

import numpy as np

from swarmshape.config import parse_scenario
from swarmshape.world import World


def make_world(obstacles, width=20.0, height=20.0, walls=True, reach=5.0):
    sc = parse_scenario(
        {
            "name": "t",
            "arena": {"width": width, "height": height, "walls": walls},
            "obstacles": obstacles,
            "targets": [[width - 1, height - 1]],
            "swarm": {"count": 1, "start": {"positions": [[0.5, 0.5]]}},
        }
    )
    return World(sc, reach=reach)


def reference_rays(world, origins, angles, range_max):
    """Plain loops over agents, rays and segments (the vectorised code must agree)."""
    segs, owner = world.segments()
    n, m = angles.shape
    ranges = np.full((n, m), math.inf)
    ids = np.full((n, m), -1)
    for i in range(n):
        px, py = origins[i]
        for k in range(m):
            dx, dy = math.cos(angles[i, k]), math.sin(angles[i, k])
            best, who = math.inf, -1
            for s in range(len(segs)):
                (ax, ay), (bx, by) = segs[s]
                ex, ey = bx - ax, by - ay
                den = dx * ey - dy * ex
                if abs(den) < 1e-12:
                    continue
                wx, wy = ax - px, ay - py
                t = (wx * ey - wy * ex) / den
                u = (wx * dy - wy * dx) / den
                if t >= 0 and -1e-12 <= u <= 1 + 1e-12 and t < best:
                    best, who = t, owner[s]
            if best <= range_max:
                ranges[i, k], ids[i, k] = best, who
    return ranges, ids


def reference_min_distance(world, point):
    segs, _ = world.segments()
    best = math.inf
    for (ax, ay), (bx, by) in segs:
        ex, ey = bx - ax, by - ay
        L = ex * ex + ey * ey
        t = 0.0 if L == 0 else max(0.0, min(1.0, ((point[0] - ax) * ex + (point[1] - ay) * ey) / L))
        cx, cy = ax + t * ex, ay + t * ey
        best = min(best, math.hypot(point[0] - cx, point[1] - cy))
    return best


#: Seeds the mission tests run: outcomes are judged as rates over them, never
#: on one seed's trajectory (floating-point sums differ between CPUs and
#: builds, and a long multi-agent trajectory amplifies the difference).
MISSION_SEEDS = (0, 1, 2)


def mission_runs(scenario, strategy=None, seeds=MISSION_SEEDS):
    """The results of one mission per seed."""
    from swarmshape import Simulation

    return [Simulation(scenario, strategy, seed=s).run() for s in seeds]


def count_true(flags) -> int:
    return sum(bool(f) for f in flags)
