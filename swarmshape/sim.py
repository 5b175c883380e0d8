"""A simulated run of a scenario: a short loop over a :class:`~swarmshape.runtime.Mission`.

:class:`Simulation` wires a validated scenario to a strategy and a
:class:`~swarmshape.runtime.SimulatedPlant` (world, sensors and dynamics
passed in or built from the scenario), steps the mission to its end and
returns a :class:`~swarmshape.record.RunResult`. Drive a
:class:`~swarmshape.runtime.Mission` yourself to step it one plant step at
a time (docs/architecture.md).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from .config import Scenario
from .control import Strategy, strategies
from .errors import ParameterError, ScenarioError
from .record import RunResult
from .runtime import Mission, MissionContext, SimulationError
from .world import SensorModel, World

__all__ = ["Simulation", "SimulationError", "run_scenario", "make_strategy", "check_params"]


def make_strategy(scenario: Scenario, name: str | None = None) -> Strategy:
    """Instantiate the scenario's strategy (or ``name``) with ``controller.params``.

    Parameters given for another strategy are not carried over: when ``name``
    differs from ``controller.kind`` the strategy gets its defaults.
    """
    kind = name or scenario.controller.kind
    params = scenario.controller.params if kind == scenario.controller.kind else {}
    try:
        strategy = strategies.make(kind, params, where="controller.params", validate=False)
    except ScenarioError as err:
        if kind not in strategies:
            raise ScenarioError(f"controller.kind: {err.problems[0]}") from None
        raise
    check_params(strategy, scenario)
    return strategy


def check_params(strategy: Strategy, scenario: Scenario) -> None:
    """Raise :class:`ParameterError` for parameters invalid alone or with this scenario."""
    context = MissionContext.from_scenario(scenario, strategy.command_kind)
    problems = list(strategy.validate()) + list(strategy.validate_for(context))
    if problems:
        raise ParameterError([f"controller.params.{p}" for p in dict.fromkeys(problems)])


class Simulation:
    """One run of a scenario with a strategy.

    Parameters
    ----------
    scenario
        Validated scenario.
    strategy
        A strategy instance or registry name; default ``controller.kind``.
    seed
        Run seed; default ``scenario.seed``. Child generators for placement,
        sensing, faults and the strategy are spawned from it.
    world, sensors, dynamics
        Components; built from the scenario when not given.
    max_frames
        Recording budget: frames are decimated to at most this many.
    progress
        ``callback(step, max_steps, t, reached_fraction)`` called every ~0.5 s.
    """

    def __init__(
        self,
        scenario: Scenario,
        strategy: Strategy | str | None = None,
        *,
        seed: int | None = None,
        world: World | None = None,
        sensors: SensorModel | None = None,
        dynamics=None,
        max_frames: int = 1000,
        progress: Callable[[int, int, float, float], None] | None = None,
    ):
        self.scenario = scenario
        if isinstance(strategy, Strategy):
            check_params(strategy, scenario)
            self.strategy = strategy
        else:
            self.strategy = make_strategy(scenario, strategy)
        self.seed = scenario.seed if seed is None else int(seed)
        self.mission = Mission.from_scenario(
            scenario, self.strategy, world=world, sensors=sensors, dynamics=dynamics, max_frames=max_frames
        )
        self.world = self.mission.plant.world
        self.sensors = self.mission.plant.sensors
        self.dynamics = self.mission.plant.dynamics
        self.progress = progress

    #: seconds between progress callbacks
    PROGRESS_EVERY = 0.5

    def run(self) -> RunResult:
        """Run until every working agent reached a target or ``max_time``."""
        mission = self.mission
        mission.reset(self.seed)
        last = time.perf_counter()
        while not mission.done:
            info = mission.step()
            if self.progress is not None and not info.done and time.perf_counter() - last > self.PROGRESS_EVERY:
                last = time.perf_counter()
                self.progress(info.step + 1, mission.max_steps, info.t, info.reached_fraction)
        return mission.result()


def run_scenario(scenario: Scenario, strategy: str | Strategy | None = None, seed: int | None = None, **kw) -> RunResult:
    """Convenience: ``Simulation(scenario, strategy, seed=seed, **kw).run()``."""
    return Simulation(scenario, strategy, seed=seed, **kw).run()
