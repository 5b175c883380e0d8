"""Many small worlds stepped as one array: the batched runtime.

``B`` scenarios of one swarm design (the same swarm, sensors, controller,
goal tolerance and clocks; arenas, obstacles, targets, starts, swarm sizes,
seeds and time limits free) are laid out side by side on one plane: world
``b`` is shifted by ``offsets[b]``, a tile of the largest arena plus
:func:`tile_gap`, walled in by four thin rectangles. One
:class:`~swarmshape.world.world.World` holds every tile's obstacles, so one
sensor cast, one strategy ``act``, one dynamics step and one motion
resolution serve all ``M = Σ N_b`` agents with the kernels of a single
world; ``world_of[i]`` (the world index) reduces the monitors per world with
``bincount``. The walls keep every ray and every body inside its own tile,
and the gap keeps every neighbour pair and safety-filter pair there.

The numbers differ from one world stepped alone only by rounding (positions
carry the tile's offset), and a batch's noise draws come from one stream:
a world's result does not depend on the other worlds in the batch, up to
rounding. What a batch does not do is in docs/architecture.md ("Batched
worlds").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .accel import OneBlasThread, have_numba, njit
from .control.base import Observation, Strategy
from .control.tour import tour_needed
from .errors import ScenarioError
from .faults import FaultInjector
from .metrics import travel_variance_index
from .neighbors import NeighborList
from .runtime import (
    PHASES,
    SUB_SWARM_SHARE,
    MissionContext,
    ReplanClock,
    SimulatedPlant,
    SimulationError,
)
from .start import start_positions
from .world.dynamics import AgentState
from .world.world import OVERLAP_SLACK, World

__all__ = ["BatchLayout", "BatchMission", "BatchMonitor", "BatchPlant", "BatchStepInfo", "SAME_FIELDS", "WALL_THICKNESS",
           "batch_problems", "tile_gap", "tile_scenarios"]

#: Thickness of the rectangles that wall a tile [m]. Rays and bodies stop at
#: a wall's first edge whatever its thickness (the resolver sweeps each move).
WALL_THICKNESS = 1.0
#: The gap between two tiles' walls, in sensor ranges and in repulsion radii
#: (``r^s``); the larger is used, at least MIN_GAP metres, and wider still
#: than the strategy's interaction radius (``Strategy.interaction_radius``:
#: ``apf``'s neighbourhood, its safety filter's braking reach), so that no
#: pair of agents of two worlds is within any per-step kernel's cutoff.
GAP_RANGES = 2.0
GAP_REPULSION_RADII = 10.0
MIN_GAP = 10.0
#: How much farther apart than a strategy's interaction radius the worlds are kept (a fraction of it).
GAP_MARGIN = 0.1
#: Cells of the shared plane's segment grid a batch may need (two int64 arrays of this size, 128 MB at the cap).
MAX_BATCH_GRID_CELLS = 8_000_000
#: Scenario fields every world of a batch shares (``swarm`` apart from its
#: ``count`` and ``start``): the strategy and the plant are built once.
SAME_FIELDS = ("units", "goal_tolerance", "mission", "sensors", "controller", "run.dt", "run.replan_period",
               "swarm.body_radius", "swarm.repulsion_radius", "swarm.dynamics", "swarm.max_speed",
               "swarm.max_accel", "swarm.wheel_base", "swarm.max_turn_rate")


@dataclass(frozen=True)
class BatchLayout:
    """Where each world of a batch lies on the shared plane.

    Attributes
    ----------
    offsets
        ``(B, 2)`` shift of each world [m].
    counts
        ``(B,)`` agents of each world.
    world_of
        ``(M,)`` world index of each agent (worlds' agents contiguous, in order).
    starts
        ``(B + 1,)`` first agent of each world (``starts[b]:starts[b + 1]``).
    pitch
        ``(2,)`` tile size [m].
    """

    offsets: np.ndarray
    counts: np.ndarray
    world_of: np.ndarray
    starts: np.ndarray
    pitch: np.ndarray

    @property
    def size(self) -> int:
        """Number of worlds ``B``."""
        return len(self.counts)

    def local(self, points: np.ndarray) -> np.ndarray:
        """``(M, 2)`` shared-plane points of the agents → each in its own world's frame."""
        return np.asarray(points, dtype=float) - self.offsets[self.world_of]


def tile_gap(scenario) -> float:
    """Gap between two tiles' walls [m] (:data:`GAP_RANGES`, :data:`GAP_REPULSION_RADII`, :data:`MIN_GAP`)."""
    return max(MIN_GAP, GAP_RANGES * float(scenario.sensors.range_max),
               GAP_REPULSION_RADII * float(scenario.swarm.repulsion_radius))


def _field(scenario, dotted: str):
    obj = scenario
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj.model_dump(mode="json") if hasattr(obj, "model_dump") else obj


def batch_problems(scenarios) -> list[str]:
    """Why ``scenarios`` cannot run as one batch, ``world[b].field: reason`` each (empty: they can)."""
    if not scenarios:
        return ["scenarios: a batch needs at least one world"]
    first = scenarios[0]
    problems = []
    for b, sc in enumerate(scenarios):
        if not sc.arena.walls:
            problems.append(f"world[{b}].arena.walls: a batched world must be walled (its agents would leave "
                            "their tile)")
        if sc.faults:
            problems.append(f"world[{b}].faults: the batched runtime injects no faults")
        if tour_needed(sc.targets_rule, len(sc.targets)):
            problems.append(f"world[{b}].targets: a batched world heads for its first target; a mission of "
                            f"every one of its {len(sc.targets)} targets (mission.targets: all) runs alone")
        for name in SAME_FIELDS:
            if b and _field(sc, name) != _field(first, name):
                problems.append(f"world[{b}].{name}: differs from world[0]'s (a batch shares one swarm design)")
    return problems


def _shifted_obstacle(item, offset: np.ndarray) -> dict:
    """One obstacle of a scenario as scenario data, shifted by ``offset`` (its shape and its motion)."""
    data = item.model_dump(mode="json", exclude_none=True)
    shape = data["moving"] if "moving" in data else data
    dx, dy = float(offset[0]), float(offset[1])

    def move(p):
        return [p[0] + dx, p[1] + dy]

    if "rectangle" in shape:
        shape["rectangle"] = {"min": move(shape["rectangle"]["min"]), "max": move(shape["rectangle"]["max"])}
    elif "circle" in shape:
        shape["circle"] = {**shape["circle"], "center": move(shape["circle"]["center"])}
    else:
        shape["polygon"] = [move(p) for p in shape["polygon"]]
    if "waypoints" in shape:
        shape["waypoints"] = [move(p) for p in shape["waypoints"]]
    return data


def _tile_walls(offset: np.ndarray, width: float, height: float) -> list[dict]:
    """Four rectangles of :data:`WALL_THICKNESS` just outside the arena ``[0, w] × [0, h]`` shifted by ``offset``."""
    x0, y0 = float(offset[0]), float(offset[1])
    x1, y1, t = x0 + width, y0 + height, WALL_THICKNESS
    boxes = [(x0 - t, y0 - t, x1 + t, y0), (x0 - t, y1, x1 + t, y1 + t), (x0 - t, y0, x0, y1), (x1, y0, x1 + t, y1)]
    return [{"rectangle": {"min": [a, b], "max": [c, d]}} for a, b, c, d in boxes]


def tile_scenarios(scenarios, min_gap: float = 0.0) -> tuple[object, BatchLayout]:
    """One scenario holding every world of ``scenarios`` on its own tile, and the layout.

    Two worlds' arenas lie at least :func:`tile_gap` plus the two walls apart,
    and more than ``min_gap`` [m] (a strategy's interaction radius).

    Raises
    ------
    ScenarioError
        The worlds cannot share a batch (:func:`batch_problems`).
    """
    from .config import Arena, ObstacleItem

    problems = batch_problems(scenarios)
    if problems:
        raise ScenarioError(problems)
    first = scenarios[0]
    gap = max(tile_gap(first), float(min_gap) * (1.0 + GAP_MARGIN)) + 2 * WALL_THICKNESS
    pitch = np.array([max(float(s.arena.width) for s in scenarios) + gap,
                      max(float(s.arena.height) for s in scenarios) + gap])
    b = len(scenarios)
    cols = int(math.ceil(math.sqrt(b)))
    rows = int(math.ceil(b / cols))
    grid = np.stack([np.arange(b) % cols, np.arange(b) // cols], axis=1).astype(float)
    offsets = grid * pitch + gap / 2
    from .resources import segment_grid_cells

    cells = segment_grid_cells(first, float(cols * pitch[0]), float(rows * pitch[1]))
    if cells > MAX_BATCH_GRID_CELLS:
        raise ScenarioError(f"batch: {b} worlds of this size need {cells:.3g} grid cells (at most "
                            f"{MAX_BATCH_GRID_CELLS:,}); make the batch smaller")
    obstacles, targets = [], []
    for sc, off in zip(scenarios, offsets, strict=True):
        obstacles += [_shifted_obstacle(item, off) for item in sc.obstacles]
        obstacles += _tile_walls(off, float(sc.arena.width), float(sc.arena.height))
        targets += (np.asarray(sc.targets, dtype=float) + off).tolist()
    counts = np.array([s.swarm.count for s in scenarios], dtype=np.int64)
    arena = Arena(width=float(cols * pitch[0]), height=float(rows * pitch[1]), walls=False)
    # the shared plane is internal: built from validated parts, without a user file's size limits
    combined = first.model_copy(update={
        "name": f"batch-of-{b}", "arena": arena, "faults": [], "targets": targets,
        "obstacles": [ObstacleItem.model_validate(o) for o in obstacles],
        "swarm": first.swarm.model_copy(update={"count": int(counts.sum())})})
    starts = np.concatenate([[0], np.cumsum(counts)])
    layout = BatchLayout(offsets=offsets, counts=counts, world_of=np.repeat(np.arange(b), counts), starts=starts,
                         pitch=pitch)
    return combined, layout


# ----------------------------------------------------------------------------- plant


class BatchPlant(SimulatedPlant):
    """The simulator over every tile of a batch: one world, one sensor cast, one dynamics step.

    Parameters
    ----------
    combined, layout
        The shared plane and where each world lies on it (:func:`tile_scenarios`).
    scenarios
        The worlds, each placing its own agents at reset.
    """

    def __init__(self, combined, layout: BatchLayout, scenarios):
        super().__init__(combined)
        self.layout = layout
        self.scenarios = list(scenarios)
        self.own_worlds_ = [World(sc) for sc in self.scenarios]  # each world's start placement
        self._bound_movers()

    def _bound_movers(self) -> None:
        """A mover driven by a velocity bounces off its own world's walls, not the plane's; which movers each world has."""
        k = 0
        self.movers_of_ = []
        for sc, off in zip(self.scenarios, self.layout.offsets, strict=True):
            bounds = (float(off[0]), float(off[1]), float(off[0] + sc.arena.width), float(off[1] + sc.arena.height))
            first = k
            for item in sc.obstacles:
                if item.moving is not None:
                    self.world.moving[k].bounds = bounds
                    k += 1
            self.movers_of_.append(list(range(first, k)))

    def reset_worlds(self, rngs_start: list[np.random.Generator], rng_sense: np.random.Generator) -> None:
        """Place every world's agents with its own start generator; one sensing stream for all."""
        parts = [self._start_of(w, rng) for w, rng in enumerate(rngs_start)]
        positions = np.concatenate([p for p, _ in parts])
        n = len(positions)
        self.state_ = AgentState(positions, np.zeros((n, 2)), np.concatenate([h for _, h in parts]))
        self.world.restart_movers()
        self.rng_sense_ = rng_sense
        self.faults_ = FaultInjector([], n, rng_sense)
        self.step_ = 0
        self.displacement_ = np.zeros((n, 2))

    def reset_world(self, w: int, rng_start: np.random.Generator) -> None:
        """Start world ``w`` again (its agents placed anew, its moving obstacles back at their start)."""
        rows = slice(self.layout.starts[w], self.layout.starts[w + 1])
        pos, heading = self._start_of(w, rng_start)
        s = self.state_
        p, v, h = s.positions.copy(), s.velocities.copy(), s.headings.copy()
        p[rows], v[rows], h[rows] = pos, 0.0, heading
        self.state_ = AgentState(p, v, h)
        self.displacement_ = self.displacement_.copy()
        self.displacement_[rows] = 0.0
        self.world.restart_movers(self.movers_of_[w])

    def _start_of(self, w: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """World ``w``'s start positions on the plane and headings (facing its first target, as ``SimulatedPlant``)."""
        sc = self.scenarios[w]
        p = start_positions(sc, self.own_worlds_[w], rng)
        aim = np.asarray(sc.targets[0], dtype=float) - p.mean(axis=0)
        return p + self.layout.offsets[w], np.full(len(p), np.arctan2(aim[1], aim[0]))

    def reset(self, rng_start, rng_sense, rng_fault) -> None:  # pragma: no cover - use reset_worlds
        raise RuntimeError("a BatchPlant is reset with reset_worlds (one start generator per world)")


# ----------------------------------------------------------------------------- monitors


def outside_and_near_movers(positions: np.ndarray, layout: BatchLayout, sizes: np.ndarray, movers: np.ndarray,
                            refs: np.ndarray, reach: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Agents outside their world's walls, and the (agent, mover) pairs an agent may be inside.

    ``sizes`` ``(B, 2)`` is each world's arena, ``movers`` ``(B, k)`` its
    moving obstacles (-1 padded), ``refs`` ``(K, 2)`` and ``reach`` ``(K,)``
    each mover's reference point and the radius about it that holds it.
    Returns ``(M,)`` bool (outside ``[0, width] × [0, height]`` in its world's
    frame) and two int arrays: agent and mover of each pair whose distance to
    the reference is within the reach, agent by agent in the movers' table
    order. Compiled when numba is installed (:func:`outside_and_near_movers_loops`:
    one pass, the same numbers).
    """
    p = np.ascontiguousarray(positions, dtype=float)
    if have_numba():
        return _outside_near_compiled(p, np.ascontiguousarray(layout.world_of, dtype=np.int64),
                                      np.ascontiguousarray(layout.offsets, dtype=float),
                                      np.ascontiguousarray(sizes, dtype=float), movers,
                                      np.ascontiguousarray(refs, dtype=float).reshape(-1, 2),
                                      np.ascontiguousarray(reach, dtype=float))
    local = layout.local(p)
    outside = np.any((local < 0) | (local > sizes[layout.world_of]), axis=1)
    none = np.zeros(0, dtype=np.int64)
    if movers.shape[1] == 0:
        return outside, none, none
    cand = movers[layout.world_of]  # (M, k)
    d = np.linalg.norm(p[:, None, :] - refs[np.maximum(cand, 0)], axis=-1)
    agent, col = np.nonzero((cand >= 0) & (d <= reach[np.maximum(cand, 0)]))
    return outside, agent.astype(np.int64), cand[agent, col].astype(np.int64)


def outside_and_near_movers_loops(p, world_of, offsets, sizes, movers, refs, reach):
    """:func:`outside_and_near_movers` as a count pass and a write pass over the agents."""
    m, k = p.shape[0], movers.shape[1]
    outside = np.zeros(m, dtype=np.bool_)
    near = np.zeros((m, k), dtype=np.bool_)
    count = 0
    for a in range(m):
        w = world_of[a]
        lx = p[a, 0] - offsets[w, 0]
        ly = p[a, 1] - offsets[w, 1]
        outside[a] = lx < 0 or ly < 0 or lx > sizes[w, 0] or ly > sizes[w, 1]
        for c in range(k):
            q = movers[w, c]
            if q < 0:
                continue
            dx = p[a, 0] - refs[q, 0]
            dy = p[a, 1] - refs[q, 1]
            if np.sqrt(dx * dx + dy * dy) <= reach[q]:
                near[a, c] = True
                count += 1
    agent = np.empty(count, dtype=np.int64)
    mover = np.empty(count, dtype=np.int64)
    n = 0
    for a in range(m):
        for c in range(k):
            if near[a, c]:
                agent[n] = a
                mover[n] = movers[world_of[a], c]
                n += 1
    return outside, agent, mover


_outside_near_compiled = njit(outside_and_near_movers_loops)


def world_target_d2(positions: np.ndarray, world_of: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(M, K)`` squared distance from each agent to each target of its world ``(B, K, 2)`` (``inf`` for none)."""
    diff = positions[:, None, :] - targets[world_of]
    return np.nan_to_num(np.einsum("ijk,ijk->ij", diff, diff), nan=np.inf)


def batch_arrivals(positions: np.ndarray, world_of: np.ndarray, targets: np.ndarray,
                   tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Who has arrived, and how many agents are at each target, in every world of a batch.

    ``targets`` is ``(B, K, 2)``, NaN where a world has fewer targets. Returns
    ``(M,)`` bool: the agent's distance to a target of its world is within
    ``tolerance`` (m; ``at_a_target``'s rule), and ``(B, K)`` int: agents of
    each world whose squared distance to each of its targets is within
    ``tolerance²`` (``agents_at_targets``' rule). Compiled when numba is
    installed (:func:`batch_arrivals_loops`: one pass, the same numbers).
    """
    p = np.ascontiguousarray(positions, dtype=float)
    if have_numba():
        return _arrivals_compiled(p, np.ascontiguousarray(world_of, dtype=np.int64),
                                  np.ascontiguousarray(targets, dtype=float), float(tolerance))
    d2 = world_target_d2(p, world_of, targets)
    counts = np.zeros(targets.shape[:2], dtype=np.int64)
    np.add.at(counts, world_of, (d2 <= tolerance * tolerance).astype(np.int64))
    return (np.sqrt(d2) <= tolerance).any(axis=1), counts


def batch_arrivals_loops(p, world_of, targets, tolerance):
    """:func:`batch_arrivals` as one pass over the agents and their world's targets."""
    reached = np.zeros(p.shape[0], dtype=np.bool_)
    counts = np.zeros((targets.shape[0], targets.shape[1]), dtype=np.int64)
    tol2 = tolerance * tolerance
    for a in range(p.shape[0]):
        w = world_of[a]
        for q in range(targets.shape[1]):
            dx = p[a, 0] - targets[w, q, 0]
            dy = p[a, 1] - targets[w, q, 1]
            d2 = dx * dx + dy * dy
            if d2 != d2:  # no such target in this world
                continue
            if np.sqrt(d2) <= tolerance:
                reached[a] = True
            if d2 <= tol2:
                counts[w, q] += 1
    return reached, counts


_arrivals_compiled = njit(batch_arrivals_loops)


class BatchMonitor:
    """Per-world figures of a batch, reduced from the agents' arrays with the world index.

    The same rules as the single-world monitors (``runtime.PathMonitor``,
    ``CollisionMonitor``, ``GoalMonitor``): path lengths; agent-steps
    overlapping an obstacle; pair-steps closer than two bodies and the
    running minimum distance; arrival within the goal tolerance, and under
    ``mission.targets: all`` every target reached by a sub-swarm. A world's
    figures stop at its end (arrival or its own time limit).
    """

    def __init__(self, layout: BatchLayout, scenarios, body_radius: float, dt: float, movers_of: list[list[int]]):
        self.layout = layout
        self.body_ = float(body_radius)
        b = layout.size
        self.max_steps_ = np.array([int(math.ceil(float(s.run.max_time) / dt - 1e-9)) for s in scenarios])
        kmax = max(len(s.targets) for s in scenarios)
        self.targets_ = np.full((b, kmax, 2), np.nan)
        for w, sc in enumerate(scenarios):
            self.targets_[w, :len(sc.targets)] = np.asarray(sc.targets, dtype=float) + layout.offsets[w]
        self.n_targets_ = np.array([len(s.targets) for s in scenarios])
        self.tol_ = float(scenarios[0].goal_tolerance)
        self.dt_ = float(dt)
        self.rule_ = scenarios[0].targets_rule
        self.movers_ = self._mover_table(movers_of)
        self.sizes_ = np.array([[float(s.arena.width), float(s.arena.height)] for s in scenarios])

    @staticmethod
    def _mover_table(movers_of: list[list[int]]) -> np.ndarray:
        """``(B, k)`` indices of each world's moving obstacles (``BatchPlant.movers_of_``), -1 padded."""
        table = np.full((len(movers_of), max((len(m) for m in movers_of), default=0)), -1, dtype=np.int64)
        for w, movers in enumerate(movers_of):
            table[w, :len(movers)] = movers
        return table

    def reset(self, positions: np.ndarray) -> None:
        b, m = self.layout.size, len(positions)
        self.path_ = np.zeros(m)
        self.obstacle_ = np.zeros(b, dtype=np.int64)
        self.agent_ = np.zeros(b, dtype=np.int64)
        self.min_dist_ = np.full(b, np.inf)
        self.close_nl_: NeighborList | None = None  # pairs closer than the largest running minimum
        self.overlap_at_ = None  # the positions the last overlap test saw
        self.reached_ = np.zeros(m, dtype=bool)
        self.targets_reached_ = ~(np.arange(self.targets_.shape[1])[None, :] < self.n_targets_[:, None])
        self.active_ = np.ones(b, dtype=bool)
        self.done_ = np.zeros(b, dtype=bool)
        self.mission_time_ = np.full(b, np.nan)
        self.end_step_ = np.zeros(b, dtype=np.int64)
        self.t0_ = np.zeros(b, dtype=np.int64)  # the plant step each world's episode began at
        self.fresh_ = np.zeros(b, dtype=bool)  # worlds restarted: their minimum distance not measured yet

    def reset_world(self, w: int, step: int) -> None:
        """World ``w`` starts again at plant step ``step``: its figures from zero."""
        rows = slice(self.layout.starts[w], self.layout.starts[w + 1])
        self.path_[rows] = 0.0
        self.reached_[rows] = False
        self.obstacle_[w] = self.agent_[w] = 0
        self.min_dist_[w] = np.inf
        self.fresh_[w] = self.close_nl_ is not None
        self.targets_reached_[w] = ~(np.arange(self.targets_.shape[1]) < self.n_targets_[w])
        self.active_[w], self.done_[w] = True, False
        self.mission_time_[w] = np.nan
        self.end_step_[w], self.t0_[w] = 0, step

    def update(self, step: int, positions: np.ndarray, displacement: np.ndarray, world) -> None:
        """Figures of the plant step just taken (``step``, 0-based) for the worlds still running."""
        lay = self.layout
        running = self.active_[lay.world_of]
        moved = np.sqrt(np.einsum("ij,ij->i", displacement, displacement))
        self.path_ += np.where(running, moved, 0.0)
        self._contacts(positions, world, running)
        self._arrivals(positions, step)
        taken = step + 1 - self.t0_
        self.end_step_[self.active_] = taken[self.active_]
        finished = self.active_ & (self.done_ | (taken >= self.max_steps_))
        self.active_ &= ~finished

    def _contacts(self, positions: np.ndarray, world, running: np.ndarray) -> None:
        """Obstacle overlaps and close pairs per world (``CollisionMonitor``'s rules)."""
        lay, r = self.layout, self.body_
        self.overlap_, self.overlap_at_ = self.overlapping(positions, world), positions
        hit = self.overlap_ & running
        self.obstacle_ += np.bincount(lay.world_of[hit], minlength=lay.size)
        if self.close_nl_ is None or self.fresh_.any():
            self._first_distances(positions)
        i, _, _, d2 = self.close_nl_.pairs(positions)
        if not len(i):
            return
        w = lay.world_of[i]
        bound = self._bounds()[w]
        keep = (d2 <= bound * bound) & self.active_[w]
        w, d = w[keep], np.sqrt(d2[keep])
        np.minimum.at(self.min_dist_, w, d)
        self.agent_ += np.bincount(w[d < 2 * r], minlength=lay.size)

    def _bounds(self) -> np.ndarray:
        """``(B,)`` the distance below which a pair matters to each world: its running minimum, or two bodies."""
        return np.maximum(np.where(np.isfinite(self.min_dist_), self.min_dist_, 0.0), 2 * self.body_)

    def _first_distances(self, positions: np.ndarray) -> None:
        """The smallest pair distance after the first step of each world just begun, and a list of the pairs
        closer than the largest bound (rebuilt only when that grows).

        A bound only shrinks, so one list serves a run; a skin as wide as the
        bound keeps its rebuilds rare (``CollisionMonitor``'s rule).
        """
        from .metrics import min_pair_distance

        lay = self.layout
        worlds = range(lay.size) if self.close_nl_ is None else np.flatnonzero(self.fresh_)
        for w in worlds:
            self.min_dist_[w] = min_pair_distance(positions[lay.starts[w]:lay.starts[w + 1]])
        self.fresh_[:] = False
        bound = float(self._bounds().max())
        if self.close_nl_ is None or bound > self.close_nl_.cutoff:
            self.close_nl_ = NeighborList(bound, skin=max(bound, 0.2))

    def overlapping(self, positions: np.ndarray, world) -> np.ndarray:
        """``(M,)`` bool: bodies overlapping an obstacle, inside a moving one or outside their world's walls.

        ``World.overlap(..., static=False)`` of each world alone: the
        no-tunnelling integrator keeps bodies out of static obstacles, so the
        moving ones and the walls are what a body can end up inside.
        """
        r = self.body_
        near = world.touching(positions, r - OVERLAP_SLACK)
        outside, agent, mover = outside_and_near_movers(positions, self.layout, self.sizes_, self.movers_,
                                                        world.moving_refs(), world.moving_radii())
        return near | outside | self._inside_movers(positions, world, agent, mover)

    def agent_contacts(self, positions: np.ndarray, world) -> np.ndarray:
        """``(M,)`` bool: each body overlaps an obstacle (:meth:`overlapping`) or another agent's body."""
        from scipy.spatial import cKDTree

        touching = np.zeros(len(positions), dtype=bool)
        pairs = cKDTree(positions).query_pairs(2.0 * self.body_, output_type="ndarray")
        if len(pairs):
            touching[pairs.ravel()] = True
        # the last update's overlap when asked about the positions it saw (the same array)
        same = self.overlap_at_ is positions
        return touching | (self.overlap_ if same else self.overlapping(positions, world))

    @staticmethod
    def _inside_movers(positions: np.ndarray, world, agent: np.ndarray, mover: np.ndarray) -> np.ndarray:
        """``(M,)`` bool: agent centres inside a moving obstacle of their own world, of the candidate pairs
        ``(agent, mover)`` (:func:`outside_and_near_movers`)."""
        inside = np.zeros(len(positions), dtype=bool)
        if len(agent) == 0:
            return inside
        import shapely

        for a, k in zip(agent, mover, strict=True):
            inside[a] |= bool(shapely.contains_xy(shapely.Polygon(world.moving[k].vertices), *positions[a]))
        return inside

    def target_d2(self, positions: np.ndarray) -> np.ndarray:
        """``(M, K)`` squared distance from each agent to each target of its world (``inf`` for none)."""
        return world_target_d2(positions, self.layout.world_of, self.targets_)

    def _arrivals(self, positions: np.ndarray, step: int) -> None:
        """``GoalMonitor``'s arrival rule per world (every agent of a world works: a batch has no faults).

        As there, an agent has arrived when its distance is within the
        tolerance (``at_a_target``) and a target's sub-swarm is counted on
        squared distances (``agents_at_targets``).
        """
        lay = self.layout
        self.reached_, counts = batch_arrivals(positions, lay.world_of, self.targets_, self.tol_)
        live = self.active_
        group = np.maximum(1, np.ceil(SUB_SWARM_SHARE * lay.counts / np.maximum(self.n_targets_, 1)))
        self.targets_reached_ |= (counts >= group[:, None]) & live[:, None]
        arrived = np.bincount(lay.world_of[self.reached_], minlength=lay.size) == lay.counts
        done = arrived if self.rule_ == "any" else arrived & self.targets_reached_.all(axis=1)
        newly = done & live & ~self.done_
        self.mission_time_[newly] = (step + 1 - self.t0_[newly]) * self.dt_
        self.done_ |= done & live

    @property
    def running(self) -> np.ndarray:
        """``(B,)`` bool: worlds that have neither arrived nor reached their time limit."""
        return self.active_

    def reached_fraction(self) -> np.ndarray:
        """``(B,)`` share of each world's agents within the tolerance of a target now."""
        lay = self.layout
        return np.bincount(lay.world_of[self.reached_], minlength=lay.size) / lay.counts

    def world_summary(self, w: int) -> dict:
        """The run-summary keys a batch computes, for world ``w``."""
        lay = self.layout
        path = self.path_[lay.starts[w]:lay.starts[w + 1]]
        mt = self.mission_time_[w]
        return {
            "success": bool(self.done_[w]),
            "reached_fraction": float(self.reached_[lay.starts[w]:lay.starts[w + 1]].mean()),
            "mission_time": None if not np.isfinite(mt) else float(mt),
            "targets_reached": int(self.targets_reached_[w, :self.n_targets_[w]].sum()),
            "targets_total": int(self.n_targets_[w]),
            "mission_targets": self.rule_,
            "steps": int(self.end_step_[w]),
            "obstacle_collisions": int(self.obstacle_[w]),
            "agent_collisions": int(self.agent_[w]),
            "min_agent_distance": float(self.min_dist_[w]) if np.isfinite(self.min_dist_[w]) else None,
            "tvi": travel_variance_index(path),
            "path_length_mean": float(path.mean()),
            "failed_agents": 0,
        }


# ----------------------------------------------------------------------------- mission


@dataclass(frozen=True)
class BatchStepInfo:
    """What one :meth:`BatchMission.step` did."""

    step: int  # index of the step taken (0 for the first)
    t: float  # plant time after it [s]
    replanned: bool
    done: bool  # every world has ended
    running: np.ndarray  # (B,) bool: worlds still running after the step
    reached_fraction: np.ndarray  # (B,)


class BatchMission:
    """``B`` worlds stepped as one: ``reset(seeds)``, ``step()`` until ``done``, then ``results()``.

    Parameters
    ----------
    scenarios
        The worlds (validated scenarios of one swarm design, :data:`SAME_FIELDS`).
    strategy
        A strategy that plans a batch (:meth:`~swarmshape.control.base.Strategy.batch_problems`
        is empty), or None: the caller passes every step's commands (a learning
        environment's policy).
    command_kind
        Without a strategy, what the commands are: ``velocity``, ``acceleration`` or ``wheels``.

    Raises
    ------
    ScenarioError
        The worlds cannot share a batch, or the strategy cannot plan one.
    """

    def __init__(self, scenarios, strategy: Strategy | None = None, *, command_kind: str = "velocity"):
        self.scenarios = list(scenarios)
        problems = strategy.batch_problems() if strategy is not None else []
        if problems:
            raise ScenarioError(problems)
        reach = self._interaction_radius(strategy)
        combined, self.layout = tile_scenarios(self.scenarios, min_gap=reach)
        if strategy is None and command_kind not in ("velocity", "acceleration", "wheels"):
            raise ScenarioError(f"command_kind: must be velocity, acceleration or wheels, got {command_kind!r}")
        self.strategy = strategy
        self.command_kind = strategy.command_kind if strategy is not None else command_kind
        self.combined = combined
        self.plant = BatchPlant(combined, self.layout, self.scenarios)
        self.context = MissionContext.from_scenario(combined, self.command_kind)
        self.monitor = BatchMonitor(self.layout, self.scenarios, self.context.body_radius, self.context.dt,
                                    self.plant.movers_of_)
        self.goals_ = self.monitor.targets_[self.layout.world_of, 0]  # each agent's world's first target
        self.one_blas_ = OneBlasThread()

    @property
    def size(self) -> int:
        """Number of worlds ``B``."""
        return self.layout.size

    def _interaction_radius(self, strategy: Strategy | None) -> float:
        """How far ``strategy``'s agents read each other, from a reset on world 0's context (0 without one)."""
        if strategy is None or not self.scenarios:
            return 0.0
        first = self.scenarios[0]
        strategy.reset(MissionContext.from_scenario(first, strategy.command_kind), np.random.default_rng(0))
        return float(strategy.interaction_radius())

    def world_contexts(self) -> list[MissionContext]:
        """Each world's own :class:`MissionContext` on the plane: its tile's bounds, its targets, its count."""
        import dataclasses

        out = []
        for sc, off in zip(self.scenarios, self.layout.offsets, strict=True):
            ctx = MissionContext.from_scenario(sc, self.command_kind)
            x0, y0 = float(off[0]), float(off[1])
            out.append(dataclasses.replace(ctx, bounds=(x0, y0, x0 + float(sc.arena.width), y0 + float(sc.arena.height)),
                                           targets=np.asarray(sc.targets, dtype=float) + off))
        return out

    def reset(self, seeds) -> Observation:
        """Start every world: world ``b`` draws its start from ``seeds[b]`` as a single mission would.

        Returns the first Observation of all ``M`` agents on the shared plane
        (:meth:`BatchLayout.local` gives each in its world's frame).
        """
        seeds = [int(s) for s in seeds]
        if len(seeds) != self.size or any(s < 0 for s in seeds):
            raise ScenarioError(f"seeds: need {self.size} seeds >= 0, got {len(seeds)}")
        self.wall0_ = time.perf_counter()
        self.seeds_ = seeds
        # world b's start generator is the one Mission.reset(seeds[b]) would use
        starts = [np.random.default_rng(np.random.SeedSequence(s).spawn(4)[0]) for s in seeds]
        rng_sense, rng_strategy = (np.random.default_rng(s) for s in np.random.SeedSequence(seeds).spawn(2))
        self.plant.reset_worlds(starts, rng_sense)
        if self.strategy is not None:
            self.strategy.reset(self.context, rng_strategy)
            self.strategy.reset_batch(self.world_contexts(), self.layout.starts)
        self.monitor.reset(self.plant.state().positions)
        self.clock_ = ReplanClock(self.context.replan_period)
        self.phase_s_ = dict.fromkeys(PHASES, 0.0)
        self.alive_ = np.ones(self.context.count, dtype=bool)
        self.plan_ = None
        self.obs_ = None
        self.done_ = False
        return self.observation

    def reset_world(self, w: int, seed: int) -> None:
        """Start world ``w`` again with ``seed`` (its start drawn as :meth:`reset` draws it) while the others go on.

        Its figures start from zero and its time from now; for a learning
        loop that restarts each world when its episode ends.
        """
        if not 0 <= w < self.size:
            raise IndexError(f"no world {w} (the batch has {self.size})")
        seed = int(seed)
        self.seeds_[w] = seed
        self.plant.reset_world(w, np.random.default_rng(np.random.SeedSequence(seed).spawn(4)[0]))
        if self.strategy is not None:
            self.strategy.reset_batch_world(w)
        self.monitor.reset_world(w, self.plant.steps)
        self.obs_ = None
        self.done_ = False

    @property
    def phase_times(self) -> dict[str, float]:
        """Wall seconds spent in each phase of :meth:`step` since :meth:`reset` (``runtime.PHASES``; a batch
        records nothing, so ``record`` stays 0)."""
        return dict(self.phase_s_)

    @property
    def done(self) -> bool:
        """True once every world has arrived or reached its time limit."""
        return self.done_

    @property
    def observation(self) -> Observation:
        """What the controllers see now (all worlds, on the shared plane)."""
        if self.obs_ is None:
            reading, _ = self.plant.sense(None, with_ids=False)
            state = self.plant.state()
            self.obs_ = Observation(t=self.plant.t, positions=state.positions, velocities=state.velocities,
                                    headings=state.headings, alive=self.alive_, ranges=reading.ranges,
                                    hit_points=reading.hit_points, targets=self.context.targets,
                                    ray_angles=reading.angles)
        return self.obs_

    def step(self, commands: np.ndarray | None = None) -> BatchStepInfo:
        """One plant step of every world; ``commands`` ``(M, 2)`` replace the strategy's."""
        if self.done_:
            raise RuntimeError("BatchMission.step() after every world has ended; call reset()")
        with self.one_blas_():
            return self._step(commands)

    def _step(self, commands: np.ndarray | None) -> BatchStepInfo:
        clock, spent = time.perf_counter, self.phase_s_
        t0 = clock()
        obs = self.observation
        t1 = clock()
        replanned = False
        if self.strategy is not None and self.clock_.due(obs.t, self.plan_ is None):
            self.plan_ = self.strategy.batch_plan(obs, self.goals_, self.layout.world_of)
            self.clock_.advance()
            replanned = True
        t2 = clock()
        cmd = self._commands(obs, commands)
        t3 = clock()
        self.plant.apply(cmd, self.command_kind)
        truth = self.plant.truth()
        self.obs_ = None
        t4 = clock()
        self.monitor.update(truth.step, truth.positions, truth.displacement, self.plant.world)
        self.done_ = not self.monitor.running.any()
        for phase, dt in zip(PHASES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, clock() - t4), strict=False):
            spent[phase] += dt
        return BatchStepInfo(truth.step, truth.t, replanned, self.done_, self.monitor.running.copy(),
                             self.monitor.reached_fraction())

    def _commands(self, obs: Observation, commands: np.ndarray | None) -> np.ndarray:
        if commands is None:
            if self.strategy is None:
                raise ValueError("commands: a batch without a strategy needs the commands of every step")
            commands = self.strategy.act(obs, self.plan_)
        cmd = np.asarray(commands, dtype=float)
        if cmd.shape != (self.context.count, 2) or not np.all(np.isfinite(cmd)):
            raise SimulationError(f"commands: need ({self.context.count}, 2) finite values, got shape {cmd.shape} "
                                  f"at t={obs.t:.2f}")
        return cmd

    def results(self) -> list[dict]:
        """One summary per world: the run-summary keys a batch computes (docs/architecture.md)."""
        wall = round(time.perf_counter() - self.wall0_, 4)
        name = self.strategy.name if self.strategy is not None else "external"
        dt = self.context.dt
        out = []
        for w, sc in enumerate(self.scenarios):
            s = self.monitor.world_summary(w)
            out.append({"scenario": sc.name, "strategy": name, "agents": int(self.layout.counts[w]),
                        "seed": self.seeds_[w], **s, "sim_time": round(s["steps"] * dt, 9),
                        "wall_time": wall, "batch_size": self.size})
        return out
