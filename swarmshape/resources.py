"""What a scenario will cost before anything is built: grid cells, start lattice, steps.

A file can be valid field by field and still ask for a 10^10-cell grid or a
start lattice of 10^13 points. :func:`resource_problems` computes those sizes
from the validated scenario with the same formulas the world and the start
placement use, so a scenario that validates also runs.
"""

from __future__ import annotations

import math

from .limits import MAX_GRID_CELLS, MAX_START_LATTICE

__all__ = ["grid_shape", "lattice_shape", "sensing_reach", "resource_problems"]

#: The world's coarse grid is built for this multiple of the sensing reach
#: (the reach plus the Verlet skin of sensing, ``World.SKIN_FRACTION``).
_GRID_REACH_FACTOR = 1.1
#: and its cells are this fraction of the reach.
_GRID_CELL_FRACTION = 0.5


def grid_shape(width: float, height: float, reach: float, cell: float) -> tuple[int, int]:
    """Cells ``(nx, ny)`` of a segment grid over a ``width x height`` box padded by ``reach``."""
    return (
        max(1, int(math.ceil((width + 2 * reach) / cell))),
        max(1, int(math.ceil((height + 2 * reach) / cell))),
    )


def lattice_shape(span_x: float, span_y: float, spacing: float) -> tuple[int, int]:
    """Columns and rows of the hexagonal start lattice over a ``span_x x span_y`` box."""
    dy = spacing * math.sqrt(3) / 2
    return int(span_x / spacing) + 1, int(span_y / dy) + 1


def sensing_reach(scenario) -> float:
    """Largest distance the world is queried at in one step: sensing, or one step's travel."""
    sw = scenario.swarm
    return max(scenario.sensors.range_max, sw.max_speed * scenario.run.dt + sw.body_radius)


def segment_grid_cells(scenario, width: float, height: float) -> int:
    """Cells of the world's segment grid over a ``width × height`` arena sensed as ``scenario`` senses."""
    reach = sensing_reach(scenario) * _GRID_REACH_FACTOR
    nx, ny = grid_shape(width, height, reach, _GRID_CELL_FRACTION * reach / _GRID_REACH_FACTOR)
    return nx * ny


def resource_problems(scenario) -> list[str]:
    """``field: reason`` lines for a scenario whose grid or start lattice would not fit in memory."""
    problems = []
    w, h = scenario.arena.width, scenario.arena.height
    cells = segment_grid_cells(scenario, w, h)
    if cells > MAX_GRID_CELLS:
        problems.append(
            f"arena: a {w:g} x {h:g} arena sensed to {scenario.sensors.range_max:g} needs "
            f"{cells:.3g} grid cells (at most {MAX_GRID_CELLS:,}); shrink the arena or raise sensors.range_max"
        )
    st = scenario.swarm.start
    from .start import start_spacing

    s = start_spacing(scenario)
    if st.disc is not None:
        span = (2 * st.disc.radius, 2 * st.disc.radius)
        where = "swarm.start.disc.radius"
    elif st.rectangle is not None:
        span = (st.rectangle.max[0] - st.rectangle.min[0], st.rectangle.max[1] - st.rectangle.min[1])
        where = "swarm.start.rectangle"
    else:
        return problems
    cols, rows = lattice_shape(span[0], span[1], s)
    if cols * rows > MAX_START_LATTICE:
        problems.append(
            f"{where}: the start region holds {cols * rows:.3g} lattice points at spacing {s:.3g} "
            f"(at most {MAX_START_LATTICE:,}); make it smaller"
        )
    return problems
