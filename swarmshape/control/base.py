"""The controller interface: Observation → Plan (global) → commands (local).

Controllers never see the simulator: they get an :class:`Observation`, which
the simulator or the real-robot bridge fills in the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from ..events import Event
from ..limits import MAX_INT, is_finite_number, short_repr
from ..registry import Parameters

__all__ = ["Observation", "Plan", "VirtualRegion", "Strategy"]


@dataclass(frozen=True)
class Observation:
    """What the controllers know at time ``t`` (agent axis first)."""

    t: float
    positions: np.ndarray  # (N, 2)
    velocities: np.ndarray  # (N, 2)
    headings: np.ndarray  # (N,)
    alive: np.ndarray  # (N,) bool: what the controller believes
    ranges: np.ndarray  # (N, m), inf where nothing was hit
    hit_points: np.ndarray  # (N, m, 2), nan where nothing was hit
    targets: np.ndarray  # (K, 2)
    ray_angles: np.ndarray | None = None  # (N, m) world-frame ray angles, radians
    #: readings the planners may pool, computed once for several planners
    #: (:func:`swarmshape.control.pooling.usable_readings`); None: each computes its own
    usable: Any = None

    @property
    def n(self) -> int:
        return len(self.positions)


@dataclass(frozen=True)
class VirtualRegion:
    """A virtual region: circle (``a == b``), ellipse, or polygon.

    ``a`` and ``b`` are semi-axes (major along ``theta``); a polygon region
    carries its ``vertices`` ``(V, 2)`` and its equivalent axes.
    """

    center: np.ndarray
    a: float
    b: float
    theta: float = 0.0
    kind: str = "ellipse"
    vertices: np.ndarray | None = None

    @property
    def area(self) -> float:
        """Region area (``pi a b`` for an ellipse; shoelace for a polygon)."""
        if self.vertices is not None and len(self.vertices) >= 3:
            x, y = self.vertices[:, 0], self.vertices[:, 1]
            return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
        return float(np.pi * self.a * self.b)

    def boundary(self, k: int = 100) -> np.ndarray:
        """``(k, 2)`` points on the region boundary."""
        if self.vertices is not None:
            return np.asarray(self.vertices)
        s = np.linspace(0, 2 * np.pi, k, endpoint=False)
        c, si = np.cos(self.theta), np.sin(self.theta)
        x, y = self.a * np.cos(s), self.b * np.sin(s)
        return self.center + np.stack([c * x - si * y, si * x + c * y], axis=1)

    @classmethod
    def circle(cls, center, radius: float) -> VirtualRegion:
        return cls(np.asarray(center, float), float(radius), float(radius), 0.0, "circle")


@dataclass
class Plan:
    """Output of a global controller (one per replan period)."""

    regions: list[VirtualRegion]
    group: np.ndarray  # (N,) index into regions, -1 for none
    goals: np.ndarray  # (N, 2) point each agent is driven to
    leaders: np.ndarray  # (len(regions),) agent ids, -1 if none
    formation: Any = None
    events: list[Event] = field(default_factory=list)  # typed (:mod:`swarmshape.events`)
    info: dict[str, float] = field(default_factory=dict)
    #: (N,) bool or None: agents the local controller treats apart — walked out
    #: of a pocket (a detour heading) instead of driving toward their region, or
    #: (``apf``) cut off from the swarm by a known obstacle
    stuck: np.ndarray | None = None
    #: (2,) or None: the target the swarm as a whole heads for now, where the
    #: planner chooses it (a tour's stop, :mod:`swarmshape.control.tour`);
    #: None: the mission's first target
    aim: np.ndarray | None = None


class Strategy(Parameters):
    """Base class of navigation strategies (scikit-learn conventions).

    ``__init__`` only stores keyword parameters; :meth:`validate` returns
    ``name: reason`` problems; state derived in :meth:`reset` ends in ``_``.

    Class attributes
    ----------------
    name
        Registry name.
    command_kind
        What :meth:`act` returns: ``velocity``, ``acceleration`` or ``wheels``.
    structural_density
        Which structural density the run summary reports (``4.50``,
        ``5.13`` or ``6.25``, see :mod:`swarmshape.metrics`).
    timing_keys
        Keys of :meth:`report` measured on the wall clock (left out when
        runs are compared for reproducibility, like ``wall_time``).
    """

    name: ClassVar[str] = "base"
    command_kind: ClassVar[str] = "velocity"
    structural_density: ClassVar[str] = "6.25"
    #: keys of :meth:`report` that are wall-clock figures (not reproducible run to run)
    timing_keys: ClassVar[tuple[str, ...]] = ()

    def validate_for(self, context) -> list[str]:
        """Problems of the parameters with this mission (e.g. agent counts), ``name: reason``.

        ``context`` is a :class:`~swarmshape.runtime.MissionContext`.
        """
        return []

    def reset(self, context, rng: np.random.Generator) -> None:
        """Prepare for a mission: ``context`` is a :class:`~swarmshape.runtime.MissionContext`."""

    def keep_swarm_constants(self, context) -> None:
        """Derive the constants the region strategies share from a ``MissionContext``.

        ``n_`` agents, ``r_s_``, ``body_``, ``vmax_`` [m/s], ``dt_`` [s],
        ``range_`` (min, max) [m] and ``targets_`` ``(K, 2)``.
        """
        self.n_ = context.count
        self.r_s_ = float(context.repulsion_radius)
        self.body_ = float(context.body_radius)
        self.vmax_ = float(context.max_speed)
        self.dt_ = float(context.dt)
        self.range_ = (float(context.range_min), float(context.range_max))
        self.targets_ = np.asarray(context.targets, dtype=float)

    def report(self) -> dict[str, Any]:
        """Strategy-specific figures of the finished run, merged into ``summary.json`` (the route's, if any)."""
        nav = self.navigator()
        return nav.report() if nav is not None else {}

    def navigator(self):
        """The :class:`~swarmshape.nav.Route` this strategy owns and feeds (None: it heads straight at targets)."""
        return None

    def shared_map(self) -> dict[str, np.ndarray] | None:
        """The occupancy map the strategy built, for ``map.npz`` (:meth:`swarmshape.nav.Route.arrays`); None: none."""
        nav = self.navigator()
        return nav.arrays() if nav is not None else None

    def batch_problems(self) -> list[str]:
        """Why this strategy, with these parameters, cannot plan a batch of worlds (:mod:`swarmshape.batch`).

        Empty when it can: its ``act`` then serves every world's agents at
        once and :meth:`batch_plan` plans them. The default: it cannot.
        """
        return [f"strategy: {self.name!r} does not plan a batch of worlds (apf does, with tuner: none)"]

    def interaction_radius(self) -> float:
        """After :meth:`reset`: the farthest another agent can be and still change an agent's command [m].

        A batch keeps its worlds farther apart than this. Default: 0 (no agent reads another).
        """
        return 0.0

    def reset_batch(self, contexts: list, starts: np.ndarray) -> None:
        """After :meth:`reset` for a batch: each world's own context (its tile's bounds and targets on the
        plane) and its agents' rows ``starts[w]:starts[w + 1]``. Default: nothing."""

    def reset_batch_world(self, w: int) -> None:
        """World ``w`` of the batch starts again (forget what the strategy keeps of it). Default: nothing."""

    def batch_plan(self, obs: Observation, goals: np.ndarray, worlds: np.ndarray) -> Plan:  # pragma: no cover
        """The Plan of a batch: agent ``i`` of world ``worlds[i]`` heads for ``goals[i]``, its world's target.

        Each world's agents form their own swarm (a group of the Plan).
        """
        raise NotImplementedError

    def plan(self, obs: Observation) -> Plan:  # pragma: no cover - interface
        raise NotImplementedError

    def act(self, obs: Observation, plan: Plan) -> np.ndarray:  # pragma: no cover - interface
        """Commands ``(N, 2)`` of :attr:`command_kind` from ``obs`` and ``plan`` alone.

        ``act`` may keep the local controller's own per-agent memory (what each
        robot keeps on board, e.g. a detour heading or tuned gains), but never
        reads what :meth:`plan` computed outside the Plan.
        """
        raise NotImplementedError

    def notice_failures(self, agents: np.ndarray) -> None:
        """The plant declared ``agents`` failed (a robot silent past its timeout); default: nothing.

        The runtime has already dropped them from ``Observation.alive``; a
        strategy with a failure rule of its own (Eq. 4.47's area shrink)
        applies it here.
        """

    def notice_recoveries(self, agents: np.ndarray) -> None:
        """Agents the plant declared failed are back (re-admitted); default: nothing."""

    def observe_command(self, obs: Observation, command: np.ndarray) -> None:
        """The commands sent this step, for the planner's accounting (Eq. 4.46 compares motion with them).

        Called by the runtime after :meth:`act`; on robots the central
        computer calls it with the commands the robots report.
        """


def positive(params: dict[str, Any], names: tuple[str, ...], *, allow_zero: bool = False) -> list[str]:
    """``name: must be > 0`` problems for the given numeric parameters."""
    problems = []
    for name in names:
        v = params[name]
        if not is_finite_number(v):
            problems.append(f"{name}: must be a finite number, got {short_repr(v)}")
        elif (v < 0) if allow_zero else (v <= 0):
            problems.append(f"{name}: must be {'>= 0' if allow_zero else '> 0'}, got {short_repr(v)}")
    return problems


def booleans(params: dict[str, Any], names: tuple[str, ...]) -> list[str]:
    """``name: must be true or false`` problems for the given boolean parameters."""
    return [f"{name}: must be true or false, got {short_repr(params[name])}" for name in names
            if not isinstance(params[name], bool)]


def integers(params: dict[str, Any], bounds: dict[str, int]) -> list[str]:
    """``name: must be an integer >= lo`` problems for the given integer parameters."""
    problems = []
    for name, lo in bounds.items():
        v = params[name]
        if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= MAX_INT:
            problems.append(f"{name}: must be an integer >= {lo}, got {short_repr(v)}")
    return problems
