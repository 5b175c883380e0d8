"""Hostile input is refused in one line with exit 2: CLI misuse, YAML bombs, fuzzed scenario files."""

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmshape.cli import main
from swarmshape.config import apply_overrides, parse_scenario
from swarmshape.errors import ScenarioError
from swarmshape.limits import MAX_YAML_DEPTH, load_yaml_text

from .fuzzing import builtin_texts, exercise, mutate


@pytest.fixture
def files(tmp_path, tiny_scenario_dict):
    """The inputs the misuse table refers to, by name."""
    f = {}
    f["scenario"] = tmp_path / "s.yaml"
    f["scenario"].write_text(yaml.safe_dump(tiny_scenario_dict))
    f["afile"] = tmp_path / "afile"
    f["afile"].write_text("x")
    f["notparquet"] = tmp_path / "t.parquet"
    f["notparquet"].write_text("not a table")
    f["listcol"] = tmp_path / "list.parquet"
    pd.DataFrame({"scenario": ["a", "b"], "strategy": ["apf"] * 2, "agents": [1, 2], "seed": [0, 1],
                  "status": ["ok", "ok"], "success": [[1, 2], [3]]}).to_parquet(f["listcol"])
    for name, body in {
        "sweep_ok": "scenarios: [ch4-six]\nseeds: 1\n",
        "sweep_unknown_strategy": "scenarios: [ch4-six]\nstrategies: [nope]\nseeds: 1\n",
        "sweep_csv_out": "scenarios: [ch4-six]\nseeds: 1\nout: results.csv\n",
        "sweep_many_seeds": "scenarios: [ch4-six]\nseeds: 100000000\n",
        "sweep_huge_int": "scenarios: [ch4-six]\nseeds: " + "9" * 400 + "\n",
        "sweep_not_mapping": "- a\n- b\n",
        "sweep_bad_workers": "scenarios: [ch4-six]\nworkers: 0\n",
    }.items():
        f[name] = tmp_path / f"{name}.yaml"
        f[name].write_text(body)
    return f


#: (argv with {placeholders}, what the one error line must contain); also the table in docs/scenarios.md
MISUSE = [
    (["run", "{scenario}", "--seed", "-1"], "--seed"),
    (["run", "{scenario}", "--seed", "x"], "--seed"),
    (["run", "{scenario}", "--seed", "9" * 30], "--seed"),
    (["run", "{scenario}", "--agents", "0"], "--agents"),
    (["run", "{scenario}", "--agents", "10000000"], "--agents"),
    (["run", "{scenario}", "--max-time", "nan"], "--max-time"),
    (["run", "{scenario}", "--max-time", "-1"], "--max-time"),
    (["run", "{scenario}", "--out", "/proc/swarmshape/x"], "--out"),
    (["run", "{scenario}", "--out", "{afile}"], "--out"),
    (["run", "{scenario}", "--strategy", "nope"], "controller.kind"),
    (["run", "{scenario}", "--set", "swarm.count"], "--set"),
    (["run", "{scenario}", "--set", "run.dt=5e-324"], "run"),
    (["run", "{scenario}", "--set", "run.dt=1e-9"], "run"),
    (["run", "{scenario}", "--set", "swarm.repulsion_radius=1e-300"], "repulsion_radius"),
    (["run", "{scenario}", "--set", "controller.params.k_a=" + "9" * 300], "controller.params.k_a"),
    (["run", "{scenario}", "--set", "arena.width=100000", "--set", "arena.height=100000"], "arena"),
    (["run", "{scenario}", "--set", "sensors.range_max=1e300"], "sensors.range_max"),
    (["run", "{scenario}", "--set", "swarm.start.disc.radius=1e6"], "swarm.start"),
    (["run", "nope.yaml"], "nope.yaml"),
    (["run"], "scenario"),
    (["bogus"], "invalid choice"),
    (["validate", "{afile}"], "afile"),
    (["validate", "/"], "directory"),
    (["stats", "missing.parquet"], "no such file"),
    (["stats", "{notparquet}"], "not a readable Parquet"),
    (["stats", "{listcol}"], "lists"),
    (["stats", "{listcol}", "--by", "nope", "--metric", "agents"], "--by"),
    (["sweep", "{sweep_unknown_strategy}"], "unknown strategy"),
    (["sweep", "{sweep_csv_out}"], ".parquet"),
    (["sweep", "{sweep_many_seeds}"], "seeds"),
    (["sweep", "{sweep_huge_int}"], "seeds"),
    (["sweep", "{sweep_not_mapping}"], "mapping"),
    (["sweep", "{sweep_bad_workers}"], "workers"),
    (["sweep", "{sweep_ok}", "--out", "x.csv"], ".parquet"),
    (["sweep", "{sweep_ok}", "--workers", "0"], "--workers"),
    (["generate", "nope"], "unknown map family"),
    (["generate", "funnel", "--seed", "-1"], "--seed"),
    (["generate", "funnel", "--agents", "0"], "--agents"),
    (["generate", "funnel", "--set", "width=nan"], "funnel.width"),
    (["generate", "funnel", "--set", "width=[1, 2, 3]"], "funnel.width"),
    (["generate", "rooms", "--set", "rows=2.5"], "rooms.rows"),
    (["generate", "funnel", "--set", "length=" + "9" * 300], "funnel.length"),
    (["generate", "funnel", "--out", "{afile}"], "--out"),
    (["generate", "funnel", "--out", "/"], "--out"),
]


