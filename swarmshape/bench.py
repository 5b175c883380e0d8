"""``swarmshape bench``: what a step of the whole loop costs on this machine, phase by phase, as users run it.

Each case is a :class:`~swarmshape.runtime.Mission` of one registered
strategy, stepped as ``swarmshape run`` steps it — sensing, planning at its
replan period (amortised over the steps), acting, the plant's step
(dynamics, the motion resolver, a moving obstacle), the monitors and the
recorder at its default cadence — in a world of :data:`OBSTACLES` polygon
obstacles with 8 sensor rays per agent. Agents start either **dense** (a
disc packed at r^s, the way a formation starts) or **sparse** (random free
points in a disc nine times its area). The figures are wall milliseconds per
step of each phase (:data:`~swarmshape.runtime.PHASES`) and agent-steps per
second, the thread count of the parallel kernels and the process's peak
resident memory so far (one case per process gives each case's own peak).
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from .accel import threads

__all__ = ["bench_scenario", "bench_case", "bench_batch_case", "bench_table", "STARTS", "OBSTACLES"]

#: Polygon obstacles of every bench world (half rectangles, half 32-sided circles) and a moving one.
OBSTACLES = 60
#: Start kinds: a disc packed at r^s, or random free points in a disc three times its radius.
STARTS = ("dense", "sparse")
#: The swarm's repulsion radius r^s and body radius [m] (the scenarios' defaults).
R_S, BODY = 0.5, 0.2
#: Simulated time of a bench mission [s]: sets the recorder's default cadence (every 2nd step).
MAX_TIME = 100.0
#: Warm-up steps before timing (first compiles and caches).
WARMUP = 3


def _hex_disc(n: int, spacing: float, centre: np.ndarray) -> np.ndarray:
    """The ``n`` points of a hexagonal lattice of ``spacing`` nearest ``centre`` (a packed disc)."""
    side = int(math.ceil(math.sqrt(n / 0.9))) + 2
    i, j = np.meshgrid(np.arange(-side, side + 1), np.arange(-side, side + 1))
    pts = np.c_[(i + 0.5 * (j % 2)).ravel() * spacing, j.ravel() * spacing * math.sqrt(3) / 2]
    order = np.argsort(np.einsum("ij,ij->i", pts, pts), kind="stable")
    return pts[order[:n]] + centre


def bench_scenario(n: int, start: str = "dense", seed: int = 0) -> dict:
    """A bench world for ``n`` agents: its scenario mapping (arena, obstacles, start, sensors, run)."""
    if start not in STARTS:
        raise ValueError(f"start: must be one of {', '.join(STARTS)}, got {start!r}")
    rng = np.random.default_rng(seed)
    disc = R_S * math.sqrt(n / 0.9) / 2 + R_S  # the packed disc's radius
    side = max(200.0, 8.0 * disc)
    centre = np.array([0.25 * side, 0.25 * side])
    keep_out = (3.0 if start == "sparse" else 1.0) * disc + 5.0
    target = np.array([0.8 * side, 0.8 * side])
    obstacles = []
    while len(obstacles) < OBSTACLES:
        c = rng.uniform(0.05 * side, 0.95 * side, 2)
        if np.linalg.norm(c - centre) < keep_out + 8.0 or np.linalg.norm(c - target) < 12.0:
            continue
        size = float(rng.uniform(1.0, 4.0))
        if len(obstacles) % 2:
            obstacles.append({"circle": {"center": c.round(2).tolist(), "radius": size}})
        else:
            obstacles.append({"rectangle": {"min": (c - size).round(2).tolist(), "max": (c + size).round(2).tolist()}})
    mover = centre + [keep_out + 6.0, 0.0]
    obstacles.append({"moving": {"circle": {"center": mover.round(2).tolist(), "radius": 2.0}, "velocity": [0.0, 0.3]}})
    swarm_start = ({"positions": _hex_disc(n, R_S, centre).round(4).tolist()} if start == "dense"
                   else {"disc": {"center": centre.tolist(), "radius": 3.0 * disc}})
    return {
        "name": f"bench-{start}-{n}", "seed": seed, "arena": {"width": side, "height": side},
        "obstacles": obstacles, "targets": [target.tolist()], "goal_tolerance": max(5.0, disc),
        "swarm": {"count": n, "start": swarm_start, "body_radius": BODY, "repulsion_radius": R_S,
                  "dynamics": "double_integrator", "max_speed": 1.0},
        "sensors": {"count": 8, "range_max": 5.0},
        "controller": {"kind": "apf", "params": {}},
        "run": {"dt": 0.05, "replan_period": 0.25, "max_time": MAX_TIME},
    }


def bench_case(strategy: str, n: int, start: str, steps: int, seed: int = 0) -> dict:
    """One case: ``steps`` timed mission steps (after :data:`WARMUP`); ms per step per phase and agent-steps/s."""
    from .config import parse_scenario
    from .runtime import Mission
    from .sim import make_strategy

    scenario = parse_scenario(bench_scenario(n, start, seed))
    mission = Mission.from_scenario(scenario, make_strategy(scenario, strategy))
    mission.reset(seed)
    return _timed_row(mission, steps, {"strategy": strategy, "start": start, "agents": n}, n)


def _timed_row(run, steps: int, row: dict, agents: int) -> dict:
    """``row`` with the figures of ``steps`` timed steps of ``run`` (a mission or a batch) after :data:`WARMUP`."""
    from .runtime import PHASES

    for _ in range(WARMUP):
        if not run.done:
            run.step()
    before = run.phase_times
    t0 = time.perf_counter()
    done = 0
    while done < steps and not run.done:
        run.step()
        done += 1
    wall = time.perf_counter() - t0
    after = run.phase_times
    row = {**row, "steps": done, "ms_per_step": 1e3 * wall / max(done, 1)}
    for p in PHASES:
        row[f"{p}_ms"] = 1e3 * (after[p] - before[p]) / max(done, 1)
    row["agent_steps_per_s"] = agents * done / wall if wall > 0 else float("nan")
    row["threads"] = threads()
    row["peak_rss_mib"] = peak_rss_mib()
    return row


def bench_batch_case(strategy: str, n: int, start: str, steps: int, worlds: int, seed: int = 0) -> dict:
    """``worlds`` bench worlds of ``n`` agents (world ``b`` drawn from ``seed + b``) as one
    :class:`~swarmshape.batch.BatchMission`; the figures of :func:`bench_case` for all of them.

    The strategy runs with ``route: false`` (a batch has no shared map per
    world); ``agent_steps_per_s`` counts every world's agents.
    """
    from .batch import BatchMission
    from .config import parse_scenario
    from .control import strategies

    scenarios = [parse_scenario(bench_scenario(n, start, seed + b)) for b in range(worlds)]
    batch = BatchMission(scenarios, strategies.make(strategy, {"route": False}, where="--strategies"))
    batch.reset([seed + b for b in range(worlds)])
    return _timed_row(batch, steps, {"strategy": f"{strategy} × {worlds} worlds", "start": start, "agents": n},
                      n * worlds)


def peak_rss_mib() -> float:
    """This process's peak resident memory so far [MiB] (``getrusage``; NaN where the platform has none)."""
    try:
        import resource
    except ImportError:  # not on Windows
        return float("nan")
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kib / 1024.0 if sys.platform != "darwin" else kib / 2**20  # macOS reports bytes


def bench_table(rows: list[dict]) -> str:
    """The rows as a Markdown table."""
    from .runtime import PHASES

    head = ("| strategy | start | N | ms/step | " + " | ".join(PHASES)
            + " | agent-steps/s | threads | peak RSS MiB |")
    lines = [head, "|---|---|---:|---:|" + "---:|" * len(PHASES) + "---:|---:|---:|"]
    for r in rows:
        phases = " | ".join(f"{r[f'{p}_ms']:.2f}" for p in PHASES)
        lines.append(f"| {r['strategy']} | {r['start']} | {r['agents']:,} | {r['ms_per_step']:.2f} | {phases} | "
                     f"{r['agent_steps_per_s']:,.0f} | {r['threads']} | {r['peak_rss_mib']:,.0f} |")
    return "\n".join(lines)
