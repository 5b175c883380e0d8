"""Gain tuners (Chapter 3): standard functions, the ask/tell API, Θ_i, and the tuned ``apf``."""

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, strategies
from swarmshape.errors import ParameterError
from swarmshape.tuning import tuners
from swarmshape.tuning.objective import GainObjective

B = 6
LO, HI = np.full(2, -5.12), np.full(2, 5.12)
CENTRES = np.random.default_rng(0).uniform(-3, 3, (B, 2))  # a different optimum for every problem


def sphere(X, rows):
    return np.sum((X - CENTRES[rows][:, None, :]) ** 2, axis=2)


def rastrigin(X, rows):
    Z = X - CENTRES[rows][:, None, :]
    return 10 * Z.shape[2] + np.sum(Z**2 - 10 * np.cos(2 * np.pi * Z), axis=2)


@pytest.mark.parametrize("name", tuners.names())
def test_tuner_reaches_the_sphere_optimum(name):
    x, f = tuners.make(name).minimize(sphere, B, LO, HI, np.random.default_rng(1))
    assert x.shape == (B, 2) and f.shape == (B,)
    assert np.all(np.linalg.norm(x - CENTRES, axis=1) < 0.05)  # every problem's own optimum
    assert np.allclose(f, sphere(x[:, None, :], np.arange(B))[:, 0])


@pytest.mark.parametrize("name", tuners.names())
def test_tuner_on_rastrigin(name):
    x, f = tuners.make(name).minimize(rastrigin, B, LO, HI, np.random.default_rng(1))
    # the global optimum (0) is found for some problems; the others end in the
    # nearest local minima (about 1), not far off
    assert f.min() < 0.05 and np.median(f) < 1.5


def test_pso_in_four_dimensions():
    c = np.random.default_rng(2).uniform(-3, 3, (B, 4))
    x, f = tuners.make("pso").minimize(lambda X, r: np.sum((X - c[r][:, None]) ** 2, axis=2), B,
                                       np.full(4, -5.12), np.full(4, 5.12), np.random.default_rng(0))
    assert np.all(f < 1e-8)


@pytest.mark.parametrize("name", tuners.names())
def test_same_seed_same_result(name):
    t = tuners.make(name, {"iterations": 5} if name in ("pso", "bat", "bbat") else {})
    a = t.minimize(rastrigin, B, LO, HI, np.random.default_rng(7))
    b = t.minimize(rastrigin, B, LO, HI, np.random.default_rng(7))
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


def test_ask_tell_and_warm_start():
    s = tuners.make("pso", {"particles": 10, "iterations": 3}).start(B, LO, HI, np.random.default_rng(0),
                                                                      x0=CENTRES)
    rounds = 0
    while not s.done:
        X = s.ask()
        assert X.shape == (B, 10, 2) and np.all(X >= LO) and np.all(X <= HI)
        s.tell(sphere(X, np.arange(B)))
        rounds += 1
    assert rounds == 3 and s.evaluations == 30
    assert np.allclose(s.best_f, 0.0)  # the warm start was the optimum
    with pytest.raises(RuntimeError):
        s.ask()


def test_psoabg_hands_stalled_problems_to_pso():
    t = tuners.make("psoabg", {"bacteria": 10, "reproduction": 1, "elimination": 1, "iterations": 20})
    seen = []

    def f(X, rows):
        seen.append((X.shape[1], tuple(rows)))
        return sphere(X, rows)

    stalled = np.array([True, False, False, True, False, False])
    x, fbest = t.minimize(f, B, LO, HI, np.random.default_rng(0), stalled=stalled)
    sizes = {rows: p for p, rows in seen}
    assert sizes[(0, 3)] == 50 and sizes[(1, 2, 4, 5)] == 10  # PSO's particles, BFO's bacteria
    assert np.all(np.isfinite(fbest))


