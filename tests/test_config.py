import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmshape.config import apply_overrides, load_scenario_file, parse_scenario
from swarmshape.errors import ScenarioError
from swarmshape.scenarios import builtin_names, list_scenarios, load_scenario

REQUIRED_BUILTINS = {
    "ch3-open-40", "ch4-six", "ch4-maze-80", "ch5-irregular-50", "ch6-three-targets-100",
    "ch6-split-rejoin-40", "ch6-dynamic-targets", "ch7-arena-350x175", "ch7-arena-390x170",
}


def problems_of(data):
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(data)
    return exc.value.problems


def test_builtins_present_and_described():
    assert REQUIRED_BUILTINS <= set(builtin_names())
    for name, desc in list_scenarios():
        assert desc, name


@pytest.mark.parametrize("name", sorted(REQUIRED_BUILTINS))
def test_builtin_loads(name):
    sc = load_scenario(name)
    assert sc.name == name
    assert sc.swarm.count >= 1


def test_defaults_and_units(tiny_scenario_dict):
    sc = parse_scenario(tiny_scenario_dict)
    assert sc.seed == 3 and sc.units == "m"
    assert sc.sensors.spacing == pytest.approx(2 * 3.141592653589793 / 8)
    d = copy.deepcopy(tiny_scenario_dict)
    d["units"] = "cm"
    d["swarm"].pop("body_radius")
    d["swarm"].pop("repulsion_radius")
    d["swarm"].pop("max_speed")
    d["sensors"] = {"count": 5, "spacing_deg": 45}
    sc = parse_scenario(d)
    assert sc.swarm.body_radius == pytest.approx(20.0)
    assert sc.sensors.range_max == pytest.approx(500.0)
    # a 5-ray fan is centred on the heading
    assert sc.sensors.offset == pytest.approx(-2 * 3.141592653589793 / 4)


def test_every_problem_reported_with_path(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["swarm"]["count"] = 0
    d["arena"]["width"] = -1
    d["arena"]["colour"] = "red"
    d["obstacles"].append({"circle": {"center": [1, 1], "radius": 1}, "rectangle": {"min": [0, 0], "max": [1, 1]}})
    d["sensors"]["dropout"] = 1.5
    probs = problems_of(d)
    text = "\n".join(probs)
    assert "swarm.count: must be >= 1, got 0" in probs
    assert "arena.width: must be > 0, got -1" in probs
    assert "arena.colour: unknown key" in probs
    assert "obstacles.2:" in text and "exactly one of" in text
    assert "sensors.dropout: must be < 1, got 1.5" in probs


def test_cross_field_checks(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["targets"] = [[50, 50]]
    d["faults"] = [{"at": 1, "kind": "actuator", "agents": [0, 9]}]
    probs = problems_of(d)
    assert any(p.startswith("targets.0:") and "outside" in p for p in probs)
    assert any(p.startswith("faults.0.agents:") for p in probs)


def test_moving_obstacle_rules(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["obstacles"] = [{"moving": {"circle": {"center": [5, 5], "radius": 1}, "waypoints": [[5, 5], [6, 6]]}}]
    assert any("speed" in p for p in problems_of(d))
    d["obstacles"] = [{"moving": {"circle": {"center": [5, 5], "radius": 1}, "velocity": [1, 0], "waypoints": [[1, 1], [2, 2]]}}]
    assert any("exactly one of velocity | waypoints" in p for p in problems_of(d))


def test_overrides(tiny_scenario_dict):
    d = apply_overrides(tiny_scenario_dict, ["swarm.count=7", "controller.params.k_a=3", "targets.0=[5, 5]", "run.max_time=9"])
    sc = parse_scenario(d)
    assert sc.swarm.count == 7 and sc.controller.params["k_a"] == 3
    assert sc.targets[0] == (5.0, 5.0) and sc.run.max_time == 9
    with pytest.raises(ScenarioError):
        apply_overrides(tiny_scenario_dict, ["nokey"])
    with pytest.raises(ScenarioError) as exc:
        parse_scenario(apply_overrides(tiny_scenario_dict, ["swarm.count=-2"]))
    assert exc.value.problems == ["swarm.count: must be >= 1, got -2"]


def test_yaml_syntax_error(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text("name: [unclosed\n")
    with pytest.raises(ScenarioError) as exc:
        load_scenario_file(p)
    assert len(exc.value.problems) == 1 and "YAML syntax error" in exc.value.problems[0]


def test_missing_file():
    with pytest.raises(ScenarioError):
        load_scenario("/nonexistent/x.yaml")


# values that commonly break validators
_junk = st.one_of(
    st.none(), st.booleans(), st.integers(-10, 10), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=5), st.lists(st.integers(-3, 3), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)

_PATHS = [
    ("name",), ("seed",), ("units",), ("arena",), ("arena", "width"), ("arena", "walls"), ("obstacles",),
    ("targets",), ("goal_tolerance",), ("swarm", "count"), ("swarm", "start"), ("swarm", "start", "disc"),
    ("swarm", "dynamics"), ("swarm", "body_radius"), ("sensors", "count"), ("sensors", "spacing_deg"),
    ("sensors", "range_min"), ("sensors", "dropout"), ("controller", "kind"), ("controller", "params"),
    ("faults",), ("run", "dt"), ("run", "max_time"), ("run", "replan_period"), ("extra_key",),
]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(mutations=st.lists(st.tuples(st.sampled_from(_PATHS), _junk), min_size=1, max_size=4))
def test_random_malformed_never_tracebacks(tiny_scenario_dict, mutations):
    d = copy.deepcopy(tiny_scenario_dict)
    for path, value in mutations:
        node = d
        for key in path[:-1]:
            if not isinstance(node.get(key), dict):
                node[key] = {}
            node = node[key]
        node[path[-1]] = value
    try:
        parse_scenario(d)
    except ScenarioError as err:
        assert err.problems
        for p in err.problems:
            assert ":" in p and "\n" not in p


@settings(max_examples=60, deadline=None)
@given(text=st.text(max_size=200))
def test_random_yaml_text_never_tracebacks(tmp_path_factory, text):
    p = tmp_path_factory.mktemp("y") / "s.yaml"
    p.write_text(text, encoding="utf-8")
    try:
        load_scenario_file(p)
    except ScenarioError as err:
        assert err.problems


def test_roundtrip_dump(tiny_scenario_dict):
    sc = parse_scenario(tiny_scenario_dict)
    again = parse_scenario(yaml.safe_load(yaml.safe_dump(sc.model_dump(mode="json", exclude_none=True))))
    assert again == sc
