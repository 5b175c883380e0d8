import os

import pandas as pd
import pytest
import yaml

from swarmshape.cli import main
from swarmshape.errors import ScenarioError
from swarmshape.experiments import describe, load_sweep_spec, run_sweep, stats_table


def spec_file(tmp_path, tiny_scenario_dict, **extra):
    sc = tmp_path / "tiny.yaml"
    sc.write_text(yaml.safe_dump(tiny_scenario_dict))
    spec = {"scenarios": [str(sc)], "agents": [3, 4], "seeds": 2, "workers": 1, "set": {"run.max_time": 1.0}}
    spec.update(extra)
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(spec))
    return p


def test_sweep_table_and_resume(tmp_path, tiny_scenario_dict):
    p = spec_file(tmp_path, tiny_scenario_dict)
    spec = load_sweep_spec(p)
    df = run_sweep(spec)
    assert len(df) == 4 and set(df["status"]) == {"ok"}
    assert sorted(df["agents"].tolist()) == [3, 3, 4, 4]
    table = pd.read_parquet(spec.out)
    assert len(table) == 4
    calls = []
    df2 = run_sweep(spec, on_row=lambda *a: calls.append(a))
    assert calls == [] and len(df2) == 4  # finished cells are skipped


def test_failing_cell_recorded(tmp_path, tiny_scenario_dict):
    # 3000 agents do not fit a 12 x 12 arena: those cells fail, the others run
    p = spec_file(tmp_path, tiny_scenario_dict, agents=[3, 3000])
    tiny = tmp_path / "tiny.yaml"
    t = yaml.safe_load(tiny.read_text())
    t["arena"] = {"width": 12, "height": 12}
    t["targets"] = [[10, 10]]
    t["obstacles"] = []
    tiny.write_text(yaml.safe_dump(t))
    df = run_sweep(load_sweep_spec(p))
    assert (df["status"] == "error").sum() == 2 and (df["status"] == "ok").sum() == 2
    assert df.loc[df["status"] == "error", "error"].str.contains("swarm.start").all()


def test_parallel_sweep(tmp_path, tiny_scenario_dict):
    p = spec_file(tmp_path, tiny_scenario_dict, workers=2)
    df = run_sweep(load_sweep_spec(p))
    assert len(df) == 4 and set(df["status"]) == {"ok"}


def test_bad_spec(tmp_path, tiny_scenario_dict):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"scenarios": [], "seeds": -1, "bogus": 1}))
    with pytest.raises(ScenarioError) as exc:
        load_sweep_spec(p)
    text = "\n".join(exc.value.problems)
    assert "bogus: unknown key" in text and "seeds:" in text and "scenarios:" in text


def test_describe():
    d = describe([1, 2, 3, 4, 5])
    assert d["mean"] == 3 and d["median"] == 3 and d["min"] == 1 and d["max"] == 5
    assert d["q1"] == 2 and d["q3"] == 4 and d["iqr"] == 2
    assert d["std"] == pytest.approx(1.5811388) and d["cov"] == pytest.approx(1.5811388 / 3)


def test_stats_cli(tmp_path, tiny_scenario_dict, capsys):
    p = spec_file(tmp_path, tiny_scenario_dict)
    assert main(["sweep", str(p), "--quiet"]) == 0
    out = p.with_suffix(".parquet")
    assert main(["stats", str(out), "--metric", "wall_time,path_length_mean"]) == 0
    text = capsys.readouterr().out
    for col in ("mean", "std", "cov", "q1", "q3", "iqr", "median", "max", "min"):
        assert col in text
    table = stats_table(pd.read_parquet(out), metrics=["path_length_mean"])
    assert len(table) == 2  # two agent counts
    assert main(["stats", str(out), "--metric", "nope"]) == 2


def test_sweep_workers_start_with_one_blas_thread(monkeypatch):
    # a BLAS threading inside each of the pool's per-core workers oversubscribes the cores
    from concurrent.futures import ProcessPoolExecutor

    from swarmshape.experiments import _single_threaded_workers

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "3")  # the user's own setting is kept
    with _single_threaded_workers() as ctx, ProcessPoolExecutor(max_workers=1, mp_context=ctx) as pool:
        seen = pool.submit(os.getenv, "OPENBLAS_NUM_THREADS").result()
        mkl = pool.submit(os.getenv, "MKL_NUM_THREADS").result()
    assert (seen, mkl) == ("1", "3")
    assert "OPENBLAS_NUM_THREADS" not in os.environ and os.environ["MKL_NUM_THREADS"] == "3"


def test_sweep_params_reach_every_strategy(tmp_path, tiny_scenario_dict):
    p = spec_file(tmp_path, tiny_scenario_dict, strategies=["apf", "ellipse"], agents=[3], seeds=1,
                  params={"route": False})
    spec = load_sweep_spec(p)
    assert spec.params == {"route": False}
    df = run_sweep(spec)
    assert set(df["status"]) == {"ok"} and len(df) == 2
    assert "route_fields" not in df or df["route_fields"].isna().all()  # no shared map was built
    on = run_sweep(load_sweep_spec(spec_file(tmp_path, tiny_scenario_dict, strategies=["apf", "ellipse"],
                                             agents=[3], seeds=1, out="on.parquet")))
    assert (on["map_updates"] > 0).all()


def test_sweep_params_are_checked_against_each_strategy(tmp_path, tiny_scenario_dict):
    p = spec_file(tmp_path, tiny_scenario_dict, strategies=["apf", "gathering"], params={"route": "sometimes"})
    with pytest.raises(ScenarioError) as exc:
        load_sweep_spec(p)
    text = "\n".join(exc.value.problems)
    assert "params.route: must be true, false or a mapping" in text and "(apf)" in text
    assert "params.route: unknown parameter for 'gathering'" in text
    bad = spec_file(tmp_path, tiny_scenario_dict, params=[1])
    with pytest.raises(ScenarioError, match="params: must be a mapping"):
        load_sweep_spec(bad)


def test_sweep_param_option_runs_the_spec_with_other_strategy_params(tmp_path, tiny_scenario_dict, capsys):
    p = spec_file(tmp_path, tiny_scenario_dict, strategies=["ellipse"], agents=[3], seeds=1, params={"route": False})
    out = tmp_path / "on.parquet"
    assert main(["sweep", str(p), "--quiet", "--param", "route=true", "--out", str(out)]) == 0
    assert (pd.read_parquet(out)["map_updates"] > 0).all()
    capsys.readouterr()
    assert main(["sweep", str(p), "--quiet", "--param", "route=true"]) == 2  # its own table holds route: false
    assert main(["sweep", str(p), "--param", "route=sometimes", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--param: needs --out" in err and "route: must be true, false or a mapping" in err
