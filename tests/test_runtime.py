"""The steppable runtime, the strategy contract and check_strategy."""

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, parse_scenario
from swarmshape.checks import RULES, StrategyCheckError, check_scenario, check_strategy
from swarmshape.control import Plan, Strategy, VirtualRegion, strategies
from swarmshape.events import Event, FailureDetected, Split, count_events
from swarmshape.runtime import Mission, MissionContext, Monitor, SimulatedPlant


@pytest.mark.parametrize("name", strategies.names())
def test_every_registered_strategy_passes_check_strategy(name):
    check_strategy(name)


class _Minimal(Strategy):
    """A user-written strategy: every agent flies straight at the first target."""

    name = "minimal"

    def __init__(self, *, speed: float = 0.5):
        self.speed = speed

    def reset(self, context, rng):
        self.vmax_ = context.max_speed

    def plan(self, obs):
        n = obs.n
        region = VirtualRegion.circle(obs.targets[0], 1.0)
        return Plan([region], np.zeros(n, dtype=np.int64), np.repeat(obs.targets[:1], n, axis=0), np.array([-1]))

    def act(self, obs, plan):
        d = plan.goals - obs.positions
        norm = np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
        return self.speed * self.vmax_ * d / norm


def test_a_minimal_user_strategy_passes():
    check_strategy(_Minimal(speed=0.3))


class _MutatesObservation(_Minimal):
    def act(self, obs, plan):
        obs.positions[0] += 1.0  # writes into the Observation
        return super().act(obs, plan)


class _IntegerCommands(_Minimal):
    def act(self, obs, plan):
        return np.zeros((obs.n, 2), dtype=np.int64)


class _DictEvents(_Minimal):
    def plan(self, obs):
        p = super().plan(obs)
        p.events.append({"kind": "split"})
        return p


class _GlobalRandom(_Minimal):
    def act(self, obs, plan):
        return super().act(obs, plan) * np.random.default_rng().uniform(0.5, 1.0)  # unseeded, not the run's


class _ReadsPlannerState(_Minimal):
    def plan(self, obs):
        self.heading_ = np.ones((obs.n, 2))
        return super().plan(obs)

    def act(self, obs, plan):
        return self.heading_ * 0.1  # set by plan, not carried in the Plan


class _BadKind(_Minimal):
    command_kind = "thrust"


@pytest.mark.parametrize("broken, rule", [
    (_MutatesObservation, "observation_untouched"),
    (_IntegerCommands, "command_shape"),
    (_DictEvents, "events_typed"),
    (_GlobalRandom, "deterministic"),
    (_ReadsPlannerState, "act_from_plan"),
    (_BadKind, "command_kind"),
])
def test_a_broken_strategy_fails_by_the_rule_it_breaks(broken, rule):
    with pytest.raises(StrategyCheckError) as info:
        check_strategy(broken())
    assert rule in info.value.failures, info.value.failures
    assert f"{rule}:" in str(info.value)


def test_rules_are_named_and_selectable():
    assert {"params_round_trip", "deterministic", "act_from_plan", "events_typed"} <= set(RULES)
    check_strategy(_IntegerCommands(), rules=["params_round_trip", "events_typed"])


def test_stepping_a_mission_gives_the_simulations_result():
    sc = check_scenario(6)
    a = Simulation(sc, "ellipse", seed=4).run()
    mission = Mission.from_scenario(sc, strategies.make("ellipse"))
    obs = mission.reset(4)
    assert obs.positions.shape == (6, 2) and obs.t == 0.0
    infos = []
    while not mission.done:
        infos.append(mission.step())
    b = mission.result()
    strip = lambda s: {k: v for k, v in s.items() if k != "wall_time"}  # noqa: E731
    assert strip(a.summary) == strip(b.summary)
    assert np.array_equal(a.frames["positions"], b.frames["positions"])
    assert [i.step for i in infos] == list(range(len(infos)))
    period = round(sc.run.replan_period / sc.run.dt)
    assert [i.step for i in infos if i.replanned] == list(range(0, len(infos), period))
    with pytest.raises(RuntimeError, match="done"):
        mission.step()


