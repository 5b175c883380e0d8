import copy
import json

import numpy as np
import pytest

from swarmshape import Simulation, load_scenario, parse_scenario, strategies
from swarmshape.control import Observation, Plan, Strategy
from swarmshape.errors import ParameterError, ScenarioError
from swarmshape.neighbors import neighbor_pairs, pair_sum
from swarmshape.scenarios import builtin_names
from swarmshape.sim import SimulationError
from swarmshape.start import start_positions, with_agent_count
from swarmshape.world import World

from .helpers import count_true, mission_runs

# strategies that tune gains every step run with a small search here: the
# point is that every strategy runs on every built-in, not the tuning cost
SMALL_SEARCH = {"binary_bat": {"tuner_params": {"bats": 6, "iterations": 3}}}


@pytest.mark.parametrize("strategy", strategies.names())
@pytest.mark.parametrize("name", builtin_names())
def test_every_builtin_runs_a_few_steps(name, strategy):
    sc = load_scenario(name, ["run.max_time=1.0"])
    res = Simulation(sc, strategies.make(strategy, SMALL_SEARCH.get(strategy, {})), seed=1).run()
    s = res.summary
    assert s["steps"] == 20 and s["agents"] == sc.swarm.count
    assert len(res.timeseries) >= 1
    assert np.all(np.isfinite(res.frames["positions"]))


def test_same_seed_same_summary(tiny_scenario_dict):
    sc = parse_scenario(tiny_scenario_dict)
    a = Simulation(sc, "apf", seed=5).run().summary
    b = Simulation(sc, "apf", seed=5).run().summary
    a.pop("wall_time"), b.pop("wall_time")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    c = Simulation(sc, "apf", seed=6).run().summary
    c.pop("wall_time")
    assert c != a


@pytest.mark.parametrize("safety", [True, False], ids=["filtered", "pure"])
def test_apf_reaches_target_on_ch3_open_40(safety):
    sc = load_scenario("ch3-open-40", ["swarm.start={disc: {center: [17, 27], radius: 2.5}}", "run.max_time=150",
                                       f"controller.params.safety={str(safety).lower()}"])
    runs = [r.summary for r in mission_runs(sc, "apf")]
    assert count_true(s["success"] and s["reached_fraction"] == 1.0 for s in runs) >= 2
    assert all(s["obstacle_collisions"] == 0 for s in runs)
    assert count_true(s["agent_collisions"] == 0 for s in runs) >= 2
    assert all(s["mission_time"] < 100 for s in runs if s["success"])


def test_start_positions_never_overlap():
    sc = load_scenario("ch4-maze-80")
    w = World(sc)
    for seed in range(3):
        p = start_positions(sc, w, np.random.default_rng(seed))
        d = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.eye(len(p)) * 1e9
        assert d.min() >= 2 * sc.swarm.body_radius
        assert np.all(w.free_mask(p, sc.swarm.body_radius))


def test_agent_rescaling_fits():
    sc = load_scenario("ch4-six")
    big = with_agent_count(sc, 300)
    assert big.swarm.count == 300 and big.swarm.start.disc.radius > sc.swarm.start.disc.radius
    p = start_positions(big, World(big), np.random.default_rng(0))
    assert len(p) == 300


