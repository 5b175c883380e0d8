"""Generated maps: the family contract, the passability check on hand-made maps, the CLI and sweeps."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from swarmshape.cli import main
from swarmshape.config import parse_scenario
from swarmshape.errors import ParameterError, ScenarioError
from swarmshape.experiments import load_sweep_spec, run_sweep
from swarmshape.maps import (
    GenerationError,
    check_family,
    check_passable,
    families,
    generate,
    swarm_clearance,
)


def _walled(gap: float | None, thickness: float = 1.0) -> dict:
    """A 20 x 20 arena, start below and target above a wall across it with one opening of ``gap`` metres."""
    y0, y1 = 10 - thickness / 2, 10 + thickness / 2
    if gap is None:
        wall = [{"rectangle": {"min": [0, y0], "max": [20, y1]}}]
    else:
        wall = [{"rectangle": {"min": [0, y0], "max": [12 - gap / 2, y1]}},
                {"rectangle": {"min": [12 + gap / 2, y0], "max": [20, y1]}}]
    return {"name": "wall", "arena": {"width": 20, "height": 20}, "obstacles": wall, "targets": [[10, 17]],
            "swarm": {"count": 6, "start": {"disc": {"center": [10, 3], "radius": 2}}, "body_radius": 0.2}}


@pytest.mark.parametrize("name", families.names())
def test_every_family_meets_the_generator_contract(name):
    assert check_family(name, seeds=range(2), agents=(6, 50)) == []


def test_the_family_registry_has_the_families_asked_for():
    assert set(families.names()) >= {"funnel", "bend", "field", "rooms", "fork", "crossing", "clutter"}


def test_a_wall_without_an_opening_is_not_passable():
    check = check_passable(parse_scenario(_walled(None)))
    assert not check.passable and "target 0" in check.reason


@pytest.mark.parametrize("gap, passable", [(2.0, True), (1.5, True), (1.0, False), (0.4, False)])
def test_an_opening_passes_when_it_is_wider_than_twice_the_clearance(gap, passable):
    # body radius 0.2: clearance (2 + 1) * 0.2 = 0.6 m, so an opening needs > 1.2 m plus a cell
    assert swarm_clearance(0.2) == pytest.approx(0.6)
    check = check_passable(parse_scenario(_walled(gap)))
    assert check.passable is passable
    if passable:  # the route goes through the opening at x = 12: longer than the straight 14 m
        assert 14.0 < check.route_length < 14.0 + 2 * 2.5


def test_walls_count_as_obstacles_but_an_open_arena_does_not_end():
    data = _walled(None)
    data["obstacles"] = []
    assert check_passable(parse_scenario(data)).route_length == pytest.approx(14.0, abs=0.5)
    data["targets"] = [[19.9, 17]]  # within the clearance of the right wall
    assert not check_passable(parse_scenario(data)).passable


def test_funnel_parameters_shape_the_map():
    g = generate("funnel", 4, {"width": 4.0, "offset": 5.0, "wall_thickness": 2.0}, agents=20)
    left, right = (ob.rectangle for ob in g.scenario.obstacles)
    assert right.min[0] - left.max[0] == pytest.approx(4.0)  # the opening
    assert right.max[1] - right.min[1] == pytest.approx(2.0)  # the wall's thickness
    centre = (left.max[0] + right.min[0]) / 2
    assert abs(centre - g.scenario.targets[0][0]) == pytest.approx(5.0)  # off the line to the target


def test_a_fork_with_a_target_per_lane_needs_every_target():
    g = generate("fork", 0, {"lanes": 3, "targets": "each"}, agents=20)
    assert len(g.scenario.targets) == 3 and g.scenario.targets_rule == "all"
    one = generate("fork", 0, {"lanes": 3, "targets": "one"}, agents=20)
    assert len(one.scenario.targets) == 1 and one.scenario.targets_rule == "any"


def test_a_fork_with_a_target_per_lane_holds_the_whole_swarm_in_every_lane():
    from swarmshape.maps.families import SwarmSize

    for n in (20, 50, 200):
        size = SwarmSize(n)
        for seed in range(3):
            sc = generate("fork", seed, {"lanes": [3, 4], "targets": "each"}, agents=n).scenario
            assert sc.goal_tolerance == pytest.approx(size.goal_tolerance())  # the whole swarm's disc
            walls = sorted((ob.rectangle for ob in sc.obstacles), key=lambda r: r.min[0])
            lanes = [b.min[0] - a.max[0] for a, b in zip(walls, walls[1:], strict=False)]
            assert min(lanes) >= 2 * size.goal_tolerance() + 1.0 - 1e-9
            top = max(r.max[1] for r in walls)
            assert all(top - y >= size.goal_tolerance() for _, y in sc.targets)  # the pocket holds the disc
    one = generate("fork", 0, {"lanes": 4, "targets": "one"}, agents=200).scenario
    walls = sorted((ob.rectangle for ob in one.obstacles), key=lambda r: r.min[0])
    assert min(b.min[0] - a.max[0] for a, b in zip(walls, walls[1:], strict=False)) < 2 * SwarmSize(200).goal_tolerance()


def test_bigger_swarms_get_bigger_start_and_goal_discs_not_wider_openings():
    small, big = generate("funnel", 2, {"width": 4.0}, agents=6), generate("funnel", 2, {"width": 4.0}, agents=200)
    assert big.scenario.swarm.start.disc.radius > small.scenario.swarm.start.disc.radius
    assert big.scenario.goal_tolerance > small.scenario.goal_tolerance
    gap = [ob.rectangle for ob in big.scenario.obstacles]
    assert gap[1].min[0] - gap[0].max[0] == pytest.approx(4.0)


def test_the_goal_disc_holds_a_packed_formation_of_the_swarm():
    from swarmshape.maps.families import SwarmSize

    for n in (6, 20, 50, 200):
        size = SwarmSize(n)
        packed_radius = size.repulsion_radius * math.sqrt(n / 0.8)  # n discs of radius r^s at density 0.8
        assert size.goal_tolerance() >= packed_radius + size.repulsion_radius - 1e-12
        assert size.goal_tolerance() >= size.goal_disc()
    assert SwarmSize(20).goal_tolerance() == SwarmSize(20).goal_disc() == 3.0  # small swarms: the 3 m floor
    for n in (6, 20, 50, 200):  # the room around the start and each target holds the tolerance's disc
        assert SwarmSize(n).room == pytest.approx(SwarmSize(n).goal_tolerance() + 1.5)
    assert SwarmSize(20).room == pytest.approx(4.5)  # maps of small swarms keep their layout


def test_bad_family_parameters_are_named():
    with pytest.raises(ParameterError, match="funnel.widht: unknown parameter"):
        generate("funnel", 0, {"widht": 3})
    with pytest.raises(ParameterError, match=r"funnel.width: range \[lo, hi\] needs lo <= hi"):
        generate("funnel", 0, {"width": [5, 3]})
    with pytest.raises(ParameterError, match="bend.shape: must be L, U or any"):
        generate("bend", 0, {"shape": "Z"})
    with pytest.raises(ParameterError, match="unknown map family 'maze9'"):
        generate("maze9", 0)


def test_a_family_that_cannot_make_a_passable_map_says_so():
    with pytest.raises(GenerationError, match="no passable map in 3 draws"):
        generate("funnel", 0, {"width": 0.6}, max_attempts=3)


def test_generate_cli_writes_a_scenario_that_runs(tmp_path, capsys):
    out = tmp_path / "f.yaml"
    assert main(["generate", "funnel", "--seed", "3", "--agents", "6", "--set", "width=[3, 4]", "--out", str(out)]) == 0
    text = out.read_text()
    assert main(["generate", "funnel", "--seed", "3", "--agents", "6", "--set", "width=[3, 4]"]) == 0
    assert capsys.readouterr().out.endswith(text)  # the same seed prints the same map
    assert main(["run", str(out), "--max-time", "1", "--quiet", "--no-plot", "--out", str(tmp_path / "run")]) == 0
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["agents"] == 6


def test_generate_cli_refuses_bad_input_in_one_line(tmp_path, capsys):
    out = tmp_path / "f.yaml"
    out.write_text("mine\n")
    assert main(["generate", "funnel", "--out", str(out)]) == 2
    assert out.read_text() == "mine\n"  # nobody's file overwritten
    assert main(["generate", "funnel", "--set", "width=-1"]) == 2
    assert main(["generate", "funnel", "--set", "width"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"--out: {out} exists; pass --force to replace it", "funnel.width: must be in [0.5, 100], got -1",
                   "--set width: expected PARAM=VALUE"]


def test_a_sweep_over_generated_maps(tmp_path):
    spec = tmp_path / "maps.yaml"
    spec.write_text("strategies: [ellipse]\nagents: [6]\nseeds: 2\nworkers: 1\nset: {run.max_time: 2}\n"
                    "maps:\n  funnel: {}\n  lanes: {family: fork, params: {lanes: 3}}\n")
    df = run_sweep(load_sweep_spec(spec))
    assert len(df) == 4 and set(df["scenario"]) == {"funnel", "lanes"} and (df["status"] == "ok").all()
    assert set(df.loc[df["scenario"] == "lanes", "targets_total"]) == {3}
    assert json.loads(df["map"].iloc[0])["family"] in ("funnel", "fork")
    again = pd.read_parquet(tmp_path / "maps.parquet")
    assert np.allclose(again["route_length"], df["route_length"])


def test_a_sweep_names_bad_map_entries(tmp_path):
    spec = tmp_path / "bad.yaml"
    spec.write_text("maps:\n  funnel: {params: {width: 0}}\n  x: {family: nope}\n  y: 3\n")
    with pytest.raises(ScenarioError) as exc:
        load_sweep_spec(spec)
    text = "\n".join(exc.value.problems)
    assert "maps.funnel.params.width: must be in [0.5, 100], got 0" in text
    assert "unknown map family 'nope'" in text and "maps.y: must be a mapping" in text


def test_static_obstacles_nearer_a_movers_sweep_than_a_passable_lane_are_dropped():
    from swarmshape.maps.families import clear_of_sweeps

    sweeps = [([0.0, 0.0], [10.0, 0.0], 1.0)]  # a circle of radius 1 m shuttling along y = 0
    on_path = {"circle": {"center": [5.0, 0.5], "radius": 0.5}}
    too_near = {"polygon": [[4.0, 1.8], [6.0, 1.8], [5.0, 3.0]]}  # 0.8 m beside the sweep
    beside = {"circle": {"center": [5.0, 3.5], "radius": 0.5}}  # 2.0 m beside it
    past_the_end = {"circle": {"center": [12.5, 0.0], "radius": 0.4}}  # 1.1 m beyond the last position
    kept = clear_of_sweeps([on_path, too_near, beside, past_the_end], sweeps, gap=1.2)
    assert kept == [beside]
    assert clear_of_sweeps([beside, past_the_end], sweeps, gap=1.0) == [beside, past_the_end]


def test_clutter_maps_leave_a_passable_lane_beside_every_moving_obstacle(tmp_path):
    import shapely
    import yaml

    for seed in range(3):
        out = tmp_path / f"clutter-{seed}.yaml"
        assert main(["generate", "clutter", "--seed", str(seed), "--agents", "20", "--out", str(out)]) == 0
        data = yaml.safe_load(out.read_text())
        movers = [o["moving"] for o in data["obstacles"] if "moving" in o]
        statics = [o for o in data["obstacles"] if "moving" not in o]
        gap = 2.0 * swarm_clearance(data["swarm"]["body_radius"])
        for mv in movers:
            sweep = shapely.LineString(mv["waypoints"]).buffer(mv["circle"]["radius"])
            for ob in statics:
                geom = (shapely.Point(ob["circle"]["center"]).buffer(ob["circle"]["radius"]) if "circle" in ob
                        else shapely.Polygon(ob["polygon"]))
                assert sweep.distance(geom) >= gap - 0.01  # the buffers' polygons are inscribed


def _sweep_area(mover: dict):
    """The area a moving circle or square covers over its waypoints (shapely)."""
    import shapely

    line = shapely.LineString(mover["waypoints"])
    if "circle" in mover:
        return line.buffer(mover["circle"]["radius"])
    lo, hi = np.asarray(mover["rectangle"]["min"]), np.asarray(mover["rectangle"]["max"])
    half = (hi - lo) / 2.0
    return line.buffer(float(half[0]), cap_style="square")


@pytest.mark.parametrize("family", ["clutter", "crossing"])
def test_movers_keep_a_way_out_from_the_walls_and_from_each_others_sweeps(family):
    import shapely
    import yaml

    for seed in range(6):
        data = yaml.safe_load(generate(family, seed, agents=20).to_yaml())
        w, h = data["arena"]["width"], data["arena"]["height"]
        gap = 2.0 * swarm_clearance(data["swarm"]["body_radius"])
        sweeps = [_sweep_area(o["moving"]) for o in data["obstacles"] if "moving" in o]
        assert len(sweeps) >= 2
        inner = shapely.box(gap, gap, w - gap, h - gap)
        for k, area in enumerate(sweeps):
            assert inner.buffer(0.01).contains(area), (seed, k)  # gap to every wall
            for other in sweeps[k + 1:]:
                assert area.distance(other) >= gap - 0.01, (seed, k)  # movers pass through each other
