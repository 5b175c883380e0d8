"""Scenario schema and loader: the public scenario-file contract (docs/scenarios.md).

A scenario is a YAML mapping validated by the pydantic models below. Unknown
keys are errors, every problem is reported as ``field.path: reason`` and the
loader raises :class:`~swarmshape.errors.ScenarioError` with all of them at
once. Lengths are metres unless ``units: cm``; in that case every length of the
file (and every default length) is in centimetres.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    model_validator,
)

from .errors import ScenarioError
from .limits import (
    MAX_AGENTS,
    MAX_COORDINATE,
    MAX_INT,
    MAX_LIST_ITEMS,
    MAX_NAME_LENGTH,
    MAX_OBSTACLES,
    MAX_STEPS,
    MAX_VERTICES,
    load_yaml_text,
    read_yaml_file,
    short_repr,
)

__all__ = [
    "Scenario",
    "load_scenario_file",
    "parse_scenario",
    "apply_overrides",
    "format_validation_error",
]


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError("must be a finite number")
    if abs(v) > MAX_COORDINATE:
        raise ValueError(f"must lie within +-{MAX_COORDINATE:g}")
    return v


Finite = Annotated[float, AfterValidator(_finite)]
Point = tuple[Finite, Finite]
Positive = Annotated[Finite, Field(gt=0)]
NonNegative = Annotated[Finite, Field(ge=0)]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _exactly_one(model: BaseModel, keys: tuple[str, ...], what: str) -> None:
    given = [k for k in keys if getattr(model, k) is not None]
    if len(given) != 1:
        names = " | ".join(keys)
        if given:
            raise ValueError(f"{what} needs exactly one of {names}, got {', '.join(given)}")
        raise ValueError(f"{what} needs exactly one of {names}")


class Arena(_Model):
    width: Positive
    height: Positive
    walls: bool = True


class RectangleShape(_Model):
    min: Point
    max: Point

    @model_validator(mode="after")
    def _ordered(self) -> RectangleShape:
        if not (self.max[0] > self.min[0] and self.max[1] > self.min[1]):
            raise ValueError(f"max {list(self.max)} must exceed min {list(self.min)} in x and y")
        return self


class CircleShape(_Model):
    center: Point
    radius: Positive


def _valid_polygon(points: list[tuple[float, float]]) -> list[tuple[float, float]]:
    from shapely.geometry import Polygon

    if len(points) < 3:
        raise ValueError(f"a polygon needs at least 3 vertices, got {len(points)}")
    if len(points) > MAX_VERTICES:
        raise ValueError(f"a polygon takes at most {MAX_VERTICES} vertices, got {len(points)}")
    poly = Polygon(points)
    if not poly.is_valid or poly.area <= 0:
        raise ValueError("polygon is self-intersecting or has zero area")
    return points


PolygonShape = Annotated[list[Point], AfterValidator(_valid_polygon)]


class _ShapeChoice(_Model):
    rectangle: RectangleShape | None = None
    polygon: PolygonShape | None = None
    circle: CircleShape | None = None

    def shape(self) -> tuple[str, Any]:
        for key in ("rectangle", "polygon", "circle"):
            value = getattr(self, key)
            if value is not None:
                return key, value
        raise RuntimeError("unreachable: validated shape has no key")


class MovingObstacle(_ShapeChoice):
    velocity: Point | None = None
    waypoints: Annotated[list[Point], Field(max_length=MAX_VERTICES)] | None = None
    speed: Positive | None = None
    loop: bool = True

    @model_validator(mode="after")
    def _check(self) -> MovingObstacle:
        _exactly_one(self, ("rectangle", "polygon", "circle"), "a moving obstacle")
        if (self.velocity is None) == (self.waypoints is None):
            raise ValueError("a moving obstacle needs exactly one of velocity | waypoints")
        if self.waypoints is not None:
            if len(self.waypoints) < 2:
                raise ValueError("waypoints needs at least 2 points")
            if self.speed is None:
                raise ValueError("waypoints needs a speed")
        elif self.speed is not None:
            raise ValueError("speed applies to waypoints only; with velocity leave it out")
        return self


class ObstacleItem(_ShapeChoice):
    moving: MovingObstacle | None = None

    @model_validator(mode="after")
    def _check(self) -> ObstacleItem:
        _exactly_one(self, ("rectangle", "polygon", "circle", "moving"), "an obstacle")
        return self


class StartDisc(_Model):
    center: Point
    radius: Positive


class Start(_Model):
    disc: StartDisc | None = None
    rectangle: RectangleShape | None = None
    positions: Annotated[list[Point], Field(max_length=MAX_AGENTS)] | None = None

    @model_validator(mode="after")
    def _check(self) -> Start:
        _exactly_one(self, ("disc", "rectangle", "positions"), "the start region")
        return self


class Swarm(_Model):
    count: Annotated[int, Field(ge=1, le=MAX_AGENTS)]
    start: Start
    body_radius: Positive = 0.2
    repulsion_radius: Positive = 0.5
    dynamics: Literal["single_integrator", "double_integrator", "unicycle"] = "single_integrator"
    max_speed: Positive = 1.0
    max_accel: Positive = 4.0
    wheel_base: Positive = 0.15
    max_turn_rate: Positive = 4.0

    @model_validator(mode="after")
    def _check(self) -> Swarm:
        if self.repulsion_radius < self.body_radius:
            raise ValueError(
                f"repulsion_radius ({short_repr(self.repulsion_radius)}) must be >= body_radius "
                f"({short_repr(self.body_radius)}): agents kept r^s apart would still overlap"
            )
        if self.start.positions is not None and len(self.start.positions) != self.count:
            raise ValueError(
                f"start.positions has {len(self.start.positions)} points but count is {self.count}"
            )
        return self


class Sensors(_Model):
    count: Annotated[int, Field(ge=1, le=360)] = 8
    spacing_deg: Annotated[Finite, Field(gt=0, le=360)] | None = None
    offset_deg: Finite | None = None
    range_min: NonNegative = 0.5
    range_max: Positive = 5.0
    noise_std: NonNegative = 0.0
    dropout: Annotated[Finite, Field(ge=0, lt=1)] = 0.0

    @model_validator(mode="after")
    def _check(self) -> Sensors:
        if self.range_min >= self.range_max:
            raise ValueError(
                f"range_min ({self.range_min}) must be below range_max ({self.range_max})"
            )
        if self.spacing_deg is not None and self.spacing_deg * (self.count - 1) >= 360 + 1e-9:
            raise ValueError(
                f"{self.count} rays {self.spacing_deg} deg apart overlap; spacing_deg * (count - 1) must be < 360"
            )
        return self

    @property
    def spacing(self) -> float:
        """Ray spacing z in radians (default 2*pi/m)."""
        deg = self.spacing_deg if self.spacing_deg is not None else 360.0 / self.count
        return math.radians(deg)

    @property
    def offset(self) -> float:
        """Angle of the first ray relative to the heading, radians.

        Defaults to 0 for a full ring and to a forward-centred fan otherwise.
        """
        if self.offset_deg is not None:
            return math.radians(self.offset_deg)
        span = self.spacing * self.count
        if span >= 2 * math.pi - 1e-9:
            return 0.0
        return -0.5 * self.spacing * (self.count - 1)


class Controller(_Model):
    kind: Annotated[str, Field(min_length=1)] = "apf"
    params: dict[str, Any] = Field(default_factory=dict)


class Fault(_Model):
    at: NonNegative
    kind: Literal["actuator", "sensor", "leader"]
    count: Annotated[int, Field(ge=1, le=MAX_AGENTS)] | None = None
    fraction: Annotated[Finite, Field(gt=0, le=1)] | None = None
    agents: Annotated[list[Annotated[int, Field(ge=0, le=MAX_AGENTS)]], Field(max_length=MAX_AGENTS)] | None = None

    @model_validator(mode="after")
    def _check(self) -> Fault:
        chosen = [k for k in ("count", "fraction", "agents") if getattr(self, k) is not None]
        if self.kind == "leader":
            if chosen:
                raise ValueError("a leader fault takes no count | fraction | agents")
        elif len(chosen) != 1:
            raise ValueError(f"a fault of kind {self.kind!r} needs exactly one of count | fraction | agents")
        return self


class Run(_Model):
    dt: Positive = 0.05
    replan_period: Positive = 0.25
    max_time: Positive = 400.0
    record_every: Annotated[int, Field(ge=1, le=MAX_STEPS)] | None = None

    @model_validator(mode="after")
    def _check(self) -> Run:
        if self.replan_period < self.dt - 1e-12:
            raise ValueError(f"replan_period ({self.replan_period}) must be >= dt ({self.dt})")
        if self.max_time < self.dt:
            raise ValueError(f"max_time ({self.max_time}) must be >= dt ({self.dt})")
        if self.max_time / self.dt > MAX_STEPS:
            raise ValueError(
                f"max_time / dt = {self.max_time / self.dt:.3g} steps exceeds the {MAX_STEPS:,} a run may take; "
                "raise dt or lower max_time"
            )
        return self


class Mission(_Model):
    """What counts as arrival (docs/scenarios.md, "Mission").

    ``targets: any``: every working agent within ``goal_tolerance`` of some
    target. ``all``: that, and every target reached by a sub-swarm at some
    time of the run. Default: ``any`` for one target, ``all`` for two or
    more (Chapter 6: the swarm splits to explore every path to every
    target).
    """

    targets: Literal["any", "all"] | None = None


#: Default lengths (and speeds) of the schema, in metres; scaled for ``units: cm``.
_LENGTH_DEFAULTS: dict[tuple[str, ...], float] = {
    ("goal_tolerance",): 3.0,
    ("swarm", "body_radius"): 0.2,
    ("swarm", "repulsion_radius"): 0.5,
    ("swarm", "max_speed"): 1.0,
    ("swarm", "max_accel"): 4.0,
    ("swarm", "wheel_base"): 0.15,
    ("sensors", "range_min"): 0.5,
    ("sensors", "range_max"): 5.0,
}


class Scenario(_Model):
    """A validated scenario (docs/scenarios.md)."""

    name: Annotated[str, Field(min_length=1, max_length=MAX_NAME_LENGTH)]
    description: Annotated[str, Field(max_length=100_000)] = ""
    seed: Annotated[int, Field(ge=0, le=MAX_INT)] = 0
    units: Literal["m", "cm"] = "m"
    arena: Arena
    obstacles: Annotated[list[ObstacleItem], Field(max_length=MAX_OBSTACLES)] = Field(default_factory=list)
    targets: Annotated[list[Point], Field(min_length=1, max_length=MAX_LIST_ITEMS)]
    goal_tolerance: Positive = 3.0
    mission: Mission = Field(default_factory=Mission)
    swarm: Swarm
    sensors: Sensors = Field(default_factory=Sensors)
    controller: Controller = Field(default_factory=Controller)
    faults: Annotated[list[Fault], Field(max_length=MAX_LIST_ITEMS)] = Field(default_factory=list)
    run: Run = Field(default_factory=Run)

    @model_validator(mode="before")
    @classmethod
    def _unit_defaults(cls, data: Any) -> Any:
        if not isinstance(data, Mapping) or data.get("units") != "cm":
            return data
        data = copy.deepcopy(dict(data))
        for path, value in _LENGTH_DEFAULTS.items():
            node = data
            for key in path[:-1]:
                child = node.get(key)
                if child is None:
                    child = node[key] = {}
                if not isinstance(child, dict):
                    break
                node = child
            else:
                node.setdefault(path[-1], value * 100.0)
        return data

    @property
    def units_per_metre(self) -> float:
        """Scenario length units per metre (100 for ``units: cm``, else 1)."""
        return 100.0 if self.units == "cm" else 1.0

    @property
    def targets_rule(self) -> str:
        """``any`` or ``all``: ``mission.targets``, or its default for the number of targets."""
        if self.mission.targets is not None:
            return self.mission.targets
        return "all" if len(self.targets) >= 2 else "any"

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        problems = []
        w, h = self.arena.width, self.arena.height
        for k, (x, y) in enumerate(self.targets):
            if not (0 <= x <= w and 0 <= y <= h):
                problems.append(f"targets.{k}: [{x}, {y}] lies outside the {w} x {h} arena")
        for k, f in enumerate(self.faults):
            if f.agents is not None:
                bad = [a for a in f.agents if a >= self.swarm.count]
                if bad:
                    problems.append(
                        f"faults.{k}.agents: ids {bad} out of range for {self.swarm.count} agents"
                    )
            if f.count is not None and f.count > self.swarm.count:
                problems.append(
                    f"faults.{k}.count: {f.count} exceeds the swarm's {self.swarm.count} agents"
                )
        st = self.swarm.start
        if st.disc is not None:
            cx, cy = st.disc.center
            if not (0 <= cx <= w and 0 <= cy <= h):
                problems.append(f"swarm.start.disc.center: [{cx}, {cy}] lies outside the arena")
        if st.positions is not None:
            out = [i for i, (x, y) in enumerate(st.positions) if not (0 <= x <= w and 0 <= y <= h)]
            if out:
                problems.append(f"swarm.start.positions: points {out[:10]} lie outside the arena")
        if problems:
            raise ScenarioError(problems)
        return self


# ----------------------------------------------------------------------------- errors

_TEMPLATES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "missing": "required field is missing",
    "extra_forbidden": "unknown key",
    "too_short": "needs at least {min_length} item(s)",
    "too_long": "takes at most {max_length} item(s)",
    "string_too_short": "must not be empty",
}


def _loc_part(p: Any) -> str:
    """One part of a field path, printable and short (a key with a newline or control character is quoted)."""
    text = str(p)
    if text.isprintable() and len(text) <= 80:
        return text
    return short_repr(text)


def _loc_path(loc: tuple[Any, ...], prefix: str = "") -> str:
    parts = [_loc_part(p) for p in loc if not (isinstance(p, str) and p.startswith("function-"))]
    path = ".".join(parts)
    if prefix:
        path = f"{prefix}.{path}" if path else prefix
    return path or "(root)"


_short = short_repr


def format_validation_error(err: ValidationError, prefix: str = "") -> list[str]:
    """Turn a pydantic error into ``field.path: reason`` lines, one per problem."""
    lines: list[str] = []
    for e in err.errors(include_url=False):
        etype = e["type"]
        ctx = e.get("ctx") or {}
        if etype == "value_error" and isinstance(ctx.get("error"), ScenarioError):
            for p in ctx["error"].problems:
                lines.append(f"{prefix}.{p}" if prefix else p)
            continue
        path = _loc_path(tuple(e["loc"]), prefix)
        if etype in _TEMPLATES:
            try:
                reason = _TEMPLATES[etype].format(**ctx)
            except (KeyError, IndexError):
                reason = e["msg"]
        else:
            reason = e["msg"]
            for lead in ("Value error, ", "Assertion failed, "):
                if reason.startswith(lead):
                    reason = reason[len(lead):]
            reason = reason[:1].lower() + reason[1:]
        inp = e.get("input")
        if etype not in ("missing", "extra_forbidden") and not isinstance(inp, dict | list):
            reason += f", got {_short(inp)}"
        lines.append(f"{path}: {reason}")
    # keep order, drop duplicates
    return list(dict.fromkeys(lines))


# ----------------------------------------------------------------------------- loading


def parse_scenario(data: Any, source: str = "scenario") -> Scenario:
    """Validate a mapping (already parsed YAML) into a :class:`Scenario`.

    Raises
    ------
    ScenarioError
        With one ``field.path: reason`` line per problem.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError(f"(root): {source} must be a mapping of fields, got {type(data).__name__}")
    try:
        scenario = Scenario.model_validate(dict(data))
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err)) from None
    except RecursionError:
        raise ScenarioError(f"(root): {source} is nested too deeply") from None
    from .resources import resource_problems

    problems = resource_problems(scenario)
    if problems:
        raise ScenarioError(problems)
    return scenario