def test_start_region_too_small(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["swarm"]["count"] = 500
    with pytest.raises(ScenarioError, match="swarm.start.disc"):
        Simulation(parse_scenario(d), "apf").run()


def test_actuator_fault_stops_agents(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["faults"] = [{"at": 0.5, "kind": "actuator", "agents": [1]}, {"at": 0.0, "kind": "sensor", "count": 2}]
    res = Simulation(parse_scenario(d), "apf", seed=0).run()
    pos = res.frames["positions"]
    t = res.frames["t"]
    after = t > 0.6
    assert np.ptp(pos[after, 1], axis=0).max() < 1e-6  # agent 1 no longer moves
    assert res.summary["failed_agents"] == 1
    kinds = [(e["kind"], e["fault"]) for e in res.events]
    assert ("fault_injected", "actuator") in kinds and ("fault_injected", "sensor") in kinds
    assert not res.frames["alive"][-1, 1]


def test_unknown_params_rejected(tiny_scenario_dict):
    d = copy.deepcopy(tiny_scenario_dict)
    d["controller"]["params"] = {"k_a": -1, "bogus": 3}
    with pytest.raises(ParameterError) as exc:
        Simulation(parse_scenario(d))
    assert any(p.startswith("controller.params.bogus: unknown parameter") for p in exc.value.problems)
    d["controller"]["params"] = {"k_a": -1}
    with pytest.raises(ParameterError) as exc:
        Simulation(parse_scenario(d))
    assert exc.value.problems == ["controller.params.k_a: must be >= 0, got -1"]
    d["controller"] = {"kind": "nope"}
    with pytest.raises(ScenarioError, match="controller.kind"):
        Simulation(parse_scenario(d))


class _Still(Strategy):
    name = "still"

    def __init__(self, *, bad: bool = False):
        self.bad = bad

    def plan(self, obs: Observation) -> Plan:
        return Plan([], np.zeros(obs.n, int), obs.positions.copy(), np.array([-1]))

    def act(self, obs, plan):
        out = np.zeros((obs.n, 2))
        if self.bad:
            out[0, 0] = np.nan
        return out


def test_user_registered_strategy(tiny_scenario_dict):
    strategies.register("test-still", _Still, overwrite=True)
    sc = parse_scenario(tiny_scenario_dict)
    res = Simulation(sc, "test-still").run()
    assert res.summary["path_length_mean"] == 0.0
    with pytest.raises(SimulationError, match="non-finite"):
        Simulation(sc, _Still(bad=True)).run()


def test_pair_sum_matches_loop():
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 10, (80, 2))
    i, j = neighbor_pairs(x, 2.0)
    vec = x[i] - x[j]
    fast = pair_sum(len(x), i, j, vec)
    slow = np.zeros_like(x)
    for a in range(len(x)):
        for b in range(len(x)):
            if a != b and np.linalg.norm(x[a] - x[b]) <= 2.0:
                slow[a] += x[a] - x[b]
    np.testing.assert_allclose(fast, slow, atol=1e-9)


def test_apf_vectorised_matches_loop():
    from swarmshape.control.apf import apf_control

    rng = np.random.default_rng(3)
    n, m = 12, 8
    x = rng.uniform(0, 6, (n, 2))
    v = rng.normal(0, 0.3, (n, 2))
    hits = x[:, None, :] + rng.uniform(0.3, 2, (n, m, 1)) * rng.normal(size=(n, m, 2))
    hits[rng.random((n, m)) < 0.5] = np.nan
    alive = np.ones(n, bool)
    T = np.array([20.0, 20.0])
    kw = dict(k_a=1.0, k_v=0.5, k_r=4.0, k_oa=10.0, k_g=2.0, delta=4.0, r_s=1.0, goal_speed=0.7,
              goal_slow_radius=3.0, neighbor_radius=50.0, oa_range=50.0)
    u = apf_control(x, v, alive, hits, T, **kw)
    xbar = x.mean(axis=0)
    for i in range(n):
        nb = [j for j in range(n) if j != i]
        vbar = np.mean([v[j] for j in nb], axis=0)
        ua = kw["k_a"] * (x[i] - xbar) + kw["k_v"] * (v[i] - vbar)
        ur = sum(kw["k_r"] * np.exp(-np.sum((x[i] - x[j]) ** 2) / 4.0) * (x[i] - x[j]) for j in nb)
        uoa = np.zeros(2)
        best, normal = np.inf, None
        for k in range(m):
            if np.isnan(hits[i, k, 0]):
                continue
            rel = x[i] - hits[i, k]
            d = np.linalg.norm(rel)
            uoa += kw["k_oa"] * np.exp(-d * d) * rel / d
            if d < best:
                best, normal = d, rel / d
        g = T - x[i]
        gd = np.linalg.norm(g)
        vdes = g / gd * 0.7 * min(1, gd / 3.0)
        if normal is not None and vdes @ normal < 0:
            vdes = vdes - (vdes @ normal) * normal
        ug = kw["k_g"] * (vdes - v[i])
        np.testing.assert_allclose(u[i], -ua + ur + uoa + ug, atol=1e-9)


def test_a_large_swarm_s_attraction_falls_as_one_over_its_size():
    from swarmshape.control.apf import apf_terms, attraction_scale

    rng = np.random.default_rng(5)
    kw = dict(k_g=2.0, delta=4.0, r_s=1.0, goal_speed=0.7, goal_slow_radius=3.0, neighbor_radius=4.0,
              oa_range=3.0)

    def terms(n, full, groups=None):
        x = np.random.default_rng(n).uniform(0, 30, (n, 2))
        hits = np.full((n, 4, 2), np.nan)
        return x, apf_terms(x, np.zeros((n, 2)), np.ones(n, bool), hits, np.array([40.0, 40.0]), **kw,
                            groups=groups, full_attraction=full)

    _, small = terms(50, 50)  # up to 50 agents: Eq. 3.3 as printed, to the bit
    _, printed = terms(50, None)
    assert np.array_equal(small["A"], printed["A"])
    x, big = terms(200, 50)
    _, big_printed = terms(200, None)
    assert np.array_equal(big["A"], 0.25 * big_printed["A"])  # 50 / 200
    assert np.array_equal(big["G"], big_printed["G"]) and np.array_equal(big["R"], big_printed["R"])
    # per swarm of a batch: a 100-agent world at half, a 30-agent one in full
    groups = np.repeat([0, 1], [100, 30])
    alive = np.arange(130)
    scale = attraction_scale(alive, groups, 50)
    assert scale.shape == (130, 1)
    assert np.all(scale[:100] == 0.5) and np.all(scale[100:] == 1.0)
    assert attraction_scale(alive[:40], None, 50) is None and attraction_scale(alive, None, None) is None
    assert attraction_scale(alive[rng.random(130) < 0.9], None, 50) < 1.0


@pytest.mark.parametrize("bad", [0, -3, 2.5, "many", True])
def test_attraction_agents_validated(bad):
    with pytest.raises(ParameterError, match="attraction_agents"):
        strategies.make("apf", {"attraction_agents": bad})


def test_neighbor_list_matches_fresh_query():
    from swarmshape.neighbors import NeighborList

    rng = np.random.default_rng(4)
    x = rng.uniform(0, 20, (300, 2))
    nl = NeighborList(1.5)
    for _ in range(30):
        x = x + rng.normal(0, 0.05, x.shape)
        i, j, diff, d2 = nl.pairs(x)
        fi, fj = neighbor_pairs(x, 1.5)
        assert set(zip(i.tolist(), j.tolist(), strict=True)) == set(zip(fi.tolist(), fj.tolist(), strict=True))
        np.testing.assert_allclose(d2, np.einsum("ij,ij->i", diff, diff))
    assert nl.rebuilds < 30


def test_pair_filter_kernels_agree_exactly():
    import swarmshape.neighbors as nb
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(5)
    x = rng.uniform(0, 20, (400, 2))
    i, j = neighbor_pairs(x, 2.0)
    ref = nb.filter_pairs(x, i, j, 1.5**2)
    impls = [nb.filter_pairs_loops] + ([nb._filter_compiled] if have_numba() else [])
    for impl in impls:
        got = impl(x, i, j, 1.5**2)
        assert all(np.array_equal(a, b) for a, b in zip(got, ref, strict=True))  # same pairs, order and bits
    empty = nb.filter_pairs_loops(x, i[:0], j[:0], 1.0)
    assert all(len(a) == 0 for a in empty)
    with pytest.raises(ValueError, match="kernel: must be one of"):
        nb.NeighborList(1.0, kernel="cuda")


def test_exp_decay_is_the_plain_expression():
    from swarmshape.arrays import exp_decay

    d2 = np.random.default_rng(2).uniform(0.0, 9.0, 1000)
    before = d2.copy()
    for scale in (0.125, 0.3, 2.0):
        assert np.array_equal(exp_decay(d2, scale), np.exp(-d2 / scale))
    assert np.array_equal(d2, before)  # the input is left as it was


def _loop_twin(fn):
    """``fn`` as a plain-Python kernel with the ``.parallel`` entry point of ``accel.njit_parallel``."""
    def call(*args):
        return fn(*args)

    call.parallel = call
    return call


@pytest.mark.parametrize("crowd", [2.0, 0.25], ids=["spread", "hemmed-in"])
def test_separation_kernels_agree_exactly(crowd, monkeypatch):
    """The agent-by-agent sweeps (plain loops, compiled serial and threaded) give the pair-ordered numbers."""
    import swarmshape.control.safety as safety
    from swarmshape import accel
    from swarmshape.neighbors import NeighborList, pair_ends_by_agent, pair_ends_by_agent_loops

    rng = np.random.default_rng(6)
    n = 300
    x = rng.uniform(0, np.sqrt(n) * crowd, (n, 2))
    u = rng.normal(0, 1.0, (n, 2))
    u[rng.random(n) < 0.2] = -0.0  # signed zeros are kept as the numpy expression keeps them
    v = rng.normal(0, 0.5, (n, 2))
    ref = safety.separate_agents(x, u, v, 0.23, 10.0, NeighborList(0.6, kernel="numpy"))

    def agent_by_agent():
        nl = NeighborList(0.6, kernel="numpy")
        nl.force_kernel("numba")  # route through the agent-by-agent entry points
        return safety.separate_agents(x, u, v, 0.23, 10.0, nl)

    runs = []
    if accel.have_numba():
        before = accel.threads()
        for count in (1, 2):
            accel.set_threads(count)
            monkeypatch.setattr(safety, "PARALLEL_ENDS", 1)  # threaded from the first pair
            runs.append(agent_by_agent())
            monkeypatch.setattr(safety, "PARALLEL_ENDS", 10**9)
            runs.append(agent_by_agent())
        accel.set_threads(before)
    for name in ("limits", "agent_sweeps", "agent_deadlock"):
        kernel = getattr(safety, f"_{name}_compiled")
        monkeypatch.setattr(safety, f"_{name}_compiled", _loop_twin(kernel.py_func))
    monkeypatch.setattr(safety, "_settle_compiled", safety.settle_signed_zeros)
    runs.append(agent_by_agent())
    for got in runs:
        assert np.array_equal(got, ref)
        assert np.array_equal(np.signbit(got), np.signbit(ref))
    # the hemmed-in crowd reaches the deadlock rule: some agent violates a limit in every sweep
    nl = NeighborList(0.6, kernel="numpy")
    i, j = nl.candidates(x)
    start, ends = pair_ends_by_agent_loops(n, i, j)
    assert all(np.array_equal(a, b) for a, b in zip((start, ends), pair_ends_by_agent(n, i, j), strict=True))
    nl.force_kernel("numba")
    limits = safety.PairLimits().compute(x, v, nl, 0.23, 10.0)
    used = np.empty(n, dtype=np.int64)
    safety.agent_sweeps_loops(u.copy(), limits.start_, limits.kept_, *limits.buffers_, 6, used)
    assert (used.max() == 6) == (crowd < 1.0)


def test_pair_ends_by_agent_by_hand():
    from swarmshape.neighbors import pair_ends_by_agent, pair_ends_by_agent_loops

    i, j = np.array([2, 0, 2, 1]), np.array([3, 2, 0, 3])
    for impl in (pair_ends_by_agent, pair_ends_by_agent_loops):
        start, ends = impl(4, i, j)
        # agent 0: i of pair 1, then j of pair 2; agent 2: i of pairs 0 and 2, then j of pair 1
        assert start.tolist() == [0, 2, 3, 6, 8]
        assert ends.tolist() == [1, 6, 3, 0, 2, 5, 4, 7]


def test_sensing_verlet_list_matches_fresh_world():
    from swarmshape.world import cast_rays, ray_angles

    sc = load_scenario("ch4-maze-80")
    w_cached, w_fresh = World(sc), World(sc)
    rng = np.random.default_rng(0)
    x = rng.uniform(1, 79, (400, 2))
    x = x[~w_fresh.inside_obstacle(x)]
    ang = ray_angles(np.zeros(len(x)), 8, np.pi / 4)
    for _ in range(15):
        x = x + rng.normal(0, 0.05, x.shape)
        a, _ = cast_rays(w_cached, x, ang, 5.0)
        w_fresh.clear_caches()
        b, _ = cast_rays(w_fresh, x, ang, 5.0)
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("mask", [False, True], ids=["all", "masked"])
def test_decay_pair_sum_kernels_agree_exactly(mask):
    import swarmshape.neighbors as nb
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(8)
    n = 500
    x = rng.uniform(0, 25, (n, 2))
    scale = rng.uniform(0.4, 1.2, n)
    m = rng.random(n) < 0.7 if mask else None
    ref = nb.decay_pair_sum(x, nb.NeighborList(3.0, kernel="numpy"), scale, 2.0, m)
    # the numpy path is Eq. 4.41 written out over all pairs
    d = x[:, None] - x[None]
    r = np.sqrt((d**2).sum(-1))
    w = 2.0 * np.exp(-r / (0.5 * (scale[:, None] + scale[None]))) * (r <= 3.0)
    np.fill_diagonal(w, 0.0)
    if m is not None:
        w = w * m[:, None] * m[None]
    np.testing.assert_allclose(ref, (w[..., None] * d).sum(1), atol=1e-10)
    saved = nb._decay_compiled, nb._sum_compiled
    impls = [(nb.decay_exponents_loops, nb.weighted_pair_sum_loops)]
    if have_numba():
        impls.append(saved)
    try:
        for dec, summ in impls:
            nb._decay_compiled, nb._sum_compiled = dec, summ
            nl = nb.NeighborList(3.0, kernel="numpy")
            nl.force_kernel("numba")  # route through the loop entry points
            assert np.array_equal(nb.decay_pair_sum(x, nl, scale, 2.0, m), ref)
    finally:
        nb._decay_compiled, nb._sum_compiled = saved


def test_usable_readings_give_the_same_pooled_points():
    import dataclasses

    from swarmshape.control import Observation
    from swarmshape.control.pooling import pooled_points, usable_readings

    rng = np.random.default_rng(2)
    n, m = 200, 8
    x = rng.uniform(0, 30, (n, 2))
    ranges = np.where(rng.random((n, m)) < 0.5, rng.uniform(0.5, 6.0, (n, m)), np.inf)
    hits = x[:, None] + rng.normal(0, 3.0, (n, m, 2))
    hits[:20, :, :] = x[rng.integers(0, n, 20)][:, None] + 0.1  # readings eclipsed by an agent
    hits[~np.isfinite(ranges)] = np.nan
    obs = Observation(t=0.0, positions=x, velocities=np.zeros((n, 2)), headings=np.zeros(n),
                      alive=np.ones(n, bool), ranges=ranges, hit_points=hits, targets=np.zeros((1, 2)))
    cached = dataclasses.replace(obs, usable=usable_readings(obs, (2.0, 5.0), 0.5))
    for members in (np.ones(n, bool), rng.random(n) < 0.4, np.zeros(n, bool)):
        ref = pooled_points(obs, members, (2.0, 5.0), 0.5)
        assert np.array_equal(pooled_points(cached, members, (2.0, 5.0), 0.5), ref)
        # other thresholds than the cached ones are computed afresh
        assert np.array_equal(pooled_points(cached, members, (1.0, 5.0), 0.5),
                              pooled_points(obs, members, (1.0, 5.0), 0.5))
    assert len(pooled_points(obs, np.ones(n, bool), (2.0, 5.0), 0.5)) < int(((ranges >= 2) & (ranges <= 5)).sum())


@pytest.mark.parametrize("scenario", ["ch6-split-rejoin-40", "ch6-dynamic-targets", "ch4-maze-80"])
def test_compiled_and_numpy_kernels_give_the_same_run(scenario, monkeypatch):
    """The compiled kernels are bit-identical to their numpy twins over a whole run."""
    from swarmshape.accel import have_numba

    if not have_numba():
        pytest.skip("numba not installed: only the numpy kernels exist")
    sc = load_scenario(scenario, ["run.max_time=12"])
    fast = Simulation(sc, seed=3).run()
    monkeypatch.setenv("SWARMSHAPE_NO_NUMBA", "1")
    assert not have_numba()
    slow = Simulation(sc, seed=3).run()
    assert np.array_equal(fast.frames["positions"], slow.frames["positions"])
    assert fast.summary["agent_collisions"] == slow.summary["agent_collisions"]
    assert [e["kind"] for e in fast.events] == [e["kind"] for e in slow.events]


def test_small_kernels_agree_exactly():
    import swarmshape.neighbors as nb
    import swarmshape.regions.ellipse as ell
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(11)
    for _ in range(20):
        p = rng.normal(0, 30, (int(rng.integers(17, 2000)), 2))
        c = rng.normal(0, 10, 2)
        a, b = rng.uniform(0.5, 40, 2)
        th = float(rng.uniform(-7, 7))
        ref = ell.normalized_radius_numpy(p, c, a, b, th)
        got = ell.normalized_radius_loops(p, c[0], c[1], float(np.cos(th)), float(np.sin(th)), a, b)
        assert np.array_equal(got, ref)
        assert np.array_equal(ell.normalized_radius(p, c, a, b, th), ref)
        q = p + rng.normal(0, 0.1, p.shape)
        d = q - p
        assert nb.max_moved2_loops(q, p) == float(np.max(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]))
    assert nb.max_moved2_loops(np.zeros((0, 2)), np.zeros((0, 2))) == 0.0
    if have_numba():
        assert nb._moved_compiled(q, p) == nb.max_moved2_loops(q, p)