def test_tuner_params_rejected_by_name():
    with pytest.raises(ParameterError) as exc:
        tuners.make("pso", {"particles": 1, "w": 2.0, "nope": 3}, "tuner_params")
    assert any("tuner_params.nope: unknown parameter" in p for p in exc.value.problems)
    with pytest.raises(ParameterError) as exc:
        tuners.make("bat", {"bats": 1, "alpha": 0.0, "f_min": 0.5, "f_max": 0.1}, "tuner_params")
    text = "\n".join(exc.value.problems)
    assert "tuner_params.bats: must be an integer >= 2, got 1" in text
    assert "tuner_params.alpha: must be in (0.0, 1.0], got 0.0" in text


def test_apf_tuner_options_validated():
    with pytest.raises(ParameterError) as exc:
        strategies.make("apf", {"tuner": "ga"}, "controller.params")
    assert "controller.params.tuner: unknown tuner 'ga'" in exc.value.problems[0]
    with pytest.raises(ParameterError) as exc:
        strategies.make("apf", {"tuner": "pso", "tuner_params": {"particles": 0}, "tune_every": 0,
                                "gain_bounds": [[0, 1]], "theta_weights": [1, 1]}, "controller.params")
    text = "\n".join(exc.value.problems)
    assert "controller.params.tuner_params.particles: must be an integer >= 2, got 0" in text
    assert "controller.params.tune_every: must be an integer >= 1, got 0" in text
    assert "controller.params.gain_bounds" in text and "controller.params.theta_weights" in text
    with pytest.raises(ParameterError, match="tuner_params: given but tuner is 'none'"):
        strategies.make("apf", {"tuner_params": {"particles": 5}}, "controller.params")


def _theta_reference(obj, terms, x, v, hits, agents, nb, gains, moving=False):
    """Θ_i by plain loops (docs of swarmshape.tuning.objective)."""
    if moving:  # neighbour_motion: constant_velocity
        x = x.copy()
        others = np.array([j for j in nb[0] if j >= 0])
        x[others] = x[others] + v[others] * obj.h
    out = np.zeros(len(gains))
    for p, g in enumerate(gains):
        a = agents[0]
        u = -g[0] * terms["A"][a] - g[1] * terms["W"][a] + g[2] * terms["R"][a] + g[3] * terms["O"][a] + terms["G"][a]
        if np.linalg.norm(u) > obj.amax:
            u = u / np.linalg.norm(u) * obj.amax
        v1 = v[a] + u * obj.h
        if np.linalg.norm(v1) > obj.vmax:
            v1 = v1 / np.linalg.norm(v1) * obj.vmax
        x1 = x[a] + 0.5 * (v[a] + v1) * obj.h
        xbar1 = terms["xbar"] + (x1 - x[a]) / obj.n
        c = obj.n * (np.linalg.norm(xbar1 - obj.T) - np.linalg.norm(terms["xbar"] - obj.T)) / (obj.vmax * obj.h)
        c += np.linalg.norm(v1 - terms["vbar"][a]) / obj.vmax
        js = [j for j in nb[0] if j >= 0]
        c += np.mean([abs(np.linalg.norm(x1 - x[j]) / (2 * obj.r_s) - 1) for j in js])
        ds = [np.linalg.norm(x1 - h) for h in hits[a] if np.all(np.isfinite(h))]
        c += (obj.r_s / max(min(ds), 0.1 * obj.r_s)) ** 2
        c += 1000.0 * sum(max(0.0, 1 - np.linalg.norm(x1 - x[j]) / obj.dmin) ** 2 for j in js)
        out[p] = c
    return out


