"""The built-in map families: parameterised generators of scenario mappings.

Each family is a :class:`Family` (scikit-learn parameter rules: ``__init__``
stores keyword parameters, ``validate`` lists problems). A parameter is a
number or a ``[lo, hi]`` range from which each map draws its value, so one
family spans a class of maps. ``build(rng, swarm)`` returns the scenario
mapping of one map for a swarm of a given size; :func:`swarmshape.maps.generate`
validates it, checks it passable and retries with the next draw otherwise.

Lengths are metres. Features that the swarm squeezes through (openings,
lanes, doors) keep their size at every swarm size; the free space around the
start and the targets grows with the swarm (:class:`SwarmSize`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..limits import is_finite_number, short_repr
from ..registry import Parameters
from .passable import swarm_clearance

__all__ = ["Family", "GeometryRejected", "SwarmSize", "Funnel", "Bend", "Field", "Rooms", "Fork", "Crossing", "Clutter"]

#: Agents occupy this many start-lattice cells each in the start disc and a
#: goal disc (as ``--agents`` sizes the start region): room to move.
ROOM_PER_AGENT = 1.6
#: Packing density of the discs of radius ``r^s`` the goal tolerance holds: between the densest
#: packing ``polygon`` reaches in a contour (0.72) and the hexagonal lattice's 0.907.
GOAL_PACKING = 0.8
#: Free margin beyond the goal tolerance's disc at the start and at a target [m].
CLEAR_MARGIN = 1.5


class GeometryRejected(ValueError):
    """A draw whose geometry the scenario schema cannot hold (the generator tries the next draw)."""


@dataclass(frozen=True)
class SwarmSize:
    """The swarm a map is built for and the room it needs.

    Attributes
    ----------
    n
        Number of agents.
    body_radius, repulsion_radius
        As ``swarm.body_radius`` and ``swarm.repulsion_radius`` [m].
    """

    n: int
    body_radius: float = 0.2
    repulsion_radius: float = 0.5

    @property
    def spacing(self) -> float:
        """Start-lattice spacing [m] (as :func:`swarmshape.start.start_spacing`)."""
        return max(2.5 * self.body_radius, self.repulsion_radius)

    def disc_radius(self, n: int | None = None) -> float:
        """Radius of a disc holding ``n`` agents (default all) at :data:`ROOM_PER_AGENT` cells each [m]."""
        n = self.n if n is None else n
        cell = self.spacing**2 * math.sqrt(3) / 2
        return math.sqrt(ROOM_PER_AGENT * n * cell / math.pi) + self.spacing

    def goal_disc(self, n: int | None = None) -> float:
        """The disc a target keeps for ``n`` agents (default all): their disc plus one ``r^s``, at least 3 m."""
        return max(3.0, self.disc_radius(n) + self.repulsion_radius)

    def goal_tolerance(self, n: int | None = None) -> float:
        """The goal tolerance for ``n`` agents (default all) [m].

        The target's disc (:meth:`goal_disc`), or the disc that holds ``n``
        discs of radius ``r^s`` at :data:`GOAL_PACKING` plus one ``r^s`` where
        that is larger: Chapter 5's packed formation places agents at least
        ``2 r^s`` apart, and from about 30 agents it no longer fits the start
        lattice's disc (50 agents: 4.45 m instead of 3.35 m; up to 20 agents
        the tolerance is unchanged).
        """
        n = self.n if n is None else n
        packed = self.repulsion_radius * (math.sqrt(n / GOAL_PACKING) + 1.0)
        return max(self.goal_disc(n), packed)

    @property
    def room(self) -> float:
        """Radius of the free space kept around the start and each target [m].

        The goal tolerance's disc (:meth:`goal_tolerance`, which the whole
        swarm must stand in to arrive) plus :data:`CLEAR_MARGIN`. From about
        30 agents the packed tolerance is wider than the target's disc
        (:meth:`goal_disc`); a room sized by the smaller disc left the walls
        inside the tolerance (200 agents: 7.2 m of room, 8.41 m of tolerance).
        """
        return self.goal_tolerance() + CLEAR_MARGIN


def draw(rng: np.random.Generator, value) -> float:
    """A number as given, or uniform in ``[lo, hi]``."""
    if isinstance(value, list | tuple):
        return float(rng.uniform(value[0], value[1]))
    return float(value)


def draw_int(rng: np.random.Generator, value) -> int:
    """An integer as given, or uniform over ``lo..hi`` inclusive."""
    if isinstance(value, list | tuple):
        return int(rng.integers(int(value[0]), int(value[1]) + 1))
    return int(value)


def range_problems(name: str, value, lo: float, hi: float = math.inf, integer: bool = False) -> list[str]:
    """Problems with a parameter that is a number or a ``[lo, hi]`` range within ``[lo, hi]``."""
    vals = list(value) if isinstance(value, list | tuple) else [value]
    kind = "an integer" if integer else "a number"
    if isinstance(value, list | tuple) and len(vals) != 2:
        return [f"{name}: must be {kind} or a [lo, hi] range, got {short_repr(value)}"]
    for v in vals:
        ok = is_finite_number(v) and (not integer or (isinstance(v, int) and not isinstance(v, bool)))
        if not ok:
            return [f"{name}: must be {kind} or a [lo, hi] range, got {short_repr(value)}"]
        if not lo <= v <= hi:
            bound = f"in [{lo:g}, {hi:g}]" if math.isfinite(hi) else f">= {lo:g}"
            return [f"{name}: must be {bound}, got {short_repr(value)}"]
    if len(vals) == 2 and vals[0] > vals[1]:
        return [f"{name}: range [lo, hi] needs lo <= hi, got {short_repr(value)}"]
    return []


def rect(x0: float, y0: float, x1: float, y1: float) -> dict:
    """A rectangle obstacle item."""
    return {"rectangle": {"min": [float(x0), float(y0)], "max": [float(x1), float(y1)]}}


def scenario_data(width: float, height: float, obstacles: list[dict], start, targets: list, swarm: SwarmSize,
                  goal_tolerance: float | None = None) -> dict[str, Any]:
    """The common part of a generated scenario mapping (name, seed and run are set by the caller)."""
    return {
        "arena": {"width": float(width), "height": float(height), "walls": True},
        "obstacles": obstacles,
        "targets": [[float(x), float(y)] for x, y in targets],
        "goal_tolerance": float(goal_tolerance if goal_tolerance is not None else swarm.goal_tolerance()),
        "swarm": {
            "count": swarm.n,
            "start": {"disc": {"center": [float(start[0]), float(start[1])], "radius": swarm.disc_radius()}},
            "body_radius": swarm.body_radius,
            "repulsion_radius": swarm.repulsion_radius,
        },
    }


class Family(Parameters):
    """A parameterised map generator (subclasses set ``name`` and implement :meth:`build`)."""

    name = ""
    #: parameter -> (lowest, highest, integer) accepted for it
    bounds: dict[str, tuple[float, float, bool]] = {}

    def validate(self) -> list[str]:
        problems = []
        for key, (lo, hi, integer) in self.bounds.items():
            problems += range_problems(key, getattr(self, key), lo, hi, integer)
        return problems

    def build(self, rng: np.random.Generator, swarm: SwarmSize) -> dict[str, Any]:
        """The scenario mapping of one map drawn with ``rng`` for ``swarm``."""
        raise NotImplementedError


# ----------------------------------------------------------------------------- funnel


class Funnel(Family):
    """A wall across the arena with one opening, off the straight line to the target.

    Parameters
    ----------
    width
        Width of the opening [m].
    offset
        Lateral offset of the opening's centre from the line start-target [m]
        (either side).
    wall_thickness
        Thickness of the wall [m].
    length
        Distance start-target [m].
    """

    name = "funnel"
    bounds = {"width": (0.5, 100, False), "offset": (0, 100, False), "wall_thickness": (0.1, 20, False),
              "length": (10, 500, False)}

    def __init__(self, *, width=(3.0, 6.0), offset=(0.0, 6.0), wall_thickness=1.0, length=40.0):
        self.width = width
        self.offset = offset
        self.wall_thickness = wall_thickness
        self.length = length

    def build(self, rng, swarm):
        gap, off, t, length = (draw(rng, self.width), draw(rng, self.offset), draw(rng, self.wall_thickness),
                               draw(rng, self.length))
        off *= rng.choice([-1.0, 1.0])
        room = swarm.room
        w = max(30.0, 2 * (abs(off) + gap / 2 + 6.0), 2 * room + 4)
        h = length + 2 * room
        cx, y = w / 2, h / 2
        x_open = float(np.clip(cx + off, gap / 2 + 1.0, w - gap / 2 - 1.0))
        obstacles = [rect(0, y - t / 2, x_open - gap / 2, y + t / 2), rect(x_open + gap / 2, y - t / 2, w, y + t / 2)]
        return scenario_data(w, h, obstacles, (cx, room), [(cx, h - room)], swarm)


# ----------------------------------------------------------------------------- bend


class Bend(Family):
    """An L- or U-shaped corridor between a start room and a target room, with narrowings.

    Parameters
    ----------
    shape
        ``L``, ``U`` or ``any`` (each map draws one).
    width
        Corridor width [m].
    leg
        Length of each straight leg of the corridor [m].
    narrowings
        How many narrowings along the corridor.
    narrow_width
        The corridor's width at a narrowing [m].
    """

    name = "bend"
    bounds = {"width": (1, 100, False), "leg": (5, 500, False), "narrowings": (0, 10, True),
              "narrow_width": (0.5, 100, False)}

    def __init__(self, *, shape="any", width=(5.0, 8.0), leg=(20.0, 30.0), narrowings=(0, 2),
                 narrow_width=(3.0, 4.0)):
        self.shape = shape
        self.width = width
        self.leg = leg
        self.narrowings = narrowings
        self.narrow_width = narrow_width

    def validate(self):
        problems = super().validate()
        if self.shape not in ("L", "U", "any"):
            problems.append(f"shape: must be L, U or any, got {short_repr(self.shape)}")
        return problems

    def build(self, rng, swarm):
        import shapely
        from shapely.geometry import LineString, box

        shape = self.shape if self.shape != "any" else str(rng.choice(["L", "U"]))
        cw, leg = draw(rng, self.width), draw(rng, self.leg)
        room = swarm.room
        half = max(cw / 2, 0.5)
        side = 2 * room  # start and target rooms are squares of this side
        m = side / 2 + 1.0
        if shape == "L":
            w, h = leg + 2 * m, leg + 2 * m
            path = [(m, 0.0), (m, h - m), (w, h - m)]
            start, target = (m, side / 2), (w - side / 2, h - m)
            rooms = [box(m - side / 2, 0, m + side / 2, side), box(w - side, h - m - side / 2, w, h - m + side / 2)]
        else:
            w, h = leg + 2 * m, leg + 2 * m
            path = [(m, 0.0), (m, h - m), (w - m, h - m), (w - m, 0.0)]
            start, target = (m, side / 2), (w - m, side / 2)
            rooms = [box(m - side / 2, 0, m + side / 2, side), box(w - m - side / 2, 0, w - m + side / 2, side)]
        line = LineString(path)
        free = shapely.union_all([line.buffer(half, cap_style="flat", join_style="mitre"), *rooms])
        blocked = box(0, 0, w, h).difference(free)
        obstacles = _polygons(blocked)
        obstacles += self._narrowings(rng, path, half, side)
        return scenario_data(w, h, obstacles, start, [target], swarm)

    def _narrowings(self, rng, path, half: float, side: float) -> list[dict]:
        """Blocks on one wall of a straight leg leaving ``narrow_width`` of the corridor."""
        out = []
        for _ in range(draw_int(rng, self.narrowings)):
            k = int(rng.integers(0, len(path) - 1))
            (x0, y0), (x1, y1) = path[k], path[k + 1]
            seg = math.hypot(x1 - x0, y1 - y0)
            if seg < 2 * side + 4:
                continue
            s = float(rng.uniform(side + 1, seg - side - 1)) / seg
            px, py = x0 + s * (x1 - x0), y0 + s * (y1 - y0)
            depth = max(0.0, 2 * half - draw(rng, self.narrow_width))
            if depth <= 0:
                continue
            sign = float(rng.choice([-1.0, 1.0]))
            if abs(x1 - x0) < 1e-9:  # vertical leg: the block grows from the left or right wall
                edge = px + sign * half
                out.append(rect(min(edge, edge - sign * depth), py - 0.75, max(edge, edge - sign * depth), py + 0.75))
            else:
                edge = py + sign * half
                out.append(rect(px - 0.75, min(edge, edge - sign * depth), px + 0.75, max(edge, edge - sign * depth)))
        return out


def _polygons(geom) -> list[dict]:
    """Polygon obstacle items of a shapely (multi)polygon without holes."""
    from shapely.geometry import MultiPolygon, Polygon

    parts = list(geom.geoms) if isinstance(geom, MultiPolygon) else [geom] if isinstance(geom, Polygon) else []
    out = []
    for p in parts:
        if p.area < 1e-6:
            continue
        if len(p.interiors):
            raise GeometryRejected("a generated obstacle has a hole")
        coords = [[float(x), float(y)] for x, y in list(p.exterior.coords)[:-1]]
        out.append({"polygon": coords})
    return out


# ----------------------------------------------------------------------------- field


class Field(Family):
    """Random circles and convex polygons between start and target.

    Parameters
    ----------
    density
        Fraction of the arena the obstacles cover (reached as far as the gaps allow).
    size
        Obstacle radius [m] (a polygon's circumradius).
    gap
        Smallest free gap between two obstacles [m].
    side
        Side of the square arena, beyond the swarm's start and goal rooms [m].
    """

    name = "field"
    bounds = {"density": (0, 0.6, False), "size": (0.2, 20, False), "gap": (0.5, 50, False),
              "side": (10, 500, False)}

    def __init__(self, *, density=(0.05, 0.15), size=(0.8, 2.5), gap=(2.0, 4.0), side=40.0):
        self.density = density
        self.size = size
        self.gap = gap
        self.side = side

    def build(self, rng, swarm):
        room = swarm.room
        side = draw(rng, self.side) + 2 * room
        start, target = (room, room), (side - room, side - room)
        obstacles = scatter_obstacles(rng, side, side, [start, target], room, self.density, self.size, self.gap)
        return scenario_data(side, side, obstacles, start, [target], swarm)


def scatter_obstacles(rng, w: float, h: float, keep_clear: list, room: float, density, size, gap) -> list[dict]:
    """Non-overlapping random circles and convex polygons, ``gap`` apart and ``room`` off the given points."""
    target_area = draw(rng, density) * w * h
    placed: list[tuple[float, float, float]] = []
    covered, tries = 0.0, 0
    out: list[dict] = []
    gap_v = draw(rng, gap)
    max_tries = 5000
    while covered < target_area and tries < max_tries:
        tries += 1
        r = draw(rng, size)
        x, y = rng.uniform(r, w - r), rng.uniform(r, h - r)
        if any(math.hypot(x - px, y - py) < r + room for px, py in keep_clear):
            continue
        if any(math.hypot(x - qx, y - qy) < r + qr + gap_v for qx, qy, qr in placed):
            continue
        placed.append((x, y, r))
        if rng.random() < 0.5:
            out.append({"circle": {"center": [float(x), float(y)], "radius": float(r)}})
            covered += math.pi * r * r
        else:
            k = int(rng.integers(3, 8))
            ang = np.sort(rng.uniform(0, 2 * np.pi, k))
            pts = np.stack([x + r * np.cos(ang), y + r * np.sin(ang)], axis=1)
            area = 0.5 * abs(float(np.dot(pts[:, 0], np.roll(pts[:, 1], -1)) - np.dot(pts[:, 1], np.roll(pts[:, 0], -1))))
            if area < 0.05 * r * r:
                placed.pop()
                continue
            out.append({"polygon": pts.tolist()})
            covered += area
    return out


# ----------------------------------------------------------------------------- rooms


class Rooms(Family):
    """A grid of rooms joined by doors along a random spanning tree (a maze), plus extra doors.

    Parameters
    ----------
    rows, cols
        Rooms down and across.
    room
        Side of a room [m] (at least what the swarm needs).
    door_width
        Width of a door [m].
    extra_doors
        Fraction of the walls left without a door that get one anyway (loops).
    wall_thickness
        Thickness of the walls [m].
    """

    name = "rooms"
    bounds = {"rows": (1, 20, True), "cols": (1, 20, True), "room": (4, 200, False),
              "door_width": (0.5, 50, False), "extra_doors": (0, 1, False), "wall_thickness": (0.1, 5, False)}

    def __init__(self, *, rows=(2, 3), cols=(2, 3), room=10.0, door_width=(2.5, 4.0), extra_doors=0.2,
                 wall_thickness=0.5):
        self.rows = rows
        self.cols = cols
        self.room = room
        self.door_width = door_width
        self.extra_doors = extra_doors
        self.wall_thickness = wall_thickness

    def build(self, rng, swarm):
        rows, cols = draw_int(rng, self.rows), draw_int(rng, self.cols)
        size = max(draw(rng, self.room), 2 * swarm.room + 1)
        t = draw(rng, self.wall_thickness)
        doors = maze_doors(rng, rows, cols, draw(rng, self.extra_doors))
        obstacles = []
        for (r, c), (r2, c2) in _walls(rows, cols):
            door = doors.get(((r, c), (r2, c2)))
            dw = draw(rng, self.door_width) if door else 0.0
            pos = float(rng.uniform(dw / 2 + t, size - dw / 2 - t)) if door else 0.0
            if r2 == r:  # a vertical wall between (r, c) and (r, c + 1)
                x = (c + 1) * size
                obstacles += _wall_with_door(x - t / 2, r * size, x + t / 2, (r + 1) * size, pos, dw, vertical=True)
            else:
                y = (r + 1) * size
                obstacles += _wall_with_door(c * size, y - t / 2, (c + 1) * size, y + t / 2, pos, dw, vertical=False)
        start = (size / 2, size / 2)
        target = ((cols - 0.5) * size, (rows - 0.5) * size)
        return scenario_data(cols * size, rows * size, obstacles, start, [target], swarm)


def _walls(rows: int, cols: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    out = []
    for r in range(rows):
        for c in range(cols):
            if c + 1 < cols:
                out.append(((r, c), (r, c + 1)))
            if r + 1 < rows:
                out.append(((r, c), (r + 1, c)))
    return out


def maze_doors(rng, rows: int, cols: int, extra: float) -> dict:
    """Walls with a door: a random spanning tree of the room grid (depth-first), plus ``extra`` of the rest."""
    seen = {(0, 0)}
    stack = [(0, 0)]
    doors: dict = {}
    while stack:
        r, c = stack[-1]
        nxt = [(r + dr, c + dc) for dr, dc in ((0, 1), (1, 0), (0, -1), (-1, 0))
               if 0 <= r + dr < rows and 0 <= c + dc < cols and (r + dr, c + dc) not in seen]
        if not nxt:
            stack.pop()
            continue
        cell = nxt[int(rng.integers(len(nxt)))]
        doors[tuple(sorted([(r, c), cell]))] = True
        seen.add(cell)
        stack.append(cell)
    for wall in _walls(rows, cols):
        if wall not in doors and rng.random() < extra:
            doors[wall] = True
    return doors


def _wall_with_door(x0, y0, x1, y1, pos: float, dw: float, vertical: bool) -> list[dict]:
    """A wall rectangle, split by a door of width ``dw`` centred ``pos`` from its start."""
    if dw <= 0:
        return [rect(x0, y0, x1, y1)]
    if vertical:
        a, b = y0 + pos - dw / 2, y0 + pos + dw / 2
        return [rect(x0, y0, x1, a), rect(x0, b, x1, y1)]
    a, b = x0 + pos - dw / 2, x0 + pos + dw / 2
    return [rect(x0, y0, a, y1), rect(b, y0, x1, y1)]


# ----------------------------------------------------------------------------- fork


class Fork(Family):
    """Parallel lanes between dividers; one target beyond them, or one at the end of each lane.

    Parameters
    ----------
    lanes
        Number of lanes (2-4).
    targets
        ``one`` (a target past the lanes: the swarm may take any lane) or
        ``each`` (a target in a pocket at the end of every lane: the swarm
        splits, or one swarm visits them in turn and gathers at the last;
        every lane, pocket and goal disc holds the whole swarm, packed).
    lane_width
        Width of a lane [m]: at least what a sub-swarm of the lane's share
        needs (``one``), or the whole swarm's goal disc (``each``).
    divider
        Width of a divider between lanes [m].
    lane_length
        Length of the lanes [m].
    """

    name = "fork"
    bounds = {"lanes": (2, 4, True), "lane_width": (1, 100, False), "divider": (0.5, 100, False),
              "lane_length": (4, 500, False)}

    def __init__(self, *, lanes=(2, 4), targets="each", lane_width=(5.0, 8.0), divider=(3.0, 6.0),
                 lane_length=(15.0, 25.0)):
        self.lanes = lanes
        self.targets = targets
        self.lane_width = lane_width
        self.divider = divider
        self.lane_length = lane_length

    def validate(self):
        problems = super().validate()
        if self.targets not in ("one", "each"):
            problems.append(f"targets: must be one or each, got {short_repr(self.targets)}")
        return problems

    def build(self, rng, swarm):
        k = draw_int(rng, self.lanes)
        each = self.targets == "each"
        share = math.ceil(swarm.n / k)
        # a swarm that cannot split ends gathered at its last target (docs/interpretation.md, "Fork lanes")
        disc = swarm.goal_tolerance() if each else swarm.goal_disc(share)
        lane = max(draw(rng, self.lane_width), 2 * disc + 1.0)
        div, length = draw(rng, self.divider), draw(rng, self.lane_length)
        room = swarm.room
        inner = k * lane + (k - 1) * div
        w = max(inner + 4.0, 2 * room + 2)
        x0 = (w - inner) / 2
        y0 = 2 * room + 2.0  # the lanes begin beyond the start room
        pocket = 2 * disc + 2.0
        y1 = y0 + length
        h = y1 + (pocket if each else 2 * room + 2.0)
        top = h if each else y1
        obstacles = [rect(0, y0, x0, top), rect(x0 + inner, y0, w, top)] if x0 > 1e-6 else []
        centres = []
        for q in range(k):
            left = x0 + q * (lane + div)
            centres.append(left + lane / 2)
            if q + 1 < k:
                obstacles.append(rect(left + lane, y0, left + lane + div, top))
        targets = [(c, h - pocket / 2) for c in centres] if each else [(w / 2, h - room)]
        tol = swarm.goal_tolerance() if each else None
        return scenario_data(w, h, obstacles, (w / 2, room), targets, swarm, goal_tolerance=tol)


# ----------------------------------------------------------------------------- moving obstacles


class Crossing(Family):
    """Obstacles shuttling across the way between start and target.

    Parameters
    ----------
    movers
        Number of moving obstacles.
    speed
        Their speed [m/s].
    size
        Their radius (circles) or half side (squares) [m].
    length
        Distance start-target [m].
    """

    name = "crossing"
    bounds = {"movers": (1, 50, True), "speed": (0.01, 10, False), "size": (0.2, 20, False),
              "length": (10, 500, False)}

    def __init__(self, *, movers=(2, 4), speed=(0.3, 0.8), size=(0.8, 2.0), length=40.0):
        self.movers = movers
        self.speed = speed
        self.size = size
        self.length = length

    def build(self, rng, swarm):
        room = swarm.room
        length = draw(rng, self.length)
        w, h = max(30.0, 2 * room + 6), length + 2 * room
        k = draw_int(rng, self.movers)
        # crossing lines evenly spread between the start room and the target room
        ys = np.linspace(2 * room + 1, h - 2 * room - 1, k) if k > 1 else np.array([h / 2])
        gap = way_out(swarm.body_radius)
        obstacles = [crossing_mover(rng, w, float(y), self.size, self.speed, gap) for y in ys]
        return scenario_data(w, h, obstacles, (w / 2, room), [(w / 2, h - room)], swarm)


def way_out(body_radius: float) -> float:
    """The gap a moving obstacle's sweep leaves to every wall, static obstacle and other sweep [m].

    The width a passable path needs, ``2 swarm_clearance(body_radius)``: an
    agent the mover presses aside still has a way out (docs/interpretation.md,
    "Crushers are a scenario defect").
    """
    return 2.0 * swarm_clearance(body_radius)


def crossing_mover(rng, w: float, y: float, size, speed, gap: float) -> dict:
    """A circle or square shuttling along ``y`` between the walls, ``gap`` short of each, starting at a random place."""
    r = draw(rng, size)
    xa, xb = r + gap, w - r - gap
    x = float(rng.uniform(xa, xb))
    ends = [[x, y], [xb, y], [xa, y]] if rng.random() < 0.5 else [[x, y], [xa, y], [xb, y]]
    shape = ({"circle": {"center": [x, y], "radius": r}} if rng.random() < 0.5
             else {"rectangle": {"min": [x - r, y - r], "max": [x + r, y + r]}})
    return {"moving": {**shape, "waypoints": ends, "speed": draw(rng, speed), "loop": True}}


class Clutter(Family):
    """A random field of static obstacles with moving obstacles wandering through it.

    Parameters
    ----------
    density, size, gap, side
        As :class:`Field`.
    movers
        Number of moving obstacles.
    speed
        Their speed [m/s].
    mover_size
        Their radius [m].
    """

    name = "clutter"
    bounds = {**Field.bounds, "movers": (0, 50, True), "speed": (0.01, 10, False), "mover_size": (0.2, 20, False)}

    def __init__(self, *, density=(0.04, 0.1), size=(0.8, 2.0), gap=(2.5, 4.0), side=40.0, movers=(2, 4),
                 speed=(0.2, 0.6), mover_size=(0.6, 1.5)):
        self.density = density
        self.size = size
        self.gap = gap
        self.side = side
        self.movers = movers
        self.speed = speed
        self.mover_size = mover_size

    def build(self, rng, swarm):
        room = swarm.room
        side = draw(rng, self.side) + 2 * room
        start, target = (room, room), (side - room, side - room)
        statics = scatter_obstacles(rng, side, side, [start, target], room, self.density, self.size, self.gap)
        movers, sweeps = [], []
        gap = way_out(swarm.body_radius)
        for _ in range(draw_int(rng, self.movers)):
            r = draw(rng, self.mover_size)
            ends = _wander_ends(rng, side, r, [start, target], room, gap, sweeps)
            speed = draw(rng, self.speed)  # drawn for a left-out mover too: the later draws stay in place
            if ends is None:  # no sweep keeps a way out from the others: one mover fewer
                continue
            a, b = ends
            movers.append({"moving": {"circle": {"center": a, "radius": r}, "waypoints": [a, b],
                                      "speed": speed, "loop": True}})
            sweeps.append((a, b, r))
        statics = clear_of_sweeps(statics, sweeps, gap)
        return scenario_data(side, side, statics + movers, start, [target], swarm)


def _point_segment(q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    s = float(np.clip(np.dot(q - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(q - (a + s * ab)))


def clear_of_sweeps(statics: list[dict], sweeps: list[tuple], gap: float) -> list[dict]:
    """The static obstacles that leave ``gap`` beside every moving obstacle's sweep; nearer ones are dropped.

    ``sweeps`` holds ``(a, b, r)``: a circle of radius ``r`` shuttling
    between ``a`` and ``b``. A moving obstacle that passes a static one
    closer than a body, or through it, crushes whoever stands between
    (docs/interpretation.md, "Crushers are a scenario defect"); ``gap`` is
    the width a passable path needs, so an agent the mover presses aside
    still has a way out.
    """
    import shapely

    lines = [shapely.LineString([a, b]) for a, b, _ in sweeps]
    keep = []
    for ob in statics:
        if "circle" in ob:
            geom, shrink = shapely.Point(ob["circle"]["center"]), float(ob["circle"]["radius"])
        else:
            geom, shrink = shapely.Polygon(ob["polygon"]), 0.0
        if all(line.distance(geom) - shrink >= r + gap for line, (_, _, r) in zip(lines, sweeps, strict=True)):
            keep.append(ob)
    return keep


#: Draws of a wandering mover's segment before the generator gives that mover up.
WANDER_DRAWS = 1000


def _wander_ends(rng, side: float, r: float, keep_clear: list, room: float, gap: float,
                 sweeps: list[tuple]) -> tuple[list, list] | None:
    """Ends of a mover's segment, or None when no draw fits.

    The segment lies ``room + r`` off the start and the target, is at least
    a quarter side long, keeps its circle ``gap`` off the walls and off every
    earlier sweep ``(a, b, r)`` in ``sweeps`` (movers pass through each
    other: two sweeps nearer than a body would pinch whoever stands between).
    """
    import shapely

    lo, hi = r + gap, side - r - gap
    others = [(shapely.LineString([a, b]), ro) for a, b, ro in sweeps]
    for _ in range(WANDER_DRAWS):
        a = rng.uniform(lo, hi, 2)
        b = rng.uniform(lo, hi, 2)
        far = all(_point_segment(np.asarray(q, dtype=float), a, b) >= room + r for q in keep_clear)
        if not far or math.hypot(*(a - b)) < side / 4:
            continue
        line = shapely.LineString([a, b])
        if all(line.distance(o) >= r + ro + gap for o, ro in others):
            return a.tolist(), b.tolist()
    return None