def test_obstacle_limit_kernels_agree_exactly(monkeypatch):
    import swarmshape.control.safety as safety
    from swarmshape.accel import have_numba

    rng = np.random.default_rng(12)
    n, m = 400, 8
    x = rng.uniform(0, 40, (n, 2))
    u = rng.normal(0, 1.5, (n, 2))
    hits = x[:, None] + rng.normal(0, 1.2, (n, m, 2))
    hits[rng.random((n, m)) < 0.6] = np.nan  # most rays read nothing
    monkeypatch.setattr(safety, "have_numba", lambda: False)
    ref = safety.keep_off_obstacles(x, u, hits, 0.8, 10.0)
    assert not np.array_equal(ref, u)  # the limits acted
    got = safety.obstacle_limits_loops(x, u.copy(), hits, 0.8, 10.0)
    assert np.array_equal(got, ref)
    if have_numba():
        monkeypatch.setattr(safety, "have_numba", lambda: True)
        assert np.array_equal(safety.keep_off_obstacles(x, u, hits, 0.8, 10.0), ref)


def test_readings_within_agrees_with_the_row_minimum():
    import swarmshape.control.ellipse as ell

    rng = np.random.default_rng(13)
    r = np.where(rng.random((500, 8)) < 0.3, rng.uniform(0, 5, (500, 8)), np.inf)
    ref = np.min(r, axis=1, initial=np.inf) <= 0.65
    assert ref.any() and not ref.all()
    assert np.array_equal(ell.readings_within_loops(r, 0.65), ref)
    assert np.array_equal(ell.readings_within(r, 0.65), ref)