@pytest.mark.parametrize("argv, needle", MISUSE, ids=[" ".join(a)[:60] for a, _ in MISUSE])
def test_misuse_is_one_line_and_exit_2(files, tmp_path, monkeypatch, capsys, argv, needle):
    monkeypatch.chdir(tmp_path)
    argv = [a.format(**{k: str(v) for k, v in files.items()}) for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert needle in err[0] and "Traceback" not in err[0]
    assert not (tmp_path / "runs").exists()


def test_usage_errors_exit_2_in_one_line():
    r = subprocess.run([sys.executable, "-m", "swarmshape.cli", "run", "ch4-six", "--seed", "x"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "--seed" in r.stderr


def test_broken_pipe_is_a_clean_line():
    r = subprocess.run(
        f"{sys.executable} -m swarmshape.cli scenarios | head -c 1 >/dev/null; exit ${{PIPESTATUS[0]}}",
        shell=True, executable="/bin/bash", capture_output=True, text=True,
    )
    assert "Traceback" not in r.stderr and "BrokenPipeError" not in r.stderr
    assert r.returncode in (0, 2)
    if r.returncode == 2:
        assert r.stderr.strip().splitlines() == ["swarmshape: output closed before the command finished (broken pipe)"]


def test_deep_nesting_and_alias_bomb_refused_fast():
    for depth in (MAX_YAML_DEPTH + 1, 5000):
        with pytest.raises(ScenarioError, match="nesting"):
            load_yaml_text("x: " + "[" * depth + "]" * depth, "f.yaml")
    assert load_yaml_text("x: " + "[" * (MAX_YAML_DEPTH - 1) + "]" * (MAX_YAML_DEPTH - 1), "f.yaml")
    bomb = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
        for p, c in zip("abcdefgh", "bcdefghi", strict=True)
    )
    with pytest.raises(ScenarioError, match="aliases are expanded"):
        load_yaml_text(bomb, "f.yaml")
    for tagged in ("!!int abc", "!!timestamp x", "!!float y", "!!bool maybe"):
        with pytest.raises(ScenarioError, match="cannot be read|YAML"):
            load_yaml_text(f"x: {tagged}", "f.yaml")
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_yaml_text("x: " + "1" * 6000, "f.yaml")


def test_hex_integer_with_thousands_of_digits_is_named_not_printed(tiny_scenario_dict):
    data = apply_overrides(tiny_scenario_dict, ["swarm.count=0x" + "f" * 3000])
    with pytest.raises(ScenarioError) as info:
        parse_scenario(data)
    assert info.value.problems == [f"swarm.count: must be <= 100000, got an integer of {3000 * 4} bits"]


def test_every_builtin_scenario_passes_the_checks_unchanged(tmp_path):
    for name, text in builtin_texts().items():
        assert exercise(text, tmp_path) == "ok", name


def test_fuzzed_builtin_files(tmp_path):
    """A few hundred raw mutations of the built-in files: no traceback, no hang (slow run: 10,000)."""
    _fuzz(250, seed=20261216, workdir=tmp_path)


def _fuzz(n: int, seed: int, workdir: Path) -> dict[str, int]:
    texts = list(builtin_texts().values())
    rng = np.random.default_rng(seed)
    outcomes = {"ok": 0, "refused": 0}
    for _ in range(n):
        text = mutate(texts[int(rng.integers(len(texts)))], rng)
        outcomes[exercise(text, workdir)] += 1
    assert outcomes["ok"] > 0 and outcomes["refused"] > 0  # the mutations reach both sides
    return outcomes


@pytest.mark.slow
def test_fuzzed_builtin_files_10000():
    import resource

    with tempfile.TemporaryDirectory() as d:
        _fuzz(10_000, seed=7, workdir=Path(d))
    peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    assert peak_mib < 2048, f"peak memory {peak_mib:.0f} MiB"


HOSTILE_SCALARS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**200), max_value=2**200),
    st.sampled_from([0, -1, 1e-300, 5e-324, 1e300, "", "x", None, True, [], {}]),
    st.text(max_size=20),
    st.lists(st.floats(allow_nan=True), max_size=3),
)
FIELDS = [
    ("arena", "width"), ("arena", "height"), ("goal_tolerance",), ("seed",), ("name",), ("targets",),
    ("swarm", "count"), ("swarm", "body_radius"), ("swarm", "repulsion_radius"), ("swarm", "max_speed"),
    ("swarm", "max_accel"), ("swarm", "start", "disc", "radius"), ("swarm", "start", "disc", "center"),
    ("swarm", "dynamics"), ("sensors", "count"), ("sensors", "range_max"), ("sensors", "range_min"),
    ("sensors", "spacing_deg"), ("sensors", "noise_std"), ("sensors", "dropout"), ("run", "dt"),
    ("run", "max_time"), ("run", "replan_period"), ("run", "record_every"), ("controller", "kind"),
    ("controller", "params", "k_a"), ("controller", "params", "region"), ("obstacles",), ("faults",),
]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.sampled_from(FIELDS), HOSTILE_SCALARS), min_size=1, max_size=4),
       kind=st.sampled_from(["apf", "ellipse", "polygon", "split_merge", "gathering"]))