def test_theta_matches_a_loop_reference():
    rng = np.random.default_rng(3)
    n, m = 7, 8
    x = rng.uniform(0, 5, (n, 2))
    v = rng.normal(0, 0.5, (n, 2))
    hits = np.where(rng.random((n, m, 1)) < 0.5, x[:, None] + rng.normal(0, 1, (n, m, 2)), np.nan)
    hits[2, 0] = x[2] + 0.7  # agent 2 sees at least one point
    terms = {k: rng.normal(0, 1, (n, 2)) for k in ("A", "W", "R", "O", "G", "vbar")}
    terms["xbar"] = x.mean(axis=0)
    agents = np.array([2])
    nb = np.array([[0, 4, 5, -1]])
    obj = GainObjective(terms, x, v, hits, agents, nb, np.array([9.0, 9.0]), horizon=0.5, max_speed=1.0,
                        max_accel=4.0, r_s=0.8, n_alive=n, weights=[1, 1, 1, 1], min_distance=1.5)
    gains = rng.uniform(0, 10, (12, 4))
    ref = _theta_reference(obj, terms, x, v, hits, agents, nb, gains)
    assert np.allclose(obj(gains[None], np.array([0]))[0], ref)
    obj.force_kernel("numpy")
    assert np.allclose(obj(gains[None], np.array([0]))[0], ref)
    # neighbours moving on at their observed velocities
    moving = GainObjective(terms, x, v, hits, agents, nb, np.array([9.0, 9.0]), horizon=0.5, max_speed=1.0,
                           max_accel=4.0, r_s=0.8, n_alive=n, weights=[1, 1, 1, 1], min_distance=1.5,
                           neighbour_motion="constant_velocity")
    ref_moving = _theta_reference(obj, terms, x, v, hits, agents, nb, gains, moving=True)
    assert np.allclose(moving(gains[None], np.array([0]))[0], ref_moving)
    assert not np.allclose(ref_moving, ref)


def _random_objective(rng, n, m, k, dmin, kernel, **kw):
    x = rng.uniform(0, 4, (n, 2))
    v = rng.normal(0, 0.5, (n, 2))
    hits = np.where(rng.random((n, m, 1)) < 0.6, x[:, None] + rng.normal(0, 1, (n, m, 2)), np.nan)
    terms = {key: rng.normal(0, 1, (n, 2)) for key in ("A", "W", "R", "O", "G", "vbar")}
    terms["xbar"] = x.mean(axis=0)
    agents = np.arange(n)
    nb = np.stack([rng.permutation(np.delete(np.arange(n), i))[:k] for i in range(n)]) if k else np.zeros((n, 0))
    if k:
        nb[0, -1] = -1  # a missing neighbour slot
    return GainObjective(terms, x, v, hits, agents, nb, np.array([9.0, 9.0]), horizon=0.5, max_speed=1.0,
                         max_accel=4.0, r_s=0.8, n_alive=n, weights=[1, 0.5, 2, 1], min_distance=dmin,
                         kernel=kernel, **kw)


@pytest.mark.parametrize("k, m, dmin", [(4, 6, 1.2), (0, 6, 0.0), (3, 0, 0.0), (0, 0, 1.0)],
                         ids=["neighbours-points-barrier", "points-only", "neighbours-only", "neither"])
def test_theta_loops_agree_with_the_numpy_expression(k, m, dmin):
    from swarmshape.tuning.objective import theta_loops

    rng = np.random.default_rng(k + m)
    X = rng.uniform(0, 10, (5, 40, 4))
    rows = np.array([4, 0, 2, 2, 1])  # any problems, repeated, in any order
    weight = np.array([1.0, 0.0, 1.0, 1.0, 0.0, 1.0])  # two problems without the velocity term
    ref = _random_objective(np.random.default_rng(1), 6, m, k, dmin, "numpy", velocity_weight=weight)(X, rows)
    obj = _random_objective(np.random.default_rng(1), 6, m, k, dmin, "numpy", velocity_weight=weight)
    obj.force_kernel("numba")  # route through the loop entry point
    import swarmshape.tuning.objective as objective

    compiled = objective._theta_compiled
    try:
        objective._theta_compiled = theta_loops  # the plain-Python loops (no numba needed)
        np.testing.assert_allclose(obj(X, rows), ref, rtol=1e-12, atol=1e-12)
    finally:
        objective._theta_compiled = compiled