def test_an_obstacle_moved_between_steps_is_sensed():
    data = check_scenario(3).model_dump(mode="python", exclude_none=True)
    data["obstacles"].append({"moving": {"circle": {"center": [16, 3], "radius": 0.8}, "velocity": [0.0, 0.0]}})
    sc = parse_scenario(data)
    mission = Mission.from_scenario(sc, strategies.make("ellipse"))
    mission.reset(0)
    mission.step()
    before = np.isfinite(mission.observation.ranges).sum()
    mission.step()
    centre = mission.observation.positions.mean(axis=0)
    mission.plant.world.move_obstacle(0, centre + [1.5, 0.0])
    after = np.isfinite(mission.observation.ranges).sum()
    assert after > before
    with pytest.raises(IndexError):
        mission.plant.world.move_obstacle(1, centre)


class _Clocked(SimulatedPlant):
    """A plant whose clock runs 1.6 times as fast as its steps (a wall clock would not tick evenly)."""

    @property
    def t(self):
        return 1.6 * self.steps * self.dt


def test_the_controller_clock_follows_the_plants_time():
    sc = check_scenario(3)
    st = strategies.make("ellipse")
    plant = _Clocked(sc)
    mission = Mission(st, plant, MissionContext.from_scenario(sc, st.command_kind), max_time=1.0,
                      n_obstacles=plant.world.n_obstacles)
    mission.reset(0)
    replans = [mission.step().replanned for _ in range(20)]
    # replan period 0.25 s: every 0.25 / (1.6 * 0.05) = 3.125 steps of plant time
    assert [k for k, r in enumerate(replans) if r] == [0, 4, 7, 10, 13, 16, 19]


class _Counter(Monitor):
    def reset(self, context):
        self.steps_ = 0

    def update(self, truth, plan, reading):
        self.steps_ += 1

    def summary(self):
        return {"counted_steps": self.steps_}


def test_extra_monitors_see_every_step_and_join_the_summary():
    sc = check_scenario(3)
    mission = Mission.from_scenario(sc, strategies.make("apf"), monitors=[_Counter()])
    mission.reset(0)
    while not mission.done:
        mission.step()
    s = mission.result().summary
    assert s["counted_steps"] == s["steps"]


def test_events_are_typed_and_counted_by_class():
    ev = FailureDetected(agents=[3], area=1.5, working=9).stamped(2.0)
    assert ev.to_dict() == {"kind": "failure_detected", "agents": [3], "area": 1.5, "working": 9, "t": 2.0}
    assert isinstance(ev, Event) and ev.stamped(5.0).t == 2.0
    counts = count_events([Split(group=0), Split(group=1), ev])
    assert counts["splits"] == 2 and counts["merges"] == 0 and counts["formation_switches"] == 0


def test_failures_detected_leave_the_observation():
    sc = load_scenario("ch4-six", ["faults=[{at: 2.0, kind: actuator, agents: [1]}]", "run.max_time=12"])
    mission = Mission.from_scenario(sc, strategies.make("ellipse"))
    mission.reset(0)
    seen = []
    while not mission.done:
        seen += [e for e in mission.step().events if isinstance(e, FailureDetected)]
    assert seen and seen[0].agents == [1]
    assert not mission.observation.alive[1] and mission.observation.alive.sum() == 5


def test_context_from_scenario():
    sc = parse_scenario(check_scenario(4).model_dump(mode="python"))
    c = MissionContext.from_scenario(sc, "acceleration")
    assert c.count == 4 and c.bounds == (0.0, 0.0, 20.0, 20.0) and c.command_kind == "acceleration"
    assert c.targets.shape == (1, 2) and c.sensor_count == 8 and c.range_max == 4.0


def test_the_touching_test_stays_inside_the_safety_filters_obstacle_distance():
    """An agent's own motion never comes within OBSTACLE_BODIES of what it senses, so a reading
    within TOUCHING_BODIES means an obstacle drove into it (Eq. 4.46's blocked-not-broken rule)."""
    from swarmshape.control.safety import OBSTACLE_BODIES, TOUCHING_BODIES, SafetyFilter

    assert TOUCHING_BODIES < OBSTACLE_BODIES
    f = SafetyFilter(body_radius=0.2, max_speed=1.0, dt=0.05)
    assert f.obstacle_distance == OBSTACLE_BODIES * 0.2 > TOUCHING_BODIES * 0.2
