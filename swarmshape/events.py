"""Typed events: what a strategy or the plant reports happened, with documented fields.

A strategy puts events in :attr:`Plan.events <swarmshape.control.base.Plan>`;
the plant reports injected faults. The runtime stamps each with the time it
was seen and writes them to ``events.jsonl`` (:meth:`Event.to_dict`). An
event class with a ``counter`` is counted under that key of
``summary.json`` — the runtime counts by class, never by strategy name, so a
user's strategy gets its own counters by declaring its own event classes.

Fields given as ``optional`` are left out of the serialised form while they
are ``None``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

__all__ = [
    "Event",
    "FaultInjected",
    "FailureDetected",
    "LinkLost",
    "Readmitted",
    "Split",
    "Merge",
    "FormationSwitched",
    "LeaderElected",
    "Reassigned",
    "PackingShort",
    "event_counters",
    "count_events",
]


@dataclass(frozen=True)
class Event:
    """Base class: ``kind`` names the event in ``events.jsonl``; ``t`` is set by the runtime [s]."""

    kind: ClassVar[str] = "event"
    #: the ``summary.json`` key counting events of this class, or None
    counter: ClassVar[str | None] = None
    #: fields left out of :meth:`to_dict` while they are None
    optional: ClassVar[tuple[str, ...]] = ()
    t: float | None = field(default=None, kw_only=True)

    def stamped(self, t: float) -> Event:
        """This event with ``t`` set (unless it already has one), rounded to 1 ns."""
        return self if self.t is not None else dataclasses.replace(self, t=round(float(t), 9))

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": ..., fields in declaration order..., "t": ...}`` for ``events.jsonl``."""
        out: dict[str, Any] = {"kind": self.kind}
        for f in dataclasses.fields(self):
            if f.name == "t":
                continue
            value = getattr(self, f.name)
            if value is None and f.name in self.optional:
                continue
            out[f.name] = value
        if self.t is not None:
            out["t"] = self.t
        return out


@dataclass(frozen=True)
class FaultInjected(Event):
    """The plant injected a fault (``actuator``, ``sensor`` or ``leader``) into ``agents``."""

    kind: ClassVar[str] = "fault_injected"
    fault: str = ""
    agents: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class FailureDetected(Event):
    """The controller declared ``agents`` failed (Eq. 4.46); the runtime drops them from ``Observation.alive``.

    ``area`` is the region's new area (Eq. 4.47), ``working`` the members
    left, ``group`` the sub-swarm (Chapter 6) or None.
    """

    kind: ClassVar[str] = "failure_detected"
    optional: ClassVar[tuple[str, ...]] = ("group",)
    agents: list[int] = field(default_factory=list)
    area: float = 0.0
    working: int = 0
    group: int | None = None


@dataclass(frozen=True)
class LinkLost(Event):
    """The plant heard nothing from ``agents`` (robots) for ``timeout`` s; they leave ``Observation.alive``.

    A robot fleet's failure detector (a simulated plant never raises it):
    the runtime treats it as a :class:`FailureDetected` and tells the
    strategy (:meth:`~swarmshape.control.base.Strategy.notice_failures`).
    """

    kind: ClassVar[str] = "failure_detected"
    counter: ClassVar[str | None] = "links_lost"
    agents: list[int] = field(default_factory=list)
    timeout: float = 0.0
    source: str = "link"


@dataclass(frozen=True)
class Readmitted(Event):
    """Robots ``agents`` declared failed were heard again and rejoin ``Observation.alive``."""

    kind: ClassVar[str] = "readmitted"
    counter: ClassVar[str | None] = "readmissions"
    agents: list[int] = field(default_factory=list)


@dataclass(frozen=True)
class Split(Event):
    """Group ``group`` split ``into`` children with ``sizes``, ``areas`` (Eq. 6.8), ``widths``, ``leaders``, ``targets``.

    ``targets`` holds each child's goal when it split; ``serves`` the indices
    of the scenario's targets each child serves (one for a child bound for
    one target). ``widths`` are the tracks' openings; empty for a split
    where the routes to the targets part (no track measured).
    """

    kind: ClassVar[str] = "split"
    counter: ClassVar[str | None] = "splits"
    group: int = -1
    into: list[int] = field(default_factory=list)
    sizes: list[int] = field(default_factory=list)
    areas: list[float] = field(default_factory=list)
    parent_size: int = 0
    parent_area: float = 0.0
    widths: list[float] = field(default_factory=list)
    leaders: list[int] = field(default_factory=list)
    targets: list[list[float]] = field(default_factory=list)
    serves: list[list[int]] = field(default_factory=list)


@dataclass(frozen=True)
class Merge(Event):
    """``groups`` merged ``into`` one ellipse of ``area``, axes ``a``, ``b`` (Eqs. 6.15-6.18); ``theorem``: Theorem 1 holds."""

    kind: ClassVar[str] = "merge"
    counter: ClassVar[str | None] = "merges"
    groups: list[int] = field(default_factory=list)
    into: int = -1
    sizes: list[int] = field(default_factory=list)
    areas: list[float] = field(default_factory=list)
    area: float = 0.0
    a: float = 0.0
    b: float = 0.0
    minors: list[float] = field(default_factory=list)
    leader: int = -1
    theorem: bool = True


@dataclass(frozen=True)
class FormationSwitched(Event):
    """The formation changed to ``formation`` because it ``does not fit`` the region, or was ``restored``.

    For a switch by shape matching (Algorithm 1): the mismatch ``zeta``, the
    ``candidates`` and ``spanning_trees`` scored, and the region's axes ``a``, ``b``.
    """

    kind: ClassVar[str] = "formation_switched"
    counter: ClassVar[str | None] = "formation_switches"
    optional: ClassVar[tuple[str, ...]] = ("zeta", "candidates", "spanning_trees", "a", "b", "group")
    formation: str = ""
    reason: str = ""
    zeta: float | None = None
    candidates: int | None = None
    spanning_trees: int | None = None
    a: float | None = None
    b: float | None = None
    group: int | None = None


@dataclass(frozen=True)
class LeaderElected(Event):
    """Group ``group`` elected ``leader`` (Eq. 6.14) in place of ``previous`` (None: it had none)."""

    kind: ClassVar[str] = "leader_elected"
    group: int = -1
    leader: int = -1
    previous: int | None = None


@dataclass(frozen=True)
class Reassigned(Event):
    """``agents`` far outside their region joined group ``group``."""

    kind: ClassVar[str] = "reassigned"
    agents: list[int] = field(default_factory=list)
    group: int = -1


@dataclass(frozen=True)
class PackingShort(Event):
    """The polygon packing found only ``circles`` circles for ``agents`` agents (Chapter 5)."""

    kind: ClassVar[str] = "packing_short"
    circles: int = 0
    agents: int = 0


def event_counters() -> dict[str, int]:
    """Every counter key of the event classes defined so far, at zero."""
    keys: dict[str, int] = {}
    queue = [Event]
    for cls in queue:  # breadth first, in definition order
        if cls.counter is not None:
            keys.setdefault(cls.counter, 0)
        queue.extend(cls.__subclasses__())
    return keys


def count_events(events: list[Event]) -> dict[str, int]:
    """``{counter: n}`` over ``events``, every known counter present (zero when none)."""
    counts = event_counters()
    for ev in events:
        if ev.counter is not None:
            counts[ev.counter] = counts.get(ev.counter, 0) + 1
    return counts
