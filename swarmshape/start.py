"""Initial placement of the swarm and rescaling for ``--agents``.

Agents are drawn from a jittered hexagonal lattice inside the start region,
away from obstacles, so no two bodies ever start overlapping and placement is
O(N) for any swarm size.
"""

from __future__ import annotations

import math

import numpy as np

from .config import Scenario
from .errors import ScenarioError

__all__ = ["start_spacing", "start_positions", "scale_world", "with_agent_count", "sets_goal_tolerance"]


def start_spacing(scenario: Scenario) -> float:
    """Lattice spacing of the start placement (>= 2.5 body radii and >= r^s)."""
    sw = scenario.swarm
    return max(2.5 * sw.body_radius, sw.repulsion_radius)


def _lattice(lo: np.ndarray, hi: np.ndarray, s: float) -> np.ndarray:
    dy = s * math.sqrt(3) / 2
    ys = np.arange(lo[1], hi[1] + 1e-9, dy)
    xs = np.arange(lo[0], hi[0] + 1e-9, s)
    gx, gy = np.meshgrid(xs, ys)
    gx = gx + (np.arange(len(ys)) % 2)[:, None] * (s / 2)
    return np.stack([gx.ravel(), gy.ravel()], axis=1)


def start_positions(scenario: Scenario, world, rng: np.random.Generator) -> np.ndarray:
    """Initial positions ``(N, 2)`` for the scenario's ``swarm.start``.

    Raises
    ------
    ScenarioError
        If the start region cannot hold ``swarm.count`` non-overlapping agents
        clear of the obstacles.
    """
    sw = scenario.swarm
    n = sw.count
    st = sw.start
    r = sw.body_radius
    if st.positions is not None:
        pos = np.asarray(st.positions, dtype=float)
        problems = []
        blocked = np.flatnonzero(~world.free_mask(pos, r))
        if len(blocked):
            problems.append(f"swarm.start.positions: agents {blocked[:10].tolist()} overlap an obstacle")
        if n > 1:
            from .metrics import agent_collision_pairs

            if agent_collision_pairs(pos, r) > 0:
                problems.append("swarm.start.positions: some agents start overlapping each other")
        if problems:
            raise ScenarioError(problems)
        return pos
    s = start_spacing(scenario)
    if st.disc is not None:
        c = np.asarray(st.disc.center, dtype=float)
        rad = st.disc.radius
        lo, hi = c - rad, c + rad
        pts = _lattice(lo, hi, s)
        pts = pts[np.linalg.norm(pts - c, axis=1) <= rad]
        where = "swarm.start.disc"
    else:
        lo = np.asarray(st.rectangle.min, dtype=float)
        hi = np.asarray(st.rectangle.max, dtype=float)
        pts = _lattice(lo, hi, s)
        pts = pts[np.all((pts >= lo) & (pts <= hi), axis=1)]
        where = "swarm.start.rectangle"
    jitter = max(0.0, (s - 2.2 * r) / 2.0)
    if len(pts):
        inside = (
            (pts[:, 0] >= r) & (pts[:, 1] >= r)
            & (pts[:, 0] <= world.width - r) & (pts[:, 1] <= world.height - r)
        )
        pts = pts[inside]
    if len(pts):
        pts = pts[world.free_mask(pts, r + jitter)]
    if len(pts) < n:
        raise ScenarioError(
            f"{where}: room for only {len(pts)} of {n} agents at spacing {s:.3g} clear of obstacles; "
            "enlarge the start region"
        )
    chosen = pts[rng.choice(len(pts), size=n, replace=False)]
    if jitter > 0:
        ang = rng.uniform(0, 2 * np.pi, n)
        rad = jitter * np.sqrt(rng.uniform(0, 1, n))
        chosen = chosen + np.stack([rad * np.cos(ang), rad * np.sin(ang)], axis=1)
    return chosen