def read_yaml(path: str | Path) -> Any:
    """Read a YAML file within the input limits (:mod:`swarmshape.limits`).

    Syntax errors, bad tags, too deep a nesting, too many nodes and too large
    a file each become a one-line :class:`ScenarioError`.
    """
    return read_yaml_file(path)


def load_scenario_file(path: str | Path, overrides: list[str] | None = None) -> Scenario:
    """Load and validate a scenario file, applying ``KEY=VALUE`` overrides."""
    data = read_yaml(path)
    if overrides:
        data = apply_overrides(data, overrides)
    return parse_scenario(data, source=str(path))


def parse_override_value(text: str) -> Any:
    """A ``--set`` value as YAML (within the input limits), or the text itself if it is not YAML."""
    try:
        return load_yaml_text(text, "--set")
    except ScenarioError:
        return text


def _override_parent(out: dict[str, Any], parts: list[str]) -> tuple[Any, str | None]:
    """The container the last part of a dotted path names a field of, creating mappings on the way."""
    node: Any = out
    for depth, part in enumerate(parts[:-1]):
        nxt_is_index = parts[depth + 1].isdigit()
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return None, f"{'.'.join(parts[: depth + 1])}: no such list item"
            node = node[int(part)]
        elif isinstance(node, dict):
            if node.get(part) is None:
                node[part] = [] if nxt_is_index else {}
            node = node[part]
        else:
            return None, f"{'.'.join(parts[: depth + 1])}: is not a mapping"
    return node, None


