import os

import matplotlib
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def tiny_scenario_dict():
    """A small valid scenario mapping tests can mutate."""
    return {
        "name": "tiny",
        "seed": 3,
        "arena": {"width": 20, "height": 20},
        "obstacles": [
            {"rectangle": {"min": [8, 0], "max": [10, 12]}},
            {"circle": {"center": [15, 15], "radius": 1.5}},
        ],
        "targets": [[17, 4]],
        "goal_tolerance": 2.0,
        "swarm": {
            "count": 4,
            "start": {"disc": {"center": [3, 3], "radius": 2}},
            "body_radius": 0.2,
            "repulsion_radius": 0.5,
            "dynamics": "double_integrator",
            "max_speed": 1.0,
        },
        "sensors": {"count": 8, "range_max": 4.0},
        "controller": {"kind": "apf", "params": {}},
        "run": {"dt": 0.05, "replan_period": 0.25, "max_time": 3.0},
    }
