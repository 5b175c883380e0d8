"""Sweeps and Monte Carlo statistics (scenario × strategy × N × seed).

A sweep spec is YAML::

    scenarios: [ch3-open-40]      # built-in names or paths
    strategies: [apf]             # optional: default each scenario's controller.kind
    agents: [6, 12, 30]           # optional: default each scenario's count
    seeds: 10                     # a count (0..9) or a list
    set: {run.max_time: 200}      # optional overrides applied to every cell
    workers: 2                    # optional process-pool size
    out: results.parquet          # optional: default <spec>.parquet beside the spec
    scale_world: true             # optional: scale the world by sqrt(N / count) per cell
    params: {route: false}        # optional: parameters given to every cell's strategy
    maps:                         # optional: generated maps (swarmshape.maps), one per seed
      funnel: {}                  #   label: {family: NAME (default the label), params: {...}}
      fork-one: {family: fork, params: {targets: one}}

With ``maps`` (instead of or besides ``scenarios``) every seed of a cell is
both the map's seed and the run's, the map is built for the cell's agent
count (default 20) and ``set`` applies to the generated scenario; the row's
``scenario`` is the label, ``map`` the family and parameters as JSON.

Each cell is one run; the table has one row per cell. The table is rewritten
atomically after every finished cell, so an interrupted sweep resumes where it
stopped (finished cells are skipped); a failing cell is recorded with its
error and the sweep goes on.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .accel import THREAD_VARS, single_threaded_spawn
from .errors import ScenarioError, SwarmshapeError
from .limits import MAX_AGENTS, MAX_INT, MAX_SWEEP_CELLS, short_repr

__all__ = [
    "SweepSpec", "load_sweep_spec", "run_sweep", "run_cell", "describe", "stats_table", "KEY_COLUMNS",
    "check_table_path", "read_table", "check_strategy_params", "run_cells", "work_units", "MAX_BATCH",
]

KEY_COLUMNS = ["scenario", "strategy", "agents", "seed"]
_SPEC_KEYS = {"scenarios", "strategies", "agents", "seeds", "set", "workers", "out", "max_time", "scale_world",
              "maps", "params", "batch"}
#: Largest ``batch`` (worlds stepped as one array, :mod:`swarmshape.batch`).
MAX_BATCH = 10_000


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep specification."""

    scenarios: list[str]
    strategies: list[str | None]
    agents: list[int | None]
    seeds: list[int]
    overrides: list[str]
    workers: int
    out: Path
    scale_world: bool = False
    maps: dict[str, str] | None = None  # label -> {"family", "params"} as JSON
    params: dict[str, Any] | None = None  # strategy parameters of every cell (over controller.params)
    batch: int = 1  # cells of one strategy and swarm size stepped together as one batch of worlds

    def cells(self) -> list[dict[str, Any]]:
        named = [
            {"scenario": sc, "strategy": st, "agents": n, "seed": s}
            for sc in self.scenarios
            for st in self.strategies
            for n in self.agents
            for s in self.seeds
        ]
        generated = [
            {"scenario": label, "strategy": st, "agents": n, "seed": s, "map": spec}
            for label, spec in (self.maps or {}).items()
            for st in self.strategies
            for n in self.agents
            for s in self.seeds
        ]
        return named + generated


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _names(data: dict, key: str, problems: list[str], required: bool = False) -> list[str | None]:
    """A non-empty list of names (a single name allowed); ``[None]`` when absent."""
    v = data.get(key)
    if v is None:
        if required:
            problems.append(f"{key}: required field is missing")
        return [None]
    if isinstance(v, str):
        v = [v]
    if not isinstance(v, list) or not v or not all(isinstance(x, str) and x for x in v):
        problems.append(f"{key}: must be a non-empty list of names, got {short_repr(v)}")
        return [None]
    return v