@pytest.mark.skipif(not __import__("swarmshape.accel", fromlist=["x"]).have_numba(), reason="numba not installed")
def test_compiled_theta_agrees_with_numpy():
    rng = np.random.default_rng(7)
    X = rng.uniform(0, 10, (6, 50, 4))
    rows = np.arange(6)
    ref = _random_objective(np.random.default_rng(2), 6, 8, 4, 1.2, "numpy")(X, rows)
    got = _random_objective(np.random.default_rng(2), 6, 8, 4, 1.2, "numba")(X, rows)
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("shape", [(1, 2, 1), (3, 7, 4), (20, 100, 4)])
def test_bfo_swarming_loops_agree_with_the_numpy_expression(shape):
    """Appendix 2 Eq. (4): the pair-once loop (plain Python here, compiled in use) and the (B, S, S) expression."""
    from swarmshape.tuning import bfo

    X = np.random.default_rng(shape[1]).random(shape)
    args = (0.1, 0.2, 0.1, 10.0)
    ref = bfo.swarming_cost_numpy(X, *args)
    np.testing.assert_allclose(bfo.swarming_cost_loops(X, *args), ref, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(bfo.swarming_cost(X, *args), ref, rtol=1e-12, atol=1e-12)
    # one bacterium alone feels only its own term, h_rep - d_att
    assert np.all(bfo.swarming_cost_loops(X[:, :1], 0.3, 0.2, 0.1, 10.0) == pytest.approx(-0.2))


@pytest.mark.skipif(not __import__("swarmshape.accel", fromlist=["x"]).have_numba(), reason="numba not installed")
def test_bfo_swarming_is_the_same_on_one_and_two_threads():
    from swarmshape import accel
    from swarmshape.tuning import bfo

    X = np.random.default_rng(4).random((20, 100, 4))
    before = accel.threads()
    try:
        out = []
        for t in (1, 2):
            accel.set_threads(t)
            out.append(bfo.swarming_cost(X, 0.1, 0.2, 0.1, 10.0))
    finally:
        accel.set_threads(before)
    assert np.array_equal(out[0], out[1])


def test_neighbour_motion_validated():
    with pytest.raises(ParameterError, match="controller.params.neighbour_motion: must be 'static' or"):
        strategies.make("apf", {"tuner": "pso", "neighbour_motion": "linear"}, "controller.params")


def test_kernel_parameter_validated():
    import importlib.util

    with pytest.raises(ParameterError, match="controller.params.kernel: must be one of auto, numpy, numba"):
        strategies.make("apf", {"kernel": "gpu"}, "controller.params")
    # an explicit kernel: numba is refused only where numba is not installed
    # (SWARMSHAPE_NO_NUMBA turns off the automatic choice, not an explicit one)
    if importlib.util.find_spec("numba") is None:
        with pytest.raises(ParameterError, match="pip install 'swarmshape\\[fast\\]'"):
            strategies.make("apf", {"kernel": "numba"}, "controller.params")


@pytest.mark.parametrize("name", tuners.names())
def test_tuned_apf_runs_and_records_gains(name):
    small = {"pso": {"particles": 10, "iterations": 5}, "bat": {"bats": 10, "iterations": 5},
             "bbat": {"bats": 10, "iterations": 5},
             "bfo": {"bacteria": 6, "chemotaxis": 2, "swim": 1, "reproduction": 1, "elimination": 1},
             "bgpso": {"bacteria": 6, "chemotaxis": 2, "swim": 1, "reproduction": 1, "elimination": 1,
                       "pso_iterations": 2},
             "psoabg": {"bacteria": 6, "chemotaxis": 2, "swim": 1, "reproduction": 1, "elimination": 1,
                        "particles": 6, "iterations": 3}}[name]
    sc = load_scenario("ch3-open-40", ["run.max_time=2"])
    st = strategies.make("apf", {"tuner": name, "tuner_params": small})
    res = Simulation(sc, st, seed=0).run()
    ts = res.timeseries
    for g in ("k_a", "k_v", "k_r", "k_oa"):
        assert ts[f"{g}_mean"].notna().all() and f"{g}_5" in ts  # per agent (6 agents)
    lo, hi = st.tuning_box
    assert np.all(st.gains >= lo) and np.all(st.gains <= hi)
    again = Simulation(sc, strategies.make("apf", {"tuner": name, "tuner_params": small}), seed=0).run()
    assert np.array_equal(res.frames["positions"], again.frames["positions"])


def test_arrival_consensus_leaves_arrived_neighbours_out():
    from swarmshape.tuning.objective import arrival_consensus

    target = np.array([0.0, 0.0])
    x = np.array([[0.0, 0.2], [0.3, 0.0], [2.0, 0.0], [3.0, 0.0], [5.0, 5.0], [6.0, 5.0]])
    v = np.array([[0.0, 0.0], [0.0, 0.0], [0.1, 0.0], [0.4, 0.2], [1.0, 0.0], [0.0, 1.0]])
    vbar = np.arange(12, dtype=float).reshape(6, 2)
    agents = np.array([0, 2, 3, 4])
    nb = np.array([[1, 2], [0, 1], [0, 2], [5, -1]])
    ref, weight = arrival_consensus(x, v, agents, nb, vbar, target, tolerance=0.5)
    assert np.array_equal(ref[0], vbar[0]) and weight[0] == 1  # arrived itself: Eq. 3.3's v̄_i
    assert np.array_equal(ref[1], [0.0, 0.0]) and weight[1] == 0  # every neighbour arrived: term dropped
    assert np.array_equal(ref[2], v[2]) and weight[2] == 1  # one arrived, one on its way: the one on its way
    assert np.array_equal(ref[3], vbar[4]) and weight[3] == 1  # no neighbour arrived: unchanged


def test_velocity_weight_scales_only_the_velocity_term():
    rng = np.random.default_rng(5)
    X = rng.uniform(0, 10, (2, 20, 4))
    rows = np.array([0, 3])
    full = _random_objective(np.random.default_rng(4), 6, 6, 3, 1.2, "numpy")
    ref = full(X, rows)
    noted = _random_objective(np.random.default_rng(4), 6, 6, 3, 1.2, "numpy",
                              velocity_weight=np.array([1.0, 1.0, 1.0, 0.0, 1.0, 1.0]))
    dropped = noted(X, rows)
    assert np.allclose(dropped[0], ref[0])
    x1, v1 = full.predict(X[1:], rows[1:])
    velocity = np.linalg.norm(v1[0] - full.vbar[3], axis=-1) * 0.5 / full.vmax  # w_v = 0.5
    assert np.allclose(dropped[1], ref[1] - velocity)


def _straggler(seed: int):
    """Three robots at the goal of ch7-case4-complex, a fourth at rest 48-75 cm outside its 45 cm disc."""
    rng = np.random.default_rng(1000 + seed)
    goal = np.array([300.0, 75.0])
    pts = []
    while len(pts) < 3:
        p = goal + rng.uniform(-28, 28, 2)
        if all(np.linalg.norm(p - q) >= 22 for q in pts):
            pts.append(p)
    while True:
        p = goal + rng.uniform(48, 75) * np.array([np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)])
        if 215 < p[0] < 330 and 12 < p[1] < 138 and all(np.linalg.norm(p - q) >= 30 for q in pts):
            return [*pts, p]


