"""``check_strategy``: hold a strategy to the strategy contract (like scikit-learn's ``check_estimator``).

Run it on your own strategy before you register it, or on every registered
one (the test suite does)::

    from swarmshape.checks import check_strategy
    check_strategy("ellipse")          # a registered name
    check_strategy(MyStrategy(k=2))    # an instance

Each rule has a name; a strategy that breaks rules raises
:class:`StrategyCheckError` listing every broken rule as ``rule: what
happened``. The rules:

``params_round_trip``
    ``type(s)(**s.get_params())`` has the same parameters; ``validate()``
    passes for the defaults.
``unknown_params_rejected``
    an unknown keyword is refused by name (registry or
    :func:`~swarmshape.registry.check_keyword_params`).
``command_kind``
    ``command_kind`` is ``velocity``, ``acceleration`` or ``wheels``.
``deterministic``
    two resets with the same seed give identical runs (summary, frames).
``observation_untouched``
    ``plan`` and ``act`` leave every Observation array as it was.
``command_shape``
    ``act`` returns a finite ``(N, 2)`` float array.
``single_agent``, ``all_failed``, ``no_readings``, ``every_ray_hits``
    plan and act work (finite commands) with one agent, with every agent
    believed failed, with no range reading, with every ray reading an
    obstacle at ``range_min``.
``act_from_plan``
    a fresh instance, reset with the same context and never having planned,
    computes a valid command from an Observation and a Plan made by another.
``events_typed``
    every event in ``Plan.events`` is a :class:`~swarmshape.events.Event`.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

from .control import Observation, Plan, Strategy, strategies
from .errors import SwarmshapeError
from .events import Event
from .registry import check_keyword_params

__all__ = ["check_strategy", "StrategyCheckError", "RULES", "check_scenario"]

COMMAND_KINDS = ("velocity", "acceleration", "wheels")
#: Steps of the short missions the checks run (a few replans at the default clocks).
CHECK_STEPS = 30


class StrategyCheckError(SwarmshapeError):
    """A strategy broke the contract; ``failures`` maps each broken rule to what happened."""

    def __init__(self, name: str, failures: dict[str, str]):
        self.failures = dict(failures)
        lines = [f"{rule}: {why}" for rule, why in failures.items()]
        super().__init__(f"strategy {name!r} breaks the contract:\n  " + "\n  ".join(lines))


def check_scenario(count: int = 5):
    """The small scenario the checks run: a 20 m arena, one block, ``count`` agents."""
    from .config import parse_scenario

    return parse_scenario({
        "name": "check",
        "arena": {"width": 20, "height": 20},
        "obstacles": [{"rectangle": {"min": [9, 8], "max": [11, 12]}}],
        "targets": [[17, 17]],
        "goal_tolerance": 2.0,
        "swarm": {"count": count, "start": {"disc": {"center": [4, 4], "radius": 2}},
                  "body_radius": 0.2, "repulsion_radius": 0.5},
        "sensors": {"count": 8, "range_max": 4.0},
        "run": {"dt": 0.05, "replan_period": 0.25, "max_time": CHECK_STEPS * 0.05},
    })


def _fresh(strategy: Strategy) -> Strategy:
    return type(strategy)(**copy.deepcopy(strategy.get_params()))


def _mission(strategy: Strategy, count: int = 5):
    from .runtime import Mission

    return Mission.from_scenario(check_scenario(count), strategy, max_frames=CHECK_STEPS)


def _command_problem(cmd, n: int) -> str | None:
    arr = np.asarray(cmd)
    if arr.shape != (n, 2):
        return f"act returned shape {arr.shape}, expected ({n}, 2)"
    if not np.issubdtype(arr.dtype, np.floating):
        return f"act returned dtype {arr.dtype}, expected a float array"
    if not np.all(np.isfinite(arr)):
        return f"act returned {int(np.sum(~np.isfinite(arr)))} non-finite values"
    return None


def _rule_params(strategy: Strategy, name: str | None) -> str | None:
    params = strategy.get_params()
    again = _fresh(strategy).get_params()
    if repr(again) != repr(params):
        return f"type(s)(**s.get_params()) gives {again!r}, not {params!r}"
    problems = strategy.validate()
    if problems:
        return f"validate() refuses the parameters: {problems[0]}"
    return None


def _rule_unknown(strategy: Strategy, name: str | None) -> str | None:
    bogus = {"no_such_parameter_xyz": 1}
    if name is not None and name in strategies:
        try:
            strategies.make(name, bogus)
        except SwarmshapeError as err:
            return None if "no_such_parameter_xyz" in str(err) else f"the refusal does not name the parameter: {err}"
        return "strategies.make accepted an unknown parameter"
    problems = check_keyword_params(type(strategy), bogus, "params")
    return None if problems and "no_such_parameter_xyz" in problems[0] else "an unknown parameter is not refused"


def _rule_command_kind(strategy: Strategy, name: str | None) -> str | None:
    kind = getattr(strategy, "command_kind", None)
    return None if kind in COMMAND_KINDS else f"command_kind is {kind!r}, not one of {', '.join(COMMAND_KINDS)}"


def _run_digest(strategy: Strategy) -> tuple:
    m = _mission(strategy)
    m.reset(3)
    while not m.done:
        m.step()
    res = m.result()
    timing = {"wall_time", *strategy.timing_keys}
    summary = {k: v for k, v in res.summary.items() if k not in timing}
    return summary, {k: np.asarray(v).tobytes() for k, v in res.frames.items()}, [repr(e) for e in res.events]


def _rule_deterministic(strategy: Strategy, name: str | None) -> str | None:
    a = _run_digest(strategy)
    b = _run_digest(strategy)
    if a[0] != b[0]:
        diff = [k for k in a[0] if a[0][k] != b[0].get(k)]
        return f"two runs with seed 3 differ in {', '.join(diff[:5])}"
    if a[1] != b[1] or a[2] != b[2]:
        return "two runs with seed 3 give different frames or events"
    return None


def _observations(strategy: Strategy, count: int = 5) -> tuple[object, list[Observation]]:
    """A mission's first few Observations (the strategy plans and acts on each)."""
    m = _mission(strategy, count)
    obs = [m.reset(0)]
    for _ in range(CHECK_STEPS // 3):
        m.step()
        obs.append(m.observation)
    return m, obs


def _frozen_copy(obs: Observation) -> dict[str, np.ndarray]:
    return {k: np.array(getattr(obs, k), copy=True) for k in
            ("positions", "velocities", "headings", "alive", "ranges", "hit_points", "targets")}


def _rule_untouched(strategy: Strategy, name: str | None) -> str | None:
    m, _ = _observations(strategy)
    obs = m.observation
    before = _frozen_copy(obs)
    plan = strategy.plan(obs)
    strategy.act(obs, plan)
    for k, v in before.items():
        if not np.array_equal(v, getattr(obs, k), equal_nan=v.dtype.kind == "f"):
            return f"Observation.{k} was changed by plan or act"
    return None


def _plan_and_act(strategy: Strategy, obs: Observation) -> str | None:
    plan = strategy.plan(obs)
    if not isinstance(plan, Plan):
        return f"plan returned {type(plan).__name__}, not a Plan"
    return _command_problem(strategy.act(obs, plan), obs.n)


def _rule_command_shape(strategy: Strategy, name: str | None) -> str | None:
    _, obs = _observations(strategy)
    return _plan_and_act(strategy, obs[-1])


def _variant(strategy: Strategy, count: int, edit: Callable[[Observation], Observation]) -> str | None:
    _, obs = _observations(strategy, count)
    return _plan_and_act(strategy, edit(obs[-1]))


def _with(obs: Observation, **changes) -> Observation:
    from dataclasses import replace

    return replace(obs, **changes)


def _rule_single(strategy: Strategy, name: str | None) -> str | None:
    return _variant(strategy, 1, lambda o: o)


def _rule_all_failed(strategy: Strategy, name: str | None) -> str | None:
    return _variant(strategy, 5, lambda o: _with(o, alive=np.zeros(o.n, dtype=bool)))


def _rule_no_readings(strategy: Strategy, name: str | None) -> str | None:
    return _variant(strategy, 5, lambda o: _with(o, ranges=np.full_like(o.ranges, np.inf),
                                                  hit_points=np.full_like(o.hit_points, np.nan)))


def _every_ray_hits(o: Observation) -> Observation:
    r = np.full_like(o.ranges, 0.5)
    ang = o.ray_angles if o.ray_angles is not None else np.zeros_like(r)
    hits = o.positions[:, None, :] + r[..., None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    return _with(o, ranges=r, hit_points=hits)


def _rule_every_ray(strategy: Strategy, name: str | None) -> str | None:
    return _variant(strategy, 5, _every_ray_hits)


def _rule_act_from_plan(strategy: Strategy, name: str | None) -> str | None:
    m, obs = _observations(strategy)
    plan = m.plan
    other = _fresh(strategy)
    other.reset(m.context, np.random.default_rng(0))
    problem = _command_problem(other.act(obs[-1], plan), obs[-1].n)
    return None if problem is None else f"a fresh instance given the Plan: {problem}"


def _rule_events(strategy: Strategy, name: str | None) -> str | None:
    _, obs = _observations(strategy)
    for o in obs[-3:]:
        for ev in strategy.plan(o).events:
            if not isinstance(ev, Event):
                return f"Plan.events holds a {type(ev).__name__}, not a swarmshape.events.Event"
    return None


#: rule name -> check(strategy, registry name or None) -> problem or None
RULES: dict[str, Callable[[Strategy, str | None], str | None]] = {
    "params_round_trip": _rule_params,
    "unknown_params_rejected": _rule_unknown,
    "command_kind": _rule_command_kind,
    "deterministic": _rule_deterministic,
    "observation_untouched": _rule_untouched,
    "command_shape": _rule_command_shape,
    "single_agent": _rule_single,
    "all_failed": _rule_all_failed,
    "no_readings": _rule_no_readings,
    "every_ray_hits": _rule_every_ray,
    "act_from_plan": _rule_act_from_plan,
    "events_typed": _rule_events,
}


def check_strategy(strategy_or_name: Strategy | str, rules: list[str] | None = None) -> None:
    """Check a strategy (instance or registered name) against every rule (or ``rules``).

    Raises
    ------
    StrategyCheckError
        Naming every broken rule and what happened.
    """
    if isinstance(strategy_or_name, str):
        name = strategy_or_name
        strategy = strategies.make(name)
    else:
        strategy = strategy_or_name
        name = getattr(strategy, "name", None)
        name = name if isinstance(name, str) and name in strategies and strategies.get(name) is type(strategy) else None
    failures: dict[str, str] = {}
    for rule in rules or list(RULES):
        check = RULES[rule]
        try:
            problem = check(_fresh(strategy), name)
        except (ArithmeticError, LookupError, TypeError, ValueError, AttributeError, SwarmshapeError) as exc:
            problem = f"raised {type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        if problem:
            failures[rule] = problem
    if failures:
        raise StrategyCheckError(getattr(strategy, "name", type(strategy).__name__), failures)
