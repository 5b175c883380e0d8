"""A target tour: one swarm visits every target in turn (``mission.targets: all``).

A mission under ``targets: all`` succeeds only once a sub-swarm has been at
every target (:func:`swarmshape.metrics.targets_reached_now`). A strategy that
keeps one swarm (``ellipse``, ``polygon``, ``apf``) meets it by visiting the
targets one after another: it heads for one target until its own swarm is
there by the same rule, then for the nearest target not yet visited, and
stays at the last one (docs/interpretation.md, "A swarm that cannot split
tours the targets").

:func:`next_stop` is the rule over arrays; :class:`TargetTour` keeps which
targets were visited and the one it is heading for.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..metrics import targets_reached_now

__all__ = ["TargetTour", "next_stop", "target_costs", "tour_needed"]


def tour_needed(targets_rule: str, n_targets: int) -> bool:
    """Whether a swarm that keeps together must tour: ``targets: all`` with two targets or more."""
    return targets_rule == "all" and n_targets >= 2


def target_costs(route, point: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """``(K,)`` cost of reaching each target from ``point`` [m]: along ``route`` (a
    :class:`~swarmshape.nav.Route`, its map as it stands), or the straight distance when ``route`` is None."""
    p = np.asarray(point, dtype=float).reshape(2)
    t = np.asarray(targets, dtype=float).reshape(-1, 2)
    if route is None:
        return np.linalg.norm(t - p, axis=1)
    return route.costs(p, t)


def next_stop(costs: np.ndarray, visited: np.ndarray) -> int:
    """Index of the target to head for next: the cheapest not yet visited (all visited: the cheapest).

    Parameters
    ----------
    costs
        ``(K,)`` cost of reaching each target from the swarm [m]: route
        cost, or straight distance without a route; ``inf`` where unreachable.
    visited
        ``(K,)`` bool: targets the swarm has been at.
    """
    c = np.asarray(costs, dtype=float)
    left = ~np.asarray(visited, dtype=bool)
    if not left.any():
        return int(np.argmin(c))
    return int(np.flatnonzero(left)[np.argmin(c[left])])


class TargetTour:
    """Which targets one swarm has visited and which it heads for now.

    Parameters
    ----------
    targets
        ``(K, 2)`` the mission's targets [m].
    tolerance
        The mission's goal tolerance [m].
    """

    def __init__(self, targets: np.ndarray, tolerance: float):
        self.targets = np.asarray(targets, dtype=float).reshape(-1, 2)
        self.tolerance = float(tolerance)
        self.visited_ = np.zeros(len(self.targets), dtype=bool)
        self.stop_: int | None = None

    def update(self, positions: np.ndarray, alive: np.ndarray, costs: Callable[[], np.ndarray]) -> np.ndarray:
        """``(1, 2)``: the target to head for after this observation.

        ``positions`` and ``alive`` are the swarm's agents as the controller
        sees them; ``costs()`` gives each target's cost from the swarm
        (called only when a new stop is chosen). The stop is kept until the
        swarm has visited it, so two targets of about the same cost never
        make it turn back and forth.
        """
        working = np.asarray(positions, dtype=float)[np.asarray(alive, dtype=bool)]
        if len(working):
            self.visited_ |= targets_reached_now(working, self.targets, self.tolerance)
        if self.stop_ is None or (self.visited_[self.stop_] and not self.visited_.all()):
            self.stop_ = next_stop(costs(), self.visited_)
        return self.targets[self.stop_][None]

    @property
    def visited(self) -> np.ndarray:
        """``(K,)`` bool: targets the swarm has been at."""
        return self.visited_

    @property
    def stop(self) -> int | None:
        """Index of the target headed for (None before the first update)."""
        return self.stop_
