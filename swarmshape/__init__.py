"""swarmshape: cohesive navigation of robot swarms through cluttered 2-D worlds.

Quick start::

    from swarmshape import load_scenario, Simulation
    result = Simulation(load_scenario("ch3-open-40"), "apf", seed=1).run()
    print(result.summary["success"])
"""

from .config import Scenario, parse_scenario
from .control import Observation, Plan, Strategy, VirtualRegion, strategies
from .errors import ParameterError, ScenarioError, SwarmshapeError
from .record import RunResult, load_run, write_run
from .scenarios import list_scenarios, load_scenario
from .sim import Simulation, run_scenario

__version__ = "0.1.0"

__all__ = [
    "Observation",
    "ParameterError",
    "Plan",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "Simulation",
    "Strategy",
    "SwarmshapeError",
    "VirtualRegion",
    "list_scenarios",
    "load_run",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
    "strategies",
    "write_run",
]