def scale_world(scenario: Scenario, k: float) -> Scenario:
    """The scenario with every length of its world multiplied by ``k``.

    Arena, obstacles (shapes and waypoints), targets, start region and goal
    tolerance scale; the agents (body, repulsion radius, speed), the sensors
    and the obstacles' speeds do not, and ``run.max_time`` grows by ``k`` (never
    shrinks). Used to keep a map's geometry in proportion to a swarm whose
    region grows as ``sqrt(N)`` (the Chapter 6 scalability study).
    """
    if not (k > 0 and math.isfinite(k)):
        raise ScenarioError(f"scale_world: must be a positive number, got {k}")
    data = scenario.model_dump(mode="python")

    def pt(p):
        return (p[0] * k, p[1] * k)

    def shape(d):
        if d.get("rectangle") is not None:
            d["rectangle"] = {"min": pt(d["rectangle"]["min"]), "max": pt(d["rectangle"]["max"])}
        if d.get("polygon") is not None:
            d["polygon"] = [pt(p) for p in d["polygon"]]
        if d.get("circle") is not None:
            d["circle"] = {"center": pt(d["circle"]["center"]), "radius": d["circle"]["radius"] * k}
        if d.get("waypoints") is not None:
            d["waypoints"] = [pt(p) for p in d["waypoints"]]
        return d

    data["arena"]["width"] *= k
    data["arena"]["height"] *= k
    for ob in data["obstacles"]:
        shape(ob)
        if ob.get("moving") is not None:
            shape(ob["moving"])
    data["targets"] = [pt(p) for p in data["targets"]]
    data["goal_tolerance"] *= k
    shape(data["swarm"]["start"])
    st = data["swarm"]["start"]
    if st.get("disc") is not None:
        st["disc"] = {"center": pt(st["disc"]["center"]), "radius": st["disc"]["radius"] * k}
    if st.get("positions") is not None:
        st["positions"] = [pt(p) for p in st["positions"]]
    data["run"]["max_time"] *= max(1.0, k)
    from .config import parse_scenario

    return parse_scenario(_drop_none(data))


def with_agent_count(scenario: Scenario, n: int, scale: bool = False, scale_goal: bool = True) -> Scenario:
    """The scenario with ``swarm.count = n``, its start region and goal tolerance rescaled.

    Without ``scale`` the start region grows by ``k = sqrt(n / count)`` (never
    shrinking below the original) and at least so that ``n`` agents fit on
    the start lattice with room to spare (area ``>= 1.6 n`` lattice cells);
    explicit ``positions`` become a disc around their centroid. With
    ``scale`` the whole world, start region and goal tolerance included, is
    scaled by ``k`` once (:func:`scale_world`); the start region then only
    grows where the lattice needs more room.

    With ``scale_goal`` (and without ``scale``) the goal tolerance grows by
    ``max(1, k)`` as well: ``n`` agents kept apart at their spacing occupy an
    area that grows with ``n``, so a goal disc sized for ``count`` agents
    cannot hold them all (docs/interpretation.md, "Arrival").
    """
    if n < 1:
        raise ScenarioError(f"--agents: must be >= 1, got {n}")
    n0 = scenario.swarm.count
    k = math.sqrt(n / n0)
    if scale:
        scenario = scale_world(scenario, k)
    data = scenario.model_dump(mode="python")
    s = start_spacing(scenario)
    need_area = 1.6 * n * s * s * math.sqrt(3) / 2
    grow = 1.0 if scale else k
    data["swarm"]["start"] = _rescaled_start(data["swarm"]["start"], grow, need_area, s, keep=scale or n >= n0)
    data["swarm"]["count"] = n
    if scale_goal and not scale:
        data["goal_tolerance"] *= max(1.0, k)
    data["faults"] = [
        f for f in data["faults"] if not (f.get("agents") and max(f["agents"]) >= n)
    ]
    for f in data["faults"]:
        if f.get("count") is not None and f["count"] > n:
            f["count"] = n
    from .config import parse_scenario

    return parse_scenario(_drop_none(data))


def sets_goal_tolerance(overrides: list[str] | None) -> bool:
    """Whether ``KEY=VALUE`` overrides set ``goal_tolerance`` (kept as given when the count is rescaled)."""
    return any(item.split("=", 1)[0].strip() == "goal_tolerance" for item in overrides or [])


def _rescaled_start(st: dict, grow: float, need_area: float, s: float, keep: bool) -> dict:
    """The start region (a dumped ``swarm.start``) grown by ``grow`` and to at least ``need_area``.

    ``keep``: never smaller than the region given. Explicit positions become
    a disc around their centroid, ``s`` (the lattice spacing) beyond the
    farthest one.
    """
    st = dict(st)
    if st.get("positions") is not None:
        pos = np.asarray(st["positions"], dtype=float)
        centre = pos.mean(axis=0)
        rad0 = float(np.max(np.linalg.norm(pos - centre, axis=1))) + s
        st = {"disc": {"center": tuple(centre.tolist()), "radius": rad0}, "rectangle": None, "positions": None}
    if st.get("disc") is not None:
        rad0 = st["disc"]["radius"]
        rad = max(rad0 * grow, math.sqrt(need_area / math.pi) + s, rad0 if keep else 0.0)
        st["disc"] = {**st["disc"], "radius": rad}
        return st
    (x0, y0), (x1, y1) = st["rectangle"]["min"], st["rectangle"]["max"]
    w, h = x1 - x0, y1 - y0
    f = max(grow, math.sqrt(need_area / (w * h)), 1.0 if keep else 0.0)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    st["rectangle"] = {"min": (cx - f * w / 2, cy - f * h / 2), "max": (cx + f * w / 2, cy + f * h / 2)}
    return st


def _drop_none(d):
    if isinstance(d, dict):
        return {k: _drop_none(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_none(v) for v in d]
    return d