def test_tuned_straggler_joins_the_arrived_swarm():
    """With its neighbours at rest at the goal, a robot outside the disc still arrives (Θ_i's velocity term)."""
    arrived = 0
    for seed in range(6):
        pos = ",".join(f"[{p[0]:.2f},{p[1]:.2f}]" for p in _straggler(seed))
        sc = load_scenario("ch7-case4-complex", ["run.max_time=20", "swarm.start.disc=null",
                                                 f"swarm.start.positions=[{pos}]"])
        res = Simulation(sc, seed=seed).run()
        arrived += bool(res.summary["success"]) and res.summary["agent_collisions"] == 0
    assert arrived >= 5


def test_arrival_consensus_parameter_validated():
    with pytest.raises(ParameterError, match="controller.params.arrival_consensus: must be true or false"):
        strategies.make("apf", {"tuner": "bat", "arrival_consensus": "yes"}, "controller.params")
    assert strategies.make("apf", {"arrival_consensus": False}).arrival_consensus is False


def test_goal_consensus_moves_the_reference_on_by_the_agent_s_own_goal_term():
    from swarmshape.tuning.objective import goal_consensus

    G = np.array([[1.0, 0.0], [0.0, 1.0], [4.0, 0.0], [0.0, -2.0]])
    reference = np.array([[0.1, 0.0], [0.2, 0.0], [0.9, 0.0]])
    got = goal_consensus(reference, G, np.array([0, 1, 2]), horizon=0.5, max_accel=2.0, max_speed=1.0)
    assert np.allclose(got[0], [0.1 + 0.5 * 1.0, 0.0])
    assert np.allclose(got[1], [0.2, 0.5])
    assert np.allclose(got[2], [1.0, 0.0])  # G clipped to a_max = 2: [0.9 + 1.0, 0], then to v_max = 1