def _agent_counts(data: dict, problems: list[str]) -> list[int | None]:
    raw = data.get("agents")
    if raw is None:
        return [None]
    if _is_int(raw):
        raw = [raw]
    if not isinstance(raw, list) or not raw or not all(_is_int(a) and 1 <= a <= MAX_AGENTS for a in raw):
        problems.append(f"agents: must be a list of integers in 1..{MAX_AGENTS}, got {short_repr(raw)}")
        return [None]
    return list(raw)


def _seed_list(data: dict, problems: list[str]) -> list[int]:
    raw = data.get("seeds", 1)
    if _is_int(raw):
        if 1 <= raw <= MAX_SWEEP_CELLS:
            return list(range(raw))
        problems.append(f"seeds: a count must be in 1..{MAX_SWEEP_CELLS}, got {short_repr(raw)}")
    elif isinstance(raw, list) and raw and all(_is_int(s) and 0 <= s <= MAX_INT for s in raw):
        return list(raw)
    else:
        problems.append(f"seeds: must be a count or a list of integers in 0..2**63-1, got {short_repr(raw)}")
    return [0]


def _override_list(data: dict, problems: list[str]) -> list[str]:
    """``set`` (a mapping or KEY=VALUE list) and ``max_time`` as ``--set`` overrides."""
    overrides: list[str] = []
    raw = data.get("set") or {}
    if isinstance(raw, dict):
        import yaml

        for k, v in raw.items():
            overrides.append(f"{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}")
    elif isinstance(raw, list) and all(isinstance(s, str) and "=" in s for s in raw):
        overrides = list(raw)
    else:
        problems.append("set: must be a mapping of dotted keys to values or a list of KEY=VALUE")
    if data.get("max_time") is not None:
        overrides.append(f"run.max_time={data['max_time']}")
    return overrides


def _worker_count(data: dict, problems: list[str]) -> int:
    workers = data.get("workers", min(2, os.cpu_count() or 1))
    if not _is_int(workers) or not 1 <= workers <= MAX_WORKERS:
        problems.append(f"workers: must be an integer in 1..{MAX_WORKERS}, got {short_repr(workers)}")
        return 1
    return workers