def test_region_terms_kernel_agrees_exactly():
    import swarmshape.control.ellipse as ell

    rng = np.random.default_rng(16)
    me = rng.normal(0, 5, (3000, 2))
    me[:3] = 0.0
    q = rng.uniform(0, 2, 3000)
    ref = -0.4 * me
    ref -= ell._boundary_term(me, q, 3.0, 7.5)
    assert np.array_equal(ell.region_terms_loops(me, q, 0.4, 3.0, 7.5), ref)


@pytest.mark.parametrize("kernel", ["numpy", "auto"])
def test_a_deadlocked_agent_does_not_creep_into_a_neighbour(kernel):
    """Two neighbours press on agent 0 from below; its creep away from them may not close on agent 3 above."""
    from swarmshape.control import safety
    from swarmshape.neighbors import NeighborList

    dmin, gamma = 0.46, 10.0
    c, s = np.cos(np.radians(60)), np.sin(np.radians(60))
    x = np.array([[0.0, 0.0], [0.45 * c, -0.45 * s], [-0.45 * c, -0.45 * s], [0.0, 0.462]])
    toward = -x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-9)
    v = np.zeros((4, 2))
    v[1:3] = 0.3 * toward[1:3]  # the two below move in on agent 0 (they do not comply)
    u = np.zeros((4, 2))
    out = safety.separate_agents(x, u, v, dmin, gamma, NeighborList(1.0, kernel=kernel), sweeps=6)
    n = (x[0] - x[3]) / np.linalg.norm(x[0] - x[3])  # from agent 3 to agent 0
    own_approach = -float(out[0] @ n)
    allowed = max(gamma * (np.linalg.norm(x[0] - x[3]) - dmin), 0.0)
    assert own_approach <= allowed + 1e-12
