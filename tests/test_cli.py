import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import yaml

from swarmshape import load_run
from swarmshape.cli import main
from swarmshape.record import RUN_FILES

SUMMARY_CONTRACT_KEYS = {
    "scenario", "strategy", "agents", "seed", "success", "reached_fraction", "mission_time", "steps",
    "wall_time", "obstacle_collisions", "agent_collisions", "min_agent_distance",
    "structural_density_mean", "tvi", "path_length_mean", "failed_agents", "splits", "merges",
}


def write(tmp_path, data, name="s.yaml"):
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data))
    return p


def test_run_writes_every_file(tmp_path, tiny_scenario_dict, capsys):
    f = write(tmp_path, tiny_scenario_dict)
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out), "--quiet", "--seed", "2"]) == 0
    for name in RUN_FILES + ("trajectory.png", "metrics.png"):
        assert (out / name).is_file(), name
    s = json.loads((out / "summary.json").read_text())
    assert SUMMARY_CONTRACT_KEYS <= set(s)
    assert s["seed"] == 2
    ts = pd.read_parquet(out / "timeseries.parquet")
    assert {"t", "structural_density_6_25", "cohesion_index", "region_area"} <= set(ts.columns)
    with np.load(out / "trajectory.npz") as z:
        assert z["positions"].dtype == np.float32 and z["alive"].dtype == bool
    res = load_run(out)
    assert res.summary == s
    assert "success" in capsys.readouterr().out


def test_run_identical_summaries(tmp_path, tiny_scenario_dict):
    f = write(tmp_path, tiny_scenario_dict)
    outs = []
    for k in range(2):
        assert main(["run", str(f), "--out", str(tmp_path / f"r{k}"), "--quiet", "--no-plot"]) == 0
        s = json.loads((tmp_path / f"r{k}" / "summary.json").read_text())
        s.pop("wall_time")
        outs.append(s)
    assert outs[0] == outs[1]


def test_validate_names_every_broken_field(tmp_path, tiny_scenario_dict, capsys):
    d = dict(tiny_scenario_dict)
    d["swarm"] = dict(d["swarm"], count=0, dynamics="hover")
    d["arena"] = {"width": 0, "height": 10}
    f = write(tmp_path, d)
    assert main(["validate", str(f)]) == 2
    err = capsys.readouterr().err
    assert "swarm.count: must be >= 1, got 0" in err
    assert "swarm.dynamics:" in err and "arena.width: must be > 0, got 0" in err
    assert "Traceback" not in err


def test_bad_input_writes_nothing(tmp_path, tiny_scenario_dict, capsys):
    f = write(tmp_path, tiny_scenario_dict)
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out), "--set", "swarm.count=0", "--quiet"]) == 2
    assert main(["run", str(f), "--out", str(out), "--set", "controller.params.bogus=1", "--quiet"]) == 2
    assert main(["run", str(f), "--out", str(out), "--strategy", "nope", "--quiet"]) == 2
    assert main(["run", str(f), "--out", str(out), "--agents", "0", "--quiet"]) == 2
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [f]
    err = capsys.readouterr().err
    assert "swarm.count: must be >= 1, got 0" in err and "controller.params.bogus" in err


def test_out_refuses_foreign_directory(tmp_path, tiny_scenario_dict):
    f = write(tmp_path, tiny_scenario_dict)
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["run", str(f), "--out", str(foreign), "--quiet", "--no-plot"]) == 2
    assert (foreign / "notes.txt").read_text() == "keep me"


def test_agents_and_max_time(tmp_path, tiny_scenario_dict):
    f = write(tmp_path, tiny_scenario_dict)
    out = tmp_path / "run"
    assert main(["run", str(f), "--out", str(out), "--agents", "9", "--max-time", "1", "--quiet", "--no-plot"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["agents"] == 9 and s["steps"] == 20


def test_scenarios_and_strategies_listing(capsys):
    assert main(["scenarios"]) == 0
    assert "ch3-open-40" in capsys.readouterr().out
    assert main(["strategies"]) == 0
    out = capsys.readouterr().out
    assert "apf" in out and "split_merge" in out
    assert main(["tuners"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in ("pso", "bfo", "bgpso", "psoabg", "bat"))


def test_console_script_entry_point(tmp_path):
    r = subprocess.run([sys.executable, "-m", "swarmshape.cli", "validate", "ch4-six"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.slow
def test_demo_command(tmp_path):
    assert main(["demo", "--out", str(tmp_path / "demo"), "--quiet"]) == 0
    assert (tmp_path / "demo" / "trajectory.png").is_file()


def test_animation_gif(tmp_path, tiny_scenario_dict):
    from swarmshape import Simulation, parse_scenario

    res = Simulation(parse_scenario(tiny_scenario_dict), "apf", seed=0).run()
    path = tmp_path / "a.gif"
    res.animate(path, frames=4, dpi=40)
    assert path.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
