"""``swarmshape sweep --backend ray``: the local backend's table from a local Ray (``ray.init(num_cpus=2)``)."""

from __future__ import annotations

import pandas as pd
import pytest
import yaml

from swarmshape.cli import main, progress_bar
from swarmshape.experiments import load_sweep_spec, run_sweep

ray = pytest.importorskip("ray")

#: Columns measured on the wall clock (differ run to run and backend to backend).
WALL = ("wall_time",)


def _spec(tmp_path, tiny, name: str, agents=(3, 4), **extra) -> str:
    sc = tmp_path / "tiny.yaml"
    sc.write_text(yaml.safe_dump(tiny))
    spec = {"scenarios": [str(sc)], "agents": list(agents), "seeds": 2, "workers": 2, "set": {"run.max_time": 1.0},
            "out": str(tmp_path / f"{name}.parquet"), **extra}
    p = tmp_path / f"{name}.yaml"
    p.write_text(yaml.safe_dump(spec))
    return str(p)


def _table(df: pd.DataFrame) -> pd.DataFrame:
    keep = [c for c in df.columns if c not in WALL]
    return df[keep].sort_values(["scenario", "strategy", "agents", "seed"]).reset_index(drop=True)


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_a_ray_sweep_gives_the_local_table_resumes_and_records_failures(tmp_path, tiny_scenario_dict, local_ray):
    tiny_scenario_dict["arena"] = {"width": 12, "height": 12}
    tiny_scenario_dict["targets"] = [[10, 10]]
    tiny_scenario_dict["obstacles"] = []
    local = run_sweep(load_sweep_spec(_spec(tmp_path, tiny_scenario_dict, "local", agents=(3, 3000))))
    seen = []
    spec = load_sweep_spec(_spec(tmp_path, tiny_scenario_dict, "ray", agents=(3, 3000)))
    remote = run_sweep(spec, backend="ray", on_row=lambda row, k, total: seen.append((k, total)))
    assert seen[-1] == (4, 4)
    pd.testing.assert_frame_equal(_table(local), _table(remote), check_like=True)
    assert (remote["status"] == "error").sum() == 2  # 3000 agents do not fit: recorded, the sweep went on
    assert remote.loc[remote["status"] == "error", "error"].str.contains("swarm.start").all()
    again = []
    run_sweep(spec, backend="ray", on_row=lambda row, k, total: again.append(k))
    assert again == []  # resumed: every cell is in the table
    rerun = []
    run_sweep(spec, backend="ray", retry_failed=True, on_row=lambda row, k, total: rerun.append(row["agents"]))
    assert rerun == [3000, 3000]


def test_a_batched_ray_sweep_gives_the_batched_local_table(tmp_path, tiny_scenario_dict, local_ray):
    """``batch: 2``: each unit of two cells is one Ray task; the table is the local backend's."""
    tiny_scenario_dict["arena"] = {"width": 12, "height": 12}
    tiny_scenario_dict["targets"] = [[10, 10]]
    tiny_scenario_dict["obstacles"] = []
    extra = {"strategies": ["apf"], "batch": 2}
    local = run_sweep(load_sweep_spec(_spec(tmp_path, tiny_scenario_dict, "blocal", **extra)))
    remote = run_sweep(load_sweep_spec(_spec(tmp_path, tiny_scenario_dict, "bray", **extra)), backend="ray")
    assert (remote["status"] == "ok").all() and (remote["batch_size"] == 2).all()
    pd.testing.assert_frame_equal(_table(local), _table(remote), check_like=True)


def test_the_sweep_command_runs_on_ray_with_a_progress_bar(tmp_path, tiny_scenario_dict, local_ray, capsys):
    assert main(["sweep", _spec(tmp_path, tiny_scenario_dict, "cli"), "--backend", "ray"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("[#####") and "1/4 cells" in out[0]
    assert out[-2].startswith("[####################] 4/4 cells")
    assert out[-1].startswith("4 cells in")
    assert main(["sweep", _spec(tmp_path, tiny_scenario_dict, "cli2"), "--address", "auto"]) == 2
    assert "--address: only with --backend ray" in capsys.readouterr().err


def test_progress_bar_counts_cells_failures_and_time_left():
    assert progress_bar(0, 4, 0.0) == "[--------------------] 0/4 cells, 0 s"
    assert progress_bar(1, 4, 10.0, failed=1) == "[#####---------------] 1/4 cells, 1 failed, 10 s, ETA 30 s"
    assert progress_bar(4, 4, 40.0) == "[####################] 4/4 cells, 40 s"


@pytest.mark.parametrize("address, message", [("127.0.0.1:1", "nothing answers at 127.0.0.1:1"),
                                              ("nohost", "expected auto or HOST:PORT")])
def test_an_address_where_no_cluster_answers_is_one_line(tmp_path, tiny_scenario_dict, capsys, address, message):
    assert main(["sweep", _spec(tmp_path, tiny_scenario_dict, "bad"), "--backend", "ray", "--address", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("--address:") and message in err[0]
