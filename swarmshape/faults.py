"""Failure injection (the ``faults:`` block of a scenario).

* ``actuator``: the agent stops moving but still reports its position;
* ``sensor``: the agent's range sensors read nothing;
* ``leader``: the current leader(s) of the plan suffer an actuator failure.

Which agents fail is drawn from the fault generator (a child of the run seed),
so the same seed always fails the same agents. Detection is the strategies'
business; the injector only records ``fault_injected`` events.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .events import FaultInjected

__all__ = ["FaultInjector"]


@dataclass
class FaultInjector:
    """Applies scheduled faults to the actuator and sensor health masks.

    Parameters
    ----------
    faults
        The scenario's validated fault list.
    n
        Number of agents.
    rng
        Generator used to choose the agents of ``count``/``fraction`` faults.
    """

    faults: list
    n: int
    rng: np.random.Generator
    actuator_ok: np.ndarray = field(init=False)
    sensor_ok: np.ndarray = field(init=False)
    _pending: list = field(init=False)

    def __post_init__(self):
        self.actuator_ok = np.ones(self.n, dtype=bool)
        self.sensor_ok = np.ones(self.n, dtype=bool)
        self._pending = sorted(self.faults, key=lambda f: f.at)

    def _choose(self, fault, pool: np.ndarray) -> np.ndarray:
        if fault.agents is not None:
            return np.asarray(sorted(set(fault.agents)), dtype=np.int64)
        k = fault.count if fault.count is not None else max(1, int(round(fault.fraction * self.n)))
        k = min(k, len(pool))
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        return np.sort(self.rng.choice(pool, size=k, replace=False))

    def apply(self, t: float, leaders: np.ndarray | None = None) -> list[FaultInjected]:
        """Apply every fault due by time ``t``; returns its :class:`~swarmshape.events.FaultInjected` events."""
        events = []
        while self._pending and self._pending[0].at <= t + 1e-9:
            f = self._pending.pop(0)
            if f.kind == "leader":
                ids = np.asarray([] if leaders is None else leaders, dtype=np.int64)
                ids = ids[(ids >= 0) & (ids < self.n)]
                ids = ids[self.actuator_ok[ids]]
                self.actuator_ok[ids] = False
            elif f.kind == "actuator":
                ids = self._choose(f, np.flatnonzero(self.actuator_ok))
                self.actuator_ok[ids] = False
            else:
                ids = self._choose(f, np.flatnonzero(self.sensor_ok))
                self.sensor_ok[ids] = False
            events.append(FaultInjected(fault=f.kind, agents=ids.tolist(), t=round(float(t), 9)))
        return events
