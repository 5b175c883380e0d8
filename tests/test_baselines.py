"""The thesis's comparison baselines: circle-based gathering and the binary bat swarm."""

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, strategies
from swarmshape.control.gathering import (
    enclosing_circles,
    enclosing_circles_reference,
    visibility_limit,
)
from swarmshape.errors import ParameterError
from swarmshape.tuning.binary_bat import decode_bits, encode_unit, v_transfer

from .helpers import count_true, mission_runs


def test_enclosing_circles_match_the_exact_reference():
    rng = np.random.default_rng(3)
    sets = [rng.normal(size=(k, 2)) * rng.uniform(0.5, 4) for k in rng.integers(1, 9, size=40)]
    K = max(len(s) for s in sets)
    pts = np.zeros((len(sets), K, 2))
    mask = np.zeros((len(sets), K), dtype=bool)
    for i, s in enumerate(sets):
        pts[i, : len(s)] = s
        mask[i, : len(s)] = True
    c, r = enclosing_circles(pts, mask, iterations=400)
    c_ref, r_ref = enclosing_circles_reference(sets)
    # Bădoiu–Clarkson: centre within R / sqrt(k) of the exact one
    assert np.all(np.linalg.norm(c - c_ref, axis=1) <= r_ref / np.sqrt(400) + 1e-9)
    assert np.all(r >= r_ref - 1e-9) and np.all(r <= r_ref * 1.06 + 1e-9)


def test_visibility_limit_keeps_neighbours_in_sight():
    rng = np.random.default_rng(4)
    V = 5.0
    x = rng.uniform(-1, 1, (200, 2))
    nb = x[:, None, :] + rng.normal(size=(200, 4, 2))
    mask = np.linalg.norm(nb - x[:, None, :], axis=2) < V
    ang = rng.uniform(0, 2 * np.pi, 200)
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    s = np.minimum(visibility_limit(x, d, nb, mask, V), 10.0)
    g = x + s[:, None] * d
    mid = 0.5 * (x[:, None, :] + nb)
    assert np.all(np.where(mask, np.linalg.norm(g[:, None, :] - mid, axis=2), 0.0) <= V / 2 + 1e-9)


def test_gathering_reaches_the_target_without_collisions():
    # past the first blocks, 20 m from the target; a rate over seeds, not one trajectory
    sc = load_scenario("ch3-open-40", ["swarm.start={disc: {center: [17, 27], radius: 2.5}}", "run.max_time=150"])
    runs = [r.summary for r in mission_runs(sc, "gathering")]
    assert count_true(s["success"] for s in runs) >= 2
    assert all(s["obstacle_collisions"] == 0 for s in runs)
    assert count_true(s["agent_collisions"] == 0 for s in runs) >= 2


def test_gathering_rejects_bad_params():
    with pytest.raises(ParameterError, match="gather_speed"):
        strategies.make("gathering", {"gather_speed": 2.0})
    with pytest.raises(ParameterError, match="max_neighbours"):
        strategies.make("gathering", {"max_neighbours": 0})
    with pytest.raises(ParameterError, match="unknown parameter"):
        strategies.make("gathering", {"speed": 1.0})


def test_bit_coding_round_trip_and_transfer():
    x = np.random.default_rng(0).random((5, 3, 4))
    back = decode_bits(encode_unit(x, 10), 10)
    assert np.all(np.abs(back - x) <= 0.5 / 1023 + 1e-12)
    v = np.linspace(-5, 5, 11)
    t = v_transfer(v)
    assert np.all((t >= 0) & (t < 1)) and t[5] == 0 and np.allclose(t, t[::-1])


def test_binary_bat_strategy_is_apf_with_the_binary_tuner():
    st = strategies.make("binary_bat", {"tuner_params": {"bats": 6, "iterations": 3}})
    assert st.tuner == "bbat" and st.name == "binary_bat"
    sc = load_scenario("ch3-open-40", ["run.max_time=1"])
    a = Simulation(sc, st, seed=2).run().summary
    b = Simulation(sc, strategies.make("binary_bat", {"tuner_params": {"bats": 6, "iterations": 3}}), seed=2).run()
    assert a["tuner"] == "bbat" and a["mission_time"] == b.summary["mission_time"]
    assert a["gain_k_a_mean"] == b.summary["gain_k_a_mean"]