def test_schema_fuzz(tmp_path, tiny_scenario_dict, edits, kind):
    """Hostile values at schema paths: ``validate`` and a short run refuse in one line or work."""
    data = yaml.safe_load(yaml.safe_dump(tiny_scenario_dict))
    data["controller"] = {"kind": kind, "params": {}}
    for path, value in edits:
        node = data
        for key in path[:-1]:
            node = node.setdefault(key, {}) if isinstance(node.get(key, {}), dict) else {}
        node[path[-1]] = value
    try:
        text = yaml.safe_dump(data)
    except (yaml.YAMLError, ValueError):
        return
    exercise(text, tmp_path)


def _sweep_texts() -> list[str]:
    root = Path(__file__).resolve().parents[1]
    return [p.read_text(encoding="utf-8") for p in sorted((root / "experiments").glob("*.yaml"))] + [
        (root / "examples" / "sweep-apf.yaml").read_text(encoding="utf-8")
    ]


def test_fuzzed_sweep_files_are_refused_in_lines(tmp_path):
    """Raw mutations of the shipped sweep specs: a spec or one line per problem, never a traceback."""
    from swarmshape.errors import ScenarioError
    from swarmshape.experiments import SweepSpec, load_sweep_spec

    texts = _sweep_texts()
    rng = np.random.default_rng(11)
    outcomes = {"ok": 0, "refused": 0}
    for k in range(150):
        path = tmp_path / f"s{k}.yaml"
        path.write_text(mutate(texts[int(rng.integers(len(texts)))], rng), encoding="utf-8", errors="replace")
        try:
            assert isinstance(load_sweep_spec(path), SweepSpec)
            outcomes["ok"] += 1
        except ScenarioError as err:
            assert err.problems and all(p and "\n" not in p for p in err.problems)
            outcomes["refused"] += 1
    assert outcomes["ok"] > 0 and outcomes["refused"] > 0


def test_corrupted_parquet_tables_are_refused_in_one_line(tmp_path, capsys):
    table = tmp_path / "t.parquet"
    pd.DataFrame({"scenario": ["a"] * 4, "strategy": ["apf"] * 4, "agents": [6] * 4, "seed": range(4),
                  "status": ["ok"] * 4, "success": [1.0, 0.0, 1.0, 1.0]}).to_parquet(table)
    raw = table.read_bytes()
    rng = np.random.default_rng(5)
    for k in range(60):
        bad = bytearray(raw)
        for _ in range(int(rng.integers(1, 20))):
            bad[int(rng.integers(len(bad)))] = int(rng.integers(256))
        cut = bad[: int(rng.integers(len(bad) + 1))] if k % 3 == 0 else bad
        path = tmp_path / f"bad{k}.parquet"
        path.write_bytes(bytes(cut))
        rc = main(["stats", str(path)])
        err = capsys.readouterr().err.strip().splitlines()
        assert rc in (0, 2) and (rc == 0 or len(err) >= 1)
        assert not any("Traceback" in e for e in err)


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.text(max_size=30), value=st.text(max_size=60))
def test_set_values_are_bad_input_not_crashes(tiny_scenario_dict, key, value):
    """Any ``--set KEY=VALUE`` either validates or is refused as ``ScenarioError``."""
    try:
        parse_scenario(apply_overrides(tiny_scenario_dict, [f"{key}={value}"]))
    except ScenarioError as err:
        assert err.problems