def test_a_tuned_swarm_closing_on_its_target_arrives():
    """Three robots closing on a target from a disc: the tuned reference points each at the target, not away."""
    runs = [Simulation(load_scenario("ch7-case1-open"), None, seed=seed).run() for seed in range(3)]
    assert sum(bool(r.summary["success"]) for r in runs) >= 2


@pytest.mark.parametrize("name, default, other, bad", [("velocity_consensus", "goal", "now", "later"),
                                                       ("apart_progress", "own", "swarm", "mine")])
def test_theta_choice_parameters_validated(name, default, other, bad):
    with pytest.raises(ParameterError, match=f"controller.params.{name}: must be one of {default}, {other}"):
        strategies.make("apf", {"tuner": "pso", name: bad}, "controller.params")
    assert getattr(strategies.make("apf", {}), name) == default
    assert getattr(strategies.make("binary_bat", {name: other}), name) == other


def test_tuned_swarm_gets_up_to_speed():
    """From rest in the open, the tuned swarm moves on at speed: Θ_i's reference moves on by the goal term."""
    progress = []
    for seed in range(4):
        sc = load_scenario("ch3-open-40", ["run.max_time=8"])
        st = strategies.make("apf", {"tuner": "pso", "tuner_params": {"particles": 10, "iterations": 10},
                                     "route": False, "arrival_consensus": False})
        p = Simulation(sc, st, seed=seed).run().frames["positions"]
        progress.append(np.linalg.norm(p[-1].mean(axis=0) - p[0].mean(axis=0)))
    assert min(progress) >= 3.0, progress  # 8 s at 0.375 m/s on average, from rest


def test_progress_origin_scores_the_own_goal_where_one_is_given():
    """Θ_i's first term: the swarm centre's approach to T, or the agent's own approach to its own goal."""
    from swarmshape.tuning.objective import progress_origin

    x = np.array([[0.0, 0.0], [5.0, 0.0]])
    xbar, target, n = np.array([2.5, 0.0]), np.array([2.5, 10.0]), 2
    g0, d0 = progress_origin(x, xbar, target, n, np.array([[np.nan, np.nan], [5.0, -10.0]]))
    rng = np.random.default_rng(0)
    for delta in rng.normal(0, 1, (5, 2)):
        first = n * (np.linalg.norm(delta / n + g0, axis=1) - d0)
        centre = n * (np.linalg.norm(xbar + delta / n - target) - np.linalg.norm(xbar - target))
        own = np.linalg.norm(x[1] + delta - [5.0, -10.0]) - np.linalg.norm(x[1] - [5.0, -10.0])
        np.testing.assert_allclose(first, [centre, own], atol=1e-12)
    same, d_same = progress_origin(x, xbar, target, n)  # no own goals: the centre's form everywhere
    np.testing.assert_array_equal(same, np.repeat((xbar - target)[None], 2, axis=0))
    np.testing.assert_array_equal(d_same, [10.0, 10.0])


