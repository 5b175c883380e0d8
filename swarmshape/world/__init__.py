"""The simulated world: arena and obstacles, range sensing and agent dynamics."""

from .dynamics import (
    AgentState,
    DoubleIntegrator,
    SingleIntegrator,
    Unicycle,
    make_dynamics,
    resolve_motion,
)
from .sensing import Reading, SensorModel, cast_rays, ray_angles
from .world import MovingObstacle, World

__all__ = [
    "AgentState",
    "DoubleIntegrator",
    "MovingObstacle",
    "Reading",
    "SensorModel",
    "SingleIntegrator",
    "Unicycle",
    "World",
    "cast_rays",
    "make_dynamics",
    "ray_angles",
    "resolve_motion",
]