def _apply_override(out: dict[str, Any], item: str) -> str | None:
    """Apply one ``KEY=VALUE`` override in place; the problem line, or None."""
    if "=" not in item:
        return f"--set {item}: expected KEY=VALUE"
    key, raw = item.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not p for p in parts):
        return f"--set {item}: empty field name"
    node, problem = _override_parent(out, parts)
    if problem:
        return problem
    last = parts[-1]
    value = parse_override_value(raw)
    if isinstance(node, list):
        if not last.isdigit() or int(last) > len(node):
            return f"{key}: no such list item"
        idx = int(last)
        if idx == len(node):
            node.append(value)
        else:
            node[idx] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        return f"{'.'.join(parts[:-1])}: is not a mapping"
    return None


def apply_overrides(data: Any, overrides: list[str]) -> dict[str, Any]:
    """Apply ``dotted.key=value`` overrides to a raw scenario mapping.

    Values are parsed as YAML scalars or flow collections (``3``, ``true``,
    ``[1, 2]``). List items are addressed by index (``targets.0=[5, 5]``).
    The result is validated later like any file.
    """
    if not isinstance(data, Mapping):
        raise ScenarioError("(root): scenario must be a mapping of fields")
    out: dict[str, Any] = copy.deepcopy(dict(data))
    problems = []
    for item in overrides:
        problem = _apply_override(out, item)
        if problem:
            problems.append(problem)
    if problems:
        raise ScenarioError(problems)
    return out