def _table_path(data: dict, spec_path: Path, problems: list[str]) -> Path:
    out = data.get("out")
    if out is not None and not isinstance(out, str):
        problems.append(f"out: must be a file path, got {short_repr(out)}")
        out = None
    out_path = (spec_path.parent / out) if out else spec_path.with_suffix(".parquet")
    try:
        check_table_path(out_path, "out")
    except ScenarioError as err:
        problems += err.problems
    return out_path


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and validate a sweep spec; every problem is reported as ``field: reason``."""
    from .config import read_yaml
    from .scenarios import load_scenario

    p = Path(path)
    data = read_yaml(p)
    if not isinstance(data, dict):
        raise ScenarioError("(root): a sweep spec must be a mapping")
    problems = [f"{k}: unknown key (known: {', '.join(sorted(_SPEC_KEYS))})" for k in data if k not in _SPEC_KEYS]
    maps = _map_specs(data, problems)
    scenarios = _names(data, "scenarios", problems, required=not maps)
    if maps and data.get("scenarios") is None:
        scenarios = []
    strategies = _names(data, "strategies", problems)
    agents = _agent_counts(data, problems)
    seeds = _seed_list(data, problems)
    overrides = _override_list(data, problems)
    workers = _worker_count(data, problems)
    out_path = _table_path(data, p, problems)
    scale = data.get("scale_world", False)
    if not isinstance(scale, bool):
        problems.append(f"scale_world: must be true or false, got {short_repr(scale)}")
        scale = False
    batch = data.get("batch", 1)
    if not _is_int(batch) or not 1 <= batch <= MAX_BATCH:
        problems.append(f"batch: must be an integer in 1..{MAX_BATCH}, got {short_repr(batch)}")
        batch = 1
    n_cells = (len(scenarios) + len(maps)) * len(strategies) * len(agents) * len(seeds)
    if n_cells > MAX_SWEEP_CELLS:
        problems.append(f"(root): {n_cells:,} cells (scenarios x strategies x agents x seeds) exceed {MAX_SWEEP_CELLS:,}")
    problems += _unknown_strategies(strategies)
    params = _strategy_params(data, strategies, problems)
    if problems:
        raise ScenarioError(problems)
    for sc in scenarios:  # every scenario (and the overrides) validated up front
        try:
            load_scenario(sc, overrides)
        except ScenarioError as err:
            problems += [f"scenarios[{sc}]: {q}" for q in err.problems]
    if problems:
        raise ScenarioError(problems)
    return SweepSpec(scenarios, strategies, agents, seeds, overrides, workers, out_path, scale, maps or None,
                     params, batch)


def _strategy_params(data: dict, names: list[str | None], problems: list[str]) -> dict[str, Any] | None:
    """``params``: a mapping every named strategy accepts (checked against each)."""
    raw = data.get("params")
    if raw is None:
        return None
    if not isinstance(raw, dict) or not all(isinstance(k, str) for k in raw):
        problems.append(f"params: must be a mapping of strategy parameters, got {short_repr(raw)}")
        return None
    check_strategy_params(raw, names, problems)
    return dict(raw)


def check_strategy_params(params: dict[str, Any], names: list[str | None], problems: list[str],
                          where: str = "params") -> None:
    """Append ``where.name: reason (strategy)`` for each named strategy that refuses ``params``."""
    from .control import strategies as registry
    from .errors import ParameterError

    for name in names:
        if name is None or name not in registry:
            continue
        try:
            registry.make(name, params, where=where)
        except ParameterError as err:
            problems += [f"{q} ({name})" for q in err.problems]


#: a generated map's strategy and swarm size when the sweep names none
MAP_STRATEGY = "ellipse"
MAP_AGENTS = 20


def _map_specs(data: dict, problems: list[str]) -> dict[str, str]:
    """``maps``: label -> JSON of ``{"family", "params"}``, each family and its parameters checked."""
    import json

    from .errors import ParameterError
    from .maps import families

    raw = data.get("maps")
    if raw is None:
        return {}
    if isinstance(raw, list) and all(isinstance(x, str) for x in raw):
        raw = {x: {} for x in raw}
    if not isinstance(raw, dict) or not raw:
        problems.append(f"maps: must be a mapping of labels to {{family, params}}, got {short_repr(raw)}")
        return {}
    out = {}
    for label, item in raw.items():
        item = item or {}
        if not isinstance(item, dict) or set(item) - {"family", "params"}:
            problems.append(f"maps.{label}: must be a mapping with family and params only, got {short_repr(item)}")
            continue
        family, params = item.get("family", label), item.get("params") or {}
        if not isinstance(params, dict):
            problems.append(f"maps.{label}.params: must be a mapping, got {short_repr(params)}")
            continue
        try:
            families.make(family, params, where=f"maps.{label}.params")
        except ParameterError as err:
            problems += list(err.problems)
            continue
        if str(label) in (data.get("scenarios") or []):
            problems.append(f"maps.{label}: the label is also a scenario name; rows would mix")
            continue
        out[str(label)] = json.dumps({"family": family, "params": params}, sort_keys=True)
    return out


def cell_scenario(cell: dict[str, Any], overrides: list[str], scale_world: bool = False):
    """The scenario a sweep cell runs: a named one rescaled to the cell's agents, or a generated map.

    Returns the scenario and the extra row fields (a map's draw and route length).
    """
    from .scenarios import load_scenario
    from .start import sets_goal_tolerance, with_agent_count

    if cell.get("map"):
        import json

        from .config import apply_overrides, parse_scenario
        from .maps import generate

        spec = json.loads(cell["map"])
        g = generate(spec["family"], int(cell["seed"]), spec["params"], agents=int(cell["agents"] or MAP_AGENTS))
        scenario = g.scenario
        if overrides:
            scenario = parse_scenario(apply_overrides(scenario.model_dump(mode="json", exclude_none=True), overrides))
        return scenario, {"map_attempt": g.attempt, "route_length": g.check.route_length,
                          "mission_length": g.check.mission_length}
    scenario = load_scenario(cell["scenario"], overrides)
    if cell["agents"] is not None and cell["agents"] != scenario.swarm.count:
        scenario = with_agent_count(scenario, int(cell["agents"]), scale=scale_world,
                                    scale_goal=not sets_goal_tolerance(overrides))
    return scenario, {}


def _unknown_strategies(names: list[str | None]) -> list[str]:
    from .control import strategies as registry

    known = ", ".join(registry.names())
    return [f"strategies: unknown strategy {n!r} (known: {known})" for n in names if n is not None and n not in registry]


def check_table_path(path: Path, where: str) -> Path:
    """A sweep table's path: a ``.parquet`` file that is not a directory."""
    if path.suffix.lower() != ".parquet":
        raise ScenarioError(f"{where}: the sweep table must be a .parquet file, got {path.name!r}")
    if path.is_dir():
        raise ScenarioError(f"{where}: {path} is a directory")
    return path


#: Largest table ``stats`` reads (rows x columns); a sweep has one row per cell.
MAX_TABLE_ROWS = 10 * MAX_SWEEP_CELLS
MAX_TABLE_COLUMNS = 10_000
#: Process-pool size cap (more workers than this is a typo, not a cluster).
MAX_WORKERS = 1024


def read_table(path: Path) -> pd.DataFrame:
    """Read a Parquet table for ``stats``, checking its size from the footer first."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    if not path.exists():
        raise ScenarioError(f"{path}: no such file")
    if path.is_dir():
        raise ScenarioError(f"{path}: is a directory, not a Parquet file")
    try:
        meta = pq.ParquetFile(path).metadata
        if meta.num_rows > MAX_TABLE_ROWS or meta.num_columns > MAX_TABLE_COLUMNS:
            raise ScenarioError(
                f"{path}: {meta.num_rows:,} rows x {meta.num_columns:,} columns exceed "
                f"{MAX_TABLE_ROWS:,} x {MAX_TABLE_COLUMNS:,}"
            )
        return pd.read_parquet(path)
    except (OSError, ValueError, TypeError, pa.ArrowException) as exc:
        raise ScenarioError(f"{path}: not a readable Parquet table ({type(exc).__name__})") from None


def _scalar_column(df: pd.DataFrame, col: str) -> bool:
    """True when every value of ``col`` is a scalar (no lists, arrays or mappings)."""
    if df[col].dtype != object:
        return True
    return all(v is None or isinstance(v, str | int | float | bool | np.generic) for v in df[col])


def run_cell(cell: dict[str, Any], overrides: list[str], scale_world: bool = False,
             params: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run one sweep cell; returns its table row (with ``error`` set on failure).

    With ``scale_world`` the world is scaled by ``sqrt(N / count)`` for a cell
    of ``N`` agents (:func:`swarmshape.start.scale_world`); ``params`` are
    given to the strategy over the scenario's ``controller.params``.
    """
    from .sim import Simulation

    row: dict[str, Any] = dict(cell)
    try:
        scenario, extra = cell_scenario(cell, overrides, scale_world)
        row.update(extra)
        result = Simulation(scenario, _cell_strategy(scenario, cell["strategy"], params), seed=cell["seed"]).run()
        row.update(result.summary)
        row["scenario"] = cell["scenario"]
        row["error"] = None
    except SwarmshapeError as err:
        row["error"] = str(err).replace("\n", "; ")
    except Exception as err:  # a failing cell is recorded and the sweep goes on
        row["error"] = f"{type(err).__name__}: {err} | {traceback.format_exc(limit=3).splitlines()[-1]}"
    row["strategy"] = row.get("strategy") or cell["strategy"]
    row["agents"] = row.get("agents") or cell["agents"]
    row["status"] = "ok" if row["error"] is None else "error"
    return row


def work_units(todo: list[dict[str, Any]], batch: int) -> list[list[dict[str, Any]]]:
    """The cells grouped into units of work: one cell each, or up to ``batch`` of one strategy and swarm size."""
    if batch <= 1:
        return [[c] for c in todo]
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for c in todo:
        groups.setdefault((str(c["strategy"]), str(c["agents"])), []).append(c)
    return [g[k:k + batch] for g in groups.values() for k in range(0, len(g), batch)]


def run_cells(cells: list[dict[str, Any]], overrides: list[str], scale_world: bool = False,
              params: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """The rows of a unit of work: its cells as one batch of worlds (:class:`~swarmshape.batch.BatchMission`).

    One cell runs alone (:func:`run_cell`). A batch's rows carry the keys a
    batch computes and ``batch_size``; cells the batch cannot take (their
    strategy does not plan a batch, their worlds differ in the swarm's
    design) run alone, their rows giving why in ``batch_refused``.
    """
    if len(cells) == 1:
        return [run_cell(cells[0], overrides, scale_world, params)]
    from .batch import BatchMission
    from .sim import make_strategy

    rows, ready = [], []
    for cell in cells:
        try:
            scenario, extra = cell_scenario(cell, overrides, scale_world)
            ready.append((cell, scenario, extra))
        except SwarmshapeError as err:
            rows.append(dict(cell, error=str(err).replace("\n", "; "), status="error"))
    if not ready:
        return rows
    first = ready[0][1]
    try:
        strategy = _cell_strategy(first, ready[0][0]["strategy"], params)
        if isinstance(strategy, str):
            strategy = make_strategy(first, strategy)
        batch = BatchMission([sc for _, sc, _ in ready], strategy)
    except SwarmshapeError as err:
        reason = str(err).replace("\n", "; ")
        return rows + [dict(run_cell(c, overrides, scale_world, params), batch_refused=reason) for c, _, _ in ready]
    return rows + _batch_rows(batch, ready)


def _batch_rows(batch, ready: list[tuple]) -> list[dict[str, Any]]:
    """Step ``batch`` to its end; each cell's row (a run-time failure is every cell's recorded error)."""
    try:
        batch.reset([int(c["seed"]) for c, _, _ in ready])
        while not batch.done:
            batch.step()
        results = batch.results()
    except (SwarmshapeError, FloatingPointError, ValueError) as err:
        error = f"{type(err).__name__}: {err}".replace("\n", "; ")
        return [dict(c, **extra, error=error, status="error") for c, _, extra in ready]
    rows = []
    for (cell, _, extra), res in zip(ready, results, strict=True):
        rows.append({**cell, **extra, **res, "scenario": cell["scenario"], "error": None, "status": "ok"})
    return rows


def _cell_strategy(scenario, name: str | None, params: dict[str, Any] | None):
    """The cell's strategy: a name (the scenario's params apply), or an instance with ``params`` added."""
    if not params:
        return name
    from .control import strategies as registry

    kind = name or scenario.controller.kind
    base = dict(scenario.controller.params) if kind == scenario.controller.kind else {}
    return registry.make(kind, {**base, **params}, where="params")


def _cell_key(row) -> tuple:
    return (str(row["scenario"]), str(row["strategy"]), str(row["agents"]), int(row["seed"]))


def _write_table(rows: list[dict[str, Any]], out: Path) -> None:
    df = pd.DataFrame(rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp-{os.getpid()}")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, out)


# workers start single-threaded (accel.single_threaded_spawn); the names the tests and Ray's env use
_THREAD_VARS = THREAD_VARS
_single_threaded_workers = single_threaded_spawn


#: Sweep backends: this machine's processes, or a Ray cluster.
BACKENDS = ("local", "ray")


def _local_rows(todo: list[dict[str, Any]], spec: SweepSpec) -> Iterator[dict[str, Any]]:
    """Rows of ``todo`` as they finish: in this process, or a pool of ``spec.workers`` single-threaded ones."""
    units = work_units(todo, spec.batch)
    if spec.workers <= 1:
        for unit in units:
            yield from run_cells(unit, spec.overrides, spec.scale_world, spec.params)
        return
    with _single_threaded_workers() as ctx, ProcessPoolExecutor(max_workers=spec.workers, mp_context=ctx) as pool:
        futures = [pool.submit(run_cells, unit, spec.overrides, spec.scale_world, spec.params) for unit in units]
        for fut in as_completed(futures):
            yield from fut.result()


def _ray_rows(todo: list[dict[str, Any]], spec: SweepSpec, address: str | None) -> Iterator[dict[str, Any]]:
    """Rows of ``todo`` as they finish on Ray: a cluster at ``address`` (``auto``, ``HOST:PORT``), or a local
    one of ``spec.workers`` CPUs. Each cell is a task of one CPU whose workers run one BLAS thread."""
    try:
        import ray
    except ImportError:
        raise ScenarioError('--backend: ray is not installed (pip install "swarmshape[distributed]")') from None
    if address and address != "auto":
        _check_reachable(address)  # also when this process already joined Ray: a bad address is an error
    started = not ray.is_initialized()
    if started:
        env = {"env_vars": {k: os.environ.get(k, "1") for k in _THREAD_VARS}}
        try:
            if address:
                ray.init(address=address, runtime_env=env, log_to_driver=False)
            else:
                ray.init(num_cpus=spec.workers, include_dashboard=False, runtime_env=env, log_to_driver=False)
        except (ConnectionError, ValueError, RuntimeError) as err:
            raise ScenarioError(f"--address: cannot join a Ray cluster at {address or 'a local one'} "
                                f"({type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''})") from None
    try:
        task = ray.remote(num_cpus=1)(run_cells)
        units = work_units(todo, spec.batch)
        pending = [task.remote(unit, spec.overrides, spec.scale_world, spec.params) for unit in units]
        cells = dict(zip(pending, units, strict=True))
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            yield from _ray_result(ray, ready[0], cells[ready[0]])
    finally:
        if started:
            ray.shutdown()


#: Seconds to wait for a Ray head's port to answer before ``--address`` is refused (Ray itself retries for minutes).
RAY_CONNECT_TIMEOUT = 5.0


def _check_reachable(address: str) -> None:
    """One ``--address`` line unless ``HOST:PORT`` (``ray://`` allowed) accepts a TCP connection."""
    import socket

    hostport = address.split("://", 1)[-1]
    host, sep, port = hostport.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ScenarioError(f"--address: expected auto or HOST:PORT, got {address!r}")
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=RAY_CONNECT_TIMEOUT):
            pass
    except OSError as err:
        raise ScenarioError(f"--address: nothing answers at {hostport} ({err.strerror or type(err).__name__}); "
                            "start the cluster's head (ray start --head) or give its address") from None


def _ray_result(ray, ref, cells: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A finished task's rows; a task Ray itself lost (a worker or node died) is its cells' recorded error."""
    try:
        return ray.get(ref)
    except ray.exceptions.RayError as err:
        error = f"{type(err).__name__}: {str(err).splitlines()[0] if str(err) else ''}"
        return [dict(cell, error=error, status="error") for cell in cells]


def run_sweep(
    spec: SweepSpec,
    retry_failed: bool = False,
    on_row: Callable[[dict[str, Any], int, int], None] | None = None,
    backend: str = "local",
    address: str | None = None,
) -> pd.DataFrame:
    """Run every unfinished cell of ``spec`` and return the whole table.

    ``backend`` ``local`` runs the cells in this machine's processes
    (``spec.workers``); ``ray`` runs each as a Ray task, on the cluster at
    ``address`` (``auto`` or ``HOST:PORT``) or on a local Ray of
    ``spec.workers`` CPUs. Either way the table is the same, rewritten after
    every finished cell, so a stopped sweep resumes.
    """
    if backend not in BACKENDS:
        raise ScenarioError(f"--backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    rows: list[dict[str, Any]] = []
    done: set[tuple] = set()
    if spec.out.exists():
        old = read_table(spec.out)
        missing = [c for c in (*KEY_COLUMNS, "status") if c not in old.columns]
        if missing:
            raise ScenarioError(
                f"out: {spec.out} exists and is not a sweep table (no {', '.join(missing)} column); "
                "choose another out"
            )
        for r in old.to_dict("records"):
            if retry_failed and r.get("status") != "ok":
                continue
            rows.append(r)
    todo = []
    from .scenarios import load_scenario

    defaults: dict[str, tuple[str, int]] = {}
    for sc in spec.scenarios:
        s = load_scenario(sc, spec.overrides)
        defaults[sc] = (s.controller.kind, s.swarm.count)
    for cell in spec.cells():
        kind, count = defaults[cell["scenario"]] if not cell.get("map") else (MAP_STRATEGY, MAP_AGENTS)
        cell = dict(cell, strategy=cell["strategy"] or kind, agents=cell["agents"] or count)
        todo.append(cell)
    done = {_cell_key(r) for r in rows}
    todo = [c for c in todo if _cell_key(c) not in done]
    # seeds outermost: a sweep stopped early has every other column at the same depth
    order = {s: k for k, s in enumerate(spec.seeds)}
    todo.sort(key=lambda c: order.get(c["seed"], 0))
    total = len(todo)
    if total == 0:
        return pd.DataFrame(rows)
    if backend == "ray":
        finished = _ray_rows(todo, spec, address)
    else:
        finished = _local_rows(todo, spec)
    for k, row in enumerate(finished):
        rows.append(row)
        _write_table(rows, spec.out)
        if on_row:
            on_row(row, k + 1, total)
    df = pd.DataFrame(rows).sort_values(["scenario", "strategy", "agents", "seed"], kind="stable")
    _write_table(df.to_dict("records"), spec.out)
    return df.reset_index(drop=True)


def describe(values) -> dict[str, float]:
    """Mean, std, COV, Q1, Q3, IQR, median, max, min of the finite values (Tables 6.2/6.3)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if len(v) == 0:
        return {k: float("nan") for k in ("n", "mean", "std", "cov", "q1", "q3", "iqr", "median", "max", "min")}
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    mean = float(v.mean())
    std = float(v.std(ddof=1)) if len(v) > 1 else 0.0
    return {
        "n": float(len(v)),
        "mean": mean,
        "std": std,
        "cov": std / mean if mean != 0 else float("nan"),
        "q1": float(q1),
        "q3": float(q3),
        "iqr": float(q3 - q1),
        "median": float(med),
        "max": float(v.max()),
        "min": float(v.min()),
    }


DEFAULT_STATS_METRICS = ["success", "mission_time", "wall_time", "structural_density_mean", "path_length_mean"]


def stats_table(df: pd.DataFrame, by: list[str] | None = None, metrics: list[str] | None = None) -> pd.DataFrame:
    """One row per group × metric with :func:`describe`'s statistics."""
    by = by or ["scenario", "strategy", "agents"]
    metrics = metrics or [m for m in DEFAULT_STATS_METRICS if m in df.columns]
    problems = [f"--by: no column {c!r}" for c in by if c not in df.columns]
    problems += [f"--metric: no column {m!r}" for m in metrics if m not in df.columns]
    problems += [
        f"{opt}: column {c!r} holds lists or mappings, not single values"
        for opt, cols in (("--by", by), ("--metric", metrics))
        for c in cols
        if c in df.columns and not _scalar_column(df, c)
    ]
    if problems:
        raise ScenarioError(problems)
    ok = df[df["status"] == "ok"] if "status" in df.columns else df
    out = []
    for key, grp in ok.groupby(by, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        for m in metrics:
            vals = pd.to_numeric(grp[m], errors="coerce").astype("float64")
            row = dict(zip(by, key, strict=True))
            row["metric"] = m
            row.update(describe(vals.to_numpy(dtype=float)))
            out.append(row)
    return pd.DataFrame(out)