def test_an_agent_with_its_own_goal_is_scored_on_its_own_way():
    """A move toward its own goal costs an agent given one less than a move toward the swarm's target."""
    x = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    own = np.full((3, 2), np.nan)
    own[2] = [2.0, -50.0]  # agent 2's own goal below; the swarm's target above

    def cost(goal_accel_y: float) -> np.ndarray:
        terms = {key: np.zeros((3, 2)) for key in ("A", "W", "R", "O", "vbar")}
        terms["G"] = np.tile([0.0, goal_accel_y], (3, 1))  # gains 0: the goal term alone moves each agent
        terms["xbar"] = x.mean(axis=0)
        obj = GainObjective(terms, x, np.zeros((3, 2)), np.full((3, 1, 2), np.nan), np.arange(3),
                            np.full((3, 0), -1), np.array([1.0, 50.0]), horizon=0.5, max_speed=1.0, max_accel=4.0,
                            r_s=0.8, n_alive=3, weights=[1, 0, 0, 0], kernel="numpy", own_goals=own)
        return obj(np.zeros((3, 1, 4)), np.arange(3))[:, 0]

    down, up = cost(-4.0), cost(4.0)
    assert down[2] < 0 < up[2]  # its own goal below: down is progress
    assert np.all(up[:2] < 0) and np.all(down[:2] > 0)  # the others: toward the swarm's target
    # from rest to full speed within the look-ahead: half a full-speed move straight at its goal, as the centre's
    np.testing.assert_allclose(down[2], -0.5)


def test_theta_loops_agree_with_numpy_with_own_goals():
    from swarmshape.tuning.objective import theta_loops

    own = np.full((6, 2), np.nan)
    own[[1, 4]] = [[-3.0, 2.0], [6.0, -1.0]]
    X = np.random.default_rng(9).uniform(0, 10, (4, 30, 4))
    rows = np.array([1, 0, 4, 2])
    ref = _random_objective(np.random.default_rng(5), 6, 5, 3, 1.2, "numpy", own_goals=own)(X, rows)
    obj = _random_objective(np.random.default_rng(5), 6, 5, 3, 1.2, "numpy", own_goals=own)
    obj.force_kernel("numba")
    import swarmshape.tuning.objective as objective

    compiled = objective._theta_compiled
    try:
        objective._theta_compiled = theta_loops
        np.testing.assert_allclose(obj(X, rows), ref, rtol=1e-12, atol=1e-12)
    finally:
        objective._theta_compiled = compiled
    plain = _random_objective(np.random.default_rng(5), 6, 5, 3, 1.2, "numpy")(X, rows)
    assert not np.allclose(plain[[0, 2]], ref[[0, 2]])  # rows 1 and 4 scored on their own goals
    np.testing.assert_array_equal(plain[[1, 3]], ref[[1, 3]])  # the others as before, to the bit


@pytest.mark.slow
def test_tuned_agents_cut_off_by_a_room_s_wall_find_their_way():
    """Generated ``rooms`` maps, 6 agents, tuned: agents cut off by a wall follow their own routes, the swarm arrives.

    Measured: 24 of the 25 maps of seeds 0-24 (9 of the 10 here); with the swarm centre's progress for every
    agent and the neighbours' goal terms in Θ_i's velocity reference (an earlier form), 7 of the 10 here.
    """
    import json

    from swarmshape.experiments import cell_scenario

    arrived = 0
    for seed in range(10):
        cell = {"map": json.dumps({"family": "rooms", "params": {}}), "seed": seed, "agents": 6,
                "strategy": "apf", "scenario": "rooms"}
        sc, _ = cell_scenario(cell, ["run.record_every=10"])
        run = Simulation(sc, strategies.make("apf", {"tuner": "pso"}), seed=seed).run()
        arrived += bool(run.summary["success"])
        assert run.summary["obstacle_collisions"] == 0
    assert arrived >= 8
