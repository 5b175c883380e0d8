"""``swarmshape bench``: the bench worlds, the phase split of a step, the command's table and its errors."""

from __future__ import annotations

import numpy as np
import pytest

from swarmshape.bench import R_S, bench_case, bench_scenario
from swarmshape.cli import main
from swarmshape.config import parse_scenario
from swarmshape.runtime import PHASES, Mission
from swarmshape.sim import make_strategy


@pytest.mark.parametrize("start", ["dense", "sparse"])
def test_bench_worlds_are_valid_scenarios_with_sixty_obstacles_and_eight_rays(start):
    sc = parse_scenario(bench_scenario(300, start))
    assert sc.swarm.count == 300 and sc.sensors.count == 8
    assert len(sc.obstacles) == 61  # 60 static polygons and a moving one


def test_a_dense_start_is_a_disc_packed_at_the_repulsion_radius():
    pts = np.asarray(bench_scenario(200, "dense")["swarm"]["start"]["positions"])
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts)) * 1e9
    assert d.min() == pytest.approx(R_S, rel=1e-3)
    r = np.linalg.norm(pts - pts.mean(axis=0), axis=1)
    assert r.max() < R_S * np.sqrt(200 / 0.9) / 2 + 2 * R_S  # a disc, not a line


def test_the_phases_of_a_step_add_up_to_its_time():
    row = bench_case("apf", 50, "dense", steps=10)
    phases = sum(row[f"{p}_ms"] for p in PHASES)
    assert row["steps"] == 10 and 0.7 * row["ms_per_step"] <= phases <= row["ms_per_step"] * 1.001
    assert row["agent_steps_per_s"] > 0


def test_a_missions_phase_times_start_at_zero_and_grow_with_its_steps():
    sc = parse_scenario(bench_scenario(20, "sparse"))
    m = Mission.from_scenario(sc, make_strategy(sc, "ellipse"))
    m.reset(0)
    assert set(m.phase_times) == set(PHASES) and all(v == 0 for v in m.phase_times.values())
    for _ in range(6):
        m.step()
    t = m.phase_times
    assert t["plan"] > 0 and t["sense"] > 0 and t["plant"] > 0 and t["record"] > 0


def test_the_bench_command_prints_a_row_per_case_and_names_bad_options(capsys):
    assert main(["bench", "--strategies", "apf", "--agents", "30", "--start", "sparse", "--steps", "3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("| strategy | start | N | ms/step | sense") and len(lines) == 3
    assert lines[2].startswith("| apf | sparse | 30 |")
    for bad, field in ((["--strategies", "nope"], "--strategies"), (["--agents", "0"], "--agents"),
                       (["--steps", "0"], "--steps"), (["--threads", "0"], "--threads")):
        assert main(["bench", *bad]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(field)


def test_threads_option_sets_the_kernels_thread_count(capsys):
    from swarmshape import accel

    before = accel.threads()
    try:
        assert main(["bench", "--strategies", "apf", "--agents", "20", "--start", "sparse", "--steps", "1",
                     "--threads", "1"]) == 0
        row = capsys.readouterr().out.strip().splitlines()[-1].split("|")
        assert row[-3].strip() == "1" and accel.threads() == 1  # the threads column
        assert main(["run", "ch3-open-40", "--threads", "0", "--out", "/nonexistent/never"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("--threads")
    finally:
        accel.set_threads(before)


def test_bench_worlds_step_as_one_batch(capsys):
    assert main(["bench", "--strategies", "apf", "--agents", "8", "--start", "sparse", "--steps", "3",
                 "--worlds", "3"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[2].startswith("| apf × 3 worlds | sparse | 8 |")
    assert main(["bench", "--strategies", "ellipse", "--worlds", "2"]) == 2
    assert capsys.readouterr().err.strip().startswith("--worlds: ellipse cannot run as a batch")
    assert main(["bench", "--worlds", "0"]) == 2
