"""Generated maps: families of scenarios registered by name, each map checked passable.

``generate("funnel", seed=3, params={"width": 4.0}, agents=50)`` returns a
:class:`GeneratedMap` whose ``scenario`` is a validated
:class:`~swarmshape.config.Scenario`; ``swarmshape generate FAMILY --seed K
[--set param=value ...] [--agents N] --out FILE`` writes the same scenario as
YAML. The same family, parameters, swarm size and seed give the same map.

A draw that the passability check (:func:`check_passable`) rejects is
replaced by the next draw of the same seed (``attempt`` 1, 2, ...), up to
``max_attempts``; the map records which draw it is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ScenarioError
from ..limits import MAX_AGENTS
from ..registry import Registry
from .families import Family, GeometryRejected, SwarmSize
from .passable import PassCheck, check_passable, swarm_clearance

__all__ = ["families", "generate", "GeneratedMap", "GenerationError", "check_passable", "check_family",
           "PassCheck", "Family", "SwarmSize", "swarm_clearance", "MAX_ATTEMPTS"]

families = Registry("map family")
for _name, _cls in (("funnel", "Funnel"), ("bend", "Bend"), ("field", "Field"), ("rooms", "Rooms"),
                    ("fork", "Fork"), ("crossing", "Crossing"), ("clutter", "Clutter")):
    families.register(_name, f"swarmshape.maps.families:{_cls}")

#: Draws tried per seed before a family gives up on it.
MAX_ATTEMPTS = 20
#: A generated map's time limit: this many times the time the shortest walk
#: the mission needs (``PassCheck.mission_length``) takes at full speed, and
#: at least MIN_MAX_TIME seconds. A moving swarm of the region strategies
#: needs about twice that time where the route is nearly straight (median
#: 1.9-2.5 x over the route-quick sweep's successful runs): a swarm is given
#: up on after about twice the time a moving one needs.
TIME_PER_ROUTE = 4.0
MIN_MAX_TIME = 60.0


class GenerationError(ScenarioError):
    """A family could not produce a passable map for this seed (or its parameters are invalid)."""


@dataclass(frozen=True)
class GeneratedMap:
    """One generated map.

    Attributes
    ----------
    scenario
        The validated scenario.
    check
        Its passability check.
    attempt
        Which draw of the seed passed (0: the first).
    """

    scenario: Any
    check: PassCheck
    attempt: int

    def to_yaml(self) -> str:
        """The scenario as YAML text (``swarmshape run`` reads it back to the same scenario)."""
        import yaml

        data = self.scenario.model_dump(mode="json", exclude_none=True)
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


def generate(family: str, seed: int = 0, params: dict | None = None, *, agents: int = 20,
             strategy: str = "ellipse", max_attempts: int = MAX_ATTEMPTS) -> GeneratedMap:
    """A passable map of ``family`` for ``agents`` agents, drawn from ``seed``.

    Parameters
    ----------
    family
        A registered family name (``families.names()``).
    seed
        Map seed; the scenario's own ``seed`` (the run's default) is the same.
    params
        The family's parameters (numbers or ``[lo, hi]`` ranges); unknown
        names are rejected.
    agents
        Swarm size the map is built and checked for.
    strategy
        The scenario's ``controller.kind`` (``swarmshape run`` without ``--strategy``).
    max_attempts
        Draws tried before :class:`GenerationError`.

    Raises
    ------
    GenerationError
        Bad parameters (``family.param: reason``) or no passable draw.
    ParameterError
        Unknown family or parameter names.
    """
    from ..config import parse_scenario

    maker = families.make(family, params or {}, where=family)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise GenerationError(f"--seed: must be an integer >= 0, got {seed!r}")
    if not isinstance(agents, int) or isinstance(agents, bool) or not 1 <= agents <= MAX_AGENTS:
        raise GenerationError(f"--agents: must be an integer in 1..{MAX_AGENTS}, got {agents!r}")
    swarm = SwarmSize(agents)
    reasons = []
    for attempt in range(max_attempts):
        rng = np.random.default_rng([seed, attempt])
        try:
            data = maker.build(rng, swarm)
        except GeometryRejected as err:
            reasons.append(str(err))
            continue
        data.update(name=f"{family}-{seed}", seed=seed, controller={"kind": strategy},
                    description=_description(family, seed, params, agents, attempt))
        data["run"] = {"max_time": 1.0e4}
        try:
            scenario = parse_scenario(data, source=f"{family} seed {seed}")
            _placeable(scenario)
        except ScenarioError as err:
            reasons.append(str(err).split("\n")[0])
            continue
        check = check_passable(scenario)
        if not check.passable:
            reasons.append(check.reason)
            continue
        speed = float(scenario.swarm.max_speed)
        data["run"] = {"max_time": round(max(MIN_MAX_TIME, TIME_PER_ROUTE * check.mission_length / speed), 1)}
        return GeneratedMap(parse_scenario(data), check, attempt)
    raise GenerationError(f"{family} seed {seed}: no passable map in {max_attempts} draws "
                          f"(last: {reasons[-1] if reasons else 'none'})")


def _placeable(scenario) -> None:
    """Raise :class:`ScenarioError` unless the start region holds the swarm clear of obstacles."""
    from ..start import start_positions
    from ..world import World

    start_positions(scenario, World(scenario), np.random.default_rng(0))


def _description(family: str, seed: int, params: dict | None, agents: int, attempt: int) -> str:
    sets = " ".join(f"--set {k}={v}" for k, v in sorted((params or {}).items()))
    cmd = f"swarmshape generate {family} --seed {seed} --agents {agents}" + (f" {sets}" if sets else "")
    return f"generated map ({cmd}; draw {attempt})"


def check_family(name: str, seeds: range = range(5), agents: tuple[int, ...] = (6, 50)) -> list[str]:
    """Hold a registered family to the generator contract; the problems found (empty: it passes).

    Every seed gives a passable map that validates, the same seed gives the
    same map, and different seeds give different maps.
    """
    problems = []
    for n in agents:
        texts = []
        for seed in seeds:
            try:
                a = generate(name, seed, agents=n)
            except ScenarioError as err:
                problems.append(f"{name}: seed {seed}, {n} agents: {str(err).splitlines()[0]}")
                continue
            if not a.check.passable or not math.isfinite(a.check.route_length):
                problems.append(f"{name}: seed {seed}, {n} agents: not passable")
            if a.to_yaml() != generate(name, seed, agents=n).to_yaml():
                problems.append(f"{name}: seed {seed}, {n} agents: the same seed gave another map")
            texts.append(a.scenario.model_dump_json(exclude={"name", "seed", "description"}))
        if len(set(texts)) < len(texts):
            problems.append(f"{name}: {n} agents: two seeds gave the same map")
    return problems
